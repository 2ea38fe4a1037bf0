"""Engines as data: the reference engine against the golden data of releases 0.1 (the design
point; Heun's step, by name) and 0.3 (the default step) (tests/golden_compare.py), the packaged
turbojet and high-bypass turbofan (conservation, design reproduction, envelope, transients,
filters), and the errors of bad definitions."""

import json
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import golden_compare
from turbotrack import EngineDefinitionError, EngineModel, parse_engine
from turbotrack.engine.definition import packaged_engine_text
from turbotrack.engine.transient import TransientEngine
from turbotrack.errors import OffMapWarning, TurbotrackError
from turbotrack.gas.thermo import h
from turbotrack.simulation import load_scenario, run_scenario
from turbotrack.simulation.scenario import Profile

GOLDEN = golden_compare.GOLDEN
GOLDEN_COMMIT = golden_compare.GOLDEN_COMMIT  # release 0.1 (tests/data/golden)


@pytest.fixture(scope="module")
def engines():
    return {n: EngineModel(n) for n in ("reference", "turbojet", "hbtf")}


# ------------------------------------------------------------------ golden data of release 0.1
def _compare(new, old, path, bad):
    if isinstance(old, dict):
        for k, v in old.items():
            if k.startswith("_"):
                continue
            assert k in new, f"{path}/{k} missing"
            _compare(new[k], v, f"{path}/{k}", bad)
    elif isinstance(old, bool) or old is None or isinstance(old, str):
        assert new == old, path
    elif isinstance(old, (int, float)) and path.endswith("residual_norm"):
        # the solve's residual at convergence (round-off, ~1e-13): compared absolutely, as
        # round-off (0.3's gas-property first guesses move it by 4e-15)
        if abs(new - old) > 1e-11:
            bad.append((path, new, old))
    elif isinstance(old, (int, float)):
        rel = abs(new - old) / abs(old) if old != 0 else abs(new)
        if rel > 1e-8:
            bad.append((path, new, old))


def test_reference_design_point_equals_release_0_1(engines):
    old = json.loads((GOLDEN / "reference_design.json").read_text())
    assert old["_source"]["commit"] == GOLDEN_COMMIT
    bad = []
    _compare(engines["reference"].design_point.to_dict(), old, "", bad)
    assert not bad, bad[:5]


def _p1(engine):
    return run_scenario(load_scenario("P1"), engine).to_dataframe().reset_index()


def test_reference_p1_heun_equals_release_0_1(engines, monkeypatch):
    """Every column of P1 with Heun's step (the reference integrator, kept by name) against
    release 0.1's: the text columns equal, thrust, speeds and estimated thrust within the
    budget-derived bounds of tests/golden_compare.py (compare_heun_01: 0.3's gas-property
    first guesses move Heun's run by about 1e-8, identity with 0.1 is not the criterion)."""
    from turbotrack.engine import tstep

    monkeypatch.setattr(tstep, "DEFAULT_METHOD", "heun")
    old = pd.read_parquet(GOLDEN / "reference_P1.parquet")
    assert old.attrs["commit"] == GOLDEN_COMMIT
    new = _p1(engines["reference"])
    renamed = {"HPC_SM": "hpc_SM"}  # the only column renamed in 0.2 (element names)
    for c in old.columns:
        if old[c].dtype.kind not in "fiu":
            a = new[renamed.get(c, c)]
            assert (a.astype(str).to_numpy() == old[c].astype(str).to_numpy()).all(), c
    bad = golden_compare.compare_heun_01(new, old, renamed)
    assert not bad, bad
    assert len(old) == len(new) == 1501


def test_reference_p1_equals_release_0_3(engines):
    """Every column of P1 with the default step against release 0.3's golden data: to 1e-9 on
    its platform; elsewhere thrust and speeds by the budget-derived bounds of
    tests/golden_compare.py (2 x 1e-4, estimated thrust 2 x 1e-4 + 2e-5)."""
    from turbotrack.engine import tstep

    assert tstep.DEFAULT_METHOD == "lintrap"
    old = pd.read_parquet(golden_compare.GOLDEN_03 / "reference_P1.parquet")
    assert old.attrs["commit"] == golden_compare.GOLDEN_03_COMMIT
    new = _p1(engines["reference"])
    assert len(old) == len(new) == 1501
    for c in old.columns:
        if old[c].dtype.kind not in "fiu":
            assert (new[c].astype(str).to_numpy() == old[c].astype(str).to_numpy()).all(), c
    _, bad = golden_compare.compare_03(new, old)
    assert not bad, bad
    # and, on any platform, within the budget-derived bounds of release 0.1's (Heun's) run
    assert not golden_compare.compare_budget(new, pd.read_parquet(GOLDEN / "reference_P1.parquet"))


# ------------------------------------------------------------------ conservation on any engine
def conservation(engine, p):
    """Relative errors of the mass, energy (per element) and shaft power balances of a point."""
    a = engine.arch
    st = {s: p.station(s) for s in a.stations}
    hh = {s: h(v["Tt_K"], v["FAR"]) for s, v in st.items()}
    W = {s: v["W_kg_s"] for s, v in st.items()}
    errs = {}
    for e in a.elements:
        # bleed ports leave it, the ports whose air it takes in enter it
        ins = (*e.st_in, *(pt.station for pt in e.inflows))
        outs = (*e.st_out, *(pt.station for pt in e.ports))
        if e.kind.type == "inlet":
            continue
        fuel = p.output(e.name + "_Wf") if e.kind.type in ("burner", "afterburner") else 0.0
        w_in = sum(W[s] for s in ins)
        errs[e.name + ":mass"] = (sum(W[s] for s in outs) - w_in - fuel) / w_in
        e_in = sum(W[s] * hh[s] for s in ins)
        e_out = sum(W[s] * hh[s] for s in outs)
        if e.kind.type == "compressor":
            errs[e.name + ":energy"] = (e_out - e_in) / p.output(e.name + "_pwr") - 1.0
        elif e.kind.type == "turbine":
            errs[e.name + ":energy"] = (e_in - e_out) / p.output(e.name + "_pwr") - 1.0
        elif e.kind.type in ("burner", "afterburner"):
            if fuel > 0:
                errs[e.name + ":energy"] = (e_out - e_in) / (
                    e.p["eff"] * fuel * e.p["LHV_J_kg"]
                ) - 1.0
        else:
            errs[e.name + ":energy"] = (e_out - e_in) / e_in
        if e.kind.type == "nozzle":
            errs[e.name + ":capacity"] = p.output(e.name + "_Wcap") / w_in - 1.0
    for sh in a.shafts:
        comp = sum(
            p.output(n + "_pwr") for n in sh.elements if a.element(n).kind.type == "compressor"
        )
        turb = sum(p.output(n + "_pwr") for n in sh.elements if a.element(n).kind.type == "turbine")
        errs[sh.name + ":power"] = (turb * sh.mech_eff - comp) / comp
    return errs


POINTS = [
    dict(alt_m=0.0, mach=0.0, n1=1.0),
    dict(alt_m=0.0, mach=0.0, n1=0.85),
    dict(alt_m=5000.0, mach=0.6, n1=0.95),
    dict(alt_m=10000.0, mach=0.8, n1=0.98),
    dict(alt_m=3000.0, mach=0.3, n1=0.9, health={"hpc_eff": -0.02, "hpt_flow": 0.01}),
]


@pytest.mark.parametrize("name", ["turbojet", "hbtf", "reference"])
def test_conservation_at_five_points(engines, name):
    e = engines[name]
    for case in POINTS:
        case = dict(case)
        if "health" in case and name == "turbojet":
            case["health"] = {"comp_eff": -0.02, "turb_flow": 0.01}
        p = e.trim(**case)
        errs = conservation(e, p)
        worst = max(errs, key=lambda k: abs(errs[k]))
        assert abs(errs[worst]) < 1e-6, (name, case, worst, errs[worst])


@pytest.mark.parametrize("name", ["turbojet", "hbtf"])
def test_trim_at_design_inputs_reproduces_design(engines, name):
    e = engines[name]
    d = e.design_point
    start = e.trim(0.0, 0.0, n1=0.9)
    p = e.trim(0.0, 0.0, wf=d.output("Wf"), guess=start)
    assert p.solver.converged and p.solver.iterations > 0
    for s in e.arch.stations:
        for k in ("Pt_Pa", "Tt_K", "W_kg_s"):
            assert p.station(s)[k] == pytest.approx(d.station(s)[k], rel=1e-6), (s, k)
    assert p.Fn == pytest.approx(d.Fn, rel=1e-6)


def test_packaged_design_numbers(engines):
    tj = engines["turbojet"].design_point
    assert tj.Fn == pytest.approx(52489.0, rel=1e-9)  # sized to the thrust target
    assert tj.T4 == pytest.approx(1316.67, rel=1e-9)
    assert tj.comp_PR == pytest.approx(13.5, rel=1e-9)
    assert tj.N == pytest.approx(8070.0)
    assert tj.station("4")["Pt_Pa"] / tj.station("3")["Pt_Pa"] == pytest.approx(0.97)
    assert 60.0 < tj.W2 < 75.0 and 0.75 < tj.TSFC * 1e6 / 28.3255 < 0.95  # lbm/(lbf h)
    assert tj.output("nozzle_choked") == 1.0
    hb = engines["hbtf"].design_point
    assert hb.BPR == pytest.approx(5.5) and hb.fan_PR == pytest.approx(1.7)
    opr = hb.station("3")["Pt_Pa"] / hb.station("2")["Pt_Pa"]
    assert opr == pytest.approx(28.0, rel=2e-3)
    assert hb.T4 == pytest.approx(1650.0)
    assert 100e3 < hb.Fn < 140e3 and 0.33 < hb.TSFC * 1e6 / 28.3255 < 0.42


def test_cd_nozzle_expands_to_ambient_at_design(engines):
    e = engines["turbojet"]
    d = e.design_point
    assert d.output("nozzle_Ps_exit") == pytest.approx(101325.0, rel=1e-6)
    assert d.output("nozzle_M_exit") > 1.0
    # off design (lower power) the fixed exit area over-expands the jet: exit pressure below ambient
    p = e.trim(0.0, 0.0, n1=0.9)
    assert p.output("nozzle_Ps_exit") < 101325.0 and p.output("A8") == pytest.approx(d.output("A8"))


@pytest.mark.parametrize("name", ["turbojet", "hbtf"])
def test_envelope_sweep_converges_or_names_the_reason(engines, name):
    e = engines[name]
    counts = {}
    machs = (0.0, 0.4, 0.8, 1.2) if name == "turbojet" else (0.0, 0.3, 0.6, 0.85)
    for alt in (0.0, 3000.0, 6000.0, 9000.0, 11000.0):
        for mach in machs:
            for n1 in (1.0, 0.9, 0.8):
                with warnings.catch_warnings(record=True) as w:
                    warnings.simplefilter("always")
                    try:
                        p = e.trim(alt, mach, n1=n1)
                        assert np.isfinite(p.Fn) and p.solver.converged
                        key = (
                            "warned"
                            if any(issubclass(x.category, OffMapWarning) for x in w)
                            else "converged"
                        )
                    except TurbotrackError as exc:
                        assert str(exc).startswith("trim at H"), str(exc)
                        key = type(exc).__name__
                counts[key] = counts.get(key, 0) + 1
    assert sum(counts.values()) == 60
    assert counts.get("converged", 0) >= 40, counts


# ------------------------------------------------------------------ transients and filters
def test_turbojet_fuel_step_and_throttle_chop(engines):
    e = engines["turbojet"]
    d = e.design_point
    sim = TransientEngine(e, d)
    wf0 = d.output("Wf")
    sim.set_inputs(wf=0.9 * wf0)  # fuel step down 10 %
    n = []
    for _ in range(150):
        sim.advance()
        n.append(sim.N1)
    q = e.trim(0.0, 0.0, wf=0.9 * wf0)
    assert n[-1] == pytest.approx(q.N, rel=1e-4)  # settles on the trim
    assert n[5] < d.N and np.all(np.diff(n) <= 1e-9)  # a monotone first-order fall
    chop = Profile((0.0, 1.0, 1.2), (70.0, 70.0, 40.0))
    res = run_scenario(
        load_scenario("turbojet_P1").with_changes(estimators=(), pla=chop, duration_s=8.0)
    )
    assert res["N"][-1] < 0.93 * res["N"][0]  # the chop to PLA 40 slows the spool
    assert np.all(res["comp_SM"] > 0.0)


@pytest.mark.parametrize("scenario", ["turbojet_P1", "hbtf_P1"])
def test_ktf_and_ctf_track_the_steps(scenario):
    res = run_scenario(load_scenario(scenario))
    fn = res["Fn"]
    change = abs(fn[-1] / fn[0] - 1.0)
    assert change > 5e-4  # the steps move the true thrust
    for est in ("KTF", "CTF"):
        err = abs(res[f"Fn_{est}"][-1] / fn[-1] - 1.0)
        assert err < 0.2 * change, (est, err, change)  # each filter removes > 80 % of the change
    tuners = [n for n in res.signals if n.startswith("CTF_") and n.endswith("_eff")]
    assert len(tuners) >= 2


# ------------------------------------------------------------------ bad definitions
@pytest.mark.parametrize(
    "edit,message",
    [
        (
            lambda t: t.replace('out = "6c"', 'out = "6x"'),
            r"element 'mixer' \(mixer\) is not connected: its inlet station '6c' is fed by no element",
        ),
        (
            lambda t: t.replace('in = "13"\nout = "16"', 'in = "13"\nout = "3"'),
            r"station '3' is fed twice: by element 'hpc' and by element 'bypass_duct'",
        ),
        (
            lambda t: t.replace('elements = ["hpc", "hpt"]', 'elements = ["hpc"]').replace(
                'elements = ["fan", "lpt"]', 'elements = ["fan", "lpt", "hpt"]'
            ),
            r"shaft 'hp': no turbine on it",
        ),
        (
            lambda t: t.replace('map = "hpt1269"', 'map = "maps/nosuch.json"'),
            r"element 'hpt' \(turbine\): map 'maps/nosuch.json'",
        ),
        (
            lambda t: t.replace('type = "afterburner"', 'type = "reheat"'),
            r"element 'afterburner': unknown type 'reheat' \(allowed: ",
        ),
        (
            lambda t: t.replace('in = "5"\nout = "6c"', 'in = "5x"\nout = "6c"'),
            r"element 'core_duct' \(duct\) is not connected: its inlet station '5x' is fed by no element",
        ),
    ],
)
def test_bad_definitions_name_the_element_and_field(tmp_path, edit, message):
    text = edit(packaged_engine_text("reference"))
    f = tmp_path / "e.toml"
    f.write_text(text)
    with pytest.raises(EngineDefinitionError, match=message):
        EngineModel(f)


def test_map_paths_resolve_relative_to_the_definition(tmp_path):
    import shutil
    from importlib import resources

    (tmp_path / "maps").mkdir()
    src = resources.files("turbotrack.maps").joinpath("data", "hpt1269.json")
    shutil.copy(str(src), tmp_path / "maps" / "my_hpt.json")
    f = tmp_path / "e.toml"
    f.write_text(
        packaged_engine_text("reference").replace('map = "hpt1269"', 'map = "maps/my_hpt.json"')
    )
    e = EngineModel(f)
    assert e.design_point.Fn == pytest.approx(EngineModel().design_point.Fn, rel=1e-12)


def test_output_registry_lists_names_with_units(engines):
    e = engines["reference"]
    names = {n: u for n, u, _ in e.outputs()}
    for n, u in (
        ("Fn", "N"),
        ("N1", "rpm"),
        ("Pt3", "Pa"),
        ("Tt4", "K"),
        ("fan_SM", "-"),
        ("hpc_pwr", "W"),
        ("Ps6c", "Pa"),
        ("M6", "-"),
        ("W2", "kg/s"),
    ):
        assert names[n] == u, n
    p = e.design_point
    assert "Tt45" in dir(p) and "T46" in dir(p)
    assert p.T46 == p.Tt5 == p.station("5")["Tt_K"]
    with pytest.raises(AttributeError):
        _ = p.no_such_output
    arch = p.to_dict()["architecture"]
    assert [x["type"] for x in arch][:3] == ["inlet", "compressor", "splitter"]
    assert parse_engine(packaged_engine_text("hbtf"), "h.toml").arch.health_names[:4] == (
        "fan_eff",
        "fan_flow",
        "lpc_eff",
        "lpc_flow",
    )


# ------------------------------------------------------------------ command line
def test_cli_engine_and_trim_targets(capsys, tmp_path):
    from turbotrack.cli import main

    assert main(["design", "--engine", "hbtf", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["BPR"] == pytest.approx(5.5) and {"N1_rpm", "N2_rpm", "T4_K"} <= set(d)
    assert [x["name"] for x in d["architecture"]][:3] == ["inlet", "fan", "splitter"]
    assert (
        main(
            ["trim", "--engine", "turbojet", "--alt", "0", "--mach", "0", "--fn", "40000", "--json"]
        )
        == 0
    )
    t = json.loads(capsys.readouterr().out)
    assert t["Fn_N"] == pytest.approx(40000.0, rel=1e-8) and t["converged"]
    assert "A8_m2" not in t and t["N_rpm"] < 8070.0
    for flag, value, key in (("--n2", "0.98", "N2_rpm"), ("--t5", "1000", "T5_K")):
        assert main(["trim", "--alt", "0", "--mach", "0", flag, value, "--json"]) == 0
        r = json.loads(capsys.readouterr().out)
        if key == "N2_rpm":
            assert r[key] == pytest.approx(0.98 * 13500.0)
        else:
            assert r["stations"]["5"]["Tt_K"] == pytest.approx(1000.0)
    assert main(["trim", "--engine", "turbojet", "--alt", "0", "--mach", "0", "--n2", "0.9"]) == 2
    assert "one shaft" in capsys.readouterr().err
    assert main(["design", "--engine", str(tmp_path / "none.toml")]) == 2
    assert "cannot read engine file" in capsys.readouterr().err
    out = tmp_path / "tj"
    assert main(["simulate", "turbojet_P1", "--out", str(out), "--no-progress"]) == 0
    assert (out / "turbojet_P1.parquet").is_file()


def test_cli_studies_on_other_engines(capsys, tmp_path):
    from turbotrack.cli import main

    assert (
        main(
            [
                "paper",
                "--quick",
                "--engine",
                "turbojet",
                "--out",
                str(tmp_path / "p"),
                "--no-progress",
            ]
        )
        == 2
    )
    assert "lacks sensor N1" in capsys.readouterr().err
    assert main(["study", "B3", "--quick", "--engine", "hbtf", "--out", str(tmp_path / "s")]) == 0
    doc = json.loads((tmp_path / "s" / "B3.json").read_text())
    assert doc["rows"] and not any(r.get("error") for r in doc["rows"])
    assert (
        main(
            [
                "montecarlo",
                "P1",
                "--engine",
                "hbtf",
                "--runs",
                "2",
                "--workers",
                "1",
                "--scatter",
                "0.002",
                "--out",
                str(tmp_path / "mc"),
                "--no-progress",
            ]
        )
        == 0
    )
    rows = pd.read_csv(tmp_path / "mc" / "runs.csv")
    assert len(rows) == 2 and "h_lpc_eff" in rows and rows["error"].isna().all()


def test_control_table_sets_the_limits(tmp_path):
    from turbotrack.control.baseline import SpeedController

    text = packaged_engine_text("reference")
    e = EngineModel(parse_engine(text.replace("n2_max = 1.04", "n2_max = 1.02"), "c.toml"))
    assert SpeedController(e).n2_max == pytest.approx(1.02 * 13500.0)
    with pytest.raises(EngineDefinitionError, match=r"unknown field \[control\] gain"):
        parse_engine(text.replace("kp = 6.0", "gain = 6.0"), "c.toml")
    with pytest.raises(EngineDefinitionError, match=r"\[control\] t5_max = 2.0 .* outside"):
        parse_engine(text.replace("t5_max = 1.08", "t5_max = 2.0"), "c.toml")
    with pytest.raises(EngineDefinitionError, match="no variable-area nozzle"):
        parse_engine(packaged_engine_text("turbojet") + "a8_open_at_idle = 0.1\n", "t.toml")


def test_bpr_from_the_mixer_static_pressure_balance():
    """Given mixer entry areas and BPR = "mixer", sizing finds the bypass ratio that balances the
    static pressures: with the reference engine's own areas it is the reference's 0.6."""
    ref = EngineModel()
    a = ref.design_areas()
    text = (
        packaged_engine_text("reference")
        .replace("BPR = 0.6           # design bypass ratio", 'BPR = "mixer"')
        .replace("core_mach = 0.4", f"A_core_m2 = {a['A6c']!r}\nA_bypass_m2 = {a['A16']!r}")
    )
    e = EngineModel(parse_engine(text, "m.toml"))
    assert e.design_point.BPR == pytest.approx(0.6, rel=1e-10)
    assert e.design_point.Fn == pytest.approx(ref.design_point.Fn, rel=1e-10)
    with pytest.raises(EngineDefinitionError, match="give either core_mach"):
        EngineModel(
            parse_engine(
                text.replace('BPR = "mixer"', "BPR = 0.6").replace(
                    f"A_core_m2 = {a['A6c']!r}", f"A_core_m2 = {a['A6c']!r}\ncore_mach = 0.4"
                ),
                "m.toml",
            )
        )
    with pytest.raises(EngineDefinitionError, match="no bypass ratio in"):
        EngineModel(
            parse_engine(
                text.replace(f"A_bypass_m2 = {a['A16']!r}", "A_bypass_m2 = 0.001"), "m.toml"
            )
        )


def test_docs_output_tables_are_current(engines):
    """docs/outputs.md lists every output of each packaged engine with its unit (regenerate it
    with docs/make_outputs_table.py when the registry changes)."""
    text = (Path(__file__).parents[1] / "docs" / "outputs.md").read_text()
    for name, e in engines.items():
        section = text.split(f"## {name}:")[1].split("\n## ")[0]
        for out, unit, _ in e.outputs():
            assert f"| `{out}` | {unit} |" in section, (name, out)
