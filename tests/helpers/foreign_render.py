"""A ray tracer for the scenes of :mod:`helpers.foreign_scene`, written apart from
``synth.shading`` so the photo fit meets a second look (issue 18).

Per pixel ``supersample``² rays through the distorted lens (OpenCV's radial model, inverted
per ray by ``cv2.undistortPointsIter``), open3d's ``RaycastingScene``, smooth normals from
the hit's barycentric coordinates.  Light: a warm key light from the side that is a disc
(one jittered shadow ray per sample: soft shadows), a cool fill from the camera, a sky
term; skin with wrapped diffuse and a Schlick-weighted highlight, paint matte.  The camera:
lens blur, a Bayer mosaic with shot and read noise, demosaicing (OpenCV's bilinear), an S
tone curve, unsharp masking (as cameras sharpen) and JPEG with the chroma subsampling asked.
"""

from __future__ import annotations

import io

import numpy as np

from fitting.photo.projection import sample_image
from headmodel.geometry import vertex_normals
from helpers.foreign_scene import ForeignLook, ForeignScene

__all__ = ["render_view", "encode"]

_TILE_ROWS = 160


def _linear(srgb) -> np.ndarray:
    c = np.asarray(srgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _field(P: np.ndarray, seed: int, wavelength: float, terms: int = 5) -> np.ndarray:
    """(N,) smooth noise in about [-1, 1] (sums of plane waves of one seed)."""
    r = np.random.default_rng(seed)
    out = np.zeros(len(P))
    for _ in range(terms):
        k = r.standard_normal(3)
        k *= 2 * np.pi / (wavelength * r.uniform(0.6, 1.5) * np.linalg.norm(k))
        out += np.sin(P @ k + r.uniform(0, 2 * np.pi))
    return out / np.sqrt(terms / 2)


class _Tracer:
    """The scene's meshes in one open3d RaycastingScene, their normals and materials."""

    def __init__(self, scene: ForeignScene, look: ForeignLook, seed: int):
        import cv2
        import open3d as o3d
        from scipy.spatial import cKDTree

        self.rc = o3d.t.geometry.RaycastingScene()
        self.meshes, self.normals = scene.meshes, []
        for m in scene.meshes:
            self.rc.add_triangles(o3d.core.Tensor(m.V.astype(np.float32)), o3d.core.Tensor(m.F.astype(np.uint32)))
            self.normals.append(vertex_normals(m.V, m.F))
        self.light, self.seed = scene.light, seed
        r = np.random.default_rng(seed)
        self.line_mm = r.uniform(*look.line_mm)
        t = scene.info["skin_tone"]
        self.paint = _linear(_paint(look.paint, t, r))
        self.skin = _linear((1 - t) * np.array([0.93, 0.77, 0.67]) + t * np.array([0.38, 0.24, 0.17]))
        self.grid = cKDTree(scene.head.grid)
        b = next(m for m in scene.meshes if m.material == "board")
        self.board_inv = np.linalg.inv(b.data["frame"])
        self.board_px_mm = 8.0
        w, h = b.data["size"]
        from fitting.photo.cameras import charuco_board
        from subject.manifest import Board

        spec = scene.info["board"]
        img = charuco_board(Board(**spec)).generateImage((int(w * 8), int(h * 8)), marginSize=0, borderBits=1)
        self.board_img = cv2.GaussianBlur(img.astype(np.float32) / 255.0, (0, 0), 0.6)

    def trace(self, origin: np.ndarray, dirs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, 3) linear radiance along rays ``dirs`` (N, 3) unit from ``origin`` (3,)."""
        import open3d as o3d

        rays = np.hstack([np.broadcast_to(origin, dirs.shape), dirs]).astype(np.float32)
        hit = self.rc.cast_rays(o3d.core.Tensor(rays))
        t = hit["t_hit"].numpy().astype(np.float64)
        gid = hit["geometry_ids"].numpy().astype(np.int64)
        prim = hit["primitive_ids"].numpy().astype(np.int64)
        uv = hit["primitive_uvs"].numpy().astype(np.float64)
        out = np.zeros((len(dirs), 3))
        ok = np.isfinite(t)
        P = origin + t[ok, None] * dirs[ok]
        N = np.zeros_like(P)
        albedo = np.zeros_like(P)
        spec = np.zeros(len(P))
        shine = np.full(len(P), 30.0)
        wrap = np.zeros(len(P))
        g, pr, bu = gid[ok], prim[ok], uv[ok]
        for k, m in enumerate(self.meshes):
            sel = g == k
            if not sel.any():
                continue
            f = m.F[pr[sel]]
            w = np.stack([1 - bu[sel, 0] - bu[sel, 1], bu[sel, 0], bu[sel, 1]], -1)
            n = np.einsum("nk,nkj->nj", w, self.normals[k][f])
            N[sel] = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            albedo[sel], spec[sel], shine[sel], wrap[sel] = self._material(m, P[sel], k)
        d = dirs[ok]
        flip = np.einsum("ij,ij->i", N, d) > 0
        N[flip] *= -1
        out[ok] = self._light(P, N, d, albedo, spec, shine, wrap, rng)
        return out

    def _material(self, m, P, k):
        n = len(P)
        if m.material == "skin":
            a = self.skin * (1 + 0.10 * _field(P, self.seed + 1, 30.0)[:, None]
                             + 0.05 * _field(P, self.seed + 2, 5.0)[:, None])
            a[:, 0] *= 1 + 0.06 * _field(P, self.seed + 3, 20.0)
            d, _ = self.grid.query(P, distance_upper_bound=self.line_mm, workers=2)
            cover = np.clip((0.5 * self.line_mm - d) / 0.12 + 0.5, 0, 1)[:, None]
            a = (1 - cover) * a + cover * self.paint
            return a, 0.35 * (1 - cover[:, 0]), np.full(n, 35.0), np.full(n, 0.35)
        if m.material == "hair":
            s = np.sin(P @ m.data["strand"] * 2.5 + 3 * _field(P, self.seed + 4, 12.0))
            a = _linear(m.data["albedo"]) * (0.65 + 0.35 * s)[:, None]
            return a, np.full(n, 0.25), np.full(n, 12.0), np.zeros(n)
        if m.material == "eye":
            v = P - m.data["centre"]
            c = v[:, 2] / np.linalg.norm(v, axis=1)
            a = np.where((c > 0.985)[:, None], 0.02, np.where((c > 0.93)[:, None], _linear([0.30, 0.20, 0.12]),
                                                             _linear([0.85, 0.82, 0.78])))
            return np.broadcast_to(a, (n, 3)).copy(), np.full(n, 1.0), np.full(n, 200.0), np.zeros(n)
        if m.material == "board":
            q = P @ self.board_inv[:3, :3].T + self.board_inv[:3, 3]
            # the quiet zone round the printed area is white
            v = sample_image(self.board_img, q[:, :2] * self.board_px_mm - 0.5, outside=1.0)
            a = (0.03 + 0.80 * v)[:, None] * np.ones(3)
            return a, np.full(n, 0.05), np.full(n, 10.0), np.zeros(n)
        if m.material == "cloth":
            a = _linear(m.data["albedo"]) * (0.85 + 0.15 * _field(P, self.seed + 5, 40.0))[:, None]
            return a, np.full(n, 0.02), np.full(n, 5.0), np.full(n, 0.2)
        return np.broadcast_to(_linear(m.data["albedo"]), (n, 3)).copy(), np.zeros(n), np.full(n, 5.0), np.zeros(n)

    def _light(self, P, N, d, albedo, spec, shine, wrap, rng):
        import open3d as o3d

        L = self.light["direction"]
        rad = np.radians(self.light["radius_deg"])
        e1 = np.cross(L, [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(L, e1)
        r, phi = rad * np.sqrt(rng.uniform(0, 1, len(P))), rng.uniform(0, 2 * np.pi, len(P))
        Ls = L + (r * np.cos(phi))[:, None] * e1 + (r * np.sin(phi))[:, None] * e2
        Ls /= np.linalg.norm(Ls, axis=1, keepdims=True)
        rays = np.hstack([P + 0.3 * N, Ls]).astype(np.float32)
        lit = ~self.rc.test_occlusions(o3d.core.Tensor(rays)).numpy()
        ndl = np.einsum("ij,ij->i", N, Ls)
        diff = np.clip((ndl + wrap) / (1 + wrap), 0, None) * lit
        warm = self.light["warmth"]
        key = self.light["key"] * np.array([1 + warm, 1.0, 1 - warm])
        fill = self.light["fill"] * np.array([1 - warm, 1.0, 1 + warm]) * np.clip(-np.einsum("ij,ij->i", N, d), 0, None)[:, None]
        sky = self.light["sky"] * (0.55 + 0.45 * N[:, 1])[:, None]
        h = Ls - d
        h /= np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-12)
        fres = 0.04 + 0.96 * (1 - np.clip(-np.einsum("ij,ij->i", N, d), 0, 1)) ** 5
        hl = spec * fres * np.clip(np.einsum("ij,ij->i", N, h), 0, 1) ** shine * lit * (ndl > 0) * (shine + 8) / 8
        return albedo * (diff[:, None] * key + fill + sky) + hl[:, None] * key


_DARK_PAINTS = [(0.04, 0.04, 0.05), (0.05, 0.22, 0.08), (0.30, 0.04, 0.08), (0.22, 0.05, 0.30)]
_LIGHT_PAINTS = [(0.92, 0.92, 0.88), (0.90, 0.80, 0.15), (0.55, 0.90, 0.55), (0.60, 0.85, 0.95)]


def _paint(paint, tone: float, r: np.random.Generator):
    """sRGB paint: as given, a dark blue (None; a light paint on dark skin) or 'other'."""
    if isinstance(paint, tuple):
        return paint
    if paint is None and tone <= 0.65:
        return r.uniform(0.03, 0.12), r.uniform(0.05, 0.16), r.uniform(0.24, 0.45)
    pool = _DARK_PAINTS if paint == "other" and tone <= 0.5 else _LIGHT_PAINTS
    return pool[r.integers(len(pool))]


def render_view(scene: ForeignScene, view: str, look: ForeignLook, seed: int) -> np.ndarray:
    """(H, W, 3) uint8 sRGB photo of ``scene`` from camera ``view`` (before JPEG)."""
    import cv2

    cam = scene.cameras[view]
    w, h = cam["size"]
    s = look.supersample
    rng = np.random.default_rng([seed, 1 if view == "front" else 2])
    tracer = _Tracer(scene, look, seed)
    origin = -cam["R"].T @ cam["t"]
    linear = np.zeros((h, w, 3))
    off = (np.arange(s) + 0.5) / s - 0.5
    for r0 in range(0, h, _TILE_ROWS):
        rows = np.arange(r0, min(h, r0 + _TILE_ROWS))
        yy, xx = np.meshgrid((rows[:, None] + off).ravel(), (np.arange(w)[:, None] + off).ravel(), indexing="ij")
        jit = rng.uniform(-0.5 / s, 0.5 / s, (2,) + xx.shape)
        pts = np.stack([xx + jit[0], yy + jit[1]], -1).reshape(-1, 1, 2)
        n = cv2.undistortPoints(pts, cam["K"], cam["dist"], R=None, P=None, criteria=
                                    (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-9)).reshape(-1, 2)
        d = np.hstack([n, np.ones((len(n), 1))]) @ cam["R"]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        rad = tracer.trace(origin, d, rng).reshape(len(rows), s, w, s, 3)
        linear[rows] = rad.mean(axis=(1, 3))
    return _camera_finish(linear, look, rng)


def _camera_finish(linear: np.ndarray, look: ForeignLook, rng: np.random.Generator) -> np.ndarray:
    import cv2

    h, w, _ = linear.shape
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    x = linear * (1 - 0.25 * r2)[..., None]
    lum = x @ np.array([0.2126, 0.7152, 0.0722])
    x = x * (0.85 / max(np.percentile(lum, 99.7), 1e-6))
    x = cv2.GaussianBlur(x.astype(np.float32), (0, 0), rng.uniform(0.35, 0.7))
    bayer = np.empty((h, w), np.float32)
    bayer[0::2, 0::2], bayer[0::2, 1::2] = x[0::2, 0::2, 0], x[0::2, 1::2, 1]
    bayer[1::2, 0::2], bayer[1::2, 1::2] = x[1::2, 0::2, 1], x[1::2, 1::2, 2]
    level = rng.uniform(*look.noise) / 255.0
    bayer = bayer + rng.standard_normal(bayer.shape).astype(np.float32) * np.sqrt(
        level ** 2 * (0.3 + 2.0 * np.clip(bayer, 0, None)))
    raw = np.clip(bayer * 65535, 0, 65535).astype(np.uint16)
    rgb = cv2.cvtColor(raw, cv2.COLOR_BayerBG2RGB).astype(np.float32) / 65535.0
    g = np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * np.clip(rgb, 0, None) ** (1 / 2.4) - 0.055)
    g = np.clip(g + 0.08 * np.sin(np.pi * (g - 0.5)) * (g * (1 - g)) * 4, 0, 1)
    sharp = cv2.addWeighted(g, 1.4, cv2.GaussianBlur(g, (0, 0), 1.2), -0.4, 0)
    return np.clip(np.round(sharp * 255), 0, 255).astype(np.uint8)


def encode(image: np.ndarray, look: ForeignLook, rng: np.random.Generator) -> tuple[bytes, str]:
    """(file bytes, extension): JPEG with ``look.chroma`` subsampling at a drawn quality, or PNG."""
    from PIL import Image

    buf = io.BytesIO()
    if look.chroma == "png":
        Image.fromarray(image).save(buf, format="PNG")
        return buf.getvalue(), "png"
    sub = {"4:4:4": 0, "4:2:2": 1, "4:2:0": 2}[look.chroma]
    Image.fromarray(image).save(buf, format="JPEG", quality=int(rng.integers(*look.jpeg_quality, endpoint=True)),
                                subsampling=sub)
    return buf.getvalue(), "jpg"
