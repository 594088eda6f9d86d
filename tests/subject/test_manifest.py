"""subject.toml: validation before any work, precise errors, round trip, fuzzing."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, strategies as st

from headmodel.errors import InputError
from subject.manifest import Board, Capture, Photos, Subject, read_manifest, write_manifest, manifest_text


def _tree(root: Path, *files: str) -> Path:
    for f in files:
        (root / f).parent.mkdir(parents=True, exist_ok=True)
        (root / f).write_bytes(b"x")
    return root


GOOD = """\
name = "alice"
units = "cm"
[neutral]
scan = "scan/neutral.ply"
landmarks = "scan/landmarks.json"
[[capture]]
file = "captures/open_jaw_512.obj"
fap = "open_jaw"
value = 512
[[capture]]
file = "captures/joy_40.ply"
expression = "joy"
value = 40
[[capture]]
file = "captures/aa.wrl"
viseme = "aa"
value = 63
"""


def _good(tmp_path: Path) -> Path:
    _tree(tmp_path, "scan/neutral.ply", "scan/landmarks.json", "captures/open_jaw_512.obj",
          "captures/joy_40.ply", "captures/aa.wrl")
    (tmp_path / "subject.toml").write_text(GOOD)
    return tmp_path


def test_good_manifest_reads(tmp_path):
    s = read_manifest(_good(tmp_path))
    assert s.name == "alice" and s.units == "cm" and s.unit_mm == 10.0
    assert s.neutral_scan == tmp_path.resolve() / "scan/neutral.ply"
    assert s.neutral_photos is None and s.landmarks.name == "landmarks.json"
    assert [(c.kind, c.fap, c.name, c.value) for c in s.captures] == [
        ("fap", 3, "open_jaw", 512.0), ("expression", 2, "joy", 40.0), ("viseme", 1, "aa", 63.0)]


@pytest.mark.parametrize("old, new, words, line", [
    ('units = "cm"', 'units = "furlong"', "units must be one of", 2),
    ('landmarks = "scan/landmarks.json"', 'landmark = "scan/landmarks.json"', "unknown key 'landmark'", 5),
    ('scan = "scan/neutral.ply"', 'scan = "scan/missing.ply"', "no such file", 4),
    ("value = 512", "value = 2161", "outside twice its usable range", 9),
    ("value = 512", "value = -1", "outside twice its usable range", 9),
    ("value = 40", "value = 64", "intensity must be 0..63", 13),
    ('fap = "open_jaw"', 'fap = "open_yaw"', "unknown FAP 'open_yaw'", 8),
    ('expression = "joy"', 'expression = "glee"', "unknown expression", 12),
    ('fap = "open_jaw"', 'fap = 2', "expression parameter", 8),
    ('value = 63', 'value = "loud"', "value must be a number", 17),
    ('name = "alice"', 'name = "../x"', "name must be a word", 1),
    ('landmarks = "scan/landmarks.json"', 'landmarks = "scan/landmarks.json"\nmarks = "dots"',
     "marks must be true or false", 6),
])
def test_bad_manifest_names_file_and_line(tmp_path, old, new, words, line):
    root = _good(tmp_path)
    assert old in GOOD
    (root / "subject.toml").write_text(GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as e:
        read_manifest(root)
    msg = str(e.value)
    assert words in msg
    assert msg.startswith(f"{root / 'subject.toml'}:{line}: "), msg


def test_skin_marks_are_asked_for_in_the_neutral_table(tmp_path):
    root = _good(tmp_path)
    assert read_manifest(root).marks is False
    (root / "subject.toml").write_text(GOOD.replace("[neutral]\n", "[neutral]\nmarks = true\n"))
    s = read_manifest(root)
    assert s.marks is True and "marks = true" in manifest_text(s)


def test_a_photo_subject_may_say_its_face_is_not_symmetric(tmp_path):
    root = _good(tmp_path)
    _tree(root, "photos/front.png", "photos/side.png")
    photos = GOOD.replace('scan = "scan/neutral.ply"\n', 'photos = { front = "photos/front.png", side = "photos/side.png" }\n')
    (root / "subject.toml").write_text(photos)
    assert read_manifest(root).symmetric is True
    (root / "subject.toml").write_text(photos.replace("[neutral]\n", "[neutral]\nsymmetric = false\n"))
    s = read_manifest(root)
    assert s.symmetric is False and "symmetric = false" in manifest_text(s)
    (root / "subject.toml").write_text(photos.replace("[neutral]\n", '[neutral]\nsymmetric = "no"\n'))
    with pytest.raises(InputError, match="symmetric must be true or false"):
        read_manifest(root)
    # a scan sees both halves: the key would do nothing there
    (root / "subject.toml").write_text(GOOD.replace("[neutral]\n", "[neutral]\nsymmetric = false\n"))
    with pytest.raises(InputError, match="photos only"):
        read_manifest(root)


def test_scan_and_photos_are_exclusive(tmp_path):
    root = _good(tmp_path)
    _tree(root, "photos/front.png", "photos/side.png")
    text = GOOD.replace("[neutral]\n", '[neutral]\nphotos = { front = "photos/front.png", side = "photos/side.png" }\n')
    (root / "subject.toml").write_text(text)
    with pytest.raises(InputError, match="exactly one of scan"):
        read_manifest(root)
    (root / "subject.toml").write_text(text.replace('scan = "scan/neutral.ply"\n', ""))
    s = read_manifest(root)
    assert s.neutral_scan is None and s.neutral_photos.side.name == "side.png"


def test_board_validation(tmp_path):
    root = _good(tmp_path)
    base = GOOD.replace("[neutral]\n", "[neutral]\nboard = { squares_x = 7, squares_y = 5, square_mm = 30.0, "
                        "marker_mm = MK }\n")
    (root / "subject.toml").write_text(base.replace("MK", "22.0"))
    assert read_manifest(root).board == Board(7, 5, 30.0, 22.0, "DICT_5X5_100")
    (root / "subject.toml").write_text(base.replace("MK", "31.0"))
    with pytest.raises(InputError, match="must be smaller than square_mm"):
        read_manifest(root)


def test_toml_syntax_error_has_line_and_column(tmp_path):
    (tmp_path / "subject.toml").write_text('name = "a"\nunits = \n')
    with pytest.raises(InputError, match=r"subject.toml:2:\d+: not valid TOML"):
        read_manifest(tmp_path)


def test_missing_manifest(tmp_path):
    with pytest.raises(InputError, match="no subject manifest"):
        read_manifest(tmp_path)


def test_round_trip_example(tmp_path):
    s = read_manifest(_good(tmp_path))
    write_manifest(s, tmp_path / "again.toml")
    (tmp_path / "subject.toml").unlink()
    (tmp_path / "again.toml").rename(tmp_path / "subject.toml")
    assert read_manifest(tmp_path) == s


_names = st.from_regex(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,12}", fullmatch=True)
_files = st.from_regex(r"[a-z0-9_ ]{1,8}", fullmatch=True)


@st.composite
def _subjects(draw, root: Path):
    from headmodel.faps import fap_table, EXPRESSIONS, VISEMES

    faps = [f for f in fap_table() if f.number > 2]
    caps = []
    for k in range(draw(st.integers(0, 4))):
        kind = draw(st.sampled_from(["fap", "expression", "viseme"]))
        file = root / f"captures/c{k}_{draw(_files)}.{draw(st.sampled_from(['obj', 'ply', 'wrl']))}"
        if kind == "fap":
            f = draw(st.sampled_from(faps))
            lo, hi = (2 * f.range_min, 2 * f.range_max) if f.range_min is not None else (-1e4, 1e4)
            v = draw(st.one_of(st.integers(int(lo), int(hi)).map(float),
                               st.floats(lo, hi, allow_nan=False)))
            caps.append(Capture(file, kind, f.number, f.name, v))
        else:
            names = EXPRESSIONS if kind == "expression" else VISEMES
            caps.append(Capture(file, kind, 2 if kind == "expression" else 1, draw(st.sampled_from(names)),
                                float(draw(st.integers(0, 63)))))
    photos = draw(st.booleans())
    board = draw(st.one_of(st.none(), st.builds(Board, st.integers(2, 12), st.integers(2, 12),
                                                 st.just(30.0), st.floats(1, 29.5))))
    return Subject(root=root, name=draw(_names), units=draw(st.sampled_from(["mm", "cm", "m", "dm", "in"])),
                   neutral_scan=None if photos else root / f"scan/{draw(_files)}.ply",
                   neutral_photos=Photos(root / "photos/f.png", root / "photos/s.jpg") if photos else None,
                   board=board, cameras=root / "photos/cameras.json" if draw(st.booleans()) else None,
                   landmarks=root / "scan/lm.json" if draw(st.booleans()) else None, captures=tuple(caps),
                   marks=draw(st.booleans()))


@given(data=st.data())
def test_fuzz_round_trip_random_manifests(tmp_path_factory, data):
    root = tmp_path_factory.mktemp("s").resolve()
    s = data.draw(_subjects(root))
    paths = [c.file for c in s.captures] + [p for p in (s.neutral_scan, s.cameras, s.landmarks) if p]
    if s.neutral_photos:
        paths += [s.neutral_photos.front, s.neutral_photos.side]
    _tree(root, *[str(p.relative_to(root)) for p in paths])
    write_manifest(s, root / "subject.toml")
    assert read_manifest(root) == s


@given(text=st.text(max_size=300))
def test_fuzz_garbage_only_input_error(tmp_path_factory, text):
    root = tmp_path_factory.mktemp("g")
    (root / "subject.toml").write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        read_manifest(root)
    except InputError as e:
        assert "subject.toml" in str(e)


@given(data=st.data())
def test_fuzz_mutated_manifest_only_input_error(tmp_path_factory, data):
    root = _good(tmp_path_factory.mktemp("m"))
    lines = GOOD.splitlines()
    i = data.draw(st.integers(0, len(lines) - 1))
    lines[i] = data.draw(st.sampled_from([
        "", "value = 1e400", "value = nan", "fap = 3.5", "file = 12", "expression = true", "units = 5",
        "[neutral]", "[[capture]]", "board = 3", "photos = { front = 'a.png' }", "name = ''", "x = 1",
        "scan = ['a']", "viseme = 99", "fap = 0", "fap = 69", "value = -0.0", "cameras = 'c.txt'",
    ]))
    (root / "subject.toml").write_text("\n".join(lines) + "\n")
    try:
        read_manifest(root)
    except InputError as e:
        assert str(e).startswith(str(root / "subject.toml"))
