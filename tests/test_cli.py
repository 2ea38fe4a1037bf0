"""Every CLI command of the README runs (through the entry point's main())."""

import json

import pytest

from turbotrack.cli import main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_design_json(capsys):
    d = _json(capsys, ["design", "--json"])
    for key in (
        "converged",
        "iterations",
        "Fn_N",
        "Fg_N",
        "ram_drag_N",
        "Wf_kg_s",
        "A8_m2",
        "TSFC_kg_N_s",
        "BPR",
        "W2_kg_s",
        "N1_rpm",
        "N2_rpm",
        "T4_K",
        "stations",
    ):
        assert key in d, key
    for s in ("2", "21", "13", "16", "3", "4", "45", "5", "6c", "6", "7", "8"):
        assert set(d["stations"][s]) >= {"Pt_Pa", "Tt_K", "W_kg_s"}
    assert d["converged"] and 65e3 < d["Fn_N"] < 85e3


def test_design_text(capsys):
    assert main(["design"]) == 0
    assert "Design point" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["--n1", "0.95"],
        ["--t4", "1500"],
        ["--wf", "1.2", "--a8", "0.2"],
    ],
)
def test_trim_json(capsys, argv):
    d = _json(capsys, ["trim", "--alt", "5000", "--mach", "1.0", *argv, "--json"])
    assert d["converged"] and d["Fn_N"] > 0


def test_trim_with_health_and_text(capsys):
    assert (
        main(
            ["trim", "--alt", "5000", "--mach", "1.0", "--n1", "0.95", "--health", "hpc_eff=-0.01"]
        )
        == 0
    )
    assert "Trim at H 5000 m" in capsys.readouterr().out


def test_trim_errors(capsys):
    assert main(["trim", "--alt", "30000", "--mach", "0.5", "--n1", "0.9"]) == 2
    assert "alt" in capsys.readouterr().err
    assert main(["trim", "--alt", "0", "--mach", "0", "--wf", "-1"]) == 2
    assert "wf" in capsys.readouterr().err
    assert main(["trim", "--alt", "0", "--mach", "0", "--n1", "0.9", "--health", "bad=1"]) == 2
    assert "unknown health parameter" in capsys.readouterr().err


def test_bench_json(capsys, monkeypatch):
    import turbotrack.bench as b
    import turbotrack.study.paper as sp

    monkeypatch.setattr(b, "bench_compile", lambda loop=False: 0.0)  # real in `turbotrack bench`
    monkeypatch.setattr(sp, "bench_paper", lambda: 0.0)  # likewise (the full study, ~10-30 s)
    monkeypatch.setattr(b, "bench_montecarlo", lambda: {"montecarlo_runs_per_min": 0.0})
    d = _json(capsys, ["bench", "--json", "--repeats", "1"])
    assert d["trim_cold_ms"] > 0 and d["trim_warm_us"] > 0 and "compile_s" in d
    assert "compile_loop_s" in d
    assert d["step_us"] > 0 and d["engine_realtime_factor"] > 0 and d["loop_realtime_factor"] > 0
    # the default step (lintrap) next to the reference integrator's (Heun, by name): fewer
    # cycle evaluations a step (measured 2.24 against 4.5 in this staircase)
    assert d["step_us_heun"] > 0
    # the one-evaluation step (lin1, by name): fewer evaluations still (1.28 against 1.57)
    assert d["step_us_lin1"] > 0 and 1.0 <= d["step_evaluations_lin1"] < d["step_evaluations"]
    assert 0 < d["step_evaluations"] < d["step_evaluations_heun"]
    assert d["step_within_budget"] is True
    assert "paper_study_s" in d


def test_bench_compile_loop_code_runs():
    """The code whose cold-cache time is ``compile_loop_s`` runs (here on the warm cache)."""
    import subprocess
    import sys

    import turbotrack.bench as b

    p = subprocess.run([sys.executable, "-c", b._LOOP_CODE], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_run(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "design.json").exists() and (tmp_path / "offdesign.csv").exists()
    head = (tmp_path / "offdesign.csv").read_text().splitlines()[0].split(",")
    assert "fan_SM" in head and "hpc_SM" in head
    capsys.readouterr()
    assert main(["run", "--engine", "turbojet", "--out", str(tmp_path / "tj")]) == 0
    out = capsys.readouterr().out
    assert "turbojet" in out.lower() and "design point" in out
    head = (tmp_path / "tj" / "offdesign.csv").read_text().splitlines()[0].split(",")
    assert not {"fan_SM", "hpc_SM"} & set(head) and any(h.endswith("_SM") for h in head)


def test_linearize_json(capsys):
    d = _json(capsys, ["linearize", "--alt", "0", "--mach", "0", "--pla", "70", "--json"])
    for key in (
        "states",
        "inputs",
        "outputs",
        "A",
        "B",
        "C",
        "D",
        "eigenvalues_real",
        "eigenvalues_imag",
    ):
        assert key in d, key
    assert d["states"] == ["N1", "N2"] and all(v < 0 for v in d["eigenvalues_real"])


def test_linearize_text_and_errors(capsys):
    assert (
        main(
            [
                "linearize",
                "--alt",
                "5000",
                "--mach",
                "1",
                "--pla",
                "60",
                "--tuners",
                "fan_eff",
                "hpc_flow",
            ]
        )
        == 0
    )
    assert "eigen" in capsys.readouterr().out.lower()
    assert main(["linearize", "--alt", "0", "--mach", "0", "--pla", "70", "--tuners", "nope"]) == 2
    assert "nope" in capsys.readouterr().err
    assert main(["linearize", "--alt", "0", "--mach", "0", "--pla", "70", "--health", "nope"]) == 2
    assert "NAME=VALUE" in capsys.readouterr().err


def test_simulate_with_estimators(tmp_path, capsys):
    sc = tmp_path / "short.toml"
    sc.write_text("""name = "short"
duration_s = 3.0
[profiles]
pla_deg = 70.0
[[health.events]]
name = "hpc_eff"
t_s = 1.0
delta = -0.001
[[estimators]]
kind = "KTF"
mode = "direct"
[[estimators]]
kind = "CTF"
""")
    out = tmp_path / "out"
    assert main(["simulate", str(sc), "--out", str(out), "--no-progress"]) == 0
    for suffix in (".csv", ".parquet", ".png", "_summary.json"):
        assert (out / f"short{suffix}").exists(), suffix
    header = (out / "short.csv").read_text().splitlines()[0]
    assert "Fn_KTF [N]" in header and "CTF_hpc_eff [-]" in header


def test_simulate_invalid_scenario(tmp_path, capsys):
    sc = tmp_path / "bad.toml"
    sc.write_text('name = "bad"\nduration_s = 3.0\n[profiles]\npla_deg = 300.0\n')
    assert main(["simulate", str(sc), "--out", str(tmp_path / "o")]) == 2
    assert "pla_deg" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_montecarlo_streams_runs(tmp_path, capsys):
    out = tmp_path / "mc"
    assert (
        main(
            [
                "montecarlo",
                "B4",
                "--runs",
                "3",
                "--scatter",
                "0.003",
                "--workers",
                "1",
                "--seed",
                "5",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    rows = (out / "runs.csv").read_text().splitlines()
    assert len(rows) == 4 and "KTF_final_error_pct" in rows[0]
    s = json.loads((out / "summary.json").read_text())
    assert s["runs"] == 3 and s["failed"] == 0 and s["spec"]["seed"] == 5
    assert s["final_error_pct"]["CTF"]["n"] == 3


def test_montecarlo_same_seed_same_draws(tmp_path):
    """Run i's draw depends on the master seed and i only (the i-th child of SeedSequence(seed),
    the same child SeedSequence.spawn gives: the draws of release 0.1)."""
    import numpy as np

    from turbotrack.batch.montecarlo import MonteCarloSpec, draw

    names = ("a", "b", "c")
    spec = MonteCarloSpec("B4", runs=4, seed=9, scatter=0.01)
    a = [draw(spec, i, names) for i in range(4)]
    b = [draw(spec, i, names) for i in reversed(range(4))][::-1]
    c = [draw(MonteCarloSpec("B4", runs=4, seed=10, scatter=0.01), i, names) for i in range(4)]
    assert a == b and a != c
    assert all(abs(v) <= 0.03 for _, h in a for v in h.values())
    child = np.random.SeedSequence(9).spawn(4)[2]
    assert a[2][0] == int(np.random.default_rng(child).integers(0, 2**31 - 1))


def test_montecarlo_bad_input(capsys):
    assert main(["montecarlo", "B4", "--runs", "0"]) == 2
    assert "runs" in capsys.readouterr().err
    assert main(["montecarlo", "nosuch", "--runs", "2"]) == 2


def test_quiet_and_verbose(tmp_path, capsys):
    """The library logs to the 'turbotrack' logger; the CLI shows INFO by default, -q only
    warnings and errors."""
    sc = tmp_path / "tiny.toml"
    sc.write_text('name = "tiny"\nduration_s = 0.2\n')
    assert main(["simulate", str(sc), "--out", str(tmp_path / "a"), "--no-progress"]) == 0
    assert "turbotrack simulate: tiny:" in capsys.readouterr().err
    assert main(["-q", "simulate", str(sc), "--out", str(tmp_path / "b")]) == 0
    assert capsys.readouterr().err == ""
    assert main(["-q", "simulate", str(tmp_path / "nope.toml")]) == 2
    assert "not found" in capsys.readouterr().err
