"""Scenario files, the runner, results and the P1 check against steady trims."""

import json
import warnings

import numpy as np
import pandas as pd
import pytest

import turbotrack as tt
from turbotrack.simulation import (
    ScenarioError,
    SimulationError,
    load_scenario,
    parse_scenario,
    run_scenario,
    simulate_command,
)


@pytest.fixture(scope="module")
def engine():
    return tt.EngineModel()


@pytest.fixture(scope="module")
def p1(engine):
    return run_scenario("P1", engine)


def test_packaged_scenarios_load():
    for name, dur in (("P1", 30.0), ("P2", 50.0), ("P5", 70.0)):
        sc = load_scenario(name)
        assert sc.duration_s == dur and sc.dt_s == 0.02
    p5 = load_scenario("P5")
    assert p5.health.value(0.0)[0] == -0.001 and p5.mach(44.0) == 1.0 and p5.alt(60.0) == 5000.0


def test_p1_thrust_matches_degraded_trims(engine, p1):
    assert p1.completed and p1["t"][-1] == pytest.approx(30.0)
    order = ("fan_eff", "lpt_eff", "hpc_eff", "hpt_eff")
    health = {}
    prev = None
    for i, t_ev in enumerate((5.0, 10.0, 15.0, 20.0, 25.0)):
        fn = p1["Fn"][p1.at(t_ev - 0.02)]  # settled just before the next event
        n1 = p1["N1"][p1.at(t_ev - 0.02)] / engine.design_point.N1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trim = engine.trim(0, 0, n1=1.0, a8=engine.design_point.output("A8"), health=health)
        assert n1 == pytest.approx(1.0, abs=1e-6)  # the governor holds N1c = 1
        assert fn == pytest.approx(trim.Fn, rel=1e-4)
        if prev is not None:
            assert abs(fn - prev) > 1.0  # each step moves the thrust
        prev = fn
        if i < 4:
            health[order[i]] = -0.001


def test_constant_fuel_thrust_falls_after_each_step(engine):
    d = {
        "duration_s": 6.0,
        "control": {"mode": "fuel"},
        "profiles": {"wf_kg_s": float(engine.data.u[0])},
        "health": {
            "events": [
                {"name": n, "t_s": 1.0 + i, "delta": -0.001}
                for i, n in enumerate(("fan_eff", "lpt_eff", "hpc_eff", "hpt_eff"))
            ]
        },
    }
    res = run_scenario(parse_scenario(d), engine)
    fn = [res["Fn"][res.at(t - 0.02)] for t in (1.0, 2.0, 3.0, 4.0, 6.0)]
    assert all(b < a for a, b in zip(fn, fn[1:]))


def test_results_columns_units_and_files(p1, tmp_path):
    df = p1.to_dataframe()
    assert df.index.name == "t"  # indexed by time
    for c in (
        "PLA",
        "Wf",
        "A8",
        "Wfab",
        "alt",
        "Mach",
        "fan_eff",
        "hpt_flow",
        "Fn",
        "N1",
        "N2",
        "T4",
        "fan_SM",
        "hpc_SM",
        "meas_N1",
        "meas_P3",
        "meas_T5",
        "iterations",
    ):
        assert c in df.columns
    assert df.attrs["units"]["Fn"] == "N" and df.attrs["units"]["meas_P3"] == "Pa"
    paths = p1.write(tmp_path)
    back = pd.read_parquet(paths["parquet"])
    assert np.allclose(back["Fn"], df["Fn"])
    assert "Fn [N]" in paths["csv"].read_text().splitlines()[0]
    assert json.loads(paths["summary"].read_text())["completed"] is True
    p1.plot(tmp_path / "p1.png")  # returns the figure (0.3)
    assert (tmp_path / "p1.png").stat().st_size > 10000


def _noisy(seed):
    return parse_scenario(
        {
            "duration_s": 1.0,
            "profiles": {"pla_deg": 60.0},
            "sensors": {
                "noise": "gaussian",
                "amplitude": 0.005,
                "seed": seed,
                "names": ["N1", "N2", "P3", "T5", "T3", "P21"],
            },
        }
    )


def test_same_seed_same_results_different_seed_different_noise(engine):
    a = run_scenario(_noisy(1), engine)
    b = run_scenario(_noisy(1), engine)
    c = run_scenario(_noisy(2), engine)
    assert np.array_equal(a["meas_T3"], b["meas_T3"]) and np.array_equal(a["Fn"], b["Fn"])
    assert not np.allclose(a["meas_T3"], c["meas_T3"])
    noise = a["meas_N1"] / a["N1"] - 1
    assert 0.002 < np.std(noise) < 0.008


@pytest.mark.parametrize(
    "patch, field",
    [
        ({"duraton_s": 3}, "duraton_s"),
        ({"dt_s": -1}, "dt_s"),
        ({"control": {"mode": "warp"}}, "control.mode"),
        ({"profiles": {"pla_deg": [[0, 70], [1, 200]]}}, "profiles.pla_deg[1]"),
        ({"profiles": {"mach": "fast"}}, "profiles.mach"),
        (
            {"health": {"events": [{"name": "fan_eff", "t_s": 1.0, "delta": 0.5}]}},
            "health.events[0].delta",
        ),
        (
            {"health": {"events": [{"name": "fan_eta", "t_s": 1.0, "delta": 0.01}]}},
            "health.events[0].name",
        ),
        ({"sensors": {"names": ["N1", "T99"]}}, "sensors.names[1]"),
        ({"sensors": {"noise": "pink"}}, "sensors.noise"),
    ],
)
def test_invalid_scenario_names_the_field(patch, field):
    d = {"duration_s": 1.0}
    d.update(patch)
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        parse_scenario(d)


def test_invalid_file_rejected_before_running(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("duration_s = 5.0\n[profiles]\npla_deg = [[0, 70], [1, 300]]\n")
    out = tmp_path / "out"
    assert simulate_command(f, out, progress=False) == 2
    assert not out.exists()
    with pytest.raises(ScenarioError, match="bad.toml.*profiles.pla_deg"):
        load_scenario(f)


def test_newton_failure_stops_with_when_where_why_and_keeps_results(engine, tmp_path):
    f = tmp_path / "overfuel.toml"
    f.write_text(
        'name = "overfuel"\nduration_s = 3.0\n[control]\nmode = "fuel"\n'
        "[profiles]\nwf_kg_s = [[0, 1.5], [0.5, 1.5], [1.0, 6.0]]\n"
    )
    with pytest.raises(SimulationError) as ei:
        run_scenario(f, engine)
    res = ei.value.results
    err = res.error
    assert 0.5 < err["time_s"] < 3.0 and err["why"] and "N1_rpm" in err["where"]
    assert res.n > 10 and res["t"][-1] == pytest.approx(err["time_s"])
    out = tmp_path / "out"
    assert simulate_command(f, out, progress=False) == 1
    summary = json.loads((out / "overfuel_summary.json").read_text())
    assert summary["completed"] is False and summary["error"]["time_s"] == err["time_s"]
    assert (out / "overfuel.csv").exists() and (out / "overfuel.parquet").exists()
    assert (out / "overfuel.png").exists()


def test_simulate_command_writes_everything(tmp_path):
    f = tmp_path / "short.toml"
    f.write_text('name = "short"\nduration_s = 2.0\n[profiles]\npla_deg = [[0, 50], [1, 60]]\n')
    assert simulate_command(f, tmp_path / "o", progress=False) == 0
    for ext in ("csv", "parquet", "png"):
        assert (tmp_path / "o" / f"short.{ext}").exists()
