"""Optimal tuners from the fleet prior (KTF-opt, CTF-opt) and the calibrated thrust std of the
KTF and the CTF, on cases with a known answer: the reference engine's linear model at its design
point as the plant (settled, constant health), the filters' own linear cores on it.

- the optimal tuners' settled thrust is the closed-form linear MMSE estimate
  ``z* = Sz M2 Sy' (Sy M2 Sy' + R)^-1 y`` (and, with R = 0, ``Sz M2 Sy' (Sy M2 Sy')^-1 y``);
- it beats the paper's efficiency tuners on the fleet prior's expected squared thrust error;
- the calibrated 95 % interval covers 93-97 % of the true thrust on a Gaussian toy (health,
  biases and noise drawn from the prior's moments), for the four filters.
"""

from dataclasses import replace

import numpy as np
import pytest

from turbotrack.engine.definition import load_engine
from turbotrack.engine.model import EngineModel
from turbotrack.errors import EstimatorError, ScenarioError
from turbotrack.estimation import make_estimator
from turbotrack.estimation.tuners import Tuners, fleet_optimal_tuners, fleet_prior_design
from turbotrack.simulation.runner import run_scenario
from turbotrack.simulation.scenario import parse_scenario

PAPER = ("N1", "N2", "P3", "T5")
PRODUCTION = ("N1", "N2", "P3", "T5", "T25", "T3", "P13", "Wf_total")


@pytest.fixture(scope="module")
def engine():
    return EngineModel(load_engine("reference"))


@pytest.fixture(scope="module")
def design(engine):
    return fleet_prior_design(engine, engine.design_point, PAPER)


def _ktf_run(f, y, steps):
    """The KTF's linear core on a settled plant reading ``y`` [m, N] (+ white noise given as a
    callable of the step), thrust from the onboard model driven by its tuners (indirect)."""
    from turbotrack.estimation.design import zoh

    c, lm = f.core, f.linear_model
    Po, Go = zoh(lm.A, lm.G, f.dt)
    N = (y(0) if callable(y) else y).shape[1]
    c.xhat = np.zeros((c.Abar.shape[0], N))
    xo = np.zeros((lm.A.shape[0], N))
    for k in range(steps):
        c.update(y(k) if callable(y) else y)
        xo = Po @ xo + Go @ c.tuners
    return lm.Cz[0] @ xo + lm.M[0] @ c.tuners


def _ctf_run(f, y, steps):
    """The CTF's linear core, its internal model as the onboard model (linear plant)."""
    c, lm = f.core, f.linear_model
    N = (y(0) if callable(y) else y).shape[1]
    c.eta = np.zeros((lm.G.shape[1], N))
    c.xi = np.zeros((lm.A.shape[0], N))
    c._xi_prev = None
    z = None
    for k in range(steps):
        yk = y(k) if callable(y) else y
        z = lm.Cz[0] @ c.xi + lm.M[0] @ c.eta
        c.update(yk - (lm.C @ c.xi + lm.H @ c.eta))
    return z


def test_optimal_tuners_reach_the_closed_form_mmse(engine, design):
    d = design
    rng = np.random.default_rng(1)
    h = rng.multivariate_normal(d.mean, d.P, 5).T  # [nh, 5] engines, noise-free readings
    y = d.Sy @ h
    # noise-free limit (R = 0): the tuners are the span of M2 Sy', the estimate the closed form
    d0 = replace(d, bias=0.0 * d.bias, noise=0.0 * d.noise)
    T0 = fleet_optimal_tuners(d0)
    M2, Sy, Sz = d.M2, d.Sy, d.Sz
    z0 = Sz @ M2 @ Sy.T @ np.linalg.solve(Sy @ M2 @ Sy.T, y)
    np.testing.assert_allclose(T0.matrix, M2 @ Sy.T @ np.linalg.inv(Sy @ M2 @ Sy.T), rtol=1e-10)
    ktf0 = make_estimator("KTF", engine, None, tuners=T0)
    np.testing.assert_allclose(_ktf_run(ktf0, y, 3000), z0, rtol=1e-6, atol=1e-9)
    # with the fleet's R (biases, averaged noise): the settled estimate is k* y itself
    zs = d.mmse_gain() @ y
    for kind, run in (("KTF-opt", _ktf_run), ("CTF-opt", _ctf_run)):
        f = make_estimator(kind, engine, None)
        assert f.tuner_names == ("q1", "q2", "q3", "q4")
        np.testing.assert_allclose(run(f, y, 3000), zs, rtol=1e-6, atol=1e-9, err_msg=kind)
    assert not np.allclose(zs, z0, rtol=1e-3)  # R matters


def test_optimal_beats_the_paper_tuners_on_the_fleet_prior(engine, design):
    d = design
    paper = Tuners.named(("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff"), engine.health_names)
    T = fleet_optimal_tuners(d)

    def rms(t):
        k = d.Sz @ t.matrix @ np.linalg.inv(d.Sy @ t.matrix)
        return 100 * np.sqrt(d.steady_error_variance(k))

    mmse = 100 * np.sqrt(d.steady_error_variance(d.mmse_gain()))
    print(f"E[e^2]^0.5 [%]: optimal {rms(T):.4f} (MMSE {mmse:.4f}), paper {rms(paper):.4f}")
    assert rms(T) == pytest.approx(mmse, rel=1e-9)
    assert rms(T) < 0.5 * rms(paper)
    # production suite: one tuner per informative sensor (the fuel flow at a known fuel input
    # is not), thrust observable from them: the exact fit is the unbiased gain, near the MMSE
    dp = fleet_prior_design(engine, engine.design_point, PRODUCTION)
    Tp = fleet_optimal_tuners(dp)
    assert Tp.matrix.shape == (8, 7)
    i = dp.informative
    k = np.zeros(8)
    k[i] = dp.Sz @ Tp.matrix @ np.linalg.inv(dp.Sy[i] @ Tp.matrix)
    opt, best = dp.steady_error_variance(k), dp.steady_error_variance(dp.mmse_gain())
    print(f"production: optimal {100 * opt**0.5:.4f} %, MMSE {100 * best**0.5:.4f} %")
    assert best <= opt < 1.5 * best


@pytest.mark.parametrize("kind", ["KTF", "KTF-opt", "CTF", "CTF-opt"])
def test_calibrated_std_covers_95_percent_on_a_gaussian_toy(engine, design, kind):
    """Health ~ N(prior mean, P), biases ~ N(0, bias^2), white noise of the prior's RMS
    amplitude per sample; each filter's linear core from zero until settled (6 slowest time
    constants; the CTF 10 s); the coverage of +- 1.96 x its calibrated std at the last sample
    (3000 engines: the coverage's standard error 0.004)."""
    d = design
    # the CTF's tuner bounds widened: the toy checks the linear estimator (the paper's hpc_eff
    # tuner would reach its default +-0.1 on a fleet engine: RMS 0.17 under the prior)
    wide = {"bounds": (-0.5, 0.5)} if kind.startswith("CTF") else {}
    f = make_estimator(kind, engine, None, **wide)
    rel = f.thrust_std_rel()
    rng = np.random.default_rng(7)
    N = 3000
    h = rng.multivariate_normal(d.mean, d.P, N).T
    r = d.Sy @ h + d.bias[:, None] * rng.standard_normal((4, N))
    noise = d.noise[:, None]
    if kind.startswith("KTF"):
        tau = 1.0 / -np.max(np.real(f.core.eig_c))
        est = _ktf_run(f, lambda k: r + noise * rng.standard_normal((4, N)), int(6 * tau / f.dt))
    else:
        est = _ctf_run(f, lambda k: r + noise * rng.standard_normal((4, N)), 500)
    err = est - d.Sz @ h
    cover = float(np.mean(np.abs(err) <= 1.96 * rel))
    print(
        f"{kind}: std {100 * rel:.4f} %, RMS error {100 * np.sqrt(np.mean(err**2)):.4f} %, "
        f"coverage {cover:.4f}"
    )
    assert 0.93 <= cover <= 0.97
    # the error's moments are the calibration's: its mean (the fleet's mean wear) and RMS
    parts = f.std_parts
    assert parts["model_form"] == 0.0  # the toy's model is its engine: no model-form term
    assert np.mean(err) == pytest.approx(parts["mean"], abs=0.05 * parts["rms"])
    assert np.sqrt(np.mean(err**2)) == pytest.approx(parts["rms"], rel=0.05)


def _run(ests, loop, dur=3.0):
    d = {
        "name": "t",
        "duration_s": dur,
        "profiles": {"pla_deg": 70.0},
        "sensors": {"names": "production"},
        "estimators": ests,
    }
    if dur > 1.0:
        d["health"] = {"events": [{"name": "hpc_eff", "t_s": 1.0, "delta": -0.002}]}
    return run_scenario(parse_scenario(d), loop=loop)


def test_optimal_filters_in_both_loops_with_a_std():
    ests = [
        {"kind": "KTF-opt"},
        {"kind": "CTF-opt", "sensors": "production"},
        {"kind": "CTF", "thrust_std": "none"},
        {"kind": "KTF", "name": "KTFd", "thrust_std": "design"},
    ]
    a, b = _run(ests, "compiled"), _run(ests, "python")
    assert a.error is None and b.error is None
    F = a["Fn"][-1]
    for n in ("KTF-opt", "CTF-opt", "CTF", "KTFd"):
        np.testing.assert_array_equal(a["Fn_" + n], b["Fn_" + n])
        np.testing.assert_array_equal(a["Fn_std_" + n], b["Fn_std_" + n])
        if n != "CTF":
            assert abs(a["Fn_" + n][-1] - F) / F < 0.002, n
    assert 0.002 < a["Fn_std_KTF-opt"][-1] / F < 0.006
    assert 0.002 < a["Fn_std_CTF-opt"][-1] / F < 0.006
    assert np.isnan(a["Fn_std_CTF"]).all()
    assert np.isfinite(a["Fn_std_KTFd"][1:]).all()
    assert "CTF-opt_q7" in a.names  # seven tuners on the production suite's informative sensors


def test_bad_settings_name_the_field():
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.thrust_std .*fleet, design, prior"):
        _run([{"kind": "KTF", "thrust_std": "posterior"}], "python", 0.1)
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.map_shape .*local, ignore"):
        _run([{"kind": "CTF-opt", "map_shape": "edge"}], "python", 0.1)
    with pytest.raises(ScenarioError, match="is for the KTF and the CTF"):
        _run([{"kind": "KTF-opt", "tuners": "optimal"}], "python", 0.1)
    with pytest.raises((ScenarioError, EstimatorError), match="do not set tuners"):
        _run([{"kind": "KTF-opt", "tuners": ["fan_eff", "hpc_eff"]}], "python", 0.1)
