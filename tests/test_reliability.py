"""One error path: bad input ends in one line naming the field, never a traceback."""

import pytest

from turbotrack.cli import main
from turbotrack.errors import EngineDefinitionError
from turbotrack.simulation.scenario import ScenarioError, load_scenario


def _run(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_unreadable_and_hostile_scenario_files(tmp_path, capsys):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('name = "caf\xe9"\nduration_s = 1.0\n'.encode("latin-1"))
    with pytest.raises(ScenarioError, match="not a UTF-8 text file"):
        load_scenario(bad)
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ScenarioError, match="nested too deeply"):
        load_scenario(deep)
    for name in ("../escaped", "", ".hidden", "a/b"):
        f = tmp_path / "n.toml"
        f.write_text(f'name = "{name}"\nduration_s = 1.0\n')
        with pytest.raises(ScenarioError, match="a scenario name names its output files"):
            load_scenario(f)
    tiny = tmp_path / "tiny.toml"
    tiny.write_text('name = "tiny"\nduration_s = 600.0\ndt_s = 1e-7\n')
    with pytest.raises(ScenarioError, match=r"samples is above the limit 1000000"):
        load_scenario(tiny)
    code, err = _run(capsys, ["simulate", str(bad), "--no-progress"])
    assert code == 2 and "not a UTF-8 text file" in err


def test_deep_engine_definition(tmp_path):
    from turbotrack import parse_engine

    with pytest.raises(EngineDefinitionError, match="nested too deeply"):
        parse_engine("x = " + "[" * 5000 + "]" * 5000 + "\n", "deep.toml")
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\xff\xfe\x00garbage")
    from turbotrack import load_engine

    with pytest.raises(EngineDefinitionError, match="not UTF-8"):
        load_engine(f)


def test_cli_flags_checked_at_the_boundary(tmp_path, capsys):
    code, err = _run(
        capsys,
        [
            "trim",
            "--alt",
            "0",
            "--mach",
            "0",
            "--n1",
            "0.9",
            "--health",
            "fan_eff=-0.01",
            "--health",
            "fan_eff=-0.02",
        ],
    )
    assert code == 2 and "--health fan_eff is given twice" in err
    code, err = _run(capsys, ["trim", "--alt", "nan", "--mach", "0", "--n1", "0.9"])
    assert code == 2 and "alt_m" in err
    with pytest.raises(SystemExit) as ei:
        main(["bench", "--repeats", "0"])
    assert ei.value.code == 2
    assert "outside the allowed range [1, 100]" in capsys.readouterr().err
    code, err = _run(
        capsys,
        [
            "montecarlo",
            "P1",
            "--runs",
            "2",
            "--noise",
            "none",
            "--amplitude",
            "0.1",
            "--out",
            str(tmp_path / "mc"),
        ],
    )
    assert code == 2 and "would be ignored" in err
    code, err = _run(
        capsys, ["montecarlo", "P1", "--runs", "2", "--seed", "-1", "--out", str(tmp_path / "mc")]
    )
    assert code == 2 and "seed = -1" in err
    afile = tmp_path / "a_file"
    afile.write_text("x")
    code, err = _run(capsys, ["simulate", "P1", "--out", str(afile), "--no-progress"])
    assert code == 2 and "is not a folder" in err


def test_unexpected_errors_are_one_line(monkeypatch, capsys):
    import turbotrack.cli as cli

    def boom(args):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(cli, "_cmd_design", boom)
    code, err = _run(capsys, ["design"])
    assert code == 1 and "internal error (ZeroDivisionError" in err and "--debug" in err
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "design"])


def _long_scenario(tmp_path, duration=3600.0):
    """A long run that the compiled loop takes long enough over to be interrupted: a CTF on
    noisy sensors (without noise the loop settles on an exact fixed point, where the engine step
    skips its solves and the hour passes in about a second; with it, about 25 s of wall time)."""
    f = tmp_path / "long.toml"
    f.write_text(
        f'name = "long"\nduration_s = {duration}\n[profiles]\npla_deg = 70.0\n'
        '[sensors]\nnoise = "uniform"\namplitude = 0.005\nseed = 4\n'
        '[[estimators]]\nkind = "CTF"\n'
    )
    return f


def _start(args, tmp_path):
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "turbotrack.cli", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_interrupted_simulate_keeps_its_rows(tmp_path, sig):
    """An interrupted hour-long simulate writes the rows up to the interrupt, readable, marked
    incomplete, and exits 130."""
    import json
    import signal
    import time
    import pandas as pd

    out = tmp_path / "out"
    p = _start(["-v", "simulate", str(_long_scenario(tmp_path)), "--out", str(out)], tmp_path)
    lock = out / ".turbotrack-lock"
    first = []
    t0 = time.time()
    while time.time() - t0 < 180:  # until the run loop has started (its debug line)
        line = p.stderr.readline()
        first.append(line)
        if "running" in line or not line:
            break
    assert lock.exists(), "".join(first)
    time.sleep(2.0)  # into the run
    p.send_signal(getattr(signal, sig))
    _, err = p.communicate(timeout=180)
    assert p.returncode == 130, err
    summary = json.loads((out / "long_summary.json").read_text())
    assert summary["completed"] is False and summary["error"]["type"] == "Interrupted"
    rows = pd.read_csv(out / "long.csv")
    assert 0 < len(rows) == summary["rows"] < 180001
    assert pd.read_parquet(out / "long.parquet").shape[0] == len(rows)
    assert not lock.exists()
    assert not [q for q in out.iterdir() if ".tmp-" in q.name]


def test_two_runs_into_one_folder(tmp_path, capsys):
    """A second writer into a folder in use refuses; the first one's files are its own."""
    import json
    import time

    out = tmp_path / "out"
    p = _start(
        ["simulate", str(_long_scenario(tmp_path, 20.0)), "--out", str(out), "--no-progress"],
        tmp_path,
    )
    lock = out / ".turbotrack-lock"
    t0 = time.time()
    while not lock.exists() and time.time() - t0 < 120:
        time.sleep(0.05)
    code, err = _run(capsys, ["simulate", "P1", "--out", str(out), "--no-progress"])
    assert code == 2 and "is in use by another turbotrack run" in err
    p.communicate(timeout=300)
    assert p.returncode == 0
    assert json.loads((out / "long_summary.json").read_text())["completed"] is True
    assert not (out / "P1.csv").exists()
    # a lock left by a process that no longer runs is taken over
    lock.write_text("999999999")
    assert main(["simulate", "P1", "--out", str(out), "--no-progress"]) == 0


def test_full_disk_gives_a_clear_error_and_no_complete_looking_file(tmp_path, capsys):
    """On a 200 kB tmpfs the P1 files (about 1.5 MB) do not fit: a clear error, and no file that
    looks complete but is not (each file is complete or absent; no summary)."""
    import os
    import subprocess

    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        pytest.skip(
            f"cannot mount a small tmpfs here ({r.stderr.strip() or r.returncode}): "
            "needs root and mount rights"
        )
    try:
        code, err = _run(capsys, ["simulate", "P1", "--out", str(mnt / "out"), "--no-progress"])
        assert code == 2 and "cannot write" in err and "No space left" in err, err
        left = sorted(p.name for p in (mnt / "out").iterdir())
        assert "P1_summary.json" not in left and not [n for n in left if ".tmp-" in n], left
        assert "P1.csv" not in left or os.path.getsize(mnt / "out" / "P1.csv") > 800_000
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_transient_surge_names_the_compressor():
    """A fuel slam at fixed nozzle area drives the HPC towards surge: the transient stops with a
    SurgeError naming the compressor, not a solver message."""
    from turbotrack import EngineModel
    from turbotrack.engine.transient import TransientEngine, TransientSurgeError
    from turbotrack.errors import SurgeError

    e = EngineModel()
    sim = TransientEngine(e, e.trim(0.0, 0.0, n1=0.8))
    with pytest.raises(SurgeError) as ei:
        for _ in range(200):
            sim.set_inputs(wf=sim.input("Wf") * 1.08)
            sim.advance()
    assert isinstance(ei.value, TransientSurgeError)
    assert "crossed its surge line" in str(ei.value) and (
        "hpc" in str(ei.value) or "fan" in str(ei.value)
    )
