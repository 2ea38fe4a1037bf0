"""Transient engine: equilibrium, settling on trim, step independence, failure diagnostics."""

import numpy as np
import pytest

import turbotrack as tt
from turbotrack.engine.transient import TransientEngine, TransientError


@pytest.fixture(scope="module")
def engine():
    return tt.EngineModel()


def test_trimmed_point_stays_put_60s(engine):
    # reference: a trim is an equilibrium of the rotor dynamics (zero net shaft torque)
    p = engine.trim(0.0, 0.0, n1=0.9)
    sim = TransientEngine(engine, p)
    for _ in range(3000):  # 60 s at 0.02 s
        sim.advance()
    assert sim.t == pytest.approx(60.0)
    assert abs(sim.N1 / p.N1 - 1) < 1e-6
    assert abs(sim.N2 / p.N2 - 1) < 1e-6
    assert abs(sim.output("FN") / p.Fn - 1) < 1e-6


def test_off_trim_start_settles_on_trim_of_same_inputs(engine):
    # start off the design speeds (from 85 % N1 the abrupt step to the design fuel flow drives
    # the HPC across its surge line, R-line 0.982: a TransientSurgeError since 0.2)
    p = engine.trim(0.0, 0.0, n1=0.9)
    sim = TransientEngine(engine, p)
    dp = engine.design_point
    sim.set_inputs(wf=dp.output("Wf"), a8=dp.output("A8"))
    for _ in range(500):  # 10 s
        sim.advance()
    assert abs(sim.N1 / dp.N1 - 1) < 1e-6
    assert abs(sim.N2 / dp.N2 - 1) < 1e-6
    assert abs(sim.output("FN") / dp.Fn - 1) < 1e-6


def test_flight_condition_and_health_change_between_steps(engine):
    p = engine.design_point
    sim = TransientEngine(engine, p)
    sim.set_flight_condition(2000.0, 0.5)
    sim.set_health({"fan_eff": -0.01})
    for _ in range(750):
        sim.advance()
    q = engine.trim(2000.0, 0.5, wf=p.output("Wf"), a8=p.output("A8"), health={"fan_eff": -0.01})
    assert abs(sim.N1 / q.N1 - 1) < 1e-6
    assert abs(sim.output("FN") / q.Fn - 1) < 1e-6


def test_substeps_change_open_loop_response_little(engine):
    p = engine.trim(0.0, 0.0, n1=0.9)
    traces = []
    for sub in (1, 2):
        sim = TransientEngine(engine, p, substeps=sub)
        sim.set_inputs(wf=engine.design_point.output("Wf"))
        n = []
        for _ in range(100):
            sim.advance()
            n.append(sim.N1)
        traces.append(np.array(n))
    assert np.max(np.abs(traces[0] / traces[1] - 1)) < 2e-3


def test_failed_solve_says_when_where_why_and_keeps_state(engine):
    sim = TransientEngine(engine, engine.design_point)
    wf0 = engine.design_point.output("Wf")
    with pytest.raises(TransientError) as ei:
        for k in range(500):  # fuel ramped up until the cycle leaves its maps
            sim.set_inputs(wf=wf0 * (1.0 + 0.05 * k))
            sim.advance()
    err = ei.value
    assert isinstance(err, tt.MatchingError)
    assert err.time == pytest.approx(sim.t)
    assert err.time > 0
    assert set(err.where) >= {"alt_m", "mach", "N1_rpm", "N2_rpm", "Wf_kg_s"}
    assert err.why and err.why in str(err)
    assert "t = " in str(err) and "rpm" in str(err)
    assert np.isfinite(sim.N).all() and sim.N1 == err.where["N1_rpm"]


def test_bad_inputs_rejected(engine):
    sim = TransientEngine(engine)
    with pytest.raises(tt.EnvelopeError, match="wf"):
        sim.set_inputs(wf=float("nan"))
    with pytest.raises(tt.EnvelopeError, match="mach"):
        sim.set_flight_condition(0.0, 5.0)
