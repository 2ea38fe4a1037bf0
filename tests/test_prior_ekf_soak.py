"""The prior EKF's heat-soak share of R (estimation/prior_ekf.py ``soak_noise``,
kernels._prior_soak): which sensors it reaches, that it is 0 where the onboard model is
settled, and that it keeps a throttle chop's soak error out of the health estimate."""

import numpy as np
import pytest

from turbotrack import EngineModel, load_engine
from turbotrack.estimation.prior_ekf import PriorKalmanFilter, _station_rank
from turbotrack.simulation.runner import run_scenario
from turbotrack.simulation.scenario import ScenarioError, parse_scenario

SENS = ("N1", "N2", "P3", "T5", "T25", "T3", "P13", "Wf_total")


def test_station_rank_is_the_sae_order():
    assert [_station_rank(s) for s in ("2", "25", "3", "4", "45", "5", "13")] == [
        2.0,
        2.5,
        3.0,
        4.0,
        4.5,
        5.0,
        1.3,
    ]
    assert _station_rank("x") is None and _station_rank("") is None


def test_soak_block_reaches_the_temperatures_behind_each_soaking_element():
    """reference-real's informed model soaks in the HPC (exit 3), the burner (4) and the HPT
    (45): T5 is behind all three, T3 behind the HPC only; speeds, pressures, T25 and the fuel
    flow none. The block carries the fleet prior's soak-rate std and soak_memory_s; it is empty
    with "off", on a
    model that knows the serial's soak rates (effect soak_scatter) or has no heat soak (lean)."""
    informed = EngineModel("reference-real", effects="informed")
    f = PriorKalmanFilter(informed, None, sensors=SENS)
    b = f._soak_block()
    assert f.soak_elements == 3 and b[0] == 3 and b[1] == f.soak_memory_s == 1.0
    rows = b[2:].reshape(3, -1)
    flags = rows[:, 5:]
    t5, t3 = SENS.index("T5"), SENS.index("T3")
    assert np.all(flags[:, t5] == 1.0)
    assert flags[:, t3].tolist() == [1.0, 0.0, 0.0]  # the HPC, first in the gas path
    assert flags.sum() == 4
    np.testing.assert_array_equal(rows[:, 4], f.prior["heat_soak"]["tau_std"])
    a = informed.arch
    assert rows[0, :4].tolist() == [
        a.slot("hpc_Qsoak"),
        a.slot("W3"),
        a.slot("hpc_Tgas"),
        a.slot("hpc_soak_tau"),
    ]
    off = PriorKalmanFilter(informed, None, sensors=SENS, soak_noise="off")
    assert off._soak_block().tolist() == [0.0, 0.0] and off.soak_elements == 0
    eff = sorted(load_engine("reference-real", effects="informed").arch.effects)
    knows = EngineModel("reference-real", effects=eff + ["soak_scatter"])
    assert PriorKalmanFilter(knows, None, sensors=SENS)._soak_block()[0] == 0.0
    lean = EngineModel("reference-real", effects="lean")
    assert PriorKalmanFilter(lean, None, sensors=SENS)._soak_block()[0] == 0.0
    with pytest.raises(ScenarioError, match=r"estimators\[0\]\.soak_noise"):
        parse_scenario(
            {"name": "x", "duration_s": 1.0, "estimators": [{"kind": "prior_ekf", "soak_noise": 1}]}
        )


def _chop(loop="compiled"):
    """A throttle chop at sea level (PLA 70 -> 45 -> 70) on a real engine that differs from the
    informed model only by its health and its serial's soak rates (noise-free, unbiased)."""
    eff = sorted(load_engine("reference-real", effects="informed").arch.effects)
    d = {
        "name": "soak",
        "engine": "reference-real",
        "duration_s": 4.5,
        "real_engine": {
            "effects": eff + ["soak_scatter"],
            "soak_scatter": {"seed": 7, "tau_std": 0.2, "clip_sigma": 3.0},
        },
        "onboard": {"effects": "informed"},
        "control": {"law": "realistic"},
        "profiles": {
            "pla_deg": [[0.0, 70.0], [1.0, 70.0], [1.5, 45.0], [2.5, 45.0], [3.0, 70.0]],
            "alt_m": 0.0,
            "mach": 0.0,
        },
        "health": {"initial": {"hpt_eff": -0.01, "fan_eff": -0.008, "hpc_flow": -0.012}},
        "sensors": {"names": list(SENS)},
        "estimators": [
            {"kind": "prior_ekf", "name": "soak", "design_point": "initial"},
            {"kind": "prior_ekf", "name": "off", "design_point": "initial", "soak_noise": "off"},
        ],
    }
    return run_scenario(parse_scenario(d), loop=loop)


def test_soak_share_is_zero_when_settled_and_keeps_the_chop_out_of_the_health():
    """Before the chop the onboard model is settled (no heat flows to its metal but from the
    start-up's health correction): both filters give the same thrust within 1e-4 points.
    Through the chop the model's metal soaks at the drawing's rates, the real engine's at its
    serial's: without the term the filter takes T5's soak error for health, with it less so
    (its largest |e_F| smaller); the Python loop gives the same rows."""
    r = _chop()
    t, F = r["t"], r["Fn"]
    e = {n: 100.0 * (r["Fn_" + n] - F) / F for n in ("soak", "off")}
    before = (t > 0.2) & (t < 1.0)  # the start-up's health correction soaks a little
    np.testing.assert_allclose(e["soak"][before], e["off"][before], atol=1e-4)
    after = t >= 1.0
    peak = {n: np.abs(v[after]).max() for n, v in e.items()}
    assert np.abs(e["soak"][after] - e["off"][after]).max() > 0.05  # measured 0.095
    assert peak["soak"] < peak["off"] - 0.05  # measured 0.749 against 0.837 %
    p = _chop("python")
    np.testing.assert_array_equal(r["Fn_soak"], p["Fn_soak"])


def test_speed_walk_follows_the_models_actuator_dynamics():
    """speed_rate None (the default): 1e-3 on a model with the nominal actuator dynamics (the
    informed one), 2e-3 without (lean); a given value is kept; Qd's speed block is its square
    times dt."""
    from turbotrack.estimation.prior_ekf import SPEED_RATE

    inf = PriorKalmanFilter(EngineModel("reference-real", effects="informed"), None)
    lean = PriorKalmanFilter(EngineModel("reference-real", effects="lean"), None)
    assert (inf.speed_rate, lean.speed_rate) == (SPEED_RATE[True], SPEED_RATE[False])
    assert SPEED_RATE[True] == 1e-3 and SPEED_RATE[False] == 2e-3
    g = PriorKalmanFilter(EngineModel("reference-real", effects="lean"), None, speed_rate=5e-4)
    assert g.speed_rate == 5e-4
    n = inf.n_shafts
    np.testing.assert_allclose(np.diag(inf.Qd)[:n], 1e-3**2 * inf.dt, rtol=1e-12)
