"""Headless rendering: cameras, the numpy z-buffer, the open3d backend, scenes, annotations."""

import warnings

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh

from headmodel import raster, render
from headmodel.camera import Camera, camera_preset
from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, Transform, polygons_from_faces

BLUE = (0.0, 0.0, 1.0)   # a background no grey or red surface can take


def sphere(radius=100.0, subdivisions=4):
    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(s.vertices, dtype=np.float64), np.asarray(s.faces, dtype=np.int64)


def cube(half=50.0):
    s = trimesh.creation.box(extents=(2 * half,) * 3)
    return np.asarray(s.vertices, dtype=np.float64), np.asarray(s.faces, dtype=np.int64)


def quad(z=0.0, half=50.0):
    """Square in the plane z, facing +z; vertices (-x,-y), (+x,-y), (+x,+y), (-x,+y)."""
    V = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return V, np.array([[0, 1, 2], [0, 2, 3]])


def front_camera(size=(200, 200), distance=400.0):
    return Camera.look_at((0, 0, distance), (0, 0, 0), (0, 1, 0), size, fov_y_deg=30.0)


def mask(img, bg=BLUE):
    return np.abs(img.astype(int) - np.round(np.array(bg) * 255).astype(int)).max(axis=2) > 8


def iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


# -- camera ------------------------------------------------------------------------------
def test_project_known_points_pinhole_convention():
    cam = front_camera((200, 100), distance=400.0)
    f = 100 / (2 * np.tan(np.radians(15.0)))
    xy, depth = cam.project(np.array([[0.0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 100]]))
    np.testing.assert_allclose(depth, [400, 400, 400, 300])
    np.testing.assert_allclose(xy[0], [99.5, 49.5])             # centre of a 200 x 100 image
    np.testing.assert_allclose(xy[1], [99.5 + f * 10 / 400, 49.5])   # +x to the right
    np.testing.assert_allclose(xy[2], [99.5, 49.5 - f * 10 / 400])   # +y up = smaller row
    np.testing.assert_allclose(cam.center, [0, 0, 400], atol=1e-12)


def test_project_matches_opencv():
    import cv2

    cam = camera_preset("three_quarter", [-80, -110, -90], [80, 120, 100], (320, 240))
    pts = np.random.default_rng(1).uniform(-100, 100, (20, 3))
    xy, _ = cam.project(pts)
    rvec, _ = cv2.Rodrigues(cam.R)
    ref, _ = cv2.projectPoints(pts, rvec, cam.t, cam.K, None)
    np.testing.assert_allclose(xy, ref.reshape(-1, 2), atol=1e-9)


@pytest.mark.parametrize("name, axis", [("front", [0, 0, 1]), ("side", [1, 0, 0]), ("right", [-1, 0, 0]),
                                        ("back", [0, 0, -1]), ("top", [0, 1, 0])])
def test_presets_look_from_their_side_and_frame_the_box(name, axis):
    lo, hi = np.array([-80.0, -115, -95]), np.array([80.0, 120, 105])
    cam = camera_preset(name, lo, hi, (300, 200))
    eye_dir = cam.center - (lo + hi) / 2
    np.testing.assert_allclose(eye_dir / np.linalg.norm(eye_dir), axis, atol=1e-12)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    xy, depth = cam.project(corners)
    assert (depth > cam.near).all() and (depth < cam.far).all()
    assert (xy >= 0).all() and (xy[:, 0] <= 299).all() and (xy[:, 1] <= 199).all()
    # tight: some corner reaches the 6 % margin on one axis
    reach = max(np.abs(xy[:, 0] - 149.5).max() / 150, np.abs(xy[:, 1] - 99.5).max() / 100)
    assert reach == pytest.approx(0.94, abs=1e-6)


def test_three_quarter_is_35_degrees_towards_the_left_and_above():
    cam = camera_preset("three_quarter", [-1, -1, -1], [1, 1, 1])
    d = cam.center / np.linalg.norm(cam.center)
    assert np.degrees(np.arctan2(d[0], d[2])) == pytest.approx(35.0)
    assert 5 < np.degrees(np.arcsin(d[1])) < 15


def test_unknown_preset_and_bad_box():
    with pytest.raises(ValueError, match="unknown view"):
        camera_preset("left", [0, 0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="bounding box"):
        camera_preset("front", [0, 0, 0], [1, -1, 1])


# -- numpy rasterizer ----------------------------------------------------------------------
def test_cube_silhouette_centre_covered_corners_background():
    V, F = cube(50.0)
    cam = front_camera((128, 128), distance=400.0)
    img = render.render_arrays(V, F, cam, backend="numpy", background=BLUE)
    m = mask(img)
    assert m[64, 64] and m[63, 63]
    assert not m[0, 0] and not m[0, -1] and not m[-1, 0] and not m[-1, -1]
    # the near face (z = 50) projects to a square of half-width f * 50 / 350
    f = cam.K[0, 0]
    half = f * 50 / 350
    inside = 63.5 + np.array([-half + 1.5, half - 1.5])
    outside = 63.5 + np.array([-half - 1.5, half + 1.5])
    assert m[int(inside[0]), int(inside[0])] and m[int(inside[1]), int(inside[1])]
    assert not m[64, int(np.floor(outside[0]))] and not m[64, int(np.ceil(outside[1]))]


def test_sphere_area_matches_the_perspective_disc():
    V, F = sphere(100.0, 5)
    cam = front_camera((256, 256), distance=500.0)
    m = mask(render.render_arrays(V, F, cam, backend="numpy", background=BLUE))
    f = cam.K[0, 0]
    r_px = f * 100 / np.sqrt(500**2 - 100**2)    # tangent cone of a sphere seen from 500 mm
    assert m.sum() == pytest.approx(np.pi * r_px**2, rel=0.01)
    ys, xs = np.nonzero(m)
    assert xs.mean() == pytest.approx(127.5, abs=0.2) and ys.mean() == pytest.approx(127.5, abs=0.2)


@pytest.mark.parametrize("near_first", [True, False])
def test_near_triangle_occludes_far_one(near_first):
    Vn, Fn = quad(z=20.0, half=30.0)
    Vf, Ff = quad(z=-20.0, half=60.0)
    parts = [(Vn, Fn, [1, 0, 0]), (Vf, Ff, [0, 1, 0])]
    if not near_first:
        parts.reverse()
    V = np.concatenate([p[0] for p in parts])
    F = np.concatenate([parts[0][1], parts[1][1] + 4])
    colors = np.repeat([p[2] for p in parts], 4, axis=0).astype(float)
    img = render.render_arrays(V, F, front_camera((100, 100)), colors=colors, backend="numpy",
                               background=BLUE).astype(int)
    assert img[50, 50, 0] > 100 and img[50, 50, 1] < 30      # near red in the middle
    assert img[50, 30, 1] > 100 and img[50, 30, 0] < 30      # far green around it


def two_colour_texture():
    """4 x 4: left half red, right half green, the top two rows (v > 0.5) with blue added."""
    tex = np.zeros((4, 4, 3), np.uint8)
    tex[:, :2] = [255, 0, 0]
    tex[:, 2:] = [0, 255, 0]
    tex[:2, :, 2] = 255
    return tex


def test_texture_right_half_and_top_rows():
    V, F = quad(half=60.0)
    uv = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    cam = front_camera((120, 120), distance=250.0)
    img = render.render_arrays(V, F, cam, uv=uv, texture=two_colour_texture(),
                               backend="numpy").astype(int)
    (l, b), (r, t) = cam.project(np.array([[-30.0, -30.0, 0], [30.0, 30.0, 0]]))[0]
    l, b, r, t = (int(round(c)) for c in (l, b, r, t))
    assert img[b, l, 0] > 150 and img[b, l, 1] < 40 and img[b, l, 2] < 40     # bottom left red
    assert img[b, r, 1] > 150 and img[b, r, 0] < 40 and img[b, r, 2] < 40     # bottom right green
    assert img[t, r, 1] > 150 and img[t, r, 2] > 150 and img[t, r, 0] < 40    # top right + blue
    assert img[t, l, 0] > 150 and img[t, l, 2] > 150 and img[t, l, 1] < 40    # top left + blue


def test_per_corner_uv_equals_per_vertex_uv():
    V, F = quad(half=60.0)
    uv = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    tex = np.random.default_rng(0).integers(0, 255, (8, 8, 3), dtype=np.uint8)
    cam = front_camera((64, 64))
    a = render.render_arrays(V, F, cam, uv=uv, texture=tex, backend="numpy")
    b = render.render_arrays(V, F, cam, uv=uv[F], texture=tex, backend="numpy")
    np.testing.assert_array_equal(a, b)


def test_vertex_colours_interpolate():
    V, F = quad(half=60.0)
    colors = np.array([[1.0, 0, 0], [0, 0, 1], [0, 0, 1], [1, 0, 0]])   # red left, blue right
    img = render.render_arrays(V, F, front_camera((100, 100), distance=250.0), colors=colors,
                               backend="numpy", background=(1, 1, 1)).astype(int)
    left, mid, right = img[50, 20], img[50, 50], img[50, 80]
    assert left[0] > left[2] + 100 and right[2] > right[0] + 100
    assert abs(mid[0] - mid[2]) < 40


def test_face_left_appears_on_the_viewers_right_from_the_front():
    V, F = sphere(100.0, 3)
    colors = np.where(V[:, :1] > 30, [[1.0, 0, 0]], [[0.8, 0.8, 0.8]])
    lo, hi = V.min(axis=0), V.max(axis=0)

    def red(view):
        img = render.render_arrays(V, F, camera_preset(view, lo, hi, (96, 96)), colors=colors,
                                   backend="numpy").astype(int)
        return (img[:, :, 0] > img[:, :, 1] + 80)

    front, back, side = red("front"), red("back"), red("side")
    assert front[:, 60:].sum() > 300 and front[:, :48].sum() == 0
    assert back[:, :36].sum() > 300 and back[:, 48:].sum() == 0
    assert side.sum() > 0.5 * mask(render.render_arrays(V, F, camera_preset("side", lo, hi, (96, 96)),
                                                        backend="numpy", background=BLUE)).sum()


def test_deterministic_bytes():
    V, F = sphere(100.0, 4)
    cam = camera_preset("three_quarter", V.min(axis=0), V.max(axis=0), (160, 120))
    a = render.render_arrays(V, F, cam, colors=render.heat_colors(V[:, 1]), backend="numpy")
    b = render.render_arrays(V, F, cam, colors=render.heat_colors(V[:, 1]), backend="numpy")
    assert a.tobytes() == b.tobytes()


def test_chunked_rasterization_equals_single_pass(monkeypatch):
    V, F = sphere(100.0, 4)
    cam = camera_preset("front", V.min(axis=0), V.max(axis=0), (128, 128))
    xy, depth = cam.project(V)
    whole = raster.rasterize(xy, 1.0 / depth, F, 128, 128, compiled=False)
    monkeypatch.setattr(raster, "_CHUNK", 500)
    chunked = raster.rasterize(xy, 1.0 / depth, F, 128, 128, compiled=False)
    for a, b in zip(whole, chunked):
        np.testing.assert_array_equal(a, b)


def test_triangles_behind_the_camera_are_dropped():
    V, F = quad(z=0.0, half=60.0)
    V2 = np.concatenate([V, V + [0, 0, 500.0]])     # second quad behind the eye at z = 400
    F2 = np.concatenate([F, F + 4])
    cam = front_camera((64, 64))
    np.testing.assert_array_equal(render.render_arrays(V2, F2, cam, backend="numpy"),
                                  render.render_arrays(V, F, cam, backend="numpy"))


def test_empty_and_invalid_inputs():
    cam = front_camera((16, 16))
    img = render.render_arrays(np.zeros((0, 3)), np.zeros((0, 3), int), cam, backend="numpy",
                               background=(0, 0, 0))
    assert img.shape == (16, 16, 3) and not img.any()
    V, F = quad()
    with pytest.raises(ValueError, match="outside"):
        render.render_arrays(V, F + 10, cam, backend="numpy")
    with pytest.raises(ValueError, match="colors"):
        render.render_arrays(V, F, cam, colors=np.zeros((3, 3)), backend="numpy")
    with pytest.raises(ValueError, match="uv"):
        render.render_arrays(V, F, cam, texture=np.zeros((2, 2, 3), np.uint8), backend="numpy")
    with pytest.raises(ValueError, match="backend"):
        render.render_arrays(V, F, cam, backend="vtk")


# -- open3d backend ------------------------------------------------------------------------
def test_open3d_backend_frames_like_numpy():
    # no skip: CI has EGL (libegl-mesa0); a missing context must fail here, loudly
    assert render.resolve_backend("open3d") == "open3d"
    V, F = sphere(100.0, 4)
    V = V * [0.8, 1.1, 0.9] + [0, 0, 40.0 * 0]
    V[:, 2] += 40 * np.exp(-(V[:, 0] ** 2 + V[:, 1] ** 2) / 800) * (V[:, 2] > 0)   # a nose
    for view, size in (("front", (256, 256)), ("three_quarter", (240, 180)), ("side", (180, 240))):
        cam = camera_preset(view, V.min(axis=0), V.max(axis=0), size)
        a = render.render_arrays(V, F, cam, backend="numpy", background=BLUE)
        b = render.render_arrays(V, F, cam, backend="open3d", background=BLUE)
        assert b.shape == a.shape
        assert iou(mask(a), mask(b)) > 0.95, view


def test_open3d_texture_and_colours_agree_with_numpy():
    V, F = quad(half=60.0)
    uv = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    cam = front_camera((120, 120), distance=250.0)
    tex = render.render_arrays(V, F, cam, uv=uv, texture=two_colour_texture(), backend="open3d")
    ref = render.render_arrays(V, F, cam, uv=uv, texture=two_colour_texture(), backend="numpy")
    quadrants = cam.project(np.array([[x, y, 0.0] for x in (-30, 30) for y in (-30, 30)]))[0]
    for x, y in np.round(quadrants).astype(int):
        assert ((tex[y, x] > 150) == (ref[y, x] > 150)).all(), (x, y, tex[y, x], ref[y, x])
    assert iou(mask(tex, (1, 1, 1)), mask(ref, (1, 1, 1))) > 0.95
    colors = np.array([[1.0, 0, 0], [0, 0, 1], [0, 0, 1], [1, 0, 0]])
    a = render.render_arrays(V, F, cam, colors=colors, backend="open3d").astype(int)
    assert a[60, 25, 0] > a[60, 25, 2] + 100 and a[60, 95, 2] > a[60, 95, 0] + 100


def test_cameras_open3d_cannot_reproduce_go_to_numpy():
    V, F = sphere(100.0, 3)
    c = camera_preset("front", V.min(axis=0), V.max(axis=0), (120, 100))
    K = c.K.copy()
    K[0, 2] += 20.0                                   # principal point 20 px right of centre
    cam = Camera(K, c.R, c.t, c.width, c.height, c.near, c.far)
    shifted = render.render_arrays(V, F, cam, backend="auto", background=BLUE)
    np.testing.assert_array_equal(shifted, render.render_arrays(V, F, cam, backend="numpy",
                                                                background=BLUE))
    xs = np.nonzero(mask(shifted))[1]
    xs0 = np.nonzero(mask(render.render_arrays(V, F, c, backend="numpy", background=BLUE)))[1]
    assert xs.mean() - xs0.mean() == pytest.approx(20.0, abs=0.05)
    with pytest.raises(ValueError, match="principal point"):
        render.render_arrays(V, F, cam, backend="open3d")


# -- scenes --------------------------------------------------------------------------------
def head_scene(texture_url=None):
    V, F = sphere(90.0, 3)
    sizes, index = polygons_from_faces(F)
    face = IndexedFaceSet("Face", V, sizes, index,
                          tex_points=np.column_stack([(V[:, 0] + 90) / 180, (V[:, 1] + 90) / 180]))
    eye = IndexedFaceSet("LeftEye", *((lambda v, f: (v, *polygons_from_faces(f)))(*sphere(10.0, 1))))
    return Scene(roots=[Transform("Head", translation=[0, 0, 0], children=[
        Shape("FaceShape", face, Appearance(diffuse_color=(0.9, 0.7, 0.6), texture_url=texture_url)),
        Transform("LeftEyeX", translation=[40, 20, 75],
                  children=[Shape("EyeShape", eye, Appearance(diffuse_color=(0.1, 0.2, 0.9)))]),
    ])])


def test_render_scene_applies_world_matrices_and_materials():
    scene = head_scene()
    img = render.render_scene(scene, "front", (128, 128), backend="numpy").astype(int)
    cam = render.scene_camera(scene, "front", (128, 128))
    (x, y), = cam.project(np.array([[40.0, 20, 85]]))[0]
    eye_px = img[int(round(y)), int(round(x))]
    assert eye_px[2] > eye_px[0] + 50              # the blue eye, on the viewer's right, above centre
    assert x > 64 and y < 64
    skin = img[64, 40]
    assert skin[0] > skin[2] + 30


def test_overrides_draw_deformed_points_without_touching_the_scene():
    scene = head_scene()
    before = scene.node("Face").points.copy()
    moved = before * [1.0, 0.5, 1.0]
    a = render.render_scene(scene, "front", (96, 96), backend="numpy", overrides={"Face": moved})
    np.testing.assert_array_equal(scene.node("Face").points, before)
    m = mask(render.render_scene(scene, "front", (96, 96), backend="numpy", background=BLUE,
                                 overrides={"Face": moved}))
    m0 = mask(render.render_scene(scene, "front", (96, 96), backend="numpy", background=BLUE))
    assert m.sum() < 0.8 * m0.sum()
    assert not np.array_equal(a, render.render_scene(scene, "front", (96, 96), backend="numpy"))
    with pytest.raises(KeyError, match="Nose"):
        render.render_scene(scene, "front", (32, 32), backend="numpy", overrides={"Nose": moved})
    with pytest.raises(ValueError, match="shape"):
        render.render_scene(scene, "front", (32, 32), backend="numpy", overrides={"Face": moved[:5]})


def test_scene_texture_from_url_and_missing_texture_warns(tmp_path):
    tex = np.zeros((4, 4, 3), np.uint8)
    tex[:, :2], tex[:, 2:] = [255, 0, 0], [0, 255, 0]
    iio.imwrite(tmp_path / "skin.png", tex)
    scene = head_scene("skin.png")
    img = render.render_scene(scene, "front", (96, 96), backend="numpy", base_dir=tmp_path).astype(int)
    assert img[48, 30, 0] > img[48, 30, 1] + 60 and img[48, 62, 1] > img[48, 62, 0] + 60
    with pytest.warns(RuntimeWarning, match="nothere.png"):
        plain = render.render_scene(head_scene("nothere.png"), "front", (96, 96), backend="numpy",
                                    base_dir=tmp_path)
    np.testing.assert_array_equal(plain, render.render_scene(head_scene(), "front", (96, 96),
                                                             backend="numpy"))


# -- colours, annotations, files --------------------------------------------------------------
def test_heat_colors_ends_clamping_and_nan():
    import matplotlib

    c = render.heat_colors([0.0, 5.0, 10.0, 20.0, np.nan], 0.0, 10.0, "magma")
    cm = matplotlib.colormaps["magma"]
    np.testing.assert_allclose(c[0], cm(0.0)[:3])
    np.testing.assert_allclose(c[2], cm(1.0)[:3])
    np.testing.assert_allclose(c[3], c[2])
    np.testing.assert_allclose(c[4], [0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match="colour map"):
        render.heat_colors([1.0], cmap="no-such-map")


def test_annotations_keep_size_and_mark_the_point():
    img = np.full((100, 120, 3), 255, np.uint8)
    out = render.annotate(img, [[30.0, 40.0]], ["9.3"])
    assert out.shape == img.shape
    assert (out[36:45, 26:35] != 255).any() and (out[80:, :20] == 255).all()
    assert render.add_title(img, "front").shape[0] > 100
    bar = render.add_colorbar(img, 0.0, 2.5, "viridis", label="mm")
    assert bar.shape[0] == 100 and bar.shape[1] > 120
    np.testing.assert_array_equal(bar[:, :120], img)
    sheet = render.contact_sheet([img] * 4, ["a", "b", "c", "d"], cols=2)
    assert sheet.shape == (200, 240, 3)


def test_save_png_round_trip_and_atomic(tmp_path):
    img = np.random.default_rng(2).integers(0, 255, (20, 30, 3), dtype=np.uint8)
    render.save_png(tmp_path / "sub" / "a.png", img)
    np.testing.assert_array_equal(iio.imread(tmp_path / "sub" / "a.png"), img)
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["a.png"]
    with pytest.raises(ValueError):
        render.save_png(tmp_path / "b.png", img.astype(float))
    assert not (tmp_path / "b.png").exists()


# -- backend choice ----------------------------------------------------------------------
def test_auto_is_numpy_and_open3d_without_egl_is_refused(monkeypatch):
    from headmodel import _render_o3d

    monkeypatch.setattr(_render_o3d, "_probe", {"ok": False, "error": "no EGL"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")                 # no probe, no warning
        assert render.resolve_backend("auto") == "numpy"
    with pytest.raises(RuntimeError, match="no EGL"):
        render.resolve_backend("open3d")