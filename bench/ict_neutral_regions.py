"""Where an ICT-FaceKit identity's fitted neutral leaves its scan, per region (issue 17).

    PYTHONPATH=. HEADFORGE_CORPORA=... .venv/bin/python bench/ict_neutral_regions.py [--seeds 0-1]

Per seed an ICT identity (tests/helpers/ict_family.py: neutral + identity modes, N(0, 1)),
a 120k-point range scan (0.2 mm noise, posed up to 3 degrees), fitted by the pipeline's
neutral fit.  Per region of the generic head (headmodel.generic.generic_regions), over the
covered scan points (closest skin point off the rim and within 5 mm, as
adt_synthesis._scan_steps.scan_to_fit counts them) whose closest vertex is in the region:
their share, the scan-to-fit median and p90, the fitted vertices' median distance to the
true ICT surface, and the region's median edge length (the mesh's own chord error on a
curved skull is about edge^2 / (8 R)).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _seeds import seed_list  # noqa: E402
from fitting.rigid import transform_points  # noqa: E402
from fitting.scan.fit_scan import fit_neutral_to_scan  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from headmodel.geometry import mesh_edges  # noqa: E402
from headmodel.surface_distance import on_boundary, point_to_surface  # noqa: E402
from helpers.corpora import corpora_root  # noqa: E402
from helpers.ict_family import ICT_FILE, ict_identity, load_ict  # noqa: E402
from _synthetic_scan import range_scan  # noqa: E402
from fitting.scan.cleaning import ScanCloud  # noqa: E402

REGIONS = ("face", "lips", "eyelids", "nose", "ears", "scalp", "neck", "rigid")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-1")
    a = ap.parse_args(argv)
    ict = load_ict(corpora_root().joinpath(*ICT_FILE))
    regions = generic_regions()
    for seed in seed_list(a.seeds):
        rng = np.random.default_rng(seed)
        head = ict_identity(ict, rng)
        P, N, pose, _ = range_scan(head.V, head.F, n_points=120_000, noise_mm=0.2, pose_deg=rng.uniform(-3, 3, 3),
                                   seed=seed * 101)
        scan = ScanCloud(P, N)
        generic, fps = load_generic_head()
        fit = fit_neutral_to_scan(generic, fps, scan, face_mask=regions["face"])
        Y, F = fit.scene.world_points("Face"), fit.scene.node("Face").triangles()
        d, _, tri, bary = point_to_surface(transform_points(fit.scan_to_model, scan.points), Y, F)
        covered = ~on_boundary(F, tri, bary) & (d < 5.0)
        to_truth, *_ = point_to_surface(Y, transform_points(fit.scan_to_model @ pose, head.V), head.F)
        nearest = F[tri, np.argmax(bary, axis=1)]
        E = mesh_edges(F)
        length = np.linalg.norm(Y[E[:, 0]] - Y[E[:, 1]], axis=1)
        print(f"seed {seed}: covered {covered.mean():.0%} of the scan, scan-to-fit median {np.median(d[covered]):.3f} mm")
        print("  region    share  scan-to-fit median / p90 mm  fit to the true surface mm  edge mm")
        for r in REGIONS:
            m = covered & regions[r][nearest]
            e = regions[r][E[:, 0]] & regions[r][E[:, 1]]
            print(f"  {r:8s}  {m.sum() / covered.sum():5.2f}  {np.median(d[m]):.3f} / {np.percentile(d[m], 90):.3f}"
                  f"                {np.median(to_truth[regions[r]]):.3f}                    {np.median(length[e]):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
