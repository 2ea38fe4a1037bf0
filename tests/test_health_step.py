"""The transient step of an engine whose health moves every step (an onboard model at its tracking
filter's tuners): a change of health alone is evaluated at the current point and carried by the
step's prediction (tstep.HEALTH_SOFT), not solved at the current speeds first. Its accuracy
against the reference solution (Heun at dt / 16, tight tolerance, the same zero-order-hold health
and fuel), and its cost in evaluations."""

import numpy as np
import pytest

from turbotrack import EngineModel
from turbotrack.engine import step_accuracy as A
from turbotrack.engine.transient import TransientEngine

DT = 0.02
STEPS = 200  # 4 s


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


def _walk(sim, k, hp0):
    """A tracker's tuners: the health modifiers moved a little every step (a smooth walk of 1e-3
    amplitude, about 1.6e-5 a step)."""
    t = k * DT
    phase = np.arange(hp0.size)
    return hp0 + 1e-3 * np.sin(np.pi * t / 4.0 + phase) * min(1.0, t / 2.0)


def _run(engine, **step):
    """4 s of the walk with a 5 % fuel step at 1 s (the kept matrices follow the speeds too)."""
    p = engine.trim(0.0, 0.0, n1=0.95)
    sim = TransientEngine(engine, p, dt=DT, **step)
    hp0 = sim.hp.copy()
    fn, n1, evals = [], [], []
    for k in range(STEPS):
        sim.set_health(_walk(sim, k, hp0))
        if k == 50:
            sim.set_inputs(wf=1.05 * p.WF)
        sim.advance()
        fn.append(sim.output("Fn"))
        n1.append(sim.N1)
        evals.append(sim.last_evaluations)
    return np.array(fn), np.array(n1), np.array(evals)


def test_moving_health_within_budget_and_cheaper(engine):
    fn_r, n1_r, _ = _run(engine, method="heun", substeps=A.REF_SUBSTEPS, tol=A.REF_TOL)
    fn, n1, evals = _run(engine, method="lintrap")
    e_fn = np.max(np.abs(fn - fn_r) / np.abs(fn_r))
    e_n1 = np.max(np.abs(n1 - n1_r) / n1_r)
    assert e_fn <= A.BUDGET["fn"], e_fn
    assert e_n1 <= A.BUDGET["n"], e_n1
    assert e_fn > 0.0  # measured, not identical
    # away from the fuel step (its solve and refresh), one evaluation at the new health and one
    # for the step: 2, where the solve at the current speeds took 3
    quiet = np.r_[evals[60:]]
    assert np.median(quiet) <= 2.0, np.bincount(quiet)


def test_a_health_step_is_still_solved(engine):
    """A health step whose residual is above HEALTH_SOFT (the real engine's degradation events)
    is solved at the current speeds first (more than two evaluations); a small one (a tracker's
    sample) is not (two: the evaluation at the new health and the step's)."""
    p = engine.trim(0.0, 0.0, n1=0.95)
    counts = {}
    for dh in (1e-6, 1e-2):
        sim = TransientEngine(engine, p, dt=DT)
        for _ in range(20):
            sim.advance()
        hp = sim.hp.copy()
        hp[:] -= dh
        sim.set_health(hp)
        sim.advance()
        counts[dh] = sim.last_evaluations
    assert counts[1e-6] == 2, counts
    assert counts[1e-2] > 2, counts
