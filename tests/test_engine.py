"""Steady-state engine model: design, trim, conservation, hand calculations, health, envelope."""

import math
import warnings

import numpy as np
import pytest

from turbotrack import (
    EngineDefinitionError,
    EngineModel,
    EnvelopeError,
    MatchingError,
    load_engine,
    parse_engine,
)
from turbotrack.engine.components import compressor, nozzle_convergent
from turbotrack.engine.definition import reference_engine_text
from turbotrack.gas.thermo import cp, gas_R, h


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


def _st(p, s):
    return p.station(s)


def test_design_point_is_plausible(engine):
    d = engine.design_point.to_dict()
    assert 65e3 <= d["Fn_N"] <= 85e3
    assert 19e-6 <= d["TSFC_kg_N_s"] <= 24e-6  # 19-24 g/(kN s)
    assert 700 <= d["stations"]["3"]["Tt_K"] <= 850
    assert d["W2_kg_s"] == pytest.approx(100.0, rel=1e-12)
    assert d["BPR"] == pytest.approx(0.6, rel=1e-12)
    assert d["T4_K"] == pytest.approx(1600.0, rel=1e-9)
    assert d["fan"]["PR"] == pytest.approx(3.8, rel=1e-12)
    assert d["hpc"]["PR"] == pytest.approx(6.3, rel=1e-12)
    assert d["nozzle"]["choked"]
    assert max(abs(v) for v in engine.design_point.solver.residuals.values()) < 1e-12


def test_trim_at_design_inputs_reproduces_design(engine):
    d = engine.design_point
    start = engine.trim(0.0, 0.0, n1=0.85)  # a distant starting point
    p = engine.trim(0.0, 0.0, wf=d.WF, a8=d.A8, guess=start)
    assert p.solver.converged and p.solver.iterations > 0
    for name in ("FN", "FG", "N1", "N2", "BPR", "FAN_PR", "HPC_PR", "HPT_PR", "LPT_PR"):
        assert getattr(p, name) == pytest.approx(getattr(d, name), rel=1e-6), name
    for s in engine.arch.stations:
        for k in ("Pt_Pa", "Tt_K", "W_kg_s"):
            assert _st(p, s)[k] == pytest.approx(_st(d, s)[k], rel=1e-6), (s, k)
    # and from the generic cold guess
    q = engine.trim(0.0, 0.0, wf=d.WF * 1.0)
    assert q.FN == pytest.approx(d.FN, rel=1e-6)


def _conservation(engine, p):
    """Relative errors of the mass, energy and power balances of one point."""
    a = engine.arch
    W = {s: _st(p, s)["W_kg_s"] for s in a.stations}
    T = {s: _st(p, s)["Tt_K"] for s in a.stations}
    F = {s: _st(p, s)["FAR"] for s in a.stations}
    burner, ab = a.element("burner"), a.element("afterburner")
    errs = {}
    # mass
    errs["split"] = (W["13"] + W["3"] - W["21"]) / W["21"]
    errs["burner_mass"] = (W["4"] - W["3"] - p.WF) / W["4"]
    errs["mixer_mass"] = (W["6"] - W["6c"] - W["16"]) / W["6"]
    errs["ab_mass"] = (W["7"] - W["6"] - p.WFAB) / W["7"]
    errs["nozzle_mass"] = (p.nozzle_Wcap - W["7"]) / W["7"]
    errs["far4"] = F["4"] * W["3"] / p.WF - 1.0
    # energy, component by component
    hh = lambda s: h(T[s], F[s])
    errs["fan_energy"] = (W["2"] * (hh("21") - hh("2")) - p.FAN_PWR) / p.FAN_PWR
    errs["hpc_energy"] = (W["3"] * (hh("3") - hh("21")) - p.HPC_PWR) / p.HPC_PWR
    errs["burner_energy"] = (W["4"] * hh("4") - W["3"] * hh("3")) / (
        burner.p["eff"] * p.WF * burner.p["LHV_J_kg"]
    ) - 1.0
    errs["hpt_energy"] = (W["4"] * (hh("4") - hh("45")) - p.HPT_PWR) / p.HPT_PWR
    errs["lpt_energy"] = (W["45"] * (hh("45") - hh("5")) - p.LPT_PWR) / p.LPT_PWR
    errs["mixer_energy"] = (W["6"] * hh("6") - W["6c"] * hh("6c") - W["16"] * hh("16")) / (
        W["6"] * hh("6")
    )
    if p.WFAB > 0:
        errs["ab_energy"] = (W["7"] * hh("7") - W["6"] * hh("6")) / (
            ab.p["eff"] * p.WFAB * ab.p["LHV_J_kg"]
        ) - 1.0
    else:
        errs["ab_energy"] = (T["7"] - T["6"]) / T["6"]
    errs["lp_shaft"] = (p.LPT_PWR * a.shafts[0].mech_eff - p.FAN_PWR) / p.FAN_PWR
    errs["hp_shaft"] = (p.HPT_PWR * a.shafts[1].mech_eff - p.HPC_PWR) / p.HPC_PWR
    errs["hpc_flow"] = (W["3"] - W["21"] / (1 + p.BPR)) / W["3"]
    errs["hpt_flow"] = (p.HPT_WMAP - W["4"]) / W["4"]
    errs["lpt_flow"] = (p.LPT_WMAP - W["45"]) / W["45"]
    errs["mixer_ps"] = (p.PS16 - p.PS6C) / p.PS6C
    # mixer momentum (constant area): Ps A + W V conserved
    areas = engine.design_areas()
    a6c, a16 = areas["A6c"], areas["A16"]
    imp_in = p.PS6C * a6c + W["6c"] * p.V6C + p.PS16 * a16 + W["16"] * p.V16
    imp_out = p.PS6 * (a6c + a16) + W["6"] * p.V6
    errs["mixer_momentum"] = imp_out / imp_in - 1.0
    return errs


@pytest.mark.parametrize(
    "case",
    [
        dict(alt_m=0.0, mach=0.0, n1=1.0),
        dict(alt_m=5000.0, mach=1.0, n1=0.95),
        dict(alt_m=11000.0, mach=0.8, n1=0.8),
        dict(alt_m=0.0, mach=0.5, t4=1400.0),
        dict(
            alt_m=3000.0,
            mach=0.6,
            n1=1.0,
            wfab=1.5,
            a8=0.26,
            health={"hpc_eff": -0.02, "lpt_flow": 0.01},
        ),
    ],
)
def test_conservation(engine, case):
    p = engine.trim(**case)
    assert p.solver.converged
    errs = _conservation(engine, p)
    bad = {k: v for k, v in errs.items() if abs(v) > 1e-6}
    assert not bad, bad


def test_isentropic_compression_hand_calculation():
    """A small pressure ratio at 288 K, where cp is constant to 1e-4: T2/T1 = PR^(R/cp)."""
    from turbotrack.gas.thermo import T_isentropic
    from turbotrack.maps.interp import map_block

    T1, pr = 288.15, 1.2
    T2 = T_isentropic(T1, pr, 0.0)
    cpm = cp(0.5 * (T1 + T2), 0.0)
    closed = T1 * pr ** (gas_R(0.0) / cpm)
    assert T2 == pytest.approx(closed, rel=2e-5)
    # a compressor kernel with efficiency: dh = cp (T2s - T1) / eff
    W, Tt_out, Pt_out, dh, PR, eff, *_ = compressor(
        T1,
        101325.0,
        1000.0,
        2.0,
        1.0 / 1000.0,
        1.0,
        1.0,
        1.0,
        0.0,
        0.0,
        map_block(_flat_compressor_map(pr, 0.8)),
        0,
        1.0,
        0.0,  # d_pts given, as the cycle gives it: an omitted default is a second compiled copy
    )
    assert PR == pytest.approx(pr, rel=1e-12) and eff == pytest.approx(0.8, rel=1e-12)
    assert dh == pytest.approx(cpm * (closed - T1) / 0.8, rel=1e-4)


def _flat_compressor_map(pr, eff):
    nc = np.array([0.5, 1.0, 1.5])
    rl = np.array([1.0, 2.0, 3.0])
    one = np.ones((3, 3))
    return (nc, rl, one * 10.0, one * pr, one * eff)


def test_choked_nozzle_hand_calculation():
    """Cold air (300 K) where gamma = 1.4: W = A Pt / sqrt(R Tt) sqrt(g) (2/(g+1))^((g+1)/(2(g-1)))."""
    Tt, Pt, A = 300.0, 300e3, 0.1
    W, Fg, Ps, V, choked = nozzle_convergent(Tt, Pt, 0.0, A, 101325.0, 1.0)
    assert choked == 1.0
    R = gas_R(0.0)
    g = cp(275.0, 0.0) / (cp(275.0, 0.0) - R)  # gamma near the throat's static 250 K
    closed = A * Pt / math.sqrt(R * Tt) * math.sqrt(g) * (2 / (g + 1)) ** ((g + 1) / (2 * (g - 1)))
    assert W == pytest.approx(closed, rel=1e-3)
    assert Ps / Pt == pytest.approx((2 / (g + 1)) ** (g / (g - 1)), rel=1e-3)
    assert Fg == pytest.approx(W * V + (Ps - 101325.0) * A, rel=1e-12)


@pytest.mark.parametrize("name", ["fan_eff", "hpc_eff", "hpt_eff", "lpt_eff"])
def test_efficiency_drop_directions(engine, name):
    """A 1 % efficiency drop. At fixed fuel flow: less thrust, lower N1, hotter T5. At fixed N1
    (and fixed A8): more fuel, hotter T4 and T5, worse TSFC. (At fixed N1 the net thrust of this
    mixed-flow engine RISES slightly, +0.4 to +0.55 %: the hotter core raises the mixed-stream
    total pressure ahead of the fixed throat, and a choked nozzle's gross thrust follows Pt7 A8.
    See the closing note of the steady-state issue.)"""
    base = engine.trim(0.0, 0.0, n1=1.0)
    at_wf = engine.trim(0.0, 0.0, wf=base.WF, health={name: -0.01}, guess=base)
    assert at_wf.FN < base.FN
    assert at_wf.N1 < base.N1
    assert _st(at_wf, "5")["Tt_K"] > _st(base, "5")["Tt_K"]
    at_n1 = engine.trim(0.0, 0.0, n1=1.0, health={name: -0.01}, guess=base)
    assert at_n1.WF > base.WF
    assert _st(at_n1, "4")["Tt_K"] > _st(base, "4")["Tt_K"]
    assert _st(at_n1, "5")["Tt_K"] > _st(base, "5")["Tt_K"]
    assert at_n1.TSFC > base.TSFC
    # the gross thrust of the choked nozzle tracks its total pressure
    assert np.sign(at_n1.FG - base.FG) == np.sign(
        _st(at_n1, "7")["Pt_Pa"] - _st(base, "7")["Pt_Pa"]
    )


def test_fn_t4_t5_n2_targets(engine):
    p = engine.trim(2000.0, 0.4, t4=1450.0)
    assert p.T4 == pytest.approx(1450.0, rel=1e-8)
    q = engine.trim(2000.0, 0.4, fn=0.9 * p.FN)
    assert q.FN == pytest.approx(0.9 * p.FN, rel=1e-8)
    r = engine.trim(2000.0, 0.4, t5=1050.0)
    assert _st(r, "5")["Tt_K"] == pytest.approx(1050.0, rel=1e-8)
    n = engine.trim(2000.0, 0.4, n2=0.97)
    assert n.N2 == pytest.approx(0.97 * 13500.0, rel=1e-12)


def test_envelope_grid_converges_or_fails_clearly(engine):
    """H 0-15 km x Ma 0-1.8 x N1 60-100 %: 252 points. Each converges with finite outputs (with an
    OffMapWarning when a map is read beyond its table, but within OFFMAP_MARGIN of the axis
    span), or raises a MatchingError whose message says why (OffMapError beyond the margin,
    naming the component and how far); never a NaN, never a converged point beyond the margin."""
    from turbotrack.engine.model import OFFMAP_MARGIN
    from turbotrack.errors import OffMapError, OffMapWarning
    from turbotrack.errors import SurgeError

    counts = {"converged": 0, "warned": 0, "OffMapError": 0, "SurgeError": 0, "other": 0}
    for alt in np.linspace(0.0, 15000.0, 6):
        for mach in np.linspace(0.0, 1.8, 7):
            for n1 in np.linspace(0.6, 1.0, 6):
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    try:
                        p = engine.trim(alt, mach, n1=n1)
                    except OffMapError as exc:
                        counts["OffMapError"] += 1
                        assert "of the span beyond its table" in str(exc) and " map reads " in str(
                            exc
                        )
                        continue
                    except SurgeError as exc:
                        counts["SurgeError"] += 1
                        assert "beyond its surge line" in str(exc)
                        continue
                    except MatchingError as exc:
                        counts["other"] += 1
                        assert "did not converge" in str(exc) or "mixer" in str(exc)
                        assert exc.result is not None
                        continue
                warned = any(issubclass(w.category, OffMapWarning) for w in caught)
                counts["warned" if warned else "converged"] += 1
                assert p.solver.converged and math.isfinite(p.FN) and p.FN == p.FN
                assert p.N1 == pytest.approx(n1 * 10000.0, rel=1e-12)
                for _name, _code, x, y, mo in engine._offmap(p.out):  # within the margin
                    for v, ax in ((x, mo.arrays()[0]), (y, mo.arrays()[1])):
                        span = ax[-1] - ax[0]
                        assert ax[0] - OFFMAP_MARGIN * span <= v <= ax[-1] + OFFMAP_MARGIN * span
    assert sum(counts.values()) == 252
    # measured: 159 converged, 28 converged with a warning (within the margin), 54 OffMapError
    # (N1 <= 76 % at high Mach and altitude: corrected fan speed far below the map's 0.4 line),
    # 0 SurgeError, 11 other matching failures (the Newton line search stalls)
    assert counts["converged"] + counts["warned"] >= 180, counts


def test_bad_inputs(engine):
    with pytest.raises(EnvelopeError, match="wf"):
        engine.trim(0.0, 0.0, wf=-0.1)
    with pytest.raises(EnvelopeError, match="alt"):
        engine.trim(25000.0, 0.5, n1=0.9)
    with pytest.raises(EnvelopeError, match="mach"):
        engine.trim(0.0, 3.5, n1=0.9)
    with pytest.raises(EnvelopeError, match="mach"):
        engine.trim(0.0, float("nan"), n1=0.9)
    with pytest.raises(EnvelopeError, match="exactly one"):
        engine.trim(0.0, 0.0, n1=0.9, wf=1.0)
    with pytest.raises(EnvelopeError, match="unknown health parameter 'fan_effic'"):
        engine.trim(0.0, 0.0, n1=0.9, health={"fan_effic": -0.01})


def test_engine_file_errors(tmp_path):
    text = reference_engine_text()
    with pytest.raises(
        EngineDefinitionError, match=r"element 'fan' \(compressor\): missing field 'pr'"
    ):
        parse_engine(text.replace("pr = 3.8", ""), "e.toml")
    with pytest.raises(
        EngineDefinitionError,
        match=r"element 'hpc' \(compressor\): eff = 1.5 is outside the allowed range",
    ):
        parse_engine(text.replace("eff = 0.85", "eff = 1.5"), "e.toml")
    with pytest.raises(EngineDefinitionError, match=r"\[design\] W_kg_s = 'lots' is outside"):
        parse_engine(text.replace("W_kg_s = 100.0", 'W_kg_s = "lots"'), "e.toml")
    with pytest.raises(
        EngineDefinitionError, match=r"element 'fan' \(compressor\): unknown field 'colour'"
    ):
        parse_engine(text.replace('map = "axi5"', 'map = "axi5"\ncolour = 1'), "e.toml")
    with pytest.raises(EngineDefinitionError, match="not valid TOML"):
        parse_engine("[fan\npr = ", "e.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('map = "axi5"', 'map = "nosuchmap"'))
    with pytest.raises(EngineDefinitionError, match="element 'fan'.*nosuchmap"):
        EngineModel(bad)
    with pytest.raises(EngineDefinitionError, match="cannot read"):
        load_engine(tmp_path / "missing.toml")


def test_other_engine_from_file(tmp_path):
    f = tmp_path / "bigger.toml"
    f.write_text(reference_engine_text().replace("W_kg_s = 100.0", "W_kg_s = 120.0"))
    e2 = EngineModel(f)
    assert e2.design_point.FN == pytest.approx(1.2 * EngineModel().design_point.FN, rel=1e-9)
