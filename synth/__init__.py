"""Synthetic subjects with ground truth: the test bed the pipeline is measured on.

A synthetic subject is an ordinary subject folder (subject.toml, scan/, photos/, captures/) plus
truth/ (``TRUTH.md``), made from the generic head deformed into a random person and its
expressions (headmodel.makehuman).

    subject      make_subject: the stages in order, SynthSettings
    stages       identity -> expressions -> neutral scan -> photos -> captures -> truth -> manifest
    scanner      the simulated range scanner (_scan_core: its vectorized inner loop)
    scan_output  a scan's range mesh, normals and colours as a PLY
    photos, shading, board, grid   the painted-grid photos with a ChArUco board
                 (shadows: the key light's cast shadows; clothing: a shirt; lens: distortion)
    captures     expression captures as same-topology exports and trajectories
    truth        the truth folder: write_truth, read_truth
    files        images and JSON, atomically

Public API: :func:`make_subject`, :class:`SynthSettings`, :func:`scan`, :class:`ScannerSettings`,
:func:`read_truth`.  synth imports headmodel, fitting (the board) and subject (the manifest).
"""

from synth.photos import PhotoSettings
from synth.scanner import ScannerSettings, ScanResult, scan
from synth.subject import DEFAULT_KEYS, GENERATOR_VERSION, SynthSettings, make_subject
from synth.truth import Truth, read_truth, write_truth

__all__ = ["make_subject", "SynthSettings", "DEFAULT_KEYS", "GENERATOR_VERSION", "scan", "ScannerSettings",
           "ScanResult", "PhotoSettings", "read_truth", "write_truth", "Truth"]
