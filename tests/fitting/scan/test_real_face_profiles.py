"""Real people's profiles the generic's curve lays on badly: the nose tip is still the nose's
most forward point (ICT-FaceKit identities, skipped without the corpus)."""

import numpy as np

from fitting.rigid import transform_points
from fitting.scan.cleaning import ScanCloud
from fitting.scan.fit_scan import fit_neutral_to_scan
from headmodel.generic import generic_regions, load_generic_head
from headmodel.surface_distance import point_to_surface
from helpers.corpora import corpus_file
from helpers.ict_family import ICT_FILE, ict_identity, load_ict, random_open_jaw
from _synthetic_scan import range_scan  # noqa: E402  (bench/, put on the path by helpers.ict_family)


def test_a_nose_with_a_dorsal_hump_is_fitted_at_its_tip():
    # identity 17 of helpers.ict_family.ict_transfer_case's draw: the generic's curve laid best
    # on the hump 20 mm above the tip (a bump with the tip further forward), so the nose tip
    # came out at confidence 0 and the scan was refused ("no nose tip").  Fitted now: face to
    # the ICT neutral median 0.057 mm (identities 0 and 5: 0.048, 0.045); bound 0.15 mm, where
    # a fit about the wrong tip is centimetres off
    ict = load_ict(corpus_file(*ICT_FILE))      # skips, saying where it looked, without the corpus
    rng = np.random.default_rng([17, 1717])
    motion = random_open_jaw(rng)
    head = ict_identity(ict, rng, names=sorted({t[0] for t in motion.terms}))
    P, N, pose, _ = range_scan(head.V, head.F, n_points=120_000, noise_mm=0.0, pose_deg=(0.0, 0.0, 0.0), seed=17)
    generic, fps = load_generic_head()
    face = generic_regions()["face"]
    fit = fit_neutral_to_scan(generic, fps, ScanCloud(P, N), face_mask=face)
    assert fit.metrics["feature_points_used"]["9.3"]["confidence"] > 0.0
    truth = transform_points(fit.scan_to_model @ pose, head.V)
    d = point_to_surface(fit.scene.world_points("Face")[face], truth, head.F)[0]
    assert np.median(d) < 0.15
