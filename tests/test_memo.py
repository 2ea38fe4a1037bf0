"""The per-process caches of a run's set-up (turbotrack.memo, issue 22's fleet path): a hit
needs the same engine object with the same data and equal inputs, and a run made from cached
set-up products is the run made without them, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from turbotrack import memo
from turbotrack.control import schedules
from turbotrack.estimation import calibration, tuners


class _Thing:
    pass


def test_memo_checks_identity_and_is_bounded():
    m = memo.Memo(2)
    a, b = _Thing(), _Thing()
    m.put("k", (a,), 1)
    assert m.get("k", (a,)) == 1
    assert m.get("k", (b,)) is None  # another object, even were its id reused
    assert m.get("other", (a,)) is None
    m.put("k2", (a,), 2)
    m.put("k3", (a,), 3)  # the oldest entry goes
    assert len(m) == 2 and m.get("k", (a,)) is None and m.get("k3", (a,)) == 3


def test_keys_are_contents():
    x = np.arange(4.0)
    assert memo.array_key(x, 1.5, None) == memo.array_key(x.copy(), 1.5, None)
    y = x.copy()
    y[3] += 1e-12
    assert memo.array_key(x) != memo.array_key(y)
    assert memo.array_key(x) != memo.array_key(x.reshape(2, 2))


@pytest.fixture(scope="module")
def engine():
    from turbotrack.engine.model import EngineModel

    return EngineModel()


def test_equal_points_share_a_design_and_changed_data_misses(engine):
    p1 = engine.trim(4000.0, 0.5, n1=0.92)
    p2 = engine.trim(4000.0, 0.5, n1=0.92)
    assert p1 is not p2 and memo.point_key(p1) == memo.point_key(p2)
    d1 = tuners.start_design(engine, p1)
    assert tuners.start_design(engine, p2) is d1
    other = engine.with_map_shape(seed=3, flow_std=0.01, eff_std=0.01)
    d3 = tuners.start_design(other, other.trim(4000.0, 0.5, n1=0.92))
    assert d3 is not d1 and not np.array_equal(d3.Sy, d1.Sy)
    p3 = engine.trim(4000.0, 0.5, n1=0.95)
    assert memo.point_key(p3) != memo.point_key(p1)
    assert tuners.start_design(engine, p3) is not d1


def test_schedule_is_made_once_per_engine_and_copied(engine):
    s1 = schedules.WfP3Schedule.from_engine(engine, k_acc=2.0)
    s2 = schedules.WfP3Schedule.from_engine(engine, k_acc=3.0)
    assert np.array_equal(s1.n2c, s2.n2c) and np.array_equal(s1.ratio, s2.ratio)
    assert s1.n2c is not s2.n2c and s2.k_acc == 3.0
    schedules._SCHEDULES.clear()
    s3 = schedules.WfP3Schedule.from_engine(engine)
    assert np.array_equal(s3.ratio, s1.ratio)


def test_noise_variance_keyed_by_noise(engine):
    from turbotrack.estimation.ktf import KalmanTrackingFilter

    f = KalmanTrackingFilter(engine, engine.design_point, thrust_std="prior")
    v1 = calibration.ktf_noise_variance(f.core, f.linear_model, 0.002, 0.02)
    calibration._VARIANCES.clear()
    assert calibration.ktf_noise_variance(f.core, f.linear_model, 0.002, 0.02) == v1
    v2 = calibration.ktf_noise_variance(f.core, f.linear_model, 0.004, 0.02)
    assert v2 == pytest.approx(4.0 * v1, rel=1e-9)  # white noise: the variance scales with s^2


def _fleet_row(b, spec):
    from turbotrack.study.fleet import fleet_run

    r = fleet_run("reference-real", spec.duration_s, b, spec.setting, spec.onboard)
    r.pop("wall_s")
    assert r["status"] == "ok", r["error"]
    return r


@pytest.fixture(scope="module")
def noisy_run():
    from turbotrack.study.fleet import FleetSpec, fleet_draw, fleet_engines

    spec = FleetSpec(runs=8, duration_s=7.0)
    eng, _ = fleet_engines("reference-real", spec.setting, spec.onboard)
    b = fleet_draw(spec, 1, eng.health_names)
    assert b["noise_amplitude"] > 0.0
    return b, spec


def test_a_fleet_run_is_the_same_with_and_without_the_caches(noisy_run, monkeypatch):
    from turbotrack.study import fleet

    # the filters' default thrust-std calibration, which uses every cache above
    monkeypatch.setattr(fleet, "FILTER_SETTINGS", {"KTF": {}, "CTF": {}})
    first = _fleet_row(*noisy_run)
    cached = _fleet_row(*noisy_run)
    for m in (tuners._DESIGNS, tuners._STEPS, tuners._PRIOR, schedules._SCHEDULES):
        m.clear()
    calibration._VARIANCES.clear()
    fresh = _fleet_row(*noisy_run)
    assert cached == first and fresh == first


def test_b7_filters_without_calibration_estimate_the_same(noisy_run, monkeypatch):
    """B7's filters calibrate no thrust std (fleet.FILTER_SETTINGS: the study reads only their
    estimates); the estimates are those of the calibrated filters, to the bit."""
    from turbotrack.study import fleet

    lean = _fleet_row(*noisy_run)
    monkeypatch.setattr(fleet, "FILTER_SETTINGS", {"KTF": {}, "CTF": {}})
    assert _fleet_row(*noisy_run) == lean
