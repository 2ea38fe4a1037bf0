"""Real-gas properties of air and lean kerosene combustion products (numba kernels).

Ideal-gas mixture with frozen composition at complete combustion of C12H23 in
dry air (see :mod:`turbotrack.gas.coefficients` for the data and its source,
NASA/TP-2002-211556). Every mass-specific property is

    P(T, far) = (P_air(T) + far * P_delta(T)) / (1 + far)

with ``far`` the fuel-air ratio [kg fuel / kg air], 0 to ``FAR_STOICH``.

All kernels are ``numba.njit(cache=True)``, take and return float64 scalars in
SI units and allocate nothing, so they can be called from other compiled code
in tight loops. Enthalpy is sensible enthalpy, zero at ``T_REF`` = 298.15 K;
``phi`` is the entropy function ``integral_{T_REF}^{T} cp/T dT`` so that an
isentropic change obeys ``phi(T2) - phi(T1) = R ln(P2/P1)``.

The polynomials are valid from 200 K to 6000 K; outside they are extrapolated
(the temperature solvers clamp to [150, 6000] K). The combustion-products model
(complete combustion, no dissociation) is validated from ``T_MIN`` to ``T_MAX``.
"""

from __future__ import annotations

import math

import numba

from .coefficients import (
    CP_AIR,
    CP_DELTA,
    DCP_AIR,
    DCP_DELTA,
    H_AIR,
    H_DELTA,
    R_AIR,
    R_DELTA,
    S_AIR,
    S_DELTA,
    T_MID,
    T_REF,
)

#: Reference pressure of :func:`entropy` [Pa].
P_REF = 101325.0
#: Lower end of the validated temperature range [K].
T_MIN = 200.0
#: Upper end of the validated temperature range [K].
T_MAX = 2400.0

_T_CLAMP_LO = 150.0
_T_CLAMP_HI = 6000.0
_RTOL = 1e-6  # Newton step tolerance, relative to T (quadratic: the error left after a step
# dT is ~ |dcp/dT| dT^2 / (2 cp) < 1e-13 T for |dT| <= 1e-6 T, so the returned Tn is exact to
# round-off while the confirming extra iteration of a 1e-10 test is saved)
_MAXIT = 20

_R_AIR = float(R_AIR)
_R_DELTA = float(R_DELTA)
_T_MID = float(T_MID)


# --------------------------------------------------------------------------- helpers
@numba.njit(cache=True)
def _rng(T):
    return 0 if T < _T_MID else 1


@numba.njit(cache=True)
def _cp_set(C, r, T, inv):
    return (
        (C[r, 0] * inv + C[r, 1]) * inv
        + C[r, 2]
        + T * (C[r, 3] + T * (C[r, 4] + T * (C[r, 5] + T * C[r, 6])))
    )


@numba.njit(cache=True)
def _h_set(H, r, T, inv, lnT):
    return (
        H[r, 0] * inv
        + H[r, 1] * lnT
        + T * (H[r, 2] + T * (H[r, 3] + T * (H[r, 4] + T * (H[r, 5] + T * H[r, 6]))))
        + H[r, 7]
    )


@numba.njit(cache=True)
def _phi_set(S, r, T, inv, lnT):
    return (
        (S[r, 0] * inv + S[r, 1]) * inv
        + S[r, 2] * lnT
        + T * (S[r, 3] + T * (S[r, 4] + T * (S[r, 5] + T * S[r, 6])))
        + S[r, 7]
    )


@numba.njit(cache=True)
def _dcp_set(D, r, T, inv):
    inv2 = inv * inv
    return (D[r, 0] * inv + D[r, 1]) * inv2 + D[r, 2] + T * (D[r, 3] + T * (D[r, 4] + T * D[r, 5]))


@numba.njit(cache=True)
def _h_cp(T, far):
    r = _rng(T)
    inv = 1.0 / T
    lnT = math.log(T)
    if far == 0.0:  # air: the same numbers without the products' terms (x + 0.0 * y == x)
        return _h_set(H_AIR, r, T, inv, lnT), _cp_set(CP_AIR, r, T, inv)
    w = 1.0 / (1.0 + far)
    hh = (_h_set(H_AIR, r, T, inv, lnT) + far * _h_set(H_DELTA, r, T, inv, lnT)) * w
    c = (_cp_set(CP_AIR, r, T, inv) + far * _cp_set(CP_DELTA, r, T, inv)) * w
    return hh, c


@numba.njit(cache=True)
def _phi_cp(T, far):
    r = _rng(T)
    inv = 1.0 / T
    lnT = math.log(T)
    if far == 0.0:
        return _phi_set(S_AIR, r, T, inv, lnT), _cp_set(CP_AIR, r, T, inv)
    w = 1.0 / (1.0 + far)
    p = (_phi_set(S_AIR, r, T, inv, lnT) + far * _phi_set(S_DELTA, r, T, inv, lnT)) * w
    c = (_cp_set(CP_AIR, r, T, inv) + far * _cp_set(CP_DELTA, r, T, inv)) * w
    return p, c


@numba.njit(cache=True)
def _cp_dcp(T, far):
    r = _rng(T)
    inv = 1.0 / T
    if far == 0.0:
        return _cp_set(CP_AIR, r, T, inv), _dcp_set(DCP_AIR, r, T, inv)
    w = 1.0 / (1.0 + far)
    c = (_cp_set(CP_AIR, r, T, inv) + far * _cp_set(CP_DELTA, r, T, inv)) * w
    d = (_dcp_set(DCP_AIR, r, T, inv) + far * _dcp_set(DCP_DELTA, r, T, inv)) * w
    return c, d


@numba.njit(cache=True)
def _clamp(T):
    if T < _T_CLAMP_LO:
        return _T_CLAMP_LO
    if T > _T_CLAMP_HI:
        return _T_CLAMP_HI
    return T


# --------------------------------------------------------------------------- properties
@numba.njit(cache=True)
def gas_R(far):
    """Specific gas constant of the mixture.

    Parameters: far [kg fuel / kg air].
    Returns: R [J/kg/K].
    """
    return (_R_AIR + far * _R_DELTA) / (1.0 + far)


@numba.njit(cache=True)
def cp(T, far):
    """Specific heat at constant pressure.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: cp [J/kg/K].
    """
    r = _rng(T)
    inv = 1.0 / T
    if far == 0.0:
        return _cp_set(CP_AIR, r, T, inv)
    return (_cp_set(CP_AIR, r, T, inv) + far * _cp_set(CP_DELTA, r, T, inv)) / (1.0 + far)


@numba.njit(cache=True)
def h(T, far):
    """Sensible specific enthalpy, zero at T_REF = 298.15 K.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: h [J/kg].
    """
    r = _rng(T)
    inv = 1.0 / T
    lnT = math.log(T)
    if far == 0.0:
        return _h_set(H_AIR, r, T, inv, lnT)
    return (_h_set(H_AIR, r, T, inv, lnT) + far * _h_set(H_DELTA, r, T, inv, lnT)) / (1.0 + far)


@numba.njit(cache=True)
def phi(T, far):
    """Entropy function phi(T) = integral from T_REF to T of cp/T dT.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: phi [J/kg/K] (zero at 298.15 K).
    """
    r = _rng(T)
    inv = 1.0 / T
    lnT = math.log(T)
    if far == 0.0:
        return _phi_set(S_AIR, r, T, inv, lnT)
    return (_phi_set(S_AIR, r, T, inv, lnT) + far * _phi_set(S_DELTA, r, T, inv, lnT)) / (1.0 + far)


@numba.njit(cache=True)
def h_cp(T, far):
    """Sensible enthalpy and specific heat at one temperature (one range test, one reciprocal,
    one logarithm): the same numbers as :func:`h` and :func:`cp`.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: (h [J/kg], cp [J/kg/K]).
    """
    r = _rng(T)
    inv = 1.0 / T
    lnT = math.log(T)
    if far == 0.0:
        return _h_set(H_AIR, r, T, inv, lnT), _cp_set(CP_AIR, r, T, inv)
    d = 1.0 + far
    return (
        (_h_set(H_AIR, r, T, inv, lnT) + far * _h_set(H_DELTA, r, T, inv, lnT)) / d,
        (_cp_set(CP_AIR, r, T, inv) + far * _cp_set(CP_DELTA, r, T, inv)) / d,
    )


@numba.njit(cache=True)
def h_phi_cp(T, far):
    """Sensible enthalpy, entropy function and specific heat at one temperature (one logarithm
    for both): the same numbers as :func:`h`, :func:`phi` and :func:`cp`.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: (h [J/kg], phi [J/kg/K], cp [J/kg/K]).
    """
    r = _rng(T)
    inv = 1.0 / T
    lnT = math.log(T)
    if far == 0.0:
        return (
            _h_set(H_AIR, r, T, inv, lnT),
            _phi_set(S_AIR, r, T, inv, lnT),
            _cp_set(CP_AIR, r, T, inv),
        )
    d = 1.0 + far
    return (
        (_h_set(H_AIR, r, T, inv, lnT) + far * _h_set(H_DELTA, r, T, inv, lnT)) / d,
        (_phi_set(S_AIR, r, T, inv, lnT) + far * _phi_set(S_DELTA, r, T, inv, lnT)) / d,
        (_cp_set(CP_AIR, r, T, inv) + far * _cp_set(CP_DELTA, r, T, inv)) / d,
    )


@numba.njit(cache=True)
def cp_slope(T, far):
    """Specific heat at constant pressure and its temperature derivative.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: (cp [J/kg/K], dcp/dT [J/kg/K^2]).
    """
    return _cp_dcp(T, far)


@numba.njit(cache=True)
def gamma(T, far):
    """Ratio of specific heats cp/cv.

    Parameters: T [K], far [kg fuel / kg air].
    Returns: gamma [-].
    """
    c = cp(T, far)
    return c / (c - gas_R(far))


@numba.njit(cache=True)
def entropy(T, P, far):
    """Specific entropy relative to (T_REF, P_REF): phi(T) - R ln(P / 101325 Pa).

    Parameters: T [K], P [Pa], far [kg fuel / kg air].
    Returns: s [J/kg/K].
    """
    return phi(T, far) - gas_R(far) * math.log(P / P_REF)


# --------------------------------------------------------------------------- inversions
@numba.njit(cache=True)
def T_from_h(hval, far, T_guess):
    """Temperature at which the sensible enthalpy equals ``hval`` (Newton, dh/dT = cp).

    Parameters: hval [J/kg], far [kg fuel / kg air], T_guess [K] (starting point;
    values outside [150, 6000] K or non-finite are replaced by an estimate).
    Returns: T [K], clamped to [150, 6000] K; NaN if ``hval`` is NaN.
    """
    T = T_guess
    if not (T >= _T_CLAMP_LO and T <= _T_CLAMP_HI):
        T = _clamp(T_REF + hval / 1100.0)
    for _ in range(_MAXIT):
        hh, c = _h_cp(T, far)
        dT = (hval - hh) / c
        Tn = _clamp(T + dT)
        if not (Tn == Tn):
            return math.nan
        if abs(Tn - T) <= _RTOL * T:
            return Tn
        T = Tn
    return T


@numba.njit(cache=True)
def T_from_phi(phival, far, T_guess):
    """Temperature at which the entropy function equals ``phival``.

    Newton in ln T (d phi / d ln T = cp).
    Parameters: phival [J/kg/K], far [kg fuel / kg air], T_guess [K] (starting
    point; values outside [150, 6000] K or non-finite are replaced by an estimate).
    Returns: T [K], clamped to [150, 6000] K; NaN if ``phival`` is NaN.
    """
    T = T_guess
    if not (T >= _T_CLAMP_LO and T <= _T_CLAMP_HI):
        x = phival / 1100.0
        T = _clamp(T_REF * math.exp(min(max(x, -3.0), 3.0)))
    for _ in range(_MAXIT):
        p, c = _phi_cp(T, far)
        dlnT = (phival - p) / c
        if dlnT > 1.0:
            dlnT = 1.0
        elif dlnT < -1.0:
            dlnT = -1.0
        Tn = _clamp(T * math.exp(dlnT))
        if not (Tn == Tn):
            return math.nan
        if abs(Tn - T) <= _RTOL * T:
            return Tn
        T = Tn
    return T


@numba.njit(cache=True)
def T_isentropic(T1, pr, far):
    """End temperature of an isentropic change with pressure ratio P2/P1 = ``pr``.

    Parameters: T1 [K], pr [-] (P2/P1, > 0), far [kg fuel / kg air].
    Returns: T2 [K].
    """
    R = gas_R(far)
    p1, c1 = _phi_cp(T1, far)
    lnpr = math.log(pr)
    # constant-cp estimate: T2 = T1 * pr^(R/cp)
    T0 = T1 * math.exp(R * lnpr / c1)
    return T_from_phi(p1 + R * lnpr, far, T0)


# --------------------------------------------------------------------------- flow
@numba.njit(cache=True)
def static_from_mach(Tt, Pt, mach, far):
    """Static state of an isentropic real-gas flow at a given Mach number.

    Solves h(Tt) - h(Ts) = V^2/2 with V = M sqrt(gamma(Ts) R Ts) by Newton on Ts
    (started from the constant-gamma estimate), then Ps from
    phi(Ts) - phi(Tt) = R ln(Ps/Pt).
    Parameters: Tt [K] total temperature, Pt [Pa] total pressure, mach [-] (>= 0),
    far [kg fuel / kg air].
    Returns: (Ts [K], Ps [Pa], V [m/s]).
    """
    R = gas_R(far)
    ht, cpt = _h_cp(Tt, far)
    m2h = 0.5 * mach * mach
    gt = cpt / (cpt - R)
    Ts = Tt / (1.0 + (gt - 1.0) * m2h)
    for _ in range(_MAXIT):
        hs = h(Ts, far)
        c, dc = _cp_dcp(Ts, far)
        cv = c - R
        g = c / cv
        dg = -R * dc / (cv * cv)
        f = ht - hs - m2h * g * R * Ts
        df = -c - m2h * R * (g + Ts * dg)
        dT = -f / df
        Tn = _clamp(Ts + dT)
        if not (Tn == Tn):
            Ts = math.nan
            break
        if abs(Tn - Ts) <= _RTOL * Ts:
            Ts = Tn
            break
        Ts = Tn
    Ps = Pt * math.exp((phi(Ts, far) - phi(Tt, far)) / R)
    V = mach * math.sqrt(gamma(Ts, far) * R * Ts)
    return Ts, Ps, V


@numba.njit(cache=True)
def flow_density_mach(Tt, Pt, mach, far):
    """Mass flux W/A = rho_s * V of an isentropic real-gas flow at a given Mach number.

    Parameters: Tt [K], Pt [Pa], mach [-] (>= 0), far [kg fuel / kg air].
    Returns: W/A [kg/s/m^2].
    """
    Ts, Ps, V = static_from_mach(Tt, Pt, mach, far)
    return Ps / (gas_R(far) * Ts) * V
