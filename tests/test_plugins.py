"""Plug-in estimators: a user's TrackingFilter subclass named in a scenario by import path, or
passed to run_scenario as an object, runs next to the KTF and appears in the results."""

import sys
from pathlib import Path

import numpy as np
import pytest

from turbotrack.simulation.scenario import ScenarioError, parse_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture()
def on_path(monkeypatch):
    from turbotrack import plugins

    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.setattr(plugins, "_allowed", set())
    monkeypatch.setenv(plugins.ENV, "")
    plugins.allow("my_filters", "no_such_module")  # a plug-in is allowed by its user
    yield
    sys.modules.pop("my_filters", None)


def _scenario(extra=""):
    return {
        "name": "plug",
        "duration_s": 12.0,
        "health": {"events": [{"name": "hpc_eff", "t_s": 1.0, "delta": -0.002}]},
        "estimators": [
            {"kind": "KTF"},
            {"kind": "my_filters:IntegralTracker", "name": "mine", "gain": 3.0},
        ],
    }


def test_a_plugin_named_in_a_scenario_runs_next_to_the_ktf(on_path, tmp_path):
    from turbotrack.simulation.runner import run_scenario

    sc = parse_scenario(_scenario())
    assert sc.estimators[1].settings()["gain"] == 3.0
    res = run_scenario(sc)
    fn, mine, ktf = res["Fn"], res["Fn_mine"], res["Fn_KTF"]
    assert np.isfinite(mine).all()
    # after the -0.2 % HPC step (speed control: the thrust changes by ~64 N) the tracker follows
    step = fn[-1] - fn[0]
    assert abs(mine[-1] - fn[-1]) < 0.2 * abs(step)
    assert res["mine_hpc_eff"][-1] < -0.0005
    assert abs(ktf[-1] - fn[-1]) < abs(step)
    paths = res.write(tmp_path, "plug")
    import json

    summary = json.loads(Path(paths["summary"]).read_text())
    assert "mine" in json.dumps(summary)


def test_a_plugin_object_passed_to_run_scenario(on_path):
    from my_filters import IntegralTracker
    from turbotrack import EngineModel
    from turbotrack.simulation.runner import run_scenario

    e = EngineModel()
    sc = parse_scenario({"name": "obj", "duration_s": 2.0, "estimators": [{"kind": "CTF"}]})
    res = run_scenario(sc, e, estimators=[IntegralTracker(e, name="obj_filter", gain=1.0)])
    assert "Fn_obj_filter" in res.signals and "Fn_CTF" in res.signals
    with pytest.raises(ScenarioError, match="already used"):
        run_scenario(sc, e, estimators=[IntegralTracker(e, name="CTF")])
    with pytest.raises(ScenarioError, match="dt = 0.01"):
        run_scenario(sc, e, estimators=[IntegralTracker(e, name="x", dt=0.01)])


def test_bad_plugins_are_clear_errors(on_path):
    from turbotrack.estimation import EstimatorError, make_estimator

    d = _scenario()
    d["estimators"][1]["kind"] = "no_such_module:Filter"
    with pytest.raises(ScenarioError, match="cannot import 'no_such_module'"):
        parse_scenario(d)
    d["estimators"][1]["kind"] = "my_filters:Nope"
    with pytest.raises(ScenarioError, match="has no 'Nope'"):
        parse_scenario(d)
    d["estimators"][1]["kind"] = "my_filters:np"
    with pytest.raises(ScenarioError, match="not a subclass of"):
        parse_scenario(d)
    from turbotrack import EngineModel

    with pytest.raises(EstimatorError, match="unexpected keyword argument 'gian'"):
        make_estimator("my_filters:IntegralTracker", EngineModel(), gian=1.0)
