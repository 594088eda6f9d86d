"""The labels' cover counted on the labelable face only (fitting.photo.evidence.face_cover)."""

import numpy as np

from fitting.photo.evidence import face_cover
from headmodel.camera import Camera


def _plane(n: int = 11, size: float = 100.0):
    """A square (n x n vertices, side size mm) in z = 0 facing +z, and its triangles."""
    t = np.linspace(-size / 2, size / 2, n)
    X, Y = np.meshgrid(t, t)
    V = np.c_[X.ravel(), Y.ravel(), np.zeros(n * n)]
    k = np.arange(n * n).reshape(n, n)
    a, b, c, d = k[:-1, :-1].ravel(), k[:-1, 1:].ravel(), k[1:, :-1].ravel(), k[1:, 1:].ravel()
    F = np.r_[np.c_[a, b, c], np.c_[b, d, c]].astype(np.int64)
    return V, F


def test_junctions_off_the_labelable_face_do_not_count_against_the_labels():
    """Hair and a collar: junctions off the face are left out of the denominator, and so are
    those on a part that may not be labelled (the ears) or that faces away."""
    V, F = _plane()
    cam = Camera.look_at([0.0, 0.0, 600.0], [0.0, 0.0, 0.0], (0.0, -1.0, 0.0), (400, 400), 30.0)
    on, _ = cam.project(np.array([[-30.0, -30, 0], [0.0, 10, 0], [25.0, 20, 0], [-10.0, 35, 0]]))
    off, _ = cam.project(np.array([[0.0, 90, 0], [90.0, 0, 0]]))        # beyond the square
    J = np.vstack([on, off])
    labels = np.array([3, 7, -1, 12, -1, -1])
    got = face_cover({"front": cam}, {"front": J}, {"front": labels}, V, F, (V, F), np.ones(len(V), bool))
    assert got["front"] == {"share": 0.75, "junctions": 4}
    # the left half may not be labelled: its junctions no longer count
    allowed = V[:, 0] > 5.0
    got = face_cover({"front": cam}, {"front": J}, {"front": labels}, V, F, (V, F), allowed)
    assert got["front"]["junctions"] == 1 and got["front"]["share"] == 0.0
    # seen from behind, nothing of the face counts
    back = Camera.look_at([0.0, 0.0, -600.0], [0.0, 0.0, 0.0], (0.0, -1.0, 0.0), (400, 400), 30.0)
    got = face_cover({"back": back}, {"back": J}, {"back": labels}, V, F, (V, F), np.ones(len(V), bool))
    assert got["back"] == {"share": 0.0, "junctions": 0}
