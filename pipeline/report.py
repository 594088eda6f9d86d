"""``report.html``: what a build measured, with the pictures people would rather look at.

One self-contained folder: the HTML refers to PNGs beside it (fit previews, the residual
heat map, a contact sheet of every parameter, three-quarter views of a few expressions).
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from pipeline.viewer.report_embed import report_viewer
from headmodel.adt_eval import compile_adt, fap_values
from headmodel.atomic import atomic_write_text
from headmodel.render import add_title, render_scene, save_png

__all__ = ["write_report"]

_SHOWCASE = (("open_jaw", {"open_jaw": 700}), ("joy", {"joy": 63}), ("surprise", {"surprise": 63}),
             ("blink", {"close_t_l_eyelid": 1024, "close_t_r_eyelid": 1024}))


def write_report(out: Path, name: str, scene, adt, metrics: dict, *, backend: str = "auto") -> None:
    """report.html (+ sheet.png, pose_*.png) in folder ``out``, next to the model files."""

    pictures = [(f, cap) for f, cap in (("fit_front.png", "fitted neutral, front"),
                                        ("fit_side.png", "fitted neutral, side"),
                                        ("fit_residual.png", "scan-to-fit residual (mm)"),
                                        ("scan_frame.png", "the scan: frame, unit and head cut found"))
                if (out / f).is_file()]
    poses = _poses(out, scene, adt, backend)
    sheet = _sheet(out, scene, adt, backend)
    body = [f"<h1>HeadForge model: {html.escape(name)}</h1>",
            _figures(pictures), "<h2>Fit</h2>", _table(_fit_rows(metrics))]
    synth = metrics.get("synthesis")
    if synth:
        body += ["<h2>Expression captures</h2>", _table(_capture_rows(synth)),
                 f"<p>{len(synth.get('tables_from_captures', []))} tables from the captures, "
                 f"{len(synth.get('tables_from_generic', []))} from the generic head.</p>"]
    if poses:
        body += ["<h2>Expressions</h2>", _figures(poses)]
    if sheet:
        body += ["<h2>Every parameter at its extremes</h2>", _figures([(sheet, "contact sheet")])]
    body.append(report_viewer(out, name, scene, adt))
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>HeadForge: "
            f"{html.escape(name)}</title><style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}"
            "figure{display:inline-block;margin:6px}img{max-width:100%}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}</style></head><body>"
            + "\n".join(body) + "</body></html>\n")
    atomic_write_text(out / "report.html", page)


def _figures(items) -> str:
    # each picture links to itself: a contact sheet shrunk to the page is opened full size
    return "".join(f"<figure><a href='{html.escape(f)}'><img src='{html.escape(f)}' alt='{html.escape(c)}'></a>"
                   f"<figcaption>{html.escape(c)}</figcaption></figure>" for f, c in items)


def _table(rows) -> str:
    return "<table>" + "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                               for r in rows) + "</table>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, dict):
        return ", ".join(f"{k} ({', '.join(_fmt(y) for y in x.values())})" if isinstance(x, dict)
                         else f"{k} {_fmt(x)}" for k, x in v.items() if not isinstance(x, list))
    return str(v)


def _fit_rows(metrics: dict):
    rows = [("metric", "value")]
    for k, v in metrics.items():
        if k in ("synthesis", "scan_to_model") or isinstance(v, list):
            continue
        rows.append((k, _fmt(v)))
    return rows


def _capture_rows(synth: dict):
    rows = [("capture", "kind", "parameter", "value", "largest Face motion (mm)",
             "scan-to-fit median (mm, scan the skin covers)", "registration", "seconds")]
    for f, c in synth.get("captures", {}).items():
        med = c.get("scan_to_fit_mm", {}).get("median", "") if isinstance(c.get("scan_to_fit_mm"), dict) else ""
        motion = (c.get("max_motion_mm") or {}).get("Face", "")
        how = c.get("registration", "same topology") + (f" (left out: {c['left_out']})" if c.get("left_out") else "")
        rows.append((f, c.get("kind", ""), c.get("name", ""), c.get("value", ""), _fmt(motion), _fmt(med),
                     how, _fmt(float(c.get("seconds", 0.0)))))
    return rows


def _poses(out: Path, scene, adt, backend) -> list[tuple[str, str]]:
    compiled = compile_adt(adt, scene)
    shown = []
    for label, values in _SHOWCASE:
        try:
            fv = fap_values(values)
        except ValueError:
            continue
        if not np.any(compiled.weights(fv)) and not compiled.transform_fields(fv):
            continue
        posed = compiled.apply(scene, fv)
        img = render_scene(posed, "three_quarter", size=(320, 320), backend=backend, base_dir=out)
        f = f"pose_{label}.png"
        save_png(out / f, add_title(img, label))
        shown.append((f, label))
    return shown


def _sheet(out: Path, scene, adt, backend) -> str | None:
    try:
        from pipeline.commands_play import contact_sheet_image
    except ImportError:
        return None

    # 3 parameters a row: 1440 pixels, about the page's width, so the labels stay readable
    save_png(out / "sheet.png", contact_sheet_image(scene, adt, base_dir=out, backend=backend, per_row=3))
    return "sheet.png"
