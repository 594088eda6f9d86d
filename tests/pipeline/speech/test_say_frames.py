"""Frames of a talk: drawn on threads and without the polygons the camera cannot see, they
are the frames the plain player draws (nods and a head turn included)."""

import numpy as np
import pytest

from headmodel.generic import generic_dir
from headmodel.temporal import TemporalParameters
from pipeline.model_dir import load_model
from pipeline.player import Player
from pipeline.pose_values import frame_values
from pipeline.speech.culling import culled_scene
from pipeline.speech.espeak import espeak_available
from pipeline.speech.frames import max_head_angle, stream_frames
from pipeline.speech.talk import talk

pytestmark = pytest.mark.skipif(not espeak_available(), reason="libespeak-ng1 is not installed "
                                "(make setup installs espeak-ng)")
TEXT = "<surprise 1 for 1 s> Hello, <nod 0.2> my <turn 0.3> name is Bob."


@pytest.fixture(scope="module")
def head():
    path = generic_dir()
    if not any(path.glob("*.adt")):
        pytest.skip("the generic head's ADT is not built (make setup builds it)")
    scene, adt, base, _ = load_model(path)
    tk = talk(TEXT, TemporalParameters.from_blocks(adt.temporal))
    return scene, adt, base, tk.stream


def test_culled_threaded_frames_match_the_plain_player(head):
    """Measured: at most 1.7e-4 of the pixels differ (by more than 8 levels, at the
    silhouette while the head is turned 0.3 rad); allowed 1e-3."""
    scene, adt, base, stream = head
    assert 0.2 < max_head_angle(stream) <= 0.3          # the turn approaches 0.3 rad
    plain = Player(scene, adt, "front", (96, 96), backend="numpy", base_dir=base)
    every = range(0, stream.n_frames, 4)
    ours = list(stream_frames(scene, adt, stream, size=(96, 96), backend="numpy", base_dir=base, jobs=2))
    assert len(ours) == stream.n_frames
    for i in every:
        ref = plain.render(frame_values(stream, i))
        differ = (np.abs(ref.astype(np.int16) - ours[i]).max(axis=2) > 8).mean()
        assert differ <= 1e-3, (i, differ)


def test_culling_leaves_out_only_what_faces_away(head):
    scene, adt, base, stream = head
    cam = Player(scene, adt, "front", (96, 96), backend="numpy").camera
    culled, share = culled_scene(scene, adt, cam, max_head_rad=0.3, base_dir=base)
    assert 0.0 < share < 0.5
    _, none = culled_scene(scene, adt, cam, max_head_rad=1.2, base_dir=base)
    assert none < share                     # a larger turn keeps more
    assert sum(len(m.points) for m in culled.meshes().values()) == \
        sum(len(m.points) for m in scene.meshes().values())


def test_a_model_with_clockwise_windings_is_drawn_whole(head):
    """Reversed windings make front faces look like back faces; the neutral-picture check
    then keeps the full scene."""
    scene, adt, base, _ = head
    flipped = scene.copy()
    for m in flipped.meshes().values():
        polys = [p[::-1] for p in m.polygons()]
        m.face_index = np.concatenate(polys)
        if m.tex_index is not None:
            m.tex_index = np.concatenate([t[::-1] for t in np.split(m.tex_index, np.cumsum(m.face_sizes)[:-1])])
    cam = Player(flipped, adt, "front", (96, 96), backend="numpy").camera
    kept, share = culled_scene(flipped, adt, cam, max_head_rad=0.1, base_dir=base)
    assert kept is flipped and share == 0.0
