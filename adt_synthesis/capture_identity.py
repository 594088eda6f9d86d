"""Is a capture of the same person as the neutral?  Compared on what expressions leave still.

A capture swapped with another subject's, the same person with another haircut, or a broken
scan is otherwise taken for motion: every difference from the neutral becomes a
displacement of the parameter's table (the sweep's swapped open_jaw moved Face, hair and
eyes a median 30 mm).  Expressions do not move the skull, the forehead, the nose bridge and
the ears (the generic head's ``rigid``, ``scalp`` and ``ears`` regions) nor the hair, so
after a rigid alignment on those parts the capture must coincide with the neutral there.

- A same-topology export is compared vertex to vertex with the neutral it was made from
  (rigid alignment by Kabsch on the still vertices of Face and Hair).
- A scan: the registration's rigid step (robust ICP of the neutral's still regions to the
  scan) records its inlier RMSE, but it does not tell people apart (measured on two
  synthetic subjects: the same person's captures 0.73-0.79 mm and its own neutral scan
  1.40 mm, another person's 0.0-1.18 mm), so scans are recorded, not judged, until a
  measure that separates them exists (docs/reliability.md).  A scan far off the registered
  face is still left out by :func:`adt_synthesis.personalize` (``MAX_SCAN_TO_FIT_MM``).

A capture over the limit is left out of the synthesis with a warning naming it and the
measured difference (or refused with ``strict``); metrics.json records the measure of every
capture.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from adt_synthesis.rigid_parts import kabsch
from headmodel.scenegraph import Scene

__all__ = ["IdentityOptions", "CaptureIdentityWarning", "STILL_REGIONS", "still_masks", "export_difference",
           "scan_difference", "identity_verdict", "warn_left_out"]

# the generic Face regions no expression moves (skull, forehead and nose bridge, ears)
STILL_REGIONS = ("rigid", "scalp", "ears")
# nodes whose every vertex is still under every FAP (hair follows the skull)
STILL_NODES = ("Hair",)


@dataclass(frozen=True)
class IdentityOptions:
    """Limits of the identity check (mm) and what to do over them.

    max_export_median_mm : the largest per-node median distance of still vertices after
        the rigid alignment.  Measured (docs/reliability.md) on three synthetic subjects,
        each capture against each neutral: the same person 0.000 mm (joy, which lifts the
        cheeks into the ear region: up to 0.101 mm), another person 7.0-10.4 mm, the same
        person with hair 4 mm fuller 3.99 mm.  0.5 mm is 5x the same person's largest and
        14x below another person's smallest.
    max_scan_rmse_mm : inlier RMSE of the still regions' ICP to a capture scan, or None
        (the default: not judged, see the module docstring).
    strict : refuse (InputError) instead of leaving the capture out.
    """

    max_export_median_mm: float = 0.5
    max_scan_rmse_mm: float | None = None
    strict: bool = False


class CaptureIdentityWarning(UserWarning):
    """A capture was left out: it does not match the neutral where expressions keep still."""


def still_masks(regions: dict, neutral: Scene) -> dict[str, np.ndarray]:
    """{node: (V,) bool}: the still vertices of the Face (``regions``: the generic head's,
    :func:`headmodel.generic.generic_regions`) and every vertex of the still nodes present."""
    face = np.zeros(neutral.node("Face").n_points, dtype=bool)
    for r in STILL_REGIONS:
        m = regions.get(r)
        if m is not None and len(m) == len(face):
            face |= np.asarray(m, dtype=bool)
    out = {"Face": face}
    meshes = neutral.meshes()
    for n in STILL_NODES:
        if n in meshes:
            out[n] = np.ones(meshes[n].n_points, dtype=bool)
    return out


def _still_points(scene: Scene, masks: dict, names) -> np.ndarray:
    meshes = scene.meshes()
    parts = []
    for n in names:
        M = scene.world_matrix(n)
        P = meshes[n].points[masks[n]]
        parts.append(P @ M[:3, :3].T + M[:3, 3])
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def export_difference(neutral: Scene, capture: Scene, masks: dict) -> dict:
    """Still-part distances (mm) between a same-topology export and the neutral it was made
    from, after the best rigid alignment of all still vertices together:
    {"still_median_mm": the largest per-node median (so a new haircut shows even though the
    hair is a quarter of the still vertices), "still_p95_mm", "still_max_mm" (over all),
    "still_median_by_node_mm", "still_vertices"}.  Nodes missing from the capture are not
    compared."""
    have = capture.meshes()
    names = [n for n in masks if n in have and have[n].n_points == len(masks[n]) and masks[n].any()]
    A = _still_points(capture, masks, names)
    B = _still_points(neutral, masks, names)
    if len(A) < 3:
        return {"still_vertices": int(len(A))}
    R, t = kabsch(A, B)
    d = np.linalg.norm(A @ R.T + t - B, axis=1)
    bounds = np.cumsum([0] + [int(masks[n].sum()) for n in names])
    by_node = {n: float(np.median(d[bounds[i]:bounds[i + 1]])) for i, n in enumerate(names)}
    return {"still_median_mm": max(by_node.values()), "still_p95_mm": float(np.percentile(d, 95)),
            "still_max_mm": float(d.max()), "still_median_by_node_mm": by_node, "still_vertices": int(len(d))}


def scan_difference(reg_metrics: dict) -> dict:
    """The identity measure of a registered scan capture (its still regions' rigid ICP)."""
    rmse = reg_metrics.get("rigid_rmse_mm")
    return {} if rmse is None else {"still_rigid_rmse_mm": float(rmse)}


def identity_verdict(measure: dict, opts: IdentityOptions) -> str | None:
    """Why the capture is not of the neutral's person (its measure over the limit), or None."""
    med = measure.get("still_median_mm")
    if med is not None and med > opts.max_export_median_mm:
        return (f"its still parts (skull, forehead, nose bridge, ears, hair) differ from the neutral by "
                f"{med:.2f} mm (median after rigid alignment; p95 {measure['still_p95_mm']:.2f} mm), over "
                f"{opts.max_export_median_mm:g} mm: another person, another haircut or a broken export")
    rmse = measure.get("still_rigid_rmse_mm")
    if rmse is not None and opts.max_scan_rmse_mm is not None and rmse > opts.max_scan_rmse_mm:
        return (f"its still parts (skull, forehead, nose bridge, ears) lie {rmse:.2f} mm (RMSE after rigid "
                f"alignment) from the neutral's, over {opts.max_scan_rmse_mm:g} mm: another person, "
                "another haircut or a broken scan")
    return None


def warn_left_out(name: str, reason: str) -> None:
    warnings.warn(f"capture {name} left out: {reason}", CaptureIdentityWarning, stacklevel=2)
