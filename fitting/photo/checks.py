"""The photo fit's own checks: refuse photos (InputError naming the file) whose grid was not
found, and a fit whose labelling its own evidence shows to be wrong.

Nothing here knows the truth.  What a wrong start leaves behind (seed 8 before the outline
fit learned the head's pitch: front labels 64 % right, side 20 %) is a labelling that takes
up few of the photos' junctions (0.38 of them, both photos together; right fits 0.51-0.69)
and a side photo whose labels take up few of its own junctions (0.27; right fits >= 0.39):
where the prediction is a row off, seeds fail the graph check and growth stops.  The fit
first tries its other starts (fitting.photo.starts.best_start); if the best of them still
looks like that, it refuses rather than return a face shaped by wrong labels.

A labelling that covers well can still hold a patch a row off (seeds 13 and 14: their
forehead and upper lip; feature points 3-4 mm off against 0.6-2 mm), which the fit meets
as closely as the right labels.  What the patch leaves where it meets the rest shows it
(fitting.photo.evidence: grid lines off the paint, or squeezed): a start it shows is
treated like one that covers poorly (the other starts run, seed 14's next is right), and
check_confidence refuses the start kept when none passes (seed 13).
"""

from __future__ import annotations

from fitting.photo.evidence import SQUEEZE_RATIO
from fitting.photo.starts import covered
from headmodel.errors import InputError

__all__ = ["MAX_BOARD_RMS_PX", "check_board", "MIN_LABELLED", "MIN_COVER", "MIN_VIEW_COVER", "MAX_OUTLINE_PX", "MAX_OFF_PAINT", "MAX_SQUEEZED",
           "check_junctions", "check_grid", "labelling_shares", "check_labelling", "check_outline",
           "confidence_headroom", "check_confidence"]

MAX_BOARD_RMS_PX = 0.5
"""Largest RMS (px) by which a photo's ChArUco corners may sit off its camera model (the
board's pose, and its K and distortion from cameras.json or the board).  Every later step
trusts that model, and nothing else in the fit sees it wrong: a lens whose distortion the
model lacks makes the board's focal length absorb it and the whole head mis-scaled, with a
grid that still agrees with its paint (docs/photo_study.md, "Camera model").  Over 708
synthetic views (seeds 1-10; 20-85 mm lenses, k1 -0.2 to +0.05 stated or found from the
board, JPEG q75, a shirt, a forearm over the board, the head off-centre, cast shadows) right
models give 0.09-0.25 px; a k1 of -0.2 left out 0.75-1.00 px (face fits 1.8-2.2 mm median),
a focal length stated 10 % off 0.12-0.80 px (refused where its fit is 1.1-1.3 mm off)."""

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

MAX_OFF_PAINT = {"front": 0.07, "side": 0.20}
"""Largest share of a photo's judged fitted grid lines that may lie off its paint
(fitting.photo.evidence.off_paint_shares), per view (docs/photo_study.md, "File formats").
The 26 right fits of seeds 1-14 (all but 13, PNG and JPEG q90): front 0.004-0.055, side
0.005-0.144 (the side photo sees much of its grid at a slant, where lines crowd and
merge); seed 13, its forehead labelled a row up, front 0.087 (PNG) / 0.114 (q90), so the
front bound sits between.  JPEG q75 blurs lines off their skeleton: right fits reach front
0.029-0.085 there and 3 of 12 (seeds 3, 10, 12) are refused with seed 13 (0.130)."""

MAX_SQUEEZED = 0.005
"""Largest share of the fitted grid's 2066 chains squeezed under SQUEEZE_RATIO of the
generic head's (fitting.photo.evidence.squeezed_chains).  Right fits of seeds 1-14 (PNG and
JPEG q90, and q75): 0-0.0019 (0-4 chains); seed 14's first start, its upper lip labelled a
row off, 0.012 (PNG) / 0.009 (q90), 19-25 chains (its next start squeezes none)."""


def _name(names: dict | None, view: str) -> str:
    return (names or {}).get(view, f"{view} photo")


def check_board(boards: dict, names: dict | None, max_rms_px: float | None = None) -> None:
    """Refuse (InputError naming the photo) a photo whose board corners sit more than
    max_rms_px (default MAX_BOARD_RMS_PX) RMS off its camera model: boards {view: BoardView
    with reprojection_px (n,) px and intrinsics_from}."""

    max_rms_px = MAX_BOARD_RMS_PX if max_rms_px is None else max_rms_px
    for v, b in boards.items():
        rms = b.summary()["reprojection_rms_px"] or 0.0
        if rms > max_rms_px:
            fix = ("the K or dist stated in cameras.json is not this photo's (a zoom or another lens?): correct "
                   "it, or leave cameras.json out to have the camera measured from the board"
                   if b.intrinsics_from == "cameras.json" else
                   "the lens bends more than a radial k1 describes: state its distortion (dist) in cameras.json")
            raise InputError(f"the board's {len(b.ids)} corners sit {rms:.2f} px (RMS) off the camera model (at most "
                             f"{max_rms_px:g}), so the head would be measured at a wrong scale; {fix}, and "
                             "check that the board is flat", path=_name(names, v))


def check_junctions(dets: dict, names: dict | None) -> None:
    """Refuse a photo with fewer line junctions than MIN_LABELLED before anything uses it:
    later, the other photo's pose and labels suffer from it too and would be named instead.
    dets {view: GridDetection (points (J, 2))}; names {view: file name} or None."""

    for v, d in dets.items():
        if len(d.points) < MIN_LABELLED:
            raise InputError(f"the painted grid was not found: {len(d.points)} line junctions (need "
                             f"{MIN_LABELLED}); is the grid painted, sharp and in view?", path=_name(names, v))


def check_grid(labels: dict, dets: dict, names: dict | None) -> None:
    """Refuse a photo whose labels ({view: (J,) int64, -1 none}) take up fewer than
    MIN_LABELLED junctions: its grid is not the generic head's (or not found)."""

    for v, lab in labels.items():
        n = int((lab >= 0).sum())
        if n < MIN_LABELLED:
            raise InputError(f"the painted grid was not found: {len(dets[v].points)} line junctions, {n} matched "
                             f"to the generic head's grid (need {MIN_LABELLED}); is the grid painted, sharp "
                             "and in view?", path=_name(names, v))


def labelling_shares(labels: dict, n_junctions: dict, counted: dict | None = None) -> tuple[float, dict]:
    """(share of all junctions labelled, {view: share of its junctions}) for labels
    {view: (J,) int64} and n_junctions {view: int}; counted {view: (J,) bool} the junctions
    that count (starts.covered), or None for all."""

    per = {v: covered({v: lab}, {v: n_junctions[v]}, None if counted is None else {v: counted[v]})
           for v, lab in labels.items()}
    return covered(labels, {v: n_junctions[v] for v in labels}, counted), per


def check_labelling(labels: dict, n_junctions: dict, names: dict | None, starts_tried: int,
                    min_cover: float | None = None, min_view_cover: float | None = None, *,
                    counted: dict | None = None) -> dict:
    """Refuse (InputError naming the photo that labels worst) a labelling that takes up
    too few junctions overall or in one photo: the grid was matched from a wrong start.
    labels {view: (J,) int64}; n_junctions {view: int}; min_cover, min_view_cover: default
    MIN_COVER, MIN_VIEW_COVER; counted {view: (J,) bool}: the junctions that count (a
    spur's branch point on one line does not: grid_detect.SPUR_WIDTHS), n_junctions
    counting those.  returns the shares (for metrics)."""

    min_cover = MIN_COVER if min_cover is None else min_cover
    min_view_cover = MIN_VIEW_COVER if min_view_cover is None else min_view_cover
    total, per = labelling_shares(labels, n_junctions, counted)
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

    max_px = MAX_OUTLINE_PX if max_px is None else max_px
    for v, d in outline_px.items():
        med = d.get("median")
        if med is not None and d.get("n", 0) >= 5 and med > max_px:
            raise InputError(f"the fitted face lies {med:.1f} px (median) off the head's outline in this photo "
                             f"(at most {max_px:g}); the grid was matched a row or column off (fitting with the "
                             "outline, outline_weight > 0, places the head by it)", path=_name(names, v))


def confidence_headroom(off_paint: dict, squeezed: dict, max_off_paint: dict | None = None,
                        max_squeezed: float | None = None) -> tuple[str, float]:
    """(the figure nearest its bound: a view or 'squeezed', the share of that bound left:
    1 nothing off, 0 at the bound, negative past it) of off_paint {view: {'share', 'chains'}}
    (fitting.photo.evidence.off_paint_shares) and squeezed {'share', ...}
    (fitting.photo.evidence.squeezed); bounds default MAX_OFF_PAINT, MAX_SQUEEZED."""
    max_off_paint = MAX_OFF_PAINT if max_off_paint is None else max_off_paint
    max_squeezed = MAX_SQUEEZED if max_squeezed is None else max_squeezed
    room = {v: 1.0 - d["share"] / max_off_paint[v] for v, d in off_paint.items()}
    room["squeezed"] = 1.0 - squeezed["share"] / max_squeezed
    worst = min(room, key=room.get)
    return worst, room[worst]


def check_confidence(off_paint: dict, squeezed: dict, names: dict | None, max_off_paint: dict | None = None,
                     max_squeezed: float | None = None) -> dict:
    """Refuse a fit whose own evidence shows part of its grid matched wrongly: InputError
    naming the photo, the figure and its bound.  off_paint, squeezed, bounds: as
    confidence_headroom; squeezed['view'] the view whose labels touch the squeezed chains
    most.  returns the figures and 'headroom' (confidence_headroom's, for metrics)."""

    max_off_paint = MAX_OFF_PAINT if max_off_paint is None else max_off_paint
    max_squeezed = MAX_SQUEEZED if max_squeezed is None else max_squeezed
    worst, room = confidence_headroom(off_paint, squeezed, max_off_paint, max_squeezed)
    if room < 0:
        if worst == "squeezed":
            raise InputError(f"{squeezed['share']:.1%} of the fitted grid's lines are squeezed under "
                             f"{SQUEEZE_RATIO:.0%} of the generic head's (at most {max_squeezed:.1%}): the grid was "
                             "matched a row off in part of this photo", path=_name(names, squeezed["view"]))
        d = off_paint[worst]
        raise InputError(f"{d['share']:.1%} of the fitted grid's {d['chains']} lines next to labels lie off the paint "
                         f"in this photo (at most {max_off_paint[worst]:.0%}): part of the grid was matched a row "
                         "or column off", path=_name(names, worst))
    return {"off_paint": off_paint, "squeezed": squeezed, "headroom": round(room, 3)}
