"""Sensor faults (bias, drift, stuck, dropout) and the filters' fault screening."""

import numpy as np
import pytest

from turbotrack import EngineModel, load_engine
from turbotrack.sensors import Sensor, SensorError, SensorFault
from turbotrack.simulation.runner import SimulationError, run_scenario
from turbotrack.simulation.scenario import ScenarioError, parse_scenario
from turbotrack.study.beyond import study_b6


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


def test_fault_kinds_act_on_the_reading():
    arch = load_engine().arch
    n1 = arch.slot("N1")
    out = np.zeros(arch.n_out)
    out[n1] = 10000.0
    rng = np.random.default_rng(0)
    cases = {
        "bias": (SensorFault("N1", "bias", 1.0, 0.02), 10200.0),
        "drift": (SensorFault("N1", "drift", 1.0, 0.01), 10000.0 * (1 + 0.01 * 2.0)),
        "dropout": (SensorFault("N1", "dropout", 1.0), 0.0),
    }
    for kind, (f, expected) in cases.items():
        s = Sensor("N1", faults=(f,))
        assert s.read(out, 0.02, rng, t=0.5) == 10000.0  # before the onset
        assert s.read(out, 0.02, rng, t=3.0) == pytest.approx(expected), kind
    s = Sensor("N1", faults=(SensorFault("N1", "stuck", 1.0, duration_s=1.0),))
    s.read(out, 0.02, rng, t=1.0)
    out[n1] = 9000.0
    assert s.read(out, 0.02, rng, t=1.5) == 10000.0  # held
    assert s.read(out, 0.02, rng, t=2.5) == 9000.0  # fault over
    with pytest.raises(SensorError, match="kind"):
        SensorFault("N1", "melted", 1.0)


def test_scenario_fault_errors_name_the_field():
    base = {"name": "x", "duration_s": 2.0}
    with pytest.raises(ScenarioError, match=r"sensors.faults\[0\].kind"):
        parse_scenario({**base, "sensors": {"faults": [{"sensor": "T5", "kind": "x", "t_s": 1}]}})
    with pytest.raises(ScenarioError, match=r"sensors.faults\[0\].t_s"):
        parse_scenario({**base, "sensors": {"faults": [{"sensor": "T5", "kind": "bias"}]}})
    with pytest.raises(ScenarioError, match=r"sensors.faults\[0\].sensor"):
        parse_scenario(
            {**base, "sensors": {"faults": [{"sensor": "T3", "kind": "bias", "t_s": 1.0}]}}
        )


def _run(engine, fault, screening=True, duration=8.0):
    fl = 0.02 if screening else 0.0
    d = {
        "name": "sf",
        "duration_s": duration,
        "profiles": {"pla_deg": 70.0},
        "sensors": {"faults": [fault]},
        # the KTF armed at 2 s (at its time constant, fault_arm_s None, 10.8 s: after the end)
        "estimators": [
            {"kind": "KTF", "fault_limit": fl, "fault_arm_s": 2.0},
            {"kind": "CTF", "fault_limit": fl},
        ],
    }
    return run_scenario(parse_scenario(d), engine)


def test_bias_is_declared_and_not_followed(engine):
    fault = {"sensor": "T5", "kind": "bias", "t_s": 3.0, "value": 0.03}
    on = _run(engine, fault)
    off = _run(engine, fault, screening=False)
    for f in ("KTF", "CTF"):
        ev = on.meta["sensor_faults_declared"][f]
        assert [e["sensor"] for e in ev] == ["T5"] and 3.0 <= ev[0]["time_s"] <= 3.1
        assert on[f"{f}_failed_T5"][-1] == 1.0 and on[f"{f}_failed_P3"][-1] == 0.0
        e_on = abs(on["Fn_" + f][-1] / on["Fn"][-1] - 1)
        e_off = abs(off["Fn_" + f][-1] / off["Fn"][-1] - 1)
        assert e_on < 1e-4 < 1e-3 < e_off  # screened: ~0; followed: ~1 %


def test_dropout_is_declared_at_once_else_the_run_stops(engine):
    fault = {"sensor": "T5", "kind": "dropout", "t_s": 3.0}
    res = _run(engine, fault, duration=5.0)
    for f in ("KTF", "CTF"):
        ev = res.meta["sensor_faults_declared"][f]
        assert ev[0]["sensor"] == "T5" and ev[0]["kind"] == "gross"
        # stamped with the time of the reading it judged: the first dead one, at the onset
        assert ev[0]["time_s"] == pytest.approx(3.0, abs=1e-9)
    with pytest.raises(SimulationError, match="diverged"):
        _run(engine, fault, screening=False, duration=5.0)


def test_n1_dropout_drives_the_control_into_fan_surge(engine):
    """The baseline control uses the measured N1 (it does not screen its sensors): a dead N1
    channel doubles the fuel flow in one sample and the fan crosses its surge line; the run
    stops there and says so (in 0.1 it went on through an unseen surge, fan R-line 0.35)."""
    with pytest.raises(SimulationError, match="the fan crossed its surge line"):
        _run(engine, {"sensor": "N1", "kind": "dropout", "t_s": 3.0}, duration=5.0)


def test_no_false_alarm_with_noise_and_health_steps(engine):
    d = {
        "name": "quiet",
        "duration_s": 6.0,
        "profiles": {"pla_deg": 70.0},
        "health": {"events": [{"name": "hpt_eff", "t_s": 2.0, "delta": -0.02}]},
        "sensors": {"noise": "uniform", "amplitude": 0.005, "seed": 3},
        "estimators": [{"kind": "KTF"}, {"kind": "CTF"}],
    }
    res = run_scenario(parse_scenario(d), engine)
    assert res.meta["sensor_faults_declared"] == {"KTF": [], "CTF": []}


def test_b6_quick(engine):
    doc = study_b6(engine, quick=True, setting="ideal")
    rows = {(r["fault"], r["screening"]): r for r in doc["rows"]}
    assert rows[("bias", True)]["CTF_declared"].startswith("T5@")
    assert abs(rows[("bias", True)]["CTF_final_error_pct"]) < 0.01
    assert abs(rows[("bias", False)]["CTF_final_error_pct"]) > 0.1
    assert rows[("dropout", False)]["error"] and "diverged" in rows[("dropout", False)]["error"]


def test_a_slow_drift_does_not_widen_its_own_threshold():
    """The benchmark's P3 drift (+1 %/s from 3 s, sea level) on dev engine 1 (noise-free): the
    KTF declares it within 2 s (about 1.5 % of drift). Once armed, the innovation variance
    learns only from readings within half the bare threshold at steady conditions
    (kernels.LEARN_GATE) and it arms from the last part of its settled window
    (kernels.ARM_LEARN_FRAC); before, the drift's own readings widened its threshold as fast
    as it grew, and no filter declared it on any of 20 dev engines."""
    from turbotrack.benchmark import evaluate as E
    from turbotrack.benchmark.draw import draw_engine
    from turbotrack.benchmark.prior import load_prior
    from turbotrack.benchmark.runs import run_benchmark_case
    from turbotrack.benchmark.suites import FAULT_CASES

    pri = load_prior(None)
    case = next(c for c in FAULT_CASES if c.id == "P3_drift_sl")
    names = load_engine("reference-real").arch.health_names
    draw = draw_engine(pri, "dev", E.DEFAULT_SEED, 1, names)
    assert draw["noise_amplitude"] == 0.0
    tables = E.estimator_tables(("KTF",))
    row = run_benchmark_case(case, draw, {}, E.sensor_names("paper"), tables, prior=pri)
    assert row["status"] == "ok", row["error"]
    assert row["KTF_missed"] == 0.0 and row["KTF_false_alarms"] == 0.0
    assert 0.5 < row["KTF_latency_s"] < 2.0, row["KTF_latency_s"]
