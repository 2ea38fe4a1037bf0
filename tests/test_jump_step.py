"""The transient step under a fuel flow that moves every step by more than tstep.JUMP (a speed
loop fed by noisy sensors: B7's noisy runs move the fuel command by 1.5-1.75 % a step at the
median): lintrap solves an input jump at the current speeds only to tstep.JUMP_TOL, its residual
carried by the step's prediction; a step that ends beyond a surge line is taken again with the
jump solved to tol (stepping.eng_step, tstep.retake). Judged against the reference solution (the
same model at dt / 16, Heun, tight Newton tolerance) with step_accuracy's budget."""

import numpy as np
import pytest

from turbotrack.engine import step_accuracy as A
from turbotrack.engine import tstep
from turbotrack.engine.transient import TransientEngine

NOISY = 0.02  # the fuel's relative standard deviation, a new value every step
_Z = np.random.default_rng(22).standard_normal(200)


def _noisy(engine_name, steps, **step):
    """(Fn, N [steps x shafts], evaluations a step) of the noisy-fuel transient from a sea-level
    trim at 90 % N1."""
    engine = A._engine(engine_name)
    p = engine.trim(0.0, 0.0, n1=0.9)
    sim = TransientEngine(engine, p, dt=A.DT, **step)
    fn, speeds, ev = [], [], []
    for k in range(steps):
        sim.set_inputs(wf=p.WF * (1.0 + NOISY * _Z[k]))
        sim.advance()
        fn.append(sim.output("Fn"))
        speeds.append(sim.N.copy())
        ev.append(sim.last_evaluations)
    return np.array(fn), np.array(speeds), float(np.mean(ev))


def test_noisy_fuel_moves_above_jump():
    """The case exercises the jump path: most of its steps move the fuel by more than JUMP."""
    du = np.abs(np.diff(NOISY * _Z[:101]))
    assert np.mean(du > tstep.JUMP) > 0.7


@pytest.mark.parametrize("engine_name", ["reference", "reference-real"])
def test_noisy_fuel_within_budget_and_cheaper(engine_name):
    """Against the dt / 16 reference: inside the budget, with fewer evaluations than lin1 (which
    solves each jump to the Newton tolerance). Measured (100 steps): 2.92 evaluations a step on
    reference, 2.96 on reference-real (lin1 3.92 / 4.04; lintrap with the jump solved to tol
    4.47 / 4.55); thrust 1.3e-6 / 1.5e-6 of the reference's (1.4e-6 / 1.4e-6 solved to tol)."""
    steps = 100
    fn_r, n_r, _ = _noisy(engine_name, steps, method="heun", substeps=A.REF_SUBSTEPS, tol=A.REF_TOL)
    fn, n, ev = _noisy(engine_name, steps)
    _, _, ev1 = _noisy(engine_name, steps, method="lin1")
    e_fn = float(np.max(np.abs(fn - fn_r) / np.abs(fn_r)))
    e_n = float(np.max(np.abs(n - n_r) / n_r))
    assert 0.0 < e_fn <= A.BUDGET["fn"], e_fn
    assert e_n <= A.BUDGET["n"], e_n
    assert ev < 3.2, ev
    assert ev < ev1 - 0.5, (ev, ev1)


def test_retake_restores_the_step_start():
    """tstep.retake puts the engine back where its last step started (speeds, unknowns, outputs)
    and marks its solution stale; the step taken again from there lands where the first one did
    to the Newton tolerance."""
    engine = A._engine("reference")
    p = engine.trim(0.0, 0.0, n1=0.9)
    sim = TransientEngine(engine, p, dt=A.DT)
    for k in range(5):
        sim.set_inputs(wf=p.WF * (1.0 + NOISY * _Z[k]))
        sim.advance()
    n0, x0, out0 = sim.N.copy(), sim.x.copy(), sim.out.copy()
    sim.set_inputs(wf=p.WF * 1.03)
    sim.advance()
    n1, fn1 = sim.N.copy(), sim.output("Fn")
    tstep.retake(sim.buffer)
    np.testing.assert_array_equal(sim.N, n0)
    np.testing.assert_array_equal(sim.x, x0)
    np.testing.assert_array_equal(sim.out, out0)
    sim.advance()
    assert np.max(np.abs(sim.N / n1 - 1.0)) < 1e-6
    assert abs(sim.output("Fn") / fn1 - 1.0) < 1e-5


def test_b7_run_9151_is_retaken_not_surged():
    """B7's run 9151 (12 km, Ma 1.5): with the jumps solved to JUMP_TOL and no retake, its step
    from t = 3.88 s crossed the fan's surge line (R-line 0.009 < 1.00) and the run failed; the
    retake solves that step's start to tol and the run ends as with every jump solved to tol
    (KTF final error -0.0175 %)."""
    from turbotrack.engine.definition import load_engine
    from turbotrack.study import fleet as F

    spec = F.FleetSpec(runs=10000)
    names = load_engine("reference").arch.health_names
    r = F.fleet_run(
        "reference", spec.duration_s, F.fleet_draw(spec, 9151, names), "realistic", "informed"
    )
    assert r["status"] == "ok", r["error"]
    assert abs(r["KTF_final_error_pct"] - (-0.0175)) < 0.001, r["KTF_final_error_pct"]
