"""Shared test settings: thread counts, hypothesis profiles (``HYPOTHESIS_PROFILE=long`` for ``make fuzz``).

Thread counts are pinned before numpy, numba or open3d load, because some results depend on
them (a threaded BLAS or OpenMP reduction sums in another order): a 64-core machine then
computes what CI's 2 cores computed.  ``docs/thresholds.md`` measures what is left, the
spread between CPU kernels.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "2")

from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("default", max_examples=200, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=5000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
