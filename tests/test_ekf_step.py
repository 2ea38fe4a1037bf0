"""The EKF's speed correction and its onboard model's step (kernels._update_ekf): a correction
below EKF_SOLVE_DN is left to the step's predictor (no solve at the corrected speeds)."""

import numpy as np
import pytest

from turbotrack import EngineModel
from turbotrack.estimation import base as B
from turbotrack.estimation import layout as L
from turbotrack.simulation import run_scenario
from turbotrack.simulation.scenario import EstimatorConfig, load_scenario


@pytest.fixture(scope="module")
def engine():
    return EngineModel()


def _model_evaluations(engine, monkeypatch, duration_s=4.0):
    """The EKF model's evaluations of each sample on P1 (the estimator stepped one sample at a
    time, the Python loop: the step's count is in its info after each est_step)."""
    counts = []
    cls = next(c for c in vars(B).values() if isinstance(c, type) and "_compiled_step" in vars(c))
    orig = cls._compiled_step

    def counted(self, y, u, flight):
        st = orig(self, y, u, flight)
        counts.append(int(self._work[0][L.INFO.evaluations]))
        return st

    monkeypatch.setattr(cls, "_compiled_step", counted)
    sc = load_scenario("P1").with_changes(
        duration_s=duration_s, estimators=(EstimatorConfig(kind="EKF", name="EKF"),)
    )
    res = run_scenario(sc, engine, loop="python")
    return np.array(counts[1:]), res


def test_a_small_speed_correction_costs_no_solve(engine, monkeypatch):
    ev, res = _model_evaluations(engine, monkeypatch)
    # the correction left to the step: one evaluation a step (main solved at the corrected
    # speeds every sample: 2.97 a step on P1)
    assert ev.size > 100 and ev.mean() < 1.2, np.bincount(ev)
    e = 100 * (res["Fn_EKF"] - res["Fn"]) / res["Fn"]
    assert np.max(np.abs(e[res["t"] >= 1.0])) < 0.05
