"""A local pool of forked worker processes for the paper study (``turbotrack paper --workers
W``): the subset of a Dask client the study uses (``submit`` with a priority, ``scatter``, an
``as_completed`` that takes more futures), on :class:`concurrent.futures.ProcessPoolExecutor`.

The workers are forks of this process, started once the study's engines are sized and its
filters designed: they inherit the imported modules and the loaded compiled functions, where a
local Dask cluster's scheduler, nannies and workers each start an interpreter, import Dask and
turbotrack and load the compiled functions again (on 2 cores about 10 CPU s and 5 s of wall
before the first run; measured, docs/guide/paper.md). Tasks answer in plain data
(:func:`turbotrack.batch.plain.plain_call`) exactly as on a cluster, so the study decodes and
checks both the same way. At most ``workers`` tasks are in flight; the rest wait here, the
highest priority first (then in order of submission), so a task submitted late with a high
priority (the matched points) runs next.
"""

from __future__ import annotations

import heapq
import itertools
import multiprocessing
import os
import pickle
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait


def available() -> bool:
    """Whether this platform forks (not Windows): else the study runs on a local Dask cluster."""
    return "fork" in multiprocessing.get_all_start_methods()


class ForkPool:
    """``workers`` forked processes (forked by :meth:`start` or the first :meth:`submit`); a
    context manager (shut down on exit, queued tasks cancelled)."""

    def __init__(self, workers: int):
        self.workers = int(workers)
        self._pool = None
        self._queue = []  # (-priority, order, future, fn, args)
        self._order = itertools.count()
        self._lock = threading.Lock()
        self._in_flight = 0
        self._closed = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        with self._lock:
            self._closed = True
            queued, self._queue = self._queue, []
        for _, _, fut, _, _ in queued:
            fut.cancel()
        if self._pool is not None:
            self._pool.shutdown(wait=True)  # the tasks in flight finish (the queued: above)
            self._pool = None

    def start(self) -> None:
        """Fork the workers now (else at the first :meth:`submit`)."""
        with self._lock:
            self._executor()

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context("fork"),
                initializer=_worker_signals,
            )
            # a fork pool starts every worker at its first task: started here, at once
            self._pool.submit(os.getpid)
        return self._pool

    def scatter(self, objs, hash=False):  # noqa: A002 - Dask's signature
        """The objects themselves: a task's arguments travel with it (pickled once each)."""
        return list(objs)

    def submit(self, fn, *args, pure=False, priority=0) -> Future:
        """A future of ``fn(*args)`` run in a worker (``pure`` ignored: every task runs)."""
        fut = Future()
        # pickled now, in the caller's thread: the task sees its arguments as they are at
        # submission (the pool's feeder thread would pickle them later, while the study adds
        # runs to the experiments it passes)
        blob = pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL)
        with self._lock:
            if self._closed:
                raise RuntimeError("the pool is closed")
            heapq.heappush(self._queue, (-priority, next(self._order), fut, _unpickled, (blob,)))
        self._dispatch()
        return fut

    def _dispatch(self):
        while True:
            with self._lock:
                if self._closed or not self._queue or self._in_flight >= self.workers:
                    return
                _, _, fut, fn, args = heapq.heappop(self._queue)
                if not fut.set_running_or_notify_cancel():
                    continue
                self._in_flight += 1
                pool = self._executor()
            try:
                inner = pool.submit(fn, *args)
            except Exception as exc:  # noqa: BLE001 - a broken pool: the task's failure
                self._done(fut, None, exc)
                continue
            inner.add_done_callback(lambda f, fut=fut: self._done(fut, f))

    def _done(self, fut, inner, exc=None):
        with self._lock:
            self._in_flight -= 1
        if exc is None:
            exc = inner.exception() if not inner.cancelled() else RuntimeError("cancelled")
        if exc is not None:
            fut.set_exception(exc)
        else:
            fut.set_result(inner.result())
        self._dispatch()

    @staticmethod
    def as_completed(futures):
        """The futures as they finish; :meth:`_Completed.add` takes more on the way."""
        return _Completed(futures)


class _Completed:
    def __init__(self, futures):
        self._left = set(futures)

    def add(self, fut):
        self._left.add(fut)

    def __iter__(self):
        while self._left:
            done, _ = wait(self._left, return_when=FIRST_COMPLETED)
            for f in done:
                self._left.discard(f)
                yield f


def _worker_signals():
    """A worker leaves interrupts to the study (its process): Ctrl-C reaches the whole process
    group, and the study, interrupted, closes the pool (the tasks in flight finish, the queued
    ones are cancelled) and marks its folder incomplete."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _unpickled(blob: bytes):
    """Run the task pickled in ``blob`` (in a worker)."""
    fn, args = pickle.loads(blob)
    return fn(*args)
