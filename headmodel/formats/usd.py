"""USD (.usda / .usdc / .usdz, through usd-core): the model as UsdSkel blend shapes and joints.

Stage: millimetres (``metersPerUnit`` 0.001), y up, the face along +z: the model's own frame.
``/<Model>`` is a SkelRoot holding a Skeleton whose joints are the model's Transforms
(paths such as ``HeadX/HeadY/HeadZ/Jaw``, rest = bind = the neutral pose, VRML centres
folded into the joints' translations) and one Mesh per IndexedFaceSet, named after it,
with points in skeleton space, texture coordinates as face-varying ``primvars:st`` with
VRML's own indices, and a rigid binding (``skel:jointIndices`` constant, one joint) to the
Transform that holds it, so head, eye and jaw motion is skinning.

Every mesh an ADT table displaces gets one UsdSkelBlendShape per table and side
(:func:`headmodel.blend_targets.side_shapes`): ``open_jaw``, and ``stretch_l_cornerlip`` plus
``stretch_l_cornerlip_neg`` for a two-sided FAP.  The primary offsets are the motion at the
outermost border; each interior border is a UsdSkelInbetweenShape at weight
``border / outermost``; UsdSkel interpolates linearly between them and extrapolates past 1,
which is the piecewise-linear ADT exactly.  The shape weight for amplitude F is
``max(±F, 0) / |outermost border|`` (``customData`` of each BlendShape holds fap / viseme /
expression, side and reach).  A SkelAnimation carries the weights and joint transforms:
neutral, or time-sampled from a FAP stream at its fps (``timeCodesPerSecond``).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.adt import ADT
from headmodel.adt_eval import compile_adt
from headmodel.atomic import atomic_path
from headmodel.blend_targets import mesh_targets, side_shapes, side_weights, target_key
from headmodel.fap_values import FAPValues
from headmodel.formats._gltf_anim import continuous_quaternions
from headmodel.formats._gltf_scene import axis_angle_quaternion, image_bytes, node_trs
from headmodel.scenegraph import Scene, Shape, Transform

__all__ = ["UsdOptions", "write_usd", "SUFFIXES"]

SUFFIXES = (".usda", ".usdc", ".usdz")


@dataclass(frozen=True)
class UsdOptions:
    """extra_targets : ExtraTargets (headmodel.formats.gltf) added as plain blend shapes."""

    extra_targets: tuple = ()


def _pxr():
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, UsdUtils, Vt
    except ImportError:
        raise ValueError("USD export needs usd-core (pip install usd-core)") from None
    return Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, UsdUtils, Vt


def _identifier(name: str) -> str:
    out = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return out if out and not out[0].isdigit() else f"_{out}"


def _joints(scene: Scene) -> tuple[list[str], list[Transform], dict[int, str]]:
    """Joint paths and Transforms in parent-first order; id(Shape) -> the joint holding it."""
    paths, nodes, holder = [], [], {}

    def visit(n, parent: str | None) -> None:
        if isinstance(n, Transform):
            path = _identifier(n.name or f"T{len(paths)}")
            path = f"{parent}/{path}" if parent else path
            paths.append(path)
            nodes.append(n)
            parent = path
        elif isinstance(n, Shape):
            if parent is not None:
                holder[id(n)] = parent
            return
        for c in getattr(n, "children", []):
            visit(c, parent)

    for r in scene.roots:
        visit(r, None)
    return paths, nodes, holder


def write_usd(path, scene: Scene, adt: ADT, *, base_dir=None, stream=None,
              options: UsdOptions = UsdOptions()) -> int:
    """Write the model as USD (format from the suffix), atomically; the file's size in bytes.

    Textures go inside a .usdz; beside a .usda / .usdc as ``<stem>_<image name>``."""
    Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, UsdUtils, Vt = _pxr()
    path = Path(path)
    kind = path.suffix.lower()
    if kind not in SUFFIXES:
        raise ValueError(f"USD file must end in {', '.join(SUFFIXES)}")
    compiled = compile_adt(adt, scene, dtype=np.float64)
    neutral = scene.copy()
    names = neutral.names()
    for node, fields in compiled.transform_fields(FAPValues()).items():
        for field, value in fields.items():
            setattr(names[node], field, value)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".headforge-usd-", dir=path.parent) as tmp:
        tmp = Path(tmp)
        layer = tmp / (path.stem + (".usdc" if kind == ".usdz" else kind))
        textures = _build_stage(layer, neutral, adt, compiled, base_dir, stream, options, tmp, path.stem)
        if kind == ".usdz":
            with atomic_path(path) as out:
                if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(layer)), str(out)):
                    raise ValueError("usd-core could not write the .usdz package")
        else:
            for tex in textures:
                shutil.copyfile(tmp / tex, path.parent / tex)
            with atomic_path(path) as out:
                shutil.copyfile(layer, out)
    return path.stat().st_size


def _build_stage(layer: Path, scene: Scene, adt: ADT, compiled, base_dir, stream, options: UsdOptions,
                 tmp: Path, stem: str) -> list[str]:
    Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, UsdUtils, Vt = _pxr()
    stage = Usd.Stage.CreateNew(str(layer))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.001)
    root_path = Sdf.Path("/" + _identifier(scene.title.split()[0] if scene.title else "HeadForge"))
    root = UsdSkel.Root.Define(stage, root_path)
    stage.SetDefaultPrim(root.GetPrim())
    paths, joints, holder = _joints(scene)
    skel = UsdSkel.Skeleton.Define(stage, root_path.AppendChild("Skeleton"))
    rest_local = [t.matrix() for t in joints]
    world = {}
    for p, m in zip(paths, rest_local):
        parent = p.rsplit("/", 1)[0] if "/" in p else None
        world[p] = (world[parent] @ m) if parent else m
    skel.CreateJointsAttr().Set(Vt.TokenArray(paths))
    skel.CreateRestTransformsAttr().Set(Vt.Matrix4dArray([Gf.Matrix4d(*m.T.ravel()) for m in rest_local]))
    skel.CreateBindTransformsAttr().Set(Vt.Matrix4dArray([Gf.Matrix4d(*world[p].T.ravel()) for p in paths]))
    anim = UsdSkel.Animation.Define(stage, skel.GetPath().AppendChild("Animation"))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().AddTarget(anim.GetPath())
    UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().AddTarget(skel.GetPath())
    anim.CreateJointsAttr().Set(Vt.TokenArray(paths))

    meshes = scene.meshes()
    targets = mesh_targets(adt, {k: v.n_points for k, v in meshes.items()})
    textures, materials = [], {}
    channels: dict[str, tuple] = {}       # animation blend shape token -> (what drives it, SideShape)
    for shape, m in scene.shapes():
        ifs = shape.geometry
        name = _identifier(ifs.name or shape.name or f"mesh{len(all_shapes)}")
        mesh = UsdGeom.Mesh.Define(stage, root_path.AppendChild(name))
        lin = m[:3, :3]
        pts = ifs.points @ lin.T + m[:3, 3]
        mesh.CreatePointsAttr().Set(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(ifs.face_sizes.astype(np.int32)))
        mesh.CreateFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(ifs.face_index.astype(np.int32)))
        mesh.CreateSubdivisionSchemeAttr().Set(UsdGeom.Tokens.none)
        mesh.CreateDoubleSidedAttr().Set(not ifs.solid)
        if not ifs.ccw:
            mesh.CreateOrientationAttr().Set(UsdGeom.Tokens.leftHanded)
        mesh.CreateExtentAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*pts.min(axis=0)), Gf.Vec3f(*pts.max(axis=0))]))
        pv_api = UsdGeom.PrimvarsAPI(mesh)
        if ifs.tex_points is not None and len(ifs.tex_points):
            st = pv_api.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
            st.Set(Vt.Vec2fArray.FromNumpy(ifs.tex_points.astype(np.float32)))
            idx = ifs.tex_index if ifs.tex_index is not None else ifs.face_index
            st.SetIndices(Vt.IntArray.FromNumpy(idx.astype(np.int32)))
        if ifs.colors is not None and len(ifs.colors) == ifs.n_points:
            dc = pv_api.CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.vertex)
            dc.Set(Vt.Vec3fArray.FromNumpy(np.clip(ifs.colors, 0, 1).astype(np.float32)))
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        if id(shape) in holder:
            binding.CreateJointIndicesPrimvar(True, 1).Set(Vt.IntArray([paths.index(holder[id(shape)])]))
            binding.CreateJointWeightsPrimvar(True, 1).Set(Vt.FloatArray([1.0]))
            binding.CreateGeomBindTransformAttr().Set(Gf.Matrix4d(1.0))
        shapes, tokens = [], []
        for s in (side_shapes(targets[ifs.name]) if ifs.name in targets else []):
            bs = UsdSkel.BlendShape.Define(stage, mesh.GetPath().AppendChild(_identifier(s.label)))
            bs.CreatePointIndicesAttr().Set(Vt.IntArray.FromNumpy(s.vertices.astype(np.int32)))
            bs.CreateOffsetsAttr().Set(Vt.Vec3fArray.FromNumpy((s.primary @ lin.T).astype(np.float32)))
            for k, (w, off) in enumerate(zip(s.inbetween_weights, s.inbetweens)):
                ib = bs.CreateInbetween(f"border{k}")
                ib.SetWeight(float(w))
                ib.SetOffsets(Vt.Vec3fArray.FromNumpy((off @ lin.T).astype(np.float32)))
            key = target_key(s.fap, s.name, 0, s.sign * s.reach)
            key.pop("start"), key.pop("end")
            bs.GetPrim().SetCustomData({**key, "side": "positive" if s.sign > 0 else "negative",
                                        "reach": int(s.reach)})
            shapes.append(bs)
            tokens.append(_channel(channels, s.label, ("adt", s.table, s.sign, s.reach), s, name))
        for t in options.extra_targets:
            if ifs.name not in t.displacements:
                continue
            d = np.asarray(t.displacements[ifs.name], dtype=np.float64).reshape(-1, 3)
            rows = np.flatnonzero(np.any(d != 0, axis=1))
            bs = UsdSkel.BlendShape.Define(stage, mesh.GetPath().AppendChild(_identifier(t.name)))
            bs.CreatePointIndicesAttr().Set(Vt.IntArray.FromNumpy(rows.astype(np.int32)))
            bs.CreateOffsetsAttr().Set(Vt.Vec3fArray.FromNumpy((d[rows] @ lin.T).astype(np.float32)))
            bs.GetPrim().SetCustomData(dict(t.record))
            shapes.append(bs)
            tokens.append(_channel(channels, _identifier(t.name), ("extra", t.name), None, name))
        if shapes:
            binding.CreateBlendShapesAttr().Set(Vt.TokenArray(tokens))
            rel = binding.CreateBlendShapeTargetsRel()
            for b in shapes:
                rel.AddTarget(b.GetPath())
        mat = _material(stage, root_path, shape, base_dir, tmp, stem, materials, textures)
        if mat is not None:
            UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    anim.CreateBlendShapesAttr().Set(Vt.TokenArray(list(channels)))
    _animate(stage, anim, adt, compiled, joints, [v[1] for v in channels.values()], stream)
    stage.GetRootLayer().Save()
    return textures


def _channel(channels: dict, token: str, driver: tuple, shape, mesh: str) -> str:
    """The animation channel of a mesh's blend shape: meshes share one where the same table
    side drives them alike (open_jaw on Face and Tongue), else the token names the mesh."""
    if token in channels and channels[token][0] != driver:
        token = f"{token}_{mesh}"
    channels.setdefault(token, (driver, shape))
    return token


def _trs(tr: Transform, fields: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = Transform(tr.name, translation=tr.translation, rotation=tr.rotation, scale=tr.scale, center=tr.center,
                  scale_orientation=tr.scale_orientation)
    for k, v in fields.items():
        setattr(t, k, np.asarray(v, dtype=np.float64))
    trs = node_trs(t, unit=1.0)
    if "matrix" in trs:
        raise ValueError(f"Transform {tr.name!r}: a non-uniform scale with its own orientation is no joint TRS")
    return (np.array(trs.get("translation", [0.0, 0.0, 0.0])), np.array(trs.get("rotation", [0.0, 0.0, 0.0, 1.0])),
            np.array(trs.get("scale", [1.0, 1.0, 1.0])))


def _animate(stage, anim, adt: ADT, compiled, joints: list[Transform], shapes: list, stream) -> None:
    """Joint TRS and blend shape weights (``shapes``: a SideShape per channel, None for extra
    targets, whose weight is 0), neutral or one time sample per stream frame."""
    Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, UsdUtils, Vt = _pxr()
    if stream is None:
        frames = [FAPValues()]
    else:
        frames = [FAPValues(low=np.nan_to_num(stream.values[i]), viseme=stream.viseme[i, :3],
                            expression=stream.expression[i, :4]) for i in range(stream.n_frames)]
    low = np.array([f.low for f in frames])
    vis = np.array([f.viseme for f in frames])
    exp = np.array([f.expression for f in frames])
    cols = [i for i, s in enumerate(shapes) if s is not None]
    weights = np.zeros((len(frames), len(shapes)))
    weights[:, cols] = side_weights(adt, [shapes[i] for i in cols], low, vis, exp)
    per_frame = [compiled.transform_fields(f) for f in frames]
    trs = [[_trs(j, fields.get(j.name, {})) for j in joints] for fields in per_frame]
    quats = continuous_quaternions(np.array([[r for _, r, _ in row] for row in trs]).reshape(-1, 4)) \
        .reshape(len(frames), len(joints), 4) if joints else np.zeros((len(frames), 0, 4))
    attrs = (anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr(),
             anim.CreateBlendShapeWeightsAttr())
    if stream is not None:
        stage.SetTimeCodesPerSecond(float(stream.fps))
        stage.SetFramesPerSecond(float(stream.fps))
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(len(frames) - 1)
    for i, row in enumerate(trs):
        time = Usd.TimeCode(i) if stream is not None else Usd.TimeCode.Default()
        attrs[0].Set(Vt.Vec3fArray([Gf.Vec3f(*t) for t, _, _ in row]), time)
        attrs[1].Set(Vt.QuatfArray([Gf.Quatf(float(q[3]), Gf.Vec3f(*q[:3])) for q in quats[i]]), time)
        attrs[2].Set(Vt.Vec3hArray([Gf.Vec3h(*s) for _, _, s in row]), time)
        attrs[3].Set(Vt.FloatArray.FromNumpy(weights[i].astype(np.float32)), time)


def _material(stage, root_path, shape: Shape, base_dir, tmp: Path, stem: str, materials: dict, textures: list):
    Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, UsdUtils, Vt = _pxr()
    a = shape.appearance
    if a is None:
        return None
    key = (a.diffuse_color, a.texture_url, a.transparency, a.shininess)
    if key in materials:
        return materials[key]
    mpath = root_path.AppendChild("Materials").AppendChild(f"M{len(materials)}")
    mat = UsdShade.Material.Define(stage, mpath)
    pbs = UsdShade.Shader.Define(stage, mpath.AppendChild("Surface"))
    pbs.CreateIdAttr("UsdPreviewSurface")
    pbs.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(np.clip(1 - a.shininess, 0, 1)))
    pbs.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    pbs.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(float(1 - a.transparency))
    color = pbs.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    color.Set(Gf.Vec3f(*a.diffuse_color))
    if a.texture_url:
        src = Path(a.texture_url)
        src = src if src.is_absolute() or base_dir is None else Path(base_dir) / src
        data, mime = image_bytes(src)
        if data is not None:
            name = f"{stem}_{src.stem}{'.jpg' if mime == 'image/jpeg' else '.png'}"
            (tmp / name).write_bytes(data)
            if name not in textures:
                textures.append(name)
            reader = UsdShade.Shader.Define(stage, mpath.AppendChild("st"))
            reader.CreateIdAttr("UsdPrimvarReader_float2")
            reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
            tex = UsdShade.Shader.Define(stage, mpath.AppendChild("Texture"))
            tex.CreateIdAttr("UsdUVTexture")
            tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(name)
            tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
            tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
            color.ConnectToSource(tex.ConnectableAPI(), "rgb")
    mat.CreateSurfaceOutput().ConnectToSource(pbs.ConnectableAPI(), "surface")
    materials[key] = mat
    return mat
