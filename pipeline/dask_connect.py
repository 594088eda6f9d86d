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
import asyncio
import socket
from urllib.parse import urlsplit

__all__ = ["DaskOptions", "DEFAULT_CONNECT_TIMEOUT_S", "open_client", "lost_scheduler_error",
           "SCHEDULER_ENV"]

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
# long enough for a scheduler across a slow network to answer (a LAN answers in
# milliseconds), short enough that an address nobody answers at is named, imports included,
# within 10 s (a refused connection is named at once: :func:`_probe`)
DEFAULT_CONNECT_TIMEOUT_S = 5.0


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


def _probe(address: str, timeout_s: float) -> str | None:
    """Why a plain TCP connection to a ``tcp://host:port`` scheduler fails, or None (it
    answers, or the address is of another kind, which Dask itself then tries).  Dask retries a
    refused connection until its timeout; a refusal is final, so it is named at once."""

    if not address.startswith("tcp://"):
        return None
    try:
        u = urlsplit(address)
        host, port = u.hostname, u.port
    except ValueError:
        return None
    if not host or port is None:
        return None
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return None
    except socket.gaierror as e:
        return f"unknown host {host!r}: {e.strerror or e}"
    except ConnectionRefusedError:
        return "connection refused: no scheduler listens there"
    except TimeoutError:
        return f"no answer within {timeout_s:g} s"
    except OSError as e:
        return e.strerror or str(e)


def _handshake(address: str, timeout_s: float) -> str | None:
    """Why Dask's own handshake with ``address`` does not complete within ``timeout_s``, or
    None.  distributed's Client waits forever on a server that accepts the connection but
    never answers (a hung scheduler, a tarpit), whatever its ``timeout``: the handshake is
    tried first under a deadline of our own."""

    from distributed.comm import connect

    async def shake():
        comm = await asyncio.wait_for(connect(address, timeout=timeout_s), timeout_s)
        await comm.close()

    try:
        asyncio.run(shake())
    except (asyncio.TimeoutError, TimeoutError):
        return f"no answer within {timeout_s:g} s"
    except (ValueError, TypeError):
        return None                  # not an address; Client names that below
    except Exception as e:           # noqa: BLE001 - whatever answers, it is not a scheduler
        return f"no Dask handshake: {type(e).__name__}: {_cause(e)}"
    return None


def open_client(opts: DaskOptions, n_subjects: int, log):
    """(client, cluster or None).  InputError naming the scheduler's address (or the local
    cluster) and the cause when it cannot be used."""
    from dask.distributed import Client, LocalCluster

    if not opts.connect_timeout_s > 0:
        raise InputError(f"the Dask connect timeout must be a positive number of seconds, "
                         f"got {opts.connect_timeout_s}")
    if opts.address:
        refused = _probe(opts.address, opts.connect_timeout_s) or _handshake(opts.address, opts.connect_timeout_s)
        if refused:
            raise InputError(f"cannot reach the Dask scheduler at {opts.address} ({refused}); check "
                             f"{SCHEDULER_ENV} or unset it for a local cluster")
        try:
            client = Client(opts.address, timeout=opts.connect_timeout_s)
        except (OSError, TimeoutError) as e:
            raise InputError(f"cannot reach the Dask scheduler at {opts.address} within "
                             f"{opts.connect_timeout_s:g} s ({_cause(e)}); check {SCHEDULER_ENV} "
                             "or unset it for a local cluster") from None
        except (ValueError, TypeError) as e:
            raise InputError(f"{SCHEDULER_ENV}={opts.address!r} is not a scheduler address "
                             f"({_cause(e)}); expected e.g. tcp://host:8786") from None
        except Exception as e:       # something answers there, but not a Dask scheduler
            raise InputError(f"the server at {opts.address} does not answer as a Dask scheduler "
                             f"({type(e).__name__}: {_cause(e)}); check {SCHEDULER_ENV}") from None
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
