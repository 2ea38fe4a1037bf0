"""The transient step of an engine whose health moves every step (an onboard model at its tracking
filter's tuners): a small change of health alone moves the residual and torques at the current
point by the kept health Jacobian dR/dh (tstep.HEALTH_LIN, _health_residual: no evaluation), a
larger one is evaluated there, and either is carried by the step's prediction, solved at the
current speeds first only above tstep.HEALTH_SOFT. Its accuracy against the reference solution
(Heun at dt / 16, tight tolerance, the same zero-order-hold health and fuel), and its cost in
evaluations."""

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


def _walk(sim, k, hp0, amp):
    """A tracker's tuners: the health modifiers moved a little every step (a smooth walk of
    amplitude amp: 3e-4, at most 8e-6 a step, below tstep.HEALTH_LIN; 1e-3, up to 2.6e-5 a
    step, above it)."""
    t = k * DT
    phase = np.arange(hp0.size)
    return hp0 + amp * np.sin(np.pi * t / 4.0 + phase) * min(1.0, t / 2.0)


def _run(engine, amp=3e-4, **step):
    """4 s of the walk with a 5 % fuel step at 1 s (the kept matrices follow the speeds too)."""
    p = engine.trim(0.0, 0.0, n1=0.95)
    sim = TransientEngine(engine, p, dt=DT, **step)
    hp0 = sim.hp.copy()
    fn, n1, evals = [], [], []
    for k in range(STEPS):
        sim.set_health(_walk(sim, k, hp0, amp))
        if k == 50:
            sim.set_inputs(wf=1.05 * p.WF)
        sim.advance()
        fn.append(sim.output("Fn"))
        n1.append(sim.N1)
        evals.append(sim.last_evaluations)
    return np.array(fn), np.array(n1), np.array(evals)


@pytest.mark.parametrize("name", ["reference", "reference-real"])
def test_moving_health_within_budget_and_cheaper(engine, name):
    """reference-real's heat soak moves the metal temperatures after every step: the health
    Jacobian's columns are differenced from a fresh evaluation at the old health, not from the
    last step's outputs."""
    engine = engine if name == "reference" else EngineModel(name)
    fn_r, n1_r, _ = _run(engine, method="heun", substeps=A.REF_SUBSTEPS, tol=A.REF_TOL)
    fn, n1, evals = _run(engine, method="lintrap")
    e_fn = np.max(np.abs(fn - fn_r) / np.abs(fn_r))
    e_n1 = np.max(np.abs(n1 - n1_r) / n1_r)
    assert e_fn <= A.BUDGET["fn"], e_fn
    assert e_n1 <= A.BUDGET["n"], e_n1
    assert e_fn > 0.0  # measured, not identical
    # away from the fuel step (its solve and refresh), the step's one evaluation: the new
    # health's residual comes from the kept dR/dh (the evaluation at the new health made it 2,
    # the solve at the current speeds 3)
    quiet = np.r_[evals[60:]]
    assert np.median(quiet) == 1.0, np.bincount(quiet)
    assert quiet.mean() < 1.5, np.bincount(quiet)


def test_faster_health_changes_are_evaluated(engine):
    """A walk whose steps exceed HEALTH_LIN is evaluated at the new health every step (two
    evaluations a step away from the fuel step), inside the budget too."""
    fn_r, n1_r, _ = _run(engine, 1e-3, method="heun", substeps=A.REF_SUBSTEPS, tol=A.REF_TOL)
    fn, n1, evals = _run(engine, 1e-3, method="lintrap")
    assert np.max(np.abs(fn - fn_r) / np.abs(fn_r)) <= A.BUDGET["fn"]
    assert np.max(np.abs(n1 - n1_r) / n1_r) <= A.BUDGET["n"]
    assert np.median(evals[60:]) == 2.0, np.bincount(evals[60:])


def test_a_health_step_is_still_solved(engine):
    """A health step above HEALTH_LIN (the real engine's degradation events) is evaluated at the
    current speeds and, its residual there above HEALTH_SOFT, solved first (more than two
    evaluations); a small one (a tracker's sample) costs the step's one evaluation once the
    health Jacobian's columns of the moving parameters are computed (the first small change:
    one evaluation at the old health and one a moving parameter, then the step's)."""
    p = engine.trim(0.0, 0.0, n1=0.95)
    sim = TransientEngine(engine, p, dt=DT)
    for _ in range(20):
        sim.advance()
    hp = sim.hp.copy()
    tuners = [engine.health_names.index(t) for t in ("fan_eff", "hpc_eff")]
    counts = []
    for _ in range(3):
        hp[tuners] -= 1e-6
        sim.set_health(hp)
        sim.advance()
        counts.append(sim.last_evaluations)
    assert counts == [1 + len(tuners) + 1, 1, 1], counts
    hp[:] -= 1e-2
    sim.set_health(hp)
    sim.advance()
    assert sim.last_evaluations > 2, sim.last_evaluations


def test_the_health_jacobian_is_recomputed_with_the_matrices(engine):
    """dR/dh is kept with the matrices J, G, K: the columns are computed again (one evaluation at
    the old health and one a moving parameter) at the first small health change after the
    matrices were refreshed (the speeds moved by REFRESH_DN), and a new flight condition makes
    them stale too."""
    p = engine.trim(0.0, 0.0, n1=0.95)
    sim = TransientEngine(engine, p, dt=DT)
    for _ in range(20):
        sim.advance()
    hp = sim.hp.copy()
    k = engine.health_names.index("hpt_eff")

    def small_step():
        hp[k] -= 1e-6
        sim.set_health(hp)
        sim.advance()
        return sim.last_evaluations

    assert small_step() >= 3  # base + column + the step's
    assert small_step() == 1
    sim.set_inputs(wf=1.2 * p.WF)  # the speeds move by several percent: the matrices refreshed
    for _ in range(250):
        sim.advance()
    assert small_step() >= 3
    assert small_step() == 1
    sim.set_flight_condition(200.0, 0.0)
    sim.advance()
    assert small_step() >= 3
