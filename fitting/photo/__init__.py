"""The neutral fit to a front and a side photo of a head with the generic head's grid painted on
(seed 1, section 3.1).

Data flow, one module each::

    lens           the photos made pinhole: cameras.json's distortion, or the board's k1
    cameras        ChArUco board detection and the two cameras' calibration
    grid_detect    the painted lines: paint mask, skeleton, junctions and their graph
                   (junctions: their placement and links; paint_model: the paint's colour
                   learned from the photo; paint_colour: a paint other than dark blue
                   found by its colour)
    outline        the head's outline in each photo, and the contour terms of the fit
    pose           the generic grid as a graph, and the generic head's start pose
                   (pose_steps: its moment and chamfer steps; projection: what a camera sees)
    face_features  the eyes, nose and mouth in the front photo (MediaPipe's face mesh on the
                   photo with its paint inpainted), and a start pose from them
    starts         the choice between start poses by how much of the grid they label
                   and whether their own evidence accepts them
    grid_label     junction labelling against the current shape (grid_islands: islands)
    triangulate    labelled junctions -> 3D constraints -> the deformed Face
                   (symmetry: the mirror prior on what one photo alone sees)
    rounds         the label-and-deform rounds, coarse to fine, then with the outline
    patch_shift    a start its evidence refuses: islands of labels moved one node along
                   the grid, one after another, while the evidence says they were a node off
    evidence       what the photos say of a finished fit: grid lines off paint, squeezed
    checks         the fit's refusals: a camera model the board contradicts, too little
                   grid, labelling or outline, or evidence
    texture        the photos' texture on the fitted head (texture_bake: texel filling)
    fit_photos     the whole fit (fit_steps: its stages), tried along the other paint
                   when the first is refused

Public API: :func:`fit_neutral_to_photos` (a PhotoFitResult), :class:`BoardSpec`,
:func:`calibrate_pair`, :func:`detect_grid`.
"""

from fitting.photo.cameras import BoardSpec, calibrate_pair, detect_board
from fitting.photo.fit_photos import PhotoFitOptions, PhotoFitResult, default_unlabelled, fit_neutral_to_photos
from fitting.photo.grid_detect import GridDetection, detect_grid

__all__ = ["fit_neutral_to_photos", "PhotoFitOptions", "PhotoFitResult", "default_unlabelled", "BoardSpec", "calibrate_pair",
           "detect_board", "detect_grid", "GridDetection"]
