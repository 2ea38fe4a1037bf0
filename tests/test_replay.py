"""simulation.replay: a run's real engine driven again, open loop, by the run's own inputs, and
benchmark.reference_run.replay_error built on it (the integration's error alone)."""

import numpy as np
import pytest

from turbotrack.benchmark import reference_run as RR
from turbotrack.engine import step_accuracy as A
from turbotrack.simulation.replay import replay_engine


def test_replay_with_the_runs_own_step_is_the_run():
    """The replay feeds the engine what the run fed it (commands through the actuators, flight
    condition, demands, health): with the run's own step it is the run again, bit for bit."""
    sc, real, onb, case = RR._scenario(9, 383, "test")
    res = RR._results(sc, real, onb, case, 383, None)
    rep = replay_engine(sc, real, res, onboard=onb)
    for k in ("Fn", "N1", "N2"):
        np.testing.assert_array_equal(rep[k], np.asarray(res[k], float), err_msg=k)


@pytest.mark.parametrize("case_index, engine", [(7, 19), (8, 407), (9, 383), (8, 393)])
def test_fleet_runs_integrate_within_budget(case_index, engine):
    """Runs of the test split against their own inputs at dt / 16: inside the budget. The PLA
    transient's engine 19 and the Mach sweep's 407 are 1.3e-2 and 1.7e-2 of thrust off the whole
    closed loop run at dt / 16 (reference_error: the control takes another branch; measured
    open loop 3.4e-5 and 4.1e-6); 383 is the altitude sweep's step that tstep.STATUS_RETAKE
    takes again (1.8e-2 before); 393 the Mach sweep whose matrices were refreshed against a
    residual the heat soak had made stale (2.3e-4 before, 2.6e-6 with the base evaluated at x:
    tstep's REFRESH_BASE)."""
    err = RR.replay_error(case_index, engine)
    assert 0.0 < err["fn"] <= A.BUDGET["fn"], err
    assert max(err["n1"], err["n2"]) <= A.BUDGET["n"], err
