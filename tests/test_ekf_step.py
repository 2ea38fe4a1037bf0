"""The EKF's and the prior EKF's speed correction and their onboard model's step
(kernels._correct_speeds): a correction below EKF_SOLVE_DN is left to the step's predictor (no
solve at the corrected speeds)."""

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


def _model_evaluations(engine, monkeypatch, kind, duration_s=4.0):
    """The filter's model's evaluations of each sample on P1 (the estimator stepped one sample at a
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
        duration_s=duration_s, estimators=(EstimatorConfig(kind=kind, name="X"),)
    )
    res = run_scenario(sc, engine, loop="python")
    return np.array(counts[1:]), res


@pytest.mark.parametrize("kind", ["EKF", "prior_ekf"])
def test_a_small_speed_correction_costs_no_solve(engine, monkeypatch, kind):
    ev, res = _model_evaluations(engine, monkeypatch, kind)
    # the correction left to the step: one evaluation a step (before, each solved at the
    # corrected speeds every sample: the EKF 2.97 a step on P1, the prior EKF 3.98)
    # after the first second (50 samples: the start-up's large corrections are solved)
    assert ev.size > 100 and ev[50:].mean() < 1.1, np.bincount(ev)
    e = 100 * (res["Fn_X"] - res["Fn"]) / res["Fn"]
    # the EKF tracks P1's engine (its own model); the prior EKF's 0.21 % on P1 is its prior's
    # pull (0.21116 % solving every sample, 0.21116 % now: measured)
    assert np.max(np.abs(e[res["t"] >= 1.0])) < {"EKF": 0.05, "prior_ekf": 0.22}[kind]
