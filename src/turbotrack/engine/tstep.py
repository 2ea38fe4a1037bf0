"""The compiled fixed-step transient step of :class:`turbotrack.engine.transient.TransientEngine`.

Same integration as :mod:`turbotrack.engine.dynamics` (Heun's method, three algebraic
solves a step: the two stages and a final solve at the new speeds), made cheaper where it can be
without changing what is solved (every solve still converges to the same tolerance):

* **Tangent predictor.** Besides the kept (Broyden-updated) Jacobian ``J = dR/dz`` of the five
  algebraic unknowns, the step keeps ``G = dR/dp`` for the parameters that move between solves,
  p = (N1, N2, Wf, A8) (normalised by ``pscale``). ``G`` is a forward-difference one, taken when
  ``J`` is, and corrected afterwards by the same least-change secant (Broyden) update applied to
  the extended matrix ``[J G]`` with the step between one solve's solution and the next solve's
  first evaluation. A solve starts from ``z + dz`` with ``J dz = -(r + G dp)`` instead of from the
  last solution ``z``, so its first residual is second order in the change of speeds and inputs.
* **No repeated evaluation.** The first solve of a step is at the speeds and inputs where the
  previous step's final solve converged; when the inputs, flight condition and health have not
  changed since, ``x`` and ``out`` already hold its converged solution and the solve is skipped
  (the result is bit-identical to re-evaluating it).
* **One call, no allocation.** Everything the step reads or writes lives in two flat buffers
  (``fb`` mutable state and scratch, ``mb`` the read-only parameters and maps) whose layout is
  given by the ``F_*`` offsets below and by :func:`pack_constants`; the rollback to the last good
  state after a failed step happens inside the compiled code.

Status codes: those of :mod:`turbotrack.engine.solver` plus 5, non-finite or negative spool speed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import layout as L
from .cycle import evaluate
from .dynamics import FREE_TRANSIENT, RES_TRANSIENT, RPM_PER_RAD_S
from .solver import (
    _broyden_update, _damped_line_search, _fd_jacobian, _lu_solve, _residuals, clipped_step,
)

_jit = numba.njit(cache=True)

NF = 5          # algebraic unknowns of the transient solve
NP = 4          # predictor parameters: N1, N2, Wf, A8
MAX_STEP = 0.2  # Newton step limit (normalised units), as in dynamics.derivatives
STATUS_BAD_SPEED = 5

# ---------------------------------------------------------------- layout of fb (float64)
F_N = 0
F_X = F_N + 2
F_U = F_X + L.N_X
F_FC = F_U + L.N_U
F_HP = F_FC + L.N_FC
F_OUT = F_HP + L.N_HEALTH
F_J = F_OUT + L.N_OUT
F_G = F_J + NF * NF
F_XSCALE = F_G + NF * NP
F_XLO = F_XSCALE + NF
F_XHI = F_XLO + NF
F_PSCALE = F_XHI + NF
F_FCC = F_PSCALE + NP          # flight condition of the last converged solve
F_HPC = F_FCC + L.N_FC         # health of the last converged solve
F_SAVE_N = F_HPC + L.N_HEALTH  # rollback copies
F_SAVE_X = F_SAVE_N + 2
F_SAVE_OUT = F_SAVE_X + L.N_X
F_FLAGS = F_SAVE_OUT + L.N_OUT  # [J valid, G valid, x/out a converged solution]
F_CORR = F_FLAGS + 3            # predictor corrections of the 3 solves [3, NF], then 3 valid flags
F_SCR = F_CORR + 3 * NF + 3     # scratch: 9 vectors of NF, M [NF, NF], dp [NP], k1, k2, n0
NSCR = 9 * NF + NF * NF + NP
F_SIZE = F_SCR + NSCR + 6

M_PRM = 8  # mb: 4 x (nx, ny) map shapes, then prm, then the maps


def pack_constants(prm, maps) -> np.ndarray:
    """The read-only buffer ``mb``: map shapes, engine parameters and the four map tuples."""
    parts = [np.array([float(s) for m in maps for s in m[2].shape]), np.asarray(prm, np.float64)]
    for m in maps:
        parts.extend(np.asarray(a, np.float64).ravel() for a in m)
    mb = np.ascontiguousarray(np.concatenate(parts))
    mb.setflags(write=False)
    return mb


@_jit
def _map_view(mb, o, nx, ny):
    xa = mb[o:o + nx]
    o += nx
    ya = mb[o:o + ny]
    o += ny
    nn = nx * ny
    t0 = mb[o:o + nn].reshape((nx, ny))
    t1 = mb[o + nn:o + 2 * nn].reshape((nx, ny))
    t2 = mb[o + 2 * nn:o + 3 * nn].reshape((nx, ny))
    return (xa, ya, t0, t1, t2), o + 3 * nn


@_jit
def _fd_params(z, r, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, G, xscale, pscale, rt):
    """Forward-difference dR/dp [NF, NP] at (z, p) (normalised p); r the residual there."""
    for j in range(NP):
        if j == 0:
            v0 = x[L.X_N1]
        elif j == 1:
            v0 = x[L.X_N2]
        elif j == 2:
            v0 = x[L.X_WF]
        else:
            v0 = u[L.U_A8]
        d = 1e-6 * max(1.0, abs(v0 / pscale[j]))
        v = v0 + d * pscale[j]
        if j == 0:
            x[L.X_N1] = v
        elif j == 1:
            x[L.X_N2] = v
        elif j == 2:
            x[L.X_WF] = v
        else:
            u[L.U_A8] = v
        _residuals(z, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
                   u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, rt)
        if j == 0:
            x[L.X_N1] = v0
        elif j == 1:
            x[L.X_N2] = v0
        elif j == 2:
            x[L.X_WF] = v0
        else:
            u[L.U_A8] = v0
        for i in range(NF):
            G[i, j] = (rt[i] - r[i]) / d
    return NP


@_jit
def _refresh(z, r, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, G, xscale, pscale,
             zt, rt, flags):
    nev = _fd_jacobian(z, r, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
                       u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, zt, rt)
    nev += _fd_params(z, r, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, G, xscale, pscale,
                      rt)
    flags[0] = 1.0
    flags[1] = 1.0
    return nev


@_jit
def _converged(z, r, zc, rc, dp, pp, J, G, fc, hp, fcc, hpc, flags, same):
    """Mark x/out a converged solution at (fc, hp); with ``same`` (same context as the last
    solution), secant-update [J G] along the solution curve from (zc, p_c) to (z, p)."""
    flags[2] = 1.0
    for i in range(L.N_FC):
        fcc[i] = fc[i]
    for i in range(L.N_HEALTH):
        hpc[i] = hp[i]
    if same and flags[0] != 0.0:
        ss = pp
        for j in range(NF):
            ss += (z[j] - zc[j]) ** 2
        if ss > 0.0:
            for i in range(NF):
                v = r[i] - rc[i]
                for j in range(NF):
                    v -= J[i, j] * (z[j] - zc[j])
                for j in range(NP):
                    v -= G[i, j] * dp[j]
                c = v / ss
                for j in range(NF):
                    J[i, j] += c * (z[j] - zc[j])
                for j in range(NP):
                    G[i, j] += c * dp[j]


@_jit
def _record(z, ztan, corr, kind, ok):
    """Keep the error of the tangent prediction of this solve: the next step's solve of the same
    kind adds it to its own tangent prediction (the error varies slowly along a transient)."""
    if ok:
        for i in range(NF):
            corr[kind * NF + i] = z[i] - ztan[i]
        corr[3 * NF + kind] = 1.0
    else:
        corr[3 * NF + kind] = 0.0


@_jit
def _solve(N1, N2, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, G, xscale, xlo, xhi,
           pscale, fcc, hpc, flags, tol, maxit, fresh_jac, scr, kind, corr):
    """Solve the algebraic unknowns at speeds (N1, N2) with the inputs u. Returns (status,
    iterations, evaluations); x and out end at the solution (or the best point found)."""
    n = NF
    z = scr[0:n]
    zt = scr[n:2 * n]
    r = scr[2 * n:3 * n]
    rt = scr[3 * n:4 * n]
    dz = scr[4 * n:5 * n]
    rc = scr[5 * n:6 * n]
    sz = scr[6 * n:7 * n]
    zc = scr[7 * n:8 * n]
    ztan = scr[8 * n:9 * n]
    M = scr[9 * n:9 * n + n * n].reshape((n, n))
    dp = scr[9 * n + n * n:9 * n + n * n + NP]

    if fresh_jac:
        flags[0] = 0.0
    conv = flags[2] != 0.0
    flags[2] = 0.0
    same = conv and u[L.U_WFAB] == out[L.O_WFAB]
    if same:
        for i in range(L.N_FC):
            if fc[i] != fcc[i]:
                same = False
        for i in range(L.N_HEALTH):
            if hp[i] != hpc[i]:
                same = False
    dp[0] = (N1 - x[L.X_N1]) / pscale[0]
    dp[1] = (N2 - x[L.X_N2]) / pscale[1]
    dp[2] = (u[L.U_WF] - x[L.X_WF]) / pscale[2]
    dp[3] = (u[L.U_A8] - out[L.O_A8]) / pscale[3]
    pp = 0.0
    for j in range(NP):
        pp += dp[j] * dp[j]
    if not same or dp[2] != 0.0 or dp[3] != 0.0:
        for k in range(3):
            corr[3 * NF + k] = 0.0
    if same and pp == 0.0:
        # x and out already hold the converged solution at these speeds and inputs
        flags[2] = 1.0
        return 0, 0, 0

    for i in range(n):
        z[i] = x[FREE_TRANSIENT[i]] / xscale[i]
        zc[i] = z[i]
        rc[i] = out[RES_TRANSIENT[i]]
    predicted = False
    if conv and flags[0] != 0.0 and flags[1] != 0.0:
        # tangent predictor: J dz = -(r_c + G dp)
        for i in range(n):
            s = rc[i]
            for j in range(NP):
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
            usec = corr[3 * NF + kind] != 0.0
            for i in range(n):
                v = ztan[i]
                if usec:
                    v += corr[kind * NF + i]
                    lo = xlo[i] / xscale[i]
                    hi = xhi[i] / xscale[i]
                    if v < lo:
                        v = lo
                    if v > hi:
                        v = hi
                sz[i] = v - z[i]
                z[i] = v
            predicted = True

    x[L.X_N1] = N1
    x[L.X_N2] = N2
    x[L.X_WF] = u[L.U_WF]
    nev = 1
    norm = _residuals(z, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
                      u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, r)
    if predicted and not (norm < math.inf):
        # the prediction left the physical range: start from the last solution instead
        predicted = False
        for i in range(n):
            z[i] = zc[i]
        nev += 1
        norm = _residuals(z, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
                          u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, r)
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
                for j in range(NP):
                    v -= G[i, j] * dp[j]
                c = v / ss
                for j in range(n):
                    J[i, j] += c * sz[j]
                for j in range(NP):
                    G[i, j] += c * dp[j]
    if norm < tol:
        _converged(z, r, zc, rc, dp, pp, J, G, fc, hp, fcc, hpc, flags, same)
        _record(z, ztan, corr, kind, predicted and same)
        return 0, 0, nev

    fresh = False
    if flags[0] == 0.0:
        nev += _refresh(z, r, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, G, xscale,
                        pscale, zt, rt, flags)
        fresh = True
    for it in range(1, maxit + 1):
        if not _lu_solve(J, r, dz, M):
            if fresh:
                flags[0] = 0.0
                return 2, it, nev
            nev += _refresh(z, r, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, G,
                            xscale, pscale, zt, rt, flags)
            fresh = True
            if not _lu_solve(J, r, dz, M):
                flags[0] = 0.0
                return 2, it, nev
        accepted, nt, k = _damped_line_search(
            z, dz, MAX_STEP, xlo, xhi, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
            u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, zt, rt, norm, tol)
        nev += k
        if not accepted:
            if not fresh:
                # the Broyden Jacobian went stale: refresh it and retry from the same point
                _residuals(z, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
                           u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, r)
                nev += 1 + _refresh(z, r, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J,
                                    G, xscale, pscale, zt, rt, flags)
                fresh = True
                continue
            _residuals(z, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
                       u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, r)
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
    _residuals(z, x, FREE_TRANSIENT, xscale, RES_TRANSIENT, -1, 0.0, 1.0,
               u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, r)
    return 1, maxit, nev + 1


@_jit
def tstep(fb, mb, dt, substeps, tol, maxit):
    """Advance the engine held in ``fb`` by ``dt`` [s] in ``substeps`` Heun steps.

    Returns (status, iterations, evaluations). On failure (status != 0) the speeds, unknowns and
    outputs are restored to their values at the start of the step and the kept Jacobian is
    marked stale.
    """
    N = fb[F_N:F_N + 2]
    x = fb[F_X:F_X + L.N_X]
    u = fb[F_U:F_U + L.N_U]
    fc = fb[F_FC:F_FC + L.N_FC]
    hp = fb[F_HP:F_HP + L.N_HEALTH]
    out = fb[F_OUT:F_OUT + L.N_OUT]
    J = fb[F_J:F_J + NF * NF].reshape((NF, NF))
    G = fb[F_G:F_G + NF * NP].reshape((NF, NP))
    xscale = fb[F_XSCALE:F_XSCALE + NF]
    xlo = fb[F_XLO:F_XLO + NF]
    xhi = fb[F_XHI:F_XHI + NF]
    pscale = fb[F_PSCALE:F_PSCALE + NP]
    fcc = fb[F_FCC:F_FCC + L.N_FC]
    hpc = fb[F_HPC:F_HPC + L.N_HEALTH]
    flags = fb[F_FLAGS:F_FLAGS + 3]
    scr = fb[F_SCR:F_SIZE]
    corr = fb[F_CORR:F_CORR + 3 * NF + 3]
    ks = F_SCR + NSCR
    k1 = fb[ks:ks + 2]
    k2 = fb[ks + 2:ks + 4]
    n0 = fb[ks + 4:ks + 6]

    prm = mb[M_PRM:M_PRM + L.N_PRM]
    o = M_PRM + L.N_PRM
    fan_m, o = _map_view(mb, o, int(mb[0]), int(mb[1]))
    hpc_m, o = _map_view(mb, o, int(mb[2]), int(mb[3]))
    hpt_m, o = _map_view(mb, o, int(mb[4]), int(mb[5]))
    lpt_m, o = _map_view(mb, o, int(mb[6]), int(mb[7]))

    for i in range(2):
        fb[F_SAVE_N + i] = N[i]
    for i in range(L.N_X):
        fb[F_SAVE_X + i] = x[i]
    for i in range(L.N_OUT):
        fb[F_SAVE_OUT + i] = out[i]
    jlp = RPM_PER_RAD_S / prm[L.P_J_LP]
    jhp = RPM_PER_RAD_S / prm[L.P_J_HP]

    h = dt / substeps
    its = 0
    nevs = 0
    st = 0
    for s in range(substeps + 1):
        if s < substeps:
            n0[0] = N[0]
            n0[1] = N[1]
        for stage in range(2):
            if s == substeps and stage == 1:
                break
            kind = 2 if s == substeps else stage
            if stage == 0:
                a1 = N[0]
                a2 = N[1]
            else:
                a1 = n0[0] + h * k1[0]
                a2 = n0[1] + h * k1[1]
            st, it, nev = _solve(a1, a2, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out, J, G,
                                 xscale, xlo, xhi, pscale, fcc, hpc, flags, tol, maxit, False, scr,
                                 kind, corr)
            its += it
            nevs += nev
            if st != 0:
                st, it, nev = _solve(a1, a2, x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out,
                                     J, G, xscale, xlo, xhi, pscale, fcc, hpc, flags, tol, maxit,
                                     True, scr, kind, corr)
                its += it
                nevs += nev
                if st != 0:
                    break
            if stage == 0:
                k1[0] = jlp * out[L.O_LP_TORQUE]
                k1[1] = jhp * out[L.O_HP_TORQUE]
            else:
                k2[0] = jlp * out[L.O_LP_TORQUE]
                k2[1] = jhp * out[L.O_HP_TORQUE]
        if st != 0:
            break
        if s < substeps:
            N[0] = n0[0] + 0.5 * h * (k1[0] + k2[0])
            N[1] = n0[1] + 0.5 * h * (k1[1] + k2[1])
    if st == 0 and not (N[0] > 0.0 and N[1] > 0.0 and N[0] < math.inf and N[1] < math.inf):
        st = STATUS_BAD_SPEED
    if st != 0:
        for i in range(2):
            N[i] = fb[F_SAVE_N + i]
        for i in range(L.N_X):
            x[i] = fb[F_SAVE_X + i]
        for i in range(L.N_OUT):
            out[i] = fb[F_SAVE_OUT + i]
        flags[0] = 0.0
        flags[2] = 0.0
    return st, its, nevs
