"""``headforge synth -n N --seed S -o DIR``: synthetic subjects with ground truth.

Subject k of a batch is named ``synth_<seed+k>`` (four digits) and made from seed ``S + k``,
so any one of them can be remade alone with ``-n 1 --seed S+k``.  A subject that fails is
reported and the batch goes on; the exit status is 1 when any failed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app

__all__ = ["PhotoOptions", "SynthOptions", "settings_from_options", "synth"]


def _amplitudes(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise InputError(f"--amplitudes must be comma-separated fractions, got {text!r}") from None
    if not vals or not all(0 < v <= 1 for v in vals):
        raise InputError(f"--amplitudes must be fractions in (0, 1], got {text!r}")
    return vals


@dataclass(frozen=True)
class PhotoOptions:
    """The photo options of ``headforge synth``: size 'WIDTHxHEIGHT' or None (2000x1500);
    paint '#RRGGBB' or None (dark blue); clothing: a shirt on the shoulders; lens_k1: the
    lenses' radial distortion (OpenCV k1, stated in photos/cameras.json); shadows: the key
    light casts shadows, soft over light_radius_deg (0: hard)."""

    size: str | None = None
    paint: str | None = None
    clothing: bool = False
    lens_k1: float = 0.0
    shadows: bool = False
    light_radius_deg: float = 0.0


def _photo_settings(o: PhotoOptions):
    """synth.photos.PhotoSettings from PhotoOptions (InputError on a bad one)."""
    from synth.photos import PhotoSettings

    if not -0.5 <= o.lens_k1 <= 0.5:
        raise InputError(f"--lens-k1 must be in -0.5..0.5, got {o.lens_k1}")
    if not 0.0 <= o.light_radius_deg <= 30.0:
        raise InputError(f"--light-radius-deg must be in 0..30, got {o.light_radius_deg}")
    if o.light_radius_deg and not o.shadows:
        raise InputError("--light-radius-deg softens the shadows: it needs --shadows")
    s = replace(PhotoSettings(), clothing=o.clothing, lens_k1=o.lens_k1, shadows=o.shadows,
                light_radius_deg=o.light_radius_deg)
    if o.size:
        try:
            w, h = (int(x) for x in o.size.lower().split("x"))
        except ValueError:
            raise InputError(f"--photo-size must be WIDTHxHEIGHT, got {o.size!r}") from None
        if not (64 <= w <= 8000 and 64 <= h <= 8000):
            raise InputError(f"--photo-size must be 64..8000 pixels per side, got {o.size!r}")
        s = replace(s, size=(w, h))
    if o.paint:
        hexa = o.paint.lstrip("#")
        if len(hexa) != 6 or any(c not in "0123456789abcdefABCDEF" for c in hexa):
            raise InputError(f"--paint must be a colour #RRGGBB, got {o.paint!r}")
        s = replace(s, paint_color=tuple(int(hexa[i:i + 2], 16) / 255.0 for i in (0, 2, 4)))
    return s


@dataclass(frozen=True)
class SynthOptions:
    """The options of ``headforge synth`` as typed (checked by settings_from_options): each field
    is the value of the --option of its name (scanner: --scanner, scan_step_deg: --scan-step-deg,
    ...); photos False is --no-photos, capture_scans False --no-capture-scans; photo: the photo
    options."""

    scanner: str
    photos: bool
    amplitudes: str
    keys: str | None
    photo_format: str
    neutral: str
    capture_files: str
    capture_scans: bool
    landmarks: bool
    scan_step_deg: float | None
    photo: PhotoOptions = PhotoOptions()
    export_digits: int | None = None
    export_formats: str = "obj,wrl"
    dense: int = 12


def settings_from_options(o: SynthOptions):
    """SynthSettings from the command-line options (InputError on a bad one)."""

    from headmodel.makehuman.expressions import CAPTURE_RANGES
    from synth.scanner import KINDS, ScannerSettings
    from synth.subject import SynthSettings

    if o.scanner not in KINDS:
        raise InputError(f"--scanner must be one of {', '.join(KINDS)}, got {o.scanner!r}")
    for opt, val, allowed in (("--photo-format", o.photo_format, ("png", "jpg")), ("--neutral", o.neutral, ("scan", "photos")),
                              ("--capture-files", o.capture_files, ("export", "scan"))):
        if val not in allowed:
            raise InputError(f"{opt} must be one of {', '.join(allowed)}, got {val!r}")
    fmts = tuple(f.strip() for f in o.export_formats.split(",") if f.strip())
    if not fmts or any(f not in ("obj", "wrl") for f in fmts):
        raise InputError(f"--export-formats must be obj, wrl or both, got {o.export_formats!r}")
    if o.export_digits is not None and not 4 <= o.export_digits <= 17:
        raise InputError(f"--export-digits must be 4..17, got {o.export_digits}")
    s = SynthSettings(amplitudes=_amplitudes(o.amplitudes), photo_format=o.photo_format, neutral=o.neutral,
                      capture_files=o.capture_files, landmarks=o.landmarks, export_digits=o.export_digits,
                      export_formats=fmts, dense=o.dense)
    if not 1 <= o.dense <= 200:
        raise InputError(f"--dense must be 1..200, got {o.dense}")
    sc = ScannerSettings(kind=o.scanner)
    if o.scan_step_deg is not None:
        sc = replace(sc, angular_step_deg=o.scan_step_deg, vertical_step_mm=o.scan_step_deg * 1.6)
    s = replace(s, scanner=sc)
    if not o.capture_scans:
        s = replace(s, capture_scanner=None)
    if not o.photos:
        if o.neutral == "photos":
            raise InputError("--neutral photos needs photos (drop --no-photos)")
        s = replace(s, photos=None)
    elif o.photo != PhotoOptions():
        s = replace(s, photos=_photo_settings(o.photo))
    if o.keys:
        ks = tuple(k.strip() for k in o.keys.split(",") if k.strip())
        known = set(CAPTURE_RANGES) | {"expression:joy", "viseme:aa"}
        bad = [k for k in ks if k not in known]
        if bad:
            raise InputError(f"--keys: no synthetic motion {', '.join(bad)} (have: {', '.join(sorted(known))})")
        s = replace(s, keys=ks)
    return s


@app.command()
def synth(
    n: int = typer.Option(1, "-n", help="number of subjects"),
    seed: int = typer.Option(0, "--seed", help="seed of the first subject (subject k uses seed + k)"),
    output: Path = typer.Option(..., "-o", "--output", help="folder the subject folders go into"),
    scanner: str = typer.Option("cylindrical", "--scanner", help="cylindrical | structured_light"),
    photos: bool = typer.Option(True, "--photos/--no-photos", help="render front and side photos"),
    amplitudes: str = typer.Option("0.33,0.67,1.0", "--amplitudes", help="capture amplitudes, fractions of range"),
    keys: str = typer.Option(None, "--keys", help="motions to capture, comma-separated (default: all)"),
    photo_format: str = typer.Option("png", "--photo-format", help="png | jpg"),
    photo_size: str = typer.Option(None, "--photo-size", help="WIDTHxHEIGHT (default 2000x1500)"),
    paint: str = typer.Option(None, "--paint", help="the grid's paint in the photos, #RRGGBB (default dark blue)"),
    clothing: bool = typer.Option(False, "--clothing", help="a shirt on the shoulders in the photos"),
    lens_k1: float = typer.Option(0.0, "--lens-k1", help="the photos' radial lens distortion, OpenCV k1 (< 0 barrel)"),
    shadows: bool = typer.Option(False, "--shadows", help="the photos' key light casts shadows (nose, brow, jaw)"),
    light_radius_deg: float = typer.Option(0.0, "--light-radius-deg", help="with --shadows: the key light's angular radius, soft edges (default 0: hard)"),
    neutral: str = typer.Option("scan", "--neutral", help="what subject.toml uses as neutral: scan | photos"),
    capture_files: str = typer.Option("export", "--capture-files", help="captures listed in subject.toml: export | scan"),
    capture_scans: bool = typer.Option(True, "--capture-scans/--no-capture-scans", help="scan every capture"),
    landmarks: bool = typer.Option(False, "--landmarks", help="write scan/landmarks.json (true feature points)"),
    scan_step_deg: float = typer.Option(None, "--scan-step-deg", help="cylindrical scanner resolution (default 0.5)"),
    export_digits: int = typer.Option(None, "--export-digits", help="significant digits of capture exports (default exact)"),
    export_formats: str = typer.Option("obj,wrl", "--export-formats", help="capture exports: obj, wrl or both"),
    dense: int = typer.Option(12, "--dense", help="dense truth amplitudes per side of each motion's range"),
    name: str = typer.Option(None, "--name", help="folder name (only with -n 1; default synth_<seed>)"),
) -> None:
    """Synthetic subjects with ground truth (subject.toml, scan, photos, captures, truth/)."""
    import os

    # the generator's matrices are (N, 3) x (3, 3): BLAS threads only fight over the cores
    # (2-3x slower wall time on a busy 2-core machine); set OPENBLAS_NUM_THREADS to override
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from synth.subject import make_subject

    from pipeline.output_check import check_output_dir

    if n < 1:
        raise InputError(f"-n must be at least 1, got {n}")
    check_output_dir(output, replaced=False)
    if name is not None and n != 1:
        raise InputError("--name needs -n 1")
    photo = PhotoOptions(photo_size, paint, clothing, lens_k1, shadows, light_radius_deg)
    s = settings_from_options(SynthOptions(scanner, photos, amplitudes, keys, photo_format, neutral, capture_files,
                                           capture_scans, landmarks, scan_step_deg, photo, export_digits,
                                           export_formats, dense))
    failed = []
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), transient=False) as progress:
        task = progress.add_task("subjects", total=n)
        for k in range(n):
            subject_seed = seed + k
            sname = name or f"synth_{subject_seed:04d}"

            def stage(label: str, sname=sname) -> None:
                progress.update(task, description=f"{sname}: {label}")

            try:
                path, times = make_subject(output, sname, subject_seed, s, on_stage=stage)
                progress.console.print(f"wrote {path} ({sum(times.values()):.1f} s: "
                                       + ", ".join(f"{k} {v:.1f}" for k, v in times.items()) + ")")
            except InputError:
                raise
            except Exception as e:  # one bad subject must not stop the batch
                failed.append(sname)
                progress.console.print(f"[red]failed[/red] {sname}: {type(e).__name__}: {e}")
            progress.advance(task)
    if failed:
        typer.echo(f"{len(failed)} of {n} subjects failed: {', '.join(failed)}", err=True)
        raise typer.Exit(1)
