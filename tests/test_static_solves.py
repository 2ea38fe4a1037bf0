"""The cheaper static-state solves of the mixer (issue 22): subsonic_static_ht and mixer_h stop
their Newton iterations on the error predicted from quadratic convergence (newton_done) and start
from a Mach number solved to its use as a first guess, and the turbomachines start their
isentropic temperatures at the inlet's cp. Each gives the state of the solve before release 0.3
to that solve's own tolerance (1e-12 of the static temperature) over the table range, for air and
combustion products."""

from __future__ import annotations

import math

import numpy as np
import pytest

from turbotrack import gas
from turbotrack.engine import components as C


def _subsonic_ts_old(W, A, Tt, Pt, far):
    """The static temperature of subsonic_static_ht before release 0.3 (Mach to 1e-6, Newton
    on Ts stopped at a step below 1e-12 of Ts); None where it went to the sonic bracket."""
    target = W / A
    R = gas.gas_R(far)
    g = gas.gamma(Tt, far)
    ff = target * math.sqrt(R * Tt) / Pt
    gm = (g + 1.0) / (2.0 * (g - 1.0))
    ff_max = math.sqrt(g) * (0.5 * (g + 1.0)) ** (-gm)
    ht, phit = gas.h(Tt, far), gas.phi(Tt, far)
    if not ff < 0.995 * ff_max:
        return None
    M = min(0.3, ff / ff_max)
    for _ in range(30):
        k = 1.0 + 0.5 * (g - 1.0) * M * M
        f = math.sqrt(g) * M * k ** (-gm)
        dM = (ff - f) / (f * (1.0 / M - (g + 1.0) * 0.5 * M / k))
        M = min(max(M + dM, 1e-6), 0.999)
        if abs(dM) < 1e-6 * M:
            break
    Ts = Tt / (1.0 + 0.5 * (g - 1.0) * M * M)
    for _ in range(30):
        cps = gas.cp(Ts, far)
        V2 = 2.0 * (ht - gas.h(Ts, far))
        Ps = Pt * math.exp((gas.phi(Ts, far) - phit) / R)
        slope = cps / (R * Ts) - 1.0 / Ts - cps / V2
        if slope >= 0.0:
            return None
        Ts_new = Ts + (math.log(target) - math.log(Ps / (R * Ts) * math.sqrt(V2))) / slope
        if abs(Ts_new - Ts) < 1e-12 * Ts:
            return Ts_new
        Ts = Ts_new
    return None


def _ts_from(Tt, Pt, far, Ps):
    """The static temperature on the isentrope of (Tt, Pt) at static pressure Ps."""
    R = gas.gas_R(far)
    return gas.T_from_phi(gas.phi(Tt, far) + R * math.log(Ps / Pt), far, Tt)


@pytest.mark.parametrize("far", [0.0, 0.02, gas.FAR_STOICH])
def test_subsonic_static_equals_the_old_solve(far):
    worst_ps = worst_v2 = 0.0
    n = 0
    for Tt in np.linspace(250.0, 2200.0, 14):
        Pt = 3.0e5
        W_max = C.subsonic_static_ht(1e4, 0.1, Tt, Pt, far)[3] + 1.0  # excess + 1 = 1e4 / W_ch
        for frac in (0.05, 0.2, 0.5, 0.8, 0.95, 0.99):
            W = frac * 1e4 / W_max
            Ts_old = _subsonic_ts_old(W, 0.1, Tt, Pt, far)
            Ps, V, M, excess, ht = C.subsonic_static_ht(W, 0.1, Tt, Pt, far)
            assert excess == 0.0 and ht == gas.h(Tt, far)
            if Ts_old is None:
                continue
            Ps_o, V_o, flux_o, M_o = C.static_from_total(Tt, Pt, far, Ts_old)
            # the old solve's tolerance, 1e-12 of Ts, as it moves Ps (d ln Ps = cp/R d ln Ts)
            # and V^2 (d V^2 = -2 cp dTs)
            cps = gas.cp(Ts_old, far)
            worst_ps = max(worst_ps, abs(Ps / Ps_o - 1.0) / (cps / gas.gas_R(far)))
            worst_v2 = max(worst_v2, abs(V * V - V_o * V_o) / (2.0 * cps * Ts_old))
            n += 1
    assert n > 40
    assert worst_ps < 1e-12 and worst_v2 < 1e-12, (worst_ps, worst_v2)


def _mixer_case(scale):
    W1, Tt1, far1, A1 = 55.0 * scale, 1035.0, 0.022, 0.22
    W2, Tt2, far2, A2 = 36.0 * scale, 422.0, 0.0, 0.118
    Pt1, Pt2 = 338e3, 326e3
    Ps1, V1, M1, x1, h1 = C.subsonic_static_ht(W1, A1, Tt1, Pt1, far1)
    Ps2, V2, M2, x2, h2 = C.subsonic_static_ht(W2, A2, Tt2, Pt2, far2)
    return (W1, Tt1, far1, Ps1, V1, A1, W2, Tt2, far2, Ps2, V2, A2, h1, h2)


def _mixer_ts_old(W1, Tt1, far1, Ps1, V1, A1, W2, Tt2, far2, Ps2, V2, A2, h1, h2):
    """mixer_h's exit static temperature before release 0.3 (a step below 1e-12 of Ts)."""
    W = W1 + W2
    far = W / (W1 / (1.0 + far1) + W2 / (1.0 + far2)) - 1.0
    ht = (W1 * h1 + W2 * h2) / W
    Tt = gas.T_from_h(ht, far, (W1 * Tt1 + W2 * Tt2) / W)
    imp = (Ps1 * A1 + W1 * V1 + Ps2 * A2 + W2 * V2) / W
    R = gas.gas_R(far)
    Vg = (W1 * V1 + W2 * V2) / W
    Ts = Tt - 0.5 * Vg * Vg / gas.cp(Tt, far)
    for _ in range(40):
        V = math.sqrt(2.0 * (ht - gas.h(Ts, far)))
        dV = -gas.cp(Ts, far) / V
        df = R / V - R * Ts / (V * V) * dV + dV
        Ts_new = Ts - (R * Ts / V + V - imp) / df
        if abs(Ts_new - Ts) < 1e-12 * Ts:
            return Ts_new, Tt, far
        Ts = Ts_new
    raise AssertionError("no convergence")


@pytest.mark.parametrize("scale", [0.3, 0.6, 1.0, 1.3, 1.6])
def test_mixer_equals_the_old_solve(scale):
    a = _mixer_case(scale)
    W, Tt, Pt, far, Ps, V, M, excess = C.mixer_h(*a)
    assert excess == 0.0 and M < 1.0
    Ts_old, Tt_old, far_old = _mixer_ts_old(*a)
    assert Tt == Tt_old and far == far_old
    R = gas.gas_R(far)
    ht = (a[0] * a[12] + a[6] * a[13]) / W
    V_o = math.sqrt(2.0 * (ht - gas.h(Ts_old, far)))
    Ps_o = W * R * Ts_old / (V_o * (a[5] + a[11]))
    cps = gas.cp(Ts_old, far)
    # the old solve's tolerance, 1e-12 of Ts, as it moves V^2 (d V^2 = -2 cp dTs) and Ps
    assert abs(V * V - V_o * V_o) / (2.0 * cps * Ts_old) < 1e-12
    assert abs(Ps / Ps_o - 1.0) < 1e-12 * (1.0 + cps * Ts_old / (V_o * V_o))
    assert abs(_ts_from(Tt, Pt, far, Ps) / Ts_old - 1.0) < 1e-9  # the state on its isentrope


def test_newton_done():
    # a step below the tolerance stops; a larger one only after a quadratic contraction
    assert C.newton_done(1e-10, 0.0, 1000.0, 1e-12)
    assert not C.newton_done(1e-6, 0.0, 1000.0, 1e-12)
    assert C.newton_done(1e-6, 1.0, 1000.0, 1e-12)  # predicted error 1e-18 K
    assert not C.newton_done(1e-3, 2e-3, 1000.0, 1e-12)  # slow contraction: not converged


@pytest.mark.parametrize("far", [0.0, 0.02])
def test_turbomachine_isentropic_temperatures_unchanged(far):
    """The isentropic end temperature from the turbines' new first guess (the inlet's cp)
    equals the one from the old guess (the fixed exponent) to T_from_phi's own accuracy."""
    R = gas.gas_R(far)
    for Tt in (400.0, 900.0, 1500.0):
        for pr in (1.3, 2.5, 5.0, 20.0):
            target = gas.phi(Tt, far) - R * math.log(pr)
            T_new = gas.T_from_phi(target, far, Tt * math.exp(-R * math.log(pr) / gas.cp(Tt, far)))
            T_old = gas.T_from_phi(target, far, Tt * pr**-0.25)
            assert abs(T_new - T_old) <= 1e-11 * T_old


def test_compressor_read_surge_equals_two_reads():
    from turbotrack import EngineModel
    from turbotrack.engine import layout as L
    from turbotrack.maps.interp import compressor_read_f, compressor_read_surge_f

    e = EngineModel()
    mb = e.data.mb
    mk = int(mb[L.MB_MAPS + 0])
    for nc in (0.3, 0.7, 0.95, 1.05, 1.3):  # inside and beyond the speed axis
        for r in (0.5, 1.5, 2.0, 2.6, 3.5):
            for rs in (1.0, 1.2):
                got = compressor_read_surge_f(mb, mk, nc, r, rs)
                a = compressor_read_f(mb, mk, nc, r)
                b = compressor_read_f(mb, mk, nc, rs)
                assert got == (*a, b[0], b[1])
