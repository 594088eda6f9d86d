"""fitting.scan.mouth: the lips' meeting line read on the unsmoothed profile."""

import numpy as np
import pytest

from fitting.scan.cleaning import ScanCloud
from fitting.scan.features import profile_features
from fitting.scan.fit_scan import fit_neutral_to_scan
from fitting.scan.mouth import SlitOptions, mouth_slit
from headmodel.generic import generic_regions, load_generic_head
from helpers.corpora import corpus_file
from helpers.ict_family import ICT_FILE, ict_identity, load_ict, random_open_jaw
from _synthetic_scan import range_scan  # noqa: E402  (bench/, put on the path by helpers.ict_family)

MOUTH_Y = -35.5


def _bump(x, y, cy, sx, sy, h, cx=0.0):
    return h * np.exp(-((x - cx) ** 2 / (2 * sx ** 2) + (y - cy) ** 2 / (2 * sy ** 2)))


def _face(notch_mm, *, gap_mm=0.0, step=0.7, seed=0):
    """Front of a face-like surface (mm, y up, facing +z): nose, two lips, chin; a crease
    ``notch_mm`` deep where the lips meet and, with ``gap_mm``, no points over that height
    (a scanner's slit).  returns points (N, 3), outward normals (N, 3)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(-70, 70, step), np.arange(-100, 60, step))
    x = x.ravel() + rng.uniform(-0.2, 0.2, x.size)
    y = y.ravel() + rng.uniform(-0.2, 0.2, y.size)

    def z(x, y):
        q = np.clip(1 - (x / 78.0) ** 2 - (y / 115.0) ** 2, 0.01, None)
        h = 95.0 * np.sqrt(q) + _bump(x, y, 5, 8, 13, 20) + _bump(x, y, -2, 5, 5, 4)
        h += _bump(x, y, -30, 14, 3.5, 5) + _bump(x, y, -41, 13, 3.5, 5) + _bump(x, y, -66, 16, 8, 6)
        return h - _bump(x, y, MOUTH_Y, 12, 0.8, notch_mm)

    P = np.c_[x, y, z(x, y)]
    e = 0.02
    N = np.c_[-(z(x + e, y) - P[:, 2]) / e, -(z(x, y + e) - P[:, 2]) / e, np.ones(len(x))]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    keep = (N[:, 2] > 0.25) & (np.abs(P[:, 1] - MOUTH_Y) >= gap_mm / 2)
    return P[keep], N[keep]


def _found(P, N):
    return mouth_slit(P, N, profile_features(P, N))


@pytest.mark.parametrize("seed", range(4))
def test_a_crease_between_the_lips_is_the_mouth(seed):
    P, N = _face(3.0, seed=seed)
    pos, conf = _found(P, N)
    assert abs(pos[1] - MOUTH_Y) < 1.0 and conf > 0.5


@pytest.mark.parametrize("seed", range(4))
def test_a_row_of_missing_points_between_the_lips_is_the_mouth(seed):
    P, N = _face(0.0, gap_mm=1.6, seed=seed)
    pos, conf = _found(P, N)
    assert abs(pos[1] - MOUTH_Y) < 1.0 and conf == 1.0


def test_lips_meeting_without_a_crease_give_nothing():
    P, N = _face(0.0)
    assert _found(P, N) is None


def test_a_hole_longer_than_a_slit_is_no_mouth():
    # an open mouth or a hole in the scan: not a closed mouth's line to hold the fit to
    P, N = _face(0.0, gap_mm=SlitOptions().max_run + 4.0)
    assert _found(P, N) is None


def test_points_and_normals_must_agree():
    P, N = _face(3.0)
    with pytest.raises(ValueError, match="do not agree"):
        mouth_slit(P, N[:-1], profile_features(P, N))


@pytest.mark.parametrize("seed", [1, 12, 13, 16])
def test_real_faces_that_folded_the_mouth_fit_with_the_lips_in_order(seed):
    # ICT-FaceKit identities whose neutral fit folded the lower lip over the upper by 3.4-4.4 mm
    # before the slit was read; with it 0.3-0.6 mm on these four (the closed lips' two copies
    # side by side, 0.0-0.7 mm on all 19 fitted: docs/capture_registration.md, "The mouth from
    # the lips' slit").  Bound: 1.5 mm, under half the smallest fold seen
    ict = load_ict(corpus_file(*ICT_FILE))      # skips, saying where it looked, without the corpus
    rng = np.random.default_rng([seed, 1717])   # helpers.ict_family.ict_transfer_case's draw
    motion = random_open_jaw(rng)
    head = ict_identity(ict, rng, names=sorted({t[0] for t in motion.terms}))
    P, N, _, _ = range_scan(head.V, head.F, n_points=120_000, noise_mm=0.0, pose_deg=(0.0, 0.0, 0.0), seed=seed)
    generic, fps = load_generic_head()
    fit = fit_neutral_to_scan(generic, fps, ScanCloud(P, N), face_mask=generic_regions()["face"])
    V = fit.scene.world_points("Face")
    assert V[fps["2.3"].vertex, 1] - V[fps["2.2"].vertex, 1] < 1.5
    assert fit.metrics["feature_points_used"]["2.2"]["confidence"] >= 0.5
