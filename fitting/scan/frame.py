"""A loaded scan brought upright and cut to the head, before the profile stage sees it.

``upright_scan`` composes ``fitting.scan.orientation`` (frame and size, from given landmarks
when there are four or more, else from the hypothesis search), ``fitting.scan.units`` (the
unit, "auto" or checked) and the head cut (neck, shoulders, floor and floaters away).  The
result is a ScanCloud in mm, y up, the face along +z, where the generic head sits scaled by
the head's size, and ``pre`` (4, 4): loaded scan points -> that frame, which the fit folds
into its ``scan_to_model``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from headmodel.errors import InputError
from fitting.rigid import transform_points
from fitting.scan.cleaning import clean_scan, working_cloud
from fitting.scan.clutter import clutter_mask
from fitting.scan.coarse_head_fit import head_template
from fitting.scan.densify import densify_mesh
from fitting.scan.features import profile_features
from fitting.scan.orientation import head_region, orient_scan, orientation_from_landmarks
from headmodel.feature_points import feature_point_positions

__all__ = ["UprightScan", "generic_template", "upright_scan", "face_evidence", "MIN_ORIENTATION_SCORE",
           "AMBIGUOUS_MARGIN"]

# below this score the search found no face (corpus: real faces 0.35-0.75, wrong frames
# and non-faces < 0.2; docs/scan_conventions.md)
MIN_ORIENTATION_SCORE = 0.15
# a winner by less than this over a frame far from it is checked by the face's evidence
AMBIGUOUS_MARGIN = 0.1


@dataclass
class UprightScan:
    """scan: ScanCloud (mm, upright, head only); pre (4, 4): loaded points -> scan's frame;
    orientation: fitting.scan.orientation.Orientation; head_kept: share of points kept by
    the head cut; landmarks_mm: given landmarks in the upright frame (label -> (3,));
    all_points (N, 3): every loaded point in the upright frame, kept (N,) bool: the head cut;
    head_size: the head's size over the generic's; template: the HeadTemplate used."""

    scan: object
    pre: np.ndarray
    orientation: object
    head_kept: float
    landmarks_mm: dict
    all_points: np.ndarray
    kept: np.ndarray
    head_size: float
    template: object


def generic_template(scene, feature_points: dict, skin: str = "Face", face_mask=None):
    """fitting.scan.orientation.HeadTemplate of the generic head's skin."""

    V = scene.world_points(skin)
    F = scene.node(skin).triangles()
    pos = feature_point_positions(scene, feature_points)
    nose = pos.get("9.3", V[np.argmax(V[:, 2])])
    chin_y = float(pos["2.1"][1]) if "2.1" in pos else float(V[:, 1].min())
    if face_mask is None or len(face_mask) != len(V):
        face_mask = _face_region(V, nose)
    return head_template(V, F, face_mask, nose, chin_y)


def _face_region(V, nose):
    try:
        from headmodel.generic import generic_regions

        face = generic_regions()["face"]
        if len(face) == len(V):
            return face
    except (ImportError, KeyError, OSError, ValueError):
        pass
    return V[:, 2] > nose[2] - 75.0


def upright_scan(scan, scene, feature_points: dict, landmarks: dict | None = None, *,
                 skin: str = "Face", template=None) -> UprightScan:
    """Orient, size and cut a loaded ScanCloud (``scan.units`` "auto" or the declared unit,
    points already multiplied by ``scan.unit_mm``); landmarks: label -> (3,) in file units."""

    units = getattr(scan, "units", "mm")
    tpl = template if template is not None else generic_template(scene, feature_points, skin)
    lm = {k: np.asarray(v, float) * scan.unit_mm for k, v in (landmarks or {}).items()}
    orient = None
    if len(lm) >= 4:
        gpos = feature_point_positions(scene, {k: v for k, v in feature_points.items() if k in lm})
        orient = orientation_from_landmarks(gpos, lm, units=units, loaded_unit_mm=scan.unit_mm)
    if orient is None:
        # a coarse mesh's vertices are too sparse for the face score: sample its triangles
        ext = float(np.max(np.ptp(scan.points, axis=0)))
        dense = densify_mesh(scan, ext / 250.0)
        # a floor, a wall or floaters would spread the search over more than the subject
        subject = clutter_mask(dense.points)
        normals = None if dense.normals is None else dense.normals[subject]
        try:
            orient = orient_scan(dense.points[subject], normals, tpl, units=units, loaded_unit_mm=scan.unit_mm)
        except ValueError as e:
            raise InputError(f"cannot find a head in the scan ({e})") from None
        if orient.score < MIN_ORIENTATION_SCORE:
            raise InputError(f"no face found in the scan in any orientation (best frame {orient.frame}: "
                             f"{orient.score:.0%} of the generic face lands on it, need "
                             f"{MIN_ORIENTATION_SCORE:.0%}): is it a head scan?")
    up = _apply(scan, orient, tpl, lm)
    if orient.source == "search" and orient.alternatives and orient.margin < AMBIGUOUS_MARGIN:
        # frames that fit the generic about as well: the face's own evidence decides
        best, best_total = up, orient.score + face_evidence(up.scan)
        orient.details["face_evidence"] = round(best_total - orient.score, 3)
        for alt_o in orient.alternatives:
            try:
                alt = _apply(scan, alt_o, tpl, lm)
            except InputError:
                continue
            total = alt_o.score + face_evidence(alt.scan)
            alt_o.details["face_evidence"] = round(total - alt_o.score, 3)
            if total > best_total:
                best, best_total = alt, total
        if best is not up:
            best.orientation.details["chosen_over"] = orient.frame
            best.orientation.runner_up = orient.score
        up = best
    return up


def face_evidence(scan) -> float:
    """Face evidence in [0, ~1.2] of an upright ScanCloud (mm, facing +z): its mirror
    symmetry share plus a fifth of the profile's nose-tip confidence (no reference: the
    adult anthropometric windows); 0 when no profile is found."""

    work = working_cloud(densify_mesh(clean_scan(scan, outliers_and_normals=False), 2.0), 2.0)
    try:
        prof = profile_features(work.points, work.normals)
    except ValueError:
        return 0.0
    nose = prof.features.get("nose_tip", (None, 0.0))[1]
    return float(prof.symmetry) + 0.2 * float(nose)


def _apply(scan, orient, tpl, lm) -> UprightScan:
    """The scan in the orientation's upright frame, cut to the head."""

    pre = orient.to_upright
    Q = transform_points(pre, scan.points)
    size = orient.head_scale * float(np.cbrt(np.linalg.det(pre[:3, :3])))  # head / generic
    keep = head_region(Q, tpl, size)
    if keep.sum() < 100:
        raise InputError(f"the head cut leaves only {int(keep.sum())} points of the scan")
    R = pre[:3, :3] / np.cbrt(np.linalg.det(pre[:3, :3]))
    N = None if scan.normals is None else scan.normals @ R.T
    out = _subset(replace(scan, points=Q, normals=N, unit_mm=orient.unit_mm, boundary=None), keep)
    lm_up = {k: transform_points(pre, v[None])[0] for k, v in lm.items()}
    return UprightScan(out, pre, orient, float(keep.mean()), lm_up, Q, keep, float(size), tpl)


def _subset(scan, keep: np.ndarray):
    """The ScanCloud's points where keep (N,) bool; triangles with a dropped corner go."""
    new = np.cumsum(keep) - 1
    F = scan.faces
    if F is not None:
        F = new[F[np.all(keep[F], axis=1)]]
    pick = (lambda X: None if X is None else X[keep])
    return replace(scan, points=scan.points[keep], normals=pick(scan.normals), colors=pick(scan.colors),
                   faces=F, boundary=pick(scan.boundary))
