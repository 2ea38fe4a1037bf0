"""Thermodynamic data of dry air and of the products of lean kerosene combustion.

Species data
------------
NASA Glenn 9-coefficient polynomials of

    B. J. McBride, M. J. Zehe and S. Gordon, "NASA Glenn Coefficients for
    Calculating Thermodynamic Properties of Individual Species",
    NASA/TP-2002-211556, September 2002.

for N2, O2, Ar, CO2 and H2O, in the two ranges 200-1000 K and 1000-6000 K.
In that form, with ``a = (a1..a7, b1, b2)`` and ``R`` the specific gas constant,

    cp/R  = a1 T^-2 + a2 T^-1 + a3 + a4 T + a5 T^2 + a6 T^3 + a7 T^4
    h/RT  = -a1 T^-2 + a2 ln(T)/T + a3 + a4 T/2 + a5 T^2/3 + a6 T^3/4 + a7 T^4/5 + b1/T
    s0/R  = -a1 T^-2/2 - a2 T^-1 + a3 ln T + a4 T + a5 T^2/2 + a6 T^3/3 + a7 T^4/4 + b2

Molar masses are built from the IUPAC abridged standard atomic weights
(H 1.008, C 12.011, N 14.007, O 15.999, Ar 39.95; Prohaska et al., Pure Appl.
Chem. 94 (2022) 573), the same values Cantera uses, so that the element
balance of the combustion is exact. Universal gas constant: CODATA 2018
(exact, 8.314462618... J/mol/K).

Mixtures
--------
Dry air: mole fractions N2 0.78084, O2 0.209476, Ar 0.00934, CO2 0.000314
(renormalised to sum to one). Fuel: kerosene / Jet-A taken as C12H23, burnt
completely (lean), C12H23 + 17.75 O2 -> 12 CO2 + 11.5 H2O. Per kg of fuel the
species masses change by ``DELTA_MASS`` (kg/kg fuel, summing to one), so that a
mass-specific property of the products with fuel-air ratio ``far`` is

    P(T, far) = (P_air(T) + far * P_delta(T)) / (1 + far).

At import this module combines the species polynomials into two sets of
coefficients per temperature range: ``*_AIR`` (per kg of air) and ``*_DELTA``
(per kg of fuel burnt). The enthalpy sets give SENSIBLE enthalpy, zero at
``T_REF`` = 298.15 K (heats of formation cancel; the burner adds the fuel heat
through its lower heating value). The entropy sets give the entropy function
``phi(T) = integral_{T_REF}^{T} cp/T dT``, zero at ``T_REF``.

Array layout (float64, row 0: 200-1000 K, row 1: 1000-6000 K), all in SI:

* ``CP_*[r, 0:7]``: cp = c0/T^2 + c1/T + c2 + c3 T + c4 T^2 + c5 T^3 + c6 T^4  [J/kg/K]
* ``H_*[r, 0:8]``: h = -c0/T + c1 ln T + T (c2 + T (c3/2 + T (c4/3 + T (c5/4 + T c6/5)))) + b
  stored pre-divided as ``(-c0, c1, c2, c3/2, c4/3, c5/4, c6/5, b)``  [J/kg]
* ``S_*[r, 0:8]``: phi = -c0/(2T^2) - c1/T + c2 ln T + T (c3 + T (c4/2 + T (c5/3 + T c6/4))) + b
  stored as ``(-c0/2, -c1, c2, c3, c4/2, c5/3, c6/4, b)``  [J/kg/K]
* ``DCP_*[r, 0:6]``: dcp/dT = -2 c0/T^3 - c1/T^2 + c3 + 2 c4 T + 3 c5 T^2 + 4 c6 T^3,
  stored as ``(-2 c0, -c1, c3, 2 c4, 3 c5, 4 c6)``  [J/kg/K^2]

The low-range enthalpy and entropy constants are set so that h and phi are
zero at ``T_REF``; the high-range constants are set so that h and phi are
continuous at ``T_MID`` (the NASA fits are constrained to join there, the
adjustment is below 1e-6 of the value and only removes round-off).

Note: the numba kernels in :mod:`turbotrack.gas.thermo` freeze these arrays
as compile-time constants and are cached on disk; if this file is edited,
clear the ``__pycache__`` of ``turbotrack/gas`` so that they are recompiled.
"""

from __future__ import annotations

import numpy as np

#: Universal gas constant [J/mol/K] (CODATA 2018, exact).
R_UNIVERSAL = 8.31446261815324

#: IUPAC abridged standard atomic weights [g/mol].
ATOMIC_WEIGHT = {"H": 1.008, "C": 12.011, "N": 14.007, "O": 15.999, "Ar": 39.95}

#: Species order used by every array in this module.
SPECIES = ("N2", "O2", "Ar", "CO2", "H2O")

_COMPOSITION = {
    "N2": {"N": 2},
    "O2": {"O": 2},
    "Ar": {"Ar": 1},
    "CO2": {"C": 1, "O": 2},
    "H2O": {"H": 2, "O": 1},
}

#: Molar masses [kg/mol], in ``SPECIES`` order.
MOLAR_MASS = np.array(
    [sum(n * ATOMIC_WEIGHT[e] for e, n in _COMPOSITION[s].items()) * 1e-3 for s in SPECIES]
)

#: Temperature ranges of the polynomials [K].
T_LOW = 200.0
T_MID = 1000.0
T_HIGH = 6000.0

#: Reference temperature of sensible enthalpy and of the entropy function [K].
T_REF = 298.15

# NASA/TP-2002-211556 coefficients (a1..a7, b1, b2), per species:
# [range 200-1000 K, range 1000-6000 K].
NASA9 = {
    "N2": (
        (
            2.210371497e04,
            -3.818461820e02,
            6.082738360e00,
            -8.530914410e-03,
            1.384646189e-05,
            -9.625793620e-09,
            2.519705809e-12,
            7.108460860e02,
            -1.076003744e01,
        ),
        (
            5.877124060e05,
            -2.239249073e03,
            6.066949220e00,
            -6.139685500e-04,
            1.491806679e-07,
            -1.923105485e-11,
            1.061954386e-15,
            1.283210415e04,
            -1.586640027e01,
        ),
    ),
    "O2": (
        (
            -3.425563420e04,
            4.847000970e02,
            1.119010961e00,
            4.293889240e-03,
            -6.836300520e-07,
            -2.023372700e-09,
            1.039040018e-12,
            -3.391454870e03,
            1.849699470e01,
        ),
        (
            -1.037939022e06,
            2.344830282e03,
            1.819732036e00,
            1.267847582e-03,
            -2.188067988e-07,
            2.053719572e-11,
            -8.193467050e-16,
            -1.689010929e04,
            1.738716506e01,
        ),
    ),
    "Ar": (
        (0.0, 0.0, 2.5, 0.0, 0.0, 0.0, 0.0, -7.453750000e02, 4.379674910e00),
        (0.0, 0.0, 2.5, 0.0, 0.0, 0.0, 0.0, -7.453750000e02, 4.379674910e00),
    ),
    "CO2": (
        (
            4.943650540e04,
            -6.264116010e02,
            5.301725240e00,
            2.503813816e-03,
            -2.127308728e-07,
            -7.689988780e-10,
            2.849677801e-13,
            -4.528198460e04,
            -7.048279440e00,
        ),
        (
            1.176962419e05,
            -1.788791477e03,
            8.291523190e00,
            -9.223156780e-05,
            4.863676880e-09,
            -1.891053312e-12,
            6.330036590e-16,
            -3.908350590e04,
            -2.652669281e01,
        ),
    ),
    "H2O": (
        (
            -3.947960830e04,
            5.755731020e02,
            9.317826530e-01,
            7.222712860e-03,
            -7.342557370e-06,
            4.955043490e-09,
            -1.336933246e-12,
            -3.303974310e04,
            1.724205775e01,
        ),
        (
            1.034972096e06,
            -2.412698562e03,
            4.646110780e00,
            2.291998307e-03,
            -6.836830480e-07,
            9.426468930e-11,
            -4.822380530e-15,
            -1.384286509e04,
            -7.978148510e00,
        ),
    ),
}

#: Species coefficients as an array [species, range, 9] (dimensionless NASA form).
NASA9_ARRAY = np.array([NASA9[s] for s in SPECIES], dtype=np.float64)

#: Dry-air mole fractions (renormalised), in ``SPECIES`` order (H2O: 0).
_X_AIR_RAW = np.array([0.78084, 0.209476, 0.00934, 0.000314, 0.0])
X_AIR = _X_AIR_RAW / _X_AIR_RAW.sum()

#: Molar mass of dry air [kg/mol].
MOLAR_MASS_AIR = float(X_AIR @ MOLAR_MASS)

#: Dry-air mass fractions, in ``SPECIES`` order.
Y_AIR = X_AIR * MOLAR_MASS / MOLAR_MASS_AIR

#: Fuel C12H23: carbon and hydrogen atoms per molecule, molar mass [kg/mol].
FUEL_C = 12.0
FUEL_H = 23.0
MOLAR_MASS_FUEL = (FUEL_C * ATOMIC_WEIGHT["C"] + FUEL_H * ATOMIC_WEIGHT["H"]) * 1e-3

#: Species mass change per kg of fuel burnt completely [kg/kg fuel]; sums to 1.
_NU = np.array([0.0, -(FUEL_C + FUEL_H / 4.0), 0.0, FUEL_C, FUEL_H / 2.0])
DELTA_MASS = _NU * MOLAR_MASS / MOLAR_MASS_FUEL

#: Stoichiometric fuel-air ratio [kg fuel / kg air].
FAR_STOICH = float(-Y_AIR[1] / DELTA_MASS[1])


def _combine(weights: np.ndarray):
    """Combine species data with mass weights [kg species / kg basis].

    Returns (R [J/kg/K], cp coefficients [2, 7], raw b1*R [2], raw b2*R [2]) in
    J/kg-based units, i.e. every species term multiplied by w_i * R_u / M_i.
    """
    rw = weights * R_UNIVERSAL / MOLAR_MASS  # [J/kg/K] per species
    c = np.einsum("s,srk->rk", rw, NASA9_ARRAY)
    return float(rw.sum()), c[:, :7].copy(), c[:, 7].copy(), c[:, 8].copy()


def _h_raw(c: np.ndarray, b: float, T: float) -> float:
    return (
        -c[0] / T
        + c[1] * np.log(T)
        + c[2] * T
        + c[3] * T**2 / 2
        + c[4] * T**3 / 3
        + c[5] * T**4 / 4
        + c[6] * T**5 / 5
        + b
    )


def _s_raw(c: np.ndarray, b: float, T: float) -> float:
    return (
        -c[0] / (2 * T**2)
        - c[1] / T
        + c[2] * np.log(T)
        + c[3] * T
        + c[4] * T**2 / 2
        + c[5] * T**3 / 3
        + c[6] * T**4 / 4
        + b
    )


def _build(weights: np.ndarray):
    """Kernel-ready coefficient arrays (see module docstring) for one basis."""
    R, c, b1, b2 = _combine(weights)
    hb = np.empty(2)
    sb = np.empty(2)
    # Low range: zero at T_REF.
    hb[0] = b1[0] - _h_raw(c[0], b1[0], T_REF)
    sb[0] = b2[0] - _s_raw(c[0], b2[0], T_REF)
    # High range: NASA constants, then joined exactly to the low range at T_MID.
    h_lo = _h_raw(c[0], hb[0], T_MID)
    s_lo = _s_raw(c[0], sb[0], T_MID)
    hb[1] = b1[1] - _h_raw(c[1], b1[1], T_MID) + h_lo
    sb[1] = b2[1] - _s_raw(c[1], b2[1], T_MID) + s_lo
    cp = c.copy()
    h = np.column_stack(
        [-c[:, 0], c[:, 1], c[:, 2], c[:, 3] / 2, c[:, 4] / 3, c[:, 5] / 4, c[:, 6] / 5, hb]
    )
    s = np.column_stack(
        [-c[:, 0] / 2, -c[:, 1], c[:, 2], c[:, 3], c[:, 4] / 2, c[:, 5] / 3, c[:, 6] / 4, sb]
    )
    dcp = np.column_stack([-2 * c[:, 0], -c[:, 1], c[:, 3], 2 * c[:, 4], 3 * c[:, 5], 4 * c[:, 6]])
    return (
        R,
        np.ascontiguousarray(cp),
        np.ascontiguousarray(h),
        np.ascontiguousarray(s),
        np.ascontiguousarray(dcp),
    )


R_AIR, CP_AIR, H_AIR, S_AIR, DCP_AIR = _build(Y_AIR)
R_DELTA, CP_DELTA, H_DELTA, S_DELTA, DCP_DELTA = _build(DELTA_MASS)

for _a in (CP_AIR, H_AIR, S_AIR, DCP_AIR, CP_DELTA, H_DELTA, S_DELTA, DCP_DELTA):
    _a.setflags(write=False)
del _a
