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


def test_the_packaged_table_is_from_the_dev_split_and_round_trips(tmp_path):
    t = C.model_form_table()
    prov = t["provenance"]
    assert prov["split"] == "dev" and prov["engines"] >= 8
    kinds = {(e["kind"], len(e["sensors"])) for e in t["entries"]}
    assert {("CTF-opt", 4), ("CTF-opt", 8), ("KTF-opt", 4), ("KTF-opt", 8)} <= kinds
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
