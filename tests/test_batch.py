"""Batch runs on Dask that lose nothing: a Parquet dataset written as runs finish, identical rows
whatever the number of workers, a killed worker's run retried, SIGINT then --resume equal to an
uninterrupted batch, a second batch refused without --resume, an unwritable output a clear error."""

import os
import signal
import subprocess
import sys
import threading
import time

import pandas as pd
import pytest

from turbotrack.batch import MonteCarloSpec, run_montecarlo
from turbotrack.cli import main

SCENARIO = """name = "short"
duration_s = 3.0
[profiles]
pla_deg = 70.0
[[health.events]]
name = "hpc_eff"
t_s = 1.0
delta = -0.001
[sensors]
noise = "gaussian"
amplitude = 0.002
[[estimators]]
kind = "KTF"
[[estimators]]
kind = "CTF"
"""


def _rows(out):
    return pd.read_csv(out / "runs.csv").drop(columns=["wall_s"])


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    f = tmp_path_factory.mktemp("sc") / "short.toml"
    f.write_text(SCENARIO)
    return f


@pytest.fixture(scope="module")
def reference_batch(scenario, tmp_path_factory):
    """An uninterrupted batch of 8 runs on 2 workers."""
    out = tmp_path_factory.mktemp("ref") / "mc"
    spec = MonteCarloSpec(str(scenario), runs=8, seed=5, scatter=0.004, workers=2)
    s = run_montecarlo(spec, out)
    assert s["completed"] and s["finished"] == 8 and s["failed"] == 0
    return out


def test_dataset_and_summary(reference_batch):
    import json

    parts = sorted((reference_batch / "runs").glob("part-*.parquet"))
    assert [p.name for p in parts] == [f"part-{i:08d}.parquet" for i in range(8)]
    df = pd.read_parquet(reference_batch / "runs")
    assert sorted(df["run"]) == list(range(8))
    for c in ("run", "noise_seed", "status", "KTF_final_error_pct", "CTF_peak_error_pct"):
        assert c in df.columns
    s = json.loads((reference_batch / "summary.json").read_text())
    assert s["final_error_pct"]["KTF"]["n"] == 8 and s["runs_per_min"] > 0


def test_one_worker_gives_the_same_rows(scenario, reference_batch, tmp_path):
    out = tmp_path / "one"
    run_montecarlo(MonteCarloSpec(str(scenario), runs=8, seed=5, scatter=0.004, workers=1), out)
    pd.testing.assert_frame_equal(_rows(out), _rows(reference_batch))


def test_a_killed_worker_loses_nothing(scenario, reference_batch, tmp_path):
    """One worker process is killed (SIGKILL) mid-batch: its run is retried on another worker
    and every run id is in the dataset exactly once, with the uninterrupted batch's values."""
    from turbotrack.batch.cluster import dask_client

    out = tmp_path / "kill"
    spec = MonteCarloSpec(str(scenario), runs=8, seed=5, scatter=0.004, workers=2)
    with dask_client(2) as client:
        pids = list(client.run(os.getpid).values())
        result = {}
        th = threading.Thread(
            target=lambda: result.update(
                s=run_montecarlo(spec, out, scheduler=client.scheduler.address)
            )
        )
        th.start()
        t0 = time.time()
        while len(list((out / "runs").glob("part-*"))) < 2 and time.time() - t0 < 120:
            time.sleep(0.05)
        os.kill(pids[0], signal.SIGKILL)
        th.join(timeout=300)
    assert result["s"]["finished"] == 8
    df = pd.read_parquet(out / "runs")
    assert sorted(df["run"]) == list(range(8))
    pd.testing.assert_frame_equal(_rows(out), _rows(reference_batch))


def test_sigint_then_resume_equals_the_uninterrupted_batch(scenario, reference_batch, tmp_path):
    out = tmp_path / "int"
    args = [
        "montecarlo",
        str(scenario),
        "--runs",
        "8",
        "--seed",
        "5",
        "--scatter",
        "0.004",
        "--workers",
        "2",
        "--out",
        str(out),
        "--no-progress",
    ]
    p = subprocess.Popen(
        [sys.executable, "-m", "turbotrack.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    while len(list((out / "runs").glob("part-*"))) < 2 and time.time() - t0 < 180:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=180)
    assert p.returncode == 130, err
    assert "--resume" in err and "runs kept" in err
    kept = pd.read_csv(out / "runs.csv")
    assert 2 <= len(kept) <= 8  # what finished before the signal is on disk
    assert main([*args, "--resume"]) == 0
    pd.testing.assert_frame_equal(_rows(out), _rows(reference_batch))


def test_a_finished_batch_is_not_redone_or_clobbered(scenario, reference_batch, capsys):
    args = [
        "montecarlo",
        str(scenario),
        "--runs",
        "8",
        "--seed",
        "5",
        "--scatter",
        "0.004",
        "--out",
        str(reference_batch),
        "--no-progress",
    ]
    assert main(args) == 2
    assert "already holds 8 finished runs" in capsys.readouterr().err
    assert main([*args[:5], "6", *args[6:]]) == 2
    assert "holds another batch (it differs in seed)" in capsys.readouterr().err
    assert main([*args, "--resume"]) == 0  # nothing missing: nothing to run
    assert "8 runs (0 failed)" in capsys.readouterr().err


def test_an_unwritable_output_stops_at_once(scenario, tmp_path, capsys):
    afile = tmp_path / "a_file"
    afile.write_text("x")
    t = time.time()
    assert (
        main(
            [
                "montecarlo",
                str(scenario),
                "--runs",
                "4",
                "--out",
                str(afile / "mc"),
                "--no-progress",
            ]
        )
        == 2
    )
    assert "cannot create the output folder" in capsys.readouterr().err
    assert time.time() - t < 30


def test_a_full_disk_stops_the_batch_with_a_clear_error(scenario, tmp_path, capsys):
    """A 48 kB tmpfs holds a few part files: the batch stops at the first that does not fit."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=48k", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({r.stderr.strip() or r.returncode})")
    try:
        code = main(
            [
                "montecarlo",
                str(scenario),
                "--runs",
                "40",
                "--workers",
                "2",
                "--out",
                str(mnt / "mc"),
                "--no-progress",
            ]
        )
        err = capsys.readouterr().err
        assert code == 2 and "No space left" in err, err
        left = [p.name for p in (mnt / "mc" / "runs").iterdir()]
        assert not [n for n in left if ".tmp-" in n], left
        for name in left:  # every part that is there is complete
            assert len(pd.read_parquet(mnt / "mc" / "runs" / name)) == 1
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_study_b7_fleet_quick(tmp_path, capsys):
    """B7 on a 2-worker LocalCluster: 8 engines over the 4 flight conditions, the percentile
    table per condition, the dataset, the figure; batch options on another study are an error."""
    import json

    out = tmp_path / "B7"
    assert main(["study", "B7", "--quick", "--runs", "8", "--out", str(out), "--no-progress"]) == 0
    doc = json.loads((out / "B7.json").read_text())
    assert doc["finished"] == 8 and doc["completed"] and len(doc["table"]) == 4
    for row in doc["table"]:
        assert row["runs"] + row["failed"] == 2
        for f in ("KTF", "CTF"):
            assert row[f]["abs_final_error_pct"]["n"] == row["runs"]
    assert (out / "B7.png").stat().st_size > 10_000
    assert sorted(pd.read_parquet(out / "runs")["run"]) == list(range(8))
    assert "H 12000 m Ma 1.5" in capsys.readouterr().err
    assert main(["study", "B3", "--runs", "8", "--out", str(tmp_path / "x")]) == 2
    assert "batch options of study B7 only" in capsys.readouterr().err


def test_study_b7_shares_the_filters_design_bit_for_bit(monkeypatch):
    """B7's runs give their KTF and CTF the linear model made once per process (the benchmark's
    shared design) and the engines parsed once: the row equals one with each filter's own
    design."""
    import math

    from turbotrack.benchmark import runs as R
    from turbotrack.engine.definition import load_engine
    from turbotrack.study import fleet as B7

    spec = B7.FleetSpec(runs=2, seed=1)
    names = load_engine("reference-real").arch.health_names
    base = B7.fleet_draw(spec, 1, names)
    shared = B7.fleet_run(None, 8.0, base)
    assert B7.fleet_engines(None) is B7.fleet_engines(None)  # once per process
    monkeypatch.setattr(R, "_design_configs", lambda ests, onb: tuple(ests))
    own = B7.fleet_run(None, 8.0, base)
    assert shared["status"] == own["status"] == "ok"

    def same(a, b):
        return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))

    assert [k for k in own if k != "wall_s" and not same(own[k], shared[k])] == []


def test_study_b7_runs_several_runs_a_task(tmp_path, monkeypatch):
    """With many runs B7 gives a task several runs (the benchmark's runs_per_task); every run is
    still its own row, equal to the run alone."""
    import json

    from turbotrack.benchmark import evaluate as E
    from turbotrack.engine.definition import load_engine
    from turbotrack.study import fleet as B7

    monkeypatch.setattr(E, "runs_per_task", lambda missing, workers: 4)
    out = tmp_path / "B7"
    argv = ["study", "B7", "--quick", "--runs", "6", "--out", str(out), "--no-progress"]
    assert main(argv + ["--workers", "1"]) == 0
    assert json.loads((out / "B7.json").read_text())["finished"] == 6
    df = pd.read_parquet(out / "runs").sort_values("run")
    assert list(df["run"]) == list(range(6)) and (df["status"] == "ok").all()
    spec = B7.FleetSpec(
        runs=6, seed=0, duration_s=json.loads((out / "B7.json").read_text())["spec"]["duration_s"]
    )
    names = load_engine("reference").arch.health_names
    alone = B7.fleet_run("reference", spec.duration_s, B7.fleet_draw(spec, 5, names))
    assert df.iloc[5]["KTF_final_error_pct"] == alone["KTF_final_error_pct"]
