"""Chunks of work on a dask.distributed cluster: a LocalCluster of worker processes on this
machine (`local` or `local:WORKERS`), or the workers of a running scheduler (`tcp://HOST:PORT`).

A chunk is one call that flies many runs in one compiled batch (`flight.montecarlo`), never one
task per run: the scheduler's cost per task is then small beside the task. A worker that dies
has its chunks run again elsewhere by the scheduler; each chunk's result is taken once.
"""

from __future__ import annotations

import logging
import os
import re
import signal
from collections.abc import Callable, Hashable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from flight.outputs import UsageError

# Workers of this machine run one task per worker process and one thread per task (the Monte
# Carlo flight's `threads=1`): numba and the BLAS get one thread each too, rather than one per
# core in every worker. (No kernel of the project is parallel; this keeps it so if one becomes so.)
WORKER_ENVIRON = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                  "MKL_NUM_THREADS": "1"}
CONNECT_TIMEOUT_S = 3.0
LOCAL = re.compile(r"local(?::([1-9][0-9]*))?")
ADDRESS = re.compile(r"(tcp|tls)://[^\s:/]+:[0-9]+")


def check_cluster(spec: str) -> str:
    """`spec` if it names a cluster (`local`, `local:WORKERS`, `tcp://HOST:PORT`); else UsageError."""
    if not (LOCAL.fullmatch(spec) or ADDRESS.fullmatch(spec)):
        raise UsageError(f"--cluster: expected local, local:WORKERS or tcp://HOST:PORT, got {spec!r}")
    return spec


@contextmanager
def connect(spec: str) -> Iterator[Any]:
    """A dask Client of the cluster `spec`: a LocalCluster started here (and stopped at the end)
    or a running scheduler's. A scheduler that does not answer within CONNECT_TIMEOUT_S is
    UsageError."""
    import dask
    from distributed import Client, LocalCluster

    local = LOCAL.fullmatch(check_cluster(spec))
    if local is None:
        try:
            client = Client(spec, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise UsageError(f"--cluster {spec}: no scheduler answers ({reason})") from None
        with client:
            yield client
        return
    workers = int(local.group(1) or len(os.sched_getaffinity(0)))
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENVIRON}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ,
                          "distributed.worker.preload": [__name__]}):  # dask_setup below
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client


def dask_setup(worker: Any) -> None:
    """Run by each worker process of a LocalCluster as it starts (dask's worker preload): Ctrl-C
    at a terminal reaches every process of its group, and the workers leave it to the command,
    which cancels the chunks and stops them (rather than each printing its KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_chunks(client: Any, func: Callable[..., Any], chunks: Sequence[tuple[Hashable, tuple, dict]],
               done: Callable[[Hashable, Any], None]) -> None:
    """Run `func(*args, **kwargs)` for each chunk (key, args, kwargs) on the cluster, calling
    `done(key, result)` here as each completes, once per chunk even if a worker died running it.
    An error or an interrupt (Ctrl-C) cancels the chunks still out, and is raised."""
    from distributed import as_completed

    futures = {client.submit(func, *args, pure=False, **kwargs): key for key, args, kwargs in chunks}
    try:
        for future, result in as_completed(futures, with_results=True):
            done(futures[future], result)
    except BaseException:
        client.cancel(list(futures))
        raise
