"""The model-form term of the calibrated thrust std (estimation/calibration.py, model_form.py):

- it is 0 where the onboard model is its own definition (the ideal setting, the Gaussian toy of
  test_fleet_tuners), and looked up by the onboard model's fidelity otherwise;
- the fit finds the model-form std of errors drawn with a known one (and 0 where the prior's
  interval already covers);
- the packaged table was measured on the dev split, never test, and every entry it holds is
  found for the filter it was measured for;
- a bad table, or measuring on the test split, is refused naming the field.
"""

import numpy as np
import pytest

from turbotrack.engine.definition import load_engine
from turbotrack.engine.model import EngineModel
from turbotrack.errors import ScenarioError
from turbotrack.estimation import calibration as C
from turbotrack.estimation import model_form


def test_fidelity_of_the_onboard_model():
    class M:  # an engine model's arch is all onboard_fidelity reads
        def __init__(self, name, effects=None):
            self.arch = load_engine(name, effects=effects).arch

    assert C.onboard_fidelity(M("reference")) is None  # nothing left out: no model-form error
    assert C.onboard_fidelity(M("reference-real")) is None
    for level in ("lean", "informed", "full"):
        assert C.onboard_fidelity(M("reference-real", level)) == level
    assert C.onboard_fidelity(M("reference-real", ["reynolds"])) == "custom"


def test_fit_recovers_a_known_model_form_std():
    rng = np.random.default_rng(3)
    n = 200_000
    s = rng.uniform(0.002, 0.004, n)  # the prior's interval std per sample
    mf = 0.003
    e = rng.standard_normal(n) * np.sqrt(s**2 + mf**2)
    assert C.fit_model_form_std(e, s) == pytest.approx(mf, rel=0.03)
    # errors the prior already covers: no term
    assert C.fit_model_form_std(0.5 * s * rng.standard_normal(n), s) == 0.0
    with pytest.raises(ScenarioError, match="no finite samples"):
        C.fit_model_form_std([np.nan], [0.1])


def _table(**over):
    doc = {
        "format": C.MODEL_FORM_FORMAT,
        "provenance": {"split": "dev", "seed": 2026, "engines": 10},
        "entries": [
            {
                "definition": "reference-real",
                "onboard": "informed",
                "kind": "CTF-opt",
                "sensors": ["N1", "N2", "P3", "T5"],
                "regimes": [
                    {"name": "low", "std_pct": 0.2, "bounds": {"alt_m": [0.0, 3000.0]}},
                    {"name": "high", "std_pct": 0.5, "bounds": {"alt_m": [3000.0, 13000.0]}},
                ],
            }
        ],
    }
    doc.update(over)
    return C.check_model_form_table(doc, "t.toml")


class _Point:
    def __init__(self, alt):
        self.alt_m = alt


@pytest.fixture(scope="module")
def informed():
    class E:
        def __init__(self):
            d = load_engine("reference-real", effects="informed")
            self.arch, self.definition = d.arch, d
            assert d.source == "reference-real.toml"

    return E()


def test_lookup_by_fidelity_kind_sensors_and_regime(informed):
    t = _table()
    paper = ("N1", "N2", "P3", "T5")
    assert C.model_form_std(informed, "CTF-opt", paper, _Point(0.0), t)[0] == 0.002
    assert C.model_form_std(informed, "CTF-opt", paper, _Point(8000.0), t)[0] == 0.005
    std, src = C.model_form_std(informed, "CTF-opt", paper, _Point(20000.0), t)
    assert std == 0.005 and "outside" in src  # outside the measured envelope: the largest
    assert C.model_form_std(informed, "KTF", paper, _Point(0.0), t)[0] == 0.0
    assert C.model_form_std(informed, "CTF-opt", paper + ("T3",), _Point(0.0), t)[0] == 0.0

    class Ideal:
        arch = load_engine("reference").arch

    std, src = C.model_form_std(Ideal(), "CTF-opt", paper, _Point(0.0), t)
    assert std == 0.0 and "no model-form error" in src


def test_bad_tables_are_refused():
    with pytest.raises(ScenarioError, match="never the test split"):
        _table(provenance={"split": "test", "seed": 1, "engines": 2})
    with pytest.raises(ScenarioError, match="format"):
        _table(format="x")
    bad = _table()
    bad["entries"][0]["regimes"][0]["std_pct"] = 9.0
    with pytest.raises(ScenarioError, match=r"regimes\[0\]\.std_pct"):
        C.check_model_form_table(bad, "t.toml")
    bad["entries"][0]["regimes"][0].update(std_pct=0.1, bounds={"alt_m": [5.0, 1.0]})
    with pytest.raises(ScenarioError, match="lo <= hi"):
        C.check_model_form_table(bad, "t.toml")
    with pytest.raises(ScenarioError, match="never test"):
        model_form.measure_settled_errors(2, split="test")
    with pytest.raises(ScenarioError, match=r"kinds = \('OpenModel',\): give one or more of KTF"):
        model_form.measure_settled_errors(2, kinds=("OpenModel",))


def test_the_packaged_table_is_from_the_dev_split_and_round_trips(tmp_path):
    t = C.model_form_table()
    prov = t["provenance"]
    assert prov["split"] == "dev" and prov["engines"] >= 8
    kinds = {(e["kind"], len(e["sensors"])) for e in t["entries"]}
    assert {("CTF-opt", 4), ("CTF-opt", 8), ("KTF-opt", 4), ("KTF-opt", 8)} <= kinds
    assert {("EKF", 4), ("EKF", 8)} <= kinds and set(model_form.FILTER_KINDS) == {
        k for k, _ in kinds
    }
    for e in t["entries"]:
        for r in e["regimes"]:
            assert r["coverage"] >= 0.949 and r["std_pct"] >= 0.0
    # the writer gives back the same table
    text = model_form.table_toml(t["measurements"], t["entries"], "a header")
    p = tmp_path / "m.toml"
    p.write_text(text)
    again = C.model_form_table(p)
    assert again["entries"] == t["entries"] and again["provenance"] == t["provenance"]


def test_an_informed_filter_carries_the_term_and_the_ideal_one_none():
    from turbotrack.estimation import make_estimator

    onb = EngineModel(load_engine("reference-real", effects="informed"))
    f = make_estimator("CTF-opt", onb, None)
    g = make_estimator("CTF-opt", onb, None, thrust_std="prior")
    mf = f.std_parts["model_form"]
    assert mf > 0.0 and g.std_parts["model_form"] == 0.0
    assert f.thrust_std_rel() == pytest.approx(np.hypot(g.thrust_std_rel(), mf), rel=1e-12)
    ideal = make_estimator("CTF-opt", EngineModel(load_engine("reference")), None)
    assert ideal.std_parts["model_form"] == 0.0


def test_build_fits_each_regime_of_a_synthetic_measurement():
    """A measurement whose errors have a known model-form std per regime (the pla_transient
    case measured, not fitted): the table built holds it, with its provenance."""
    import tomllib

    rng = np.random.default_rng(5)
    true = {"part power": 0.01, "sea level": 0.002, "altitude": 0.004}
    runs = []
    for name, g in model_form.REGIMES.items():
        for c in g["cases"]:
            for i in range(40):
                s = np.full(50, 0.003)
                e = np.full(50, rng.standard_normal() * np.sqrt(0.003**2 + true[name] ** 2))
                runs.append({"case": c, "engine": i, "err": {"CTF": e}, "std": {"CTF": s}})
    runs.append(
        {
            "case": "pla_transient",
            "engine": 0,
            "err": {"CTF": np.ones(5)},
            "std": {"CTF": np.ones(5)},
        }
    )
    spec = {"split": "dev", "seed": 2026, "engines": 40, "onboard": "informed"}
    spec["real_engine"] = "reference-real"
    d = {"runs": runs, "kinds": ("CTF",), "sensors": ("N1", "N2", "P3", "T5"), "spec": spec}
    t = C.check_model_form_table(tomllib.loads(model_form.build([d])), "built")
    assert t["provenance"]["not_fitted"] == ["pla_transient"]
    got = {r["name"]: r["std_pct"] / 100 for r in t["entries"][0]["regimes"]}
    for name, v in true.items():
        assert got[name] == pytest.approx(v, rel=0.35), name
    with pytest.raises(ScenarioError, match="name each measured case once"):
        model_form.fit(d, model_form.REGIMES, exclude=())
    # one kind measured again into a table (keep): its entry replaced, every other one kept,
    # the table's measurements first
    old = C.model_form_table()
    merged = tomllib.loads(model_form.build([d], keep=old))
    key = ("CTF", tuple(d["sensors"]))
    rest = [e for e in old["entries"] if (e["kind"], tuple(e["sensors"])) != key]
    assert merged["entries"][: len(rest)] == rest
    assert [e["kind"] for e in merged["entries"][len(rest) :]] == ["CTF"]
    assert merged["entries"][-1]["regimes"] == t["entries"][0]["regimes"]
    assert merged["measurements"][:-1] == old["measurements"]
    assert merged["measurements"][-1]["engines"] == 40
    # measured again into the merged table: its entry and its measurement replaced, not added
    spec2 = dict(spec, sensor_suite="paper", kinds=["CTF"])
    once = tomllib.loads(model_form.build([dict(d, spec=spec2)], keep=old))
    twice = tomllib.loads(model_form.build([dict(d, spec=spec2)], keep=once))
    assert twice["entries"] == once["entries"] and twice["measurements"] == once["measurements"]


# -- the EKF: its design covariance's std and the model-form term ------------------------------

PAPER = ("N1", "N2", "P3", "T5")


def _ekf_table(low=0.3, high=0.7, split_m=3000.0):
    """A table with an EKF entry for the paper sensors on the informed onboard model: ``low``
    [%] below ``split_m`` of altitude, ``high`` above."""
    e = _table()["entries"][0]
    e = dict(e, kind="EKF")
    e["regimes"] = [
        {"name": "low", "std_pct": low, "bounds": {"alt_m": [-1000.0, split_m]}},
        {"name": "high", "std_pct": high, "bounds": {"alt_m": [split_m, 20000.0]}},
    ]
    return _table(entries=[e])


@pytest.fixture(scope="module")
def informed_model():
    return EngineModel(load_engine("reference-real", effects="informed"))


def test_ekf_std_is_its_covariance_and_the_term_by_regime(informed_model, monkeypatch):
    """The EKF reports sqrt(cz P+ cz' + s_mf^2): the covariance part its own (the same with
    thrust_std = "prior"), the term of the regime of its start point."""
    from turbotrack.errors import InputError
    from turbotrack.estimation import make_estimator

    onb = informed_model
    dp = onb.design_point
    alt = onb.trim(8000.0, 0.7, 0.0, n2=0.93)
    assert dp.alt_m < 3000.0 < alt.alt_m
    monkeypatch.setattr(C, "model_form_table", lambda path=None: _ekf_table())
    for start, mf in ((dp, 0.003), (alt, 0.007)):
        f = make_estimator("EKF", onb, start, relin_s=0.0)
        g = make_estimator("EKF", onb, start, relin_s=0.0, thrust_std="prior")
        cov = g.thrust_std_rel()
        assert cov > 0.0 and g.std_parts == {
            "covariance": cov,
            "model_form": 0.0,
            "model_form_source": "left out (thrust_std = prior)",
        }
        assert f.std_parts["covariance"] == cov
        assert f.std_parts["model_form"] == pytest.approx(mf, rel=1e-12)
        assert f.thrust_std_rel() == pytest.approx(np.sqrt(cov**2 + mf**2), rel=1e-12)
        assert f.std_parts["model_form_source"].startswith("reference-real/informed/EKF")
    # a sensor set the table holds no entry for: the term is 0 and says so (as for the others)
    h = make_estimator("EKF", onb, dp, relin_s=0.0, sensors=PAPER + ("T3",))
    assert h.std_parts["model_form"] == 0.0 and h.thrust_std_rel() == h.std_parts["covariance"]
    assert h.std_parts["model_form_source"].startswith("not measured for reference-real")
    with pytest.raises(InputError, match="thrust_std = 'x': use fleet or prior"):
        make_estimator("EKF", onb, dp, thrust_std="x")
    from turbotrack.simulation.scenario import parse_scenario

    doc = {"name": "x", "duration_s": 1.0, "estimators": [{"kind": "EKF", "thrust_std": "design"}]}
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.thrust_std = 'design' is not one"):
        parse_scenario(doc)


def test_ekf_interval_covers_95_percent_of_a_gaussian_toy(informed_model, monkeypatch):
    """A known answer end to end: errors N(0, cov^2 + s^2) per sample (cov the EKF's own
    covariance std, s a model-form std), measured on 'dev' draws, fitted by build() into the
    table, read back by the EKF: its reported interval covers 95 % of fresh draws."""
    import tomllib

    from turbotrack.estimation import make_estimator

    onb, rng = informed_model, np.random.default_rng(21)
    cov = make_estimator("EKF", onb, None, relin_s=0.0, thrust_std="prior").thrust_std_rel()
    s_true = 2.0 * cov
    runs = []
    for g in model_form.REGIMES.values():
        for c in g["cases"]:
            for i in range(60):
                e = rng.standard_normal(40) * np.hypot(cov, s_true)
                runs.append(
                    {"case": c, "engine": i, "err": {"EKF": e}, "std": {"EKF": e * 0 + cov}}
                )
    runs.append(
        {"case": "pla_transient", "engine": 0, "err": {"EKF": [0.0]}, "std": {"EKF": [cov]}}
    )
    spec = {"split": "dev", "seed": 2026, "engines": 60, "onboard": "informed"}
    spec["real_engine"] = "reference-real"
    d = {"runs": runs, "kinds": ("EKF",), "sensors": PAPER, "spec": spec}
    t = C.check_model_form_table(tomllib.loads(model_form.build([d])), "built")
    monkeypatch.setattr(C, "model_form_table", lambda path=None: t)
    f = make_estimator("EKF", onb, None, relin_s=0.0)
    assert f.std_parts["model_form"] == pytest.approx(s_true, rel=0.1)
    test = rng.standard_normal(200_000) * np.hypot(cov, s_true)
    assert np.mean(np.abs(test) <= 1.96 * f.thrust_std_rel()) == pytest.approx(0.95, abs=0.01)
    # without the term the covariance alone covers far less
    assert np.mean(np.abs(test) <= 1.96 * cov) < 0.75


def _std_pair_run(kind, names, duration_s, **options):
    """A compiled run of two ``kind`` filters named ``names`` on the informed model of
    reference-real through a throttle step, the second with thrust_std = "prior": (results,
    the first's relative std, the second's) from row 1 on (row 0: before any update)."""
    from turbotrack.simulation.runner import run_scenario
    from turbotrack.simulation.scenario import parse_scenario

    sc = parse_scenario(
        {
            "name": f"{kind}-std",
            "engine": "reference-real",
            "duration_s": duration_s,
            "profiles": {"pla_deg": [[0.0, 70.0], [0.5, 66.0]], "alt_m": 0.0, "mach": 0.0},
            "onboard": {"effects": "informed"},
            "estimators": [
                {"kind": kind, "name": names[0], **options},
                {"kind": kind, "name": names[1], "thrust_std": "prior", **options},
            ],
        }
    )
    r = run_scenario(sc, loop="compiled")
    assert r.meta["loop"] == "compiled"
    assert np.array_equal(r["Fn_" + names[0]], r["Fn_" + names[1]])  # the term: the std only
    F = np.abs(r["Fn_" + names[0]][1:])
    return r, r["Fn_std_" + names[0]][1:] / F, r["Fn_std_" + names[1]][1:] / F


def test_ekf_std_per_sample_in_the_compiled_loop_carries_the_term(monkeypatch):
    """Fn_std of the EKF in the compiled loop, gain redesigned every 0.5 s: at every sample
    |F| sqrt(cov^2 + s_mf^2) with the same thrust and covariance as thrust_std = "prior"."""
    monkeypatch.setattr(C, "model_form_table", lambda path=None: _ekf_table())
    _, sf, sp = _std_pair_run("EKF", ("EKF", "EKFp"), 1.5, relin_s=0.5)
    mf = 0.003  # sea level: the table's "low" regime
    assert np.all(np.isfinite(sp)) and np.all(sp > 0.0)
    assert len(np.unique(sp)) > 1  # the covariance's std follows the redesigns
    assert np.allclose(sf, np.sqrt(sp**2 + mf**2), rtol=1e-12, atol=0.0)


def test_prior_ekf_std_per_sample_carries_the_term(monkeypatch):
    """The prior EKF's Fn_std in the compiled loop: |F| sqrt(cz P cz' + s_mf^2) at every sample,
    its covariance part that of thrust_std = "prior" (the same run otherwise), s_mf the
    table's entry for the run's start (sea level: the "low" regime)."""
    from turbotrack.simulation.scenario import parse_scenario

    tab = _ekf_table(low=0.4)
    tab["entries"] = [dict(tab["entries"][0], kind="prior_ekf")]
    monkeypatch.setattr(C, "model_form_table", lambda path=None: tab)
    _, sf, sp = _std_pair_run("prior_ekf", ("pf", "pp"), 1.0)
    assert np.all(np.isfinite(sp)) and np.all(sp > 0.0) and len(np.unique(sp)) > 1
    assert np.allclose(sf, np.sqrt(sp**2 + 0.004**2), rtol=1e-12, atol=0.0)
    with pytest.raises(ScenarioError, match="thrust_std"):
        parse_scenario(
            {
                "name": "bad",
                "engine": "reference",
                "duration_s": 1.0,
                "estimators": [{"kind": "prior_ekf", "thrust_std": "design"}],
            }
        )
