"""Checks of a command's output location, made before any work starts.

A build takes a minute and a batch hours: finding only at the end that ``-o`` names a place
that cannot be written (a missing or read-only folder, a folder where a file is wanted, the
working folder itself) loses all of it.  Each check raises :class:`InputError` naming the
path and the reason, so the command line ends in one line and exit status 2.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from headmodel.errors import InputError
from pipeline.failure_lines import os_error_hint

__all__ = ["check_output_file", "check_output_dir", "check_model_dir", "check_backend", "kept_files"]


def _writable_parent(path: Path) -> None:
    """The nearest existing ancestor of ``path`` must be a folder this process may write."""
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"cannot write here: {parent} is not a folder", path=path)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write here: folder {parent} is not writable", path=path)
    # os.access says yes to root everywhere, and pseudo file systems (/proc, /sys) refuse
    # new files whatever the mode bits say: try it
    try:
        fd, probe = tempfile.mkstemp(prefix=".headforge-probe-", dir=parent)   # unique per thread too
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        hint = os_error_hint(e)
        raise InputError(f"cannot write here: folder {parent} refuses new files ({e.strerror}"
                         f"{'; ' + hint if hint else ''})", path=path) from None


def check_output_file(path: str | Path, suffixes: tuple[str, ...] | None = None) -> Path:
    """``path`` can be written as a file: not an existing folder, its folder writable (made
    on demand), and its suffix one of ``suffixes`` (lower case, with the dot) when given."""
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"expected a file ending in {' or '.join(suffixes)}", path=path)
    if path.is_dir():
        raise InputError("is a folder; expected a file name", path=path)
    _writable_parent(path)
    return path


def check_output_dir(path: str | Path, replaced: bool = True) -> Path:
    """``path`` can be made (or, ``replaced``, swapped in whole) as a folder: not an existing
    file, its parent writable; a folder swapped in whole (a model, frames) must not be the
    working folder or one that holds it, since it is replaced by renaming.  A folder only
    added to (batch, synth roots) may be the working folder."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError("is a file; expected a folder", path=path)
    here, target = Path.cwd().resolve(), path.resolve()
    if replaced and (target == here or target in here.parents):
        raise InputError("is the working folder or holds it; name a folder below it (-o out/model)",
                         path=path)
    if path.is_dir() and not replaced:
        _writable_parent(path / "x")
    else:
        _writable_parent(path)
    return path


def check_model_dir(path: str | Path) -> Path:
    """:func:`check_output_dir` for a model folder, which a build replaces as a whole: an
    existing folder must be empty or a HeadForge output (``metrics.json``), so files of the
    user's are never swept away with it."""
    path = check_output_dir(path)
    visible = [p for p in path.iterdir() if not p.name.startswith(".")] if path.is_dir() else []
    if visible and not (path / "metrics.json").is_file():
        names = sorted(p.name for p in visible)
        shown = ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")
        raise InputError(f"the folder holds files that are not a HeadForge model ({shown}); "
                         "refusing to replace it (name a new or empty folder)", path=path)
    return path


def check_backend(backend: str) -> str:
    """A renderer name the machine can run (``auto``, ``numpy``, ``open3d``), or InputError."""
    from headmodel.render import BACKENDS, resolve_backend

    if backend not in BACKENDS:
        raise InputError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    try:
        resolve_backend(backend)
    except RuntimeError as e:
        raise InputError(f"--backend {backend}: {e}") from None
    return backend


# what a build writes (besides the files named after the model) and what is written into a
# model folder after it (headforge evaluate, batch): none of it is the user's to keep
_BUILD_FILES = ("metrics.json", "report.html", "sheet.png", "iris.png", "skin.png", "fit_front.png",
                "fit_side.png", "fit_residual.png", "evaluation.json", "evaluation_heatmap.png", "viewer")
_MODEL_SUFFIXES = (".wrl", ".adt", ".fdt.wrl", "_skin.png")


def kept_files(model_dir: Path) -> list[Path]:
    """The entries of an existing model folder that are not a build's own output (a user's
    notes, posed heads saved beside the model, even ones named after it): a rebuild carries
    them into the new folder.  The build's own files are named exactly: ``<name>.wrl``,
    ``.adt``, ``.fdt.wrl``, ``<name>_skin.png`` (``metrics.json`` "subject"), the report's
    pictures and the evaluation; HeadForge's temporary names (``.<folder>.*``,
    ``.headforge-probe-*``) are not kept either."""
    from pipeline.model_dir import metrics_name

    model_dir = Path(model_dir)
    if not (model_dir / "metrics.json").is_file():
        return []
    name = metrics_name(model_dir)
    own = set(_BUILD_FILES) | ({f"{name}{s}" for s in _MODEL_SUFFIXES} if name else set())
    temporary = (f".{model_dir.name}.", ".headforge-probe-")
    return [p for p in sorted(model_dir.iterdir())
            if p.name not in own and not (p.name.startswith("pose_") and p.suffix == ".png")
            and not p.name.startswith(temporary)]
