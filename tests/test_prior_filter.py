"""The prior Kalman filter (estimation/prior_ekf.py): its compiled covariance steps against closed
forms (the batch posterior with a prior, the discrete Riccati equation), the coverage of its 95 %
interval on a Gaussian toy, the filter on the engine (both loops, its thrust std, the KTF's and
the CTF's); the screening (estimation/screening.py): no false alarm on a realistic noisy run, a
bias caught within a stated latency, re-admission."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from turbotrack.estimation import make_estimator
from turbotrack.estimation.kernels import kalman_predict, kalman_update
from turbotrack.estimation.prior_ekf import prior_moments
from turbotrack.benchmark.prior import load_prior
from turbotrack.errors import EstimatorError
from turbotrack.simulation.runner import run_scenario
from turbotrack.simulation.scenario import ScenarioError, parse_scenario


def _filter(P, Phi, Qd, H, Rd, ys, x0):
    """The compiled predict / update over the measurements ys of a linear plant y = H x + v
    (the filter's own linear innovation nu = y - H x): returns (x, P)."""
    nz, m = P.shape[0], H.shape[0]
    x, T = x0.copy(), np.zeros((nz, nz))
    dz, ph, sv, mask = np.zeros(nz), np.zeros(nz), np.zeros(m), np.zeros(m)
    for y in ys:
        x = Phi @ x
        kalman_predict(Phi, Qd, P, T)
        kalman_update(H, Rd, mask, y - H @ x, P, dz, ph, sv)
        x = x + dz
    return x, P


def test_static_posterior_with_prior_closed_form():
    """More unknowns (6) than sensors (3), a Gaussian prior, no process noise: after k samples
    the estimate and covariance are the batch posterior (P0^-1 + k H'R^-1 H)^-1, in closed form."""
    rng = np.random.default_rng(3)
    nz, m, k = 6, 3, 40
    A = rng.standard_normal((nz, nz))
    P0 = A @ A.T / nz + 0.1 * np.eye(nz)
    m0 = rng.standard_normal(nz) * 0.1
    H = rng.standard_normal((m, nz))
    Rd = np.array([0.04, 0.09, 0.01])
    x_true = m0 + np.linalg.cholesky(P0) @ rng.standard_normal(nz)
    ys = [H @ x_true + np.sqrt(Rd) * rng.standard_normal(m) for _ in range(k)]
    x, P = _filter(P0.copy(), np.eye(nz), np.zeros((nz, nz)), H, Rd, ys, m0)
    Ri = np.diag(1.0 / Rd)
    Pp = np.linalg.inv(np.linalg.inv(P0) + k * H.T @ Ri @ H)
    xp = Pp @ (np.linalg.solve(P0, m0) + H.T @ Ri @ np.sum(ys, axis=0))
    np.testing.assert_allclose(P, Pp, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(x, xp, rtol=1e-8, atol=1e-10)
    # the unobservable directions keep their prior: 3 of the 6 eigenvalues of P0^-1 P stay ~1
    ev = np.sort(np.linalg.eigvals(np.linalg.solve(P0, P)).real)
    np.testing.assert_allclose(ev[-3:], 1.0, atol=1e-9)


def test_steady_state_is_the_riccati_solution():
    """A random walk of the health through a first-order plant: the a priori covariance the
    compiled steps settle to is the discrete algebraic Riccati equation's solution."""
    Phi = np.array([[0.9, 0.05, 0.02], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    Qd = np.diag([1e-4, 4e-6, 1e-6])
    H = np.array([[1.0, 0.3, 0.0], [0.2, 0.0, 1.0]])
    Rd = np.array([1e-4, 4e-4])
    P = np.eye(3) * 0.01
    T = np.zeros((3, 3))
    dz, ph, sv, mask = np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2)
    for _ in range(3000):
        kalman_predict(Phi, Qd, P, T)
        prior = P.copy()
        kalman_update(H, Rd, mask, np.zeros(2), P, dz, ph, sv)
    Pare = solve_discrete_are(Phi.T, H.T, Qd, np.diag(Rd))
    np.testing.assert_allclose(prior, Pare, rtol=1e-7)
    np.testing.assert_allclose(sv, np.diag(H @ Pare @ H.T) + Rd, rtol=1e-7)


def test_coverage_of_the_95_interval_on_a_gaussian_toy():
    """1000 truths drawn from the prior, 4 unknowns seen through 2 sensors: the 95 % interval of
    a thrust-like output c'x covers the truth in 95 % of the trials within 3 binomial sigma
    (3 sqrt(0.95 * 0.05 / 1000) = 2.1 %)."""
    rng = np.random.default_rng(11)
    nz, m, k, trials = 4, 2, 30, 1000
    P0 = np.diag([4e-4, 1e-4, 9e-4, 2.5e-5])
    H = np.array([[1.0, -0.5, 0.3, 0.0], [0.2, 1.0, 0.0, 0.7]])
    Rd = np.array([4e-6, 1e-5])
    c = np.array([0.8, 0.1, -0.4, 0.5])
    hits = 0
    for _ in range(trials):
        x_true = np.sqrt(np.diag(P0)) * rng.standard_normal(nz)
        ys = [H @ x_true + np.sqrt(Rd) * rng.standard_normal(m) for _ in range(k)]
        x, P = _filter(P0.copy(), np.eye(nz), np.zeros((nz, nz)), H, Rd, ys, np.zeros(nz))
        hits += abs(c @ (x - x_true)) <= 1.96 * np.sqrt(c @ P @ c)
    assert abs(hits / trials - 0.95) <= 3 * np.sqrt(0.95 * 0.05 / trials)


def test_prior_moments_from_the_fleet_prior():
    """Scatter, the wear pattern's U(0, 1) fraction and the map-shape amplitudes, as data."""
    prior = load_prior()
    names = ("fan_eff", "hpc_flow")
    mean, cov = prior_moments(names, prior, "fleet")
    pat = np.array([-0.02, -0.03])
    np.testing.assert_allclose(mean, 0.5 * pat)
    np.testing.assert_allclose(cov, np.diag([2 * 0.005**2] * 2) + np.outer(pat, pat) / 12)
    mean0, cov0 = prior_moments(names, prior, "zero")
    assert not mean0.any() and np.array_equal(cov0, cov)


def _run(estimators, dur=6.0, loop="auto", **extra):
    d = {
        "name": "prior",
        "duration_s": dur,
        "profiles": {"pla_deg": 70.0},
        "health": {"events": [{"name": "hpc_eff", "t_s": 1.0, "delta": -0.002}]},
        "estimators": estimators,
        **extra,
    }
    return run_scenario(parse_scenario(d), loop=loop)


def test_prior_filter_on_the_engine_both_loops_and_every_std():
    """prior_ekf in the compiled and the driver loop (one compiled step: the same rows), its
    thrust and std; the KTF's and the CTF's calibrated std (estimation.calibration)."""
    ests = [
        {"kind": "prior_ekf", "prior_mean": "zero"},
        {"kind": "KTF"},
        {"kind": "CTF"},
    ]
    a = _run(ests, 3.0, loop="compiled")
    b = _run(ests, 3.0, loop="python")
    assert a.error is None and b.error is None
    for c in ("Fn_prior_ekf", "Fn_std_prior_ekf", "prior_ekf_hpc_flow", "Fn_std_KTF"):
        np.testing.assert_array_equal(a[c], b[c])
    F = a["Fn"][-1]
    std = a["Fn_std_prior_ekf"]
    assert np.isfinite(std[1:]).all() and 0.0 < std[-1] < std[1]
    assert abs(a["Fn_prior_ekf"][-1] - F) / F < 0.005
    assert np.isfinite(a["Fn_std_KTF"][1:]).all() and a["Fn_std_KTF"][-1] > 0
    assert np.isfinite(a["Fn_std_CTF"][1:]).all()  # calibrated (estimation.calibration)
    assert a.units["Fn_std_prior_ekf"] == "N"


def test_settings_are_checked_with_field_and_range():
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.wear_rate .*\[0, 0\.01\]"):
        _run([{"kind": "prior_ekf", "wear_rate": 0.5}], 1.0)
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.fault_sigma .*\[1, 50\]"):
        _run([{"kind": "CTF", "fault_sigma": 0.1}], 1.0)
    with pytest.raises(ScenarioError, match="prior_ekf setting"):
        _run([{"kind": "CTF", "map_weight": 1.0}], 1.0)
    from turbotrack import EngineModel

    with pytest.raises(EstimatorError, match="fault_arm_s"):
        make_estimator("KTF", EngineModel(), fault_arm_s=-1.0)


REALISTIC = {"engine": "reference-real", "onboard": {"effects": "lean"}}


def test_screening_no_false_alarm_on_a_realistic_noisy_run():
    """The realistic engine (every effect on, lean onboard model, 0.5 % uniform noise, a
    transient): the screening arms after the filters have converged and declares nothing."""
    ests = [{"kind": "KTF"}, {"kind": "CTF"}, {"kind": "prior_ekf", "prior_mean": "zero"}]
    res = _run(
        ests,
        8.0,
        sensors={"noise": "uniform", "amplitude": 0.005, "seed": 6},
        **REALISTIC,
    )
    assert res.error is None
    assert res.meta["sensor_faults_declared"] == {"KTF": [], "CTF": [], "prior_ekf": []}


def test_screening_catches_a_bias_and_readmits_the_sensor():
    """A 3 % T5 bias from 4 s to 5 s: declared within 0.2 s of its onset, the sensor
    re-admitted once it agrees again (fault_readmit_s 1 s after the bias ends, within 0.5 s
    more), a tuner held meanwhile (the CTF: four tuners on three sensors)."""
    ests = [{"kind": "KTF", "fault_readmit_s": 1.0}, {"kind": "CTF", "fault_readmit_s": 1.0}]
    fault = {"sensor": "T5", "kind": "bias", "t_s": 4.0, "value": 0.03, "duration_s": 1.0}
    res = _run(ests, 8.0, sensors={"faults": [fault]})
    assert res.error is None
    for name in ("KTF", "CTF"):
        ev = res.meta["sensor_faults_declared"][name]
        kinds = [(e["sensor"], e["kind"]) for e in ev]
        assert kinds[0][0] == "T5" and kinds[0][1] in ("persistent", "gross"), ev
        assert 4.0 < ev[0]["time_s"] <= 4.2, ev
        back = [e for e in ev if e["kind"] == "readmitted"]
        assert back and 5.9 <= back[0]["time_s"] <= 6.5, ev
        failed = res[f"{name}_failed_T5"]
        t = res["t"]
        assert failed[(t > 4.3) & (t < 5.9)].all() and not failed[t > 6.6].any()


def _noise_tables(r0, tau, w=0.0):
    """EP (R0, noise_adapt_s, wear_follows_noise, no regimes) and ES (innovations, mask, the
    PRIOR_XI blocks) for the compiled noise step of m = len(r0) sensors."""
    from turbotrack.estimation.kernels import PRIOR_XI

    m = len(r0)
    EP = np.concatenate([r0, [tau, w, 0.0, 0.0]])
    ES = np.zeros(2 * m + PRIOR_XI * m)
    return EP, ES, m


def test_measured_noise_is_the_white_variance_of_the_innovations():
    """The compiled noise step (kernels._prior_noise) on innovations that are a slow model error
    (a ramp and a 0.2 Hz swing of 1 %) plus white noise of 0.5 % and 0.05 %: R settles to the
    first's variance (within 15 %: 1 s averaging of 50 samples, averaged over the last 20 s) and
    to R0 for the second (below the floor); a 3 % step (a fault) widens R by less than 2x and for
    less than 5 s; a masked sensor restarts its history."""
    from turbotrack.estimation.kernels import _prior_noise

    r0 = np.array([0.002**2, 0.002**2])
    EP, ES, m = _noise_tables(r0, 1.0)
    inn, scr, xi, dt = 0, m, 2 * m, 0.02
    rng = np.random.default_rng(5)
    sig = np.array([0.005, 0.0005])
    t = np.arange(0, 60.0, dt)
    slow = 0.002 * t / 60.0 + 0.01 * np.sin(2 * np.pi * 0.2 * t)
    R = np.zeros((t.size, m))
    for k, tk in enumerate(t):
        ES[inn : inn + m] = slow[k] + sig * rng.standard_normal(m) + (0.03 if tk >= 50.0 else 0)
        _prior_noise(EP, ES, 0, xi, inn, scr, m, dt)
        R[k] = ES[xi + 5 * m : xi + 6 * m]
    settled = (t >= 30.0) & (t < 50.0)
    assert np.mean(R[settled, 0]) == pytest.approx(sig[0] ** 2, rel=0.15)
    assert np.all(R[settled, 1] == r0[1])
    after = t >= 50.0
    assert np.max(R[after, 0]) < 2.0 * sig[0] ** 2
    assert np.mean(R[t >= 55.0, 0]) == pytest.approx(sig[0] ** 2, rel=0.15)
    # masked: the history restarts (R0 until three innovations are seen again)
    ES[scr] = 1.0
    _prior_noise(EP, ES, 0, xi, inn, scr, m, dt)
    assert ES[xi + 4 * m] == 0.0 and ES[xi + 5 * m] == r0[0]
    # noise_adapt_s = 0: R0 always
    EP0, ES0, _ = _noise_tables(r0, 0.0)
    ES0[0:m] = 0.05
    _prior_noise(EP0, ES0, 0, xi, inn, scr, m, dt)
    assert np.array_equal(ES0[xi + 5 * m : xi + 6 * m], r0)


def test_the_health_walk_follows_the_measured_noise():
    """kernels._prior_wear: with R = 4 R0 on both sensors, wear_follows_noise w adds w (4 - 1)
    Qd to the health block of P (the speeds' and the biases' untouched); w = 0 adds nothing."""
    from turbotrack.estimation.kernels import _prior_wear

    r0 = np.array([1e-6, 4e-6])
    n, p, m = 1, 2, 2
    nz = n + p + m
    Qd = np.diag([1.0, 2.0, 3.0, 0.0, 0.0]) * 1e-8
    for w in (0.0, 0.5, 1.0):
        EP, ES, _ = _noise_tables(r0, 1.0, w)
        qo = EP.size
        EP = np.concatenate([EP, Qd.ravel()])
        xi = 2 * m
        ES[xi + 5 * m : xi + 6 * m] = 4.0 * r0
        Pm = np.eye(nz) * 1e-6
        _prior_wear(EP, ES, Pm, qo, 0, xi, m, n, p, nz)
        add = np.diag(Pm) - 1e-6
        np.testing.assert_allclose(add, w * 3.0 * np.diag(Qd) * [0, 1, 1, 0, 0], atol=1e-20)


#: the production sensors (the packaged table's prior_ekf entry with a part-power and a
#: sea-level term: with the paper's four its own covariance covers 95 % everywhere)
PRODUCTION = ("N1", "N2", "P3", "T5", "T25", "T3", "P13", "Wf_total")


def test_model_form_term_at_the_current_operating_point():
    """On reference-real's informed model through a throttle chop (PLA 70 -> 40 -> 70 at sea
    level), model_form = "current" (the default) looks the term up at each sample's operating
    point in the compiled step: the table's sea-level std at the start and the end, its
    sea-level part-power std while the fan's corrected speed is below 0.9; "start" keeps the
    start's; the thrust itself is the same; the Python loop gives the same rows."""
    from turbotrack.estimation import model_form
    from turbotrack import EngineModel

    def run(loop):
        d = {
            "name": "mf",
            "engine": "reference-real",
            "duration_s": 4.0,
            "profiles": {
                "pla_deg": [[0.0, 70.0], [1.0, 70.0], [1.3, 40.0], [2.5, 40.0], [2.8, 70.0]],
                "alt_m": 0.0,
                "mach": 0.0,
            },
            "onboard": {"effects": "informed"},
            "sensors": {"names": list(PRODUCTION)},
            "estimators": [
                {"kind": "prior_ekf", "name": "cur", "sensors": list(PRODUCTION)},
                {
                    "kind": "prior_ekf",
                    "name": "start",
                    "model_form": "start",
                    "sensors": list(PRODUCTION),
                },
                {
                    "kind": "prior_ekf",
                    "name": "bare",
                    "thrust_std": "prior",
                    "sensors": list(PRODUCTION),
                },
            ],
        }
        return run_scenario(parse_scenario(d), loop=loop)

    a, b = run("compiled"), run("python")
    assert a.meta["loop"] == "compiled"
    for c in ("Fn_cur", "Fn_std_cur", "Fn_std_start"):
        np.testing.assert_array_equal(a[c], b[c])
    np.testing.assert_array_equal(a["Fn_cur"], a["Fn_start"])
    onb = EngineModel("reference-real", effects="informed")
    regs = model_form.regimes_of(onb, "prior_ekf", PRODUCTION)

    def std_at(alt_m, fan_Nc):
        x = {"alt_m": alt_m, "fan_Nc": fan_Nc}
        return next(s for bd, s in regs if all(lo <= x[a] <= hi for a, (lo, hi) in bd.items()))

    part, sea = std_at(0.0, 0.7), std_at(0.0, 0.95)
    assert part > sea > 0.0
    F = np.abs(a["Fn_cur"][1:])
    cov = a["Fn_std_bare"][1:] / F
    mf_cur = np.sqrt(np.maximum((a["Fn_std_cur"][1:] / F) ** 2 - cov**2, 0.0))
    mf_start = np.sqrt(np.maximum((a["Fn_std_start"][1:] / F) ** 2 - cov**2, 0.0))
    nc = a["fan_Nc"][1:]  # the real engine's: the model's is within a few tenths of a percent
    np.testing.assert_allclose(mf_start, sea, rtol=1e-6)
    assert np.allclose(mf_cur[nc > 0.92], sea, rtol=1e-6)  # sea-level part power below 0.9
    assert np.allclose(mf_cur[nc < 0.83], part, rtol=1e-6) and (nc < 0.83).sum() > 20


def test_new_settings_are_checked_with_field_and_range():
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.noise_adapt_s .*\[0, 60\]"):
        _run([{"kind": "prior_ekf", "noise_adapt_s": -1.0}], 1.0)
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.wear_follows_noise .*\[0, 1\]"):
        _run([{"kind": "prior_ekf", "wear_follows_noise": 2.0}], 1.0)
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.model_form"):
        _run([{"kind": "prior_ekf", "model_form": "later"}], 1.0)
