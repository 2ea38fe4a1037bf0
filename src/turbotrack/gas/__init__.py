"""Real-gas thermodynamic properties of air and kerosene combustion products.

Compiled (numba) scalar kernels in SI units; see :mod:`turbotrack.gas.thermo`.
Data: NASA/TP-2002-211556 (McBride, Zehe & Gordon, 2002), see
:mod:`turbotrack.gas.coefficients`.
"""

from .coefficients import FAR_STOICH
from .thermo import (
    P_REF,
    T_MAX,
    T_MIN,
    T_REF,
    T_from_h,
    T_from_phi,
    T_isentropic,
    cp,
    cp_slope,
    entropy,
    flow_density_mach,
    gamma,
    gas_R,
    h,
    phi,
    static_from_mach,
)

__all__ = [
    "FAR_STOICH",
    "P_REF",
    "T_MAX",
    "T_MIN",
    "T_REF",
    "T_from_h",
    "T_from_phi",
    "T_isentropic",
    "cp",
    "cp_slope",
    "entropy",
    "flow_density_mach",
    "gamma",
    "gas_R",
    "h",
    "phi",
    "static_from_mach",
]
