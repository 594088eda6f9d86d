"""Are two model folders the same, timings aside?  (A refactoring's byte-identity check.)

    .venv/bin/python tools/compare_model_dirs.py BEFORE_DIR AFTER_DIR

Every file but metrics.json and report.html must be byte-identical (sha256).  metrics.json is
compared with its timing keys (``*_seconds``, ``*_s``, ``seconds``) removed; report.html outside
its table cells, and cell by cell, where only cells that are plain numbers (the timing columns)
may differ.  Exit 0 when the folders agree, 1 otherwise; one line per finding.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path

TIMED = ("metrics.json", "report.html")


def _strip(o):
    if isinstance(o, dict):
        return {k: _strip(v) for k, v in o.items() if not (k.endswith(("_seconds", "_s")) or k == "seconds")}
    return [_strip(v) for v in o] if isinstance(o, list) else o


def _cells(path: Path):
    h = path.read_text()
    return re.findall(r"<td>(.*?)</td>", h), re.sub(r"<td>[^<]*</td>", "<td></td>", h)


def main(argv: list[str]) -> int:
    a, b = Path(argv[0]), Path(argv[1])
    names = sorted({p.name for p in a.iterdir()} | {p.name for p in b.iterdir()})
    bad = 0
    for n in names:
        if not (a / n).is_file() or not (b / n).is_file():
            print(f"{n}: only in {'the first' if (a / n).is_file() else 'the second'} folder")
            bad += 1
        elif n not in TIMED and hashlib.sha256((a / n).read_bytes()).digest() != hashlib.sha256((b / n).read_bytes()).digest():
            print(f"{n}: bytes differ")
            bad += 1
    if (a / "metrics.json").is_file() and (b / "metrics.json").is_file():
        same = _strip(json.loads((a / "metrics.json").read_text())) == _strip(json.loads((b / "metrics.json").read_text()))
        print(f"metrics.json without timings: {'identical' if same else 'DIFFERENT'}")
        bad += not same
    if (a / "report.html").is_file() and (b / "report.html").is_file():
        (ca, sa), (cb, sb) = _cells(a / "report.html"), _cells(b / "report.html")
        number = re.compile(r"[0-9.]+( s)?|([a-z_]+_s [0-9.e+-]+(, )?)+")
        other = [(x, y) for x, y in zip(ca, cb) if x != y and not (number.fullmatch(x) and number.fullmatch(y))]
        same = sa == sb and len(ca) == len(cb) and not other
        print(f"report.html apart from timing cells: {'identical' if same else 'DIFFERENT'} {other[:3]}")
        bad += not same
    print(f"{len(names)} files compared: {'the same' if not bad else f'{bad} differences'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
