"""units = "auto": the manifest's default; made concrete only where captures need it."""

import pytest

from headmodel.errors import InputError
from subject.manifest import read_manifest
from pipeline.subject_units import resolve_auto_units


def _subject(tmp_path, units_line, captures=False):
    (tmp_path / "scan").mkdir(parents=True)
    (tmp_path / "scan" / "neutral.ply").write_bytes(b"x")
    text = f'name = "a"\n{units_line}\n[neutral]\nscan = "scan/neutral.ply"\n'
    if captures:
        (tmp_path / "c.ply").write_bytes(b"x")
        text += '[[capture]]\nfile = "c.ply"\nfap = "open_jaw"\nvalue = 512\n'
    (tmp_path / "subject.toml").write_text(text)
    return read_manifest(tmp_path)


def test_auto_is_the_default_and_stays_without_captures(tmp_path):
    s = _subject(tmp_path, "")
    assert s.units == "auto" and resolve_auto_units(s) is s


def test_declared_units_are_kept_and_unknown_ones_refused(tmp_path):
    assert _subject(tmp_path / "a", 'units = "cm"').units == "cm"
    with pytest.raises(InputError, match="auto | mm"):
        _subject(tmp_path / "b", 'units = "furlong"')


def test_auto_with_captures_reads_the_unit_from_the_neutral_scan(tmp_path):
    s = _subject(tmp_path, 'units = "auto"', captures=True)
    with pytest.raises(InputError, match="scan"):     # the placeholder scan is no scan
        resolve_auto_units(s, log=lambda m: None)
