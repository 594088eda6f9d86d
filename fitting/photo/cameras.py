"""Cameras of a front + side photo pair from one ChArUco board seen in both photos.

Both extrinsics come out in the **board frame** (OpenCV's ChArUco frame, mm: origin at the
chessboard's top-left outer corner, x along the columns, y along the rows, z into the board),
so the two cameras are tied by the one rigid object they both see; fitting-anchors §3 warns
that the side camera's rotation error dominates the two-view geometry, which is why every
view is refined with Levenberg-Marquardt on all its ChArUco corners.

Intrinsics come from a ``cameras.json`` when one is given (``{"cameras": {"front": {"K":
3x3, "dist": [...]}, ...}}``, the synthetic subjects' ``photos/cameras.json``); otherwise
from the board itself: one tilted plane fixes the focal length once the principal point is
taken at the image centre and pixels are square (OpenCV 5: ``CharucoDetector.detectBoard``
-> ``matchImagePoints`` -> ``calibrateCamera``; the old ``calibrateCameraCharuco`` is gone).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fitting.photo.sizes import calibrated_sizes, check_photo_size
from headmodel.errors import InputError
from headmodel.camera import Camera

__all__ = ["BoardSpec", "BoardView", "board_spec", "charuco_board", "detect_board",
           "cameras_data", "read_intrinsics", "calibrate_view", "calibrate_pair", "MIN_CORNERS"]

MIN_CORNERS = 8
"""Fewest ChArUco corners a usable view must show (a pose needs 4; 8 keeps it stable)."""


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: squares_x x squares_y squares of square_mm, markers of marker_mm
    (the manifest's ``board`` table, ``subject.manifest.Board``)."""

    squares_x: int = 7
    squares_y: int = 5
    square_mm: float = 30.0
    marker_mm: float = 22.0
    dictionary: str = "DICT_5X5_100"


@dataclass
class BoardView:
    """One photo's board detection and camera.

    ids (n,) int64 ChArUco corner ids; obj (n, 3) mm board-frame corners; img (n, 2) px;
    markers: ArUco markers found; camera: headmodel Camera (board frame) or None;
    reprojection_px (n,) per-corner error; intrinsics_from: 'cameras.json' | 'board'
    """

    ids: np.ndarray
    obj: np.ndarray
    img: np.ndarray
    markers: int
    camera: object = None
    reprojection_px: np.ndarray | None = None
    intrinsics_from: str = ""

    def summary(self) -> dict:
        """JSON-ready description (pixels and mm in key names)."""
        e = self.reprojection_px if self.reprojection_px is not None else np.zeros(0)
        c = self.camera
        out = {"corners": int(len(self.ids)), "markers": int(self.markers),
               "intrinsics_from": self.intrinsics_from,
               "reprojection_rms_px": float(np.sqrt(np.mean(e ** 2))) if len(e) else None,
               "reprojection_max_px": float(e.max()) if len(e) else None}
        if c is not None:
            out.update({"K": c.K.tolist(), "R": c.R.tolist(), "t_mm": c.t.tolist(),
                        "width": c.width, "height": c.height, "center_mm": c.center.tolist()})
        return out


def board_spec(board) -> BoardSpec:
    """A BoardSpec from a BoardSpec, any object with the same attributes, or a dict."""
    if isinstance(board, BoardSpec):
        return board
    get = board.get if isinstance(board, dict) else (lambda k, d: getattr(board, k, d))
    d = BoardSpec()
    return BoardSpec(int(get("squares_x", d.squares_x)), int(get("squares_y", d.squares_y)),
                     float(get("square_mm", d.square_mm)), float(get("marker_mm", d.marker_mm)),
                     str(get("dictionary", d.dictionary)))


def charuco_board(board):
    """cv2.aruco.CharucoBoard for board settings (see :func:`board_spec`)."""
    import cv2

    b = board_spec(board)
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, b.dictionary))
    return cv2.aruco.CharucoBoard((b.squares_x, b.squares_y), b.square_mm, b.marker_mm, dictionary)


def detect_board(image: np.ndarray, board) -> BoardView:
    """ChArUco corners in ``image`` (H, W, 3) uint8 RGB or (H, W) gray; n = 0 when none.

    Corners are refined to sub-pixel accuracy on the image (cornerSubPix), not only
    placed by the markers' homography (opencv#23873).  When too few show, the detection is
    tried again on the image enlarged twice (small markers in a low-resolution photo)."""
    import cv2

    gray = image if image.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    view = _detect(gray, board)
    if len(view.ids) < MIN_CORNERS and max(gray.shape) <= 4096:
        big = _detect(cv2.resize(gray, None, fx=2.0, fy=2.0, interpolation=cv2.INTER_CUBIC), board)
        if len(big.ids) > len(view.ids):
            big.img = (big.img + 0.5) / 2.0 - 0.5          # pixel centres of the enlarged image
            view = big
    return view


def _detect(gray: np.ndarray, board) -> BoardView:
    import cv2

    b = charuco_board(board)
    cc, ci, mc, mi = cv2.aruco.CharucoDetector(b).detectBoard(gray)
    markers = 0 if mi is None else len(mi)
    if cc is None or ci is None or len(ci) == 0:
        return BoardView(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 2)), markers)
    cc = cv2.cornerSubPix(gray, cc.astype(np.float32), (5, 5), (-1, -1),
                          (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 0.001))
    obj, img = b.matchImagePoints(cc, ci)
    return BoardView(ci.reshape(-1).astype(np.int64), obj.reshape(-1, 3).astype(np.float64),
                     img.reshape(-1, 2).astype(np.float64), markers)


def cameras_data(cameras_json) -> dict:
    """The parsed cameras.json (a path, or the dict itself); InputError naming an unreadable file."""
    if isinstance(cameras_json, dict):
        return cameras_json
    where = Path(cameras_json)
    try:
        return json.loads(where.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"not readable JSON ({e})", path=where) from None


def read_intrinsics(cameras_json, *, path=None) -> dict:
    """{view: (K (3, 3), dist (k,))} from a cameras.json path or its parsed dict (path: the
    file it was read from, for the errors).

    InputError naming the file when a camera lacks a valid K."""
    where = path if isinstance(cameras_json, dict) else Path(cameras_json)
    data = cameras_data(cameras_json)
    cams = data.get("cameras") if isinstance(data, dict) else None
    if not isinstance(cams, dict):
        raise InputError('expected {"cameras": {"front": {"K": ...}, "side": {...}}}', path=where)
    out = {}
    for view, c in cams.items():
        try:
            K = np.asarray(c["K"], dtype=np.float64)
            dist = np.asarray(c.get("dist", [0.0] * 5), dtype=np.float64).reshape(-1)
        except (KeyError, TypeError, ValueError, AttributeError):
            K = np.zeros(0)
        if K.shape != (3, 3) or not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InputError(f"camera {view!r}: K must be a 3 x 3 matrix with positive focal lengths",
                             path=where)
        out[view] = (K, dist)
    return out


def calibrate_view(view: BoardView, size: tuple[int, int], name: str = "photo",
                   intrinsics: tuple[np.ndarray, np.ndarray] | None = None) -> BoardView:
    """Fill ``view.camera`` (board frame) and its per-corner reprojection errors.

    size : (width, height) px; intrinsics : (K (3, 3), dist) or None to calibrate from the
    board (principal point at the centre, square pixels, no distortion).
    InputError naming the photo and what was found when the board is unusable."""
    import cv2

    n = len(view.ids)
    if n < MIN_CORNERS:
        raise InputError(f"no usable ChArUco board: found {view.markers} markers and {n} corners "
                         f"(need {MIN_CORNERS} corners)", path=name)
    w, h = int(size[0]), int(size[1])
    obj, img = view.obj.astype(np.float32), view.img.astype(np.float32)
    if intrinsics is None:
        f0 = 1.2 * max(w, h)
        K0 = np.array([[f0, 0, (w - 1) / 2], [0, f0, (h - 1) / 2], [0, 0, 1.0]])
        flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_PRINCIPAL_POINT | cv2.CALIB_FIX_ASPECT_RATIO
                 | cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3)
        _, K, dist, rv, tv = cv2.calibrateCamera([obj], [img], (w, h), K0, np.zeros(5), flags=flags)
        rvec, tvec, source = rv[0], tv[0], "board"
    else:
        K, dist = (np.asarray(a, dtype=np.float64) for a in intrinsics)
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise InputError(f"the board's {n} corners give no camera pose", path=name)
        source = "cameras.json"
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    err = np.linalg.norm(proj.reshape(-1, 2) - view.img, axis=1)
    R, _ = cv2.Rodrigues(rvec)
    view.camera = Camera(K, R, tvec.reshape(3), w, h, near=10.0, far=1e5)
    view.reprojection_px, view.intrinsics_from = err, source
    return view


def calibrate_pair(images: dict, board, cameras_json=None, names: dict | None = None) -> dict:
    """{view: BoardView with camera} for {view: (H, W, 3) uint8} photos of one board.

    cameras_json : path or dict with intrinsics per view (see :func:`read_intrinsics`), or None
    names        : {view: file name} for error messages
    Both cameras share the board frame; a view the cameras.json lacks is calibrated from the
    board."""
    intr = read_intrinsics(cameras_json) if cameras_json is not None else {}
    out = {}
    sizes = calibrated_sizes(cameras_json) if cameras_json is not None else {}
    for view, img in images.items():
        name = (names or {}).get(view, f"{view} photo")
        check_photo_size(view, img.shape, name, cameras_json, sizes)
        det = detect_board(img, board)
        out[view] = calibrate_view(det, (img.shape[1], img.shape[0]), str(name), intr.get(view))
    return out
