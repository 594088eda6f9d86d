"""fitting: neutral captures -> the fitted neutral head (the generic head's nodes and vertex order).

Subpackages by method, and what they share::

    scan/       the fit to a range scan (fitting.scan.fit_neutral_to_scan)
    photo/      the fit to a front and a side photo (fitting.photo.fit_neutral_to_photos)
    nonrigid/   non-rigid ICP, used by the scan fit and by adt_synthesis' capture registration
    rigid         similarity transforms, Umeyama, robust ICP
    carry_along   the nodes that are not fitted (eyes, teeth, hair) carried with the skin
    neutral_fit   FitResult and the scene handling both fits share

``scan`` and ``photo`` do not import each other (an import-linter contract keeps it so); they
meet in ``neutral_fit``, ``rigid`` and ``carry_along``.  fitting imports only headmodel.
"""

__all__ = ["scan", "photo", "nonrigid", "rigid", "carry_along", "neutral_fit"]
