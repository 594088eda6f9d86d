"""Many subjects at once on Dask: a local cluster, or the one DASK_SCHEDULER_ADDRESS names.

Each subject is built (or only fitted) in its own task; a subject that fails is reported
and the others finish.  Subjects with a ``truth/`` folder (synthetic test heads) are also
evaluated against it, so a batch over ``headforge synth`` output is an accuracy run.
``OUTROOT/summary.json`` holds one row per subject.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from pathlib import Path

from pipeline.dask_connect import DEFAULT_CONNECT_TIMEOUT_S, DaskOptions, lost_scheduler_error, open_client
from headmodel.atomic import atomic_write_text
from headmodel.errors import InputError
from pipeline.output_check import check_output_dir

__all__ = ["find_subjects", "process_subject", "run_batch"]


def find_subjects(root: Path) -> list[Path]:
    """Subject directories under ``root`` (``root`` itself if it is one), sorted."""
    root = Path(root)
    if (root / "subject.toml").is_file():
        return [root]
    return sorted(p.parent for p in root.glob("*/subject.toml"))


def process_subject(subject: str, out: str, mode: str = "build", evaluate: bool = True) -> dict:
    """One subject, run inside a worker: never raises, returns a summary row."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")

    t0 = time.perf_counter()
    row = {"subject": Path(subject).name, "out": out, "ok": False}
    try:
        from pipeline.build import build_subject, fit_subject

        run = build_subject if mode == "build" else fit_subject
        metrics = run(Path(subject), Path(out), log=lambda *_: None)
        row.update(ok=True, fit_scan_to_fit_median_mm=_get(metrics, "scan_to_fit_mm", "median"))
        truth = Path(subject) / "truth"
        if evaluate and truth.is_dir():
            from pipeline.evaluate import evaluate as evaluate_model, write_report

            rep = evaluate_model(Path(out), truth, heatmap=Path(out) / "evaluation_heatmap.png")
            write_report(rep, Path(out) / "evaluation.json")
            row["face_fit_to_truth_median_mm"] = _get(rep, "face_fit_to_truth_mm", "median")
            row["face_fit_to_truth_p95_mm"] = _get(rep, "face_fit_to_truth_mm", "p95")
            row["feature_point_median_mm"] = _get(rep, "feature_point_error_stats_mm", "median")
    except InputError as e:
        row["error"] = str(e)
    except Exception as e:  # a broken subject must not stop the batch: report it
        row["error"] = f"{type(e).__name__}: {e}"
        row["traceback"] = traceback.format_exc(limit=8)
    row["seconds"] = time.perf_counter() - t0
    return row


def _get(d: dict, key: str, stat: str):
    v = d.get(key)
    return v.get(stat) if isinstance(v, dict) else None


def run_batch(root: Path, outroot: Path, *, mode: str = "build", workers: int | None = None,
              evaluate: bool = True, log=print, connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S) -> list[dict]:
    """Process every subject under ``root`` into ``outroot/<name>``; returns the rows.

    ``outroot`` is made only once the Dask client is up, so a scheduler that cannot be
    reached (named within ``connect_timeout_s``) leaves nothing behind."""
    from dask.distributed import as_completed

    if not Path(root).is_dir():
        raise InputError("no such folder (expected a folder of subject directories)", path=root)
    subjects = find_subjects(root)
    if not subjects:
        raise InputError("no subject directories (*/subject.toml) here", path=root)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    outroot = check_output_dir(outroot, replaced=False)
    opts = DaskOptions.from_env(workers=workers, connect_timeout_s=connect_timeout_s)
    client, cluster = open_client(opts, len(subjects), log)
    rows = []
    try:
        outroot.mkdir(parents=True, exist_ok=True)
        futures = [client.submit(process_subject, str(s), str(outroot / s.name), mode, evaluate,
                                 key=f"subject-{s.name}", pure=False) for s in subjects]
        try:
            for k, fut in enumerate(as_completed(futures), start=1):
                row = _row(fut)
                rows.append(row)
                state = "ok" if row["ok"] else f"FAILED: {row.get('error', '')}"
                log(f"[{k}/{len(subjects)}] {row['subject']} ({row['seconds']:.1f} s): {state}")
        except (OSError, TimeoutError) as e:           # the scheduler went away
            raise lost_scheduler_error(opts, e) from None
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows.sort(key=lambda r: r["subject"])
    atomic_write_text(outroot / "summary.json", json.dumps(rows, indent=1) + "\n")
    return rows


def _row(fut) -> dict:
    """The future's summary row; a task Dask itself lost (its worker killed, say, by the
    out-of-memory killer) is that subject's failure, not the batch's."""
    try:
        return fut.result()
    except (OSError, TimeoutError):
        raise
    except Exception as e:
        name = str(fut.key).removeprefix("subject-")
        return {"subject": name, "ok": False, "seconds": 0.0,
                "error": f"Dask lost the task ({type(e).__name__}: {str(e).strip()[:200]})"}
