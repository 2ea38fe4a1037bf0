"""The algebraic solve of the transient step (:mod:`turbotrack.engine.tstep`), compiled.

Solves the matching unknowns at given shaft speeds and actuators from a tangent prediction on
the kept matrices ``[J G]`` (``J = dR/dz``, ``G = dR/dp``, p the speeds and continuous actuators
normalised by ``pscale``) and ``K = d torque / d(z, p)`` (the shaft torques' rows, used by the
linearly implicit step), then iterates with :func:`turbotrack.engine.solver.newton_iterate`, the
Newton of every matching solve. See :mod:`turbotrack.engine.tstep` for the buffers.

``flags``: [0] J, G and K are kept (else recompute them), [1] G is valid, [2] x and out hold a
converged solution (Heun) or the last evaluation (the linearly implicit step) at the context
(flight condition, health, non-predicted actuators) recorded in ``fcc``, ``hpc``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import carray

from .cycle_ptr import address_as_pointer, readonly

from .solver import (
    JAC_BROYDEN,
    NO_TARGET,
    _lu_solve,
    _residuals,
    clipped_step,
    newton_iterate,
    newton_jacobians,
)

_jit = numba.njit(cache=True)


@_jit
def as_matrix(a, start, rows, cols):
    """The rows x cols values of the contiguous float64 array ``a`` from ``start`` on as a C-order
    matrix, the same memory (what ``a[start : start + rows * cols].reshape((rows, cols))``
    gives: numba's reshape costs about 50 ns a call, and the step made about 15 of them; this
    view about 1 ns). Not reference-counted (nor bounds-checked, as numba's indexing): used only
    while ``a`` (a step's buffer) is alive, within the step."""
    return carray(
        address_as_pointer(a.ctypes.data + np.uint64(8 * start)), (rows, cols), np.float64
    )


@_jit
def as_vector(a, start, n):
    """``a[start : start + n]`` of the contiguous float64 array ``a`` as :func:`as_matrix` makes
    it (a slice costs numba 5-10 ns: bounds fix-ups and a reference count; the step takes
    about 60)."""
    return carray(address_as_pointer(a.ctypes.data + np.uint64(8 * start)), (n,), np.float64)


MAX_STEP = 0.2  # Newton step limit (normalised units), as in dynamics.derivatives
# ix: index lists, each preceded by its length: free (algebraic x slots), element residual slots,
# predictor parameter x slots, non-predicted actuator x slots, actuator x slots, speed x slots,
# torque out slots, inertia prm slots
# (int64 scalars, not int literals: numba compiles a function once per literal argument value)
IX_FREE, IX_RES, IX_PRED, IX_NONPRED, IX_ACTS, IX_SPEEDS, IX_TORQUE, IX_INERTIA = (
    np.int64(k) for k in range(8)
)
# the kinds of solve (their slots of corr): Heun's stages 0 and 1, the final solve at the new
# speeds 2 (int64 scalars, as the IX_ ones: every caller passes an int64, one compiled _solve)
SOLVE_START, SOLVE_FINAL = np.int64(0), np.int64(2)


@_jit
def _ix(ix, k):
    """The k-th index list of ix."""
    o = 0
    for _ in range(k):
        o += 1 + ix[o]
    # ix[o + 1 : o + 1 + ix[o]], read-only as ix (see as_vector)
    return readonly(
        carray(address_as_pointer(ix.ctypes.data + np.uint64(8 * (o + 1))), (ix[o],), np.int64)
    )


@_jit
def same_context(x, u, fc, hp, fcc, hpc, nonpred, acts):
    """Whether the non-predicted actuators, the flight condition and the health are those of the
    recorded solution."""
    for i in range(nonpred.size):
        for j in range(acts.size):
            if acts[j] == nonpred[i] and u[j] != x[nonpred[i]]:
                return False
    for i in range(fc.size):
        if fc[i] != fcc[i]:
            return False
    for i in range(hp.size):
        if hp[i] != hpc[i]:
            return False
    return True


@_jit
def param_step(Nt, x, u, pslots, acts, pscale, nsh, dp):
    """dp = the change of the predictor parameters (speeds Nt, actuators u) from those in x,
    normalised; returns (whether an actuator moved, |dp|^2)."""
    moved = False
    pp = 0.0
    for j in range(pslots.size):
        k = pslots[j]
        if j < nsh:
            v = Nt[j]
        else:
            v = x[k]
            for i in range(acts.size):
                if acts[i] == k:
                    v = u[i]
        dp[j] = (v - x[k]) / pscale[j]
        if j >= nsh and dp[j] != 0.0:
            moved = True
        pp += dp[j] * dp[j]
    return moved, pp


@_jit
def secant(J, G, K, sz, dp, dr, dt, ss):
    """The least-change (Broyden) update of [J G] (and of the torque rows K) along the step
    (sz, dp) with |(sz, dp)|^2 = ss, residual change dr and torque change dt."""
    n = sz.size
    np_ = dp.size
    for i in range(n):
        v = dr[i]
        for j in range(n):
            v -= J[i, j] * sz[j]
        for j in range(np_):
            v -= G[i, j] * dp[j]
        c = v / ss
        for j in range(n):
            J[i, j] += c * sz[j]
        for j in range(np_):
            G[i, j] += c * dp[j]
    for i in range(dt.size):
        v = dt[i]
        for j in range(n):
            v -= K[i, j] * sz[j]
        for j in range(np_):
            v -= K[i, n + j] * dp[j]
        c = v / ss
        for j in range(n):
            K[i, j] += c * sz[j]
        for j in range(np_):
            K[i, n + j] += c * dp[j]


@_jit
def secant_from(J, G, K, z, zc, r, rc, dp, pp, out, torque, tc, scr):
    """:func:`secant` from the point (zc, p_c) with residual rc and torques tc to (z, p_c + dp)
    with residual r and torques out[torque] (scr [2 n + nsh] scratch); nothing when the step is
    zero."""
    n = z.size
    sz = scr[:n]
    dr = scr[n : 2 * n]
    dt = scr[2 * n : 2 * n + torque.size]
    ss = pp
    for i in range(n):
        sz[i] = z[i] - zc[i]
        dr[i] = r[i] - rc[i]
        ss += sz[i] * sz[i]
    for i in range(torque.size):
        dt[i] = out[torque[i]] - tc[i]
    if ss > 0.0:
        secant(J, G, K, sz, dp, dr, dt, ss)


@_jit
def converged(fc, hp, fcc, hpc, flags):
    """Mark x/out a solution (or evaluation) at the context (fc, hp)."""
    flags[2] = 1.0
    for i in range(fc.size):
        fcc[i] = fc[i]
    for i in range(hp.size):
        hpc[i] = hp[i]


@_jit
def _record(z, ztan, corr, kind, ok):
    """Keep the error of the tangent prediction of this solve: the next step's solve of the same
    kind adds it to its own tangent prediction (the error varies slowly along a transient)."""
    nf = z.size
    if ok:
        for i in range(nf):
            corr[kind * nf + i] = z[i] - ztan[i]
        corr[3 * nf + kind] = 1.0
    else:
        corr[3 * nf + kind] = 0.0


@_jit
def _tangent(z, rc, dp, J, G, xlo, xhi, xscale, corr, kind, sz, ztan, rt, dz, M):
    """The tangent prediction z + dz, J dz = -(rc + G dp) (step-limited, clipped, plus the kept
    correction of this kind); z becomes it, sz the step. Returns False when J is singular."""
    n = z.size
    for i in range(n):
        s = rc[i]
        for j in range(dp.size):
            s += G[i, j] * dp[j]
        rt[i] = s
    if not _lu_solve(J, rt, dz, M):
        return False
    big = 0.0
    for i in range(n):
        if abs(dz[i]) > big:
            big = abs(dz[i])
    sc = 1.0
    if big > MAX_STEP:
        sc = MAX_STEP / big
    clipped_step(z, dz, -sc, xlo, xhi, xscale, ztan)
    usec = corr[3 * n + kind] != 0.0
    for i in range(n):
        v = ztan[i]
        if usec:
            v += corr[kind * n + i]
            lo = xlo[i] / xscale[i]
            hi = xhi[i] / xscale[i]
            if v < lo:
                v = lo
            if v > hi:
                v = hi
        sz[i] = v - z[i]
        z[i] = v
    return True


@_jit
def refresh(
    z,
    r,
    x,
    free,
    res,
    pslots,
    fc,
    hp,
    prm,
    tab,
    mb,
    out,
    J,
    G,
    K,
    torque,
    tc,
    xscale,
    pscale,
    zt,
    rt,
    flags,
):
    """J, G and K by forward differences at z (residual r, torques tc there)."""
    nev = newton_jacobians(
        z,
        r,
        x,
        free,
        xscale,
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
        zt,
        rt,
        pslots,
        pscale,
        G,
        torque,
        tc,
        K,
    )
    flags[0] = 1.0
    flags[1] = 1.0
    return nev


@_jit
def _first_evaluation(
    Nt,
    x,
    u,
    fc,
    hp,
    prm,
    tab,
    mb,
    ix,
    out,
    J,
    G,
    xscale,
    xlo,
    xhi,
    flags,
    scr,
    kind,
    corr,
    tc,
    conv,
):
    """The solve's start: the last solution (zc, rc, tc into scr and tc), the tangent prediction
    from it where the kept matrices allow, the speeds and actuators set, and the first
    evaluation (from the last solution again where the prediction left the physical range).
    Returns (predicted, residual norm, evaluations)."""
    free = _ix(ix, IX_FREE)
    res = _ix(ix, IX_RES)
    acts = _ix(ix, IX_ACTS)
    speeds = _ix(ix, IX_SPEEDS)
    torque = _ix(ix, IX_TORQUE)
    n = free.size
    np_ = _ix(ix, IX_PRED).size
    nsh = speeds.size
    z = scr[0:n]
    r = scr[2 * n : 3 * n]
    rt = scr[3 * n : 4 * n]
    dz = scr[4 * n : 5 * n]
    rc = scr[5 * n : 6 * n]
    sz = scr[6 * n : 7 * n]
    zc = scr[7 * n : 8 * n]
    ztan = scr[8 * n : 9 * n]
    M = as_matrix(scr, 9 * n, n, n)
    dp = scr[9 * n + n * n : 9 * n + n * n + np_]
    for i in range(n):
        z[i] = x[free[i]] / xscale[i]
        zc[i] = z[i]
        rc[i] = out[res[i]]
    for i in range(nsh):
        tc[i] = out[torque[i]]
    predicted = False
    if conv and flags[0] != 0.0 and flags[1] != 0.0:
        predicted = _tangent(z, rc, dp, J, G, xlo, xhi, xscale, corr, kind, sz, ztan, rt, dz, M)

    for j in range(nsh):
        x[speeds[j]] = Nt[j]
    for j in range(acts.size):
        x[acts[j]] = u[j]
    nev = 1
    norm = _residuals(z, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
    if predicted and not (norm < math.inf):
        # the prediction left the physical range: start from the last solution instead
        predicted = False
        for i in range(n):
            z[i] = zc[i]
        nev += 1
        norm = _residuals(
            z, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, r
        )
    return predicted, norm, nev


@_jit
def _solve(
    Nt,
    x,
    u,
    fc,
    hp,
    prm,
    tab,
    mb,
    ix,
    out,
    J,
    G,
    K,
    xscale,
    xlo,
    xhi,
    pscale,
    fcc,
    hpc,
    flags,
    tol,
    maxit,
    fresh_jac,
    scr,
    kind,
    corr,
    tc,
):
    """Solve the algebraic unknowns at shaft speeds ``Nt`` with the actuators u. Returns (status,
    iterations, evaluations); x and out end at the solution (or the best point found)."""
    free = _ix(ix, IX_FREE)
    res = _ix(ix, IX_RES)
    pslots = _ix(ix, IX_PRED)
    acts = _ix(ix, IX_ACTS)
    speeds = _ix(ix, IX_SPEEDS)
    torque = _ix(ix, IX_TORQUE)
    n = free.size
    np_ = pslots.size
    nsh = speeds.size
    z = scr[0:n]
    zt = scr[n : 2 * n]
    r = scr[2 * n : 3 * n]
    rt = scr[3 * n : 4 * n]
    dz = scr[4 * n : 5 * n]
    rc = scr[5 * n : 6 * n]
    zc = scr[7 * n : 8 * n]
    ztan = scr[8 * n : 9 * n]
    M = as_matrix(scr, 9 * n, n, n)
    dp = scr[9 * n + n * n : 9 * n + n * n + np_]

    if fresh_jac:
        flags[0] = 0.0
    conv = flags[2] != 0.0
    flags[2] = 0.0
    same = conv and same_context(x, u, fc, hp, fcc, hpc, _ix(ix, IX_NONPRED), acts)
    # predictor parameters: new speeds and actuator values against those of the last solve
    moved, pp = param_step(Nt, x, u, pslots, acts, pscale, nsh, dp)
    if not same or moved:
        for k in range(3):
            corr[3 * n + k] = 0.0
    if same and pp == 0.0:
        # x and out already hold the converged solution at these speeds and inputs
        flags[2] = 1.0
        return 0, 0, 0

    predicted, norm, nev = _first_evaluation(
        Nt,
        x,
        u,
        fc,
        hp,
        prm,
        tab,
        mb,
        ix,
        out,
        J,
        G,
        xscale,
        xlo,
        xhi,
        flags,
        scr,
        kind,
        corr,
        tc,
        conv,
    )
    if not (norm < math.inf):
        return 3, 0, nev
    if predicted and same:
        # secant (Broyden) update of [J G] with the step (sz, dp) from the last solution
        secant_from(J, G, K, z, zc, r, rc, dp, pp, out, torque, tc, scr[9 * n + n * n + np_ :])
    if norm < tol:
        converged(fc, hp, fcc, hpc, flags)
        if same and flags[0] != 0.0:
            secant_from(J, G, K, z, zc, r, rc, dp, pp, out, torque, tc, scr[9 * n + n * n + np_ :])
        _record(z, ztan, corr, kind, predicted and same)
        return 0, 0, nev
    rx = tc[nsh : 2 * nsh]
    for i in range(nsh):
        rx[i] = out[torque[i]]
    st, it, _, k, refreshed = newton_iterate(
        z,
        r,
        norm,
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
        MAX_STEP,
        JAC_BROYDEN,
        flags[0] == 0.0,
        pslots,
        pscale,
        G,
        torque,
        rx,
        K,
        zt,
        rt,
        dz,
        M,
    )
    nev += k
    if refreshed:
        flags[0] = 1.0
        flags[1] = 1.0
    if st == 2:
        flags[0] = 0.0
    if st != 0:
        return st, it, nev
    converged(fc, hp, fcc, hpc, flags)
    if same and flags[0] != 0.0:
        secant_from(J, G, K, z, zc, r, rc, dp, pp, out, torque, tc, scr[9 * n + n * n + np_ :])
    _record(z, ztan, corr, kind, predicted and same)
    return 0, it, nev
