"""The batch's Dask client: a local cluster, or the scheduler DASK_SCHEDULER_ADDRESS names,
reached within a connect timeout one can set.

Dask's own default waits 30 s and then ends in three chained tracebacks; here a scheduler
that cannot be reached, a local cluster that cannot start and a scheduler lost mid-run are
each an :class:`InputError` naming the address and the cause, so the command line ends in
one line and exit status 2.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from headmodel.errors import InputError

__all__ = ["DaskOptions", "DEFAULT_CONNECT_TIMEOUT_S", "open_client", "lost_scheduler_error",
           "SCHEDULER_ENV"]

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
# long enough for a scheduler across a slow network to answer (a LAN answers in
# milliseconds), short enough that a typo in the address is named before one loses interest
DEFAULT_CONNECT_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class DaskOptions:
    """Where the batch runs.  ``address`` None: a local cluster of ``workers`` processes
    (default one per subject, at most one per core)."""

    address: str | None = None
    workers: int | None = None
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S

    @classmethod
    def from_env(cls, *, workers: int | None = None,
                 connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S) -> "DaskOptions":
        return cls(os.environ.get(SCHEDULER_ENV) or None, workers, connect_timeout_s)


def _cause(e: BaseException) -> str:
    text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return text[:200]


def open_client(opts: DaskOptions, n_subjects: int, log):
    """(client, cluster or None).  InputError naming the scheduler's address (or the local
    cluster) and the cause when it cannot be used."""
    from dask.distributed import Client, LocalCluster

    if not opts.connect_timeout_s > 0:
        raise InputError(f"the Dask connect timeout must be a positive number of seconds, "
                         f"got {opts.connect_timeout_s}")
    if opts.address:
        try:
            client = Client(opts.address, timeout=opts.connect_timeout_s)
        except (OSError, TimeoutError) as e:
            raise InputError(f"cannot reach the Dask scheduler at {opts.address} within "
                             f"{opts.connect_timeout_s:g} s ({_cause(e)}); check {SCHEDULER_ENV} "
                             "or unset it for a local cluster") from None
        except (ValueError, TypeError) as e:
            raise InputError(f"{SCHEDULER_ENV}={opts.address!r} is not a scheduler address "
                             f"({_cause(e)}); expected e.g. tcp://host:8786") from None
        log(f"dask: connected to {opts.address}")
        return client, None
    n = opts.workers or min(n_subjects, os.cpu_count() or 1)
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
    except (OSError, TimeoutError, RuntimeError) as e:
        raise InputError(f"cannot start a local Dask cluster of {n} worker(s) ({_cause(e)})") from None
    try:
        client = Client(cluster, timeout=opts.connect_timeout_s)
    except (OSError, TimeoutError) as e:
        cluster.close()
        raise InputError(f"cannot connect to the local Dask cluster ({_cause(e)})") from None
    log(f"dask: local cluster, {n} worker(s)")
    return client, cluster


def lost_scheduler_error(opts: DaskOptions, e: BaseException) -> InputError:
    """The one line for a scheduler lost while the batch ran (its models so far stay)."""
    where = f"the Dask scheduler at {opts.address}" if opts.address else "the local Dask cluster"
    return InputError(f"lost {where} during the batch ({_cause(e)}); the subjects finished "
                      "before it stay in place, run the batch again for the others")
