"""What every deformation of the generic head needs: its meshes, feature points, FAPUs and
the smooth weight fields the deformations are made of.

All geometry is in world (= model) millimetres; the generic head's Transforms are the
identity, so a mesh's world points are its local points (:meth:`Ctx.local` converts anyway).
Weight fields are (V,) float arrays over one mesh's vertices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from headmodel.feature_points import fapu_from_points, feature_point_positions
from headmodel.generic import generic_fixed_positions, generic_regions, load_generic_head
from headmodel.generic_build.anatomy import rings_through
from headmodel.generic_build.lips import contact_halves
from headmodel.geometry import vertex_normals
from headmodel.makehuman.assets import N_BASE, assets_root, expression_unit

__all__ = ["Ctx", "load_context", "kernel", "smoothstep", "AXES", "INNER_LIP"]

# FAP positive motion -> (axis index, sign) in model axes (+x is the face's own left)
# inner-lip feature points and the lip they belong to
INNER_LIP = {"2.2": "upper", "2.6": "upper", "2.7": "upper", "2.3": "lower", "2.8": "lower", "2.9": "lower"}
AXES = {"up": (1, 1.0), "down": (1, -1.0), "left": (0, 1.0), "right": (0, -1.0), "forward": (2, 1.0)}


def smoothstep(t: np.ndarray) -> np.ndarray:
    """C1 ramp 0 -> 1 over t in [0, 1] (clipped); (n,) -> (n,)."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def kernel(d: np.ndarray, radius: float) -> np.ndarray:
    """Compact C2 falloff (1 - (d/R)^2)^3: 1 at d = 0, 0 with zero slope at d >= R."""
    r = np.clip(np.asarray(d, dtype=np.float64) / radius, 0.0, 1.0)
    return (1.0 - r * r) ** 3


@dataclass
class Ctx:
    """scene: the generic Scene; fps {label: FeaturePoint}; pos {label: (3,) mm} (with 7.1);
    fapu {U0: mm}; regions (generic_regions()); world {mesh: (V, 3)}; root: MakeHuman assets
    (None: headmodel.makehuman.assets's default; only read when a unit is asked for)."""

    scene: object
    fps: dict
    pos: dict
    fapu: dict
    regions: dict
    world: dict
    root: str | None
    _geo_cache: dict = field(default_factory=dict, repr=False)

    # -- feature points -------------------------------------------------------------------
    def fp_ref(self, label: str) -> tuple[str, np.ndarray, np.ndarray]:
        """(mesh, vertices (k,), weights (k,)) of a feature point on the surface.

        Inner-lip points (2.2, 2.6, 2.7 upper; 2.3, 2.8, 2.9 lower) sit on the contact
        contour, where the closed lips' vertices coincide; one on the wrong lip is moved to
        the nearest contour vertex of its own lip (see :data:`INNER_LIP`)."""
        if label in INNER_LIP:
            up, lo, _, _ = self.contact
            half = up if INNER_LIP[label] == "upper" else lo
            mesh, v, w = self._raw_ref(label)
            if not np.isin(v, half).all():
                j = np.argmin(np.linalg.norm(self.world["Face"][half] - self.pos[label], axis=1))
                return "Face", np.array([half[j]]), np.array([1.0])
        return self._raw_ref(label)

    def _raw_ref(self, label: str) -> tuple[str, np.ndarray, np.ndarray]:
        fp = self.fps[label]
        if fp.vertex is not None:
            return fp.node, np.array([fp.vertex]), np.array([1.0])
        tri = self.scene.node(fp.node).triangles()[fp.triangle]
        return fp.node, np.asarray(tri, dtype=np.int64), np.asarray(fp.bary, dtype=np.float64)

    def fp_motion(self, disp: dict, label: str) -> np.ndarray:
        """(3,) displacement of feature point ``label`` under {mesh: (V, 3)} ``disp``."""
        mesh, v, w = self.fp_ref(label)
        return w @ disp[mesh][v] if mesh in disp else np.zeros(3)

    def unit_mm(self, unit: str) -> float:
        """Model mm per FAP unit for a FAPU name ('MNS' ...); AU gives 1e-5 (radians)."""
        return 1e-5 if unit == "AU" else self.fapu[unit + "0"] / 1024.0

    # -- the Face as a surface ----------------------------------------------------------------
    @cached_property
    def face_quads(self) -> np.ndarray:
        f = self.scene.node("Face")
        return f.face_index.reshape(-1, 4) if np.all(f.face_sizes == 4) else None

    @cached_property
    def graph(self) -> sp.csr_matrix:
        """Face edge graph weighted by edge length (mm)."""
        f = self.scene.node("Face")
        P = self.world["Face"]
        T = f.triangles()
        e = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
        e = np.unique(np.sort(e, axis=1), axis=0)
        if self.face_quads is not None:          # quad edges only: no diagonal shortcuts
            q = self.face_quads
            e = np.unique(np.sort(np.concatenate([q[:, [0, 1]], q[:, [1, 2]], q[:, [2, 3]], q[:, [3, 0]]]),
                                  axis=1), axis=0)
        w = np.linalg.norm(P[e[:, 0]] - P[e[:, 1]], axis=1)
        n = len(P)
        return sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()

    def geodesic(self, label_or_vertices, limit: float = np.inf) -> np.ndarray:
        """(V_face,) approximate geodesic distance (mm, along Face edges) from a Face
        feature point label or from a vertex list; inf beyond ``limit``."""
        key = (label_or_vertices if isinstance(label_or_vertices, str)
               else tuple(np.asarray(label_or_vertices).tolist()), limit)
        if key in self._geo_cache:
            return self._geo_cache[key]
        if isinstance(label_or_vertices, str):
            mesh, v, _ = self.fp_ref(label_or_vertices)
            assert mesh == "Face", label_or_vertices
            p = self.pos[label_or_vertices]
            offs = np.linalg.norm(self.world["Face"][v] - p, axis=1)
        else:
            v = np.asarray(label_or_vertices, dtype=np.int64)
            offs = np.zeros(len(v))
        D = sp.csgraph.dijkstra(self.graph, directed=False, indices=v, limit=limit)
        d = (D + offs[:, None]).min(axis=0)
        self._geo_cache[key] = d
        return d

    def side(self, sign: float, mesh: str = "Face", width: float = 3.0) -> np.ndarray:
        """(V,) weight of the face's own left (sign +1) or right (-1) half: 1 beyond
        ``width`` mm of the midline on that side, 0 beyond it on the other, smooth between."""
        x = self.world[mesh][:, 0] * sign
        return smoothstep((x + width) / (2.0 * width))

    @cached_property
    def normals(self) -> np.ndarray:
        return vertex_normals(self.world["Face"], self.scene.node("Face").triangles())

    # -- MakeHuman expression units --------------------------------------------------------------
    def unit(self, name: str) -> dict:
        """{mesh: (V, 3) mm} of a MakeHuman expression unit at weight 1 (eyes never move)."""

        idx, off = expression_unit(str(assets_root(self.root)), name)
        D = np.zeros((N_BASE, 3))
        D[idx] = off
        D = D @ self.regions["makehuman_to_model"][:3, :3].T
        out = {}
        for mesh, mi in self.regions["makehuman_index"].items():
            d = np.where((mi >= 0)[:, None], D[np.maximum(mi, 0)], 0.0)
            if np.abs(d).max() > 0:
                out[mesh] = d
        return out

    # -- the mouth ------------------------------------------------------------------------------
    @cached_property
    def contact(self) -> tuple[list, list, int, int]:
        """(upper half, lower half, left corner, right corner) of the inner lip contour."""

        P = self.world["Face"]
        _, v, _ = self._raw_ref("2.2")
        loop = rings_through(self.face_quads, P, [int(v[0])], axis=0)[0]
        a, b, cl, cr = contact_halves(P, loop)
        # closed lips: the halves' heights tie, so the upper one is the one nearer 8.1
        d = self.geodesic(self._raw_ref("8.1")[1])
        return (a, b, cl, cr) if d[a].mean() < d[b].mean() else (b, a, cl, cr)

    @cached_property
    def upper(self) -> np.ndarray:
        """(V_face,) 1 on the upper lip (and everything above the mouth line), 0 on the lower
        lip and chin, 1/2 at the mouth corners; a 4 mm wide smooth seam along the contour."""
        up, lo, cl, cr = self.contact
        du, dl = self.geodesic(up + [cl, cr]), self.geodesic(lo + [cl, cr])
        return smoothstep(0.5 + (dl - du) / 4.0)

    @cached_property
    def jaw_weight(self) -> np.ndarray:
        """(V_face,) share of the jaw rotation each Face vertex follows: MakeHuman's
        mouth-open unit normalised on the chin (2.1), the upper lip held, smoothed."""
        mo = np.linalg.norm(self.unit("mouth-open")["Face"], axis=1)
        ref = self.fp_motion({"Face": mo[:, None]}, "2.1")[0]
        w = np.clip(1.25 * mo / ref, 0.0, 1.0) * (1.0 - self.upper)
        return np.clip(self.smooth(w, 3) * 1.03, 0.0, 1.0)

    def smooth(self, w: np.ndarray, iterations: int) -> np.ndarray:
        """Umbrella-average a Face field ``iterations`` times (kills kinks of masks)."""
        A = (self.graph > 0).astype(np.float64)
        A = A + A.T
        A.data[:] = 1.0
        deg = np.asarray(A.sum(axis=1)).ravel()
        for _ in range(iterations):
            w = 0.5 * w + 0.5 * (A @ w) / np.maximum(deg, 1)
        return w

    def local(self, mesh: str, world_points: np.ndarray) -> np.ndarray:
        """World points (V, 3) of ``mesh`` in its IndexedFaceSet's own frame."""
        M = np.linalg.inv(self.scene.world_matrix(mesh))
        return world_points @ M[:3, :3].T + M[:3, 3]


def load_context(makehuman_root: str | None = None) -> Ctx:
    """The generic head (headmodel.generic) as a :class:`Ctx`."""
    scene, fps = load_generic_head()
    pos = feature_point_positions(scene, fps)
    pos.update(generic_fixed_positions())
    fapu = fapu_from_points(pos)
    world = {name: scene.world_points(name) for name in scene.meshes()}
    return Ctx(scene, fps, pos, fapu, generic_regions(), world, makehuman_root)
