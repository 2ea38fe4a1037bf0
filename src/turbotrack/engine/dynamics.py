"""Rotor dynamics of the two spools (compiled); the fixed-step integration it sets out is
implemented by :mod:`turbotrack.engine.tstep`.

States are the shaft speeds (N1, N2 [rpm] on the reference engine); the other matching unknowns
(on the reference engine fan R-line, BPR, HPC R-line, HPT and LPT pressure ratios) stay algebraic
and are solved at every evaluation of the state derivative, warm-started from the last solution
with the Jacobian kept and Broyden-updated between calls (so a derivative costs a few cycle
evaluations). The shaft torque balance gives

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

from .solver import NO_TARGET, newton, prm_view

RPM_PER_RAD_S = 30.0 / math.pi

_jit = numba.njit(cache=True)


@_jit
def derivatives(
    Nv,
    x,
    fc,
    hp,
    mb,
    tab,
    free,
    res,
    speeds,
    torque,
    jslots,
    out,
    J,
    xscale,
    xlo,
    xhi,
    tol,
    maxit,
    jac_mode,
    dN,
):
    """Solve the algebraic unknowns at shaft speeds ``Nv`` [rpm] and return the accelerations.

    x carries the algebraic unknowns (warm start, updated) and the actuators (inputs); ``free``
    and ``res`` are the algebraic unknown and element residual slots, ``speeds`` the speed slots
    in x, ``torque`` the torque slots in out, ``jslots`` the inertia slots in prm; dN receives
    the accelerations [rpm/s]. J is the kept Jacobian; jac_mode 1 computes it afresh, 2 reuses it
    with Broyden updates. xscale, xlo, xhi are those of the free unknowns. Returns (status,
    iterations, residual evaluations) of the solve.
    """
    prm = prm_view(mb)
    for i in range(speeds.size):
        x[speeds[i]] = Nv[i]
    status, it, norm, nev = newton(
        x,
        free,
        xscale,
        xlo,
        xhi,
        res,
        NO_TARGET,
        0.0,
        1.0,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        J,
        tol,
        maxit,
        0.2,
        jac_mode,
    )
    for i in range(speeds.size):
        dN[i] = RPM_PER_RAD_S * out[torque[i]] / prm[jslots[i]]
    return status, it, nev
