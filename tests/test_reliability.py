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
    code, err = _run(capsys, ["trim", "--alt", "0", "--mach", "0", "--n1", "0.9",
                              "--health", "fan_eff=-0.01", "--health", "fan_eff=-0.02"])
    assert code == 2 and "--health fan_eff is given twice" in err
    code, err = _run(capsys, ["trim", "--alt", "nan", "--mach", "0", "--n1", "0.9"])
    assert code == 2 and "alt_m" in err
    with pytest.raises(SystemExit) as ei:
        main(["bench", "--repeats", "0"])
    assert ei.value.code == 2
    assert "outside the allowed range [1, 100]" in capsys.readouterr().err
    code, err = _run(capsys, ["montecarlo", "P1", "--runs", "2", "--noise", "none",
                              "--amplitude", "0.1", "--out", str(tmp_path / "mc")])
    assert code == 2 and "would be ignored" in err
    code, err = _run(capsys, ["montecarlo", "P1", "--runs", "2", "--seed", "-1",
                              "--out", str(tmp_path / "mc")])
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
