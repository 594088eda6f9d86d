"""A photo scene built apart from ``synth``: a head of another topology with the generic
head's grid painted on by hand, hair, eyes, neck, shoulders in a shirt, a ChArUco board on a
stand in front of the chest, two walls, and two cameras with 50 mm lenses (issue 18).

Nothing here comes from ``synth.photos`` or ``synth.shading``: the point is a second look
(another head, geometry, paint, light and camera model) to try the photo fit on.  The head
is an ICT-FaceKit identity (light-stage scans of real people, an optional corpus: tests/helpers/corpora.py), placed in
the generic head's frame (y up, looking along +z, mm).  "Painted by hand": the generic head
is fitted to the identity by the scan path; each grid edge's segment on that fit is sampled
every 0.3 mm, moved by a smooth random wobble along the skin and projected onto the identity's
surface; a pixel is paint where its surface point is within half the line width of those
samples.  The painter is therefore about as exact as the scan fit (1-2 mm tangentially),
which is what the fit-to-truth distance (along the surface normal) does not see.

Used by tests/helpers/foreign_render.py and bench/photo_foreign_study.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from headmodel.generic_build.topology import boundary_loops
from headmodel.geometry import vertex_normals

__all__ = ["ForeignHead", "ForeignLook", "ForeignScene", "Mesh", "painted_head", "foreign_scene", "longer_neck"]


@dataclass(frozen=True)
class ForeignHead:
    """V (n, 3) mm, F (m, 3) int the skin; grid (S, 3) mm the painted lines' centre samples on it;
    face (k, 3) the generic Face as fitted to the skin (the painter's guide: the grid's nodes
    are its vertices)."""

    V: np.ndarray
    F: np.ndarray
    grid: np.ndarray
    face: np.ndarray


@dataclass(frozen=True)
class ForeignLook:
    """What is drawn per photo pair; tuples are (low, high) ranges."""

    size: tuple[int, int] = (3000, 2000)
    focal_mm: tuple[float, float] = (45.0, 55.0)
    """Lens, 36 mm-wide sensor equivalent."""
    distance_mm: tuple[float, float] = (1100.0, 1500.0)
    roll_deg: float = 3.0
    aim_jitter_deg: float = 4.0
    k1: tuple[float, float] = (-0.05, 0.02)
    line_mm: tuple[float, float] = (1.3, 1.8)
    wobble_mm: float = 0.6
    paint: tuple | str | None = None
    """sRGB 0-1; None: a dark blue drawn per pair (on dark skin, tone over 0.65, a light paint:
    what shows); 'other': another colour that shows on the skin (dark ones on light skin,
    light ones on dark)."""
    skin_tone: tuple[float, float] = (0.0, 1.0)
    shirt: bool = True
    key_azimuth_deg: tuple[float, float] = (40.0, 85.0)
    """The key light's side angle from the front (either side, drawn)."""
    light_radius_deg: float = 6.0
    noise: tuple[float, float] = (1.5, 4.0)
    jpeg_quality: tuple[int, int] = (85, 95)
    chroma: str = "4:2:0"
    """'4:2:0', '4:2:2', '4:4:4' or 'png'."""
    supersample: int = 2


@dataclass
class Mesh:
    """V (n, 3), F (m, 3), a material name and per-material data (colours, texture)."""

    V: np.ndarray
    F: np.ndarray
    material: str
    data: dict = field(default_factory=dict)


@dataclass
class ForeignScene:
    meshes: list
    cameras: dict
    """view -> dict(K (3, 3), dist (5,), R (3, 3), t (3,), size (w, h)): OpenCV, world mm."""
    board_to_world: np.ndarray
    light: dict
    head: ForeignHead
    info: dict


def painted_head(V: np.ndarray, F: np.ndarray, fitted_face: np.ndarray, grid_edges: np.ndarray,
                 rng: np.random.Generator, *, wobble_mm: float = 0.6, max_off_mm: float = 4.0) -> ForeignHead:
    """The grid of ``grid_edges`` (G, 2) on the fitted generic Face ``fitted_face`` (n, 3),
    drawn onto the skin V, F with a wobble of about ``wobble_mm``; samples whose fit lies
    over ``max_off_mm`` from the skin (no skin there to paint) are left out."""
    from headmodel.surface_distance import point_to_surface

    a, b = fitted_face[grid_edges[:, 0]], fitted_face[grid_edges[:, 1]]
    n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / 0.3), 1).astype(int)
    t = np.concatenate([np.arange(k) / k for k in n])
    s = np.repeat(np.arange(len(a)), n)
    P = a[s] + t[:, None] * (b[s] - a[s])
    P = P + wobble_mm * _smooth_field(P, rng, wavelength_mm=25.0)
    d, C, _, _ = point_to_surface(P, V, F)
    return ForeignHead(V, F, C[d < max_off_mm], fitted_face)


def _smooth_field(P: np.ndarray, rng: np.random.Generator, *, wavelength_mm: float, terms: int = 6) -> np.ndarray:
    """(N, 3) a smooth random vector field of unit-ish amplitude at P (sums of plane waves)."""
    out = np.zeros_like(P)
    for _ in range(terms):
        k = rng.standard_normal(3)
        k *= 2 * np.pi / (wavelength_mm * rng.uniform(0.7, 1.4) * np.linalg.norm(k))
        out += np.sin(P @ k + rng.uniform(0, 2 * np.pi))[:, None] * rng.standard_normal(3)
    return out / np.sqrt(terms)


def _sphere(centre, radius, n=24):
    u, v = np.meshgrid(np.linspace(0, np.pi, n), np.linspace(0, 2 * np.pi, 2 * n), indexing="ij")
    P = np.stack([np.sin(u) * np.cos(v), np.cos(u), np.sin(u) * np.sin(v)], -1).reshape(-1, 3)
    return centre + radius * P, _grid_faces(n, 2 * n)


def _grid_faces(rows: int, cols: int, wrap: bool = False) -> np.ndarray:
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols if wrap else cols - 1), indexing="ij")
    a, b = i * cols + j, i * cols + (j + 1) % cols
    c, d = a + cols, b + cols
    return np.vstack([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])


def _hair(head: ForeignHead, rng: np.random.Generator) -> Mesh:
    """A shell over the scalp, thickening from the hairline; the ears stay in view."""
    V, F = head.V, head.F
    nose = V[np.argmax(V[:, 2])]
    rel = V - nose
    ear_z = rel[np.argmax(np.abs(rel[:, 0])), 2]
    front = np.clip((rel[:, 1] - rng.uniform(72, 92)) / 12.0, 0, 1)              # forehead hairline
    back = np.clip((rel[:, 2] - ear_z + 12.0) / -10.0, 0, 1) * np.clip((rel[:, 1] + 5.0) / 15.0, 0, 1)
    above_ear = np.clip((rel[:, 1] - 40.0) / 10.0, 0, 1) * np.clip((rel[:, 2] - ear_z - 30.0) / -10.0, 0, 1)
    w = np.maximum(front, np.maximum(back, above_ear))
    keep = (w[F] > 0).all(axis=1)
    off = 0.6 + rng.uniform(5.0, 11.0) * w ** 0.7
    Vh = V + vertex_normals(V, F) * off[:, None]
    colour = [(0.05, 0.04, 0.03), (0.22, 0.13, 0.07), (0.42, 0.30, 0.16), (0.72, 0.60, 0.40)][rng.integers(4)]
    return Mesh(Vh, F[keep], "hair", {"albedo": np.array(colour), "strand": rng.standard_normal(3)})


def _eyes_and_mouth(head: ForeignHead) -> list:
    """Eyeballs behind the skin's eye holes, a dark mouth behind a mouth hole if it has one."""
    V = head.V
    nose = V[np.argmax(V[:, 2])]
    out = []
    for loop in boundary_loops(head.F):
        c = V[loop].mean(axis=0) - nose
        extent = np.ptp(V[loop], axis=0)
        if extent.max() > 80:                     # the neck's cut
            continue
        if 10 < abs(c[0]) < 50 and 15 < c[1] < 55:
            Vs, Fs = _sphere(V[loop].mean(axis=0) - np.array([0, 0, 11.5]), 12.0)
            out.append(Mesh(Vs, Fs, "eye", {"centre": V[loop].mean(axis=0) - np.array([0, 0, 11.5])}))
        elif abs(c[0]) < 15 and -50 < c[1] < -15:
            Vs, Fs = _sphere(V[loop].mean(axis=0) - np.array([0, 0, 14.0]), 13.0)
            out.append(Mesh(Vs, Fs, "dark", {"albedo": np.array([0.05, 0.02, 0.02])}))
    return out


def _torso(head: ForeignHead, rng: np.random.Generator) -> tuple[Mesh, float]:
    """Shoulders and chest in a shirt whose collar follows the neck's cut (just outside and
    above it, so the cut is hidden) and widens to the shoulders; returns the mesh and the
    chest's front z."""
    V = head.V
    cut = V[max(boundary_loops(head.F), key=len)]
    c = cut.mean(axis=0)
    theta = np.arctan2(cut[:, 2] - c[2], cut[:, 0] - c[0])
    order = np.argsort(theta)
    a = np.linspace(-np.pi, np.pi, 72, endpoint=False)
    ring = np.stack([np.interp(a, theta[order], cut[order, k], period=2 * np.pi) for k in range(3)], -1)
    radial = np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], -1)
    collar = ring + 4.0 * radial + np.array([0.0, 6.0, 0.0])
    drops = np.concatenate([np.linspace(0, 70, 15), np.linspace(76, 420, 25)])
    s = np.clip(drops / 90.0, 0, 1)
    s = s * s * (3 - 2 * s)
    half_w, half_d = rng.uniform(175, 215), rng.uniform(100, 125)
    shoulder = np.stack([c[0] + half_w * np.cos(a), np.zeros_like(a), c[2] - 10.0 + half_d * np.sin(a)], -1)
    rings = []
    for drop, w in zip(drops, s):
        P = (1 - w) * collar + w * shoulder
        P[:, 1] = collar[:, 1] - drop - w * (collar[:, 1] - collar[:, 1].mean())
        rings.append(P)
    P = np.vstack(rings)
    colour = rng.uniform(0.05, 0.85) * (0.4 + 0.6 * rng.uniform(0, 1, 3))
    return Mesh(P, _grid_faces(len(drops), len(a), wrap=True)[:, ::-1], "cloth",
                {"albedo": colour, "folds": rng.standard_normal(3)}), float(c[2] - 10.0 + half_d)


def _board(board: dict, centre, facing) -> tuple[Mesh, np.ndarray]:
    """The printed board (its white quiet zone) and its pose in OpenCV's board frame."""
    from subject.manifest import Board
    from synth.board import MARGIN_SQUARES, board_pose, board_quad

    spec = Board(**board)
    M = board_pose(centre, facing, spec)
    Vb, Fb, _ = board_quad(spec, M)
    size = (spec.squares_x * spec.square_mm, spec.squares_y * spec.square_mm)
    return Mesh(Vb, Fb, "board", {"frame": M, "margin": MARGIN_SQUARES * spec.square_mm, "size": size}), M


def _box(lo, hi):
    x = np.array([[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]], [lo[0], hi[1], lo[2]],
                  [lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]], [hi[0], hi[1], hi[2]], [lo[0], hi[1], hi[2]]])
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6],
                  [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]])
    return x, F


def _camera(eye, target, look: ForeignLook, rng) -> dict:
    w, h = look.size
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross([0.0, -1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    roll = np.radians(rng.uniform(-look.roll_deg, look.roll_deg))
    x, y = np.cos(roll) * x + np.sin(roll) * y, -np.sin(roll) * x + np.cos(roll) * y
    R = np.stack([x, y, z])
    f = rng.uniform(*look.focal_mm) / 36.0 * w
    K = np.array([[f, 0, w / 2 + rng.uniform(-0.01, 0.01) * w], [0, f, h / 2 + rng.uniform(-0.01, 0.01) * h], [0, 0, 1]])
    k1 = rng.uniform(*look.k1)
    dist = np.array([k1, -0.3 * k1 * rng.uniform(0, 1), 0.0, 0.0, 0.0])
    return {"K": K, "dist": dist, "R": R, "t": -R @ eye, "size": (w, h)}


def _in_frame(cam: dict, P: np.ndarray, margin: float = 0.05) -> bool:
    x = (P - (-cam["R"].T @ cam["t"])) @ cam["R"].T
    uv = x[:, :2] / x[:, 2:] * cam["K"][0, 0] + cam["K"][:2, 2]
    w, h = cam["size"]
    return bool((uv[:, 0] > margin * w).all() and (uv[:, 0] < (1 - margin) * w).all()
                and (uv[:, 1] > margin * h).all() and (uv[:, 1] < (1 - margin) * h).all())


def longer_neck(head: ForeignHead, drop_mm: float = 70.0) -> ForeignHead:
    """``head`` with its neck's cut extruded ``drop_mm`` further down (widening a little): the
    ICT skin ends just under the chin at the front, where a collar would hide the jaw."""
    cut = max(boundary_loops(head.F), key=len)
    c = head.V[cut].mean(axis=0)
    radial = head.V[cut] - c
    radial[:, 1] = 0.0
    radial /= np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-9)
    V, F, prev = [head.V], [head.F], cut
    n = len(head.V)
    steps = np.linspace(0, drop_mm, 6)[1:]
    for k, d in enumerate(steps):
        ring = head.V[cut] + np.array([0.0, -d, 0.0]) + 0.08 * d * radial
        idx = n + k * len(cut) + np.arange(len(cut))
        V.append(ring)
        a, b = prev, np.roll(prev, -1)
        a2, b2 = idx, np.roll(idx, -1)
        F.append(np.vstack([np.stack([a, a2, b], -1), np.stack([b, a2, b2], -1)]))
        prev = idx
    Vn, Fn = np.vstack(V), np.vstack(F)
    # the new strip's faces wound as the skin's: outward normals at the cut
    nrm = np.cross(Vn[Fn[-1, 1]] - Vn[Fn[-1, 0]], Vn[Fn[-1, 2]] - Vn[Fn[-1, 0]])
    if nrm @ (Vn[Fn[-1]].mean(axis=0) - c) < 0:
        Fn[len(head.F):] = Fn[len(head.F):, ::-1]
    return ForeignHead(Vn, Fn, head.grid, head.face)


def foreign_scene(head: ForeignHead, board: dict, rng: np.random.Generator, look: ForeignLook) -> ForeignScene:
    """The whole scene around ``head`` (its neck lengthened) and its two cameras ('front' on
    +z, 'side' on +x)."""
    head = longer_neck(head)
    V = head.V
    nose = V[np.argmax(V[:, 2])]
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    meshes = [Mesh(V, head.F, "skin"), _hair(head, rng), *_eyes_and_mouth(head)]
    chin_y = nose[1] - 75.0
    chest_z = nose[2] - 90.0
    if look.shirt:
        torso, chest_z = _torso(head, rng)
        meshes.append(torso)
    bc = np.array([rng.uniform(10, 60), chin_y - rng.uniform(110, 150), chest_z + rng.uniform(60, 110)])
    az = np.radians(rng.uniform(35, 55))
    facing = np.array([np.sin(az), rng.uniform(0.15, 0.45), np.cos(az)])
    board_mesh, M = _board(board, bc, facing)
    meshes.append(board_mesh)
    low = board_mesh.V[:, 1].min()
    Vp, Fp = _box(bc + [-8, low - bc[1] - 600, -8 - 20], bc + [8, low - bc[1] + 2, 8 - 20])
    meshes.append(Mesh(Vp, Fp, "plain", {"albedo": np.array([0.08, 0.08, 0.09])}))
    wall = rng.uniform(0.45, 0.85) * (0.85 + 0.15 * rng.uniform(0, 1, 3))
    for lo, hi in (([-3000, -3000, -900], [3000, 3000, -880]), ([-900, -3000, -3000], [-880, 3000, 3000])):
        Vw, Fw = _box(np.array(lo, float), np.array(hi, float))
        meshes.append(Mesh(Vw, Fw, "plain", {"albedo": wall * rng.uniform(0.9, 1.1, 3)}))
    frame = np.vstack([V[V[:, 1] > chin_y - 20], board_mesh.V])
    cams = {}
    for view, axis in (("front", np.array([0.0, 0.0, 1.0])), ("side", np.array([1.0, 0.0, 0.0]))):
        j = np.radians(rng.uniform(-look.aim_jitter_deg, look.aim_jitter_deg, 2))
        yaw = np.array([[np.cos(j[0]), 0, np.sin(j[0])], [0, 1, 0], [-np.sin(j[0]), 0, np.cos(j[0])]])
        d = yaw @ (axis + np.array([0, np.tan(j[1]) + 0.05, 0]))
        target = 0.65 * centre + 0.35 * bc
        dist = rng.uniform(*look.distance_mm)
        cam = _camera(target + dist * d / np.linalg.norm(d), target, look, rng)
        while not _in_frame(cam, frame) and dist < 2500:
            dist *= 1.08
            cam = _camera(target + dist * d / np.linalg.norm(d), target, look, np.random.default_rng(rng.integers(1 << 31)))
        cams[view] = cam
    side = rng.choice([-1.0, 1.0])
    az, el = np.radians(rng.uniform(*look.key_azimuth_deg)) * side, np.radians(rng.uniform(10, 40))
    light = {"direction": np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)]),
             "key": rng.uniform(2.2, 3.0), "fill": rng.uniform(0.25, 0.6), "sky": rng.uniform(0.2, 0.4),
             "radius_deg": look.light_radius_deg, "warmth": rng.uniform(-0.06, 0.06)}
    info = {"skin_tone": float(rng.uniform(*look.skin_tone)), "board": dict(board)}
    return ForeignScene(meshes, cams, M, light, head, info)
