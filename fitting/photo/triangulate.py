"""3-D positions of labelled grid nodes from two calibrated photos, and the deformation that
moves the model's grid nodes there.

- Nodes labelled in both views are triangulated (``cv2.triangulatePoints``, then checked by
  their reprojection error: a node whose two labels disagree lands far from one ray).
- A node seen in one view only is held to that view's **ray**: the model may move it across
  the ray but not along it, so its depth comes from the current model (the surface around
  it, which the triangulated nodes place) and is re-read at every iteration.
- :func:`deform` moves a mesh so its handles meet these constraints while the displacement
  stays smooth: a soft biharmonic energy (cotangent Laplacian, ``D^T L^T M^-1 L D``) plus
  weighted point and ray terms, one sparse solve for all three coordinates.
"""

from __future__ import annotations

import numpy as np

__all__ = ["projection_matrix", "triangulate", "ray_constraints", "node_constraints", "deform", "deform_rbf"]


def projection_matrix(camera) -> np.ndarray:
    """(3, 4) K [R | t] of a headmodel Camera."""
    return camera.K @ np.hstack([camera.R, camera.t[:, None]])


def triangulate(cam_a, cam_b, uv_a: np.ndarray, uv_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (K, 3) from pixels uv_a, uv_b (K, 2) of two cameras, and the larger of the two
    reprojection errors per point (K,) px."""
    import cv2

    if len(uv_a) == 0:
        return np.zeros((0, 3)), np.zeros(0)
    H = cv2.triangulatePoints(projection_matrix(cam_a), projection_matrix(cam_b),
                              np.asarray(uv_a, np.float64).T, np.asarray(uv_b, np.float64).T)
    X = (H[:3] / H[3]).T
    ea = np.linalg.norm(cam_a.project(X)[0] - uv_a, axis=1)
    eb = np.linalg.norm(cam_b.project(X)[0] - uv_b, axis=1)
    return X, np.maximum(ea, eb)


def ray_constraints(camera, uv: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel uv (K, 2): the point on its ray closest to ``near`` (K, 3), and the ray's
    unit direction (K, 3) (camera centre outwards)."""
    d = np.linalg.solve(camera.K, np.vstack([np.asarray(uv, np.float64).T, np.ones(len(uv))])).T @ camera.R
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = camera.center
    s = ((near - o) * d).sum(axis=1)
    return o + s[:, None] * d, d


def node_constraints(cams: dict, labels: dict, points: dict, model_nodes: np.ndarray,
                     max_reproj_px: float = 2.5):
    """Constraints for the grid nodes from both views' labels.

    cams {view: Camera}; labels {view: (J_v,) int64 node index or -1}; points {view: (J_v, 2)
    junction pixels}; model_nodes (N, 3) the current model's grid nodes (board frame).
    returns node index (K,), target (K, 3), ray (K, 3) (zero for a triangulated node), and a
    report {n_triangulated, n_single, n_rejected, reprojection_px median}."""
    views = list(cams)
    uv = {}
    for v in views:
        lab = labels[v]
        m = lab >= 0
        uv[v] = dict(zip(lab[m].tolist(), points[v][m]))
    a, b = views[0], views[1]
    both = sorted(set(uv[a]) & set(uv[b]))
    idx, tgt, ray = [], [], []
    n_rej, err_ok = 0, np.zeros(0)
    if both:
        X, err = triangulate(cams[a], cams[b], np.array([uv[a][k] for k in both]),
                             np.array([uv[b][k] for k in both]))
        ok = err < max_reproj_px
        n_rej = int((~ok).sum())
        err_ok = err[ok]
        for k, x in zip(np.array(both)[ok].tolist(), X[ok]):
            idx.append(k)
            tgt.append(x)
            ray.append(np.zeros(3))
        rejected = set(np.array(both)[~ok].tolist())
    else:
        rejected = set()
    done = set(idx) | rejected
    for v in views:
        single = [k for k in uv[v] if k not in done]
        if not single:
            continue
        p, d = ray_constraints(cams[v], np.array([uv[v][k] for k in single]), model_nodes[single])
        idx += single
        tgt += list(p)
        ray += list(d)
    report = {"nodes_triangulated": len(idx) - sum(1 for r in ray if np.any(r)),
              "nodes_single_view": sum(1 for r in ray if np.any(r)),
              "nodes_rejected_two_view_mismatch": n_rej,
              "triangulation_reprojection_px_median": float(np.median(err_ok)) if len(err_ok) else None}
    return (np.array(idx, np.int64), np.array(tgt).reshape(-1, 3), np.array(ray).reshape(-1, 3), report)


def deform(V: np.ndarray, F: np.ndarray, handles: np.ndarray, targets: np.ndarray,
           rays: np.ndarray | None = None, weights: np.ndarray | None = None,
           stiffness: float = 1.0) -> np.ndarray:
    """Smoothly deformed vertices (n, 3) of the mesh V (n, 3), F (f, 3) int64.

    handles (k,) int64 vertices; targets (k, 3); rays (k, 3): a non-zero unit ray frees the
    handle along it (only its offset across the ray is penalised), zero holds the point;
    weights (k,) per handle (default 1).  stiffness scales the biharmonic energy."""
    import igl
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    V = np.asarray(V, np.float64)
    n, k = len(V), len(handles)
    rays = np.zeros((k, 3)) if rays is None else np.asarray(rays, np.float64)
    w = np.ones(k) if weights is None else np.asarray(weights, np.float64)
    L = igl.cotmatrix(V, F)
    M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)
    Minv = sp.diags(1.0 / np.maximum(M.diagonal(), 1e-12))
    Q = (L.T @ Minv @ L).tocsr()
    Q = Q * (stiffness / max(float(np.mean(np.abs(Q.diagonal()))), 1e-12))
    Q3 = sp.kron(Q, sp.eye(3), format="csr") + 1e-8 * sp.eye(3 * n)
    # per handle P = I - r r^T (r = 0 gives I): penalise w ||P (v + d - target)||^2
    P = np.eye(3)[None] - rays[:, :, None] * rays[:, None, :]
    P = P * w[:, None, None]
    rows = (3 * handles[:, None, None] + np.arange(3)[None, :, None]).repeat(3, axis=2)
    cols = (3 * handles[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    A = sp.csr_matrix((P.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * n, 3 * n))
    rhs = np.zeros(3 * n)
    np.add.at(rhs, (3 * handles[:, None] + np.arange(3)).ravel(),
              np.einsum("kij,kj->ki", P, targets - V[handles]).ravel())
    D = spsolve((Q3 + A).tocsc(), rhs)
    return V + D.reshape(n, 3)


def deform_rbf(V: np.ndarray, handles: np.ndarray, targets: np.ndarray, smoothing: float = 1.0) -> np.ndarray:
    """The comparison deformation: (n, 3) vertices V (n, 3) moved by a thin-plate RBF of the
    handle displacements (handles (k,) int64, targets (k, 3); rays are not modelled, a
    single-view target counts as a point)."""
    from scipy.interpolate import RBFInterpolator

    V = np.asarray(V, np.float64)
    d = np.asarray(targets, np.float64) - V[handles]
    rbf = RBFInterpolator(V[handles], d, kernel="thin_plate_spline", smoothing=smoothing)
    return V + rbf(V)
