"""Issue 21 item 4: the screening tells an engine move (several readings jump in one sample, as
after a health step) from a sensor fault (one reading) and counts no fault while the filter
follows the engine (kernels.SHARE_S)."""

from __future__ import annotations

import numpy as np
import pytest

from turbotrack import load_engine
from turbotrack.estimation import kernels as K
from turbotrack.estimation import layout as L
from screening_setup import armed, feed


def _armed_ctf():
    """A CTF on the paper's sensors, armed at 3 s (screening_setup.armed), with its count of
    sensors."""
    est, S, dt, events = armed("CTF", t=3.0)
    return est, S, len(est.sensor_names), dt, events


def _feed(est, S, dt, events, ys, ym):
    """The recorded (time, sensor index) pairs, the time to 0.01 s."""
    return [(round(t, 2), j) for t, j, _ in feed(est, S, dt, events, ys, ym)]


@pytest.mark.parametrize("together", [False, True])
def test_a_jump_of_several_readings_is_the_engine_not_a_sensor(together):
    """P3 jumps 0.8 % (beyond its 0.5 % floor) at 3.22 s and stays there. Alone: declared
    when its pending move lapses (CONFIRM_S, 0.1 s: no other reading responded; before the
    one-reading move, after the persistence, 3 samples, 0.04 s). With T5 and N2 jumping 0.2 % in the same sample
    (what the benchmark's health step does on a noise-free engine with the production sensors,
    P3 moving first and most): the engine moved; for SHARE_S P3 is not counted and every
    reading teaches the variances, so the new misfit is inside P3's threshold when the window
    ends (a fault that begins with an engine move is taken for the filter's misfit)."""
    est, S, m, dt, events = _armed_ctf()
    names = list(est.sensor_names)
    p3, t5, n2 = names.index("P3"), names.index("T5"), names.index("N2")
    ym = np.array([1000.0 + 100 * r for r in range(m)])
    steady = [ym.copy() for _ in range(10)]
    jump = ym.copy()
    jump[p3] *= 1.008
    if together:
        jump[t5] *= 1.002
        jump[n2] *= 1.002
    after = [jump.copy() for _ in range(int(round((K.SHARE_S + 0.5) / dt)))]
    got = _feed(est, S, dt, events, steady + after, ym)
    t_jump = 3.0 + 10 * dt + dt  # the reading's time of the first jumped sample
    if together:
        assert got == []
        sig = int(est.table[0, L.ES_SIG])
        # the window, from the next sample (the model stayed steady: not a throttle step)
        assert est.state[sig + 10 * m] == pytest.approx(t_jump + dt + K.SHARE_S)
    else:
        assert len(got) == 1 and got[0][1] == p3, got
        # a pending one-reading move (kernels.CONFIRM_S): no other reading responds
        assert got[0][0] == pytest.approx(t_jump + K.CONFIRM_S, abs=1e-9), got


def test_no_false_alarm_after_the_health_step_of_a_noise_free_fleet_engine():
    """Dev engine 9 (noise-free), 11 km hold, production sensors: the health step at 3 s moves
    P3 by 0.4 % in its first sample (T3, T25 by 0.14-0.19 %) while the filters take seconds to
    follow; the KTF and the EKF declared P3 failed at 3.08-3.10 s before SHARE_S."""
    from turbotrack.benchmark import evaluate as E
    from turbotrack.benchmark.draw import draw_engine
    from turbotrack.benchmark.prior import load_prior
    from turbotrack.benchmark.runs import run_benchmark_case
    from turbotrack.benchmark.suites import suite_cases

    pri = load_prior(None)
    case = next(c for c in suite_cases("fleet") if c.id == "cruise_11km")
    names = load_engine("reference-real").arch.health_names
    draw = draw_engine(pri, "dev", E.DEFAULT_SEED, 9, names)
    assert draw["noise_amplitude"] == 0.0
    sensors = E.sensor_names("production")
    tables = tuple(dict(t, sensors="production") for t in E.estimator_tables(("KTF", "EKF")))
    row = run_benchmark_case(case, draw, {}, sensors, tables, prior=pri)
    assert row["status"] == "ok", row["error"]
    assert row["KTF_false_alarms"] == 0.0 and row["EKF_false_alarms"] == 0.0


def test_a_throttle_step_is_no_engine_move():
    """In a throttle step's first sample the readings move before the model (P3, T5, N2 jump
    together, the model unmoved); in the next the model follows them: no engine move, no
    window (a move must find the model steady in the sample after the jump too)."""
    est, S, m, dt, events = _armed_ctf()
    names = list(est.sensor_names)
    ym = np.array([1000.0 + 100 * r for r in range(m)])
    y = ym.copy()
    for n, f in (("P3", 1.008), ("T5", 1.002), ("N2", 1.002)):
        y[names.index(n)] *= f
    for _ in range(10):
        K.screen(S, 0, ym.copy(), ym, *events)
        est.t = est.t + dt
    K.screen(S, 0, y, ym, *events)  # the readings first
    est.t = est.t + dt
    K.screen(S, 0, y, y.copy(), *events)  # the model follows
    sig = int(est.table[0, L.ES_SIG])
    assert est.state[sig + 10 * m] == 0.0 and events[1][0] == 0.0
