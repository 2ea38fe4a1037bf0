"""Heat soak: metal temperatures that exchange heat with the gas (effect ``heat_soak``).

An element with ``soak_mass_kg`` (m) and ``soak_tau_s`` (tau_d) has one metal temperature T_m, a
state of the transient. The gas leaving the element gives the metal the heat

    Q = h A (T_gas - T_m),   h A = (h A)_d (W / W_d)^0.8,   (h A)_d = m c / tau_d,

(W the element's flow, d the design point; the exponent is the Reynolds exponent of turbulent
forced convection at fixed geometry, Dittus and Boelter 1930: Nu = 0.023 Re^0.8 Pr^0.4), and its
exit enthalpy drops by Q / W. The metal follows m c dT_m/dt = Q, a first-order lag of the gas
temperature with the time constant tau = m c / (h A) = tau_d (W / W_d)^-0.8, integrated exactly
over a step at the step's start conditions: T_m += (1 - exp(-dt / tau)) (T_gas - T_m).
c = ``METAL_CP`` (nickel alloys and steels, 440-560 J/(kg K) from 300 to 900 K).

In a trim the metal is in equilibrium with the gas (the x slot of T_m holds 0, which the cycle
reads as "no heat flux"): heat soak changes transients only, as in the engine. A transient
(:class:`turbotrack.engine.transient.TransientEngine`) starts its metal at the trimmed gas
temperatures. The lean onboard model has no metal states.
"""

from __future__ import annotations

import math

import numba

METAL_CP = 500.0  # [J/(kg K)]
H_EXPONENT = 0.8  # h A ~ W^0.8 (Dittus-Boelter)


@numba.njit(cache=True)
def soak_exchange(Tg, Tm, W, hA_d, W_d):
    """(Q [W], hA [W/K]) between gas at Tg [K] and metal at Tm [K] (Tm <= 0: equilibrium)."""
    if hA_d <= 0.0 or W <= 0.0:
        return 0.0, 0.0
    hA = hA_d * (W / W_d) ** H_EXPONENT
    if Tm <= 0.0:
        return 0.0, hA
    return hA * (Tg - Tm), hA


def advance_metal(Tm: float, Tg: float, tau: float, dt: float) -> float:
    """The metal temperature after ``dt`` [s] towards the gas temperature ``Tg`` (time constant
    ``tau`` [s], exact for constant Tg and tau)."""
    if tau <= 0.0:
        return Tg
    return Tm + (1.0 - math.exp(-dt / tau)) * (Tg - Tm)
