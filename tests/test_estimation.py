"""Tracking filters: design routines against closed forms, the paper's printed model, linear
truths, and the nonlinear engine (P1 design point, P2 off design)."""

import math

import numpy as np
import pytest

from turbotrack import EngineModel, paper_model
from turbotrack.linear import linearize
from turbotrack.estimation import (
    CTFCore,
    EstimatorError,
    KTFCore,
    ctf_augmented,
    ctf_discrete_closed_loop,
    ctf_gains,
    ktf_gain,
    make_estimator,
)
from turbotrack.estimation.linear_truth import run_ctf_linear, run_ktf_linear
from turbotrack.simulation.runner import SimulationError, run_scenario
from turbotrack.simulation.scenario import ScenarioError, load_scenario, parse_scenario

DT = 0.02
ETA = np.array([-0.001, -0.001, -0.001, -0.001])  # the paper's four -0.1 % steps, all on


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


@pytest.fixture(scope="module")
def ours(engine):
    return linearize(engine)


def test_scalar_riccati_closed_form():
    """x' = a x + w, y = c x + v: P = r (a + sqrt(a^2 + c^2 q / r)) / c^2, K = P c / r."""
    a, c, q, r = -0.7, 2.0, 0.3, 0.05
    K, P, E = ktf_gain([[a]], [[c]], [[q]], [[r]])
    P_cf = r * (a + math.sqrt(a * a + c * c * q / r)) / (c * c)
    assert P[0, 0] == pytest.approx(P_cf, rel=1e-10)
    assert K[0, 0] == pytest.approx(P_cf * c / r, rel=1e-10)
    assert E[0].real == pytest.approx(a - K[0, 0] * c, rel=1e-10)


def test_paper_ctf_needs_the_dropped_term():
    pm = paper_model()
    Abar, Bbar = ctf_augmented(pm.Ap, pm.Bp, pm.Cp, pm.Dp)
    printed = np.vstack([pm.Bp, np.zeros_like(pm.Dp)])
    ctrb = lambda A, B: np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(6)])
    assert np.linalg.matrix_rank(ctrb(Abar, printed)) == 4
    assert np.linalg.matrix_rank(ctrb(Abar, Bbar)) == 6
    with pytest.raises(ValueError, match="not controllable"):
        ctf_gains(pm.Ap, pm.Bp, pm.Cp, np.zeros_like(pm.Dp), np.eye(6), np.eye(4))


def test_paper_printed_gains_stable_with_dp_kept():
    pm = paper_model()
    Abar, Bbar = ctf_augmented(pm.Ap, pm.Bp, pm.Cp, pm.Dp)
    ev = np.linalg.eigvals(Abar + Bbar @ np.hstack([pm.Kx, pm.Ke]))
    assert np.all(ev.real < 0)
    assert 1.0 / -max(ev.real) == pytest.approx(0.53, abs=0.1)  # slowest about 0.5 s
    T = ctf_discrete_closed_loop(pm.Ap, pm.Bp, pm.Cp, pm.Dp, pm.Ke, pm.Kx, DT)
    assert np.max(np.abs(np.linalg.eigvals(T))) < 1.0  # measured 0.962


def _models(ours):
    pm = paper_model()
    m = pm.model
    # KTF on (A, G, C, H); CTF on (Ap, Bp, Cp, Dp) (the paper prints different P3/T46 rows)
    return {
        "ours": (
            ours.A,
            ours.G,
            ours.C,
            ours.H,
            ours.Cz[:1],
            ours.M[:1],
            ours.A,
            ours.G,
            ours.C,
            ours.H,
        ),
        "paper": (
            m.A,
            m.G,
            m.C,
            m.H,
            np.array([[1.0, 0.0]]),
            np.zeros((1, 4)),
            pm.Ap,
            pm.Bp,
            pm.Cp,
            pm.Dp,
        ),
    }


@pytest.mark.parametrize("which", ["ours", "paper"])
def test_ktf_on_linear_truth(ours, which):
    A, G, C, H, Cz, M, *_ = _models(ours)[which]
    core = KTFCore(A, G, C, H, Cz, M, 0.002**2 * np.eye(6), 0.002**2 * np.eye(4), DT)
    assert np.all(core.eig_c.real < 0) and np.max(np.abs(core.eig_discrete)) < 1.0
    tun, err = run_ktf_linear(core, A, G, C, H, Cz, M, ETA, DT, 30000)  # 600 s: a slow mode
    assert np.allclose(tun[-1], ETA, rtol=1e-3, atol=1e-7)
    assert abs(err[-1]) < 1e-7


@pytest.mark.parametrize("state", ["internal", "model"])
@pytest.mark.parametrize("which", ["ours", "paper"])
def test_ctf_on_linear_truth(ours, which, state):
    *_, Ap, Bp, Cp, Dp = _models(ours)[which]
    A, G, C, H, Cz, M = Ap, Bp, Cp, Dp, _models(ours)[which][4], _models(ours)[which][5]
    Ke, Kx, _, E = ctf_gains(Ap, Bp, Cp, Dp, np.diag([1e-6, 1e-6] + [2e3] * 4), np.eye(4))
    assert np.all(E.real < 0)
    T = ctf_discrete_closed_loop(Ap, Bp, Cp, Dp, Ke, Kx, DT)
    assert np.max(np.abs(np.linalg.eigvals(T))) < 1.0
    core = CTFCore(Ke, Kx, DT, (-0.1, 0.1), Ap, Bp, state)
    tun, err, trk = run_ctf_linear(core, A, G, C, H, Cz, M, ETA, DT, 3000)  # 60 s
    assert np.allclose(tun[-1], ETA, rtol=1e-6, atol=1e-10)
    assert abs(err[-1]) < 1e-9 and np.max(np.abs(trk[-1])) < 1e-10


def test_discrete_ktf_design_also_converges(ours):
    core = KTFCore(
        ours.A,
        ours.G,
        ours.C,
        ours.H,
        ours.Cz[:1],
        ours.M[:1],
        0.002**2 * np.eye(6),
        0.002**2 * np.eye(4),
        DT,
        design="discrete",
    )
    assert np.max(np.abs(core.eig_discrete)) < 1.0
    tun, err = run_ktf_linear(
        core, ours.A, ours.G, ours.C, ours.H, ours.Cz[:1], ours.M[:1], ETA, DT, 30000
    )
    assert np.allclose(tun[-1], ETA, rtol=1e-3, atol=1e-7)


def _plateau_errors(res, name, events, T):
    """Mean relative thrust error [%] over the last 1 s before each event and at the end."""
    t, Fe, Fx = res["t"], res["Fn"], res["Fn_" + name]
    e = 100.0 * (Fx - Fe) / Fe
    ends = list(events) + [t[-1] + 1e-9]
    return [float(np.mean(e[(t >= te - 1.0) & (t < te)])) for te in ends[1:]]


def test_p1_design_point_open_loop(engine):
    res = run_scenario("P1", engine)
    ktf = _plateau_errors(res, "KTF", [5, 10, 15, 20], 5)
    ctf = _plateau_errors(res, "CTF", [5, 10, 15, 20], 5)
    # both small at the design point (measured: KTF within 0.008 %, CTF within 1e-4 %)
    assert max(map(abs, ktf)) < 0.02 and max(map(abs, ctf)) < 0.005
    # the CTF's measured-output residuals go to zero in steady state
    for s in ("N1", "N2", "P3", "T5"):
        assert abs(res["CTF_e_" + s][-1]) < 1e-6
    # its tuners end on the true deltas (noise-free, 4 tuners = the 4 degraded parameters)
    for t in ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff"):
        assert res["CTF_" + t][-1] == pytest.approx(-0.001, rel=0.05)


def test_p2_off_design_open_loop(engine):
    res = run_scenario("P2", engine)
    ktf = _plateau_errors(res, "KTF", [10, 20, 30, 40], 10)
    ctf = _plateau_errors(res, "CTF", [10, 20, 30, 40], 10)
    # off design the KTF keeps an error; the CTF's is <= 0.02 % and <= a tenth of the KTF's.
    # Measured under the speed control (N1c held): KTF -0.0020 %, CTF -1.3e-8 % on the last
    # plateau. The KTF's bias is small in this loop because at fixed N1 the thrust is weakly
    # sensitive to the efficiencies; closed on the estimate (the paper's loop) it shows in full.
    assert abs(ktf[-1]) > 1e-3
    assert abs(ctf[-1]) <= 0.02 and abs(ctf[-1]) <= abs(ktf[-1]) / 10
    for s in ("N1", "N2", "P3", "T5"):
        assert abs(res["CTF_e_" + s][-1]) < 1e-6


def _noisy_p1(seed):
    sc = load_scenario("P1")
    return sc.with_changes(
        duration_s=6.0,
        sensors=sc.sensors.__class__(
            sc.sensors.names, "uniform", 0.005, seed, sc.sensors.lag_s, sc.sensors.quantum
        ),
    )


def test_same_seed_same_results(engine):
    a = run_scenario(_noisy_p1(3), engine)
    b = run_scenario(_noisy_p1(3), engine)
    c = run_scenario(_noisy_p1(4), engine)
    assert np.array_equal(a["Fn_CTF"], b["Fn_CTF"]) and np.array_equal(a["Fn_KTF"], b["Fn_KTF"])
    assert not np.array_equal(a["Fn_CTF"], c["Fn_CTF"])


def test_diverging_estimator_stops_the_run_and_keeps_results(engine):
    d = {
        "name": "unstable",
        "duration_s": 10.0,
        "profiles": {"pla_deg": 70.0},
        "health": {"events": [{"name": "fan_eff", "t_s": 1.0, "delta": -0.001}]},
        "estimators": [{"kind": "CTF", "q": 1e9}],
    }
    with pytest.raises(SimulationError, match="CTF") as info:
        run_scenario(parse_scenario(d), engine)
    res = info.value.results
    assert res.n > 10 and res.error is not None and "CTF" in res.error["message"]
    # the guard's sensor-lag allowance comes from the readings (smooth: the engine is steady),
    # not from the unstable filter's own output swings: it stops the filter within its
    # diverge_persist_s even where the raw-innovation rule (fault_lag_s + diverge_persist_s,
    # 11 s here) comes after the end of the run
    d["estimators"][0]["fault_lag_s"] = 10.0
    with pytest.raises(SimulationError, match="CTF") as info:
        run_scenario(parse_scenario(d), engine)
    res = info.value.results
    assert "diverged" in res.error["message"] and res["t"][-1] < 10.0 - 1e-9


def test_closed_thrust_loop_on_an_estimate(engine):
    d = {
        "name": "closed",
        "duration_s": 8.0,
        "control": {"mode": "thrust", "thrust_signal": "CTF"},
        "profiles": {"pla_deg": 70.0},
        "health": {"events": [{"name": "hpc_eff", "t_s": 1.0, "delta": -0.001}]},
        "estimators": [{"kind": "CTF"}],
    }
    res = run_scenario(parse_scenario(d), engine)
    assert np.allclose(res["thrust_signal"][1:], res["Fn_CTF"][1:])
    # the loop holds the estimate on the demand; the true thrust follows within the error
    assert abs(res["Fn_CTF"][-1] / res["Fn_demand"][-1] - 1) < 1e-4
    assert abs(res["Fn"][-1] / res["Fn_CTF"][-1] - 1) < 2e-4


def test_estimator_config_errors():
    base = {"name": "x", "duration_s": 1.0}
    with pytest.raises(ScenarioError, match=r"estimators\[0\].kind"):
        parse_scenario({**base, "estimators": [{"kind": "UKF"}]})
    with pytest.raises(ScenarioError, match=r"control.thrust_signal"):
        parse_scenario({**base, "control": {"mode": "thrust", "thrust_signal": "KTF"}})
    with pytest.raises(ScenarioError, match=r"estimators\[0\].bounds"):
        parse_scenario({**base, "estimators": [{"kind": "CTF", "bounds": [0.1, 0.2]}]})
    with pytest.raises(ScenarioError, match=r"estimators\[0\].prior_std needs"):
        parse_scenario({**base, "estimators": [{"kind": "CTF", "prior_std": 0.01}]})
    with pytest.raises(ScenarioError, match=r"estimators\[0\].tuners = 'optimal' is for"):
        parse_scenario({**base, "estimators": [{"kind": "EKF", "tuners": "optimal"}]})
    ok = parse_scenario({**base, "estimators": [{"kind": "CTF", "tuners": "optimal"}]})
    assert ok.estimators[0].tuners == ("optimal",) and ok.estimators[0].prior_std == 0.02
    with pytest.raises(ScenarioError, match=r"estimators\[1\].name"):
        parse_scenario({**base, "estimators": [{"kind": "CTF"}, {"kind": "CTF"}]})


def test_estimator_interface_and_bad_measurement(engine):
    k = make_estimator("KTF", engine)
    assert k.tuners.shape == (4,) and set(k.gains) >= {"K", "Phi", "Gamma"}
    c = make_estimator("CTF", engine)
    assert set(c.gains) == {"Ke", "Kx"} and c.discrete_closed_loop_max_eig < 1.0
    with pytest.raises(EstimatorError, match="finite"):
        c.step([1.0, float("nan"), 1.0, 1.0], (1.5, 0.2, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(EstimatorError, match="unknown tuner"):
        make_estimator("CTF", engine, tuners=("fan_effic",))
    with pytest.raises(EstimatorError, match="unknown estimator"):
        make_estimator("UKF", engine)


def test_divergence_guard_waits_for_a_lasting_excursion(engine):
    """An innovation beyond diverge_limit (5 %) stops a filter when it lasts diverge_persist_s
    (1 s) without a break, or at once beyond GROSS (5) times the limit; a start-up mismatch
    being absorbed (9 % for 0.6 s, as the realistic fleet of study B7 shows at altitude) does
    not; 0 s restores the immediate stop."""
    from turbotrack.estimation import EstimatorError, TrackingFilter

    class Scripted(TrackingFilter):
        kind = "scripted"

        def __init__(self, engine, seq, **kw):
            super().__init__(engine, fault_limit=0.0, **kw)
            self.seq = list(seq)

        def _update(self, y, u, flight):
            self._innovation = np.array([0.0, 0.0, 0.0, self.seq.pop(0)])

        model_outputs = property(lambda self: np.ones(4))
        gains = property(lambda self: {})

    y, u, flight = np.ones(4), np.ones(3), (0.0, 0.0, 0.0)

    def run(seq, **kw):
        f = Scripted(engine, seq, **kw)
        for _ in range(len(seq)):
            f.step(y, u, flight)
        return f

    f = run([0.09] * 30 + [0.01] * 30 + [-0.06] * 49 + [0.0])  # two excursions, each < 1 s
    assert f.t == pytest.approx(2.2) and f.diverging_s == 0.0
    with pytest.raises(
        EstimatorError, match=r"diverged at t = 1\.000 s: T5 off by 6\.0 % \(limit 5 % for 1 s\)"
    ):
        run([0.06] * 60)
    with pytest.raises(EstimatorError, match=r"diverged at t = 0\.020 s: T5 off by 30\.0 %"):
        run([0.30])
    with pytest.raises(EstimatorError, match=r"at t = 0\.020 s.*for 0 s"):
        run([0.06], diverge_persist_s=0.0)
    with pytest.raises(EstimatorError, match=r"diverge_persist_s = 11 must be in \[0, 10\] s"):
        Scripted(engine, [], diverge_persist_s=11)
