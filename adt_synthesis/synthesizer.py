"""The Animation Definition Interface: registered captures in, Animation Definition Tables out.

Second seed paper, 3.3.1 "Rapid synthesis of ADTs": the neutral model and a few deformed
phases of it per parameter are compared vertex by vertex.  Per parameter:

- interval borders come from the captured amplitudes (:func:`choose_borders`): one capture
  gives one interval (a linear motion; mirrored for bidirectional FAPs), up to
  ``max_intervals`` per side approximate a nonlinear one, with the inner borders placed
  between the captures so the table through them follows the curve (border_placement), and
  more captures than intervals are fitted by least squares;
- every moving vertex gets one displacement per interval (:func:`fit_displacements`);
  vertices whose motion stays below ``threshold_mm`` in every capture are left out;
- a node that moves rigidly about the centre of one of its Transforms (eyeballs, the jaw,
  the whole head) is written as a Transform table on that Transform instead, and the nodes
  it carries need no vertex table.

Captures are given as local points per IndexedFaceSet (same topology as the neutral), the
form both same-topology exports and registered scans arrive in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adt_synthesis.intervals import choose_borders, fit_displacements
from adt_synthesis.rigid_parts import fit_rigid_motion
from headmodel.adt import ADT, MeshTable, ParameterTable, TransformTable, fapu_scale
from headmodel.faps import fap_by_number
from headmodel.scenegraph import Scene, Shape, Transform

__all__ = ["Capture", "SynthesisSettings", "synthesize_table", "synthesize_adt"]


@dataclass
class Capture:
    """One registered capture: the model at one amplitude of one parameter.

    fap       : 1 viseme, 2 expression, 3..68 low-level
    name      : viseme / expression name for fap 1 / 2, else the FAP name
    amplitude : FAP units (intensity 0..63 for visemes and expressions)
    points    : {IndexedFaceSet DEF name: (V, 3) local points}; nodes not given did not move
    """

    fap: int
    name: str
    amplitude: float
    points: dict[str, np.ndarray]


@dataclass(frozen=True)
class SynthesisSettings:
    """threshold_mm: a vertex moving less than this in every capture is left out;
    max_intervals: intervals per side of 0; border_placement: "curved" or "captures"
    (:func:`choose_borders`); rigid_tol_mm: RMS misfit still called rigid;
    rigid_nodes: nodes that may be written as Transform tables (others always as vertices)."""

    threshold_mm: float = 0.01
    max_intervals: int = 3
    border_placement: str = "curved"
    rigid_tol_mm: float = 0.02
    rigid_nodes: tuple[str, ...] = ("LeftEye", "RightEye", "LowerTeeth", "UpperTeeth", "Tongue",
                                    "Face", "Hair")


def synthesize_adt(neutral: Scene, captures: list[Capture], fapu: dict[str, float],
                   settings: SynthesisSettings = SynthesisSettings()) -> ADT:
    """ADT with one table per parameter captured.

    neutral  : the model the captures are registered to
    captures : any number per parameter, grouped by (fap, name)
    fapu     : the model's FAPU distances (ES0 ...), written into the ADT and used to scale
    """
    groups: dict[tuple[int, str], list[Capture]] = {}
    for c in captures:
        groups.setdefault((c.fap, c.name), []).append(c)
    tables = [synthesize_table(neutral, caps, fapu, settings) for caps in groups.values()]
    return ADT(fapu=dict(fapu), tables=[t for t in tables if t.meshes or t.transforms])


def synthesize_table(neutral: Scene, captures: list[Capture], fapu: dict[str, float],
                     settings: SynthesisSettings = SynthesisSettings()) -> ParameterTable:
    """One parameter's table from its captures (all of the same fap and name)."""
    fap, name = captures[0].fap, captures[0].name
    amps = np.array([c.amplitude for c in captures], dtype=np.float64)
    if np.any(amps == 0):
        raise ValueError(f"capture of {name} at amplitude 0 says nothing about its motion")
    scale = fapu_scale(fapu, fap)
    bidirectional = fap >= 3 and fap_by_number(fap).bidirectional
    meshes = neutral.meshes()
    parents = _transform_ancestors(neutral)
    table = ParameterTable(fap, name)
    carried: set[str] = set()
    moving = {}
    for node, ifs in meshes.items():
        if not any(node in c.points for c in captures):
            continue
        P = np.stack([c.points.get(node, ifs.points) for c in captures]) - ifs.points
        if np.abs(P).max() > settings.threshold_mm:
            moving[node] = P
    borders = choose_borders(amps, bidirectional=bidirectional, max_intervals=settings.max_intervals,
                             placement=settings.border_placement,
                             motion=np.concatenate(list(moving.values()), axis=1) if moving else None)

    def carried_part(tr):
        """Neutral points and motion of everything Transform ``tr`` carries: a Transform
        table must explain all of it (a rigid tongue is no reason to move the head)."""
        names = sorted(_meshes_under(neutral, tr.name))
        P = np.concatenate([meshes[n].points for n in names])
        M = np.concatenate([moving.get(n, np.zeros((len(amps), meshes[n].n_points, 3))) for n in names], axis=1)
        return P, M

    for node in moving:
        if node in carried or node not in settings.rigid_nodes:
            continue
        tt = _rigid_table(carried_part, amps, scale, parents.get(node, []), settings)
        if tt is not None:
            table.transforms.append(tt)
            carried |= _meshes_under(neutral, tt.node)
    for node, motion in moving.items():
        if node in carried:
            continue
        mt = _mesh_table(node, motion, amps, borders, scale, settings)
        if mt is not None:
            table.meshes.append(mt)
    return table


def _mesh_table(node, motion, amps, borders, scale, settings) -> MeshTable | None:
    mag = np.linalg.norm(motion, axis=2).max(axis=0)
    verts = np.flatnonzero(mag > settings.threshold_mm)
    if len(verts) == 0:
        return None
    D = fit_displacements(amps, motion[:, verts], borders, scale)
    return MeshTable(node, borders, verts, D)


def _rigid_table(carried_part, amps, scale, ancestors, settings) -> TransformTable | None:
    """A Transform table if everything an ancestor Transform carries moves as one rotation
    about its centre (about its own axis, for X/Y/Z Transforms) or one translation."""
    for tr in ancestors:                     # innermost first
        points, motion = carried_part(tr)
        fit = fit_rigid_motion(points, points[None] + motion, amps, center=tr.center,
                               tol=settings.rigid_tol_mm)
        if fit is None:
            continue
        if fit.kind == "rotation":
            letter = tr.name[-1] if tr.name and tr.name[-1] in "XYZ" else None
            if letter is not None and abs(fit.axis["XYZ".index(letter)]) < 0.99:
                continue
            axis = fit.axis
            if letter is not None:           # snap to the Transform's own axis
                axis = np.sign(fit.axis["XYZ".index(letter)]) * np.eye(3)["XYZ".index(letter)]
            rate = fit.rate / scale          # angle per FAP unit, in units of FAPU
            direction = None if np.isclose(rate, 1.0, rtol=1e-6) else np.array([rate])
            return TransformTable(tr.name, "rotation", np.concatenate([axis, tr.rotation[3:]]),
                                  direction)
        return TransformTable(tr.name, "translation", tr.translation,
                              fit.axis * fit.rate / scale)
    return None


def _transform_ancestors(scene: Scene) -> dict[str, list[Transform]]:
    """IndexedFaceSet DEF name -> its named Transform ancestors, innermost first."""
    out = {}
    for node, _, anc in scene.walk():
        if isinstance(node, Shape) and node.geometry.name:
            out[node.geometry.name] = [a for a in reversed(anc) if isinstance(a, Transform) and a.name]
    return out


def _meshes_under(scene: Scene, transform_name: str) -> set[str]:
    tr = scene.node(transform_name)
    out, stack = set(), [tr]
    while stack:
        n = stack.pop()
        if isinstance(n, Shape) and n.geometry.name:
            out.add(n.geometry.name)
        stack.extend(getattr(n, "children", []))
    return out

