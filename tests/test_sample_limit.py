"""The limit on the engines evaluated (turbotrack.benchmark.sample_limit): the limit's own
estimator on the benchmark's drawn engines, and the p95 of its error with the noise integrated
out."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from turbotrack.benchmark import runs as R
from turbotrack.benchmark.draw import draw_engine
from turbotrack.benchmark.limit import limit_model
from turbotrack.benchmark.prior import load_prior
from turbotrack.benchmark.sample_limit import engine_errors, sample_p95
from turbotrack.benchmark.suites import suite_cases
from turbotrack.engine.definition import load_engine
from turbotrack.errors import InputError

SENSORS = ("N1", "N2", "P3", "T5", "T25", "T3", "P13", "Wf_total")


def test_sample_p95_known_answers():
    assert sample_p95(np.zeros(5), np.ones(5)) == pytest.approx(1.959964, abs=1e-5)
    # point masses: 19 of 20 engines at or below 19
    assert sample_p95(np.arange(1.0, 21.0), np.zeros(20)) == pytest.approx(19.0, abs=1e-9)
    # one engine, a known offset: P(|1 + Z| <= x) = 0.95 solved independently
    x = sample_p95([1.0], [1.0])
    p = 0.5 * (math.erf((x - 1) / math.sqrt(2)) + math.erf((x + 1) / math.sqrt(2)))
    assert p == pytest.approx(0.95, abs=1e-9)
    with pytest.raises(InputError, match="sample_p95"):
        sample_p95([np.nan], [1.0])


@pytest.fixture(scope="module")
def cruise():
    case = next(c for c in suite_cases("fleet") if c.id == "cruise_11km")
    p = case.profiles
    cond = tuple(R._final(p[k]) for k in ("alt_m", "mach", "pla_deg")) + (0.0,)
    return case, cond, case.steady_window[1] - case.steady_window[0]


def test_the_limits_estimator_on_known_engines(cruise):
    _, cond, window = cruise
    pri = copy.deepcopy(load_prior())
    pri["map_shape"]["flow_std"] = pri["map_shape"]["eff_std"] = 0.0  # no map-shape deviation
    m = limit_model(
        R.REAL_ENGINE, cond, pri, SENSORS, noise_amplitude=0.0, control="realistic", window_s=window
    )
    k = m.gain()
    mean = dict(zip(m.unknowns, m.mean))
    base = {f"h_{n}": v for n, v in mean.items()}
    base |= {"map_seed": 7, "noise_amplitude": 0.0}
    at_mean = dict(base, **{f"bias_{s}": 0.0 for s in SENSORS})
    t5 = dict(at_mean, bias_T5=0.01)
    hpt = dict(at_mean, h_hpt_eff=mean["hpt_eff"] - 0.01)
    e = engine_errors(R.REAL_ENGINE, cond, pri, SENSORS, [at_mean, t5, hpt], window_s=window)
    assert e["d"][0] == pytest.approx(0.0, abs=1e-15) and np.all(e["s"] == 0.0)
    # a T5 bias moves the estimate by its gain; a health deviation by f - k C of it
    assert e["d"][1] == pytest.approx(0.01 * k[m.sensors.index("T5")], rel=1e-12)
    j = m.unknowns.index("hpt_eff")
    assert e["d"][2] == pytest.approx(0.01 * (m.f - k @ m.C)[j], rel=1e-12)


def test_the_sample_limit_approaches_the_prior_limit_on_many_engines(cruise):
    case, _, _ = cruise
    pri = load_prior()
    names = load_engine(R.REAL_ENGINE).arch.health_names
    draws = [draw_engine(pri, "dev", 2026, i, names) for i in range(300)]
    out = R.condition_limit(case, SENSORS, pri, draws)
    assert out["here_engines"] == 300
    # 300 engines: the p95 of the sample within its sampling error (~5 %) of the prior's
    assert out["here_p95_pct"] == pytest.approx(out["p95_pct"], rel=0.12)
    few = R.condition_limit(case, SENSORS, pri, draws[:10])["here_p95_pct"]
    assert few != pytest.approx(out["here_p95_pct"], rel=0.01)  # ten engines are a sample
