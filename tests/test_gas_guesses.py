"""The cheaper gas-property solves of the cycle (issue 22): the sonic temperature's Newton with
its exact slope, and the turbomachines' exit temperatures started from the constant-cp estimate.
Each gives the temperature of the old solve to the solve's own tolerance over the whole table
range, for air and combustion products at several fuel-air ratios, in fewer iterations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from turbotrack import gas
from turbotrack.engine import components as C

FARS = [0.0, 0.01, 0.02, 0.03, 0.05, gas.FAR_STOICH]
TGRID = np.linspace(gas.T_MIN, gas.T_MAX, 45)


def _sonic_old(Tt, far):
    """The sonic temperature's Newton before release 0.3 (gamma's own derivative neglected:
    linear convergence, stopped at a step below 1e-10): (Ts, iterations)."""
    R = gas.gas_R(far)
    ht = gas.h(Tt, far)
    Ts = Tt / 1.2
    for k in range(30):
        g = gas.gamma(Ts, far)
        f = 2.0 * (ht - gas.h(Ts, far)) - g * R * Ts
        dT = f / (2.0 * g * R / (g - 1.0) + g * R)
        Ts += dT
        if abs(dT) < 1e-10 * Ts:
            return Ts, k + 1
    return Ts, 30


def _sonic_residual(Ts, Tt, far):
    """2 (h(Tt) - h(Ts)) / (gamma R Ts) - 1: zero at Mach 1."""
    R = gas.gas_R(far)
    return 2.0 * (gas.h(Tt, far) - gas.h(Ts, far)) / (gas.gamma(Ts, far) * R * Ts) - 1.0


@pytest.mark.parametrize("far", FARS)
def test_sonic_temperature_same_root_fewer_iterations(far):
    new_its, old_its = [], []
    for Tt in TGRID:
        Ts, ht, its = C.sonic_temperature_its(Tt, far)
        Ts_old, k_old = _sonic_old(Tt, far)
        assert ht == gas.h(Tt, far)
        assert C.sonic_temperature(Tt, far) == Ts
        # the old solve's own tolerance (its step below 1e-10 of Ts)
        assert Ts == pytest.approx(Ts_old, rel=1e-9, abs=0.0), (Tt, far)
        # the new root is exact to round-off: the residual of the sonic condition
        assert abs(_sonic_residual(Ts, Tt, far)) < 1e-12, (Tt, far)
        assert abs(_sonic_residual(Ts, Tt, far)) <= abs(_sonic_residual(Ts_old, Tt, far)) + 1e-14
        new_its.append(its)
        old_its.append(k_old)
    new_its, old_its = np.array(new_its), np.array(old_its)
    assert (new_its <= old_its).all()
    assert new_its.max() <= 4, new_its
    assert new_its.mean() < old_its.mean() - 1.0, (new_its.mean(), old_its.mean())


def _newton_h_its(hval, far, T):
    """Iterations of gas.T_from_h's Newton (the same stopping rule, thermo._RTOL) from T."""
    for k in range(20):
        Tn = T + (hval - gas.h(T, far)) / gas.cp(T, far)
        if abs(Tn - T) <= 1e-6 * T:
            return k + 1
        T = Tn
    return 20


@pytest.mark.parametrize("far", FARS)
def test_turbomachine_exit_guess(far):
    """The exit temperature of a compression (air) or expansion (products) from the constant-cp
    first guess T_in + (T_is - T_in) / eff (compressor), T_in - eff (T_in - T_is) (turbine): the
    same temperature as from the isentropic end T_is, in fewer iterations."""
    R = gas.gas_R(far)
    its_new, its_old = [], []
    for Tt_in in TGRID:
        for pr in (1.2, 1.6, 3.0, 8.0):
            for eff in (0.6, 0.8, 0.9):
                if far == 0.0:  # compressor
                    T_is = gas.T_from_phi(gas.phi(Tt_in, 0.0) + R * math.log(pr), 0.0, Tt_in)
                    hout = gas.h(Tt_in, 0.0) + (gas.h(T_is, 0.0) - gas.h(Tt_in, 0.0)) / eff
                    guess = Tt_in + (T_is - Tt_in) / eff
                else:  # turbine
                    T_is = gas.T_from_phi(gas.phi(Tt_in, far) - R * math.log(pr), far, Tt_in)
                    hout = gas.h(Tt_in, far) - eff * (gas.h(Tt_in, far) - gas.h(T_is, far))
                    guess = Tt_in - eff * (Tt_in - T_is)
                if not (gas.T_MIN <= guess <= 3000.0):
                    continue
                T_new = gas.T_from_h(hout, far, guess)
                T_old = gas.T_from_h(hout, far, T_is)
                assert T_new == pytest.approx(T_old, rel=1e-12, abs=0.0)
                assert gas.h(T_new, far) == pytest.approx(hout, rel=1e-12, abs=1e-6)
                its_new.append(_newton_h_its(hout, far, guess))
                its_old.append(_newton_h_its(hout, far, T_is))
    its_new, its_old = np.array(its_new), np.array(its_old)
    assert (its_new <= its_old).all()
    assert its_new.mean() < its_old.mean() - 0.5, (its_new.mean(), its_old.mean())


def test_sonic_nan_stays_nan():
    """A non-finite total temperature is not turned into a number."""
    assert math.isnan(C.sonic_temperature(math.nan, 0.0))
