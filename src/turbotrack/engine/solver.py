"""Newton-Raphson matching of the engine (compiled).

The matching problem is explicit: a subset ``free`` of the full unknown vector (layout
``X_*``) is solved so that the residual slots ``res_slots`` of ``out`` (and, optionally, one target
residual ``(out[target_slot] - target) / target_scale``) vanish. Unknowns are normalised by
``xscale``, kept inside ``[xlo, xhi]`` and stepped with damping:

- the Newton step is limited to ``max_step`` (infinity norm, normalised units),
- a backtracking line search halves it (up to 8 times) until the residual norm decreases,
- the Jacobian is a forward-difference one (step 1e-6 normalised), refreshed every iteration
  (``jac_mode=0``), or computed once and then corrected by Broyden rank-one updates
  (``jac_mode=1``), or taken as given in ``J`` and Broyden-updated (``jac_mode=2``, the transient
  warm start: a step then costs a few residual evaluations).

Status codes returned: 0 converged, 1 iteration limit, 2 singular Jacobian, 3 non-finite residual,
4 line search stalled.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import layout as L
from .cycle_ptr import call_evaluate, readonly

STATUS_TEXT = (
    "converged",
    "iteration limit reached",
    "singular Jacobian (the unknowns do not determine the residuals)",
    "non-finite residual (a component left its physical range)",
    "line search stalled (no descent direction)",
)

_jit = numba.njit(cache=True)
# no extra columns for _lu_solve_w: an int64, not the literal 0 (a second compiled copy)
_NO_EXTRA = np.int64(0)

# No target residual (``target_slot``). An int64 scalar, not the literal -1: numba compiles a
# function once per literal argument value (a literal -1 here and a run-time target slot
# elsewhere were two compiled copies of the Newton and everything below it on a cold cache).
NO_TARGET = np.int64(-1)
JAC_BROYDEN = np.int64(1)  # jac_mode 1 (see the module docstring), as an int64 for the same reason
KEEP_J = np.bool_(False)  # newton_iterate's fresh_start False, a run-time bool for the same reason


@_jit
def _residuals(
    z, x, free, xscale, res_slots, target_slot, target, target_scale, fc, hp, prm, tab, mb, out, r
):
    for i in range(free.size):
        x[free[i]] = z[i] * xscale[i]
    call_evaluate(x, fc, hp, prm, tab, mb, out)
    nr = res_slots.size
    for i in range(nr):
        r[i] = out[res_slots[i]]
    if target_slot >= 0:
        r[nr] = (out[target_slot] - target) / target_scale
    norm = 0.0
    for i in range(free.size):
        a = abs(r[i])
        if not (a < 1e300):
            return math.inf
        if a > norm:
            norm = a
    return norm


@_jit
def _lu_solve(A, b, dx, M):
    """Solve A dx = b by Gaussian elimination with partial pivoting (A copied into M):
    :func:`_lu_solve_w` with no extra columns. Returns False when A is singular."""
    for i in range(b.size):
        dx[i] = b[i]
    return _lu_solve_w(A, dx, M, _NO_EXTRA, M)


@_jit
def _lu_solve_w(A, w, W, m, M):
    """A [w W] = [w W] in place for the right-hand side w and the first m columns of W (none
    for m = 0: then W is not read), one Gaussian elimination with partial pivoting (A copied into
    M): the matrix factored once for all the right-hand sides (a 5 x 5 solve is about 0.35 us
    from a compiled loop), each of them with the same pivots, multipliers and order as alone.
    Returns False when A is singular."""
    n = w.size
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j]
    for k in range(n):
        p = k
        big = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                p = i
        if big < 1e-14:
            return False
        if p != k:
            for j in range(n):
                t = M[k, j]
                M[k, j] = M[p, j]
                M[p, j] = t
            t = w[k]
            w[k] = w[p]
            w[p] = t
            for c in range(m):
                t = W[k, c]
                W[k, c] = W[p, c]
                W[p, c] = t
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k, n):
                M[i, j] -= f * M[k, j]
            w[i] -= f * w[k]
            for c in range(m):
                W[i, c] -= f * W[k, c]
    for i in range(n - 1, -1, -1):
        s = w[i]
        for j in range(i + 1, n):
            s -= M[i, j] * w[j]
        w[i] = s / M[i, i]
        for c in range(m):
            s = W[i, c]
            for j in range(i + 1, n):
                s -= M[i, j] * W[j, c]
            W[i, c] = s / M[i, i]
    return True


@_jit
def _fd_jacobian(
    z,
    r,
    x,
    free,
    xscale,
    res_slots,
    target_slot,
    target,
    target_scale,
    fc,
    hp,
    prm,
    tab,
    mb,
    out,
    J,
    zt,
    rt,
    extra,
    rx,
    K,
):
    """Forward-difference J = dr/dz at z (r the residual there); with ``extra`` (out slots, their
    values rx at z) also K[:, :n] = d out[extra] / dz from the same evaluations."""
    n = z.size
    for j in range(n):
        for i in range(n):
            zt[i] = z[i]
        dz = 1e-6 * max(1.0, abs(z[j]))
        zt[j] = z[j] + dz
        _residuals(
            zt,
            x,
            free,
            xscale,
            res_slots,
            target_slot,
            target,
            target_scale,
            fc,
            hp,
            prm,
            tab,
            mb,
            out,
            rt,
        )
        for i in range(n):
            J[i, j] = (rt[i] - r[i]) / dz
        for i in range(extra.size):
            K[i, j] = (out[extra[i]] - rx[i]) / dz
    return n


@_jit
def _fd_params(
    z, r, x, free, xscale, res_slots, pslots, pscale, fc, hp, prm, tab, mb, out, G, rt, extra, rx, K
):
    """Forward-difference G = dr/dp [n, np] at (z, p) for the parameters p = x[pslots] / pscale
    (r the residual there), and K[:, n:] = d out[extra] / dp."""
    n = z.size
    for j in range(pslots.size):
        k = pslots[j]
        v0 = x[k]
        d = 1e-6 * max(1.0, abs(v0 / pscale[j]))
        x[k] = v0 + d * pscale[j]
        _residuals(
            z, x, free, xscale, res_slots, NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, rt
        )
        x[k] = v0
        for i in range(n):
            G[i, j] = (rt[i] - r[i]) / d
        for i in range(extra.size):
            K[i, n + j] = (out[extra[i]] - rx[i]) / d
    return pslots.size


@_jit
def newton_jacobians(
    z,
    r,
    x,
    free,
    xscale,
    res_slots,
    tslot,
    target,
    tscale,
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
    extra,
    rx,
    K,
):
    """J (and, with parameters ``pslots``, G; with ``extra`` slots, K) by forward differences at
    z; returns the evaluations."""
    nev = _fd_jacobian(
        z,
        r,
        x,
        free,
        xscale,
        res_slots,
        tslot,
        target,
        tscale,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        J,
        zt,
        rt,
        extra,
        rx,
        K,
    )
    if pslots.size > 0:
        nev += _fd_params(
            z,
            r,
            x,
            free,
            xscale,
            res_slots,
            pslots,
            pscale,
            fc,
            hp,
            prm,
            tab,
            mb,
            out,
            G,
            rt,
            extra,
            rx,
            K,
        )
    return nev


@_jit
def clipped_step(z, dz, alpha, xlo, xhi, xscale, zt):
    """zt = z + alpha dz, each component clipped to its bounds [xlo, xhi] / xscale (normalised)."""
    for i in range(z.size):
        v = z[i] + alpha * dz[i]
        lo = xlo[i] / xscale[i]
        hi = xhi[i] / xscale[i]
        if v < lo:
            v = lo
        if v > hi:
            v = hi
        zt[i] = v


@_jit
def _damped_line_search(
    z,
    dz,
    max_step,
    xlo,
    xhi,
    x,
    free,
    xscale,
    res_slots,
    target_slot,
    target,
    target_scale,
    fc,
    hp,
    prm,
    tab,
    mb,
    out,
    zt,
    rt,
    norm,
    tol,
):
    """Take the Newton direction ``-dz`` (dz holds J^-1 r on entry), limited to ``max_step``
    (infinity norm), clipped to the bounds and halved up to 8 times until the residual max-norm
    decreases. Returns (accepted, new norm, evaluations); zt, rt, out hold the last trial."""
    n = z.size
    big = 0.0
    for i in range(n):
        dz[i] = -dz[i]
        if abs(dz[i]) > big:
            big = abs(dz[i])
    alpha = max_step / big if big > max_step else 1.0
    nt = math.inf
    for ls in range(9):
        clipped_step(z, dz, alpha, xlo, xhi, xscale, zt)
        nt = _residuals(
            zt,
            x,
            free,
            xscale,
            res_slots,
            target_slot,
            target,
            target_scale,
            fc,
            hp,
            prm,
            tab,
            mb,
            out,
            rt,
        )
        if nt < math.inf and (nt < norm * (1.0 - 1e-4 * alpha) or nt < tol):
            return True, nt, ls + 1
        alpha *= 0.5
    return False, nt, 9


@_jit
def _broyden_update(J, z, zt, r, rt, dz):
    """Broyden's rank-one update J += (dr - J ds) ds^T / (ds^T ds) with ds = zt - z (dz is
    scratch)."""
    n = z.size
    ss = 0.0
    for i in range(n):
        dz[i] = zt[i] - z[i]
        ss += dz[i] * dz[i]
    if ss > 0.0:
        for i in range(n):
            jd = 0.0
            for j in range(n):
                jd += J[i, j] * dz[j]
            c = (rt[i] - r[i] - jd) / ss
            for j in range(n):
                J[i, j] += c * dz[j]


@_jit
def _broyden_rows(K, dz, rx, out, extra):
    """The same least-change update of the extra rows K[:, :n] along the step dz (zt - z, as
    :func:`_broyden_update` leaves it): rx holds out[extra] at z and becomes out[extra] (at zt)."""
    n = dz.size
    ss = 0.0
    for i in range(n):
        ss += dz[i] * dz[i]
    for i in range(extra.size):
        tx = out[extra[i]]
        if ss > 0.0:
            kd = 0.0
            for j in range(n):
                kd += K[i, j] * dz[j]
            c = (tx - rx[i] - kd) / ss
            for j in range(n):
                K[i, j] += c * dz[j]
        rx[i] = tx


@_jit
def newton_iterate(
    z,
    r,
    norm,
    x,
    free,
    xscale,
    xlo,
    xhi,
    res_slots,
    tslot,
    target,
    tscale,
    fc,
    hp,
    prm,
    tab,
    mb,
    out,
    J,
    tol,
    maxit,
    max_step,
    jac_mode,
    fresh_start,
    pslots,
    pscale,
    G,
    extra,
    rx,
    K,
    zt,
    rt,
    dz,
    M,
):
    """The Newton iterations of every matching solve (the trim's :func:`newton` and the
    transient step's), from z with the residual r (max-norm ``norm``) evaluated there.

    ``J`` is computed by forward differences first with ``fresh_start``, else taken as kept;
    each iteration takes the damped, bounded Newton step (:func:`_damped_line_search`); then
    ``jac_mode`` 0 recomputes J, otherwise J gets Broyden's update. A kept J that gives no
    descent is recomputed at the same point and the iteration retried (refresh-and-retry). A
    recomputation also gives G = dr/dp for the parameters ``pslots`` (scaled by ``pscale``) and
    the rows K of the ``extra`` out slots (values rx at z; Broyden-updated with J); empty
    ``pslots`` / ``extra`` for none. zt, rt, dz [n], M [n, n] are scratch.

    Returns (status, iterations, norm, evaluations, refreshed); on success z, r, x and out hold
    the solution, on failure the best point (x and out re-evaluated there, except status 2).
    """
    n = z.size
    nev = 0
    refreshed = False
    fresh = False
    if fresh_start:
        nev += newton_jacobians(
            z,
            r,
            x,
            free,
            xscale,
            res_slots,
            tslot,
            target,
            tscale,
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
            extra,
            rx,
            K,
        )
        fresh = True
        refreshed = True
    for it in range(1, maxit + 1):
        if not _lu_solve(J, r, dz, M):
            if fresh:
                return 2, it, norm, nev, refreshed
            nev += newton_jacobians(
                z,
                r,
                x,
                free,
                xscale,
                res_slots,
                tslot,
                target,
                tscale,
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
                extra,
                rx,
                K,
            )
            fresh = True
            refreshed = True
            if not _lu_solve(J, r, dz, M):
                return 2, it, norm, nev, refreshed
        accepted, nt, k = _damped_line_search(
            z,
            dz,
            max_step,
            xlo,
            xhi,
            x,
            free,
            xscale,
            res_slots,
            tslot,
            target,
            tscale,
            fc,
            hp,
            prm,
            tab,
            mb,
            out,
            zt,
            rt,
            norm,
            tol,
        )
        nev += k
        if not accepted:
            # leave x and out at the best point found
            _residuals(
                z, x, free, xscale, res_slots, tslot, target, tscale, fc, hp, prm, tab, mb, out, r
            )
            nev += 1
            if fresh:
                return 4, it, norm, nev, refreshed
            # the Broyden Jacobian went stale: refresh it and retry from the same point
            for i in range(extra.size):
                rx[i] = out[extra[i]]
            nev += newton_jacobians(
                z,
                r,
                x,
                free,
                xscale,
                res_slots,
                tslot,
                target,
                tscale,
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
                extra,
                rx,
                K,
            )
            fresh = True
            refreshed = True
            continue
        if nt < tol:
            # out already holds the evaluation at zt
            for i in range(n):
                z[i] = zt[i]
                r[i] = rt[i]
            return 0, it, nt, nev, refreshed
        if jac_mode == 0:
            for i in range(n):
                z[i] = zt[i]
                r[i] = rt[i]
            for i in range(extra.size):
                rx[i] = out[extra[i]]
            nev += newton_jacobians(
                z,
                r,
                x,
                free,
                xscale,
                res_slots,
                tslot,
                target,
                tscale,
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
                extra,
                rx,
                K,
            )
            fresh = True
            refreshed = True
        else:
            _broyden_update(J, z, zt, r, rt, dz)
            _broyden_rows(K, dz, rx, out, extra)
            for i in range(n):
                z[i] = zt[i]
                r[i] = rt[i]
            fresh = False
        norm = nt
    _residuals(z, x, free, xscale, res_slots, tslot, target, tscale, fc, hp, prm, tab, mb, out, r)
    return 1, maxit, norm, nev + 1, refreshed


@_jit
def newton(
    x,
    free,
    xscale,
    xlo,
    xhi,
    res_slots,
    target_slot,
    target,
    target_scale,
    fc,
    hp,
    prm,
    tab,
    mb,
    out,
    J,
    tol,
    maxit,
    max_step,
    jac_mode,
):
    """Solve the matching problem in place.

    x [8] full unknown vector, updated (its fixed entries are inputs); free [n] indices of the
    unknowns solved; xscale, xlo, xhi [n] their scales and bounds (physical units); res_slots
    indices of ``out`` holding residuals; target_slot (-1 for none), target, target_scale the
    optional target residual; fc, hp, prm, tab, mb as for :func:`evaluate`; out filled with the
    final evaluation; J [n, n] Jacobian (in/out, normalised units); tol max-norm residual
    tolerance; maxit iteration limit; max_step step limit; jac_mode see the module docstring.

    Returns (status, iterations, residual max-norm, residual evaluations).
    """
    # the constants typed read-only, as the transient step's are (one compiled Newton for both)
    free = readonly(free)
    res_slots = readonly(res_slots)
    prm = readonly(prm)
    tab = readonly(tab)
    mb = readonly(mb)
    n = free.size
    z = np.empty(n)
    zt = np.empty(n)
    r = np.empty(n)
    rt = np.empty(n)
    dz = np.empty(n)
    M = np.empty((n, n))
    for i in range(n):
        z[i] = x[free[i]] / xscale[i]
    norm = _residuals(
        z,
        x,
        free,
        xscale,
        res_slots,
        target_slot,
        target,
        target_scale,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        r,
    )
    if not (norm < math.inf):
        return 3, 0, norm, 1
    if norm < tol:
        return 0, 0, norm, 1
    none = readonly(np.empty(0, dtype=np.int64))
    st, it, norm, nev, _ = newton_iterate(
        z,
        r,
        norm,
        x,
        free,
        xscale,
        xlo,
        xhi,
        res_slots,
        target_slot,
        target,
        target_scale,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        J,
        tol,
        maxit,
        max_step,
        jac_mode,
        jac_mode != 2,
        none,
        np.empty(0),
        np.empty((n, 0)),
        none,
        np.empty(0),
        np.empty((0, n)),
        zt,
        rt,
        dz,
        M,
    )
    return st, it, norm, nev + 1


@_jit
def prm_view(mb):
    """The engine parameters inside the packed buffer (see
    :func:`turbotrack.engine.design.pack_constants`)."""
    return mb[L.MB_PRM : L.MB_PRM + int(mb[L.MB_NPRM])]


@_jit
def newton_packed(
    x,
    free,
    xscale,
    xlo,
    xhi,
    res_slots,
    target_slot,
    target,
    target_scale,
    fc,
    hp,
    mb,
    tab,
    out,
    J,
    tol,
    maxit,
    max_step,
    jac_mode,
):
    """:func:`newton` with the parameters and maps taken from the packed buffer ``mb``."""
    prm = prm_view(mb)
    return newton(
        x,
        readonly(free),  # as the linearisation's (one compiled newton)
        xscale,
        xlo,
        xhi,
        res_slots,
        target_slot,
        target,
        target_scale,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        J,
        tol,
        maxit,
        max_step,
        jac_mode,
    )


@_jit
def evaluate_packed(x, fc, hp, mb, tab, out):
    """:func:`evaluate` with the parameters and maps taken from the packed buffer ``mb``."""
    prm = prm_view(mb)
    call_evaluate(x, fc, hp, prm, tab, mb, out)
