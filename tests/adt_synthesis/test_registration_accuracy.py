"""Scan captures registered to the fitted neutral, against the synthetic subject's truth.

End to end on a small synthetic subject (seed 5: its neutral scan fitted by the pipeline,
one capture scan per motion): each registered vertex's displacement against the true one at
the same point of the face surface (bench/measure_adt_accuracy.py, the issue's measure),
mean over the face region.  Issue 6's target is 0.3 mm; the brow, lid and still captures
meet it, the wide jaw opening and the lip-corner stretch do not (docs/adt_accuracy.md: their
generic motion family, fitted to the true 3-D motion itself, already leaves more than that
along the surface), and are held to what they reach now so that a change cannot make them
worse unnoticed.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

# measured on this recipe as persons 5 (the test's), 1, 2 and 3 (mm; bench/threshold_spread.py
# registration, docs/thresholds_synthesis.md): brow 0.039-0.068, lid 0.224-0.260 (0.04 under
# the target), eyeball 0.064-0.104, jaw 1.01-1.31, stretch 0.445-0.537
TARGET_MM = 0.3
# a capture whose skin does not move: what the registration invents stays under half the target
# (0.064-0.104 mm natively over the four persons, 0.109 for seed 5 under tools/cpu_kernels.py
# sandybridge in docs/thresholds.md)
STILL_MM = 0.5 * TARGET_MM
HELD_MM = {"open_jaw_1080_scan.ply": 1.6, "stretch_l_cornerlip_180_scan.ply": 0.65}


@pytest.fixture(scope="module")
def registered(tmp_path_factory):
    import measure_adt_accuracy as measure

    from pipeline.build_fit import fit_neutral
    from subject.manifest import read_manifest
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(photos=None, keys=("raise_l_i_eyebrow", "close_t_l_eyelid", "yaw_l_eyeball", "open_jaw",
                                         "stretch_l_cornerlip"),
                      negative_keys=(), amplitudes=(1.0,), dense=4, capture_files="scan")
    path, _ = make_subject(tmp_path_factory.mktemp("synth"), "acc", 5, s)
    subject = read_manifest(path / "subject.toml")
    fit = fit_neutral(subject, log=lambda *_: None)
    truth, z, caps = measure._truth(path)
    return measure.scan_accuracy(subject, fit, truth, z, caps, 100)


def test_every_capture_was_registered(registered):
    assert sorted(registered) == sorted(["raise_l_i_eyebrow_200_scan.ply", "close_t_l_eyelid_1024_scan.ply",
                                         "yaw_l_eyeball_50000_scan.ply", "open_jaw_1080_scan.ply",
                                         "stretch_l_cornerlip_180_scan.ply"])


@pytest.mark.parametrize("name", ["raise_l_i_eyebrow_200_scan.ply", "close_t_l_eyelid_1024_scan.ply",
                                  "yaw_l_eyeball_50000_scan.ply"])
def test_brow_lid_and_still_skin_meet_the_target(registered, name):
    r = registered[name]
    assert r["mean_error_mm"] <= TARGET_MM, r["mean_error_mm"]
    if r["true_motion_max_mm"] < 0.05:         # the eyeball turns, the skin stays: nothing invented
        assert r["mean_error_mm"] <= STILL_MM, r["mean_error_mm"]


@pytest.mark.parametrize("name", sorted(HELD_MM))
def test_jaw_and_stretch_no_worse_than_now_and_why_they_miss_the_target(registered, name):
    r = registered[name]
    assert r["mean_error_mm"] <= HELD_MM[name], r["mean_error_mm"]
    # the reason: the family fitted to the true motion leaves more than the target along the
    # surface, where the scan shows nothing and only the colour step could add to it (jaw
    # 0.89-1.07, stretch 0.32-0.42 mm over the four persons)
    assert r["prior_floor"]["floor_along_surface_mm"] > TARGET_MM


@pytest.fixture(scope="module")
def frontal_capture(tmp_path_factory):
    """Synth seed 3's lower_t_midlip -300 capture scan (its captures drawn in the full
    subject's order, so the same pose): a frontal capture that sees no ears, whose
    session-pose start sits ~70 mm off."""
    import measure_adt_accuracy as measure

    from pipeline.build_fit import fit_neutral
    from subject.manifest import read_manifest
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(photos=None, keys=("open_jaw", "lower_t_midlip"), negative_keys=("lower_t_midlip",),
                      dense=4, capture_files="scan")
    path, _ = make_subject(tmp_path_factory.mktemp("synth3"), "s3", 3, s)
    subject = read_manifest(path / "subject.toml")
    fit = fit_neutral(subject, log=lambda *_: None)
    truth, z, caps = measure._truth(path)
    return measure.scan_accuracy(subject, fit, truth, z, caps, 0, only={"lower_t_midlip_m300_scan"})


def test_rigid_pose_is_chosen_by_the_face_not_only_the_still_regions(frontal_capture):
    r = frontal_capture["lower_t_midlip_m300_scan.ply"]
    # with the ears put on the cheeks the scan sat 15 mm (median) off the fit, 1.50 mm error;
    # this capture drawn on persons 3-6: 0.18-0.21 mm, mean error 0.536-0.577 (the floor
    # along the surface 0.44-0.49) (docs/thresholds_synthesis.md, frontal capture)
    assert r["scan_to_fit_mm"]["median"] < 0.5
    assert r["mean_error_mm"] <= 0.7, r["mean_error_mm"]
