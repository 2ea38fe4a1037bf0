"""The compiled sample loop against the Python loop: same rows, same errors, same states.

The issue's criterion is 1e-9 relative in thrust and tuners; the two loops do the same
arithmetic (the matrix products through BLAS as numpy does them), so every column is compared
(difference over the column's largest magnitude), and the measured difference is 0 on this
machine.
"""

import json

import math

import numpy as np
import pytest

from turbotrack.engine.model import EngineModel
from turbotrack.simulation.scenario import ScenarioError
from turbotrack.simulation.runner import SimulationError, run_scenario
from turbotrack.simulation.scenario import parse_scenario

TOL = 1e-9


def _both(sc, engine=None, **kw):
    out = {}
    for loop in ("python", "compiled"):
        try:
            r, err = run_scenario(sc, engine, loop=loop, **kw), None
        except SimulationError as exc:
            r, err = exc.results, str(exc)
        out[loop] = (r, err)
    (a, ea), (b, eb) = out["python"], out["compiled"]
    assert a.meta["loop"] == "python" and b.meta["loop"] == "compiled"
    return a, b, ea, eb


def _assert_same(a, b):
    assert a.n == b.n
    assert a.names == b.names
    worst = {}
    for name in a.names:
        x, y = a[name], b[name]
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        scale = max(float(np.nanmax(np.abs(x))) if np.isfinite(x).any() else 0.0, 1e-300)
        d = float(np.nanmax(np.abs(x - y))) / scale if np.isfinite(x).any() else 0.0
        worst[name] = d
    bad = {k: v for k, v in worst.items() if v > TOL}
    assert not bad, bad
    assert list(a["active"]) == list(b["active"])
    assert a.meta["sensor_faults_declared"] == b.meta["sensor_faults_declared"]
    return max(worst.values())


@pytest.mark.parametrize("name", ["P1", "P2", "P5", "B4", "turbojet_P1", "hbtf_P1"])
def test_packaged_scenarios_match_the_python_loop(name):
    """The paper's experiments, the noisy Monte Carlo base case and the other architectures
    (a single-spool turbojet with a CD nozzle, a separate-flow turbofan without A8)."""
    a, b, ea, eb = _both(name)
    assert ea is None and eb is None
    _assert_same(a, b)


def _realistic_doc(**over):
    d = {
        "name": "every-part",
        "engine": "reference-real",
        "duration_s": 9.0,
        "profiles": {"pla_deg": [[0.0, 70.0], [2.0, 70.0], [4.0, 62.0], [5.0, 62.0], [6.0, 66.0]]},
        "health": {"events": [{"name": "hpt_eff", "t_s": 1.0, "delta": -0.01}]},
        "sensors": {
            "noise": "gaussian",
            "amplitude": 0.002,
            "seed": 11,
            # 1.5 s after a throttle step the screening's transient allowances (sensor lag, heat
            # soak) put P3's threshold between 4 and 8 %: a gross bias, declared at once
            "faults": [{"sensor": "P3", "kind": "bias", "t_s": 7.5, "value": 0.08}],
        },
        "estimators": [
            {"kind": "KTF"},
            {"kind": "KTF", "name": "KTFd", "mode": "direct", "design": "discrete"},
            {"kind": "CTF"},
            {"kind": "CTF", "name": "CTFm", "state": "model"},
            {"kind": "EKF", "relin_s": 0.0},
        ],
    }
    d.update(over)
    return d


def test_every_compiled_part_matches_on_the_real_engine():
    """reference-real (heat soak, actuator and sensor dynamics, scatter), noise, a health step,
    PLA transients, a sensor bias the screening declares, every estimator kind and mode."""
    a, b, ea, eb = _both(parse_scenario(_realistic_doc()))
    assert ea == eb
    _assert_same(a, b)
    assert any(a.meta["sensor_faults_declared"].values())


def test_every_packaged_estimator_is_bit_identical_in_both_loops():
    """Every packaged estimator kind and mode: the compiled loop and the driver loop call the
    same compiled steps on the same arrays, so every row is equal to the last bit (not within
    a tolerance), the declared sensor faults too."""
    d = _realistic_doc(duration_s=3.0, profiles={"pla_deg": [[0.0, 70.0], [1.0, 66.0]]})
    d["sensors"]["faults"][0]["t_s"] = 2.0
    d["estimators"].append({"kind": "EKF", "name": "EKFr", "relin_s": 1.0})
    a, b, ea, eb = _both(parse_scenario(d))
    assert ea is None and eb is None
    assert a.n == b.n == 151 and a.names == b.names
    for name in a.names:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert list(a["active"]) == list(b["active"])
    assert a.meta["sensor_faults_declared"] == b.meta["sensor_faults_declared"]
    kinds = {e["kind"] for e in a.meta["estimators"]}
    assert kinds == {"KTF", "CTF", "EKF"}


def test_thrust_mode_and_open_loop_match():
    thrust = _realistic_doc(
        duration_s=6.0,
        control={"mode": "thrust", "thrust_signal": "CTF"},
        estimators=[{"kind": "CTF"}],
    )
    thrust.pop("engine")  # the reference engine
    thrust["sensors"].pop("faults")
    a, b, ea, eb = _both(parse_scenario(thrust))
    assert ea is None and eb is None
    _assert_same(a, b)
    fuel = {
        "name": "open",
        "duration_s": 3.0,
        "control": {"mode": "fuel"},
        "profiles": {"wf_kg_s": [[0.0, 1.0], [1.0, 1.0], [1.5, 0.8]]},
        "sensors": {"noise": "uniform", "amplitude": 0.004, "seed": 2},
        "estimators": [{"kind": "KTF"}],
    }
    a, b, ea, eb = _both(parse_scenario(fuel))
    assert ea is None and eb is None
    _assert_same(a, b)


def test_errors_are_those_of_the_python_loop():
    """A dropout with the screening off diverges the filters; a dead N1 channel drives the
    control into fan surge: same message, same rows kept."""
    engine = EngineModel()
    base = {
        "name": "err",
        "duration_s": 5.0,
        "profiles": {"pla_deg": 70.0},
        "estimators": [{"kind": "KTF", "fault_limit": 0.0}, {"kind": "CTF", "fault_limit": 0.0}],
    }
    for fault, match, ests in (
        ({"sensor": "T5", "kind": "dropout", "t_s": 3.0}, "diverged", base["estimators"]),
        ({"sensor": "N1", "kind": "dropout", "t_s": 3.0}, "surge line", []),
    ):
        d = dict(base, sensors={"faults": [fault]}, estimators=ests)
        a, b, ea, eb = _both(parse_scenario(d), engine)
        assert ea is not None and match in ea
        assert ea == eb
        assert a.error == b.error
        _assert_same(a, b)


def test_runs_without_a_compiled_step_take_the_python_loop(monkeypatch):
    import sys
    from pathlib import Path

    from turbotrack import plugins

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "examples"))
    monkeypatch.setattr(plugins, "_allowed", set())
    monkeypatch.setenv(plugins.ENV, "")
    plugins.allow("my_filters")
    monkeypatch.delitem(sys.modules, "my_filters", raising=False)  # restored after the test
    d = {
        "name": "plugin",
        "duration_s": 0.2,
        "profiles": {"pla_deg": 70.0},
        "estimators": [{"kind": "my_filters:IntegralTracker"}],  # a Python _update
    }
    sc = parse_scenario(d)
    r = run_scenario(sc)
    assert r.meta["loop"] == "python" and "no compiled step" in r.meta["loop_python_reason"]
    with pytest.raises(ScenarioError, match="loop = 'compiled' is not possible"):
        run_scenario(sc, loop="compiled")
    with pytest.raises(ScenarioError, match="loop = 'fast' is not one of"):
        run_scenario(sc, loop="fast")


def test_blocks_carry_the_state(monkeypatch):
    """Cut into blocks of 7 samples, the run gives the same rows (every state is in the
    kernel's arrays between calls)."""
    from turbotrack.simulation import compiled

    d = _realistic_doc(duration_s=2.0, profiles={"pla_deg": [[0.0, 70.0], [1.0, 66.0]]})
    d["sensors"].pop("faults")
    sc = parse_scenario(d)
    whole = run_scenario(sc, loop="compiled")
    monkeypatch.setattr(compiled, "BLOCK", 7)
    cut = run_scenario(sc, loop="compiled")
    assert whole.n == cut.n
    for name in whole.names:
        assert np.array_equal(whole[name], cut[name], equal_nan=True), name


def test_bad_estimator_loop_keys():
    base = {"name": "k", "duration_s": 1.0}
    for est, match in (
        ({"kind": "CTF", "state": "speeds"}, r"estimators\[0\]\.state"),
        ({"kind": "KTF", "state": "model"}, "is a CTF and CTF-opt setting"),
        ({"kind": "EKF", "relin_s": -1.0}, r"estimators\[0\]\.relin_s = -1.0 is outside"),
        ({"kind": "CTF", "relin_s": 0.0}, "is an EKF setting"),
    ):
        with pytest.raises(ScenarioError, match=match):
            parse_scenario(dict(base, estimators=[est]))


def test_ekf_gain_redesigns_between_blocks():
    """An EKF that redesigns its gain every 0.5 s (a trim and a linearization, in Python between
    kernel blocks) gives the Python loop's rows."""
    d = _realistic_doc(
        engine=None,
        duration_s=2.5,
        profiles={"pla_deg": [[0.0, 70.0], [1.0, 66.0]]},
        estimators=[{"kind": "EKF", "relin_s": 0.5}, {"kind": "CTF"}],
    )
    d.pop("engine")
    d["sensors"].pop("faults")
    a, b, ea, eb = _both(parse_scenario(d))
    assert ea is None and eb is None
    _assert_same(a, b)


@pytest.mark.parametrize("name", ["P2", "P5"])
def test_compiled_loop_equals_release_0_1(name, monkeypatch):
    """The issue's criterion: the compiled loop with Heun's step (the reference integrator, kept
    by name) against release 0.1's Python loop (golden data taken from 994afb6 by
    tests/data/golden/make_golden.py; P1's is in test_architectures): thrust and estimated
    thrust (and speeds where 0.1 has them) within the budget-derived bounds of
    tests/golden_compare.py (compare_heun_01: 0.3's gas-property first guesses move Heun's
    runs by about 1e-8, identity with 0.1 is not the criterion)."""
    import pandas as pd

    import golden_compare
    from turbotrack.engine import tstep

    monkeypatch.setattr(tstep, "DEFAULT_METHOD", "heun")
    old = pd.read_parquet(golden_compare.GOLDEN / f"reference_{name}.parquet")
    assert old.attrs["commit"] == golden_compare.GOLDEN_COMMIT
    new = run_scenario(name, loop="compiled")
    assert new.meta["loop"] == "compiled" and new.n == len(old)
    # P5: up to its first PLA step (t = 5 s). From there 0.3's fault screening (issue 21:
    # thresholds from the innovation variance, a sensor-lag allowance of 2 s within which a
    # reading beyond its bare threshold is held out of the update) holds readings that 0.1's
    # did not, even here, where the real engine is the model: the filters then differ from
    # release 0.1 by design. Without the allowance (tried: it is not needed for the sensors
    # here) the screening declares P3 and T5 failed in P5's PLA steps: it covers the filters'
    # own transient errors too.
    t_held = {"P2": math.inf, "P5": 5.0}[name]
    k = int(np.searchsorted(old["t"].to_numpy(float), t_held + 1e-9))
    bad = golden_compare.compare_heun_01({c: new[c][:k] for c in new.names}, old.iloc[:k])
    assert not bad, bad


@pytest.mark.parametrize("name", ["P2", "P5"])
def test_compiled_loop_equals_release_0_3(name, monkeypatch):
    """The compiled loop with the default step (lintrap) against release 0.3's Python loop
    (tests/data/golden/0.3), the whole run: every column to 1e-9 on the golden data's platform
    (measured: equal), the budget-derived bounds of tests/golden_compare.py elsewhere; and on any
    platform within those bounds of release 0.1's (Heun's) thrust up to P5's first PLA step (the
    screening differs from 0.1's by design after it: see above) and of a Heun run of today over
    the whole run (P5: Fn 1.22e-4 and estimated thrust 1.25e-4 measured, bounds 2e-4 and
    2.2e-4)."""
    import pandas as pd

    import golden_compare
    from turbotrack.engine import tstep

    assert tstep.DEFAULT_METHOD == "lintrap"
    old = pd.read_parquet(golden_compare.GOLDEN_03 / f"reference_{name}.parquet")
    assert old.attrs["commit"] == golden_compare.GOLDEN_03_COMMIT
    new = run_scenario(name, loop="compiled")
    assert new.meta["loop"] == "compiled" and new.n == len(old)
    _, bad = golden_compare.compare_03({c: new[c] for c in new.names}, old)
    assert not bad, bad
    old01 = pd.read_parquet(golden_compare.GOLDEN / f"reference_{name}.parquet")
    k = int(np.searchsorted(old01["t"].to_numpy(float), {"P2": math.inf, "P5": 5.0}[name] + 1e-9))
    assert not golden_compare.compare_budget({c: new[c][:k] for c in new.names}, old01.iloc[:k])
    monkeypatch.setattr(tstep, "DEFAULT_METHOD", "heun")
    heun = run_scenario(name, loop="compiled")
    bad = golden_compare.compare_budget({c: heun[c] for c in heun.names}, old)
    assert not bad, bad


def test_golden_criteria_can_fail():
    """The comparison of tests/golden_compare.py catches a change a model change would make (a
    1e-6 relative thrust offset) on either platform, and a last-bit one on the same platform."""
    import pandas as pd

    import golden_compare

    old = pd.read_parquet(golden_compare.GOLDEN / "reference_P2.parquet")
    same = golden_compare.same_platform(old.attrs["platform"])
    new = {c: old[c].to_numpy(float).copy() for c in old.columns}
    assert golden_compare.compare(new, old) == (same, [])
    new["Fn_CTF"] *= 1.0 + 1e-6
    assert [b[0] for b in golden_compare.compare(new, old)[1]] == ["Fn_CTF"]
    new["Fn_CTF"] = old["Fn_CTF"].to_numpy(float)
    new["CTF_hpc_eff"] = new["CTF_hpc_eff"] + 1e-3 * np.abs(new["CTF_hpc_eff"]).max()
    new["Fn"] = new["Fn"] * (1.0 + 1e-8)
    assert {b[0] for b in golden_compare.compare(new, old)[1]} == {"CTF_hpc_eff", "Fn"}
    # 2e-9 everywhere: too much for the real engine's columns on any platform, within the
    # filters' cross-platform bounds
    new = {c: old[c].to_numpy(float) * (1.0 + 2e-9) for c in old.columns}
    other = old.copy()
    other.attrs = dict(old.attrs, platform=json.dumps({"cpu": "another"}))
    engine_cols = {"t", "Fn"}  # Fn_demand is not finite in P2 (speed control)
    assert {b[0] for b in golden_compare.compare(new, other)[1]} == engine_cols
    if same:
        assert len(golden_compare.compare(new, old)[1]) > len(engine_cols)
    # the budget-derived bounds (release 0.3's data elsewhere than on its platform): 1.5e-4
    # passes (inside 2 x 1e-4), 2.5e-4 of the engine's thrust and 2.5e-4 of an estimate do not
    base = {c: old[c].to_numpy(float) for c in old.columns}
    assert golden_compare.compare_budget(base, old) == []
    new = dict(base, Fn=base["Fn"] * (1.0 + 1.5e-4))
    assert golden_compare.compare_budget(new, old) == []
    new = dict(base, Fn=base["Fn"] * (1.0 + 2.5e-4), Fn_KTF=base["Fn_KTF"] * (1.0 - 2.5e-4))
    assert [b[0] for b in golden_compare.compare_budget(new, old)] == ["Fn", "Fn_KTF"]
    new = dict(base, Fn=base["Fn"] * (1.0 + 1e-8))
    assert [b[0] for b in golden_compare.compare_03(new, other)[1]] == []
    if same:
        assert [b[0] for b in golden_compare.compare_03(new, old)[1]] == ["Fn"]
