"""The names the FaceDefTables export and its reader share: fieldId numbers, the info node, the VRML header."""

__all__ = ["FIELD_IDS", "FIELD_NAMES", "INFO_NODE", "VRML_HEADER"]

FIELD_IDS = {"rotation": 1, "scale": 2, "translation": 3}
FIELD_NAMES = {v: k for k, v in FIELD_IDS.items()}
INFO_NODE = "HeadForgeADT"
VRML_HEADER = "#VRML V2.0 utf8"
