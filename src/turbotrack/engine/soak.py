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

A serial's thermal scatter (effect ``soak_scatter``, :func:`turbotrack.engine.effects.soak_tau_factors`)
multiplies each element's tau_d by its factor f: (h A)_d = m c / (f tau_d), the mass as drawn
(:func:`apply_factors`, what :meth:`turbotrack.engine.model.EngineModel.set_soak_factors` does).
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from ..errors import EngineDefinitionError
from . import layout as L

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


def check_factors(arch, factors: dict, where: str = "soak factors") -> dict:
    """``factors`` ({element: factor of its soak_tau_s}) checked: every key an element with heat
    soak, every factor a finite number > 0 (at most 10); raises :class:`EngineDefinitionError`
    naming the element and the range."""
    soaking = {e.name for e in arch.elements if e.p.get("soak_tau_s") is not None}
    out = {}
    for n, f in dict(factors).items():
        if n not in soaking:
            raise EngineDefinitionError(
                f"{where}: {n!r} is not an element with heat soak (those: "
                f"{', '.join(sorted(soaking)) or 'none'})"
            )
        if (
            isinstance(f, bool)
            or not isinstance(f, (int, float, np.floating))
            or not math.isfinite(f)
            or not 0.0 < f <= 10.0
        ):
            raise EngineDefinitionError(
                f"{where}: {n} = {f!r} must be a number in (0, 10] (the factor of its soak_tau_s)"
            )
        out[n] = float(f)
    return out


def apply_factors(arch, data, factors: dict | None):
    """The design data ``data`` with each soaking element's design heat transfer
    ``soak_hA = m c / (f tau_d)`` for its factor f in ``factors`` (1 where it has none; None:
    every factor 1, the drawing's constants); new ``prm`` and ``mb``, everything else shared.
    Elements whose heat soak is off (``soak_hA`` 0) stay off."""
    factors = {} if factors is None else factors
    prm = np.array(data.prm, dtype=np.float64)
    for e in arch.elements:
        if "soak_hA" not in e.kind.prm or e.p.get("soak_tau_s") is None:
            continue
        o = e.po + e.kind.prm.index("soak_hA")
        mc = prm[e.po + e.kind.prm.index("soak_mc")]
        if prm[o] <= 0.0 or mc <= 0.0:
            continue
        prm[o] = mc / (e.p["soak_tau_s"] * factors.get(e.name, 1.0))
    mb = np.array(data.mb)
    mb[L.MB_PRM : L.MB_PRM + prm.size] = prm
    for a in (prm, mb):
        a.setflags(write=False)
    return dataclasses.replace(data, prm=prm, mb=mb)
