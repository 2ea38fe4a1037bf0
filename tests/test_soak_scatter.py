"""The thermal scatter (effect soak_scatter): each soaking element's soak_tau_s times a factor of
the engine's serial, drawn per fleet engine by the benchmark and from reference-real's own
[scatter] seed, given to the real engine of a run and never to an informed onboard model (only
to the ``full`` oracle)."""

from __future__ import annotations

import numpy as np
import pytest

from turbotrack.benchmark import runs as R
from turbotrack.benchmark.draw import draw_columns, draw_engine
from turbotrack.benchmark.prior import load_prior
from turbotrack.benchmark.suites import FLEET_CONDITIONS
from turbotrack.engine.definition import load_engine, packaged_engine_text, parse_engine
from turbotrack.engine.effects import (
    FIDELITY,
    SOAK_CLIP_SIGMA,
    UNKNOWNS,
    definition_soak_factors,
    soak_elements,
    soak_tau_factors,
)
from turbotrack.engine.model import EngineModel
from turbotrack.engine.soak import METAL_CP
from turbotrack.errors import EngineDefinitionError, ScenarioError
from turbotrack.simulation.runner import run_scenario
from turbotrack.simulation.scenario import parse_scenario

REAL = "reference-real"
SOAKING = ("hpc", "burner", "hpt")


@pytest.fixture(scope="module")
def arch():
    return load_engine(REAL).arch


def _hA(model) -> dict:
    """{element: its design soak_hA} of a sized model's parameters."""
    out = {}
    for e in model.arch.elements:
        if e.p.get("soak_tau_s") is not None:
            out[e.name] = float(model.data.prm[e.po + e.kind.prm.index("soak_hA")])
    return out


def _nominal_hA(arch) -> dict:
    return {
        e.name: e.p["soak_mass_kg"] * METAL_CP / e.p["soak_tau_s"]
        for e in arch.elements
        if e.p.get("soak_tau_s") is not None
    }


def test_factors_are_the_serials_within_the_clip(arch):
    assert tuple(soak_elements(arch)) == SOAKING
    a = soak_tau_factors(arch, 7, 0.2)
    assert a == soak_tau_factors(arch, 7, 0.2)  # deterministic by seed
    assert a != soak_tau_factors(arch, 8, 0.2)
    assert set(a) == set(SOAKING) and len(set(a.values())) == 3
    assert soak_tau_factors(arch, 7, 0.0) == dict.fromkeys(SOAKING, 1.0)
    # z is the same per element whatever the amplitude: factor - 1 scales with tau_std
    b = soak_tau_factors(arch, 7, 0.1)
    assert all(np.isclose(a[n] - 1.0, 2.0 * (b[n] - 1.0)) for n in SOAKING)
    # over many serials: mean 1, 1 sigma tau_std, never beyond the clip
    f = np.array([list(soak_tau_factors(arch, s, 0.2, 2.0).values()) for s in range(400)])
    assert f.min() >= 1.0 - 0.4 - 1e-12 and f.max() <= 1.0 + 0.4 + 1e-12
    assert np.any(np.isclose(f, 1.4)) and np.any(np.isclose(f, 0.6))  # the clip is reached
    assert abs(f.mean() - 1.0) < 0.02 and 0.16 < f.std() < 0.2  # clipped at 2 sigma: 0.88 sigma
    # the definition's own serial: [scatter] seed 2026, soak_tau_std 0.2, 3 sigma
    t = arch.effect_tables["scatter"]
    assert t["soak_tau_std"] == 0.2 and "soak_scatter" in arch.effects
    assert definition_soak_factors(arch) == soak_tau_factors(arch, 2026, 0.2, SOAK_CLIP_SIGMA)
    assert definition_soak_factors(arch, 5) == soak_tau_factors(arch, 5, 0.2)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"tau_std": -0.1}, r"tau_std = -0.1 must be a number in \[0.0, 0.3\]"),
        ({"tau_std": 0.5}, r"tau_std = 0.5 must be a number in \[0.0, 0.3\]"),
        ({"tau_std": 0.2, "clip_sigma": 5.0}, r"tau_std \* clip_sigma = 1 must be < 1"),
        (
            {"tau_std": 0.2, "clip_sigma": 0.5},
            r"clip_sigma = 0.5 must be a number in \[1.0, 10.0\]",
        ),
        ({"tau_std": 0.2, "seed": -1}, r"seed = -1 must be an integer in \[0, 2\^63\)"),
    ],
)
def test_bad_thermal_scatter_is_refused_naming_the_field(arch, kw, match):
    kw = {"seed": 3, **kw}
    with pytest.raises(EngineDefinitionError, match=match):
        soak_tau_factors(arch, kw.pop("seed"), **kw)


def test_the_definitions_table_is_checked():
    text = packaged_engine_text(REAL)
    assert "soak_tau_std = 0.2" in text
    with pytest.raises(
        EngineDefinitionError, match=r"\[scatter\] soak_tau_std = -0.2 .* range \[0.0, 0.3\]"
    ):
        parse_engine(text.replace("soak_tau_std = 0.2", "soak_tau_std = -0.2"), "x.toml")
    off = parse_engine(text.replace("soak_tau_std = 0.2", "soak_tau_std = 0.0"), "x.toml")
    assert "soak_scatter" not in off.arch.effects and definition_soak_factors(off.arch) is None
    # a thermal scatter needs heat soak to act on
    lines = [
        ln for ln in text.splitlines() if not ln.startswith(("soak_mass_kg =", "soak_tau_s ="))
    ]
    with pytest.raises(EngineDefinitionError, match="soak_tau_std: no element has heat soak"):
        parse_engine("\n".join(lines), "x.toml")


def test_the_model_takes_factors_on_its_heat_transfer_only(arch):
    nominal = EngineModel(REAL)
    f = soak_tau_factors(arch, 11, 0.2)
    other = nominal.with_soak_factors(f)
    assert nominal.soak_factors is None and other.soak_factors == f
    assert _hA(nominal) == pytest.approx(_nominal_hA(arch), rel=1e-12)
    assert _hA(other) == pytest.approx({n: _nominal_hA(arch)[n] / f[n] for n in f}, rel=1e-12)
    # the trims are the same (heat soak changes transients only)
    p0, p1 = nominal.trim(5000.0, 0.6, n1=0.9), other.trim(5000.0, 0.6, n1=0.9)
    assert p0.output("Fn") == p1.output("Fn") and p0.output("T5") == p1.output("T5")
    with pytest.raises(EngineDefinitionError, match=r"hpc = 0.0 must be a number in \(0, 10\]"):
        nominal.set_soak_factors({"hpc": 0.0})
    with pytest.raises(EngineDefinitionError, match=r"hpc = -1.0 must be a number in \(0, 10\]"):
        nominal.set_soak_factors({"hpc": -1.0})
    with pytest.raises(EngineDefinitionError, match="'fan' is not an element with heat soak"):
        nominal.set_soak_factors({"fan": 1.1})


def test_fidelity_levels_and_the_unknowns():
    assert "soak_scatter" in UNKNOWNS
    assert "heat_soak" not in FIDELITY["informed"]  # a FADEC's nominal thermal model
    assert set(FIDELITY["informed"]) == set(UNKNOWNS)
    assert set(FIDELITY["full"]) == set(UNKNOWNS) - {"soak_scatter"}  # the oracle
    assert {"heat_soak", "soak_scatter"} <= set(FIDELITY["lean"])
    fx = {lvl: load_engine(REAL, effects=lvl).arch.effects for lvl in FIDELITY}
    assert "heat_soak" in fx["informed"] and "soak_scatter" not in fx["informed"]
    assert fx["full"] == fx["informed"] | {"soak_scatter"}


def test_the_fleet_draws_a_serial_per_engine():
    pri = load_prior()
    assert pri["heat_soak"]["tau_std"] == 0.2
    names = load_engine(REAL).arch.health_names
    draws = [draw_engine(pri, "test", 2026, i, names) for i in range(6)]
    assert draws[2] == draw_engine(pri, "test", 2026, 2, names)
    assert len({d["soak_seed"] for d in draws}) == 6
    assert list(draws[0]) == draw_columns(names) and draw_columns(names)[-1] == "soak_seed"


def test_the_run_gives_the_serial_to_the_real_engine_and_never_to_the_informed_model():
    pri = load_prior()
    case = next(c for c in FLEET_CONDITIONS if c.id == "pla_transient")
    tables = [{"kind": "KTF"}]
    got = {}
    for onboard in ("informed", "full"):
        real, onb = R._models(case, onboard)
        k = float(pri["scatter"]["clip_sigma"])
        for i in (0, 1):
            d = draw_engine(pri, "test", 2026, i, real.arch.health_names)
            sc = R.fleet_scenario(case, d, ["N1", "N2", "P3", "T5"], tables, real, pri)
            assert sc.soak_scatter == {"seed": d["soak_seed"], "tau_std": 0.2, "clip_sigma": k}
            want = soak_tau_factors(real.arch, d["soak_seed"], 0.2, k)
            assert sc.real_soak_factors(real.arch) == want
            res = run_scenario(sc, real, onboard=onb)
            meta = res.meta
            assert meta["real_engine"]["soak_factors"] == want
            # the informed model's taus are nominal; only the full oracle gets the serial's
            assert meta["onboard_model"]["soak_factors"] == (want if onboard == "full" else None)
            got[onboard, i] = want
        assert real.soak_factors is None and onb.soak_factors is None  # the cached models stay
        assert _hA(onb) == pytest.approx(_nominal_hA(onb.arch), rel=1e-12)
    assert got["informed", 0] != got["informed", 1]
    assert got["informed", 0] == got["full", 0]


def test_the_scenario_table_is_checked():
    base = {
        "duration_s": 0.1,
        "engine": REAL,
        "real_engine": {"effects": "all", "soak_scatter": {"seed": 4, "tau_std": 0.1}},
    }
    sc = parse_scenario(base)
    assert sc.soak_scatter == {"seed": 4, "tau_std": 0.1, "clip_sigma": 3.0}
    arch = load_engine(REAL).arch
    assert sc.real_soak_factors(arch) == soak_tau_factors(arch, 4, 0.1)
    # without the table: the definition's serial, following scatter_seed
    d = {"duration_s": 0.1, "engine": REAL, "real_engine": {"scatter_seed": 9}}
    assert parse_scenario(d).real_soak_factors(arch) == soak_tau_factors(arch, 9, 0.2)
    for t, match in (
        ({"seed": 4, "tau_std": -0.1}, r"real_engine.soak_scatter: tau_std = -0.1 must be"),
        ({"seed": 4}, "real_engine.soak_scatter.tau_std is missing"),
        ({"seed": 4, "tau_std": 0.1, "sigma": 1}, "unknown key real_engine.soak_scatter.sigma"),
    ):
        bad = {**base, "real_engine": {"soak_scatter": t}}
        with pytest.raises(ScenarioError, match=match):
            parse_scenario(bad)
    no_soak = {
        **base,
        "real_engine": {"effects": "lean", "soak_scatter": {"seed": 4, "tau_std": 0.1}},
    }
    with pytest.raises(ScenarioError, match="the real engine has no heat soak on"):
        parse_scenario(no_soak)


def test_the_prior_is_checked(tmp_path):
    from importlib import resources

    text = resources.files("turbotrack.benchmark").joinpath("data", "fleet_prior.toml").read_text()
    p = tmp_path / "p.toml"
    p.write_text(text.replace("tau_std = 0.2", "tau_std = -0.2"))
    with pytest.raises(
        ScenarioError, match=r"\[heat_soak\] tau_std = -0.2 must be a number in \[0.0, 0.3\]"
    ):
        load_prior(p)
    p.write_text(
        text.replace("tau_std = 0.2", "tau_std = 0.3").replace(
            "clip_sigma = 3.0", "clip_sigma = 4.0"
        )
    )
    with pytest.raises(
        ScenarioError, match=r"tau_std times \[scatter\] clip_sigma = 1.2 must be < 1"
    ):
        load_prior(p)


def test_study_b7_gives_each_fleet_engine_its_thermal_scatter(monkeypatch):
    from turbotrack.study import fleet as B7

    spec = B7.FleetSpec(runs=4, seed=3)
    names = load_engine(REAL).arch.health_names
    draws = [B7.fleet_draw(spec, i, names) for i in range(3)]
    assert draws[1] == B7.fleet_draw(spec, 1, names)
    assert len({d["soak_seed"] for d in draws}) == 3
    real, onb = B7.fleet_engines(None, "realistic", "informed")
    tau_std = real.arch.effect_tables["scatter"]["soak_tau_std"]
    assert tau_std == 0.2
    ideal, _ = B7.fleet_engines(None, "ideal")
    assert B7.fleet_soak_factors(ideal, 5) is None  # the onboard model as its own truth

    seen = []

    def fake_run(sc, engine, onboard=None):
        seen.append((engine.soak_factors, onboard.soak_factors))
        raise B7.TurbotrackError("not run")

    monkeypatch.setattr(B7, "run_scenario", fake_run)
    for fidelity in ("informed", "full"):
        row = B7.fleet_run(None, 8.0, draws[0], "realistic", fidelity)
        assert row["status"] == "failed" and row["soak_seed"] == draws[0]["soak_seed"]
    want = soak_tau_factors(real.arch, draws[0]["soak_seed"], tau_std)
    assert len(want) >= 1 and want != soak_tau_factors(real.arch, draws[1]["soak_seed"], tau_std)
    assert seen == [(want, None), (want, want)]  # informed: nominal taus; full: the oracle
    assert real.soak_factors is None  # the cached engine stays nominal
