"""A tiny model (a grid face with a jaw and an eyeball table) and the CLI runner, for the play-command tests."""

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from headmodel import adt as adt_mod
from headmodel.adt import ADT, MeshTable, ParameterTable, TransformTable
from headmodel.errors import InputError
from headmodel.formats import fap, vrml97
from headmodel.formats.fap import FAPStream
from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, Transform, polygons_from_faces
from pipeline.cli import app


FAPU = {"ES0": 60.0, "IRISD0": 12.0, "ENS0": 30.0, "MNS0": 20.0, "MW0": 50.0}


SIZE = ["--size", "64", "--backend", "numpy"]


def square_grid(n=7, w=100.0):
    xs = np.linspace(-w / 2, w / 2, n)
    X, Y = np.meshgrid(xs, xs)
    P = np.stack([X.ravel(), Y.ravel(), np.zeros(n * n)], 1)
    q = [[r * n + c, r * n + c + 1, (r + 1) * n + c + 1, (r + 1) * n + c]
         for r in range(n - 1) for c in range(n - 1)]
    return P, np.array(q)


def tiny_model(d: Path, name="tiny") -> Path:
    """A flat 'Face' grid whose lower half opens with open_jaw (2 intervals), a LeftEyeY
    Transform turned by yaw_l_eyeball, and a viseme table."""
    P, F = square_grid()
    eye = Transform("LeftEyeY", [mesh_shape("LeftEye", *box_points(8))], translation=[25, 20, 8])
    scene = Scene([Transform("Head", [mesh_shape("Face", P, F), eye])])
    low = np.flatnonzero(P[:, 1] < 0)
    jaw = np.tile([[0, -1, 0], [0, -0.5, 0]], (len(low), 1, 1))
    corner = np.flatnonzero((P[:, 0] > 20) & (np.abs(P[:, 1]) < 20))
    tables = [
        ParameterTable(3, meshes=[MeshTable("Face", [0, 512, 1024], low, jaw)]),
        ParameterTable(6, meshes=[MeshTable("Face", [-600, 0, 600], corner,
                                            np.tile([[-1, 0, 0], [1, 0, 0]], (len(corner), 1, 1)))]),
        ParameterTable(23, transforms=[TransformTable("LeftEyeY", "rotation", [0, 1, 0, 0])]),
        ParameterTable(1, "aa", meshes=[MeshTable("Face", [0, 63], low, np.tile([[0, -0.2, 0]], (len(low), 1, 1)))]),
    ]
    d.mkdir(parents=True, exist_ok=True)
    vrml97.write(scene, d / f"{name}.wrl")
    adt_mod.write(ADT(FAPU, tables), d / f"{name}.adt")
    return d


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=True)


def run_error(*args) -> InputError:
    r = run(*args)
    assert isinstance(r.exception, InputError), (r.output, r.exception)
    return r.exception


def jaw_stream(path: Path, n=5) -> Path:
    s = FAPStream.empty(n, fps=10, name="jaw")
    s.values[:, 2] = np.linspace(0, 1024, n)
    s.values[:, 22] = np.linspace(0, 30000, n)
    fap.write(s, path)
    return path


def mesh_shape(name, P, F):
    fs, fi = polygons_from_faces(F)
    return Shape(None, IndexedFaceSet(name, P, fs, fi), Appearance())


def box_points(s):
    P = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * s
    return P, np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
