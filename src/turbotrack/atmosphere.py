"""ICAO standard atmosphere (ISA) to 20 km and flight conditions with real-gas totals.

ISA (ICAO Doc 7488, 1993): geopotential altitude, sea level 288.15 K and
101325 Pa, lapse rate -6.5 K/km to the tropopause at 11 000 m, isothermal
216.65 K from 11 000 m to 20 000 m; g0 = 9.80665 m/s^2 and the ISA air gas
constant R = 287.05287 J/kg/K define the pressure profile.

An ISA temperature offset ``dT`` [K] is added to the temperature; the pressure
stays the ISA pressure at that altitude (the usual off-standard-day convention).

Total conditions use the real-gas air model of :mod:`turbotrack.gas`
(far = 0): h(Tt) = h(Ts) + V^2/2 and phi(Tt) - phi(Ts) = R ln(Pt/Ps), with the
speed of sound a = sqrt(gamma(Ts) R Ts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba

from .errors import EnvelopeError
from .gas.thermo import T_MIN, T_from_h, gamma, gas_R, h, phi

#: Sea-level ISA temperature [K] and pressure [Pa].
T0_ISA = 288.15
P0_ISA = 101325.0
#: Troposphere lapse rate [K/m] (temperature falls with altitude).
LAPSE = 0.0065
#: Tropopause geopotential altitude [m] and temperature [K].
H_TROPOPAUSE = 11000.0
T_TROPOPAUSE = 216.65
#: Standard gravity [m/s^2] and ISA gas constant of air [J/kg/K].
G0 = 9.80665
R_ISA = 287.05287

#: Supported flight envelope: altitude [m] and flight Mach number [-].
ALT_RANGE = (0.0, 20000.0)
MACH_RANGE = (0.0, 2.5)
#: Supported ISA temperature offset [K] (MIL-HDBK-310's 1 % hot and cold days lie within it);
#: the static temperature must also stay in the gas model's range.
DT_RANGE = (-80.0, 80.0)

_EXP_TROPO = G0 / (LAPSE * R_ISA)
_P_TROPOPAUSE = P0_ISA * (T_TROPOPAUSE / T0_ISA) ** _EXP_TROPO


@numba.njit(cache=True)
def isa(alt_m, dT):
    """ISA static temperature and pressure.

    No range check (use :func:`flight_condition` for validated input): below
    0 m the troposphere law and above 20 000 m the isothermal law are
    extrapolated.
    Parameters: alt_m [m] geopotential altitude, dT [K] ISA temperature offset.
    Returns: (Ts [K], Ps [Pa]).
    """
    if alt_m <= H_TROPOPAUSE:
        T_isa = T0_ISA - LAPSE * alt_m
        Ps = P0_ISA * (T_isa / T0_ISA) ** _EXP_TROPO
    else:
        T_isa = T_TROPOPAUSE
        Ps = _P_TROPOPAUSE * math.exp(-G0 * (alt_m - H_TROPOPAUSE) / (R_ISA * T_TROPOPAUSE))
    return T_isa + dT, Ps


@numba.njit(cache=True)
def total_conditions(Ts, Ps, mach):
    """Real-gas total conditions of air (far = 0) moving at a Mach number.

    Parameters: Ts [K] static temperature, Ps [Pa] static pressure, mach [-].
    Returns: (Tt [K], Pt [Pa], V [m/s]) with V = mach * sqrt(gamma(Ts) R Ts).
    """
    R = gas_R(0.0)
    V = mach * math.sqrt(gamma(Ts, 0.0) * R * Ts)
    Tt = T_from_h(h(Ts, 0.0) + 0.5 * V * V, 0.0, Ts * (1.0 + 0.2 * mach * mach))
    Pt = Ps * math.exp((phi(Tt, 0.0) - phi(Ts, 0.0)) / R)
    return Tt, Pt, V


@dataclass(frozen=True)
class FlightCondition:
    """Ambient and flight state at one operating point (SI units).

    Attributes: alt_m [m] geopotential altitude, mach [-] flight Mach number,
    dT_K [K] ISA temperature offset, Ts_K [K] static temperature, Ps_Pa [Pa]
    static pressure, a_m_s [m/s] speed of sound, V_m_s [m/s] true airspeed,
    Tt_K [K] total temperature, Pt_Pa [Pa] total pressure.
    """

    alt_m: float
    mach: float
    dT_K: float
    Ts_K: float
    Ps_Pa: float
    a_m_s: float
    V_m_s: float
    Tt_K: float
    Pt_Pa: float


def _check_range(name: str, value, lo: float, hi: float, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise EnvelopeError(
            f"{name} must be a number in [{lo:g}, {hi:g}] {unit}, got {value!r}"
        ) from None
    if not math.isfinite(v) or v < lo or v > hi:
        raise EnvelopeError(
            f"{name} = {value!r} is outside the allowed range [{lo:g}, {hi:g}] {unit}"
        )
    return v


def flight_condition(alt_m: float, mach: float, dT_K: float = 0.0) -> FlightCondition:
    """Flight condition at an altitude, Mach number and ISA temperature offset.

    Parameters: alt_m [m] geopotential altitude in [0, 20000], mach [-] in
    [0, 2.5], dT_K [K] ISA temperature offset in [-80, 80] (and the resulting static
    temperature at least the gas model's validated 200 K).
    Returns: :class:`FlightCondition`.
    Raises: :class:`turbotrack.errors.EnvelopeError` naming the offending field.
    """
    alt = _check_range("alt_m", alt_m, *ALT_RANGE, "m")
    m = _check_range("mach", mach, *MACH_RANGE, "-")
    T_isa, _ = isa(alt, 0.0)
    dT = _check_range(
        "dT_K", dT_K, max(DT_RANGE[0], T_MIN - T_isa), DT_RANGE[1], f"K at alt_m = {alt:g} m"
    )
    Ts, Ps = isa(alt, dT)
    Tt, Pt, V = total_conditions(Ts, Ps, m)
    a = math.sqrt(gamma(Ts, 0.0) * gas_R(0.0) * Ts)
    return FlightCondition(
        alt_m=alt, mach=m, dT_K=dT, Ts_K=Ts, Ps_Pa=Ps, a_m_s=a, V_m_s=V, Tt_K=Tt, Pt_Pa=Pt
    )


__all__ = [
    "ALT_RANGE",
    "MACH_RANGE",
    "DT_RANGE",
    "FlightCondition",
    "flight_condition",
    "isa",
    "total_conditions",
]
