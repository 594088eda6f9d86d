"""Board detection and cameras from a ChArUco board rendered through known cameras."""

import numpy as np
import pytest

from fitting.photo.cameras import BoardSpec, calibrate_pair, calibrate_view, detect_board, read_intrinsics
from headmodel.errors import InputError

BOARD = BoardSpec(7, 5, 30.0, 22.0, "DICT_5X5_100")
W, H = 1600, 1200


def _camera(yaw_deg: float, f: float = 2200.0, dist: float = 700.0):
    """A camera looking at the board centre from ``dist`` mm, turned by yaw about the board's
    vertical (y) axis and tilted a little; returns K, R, t (board frame -> camera)."""
    from headmodel.geometry import axis_angle_matrix

    centre = np.array([105.0, 75.0, 0.0])
    a = np.radians(yaw_deg)
    eye = centre + dist * np.array([np.sin(a), 0.15, -np.cos(a)])      # printed side faces -z
    fwd = (centre - eye) / np.linalg.norm(centre - eye)
    right = np.cross(fwd, [0.0, -1.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    R = np.stack([right, down, fwd])
    R = axis_angle_matrix([0.3, 1.0, 0.2], np.radians(2.0)) @ R
    K = np.array([[f, 0, W / 2 - 0.5 + 11.0], [0, f, H / 2 - 0.5 - 7.0], [0, 0, 1.0]])
    return K, R, -R @ eye


def render_board(K, R, t, pps: int = 100, margin: int = 50, noise: float = 1.0, seed: int = 0):
    """(H, W, 3) uint8 picture of the board on grey through the camera (exact homography)."""
    import cv2

    from fitting.photo.cameras import charuco_board

    img = charuco_board(BOARD).generateImage((BOARD.squares_x * pps, BOARD.squares_y * pps), marginSize=0,
                                             borderBits=1)
    img = cv2.copyMakeBorder(img, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)
    s = BOARD.square_mm / pps
    # board-image pixel (col, row) centre -> board mm ((col - margin + 0.5) s, (row - margin + 0.5) s)
    A = np.array([[s, 0, (0.5 - margin) * s], [0, s, (0.5 - margin) * s], [0, 0, 1.0]])
    Hm = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
    out = cv2.warpPerspective(img, Hm, (W, H), flags=cv2.INTER_AREA, borderValue=120)
    rng = np.random.default_rng(seed)
    out = np.clip(out.astype(float) + rng.normal(0, noise, out.shape), 0, 255).astype(np.uint8)
    return np.repeat(out[:, :, None], 3, axis=2)


def _rot_err_deg(Ra, Rb):
    return float(np.degrees(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))))


@pytest.mark.parametrize("yaw", [-40.0, 35.0])
def test_pose_with_known_intrinsics_matches_truth(yaw):
    K, R, t = _camera(yaw)
    img = render_board(K, R, t)
    view = detect_board(img, BOARD)
    assert len(view.ids) == (BOARD.squares_x - 1) * (BOARD.squares_y - 1)
    view = calibrate_view(view, (W, H), "front.png", (K, np.zeros(5)))
    # five noise draws, both yaws: rms 0.12, max 0.21-0.23 px, 0.02-0.03 deg, 0.24-0.34 mm
    # (docs/thresholds_fitting.md)
    assert np.sqrt(np.mean(view.reprojection_px ** 2)) < 0.5
    assert view.reprojection_px.max() <= 1.0
    assert _rot_err_deg(view.camera.R, R) < 0.1
    assert np.linalg.norm(view.camera.center - (-R.T @ t)) < 1.5


def test_intrinsics_from_the_board_alone():
    K, R, t = _camera(40.0)
    view = calibrate_view(detect_board(render_board(K, R, t), BOARD), (W, H), "side.png")
    assert view.intrinsics_from == "board"
    # five noise draws: focal length 0.62-0.63 % off, max 0.20-0.21 px
    assert abs(view.camera.K[0, 0] - K[0, 0]) / K[0, 0] < 0.03
    assert view.reprojection_px.max() <= 1.0


def test_pair_shares_the_board_frame_and_reads_cameras_json():
    Kf, Rf, tf = _camera(-35.0)
    Ks, Rs, ts = _camera(50.0, f=2500.0)
    imgs = {"front": render_board(Kf, Rf, tf, seed=1), "side": render_board(Ks, Rs, ts, seed=2)}
    cj = {"cameras": {"front": {"K": Kf.tolist()}, "side": {"K": Ks.tolist(), "dist": [0, 0, 0, 0, 0]}}}
    views = calibrate_pair(imgs, BOARD, cj)
    # the relative pose of the two cameras is what triangulation needs
    rel_true = Rs @ Rf.T
    rel = views["side"].camera.R @ views["front"].camera.R.T
    assert _rot_err_deg(rel, rel_true) < 0.1
    assert all(v.intrinsics_from == "cameras.json" for v in views.values())
    s = views["side"].summary()
    assert s["corners"] == 24 and s["reprojection_max_px"] <= 1.0


def test_photo_without_board_is_refused_with_its_name():
    blank = np.full((H, W, 3), 128, np.uint8)
    with pytest.raises(InputError) as e:
        calibrate_pair({"front": blank}, BOARD, names={"front": "front.png"})
    msg = str(e.value)
    assert "front.png" in msg and "0 markers" in msg and "0 corners" in msg


def test_partly_hidden_board_is_refused_when_too_few_corners():
    K, R, t = _camera(0.0)
    img = render_board(K, R, t)
    img[:, : int(W * 0.62)] = 128                   # hide all but the last column or two
    with pytest.raises(InputError, match="side.png: no usable ChArUco board"):
        calibrate_pair({"side": img}, BOARD, names={"side": "side.png"})


def test_bad_cameras_json_is_refused(tmp_path):
    p = tmp_path / "cameras.json"
    p.write_text('{"cameras": {"front": {"K": [[1, 0], [0, 1]]}}}')
    with pytest.raises(InputError, match="cameras.json"):
        read_intrinsics(p)
    p.write_text("{not json")
    with pytest.raises(InputError, match="not readable JSON"):
        read_intrinsics(p)
