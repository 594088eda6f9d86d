"""Pinhole cameras for rendering and for synthetic photos, and the named view presets.

A :class:`Camera` is the OpenCV pinhole model: a world point X (mm) goes to camera
coordinates ``Xc = R @ X + t`` (x right, y down, z forward, so depth is ``Xc[2]``) and to
pixel ``(u, v) = (K @ Xc)[:2] / Xc[2]``.  Pixel (column i, row j) has its centre at
``(i, j)``: the image spans [-0.5, width - 0.5] x [-0.5, height - 0.5] and v grows
downwards.  This is also what ``cv2.projectPoints`` and open3d's PinholeCameraParameters
use, so a Camera can be handed to either unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Camera", "camera_preset", "PRESETS", "FOV_Y_DEG"]

#: vertical field of view of the presets, degrees
FOV_Y_DEG = 30.0
_MARGIN = 0.06           # fraction of the half-frame left free around the bounding box
_ELEVATION = np.radians(10.0)
_YAW = np.radians(35.0)

# preset -> (direction from the target to the eye, world up seen as the image top)
PRESETS: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "front": (np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])),
    "side": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),        # the face's left
    "right": (np.array([-1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),      # the face's right
    "three_quarter": (np.array([np.sin(_YAW) * np.cos(_ELEVATION), np.sin(_ELEVATION),
                                np.cos(_YAW) * np.cos(_ELEVATION)]), np.array([0.0, 1.0, 0.0])),
    "back": (np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])),
    "top": (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),         # nose at the image top
}


@dataclass(eq=False)
class Camera:
    """Pinhole camera (see the module docstring for the exact projection).

    K      : (3, 3) float64 intrinsics [[fx, s, cx], [0, fy, cy], [0, 0, 1]], pixels
    R      : (3, 3) float64 world -> camera rotation
    t      : (3,) float64 world -> camera translation (mm)
    width, height : image size in pixels
    near, far     : depth range (mm) for renderers: triangles with a vertex nearer than
                    ``near`` are dropped (not clipped); ``far`` is open3d's far plane (the
                    numpy renderer keeps everything beyond ``near``)
    """

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    width: int
    height: int
    near: float = 1.0
    far: float = 1e6

    def __post_init__(self) -> None:
        self.K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        self.R = np.asarray(self.R, dtype=np.float64).reshape(3, 3)
        self.t = np.asarray(self.t, dtype=np.float64).reshape(3)
        self.width, self.height = int(self.width), int(self.height)
        if self.width < 1 or self.height < 1:
            raise ValueError(f"camera size must be positive, got {self.width}x{self.height}")

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.width, self.height

    @property
    def center(self) -> np.ndarray:
        """(3,) the eye position in world coordinates, -R^T t."""
        return -self.R.T @ self.t

    @property
    def extrinsic(self) -> np.ndarray:
        """(4, 4) world -> camera matrix [R t; 0 1]."""
        E = np.eye(4)
        E[:3, :3], E[:3, 3] = self.R, self.t
        return E

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """points (N, 3) world -> pixel coordinates (N, 2) float64 and depth (N,) float64.

        Depth is the camera-frame z (mm along the optical axis); points at or behind the
        camera (depth <= 0) get non-finite or meaningless pixel coordinates.
        """
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3) @ self.R.T + self.t
        depth = P[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            h = P @ self.K.T
            uv = h[:, :2] / depth[:, None]
        return uv, depth

    @classmethod
    def look_at(cls, eye, target, up=(0.0, 1.0, 0.0), size=(512, 512),
                fov_y_deg: float = FOV_Y_DEG, near: float = 1.0, far: float = 1e6) -> "Camera":
        """Camera at ``eye`` (3,) looking at ``target`` (3,), ``up`` (3,) towards the image top.

        Square pixels, principal point at the image centre ((w-1)/2, (h-1)/2).
        """
        eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
        fwd = target - eye
        if np.linalg.norm(fwd) == 0:
            raise ValueError("eye and target coincide")
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, up)
        if np.linalg.norm(right) < 1e-12:
            raise ValueError("up is parallel to the viewing direction")
        right /= np.linalg.norm(right)
        down = np.cross(fwd, right)
        R = np.stack([right, down, fwd])
        w, h = int(size[0]), int(size[1])
        f = h / (2.0 * np.tan(np.radians(fov_y_deg) / 2.0))
        K = np.array([[f, 0.0, (w - 1) / 2.0], [0.0, f, (h - 1) / 2.0], [0.0, 0.0, 1.0]])
        return cls(K, R, -R @ eye, w, h, near, far)


def camera_preset(name: str, bounds_min, bounds_max, size=(512, 512),
                  fov_y_deg: float = FOV_Y_DEG) -> Camera:
    """The named view of a bounding box, framed to fill the image.

    name       : one of :data:`PRESETS` ('front' from +z, 'side' from +x (the face's left),
                 'right' from -x, 'three_quarter' 35 deg yaw towards +x and 10 deg up,
                 'back' from -z, 'top' from +y with the nose at the image top)
    bounds_min, bounds_max : (3,) world box corners (mm)
    size       : (width, height) pixels
    The camera looks at the box centre from the preset direction; its distance is the
    smallest at which all 8 box corners project inside the frame, less a 6 % margin.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown view {name!r} (have: {', '.join(PRESETS)})")
    lo, hi = (np.asarray(b, dtype=np.float64).reshape(3) for b in (bounds_min, bounds_max))
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()) or (hi < lo).any():
        raise ValueError(f"bad bounding box {lo} .. {hi}")
    direction, up = PRESETS[name]
    target = (lo + hi) / 2.0
    probe = Camera.look_at(target + direction, target, up, size, fov_y_deg)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - target
    c = corners @ probe.R.T                       # camera axes, origin at the target
    fx, fy = probe.K[0, 0], probe.K[1, 1]
    half_w = probe.width / 2.0 * (1.0 - _MARGIN)
    half_h = probe.height / 2.0 * (1.0 - _MARGIN)
    # a corner at camera offset (x, y, z) sits at depth d + z: need f|x| <= half (d + z)
    need = np.maximum(fx * np.abs(c[:, 0]) / half_w, fy * np.abs(c[:, 1]) / half_h) - c[:, 2]
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    d = max(float(need.max()), float(-c[:, 2].min()) + 0.05 * radius, radius * 1.05)
    near = max(d - 3.0 * radius, 0.01 * d)
    return Camera.look_at(target + direction * d, target, up, size, fov_y_deg,
                          near=near, far=d + 3.0 * radius)
