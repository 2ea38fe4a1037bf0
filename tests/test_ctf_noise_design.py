"""CTF-opt's LQR weights designed for its sensors' noise (design.ctf_kalman_weights): cases with
a known answer.

1. The duality: on a plant whose sensors see the tuners only (Cp = 0, the quasi-static loop
   exactly), the CTF's LQR with these weights is the Kalman-Bucy filter of the tuners as random
   walks: Ke = Pk D' Rv^-1 from the filter's own Riccati equation, the same poles.
2. Its noise: the implemented loop (CTFCore, the 0.02 s sample) on a scalar plant in white
   noise; the estimate's variance is the Kalman-Bucy filter's closed form sqrt(qw rv) / (2 d)
   and the gain sqrt(qw / rv) minimises the expected error (noise plus random-walk lag).
3. On the reference engine: less thrust noise than the release-0.3 weights (q_e = OPT_QE).
"""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from turbotrack.engine.definition import load_engine
from turbotrack.engine.model import EngineModel
from turbotrack.errors import InputError
from turbotrack.estimation import calibration as C
from turbotrack.estimation import make_estimator
from turbotrack.estimation.ctf import OPT_QE, CTFCore
from turbotrack.estimation.design import ctf_gains, ctf_kalman_weights

DT = 0.02


def _plant(rng, n=2, p=3):
    Ap = -np.eye(n) - 0.1 * rng.standard_normal((n, n))
    Bp = rng.standard_normal((n, p))
    D = np.eye(p) + 0.3 * rng.standard_normal((p, p))
    return Ap, Bp, np.zeros((p, n)), D


def test_weights_give_the_kalman_bucy_gain_of_random_walk_tuners():
    rng = np.random.default_rng(3)
    Ap, Bp, Cp, D = _plant(rng)
    p = D.shape[0]
    noise = np.array([0.002, 0.005, 0.003])
    A = rng.standard_normal((p, p))
    cov = A @ A.T * 1e-4 + 1e-5 * np.eye(p)  # the tuners' prior covariance
    health_s = 3.0
    Q, R = ctf_kalman_weights(Ap.shape[0], np.eye(p), noise, cov, health_s, DT, qx=1e-12)
    Ke, Kx, _, eig = ctf_gains(Ap, Bp, Cp, D, Q, R)
    # the Kalman-Bucy filter of eta' = w (intensity cov / health_s), r = D eta + v (noise^2 dt)
    Qw, Rv = cov / health_s, np.diag(noise**2 * DT)
    Pk = solve_continuous_are(np.zeros((p, p)), D.T, Qw, Rv)
    Kk = Pk @ D.T @ np.linalg.inv(Rv)
    np.testing.assert_allclose(Ke, Kk, rtol=1e-5, atol=1e-8 * np.abs(Kk).max())
    assert np.abs(Kx).max() < 1e-4 * np.abs(Ke).max()  # the model state: no weight
    poles = np.sort_complex(np.linalg.eigvals(-Kk @ D))
    tuner_poles = np.sort_complex(eig[np.abs(eig + 1.0) > 0.5])  # not the plant's own (~-1)
    np.testing.assert_allclose(tuner_poles, poles, rtol=1e-5)


class _Lin:
    """The scalar plant as a linear model (y = d eta, thrust = eta)."""

    def __init__(self, d):
        self.A, self.G = -np.eye(1), np.ones((1, 1))
        self.C, self.H = np.zeros((1, 1)), np.array([[d]])
        self.Cz, self.M = np.zeros((1, 1)), np.ones((1, 1))


def _scalar_core(K, d, n=1):
    """A CTF core on a scalar plant y = d eta (Cp = 0) with integral gain K."""
    Ap, Bp = -np.eye(n), np.ones((n, 1))
    return CTFCore([[K]], np.zeros((1, n)), DT, (-1.0, 1.0), Ap, Bp)


def test_noise_variance_is_the_kalman_bucy_closed_form_and_minimal():
    d, sigma, qw = 0.8, 0.005, 1e-4 / 3.0  # sensor gain, noise per sample, random walk
    rv = sigma**2 * DT
    Q, R = ctf_kalman_weights(1, np.eye(1), sigma, [[1e-4]], 3.0, DT, qx=1e-12)
    Ke, *_ = ctf_gains(-np.eye(1), np.ones((1, 1)), np.zeros((1, 1)), [[d]], Q, R)
    K = float(Ke[0, 0])
    assert K == pytest.approx(np.sqrt(qw / rv), rel=1e-6)
    # Monte-Carlo of the implemented (discrete) loop, the true tuner constant at 0
    rng = np.random.default_rng(11)
    N, burn = 20000, 300  # independent loops (the variance's MC error 1 %)
    core = _scalar_core(K, d)
    core.eta = np.zeros((1, N))
    core.xi = np.zeros((1, N))
    for _ in range(burn):
        core.update(-d * core.eta + sigma * rng.standard_normal((1, N)))
    var = float(np.var(core.eta))
    a = K * d * DT  # the sampled loop: eta[k+1] = (1 - a) eta[k] + dt K v[k]
    closed = np.sqrt(qw * rv) / (2 * d)  # continuous: K^2 rv / (2 K d), half the Kalman-Bucy P
    assert var == pytest.approx(closed * 2.0 / (2.0 - a), rel=0.04)  # exact for the sample
    assert var == pytest.approx(
        C.ctf_noise_variance(_Lin(d), [[K]], np.zeros((1, 1)), np.eye(1), sigma, DT), rel=0.04
    )
    # the expected error of a gain g: noise g rv / (2 d) + random-walk lag qw / (2 g d)

    def cost(g):
        return g * rv / (2 * d) + qw / (2 * g * d)

    assert cost(K) < min(cost(0.7 * K), cost(1.4 * K))
    assert cost(K) == pytest.approx(np.sqrt(qw * rv) / d)  # the Kalman-Bucy P itself


def test_bad_weights_name_the_field():
    with pytest.raises(InputError, match="noise_std"):
        ctf_kalman_weights(1, np.eye(1), 0.0, [[1e-4]], 3.0, DT)
    with pytest.raises(InputError, match="health_s"):
        ctf_kalman_weights(1, np.eye(1), 0.002, [[1e-4]], -1.0, DT)
    with pytest.raises(InputError, match="tuner_cov"):
        ctf_kalman_weights(1, np.eye(2), 0.002, [[1e-4]], 1.0, DT)


@pytest.fixture(scope="module")
def engine():
    return EngineModel(load_engine("reference"))


@pytest.mark.parametrize("sensors", [("N1", "N2", "P3", "T5"), "production"])
def test_ctf_opt_has_less_thrust_noise_than_the_release_weights(engine, sensors):
    from turbotrack.benchmark.evaluate import sensor_names

    names = sensor_names(sensors) if isinstance(sensors, str) else sensors
    new = make_estimator("CTF-opt", engine, None, sensors=names)
    old = make_estimator("CTF-opt", engine, None, sensors=names, q_e=OPT_QE)
    assert new.weights == "noise" and old.weights == "paper"

    def noise(f):
        return C.ctf_noise_variance(
            f.linear_model, f.core.Ke, f.core.Kx, f.error_projection, 0.005, f.dt
        )

    assert noise(new) < 0.3 * noise(old)  # measured: 0.12 (paper sensors), 0.05 (production)
    assert new.discrete_closed_loop_max_eig < 1.0
    with pytest.raises(InputError, match="one or the other"):
        make_estimator("CTF-opt", engine, None, sensors=names, q_e=OPT_QE, health_s=3.0)


def test_scenario_settings_reach_the_filter_and_bad_ones_name_the_field(engine):
    from turbotrack.errors import ScenarioError
    from turbotrack.simulation.scenario import parse_scenario

    def est(**kw):
        d = {"name": "t", "duration_s": 0.1, "estimators": [{"kind": "CTF-opt", **kw}]}
        return parse_scenario(d).estimators[0]

    with pytest.raises(ScenarioError, match="health_s"):
        est(health_s=0.0)
    with pytest.raises(ScenarioError, match="noise_std"):
        est(noise_std=0.5)
    e = est(health_s=3.0, noise_std=0.002)
    f = make_estimator("CTF-opt", engine, None, **dict(e.options))
    assert f.health_s == 3.0 and f.design_noise_std == 0.002 and f.weights == "noise"
    slow = make_estimator("CTF-opt", engine, None)  # health_s 30: slower, less noise
    assert np.max(np.abs(f.core.Ke)) > np.max(np.abs(slow.core.Ke))
