"""The fitting tests' measurements with their random draw taken from a seed (issue 14's audit).

Cases of bench/threshold_spread.py (which documents them and how to run them); each takes a
seed and returns the figures its test bounds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from _test_modules import test_module as _test_module


def scan_cheek(seed: int) -> dict:
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from headmodel.surface_distance import point_to_surface
    from helpers.fit_subjects import cheek, generic, subject, truth_in_model

    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject(deform_seed=seed, scan_seed=seed + 1, pose_deg=(5.0, 12.0, 3.0))
    hole = np.linalg.norm(P - (pose[:3, :3] @ cheek(Vt) + pose[:3, 3]), axis=1) > 22.0
    # through a PLY file in metres and load_scan, as the test reads it
    res = fit_neutral_to_scan(scene, fps, _metres(P[hole], C[hole]), face_mask=regions["face"])
    m = res.metrics
    truth = truth_in_model(res, pose, Vt, 1000.0)
    Vf = res.scene.world_points("Face")
    d = point_to_surface(Vf[regions["face"]], truth, F)[0]
    over = np.linalg.norm(Vt - cheek(Vt), axis=1) < 15.0
    eye, e0 = res.scene.world_points("LeftEye"), scene.world_points("LeftEye")
    c0 = scene.node("LeftEyeX").center - e0.mean(0)
    return {"scan_to_fit median": m["scan_to_fit_mm"]["median"], "scan_to_fit p95": m["scan_to_fit_mm"]["p95"],
            "face fit->truth median": float(np.median(d)), "face fit->truth p95": float(np.percentile(d, 95)),
            "over the hole p95": float(np.percentile(point_to_surface(Vf[over], truth, F)[0], 95)),
            "eye pivot off": float(np.linalg.norm(res.scene.node("LeftEyeX").center - eye.mean(0) - c0))}


def _metres(P, C):
    """The cloud (mm) written as a PLY in metres and read back with its unit."""
    import tempfile

    import open3d as o3d

    from fitting.scan.cleaning import load_scan

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "neutral.ply"
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P / 1000.0))
        pc.colors = o3d.utility.Vector3dVector(C)
        o3d.io.write_point_cloud(str(f), pc)
        return load_scan(f, "m")


def scan_top(seed: int) -> dict:
    from fitting.scan.cleaning import ScanCloud
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from helpers.fit_subjects import generic, subject

    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject(deform_seed=seed, scan_seed=seed + 1)
    keep = P[:, 1] < np.percentile(Vt[:, 1], 80)
    res = fit_neutral_to_scan(scene, fps, ScanCloud(P[keep], None, C[keep]), face_mask=regions["face"])
    Vf = res.scene.world_points("Face")
    top = V0[:, 1] > np.percentile(V0[:, 1], 95)
    return {"scan_to_fit median": res.metrics["scan_to_fit_mm"]["median"],
            "top extent / generic's": float(np.ptp(Vf[top], axis=0).max() / np.ptp(V0[top], axis=0).max()),
            "kept share of the scan": float(keep.mean())}


def scan_mesh(seed: int) -> dict:
    import tempfile

    import open3d as o3d

    from _synthetic_scan import smooth_deformation
    from fitting.rigid import transform_points
    from fitting.scan.cleaning import load_scan
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from headmodel.feature_points import feature_point_positions
    from helpers.fit_subjects import generic, subject, truth_in_model

    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject(n_points=20_000, deform_seed=seed, scan_seed=seed + 1)
    front = (Vt[F].mean(axis=1)[:, 2] > Vt[:, 2].max() - 110.0)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector((Vt @ pose[:3, :3].T + pose[:3, 3]) / 10.0),
                                     o3d.utility.Vector3iVector(F[front]))
    mesh.remove_unreferenced_vertices()
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "range_mesh.ply"
        o3d.io.write_triangle_mesh(str(f), mesh)
        scan = load_scan(f, "cm")
    true_fp = feature_point_positions(scene, fps)
    labels = [k for k in ("9.3", "2.2", "8.3", "8.4", "3.5", "3.6", "2.1", "9.15") if k in true_fp]
    lm_model = smooth_deformation(np.vstack([V0, [true_fp[k] for k in labels]]), seed=seed,
                                  amplitude_mm=3.0)[len(V0):]
    landmarks = {k: transform_points(pose, p[None])[0] / 10.0 for k, p in zip(labels, lm_model)}
    res = fit_neutral_to_scan(scene, fps, scan, landmarks, face_mask=regions["face"])
    fitted = feature_point_positions(res.scene, {k: fps[k] for k in labels if fps[k].node == "Face"})
    truth = truth_in_model(res, pose, lm_model, 10.0)
    err = [np.linalg.norm(fitted[k] - truth[labels.index(k)]) for k in fitted]
    return {"scan_to_fit median": res.metrics["scan_to_fit_mm"]["median"], "landmark median": float(np.median(err)),
            "landmark max": float(np.max(err))}


def nricp_hole(seed: int) -> dict:
    from fitting.nonrigid.nricp import nricp
    from headmodel.surface_distance import point_to_surface
    from helpers.nricp_cases import bump_deform, dense_target, flat_grid

    V, F = flat_grid()
    T = bump_deform(V)
    P, N, border = dense_target(T, F, hole=((25.0, -10.0), 14.0), seed=seed - 1)
    r = nricp(V, F, P, N, border)
    err = point_to_surface(r.points, T, F)[0]
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    rho = np.hypot(V[:, 0] - 25.0, V[:, 1] + 10.0)
    in_hole, near_rim = rho < 10.0, (rho > 10.0) & (rho < 13.0)
    return {"inner median": float(np.median(err[inner & ~in_hole])), "hole p95": float(np.percentile(err[in_hole], 95)),
            "near rim valid share": float(r.valid[near_rim].mean()), "near rim max": float(err[near_rim].max()),
            "near rim displacement max": float(np.linalg.norm(r.points - T, axis=1)[near_rim].max()),
            "hole vertices valid": int(r.valid[in_hole].sum())}


def nricp_landmarks(seed: int) -> dict:
    from fitting.nonrigid.nricp import nricp
    from helpers.nricp_cases import bump_deform, dense_target, flat_grid

    V, F = flat_grid()
    T = bump_deform(V)
    P, N, border = dense_target(T, F, hole=((-20.0, 15.0), 12.0), seed=seed - 1)
    ids = np.array([820, 300, 1300, 700, 1000])
    target = T[ids] + [0.8, -0.6, 0.0]
    r = nricp(V, F, P, N, border, landmarks=(ids, target), landmark_weight=10.0)
    return {"landmark max": float(np.linalg.norm(r.points[ids] - target, axis=1).max())}


def nricp_large(seed: int) -> dict:
    from fitting.nonrigid.nricp import nricp
    from headmodel.surface_distance import point_to_surface
    from helpers.nricp_cases import bump_deform, dense_target, flat_grid

    V, F = flat_grid(n=71)
    T = bump_deform(V)
    P, N, border = dense_target(T, F, seed=seed - 1)
    r = nricp(V, F, P, N, border, max_nodes=900)
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    return {"inner median": float(np.median(point_to_surface(r.points, T, F)[0][inner])),
            "residual median": float(np.nanmedian(r.residual[inner]))}


def nricp_reverse(seed: int) -> dict:
    from fitting.nonrigid.nricp import nricp
    from fitting.scan.cleaning import boundary_points
    from headmodel.surface_distance import point_to_surface
    from helpers.nricp_cases import bump_deform, dense_target, flat_grid

    V, F = flat_grid()
    T = bump_deform(V)
    P, N, _ = dense_target(T, F, seed=seed - 1)
    cut = P[:, 0] < 10.0
    P, N = P[cut], N[cut]
    border = boundary_points(P, N)
    strict = nricp(V, F, P, N, border)
    slack = nricp(V, F, P, N, border, border_slack=1.5)
    x = slack.points[:, 0]
    inner = (np.abs(V[:, 1]) < 45) & (x > 6.0) & (x < 10.0)
    beyond = (np.abs(V[:, 1]) < 45) & (x > 13.0)
    out = {"slack: valid inside the rim": float(slack.valid[inner].mean()),
           "strict: valid inside the rim": float(strict.valid[inner].mean()),
           "slack: valid beyond": float(slack.valid[beyond].mean())}
    P, N, border = dense_target(T, F, hole=((25.0, -10.0), 14.0), seed=seed - 1)
    r = nricp(V, F, P, N, border, reverse_weight=1.0, reverse_stages=99, border_slack=1.0)
    err = point_to_surface(r.points, T, F)[0]
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    in_hole = np.hypot(V[:, 0] - 25.0, V[:, 1] + 10.0) < 10.0
    out["reverse: inner median"] = float(np.median(err[inner & ~in_hole]))
    out["reverse: hole p95"] = float(np.percentile(err[in_hole], 95))
    return out


def icp(seed: int) -> dict:
    from scipy.spatial.transform import Rotation

    from fitting.rigid import decompose_similarity, icp as run_icp, invert, similarity_matrix, transform_points

    cloud = _test_module("fitting/test_rigid.py")._bumpy_cloud
    P, N = cloud(seed=seed - 1)
    R = Rotation.from_rotvec(np.radians(15) * np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])).as_matrix()
    src = transform_points(invert(similarity_matrix(1.0, R, [4.0, -3.0, 2.0])), P[::2])
    est, _ = run_icp(src, P, N, max_dist=30.0, iterations=60)
    est, _ = run_icp(src, P, N, init=est, max_dist=5.0, iterations=60)
    out = {"15 deg: max": float(np.linalg.norm(transform_points(est, src) - P[::2], axis=1).max())}
    P, N = cloud(seed=seed + 2)
    R = Rotation.from_rotvec([0.0, np.radians(8), 0.0]).as_matrix()
    src = transform_points(invert(similarity_matrix(1.06, R, [2.0, 1.0, -1.0])), P[::3])
    est, _ = run_icp(src, P, N, max_dist=20.0, with_scale=True, iterations=300)
    out["scale: |s - 1.06|"] = float(abs(decompose_similarity(est)[0] - 1.06))
    out["scale: median"] = float(np.median(np.linalg.norm(transform_points(est, src) - P[::3], axis=1)))
    return out


def triangulate(seed: int) -> dict:
    from fitting.photo.triangulate import triangulate as tri

    f, s = _test_module("fitting/photo/test_triangulate.py")._cams()
    rng = np.random.default_rng(seed - 1)
    X = rng.uniform(-80, 80, (200, 3))
    uf, us = f.project(X)[0], s.project(X)[0]
    Y, err = tri(f, s, uf + rng.normal(0, 0.5, uf.shape), us + rng.normal(0, 0.5, us.shape))
    return {"median / mm per px": float(np.median(np.linalg.norm(Y - X, axis=1)) / (900.0 / f.K[0, 0])),
            "median residual px": float(np.median(err))}


def cameras(seed: int) -> dict:
    from fitting.photo.cameras import calibrate_view, detect_board

    t = _test_module("fitting/photo/test_cameras.py")
    out = {}
    for yaw in (-40.0, 35.0):
        K, R, tv = t._camera(yaw)
        view = calibrate_view(detect_board(t.render_board(K, R, tv, seed=seed - 1), t.BOARD), (t.W, t.H),
                              "front.png", (K, np.zeros(5)))
        out[f"yaw {yaw:g}: rms px"] = float(np.sqrt(np.mean(view.reprojection_px ** 2)))
        out[f"yaw {yaw:g}: max px"] = float(view.reprojection_px.max())
        out[f"yaw {yaw:g}: turn deg"] = t._rot_err_deg(view.camera.R, R)
        out[f"yaw {yaw:g}: centre mm"] = float(np.linalg.norm(view.camera.center - (-R.T @ tv)))
    K, R, tv = t._camera(40.0)
    view = calibrate_view(detect_board(t.render_board(K, R, tv, seed=seed - 1), t.BOARD), (t.W, t.H), "side.png")
    out["board only: focal rel err"] = float(abs(view.camera.K[0, 0] - K[0, 0]) / K[0, 0])
    out["board only: max px"] = float(view.reprojection_px.max())
    return out


def color_match(seed: int) -> dict:
    from fitting.nonrigid.nricp import nricp
    from fitting.scan.color_match import normalise_colors

    t = _test_module("fitting/scan/test_color_match.py")
    V, F = t._plane()
    rng = np.random.default_rng(seed - 1)
    P = np.c_[rng.uniform(-55, 55, (30000, 2)), np.zeros(30000)]
    N = np.tile([0.0, 0.0, 1.0], (len(P), 1))
    shift = np.array([4.0, -2.0])
    Ct, Cs = normalise_colors(t._spot(V, (0, 0))), normalise_colors(t._spot(P, shift))
    i = int(np.argmin(np.linalg.norm(V[:, :2], axis=1)))
    plain = nricp(V, F, P, N, None, refine_steps=0)
    col = nricp(V, F, P, N, None, refine_steps=0, colors=(Ct, Cs), color_weight=80.0, color_stages=4)
    garbage = nricp(V, F, P, N, None, refine_steps=0, color_weight=80.0, color_stages=4,
                    colors=(Ct, normalise_colors(rng.random((len(P), 3)))))
    return {"plain: slide mm": float(np.linalg.norm(plain.points[i, :2])),
            "colour: left / shift": float(np.linalg.norm(col.points[i, :2] - shift) / np.linalg.norm(shift)),
            "colour: off surface mm": float(np.abs(col.points[:, 2]).max()),
            "colour: agreement": float(col.info["color_agreement"]),
            "garbage: agreement": float(garbage.info["color_agreement"])}


def profile(seed: int) -> dict:
    from scipy.spatial.transform import Rotation

    from scipy.spatial import cKDTree

    from fitting.scan.cleaning import ScanCloud, working_cloud
    from fitting.scan.features import profile_features
    from fitting.scan.profile_reference import reference_profile

    t = _test_module("fitting/scan/test_profile.py")
    P, N, tip, mouth = t.head_like(seed=seed - 1)
    tips, mouths, planes, conf = [], [], [], []
    for rot in [(0, 0, 0), (0, 25, 0), (10, -20, 0), (-12, 18, 8)]:
        Q, M, R, tv = t._posed(P, N, rot)
        prof = profile_features(Q, M)
        tips.append(np.linalg.norm(prof.features["nose_tip"][0] - (R @ tip + tv)))
        conf.append(prof.features["nose_tip"][1])
        mouths.append(np.linalg.norm(prof.features["mouth"][0] - (R @ mouth + tv)))
        planes.append(abs(prof.plane_normal @ (R @ [1.0, 0, 0])))
    Pc, Nc, tipc = t.closed_head(seed=seed - 1)
    R = Rotation.from_euler("yxz", (-15, -10, 32), degrees=True).as_matrix()
    tv = np.array([3.0, -5.0, 40.0])
    prof = profile_features(Pc @ R.T + tv, Nc @ R.T)
    rows = [(c, c + 1.6) for c in (12.0, 24.0, 36.0, 48.0, 60.0)]
    Pm, Nm, tipm = t.closed_head(rows, seed=seed - 1)
    ref = reference_profile(P, N, {"nose_tip": tip, "mouth": mouth})
    missed = [np.linalg.norm(profile_features(Pm, Nm, r).features["nose_tip"][0] - tipm) for r in (None, ref)]
    rng = np.random.default_rng(seed + 2)
    k = rng.choice(len(Pc), len(Pc) // 20, replace=False)
    k = k[Nc[k, 2] > 0.3]
    S = Pc[k] + Nc[k] * rng.uniform(5.0, 80.0, len(k))[:, None]
    w = working_cloud(ScanCloud(np.vstack([Pc, S]), np.vstack([Nc, Nc[k]])), 1.5)
    stray = float(np.sum(cKDTree(Pc).query(w.points)[0] > 3.0) / len(S))
    strays = float(np.linalg.norm(profile_features(w.points, w.normals).features["nose_tip"][0] - tipc))
    return {"missed rows: nose tip max": float(max(missed)), "strays: share kept": stray, "strays: nose tip": strays,
            "posed: nose tip max": max(tips), "posed: nose confidence min": min(conf),
            "posed: mouth max": max(mouths), "posed: plane cos min": min(planes),
            "rolled: nose tip": float(np.linalg.norm(prof.features["nose_tip"][0] - (R @ tipc + tv))),
            "rolled: plane cos": float(abs(prof.plane_normal @ (R @ [1.0, 0, 0])))}
