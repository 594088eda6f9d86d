"""A capture scan the registration could not align is left out of the synthesis, and said so."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from adt_synthesis import personalize
from adt_synthesis.registration import Registered
from headmodel import adt as adt_mod
from headmodel.generic import generic_dir, load_generic_head
from subject.manifest import Capture


def test_misaligned_scan_capture_is_left_out_and_reported(monkeypatch):
    scene, fps = load_generic_head()
    generic = adt_mod.read(generic_dir() / "generic_head.adt")
    fit = SimpleNamespace(scene=scene, fapu=dict(generic.fapu), scan_to_model=np.eye(4), feature_points=fps,
                          vertex_colors=None)
    caps = (Capture(Path("/x/open_jaw_512_scan.ply"), "fap", 3, "open_jaw", 512.0),
            Capture(Path("/x/raise_l_i_eyebrow_100_scan.ply"), "fap", 31, "raise_l_i_eyebrow", 100.0))
    subject = SimpleNamespace(units="mm", captures=caps, neutral_export=None, neutral_scan=None, temporal=None,
                              marks=False)
    face = scene.node("Face").points

    def fake_register(capture, c, fit, unit, reference, rigid, prior=None, texture=None, *, marks=None):
        moved = face.copy()
        moved[:50] += [0.0, 2.0, 0.0]                 # some motion, so a table would be made
        median = 14.9 if c.name == "open_jaw" else 0.2
        return Registered({"Face": moved}, {"scan_to_fit_mm": {"median": median}, "registration": "normal"}), "scan"

    monkeypatch.setattr(personalize, "_register", fake_register)
    read = {str(c.file): ("scan", None) for c in caps}     # the files are never opened
    adt, metrics = personalize.personalized_adt(subject, fit, log=lambda *_: None, read=read)
    assert metrics["captures_left_out"] == ["open_jaw_512_scan.ply"]
    assert "not aligned" in metrics["captures"]["open_jaw_512_scan.ply"]["left_out"]
    assert "left_out" not in metrics["captures"]["raise_l_i_eyebrow_100_scan.ply"]
    own = metrics["tables_from_captures"]
    assert any(t.startswith("31:") for t in own) and not any(t.startswith("3:") for t in own)
    assert any(t.startswith("3:") for t in metrics["tables_from_generic"])   # open_jaw: the generic table


def test_misaligned_threshold():
    ok = Registered({}, {"scan_to_fit_mm": {"median": personalize.MAX_SCAN_TO_FIT_MM}})
    off = Registered({}, {"scan_to_fit_mm": {"median": 2.5}})
    assert personalize._misaligned(ok) is None
    assert "2.5 mm" in personalize._misaligned(off)
    assert personalize._misaligned(Registered({}, {})) is None
