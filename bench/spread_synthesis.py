"""The ADT-synthesis tests' measurements with their random draw taken from a seed (issue 14's audit).

Cases of bench/threshold_spread.py (which documents them and how to run them); each takes a
seed and returns the figures its test bounds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from _test_modules import test_module as _test_module


def prior(seed: int) -> dict:
    from adt_synthesis.prior_fit import fit_prior, fit_prior_pose
    from helpers.prior_cases import noisy_scan, sphere_cap, table_family

    t = _test_module("adt_synthesis/test_registration_prior.py")
    V, F = sphere_cap()
    fam = table_family(V)
    truth = np.array([300.0, 250.0])
    P, N = noisy_scan(fam.points(truth), F, noise_mm=0.1, seed=seed)
    x, info = fit_prior(fam, np.eye(4), F, P, N)
    start = np.linalg.norm(fam.points() - fam.points(truth), axis=1).mean()
    out = {"hinge: amplitude rel err max": float(np.max(np.abs(x - truth) / truth)),
           "hinge: error / start": float(np.linalg.norm(fam.points(x) - fam.points(truth), axis=1).mean() / start)}
    V, F = t._bumpy_cap()
    fam = table_family(V)
    Y = fam.points(truth)
    moved = t._turned(Y, 1.0, [1.0, -0.8, 0.8])
    P, N = noisy_scan(moved, F, noise_mm=0.1, seed=seed)
    x, info = fit_prior(fam, np.eye(4), F, P, N)
    x, T, pose = fit_prior_pose(fam, np.eye(4), F, P, N, None, x, np.ones(len(V), bool))
    off = np.linalg.norm(moved - Y, axis=1).mean()
    got = np.linalg.norm(fam.points(x) @ T[:3, :3].T + T[:3, 3] - moved, axis=1).mean()
    out["pose: error / off"] = float(got / off)
    out["pose: amplitude rel err max"] = float(np.max(np.abs(x - truth) / truth))
    P, N = noisy_scan(Y, F, noise_mm=0.1, seed=seed)
    _, _, pose = fit_prior_pose(fam, np.eye(4), F, P, N, None, truth, np.ones(len(V), bool))
    out["kept pose: shift mm"], out["kept pose: turn deg"] = float(pose["shift_mm"]), float(pose["turn_deg"])
    P, N = noisy_scan(t._turned(fam.points(np.array([390.0, 5.0])), 1.0, [1.0, 0.0, 0.0]), F, noise_mm=0.1,
                      seed=seed)
    _, T, _ = fit_prior_pose(fam, np.eye(4), F, P, N, None, fam.x0, np.ones(len(V), bool), amplitudes=False)
    out["amplitudes kept: shift off mm"] = float(np.abs(T[:3, 3] - [1.0, 0.0, 0.0]).max())
    return out


def color(seed: int) -> dict:
    from adt_synthesis.color_slide import color_slide

    t = _test_module("adt_synthesis/test_registration_color.py")
    V, F = t._cap()
    region = np.ones(len(V), bool)
    rng = np.random.default_rng(seed - 1)
    S = t._skin_samples(rng)
    P, N, Cs = t._scan(t._slide(S, 3.0), t._color(S), rng)
    truth = t._slide(V, 3.0)
    Y, info = color_slide(V, F, P, N, None, t._color(V), Cs, region)
    moving = np.linalg.norm(truth - V, axis=1) > 1.0
    out = {"slide found: after / before": float(np.linalg.norm(Y - truth, axis=1)[moving].mean()
                                                / np.linalg.norm(V - truth, axis=1)[moving].mean()),
           "slide found: accepted": float(info["accepted"])}
    rng = np.random.default_rng(seed - 1)
    S = t._skin_samples(rng)
    P, N, Cs = t._scan(S, t._color(S), rng)
    out["nothing moved: accepted"] = float(color_slide(V, F, P, N, None, t._color(V), Cs, region)[1]["accepted"])
    rng = np.random.default_rng(seed - 1)
    S = t._skin_samples(rng)
    P, N, Cs = t._scan(t._slide(S, 3.0), t._color(S), rng)
    still = V[:, 1] > 25.0
    Y, info = color_slide(V, F, P, N, None, t._color(V), Cs, region, still=still, force=True)
    free = ~still & (np.linalg.norm(t._slide(V, 3.0) - V, axis=1) > 1.0)
    out["held: still mean mm"] = float(np.linalg.norm(Y - V, axis=1)[still].mean())
    out["held: free mean mm"] = float(np.linalg.norm(Y - V, axis=1)[free].mean())
    return out


def registration(seed: int) -> dict:
    import tempfile

    import measure_adt_accuracy as measure

    from pipeline.build_fit import fit_neutral
    from subject.manifest import read_manifest
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(photos=None, keys=("raise_l_i_eyebrow", "close_t_l_eyelid", "yaw_l_eyeball", "open_jaw",
                                         "stretch_l_cornerlip"),
                      negative_keys=(), amplitudes=(1.0,), dense=4, capture_files="scan")
    with tempfile.TemporaryDirectory() as d:
        path, _ = make_subject(Path(d), "acc", seed, s)
        subject = read_manifest(path / "subject.toml")
        fit = fit_neutral(subject, log=lambda *_: None)
        truth, z, caps = measure._truth(path)
        got = measure.scan_accuracy(subject, fit, truth, z, caps, 100)
    out = {}
    for name, r in sorted(got.items()):
        key = name.split("_scan")[0].rsplit("_", 1)[0]
        out[f"{key} mean"] = r["mean_error_mm"]
        if r.get("prior_floor"):
            out[f"{key} floor along surface"] = r["prior_floor"]["floor_along_surface_mm"]
        out[f"{key} scan_to_fit median"] = (r.get("scan_to_fit_mm") or {}).get("median", np.nan)
    return out


def prior_widen(seed: int) -> dict:
    from adt_synthesis.prior_family import motion_prior
    from adt_synthesis.prior_widen import fit_wide
    from headmodel.faps import fap_number
    from helpers.prior_cases import FAPU, noisy_scan, sphere_cap

    t = _test_module("adt_synthesis/test_prior_widen.py")
    V, F = sphere_cap(25)
    prior = motion_prior(t._generic(V), fap_number("lift_l_cheek"), "lift_l_cheek", 150.0, V, FAPU)
    truth = V + t._lift(V, 18.0)(150.0)
    P, N = noisy_scan(truth, F, noise_mm=0.05, seed=seed)
    x, info = fit_wide(prior, np.eye(4), F, P, N)
    P, N = noisy_scan(prior.points(), F, noise_mm=0.05, seed=seed)
    return {"wider lift: accepted": float(info["accepted"]), "wider lift: wide share": float(info["wide_share"]),
            "wider lift: error / generic's": float(np.linalg.norm(prior.wide.points(x) - truth, axis=1).mean()
                                                   / np.linalg.norm(prior.points() - truth, axis=1).mean()),
            "generic lift: accepted": float(fit_wide(prior, np.eye(4), F, P, N)[1]["accepted"])}


def capture_rest(seed: int) -> dict:
    from adt_synthesis._blend_weights import fitted_weights
    from adt_synthesis.capture_rest import blended_part, fitted_blend, rigid_part_on_scan
    from headmodel.generic import load_generic_head
    from helpers.capture_families import OPEN_JAW_MAX, HingeJaw, hinge_displacement, jaw_weight, random_hinge

    t = _test_module("adt_synthesis/test_capture_rest.py")
    scene, fps = load_generic_head()
    V0, F = scene.world_points("Face"), scene.node("Face").triangles()
    w = jaw_weight(V0, F, fps)
    h = random_hinge(np.random.default_rng(seed + 5), V0, fps)
    Vt = V0 + hinge_displacement(V0, w, h, OPEN_JAW_MAX)
    wrong = HingeJaw(h.pivot + [0.0, -60.0, 0.0], h.axis, h.max_angle, h.power)
    Yw = V0 + hinge_displacement(V0, w, wrong, OPEN_JAW_MAX)
    P, N = t._scan(Vt, F)
    part = rigid_part_on_scan(V0, Yw, P, N)
    ids, pos, rmse, _ = part
    before = np.linalg.norm(Yw[ids] - Vt[ids], axis=1).mean()
    Y = blended_part(V0, F, Yw, part)
    Yf, fit = fitted_blend(V0, F, Yw, part, P, N)
    # the weight fit alone, with the hinge's own motion from the part alone (test_capture_rest)
    moving = np.linalg.norm(Vt - V0, axis=1) > 0.5
    wf, wfit = fitted_weights(V0, F, t._hinge_motion(h), (w > 0.5).astype(float), moving | (w > 0), P, N)
    harmonic = np.linalg.norm(Y - Vt, axis=1).mean()
    return {"part: before mm": float(before), "part: after / before": float(np.linalg.norm(pos - Vt[ids], axis=1).mean()
                                                                         / before),
            "part: rmse mm": float(rmse),
            "blend: error / the wrong one's": float(harmonic / np.linalg.norm(Yw - Vt, axis=1).mean()),
            "fitted blend: error / harmonic's": float(np.linalg.norm(Yf - Vt, axis=1).mean() / harmonic),
            "fitted blend: seen": float(fit["seen"]),
            "weights: |w - true| moving": float(np.abs(wf - w)[moving].mean()), "weights: seen": float(wfit["seen"])}



def frontal_capture(seed: int) -> dict:
    """test_registration_accuracy's frontal capture, lower_t_midlip -300 [person 3; seed s is
    person s + 2], its captures drawn in the test subject's order."""
    import tempfile

    import measure_adt_accuracy as measure

    from pipeline.build_fit import fit_neutral
    from subject.manifest import read_manifest
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(photos=None, keys=("open_jaw", "lower_t_midlip"), negative_keys=("lower_t_midlip",),
                      dense=4, capture_files="scan")
    with tempfile.TemporaryDirectory() as d:
        path, _ = make_subject(Path(d), "s3", seed + 2, s)
        subject = read_manifest(path / "subject.toml")
        fit = fit_neutral(subject, log=lambda *_: None)
        truth, z, caps = measure._truth(path)
        r = measure.scan_accuracy(subject, fit, truth, z, caps, 0, only={"lower_t_midlip_m300_scan"})
    r = r["lower_t_midlip_m300_scan.ply"]
    out = {"scan_to_fit median": r["scan_to_fit_mm"]["median"], "mean error": r["mean_error_mm"]}
    if r.get("prior_floor"):
        out["floor along surface"] = r["prior_floor"]["floor_along_surface_mm"]
    return out
