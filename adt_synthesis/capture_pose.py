"""The rigid pose of a capture scan on the neutral's still regions (forehead, nose bridge,
ears, skull), from the session's pose and from the profile features, the better kept."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fitting.rigid import icp, transform_points
from fitting.scan.profile_align import profile_pose
from fitting.scan.profile_points import generic_profile_positions
from headmodel.geometry import vertex_normals

__all__ = ["still_region_pose", "FACE_ON_SCAN"]

# the profile-feature start (0.4-1.0 s a capture) is tried only when the session's pose
# leaves less of the face than this on the scan.  Measured on 98 registrations (hinge and
# lip-corner seeds 0-2, ICT seeds 0-1, synth seed 3's 58; docs/capture_registration.md, "Time
# per capture"): where the session's pose was right it left 0.59-0.93 of the face on the scan
# and the profile start came within 0.07 mm of it; where it was 20-150 mm off it left
# 0.00-0.19 (the profile start 0.58-0.75).  The bound sits in that gap
FACE_ON_SCAN = 0.4


def still_region_pose(V0, F, rigid_mask, work, guess, neutral, feature_points, face):
    """(4, 4) model -> scan and its inlier RMSE (mm): robust ICP on the still regions from
    each starting pose; the one that leaves the most still vertices on the scan wins, among
    those that leave at least half as much of the face on it as the best (:func:`_on_scan`).

    V0 (n, 3) world skin; F (m, 3); rigid_mask, face (n,) bool; work: the working ScanCloud;
    guess (4, 4) model -> scan; neutral: the Scene; feature_points: label -> FeaturePoint or
    None (a profile-feature start besides the guess, tried only when the guess's pose leaves
    under FACE_ON_SCAN of the face on the scan)
    """
    tree = cKDTree(work.points)

    def from_start(init):
        M, _ = icp(V0[rigid_mask], work.points, work.normals, init=init, max_dist=10.0)
        M, rmse = icp(V0[rigid_mask], work.points, work.normals, init=M, max_dist=3.0)
        return _on_scan(M, V0, F, rigid_mask, tree), _on_scan(M, V0, F, face, tree, work.normals), M, rmse

    found = [from_start(guess)]
    if feature_points and found[0][1] < FACE_ON_SCAN:
        p = profile_pose(V0, F, generic_profile_positions(neutral, feature_points), work.points, work.normals)
        if p is not None:
            found.append(from_start(p))
    # the still regions alone can be fooled: a frontal capture that sees no ears let an ICP
    # from a start 70 mm off put the ears on the cheeks (synth seed 3, lower_t_midlip -300:
    # 22 % of the still vertices on the scan and none of the face, against 17 % and 70 %
    # for the right pose); the face, expression and all, tells such a pose at once
    top_face = max(f[1] for f in found)
    best = max((f for f in found if f[1] >= 0.5 * top_face), key=lambda f: f[0])
    return best[2], best[3]


def _on_scan(M, V0, F, mask, tree, scan_normals=None, max_mm: float = 1.5, min_cos: float = 0.5) -> float:
    """Share of the masked vertices of V0 (n, 3), F (m, 3) moved by M (4, 4) with a scan
    point within max_mm (whose normal agrees with theirs, given the scan's normals (S, 3))."""
    Y = transform_points(M, V0)
    d, j = tree.query(Y[mask])
    near = d < max_mm
    if scan_normals is not None:
        near &= np.einsum("ij,ij->i", vertex_normals(Y, F)[mask], scan_normals[j]) > min_cos
    return float(np.mean(near))
