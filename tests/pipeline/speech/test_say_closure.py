"""The mouth-closure rule on the posed Face mesh: at every bilabial the inner lips meet
(opening <= 1 mm) under joy and surprise at full intensity, in English and German; and the
measure can fail: without the rule the same frames are open."""

import dataclasses

import numpy as np
import pytest

from headmodel.adt_eval import compile_adt
from headmodel.generic import generic_dir
from headmodel.phoneme_visemes import phoneme_viseme
from headmodel.temporal import TemporalParameters
from pipeline.model_dir import load_model
from pipeline.pose_values import frame_values
from pipeline.speech.espeak import VoiceOptions, espeak_available
from pipeline.speech.lips import inner_lip_opening, inner_lip_vertices, lip_opening_expressions
from pipeline.speech.talk import TalkOptions, talk

pytestmark = pytest.mark.skipif(not espeak_available(), reason="libespeak-ng1 is not installed "
                                "(make setup installs espeak-ng)")
PP = phoneme_viseme("p")
TEXTS = (("en", "Bob and Pam bought a bumper box of maple muffins; maybe my mum brings more."),
         ("de", "Papa baut ein Modellboot aus Pappe und Bambus, bitte mit Bommeln."))
LIMIT_MM = 1.0


@pytest.fixture(scope="module")
def head():
    path = generic_dir()
    if not any(path.glob("*.adt")):
        pytest.skip("the generic head's ADT is not built (make setup builds it)")
    scene, adt, _, name = load_model(path)
    compiled = compile_adt(adt, scene)
    idx = inner_lip_vertices(len(scene.node("Face").points))
    return scene, adt, compiled, idx


def _bilabial_openings(head, text, lang, temporal, held_back):
    scene, adt, compiled, idx = head
    tk = talk(text, temporal, options=TalkOptions(voice=VoiceOptions(lang)), held_back=held_back)
    fps = tk.stream.fps
    out = []
    for p, v in zip(tk.speech.phonemes, tk.visemes):
        if v == PP:
            i = min(int(round(p.centre_s * fps)), tk.stream.n_frames - 1)
            out.append(inner_lip_opening(compiled.deform(frame_values(tk.stream, i))["Face"], idx))
    return np.array(out)


@pytest.mark.parametrize("expression", ["joy", "surprise"])
@pytest.mark.parametrize("lang, text", TEXTS)
def test_lips_close_at_every_bilabial_under_a_full_expression(head, lang, text, expression):
    scene, adt, _, _ = head
    temporal = TemporalParameters.from_blocks(adt.temporal)
    held = lip_opening_expressions(scene, adt, temporal.mouth_closure.visemes)
    openings = _bilabial_openings(head, f"<{expression} 1> {text}", lang, temporal, held)
    assert len(openings) >= 8
    assert openings.max() <= LIMIT_MM, openings


def test_without_the_rule_the_same_bilabials_stay_open(head):
    scene, adt, _, _ = head
    temporal = TemporalParameters.from_blocks(adt.temporal)
    none = dataclasses.replace(temporal, mouth_closure=dataclasses.replace(temporal.mouth_closure,
                                                                           expressions=()))
    lang, text = TEXTS[0]
    openings = _bilabial_openings(head, f"<surprise 1> {text}", lang, none, ())
    assert np.median(openings) > 5 * LIMIT_MM


def test_the_model_measures_its_lip_opening_expressions(head):
    """On the generic head surprise, joy and fear open the lips over a closure (measured
    6-18 mm at the mouth centre); sadness and anger press them."""
    scene, adt, _, _ = head
    held = lip_opening_expressions(scene, adt)
    assert {"joy", "surprise", "fear"} <= set(held)
    assert not {"sadness", "anger"} & set(held)


def test_fear_is_held_back_although_the_model_does_not_list_it(head):
    scene, adt, _, _ = head
    temporal = TemporalParameters.from_blocks(adt.temporal)
    assert "fear" not in temporal.mouth_closure.expressions
    held = lip_opening_expressions(scene, adt, temporal.mouth_closure.visemes)
    openings = _bilabial_openings(head, f"<fear 1> {TEXTS[0][1]}", "en", temporal, held)
    assert openings.max() <= LIMIT_MM
