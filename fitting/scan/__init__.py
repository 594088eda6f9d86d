"""The neutral fit to a range scan (seed 1, section 3.2).

Data flow, one module each::

    units             the scan's unit: declared and checked against the head's size, or "auto"
    orientation       frame hypotheses (every up axis and facing) scored by a coarse fit
                      (coarse_head_fit) of the generic head
    frame             the scan brought upright, +z-facing, in mm, and cut to the head (upright_scan)
    densify           coarse meshes subdivided so the working cloud samples them evenly
    cleaning          read the scan in its unit, check the head's size, clean it, cut the working cloud
    profile           symmetry plane, profile line and nose tip of a head surface
    profile_reference the generic head's profile, matched onto the scan's line
    features          the profile features (nose tip, lips, chin ...) as positions with confidences
    mouth             the mouth where the lips meet, read on the unsmoothed profile of the dense scan
    profile_points    the generic head's side of that match (its feature positions, surface samples)
    profile_align     the similarity that puts the scan's profile onto the generic head's
    initial_scaling   the seed's similarity, piecewise vertical scaling and horizontal wrap
    color_match       the generic texture's pattern against the scan's colours
    fit_scan          the whole fit: clean -> profile -> initial scaling -> non-rigid ICP
                      (fitting.nonrigid) -> carry the other nodes along -> metrics
    metrics           the numbers a finished fit reports
    confidence        is the finished fit right? refused (FitRefused) with fit_failed.png when not
    inspect, picture  what the fit's first stages see in a scan (headforge inspect, scan_frame.png)

Public API: :func:`fit_neutral_to_scan` (a FitResult), :func:`load_scan`, :func:`clean_scan`,
:func:`profile_features`, :func:`reference_profile`.
"""

from fitting.scan.confidence import FitRefused, check_confidence, fit_confidence
from fitting.scan.frame import UprightScan, upright_scan
from fitting.scan.inspect import inspect_scan, write_inspection
from fitting.scan.cleaning import UNITS_MM, ScanCloud, clean_scan, load_scan, working_cloud
from fitting.scan.features import profile_features
from fitting.scan.mouth import SlitOptions, mouth_slit
from fitting.scan.fit_scan import MIN_FACE_COVERAGE, FitResult, ScanFitOptions, ScanFitResult, fit_neutral_to_scan
from fitting.scan.profile import MPEG4_LABELS, Profile
from fitting.scan.profile_reference import ReferenceProfile, reference_profile

__all__ = ["fit_neutral_to_scan", "ScanFitOptions", "ScanFitResult", "FitResult", "MIN_FACE_COVERAGE", "load_scan", "clean_scan", "working_cloud",
           "ScanCloud", "UNITS_MM", "profile_features", "Profile", "MPEG4_LABELS", "reference_profile",
           "ReferenceProfile", "upright_scan", "UprightScan", "FitRefused", "check_confidence",
           "fit_confidence", "inspect_scan", "write_inspection", "mouth_slit", "SlitOptions"]
