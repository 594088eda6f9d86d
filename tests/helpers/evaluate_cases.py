"""A small head, its model folder and its truth folder, for the evaluate tests."""

import json

import numpy as np

from headmodel.feature_points import FeaturePoint
from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform, polygons_from_faces
from synth.truth import write_truth


def ellipsoid(resolution, axes, centre=(0, 0, 0)):
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(1.0, resolution)
    return np.asarray(m.vertices) * axes + centre, np.asarray(m.triangles).astype(np.int64)


FPS = {"9.3": FeaturePoint("Face", vertex=5), "2.1": FeaturePoint("Face", triangle=7, bary=(0.2, 0.3, 0.5)),
       "11.1": FeaturePoint("Hair", vertex=0)}


def small_head(face_points=None, resolution=24):
    """Face: an ellipsoid (inside a translated Transform, to exercise world coordinates);
    Hair: a cap above it."""
    V, F = ellipsoid(resolution, (75.0, 100.0, 90.0))
    if face_points is not None:
        V = face_points
    Vh, Fh = ellipsoid(12, (70.0, 40.0, 70.0), (0, 75.0, -10.0))
    face = IndexedFaceSet("Face", V, *polygons_from_faces(F))
    hair = IndexedFaceSet("Hair", Vh, *polygons_from_faces(Fh))
    head = Transform("Head", [Shape("FaceShape", face), Shape("HairShape", hair)], translation=[0, 5.0, 0])
    return Scene([head])


TRUTH_FACE = small_head().node("Face").points.copy()


MASK = TRUTH_FACE[:, 2] > 0            # the front half is the 'face region'


def write_model_dir(tmp_path, scene, name="fit", scan_to_model=None):
    from headmodel.formats import vrml97

    out = tmp_path / name
    out.mkdir()
    vrml97.write(scene, out / f"{name}.wrl")
    if scan_to_model is not None:
        (out / "metrics.json").write_text(json.dumps({"scan_to_model": np.asarray(scan_to_model).tolist()}))
    return out


def write_truth_dir(tmp_path, **kw):
    return write_truth(tmp_path / "subject" / "truth", small_head(), feature_points=FPS, face_mask=MASK, **kw)
