"""The generic head as a scene graph (seed paper Fig. 11).

HeadX { HeadY { HeadZ { Face, Hair, UpperTeeth, Tongue, Jaw { LowerTeeth },
LeftEyeX { LeftEyeY { LeftEye } }, RightEyeX { RightEyeY { RightEye } } } } }

Every Transform is neutral (rotation 0 0 1 0, no translation) with only its ``center``
set, so each IndexedFaceSet's points are already world coordinates.
"""

from __future__ import annotations

import numpy as np

from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, Transform

__all__ = ["make_scene", "MATERIALS"]

MATERIALS = {
    "Face": Appearance(diffuse_color=(1.0, 1.0, 1.0), specular_color=(0.08, 0.07, 0.06),
                       shininess=0.15, texture_url="skin.png"),
    "Hair": Appearance(diffuse_color=(0.23, 0.15, 0.09), specular_color=(0.1, 0.08, 0.06), shininess=0.3),
    "LeftEye": Appearance(diffuse_color=(1.0, 1.0, 1.0), specular_color=(0.5, 0.5, 0.5),
                          shininess=0.8, texture_url="iris.png"),
    "UpperTeeth": Appearance(diffuse_color=(0.93, 0.91, 0.84), specular_color=(0.3, 0.3, 0.3), shininess=0.5),
    "Tongue": Appearance(diffuse_color=(0.72, 0.33, 0.33), specular_color=(0.2, 0.1, 0.1), shininess=0.4),
}
MATERIALS["RightEye"] = MATERIALS["LeftEye"]
MATERIALS["LowerTeeth"] = MATERIALS["UpperTeeth"]


def _ifs(name, points, quads, uv=None, uv_quads=None) -> Shape:
    quads = np.asarray(quads, dtype=np.int64)
    ifs = IndexedFaceSet(name, points, np.full(len(quads), 4), quads.reshape(-1),
                         tex_points=uv, tex_index=None if uv_quads is None else np.asarray(uv_quads).reshape(-1),
                         crease_angle=1.2, solid=False, ccw=True)
    return Shape(None, ifs, MATERIALS[name])


def make_scene(head) -> Scene:
    """Scene of a :class:`~generic_head.assemble.GenericHead`."""
    p = head.parts
    f = p.face
    cap, cap_faces, _ = head.hair
    c71 = p.joints["head"]
    shapes = {
        "Face": _ifs("Face", f.points, f.faces, f.tex_points, f.tex_faces),
        "Hair": _ifs("Hair", cap, cap_faces),
        "UpperTeeth": _ifs("UpperTeeth", p.helpers["UpperTeeth"].points, p.helpers["UpperTeeth"].faces),
        "LowerTeeth": _ifs("LowerTeeth", p.helpers["LowerTeeth"].points, p.helpers["LowerTeeth"].faces),
        "Tongue": _ifs("Tongue", p.helpers["Tongue"].points, p.helpers["Tongue"].faces),
    }
    for side, name in (("left", "LeftEye"), ("right", "RightEye")):
        e = p.eyes[side]
        shapes[name] = _ifs(name, e.points, e.faces, e.uvs, e.tex_faces)
    eyes = []
    for side, pre in (("left", "Left"), ("right", "Right")):
        ctr = p.eyes[side].centre
        inner = Transform(f"{pre}EyeY", [shapes[f"{pre}Eye"]], center=ctr)
        eyes.append(Transform(f"{pre}EyeX", [inner], center=ctr))
    # hm08's jaw bone runs from joint-mouth (its head, the hinge behind the mouth at the
    # height of the ear canals) to joint-jaw (its tail, at the chin): the hinge is the pivot
    jaw = Transform("Jaw", [shapes["LowerTeeth"]], center=p.joints["mouth"])
    head_z = Transform("HeadZ", [shapes["Face"], shapes["Hair"], shapes["UpperTeeth"], shapes["Tongue"],
                                 jaw] + eyes, center=c71)
    head_y = Transform("HeadY", [head_z], center=c71)
    head_x = Transform("HeadX", [head_y], center=c71)
    info = ["HeadForge generic head, built from the MakeHuman hm08 assets (CC0)",
            "units mm; y up, face looks along +z, +x is the face's own left; origin at feature point 7.1"]
    return Scene([head_x], info=info, title="HeadForge generic head")
