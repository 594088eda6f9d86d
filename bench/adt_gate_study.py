"""Multi-seed evidence for the ADT synthesis's acceptance gates: the very quantities that
MIN_GAIN / COMPOSITE_MIN_GAIN (the family fit's loss drop), POSE_MIN_GAIN / POSE_MAX_MM /
POSE_MAX_DEG (the pose refinement's drop, shift and turn; adt_synthesis.prior_fit),
WIDE_SHARE (prior_widen), MIN_SHARE / CORRECTION_MIN_SHARE (the decomposed parts' shares;
prior_components) and color_slide's MIN_GAIN (the colour loss drop) compare, recorded from
one baseline registration per capture, next to that capture's error against the truth.  No
value is changed.

    # per subject (a synthetic one: headforge synth -n 1 --seed S -o DIR)
    PYTHONPATH=.:tools .venv/bin/python bench/adt_gate_study.py run DIR/synth_000S \\
        --captures open_jaw_1080_scan,... --fit-cache DIR/fit.pkl -o /tmp/gates_S.json
    # the tables over subjects
    PYTHONPATH=. .venv/bin/python bench/adt_gate_study.py tables 1=/tmp/gates_1.json 2=/tmp/gates_2.json
    # a gate opened or shut (run --set ...): the captures it decided differently
    PYTHONPATH=. .venv/bin/python bench/adt_gate_study.py flips 1=/tmp/gates_1.json:/tmp/gates_1_famopen.json

``--set adt_synthesis.prior_fit.MIN_GAIN=0`` (repeatable; the value a Python literal, so
``COLOR_SCHEDULE=((6,3,3),(3,2,3))`` is a tuple) runs with a module attribute changed (the
modules read them at call time; a name imported by value must be set where it is used:
BANDS in adt_synthesis.prior_family), for the counterfactual of a gate: the same captures
with the gate open or shut, compared per capture with ``compare BASE.json OTHER.json ...``
or ``flips --all`` (every capture, not only those whose gates flipped).

``run`` is bench/measure_adt_accuracy.py (``--no-exports``) with two module attributes
wrapped to log what its report does not hold: whether a family is a composite (its gate is
COMPOSITE_MIN_GAIN, else MIN_GAIN) and the shares of the low-level parts the decomposition
found (prior_components.components), and the candidates' overlap fractions that INSIDE
thresholds (the same on every subject: generic tables).  About 5-10 CPU-s a capture plus the neutral fit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

from _overrides import applied, parse_set  # noqa: E402

_PARTS: dict = {}
_INSIDE: dict = {}
_CURRENT: list = [None]


def _overrides(argv) -> tuple[list, list]:
    """argv without its ``--set MODULE.ATTR=VALUE`` pairs, and those as (module, attr, value)."""
    rest, sets = [], []
    it = iter(argv)
    for a in it:
        if a == "--set":
            sets.append(parse_set(next(it)))
        else:
            rest.append(a)
    return rest, sets


def _overlaps(generic, own, n) -> dict:
    """{low-level table: the fraction of its motion on the composite's vertices}, the quantity
    prior_components.INSIDE thresholds (recomputed as components() does; 5 % and over only)."""
    import numpy as np

    from adt_synthesis.prior_patterns import face_mesh, fits, pattern

    on = np.zeros(n, bool)
    on[own.vertices] = True
    out = {}
    for t in generic.tables:
        m = face_mesh(t)
        if t.fap >= 3 and m is not None and len(m.vertices) and fits(m, n):
            e = (pattern(m, n) ** 2).sum(axis=1)
            if e.sum() > 0 and e[on].sum() >= 0.05 * e.sum():
                out[f"{t.fap} {t.name}"] = round(float(e[on].sum() / e.sum()), 4)
    return out


def run(argv) -> int:
    import measure_adt_accuracy as mea

    from adt_synthesis import _scan_steps, prior_components

    chosen0, fit0, comp0 = mea._chosen_prior, _scan_steps.fit_prior, prior_components.components

    def chosen(capture, fit):
        _CURRENT[0] = Path(capture.file).name
        _PARTS[_CURRENT[0]] = []
        return chosen0(capture, fit)

    def components(generic, table, own, n, *a, **kw):
        found = comp0(generic, table, own, n, *a, **kw)
        if table.fap in (1, 2) and own is not None and table.name not in _INSIDE:
            _INSIDE[table.name] = _overlaps(generic, own, n)
        _PARTS.setdefault(_CURRENT[0], []).append(sorted((float(p[4]) for p in found), reverse=True))
        return found

    def fit_prior(prior, *a, **kw):
        x, info = fit0(prior, *a, **kw)
        info["composite"] = prior.parts is not None
        return x, info

    argv, sets = _overrides(argv)
    mea._chosen_prior, _scan_steps.fit_prior, prior_components.components = chosen, fit_prior, components
    try:
        with applied(sets):
            rc = mea.main(argv + ["--no-exports"])
    finally:
        mea._chosen_prior, _scan_steps.fit_prior, prior_components.components = chosen0, fit0, comp0
    out = Path(argv[argv.index("-o") + 1])
    rep = json.loads(out.read_text())
    for name, r in rep.get("scans", {}).items():
        r["part_shares"] = _PARTS.get(name)
    rep["inside_overlaps"] = _INSIDE
    out.write_text(json.dumps(rep, indent=1) + "\n")
    return rc


def _gain(a, b):
    return None if a is None or b is None or a <= 0 else 1.0 - b / a


def rows(reports: dict) -> list[dict]:
    out = []
    for seed, path in reports.items():
        rep = json.loads(Path(path).read_text())
        for name, r in rep.get("scans", {}).items():
            pf, cs = r.get("prior_fit") or {}, r.get("color_slide") or {}
            pose, wide = pf.get("pose") or {}, pf.get("wide") or {}
            row = {"seed": seed, "capture": name.replace("_scan.ply", "").replace("_scan", ""),
                   "error_mm": r["mean_error_mm"], "moving_mm": r.get("moving_mean_error_mm"),
                   "floor_mm": (r.get("prior_floor") or {}).get("floor_mm"),
                   "composite": pf.get("composite"), "gain": _gain(pf.get("score_start"), pf.get("score")),
                   "kept": pf.get("accepted"),
                   "wide_share": pf.get("wide_share", wide.get("wide_share")),
                   "wide_kept": "wide_share" in pf and pf.get("accepted"),
                   "pose_gain": _gain(pose.get("score_start"), pose.get("score")), "pose_mm": pose.get("shift_mm"),
                   "pose_deg": pose.get("turn_deg"), "pose_kept": pose.get("accepted"),
                   "color_gain": _gain(*(cs.get("color_loss") or [None, None])),
                   "color_agree": cs.get("color_agreement"), "color_kept": cs.get("accepted"),
                   "color_passes": cs.get("passes"), "registration": r.get("registration"),
                   "part_shares": [s for ss in (r.get("part_shares") or []) for s in ss]}
            out.append(row)
    return out


def _p(x, fmt="{:.1%}"):
    return "-" if x is None else fmt.format(x)


def _yn(x):
    return "-" if x is None else ("kept" if x else "refused")


def tables(rs: list[dict]) -> str:
    lines = ["| seed | capture | error / moving / floor mm | family gain (gate) | wide share | pose gain, mm, deg | "
             "colour gain, agreement | registration |", "|---|---|---|---|---|---|---|---|"]
    for r in sorted(rs, key=lambda r: (r["capture"], r["seed"])):
        gate = "wide" if r["wide_kept"] else ("composite" if r["composite"] else "family")
        lines.append(
            f"| {r['seed']} | {r['capture']} | {r['error_mm']:.3f} / {_p(r['moving_mm'], '{:.3f}')} / "
            f"{_p(r['floor_mm'], '{:.3f}')} | {_p(r['gain'])} {gate} {_yn(r['kept'])} | "
            f"{_p(r['wide_share'], '{:.2f}')}{' kept' if r['wide_kept'] else ''} | "
            f"{_p(r['pose_gain'])}, {_p(r['pose_mm'], '{:.2f}')}, {_p(r['pose_deg'], '{:.2f}')} {_yn(r['pose_kept'])} | "
            f"{_p(r['color_gain'])}, {_p(r['color_agree'], '{:.2f}')} {_yn(r['color_kept'])} | {r['registration']} |")
    return "\n".join(lines) + "\n" + summary(rs)


def _span(xs, fmt="{:.1%}"):
    xs = [x for x in xs if x is not None]
    return f"{fmt.format(min(xs))} .. {fmt.format(max(xs))} ({len(xs)})" if xs else "- (0)"


def summary(rs: list[dict]) -> str:
    fam = [r for r in rs if r["gain"] is not None and not r["composite"] and not r["wide_kept"]]
    comp = [r for r in rs if r["gain"] is not None and r["composite"]]
    pose = [r for r in rs if r["pose_gain"] is not None]
    col = [r for r in rs if r["color_gain"] is not None]
    wide = [r for r in rs if r["wide_share"] is not None]
    motions = sorted({r["capture"].rsplit("_", 1)[0] for r in rs if r["part_shares"]})
    shares = {m: sorted({round(s, 6) for r in rs if r["capture"].rsplit("_", 1)[0] == m for s in r["part_shares"]})
              for m in motions}
    out = ["", "| gate | kept: range (n) | refused: range (n) |", "|---|---|---|",
           f"| family gain (MIN_GAIN) | {_span([r['gain'] for r in fam if r['kept']])} | "
           f"{_span([r['gain'] for r in fam if not r['kept']])} |",
           f"| composite gain (COMPOSITE_MIN_GAIN) | {_span([r['gain'] for r in comp if r['kept']])} | "
           f"{_span([r['gain'] for r in comp if not r['kept']])} |",
           f"| pose gain (POSE_MIN_GAIN) | {_span([r['pose_gain'] for r in pose if r['pose_kept']])} | "
           f"{_span([r['pose_gain'] for r in pose if not r['pose_kept']])} |",
           f"| pose shift mm (POSE_MAX_MM) | {_span([r['pose_mm'] for r in pose if r['pose_kept']], '{:.2f}')} | "
           f"{_span([r['pose_mm'] for r in pose if not r['pose_kept']], '{:.2f}')} |",
           f"| pose turn deg (POSE_MAX_DEG) | {_span([r['pose_deg'] for r in pose if r['pose_kept']], '{:.2f}')} | "
           f"{_span([r['pose_deg'] for r in pose if not r['pose_kept']], '{:.2f}')} |",
           f"| wide share (WIDE_SHARE) | {_span([r['wide_share'] for r in wide if r['wide_kept']], '{:.2f}')} | "
           f"{_span([r['wide_share'] for r in wide if not r['wide_kept']], '{:.2f}')} |",
           f"| colour gain (color_slide MIN_GAIN) | {_span([r['color_gain'] for r in col if r['color_kept']])} | "
           f"{_span([r['color_gain'] for r in col if not r['color_kept']])} |",
           ""] + [f"Part shares the decomposition found for {m} (all seeds and amplitudes, >= CORRECTION_MIN_SHARE): "
                  + ", ".join(f"{s:.2%}" for s in shares[m]) for m in motions]
    return "\n".join(out) + "\n"


def compare(base: str, others: list[str]) -> str:
    """Per capture: the error of the baseline and of each variant run, and what its gates kept."""
    b = {r["capture"]: r for r in rows({"base": base})}
    vs = [{r["capture"]: r for r in rows({o: o})} for o in others]
    k = _gates
    lines = ["| capture | base mm (gates) | " + " | ".join(Path(o).stem for o in others) + " |",
             "|---|---|" + "---|" * len(others)]
    for c in sorted(b):
        cells = [f"{v[c]['error_mm']:.3f} ({k(v[c])})" if c in v else "-" for v in vs]
        lines.append(f"| {c} | {b[c]['error_mm']:.3f} ({k(b[c])}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n(F/f family fit kept/refused, W/w wide copy, P/p pose kept/refused, C/c colour step kept/refused)\n"


def _gates(r) -> str:
    """F/f family fit kept/refused, W/w its wide copy (cheek lifts only), P/p pose, C/c colour."""
    return (("F" if r["kept"] else "f") + ("" if r["wide_share"] is None else "W" if r["wide_kept"] else "w")
            + ("P" if r["pose_kept"] else "p") + ("C" if r["color_kept"] else "c"))


def flips(pairs: list[str]) -> str:
    """The captures whose gates decided differently in a variant run (``SEED=BASE.json:VARIANT.json``
    pairs), with the error of each: what opening or shutting a gate did against the truth.
    ``--all`` first: every capture, for a change that moves no gate (BANDS, SMOOTH)."""
    every = bool(pairs) and pairs[0] == "--all"
    pairs, k = pairs[every:], _gates
    lines = ["| variant | seed | capture | base mm (gates, gain) | variant mm (gates) | change mm |", "|---|---|---|---|---|---|"]
    count: dict = {}
    for pair in pairs:
        seed, _, files = pair.partition("=")
        base, _, other = files.partition(":")
        b = {r["capture"]: r for r in rows({seed: base})}
        for c, v in sorted({r["capture"]: r for r in rows({seed: other})}.items()):
            if c not in b or (k(b[c]) == k(v) and not every):
                continue
            d = v["error_mm"] - b[c]["error_mm"]
            tag = Path(other).stem.rsplit('_', 1)[-1]
            n = count.setdefault(tag, [0, 0, 0])
            n[0 if d < -0.005 else (2 if d > 0.005 else 1)] += 1
            g = ", ".join(f"{n} {_p(b[c][f])}" for n, f in (("family", "gain"), ("pose", "pose_gain"),
                                                           ("colour", "color_gain")))
            lines.append(f"| {tag} | {seed} | {c} | {b[c]['error_mm']:.3f} ({k(b[c])}; {g}) | "
                         f"{v['error_mm']:.3f} ({k(v)}) | {d:+.3f} |")
    return "\n".join(lines) + "\n\n" + "; ".join(f"{t}: {b} better, {e} within 0.005 mm, {w} worse" for t, (b, e, w)
                                            in count.items()) + " (the variant against the baseline)\n"


def main(argv) -> int:
    if argv and argv[0] == "flips":
        print(flips(argv[1:]))
        return 0
    if argv and argv[0] == "compare":
        print(compare(argv[1], argv[2:]))
        return 0
    if argv and argv[0] == "run":
        return run(argv[1:])
    if argv and argv[0] == "tables":
        reports = dict(a.split("=", 1) for a in argv[1:])
        print(tables(rows(reports)))
        seen: dict = {}                      # a property of the generic head: the same on every seed
        for seed, path in reports.items():
            for comp, fr in (json.loads(Path(path).read_text()).get("inside_overlaps") or {}).items():
                seen.setdefault((comp, json.dumps(fr, sort_keys=True)), []).append(seed)
        for (comp, fr), seeds in seen.items():
            print(f"{comp} (seeds {', '.join(seeds)}): share of each candidate's motion on its vertices (INSIDE): "
                  + ", ".join(f"{t} {f:.3f}" for t, f in sorted(json.loads(fr).items(), key=lambda x: -x[1])))
        return 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
