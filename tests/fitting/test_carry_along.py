"""fitting.carry_along: eyes, teeth and Transform centres follow the fitted skin."""

import numpy as np

from fitting.carry_along import carry_scene, displacement_field, socket_similarity
from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform


def _sphere(c, r, n=200, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    return c + r * d / np.linalg.norm(d, axis=1, keepdims=True)


def _skin(n=3000):
    return _sphere(np.zeros(3), 90.0, n)


def test_displacement_field_is_exact_on_the_skin_and_smooth_between():
    S = _skin()
    D = np.c_[0.02 * S[:, 0], np.zeros(len(S)), np.zeros(len(S))]
    out = displacement_field(S, S + D, S[:10])
    assert np.allclose(out, D[:10], atol=1e-6)
    q = np.array([[0.0, 0.0, 80.0]])
    assert np.linalg.norm(displacement_field(S, S + D, q)) < 0.5


def test_socket_similarity_translates_and_scales_the_eyeball():
    S = _skin()
    c = np.array([30.0, 20.0, 80.0])
    after = S.copy()
    rim = np.linalg.norm(S - c, axis=1) < 40
    after[rim] = c + 1.1 * (S[rim] - c) + [1.0, 2.0, 0.0]
    s, ca, cb = socket_similarity(c, 12.0, S, after, rim_factor=3.0)
    eye = _sphere(c, 12.0)
    moved = cb + s * (eye - ca)
    assert abs(s - 1.1) < 1e-6
    assert np.allclose(moved.mean(axis=0), c + [1.0, 2.0, 0.0] + 1.1 * (eye.mean(axis=0) - c), atol=1e-6)
    assert np.allclose(np.linalg.norm(moved - moved.mean(axis=0), axis=1).std(),
                       1.1 * np.linalg.norm(eye - eye.mean(axis=0), axis=1).std(), atol=1e-9)


def _scene():
    skin = _skin()
    face = IndexedFaceSet("Face", skin, np.full(1, 3), np.arange(3))
    c = np.array([30.0, 20.0, 75.0])
    eye = IndexedFaceSet("LeftEye", _sphere(np.zeros(3), 12.0), np.full(1, 3), np.arange(3))
    teeth = IndexedFaceSet("Teeth", _sphere([0, -30, 70], 5.0), np.full(1, 3), np.arange(3))
    eyeT = Transform("LeftEyeX", [Shape(None, eye)], translation=c)
    jaw = Transform("Jaw", [Shape(None, teeth)], center=[0.0, -20.0, 10.0])
    return Scene([Transform("Head", [Shape(None, face), eyeT, jaw])]), skin, c


def test_carry_scene_moves_eyes_rigidly_teeth_by_the_field_and_centres_along():
    scene, skin, c = _scene()
    after = skin + [2.0, -1.0, 3.0]               # the fit moved the whole skin
    how = carry_scene(scene, "Face", skin, after)
    assert how == {"LeftEye": "rigid", "Teeth": "field"}
    eye = scene.world_points("LeftEye")
    assert np.allclose(eye.mean(axis=0), _sphere(c, 12.0).mean(axis=0) + [2, -1, 3], atol=1e-6)
    assert np.allclose(scene.world_points("Teeth").mean(axis=0),
                       _sphere([0, -30, 70], 5.0).mean(axis=0) + [2, -1, 3], atol=1e-3)
    assert np.allclose(scene.node("Jaw").center, [2.0, -21.0, 13.0], atol=1e-3)
    assert np.allclose(scene.node("LeftEyeX").center, [2.0, -1.0, 3.0], atol=1e-6)
