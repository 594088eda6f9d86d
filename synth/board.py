"""The ChArUco calibration board of the synthetic photos: its image, its pose, its quad.

Board frame (OpenCV's): origin at the top-left outer corner of the chessboard, x along
the columns, y along the rows (down the printed picture), z = x × y into the board, so the
printed side faces -z.  ``CharucoBoard.matchImagePoints`` returns object points in this
frame (mm).  A white quiet zone of ``MARGIN_SQUARES`` squares surrounds the printed area, as
on a real print, so the detector sees the outer markers against white.
"""

from __future__ import annotations

import numpy as np

from fitting.photo.cameras import charuco_board
from subject.manifest import Board

__all__ = ["MARGIN_SQUARES", "board_texture", "board_quad", "board_pose", "board_cover_box"]

MARGIN_SQUARES = 0.5
_PX_PER_SQUARE = 120


def board_texture(board: Board, px_per_square: int = _PX_PER_SQUARE) -> np.ndarray:
    """(h, w, 3) uint8 picture of the board with its white quiet zone, row 0 at the top."""
    import cv2

    m = int(round(MARGIN_SQUARES * px_per_square))
    img = charuco_board(board).generateImage((board.squares_x * px_per_square, board.squares_y * px_per_square),
                                             marginSize=0, borderBits=1)
    img = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=255)
    return np.repeat(img[:, :, None], 3, axis=2)


def board_pose(center: np.ndarray, facing: np.ndarray, board: Board) -> np.ndarray:
    """(4, 4) board frame -> world, the printed side facing ``facing`` (3,), upright.

    center : (3,) world position (mm) of the board's centre
    The board's rows run down the world's vertical as far as the tilt allows.
    """
    n = np.asarray(facing, dtype=np.float64)
    n = n / np.linalg.norm(n)
    ez = -n
    down = np.array([0.0, -1.0, 0.0])
    ey = down - (down @ ez) * ez
    if np.linalg.norm(ey) < 1e-9:
        raise ValueError("the board cannot face straight up or down")
    ey /= np.linalg.norm(ey)
    ex = np.cross(ey, ez)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2] = ex, ey, ez
    half = 0.5 * np.array([board.squares_x, board.squares_y]) * board.square_mm
    M[:3, 3] = np.asarray(center, dtype=np.float64) - half[0] * ex - half[1] * ey
    return M


def board_quad(board: Board, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The board as a textured quad in world coordinates.

    returns V (4, 3) world points (mm), F (2, 3) int64 triangles facing the printed side,
    uv (4, 2) texture coordinates of :func:`board_texture` ((0, 0) its bottom-left)
    """
    m = MARGIN_SQUARES * board.square_mm
    w, h = board.squares_x * board.square_mm, board.squares_y * board.square_mm
    obj = np.array([[-m, -m, 0.0], [w + m, -m, 0.0], [w + m, h + m, 0.0], [-m, h + m, 0.0]])
    V = obj @ pose[:3, :3].T + pose[:3, 3]
    uv = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    F = np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int64)
    return V, F, uv


def board_cover_box(board: Board, pose: np.ndarray, share: float, *, gap_mm: float = 5.0, depth_mm: float = 30.0,
                    reach_mm: float = 250.0) -> tuple[np.ndarray, np.ndarray]:
    """A forearm holding the board: a box just in front of its printed side, over the share
    ``share`` (0-1) of its width on its x = 0 side (the side nearer the person), a hand's
    thickness off it (a camera 45 deg off the board sees the box hide more: its side), from its top
    edge down past its bottom edge by ``reach_mm`` (the arm comes up from below).

    pose : (4, 4) board frame -> world (mm); gap_mm: between the board and the box,
    depth_mm: the box's thickness towards the cameras
    returns V (8, 3) world points (mm), F (12, 3) int64 triangles wound outwards
    """
    m = MARGIN_SQUARES * board.square_mm
    w, h = board.squares_x * board.square_mm, board.squares_y * board.square_mm
    x0, x1 = -m - 15.0, -m + share * (w + 2 * m)
    y0, y1 = -m - 10.0, h + m + reach_mm
    z0, z1 = -gap_mm - depth_mm, -gap_mm          # -z: towards the cameras
    corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
    # corner k = 4 ix + 2 iy + iz; each face's two triangles wound outwards of the box
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    F = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return corners @ pose[:3, :3].T + pose[:3, 3], F
