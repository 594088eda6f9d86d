"""The per-pixel pass of :func:`headmodel.raster.render`, compiled by numba.

After rasterization a frame's numpy path spends most of its time in small array operations
over the covered pixels (perspective weights, three interpolations, the texture's four
texels, the lighting, the conversion to bytes): some twenty temporaries per frame, about
two thirds of a 256 px frame of a head once the rasterizer is compiled.  This loop does the
same arithmetic per pixel without them: :func:`headmodel.raster.shade` and
:func:`headmodel.raster.sample_texture` written out, so a picture differs from the numpy
path's only by the order of a few sums (the test allows one grey level on 1 % of the pixels; the
generic head from three views came out the same bytes; see
``tests/headmodel/test_raster_kernel.py``).  The loop releases the GIL, so frames drawn on
several threads run side by side.

numba is imported on the first call, as in :mod:`headmodel._raster_kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel._jit import build_once, njit

__all__ = ["ShadeInputs", "shade_pixels"]

def _compile():
    import numba

    t = numba.types

    def sig(readonly: bool):         # decoded textures are shared read-only (scene_parts)
        tex = t.Array(t.uint8, 3, "C", readonly=readonly)
        return t.void(t.int64[::1], t.float64[:, ::1], t.float64[:, ::1], t.int64[:, ::1], t.float64[:, :, ::1],
                      t.int64[::1], t.int64, tex, t.float64[::1], t.uint8[:, ::1])

    @njit([sig(False), sig(True)])
    def kernel(tri, bary, verts, F, corner_uv, tex_id, which, tex, params, out):  # pragma: no cover
        # verts (N, 10): point, normal, albedo, 1/z; params: eye (3), key (3), light (5)
        V, normals, albedo, inv_z = verts[:, 0:3], verts[:, 3:6], verts[:, 6:9], verts[:, 9]
        eye, key = params[0:3], params[3:6]
        ambient, k_key, k_fill, k_spec, shininess = params[6], params[7], params[8], params[9], params[10]
        th, tw = tex.shape[0], tex.shape[1]
        for p in range(tri.shape[0]):
            t = tri[p]
            if t < 0 or tex_id[t] != which:
                continue
            b1, b2 = bary[p, 0], bary[p, 1]
            b = (1.0 - b1 - b2, b1, b2)
            w0 = b[0] * inv_z[F[t, 0]]
            w1 = b[1] * inv_z[F[t, 1]]
            w2 = b[2] * inv_z[F[t, 2]]
            s = w0 + w1 + w2
            w0, w1, w2 = w0 / s, w1 / s, w2 / s
            c0, c1, c2 = F[t, 0], F[t, 1], F[t, 2]
            P = np.empty(3)
            N = np.empty(3)
            A = np.empty(3)
            for j in range(3):
                P[j] = w0 * V[c0, j] + w1 * V[c1, j] + w2 * V[c2, j]
                N[j] = w0 * normals[c0, j] + w1 * normals[c1, j] + w2 * normals[c2, j]
            if which >= 0:
                u = w0 * corner_uv[t, 0, 0] + w1 * corner_uv[t, 1, 0] + w2 * corner_uv[t, 2, 0]
                v = w0 * corner_uv[t, 0, 1] + w1 * corner_uv[t, 1, 1] + w2 * corner_uv[t, 2, 1]
                x = u * tw - 0.5
                y = (1.0 - v) * th - 0.5
                fx0, fy0 = np.floor(x), np.floor(y)
                fx, fy = x - fx0, y - fy0
                x0, y0 = int(fx0) % tw, int(fy0) % th
                x1, y1 = (x0 + 1) % tw, (y0 + 1) % th
                for j in range(3):
                    top = float(tex[y0, x0, j]) * (1 - fx) + float(tex[y0, x1, j]) * fx
                    bottom = float(tex[y1, x0, j]) * (1 - fx) + float(tex[y1, x1, j]) * fx
                    A[j] = (top * (1 - fy) + bottom * fy) / 255.0
            else:
                for j in range(3):
                    A[j] = w0 * albedo[c0, j] + w1 * albedo[c1, j] + w2 * albedo[c2, j]
            # unit vectors written out: a call to another jitted function would keep numba
            # from caching this one
            ln = np.sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2])
            nx, ny, nz = (N[0] / ln, N[1] / ln, N[2] / ln) if ln > 0 else (0.0, 0.0, 0.0)
            vx, vy, vz = eye[0] - P[0], eye[1] - P[1], eye[2] - P[2]
            ln = np.sqrt(vx * vx + vy * vy + vz * vz)
            vx, vy, vz = (vx / ln, vy / ln, vz / ln) if ln > 0 else (0.0, 0.0, 0.0)
            if nx * vx + ny * vy + nz * vz < 0:        # light the side we see
                nx, ny, nz = -nx, -ny, -nz
            ndl = max(nx * key[0] + ny * key[1] + nz * key[2], 0.0)
            ndv = max(nx * vx + ny * vy + nz * vz, 0.0)
            hx, hy, hz = vx + key[0], vy + key[1], vz + key[2]
            ln = np.sqrt(hx * hx + hy * hy + hz * hz)
            hx, hy, hz = (hx / ln, hy / ln, hz / ln) if ln > 0 else (0.0, 0.0, 0.0)
            spec = max(nx * hx + ny * hy + nz * hz, 0.0) ** shininess if ndl > 0 else 0.0
            lit = ambient + k_key * ndl + k_fill * ndv
            for j in range(3):
                c = min(max(A[j] * lit + k_spec * spec, 0.0), 1.0)
                out[p, j] = np.uint8(np.rint(c * 255.0))
    return kernel


@dataclass(frozen=True)
class ShadeInputs:
    """What the per-pixel pass reads, gathered once per frame.

    V, normals, albedo : (N, 3) float64 world points, unit normals, colours in [0, 1]
    F                  : (T, 3) int64
    inv_z              : (N,) float64 1 / depth
    corner_uv, tex_id  : (T, 3, 2) float64 and (T,) int64 (-1: untextured), or None
    textures           : list of (h, w, 3) uint8 (none: every part takes its vertex colours)
    eye, key           : (3,) camera centre and world direction towards the key light
    light              : (5,) ambient, key, fill, specular, shininess
    """

    V: np.ndarray
    F: np.ndarray
    inv_z: np.ndarray
    normals: np.ndarray
    albedo: np.ndarray
    corner_uv: np.ndarray | None
    tex_id: np.ndarray | None
    textures: list
    eye: np.ndarray
    key: np.ndarray
    light: np.ndarray


def shade_pixels(tri: np.ndarray, b12: np.ndarray, inputs: ShadeInputs, out: np.ndarray) -> None:
    """Write the shaded colour of every covered pixel into ``out`` (H*W, 3) uint8, in place.

    tri (H*W,) int64 triangle per pixel (-1: left as it is); b12 (H*W, 2) float64 the
    rasterizer's screen-space weights of the triangle's corners 1 and 2.
    """
    kernel = build_once("shade", _compile)
    f8 = np.float64
    textured = inputs.corner_uv is not None and bool(inputs.textures)
    corner_uv = inputs.corner_uv if textured else np.zeros((1, 3, 2))
    tex_id = inputs.tex_id if textured else np.full(len(inputs.F), -1, dtype=np.int64)
    verts = np.column_stack([inputs.V, inputs.normals, inputs.albedo, inputs.inv_z]).astype(f8)
    params = np.concatenate([inputs.eye, inputs.key, inputs.light]).astype(f8)
    args = (np.ascontiguousarray(tri, dtype=np.int64), np.ascontiguousarray(b12, dtype=f8), verts,
            np.ascontiguousarray(inputs.F, dtype=np.int64), np.ascontiguousarray(corner_uv, dtype=f8),
            np.ascontiguousarray(tex_id, dtype=np.int64))
    # one pass per texture (and one for the untextured parts): no texture is copied
    kernel(*args, -1, np.zeros((1, 1, 3), np.uint8), params, out)
    for k, tex in enumerate(inputs.textures if textured else []):
        kernel(*args, k, np.ascontiguousarray(tex, dtype=np.uint8), params, out)
