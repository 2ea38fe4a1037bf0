"""What the transient step costs (issue 22), counted rather than timed: cycle evaluations a step
of the default step in the benchmark's fuel staircase, and the gas properties the cycle's static
states no longer compute twice (the same numbers, reused)."""

from __future__ import annotations

import numpy as np
import pytest

from turbotrack import EngineModel, gas
from turbotrack.engine import components as C
from turbotrack.engine.transient import TransientEngine


def _staircase_evaluations(method=None, steps=600):
    """Evaluations a step in turbotrack.bench.bench_transient's fuel staircase (fuel between
    two levels every 1 s, after 100 steps at the trim)."""
    engine = EngineModel()
    p = engine.trim(0.0, 0.0, n1=0.95)
    sim = TransientEngine(engine, p, **({"method": method} if method else {}))
    for _ in range(100):
        sim.advance()
    n = 0
    for k in range(steps):
        if k % 50 == 0:
            sim.set_inputs(wf=1.1 * p.WF if (k // 50) % 2 == 0 else p.WF)
        sim.advance()
        n += sim.last_evaluations
    return n / steps


def test_default_step_evaluations_in_the_staircase():
    """The default step's Newton stops once the residual is below LOOSE (3e-7), its matrices
    are refreshed every 1 % of speed and the prediction extrapolates its error by its trend:
    input jumps are solved only to JUMP_TOL (1e-4): measured 1.33 evaluations a step here (1.45
    with the jumps solved to tol, 1.58 before the trend; release 0.3 before the first 2.17;
    iterating to 1e-7 with the same refresh 1.76; Heun 4.8 here)."""
    lin = _staircase_evaluations()
    assert lin < 1.4, lin
    assert lin < 0.5 * _staircase_evaluations("heun", steps=200)


def test_one_evaluation_step_evaluations_in_the_staircase():
    """lin1 accepts an evaluation below ACCEPT_1 (3e-6) and carries its residual into the next
    prediction: measured 1.29 evaluations a step here; the rest are the solves and refreshes at
    the fuel steps and the Newton in the 2-4 steps after them. The default step (1.33 here, with
    its prediction error's trend, which lin1 has not, and its jumps solved to JUMP_TOL, lin1's
    to tol) is dearer: lin1 is no dearer than it."""
    one = _staircase_evaluations("lin1")
    assert one < 1.4, one
    assert one <= _staircase_evaluations()


@pytest.mark.parametrize("far", [0.0, 0.02, gas.FAR_STOICH])
def test_static_states_reuse_the_same_numbers(far):
    """static_from_total_ht, subsonic_static_ht and mixer_h take the totals' h and phi the
    caller has: bit for bit what the functions that compute them give."""
    for Tt in np.linspace(250.0, 2000.0, 15):
        Pt = 3e5
        ht, phit = gas.h(Tt, far), gas.phi(Tt, far)
        for Ts in (0.7 * Tt, 0.9 * Tt, 0.999 * Tt):
            assert C.static_from_total_ht(Tt, Pt, far, Ts, ht, phit) == C.static_from_total(
                Tt, Pt, far, Ts
            )
        Ts, h_s = C.sonic_temperature_ht(Tt, far)
        assert (Ts, h_s) == (C.sonic_temperature(Tt, far), ht)
        for W in (1.0, 50.0, 500.0):  # subsonic, near and beyond choking for A = 0.1 m^2
            *state, h_sub = C.subsonic_static_ht(W, 0.1, Tt, Pt, far)
            assert h_sub == ht
            assert tuple(state) == C.subsonic_static(W, 0.1, Tt, Pt, far)
        a = (20.0, Tt, far, 2.6e5, 180.0, 0.08, 30.0, 0.6 * Tt, 0.0, 2.6e5, 150.0, 0.1)
        assert C.mixer_h(*a, ht, gas.h(0.6 * Tt, 0.0)) == C.mixer(*a)
