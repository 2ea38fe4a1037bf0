"""Issue 21 item 4: with the paper's four sensors (N1, N2, P3, T5) a health step moves only P3
within a sample; the screening recognises the engine move a few samples later from the other
readings' response (kernels.CONFIRM_S) and does not declare P3, while a P3 fault (no other
reading moving) is still declared."""

from __future__ import annotations

import math

import numpy as np
import pytest

from turbotrack.estimation import kernels as K
from turbotrack.estimation import layout as L
from screening_setup import armed, feed


def _declared(est, S, dt, events, ys, ym):
    """The declared (reading time, sensor name) pairs (re-admissions left out)."""
    names = list(est.sensor_names)
    got = feed(est, S, dt, events, ys, ym)
    return [(t, names[j]) for t, j, gross in got if gross != L.EVENT_READMITTED]


YM = np.array([9000.0, 14000.0, 2.0e6, 900.0])  # N1, N2, P3, T5


def _health_step(n, dt):
    """The readings after a health step as dev's noise-free engines at 8 km read them (traced:
    P3 -0.38 % in the first sample, -0.52 % and -0.57 % in the next; T5 +0.023 % a sample and
    N1 -0.005 %, N2 -0.001 %, slowing as they settle; the model steady, the filter not yet
    following)."""
    p3 = [-0.0038, -0.0052, -0.0057]
    out = []
    for j in range(n):
        s = (j + 1) * dt
        g = 1.0 - math.exp(-s / 0.4)
        f = np.array([-0.0008 * g, -0.00016 * g, p3[min(j, 2)], 0.0046 * g])
        out.append(YM * (1.0 + f))
    return out


@pytest.mark.parametrize("kind", ["CTF", "KTF"])
def test_a_paper_sensor_health_step_is_not_declared(kind):
    """P3 alone beyond its 0.5 % floor from the second sample after the step: before the
    one-reading move it was declared after fault_persist_s (0.06 s); now T5 and N1 move away
    from their readings before the jump within CONFIRM_S, the move is confirmed and the
    SHARE_S window opens: nothing declared, P3 back in the update."""
    est, S, dt, events = armed(kind)
    steady = [YM.copy() for _ in range(10)]
    after = _health_step(int(round((K.SHARE_S + 0.5) / dt)), dt)
    t_jump = 2.0 + 10 * dt + dt  # the reading time of the first jumped sample
    got = _declared(est, S, dt, events, steady + after[:3], YM)
    assert got == []
    sig, m = int(est.table[0, L.ES_SIG]), len(YM)
    # confirmed in the third sample after the jump (T5 beyond 0.02 % in two samples running)
    assert est.state[sig + 10 * m] == pytest.approx(t_jump + 2 * dt + K.SHARE_S)
    got = _declared(est, S, dt, events, after[3:], YM)
    assert got == []


@pytest.mark.parametrize("noise", [0.0, 0.0002])
def test_a_p3_bias_alone_is_still_declared(noise):
    """P3 jumps -0.8 % and stays there, N1, N2, T5 unmoved (to their noise, 0.02 % here after
    2 s of learning its sample-to-sample variance): no other reading responds, so the pending
    move lapses after CONFIRM_S and P3 is declared failed then (its count ran meanwhile)."""
    est, S, dt, events = armed()
    rng = np.random.default_rng(3)
    n0, n1 = int(round(2.0 / dt)), int(round(1.0 / dt))
    ys = [YM * (1.0 + noise * rng.standard_normal(4)) for _ in range(n0 + n1)]
    for y in ys[n0:]:
        y[2] *= 1.0 - 0.008
    got = _declared(est, S, dt, events, ys, YM)
    t_jump = 2.0 + n0 * dt + dt
    assert len(got) == 1 and got[0][1] == "P3", got
    assert t_jump + K.CONFIRM_S - 1e-9 <= got[0][0] <= t_jump + K.CONFIRM_S + dt + 1e-9, got


def test_a_paper_sensor_health_step_of_a_dev_engine():
    """Dev engine 9 (noise-free), 8 km hold, paper sensors, informed onboard models: the KTF-opt
    and CTF-opt declared P3 failed at 3.08-3.10 s after the 3 s health step."""
    from turbotrack import load_engine
    from turbotrack.benchmark import evaluate as E
    from turbotrack.benchmark.draw import draw_engine
    from turbotrack.benchmark.prior import load_prior
    from turbotrack.benchmark.runs import run_benchmark_case
    from turbotrack.benchmark.suites import suite_cases

    pri = load_prior(None)
    case = next(c for c in suite_cases("fleet") if c.id == "cruise_8km")
    names = load_engine("reference-real").arch.health_names
    draw = draw_engine(pri, "dev", E.DEFAULT_SEED, 9, names)
    assert draw["noise_amplitude"] == 0.0
    tables = E.estimator_tables(("KTF-opt", "CTF-opt"))
    row = run_benchmark_case(case, draw, {}, E.sensor_names("paper"), tables, prior=pri)
    assert row["status"] == "ok", row["error"]
    assert row["KTF-opt_false_alarms"] == 0.0 and row["CTF-opt_false_alarms"] == 0.0
