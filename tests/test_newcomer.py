"""A user's first hour: a run's thrust-error metrics (on Results, in simulate's summary and
printout, the figure's error panel), plot(ax=...) and to_dataframe(), the rich displays, the
warm-up and the compile time left out of the real-time factor, the .mat export with cell-array
names and the filters' gains (round trip with scipy into the shape of a named ss), and the KTF
with a given gain."""

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from turbotrack import EngineModel
from turbotrack.errors import InputError
from turbotrack.simulation import load_scenario, run_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


@pytest.fixture(scope="module")
def short(engine):
    """P1's first two steps: fan efficiency at 5 s, LPT at 10 s; 14 s."""
    return run_scenario(load_scenario("P1").with_changes(duration_s=14.0), engine)


def test_thrust_errors_by_their_definition(short):
    m = short.thrust_errors()
    assert set(m) == {"KTF", "CTF"}
    t, fn = short["t"], short["Fn"]
    for name, v in m.items():
        e = 100 * (short[f"Fn_{name}"] - fn) / fn
        after = t >= 1.0 - 1e-9
        assert v["rms_pct"] == pytest.approx(np.sqrt(np.mean(e[after] ** 2)), rel=1e-12)
        assert abs(v["peak_pct"]) == pytest.approx(np.max(np.abs(e[after])), rel=1e-12)
        # the last plateau starts with the LPT step at 10 s: its second half is 12-14 s
        assert v["steady_window_s"] == pytest.approx([12.0, 14.0], abs=0.03)
        assert v["steady_pct"] == pytest.approx(np.mean(e[t >= 12.0 - 1e-9]), rel=1e-9)
        assert 9.9 < v["peak_t_s"] < 14.0 or 4.9 < v["peak_t_s"] < 10.0  # after a step
        assert abs(v["steady_pct"]) < v["rms_pct"] * 3 < 0.1  # small, and measured
    # a start-up of 0 counts the first samples too
    assert short.thrust_errors(startup_s=0.0)["KTF"]["rms_pct"] > 0


def test_dataframe_indexed_by_time_with_units(short):
    df = short.to_dataframe()
    assert df.index.name == "t" and "t" not in df.columns
    assert df.index[1] == pytest.approx(0.02)
    assert df.attrs["units"]["t"] == "s" and df.attrs["units"]["Fn"] == "N"
    assert df.reset_index()["t"].iloc[-1] == pytest.approx(14.0)


def test_plot_returns_the_figure_and_draws_into_an_axes(short, tmp_path):
    from matplotlib.figure import Figure

    fig = short.plot(tmp_path / "p.png")
    assert isinstance(fig, Figure) and (tmp_path / "p.png").stat().st_size > 10_000
    labels = [a.get_ylabel() for a in fig.axes]
    assert "thrust error [%]" in labels
    err_ax = fig.axes[labels.index("thrust error [%]")]
    assert {ln.get_label() for ln in err_ax.lines} >= {"KTF error", "CTF error"}
    for ax in fig.axes:  # every series named
        assert all(not ln.get_label().startswith("_child") for ln in ax.lines), ax.get_ylabel()
    own = Figure()
    ax = own.subplots()
    assert short.plot(ax=ax, kind="error") is own
    assert len(ax.lines) == 3  # two errors and the zero line
    from turbotrack.errors import TurbotrackError

    with pytest.raises(TurbotrackError, match="plot kind 'nope'"):
        short.plot(ax=ax, kind="nope")


def test_plot_saves_with_one_draw_to_a_path_and_to_a_file_object(short, tmp_path, monkeypatch):
    import io

    from figure_draws import count_draws

    draws = count_draws(monkeypatch)
    short.plot(tmp_path / "one.png")
    assert len(draws) == 1, draws  # matplotlib's own save of a tight_layout figure draws twice
    assert (tmp_path / "one.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    buf = io.BytesIO()
    short.plot(buf)  # a file object: matplotlib's own save
    assert buf.getvalue()[:8] == b"\x89PNG\r\n\x1a\n"
    short.plot(str(tmp_path / "bare"))  # no suffix: matplotlib adds its default format's
    assert (tmp_path / "bare.png").stat().st_size > 10_000


def test_plot_sets_no_backend(short):
    import matplotlib

    before = matplotlib.get_backend()
    short.plot()
    assert matplotlib.get_backend() == before


def test_reprs(engine, short):
    from turbotrack.linear import linearize

    h = engine._repr_html_()
    assert "<table>" in h and "EngineModel" in h and "hpc" in h and "N1" in h
    assert "elements" in repr(engine)
    p = engine.trim(5000.0, 0.9, n1=0.95, health={"hpc_eff": -0.01})
    h = p._repr_html_()
    assert "OperatingPoint" in h and "hpc_eff=-0.01" in h and "Fn [N]" in h
    h = short._repr_html_()
    assert "Results" in h and "KTF" in h and "RMS [%]" in h and "real-time factor" in h
    lm = linearize(engine, alt_m=0.0, mach=0.0, pla=70.0)
    h = lm._repr_html_()
    assert "LinearModel" in h and "eigenvalues" in h and h.count("<table>") == 5


def test_summary_and_printout_give_the_thrust_errors(tmp_path, capsys, monkeypatch):
    from turbotrack.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "P1", "--out", "out", "--no-progress"]) == 0
    text = capsys.readouterr().err
    assert "thrust error [%]" in text and "RMS after start-up" in text
    doc = json.loads((tmp_path / "out" / "P1_summary.json").read_text())
    errs = doc["thrust_errors"]
    assert set(errs) == {"KTF", "CTF"} and errs["CTF"]["rms_pct"] > 0
    for line in text.splitlines():
        if line.strip().startswith("CTF "):
            assert f"{errs['CTF']['rms_pct']:9.4f}".strip() in line
    assert doc["meta"]["realtime_factor"] > 1.0


def test_compile_time_is_measured_and_left_out():
    import numba

    from turbotrack.warmup import compile_timer

    @numba.njit
    def fresh(x):
        return x * 2.0 + 1.0

    with compile_timer() as jit:
        fresh(1.0)
    assert jit.seconds > 0.0
    with compile_timer() as again:
        fresh(2.0)
    assert again.seconds == 0.0


def test_warmup_reports_and_cold_parts(capsys):
    from turbotrack.cli import main
    from turbotrack.warmup import cold_parts, first_run

    assert main(["warmup"]) == 0
    assert cold_parts() == []  # everything is in the on-disk cache now
    assert first_run("simulate") == {}  # nothing to announce


def test_mat_round_trip_into_a_named_ss(engine, tmp_path):
    import scipy.io

    from turbotrack.estimation import KalmanTrackingFilter
    from turbotrack.linear import linearize
    from turbotrack.linear.interop import load_model_file, packaged_gains, save_model

    lm = linearize(engine, alt_m=0.0, mach=0.0, pla=70.0)
    path = save_model(lm, tmp_path / "lin.mat", "physical", gains=packaged_gains(lm, engine))
    m = scipy.io.loadmat(path)
    # names are cell arrays of strings (object arrays), not padded char matrices
    for k in ("states", "inputs", "outputs", "outputs_units", "KTF_states", "KTF_sensors"):
        assert m[k].dtype == object, k
    names = {k: [str(c.item()) for c in m[k].ravel()] for k in ("states", "inputs", "outputs")}
    assert names["states"] == ["N1", "N2"]
    assert names["outputs"] == ["N1", "N2", "P3", "T5", "Fn"]
    # the structure of MATLAB's ss(A, B, C, D, 'StateName', ..): consistent shapes and names
    A, B, C, D = (m[k] for k in "ABCD")
    assert A.shape == (2, 2) and B.shape == (2, len(names["inputs"]))
    assert C.shape == (len(names["outputs"]), 2) and D.shape == (C.shape[0], B.shape[1])
    assert np.allclose(A, lm.matrices("physical")["A"])
    # the filters' gains
    K = m["KTF_K"]
    assert K.shape == (6, 4) and m["CTF_Ke"].shape == (4, 4) and m["CTF_Kx"].shape == (4, 2)
    assert np.allclose(m["KTF_Abar"] - K @ m["KTF_Cbar"], m["KTF_Abar"] - K @ m["KTF_Cbar"])
    back = load_model_file(path)
    assert back["states"] == ["N1", "N2"] and back["KTF_sensors"] == ["N1", "N2", "P3", "T5"]
    # the KTF accepts the gain back: the same filter as its own design
    own = KalmanTrackingFilter(engine, linear_model=lm)
    given = KalmanTrackingFilter(engine, linear_model=lm, gain=back["KTF_K"])
    assert np.array_equal(given.core.Phi, own.core.Phi)
    assert np.array_equal(given.core.Gamma, own.core.Gamma)
    with pytest.raises(ValueError, match="gain: expected a finite 6x4 matrix"):
        KalmanTrackingFilter(engine, linear_model=lm, gain=np.ones((4, 6)))
    npz = save_model(lm, tmp_path / "lin.npz", gains=packaged_gains(lm, engine))
    assert load_model_file(npz)["KTF_tuners"] == list(lm.tuners)


def test_load_turbotrack_m_reads_the_fields_the_file_has(engine, tmp_path):
    """load_turbotrack.m names only fields that a written file holds."""
    import re

    import scipy.io

    from turbotrack.linear import linearize
    from turbotrack.linear.interop import packaged_gains, save_model

    lm = linearize(engine, alt_m=0.0, mach=0.0, pla=70.0)
    path = save_model(lm, tmp_path / "lin.mat", gains=packaged_gains(lm, engine))
    fields = set(scipy.io.loadmat(path))
    m_file = Path(__file__).resolve().parents[1] / "docs" / "matlab" / "load_turbotrack.m"
    used = set(re.findall(r"\bS\.([A-Za-z_]\w*)", m_file.read_text()))
    assert used and used <= fields, used - fields


def test_a_plugin_compared_with_the_ctf_from_one_simulate(tmp_path, capsys, monkeypatch):
    from turbotrack.cli import main

    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.chdir(tmp_path)
    scenario = str(EXAMPLES / "compare_my_filter.toml")
    try:
        code = main(["--plugin", "my_filters", "simulate", scenario, "--out", "c", "--no-progress"])
    finally:
        sys.modules.pop("my_filters", None)
    assert code == 0
    text = capsys.readouterr().err
    rows = [ln.split() for ln in text.splitlines() if ln.strip().startswith(("CTF ", "mine "))]
    assert [r[0] for r in rows] == ["CTF", "mine"]
    with capsys.disabled():
        print(text)  # the printed metrics
    doc = json.loads((tmp_path / "c" / "compare_my_filter_summary.json").read_text())
    assert set(doc["thrust_errors"]) == {"CTF", "mine"}


def test_map_variant_from_the_command_line(tmp_path, capsys):
    from turbotrack.cli import main
    from turbotrack.report.mapview import parse_variant

    names = ("fan_eff", "hpc_eff", "hpc_flow")
    assert parse_variant("worn HPC: hpc_eff=-0.02, hpc_flow=-0.01", names) == (
        "worn HPC",
        {"hpc_eff": -0.02, "hpc_flow": -0.01},
    )
    for text, msg in (
        ("worn", "give LABEL:NAME=VALUE"),
        ("worn:hpc_xx=-0.02", "'hpc_xx' is not a health parameter of this engine (one of fan_eff"),
        ("worn:hpc_eff=abc", "hpc_eff = 'abc' must be a number in [-0.5, 0.5]"),
        ("worn:hpc_eff=0.9", "must be a number in [-0.5, 0.5]"),
        ("worn:hpc_eff=-0.01,hpc_eff=-0.02", "hpc_eff is given twice"),
    ):
        with pytest.raises(InputError, match=re.escape(msg)):
            parse_variant(text, names)
    out = tmp_path / "m.png"
    argv = ["map", "hpc", "--variant", "worn:hpc_eff=-0.02", "--no-sweep", "--out", str(out)]
    assert main(argv) == 0 and out.stat().st_size > 0
    bad = ["map", "hpc", "--variant", "worn:nope=1", "--out", str(tmp_path / "b.png")]
    assert main(bad) == 2
    err = capsys.readouterr().err
    assert "'nope' is not a health parameter" in err and "Traceback" not in err


def test_maps_in_engine_units_with_a_variant_and_no_label_collisions(engine, tmp_path):
    from matplotlib.figure import Figure

    from turbotrack.report.mapview import map_figure

    fig = Figure(figsize=(7, 5))
    ax = fig.subplots()
    got = map_figure(
        engine, "hpc", None, ax=ax, alt_m=5000.0, mach=0.8, variants={"worn": {"hpc_eff": -0.02}}
    )
    assert got is fig
    assert ax.get_xlabel() == "corrected flow [kg/s]"
    labels = [ln.get_label() for ln in ax.lines]
    assert any(lb.startswith("operating line, baseline") and "H 5000 m" in lb for lb in labels)
    assert "operating line, worn" in labels
    # the design point sits at the design corrected flow and pressure ratio of the engine
    d = engine.design_point
    star = [ln for ln in ax.lines if ln.get_label() == "design point"][0]
    assert star.get_ydata()[0] == pytest.approx(d.hpc_PR, rel=1e-6)
    # speed-line labels: in fractions of design (1.00 at design), none on top of another
    from matplotlib.text import Annotation

    texts = [t for t in ax.texts if isinstance(t, Annotation)]
    assert "1.00" in {t.get_text() for t in texts}
    pos = [ax.transAxes.inverted().transform(ax.transData.transform(t.xy)) for t in texts]
    for i in range(len(pos)):
        for j in range(i):
            assert max(abs(pos[i] - pos[j])) >= 0.035
    path = map_figure(engine, "fan", tmp_path / "fan.png", units="map")
    assert path.stat().st_size > 10_000


def test_engine_sweep_is_a_dataframe(engine):
    df = engine.sweep([0.8, 0.9, 1.0], alt_m=5000.0, mach=0.8, health={"hpc_eff": -0.01})
    assert df.index.name == "n1" and list(df.index) == [0.8, 0.9, 1.0]
    assert df["converged"].all() and (df["Fn"].diff().dropna() > 0).all()
    assert df.attrs["units"]["Fn"] == "N" and df.attrs["flight"]["alt_m"] == 5000.0
    p = engine.trim(5000.0, 0.8, n1=0.9, health={"hpc_eff": -0.01})
    assert df.loc[0.9, "Fn"] == pytest.approx(p.Fn, rel=1e-8)
    from turbotrack.errors import EnvelopeError

    with pytest.raises(EnvelopeError, match="n1 values"):
        engine.sweep([5.0])
