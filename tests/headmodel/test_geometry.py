"""headmodel.geometry: the gradient of a per-vertex field along the surface."""

import numpy as np

from headmodel.geometry import vertex_gradient


def _bent_strip():
    """(V, 3), (F, 3): a strip of 2 x 4 quads folded by 90 degrees along x = 1."""
    xs, ys = np.arange(3.0), np.arange(5.0)
    V = np.array([[min(x, 1.0), y, max(x - 1.0, 0.0)] for x in xs for y in ys])
    F = []
    for i in range(2):
        for j in range(4):
            a, b, c, d = i * 5 + j, (i + 1) * 5 + j, (i + 1) * 5 + j + 1, i * 5 + j + 1
            F += [[a, b, c], [a, c, d]]
    return V, np.array(F)


def test_a_linear_field_has_its_exact_gradient_on_a_flat_sheet():
    V, F = _bent_strip()
    flat = V[:, 2] == 0                       # the first fold is flat, in z = 0
    C = np.stack([0.3 * V[:, 0] - 0.1 * V[:, 1], 0.02 * V[:, 1]], axis=1)
    g = vertex_gradient(V, F, C)
    assert g.shape == (len(V), 3, 2)
    inside = flat & (V[:, 0] == 0)            # vertices whose triangles are all flat
    np.testing.assert_allclose(g[inside, :, 0], [[0.3, -0.1, 0.0]] * inside.sum(), atol=1e-12)
    np.testing.assert_allclose(g[inside, :, 1], [[0.0, 0.02, 0.0]] * inside.sum(), atol=1e-12)


def test_the_gradient_lies_along_the_surface_and_ignores_a_degenerate_triangle():
    V, F = _bent_strip()
    C = np.sin(V[:, 1])[:, None] + V[:, 2][:, None]     # varies along y and up the second fold
    g = vertex_gradient(V, F, C)[:, :, 0]
    far = V[:, 2] == 1.0                      # the fold's far edge: all its triangles lie in x = 1
    assert far.sum() == 5
    np.testing.assert_allclose(g[far, 0], 0.0, atol=1e-12)   # nothing across the surface
    np.testing.assert_allclose(g[far, 2], 1.0, atol=1e-12)   # the field's rise along z
    assert np.isfinite(g).all()
    F2 = np.vstack([F, [[0, 0, 1]]])          # a zero-area triangle adds nothing
    np.testing.assert_allclose(vertex_gradient(V, F2, C), vertex_gradient(V, F, C), atol=1e-12)


def test_mesh_edges_are_shared_read_only_and_follow_the_triangles():
    from headmodel.geometry import mesh_edges

    V, F = _bent_strip()
    E = mesh_edges(F)
    assert len(E) == len(V) + len(F) - 1 and (E[:, 0] < E[:, 1]).all()   # Euler, a disc
    assert len(np.unique(E, axis=0)) == len(E)
    assert mesh_edges(F.copy()) is E and not E.flags.writeable
    F2 = F[:-1]                                # a different mesh: its own edges
    assert len(mesh_edges(F2)) == len(E) - 1 and mesh_edges(F2) is not E
    assert mesh_edges(F.astype(np.int32)).tolist() == E.tolist()


def test_boundary_edges_are_the_rim_of_a_sheet_and_its_hole():
    from headmodel.geometry import boundary_edges

    n = 5                                      # a 5 x 5 vertex sheet, its middle quad cut out
    idx = np.arange(n * n).reshape(n, n)
    quads = [(i, j) for i in range(n - 1) for j in range(n - 1) if (i, j) != (2, 2)]
    F = np.array([t for i, j in quads for t in ([idx[i, j], idx[i, j + 1], idx[i + 1, j + 1]],
                                                [idx[i, j], idx[i + 1, j + 1], idx[i + 1, j]])])
    B = boundary_edges(F)
    assert len(B) == 4 * (n - 1) + 4 and (B[:, 0] < B[:, 1]).all()
    rim = {tuple(e) for e in B.tolist()}
    assert (int(idx[2, 2]), int(idx[2, 3])) in rim and (0, 1) in rim and (int(idx[1, 1]), int(idx[1, 2])) not in rim
    assert len(boundary_edges(np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]))) == 0   # closed
