"""Gridded front and side photos of a synthetic subject, with a ChArUco board in both views.

Scene: the truth head (model coordinates, mm) with a grid painted into the Face's texture
along its grid edges (:mod:`synth.grid`), and one ChArUco board (default 7 × 5
squares of 30 mm, DICT_5X5_100) beside and below the chin on the face's left, turned
half-way between the two cameras (its printed side faces (1, 0.35, 1)), so both cameras see
it at about 45 degrees.  Cameras: 'front' on +z looking at the head, 'side' on +x (the
face's left); each is framed on the head and the board, then turned by a random ±1 degree
and its principal point shifted by a few pixels, so extrinsics and intrinsics are not round
numbers.  Pixels follow OpenCV (:class:`headmodel.camera.Camera`): no lens distortion.
Per subject: skin tone, hair colour, key-light direction and colour, background; per photo:
blur and noise.  The key light casts shadows only with ``PhotoSettings.shadows``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from subject.manifest import Board
from synth.board import MARGIN_SQUARES, board_cover_box, board_pose, board_quad, board_texture
from synth.clothing import pressed_behind, shirt_colour, shirt_mesh
from synth.lens import distorted
from synth.shading import Light, PhotoPart, finish, rasterize_parts, shade_frame
from synth.shadows import Shadows
from headmodel.camera import Camera
from headmodel.geometry import axis_angle_matrix
from headmodel.scene_parts import load_texture, tex_corners
from pathlib import Path

__all__ = ["PhotoSettings", "PhotoSet", "make_photos", "paint_mask", "photo_rig", "VIEWS",
           "cameras_json"]

VIEWS = {"front": np.array([0.0, 0.0, 1.0]), "side": np.array([1.0, 0.0, 0.0])}
BOARD_FACING = np.array([1.0, 0.35, 1.0])
# sRGB skin reflectance from light to dark, interpolated by the subject's tone in [0, 1]
_SKIN_LIGHT, _SKIN_DARK = np.array([0.93, 0.78, 0.69]), np.array([0.42, 0.28, 0.20])
_HAIR = np.array([[0.08, 0.06, 0.05], [0.25, 0.16, 0.09], [0.45, 0.32, 0.18], [0.75, 0.62, 0.42],
                  [0.55, 0.53, 0.50]])


@dataclass(frozen=True)
class PhotoSettings:
    size: tuple[int, int] = (2000, 1500)
    """(width, height) pixels."""
    board: Board = field(default_factory=Board)
    fov_deg: tuple[float, float] = (20.0, 28.0)
    """Vertical field of view, drawn per camera."""
    jitter_deg: float = 1.0
    line_px: float = 2.5
    """Painted line width in the photo near the face centre, pixels."""
    paint_color: tuple[float, float, float] = (0.06, 0.08, 0.28)
    blur_sigma: tuple[float, float] = (0.5, 0.9)
    noise_sigma: tuple[float, float] = (1.0, 3.0)
    """Gaussian sensor noise, 8-bit levels."""
    clothing: bool = False
    """A shirt on the shoulders (synth.clothing), its colour and cut drawn per person."""
    lens_k1: float = 0.0
    """Radial distortion of both lenses (OpenCV's k1; < 0 barrel), stated in cameras.json."""
    shadows: bool = False
    """The key light casts shadows (synth.shadows: nose, brow, jaw, hair, board); off, each
    point is lit by its normal alone, as before."""
    light_radius_deg: float = 0.0
    """The key light's angular radius with shadows, deg: 0 a point light (hard edges), a few
    degrees a soft penumbra."""
    aim_offset_mm: tuple[float, float] = (0.0, 0.0)
    """Both cameras aimed this far (mm) to the right of and above the middle of the head and
    the board, in each camera's picture; each stands back until both are in its frame, so the
    head sits off-centre (and smaller)."""
    board_cover: float = 0.0
    """Share of the board's width hidden by a forearm (synth.board.board_cover_box: a
    skin-coloured box just in front of the board, up from below along its one side)."""


@dataclass
class PhotoSet:
    """images {'front', 'side'}: (H, W, 3) uint8; cameras {view: Camera}; board_pose (4, 4)
    board -> world; paint {view: (H, W) float32 coverage before blur}; depth {view: (H, W)};
    info: the drawn appearance (skin tone, light, ...); face_pixels {view: (H, W) bool} where
    the Face is the visible surface"""

    images: dict
    cameras: dict
    board_pose: np.ndarray
    paint: dict
    depth: dict
    info: dict
    face_pixels: dict = field(default_factory=dict)


def photo_rig(rng: np.random.Generator, head_points: np.ndarray, settings: PhotoSettings,
              chin_y: float | None = None):
    """Board pose (4, 4) and cameras {view: Camera} for a head.

    head_points : (N, 3) world points of the whole head (mm)
    chin_y      : height of the chin (feature point 2.1) when known; the board stays below it
    """

    lo, hi = head_points.min(axis=0), head_points.max(axis=0)
    c, ext = (lo + hi) / 2, hi - lo
    b = settings.board
    bw = np.hypot(b.squares_x, b.squares_y) * b.square_mm / 2
    # below the chin level and out to the face's left-front, so that it hides neither the
    # face (front view) nor the profile (side view)
    top = (lo[1] + 0.25 * ext[1] if chin_y is None else chin_y) - 15.0
    centre = np.array([c[0] + 0.5 * ext[0] + 0.3 * bw, top - 0.2 * bw, c[2] + 0.3 * ext[2]])
    centre += rng.uniform(-8, 8, 3)
    facing = BOARD_FACING + rng.uniform(-0.1, 0.1, 3)
    pose = board_pose(centre, facing, b)
    centre[1] -= board_quad(b, pose)[0][:, 1].max() - top
    pose = board_pose(centre, facing, b)
    Vb = board_quad(b, pose)[0]
    frame_pts = np.vstack([Vb, head_points[:: max(1, len(head_points) // 4000)]])
    w, h = settings.size
    c = (frame_pts.min(axis=0) + frame_pts.max(axis=0)) / 2
    cams = {}
    for view, d in VIEWS.items():
        fov = rng.uniform(*settings.fov_deg)
        f = h / (2 * np.tan(np.radians(fov) / 2))
        aim = c
        if any(settings.aim_offset_mm):
            R0 = Camera.look_at(c + d, c, size=(w, h), fov_y_deg=fov).R
            aim = c + settings.aim_offset_mm[0] * R0[0] - settings.aim_offset_mm[1] * R0[1]   # R's rows: right, down
        for _ in range(20):
            R0 = Camera.look_at(aim + d, aim, size=(w, h), fov_y_deg=fov).R
            ang = np.radians(settings.jitter_deg) * rng.uniform(-1, 1, 3)
            Rj = axis_angle_matrix(ang, float(np.linalg.norm(ang)))
            R = Rj @ R0
            pp = np.array([(w - 1) / 2, (h - 1) / 2]) + rng.uniform(-15, 15, 2)
            K = np.array([[f, 0, pp[0]], [0, f, pp[1]], [0, 0, 1.0]])
            dist = _fit_distance(frame_pts - aim, R, K, w, h)
            eye = aim - R.T @ np.array([0, 0, dist])
            cam = Camera(K, R, -R @ eye, w, h, near=dist * 0.3, far=dist * 3)
            uv, _ = cam.project(frame_pts)
            if (uv >= 0).all() and (uv[:, 0] <= w - 1).all() and (uv[:, 1] <= h - 1).all():
                break
        cams[view] = cam
    return pose, cams


def _fit_distance(p: np.ndarray, R: np.ndarray, K: np.ndarray, w: int, h: int, margin: float = 0.08) -> float:
    """Smallest distance along R's optical axis at which points p (N, 3) fill the frame."""
    q = p @ R.T
    room = np.array([[K[0, 2], w - 1 - K[0, 2]], [K[1, 2], h - 1 - K[1, 2]]]) * (1 - margin)
    need = []
    for ax, f in ((0, K[0, 0]), (1, K[1, 1])):
        side = np.where(q[:, ax] < 0, room[ax, 0], room[ax, 1])
        need.append(f * np.abs(q[:, ax]) / side - q[:, 2])
    return float(np.max(need))


def paint_mask(ifs, grid: np.ndarray, size: int, thickness: int) -> np.ndarray:
    """(size, size) uint8 paint coverage (255 = full) over the Face's texture space.

    ifs  : the Face IndexedFaceSet (tex_points (T, 2) and tex_index, or per-point uv)
    grid : (G, 2) int64 sorted vertex pairs to paint (both sides of a texture seam get paint)
    """
    import cv2

    sizes, index = ifs.face_sizes, ifs.face_index
    tindex = ifs.tex_index if ifs.tex_index is not None else index
    starts = np.repeat(np.concatenate([[0], np.cumsum(sizes)[:-1]]), sizes)
    pos = np.arange(len(index)) - starts
    nxt = starts + (pos + 1) % np.repeat(sizes, sizes)
    a, b = np.minimum(index, index[nxt]), np.maximum(index, index[nxt])
    n = int(index.max()) + 1
    on = np.isin(a * n + b, grid[:, 0] * n + grid[:, 1])
    uv = ifs.tex_points
    seg = np.stack([uv[tindex[on]], uv[tindex[nxt[on]]]], axis=1)       # (S, 2, 2)
    shift = 4
    pix = np.round(np.stack([seg[..., 0] * size - 0.5, (1 - seg[..., 1]) * size - 0.5], -1) * (1 << shift))
    mask = np.zeros((size, size), np.uint8)
    cv2.polylines(mask, list(pix.astype(np.int32)), False, 255, thickness, cv2.LINE_AA, shift)
    return mask


def _mask_size(ifs, grid: np.ndarray, mm_per_px: float, line_px: float, thickness: int) -> int:
    """Paint texture size giving lines ``line_px`` wide in a photo of ``mm_per_px``."""
    uv = ifs.tex_points
    if ifs.tex_index is not None:
        first = np.zeros(ifs.n_points, np.int64)
        first[ifs.face_index] = ifs.tex_index        # one texture coordinate per point suffices
        uv = uv[first]
    d3 = np.linalg.norm(ifs.points[grid[:, 0]] - ifs.points[grid[:, 1]], axis=1)
    duv = np.linalg.norm(uv[grid[:, 0]] - uv[grid[:, 1]], axis=1)
    ok = (d3 > 1e-6) & (duv < 0.2)                   # seam-crossing pairs are not stretch
    uv_per_mm = float(np.median(duv[ok] / d3[ok]))
    size = thickness / (line_px * mm_per_px * uv_per_mm)
    return int(np.clip(256 * np.round(size / 256), 512, 8192))


def make_photos(scene, grid: np.ndarray, rng: np.random.Generator, settings: PhotoSettings | None = None,
                face: str = "Face", base_dir=None, labels: dict | None = None,
                chin_y: float | None = None) -> PhotoSet:
    """Front and side photos of ``scene`` (a Scene in model mm) with the grid painted on ``face``.

    grid   : (G, 2) int64 sorted Face vertex pairs (synth.grid.grid_edges)
    labels : {mesh name: 'skin' | 'hair' | 'eye' | ...} colouring of meshes without a
             texture (hair gets the subject's hair colour); default by name
    """
    s = settings or PhotoSettings()
    parts, names = _scene_parts(scene, base_dir)
    head_pts = np.concatenate([p.V for p in parts])
    pose, cams = photo_rig(rng, head_pts, s, chin_y)
    tone = float(rng.uniform(0, 1))
    skin = _SKIN_LIGHT + tone * (_SKIN_DARK - _SKIN_LIGHT)
    hair = _HAIR[rng.integers(len(_HAIR))] * rng.uniform(0.85, 1.15)
    az, el = np.radians(rng.uniform(-25, 85)), np.radians(rng.uniform(15, 50))
    light = Light(direction=(np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)),
                  color=tuple(np.array([1.0, rng.uniform(0.93, 1.0), rng.uniform(0.82, 1.0)])),
                  key=float(rng.uniform(0.7, 1.0)), ambient=float(rng.uniform(0.18, 0.32)),
                  fill=float(rng.uniform(0.05, 0.2)), specular=float(rng.uniform(0.03, 0.1)))
    ifs = scene.node(face)
    cam = cams["front"]
    mm_per_px = float(np.linalg.norm(cam.center - head_pts.mean(axis=0))) / cam.K[0, 0]
    thick = 3
    size = _mask_size(ifs, grid, mm_per_px, s.line_px, thick)
    for k, n in enumerate(names):
        label = (labels or {}).get(n, _guess_label(n))
        if n == face:
            parts[k].paint = paint_mask(ifs, grid, size, thick)
            parts[k].texture = _tint(parts[k].texture, skin) if parts[k].texture is not None else None
            parts[k].color = tuple(skin)
        elif label == "hair" and parts[k].texture is None:
            parts[k].color = tuple(hair)
    Vb, Fb, uvb = board_quad(s.board, pose)
    m = MARGIN_SQUARES * s.board.square_mm
    extent = (-m, s.board.squares_x * s.board.square_mm + m, -m, s.board.squares_y * s.board.square_mm + m)
    parts.append(PhotoPart(Vb, Fb, uvb[Fb], board_texture(s.board), (1, 1, 1), plane=(pose, extent),
                           shine=0.0))
    if s.board_cover > 0:
        Va, Fa = board_cover_box(s.board, pose, s.board_cover)
        parts.append(PhotoPart(Va, Fa, None, None, tuple(skin), shine=0.5))
    wall = np.array([rng.uniform(0.35, 0.8)] * 3) * rng.uniform(0.9, 1.1, 3)
    shirt = None
    if s.clothing:
        # its own generator, seeded by a draw already made, so that the photos without a
        # shirt stay exactly what they were
        crng = np.random.default_rng(int(tone * 2 ** 32))
        Vs, Fs = shirt_mesh(parts[names.index(face)].V, crng)
        Vs = pressed_behind(Vs, pose, extent)
        shirt = shirt_colour(crng)
        parts.append(PhotoPart(Vs, Fs, None, None, shirt, shine=0.3))
    # no random draw here: the photos with shadows are the same person, light and noise
    shadows = Shadows(tuple((p.V, p.F) for p in parts), s.light_radius_deg) if s.shadows else None
    images, paint, depth, face_px = {}, {}, {}, {}
    for view, cam in cams.items():
        bg = ((wall ** 2.2) * np.linspace(1.1, 0.8, cam.height)[:, None, None]).astype(np.float32)
        frame = rasterize_parts(parts, cam)
        img, cover = shade_frame(frame, parts, cam, light, bg, np.asarray(s.paint_color), shadows=shadows)
        if s.lens_k1:
            img = distorted(img, cam.K, s.lens_k1)
        images[view] = finish(img, rng, rng.uniform(*s.blur_sigma), rng.uniform(*s.noise_sigma))
        paint[view], depth[view] = cover, frame.depth
        fmask = np.zeros(cam.width * cam.height, bool)
        fmask[frame.pixel[frame.part == names.index(face)]] = True
        face_px[view] = fmask.reshape(cam.height, cam.width)
    info = {"skin_tone": tone, "skin_rgb": skin.tolist(), "hair_rgb": hair.tolist(),
            "light": {k: (list(v) if isinstance(v, tuple) else v) for k, v in light.__dict__.items()},
            "paint_texture_size": size, "grid_edges": int(len(grid)), **({"shirt_rgb": shirt} if shirt else {}),
            **({"shadows": {"light_radius_deg": s.light_radius_deg}} if s.shadows else {})}
    return PhotoSet(images, cams, pose, paint, depth, info, face_px)


def _guess_label(name: str) -> str:
    low = name.lower()
    for key in ("hair", "eye", "teeth", "tongue"):
        if key in low:
            return key
    return "skin"


def _tint(texture: np.ndarray, skin: np.ndarray) -> np.ndarray:
    """Recolour a skin texture (h, w, 3) uint8 to mean colour ``skin`` (3,) sRGB, keeping detail."""
    t = texture.astype(np.float32) / 255.0
    lit = t.reshape(-1, 3)
    mean = lit[lit.sum(axis=1) > 0.15].mean(axis=0) if (lit.sum(axis=1) > 0.15).any() else np.ones(3)
    return np.clip(t * (skin / np.maximum(mean, 1e-3)) * 255.0, 0, 255).astype(np.uint8)


def _scene_parts(scene, base_dir) -> tuple[list[PhotoPart], list[str]]:
    """One PhotoPart per Shape (world coordinates) and the mesh names, in file order."""

    parts, names, cache = [], [], {}
    for shape, m in scene.shapes():
        ifs = shape.geometry
        F = ifs.triangles()
        if len(F) == 0:
            continue
        V = ifs.points @ m[:3, :3].T + m[:3, 3]
        app = shape.appearance
        color = tuple(app.diffuse_color) if app is not None else (0.8, 0.8, 0.8)
        tex = cuv = None
        if app is not None and app.texture_url:
            if app.texture_url not in cache:
                cache[app.texture_url] = load_texture(Path(base_dir or "."), app.texture_url)
            tex = cache[app.texture_url]
        if tex is not None or ifs.tex_points is not None:
            cuv = tex_corners(ifs, F, ifs.points)
        parts.append(PhotoPart(V, F, cuv, tex, color))
        names.append(ifs.name or shape.name or f"mesh{len(names)}")
    return parts, names


def cameras_json(cams: dict, pose: np.ndarray | None = None, extrinsics: bool = True, k1: float = 0.0) -> dict:
    """JSON-ready camera description: per view K, size, OpenCV distortion (k1 only) and
    (optionally) R, t."""
    out = {"convention": "OpenCV pinhole: x_cam = R @ X_world + t (mm), pixel = K @ x_cam / z, "
                         "pixel centres at integer coordinates, "
                         + ("OpenCV radial distortion dist = [k1, k2, p1, p2, k3]" if k1 else "no distortion"),
           "cameras": {}}
    for view, c in cams.items():
        d = {"K": c.K.tolist(), "width": c.width, "height": c.height,
             "fx": c.K[0, 0], "fy": c.K[1, 1], "cx": c.K[0, 2], "cy": c.K[1, 2], "dist": [float(k1), 0.0, 0.0, 0.0, 0.0]}
        if extrinsics:
            d.update({"R": c.R.tolist(), "t": c.t.tolist()})
        out["cameras"][view] = d
    if pose is not None and extrinsics:
        out["board_to_world"] = pose.tolist()
    return out
