"""pipeline.landmark_orders: landmarks by FDP name, in iBUG 68 and in FLAME 51 order."""

import json

import numpy as np
import pytest

from headmodel.errors import InputError
from pipeline.landmark_orders import IBUG68_TO_FDP, landmarks_from_json, read_landmarks


def test_ibug68_and_flame51_give_the_same_feature_points():
    P = np.random.default_rng(1).normal(size=(68, 3))
    a = landmarks_from_json(P.tolist())
    b = landmarks_from_json({"flame51": P[17:].tolist()})
    assert np.allclose(a["9.3"], P[30]) and np.allclose(a["8.4"], P[48]) and np.allclose(a["2.1"], P[8])
    assert set(b) == set(a) - {"2.1"}       # the chin is a jaw-line point FLAME's 51 leave out
    assert all(np.allclose(a[k], b[k]) for k in b)


def test_sides_follow_the_subject():
    # iBUG's 36 is the subject's right eye's outer corner: MPEG-4 3.12
    assert IBUG68_TO_FDP[36] == "3.12" and IBUG68_TO_FDP[45] == "3.7" and IBUG68_TO_FDP[54] == "8.3"


def test_fdp_names_and_bad_files(tmp_path):
    f = tmp_path / "landmarks.json"
    f.write_text(json.dumps({"9.3": [0, 1, 2]}))
    assert np.allclose(read_landmarks(f)["9.3"], [0, 1, 2])
    f.write_text(json.dumps([[0, 0, 0]] * 50))
    with pytest.raises(InputError, match="68 .* or 51"):
        read_landmarks(f)
    f.write_text(json.dumps({"99.1": [0, 0, 0]}))
    with pytest.raises(InputError, match="unknown feature point"):
        read_landmarks(f)
