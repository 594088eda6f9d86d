"""The generic head's ADT (headmodel/data/generic_head/generic_head.adt, made by
tools/build_generic_adt.py and shipped): complete, valid, every table moves what its FAP says,
and the shipped file is exactly what the builder makes from the shipped generic head.

Fast but for that last test: the shipped file is read, not rebuilt.  Feature points are resolved as the build
resolves them (adt_synthesis/generic_adt/context.py: an inner-lip point on the wrong lip of the
closed mouth is taken on its own lip).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from headmodel.adt import ADT, dumps, read, validate
from headmodel.adt_eval import CompiledADT
from headmodel.faps import EXPRESSIONS, VISEMES, fap_by_number
from headmodel.generic import generic_dir, generic_regions

from adt_synthesis.generic_adt.build import build_adt
from adt_synthesis.generic_adt.checks import check_ends, fp_world
from adt_synthesis.generic_adt.context import load_context

ADT_PATH = generic_dir() / "generic_head.adt"


def _is_left(name: str) -> bool:
    return "_l_" in name or "_lm" in name


def _is_right(name: str) -> bool:
    return "_r_" in name or "_rm" in name


SIDED = [f for f in range(3, 69) if _is_left(fap_by_number(f).name) or _is_right(fap_by_number(f).name)]
UPPER_LIP = [4, 8, 9, 17, 51, 55, 56]
LOWER_LIP = [5, 10, 11, 16, 18, 52, 57, 58]


@lru_cache(maxsize=1)
def _adt() -> ADT:
    return read(ADT_PATH)


@lru_cache(maxsize=1)
def _ctx():
    return load_context()


@lru_cache(maxsize=None)
def _compiled(fap: int, name: str = "") -> CompiledADT:
    adt = _adt()
    t = adt.table(fap, name or None)
    return CompiledADT(ADT(fapu=adt.fapu, tables=[t]), _ctx().scene)


def _face_motion(fap: int, F: float) -> np.ndarray:
    """(V_face, 3) Face displacement of FAP ``fap`` alone at amplitude F."""
    c = _compiled(fap)
    pts = c.deform({fap: F}).get("Face")
    return np.zeros_like(_ctx().world["Face"]) if pts is None else pts - c.neutral_points["Face"]


def test_every_parameter_has_a_table_and_the_file_is_small():
    adt = _adt()
    assert sorted({t.fap for t in adt.tables if t.fap >= 3}) == list(range(3, 69))
    assert sorted(t.name for t in adt.tables if t.fap == 1) == sorted(VISEMES[1:])
    assert sorted(t.name for t in adt.tables if t.fap == 2) == sorted(EXPRESSIONS[1:])
    assert len(adt.tables) == 66 + 14 + 6
    assert ADT_PATH.stat().st_size < 4e6
    assert all(t.meshes or t.transforms for t in adt.tables)


def test_validates_against_the_generic_head_and_carries_its_fapu():
    adt = _adt()
    validate(adt, _ctx().scene)
    for k, v in _ctx().fapu.items():
        assert adt.fapu[k] == pytest.approx(v, rel=1e-9)


def test_temporal_blocks_hold_every_expression():
    from headmodel.temporal import TemporalParameters

    tp = TemporalParameters.from_blocks(_adt().temporal)
    assert sorted(tp.expressions) == sorted(EXPRESSIONS[1:])
    assert tp.expression("surprise").onset_s < tp.expression("sadness").onset_s


@pytest.mark.parametrize("fap", range(3, 69))
def test_feature_point_moves_along_the_fap_by_its_unit(fap):
    # distance units: within 3 % + 0.05 mm at both range ends; AU: angle exact, sign right
    assert check_ends(_adt(), _ctx(), fap) == []


@pytest.mark.parametrize("fap", SIDED)
def test_one_sided_faps_leave_the_other_half_alone(fap):
    f = fap_by_number(fap)
    left = _is_left(f.name)
    t = _adt().table(fap)
    for m in t.meshes:
        P = _ctx().world[m.node][m.vertices]
        x = P[:, 0] if left else -P[:, 0]
        moved = np.abs(m.displacements).reshape(len(m.vertices), -1).max(axis=1) > 0
        assert not np.any(moved & (x < -3.0)), f"{f.name} moves {m.node} vertices on the other side"
    for tr in t.transforms:
        assert ("Left" in tr.node) == left and ("Right" in tr.node) != left


def _lip_vertices(lower: bool) -> np.ndarray:
    P = _ctx().world["Face"]
    lips = generic_regions()["lips"] & (np.abs(P[:, 0]) < 20) & (P[:, 2] > 120)
    return np.flatnonzero(lips & ((P[:, 1] < -39.5) if lower else (P[:, 1] > -34.5)))


@pytest.mark.parametrize("fap", UPPER_LIP + LOWER_LIP)
def test_upper_lip_faps_leave_the_lower_lip_and_back(fap):
    f = fap_by_number(fap)
    other = _lip_vertices(lower=fap in UPPER_LIP)
    assert len(other) > 20
    for F in (f.range_min, f.range_max):
        d = _face_motion(fap, F)
        fp = np.abs(F) * _ctx().unit_mm(f.unit)
        assert np.linalg.norm(d[other], axis=1).max() < 0.01 * fp
        assert np.linalg.norm(d, axis=1).max() > 0.9 * fp


def test_rigid_parts_are_transform_tables_on_the_right_nodes():
    adt = _adt()
    want = {"yaw_l_eyeball": ("LeftEyeY", "rotation"), "yaw_r_eyeball": ("RightEyeY", "rotation"),
            "pitch_l_eyeball": ("LeftEyeX", "rotation"), "pitch_r_eyeball": ("RightEyeX", "rotation"),
            "thrust_l_eyeball": ("LeftEyeY", "translation"), "head_pitch": ("HeadX", "rotation"),
            "head_yaw": ("HeadY", "rotation"), "head_roll": ("HeadZ", "rotation"),
            "thrust_jaw": ("Jaw", "translation"), "shift_jaw": ("Jaw", "translation")}
    for name, (node, field) in want.items():
        t = adt.table(name)
        assert [(tr.node, tr.field) for tr in t.transforms] == [(node, field)], name
    for name in ("head_pitch", "head_yaw", "head_roll", "yaw_l_eyeball", "pitch_r_eyeball"):
        assert adt.table(name).meshes == [], name
    jaw = adt.table("open_jaw")
    rot = [tr for tr in jaw.transforms if tr.node == "Jaw" and tr.field == "rotation"]
    assert len(rot) == 1 and rot[0].rate != 1.0
    assert np.allclose(rot[0].neutral[:3], [1, 0, 0])
    assert {m.node for m in jaw.meshes} >= {"Face", "Tongue"} and "LowerTeeth" not in {m.node for m in jaw.meshes}
    # the jaw opens 20 to 35 degrees at the range end
    angle = rot[0].rate * 1080 * adt.fapu["MNS0"] / 1024
    assert 0.35 < angle < 0.6


def test_lower_teeth_follow_the_chin_when_the_jaw_opens():
    c = _compiled(3)
    ctx = _ctx()
    scene = c.apply(ctx.scene, {3: 540})
    chin = fp_world(ctx, scene, "2.1") - fp_world(ctx, ctx.scene, "2.1")
    teeth = fp_world(ctx, scene, "9.11") - fp_world(ctx, ctx.scene, "9.11")
    assert chin[1] < -5 and teeth[1] < -5
    lip = fp_world(ctx, scene, "2.3") - fp_world(ctx, ctx.scene, "2.3")
    assert lip[1] == pytest.approx(teeth[1], rel=0.35)          # the lower lip stays on the teeth
    assert abs((fp_world(ctx, scene, "2.2") - fp_world(ctx, ctx.scene, "2.2"))[1]) < 0.5


def test_pupil_dilation_moves_only_the_iris_and_not_the_pupil_centre():
    adt = _adt()
    t = adt.table("dilate_l_pupil")
    assert [m.node for m in t.meshes] == ["LeftEye"]
    c = _compiled(29)
    ctx = _ctx()
    centre = ctx.scene.node("LeftEyeX").center
    gaze = ctx.pos["3.5"] - centre
    gaze /= np.linalg.norm(gaze)
    P = c.neutral_points["LeftEye"]
    Q = c.deform({29: 350})["LeftEye"]
    off = lambda X: np.linalg.norm(np.cross(X - centre, gaze), axis=1)          # noqa: E731
    moved = np.linalg.norm(Q - P, axis=1) > 1e-6
    assert moved.sum() > 10 and np.all(off(Q)[moved] > off(P)[moved] - 1e-9)
    assert off(P)[moved].max() < 6.5                                          # inside the iris (5.8 mm)
    p35 = fp_world(ctx, c.apply(ctx.scene, {29: 350}), "3.5") - ctx.pos["3.5"]
    assert np.linalg.norm(p35) < 0.5


def _edges(ctx) -> np.ndarray:
    g = ctx.graph.tocoo()
    return np.stack([g.row, g.col], axis=1)


@pytest.mark.parametrize("fap", [f for f in range(3, 69) if fap_by_number(f).unit != "AU"])
def test_no_tearing_when_the_feature_point_moves_5mm(fap):
    # a tear is a jump between neighbours: the displacement difference across any Face
    # edge (longer than 1 mm: the lip and eye corners have 0.2 mm edges where the lips part)
    # stays below STRAIN times the edge length when the feature point moves 5 mm.  Measured
    # maxima: jaw 3.0 at the mouth corners, lids 2.0 deep in the socket, the rest < 1.1
    f = fap_by_number(fap)
    F = 5.0 / _ctx().unit_mm(f.unit)
    d = _face_motion(fap, F)
    e = _edges(_ctx())
    P = _ctx().world["Face"]
    length = np.linalg.norm(P[e[:, 0]] - P[e[:, 1]], axis=1)
    strain = np.linalg.norm(d[e[:, 0]] - d[e[:, 1]], axis=1) / length
    assert strain[length > 1.0].max() < STRAIN


STRAIN = 3.5


@pytest.mark.parametrize("name", list(VISEMES[1:]) + list(EXPRESSIONS[1:]))
def test_visemes_and_expressions_move_continuously_in_intensity(name):
    fap = 1 if name in VISEMES else 2
    c = _compiled(fap, name)
    t = _adt().table(fap, name)
    sel = t.select

    def face(i):
        v = {"viseme": (sel, 0, i)} if fap == 1 else {"expression": (sel, i, 0, 0)}
        return c.deform(v)["Face"]

    steps = [np.abs(face(i + 1) - face(i)).max() for i in range(0, 63, 3)]
    full = np.abs(face(63) - face(0)).max()
    assert 1.0 < full < 40.0
    assert max(steps) < 0.25 * full                 # no jump anywhere along the intensity
    if fap == 2:                                    # accelerating: the last third moves most
        assert np.abs(face(63) - face(42)).max() > np.abs(face(21) - face(0)).max()


def test_expressions_do_what_their_definitions_say():
    ctx = _ctx()

    def moved(name, label):
        c = _compiled(2, name)
        s = c.apply(ctx.scene, {"expression": (_adt().table(2, name).select, 63, 0, 0)})
        return fp_world(ctx, s, label) - fp_world(ctx, ctx.scene, label)

    assert moved("joy", "2.4")[1] > 1.0 and moved("joy", "2.4")[0] > 0.5        # corners back and up
    assert moved("sadness", "4.1")[1] > 1.0 and moved("sadness", "2.4")[1] < -1.0
    assert moved("anger", "4.1")[1] < -1.0 and moved("anger", "4.1")[0] < -1.0   # inner brow down, in
    assert moved("surprise", "4.3")[1] > 3.0 and moved("surprise", "2.1")[1] < -3.0
    assert moved("fear", "4.1")[1] > 3.0
    assert moved("disgust", "8.5")[1] > 1.0                                      # upper lip raised


def test_a_missing_generic_adt_is_a_clear_error(tmp_path):
    from adt_synthesis.personalize import merge_generic
    from headmodel.errors import InputError
    from headmodel.generic import load_generic_head

    scene, _ = load_generic_head()
    with pytest.raises(InputError, match="generic head's ADT is missing.*make generic-adt"):
        merge_generic(ADT({}), tmp_path / "generic_head.adt", scene)


@pytest.mark.slow
def _last_place(token: str) -> float:
    """One unit in the last printed place of a number token ('-0.0016' -> 1e-4)."""
    mantissa = token.lower().split("e")[0]
    digits = len(mantissa.split(".")[1]) if "." in mantissa else 0
    scale = 10.0 ** int(token.lower().split("e")[1]) if "e" in token.lower() else 1.0
    return 10.0 ** -digits * scale


def _number(token: str):
    try:
        return float(token)
    except ValueError:
        return None


# the full-precision numbers (FAPU, Transform tables) are mm and radians; their round-off
# zeros (1e-16 against 1.5e-16 under another CPU's kernels) agree below this
_ZERO = 1e-9


def _first_difference(a: str, b: str) -> str | None:
    """Where two ADT texts differ beyond one unit in a number's last printed place (None: they agree)."""
    wa, wb = a.split(), b.split()
    if len(wa) != len(wb):
        return f"{len(wa)} words against {len(wb)}"
    for i, (x, y) in enumerate(zip(wa, wb)):
        nx, ny = _number(x), _number(y)
        if nx is None or ny is None:
            if x != y:
                return f"word {i}: {x!r} against {y!r}"
        elif abs(nx - ny) > max(1.01 * max(_last_place(x), _last_place(y)), _ZERO) + 1e-12 * abs(ny):
            return f"word {i}: {x} against {y}"
    return None


def test_the_shipped_generic_adt_is_what_the_builder_makes():
    """The tracked file is generated: a change to the builder or the synthesizer without
    `make generic-adt` would ship stale tables.  The build is deterministic on one CPU, but
    another CPU's kernels round a few values across a last printed digit (seen under
    tools/cpu_kernels.py sandybridge), so every word must match and every number agree to
    one unit in its last printed place."""
    diff = _first_difference(dumps(build_adt(load_context(None))), ADT_PATH.read_text(encoding="utf-8"))
    assert diff is None, f"run `make generic-adt` and commit the file ({diff})"


def test_the_comparison_catches_a_changed_value_or_word():
    text = "MIAP 3 open_jaw\nvertex 268 0 -0.0016 0.002 61.55002239524744"
    assert _first_difference(text, text.replace("-0.0016", "-0.0017")) is None      # a rounding flip
    assert _first_difference(text, text.replace("-0.0016", "-0.0018")) is not None  # a real change
    assert _first_difference(text, text.replace("61.55002239524744", "61.55002249524744")) is not None
    assert _first_difference(text, text.replace("open_jaw", "lower_t_midlip")) is not None
    assert _first_difference(text, text + " 1") is not None
    assert _first_difference(text + " -1.5e-16", text + " -1.45e-16") is None           # round-off zeros
