"""A run's set-up made once where it can be (issue 22, the fleet path): packaged engine
definitions parsed once a process, and a filter's fleet design at its start point linearized
with the design point's finite-difference step (one Jacobian, not a seven-step sweep)."""

import numpy as np
import pytest

from turbotrack import EngineModel
from turbotrack.engine.definition import load_engine
from turbotrack.estimation import tuners
import importlib

LZ = importlib.import_module("turbotrack.linear.linearize")  # the module, not the function


def test_packaged_definitions_parsed_once_per_effects_selection(tmp_path):
    a = load_engine("reference-real", effects=["scatter", "bleed"])
    assert load_engine("reference-real", effects=("bleed", "scatter")) is a
    assert load_engine("reference-real") is not a  # another selection, another definition
    assert load_engine("reference") is load_engine(None)
    f = tmp_path / "mine.toml"  # a file is read every time: it may change between loads
    f.write_text(load_engine("reference").text)
    assert load_engine(f) is not load_engine(f)
    assert load_engine(f).sha256 == load_engine("reference").sha256


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


def test_start_design_one_jacobian_at_the_design_points_step(engine, monkeypatch):
    start = engine.trim(4000.0, 0.6, n1=0.9)
    sensors = ("N1", "N2", "P3", "T5")
    step = tuners.design_step(engine, sensors)
    assert step in LZ.SWEEP_STEPS
    calls = []
    real = LZ.jacobians

    def counted(*a, **k):
        calls.append(a[4])
        return real(*a, **k)

    monkeypatch.setattr(LZ, "jacobians", counted)
    d = tuners.start_design(engine, start, sensors)
    assert calls == [step]  # before: the sweep's seven steps
    swept = tuners.fleet_prior_design(engine, start, sensors)
    assert len(calls) == 1 + len(LZ.SWEEP_STEPS)
    # the design point's step is in the flat region of the start's sweep too
    np.testing.assert_allclose(d.Sy, swept.Sy, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(d.Sz, swept.Sz, rtol=1e-3, atol=1e-6)
    assert tuners.start_design(engine, engine.design_point, sensors) is tuners.fleet_prior_design(
        engine, engine.design_point, sensors
    )
