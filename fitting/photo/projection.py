"""The generic head seen through the photos' cameras: which points are visible, samples along the
painted chains, the head axes the two cameras give, moments of painted lines, image sampling,
and the face's contour against the photos' outline (silhouette pairs, the outline residual and
its fit in size, position and pitch).  A leaf of :mod:`fitting.photo.pose` and its steps."""

from __future__ import annotations


import numpy as np

from headmodel.image_sampling import sample_bilinear
from fitting.photo.outline import outline_matches

__all__ = ["visible", "chain_samples", "head_rotation", "moments", "sample_image", "silhouette_pairs",
           "outline_residual", "outline_fit"]


def chain_samples(V: np.ndarray, edges: np.ndarray, step_mm: float = 1.0):
    """Points every ~step_mm along the painted edges: (S, 3) float64 and, for each, the
    edge's two vertices (S, 2) int64 and its weight along the edge (S,) float64."""
    a, b = V[edges[:, 0]], V[edges[:, 1]]
    n = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step_mm)).astype(np.int64)
    e = np.repeat(np.arange(len(edges)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    t = (k + 0.5) / n[e]
    return a[e] + t[:, None] * (b[e] - a[e]), edges[e], t


def visible(camera, V: np.ndarray, F: np.ndarray, query: np.ndarray, normals: np.ndarray,
            min_cos: float = 0.15, tol_mm: float = 1.5) -> np.ndarray:
    """(Q,) bool: query points (Q, 3) on the mesh V (n, 3), F (f, 3) that face the camera
    (normals (Q, 3), cos > min_cos) and are the first surface hit from its centre."""
    import open3d as o3d

    d = camera.center - query
    dist = np.linalg.norm(d, axis=1)
    d = d / np.maximum(dist, 1e-9)[:, None]
    facing = (normals * d).sum(axis=1) > min_cos
    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(V.astype(np.float32), F.astype(np.uint32))
    rays = np.concatenate([np.repeat(camera.center[None], len(query), 0), -d], axis=1)
    hit = rs.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
    uv, _ = camera.project(query)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= camera.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= camera.height - 1)
    return facing & (hit > dist - tol_mm) & inside


def head_rotation(cams: dict) -> np.ndarray:
    """(3, 3) head axes -> board frame from the viewing directions of 'front' and 'side'."""
    z = -cams["front"].R[2]                 # the front camera looks along the head's -z
    x = -cams["side"].R[2]                  # the side camera (on +x) along -x
    y = np.cross(z, x)
    # image up is the head's up: keep y pointing against both cameras' image y
    if y @ (cams["front"].R[1] + cams["side"].R[1]) > 0:
        y = -y
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=1)


def moments(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius of image points (n, 2): the coordinate-wise median and the
    median distance from it.  Robust, because paint found off the head (a patterned shirt,
    a board's edge: a few hundred pixels far out) moved the mean and inflated an RMS radius
    by half (issue 18's second renderer), and the start's size with it."""
    c = np.median(p, axis=0)
    return c, float(np.median(np.linalg.norm(p - c, axis=1)))


def outline_fit(cams, pairs, place, s, Rm, T, axis, rounds: int = 3):
    """(s, Rm (3, 3), T (3,)) refined from (s, Rm, T) so the Face's contour meets the
    photos' outlines: size, position and a turn about axis (3,) (the head's left-right
    axis: the pitch).  pairs(s, Rm, T, max_px) -> silhouette pairs (see silhouette_pairs);
    place(points, s, Rm, T) -> board frame.  Yaw and roll stay the cameras' (a profile and
    a jaw are too little to turn the head by about the other axes); the pitch is the
    profile's own slope, which the grid's chamfer fit alone got wrong (seed 8: its face
    tilted 7 degrees against the generic head's, the pose ended 13 mm off)."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    for _ in range(rounds):
        sil = pairs(s, Rm, T, 60.0)
        if sil is None:
            break

        def turned(a):
            return Rotation.from_rotvec(a * axis).as_matrix() @ Rm

        p = least_squares(lambda p: outline_residual(
            cams, sil, lambda q: place(q, s * np.exp(p[0]), turned(p[4]), T + p[1:4])), np.zeros(5),
            loss="soft_l1", f_scale=5.0, x_scale=np.array([0.02, 5.0, 5.0, 5.0, 0.02]), max_nfev=30).x
        s, T, Rm = s * np.exp(p[0]), T + p[1:4], turned(p[4])
    return s, Rm, T


def silhouette_pairs(cams, outline, V, normals, occluder, place, R, max_px):
    """{view: (vertex idx (k,), normal n2 (k, 2), target px (k, 2), the vertices (k, 3) in
    V)}: the Face's contour vertices (V placed by place, normals turned by R (3, 3)) and
    where along n2 the photo's outline is; None when no view has 5."""

    outlines, allowed = outline
    X, N, occ = place(V), normals @ R.T, (place(occluder[0]), occluder[1])
    out = {}
    for v, cam in cams.items():
        i, uv, n2, off = outline_matches(cam, outlines[v], X, N, occ, allowed, max_px)
        ok = np.isfinite(off)
        if ok.sum() >= 5:
            out[v] = (i[ok], n2[ok], uv[ok] + off[ok, None] * n2[ok], V[i[ok]])
    return out or None


def outline_residual(cams, sil, place):
    """(k,) px: the contour vertices' offsets along their normal from the outline points."""
    out = []
    for v, (i, n2, q, X) in sil.items():
        uv, _ = cams[v].project(place(X))
        out.append(((uv - q) * n2).sum(axis=1))
    return np.concatenate(out)


def sample_image(img: np.ndarray, uv: np.ndarray, outside: float = 30.0) -> np.ndarray:
    """Bilinear samples (n,) of a float image (H, W) at pixels uv (n, 2), in the image's dtype;
    ``outside`` off it, and no sample above ``outside``."""
    v = sample_bilinear(img, uv[:, 0], uv[:, 1], outside=outside)
    return np.minimum(v.astype(img.dtype, copy=False), outside)
