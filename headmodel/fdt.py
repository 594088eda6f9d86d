"""ADTs as MPEG-4 FaceDefTables: a VRML 97 file with FDP / FaceDefTables / FaceDefMesh /
FaceDefTransform nodes (mpeg4-fba.md 3.1), declared by PROTOs so VRML 97 tools read it.

Layout written by :func:`dumps_fdt`::

    #VRML V2.0 utf8
    PROTO FDP [...] { Group { } }     # and the three FaceDef* PROTOs (empty bodies: PyVRML97
                                      # recurses forever on 'children IS faceSceneGraph')
    DEF HeadForgeADT WorldInfo { title "HeadForge animation definition tables"
      info [ "FAPU ES0 ... MW0 ..."  "TEMPORAL expression joy"  "onset: 0.4 ease_in_out" ... ] }
    FDP {
      featurePointsCoord Coordinate { point [...] }       # only when feature points are given
      faceSceneGraph [ <the neutral scene graph, DEF names kept> ]
      faceDefTables [
        FaceDefTables { fapID 6 highLevelSelect 1
          faceDefMesh [ FaceDefMesh { faceSceneGraphNode USE Face intervalBorders [...]
                                      coordIndex [...] displacements [...] } ]
          faceDefTransform [ FaceDefTransform { faceSceneGraphNode USE LeftEyeX fieldId 1
                                                rotationDef 0 -1 0 1 } ] } ... ] }

Conventions (the ADT text and this file say the same thing; tested both ways):

- ``highLevelSelect`` is the viseme id (fapID 1) or expression id (fapID 2), 1 otherwise.
- ``fieldId`` 1 rotation, 2 scale, 3 translation (mpeg4-fba.md 3.2, recalled, unverified).
- The ``...Def`` value is the change per unit of F: ``rotationDef`` = the table's axis with
  its angle rate r as the angle (angle = neutral + r * F * FAPU, r = 1 unless the ADT's
  rotation block has a ``direction: r`` line), ``translationDef`` = its direction (neutral +
  F * FAPU * direction), ``scaleDef`` = its direction (neutral + F * direction, no FAPU).
  The table's neutral value is the referenced Transform's own field in ``faceSceneGraph``
  (the written scene graph holds the ADT's neutral values there), so a player that starts
  from the scene graph and adds the Def changes gets the ADT rule.  A neutral rotation is
  read back about the rotationDef axis (exact: tables sharing a Transform field share the
  neutral, so they share its axis or have angle 0).
- The FAPU values and the temporal blocks are ADT text lines stored as the info strings of
  ``DEF HeadForgeADT WorldInfo``.
- FaceDefMesh ``displacements`` are vertex-major (all intervals of coordIndex[0] first), with
  shortest round-trip float formatting, so numbers read back bit-exact.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.adt import ADT, MeshTable, TransformTable, dumps as dumps_adt, validate
from headmodel.adt_tables import format_numbers
from headmodel._fdt_names import FIELD_IDS, INFO_NODE, VRML_HEADER
from headmodel._fdt_parse import FDTReader
from headmodel.errors import InputError
from headmodel.scenegraph import Scene
from headmodel.atomic import atomic_write_text
from headmodel.formats import vrml97

__all__ = ["dumps_fdt", "write_fdt", "parse_fdt", "read_fdt", "FIELD_IDS", "INFO_NODE"]

_DEF_FIELD = {"rotation": "rotationDef", "scale": "scaleDef", "translation": "translationDef"}

PROTOS = """\
PROTO FDP [
  exposedField SFNode featurePointsCoord NULL
  exposedField SFNode textureCoord NULL
  exposedField MFNode faceDefTables []
  exposedField MFNode faceSceneGraph []
  field SFBool useOrthoTexture FALSE
] { Group { } }
PROTO FaceDefTables [
  field SFInt32 fapID 1
  field SFInt32 highLevelSelect 1
  exposedField MFNode faceDefMesh []
  exposedField MFNode faceDefTransform []
] { Group { } }
PROTO FaceDefMesh [
  field SFNode faceSceneGraphNode NULL
  field MFInt32 intervalBorders []
  field MFInt32 coordIndex []
  field MFVec3f displacements []
] { Group { } }
PROTO FaceDefTransform [
  field SFNode faceSceneGraphNode NULL
  field SFInt32 fieldId 1
  field SFRotation rotationDef 0 0 1 0
  field SFVec3f scaleDef 1 1 1
  field SFVec3f translationDef 0 0 0
] { Group { } }
"""


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _neutral_scene(adt: ADT, scene: Scene) -> Scene:
    """A copy of ``scene`` whose animated Transform fields hold the ADT's neutral values."""
    out = scene.copy()
    names = out.names()
    for t in adt.tables:
        for tr in t.transforms:
            setattr(names[tr.node], tr.field, tr.neutral.copy())
    return out


def _mesh_text(m: MeshTable) -> list[str]:
    d = format_numbers(m.displacements)
    rows = [" ".join(d[i:i + 3]) for i in range(0, len(d), 3)]
    return ["      FaceDefMesh {", f"        faceSceneGraphNode USE {m.node}",
            f"        intervalBorders [ {' '.join(map(str, m.borders.tolist()))} ]",
            f"        coordIndex [ {' '.join(map(str, m.vertices.tolist()))} ]",
            "        displacements [", *(f"          {r}," for r in rows), "        ]", "      }"]


def _transform_text(tr: TransformTable) -> list[str]:
    value = (" ".join(format_numbers(tr.neutral[:3])) + " " + format_numbers(np.array([tr.rate]))[0] if tr.field == "rotation"
             else " ".join(format_numbers(tr.direction)))
    return ["      FaceDefTransform {", f"        faceSceneGraphNode USE {tr.node}",
            f"        fieldId {FIELD_IDS[tr.field]}", f"        {_DEF_FIELD[tr.field]} {value}", "      }"]


def dumps_fdt(adt: ADT, scene: Scene, feature_points: np.ndarray | None = None) -> str:
    """The VRML 97 FaceDefTables file text for ``adt`` on ``scene`` (validated first).

    feature_points : optional (84, 3) float64 FDP feature point positions in ascending label
                     order (``feature_points.fdp_table()`` order) for ``featurePointsCoord``.
    """

    validate(adt, scene)
    info = [line for line in dumps_adt(ADT(adt.fapu, [], adt.temporal)).splitlines()[1:] if line]
    graph = vrml97.dumps(_neutral_scene(adt, scene)).split("\n", 1)[1].strip("\n")
    out = [VRML_HEADER, "", PROTOS, f"DEF {INFO_NODE} WorldInfo {{",
           '  title "HeadForge animation definition tables"',
           "  info [", *(f"    {_string(s)}" for s in info), "  ]", "}", "", "FDP {"]
    if feature_points is not None:
        fp = np.asarray(feature_points, dtype=np.float64).reshape(-1, 3)
        out += ["  featurePointsCoord Coordinate { point [", *(f"    {' '.join(format_numbers(p))}," for p in fp), "  ] }"]
    out += ["  faceSceneGraph [", graph, "  ]", "  faceDefTables ["]
    for t in adt.tables:
        out += [f"    FaceDefTables {{ fapID {t.fap} highLevelSelect {t.select or 1}", "      faceDefMesh ["]
        for m in t.meshes:
            out += _mesh_text(m)
        out.append("      ]")
        out.append("      faceDefTransform [")
        for tr in t.transforms:
            out += _transform_text(tr)
        out += ["      ]", "    }"]
    out += ["  ]", "}", ""]
    return "\n".join(out)


def write_fdt(adt: ADT, scene: Scene, path: str | Path, feature_points: np.ndarray | None = None) -> None:
    """Write :func:`dumps_fdt` atomically to ``path``."""
    atomic_write_text(path, dumps_fdt(adt, scene, feature_points))


def read_fdt(path: str | Path) -> tuple[Scene, ADT]:
    """:func:`parse_fdt` of a file."""
    try:
        text = Path(path).read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise InputError(f"cannot read the FaceDefTables file: {e.strerror or e}", path=path) from None
    except UnicodeDecodeError as e:
        raise InputError(f"FaceDefTables file is not UTF-8 (byte {e.start})", path=path) from None
    return parse_fdt(text, path)


def parse_fdt(text: str, path=None) -> tuple[Scene, ADT]:
    """Read FaceDefTables text back: (the faceSceneGraph as a Scene, the ADT).

    InputError naming the line for anything that is not a file :func:`dumps_fdt` could have
    written (missing FAPU info string, unknown fieldId, dangling USE, bad counts ...).
    """
    return FDTReader(text.removeprefix("\ufeff"), path).run()
