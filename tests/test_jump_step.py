"""The transient step under a fuel flow that moves every step by more than tstep.JUMP (a speed
loop fed by noisy sensors: B7's noisy runs move the fuel command by 1.5 % a step at the median):
an input jump alone is solved at the current speeds only to tstep.JUMP_TOL (lintrap), its residual
carried by the step's prediction. Its accuracy is step_accuracy's noisy_fuel cases (against the
reference solution, in test_step_accuracy); here its cost in evaluations, and the lin1 step, which
solves the jump to the Newton tolerance, left as it was."""

import numpy as np
import pytest

from turbotrack.engine import step_accuracy as A
from turbotrack.engine import tstep
from turbotrack.engine.transient import TransientEngine


def _evals(engine_name, **step):
    engine = A._engine(engine_name)
    p = engine.trim(0.0, 0.0, n1=0.9)
    sim = TransientEngine(engine, p, dt=A.DT, **step)
    ev = []
    for k in range(100):
        sim.set_inputs(wf=p.WF * (1.0 + A.NOISY_FUEL * A._NOISE[k]))
        sim.advance()
        ev.append(sim.last_evaluations)
    return float(np.mean(ev))


def test_noisy_fuel_moves_above_jump():
    """The case exercises the jump path: most of its steps move the fuel by more than JUMP."""
    du = np.abs(np.diff(A.NOISY_FUEL * A._NOISE[:101]))
    assert np.mean(du > tstep.JUMP) > 0.7


@pytest.mark.parametrize("engine_name", ["reference", "reference-real"])
def test_noisy_fuel_costs_under_three_evaluations(engine_name):
    """Measured 2.92 (reference) and 2.96 (reference-real) evaluations a step; 4.47 and 4.55 with
    the jump solved to the Newton tolerance. lin1 (which solves it so, but accepts its step's
    evaluation at ACCEPT_1) measured 3.92 on reference."""
    lintrap = _evals(engine_name)
    lin1 = _evals(engine_name, method="lin1")
    assert lintrap < 3.2, lintrap
    assert lintrap < lin1 - 0.5, (lintrap, lin1)


def test_noisy_fuel_within_budget():
    for case in (c for c in A.cases() if c.kind == "noisy"):
        err = A.case_error(case)
        assert err["fn"] <= A.BUDGET["fn"] and err["n"] <= A.BUDGET["n"], (case.name, err)
        assert err["fn"] > 0.0
