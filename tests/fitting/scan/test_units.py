"""fitting.scan.units: the unit from the head's size, a contradicting declared unit refused."""

import pytest

from fitting.scan.units import check_declared_unit, infer_unit, rough_unit_candidates
from headmodel.errors import InputError


@pytest.mark.parametrize("unit, k", [("mm", 1.0), ("cm", 10.0), ("m", 1000.0), ("in", 25.4)])
@pytest.mark.parametrize("head", [0.86, 1.0, 1.16])  # people's heads over the generic's (corpus spread)
def test_named_units_are_found_across_head_sizes(unit, k, head):
    # a head `head` times the generic's, in `unit`: the search measures k / head mm per unit
    assert infer_unit(k / head) == (unit, k)


def test_a_scan_without_scale_keeps_the_generic_size():
    assert infer_unit(155.3) == ("scaled", 155.3)     # Demosthenes: ~2.7 units tall


def test_a_declared_unit_contradicting_the_head_is_refused_with_both_numbers():
    check_declared_unit("m", 1000.0 / 1.1)            # fine: head 1.1 x the generic's
    with pytest.raises(InputError, match=r"declared unit mm makes the head 0\.001 times.*says m"):
        check_declared_unit("mm", 1000.0)


def test_rough_candidates_span_a_face_to_a_torso():
    import numpy as np

    P = np.random.default_rng(0).uniform(0, 0.3, (1000, 3))   # 0.3 units across
    ks = rough_unit_candidates(P)
    assert min(ks) * 0.3 < 250 < max(ks) * 0.3 and rough_unit_candidates(P, "cm") == [10.0]
