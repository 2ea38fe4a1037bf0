"""Rotor dynamics of the two spools (compiled); the fixed-step integration it sets out is
implemented by :mod:`turbotrack.engine.tstep`.

States are the spool speeds N1, N2 [rpm]; the other matching unknowns (fan R-line, BPR, HPC R-line,
HPT and LPT pressure ratios) stay algebraic and are solved at every evaluation of the state
derivative, warm-started from the last solution with the Jacobian kept and Broyden-updated between
calls (so a derivative costs a few cycle evaluations). The shaft torque balance gives

    dN/dt = (30 / pi) * (P_turbine * eta_mech - P_compressor) / (J * omega)      [rpm/s]

Integration: Heun's method (explicit trapezoidal, 2nd order). The spool eigenvalues of this class of
engine are -1 to -10 rad/s, so at the 0.02 s control step |lambda dt| <= 0.2, well inside the
explicit stability region (|lambda dt| < 2), and the second order makes the step error
O(dt^2): halving the step changes a throttle response by far less than its 0.2 % budget, while
costing two algebraic solves per step (an implicit method would cost more Jacobians for no gain at
these stiffness ratios).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import layout as L
from .solver import newton

FREE_TRANSIENT = np.array([L.X_RFAN, L.X_BPR, L.X_RHPC, L.X_PRHPT, L.X_PRLPT], dtype=np.int64)
RES_TRANSIENT = np.array([L.O_R_HPC_FLOW, L.O_R_HPT_FLOW, L.O_R_LPT_FLOW, L.O_R_MIXER_PS,
                          L.O_R_NOZZLE_FLOW], dtype=np.int64)
RPM_PER_RAD_S = 30.0 / math.pi

_jit = numba.njit(cache=True)


@_jit
def derivatives(N1, N2, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, xscale, xlo, xhi,
                tol, maxit, jac_mode, dN):
    """Solve the algebraic unknowns at speeds (N1, N2) [rpm] and return the spool accelerations.

    x [8] carries the algebraic unknowns (warm start, updated); u [3] the inputs (u[U_WF] is used
    as the fuel flow); dN [2] receives dN1/dt, dN2/dt [rpm/s]. J [5, 5] is the kept Jacobian;
    jac_mode 1 computes it afresh, 2 reuses it with Broyden updates. xscale, xlo, xhi are those of
    the five free unknowns. Returns (status, iterations, residual evaluations) of the solve.
    """
    x[L.X_N1] = N1
    x[L.X_N2] = N2
    x[L.X_WF] = u[L.U_WF]
    status, it, norm, nev = newton(x, FREE_TRANSIENT, xscale, xlo, xhi, RES_TRANSIENT, -1, 0.0, 1.0,
                                   u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, tol, maxit,
                                   0.2, jac_mode)
    dN[0] = RPM_PER_RAD_S * out[L.O_LP_TORQUE] / prm[L.P_J_LP]
    dN[1] = RPM_PER_RAD_S * out[L.O_HP_TORQUE] / prm[L.P_J_HP]
    return status, it, nev
