"""The Dask cluster a batch runs on: a ``LocalCluster`` over this machine's cores (one
single-threaded worker process per core asked for), or an existing cluster joined by its
scheduler's address.

To run on several machines: start a scheduler on one (``dask scheduler``, it prints its address,
e.g. ``tcp://10.0.0.5:8786``), a worker on each machine (``dask worker tcp://10.0.0.5:8786
--nthreads 1 --nworkers N``), then ``turbotrack montecarlo ... --scheduler tcp://10.0.0.5:8786``.
Every worker needs turbotrack installed (the same version) and, for a scenario or engine file,
the file at the same path. Results are written by the process that runs ``turbotrack``, so only
it needs the output folder.
"""

from __future__ import annotations

import contextlib
import logging
import signal

from ..errors import ClusterError


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None = None, timeout_s: float = 10.0):
    """A ``distributed.Client`` on a new LocalCluster of ``workers`` processes, or on the
    cluster at ``scheduler``; closed (and the local cluster shut down) on exit."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout=timeout_s)
            try:  # a scheduler without workers would take the tasks and never run them
                client.wait_for_workers(1, timeout=timeout_s)
            except (OSError, TimeoutError):
                client.close()
                raise ClusterError(
                    f"the scheduler at {scheduler} has no workers (waited {timeout_s:.0f} s; "
                    f"start some with: dask worker {scheduler} --nthreads 1)"
                ) from None
        else:
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # any free port: no clash with another cluster
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        where = f"the scheduler at {scheduler}" if scheduler else "a local cluster"
        raise ClusterError(f"cannot connect to {where}: {exc}") from None
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)


@contextlib.contextmanager
def optional_client(workers: int, scheduler: str | None = None):
    """(client, workers) for a study: a Dask client on the cluster at ``scheduler`` (workers: the
    number it has), on a local cluster of ``workers`` processes, or None with one worker (the
    runs in this process)."""
    if not scheduler and workers <= 1:
        yield None, 1
        return
    with dask_client(workers, scheduler) as client:
        yield client, len(client.scheduler_info()["workers"]) if scheduler else workers


@contextlib.contextmanager
def interrupt_on_sigterm():
    """Within the block, SIGTERM interrupts like SIGINT (a KeyboardInterrupt in the main
    thread)."""

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


__all__ = ["dask_client", "optional_client", "interrupt_on_sigterm", "ClusterError"]
