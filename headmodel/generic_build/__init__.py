"""The generic head's builder: the CC0 MakeHuman assets (headmodel/data/makehuman) -> the generic
head (headmodel/data/generic_head): scene graph, feature points, regions, texture.
``tools/build_generic_head.py`` (``make generic-head``) runs it; the build is deterministic.

Data flow: mhobj (read the base mesh and targets) -> head_cut / eyeballs / neutral, lids, lips
(parts) -> anatomy, fp_face, fp_head, regions, hair (assemble) -> scene_build, texture, outputs
-> renders (topology: edge loops and components, used throughout).

Public API: :func:`build_head` (a GenericHead), :func:`make_scene`, :func:`write_all`,
:func:`render_all`.
"""

from headmodel.generic_build.assemble import GenericHead, build_head
from headmodel.generic_build.outputs import write_all
from headmodel.generic_build.renders import render_all
from headmodel.generic_build.scene_build import make_scene

__all__ = ["build_head", "GenericHead", "make_scene", "write_all", "render_all"]
