"""The prior EKF's lagged sensors and local map-shape prior (estimation/prior_ekf.py
``sensor_lags``, ``map_shape``) and the model-form fit by operating point (estimation/
model_form.py ``fit(samples="current")``)."""

import math

import numpy as np
import pytest

from turbotrack import EngineModel, load_engine
from turbotrack.engine.map_shape import local_std
from turbotrack.errors import EstimatorError
from turbotrack.estimation import model_form
from turbotrack.estimation.calibration import fit_model_form_std
from turbotrack.estimation.prior_ekf import PriorKalmanFilter, prior_moments
from turbotrack.simulation.runner import run_scenario
from turbotrack.simulation.scenario import ScenarioError, parse_scenario

SENS = ("N1", "N2", "P3", "T5", "T25", "T3", "P13", "Wf_total")


@pytest.fixture(scope="module")
def informed():
    return EngineModel("reference-real", effects="informed")


def test_lag_states_are_the_onboard_sensor_models(informed):
    """With the informed model's sensor dynamics (P3's line, T5's flow-dependent thermocouple)
    z ends with P3's and T5's lag states: a = 1 - exp(-dt / tau) at the point, the lag rows of
    Phi a Hx Phi, the lagged sensors' rows read their lag state and bias, P0's lag block Hx P0
    Hx'; "ignore" has the instantaneous rows of before."""
    f = PriorKalmanFilter(informed, None, sensors=SENS)
    g = PriorKalmanFilter(informed, None, sensors=SENS, sensor_lags="ignore")
    n, p, m = f.n_shafts, len(f.tuner_names), len(SENS)
    nx = n + p + m
    assert f.lag_sensors == (2, 3) and g.lag_sensors == ()
    assert f.Phi.shape == (nx + 2, nx + 2) and g.Phi.shape == (nx, nx)
    pt = informed.design_point
    w = pt.output("W5") / informed.design_point.output("W5")
    tau_t5 = 0.5 * w**-0.5
    np.testing.assert_allclose(f._alpha, [1 - math.exp(-1.0), 1 - math.exp(-0.02 / tau_t5)])
    hx = g.Hz[:, :nx].copy()
    hx[:, n + p :] = 0.0  # the model's outputs, without the biases
    a = f._alpha[:, None]
    np.testing.assert_allclose(f.Phi[nx:, :nx], a * (hx[[2, 3]] @ g.Phi), atol=1e-15)
    np.testing.assert_allclose(f.Phi[nx:, nx:], np.diag(1 - f._alpha))
    np.testing.assert_allclose(f.Hz[[0, 1, 4, 5, 6, 7], :nx], g.Hz[[0, 1, 4, 5, 6, 7]])
    for q, r in enumerate((2, 3)):
        row = np.zeros(nx + 2)
        row[n + p + r] = row[nx + q] = 1.0
        np.testing.assert_array_equal(f.Hz[r], row)
    np.testing.assert_allclose(f.P0[nx:, nx:], hx[[2, 3]] @ g.P0 @ hx[[2, 3]].T, rtol=1e-12)
    np.testing.assert_allclose(f.P0[:nx, :nx], g.P0)
    lean = PriorKalmanFilter(EngineModel("reference-real", effects="lean"), None, sensors=SENS)
    assert lean.lag_sensors == () and lean.Phi.shape == (nx, nx)


def test_lag_states_remove_the_start_up_overshoot():
    """The low-power descent point, the only unknown the health (the real engine has the
    informed model's effects), noise-free: reading the lagged T5 and P3 as instantaneous, the
    filter over-corrects the health at the start (its largest |e_F| after 1 s about 2 %); with
    the lag states about half of it."""
    eff = sorted(load_engine("reference-real", effects="informed").arch.effects)
    d = {
        "name": "lags",
        "engine": "reference-real",
        "duration_s": 2.0,
        "real_engine": {"effects": eff},
        "onboard": {"effects": "informed"},
        "control": {"law": "realistic"},
        "profiles": {"pla_deg": 35.0, "alt_m": 6000.0, "mach": 0.6},
        "health": {"initial": {"hpt_eff": -0.012, "fan_eff": -0.008, "hpc_flow": -0.01}},
        "sensors": {"names": list(SENS)},
        "estimators": [
            {"kind": "prior_ekf", "name": "lag", "prior_mean": "zero", "design_point": "initial"},
            {
                "kind": "prior_ekf",
                "name": "old",
                "prior_mean": "zero",
                "design_point": "initial",
                "sensor_lags": "ignore",
            },
        ],
    }
    r = run_scenario(parse_scenario(d))
    t, F = r["t"], r["Fn"]
    late = t >= 1.0 - 1e-9
    peak = {n: np.abs(100 * (r["Fn_" + n] - F) / F)[late].max() for n in ("lag", "old")}
    assert peak["old"] > 1.5
    assert peak["lag"] < 0.65 * peak["old"]


def test_map_shape_prior_at_the_point(informed):
    """map_shape "local": the health prior's map-shape variance is local_std's at the
    linearization point (the limit's); "edge" the prior's amplitudes; map_std is checked."""
    f = PriorKalmanFilter(informed, None, sensors=SENS)
    e = PriorKalmanFilter(informed, None, sensors=SENS, map_shape="edge")
    ms = f.prior["map_shape"]
    loc = local_std(informed, f.point, float(ms["flow_std"]), float(ms["eff_std"]))
    want = [loc[h] for h in f.tuner_names]
    _, cov = prior_moments(f.tuner_names, f.prior, map_std=want)
    n, p = f.n_shafts, len(f.tuner_names)
    np.testing.assert_allclose(f.P0[n : n + p, n : n + p], cov)
    _, cov_e = prior_moments(f.tuner_names, f.prior)
    np.testing.assert_allclose(e.P0[n : n + p, n : n + p], cov_e)
    assert not np.allclose(cov, cov_e)
    with pytest.raises(EstimatorError, match="map_std"):
        prior_moments(f.tuner_names, f.prior, map_std=[0.01])
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.map_shape"):
        parse_scenario(
            {
                "name": "x",
                "duration_s": 1.0,
                "estimators": [{"kind": "prior_ekf", "map_shape": "x"}],
            }
        )
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.sensor_lags"):
        parse_scenario(
            {
                "name": "x",
                "duration_s": 1.0,
                "estimators": [{"kind": "prior_ekf", "sensor_lags": 1}],
            }
        )


def test_model_form_fit_pools_samples_by_their_operating_point():
    """fit(samples="current"): each sample goes to the first regime whose bounds hold its
    operating point, whatever its case; the std is fit_model_form_std's of that pool."""
    rng = np.random.default_rng(3)
    nc = np.r_[np.full(50, 0.95), np.full(50, 0.7)]  # a throttle transient: high, then low
    runs = []
    for i in range(4):
        err = np.r_[rng.normal(0, 0.002, 50), rng.normal(0, 0.01, 50)]
        runs.append(
            {
                "case": "pla_transient",
                "engine": i,
                "err": {"prior_ekf": err},
                "std": {"prior_ekf": np.full(100, 0.002)},
                "at": {"alt_m": np.zeros(100), "mach": np.zeros(100), "fan_Nc": nc},
            }
        )
    runs.append(
        {
            "case": "descent_6km",
            "engine": 0,
            "err": {"prior_ekf": rng.normal(0, 0.01, 100)},
            "std": {"prior_ekf": np.full(100, 0.002)},
            "at": {
                "alt_m": np.full(100, 6000.0),
                "mach": np.zeros(100),
                "fan_Nc": np.full(100, 0.7),
            },
        }
    )
    data = {
        "runs": runs,
        "kinds": ("prior_ekf",),
        "sensors": ("N1",),
        "spec": {"real_engine": "reference-real", "onboard": "informed"},
    }
    (entry,) = model_form.fit(data, model_form.REGIMES, samples="current")
    regs = {r["name"]: r for r in entry["regimes"]}
    assert set(regs) == {"part power", "sea level"}
    low = np.concatenate([r["err"]["prior_ekf"][r["at"]["fan_Nc"] < 0.85] for r in runs])
    want = fit_model_form_std(low, np.full(low.size, 0.002))
    assert regs["part power"]["std_pct"] == pytest.approx(100 * want, abs=1e-4)
    assert regs["part power"]["cases"] == ["descent_6km", "pla_transient"]
    assert regs["sea level"]["cases"] == ["pla_transient"] and regs["sea level"]["runs"] == 4
    assert regs["sea level"]["std_pct"] < regs["part power"]["std_pct"]
    with pytest.raises(ScenarioError, match="samples"):
        model_form.fit(data, model_form.REGIMES, samples="later")
