"""One synthetic subject directory: identity, neutral scan, gridded photos, captures, truth.

Layout (DESIGN.md's subject directory plus ``truth/``, which the pipeline never reads):

    NAME/subject.toml                 manifest (neutral = the scan, or the photos with --no-scan)
    NAME/scan/neutral.ply             range scan in a random unit, random pose (scanner.py)
    NAME/scan/landmarks.json          optional: true feature points in scan coordinates
    NAME/photos/front.<png|jpg>, side.<png|jpg>, cameras.json (intrinsics only)
    NAME/captures/<key>_<value>.obj|.wrl|_scan.ply   (captures.py)
    NAME/truth/                       TRUTH.md: neutral.wrl, feature_points.json, scan_pose.json,
                                      scan_truth.npz, and from here: subject.json (seed,
                                      settings, identity, FAPU), cameras.json (K, R, t, board
                                      pose), grid.npz (painted edges and nodes), captures.json,
                                      expressions.npz

Random streams are split per stage from the seed (numpy SeedSequence.spawn), so the same seed
gives the same person whatever stages are switched on, and the same bytes for the same
settings.  Everything is written into ``NAME.tmp`` and renamed to ``NAME`` at the end.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth import stages
from synth.files import GENERATOR_VERSION
from synth.photos import PhotoSettings
from synth.scanner import ScannerSettings
from headmodel.makehuman.generic import load_generic

__all__ = ["SynthSettings", "make_subject", "DEFAULT_KEYS", "GENERATOR_VERSION"]

DEFAULT_KEYS = ("open_jaw", "lower_t_midlip", "raise_b_midlip", "stretch_l_cornerlip", "stretch_r_cornerlip",
                "raise_l_cornerlip", "raise_r_cornerlip", "close_t_l_eyelid", "close_t_r_eyelid", "yaw_l_eyeball",
                "pitch_l_eyeball", "raise_l_i_eyebrow", "raise_r_i_eyebrow", "lift_l_cheek", "lift_r_cheek",
                "expression:joy", "viseme:aa")
# bidirectional FAPs captured on the negative side too (a different unit moves them there)
NEGATIVE_KEYS = ("lower_t_midlip", "raise_b_midlip", "raise_l_i_eyebrow", "raise_r_i_eyebrow", "yaw_l_eyeball")


@dataclass(frozen=True)
class SynthSettings:
    scanner: ScannerSettings = field(default_factory=ScannerSettings)
    capture_scanner: ScannerSettings | None = field(
        default_factory=lambda: ScannerSettings(kind="structured_light", image_size=(256, 256), max_pose_deg=8.0,
                                                normals="none"))
    """Scanner for capture scans; None writes no capture scans."""
    photos: PhotoSettings | None = field(default_factory=PhotoSettings)
    """None: no photos."""
    photo_format: str = "png"
    jpeg_quality: int = 90
    neutral: str = "scan"
    """What subject.toml names as the neutral: 'scan' or 'photos'."""
    amplitudes: tuple[float, ...] = (0.33, 0.67, 1.0)
    """Capture amplitudes as fractions of each parameter's capture range."""
    keys: tuple[str, ...] = DEFAULT_KEYS
    negative_keys: tuple[str, ...] = NEGATIVE_KEYS
    negative_amplitudes: tuple[float, ...] = (1.0,)
    """Capture amplitudes on the negative side (a single linear unit moves it: one suffices)."""
    dense: int = 12
    """Dense truth amplitudes per side of a parameter's range."""
    capture_files: str = "export"
    """Which capture file subject.toml lists: 'export' (.obj) or 'scan' (_scan.ply)."""
    landmarks: bool = False
    export_digits: int | None = None
    """Significant digits of the capture exports (None: exact floats, as the truth)."""
    export_formats: tuple[str, ...] = ("obj", "wrl")


def make_subject(out_dir, name: str, seed: int, settings: SynthSettings | None = None, generic=None,
                 on_stage=None) -> tuple[Path, dict]:
    """Write the subject ``out_dir/name``; returns its path and {stage: seconds}.

    generic  : headmodel.makehuman.generic.Generic (default: the project's generic head)
    on_stage : called with each stage name as it starts (progress display)
    """

    s = settings or SynthSettings()
    g = generic or load_generic()
    out_dir = Path(out_dir)
    final, tmp = out_dir / name, out_dir / f"{name}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    times: dict[str, float] = {}
    try:
        _build(tmp, name, seed, s, g, times, on_stage or (lambda stage: None))
        if final.exists():
            old = out_dir / f"{name}.old"
            shutil.rmtree(old, ignore_errors=True)
            final.rename(old)
            tmp.rename(final)
            shutil.rmtree(old)
        else:
            tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final, times


def _build(root: Path, name: str, seed: int, s: SynthSettings, g, times: dict, stage) -> None:
    rngs = [np.random.default_rng(x) for x in np.random.SeedSequence(seed).spawn(5)]
    clock = [time.perf_counter()]

    def tick(label: str) -> None:
        now = time.perf_counter()
        times[label] = now - clock[0]
        clock[0] = now

    stage("identity")
    truth_scene, info = stages.identity(rngs[0], g)
    model = stages.expressions(truth_scene, g, info, s.keys)
    tick("identity")
    stage("scan")
    colors = stages._vertex_colors(truth_scene, g.base_dir)    # the neutral's, posed with every capture
    scan_res = stages.neutral_scan(root, rngs[1], truth_scene, g, s, colors)
    tick("scan")
    photos = None
    if s.photos is not None:
        stage("photos")
        photos = stages.photos(root, rngs[2], truth_scene, g, s)
        tick("photos")
    stage("captures")
    captures = stages.captures(root, rngs[3], model, g, s, scan_res.unit, colors)
    tick("captures")
    stage("truth")
    stages.truth(root, truth_scene, g, info, model, scan_res, photos, captures, seed, s)
    stages.manifest(root, name, s, scan_res.unit, photos, captures)
    tick("truth")
