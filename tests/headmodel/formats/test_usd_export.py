"""USD export: UsdSkel blend shapes with inbetweens replay the ADT (UsdSkel.BlendShapeQuery),
and skinning through the skeleton replays the Transform tables (UsdSkel.SkinningQuery).

Threshold 1e-3 mm as for glTF; USD stores float32 millimetres (error about 1e-5 mm).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from headmodel.adt_eval import compile_adt
from headmodel.blend_targets import mesh_targets, side_shapes
from headmodel.fap_values import FAPValues
from headmodel.formats import fap
from headmodel.generic import generic_dir

from helpers.export_cases import TOL_MM, generic_model, random_values, shape_weight
from pxr import Usd, UsdSkel, Vt  # usd-core: a dependency of the package

MODEL = generic_dir()


@pytest.fixture(scope="module")
def model():
    return generic_model()


def _export(path, *args):
    p = subprocess.run([sys.executable, "-m", "pipeline", "export", str(MODEL), "-o", str(path), *map(str, args)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return path


def _deformed(mesh_prim, fv: FAPValues) -> np.ndarray:
    binding = UsdSkel.BindingAPI(mesh_prim)
    query = UsdSkel.BlendShapeQuery(binding)
    weights = [shape_weight(query.GetBlendShape(i).GetPrim().GetCustomData(), fv)
               for i in range(query.GetNumBlendShapes())]
    sub = query.ComputeSubShapeWeights(Vt.FloatArray(weights))
    points = mesh_prim.GetAttribute("points").Get()
    ok = query.ComputeDeformedPoints(sub[0], sub[1], sub[2], query.ComputeBlendShapePointIndices(),
                                     query.ComputeSubShapePointOffsets(), points)
    assert ok
    return np.array(points, dtype=np.float64)


def test_blend_shape_query_replays_the_adt_for_200_vectors(model, tmp_path):
    scene, adt = model
    stage = Usd.Stage.Open(str(_export(tmp_path / "head.usda")))
    assert UsdSkel.Root(stage.GetDefaultPrim())
    compiled = compile_adt(adt, scene, dtype=np.float64)
    rng = np.random.default_rng(21)
    worst = {}
    meshes = ("Face", "Tongue", "Hair", "LowerTeeth")
    prims = {m: stage.GetPrimAtPath(f"/HeadForge/{m}") for m in meshes}
    for _ in range(200):
        fv = random_values(adt, rng)
        ref = compiled.apply(scene, FAPValues(low=fv.low, viseme=fv.viseme, expression=fv.expression))
        for m in meshes:
            # mesh points are skeleton space = the model at rest (no Transform moves at rest)
            want = ref.node(m).points @ scene.world_matrix(m)[:3, :3].T + scene.world_matrix(m)[:3, 3]
            worst[m] = max(worst.get(m, 0.0), np.abs(_deformed(prims[m], fv) - want).max())
    assert max(worst.values()) < TOL_MM, worst


def test_two_sided_faps_have_a_negative_shape_and_inbetweens(model, tmp_path):
    scene, adt = model
    stage = Usd.Stage.Open(str(_export(tmp_path / "head.usdc")))
    face = stage.GetPrimAtPath("/HeadForge/Face")
    jaw = UsdSkel.BlendShape(face.GetChild("open_jaw"))
    assert sorted(round(ib.GetWeight(), 6) for ib in jaw.GetInbetweens()) == [round(435 / 1080, 6),
                                                                               round(802 / 1080, 6)]
    assert face.GetChild("stretch_l_cornerlip_neg").IsValid() and face.GetChild("stretch_l_cornerlip").IsValid()
    assert not face.GetChild("open_jaw_neg").IsValid()
    shapes = side_shapes(mesh_targets(adt, {k: v.n_points for k, v in scene.meshes().items()})["Face"])
    assert len(UsdSkel.BindingAPI(face).GetBlendShapesAttr().Get()) == len(shapes)


def test_skinning_through_the_skeleton_replays_the_transforms(model, tmp_path):
    scene, adt = model
    n = 4
    stream = fap.FAPStream.empty(n, fps=25.0)
    stream.values[:, 2] = [0, 300, 800, 1200]                  # open_jaw: Jaw rotation + Face shapes
    stream.values[:, 47] = [0, 20000, -30000, 50000]           # head_pitch
    stream.values[:, 48] = [0, -10000, 40000, 10000]           # head_yaw
    stream.values[:, 22] = [0, 50000, -80000, 20000]           # yaw_l_eyeball
    path = tmp_path / "clip.fap"
    fap.write(stream, path)
    stream = fap.read(path)
    stage = Usd.Stage.Open(str(_export(tmp_path / "clip.usda", "--fap", path)))
    assert stage.GetTimeCodesPerSecond() == 25.0 and stage.GetEndTimeCode() == n - 1
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetDefaultPrim())
    cache.Populate(root, Usd.TraverseInstanceProxies())
    (binding,) = cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())
    skel_query = cache.GetSkelQuery(binding.GetSkeleton())
    compiled = compile_adt(adt, scene, dtype=np.float64)
    for frame in range(n):
        time = Usd.TimeCode(frame)
        xforms = skel_query.ComputeSkinningTransforms(time)
        fv = FAPValues(low=np.nan_to_num(stream.values[frame]))
        ref = compiled.apply(scene, fv)
        for target in binding.GetSkinningTargets():
            prim = target.GetPrim()
            name = prim.GetName()
            if name not in ("Face", "LowerTeeth", "LeftEye", "Hair"):
                continue
            anim = skel_query.GetAnimQuery()
            points = prim.GetAttribute("points").Get()
            if target.HasBlendShapes():
                bq = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(prim))
                weights = anim.ComputeBlendShapeWeights(time)
                mapped = target.GetBlendShapeMapper().Remap(weights)
                sub = bq.ComputeSubShapeWeights(mapped)
                bq.ComputeDeformedPoints(sub[0], sub[1], sub[2], bq.ComputeBlendShapePointIndices(),
                                         bq.ComputeSubShapePointOffsets(), points)
            assert target.ComputeSkinnedPoints(xforms, points, time)
            got = np.array(points, dtype=np.float64)
            assert np.abs(got - ref.world_points(name)).max() < TOL_MM, (frame, name)


def test_usdz_packs_its_textures(tmp_path):
    out = _export(tmp_path / "head.usdz")
    import zipfile
    names = zipfile.ZipFile(out).namelist()
    assert names[0].endswith(".usdc") and any(n.endswith(".png") for n in names)
    assert Usd.Stage.Open(str(out)).GetPrimAtPath("/HeadForge/Face").IsValid()
    assert [p.name for p in tmp_path.iterdir()] == ["head.usdz"]      # nothing left beside it


def test_usd_validators_report_no_errors(tmp_path):
    """OpenUSD's own validation framework (UsdValidation: UsdSkel bindings, shading, usdz
    packaging, stage metadata, attribute types) over the exported files."""
    validation = pytest.importorskip("pxr.UsdValidation")
    validators = validation.ValidationRegistry().GetOrLoadAllValidators()
    assert len(validators) >= 20
    context = validation.ValidationContext(validators)
    for name in ("head.usdz", "head.usda"):
        errors = context.Validate(Usd.Stage.Open(str(_export(tmp_path / name))))
        bad = [e for e in errors if e.GetType() == validation.ValidationErrorType.Error]
        assert not bad, [e.GetMessage() for e in bad[:5]]
