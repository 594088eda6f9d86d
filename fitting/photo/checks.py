"""The photo fit's own checks: refuse photos (InputError naming the file) whose grid was not
found, and a fit whose labelling its own evidence shows to be wrong.

Nothing here knows the truth.  What a wrong start leaves behind (seed 8 before the outline
fit learned the head's pitch: front labels 64 % right, side 20 %) is a labelling that takes
up few of the photos' junctions (0.38 of them, both photos together; right fits 0.51-0.69)
and a side photo whose labels take up few of its own junctions (0.27; right fits >= 0.39):
where the prediction is a row off, seeds fail the graph check and growth stops.  The fit
first tries its other starts (fitting.photo.starts.best_start); if the best of them still
looks like that, it refuses rather than return a face shaped by wrong labels.
"""

from __future__ import annotations

__all__ = ["MIN_LABELLED", "MIN_COVER", "MIN_VIEW_COVER", "MAX_OUTLINE_PX", "check_junctions", "check_grid",
           "labelling_shares", "check_labelling", "check_outline"]

MIN_LABELLED = 30
"""Fewest labelled junctions a photo must give: fewer means no grid (or not this one)."""

MIN_COVER = 0.42
"""Least share of all junctions (both photos) the kept labelling must take up (right fits on
synthetic seeds 1-12: 0.51-0.69; seed 8 from a pose 13 mm off: 0.38)."""

MIN_VIEW_COVER = 0.30
"""Least share of one photo's junctions its labels must take up (right fits: front >= 0.58,
side >= 0.39; seed 8 from the wrong pose: side 0.27)."""

MAX_OUTLINE_PX = 12.0
"""Largest median distance (px) from the fitted Face's occluding contour to a photo's head
outline.  With the outline term (the default) every fit ends 0.1-0.3 px off; without it
(outline_weight=0) right fits end 2-7 px off and seed 6, its grid matched a column off
(front labels 65 % right), 16.6 px."""


def _name(names: dict | None, view: str) -> str:
    return (names or {}).get(view, f"{view} photo")


def check_junctions(dets: dict, names: dict | None) -> None:
    """Refuse a photo with fewer line junctions than MIN_LABELLED before anything uses it:
    later, the other photo's pose and labels suffer from it too and would be named instead.
    dets {view: GridDetection (points (J, 2))}; names {view: file name} or None."""
    from headmodel.errors import InputError

    for v, d in dets.items():
        if len(d.points) < MIN_LABELLED:
            raise InputError(f"the painted grid was not found: {len(d.points)} line junctions (need "
                             f"{MIN_LABELLED}); is the grid painted, sharp and in view?", path=_name(names, v))


def check_grid(labels: dict, dets: dict, names: dict | None) -> None:
    """Refuse a photo whose labels ({view: (J,) int64, -1 none}) take up fewer than
    MIN_LABELLED junctions: its grid is not the generic head's (or not found)."""
    from headmodel.errors import InputError

    for v, lab in labels.items():
        n = int((lab >= 0).sum())
        if n < MIN_LABELLED:
            raise InputError(f"the painted grid was not found: {len(dets[v].points)} line junctions, {n} matched "
                             f"to the generic head's grid (need {MIN_LABELLED}); is the grid painted, sharp "
                             "and in view?", path=_name(names, v))


def labelling_shares(labels: dict, n_junctions: dict) -> tuple[float, dict]:
    """(share of all junctions labelled, {view: share of its junctions}) for labels
    {view: (J,) int64} and n_junctions {view: int}."""
    from fitting.photo.starts import covered

    per = {v: covered({v: lab}, {v: n_junctions[v]}) for v, lab in labels.items()}
    return covered(labels, {v: n_junctions[v] for v in labels}), per


def check_labelling(labels: dict, n_junctions: dict, names: dict | None, starts_tried: int,
                    min_cover: float | None = None, min_view_cover: float | None = None) -> dict:
    """Refuse (InputError naming the photo that labels worst) a labelling that takes up
    too few junctions overall or in one photo: the grid was matched from a wrong start.
    labels {view: (J,) int64}; n_junctions {view: int}; min_cover, min_view_cover: default
    MIN_COVER, MIN_VIEW_COVER.  returns the shares (for metrics)."""
    from headmodel.errors import InputError

    min_cover = MIN_COVER if min_cover is None else min_cover
    min_view_cover = MIN_VIEW_COVER if min_view_cover is None else min_view_cover
    total, per = labelling_shares(labels, n_junctions)
    worst = min(per, key=per.get)
    if total < min_cover or per[worst] < min_view_cover:
        raise InputError(
            f"the grid could not be matched reliably: its labels take up {per[worst]:.0%} of this photo's "
            f"{n_junctions[worst]} line junctions and {total:.0%} of both photos' (need {min_view_cover:.0%} "
            f"and {min_cover:.0%}) after {starts_tried} start pose(s); the head's size, tilt or grid may be "
            "too far from the generic head's", path=_name(names, worst))
    return {"labelled_share_all": round(total, 3), **{f"labelled_share_{v}": round(s, 3) for v, s in per.items()}}


def check_outline(outline_px: dict, names: dict | None, max_px: float | None = None) -> None:
    """Refuse a fit whose Face contour ends far off a photo's head outline: outline_px
    {view: {'median': px or None, 'n': contour points}} (fit_photos' metrics); max_px
    default MAX_OUTLINE_PX.  Views with fewer than 5 contour points are not judged."""
    from headmodel.errors import InputError

    max_px = MAX_OUTLINE_PX if max_px is None else max_px
    for v, d in outline_px.items():
        med = d.get("median")
        if med is not None and d.get("n", 0) >= 5 and med > max_px:
            raise InputError(f"the fitted face lies {med:.1f} px (median) off the head's outline in this photo "
                             f"(at most {max_px:g}); the grid was matched a row or column off (fitting with the "
                             "outline, outline_weight > 0, places the head by it)", path=_name(names, v))
