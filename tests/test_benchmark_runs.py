"""What a benchmark run makes once per worker gives the same run as making it every time (the
shared design, the scenario parsed once per case), the effects suite against the onboard model
it is given, and the transient error envelopes on hand-made traces."""

import math

import numpy as np
import pandas as pd
import pytest

from turbotrack.benchmark import evaluate as E
from turbotrack.benchmark import runs as R
from turbotrack.benchmark.draw import draw_engine
from turbotrack.benchmark.prior import load_prior
from turbotrack.benchmark.suites import FLEET_CONDITIONS, BenchmarkCase
from turbotrack.benchmark.traces import envelopes, trace_times, traced
from turbotrack.engine.effects import FIDELITY
from turbotrack.errors import ScenarioError
from turbotrack.simulation.scenario import parse_engine_tables, parse_scenario


@pytest.fixture(scope="module")
def fleet():
    pri = load_prior(None)
    spec = E.EvaluationSpec(suites=("fleet", "faults"), engines=3)
    cases, _, names = E.plan(spec)
    return pri, cases, names


def _same(a, b):
    return a == b or (
        isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    )


def test_the_shared_design_gives_the_same_run(fleet, monkeypatch):
    pri, cases, names = fleet
    case = cases[0]
    sensors = E.sensor_names("paper")
    tables = E.estimator_tables(())
    draw = draw_engine(pri, "dev", 5, 1, names)
    base = {"run": 0, "case": 0, **draw}
    shared = R.run_benchmark_case(case, draw, base, sensors, tables, False, "informed", pri)
    real, onb = R._models(case, "informed")
    cfgs = R._design_configs(R._estimator_configs(tables), onb)
    given = {e.name for e in cfgs if "linear_model" in dict(e.options)}
    # the EKF designs itself (not the same linear model); the -opt filters their own tuners'
    assert given == {"KTF", "CTF", "OpenModel", "KTF-opt", "CTF-opt"}
    lm = dict(cfgs[0].options)["linear_model"]
    paper = [e for e in cfgs if e.kind in R.LINEAR_MODEL_KINDS]
    assert len(paper) == 3 and all(dict(e.options)["linear_model"] is lm for e in paper)
    opt = {e.kind: dict(e.options)["linear_model"] for e in cfgs if e.kind in R.OPT_KINDS}
    assert opt["KTF-opt"] is not lm and opt["KTF-opt"].G.shape[1] == 4  # its 4 optimal tuners
    assert not any(m.A.flags.writeable for m in [lm, *opt.values()])  # shared: read-only
    again = R._design_configs(R._estimator_configs(tables), onb)
    assert all(
        dict(a.options).get("linear_model") is dict(b.options).get("linear_model")
        for a, b in zip(cfgs, again)
    )  # made once per process
    monkeypatch.setattr(R, "_design_configs", lambda ests, onb: tuple(ests))
    own = R.run_benchmark_case(case, draw, base, sensors, tables, False, "informed", pri)
    assert shared["status"] == own["status"] == "ok"
    diff = [k for k in own if k not in ("wall_s", "cpu_s") and not _same(own[k], shared[k])]
    assert not diff  # bit for bit


def test_the_scenario_parsed_once_per_case_equals_a_full_parse(fleet):
    pri, cases, names = fleet
    sensors = E.sensor_names("production")
    tables = tuple(dict(t, sensors="production") for t in E.estimator_tables(()))
    for case in (cases[0], cases[-1]):  # a fleet hold and a fault case
        real, _ = R._models(case, "informed")
        for i in range(4):
            draw = draw_engine(pri, "test", 11, i, names)
            fast = R.fleet_scenario(case, draw, sensors, tables, real, pri)
            d = R.scenario_doc(case, draw, sensors, tables, names, pri)
            assert fast == parse_scenario(d, d["name"]), (case.id, i)
    d["real_engine"]["shape"] = {}  # what parse_scenario refuses, parse_engine_tables too
    with pytest.raises(ScenarioError, match="unknown key real_engine.shape"):
        parse_engine_tables(d, real.arch, case.duration_s, d["name"])
    with pytest.raises(ScenarioError, match="unknown key real_engine.shape"):
        parse_scenario(d, d["name"])


@pytest.mark.parametrize("onboard", ["informed", "lean"])
def test_the_effects_suite_is_run_against_the_onboard_model_given(onboard):
    known = set(R.effects_known(onboard))
    cases, runs, _ = E.plan(E.EvaluationSpec(suites=("effects",), onboard=onboard, engines=1))
    effects = {c.effect for c in cases}
    assert effects and not effects & known  # only what the model does not know
    assert not effects & {"scatter"}
    assert len(runs) == len(cases)  # one nominal engine each
    for fx in ("soak_scatter", "map_shape", "sensor_bias"):  # unknown to both fidelities
        assert fx in effects
    case = next(c for c in cases if c.effect == "soak_scatter")
    real, onb = R._models(case, onboard)
    assert set(onb.arch.effects) == known
    assert set(real.arch.effects) == known | {"soak_scatter"}
    if onboard == "informed":
        assert {"demands", "reynolds", "heat_soak"} <= known
        assert "soak_scatter" in FIDELITY["informed"]
        assert "bleed" not in effects  # the informed model knows the bleed demand
    else:
        assert "heat_soak" in effects


def test_envelopes_of_hand_made_traces():
    case = next(c for c in FLEET_CONDITIONS if traced(c))
    assert case.id == "pla_transient"
    assert not traced(FLEET_CONDITIONS[0]) and not traced(
        BenchmarkCase("x", "effects", "", profiles={"pla_deg": [[0, 70], [1, 50]]})
    )
    t = trace_times(case)
    n = t.size
    # 21 engines: e(t) = (k - 10) / 10 * t for k = 0..20 (the 5 / 50 / 95 % are known)
    runs = list(range(21))
    rows = {"run": runs}
    for k in range(n):
        rows[f"A_trace_{k:03d}"] = [(j - 10) / 10.0 * t[k] for j in runs]
        rows[f"B_trace_{k:03d}"] = [np.nan if j == 0 else 1.0 for j in runs]  # one stopped
    traces = pd.DataFrame(rows)
    df = pd.DataFrame({"run": runs + [99], "case": [7] * 21 + [0]})
    cases = list(FLEET_CONDITIONS)
    env = envelopes(cases, df, traces, ["A", "B"])
    assert set(env) == {"pla_transient"}
    e = env["pla_transient"]
    assert e["t_s"][-1] == pytest.approx(case.duration_s)
    assert e["A"]["runs"] == 21 and e["B"]["runs"] == 20
    np.testing.assert_allclose(e["A"]["p50"], 0.0 * t, atol=1e-12)
    np.testing.assert_allclose(e["A"]["p95"], 0.9 * t, atol=1e-12)  # 95 % of 0..20 is 19
    np.testing.assert_allclose(e["A"]["p05"], -0.9 * t, atol=1e-12)
    assert e["B"]["p05"] == e["B"]["p95"] == [1.0] * n


def test_runs_per_task():
    assert E.runs_per_task(10_000, 2) == E.RUNS_PER_TASK  # a full split: the most
    assert E.runs_per_task(100, 2) == 3  # 16 tasks a worker at least
    assert E.runs_per_task(6, 2) == E.runs_per_task(0, 2) == 1  # --quick: one run a task


def test_the_designs_every_run_repeats_are_remembered_exactly():
    from turbotrack.estimation import design as D

    A, G = np.array([[-2.0, 0.5], [0.1, -1.0]]), np.array([[0.3], [0.2]])
    Abar, Cbar = D.ktf_augmented(A, G, np.eye(2), np.array([[0.1], [0.4]]))
    Q, R = np.eye(3) * 4e-6, np.eye(2) * 4e-6
    first = D.ktf_gain(Abar, Cbar, Q, R)
    first[0][0, 0] = 99.0  # a caller's result is its own copy
    again = D.ktf_gain(Abar, Cbar, Q, R)
    fresh = D.ktf_gain.__wrapped__(Abar, Cbar, Q, R)
    assert again[0][0, 0] != 99.0
    for x, y in zip(again, fresh):
        assert np.array_equal(x, y)  # bit for bit the function's own result
    Phi, Gam = D.zoh(A, G, 0.02)
    assert np.array_equal(Phi, D.zoh.__wrapped__(A, G, 0.02)[0])
    assert not np.array_equal(D.zoh(A, G, 0.04)[0], Phi)  # another argument, another result


def test_a_task_of_several_runs_is_checked_and_written_run_by_run(tmp_path):
    from turbotrack.batch.cluster import dask_client
    from turbotrack.batch.dataset import RunDataset
    from turbotrack.batch.montecarlo import drive_batch, run_several

    ds = RunDataset(tmp_path, ["run", "status", "error", "x"], identity="t")
    ds.prepare()

    def row(i, x):
        return {"run": i, "status": "ok", "error": "", "x": x}

    tasks = [
        # runs 0-2 in one task: run 1's row says it is run 7 (refused), 0 and 2 written
        (
            run_several,
            ([(dict, (row(0, 1.0),)), (dict, (row(7, 2.0),)), (dict, (row(2, 3.0),))],),
            [{"run": 0}, {"run": 1}, {"run": 2}],
        ),
        # a task that sends one row for two runs: both refused
        (dict, ({"rows": [row(3, 4.0)]},), [{"run": 3}, {"run": 4}]),
        (dict, (row(5, 5.0),), {"run": 5}),  # one run a task, as before
    ]
    refused = []
    with dask_client(1, None, plain=True) as client:
        ok, failed = drive_batch(client, iter(tasks), 2, ds, refused=refused)
    assert (ok, failed) == (3, 0)
    assert sorted(r["run"] for r in refused) == [1, 3, 4]
    assert "run id 7 where 1 was asked" in next(r["reason"] for r in refused if r["run"] == 1)
    assert "not the rows of the 2 runs asked" in next(r["reason"] for r in refused if r["run"] == 4)
    df = ds.read()
    assert df["run"].tolist() == [0, 2, 5] and df["x"].tolist() == [1.0, 3.0, 5.0]
