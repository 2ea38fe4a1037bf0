"""The transient step against its reference solution (issue 22): the same model at dt / 16 with a
tight Newton tolerance and the same zero-order-hold inputs, on the reference transients of
turbotrack.engine.step_accuracy (fuel staircases on every packaged engine, a throttle chop, Mach
and altitude sweeps, heat soak). The budget: Fn and N1/N2 within 1e-4 (relative) in transients,
steady states equal to the trim to 1e-7."""

import pytest

from turbotrack.engine import step_accuracy as A
from turbotrack.engine.tstep import METHODS


@pytest.mark.parametrize("method", METHODS)
def test_every_reference_transient_within_budget(method):
    res = A.measure_errors(short=True, method=method)
    bad = {
        name: r
        for name, r in res["cases"].items()
        if r["fn"] > A.BUDGET["fn"] or r["n"] > A.BUDGET["n"]
    }
    assert not bad, f"{method}: outside the budget {A.BUDGET}: {bad}"
    assert res["max_steady"] <= A.BUDGET["steady"], res["steady"]
    assert res["within_budget"]
    # the errors are measured, not zero: the step differs from its reference
    assert res["max_fn"] > 0.0


def test_budget_catches_a_coarse_step():
    """The criterion can fail: Heun at 0.02 s is inside the budget, the same chop at ten times
    the step is not (second order: the error grows as dt^2, measured 2.8e-3 of thrust)."""
    import dataclasses

    case = next(c for c in A.cases() if c.name == "chop")
    ok = A.case_error(case, method="heun")
    assert ok["fn"] < A.BUDGET["fn"]
    coarse = dataclasses.replace(case, name="chop_coarse", dt=0.2)
    err = A.case_error(coarse, method="heun")
    assert err["fn"] > A.BUDGET["fn"]


@pytest.mark.parametrize("method", METHODS)
def test_closed_loop_within_budget(method):
    """The control on the real engine feeds a step error back through the fuel flow: P5's first
    8 s (the PLA chop 70 -> 40 deg, where the whole run's worst thrust error is) against the same
    run at dt / 16 (measured over the whole 70 s: Heun 7.0e-5 of thrust, lintrap 5.6e-5)."""
    err = A.closed_loop_error("P5", 8.0, method=method)
    assert err["fn"] <= A.BUDGET["fn"], err
    assert err["n"] <= A.BUDGET["n"], err
    assert err["fn"] > 0.0


@pytest.mark.parametrize("method", METHODS)
def test_closed_loop_on_the_real_engine_within_budget(method):
    """P5's first 20 s on reference-real (heat soak, sensor lags, bleed, cooling), whose
    re-acceleration (PLA back to 70 deg at 17-18 s) crosses a strongly curved stretch of the maps
    at t = 18.5-18.8 s (Heun's solves take 9-12 iterations there). Measured over the whole 70 s:
    Heun 7.6e-5 of thrust; lintrap 6.4e-4 (outside the budget) until a step that needed many
    iterations made the next one solve at its own speeds and inputs (tstep.POOR_ITS), now
    inside it (see tstep)."""
    err = A.closed_loop_error("P5", 20.0, method=method, engine="reference-real")
    assert err["fn"] <= A.BUDGET["fn"], err
    assert err["n"] <= A.BUDGET["n"], err
    assert err["fn"] > 0.0


def test_default_is_lintrap_and_heun_stays_by_name():
    """Release 0.3's default step is the linearly implicit one; Heun's, the reference, is chosen
    by name. On the throttle chop (the open-loop case with the largest error) the default is at
    least as accurate as Heun (measured 1.8e-5 of thrust against 2.1e-5) with fewer cycle
    evaluations a step (measured about 2.2 against 4.5 in bench's staircase)."""
    import numpy as np

    from turbotrack.engine import tstep
    from turbotrack.engine.transient import TransientEngine

    assert tstep.DEFAULT_METHOD == "lintrap" and "heun" in METHODS
    case = next(c for c in A.cases() if c.name == "chop")
    default, heun = A.case_error(case), A.case_error(case, method="heun")
    assert default["fn"] <= heun["fn"] and default["n"] <= heun["n"], (default, heun)
    engine = A._engine("reference")
    p = engine.trim(0.0, 0.0, n1=0.95)
    evals = {}
    for method in (None, "heun"):
        sim = TransientEngine(engine, p, **({"method": method} if method else {}))
        sim.set_inputs(wf=1.05 * p.WF)
        n = []
        for _ in range(50):
            sim.advance()
            n.append(sim.last_evaluations)
        evals[method] = np.mean(n)
    assert evals[None] < evals["heun"], evals
