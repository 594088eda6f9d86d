"""ARKit: the 52 blend shapes as FAP combinations (morph targets in glTF and USD) and Live
Link Face CSV takes played through a model's ADT."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from headmodel import adt as adt_mod
from headmodel.adt_eval import compile_adt
from headmodel.arkit import ARKIT_FAPS, ARKIT_NAMES, arkit_fap_matrix, arkit_to_faps
from headmodel.errors import InputError
from headmodel.fap_values import FAPValues
from headmodel.formats import arkit_csv, gltf_read, vrml97
from headmodel.generic import generic_dir

MODEL = generic_dir()
ADT_PATH = MODEL / "generic_head.adt"
needs_adt = pytest.mark.skipif(not ADT_PATH.exists(), reason="generic_head.adt is built by `make setup`")


def _take_text(n=30, jaw=None, with_head=True):
    jaw = np.linspace(0, 1, n) if jaw is None else jaw
    head = ["HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw"] if with_head else []
    header = ["Timecode", "BlendShapeCount"] + [k[0].upper() + k[1:] for k in ARKIT_NAMES] + head
    lines = [",".join(header)]
    for i in range(n):
        w = np.zeros(52)
        w[ARKIT_NAMES.index("jawOpen")] = jaw[i]
        w[ARKIT_NAMES.index("eyeBlinkRight")] = 0.5
        extra = ["0.1", "-0.05", "0", "0.3"] if with_head else []
        lines.append(",".join([f"10:00:00:{i % 60:02d}.000", "61"] + [f"{x:g}" for x in w] + extra))
    return "\n".join(lines) + "\n"


def test_the_52_names_and_their_faps():
    assert len(ARKIT_NAMES) == len(set(ARKIT_NAMES)) == 52
    m = arkit_fap_matrix()
    assert m.shape == (52, 68) and np.all(np.any(m != 0, axis=1))
    assert np.all(m[:, :2] == 0)                            # no viseme / expression columns
    # left and right shapes mirror: same FAP amounts on the mirrored FAP
    assert ARKIT_FAPS["eyeBlinkLeft"] == {19: 1080, 21: 150} and ARKIT_FAPS["eyeBlinkRight"] == {20: 1080, 22: 150}
    w = np.zeros((1, 52))
    w[0, ARKIT_NAMES.index("jawOpen")] = 0.5
    w[0, ARKIT_NAMES.index("tongueOut")] = 1.0
    assert arkit_to_faps(w)[0, 2] == pytest.approx(0.5 * 1080 + 300)


def test_live_link_csv_reads_weights_head_and_rate(tmp_path):
    p = tmp_path / "take.csv"
    p.write_text(_take_text(n=60))
    take = arkit_csv.read(p)
    assert take.fps == 60 and take.weights.shape == (60, 52)
    assert take.weights[-1, ARKIT_NAMES.index("jawOpen")] == pytest.approx(1.0)
    stream = arkit_csv.take_stream(take)
    assert stream.values[-1, 2] == pytest.approx(1080) and stream.values[0, 48] == pytest.approx(0.1e5)
    assert stream.values[0, 19] == pytest.approx(540)          # eyeBlinkRight 0.5 -> close_t_r_eyelid
    assert arkit_csv.read(p, fps=30).fps == 30


@pytest.mark.parametrize("text, what", [
    ("", "empty"),
    ("Timecode,EyeBlinkLeft\n00:00:00:00.0,0.5\n", "ARKit columns missing"),
    ("__TAKE__", "numeric"),
])
def test_bad_takes_name_the_problem(tmp_path, text, what):
    p = tmp_path / "bad.csv"
    p.write_text(_take_text(n=3).replace(",0.5,", ",half,", 1) if text == "__TAKE__" else text)
    with pytest.raises(InputError, match=what):
        arkit_csv.read(p)


@needs_adt
def test_arkit_targets_in_the_glb_equal_the_fap_combinations(tmp_path):
    out = tmp_path / "ark.glb"
    p = subprocess.run([sys.executable, "-m", "pipeline", "export", str(MODEL), "--arkit", "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    scene, adt = vrml97.read(MODEL / "generic_head.wrl"), adt_mod.read(ADT_PATH)
    compiled = compile_adt(adt, scene, dtype=np.float64)
    g = gltf_read.read(out)
    face = g.meshes["Face"]
    n_adt = len(face.records)
    assert face.names[n_adt:] == list(ARKIT_NAMES)
    for name in ("jawOpen", "eyeBlinkLeft", "mouthSmileRight", "browInnerUp"):
        k = n_adt + ARKIT_NAMES.index(name)
        moved = face.ifs.points + face.targets[k]
        row = arkit_fap_matrix()[ARKIT_NAMES.index(name)]
        want = compiled.deform(FAPValues(low=row))["Face"]
        assert np.abs(moved - want).max() < 1e-3, name
        assert np.abs(face.targets[k]).max() > 0.5            # each shape visibly moves the face


@needs_adt
def test_animate_plays_a_live_link_take(tmp_path):
    p = tmp_path / "take.csv"
    p.write_text(_take_text(n=4, jaw=np.array([0.0, 0.3, 0.7, 1.0])))
    out = tmp_path / "frames"
    r = subprocess.run([sys.executable, "-m", "pipeline", "animate", str(MODEL), "--arkit-csv", str(p),
                        "-o", str(out) + "/", "--size", "64", "--backend", "numpy"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    frames = sorted(out.glob("*.png"))
    assert len(frames) == 4
    from PIL import Image
    a, b = (np.asarray(Image.open(f)).astype(int) for f in (frames[0], frames[-1]))
    assert np.abs(a - b).max() > 50                          # the jaw opened


def test_the_mapping_doc_is_the_code_table():
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[3] / "docs" / "arkit_mapping.md").read_text()
    rows = {line.split("|")[1].strip(): line.split("|")[2].strip() for line in doc.splitlines()
            if line.startswith("| ") and not line.startswith("| ARKit") and not line.startswith("| ---")}
    assert set(rows) == set(ARKIT_NAMES)
    for name, faps in ARKIT_FAPS.items():
        for fap, amp in faps.items():
            assert f"({fap}) {amp:+g}" in rows[name], name
