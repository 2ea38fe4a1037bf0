"""Issue 21 items 3-4: the sensor models in the onboard model (the nominal sensor lags), the
divergence guard's lag allowance where the model lacks them, the screening's arming from each
filter's time constant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from turbotrack.engine.definition import load_engine
from turbotrack.engine.effects import EFFECTS, FIDELITY
from turbotrack.engine.model import EngineModel
from turbotrack.estimation import make_estimator
from turbotrack.estimation.arming import arm_time_s, step_settling_time
from turbotrack.estimation import layout as L
from turbotrack.sensors import SENSOR, nominal_dynamics


def test_settling_time_of_a_first_order_filter():
    """x[k+1] = a x + (1 - a) r, nu = r - x: nu_k = a^k r, below 1/e from k = ceil(tau / dt)."""
    dt = 0.02
    for tau in (0.33, 1.01, 7.77):
        a = math.exp(-dt / tau)
        t = step_settling_time([[a]], [[1.0 - a]], [[-1.0]], [[1.0]], dt)
        assert t == pytest.approx(math.ceil(tau / dt) * dt, abs=1e-12), tau
    # two directions, one slow: RMS over them
    A, B = np.diag([0.5, 0.99]), np.diag([0.5, 0.01])
    t = step_settling_time(A, B, -np.eye(2), np.eye(2), dt)
    k = next(
        k for k in range(10000) if math.sqrt((0.5 ** (2 * k) + 0.99 ** (2 * k)) / 2) <= 1 / math.e
    )
    assert t == pytest.approx(k * dt, abs=1e-12)
    assert (
        step_settling_time([[1.0]], [[1.0]], [[1.0]], [[1.0]], dt, horizon_s=3.0) == 3.0
    )  # unstable


def test_the_screening_may_arm_at_each_filters_time_constant():
    e = EngineModel()
    ktf, ctf = (make_estimator(k, e, fault_arm_s=None) for k in ("KTF", "CTF"))
    # the paper's KTF absorbs a mismatch slowly (its innovation: 1/e after about 11 s), the
    # CTF within half a second (then the window it needs to learn the variance: 0.5 s)
    assert 5.0 < ktf.fault_arm_s < 20.0
    assert ktf.fault_arm_s == pytest.approx(arm_time_s(ktf, L.KIND_KTF, 2.0, 0.5))
    assert ctf.fault_arm_s == pytest.approx(0.5)
    assert 0.3 < arm_time_s(ctf, L.KIND_CTF, 2.0) < 0.5
    assert make_estimator("prior_ekf", e, fault_arm_s=None).fault_arm_s == 2.0  # no linear map
    assert make_estimator("KTF", e, fault_arm_s=3.5).fault_arm_s == 3.5  # a given one stays
    assert make_estimator("CTF", e).fault_arm_s == 2.0  # the default (screening.AUTO: why)


def test_onboard_sensor_models_are_the_nominal_sensors():
    inf = EngineModel(load_engine("reference-real", effects="informed"))
    lean = EngineModel(load_engine("reference-real", effects="lean"))
    w5 = float(inf.design_point.output("W5"))
    assert nominal_dynamics(inf, "T46") == {
        "lag_s": 0.5,
        "lag_flow": "W5",
        "lag_flow_ref": w5,
        "lag_exponent": 0.5,
    }
    assert nominal_dynamics(inf, "P3") == {"lag_s": 0.02} and nominal_dynamics(inf, "N1") == {}
    assert nominal_dynamics(lean, "T5") == {}
    tab = make_estimator("CTF", inf).sensor_models()  # N1 N2 P3 T5
    assert list(tab[:, SENSOR.lag_s]) == [0.0, 0.0, 0.02, 0.5]
    assert tab[3, SENSOR.flow_ref] == w5 and tab[3, SENSOR.flow_slot] == inf.arch.slot("W5")
    assert not tab[:, [SENSOR.noise, SENSOR.amplitude, SENSOR.bias]].any()
    assert not make_estimator("CTF", lean).sensor_models()[:, SENSOR.lag_s].any()


def test_a_fast_chop_compares_like_with_like(monkeypatch):
    """The real engine with exactly the informed physics (no unknowns), its thermocouple lagged:
    a 0.2 s PLA chop. The CTF on the informed model (the lag in its sensor model) tracks it
    exactly; the same model without the sensor lag is 20 % off in T5, which the divergence
    guard allows for (its sensor-lag allowance: the model lacks the lag) instead of stopping.
    Both engines step with Heun here, whose solves are exact to the Newton tolerance: the default
    ``lintrap`` solves linearly on each engine's own kept Jacobian, so two engines with the same
    physics but different Jacobian histories differ by its integration error (1.4e-6 of thrust
    in this chop, inside the step's 1e-4 budget), which would hide what this test checks."""
    from turbotrack.engine import tstep
    from turbotrack.simulation.runner import run_scenario

    monkeypatch.setattr(tstep, "DEFAULT_METHOD", "heun")
    from turbotrack.simulation.scenario import parse_scenario

    physics = [x for x in EFFECTS if x not in FIDELITY["informed"]]
    no_lag = [x for x in physics if x != "sensor_dynamics"]
    d = {
        "name": "chop",
        "engine": "reference-real",
        "duration_s": 1.5,
        "profiles": {"pla_deg": [[0.0, 70.0], [0.2, 70.0], [0.4, 55.0]]},
        "real_engine": {"effects": physics},
        "onboard": {"engine": "reference-real", "effects": "informed"},
        "estimators": [
            {"kind": "CTF"},
            {"kind": "CTF", "name": "CTF_nolag", "onboard_effects": no_lag},
        ],
    }
    r = run_scenario(parse_scenario(d))
    # (to the matching solvers' tolerance: two engines on their own Newton paths)
    assert np.abs(r["CTF_e_T5"]).max() < 1e-7 and np.abs(r["Fn_CTF"] / r["Fn"] - 1).max() < 1e-7
    assert np.abs(r["CTF_nolag_e_T5"]).max() > 0.2  # beyond the gross limit (5 x 5 %)
    assert r.meta["sensor_faults_declared"] == {"CTF": [], "CTF_nolag": []}


def test_soak_fractions_are_per_sensor_data():
    """The heat-soak fraction of each sensor (screening.SOAK_FRAC; aliases resolve), one
    number for every sensor where given, the EP_SOAK block of the compiled tables."""
    from turbotrack.errors import EstimatorError
    from turbotrack.estimation.screening import SOAK_FRAC, SOAK_FRAC_OTHER, soak_fractions

    arch = EngineModel().arch
    got = soak_fractions(("N1", "N2", "P3", "T46", "P21"), arch)
    want = [SOAK_FRAC["N1"], SOAK_FRAC["N2"], SOAK_FRAC["P3"], SOAK_FRAC["T5"], SOAK_FRAC_OTHER]
    assert list(got) == want
    assert SOAK_FRAC["P3"] < SOAK_FRAC["T5"]  # the pressure soaks less than the thermocouple
    assert list(soak_fractions(("N1", "T5"), arch, 0.1)) == [0.1, 0.1]
    jet = load_engine("turbojet").arch  # one shaft (N): the table's N1, N2 do not apply
    assert list(soak_fractions(("N", "P3", "T5"), jet)) == [
        SOAK_FRAC_OTHER,
        SOAK_FRAC["P3"],
        SOAK_FRAC["T5"],
    ]
    e = EngineModel()
    for given, want in ((None, list(soak_fractions(DEFAULT, arch))), (0.3, [0.3] * 4)):
        est = make_estimator("CTF", e, fault_soak_frac=given)
        o = est.table[0, L.EP_SOAK]
        assert list(est.params[o : o + 4]) == want
    with pytest.raises(EstimatorError, match="fault_soak_frac"):
        make_estimator("CTF", e, fault_soak_frac=1.5)
    # an onboard model with the nominal heat soak (informed, full): only the thermal scatter
    # is left to allow for, SOAK_FRAC_SOAKED (a sensor it does not name keeps SOAK_FRAC's)
    from turbotrack.estimation.screening import SOAK_FRAC_SOAKED

    for fid in ("informed", "full"):
        soaked = load_engine("reference-real", effects=fid).arch
        got = soak_fractions(("N1", "N2", "P3", "T5", "P21"), soaked)
        want = [SOAK_FRAC_SOAKED[k] for k in ("N1", "N2", "P3", "T5")] + [SOAK_FRAC_OTHER]
        assert list(got) == want, fid
        assert all(SOAK_FRAC_SOAKED[k] < SOAK_FRAC[k] for k in SOAK_FRAC_SOAKED)
    lean = load_engine("reference-real", effects="lean").arch
    assert list(soak_fractions(DEFAULT, lean)) == [SOAK_FRAC[k] for k in DEFAULT]


DEFAULT = ("N1", "N2", "P3", "T5")


def test_a_p3_bias_after_a_throttle_step_is_declared():
    """Realistic (reference-real, informed onboard model, noise): a 4 % P3 bias 1.5 s after a
    throttle step. P3's heat-soak fraction (not the thermocouple's) keeps its threshold below
    4 %: the CTF declares it within 0.1 s; with the thermocouple's fraction for every sensor
    (the former single fraction) it is not declared."""
    from turbotrack.simulation.runner import run_scenario
    from turbotrack.simulation.scenario import parse_scenario

    def run(**over):
        d = {
            "name": "p3-after-step",
            "engine": "reference-real",
            "duration_s": 8.5,
            "profiles": {
                "pla_deg": [[0.0, 70.0], [2.0, 70.0], [4.0, 62.0], [5.0, 62.0], [6.0, 66.0]]
            },
            "health": {"events": [{"name": "hpt_eff", "t_s": 1.0, "delta": -0.01}]},
            "sensors": {
                "noise": "gaussian",
                "amplitude": 0.002,
                "seed": 11,
                "faults": [{"sensor": "P3", "kind": "bias", "t_s": 7.5, "value": 0.04}],
            },
            "onboard": {"engine": "reference-real", "effects": "informed"},
            "estimators": [{"kind": "CTF", **over}],
        }
        return run_scenario(parse_scenario(d)).meta["sensor_faults_declared"]["CTF"]

    ev = run()
    assert [x["sensor"] for x in ev][:1] == ["P3"] and 7.5 <= ev[0]["time_s"] < 7.6
    assert run(fault_soak_frac=0.25) == []
