"""Pure physics kernels of the engine components (compiled with numba).

Each kernel maps inlet total conditions, its parameters and its health modifiers to outlet
conditions and a few scalars. None solves a matching problem, reads a file or keeps state: the
cycle (:mod:`turbotrack.engine.cycle`) wires them station to station and the solver closes the
loop. Units: SI throughout (K, Pa, kg/s, J/kg, W, m^2); spool speeds in rpm.
"""

from __future__ import annotations

import math

import numba

from ..gas.thermo import T_from_h, T_from_phi, cp, cp_slope, gamma, gas_R, h, h_cp, h_phi_cp, phi
from ..maps.interp import compressor_read_surge_f, turbine_read_f

T_STD = 288.15  # [K] reference temperature of corrected quantities
P_STD = 101325.0  # [Pa] reference pressure of corrected quantities

_jit = numba.njit(cache=True, fastmath=False)


@_jit
def inlet_recovery(mach):
    """Total-pressure recovery of the inlet [-] (MIL-E-5008B): 1 up to Ma 1, then
    1 - 0.075 (Ma - 1)^1.35."""
    if mach <= 1.0:
        return 1.0
    return 1.0 - 0.075 * (mach - 1.0) ** 1.35


@_jit
def compressor(
    Tt_in, Pt_in, N, rline, s_nc, s_wc, s_pr, s_eff, d_eff, d_flow, mb, mk, r_stall, d_pts=0.0
):
    """A compressor on its scaled map.

    Parameters: Tt_in [K], Pt_in [Pa] inlet totals (air, FAR 0); N [rpm] shaft speed; rline [-] the
    map R-line; s_nc [1/rpm], s_wc [-], s_pr [-], s_eff [-] the map scalars; d_eff, d_flow [-] the
    health modifiers; mb, mk the map (its block at header offset mk of the buffer mb, see
    :func:`turbotrack.maps.interp.map_block`); r_stall [-] the surge line's R-line; d_pts [-]
    an efficiency deviation added in points (the map-shape error, :mod:`.map_shape`).

    Returns (W [kg/s], Tt_out [K], Pt_out [Pa], dh [J/kg], PR [-], eff [-], Nc_map [-],
    Wc [kg/s] corrected flow, surge margin [-], off-map code).
    """
    theta = Tt_in / T_STD
    delta = Pt_in / P_STD
    nc_map = s_nc * N / math.sqrt(theta)
    wc_m, pr_m, eff_m, code, wc_s, pr_s = compressor_read_surge_f(mb, mk, nc_map, rline, r_stall)
    wc = s_wc * wc_m * (1.0 + d_flow)
    pr = s_pr * (pr_m - 1.0) + 1.0
    eff = s_eff * eff_m * (1.0 + d_eff) + d_pts
    W = wc * delta / math.sqrt(theta)
    R = gas_R(0.0)
    h_in, phi_in, cp_in = h_phi_cp(Tt_in, 0.0)
    Rlnpr = R * math.log(pr)
    # first guess at the inlet's cp, T_in pr^(R/cp_in): 1e-4 to 1e-2 off (the fixed exponent
    # 0.2857, 2-10 % off, took one Newton iteration more)
    T_is = T_from_phi(phi_in + Rlnpr, 0.0, Tt_in * math.exp(Rlnpr / cp_in))
    dh = (h(T_is, 0.0) - h_in) / eff
    # first guess at constant cp, T_in + (T_is - T_in) / eff: within ~1e-3 of the answer (the
    # isentropic end T_is, 5-10 % off, took one Newton iteration more)
    Tt_out = T_from_h(h_in + dh, 0.0, Tt_in + (T_is - Tt_in) / eff)
    # surge margin at constant corrected speed: (PR_s / Wc_s) / (PR / Wc) - 1
    pr_surge = s_pr * (pr_s - 1.0) + 1.0
    wc_surge = s_wc * wc_s * (1.0 + d_flow)
    sm = (pr_surge / wc_surge) / (pr / wc) - 1.0
    return W, Tt_out, Pt_in * pr, dh, pr, eff, nc_map, wc, sm, code


@_jit
def turbine(Tt_in, Pt_in, far, N, pr, s_np, s_wp, s_pr, s_eff, d_eff, d_flow, mb, mk, d_pts=0.0):
    """A turbine on its scaled map.

    Parameters: Tt_in [K], Pt_in [Pa], far [-] inlet; N [rpm]; pr [-] total pressure ratio
    (inlet/exit); s_np [1/rpm*sqrt(K)] speed scalar (map speed in percent), s_wp [-] flow scalar,
    s_pr [-] so PR_map = 1 + s_pr (PR - 1), s_eff [-]; d_eff, d_flow [-] health; mb, mk the map
    block (as for :func:`compressor`); d_pts [-] an efficiency deviation in points.

    Returns (W_map [kg/s] the flow the map passes, Tt_out [K], Pt_out [Pa], dh [J/kg] specific work,
    eff [-], Np_map [%], off-map code).
    """
    np_map = s_np * N / math.sqrt(Tt_in)
    pr_map = 1.0 + s_pr * (pr - 1.0)
    wp_m, eff_m, code = turbine_read_f(mb, mk, np_map, pr_map)
    W = s_wp * wp_m * (1.0 + d_flow) * Pt_in / math.sqrt(Tt_in)
    eff = s_eff * eff_m * (1.0 + d_eff) + d_pts
    R = gas_R(far)
    h_in, phi_in, cp_in = h_phi_cp(Tt_in, far)
    Rlnpr = R * math.log(pr)
    # first guess at the inlet's cp (as the compressor's; the fixed exponent 0.25 was 2-8 % off)
    T_is = T_from_phi(phi_in - Rlnpr, far, Tt_in * math.exp(-Rlnpr / cp_in))
    dh = eff * (h_in - h(T_is, far))
    Tt_out = T_from_h(h_in - dh, far, Tt_in - eff * (Tt_in - T_is))  # guess at constant cp
    return W, Tt_out, Pt_in / pr, dh, eff, np_map, code


@_jit
def mix_streams(W1, Tt1, far1, W2, Tt2, far2):
    """Two streams mixed at constant total pressure (energy and species): (W, Tt, FAR) of the
    mixture. Used for cooling air returned at a turbine exit."""
    W = W1 + W2
    fuel = W1 * far1 / (1.0 + far1) + W2 * far2 / (1.0 + far2)
    far = fuel / (W - fuel)
    h_mix = (W1 * h(Tt1, far1) + W2 * h(Tt2, far2)) / W
    return W, T_from_h(h_mix, far, Tt1), far


@_jit
def burner(W_in, Tt_in, far_in, Wf, eff, lhv):
    """Heat addition by burning fuel (main burner or afterburner), fuel enthalpy at 298.15 K.

    W_in [kg/s] inlet flow (air + fuel already burnt), Tt_in [K], far_in [-] inlet fuel-air ratio,
    Wf [kg/s] fuel added, eff [-] combustion efficiency, lhv [J/kg] lower heating value.
    Returns (W_out [kg/s], Tt_out [K], far_out [-]).
    """
    W_air = W_in / (1.0 + far_in)
    far_out = far_in + Wf / W_air
    W_out = W_in + Wf
    h_out = (W_in * h(Tt_in, far_in) + eff * Wf * lhv) / W_out
    Tt_out = T_from_h(h_out, far_out, Tt_in + 0.9 * Wf * lhv / (W_out * 1200.0))
    return W_out, Tt_out, far_out


@_jit
def newton_done(dT, dT_prev, T, rtol):
    """Whether a Newton iteration may stop after its step ``dT`` [K] (the one before it
    ``dT_prev``, 0.0 on the first) with the solution T + dT within ``rtol`` * T: the step itself
    below that (the test of a linearly converging iteration), or, in quadratic convergence
    (error e' ~ C e^2, C ~ |dT| / dT_prev^2), the error left, |dT|^3 / dT_prev^2, below it. The
    second saves the last iteration that only confirms a root already exact to the tolerance."""
    a = abs(dT)
    return a < rtol * T or a * a * a < rtol * T * dT_prev * dT_prev


@_jit
def static_from_total(Tt, Pt, far, Ts):
    """Static state on the isentrope of (Tt, Pt) at static temperature Ts [K].

    Returns (Ps [Pa], V [m/s], flux rho*V [kg/s/m^2], Mach [-])."""
    return static_from_total_ht(Tt, Pt, far, Ts, h(Tt, far), phi(Tt, far))


@_jit
def static_from_total_ht(Tt, Pt, far, Ts, ht, phit):
    """:func:`static_from_total` with the totals' enthalpy ``ht`` = h(Tt, far) [J/kg] and entropy
    function ``phit`` = phi(Tt, far) [J/kg/K] the caller already has (the same numbers: a caller
    that computed them does not compute them again)."""
    R = gas_R(far)
    dh = ht - h(Ts, far)
    V = math.sqrt(2.0 * dh) if dh > 0.0 else 0.0
    Ps = Pt * math.exp((phi(Ts, far) - phit) / R)
    a = math.sqrt(gamma(Ts, far) * R * Ts)
    return Ps, V, Ps / (R * Ts) * V, V / a


#: the static-temperature Newtons of :func:`subsonic_static_ht` and :func:`mixer_h` leave an
#: error below this (relative; see :func:`newton_done`)
STATIC_RTOL = 1e-12
#: the constant-gamma Mach number that starts :func:`subsonic_static_ht` is solved to this
#: (relative; it is a first guess only)
SUBSONIC_MACH_RTOL = 1e-4

#: the sonic temperature's Newton stops after a step below this (relative): its convergence is
#: quadratic, so the step's own error, ~ |f''/(2 f')| dT^2 < 1e-15 Ts, is round-off
SONIC_RTOL = 1e-7


@_jit
def sonic_temperature_its(Tt, far):
    """:func:`sonic_temperature` and what it computed on the way: (Ts [K], ht = h(Tt, far)
    [J/kg], Newton iterations)."""
    R = gas_R(far)
    ht = h(Tt, far)
    Ts = Tt / 1.2
    its = 0
    for _ in range(30):
        its += 1
        c, dc = cp_slope(Ts, far)
        cv = c - R
        g = c / cv
        f = 2.0 * (ht - h(Ts, far)) - g * R * Ts
        # the exact slope: -2 cp - R (gamma + Ts dgamma/dTs), dgamma/dTs = -R (dcp/dT) / cv^2
        # (quadratic convergence: 3-4 iterations; without gamma's own derivative 5-6)
        dT = f / (2.0 * c + R * (g - Ts * R * dc / (cv * cv)))
        Ts += dT
        if not (abs(dT) > SONIC_RTOL * Ts):  # converged, or NaN (then Ts is NaN too)
            break
    return Ts, ht, its


@_jit
def sonic_temperature_ht(Tt, far):
    """:func:`sonic_temperature` and the totals' enthalpy it computed on the way: (Ts [K],
    ht = h(Tt, far) [J/kg])."""
    Ts, ht, _ = sonic_temperature_its(Tt, far)
    return Ts, ht


@_jit
def sonic_temperature(Tt, far):
    """Static temperature [K] at Mach 1 on the isentrope of total temperature Tt [K]."""
    return sonic_temperature_ht(Tt, far)[0]


@_jit
def _sonic_state(Tt, Pt, far):
    Ts, ht = sonic_temperature_ht(Tt, far)
    Ps, V, flux, M = static_from_total_ht(Tt, Pt, far, Ts, ht, phi(Tt, far))
    return Ts, Ps, V, flux


@_jit
def subsonic_static(W, A, Tt, Pt, far):
    """Subsonic static state of a flow W [kg/s] at totals Tt [K], Pt [Pa] through area A [m^2]:
    (Ps [Pa], V [m/s], Mach [-], excess [-]) of :func:`subsonic_static_ht`."""
    Ps, V, M, excess, _ = subsonic_static_ht(W, A, Tt, Pt, far)
    return Ps, V, M, excess


@_jit
def subsonic_static_ht(W, A, Tt, Pt, far):
    """Subsonic static state of a flow W [kg/s] at totals Tt [K], Pt [Pa] through area A [m^2].

    Newton on the static temperature with the analytic slope
    d ln(rho V)/d Ts = cp/(R Ts) - 1/Ts - cp/V^2 (negative on the subsonic branch, zero at Mach 1),
    started from the constant-gamma solution of the flow function.

    Returns (Ps [Pa], V [m/s], Mach [-], excess [-], ht [J/kg]); excess is 0 where a subsonic
    solution exists and W/W_choked - 1 > 0 where the flow exceeds what the area passes (then the
    state is sonic); ht = h(Tt, far), computed on the way (for a caller that needs it too).
    """
    target = W / A
    R = gas_R(far)
    ht, phit, cpt = h_phi_cp(Tt, far)
    g = cpt / (cpt - R)
    ff = target * math.sqrt(R * Tt) / Pt
    gm = (g + 1.0) / (2.0 * (g - 1.0))
    sg = math.sqrt(g)
    # x ** (-gm) below as exp(-gm log x): a first guess only, and cheaper than pow (pow and log
    # were 7 % and 8 % of B7's samples, the Mach guess's pow most of the former)
    ff_max = sg * math.exp(-gm * math.log(0.5 * (g + 1.0)))
    ln_target = math.log(target)
    if ff < 0.995 * ff_max:
        # the constant-gamma Mach number: only the static temperature's first guess (its error
        # from gamma's variation, 1e-4 to 1e-3, is above 1e-4 M), so to 1e-4 of M, not 1e-6
        M = min(0.3, ff / ff_max)
        for _ in range(30):
            k = 1.0 + 0.5 * (g - 1.0) * M * M
            f = sg * M * math.exp(-gm * math.log(k))
            df = f * (1.0 / M - (g + 1.0) * 0.5 * M / k)
            dM = (ff - f) / df
            M = min(max(M + dM, 1e-6), 0.999)
            if abs(dM) < SUBSONIC_MACH_RTOL * M:
                break
        Ts = Tt / (1.0 + 0.5 * (g - 1.0) * M * M)
        ok = False
        dT_prev = 0.0
        for _ in range(30):
            hs, phis, cps = h_phi_cp(Ts, far)
            V2 = 2.0 * (ht - hs)
            if V2 <= 0.0:
                Ts = Tt * (1.0 - 1e-9)
                V2 = 2.0 * cps * Tt * 1e-9
                phis = phi(Ts, far)
            Ps = Pt * math.exp((phis - phit) / R)
            lnflux = math.log(Ps / (R * Ts) * math.sqrt(V2))
            slope = cps / (R * Ts) - 1.0 / Ts - cps / V2
            if slope >= 0.0:
                break  # at or past Mach 1: go to the sonic check below
            dT = (ln_target - lnflux) / slope
            Ts_new = Ts + dT
            if Ts_new >= Tt:
                Ts_new = 0.5 * (Ts + Tt)
            if newton_done(Ts_new - Ts, dT_prev, Ts, STATIC_RTOL):
                Ts = Ts_new
                ok = True
                break
            dT_prev = Ts_new - Ts
            Ts = Ts_new
        if ok:
            Ps, V, flux, M = static_from_total_ht(Tt, Pt, far, Ts, ht, phit)
            return Ps, V, M, 0.0, ht
    # near or beyond choking: bracket with the exact sonic state
    Ts_s, Ps_s, V_s, flux_s = _sonic_state(Tt, Pt, far)
    if target >= flux_s:
        return Ps_s, V_s, 1.0, target / flux_s - 1.0, ht
    Ts = _bracketed_static(
        Tt,
        Pt,
        far,
        R,
        target,
        ln_target,
        Ts_s,
        Tt,
        Ts_s + 0.5 * (Tt - Ts_s) * (1.0 - target / flux_s),
        -1.0,
    )
    Ps, V, flux, M = static_from_total_ht(Tt, Pt, far, Ts, ht, phit)
    return Ps, V, M, 0.0, ht


@_jit
def _bracketed_static(Tt, Pt, far, R, target, ln_target, lo, hi, Ts, branch):
    """The static temperature in [lo, hi] [K] where the flux rho V equals ``target``
    [kg/s/m^2]: Newton on ln(flux) with the analytic slope, kept inside the bracket (bisection
    otherwise). ``branch`` -1 on the subsonic branch (flux falls with Ts), +1 on the supersonic
    one (flux rises with Ts); ``Ts`` the start."""
    for _ in range(200):
        Ps, V, flux, M = static_from_total(Tt, Pt, far, Ts)
        if branch * (flux - target) < 0.0:
            lo = Ts
        else:
            hi = Ts
        cps = cp(Ts, far)
        slope = cps / (R * Ts) - 1.0 / Ts - cps / max(V * V, 1e-30)
        Ts_new = (
            Ts + (ln_target - math.log(flux)) / slope if branch * slope > 0.0 else 0.5 * (lo + hi)
        )
        if not (lo < Ts_new < hi):
            Ts_new = 0.5 * (lo + hi)
        if abs(Ts_new - Ts) < 1e-12 * Ts or hi - lo < 1e-12 * Ts:
            return Ts_new
        Ts = Ts_new
    return Ts


@_jit
def mixer(W1, Tt1, far1, Ps1, V1, A1, W2, Tt2, far2, Ps2, V2, A2):
    """:func:`mixer_h` with the streams' total enthalpies computed here."""
    return mixer_h(
        W1, Tt1, far1, Ps1, V1, A1, W2, Tt2, far2, Ps2, V2, A2, h(Tt1, far1), h(Tt2, far2)
    )


@_jit
def mixer_h(W1, Tt1, far1, Ps1, V1, A1, W2, Tt2, far2, Ps2, V2, A2, h1, h2):
    """Constant-area complete mixing of two streams; mass, energy and momentum conserved.

    Inlets: flow W [kg/s], total temperature Tt [K], fuel-air ratio far [-], static pressure Ps [Pa],
    velocity V [m/s], area A [m^2] of the core (1) and bypass (2) streams. The exit area is A1 + A2.
    The exit state solves W (R Ts / V + V) = impulse on the subsonic branch, Newton on the exit
    static temperature Ts (V from the energy equation).
    h1, h2 [J/kg]: the streams' total enthalpies h(Tt1, far1), h(Tt2, far2).
    Returns (W [kg/s], Tt [K], Pt [Pa], far [-], Ps [Pa], V [m/s], Mach [-], excess [-]); excess > 0
    when the mixed flow cannot pass the area subsonically (then the sonic state is returned).
    """
    W = W1 + W2
    air = W1 / (1.0 + far1) + W2 / (1.0 + far2)
    far = W / air - 1.0
    ht = (W1 * h1 + W2 * h2) / W
    Tt = T_from_h(ht, far, (W1 * Tt1 + W2 * Tt2) / W)
    A = A1 + A2
    imp = (Ps1 * A1 + W1 * V1 + Ps2 * A2 + W2 * V2) / W
    R = gas_R(far)
    Vg = (W1 * V1 + W2 * V2) / W
    Ts = Tt - 0.5 * Vg * Vg / cp(Tt, far)
    ok = False
    dT_prev = 0.0
    for _ in range(40):
        hs, cps = h_cp(Ts, far)
        V2s = 2.0 * (ht - hs)
        if V2s <= 0.0:
            Ts = Tt * (1.0 - 1e-6)
            continue
        V = math.sqrt(V2s)
        f = R * Ts / V + V - imp
        dV = -cps / V
        df = R / V - R * Ts / (V * V) * dV + dV
        if df <= 0.0:
            break  # at or past Mach 1
        Ts_new = Ts - f / df
        if Ts_new >= Tt:
            Ts_new = 0.5 * (Ts + Tt)
        if newton_done(Ts_new - Ts, dT_prev, Ts, STATIC_RTOL):
            Ts = Ts_new
            ok = True
            break
        dT_prev = Ts_new - Ts
        Ts = Ts_new
    if not ok:
        Ts_s = sonic_temperature(Tt, far)
        V_s = math.sqrt(2.0 * (ht - h(Ts_s, far)))
        g_star = imp - (R * Ts_s / V_s + V_s)
        if g_star <= 0.0:
            Ps = W * R * Ts_s / (V_s * A)
            Pt = Ps * math.exp((phi(Tt, far) - phi(Ts_s, far)) / R)
            return W, Tt, Pt, far, Ps, V_s, 1.0, -g_star / imp
        # bisection-safeguarded Newton between the sonic and the stagnation temperature
        lo, hi = Ts_s, Tt
        Ts = 0.5 * (lo + hi)
        for _ in range(200):
            V = math.sqrt(max(2.0 * (ht - h(Ts, far)), 1e-30))
            f = R * Ts / V + V - imp
            if f > 0.0:
                hi = Ts
            else:
                lo = Ts
            dV = -cp(Ts, far) / V
            df = R / V - R * Ts / (V * V) * dV + dV
            Ts_new = Ts - f / df if df > 0.0 else 0.5 * (lo + hi)
            if not (lo < Ts_new < hi):
                Ts_new = 0.5 * (lo + hi)
            if abs(Ts_new - Ts) < 1e-12 * Ts or hi - lo < 1e-12 * Ts:
                Ts = Ts_new
                break
            Ts = Ts_new
    V = math.sqrt(max(2.0 * (ht - h(Ts, far)), 0.0))
    Ps = W * R * Ts / (V * A)
    Pt = Ps * math.exp((phi(Tt, far) - phi(Ts, far)) / R)
    M = V / math.sqrt(gamma(Ts, far) * R * Ts)
    return W, Tt, Pt, far, Ps, V, M, 0.0


@_jit
def nozzle_convergent(Tt, Pt, far, A8, Pamb, cv):
    """Convergent nozzle of throat area A8 [m^2] exhausting to Pamb [Pa].

    Inlet totals Tt [K], Pt [Pa], far [-]; cv [-] velocity coefficient applied to the ideal jet
    velocity. Returns (W [kg/s] flow the throat passes, Fg [N] gross thrust including the pressure
    term when choked, Ps8 [Pa], V8 [m/s] actual jet velocity, choked flag 1.0/0.0).
    """
    Ts_star, ht = sonic_temperature_ht(Tt, far)
    phit = phi(Tt, far)
    Ps_s, V_s, flux_s, M_s = static_from_total_ht(Tt, Pt, far, Ts_star, ht, phit)
    if Ps_s >= Pamb:
        W = flux_s * A8
        V8 = cv * V_s
        return W, W * V8 + (Ps_s - Pamb) * A8, Ps_s, V8, 1.0
    R = gas_R(far)
    if Pt <= Pamb:
        # no expansion possible: reverse-flow guard, a continuous negative capacity
        W = -A8 * math.sqrt(2.0 * (Pamb - Pt) * Pamb / (R * Tt))
        return W, 0.0, Pamb, 0.0, 0.0
    Ts = T_from_phi(phit + R * math.log(Pamb / Pt), far, Tt * math.sqrt(math.sqrt(Pamb / Pt)))
    V = math.sqrt(2.0 * max(ht - h(Ts, far), 0.0))
    W = Pamb / (R * Ts) * V * A8
    V8 = cv * V
    return W, W * V8, Pamb, V8, 0.0


@_jit
def supersonic_static(W, A, Tt, Pt, far):
    """Supersonic static state of a flow W [kg/s] at totals Tt [K], Pt [Pa] through area A [m^2]
    (the branch below the sonic temperature). Bisection-safeguarded Newton on the static
    temperature between 0.2 Tt and the sonic temperature.

    Returns (Ps [Pa], V [m/s], Mach [-], excess [-]); excess = W/W_choked - 1 > 0 when the area
    cannot pass the flow at all (then the sonic state is returned).
    """
    target = W / A
    R = gas_R(far)
    Ts_s, Ps_s, V_s, flux_s = _sonic_state(Tt, Pt, far)
    if target >= flux_s:
        return Ps_s, V_s, 1.0, target / flux_s - 1.0
    # flux rises with Ts on the supersonic branch, between 0.2 Tt and the sonic temperature
    Ts = _bracketed_static(
        Tt, Pt, far, R, target, math.log(target), 0.2 * Tt, Ts_s, 0.5 * (0.2 * Tt + Ts_s), 1.0
    )
    Ps, V, flux, M = static_from_total(Tt, Pt, far, Ts)
    return Ps, V, M, 0.0


@_jit
def nozzle_cd(Tt, Pt, far, A8, A9, Pamb, cv):
    """Convergent-divergent nozzle, throat area A8 [m^2], exit area A9 [m^2], exhausting to Pamb.

    Choked throat (the ambient pressure below the exit pressure of the subsonic isentropic solution
    for the area ratio): the throat passes the sonic flux times A8 and the flow expands
    isentropically to the supersonic exit state at A9 (over- or under-expanded; shocks inside the
    nozzle are not modelled, as in pyCycle's CD nozzle); gross thrust W cv V9 + (Ps9 - Pamb) A9.
    Otherwise a venturi: subsonic throughout, the exit static pressure equals Pamb and the flow is
    what A9 passes at that state. cv [-] is the velocity coefficient.

    Returns (W [kg/s] throat capacity, Fg [N], Ps8 [Pa], V8 [m/s] at the throat, choked flag,
    Ps9 [Pa], V9 [m/s] (actual), M9 [-] at the exit).
    """
    Ts_star, ht = sonic_temperature_ht(Tt, far)
    phit = phi(Tt, far)
    Ps_s, V_s, flux_s, M_s = static_from_total_ht(Tt, Pt, far, Ts_star, ht, phit)
    W_ch = flux_s * A8
    # exit static pressure of the subsonic (venturi) branch at the choked flow
    Ps_sub, V_sub, M_sub, ex = subsonic_static(W_ch, A9, Tt, Pt, far)
    if Pamb <= Ps_sub:
        Ps9, V9, M9, ex9 = supersonic_static(W_ch, A9, Tt, Pt, far)
        V9a = cv * V9
        return W_ch, W_ch * V9a + (Ps9 - Pamb) * A9, Ps_s, V_s, 1.0, Ps9, V9a, M9
    R = gas_R(far)
    if Pt <= Pamb:
        W = -A9 * math.sqrt(2.0 * (Pamb - Pt) * Pamb / (R * Tt))
        return W, 0.0, Pamb, 0.0, 0.0, Pamb, 0.0, 0.0
    Ts = T_from_phi(phit + R * math.log(Pamb / Pt), far, Tt * math.sqrt(math.sqrt(Pamb / Pt)))
    V = math.sqrt(2.0 * max(ht - h(Ts, far), 0.0))
    W = Pamb / (R * Ts) * V * A9
    V9a = cv * V
    a = math.sqrt(gamma(Ts, far) * R * Ts)
    return W, W * V9a, Pamb, V, 0.0, Pamb, V9a, V / a
