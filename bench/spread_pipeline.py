"""The pipeline and synth tests' single-draw figures, their draw taken from a seed (issue 14's audit).

Cases of bench/threshold_spread.py (which documents them and how to run them); each takes a
seed and returns the figures its test bounds.  Seed 1 is the test's own draw.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from _test_modules import test_module as _test_module
from headmodel.formats import read_mesh
from headmodel.geometry import face_normals
from headmodel.makehuman.generic import load_generic
from helpers.evaluate_cases import FPS, MASK, small_head, write_model_dir
from helpers.speech_sentences import CORPUS
from pipeline.evaluate import evaluate
from pipeline.speech.espeak import VoiceOptions, synthesize
from synth.scan_output import write_scan
from synth.scanner import ScannerSettings, scan
from synth.stages import _vertex_colors
from synth.subject import make_subject
from synth.truth import head_arrays, read_truth, write_truth


def scan_metrics(seed: int) -> dict:
    """tests/pipeline/test_evaluate.py::test_scan_metrics [scan seed 3; seed s scans with s + 2]."""
    truth = small_head()
    V, F, labels = head_arrays(truth)
    s = ScannerSettings(angular_step_deg=1.0, vertical_step_mm=2.0, unit="cm", normals="none", outlier_fraction=0.01)
    res = scan(V, F, s, seed=seed + 2, labels=labels)
    with tempfile.TemporaryDirectory() as d:
        subject = Path(d) / "subject"
        write_scan(res, subject / "scan" / "neutral.ply")
        gt = write_truth(subject / "truth", truth, feature_points=FPS, face_mask=MASK, scan=res,
                         scan_file="scan/neutral.ply", settings=s, seed=seed + 2)
        good = evaluate(write_model_dir(Path(d), small_head(), scan_to_model=np.linalg.inv(res.pose)), gt)
        off = np.linalg.inv(res.pose)
        off[:3, 3] += [3.0, 0.0, 0.0]
        bad = evaluate(write_model_dir(Path(d), small_head(), "off", scan_to_model=off), gt)
    return {"scan->truth median": good["scan_to_truth_mm"]["median"], "scan->fit median": good["scan_to_fit_mm"]["median"],
            "inliers->fit max": good["scan_inliers_to_fit_mm"]["max"], "all->fit max": good["scan_to_fit_mm"]["max"],
            "3 mm off: median - good's": bad["scan_to_fit_mm"]["median"] - good["scan_to_fit_mm"]["median"]}


def scanner_normals(seed: int) -> dict:
    """tests/synth/test_scanner.py's estimated normals [scan seed 0; seed s scans with s - 1]."""
    t = _test_module("synth/test_scanner.py")
    V, F = t.HEAD
    res = scan(V, F, t._settings("cylindrical", normals="estimate", **t.STILL), seed=seed - 1)
    true_n = face_normals(V, F)[res.hit_triangle]
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", res.normals, true_n), -1, 1)))
    return {"normal error median deg": float(np.median(ang)),
            "facing the sensor": float((np.einsum("ij,ij->i", res.normals, res.sensor) <= 0).mean())}


def subject_colours(seed: int) -> dict:
    """tests/synth/test_subject.py's colours: the photo subject's scan [person 4; seed s is
    person s + 3] and the opened jaw's capture colours, posed against neutral [person 3; s + 2]."""
    t = _test_module("synth/test_subject.py")
    s = replace(t.SMALL, neutral="photos", keys=("open_jaw",), negative_keys=(), capture_scanner=None, landmarks=False)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        path, _ = make_subject(Path(d) / "p", "p", seed + 3, s)
        out["scan red median"] = float(np.median(read_mesh(path / "scan/neutral.ply").colors[:, 0]))
        a, _ = make_subject(Path(d) / "a", "s", seed + 2, t.SMALL)
        truth = read_truth(a / "truth")
        caps = json.loads((a / "truth/captures.json").read_text())["captures"]
        z = np.load(a / "truth/expressions.npz")
        c = next(c for c in caps if c["key"] == "open_jaw" and c["value"] == 1080.0)
        cap = read_mesh(a / c["scan"])
    pose = np.asarray(c["scan_model_to_scan"])
    X = (cap.points - pose[:3, 3]) @ np.linalg.inv(pose[:3, :3]).T
    first = 0
    for shape, _ in truth.scene.shapes():
        if shape.geometry is truth.scene.node("Face"):
            break
        first += shape.geometry.n_points
    V0 = truth.scene.world_points("Face")
    C = _vertex_colors(truth.scene, load_generic().base_dir)[first:first + len(V0)]
    D = np.zeros_like(V0)
    D[z["open_jaw/Face/vertices"]] = z["open_jaw/Face/displacement"][c["amplitude_index"]]
    d1, j1 = cKDTree(V0 + D).query(X)
    _, j0 = cKDTree(V0).query(X)
    moved = (d1 < 1.5) & (np.linalg.norm(D[j1], axis=1) > 5.0)
    posed = np.linalg.norm(cap.colors[moved] - C[j1[moved]], axis=1)
    neutral = np.linalg.norm(cap.colors[moved] - C[j0[moved]], axis=1)
    out["moved points"] = float(moved.sum())
    out["posed / neutral, median"] = float(np.median(posed) / np.median(neutral))
    out["posed / neutral, mean"] = float(np.mean(posed) / np.mean(neutral))
    return out


def speech_marks(seed: int) -> dict:
    """test_speech_timing's mark [``one two <mark/> three``; seed s > 1 is the corpus sentence
    s - 1 (CORPUS[s - 2]), a mark before each of its words but the first]."""
    if seed == 1:
        lang, words = "en", ["one", "two", "three"]
        at = [2]
    else:
        lang, text = CORPUS[seed - 2]
        words = text.split()
        at = range(1, len(words))
    off, paused = [], []
    for k in at:
        ssml = "<speak>" + " ".join(words[:k]) + ' <mark name="m"/> ' + " ".join(words[k:]) + "</speak>"
        sp = synthesize(ssml, ssml=True, options=VoiceOptions(lang))
        # the word after the mark by its place in the text: espeak may split or join words
        start = next(t for pos, t in sp.words if pos - 1 > ssml.index("<mark"))
        off.append(abs(sp.marks["m"] - start))
        # espeak's pause before a word (a vowel onset after a consonant) starts at the mark
        paused.append(any(p.symbol == "" and abs(p.start_s - sp.marks["m"]) < 1e-3 for p in sp.phonemes))
    off, paused = np.array(off), np.array(paused)
    return {"mark vs its word, max s": float(off.max()), "marks": float(len(off)),
            "marks > 0.03 s off": float((off > 0.03).sum()), "of them at a pause": float((paused & (off > 0.03)).sum()),
            "max s, marks at no pause": float(off[~paused].max()) if (~paused).any() else np.nan}
