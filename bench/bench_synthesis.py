"""ADT synthesis speed: the synthesizer on 66 FAPs x 3 same-topology exports, and registering
one scan capture.

Baselines, in the same run:
- synthesizer: the straightforward ADI that fits every vertex on its own with
  ``np.linalg.lstsq`` (timed on a sample of vertices, scaled to the same work);
- scan registration: the whole neutral fit of the same scan from the generic head (what a
  capture would cost if it were fitted from scratch).
- a coloured 200k-point capture registered with the texture-flow step: the same capture
  registered without the step, and with the step but without its judging the rest stage's
  other candidate (``choice_gain=None``), timed next to it.
Targets: synthesizer <= 5 s, one scan registration <= 5 s (with the texture step too).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from headmodel.resources import package_data_dir  # noqa: E402



def _exports(scene, adt, fapu):
    """3 captures per low-level FAP: the generic tables played at 1/3, 2/3, 3/3 of their range."""
    from adt_synthesis.synthesizer import Capture
    from headmodel.adt_eval import compile_adt, fap_values

    compiled = compile_adt(adt, scene)
    caps = []
    for t in adt.tables:
        if t.fap < 3:
            continue
        top = max((int(m.borders[-1]) for m in t.meshes), default=1000)
        for k in (1, 2, 3):
            a = float(top * k // 3) or 1.0
            pts = compiled.deform(fap_values({t.fap: a}))
            caps.append(Capture(t.fap, t.name, a, {n: p for n, p in pts.items()}))
    return caps


def _baseline_per_vertex(caps, scene, fapu, sample=300) -> float:
    """Seconds for the per-vertex lstsq ADI over all captured vertices, from a sample."""
    from adt_synthesis.intervals import choose_borders, interval_weights
    from headmodel.adt import fapu_scale

    face = scene.node("Face").points
    groups = {}
    for c in caps:
        groups.setdefault(c.fap, []).append(c)
    rng = np.random.default_rng(0)
    n_total, t0, n_done = 0, time.perf_counter(), 0
    for fap, cs in groups.items():
        amps = np.array([c.amplitude for c in cs])
        W = interval_weights(amps, choose_borders(amps, bidirectional=True)) * fapu_scale(fapu, fap)
        motion = np.stack([c.points["Face"] - face for c in cs])
        n_total += len(face)
        for v in rng.choice(len(face), sample, replace=False):
            np.linalg.lstsq(W, motion[:, v, :], rcond=None)
            n_done += 1
    return (time.perf_counter() - t0) * n_total / n_done


def main() -> None:
    from adt_synthesis.synthesizer import synthesize_adt
    from headmodel import adt as adt_mod
    from headmodel.generic import generic_dir, load_generic_head

    scene, _ = load_generic_head()
    generic = adt_mod.read(generic_dir() / "generic_head.adt")
    caps = _exports(scene, generic, generic.fapu)
    t = time.perf_counter()
    out = synthesize_adt(scene, caps, generic.fapu)
    ours = time.perf_counter() - t
    base = _baseline_per_vertex(caps, scene, generic.fapu)
    print(f"  synthesizer: {len(caps)} exports of {len({c.fap for c in caps})} FAPs -> {len(out.tables)} tables")
    print(f"  {'':32s} {'seconds':>8s}")
    print(f"  {'ours (vectorized lstsq)':32s} {ours:8.2f}   target <= 5 s: {'met' if ours <= 5 else 'NOT met'}")
    print(f"  {'per-vertex lstsq (baseline)':32s} {base:8.2f}   ratio {base / ours:.1f}x")
    _registration()
    _synthetic_captures()
    _textured_capture()


def _registration() -> None:
    from adt_synthesis.registration import register_scan
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from fitting.scan.cleaning import load_scan
    from headmodel.generic import generic_regions, load_generic_head
    from subject.manifest import read_manifest

    subject = read_manifest(package_data_dir("pipeline", "data", "examples", "example") / "subject.toml")
    generic, fps = load_generic_head()
    scan = load_scan(subject.neutral_scan, subject.units)
    t = time.perf_counter()
    fit = fit_neutral_to_scan(generic, fps, scan, face_mask=generic_regions()["face"])
    t_fit = time.perf_counter() - t
    guess = fit.scan_to_model @ np.diag([1 / scan.unit_mm] * 3 + [1.0])
    rows = []
    for mode in ("auto", "nricp"):
        t = time.perf_counter()
        register_scan(fit.scene, scan, rigid_mask=generic_regions()["rigid"], scan_to_model_guess=guess,
                      feature_points=fps, mode=mode)
        rows.append((mode, time.perf_counter() - t))
    print(f"  scan capture registration ({len(scan):,} points, example subject's scan as the capture)")
    for mode, s in rows:
        print(f"  {'register_scan mode=' + mode:32s} {s:8.2f}   target <= 5 s: {'met' if s <= 5 else 'NOT met'}")
    print(f"  {'full neutral fit (baseline)':32s} {t_fit:8.2f}   ratio {t_fit / rows[0][1]:.1f}x")


def _synthetic_captures(keys=("open_jaw", "lift_l_cheek", "raise_l_cornerlip")) -> None:
    """Registering coloured capture scans of a synthetic subject the way `headforge build`
    does: generic family prior fitted to the scan, normal correction, colour step."""
    import tempfile

    from adt_synthesis.personalize import _prior, _register, read_capture
    from headmodel.generic import generic_regions
    from pipeline.build_fit import fit_neutral
    from subject.manifest import read_manifest
    from synth.subject import SynthSettings, make_subject

    with tempfile.TemporaryDirectory() as tmp:
        path, _ = make_subject(Path(tmp), "bench", 5, SynthSettings(keys=keys, negative_keys=(), photos=None,
                                                                    capture_files="scan"))
        subject = read_manifest(path / "subject.toml")
        fit = fit_neutral(subject, log=lambda *a: None)
        rigid = generic_regions()["rigid"]
        print(f"  synthetic subject (seed 5): coloured capture scans, {len(subject.captures)} captures")
        for c in subject.captures:
            if not str(c.file).endswith(".ply"):
                continue
            t = time.perf_counter()
            capture = read_capture(c.file, subject.units, fit.scene)     # reading is part of it
            reg, _ = _register(capture, c, fit, subject.unit_mm, None, rigid, _prior(c, fit))
            s = time.perf_counter() - t
            name = f"{Path(c.file).stem} ({reg.metrics.get('registration')})"
            print(f"  {name:44s} {s:8.2f}   target <= 5 s: {'met' if s <= 5 else 'NOT met'}")


def _textured_capture(rounds: int = 3) -> None:
    """A 200k-point freckled capture of the hinge family (docs/capture_registration.md,
    "Textured captures") registered with and without the texture-flow step, interleaved."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from adt_synthesis import capture_pose
    from adt_synthesis.prior_family import motion_prior
    from adt_synthesis.registration import register_scan
    from adt_synthesis.texture_flow import TextureFlowOptions
    from headmodel import adt as adt_mod
    from headmodel.faps import fap_number
    from headmodel.generic import generic_dir, generic_regions
    from helpers.capture_families import hinge_case

    case = hinge_case(0, (1080.0,), n_points=200_000, texture="freckled")
    cap = case.captures[0]
    generic = adt_mod.read(generic_dir() / "generic_head.adt")
    prior = motion_prior(generic, fap_number(case.key), case.key, cap.amplitude, case.scene.node("Face").points,
                         case.fapu)

    def run(**options):
        t = time.perf_counter()
        r = register_scan(case.scene, cap.scan, rigid_mask=generic_regions()["rigid"],
                          scan_to_model_guess=case.scan_to_model, feature_points=case.feature_points, prior=prior,
                          neutral_texture=case.neutral_scan, **options)
        return time.perf_counter() - t, r.metrics["seconds"].get("texture_s", 0.0)

    def searched(**options):
        # the profile-feature pose search on every capture, as before 24 Dec
        kept, capture_pose.FACE_ON_SCAN = capture_pose.FACE_ON_SCAN, 2.0
        try:
            return run(**options)
        finally:
            capture_pose.FACE_ON_SCAN = kept

    run()                                              # warm the caches once
    plain, flow, step, search, unjudged = [], [], [], [], []
    for _ in range(rounds):
        plain.append(run(texture_flow=None)[0])
        s, st = run()
        flow.append(s)
        step.append(st)
        search.append(searched()[0])
        unjudged.append(run(texture_flow=TextureFlowOptions(choice_gain=None))[0])
    p, f, st, se, u = (float(np.median(x)) for x in (plain, flow, step, search, unjudged))
    print(f"  coloured capture, {len(cap.scan):,} points (hinge seed 0 at open_jaw 1080, freckled), medians of {rounds}")
    print(f"  {'register_scan with the texture step':40s} {f:8.2f}   target <= 5 s: {'met' if f <= 5 else 'NOT met'}"
          f"   (the step {st:.2f} s)")
    print(f"  {'the same without it (baseline)':40s} {p:8.2f}   ratio {f / p:.2f}x")
    print(f"  {'the same, the other candidate not judged':40s} {u:8.2f}   ratio {f / u:.2f}x (the texture's "
          "choice between the rest stage's candidates: one more round of flow)")
    print(f"  {'with the profile search every time':40s} {se:8.2f}   ratio {f / se:.2f}x (the search only "
          "when the session's pose misses the face)")


if __name__ == "__main__":
    main()
