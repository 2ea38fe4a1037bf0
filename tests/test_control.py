"""Baseline control and thrust loop on the reference engine (closed-loop scenarios)."""

import warnings

import numpy as np
import pytest

import turbotrack as tt
from turbotrack.control import SpeedController, a8_schedule, ab_fraction, pla_to_n1c
from turbotrack.simulation import parse_scenario, run_scenario


@pytest.fixture(scope="module")
def engine():
    return tt.EngineModel()


@pytest.fixture(scope="module")
def ctrl(engine):
    return SpeedController(engine)


def _pla_step(engine, pla0, pla1, duration=8.0, substeps=1, mode="speed"):
    sc = parse_scenario(
        {
            "duration_s": duration,
            "substeps": substeps,
            "control": {"mode": mode},
            "profiles": {"pla_deg": [[0.0, pla0], [1.0, pla0], [1.0, pla1]]},
        }
    )
    return run_scenario(sc, engine)


def _settling(res, t_event, name="N1", band=0.02):
    t, y = res["t"], res[name]
    y0, y1 = y[res.at(t_event - 0.02)], y[-1]
    out = np.abs(y - y1) > band * abs(y1 - y0)
    idx = np.nonzero(out & (t > t_event))[0]
    return (t[idx[-1]] + 0.02 - t_event) if idx.size else 0.0


def test_schedules():
    assert pla_to_n1c(20) == pytest.approx(0.6)
    assert pla_to_n1c(45) == pytest.approx(0.8)
    assert pla_to_n1c(70) == pytest.approx(1.0)
    assert pla_to_n1c(100) == pytest.approx(1.0)
    assert a8_schedule(70, 0.2) == pytest.approx(0.2)
    assert a8_schedule(20, 0.2) == pytest.approx(0.216)
    assert ab_fraction(70) == 0.0 and ab_fraction(115) == 1.0


@pytest.mark.parametrize("pla0, pla1", [(40.0, 70.0), (70.0, 40.0)])
def test_pla_steps_settle_within_limits(engine, ctrl, pla0, pla1):
    res = _pla_step(engine, pla0, pla1, duration=12.0)
    ts = _settling(res, 1.0)
    assert 0.3 < ts < 6.5  # a plausible few seconds
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trim = engine.trim(0, 0, n1=pla_to_n1c(pla1), a8=a8_schedule(pla1, ctrl.A8d))
    assert res["N1"][-1] == pytest.approx(trim.N1, rel=1e-3)  # within the settling tail
    assert np.all(res["N2"] <= ctrl.n2_max * (1 + 1e-6))
    assert np.all(res["T5"] <= ctrl.t5_max * (1 + 1e-6))
    assert np.all(res["fan_SM"] > 0.05) and np.all(res["hpc_SM"] > 0.05)
    assert np.all(res["iterations"] < 30)


def test_idle_to_max_dry_within_5s(engine):
    res = _pla_step(engine, 20.0, 70.0, duration=7.0)
    t, n1 = res["t"], res["N1"]
    n0, n1f = n1[0], n1[-1]
    i95 = np.argmax(n1 - n0 >= 0.95 * (n1f - n0))
    assert t[i95] - 1.0 <= 5.0
    assert np.all(res["fan_SM"] > 0) and np.all(res["hpc_SM"] > 0)


def test_halving_step_changes_pla_response_below_0p2_percent(engine):
    a = _pla_step(engine, 40.0, 70.0, duration=5.0, substeps=1)
    b = _pla_step(engine, 40.0, 70.0, duration=5.0, substeps=2)
    assert np.max(np.abs(a["N1"] / b["N1"] - 1)) < 2e-3


def test_thrust_loop_holds_demand_after_degradation(engine):
    sc = parse_scenario(
        {
            "duration_s": 6.0,
            "control": {"mode": "thrust"},
            "profiles": {"pla_deg": 60.0},
            "health": {"events": [{"name": "hpt_eff", "t_s": 1.0, "delta": -0.01}]},
        }
    )
    res = run_scenario(sc, engine)
    dem = res["Fn_demand"]
    assert np.all(np.isfinite(dem))
    assert res["Fn"][0] == pytest.approx(dem[0], rel=1e-6)
    assert res["Fn"][-1] == pytest.approx(dem[-1], rel=1e-4)


def test_realistic_law_caps_physical_n1_and_t5():
    """law = 'realistic': at H 5 km, Ma 1 (T2 about 307 K) the corrected-speed demand is capped
    by physical N1 <= 100 % (N1c <= sqrt(288.15 / T2) = 0.969) and T5 by its design value; the
    active limiter is in the results. The paper's law holds N1c = 1 there."""
    import math

    import numpy as np
    import pytest

    from turbotrack import EngineModel
    from turbotrack.simulation import parse_scenario, run_scenario
    from turbotrack.simulation.scenario import ScenarioError

    e = EngineModel()
    d = {
        "name": "law",
        "duration_s": 4.0,
        "profiles": {"pla_deg": 70.0, "alt_m": 5000.0, "mach": 1.0},
    }
    paper = run_scenario(parse_scenario(d), e)
    real = run_scenario(parse_scenario({**d, "control": {"law": "realistic"}}), e)
    assert paper["N1c"][-1] == pytest.approx(1.0, abs=2e-3)
    t2 = 288.15 * (real["N1"][-1] / (e.design_point.N1 * real["N1c"][-1])) ** 2
    assert 300.0 < t2 < 312.0
    assert real["N1c"][-1] <= math.sqrt(288.15 / t2) + 1e-3
    assert real["N1"][-1] <= 1.0 * e.design_point.N1 * (1 + 1e-3)
    assert real["T5"][-1] <= e.design_point.T5 * (1 + 2e-3)
    assert set(np.unique(real["active"][-50:].astype(str))) & {"N1 limit", "T5 limit"}
    with pytest.raises(ScenarioError, match="control.law"):
        parse_scenario({**d, "control": {"law": "fast"}})
    with pytest.raises(ScenarioError, match="mode 'fuel' has no control law"):
        parse_scenario(
            {**d, "control": {"mode": "fuel", "law": "realistic"}, "profiles": {"wf_kg_s": 1.0}}
        )
