"""The benchmark's parts with known answers: metrics on hand-made series, disjoint splits, the
fleet draw, the suites (turbotrack.benchmark)."""

import math

import numpy as np
import pytest

from turbotrack.benchmark import metrics as M
from turbotrack.benchmark.draw import BIAS_SENSORS, draw_engine
from turbotrack.benchmark.prior import load_prior
from turbotrack.benchmark.splits import SPLITS, check_training, engine_seed
from turbotrack.benchmark.suites import CASE_SUITES, FLEET_CONDITIONS, suite_cases
from turbotrack.errors import ScenarioError

T = np.round(np.arange(0.0, 6.0 + 1e-9, 0.02), 10)
NAMES = ("fan_eff", "fan_flow", "hpc_eff", "hpc_flow", "hpt_eff", "hpt_flow", "lpt_eff", "lpt_flow")


def test_steady_peak_iae_noise_of_a_hand_made_error():
    e = np.where(T < 3.0, 2.0, -0.5)  # 2 % until t = 3 s, then -0.5 %
    assert M.window_mean(T, e, (5.0, 6.0)) == pytest.approx(-0.5)
    assert M.peak_error(T, e, 1.0) == pytest.approx(2.0)
    # |e| from 1 to 6 s: 2 % for 2 s, one trapezoid across the jump (0.02 s at the mean 1.25),
    # 0.5 % for the rest (2.98 s)
    assert M.iae(T, e, 1.0) == pytest.approx(2.0 * 1.98 + 1.25 * 0.02 + 0.5 * 3.0, rel=1e-9)
    s = np.sin(2 * np.pi * 5.0 * T)  # a 5 Hz sine: std 1/sqrt(2) over whole periods
    assert M.window_std(T, s, (5.0, 6.0)) == pytest.approx(1 / math.sqrt(2), rel=0.02)
    assert M.thrust_error_pct([101.0], [100.0])[0] == pytest.approx(1.0)


def test_t90_of_a_first_order_lag():
    f_true = np.where(T < 3.0, 1000.0, 990.0)  # a 1 % thrust drop at t = 3 s
    tau = 0.25
    f_est = np.where(T < 3.0, 1000.0, 1000.0 - 10.0 * (1 - np.exp(-(T - 3.0) / tau)))
    # 90 % of a first-order lag: tau ln 10 (plus the 0.1 s trailing mean's half-width, about)
    got = M.time_to_90(T, f_est, f_true, 3.0, (5.0, 6.0))
    assert got == pytest.approx(tau * math.log(10.0) + 0.05, abs=0.03)
    assert math.isnan(M.time_to_90(T, np.full_like(T, 1000.0), f_true, 3.0, (5.0, 6.0)))  # never
    assert not M.thrust_change_defined(T, np.full_like(T, 1000.0), 3.0, (5.0, 6.0))
    assert math.isnan(M.time_to_90(T, f_est, np.full_like(T, 1000.0), 3.0, (5.0, 6.0)))


def test_fault_detection_counts():
    # T5 faulted at 3 s: declared at 3.1 s (latency 0.1), P3 wrongly at 2 s, T5 early at 1 s
    got = M.fault_metrics([(3.1, "T5"), (2.0, "P3"), (1.0, "T5")], "T5", 3.0)
    assert got == {"false_alarms": 2, "missed": 0, "latency": pytest.approx(0.1)}
    assert M.fault_metrics([(2.0, "P3")], "T5", 3.0) == {
        "false_alarms": 1,
        "missed": 1,
        "latency": None,
    }
    assert M.fault_metrics([], None, None) == {"false_alarms": 0, "missed": None, "latency": None}
    # a re-admission (a sensor taken back) is neither an alarm nor a detection; a fault caught
    # on its first reading (stamped with the reading's time, the onset) has latency 0
    ev = [(2.0, "P3", "persistent"), (4.0, "P3", "readmitted"), (3.0, "T5", "gross")]
    assert M.fault_metrics(ev, "T5", 3.0) == {"false_alarms": 1, "missed": 0, "latency": 0.0}
    assert M.fault_metrics([(3.5, "T5", "readmitted")], "T5", 3.0)["missed"] == 1


def test_a_stuck_sensor_case_moves_the_engine_after_the_onset():
    """A sensor stuck in a steady hold reads what it would have read: the faults suite's stuck
    cases pull the throttle back after the onset (and every other case holds it)."""
    from turbotrack.benchmark.suites import FAULT_CASES, STUCK_DELAY_S, STUCK_PLA_STEP_DEG

    for c in FAULT_CASES:
        pla = c.profiles["pla_deg"]
        if c.fault.get("kind") != "stuck":
            assert isinstance(pla, float), c.id
            continue
        t0 = c.fault["t_s"]
        assert pla[1] == [t0 + STUCK_DELAY_S, pla[0][1]] and pla[0][0] == 0.0
        assert pla[-1][1] == pla[0][1] + STUCK_PLA_STEP_DEG and pla[-1][0] < c.duration_s - 1.0


def test_interval_metrics_of_a_known_gaussian():
    rng = np.random.default_rng(1)
    n = 200_000
    t = np.linspace(0.0, 100.0, n)
    f = np.full(n, 1000.0)
    sigma = 5.0  # N: 0.5 % of thrust
    est = f + rng.normal(0.0, sigma, n)
    got = M.interval_metrics(t, est, f, np.full(n, sigma), 0.0)
    assert got["coverage"] == pytest.approx(0.95, abs=0.003)
    assert got["width"] == pytest.approx(2 * M.Z95 * 0.5, rel=1e-9)
    # the mean Gaussian NLL of unit-consistent errors: 0.5 ln(2 pi s^2) + 1/2
    assert got["nll"] == pytest.approx(0.5 * math.log(2 * math.pi * 0.25) + 0.5, abs=0.01)
    wide = M.interval_metrics(t, est, f, np.full(n, 10 * sigma), 0.0)
    assert wide["coverage"] == 1.0 and wide["nll"] > got["nll"]


def test_percentiles_over_the_fleet():
    p = M.percentiles([1.0, 2.0, 3.0, np.nan, 4.0, 5.0])
    assert p == {"n": 5, "p50": 3.0, "p95": pytest.approx(4.8), "max": 5.0}
    assert M.percentiles([np.nan])["p95"] is None


def test_splits_are_disjoint_seed_streams():
    states = {}
    for s in SPLITS:
        for seed in (0, 2026):
            for i in range(300):
                key = tuple(engine_seed(s, seed, i).generate_state(4))
                assert key not in states, (s, seed, i, states.get(key))
                states[key] = (s, seed, i)
    prior = load_prior()
    a = draw_engine(prior, "train", 7, 3, NAMES)
    b = draw_engine(prior, "test", 7, 3, NAMES)
    assert a == draw_engine(prior, "train", 7, 3, NAMES)  # reproducible
    assert a["h_fan_eff"] != b["h_fan_eff"] and a["noise_seed"] != b["noise_seed"]


def test_an_estimator_trained_on_the_split_is_refused():
    class Learned:
        training_data = [{"split": "train", "seed": 5, "engines": 100}]

    check_training(Learned, "test", 5, 1000)  # another split: disjoint streams
    check_training(Learned, "train", 6, 1000)  # another seed
    with pytest.raises(ScenarioError, match="trained on engines 0..99 of the train split"):
        check_training(Learned, "train", 5, 10)

    class Bad:
        training_data = [{"split": "tset", "seed": 5, "engines": 1}]

    with pytest.raises(ScenarioError, match=r"Bad.training_data\[0\]: split = 'tset'"):
        check_training(Bad, "test", 5, 1)

    class Plain:
        pass

    check_training(Plain, "test", 0, 1)


def test_the_draw_follows_the_prior():
    prior = load_prior()
    d = [draw_engine(prior, "dev", 0, i, NAMES) for i in range(400)]
    wear = np.array([x["wear_fraction"] for x in d])
    assert 0.0 <= wear.min() and wear.max() <= 1.0 and abs(wear.mean() - 0.5) < 0.05
    # fan_flow: scatter (0.5 %) plus the wear fraction times B1's -2 %
    resid = np.array([x["h_fan_flow"] for x in d]) - wear * prior["wear"]["pattern"]["fan_flow"]
    assert np.std(resid) == pytest.approx(0.005, rel=0.12)
    assert np.max(np.abs(resid)) <= 3 * 0.005 + 1e-12
    t5 = np.array([x["bias_T5"] for x in d])
    n1 = np.array([x["bias_N1"] for x in d])
    assert np.std(t5) == pytest.approx(0.005, rel=0.12)
    assert np.std(n1) == pytest.approx(0.0005, rel=0.12)
    amps = {x["noise_amplitude"] for x in d}
    assert amps == set(prior["noise"]["amplitudes"])
    assert set(BIAS_SENSORS) >= {"N1", "N2", "P3", "T5"}


def test_the_fleet_suite_spans_the_envelope():
    cases = suite_cases("fleet")
    assert len(cases) >= 8 and len({c.id for c in cases}) == len(cases)
    holds = [c for c in FLEET_CONDITIONS if c.step_t is not None]
    assert any(c.profiles.get("dT_K", 0) > 0 and c.profiles["alt_m"] == 0 for c in holds)
    assert any(c.profiles["alt_m"] == 12000.0 and c.profiles["mach"] == 1.5 for c in holds)
    assert any(c.profiles["pla_deg"] <= 40 for c in holds)  # the low-power descent
    kinds = {k for c in cases for k, v in c.profiles.items() if isinstance(v, list)}
    assert {"pla_deg", "mach", "alt_m"} <= kinds  # a PLA transient, a Mach and an altitude sweep
    for s in CASE_SUITES:
        assert suite_cases(s, quick=True, effects=("bleed", "heat_soak"))
    with pytest.raises(ScenarioError, match="suite = 'nope' must be one of"):
        suite_cases("nope")
