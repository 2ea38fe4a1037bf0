"""The paper study's pool of forked workers (turbotrack.study.forkpool): priorities, futures
added while iterating, errors, the inherited state of the parent."""

import os
import time

import pytest

from turbotrack.study.forkpool import ForkPool

_STATE = {}


def _pid_and_state(x):
    return os.getpid(), _STATE.get("sized"), x


def _sleep_then(x, s=0.2):
    time.sleep(s)
    return x


def _fail():
    raise ValueError("the task's own error")


def test_workers_are_forks_that_inherit_the_parent_state():
    _STATE["sized"] = "in the parent before the fork"
    try:
        with ForkPool(2) as pool:
            futs = [pool.submit(_pid_and_state, i) for i in range(4)]
            got = [f.result(timeout=60) for f in futs]
    finally:
        _STATE.clear()
    assert [g[2] for g in got] == [0, 1, 2, 3]
    assert {g[1] for g in got} == {"in the parent before the fork"}
    assert os.getpid() not in {g[0] for g in got}
    assert len({g[0] for g in got}) <= 2


def test_the_highest_priority_waiting_task_runs_next():
    with ForkPool(1) as pool:
        first = pool.submit(_sleep_then, "first", 0.5)  # in flight: the rest wait here
        low = [pool.submit(_sleep_then, f"low {i}", 0.01, priority=0) for i in range(3)]
        high = pool.submit(_sleep_then, "high", 0.01, priority=5)
        order = [f.result(timeout=60) for f in pool.as_completed([first, high, *low])]
    assert order[:2] == ["first", "high"] and sorted(order[2:]) == ["low 0", "low 1", "low 2"]


def test_as_completed_takes_futures_added_on_the_way():
    with ForkPool(2) as pool:
        pending = pool.as_completed([pool.submit(_sleep_then, 0, 0.05)])
        seen = []
        for f in pending:
            seen.append(f.result())
            if f.result() < 3:
                pending.add(pool.submit(_sleep_then, f.result() + 1, 0.05))
    assert seen == [0, 1, 2, 3]


def test_a_task_error_reaches_its_future_and_the_pool_goes_on():
    with ForkPool(2) as pool:
        bad = pool.submit(_fail)
        good = pool.submit(_sleep_then, "after", 0.01)
        with pytest.raises(ValueError, match="the task's own error"):
            bad.result(timeout=60)
        assert good.result(timeout=60) == "after"


def test_closed_pool_cancels_what_waits_and_refuses_more():
    pool = ForkPool(1)
    running = pool.submit(_sleep_then, "running", 0.3)
    waiting = pool.submit(_sleep_then, "waiting", 0.01)
    pool.close()
    assert running.result(timeout=60) == "running"
    assert waiting.cancelled()
    with pytest.raises(RuntimeError, match="closed"):
        pool.submit(_sleep_then, 1)


def test_start_forks_every_worker_before_the_first_task():
    with ForkPool(2) as pool:
        pool.start()
        assert len(pool._pool._processes) == 2
        _STATE["sized"] = "after the fork"
        try:
            got = pool.submit(_pid_and_state, 0).result(timeout=60)
        finally:
            _STATE.clear()
    assert got[1] is None  # the workers were forked before the parent set it
