"""The compiled fixed-step transient step of :class:`turbotrack.engine.transient.TransientEngine`.

Same integration as :mod:`turbotrack.engine.dynamics` (Heun's method, three algebraic
solves a step: the two stages and a final solve at the new speeds), made cheaper where it can be
without changing what is solved (every solve still converges to the same tolerance):

* **Tangent predictor.** Besides the kept (Broyden-updated) Jacobian ``J = dR/dz`` of the
  algebraic unknowns, the step keeps ``G = dR/dp`` for the parameters that move between solves,
  p = (shaft speeds, continuous actuators: fuel flow, nozzle area) (normalised by
  ``pscale``). ``G`` is a forward-difference one, taken when
  ``J`` is, and corrected afterwards by the same least-change secant (Broyden) update applied to
  the extended matrix ``[J G]`` with the step between one solve's solution and the next solve's
  first evaluation. A solve starts from ``z + dz`` with ``J dz = -(r + G dp)`` instead of from the
  last solution ``z``, so its first residual is second order in the change of speeds and inputs.
* **No repeated evaluation.** The first solve of a step is at the speeds and inputs where the
  previous step's final solve converged; when the inputs, flight condition and health have not
  changed since, ``x`` and ``out`` already hold its converged solution and the solve is skipped
  (the result is bit-identical to re-evaluating it).
* **One call, no allocation.** Everything the step reads or writes lives in flat buffers
  (``fb`` mutable state and scratch, laid out by :func:`offsets` from the sizes in its head;
  ``mb`` the read-only parameters and maps, :func:`turbotrack.engine.design.pack_constants`;
  ``tab`` the element table and ``ix`` the index lists of :func:`index_lists`); the rollback to
  the last good state after a failed step happens inside the compiled code.
* **Any architecture.** One speed state per shaft; the sizes (unknowns, residuals, predictor
  parameters, shafts) are read from the head of ``fb`` at run time.

Status codes: those of :mod:`turbotrack.engine.solver` plus 5, non-finite or negative spool speed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .solver import (
    _broyden_update,
    _damped_line_search,
    _fd_jacobian,
    _lu_solve,
    _residuals,
    clipped_step,
    prm_view,
)

_jit = numba.njit(cache=True)

MAX_STEP = 0.2  # Newton step limit (normalised units), as in dynamics.derivatives
STATUS_BAD_SPEED = 5
RPM_PER_RAD_S = 30.0 / math.pi

# head of fb: the sizes
H_NX, H_NF, H_NP, H_NOUT, H_NHP, H_NSH, H_NACT, H_METHOD = range(8)
METHODS = ("heun",)
DEFAULT_METHOD = "heun"
N_HEAD = 8
# ix: index lists, each preceded by its length: free (algebraic x slots), element residual slots,
# predictor parameter x slots, non-predicted actuator x slots, actuator x slots, speed x slots,
# torque out slots, inertia prm slots


def index_lists(arch) -> np.ndarray:
    """The index lists ``ix`` of :func:`tstep` for an architecture."""
    from . import layout as L

    pred = [s.xo for s in arch.shafts] + [
        i for i, v in enumerate(arch.variables) if v.kind == "actuator" and v.predicted
    ]
    nonpred = [i for i, v in enumerate(arch.variables) if v.kind == "actuator" and not v.predicted]
    lists = [
        list(arch.algebraic_slots),
        list(arch.element_residual_slots),
        pred,
        nonpred,
        list(arch.actuator_slots),
        [s.xo for s in arch.shafts],
        [s.oo + L.SO_TORQUE for s in arch.shafts],
        [s.po + L.SP_J for s in arch.shafts],
    ]
    flat = []
    for lst in lists:
        flat.append(len(lst))
        flat.extend(int(v) for v in lst)
    a = np.array(flat, dtype=np.int64)
    a.setflags(write=False)
    return a


@_jit
def _ix(ix, k):
    """The k-th index list of ix."""
    o = 0
    for _ in range(k):
        o += 1 + ix[o]
    return ix[o + 1 : o + 1 + ix[o]]


@_jit
def offsets(nx, nf, np_, nout, nhp, nsh, nact):
    """Offsets in fb: N, x, u, fc, hp, out, J, G, xscale, xlo, xhi, pscale, fcc, hpc, save_N,
    save_x, save_out, flags, corr, scr, k1, k2, n0, nt, end."""
    o_n = N_HEAD
    o_x = o_n + nsh
    o_u = o_x + nx
    o_fc = o_u + nact
    o_hp = o_fc + 6
    o_out = o_hp + nhp
    o_j = o_out + nout
    o_g = o_j + nf * nf
    o_xs = o_g + nf * np_
    o_xl = o_xs + nf
    o_xh = o_xl + nf
    o_ps = o_xh + nf
    o_fcc = o_ps + np_
    o_hpc = o_fcc + 6
    o_sn = o_hpc + nhp
    o_sx = o_sn + nsh
    o_so = o_sx + nx
    o_fl = o_so + nout
    o_corr = o_fl + 3
    o_scr = o_corr + 3 * nf + 3
    o_k1 = o_scr + 9 * nf + nf * nf + np_
    o_k2 = o_k1 + nsh
    o_n0 = o_k2 + nsh
    o_nt = o_n0 + nsh
    end = o_nt + nsh
    return (
        o_n,
        o_x,
        o_u,
        o_fc,
        o_hp,
        o_out,
        o_j,
        o_g,
        o_xs,
        o_xl,
        o_xh,
        o_ps,
        o_fcc,
        o_hpc,
        o_sn,
        o_sx,
        o_so,
        o_fl,
        o_corr,
        o_scr,
        o_k1,
        o_k2,
        o_n0,
        o_nt,
        end,
    )


@_jit
def _fd_params(z, r, x, free, res, pslots, fc, hp, prm, tab, mb, out, G, xscale, pscale, rt):
    """Forward-difference dR/dp [nf, np] at (z, p) (normalised p); r the residual there."""
    nf = z.size
    for j in range(pslots.size):
        k = pslots[j]
        v0 = x[k]
        d = 1e-6 * max(1.0, abs(v0 / pscale[j]))
        x[k] = v0 + d * pscale[j]
        _residuals(z, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, rt)
        x[k] = v0
        for i in range(nf):
            G[i, j] = (rt[i] - r[i]) / d
    return pslots.size


@_jit
def _refresh(
    z, r, x, free, res, pslots, fc, hp, prm, tab, mb, out, J, G, xscale, pscale, zt, rt, flags
):
    nev = _fd_jacobian(
        z, r, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, J, zt, rt
    )
    nev += _fd_params(z, r, x, free, res, pslots, fc, hp, prm, tab, mb, out, G, xscale, pscale, rt)
    flags[0] = 1.0
    flags[1] = 1.0
    return nev


@_jit
def _converged(z, r, zc, rc, dp, pp, J, G, fc, hp, fcc, hpc, flags, same):
    """Mark x/out a converged solution at (fc, hp); with ``same`` (same context as the last
    solution), secant-update [J G] along the solution curve from (zc, p_c) to (z, p)."""
    nf = z.size
    np_ = dp.size
    flags[2] = 1.0
    for i in range(fc.size):
        fcc[i] = fc[i]
    for i in range(hp.size):
        hpc[i] = hp[i]
    if same and flags[0] != 0.0:
        ss = pp
        for j in range(nf):
            ss += (z[j] - zc[j]) ** 2
        if ss > 0.0:
            for i in range(nf):
                v = r[i] - rc[i]
                for j in range(nf):
                    v -= J[i, j] * (z[j] - zc[j])
                for j in range(np_):
                    v -= G[i, j] * dp[j]
                c = v / ss
                for j in range(nf):
                    J[i, j] += c * (z[j] - zc[j])
                for j in range(np_):
                    G[i, j] += c * dp[j]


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
):
    """Solve the algebraic unknowns at shaft speeds ``Nt`` with the actuators u. Returns (status,
    iterations, evaluations); x and out end at the solution (or the best point found)."""
    free = _ix(ix, 0)
    res = _ix(ix, 1)
    pslots = _ix(ix, 2)
    nonpred = _ix(ix, 3)
    acts = _ix(ix, 4)
    speeds = _ix(ix, 5)
    n = free.size
    np_ = pslots.size
    nsh = speeds.size
    z = scr[0:n]
    zt = scr[n : 2 * n]
    r = scr[2 * n : 3 * n]
    rt = scr[3 * n : 4 * n]
    dz = scr[4 * n : 5 * n]
    rc = scr[5 * n : 6 * n]
    sz = scr[6 * n : 7 * n]
    zc = scr[7 * n : 8 * n]
    ztan = scr[8 * n : 9 * n]
    M = scr[9 * n : 9 * n + n * n].reshape((n, n))
    dp = scr[9 * n + n * n : 9 * n + n * n + np_]

    if fresh_jac:
        flags[0] = 0.0
    conv = flags[2] != 0.0
    flags[2] = 0.0
    same = conv
    for i in range(nonpred.size):
        for j in range(acts.size):
            if acts[j] == nonpred[i] and u[j] != x[nonpred[i]]:
                same = False
    if same:
        for i in range(fc.size):
            if fc[i] != fcc[i]:
                same = False
        for i in range(hp.size):
            if hp[i] != hpc[i]:
                same = False
    # predictor parameters: new speeds and actuator values against those of the last solve
    moved = False
    for j in range(np_):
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
    pp = 0.0
    for j in range(np_):
        pp += dp[j] * dp[j]
    if not same or moved:
        for k in range(3):
            corr[3 * n + k] = 0.0
    if same and pp == 0.0:
        # x and out already hold the converged solution at these speeds and inputs
        flags[2] = 1.0
        return 0, 0, 0

    for i in range(n):
        z[i] = x[free[i]] / xscale[i]
        zc[i] = z[i]
        rc[i] = out[res[i]]
    predicted = False
    if conv and flags[0] != 0.0 and flags[1] != 0.0:
        # tangent predictor: J dz = -(r_c + G dp)
        for i in range(n):
            s = rc[i]
            for j in range(np_):
                s += G[i, j] * dp[j]
            rt[i] = s
        if _lu_solve(J, rt, dz, M):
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
            predicted = True

    for j in range(nsh):
        x[speeds[j]] = Nt[j]
    for j in range(acts.size):
        x[acts[j]] = u[j]
    nev = 1
    norm = _residuals(z, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
    if predicted and not (norm < math.inf):
        # the prediction left the physical range: start from the last solution instead
        predicted = False
        for i in range(n):
            z[i] = zc[i]
        nev += 1
        norm = _residuals(z, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
    if not (norm < math.inf):
        return 3, 0, nev
    if predicted and same:
        # secant (Broyden) update of [J G] with the step (sz, dp) from the last solution
        ss = pp
        for i in range(n):
            ss += sz[i] * sz[i]
        if ss > 0.0:
            for i in range(n):
                v = r[i] - rc[i]
                for j in range(n):
                    v -= J[i, j] * sz[j]
                for j in range(np_):
                    v -= G[i, j] * dp[j]
                c = v / ss
                for j in range(n):
                    J[i, j] += c * sz[j]
                for j in range(np_):
                    G[i, j] += c * dp[j]
    if norm < tol:
        _converged(z, r, zc, rc, dp, pp, J, G, fc, hp, fcc, hpc, flags, same)
        _record(z, ztan, corr, kind, predicted and same)
        return 0, 0, nev

    fresh = False
    if flags[0] == 0.0:
        nev += _refresh(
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
            xscale,
            pscale,
            zt,
            rt,
            flags,
        )
        fresh = True
    for it in range(1, maxit + 1):
        if not _lu_solve(J, r, dz, M):
            if fresh:
                flags[0] = 0.0
                return 2, it, nev
            nev += _refresh(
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
                xscale,
                pscale,
                zt,
                rt,
                flags,
            )
            fresh = True
            if not _lu_solve(J, r, dz, M):
                flags[0] = 0.0
                return 2, it, nev
        accepted, nt, k = _damped_line_search(
            z,
            dz,
            MAX_STEP,
            xlo,
            xhi,
            x,
            free,
            xscale,
            res,
            -1,
            0.0,
            1.0,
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
            if not fresh:
                # the Broyden Jacobian went stale: refresh it and retry from the same point
                _residuals(z, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
                nev += 1 + _refresh(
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
                    xscale,
                    pscale,
                    zt,
                    rt,
                    flags,
                )
                fresh = True
                continue
            _residuals(z, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
            return 4, it, nev + 1
        if nt < tol:
            _converged(zt, rt, zc, rc, dp, pp, J, G, fc, hp, fcc, hpc, flags, same)
            _record(zt, ztan, corr, kind, predicted and same)
            return 0, it, nev
        _broyden_update(J, z, zt, r, rt, dz)
        for i in range(n):
            z[i] = zt[i]
            r[i] = rt[i]
        norm = nt
        fresh = False
    _residuals(z, x, free, xscale, res, -1, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
    return 1, maxit, nev + 1


@_jit
def tstep(fb, mb, tab, ix, dt, substeps, tol, maxit):
    """Advance the engine held in ``fb`` by ``dt`` [s] in ``substeps`` Heun steps.

    Returns (status, iterations, evaluations). On failure (status != 0) the speeds, unknowns and
    outputs are restored to their values at the start of the step and the kept Jacobian is
    marked stale.
    """
    nx = int(fb[H_NX])
    nf = int(fb[H_NF])
    np_ = int(fb[H_NP])
    nout = int(fb[H_NOUT])
    nhp = int(fb[H_NHP])
    nsh = int(fb[H_NSH])
    nact = int(fb[H_NACT])
    (
        o_n,
        o_x,
        o_u,
        o_fc,
        o_hp,
        o_out,
        o_j,
        o_g,
        o_xs,
        o_xl,
        o_xh,
        o_ps,
        o_fcc,
        o_hpc,
        o_sn,
        o_sx,
        o_so,
        o_fl,
        o_corr,
        o_scr,
        o_k1,
        o_k2,
        o_n0,
        o_nt,
        end,
    ) = offsets(nx, nf, np_, nout, nhp, nsh, nact)
    N = fb[o_n : o_n + nsh]
    x = fb[o_x : o_x + nx]
    u = fb[o_u : o_u + nact]
    fc = fb[o_fc : o_fc + 6]
    hp = fb[o_hp : o_hp + nhp]
    out = fb[o_out : o_out + nout]
    J = fb[o_j : o_j + nf * nf].reshape((nf, nf))
    G = fb[o_g : o_g + nf * np_].reshape((nf, np_))
    xscale = fb[o_xs : o_xs + nf]
    xlo = fb[o_xl : o_xl + nf]
    xhi = fb[o_xh : o_xh + nf]
    pscale = fb[o_ps : o_ps + np_]
    fcc = fb[o_fcc : o_fcc + 6]
    hpc = fb[o_hpc : o_hpc + nhp]
    flags = fb[o_fl : o_fl + 3]
    corr = fb[o_corr : o_corr + 3 * nf + 3]
    scr = fb[o_scr:o_k1]
    k1 = fb[o_k1 : o_k1 + nsh]
    k2 = fb[o_k2 : o_k2 + nsh]
    n0 = fb[o_n0 : o_n0 + nsh]
    Nt = fb[o_nt : o_nt + nsh]
    torque = _ix(ix, 6)
    jslots = _ix(ix, 7)
    prm = prm_view(mb)

    for i in range(nsh):
        fb[o_sn + i] = N[i]
    for i in range(nx):
        fb[o_sx + i] = x[i]
    for i in range(nout):
        fb[o_so + i] = out[i]

    h = dt / substeps
    its = 0
    nevs = 0
    st = 0
    for s in range(substeps + 1):
        if s < substeps:
            for i in range(nsh):
                n0[i] = N[i]
        for stage in range(2):
            if s == substeps and stage == 1:
                break
            kind = 2 if s == substeps else stage
            for i in range(nsh):
                if stage == 0:
                    Nt[i] = N[i]
                else:
                    Nt[i] = n0[i] + h * k1[i]
            st, it, nev = _solve(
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
                pscale,
                fcc,
                hpc,
                flags,
                tol,
                maxit,
                False,
                scr,
                kind,
                corr,
            )
            its += it
            nevs += nev
            if st != 0:
                st, it, nev = _solve(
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
                    pscale,
                    fcc,
                    hpc,
                    flags,
                    tol,
                    maxit,
                    True,
                    scr,
                    kind,
                    corr,
                )
                its += it
                nevs += nev
                if st != 0:
                    break
            for i in range(nsh):
                jinv = RPM_PER_RAD_S / prm[jslots[i]]
                if stage == 0:
                    k1[i] = jinv * out[torque[i]]
                else:
                    k2[i] = jinv * out[torque[i]]
        if st != 0:
            break
        if s < substeps:
            for i in range(nsh):
                N[i] = n0[i] + 0.5 * h * (k1[i] + k2[i])
    if st == 0:
        for i in range(nsh):
            if not (N[i] > 0.0 and N[i] < math.inf):
                st = STATUS_BAD_SPEED
    if st != 0:
        for i in range(nsh):
            N[i] = fb[o_sn + i]
        for i in range(nx):
            x[i] = fb[o_sx + i]
        for i in range(nout):
            out[i] = fb[o_so + i]
        flags[0] = 0.0
        flags[2] = 0.0
    return st, its, nevs
