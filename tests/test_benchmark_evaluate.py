"""``turbotrack evaluate``: the quick evaluation of the packaged estimators, a plug-in from
examples/ scored by one command, and a resumed evaluation equal to an uninterrupted one."""

import json
import os
import time
from pathlib import Path

import pandas as pd
import pytest

from turbotrack.benchmark import evaluate as E
from turbotrack.benchmark.leaderboard import SHAPE_KEYS as SHAPE
from turbotrack.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_quick_evaluation_of_the_packaged_estimators(tmp_path, capsys):
    t0 = time.perf_counter()
    code = main(["evaluate", "--quick", "--out", str(tmp_path / "q"), "--workers", "2"])
    wall = time.perf_counter() - t0
    assert code == 0
    doc = json.loads((tmp_path / "q" / "leaderboard.json").read_text())
    assert (doc["suites"], doc["split"], doc["onboard"], doc["sensors"]) == (
        ["fleet"],
        "test",
        "informed",
        "paper",
    )
    assert doc["completed"] and doc["failed"] == 0 and doc["runs"] == 3 * 2
    assert set(doc["estimators"]) == {
        "KTF",
        "CTF",
        "KTF-opt",
        "CTF-opt",
        "EKF",
        "prior_ekf",
        "OpenModel",
    }
    # what the benchmark sets on a packaged estimator is recorded (the EKF's constant gain)
    assert doc["estimators"]["EKF"]["settings"] == {"relin_s": 0.0}
    assert doc["estimators"]["prior_ekf"]["settings"] == {"design_point": "initial"}
    assert doc["estimators"]["KTF"]["settings"] == {}
    assert doc["timing"]["cpu_s_per_run"] > 0.0
    assert doc["prior"]["scatter"]["eff_std"] == 0.005  # the prior is recorded
    for name, e in doc["estimators"].items():
        assert e["loop"] == "compiled", name
        cost = e["cost_us_per_sample"]  # null where below the timing noise of a loaded machine
        assert cost is None or cost > 0.0, name
        assert set(e["conditions"]) == set(doc["conditions"])
        for cid, m in e["conditions"].items():
            assert all(k in m for k in SHAPE), (name, cid)
            if m["limit_p95_pct"] is not None:  # a steady fleet case: the limit on these engines
                assert 0.0 < m["limit_here_p95_pct"] < 100.0, (name, cid)
                want = m["steady_p95_pct"] / m["limit_here_p95_pct"]
                assert m["ratio_to_limit_here"] == pytest.approx(want, rel=1e-12), (name, cid)
            # no estimator stopped, the PLA transient's included: the onboard models' sensor
            # models have the thermocouple's lag (issue 21; before, the guard stopped the KTF,
            # CTF and EKF there on both engines)
            assert m["diverged"] == 0, (name, cid)
            assert 0.0 <= m["steady_p50_pct"] <= m["steady_p95_pct"] <= m["steady_max_pct"]
            assert m["steady_max_pct"] <= m["transient_peak_max_pct"] + 1e-12
            # every estimator reports a std (the KTF's and CTF's calibrated, the EKF's its
            # design covariance's) but the untuned model
            if name == "OpenModel":
                assert m["coverage95"] is None, (name, cid)
            else:
                assert 0.0 <= m["coverage95"] <= 1.0, (name, cid)
    runs = pd.read_csv(tmp_path / "q" / "runs.csv")
    assert len(runs) == 6 and (runs["status"] == "ok").all()
    page = (tmp_path / "q" / "leaderboard.html").read_text()
    assert "<img" in page
    # the PLA transient's error envelopes: per time, the fleet's 5 / 50 / 95 % of e_F of each
    # estimator the runs finished (the quick PLA chop stops the filters before the screening
    # arms, issue 21: the untuned model at least finishes)
    env = doc["envelopes"]["pla_transient"]
    assert len(env["t_s"]) == 61 and env["t_s"][-1] == 6.0
    assert "OpenModel" in env
    for name, band in env.items():
        if name == "t_s":
            continue
        assert band["runs"] == 2, name
        for lo, mid, hi in zip(band["p05"], band["p50"], band["p95"]):
            assert lo <= mid <= hi, name
    assert set(doc["envelopes"]) == {"pla_transient"}  # the steady holds keep no trace
    assert "Transient error envelopes" in page
    assert len(list((tmp_path / "q" / "traces" / "runs").glob("part-*.parquet"))) == 2
    assert "| KTF |" in (tmp_path / "q" / "leaderboard.md").read_text()
    print(f"evaluate --quick: {wall:.1f} s")  # the issue asks <= 60 s


def test_a_plugin_scored_by_one_command_and_resume(tmp_path, monkeypatch):
    from turbotrack import plugins

    monkeypatch.syspath_prepend(str(EXAMPLES))
    path = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(EXAMPLES), path) if p))
    monkeypatch.setattr(plugins, "_allowed", set())
    monkeypatch.setenv(plugins.ENV, "")
    args = ["evaluate", "--quick", "--engines", "2", "--split", "dev", "--seed", "3"]
    args += ["--estimator", "CTF", "compiled_filter:CompiledIntegralTracker"]
    args += ["--sensors", "production"]  # the estimators read the production suite
    a, b = tmp_path / "a", tmp_path / "b"
    with monkeypatch.context() as m:  # several runs a task (as in a full split), each its part
        m.setattr(E, "runs_per_task", lambda missing, workers: 4)
        assert main(args + ["--out", str(a)]) == 0
    assert len(list((a / "runs").glob("part-*.parquet"))) == 6
    doc = json.loads((a / "leaderboard.json").read_text())
    assert set(doc["estimators"]) == {"CTF", "CompiledIntegralTracker"}
    plug = doc["estimators"]["CompiledIntegralTracker"]
    assert plug["kind"] == "compiled_filter:CompiledIntegralTracker"
    assert plug["loop"] == "compiled" and plug["runs_loop"] == "compiled"
    assert {"T25", "T3", "P13", "Wf_total"} <= set(plug["sensors"])
    # an interrupted evaluation: run it, drop what the kill would have lost, resume
    assert main(args + ["--out", str(b)]) == 0
    parts = sorted((b / "runs").glob("part-*.parquet"))
    for p in parts[1::2]:
        p.unlink()
    assert main(args + ["--out", str(b)]) == 2  # finished runs there: needs --resume
    with monkeypatch.context() as m:  # the missing runs (not consecutive) in one task
        m.setattr(E, "runs_per_task", lambda missing, workers: missing)
        assert main(args + ["--out", str(b), "--resume"]) == 0
    ra = pd.read_csv(a / "runs.csv").drop(columns=["wall_s", "cpu_s"])
    rb = pd.read_csv(b / "runs.csv").drop(columns=["wall_s", "cpu_s"])
    pd.testing.assert_frame_equal(ra, rb)
    la = json.loads((a / "leaderboard.json").read_text())
    lb = json.loads((b / "leaderboard.json").read_text())
    for name in la["estimators"]:
        assert la["estimators"][name]["conditions"] == lb["estimators"][name]["conditions"]
    assert la["envelopes"] == lb["envelopes"]  # (empty where every run stopped both filters)


def test_bad_input_is_refused_before_anything_runs(tmp_path, caplog):
    assert main(["evaluate", "--engines", "0", "--out", str(tmp_path / "x")]) == 2
    assert "engines = 0 must be an integer in [1, 1000000]" in caplog.text
    assert not (tmp_path / "x").exists()
    with pytest.raises(SystemExit):
        main(["evaluate", "--suite", "nope"])
