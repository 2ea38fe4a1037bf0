"""The transient step under a fuel flow that moves every step by more than tstep.JUMP (a speed
loop fed by noisy sensors: B7's noisy runs move the fuel command by 1.5-1.75 % a step at the
median), and benchmark runs with such a speed loop: judged against the reference solution (the
same model at dt / 16, Heun, tight Newton tolerance) with step_accuracy's budget. A step that
ends beyond a surge line is taken again from its start with fresh matrices (stepping.eng_step,
tstep.retake). An input jump is solved only to tstep.JUMP_TOL = 1e-4 (4.47 -> 2.96 evaluations
a step here against solving it to tol). Tried in stop 34, that left two benchmark runs 5.9e-4
and 6.2e-2 of thrust off their reference and was set back to 0; with the fixes of stop 35
(tstep.STATUS_RETAKE, the refresh's base at x) they are inside the budget
(test_fleet_runs_within_budget)."""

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
def test_noisy_fuel_within_budget(engine_name):
    """Against the dt / 16 reference: inside the budget (measured, 100 steps: thrust 1.4e-6 /
    1.5e-6 of the reference's; 2.96 / 2.98 evaluations a step, 4.47 / 4.54 with the jumps solved
    to tol; lin1, which solves them to tol, 3.92 / 4.04)."""
    steps = 100
    fn_r, n_r, _ = _noisy(engine_name, steps, method="heun", substeps=A.REF_SUBSTEPS, tol=A.REF_TOL)
    fn, n, _ = _noisy(engine_name, steps)
    e_fn = float(np.max(np.abs(fn - fn_r) / np.abs(fn_r)))
    e_n = float(np.max(np.abs(n - n_r) / n_r))
    assert 0.0 < e_fn <= A.BUDGET["fn"], e_fn
    assert e_n <= A.BUDGET["n"], e_n


@pytest.mark.parametrize("case_index, engine", [(2, 417), (9, 644), (9, 383)])
def test_fleet_runs_within_budget(case_index, engine):
    """Runs of the benchmark's test split (production sensors, informed; the climb hold's
    engine 417, the altitude sweep's 644 and 383) against their dt / 16 reference: inside the
    budget (measured 3.9e-6, 6.6e-7 and 8.3e-7 of thrust with the input jumps solved to JUMP_TOL
    1e-4, 2.4e-6, 7.8e-7 and 1.4e-6 with them solved to tol; before the fixes of stop 35, at
    JUMP_TOL 1e-4, 417 and 644 left 6.2e-2 and 5.9e-4; 383, a step at 4.72 s whose start the
    kept matrices predicted poorly, left 1.8e-2 before such a step was taken again from a solve
    at its start: tstep.STATUS_RETAKE)."""
    from turbotrack.benchmark.reference_run import reference_error

    err = reference_error(case_index, engine)
    assert err["fn"] <= A.BUDGET["fn"], err
    assert max(err["n1"], err["n2"]) <= A.BUDGET["n"], err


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
    """B7's run 9151 (12 km, Ma 1.5): with the jumps solved to JUMP_TOL 1e-4 and no retake, its
    step from t = 3.88 s crossed the fan's surge line (R-line 0.009 < 1.00) and the run failed;
    it runs (KTF final error -0.0175 %)."""
    from turbotrack.engine.definition import load_engine
    from turbotrack.study import fleet as F

    spec = F.FleetSpec(runs=10000)
    names = load_engine("reference").arch.health_names
    r = F.fleet_run(
        "reference", spec.duration_s, F.fleet_draw(spec, 9151, names), "realistic", "informed"
    )
    assert r["status"] == "ok", r["error"]
    assert abs(r["KTF_final_error_pct"] - (-0.0175)) < 0.001, r["KTF_final_error_pct"]
