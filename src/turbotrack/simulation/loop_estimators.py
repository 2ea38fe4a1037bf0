"""The estimators and the engines of the compiled sample loop (numba kernels called by
:func:`turbotrack.simulation.loop_kernel.run_block`).

An engine (0 the real one, then the estimators' onboard models) is a slice of the concatenated
buffers ``FB``, ``MB``, ``TAB``, ``IX``, stepped in place by
:func:`turbotrack.engine.tstep_ptr.step` (the step's one compiled copy, behind its C symbol, as
``TransientEngine`` calls it); ``G = (its, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL)`` bundles them
(the int64[2] of the step's iterations and evaluations, the engine table, the buffers,
heat-soak and surge tables). An estimator's parameters, state and scratch are slices of
``EP`` and ``ES`` at the offsets of its row in ``EI``; ``S = (EI, ESN, EP, ES)``
(:mod:`loop_layout`). Nothing here allocates: matrix products write into the scratch. Each function
follows its Python counterpart (``TrackingFilter.step`` and ``_screen``, the filters'
``_update``, ``OnboardModel.advance``, ``TransientEngine.advance``) operation for operation.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..engine.tstep import offsets
from ..engine.tstep_ptr import step
from ..estimation.base import GROSS
from .loop_layout import (
    EI_DESIGN,
    EI_ENG_A,
    EI_ENG_B,
    EI_KIND,
    EI_M,
    EI_MODE,
    EI_N,
    EI_NA,
    EI_P,
    EI_SENS,
    EP_CBAR,
    EP_CZ,
    EP_GAM,
    EP_K,
    EP_KX,
    EP_PHI,
    EP_SCAL,
    EP_TM,
    EP_X0,
    ERR_EST_DIVERGED,
    ERR_EST_MODEL,
    ERR_EST_NONFINITE,
    ES_FAIL,
    ES_HELD,
    ES_INN,
    ES_OVER,
    ES_SCAL,
    ES_SCR,
    ES_TUN,
    ES_X,
    ES_XI,
    ES_XIP,
    KIND_CTF,
    KIND_EKF,
    KIND_KTF,
    OK,
)

_jit = numba.njit(cache=True)

# ------------------------------------------------------------------ matrix products


@_jit
def _mat(EP, off, r, c):
    """The row-major [r, c] block of EP at off (a view)."""
    return EP[off : off + r * c].reshape((r, c))


@_jit
def _gemv(A, x, out):
    """out = A @ x as numpy computes it (BLAS gemv; a one-row matrix as a dot product), so that
    the compiled loop rounds as the Python loop does: a closed loop through the Newton solves
    amplifies a difference in the last bit to 1e-8 or more within seconds."""
    if A.shape[0] == 1:
        out[0] = np.dot(A[0], x)
    else:
        np.dot(A, x, out)


# ------------------------------------------------------------------ engines


@_jit
def _fb(FB, EN, e):
    return FB[EN[e, 0] : EN[e, 0] + EN[e, 1]]


@_jit
def _offs(fb):
    """tstep.offsets of the buffer fb (read from its head)."""
    return offsets(
        int(fb[0]), int(fb[1]), int(fb[2]), int(fb[3]), int(fb[4]), int(fb[5]), int(fb[6])
    )


@_jit
def _out(FB, EN, e):
    fb = _fb(FB, EN, e)
    o = _offs(fb)
    return fb[o[5] : o[5] + int(fb[3])]


@_jit
def _eng_step(G, e, info):
    """TransientEngine.advance of engine e (the step; heat soak; the surge
    check): 0 or an error status (tstep's, or 6 for a surge, the compressor's index in info[2]);
    info[5], info[6] the step's iterations and evaluations."""
    its, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL = G
    fb = _fb(FB, EN, e)
    mb = MB[EN[e, 2] : EN[e, 2] + EN[e, 3]]
    tab = TAB[EN[e, 4] : EN[e, 4] + EN[e, 5]]
    ix = IX[EN[e, 6] : EN[e, 6] + EN[e, 7]]
    h = EF[e, 0]
    st = step(fb, mb, tab, ix, h, EN[e, 8], EF[e, 1], EN[e, 9], its)
    info[5] = its[0]
    info[6] = its[1]
    if st != 0:
        return st
    o = _offs(fb)
    o_x, o_out = o[1], o[5]
    s0 = EN[e, 10]
    for j in range(EN[e, 11]):
        so = ETAB[s0 + 3 * j]
        tg = fb[o_out + ETAB[s0 + 3 * j + 1]]
        tau = fb[o_out + ETAB[s0 + 3 * j + 2]]
        if tau <= 0.0:
            fb[o_x + so] = tg
        else:
            tm = fb[o_x + so]
            fb[o_x + so] = tm + (1.0 - math.exp(-h / tau)) * (tg - tm)
    s0 = EN[e, 12]
    for j in range(EN[e, 13]):
        if fb[o_out + ETAB[s0 + j]] < ESTALL[s0 + j]:
            info[2] = j
            return 6
    EF[e, 2] += h
    return 0


@_jit
def _set_flight(G, e, FCT, row):
    """set_flight_condition: the fc vector rebuilt only when the key (alt, mach, dT) changes."""
    EN, EF, FB = G[1], G[2], G[3]
    alt, mach, dT = FCT[row, 0], FCT[row, 1], FCT[row, 2]
    if alt != EF[e, 3] or mach != EF[e, 4] or dT != EF[e, 5]:
        fb = _fb(FB, EN, e)
        o_fc = _offs(fb)[3]
        for j in range(6):
            fb[o_fc + j] = FCT[row, 3 + j]
        EF[e, 3] = alt
        EF[e, 4] = mach
        EF[e, 5] = dT


@_jit
def _advance_model(G, S, i, e, vo, nv, u, FCT, row, info):
    """OnboardModel.advance: the inputs u, the flight condition, health = matrix @ tuners
    (ES[vo:vo+nv]; nv = 0: health unchanged), one step."""
    EI, EP, ES = S[0], S[2], S[3]
    fb = _fb(G[3], G[1], e)
    o = _offs(fb)
    o_u, o_hp = o[2], o[4]
    for j in range(int(fb[6])):
        fb[o_u + j] = u[j]
    _set_flight(G, e, FCT, row)
    if nv > 0:
        nhp = int(fb[4])
        _gemv(_mat(EP, EI[i, EP_TM], nhp, nv), ES[vo : vo + nv], fb[o_hp : o_hp + nhp])
    st = _eng_step(G, e, info)
    if st != 0:
        info[0] = i
        info[1] = e
        info[3] = st
        return ERR_EST_MODEL
    return OK


# ------------------------------------------------------------------ estimators


@_jit
def _model_outputs(G, S, i, ym):
    """The estimator's prediction of its sensors (model_outputs) into ym[0:m]."""
    EN, FB = G[1], G[3]
    EI, ESN, EP, ES = S
    m = EI[i, EI_M]
    so = EI[i, EI_SENS] + m
    if EI[i, EI_KIND] == KIND_KTF and EI[i, EI_MODE] == 1:
        out = _out(FB, EN, EI[i, EI_ENG_A])
        na = EI[i, EI_NA]
        xo = EI[i, ES_X]
        _gemv(_mat(EP, EI[i, EP_CBAR], m, na), ES[xo : xo + na], ym[:m])
        for r in range(m):
            ym[r] = out[ESN[so + r]] * (1.0 + ym[r])
    else:
        e = EI[i, EI_ENG_B] if EI[i, EI_KIND] == KIND_KTF else EI[i, EI_ENG_A]
        out = _out(FB, EN, e)
        for r in range(m):
            ym[r] = out[ESN[so + r]]


@_jit
def _screen(G, S, i, y, ym, EVENTS, NEV):
    """TrackingFilter._screen (see there), against the model outputs before the update."""
    EI, EP, ES = S[0], S[2], S[3]
    m = EI[i, EI_M]
    sc = EI[i, EP_SCAL]
    ss = EI[i, ES_SCAL]
    dt, div, lim, persist = EP[sc], EP[sc + 1], EP[sc + 2], EP[sc + 3]
    fail, held, over = EI[i, ES_FAIL], EI[i, ES_HELD], EI[i, ES_OVER]
    _model_outputs(G, S, i, ym)
    if ES[ss + 2] == 0.0:
        usual = True
        for r in range(m):
            if not (abs(y[r] - ym[r]) <= lim * abs(ym[r])):
                usual = False
                break
        if usual:
            if ES[ss + 3] != 0.0:
                for r in range(m):
                    ES[held + r] = 0.0
                ES[ss + 3] = 0.0
            if ES[ss + 4] != 0.0:
                for r in range(m):
                    ES[over + r] = 0.0
                ES[ss + 4] = 0.0
            return
    for r in range(m):
        ES[held + r] = 0.0
    ES[ss + 3] = 0.0
    nover = 0
    k = -1
    for r in range(m):
        d = 0.0 if ES[fail + r] != 0.0 else abs(y[r] / ym[r] - 1.0)
        if d > lim:
            nover += 1
            if k < 0:
                k = r
    ok = nover == 1
    if ok:
        for r in range(m):
            d = 0.0 if ES[fail + r] != 0.0 else abs(y[r] / ym[r] - 1.0)
            if not (d > lim) and not (d < 0.5 * lim):
                ok = False
    if not ok:
        for r in range(m):
            ES[over + r] = 0.0
        return
    for r in range(m):
        if r != k:
            ES[over + r] = 0.0
    ES[over + k] += dt
    ES[ss + 4] = 1.0
    dk = abs(y[k] / ym[k] - 1.0)
    if dk > div or ES[over + k] >= persist - 1e-12:
        ES[fail + k] = 1.0
        ES[ss + 2] = 1.0
        n = int(NEV[0])
        if n < EVENTS.shape[0]:
            EVENTS[n, 0] = i
            EVENTS[n, 1] = ES[ss]
            EVENTS[n, 2] = k
            EVENTS[n, 3] = y[k] / ym[k] - 1.0
            EVENTS[n, 4] = 1.0 if dk > div else 0.0
        NEV[0] += 1
    else:
        ES[held + k] = 1.0
        ES[ss + 3] = 1.0


@_jit
def _update(G, S, i, y, u, FCT, row, info, RD):
    """The estimator's _update; the sensors not to use (failed, or held this sample) are the
    mask at the head of its scratch: [mask (m), residual (m), tt, g1, g2 (w each)],
    w = max(na, n, p, m)."""
    EN, FB = G[1], G[3]
    EI, ESN, EP, ES = S
    kind = EI[i, EI_KIND]
    m, p, na, n = EI[i, EI_M], EI[i, EI_P], EI[i, EI_NA], EI[i, EI_N]
    so = EI[i, EI_SENS] + m
    sc, ss, xo = EI[i, EP_SCAL], EI[i, ES_SCAL], EI[i, ES_X]
    inn, tun, scr = EI[i, ES_INN], EI[i, ES_TUN], EI[i, ES_SCR]
    fail, held = EI[i, ES_FAIL], EI[i, ES_HELD]
    use_held = ES[ss + 3] != 0.0
    anyf = False
    for r in range(m):
        off = ES[fail + r] != 0.0 or (use_held and ES[held + r] != 0.0)
        ES[scr + r] = 1.0 if off else 0.0
        anyf = anyf or off
    w = max(max(na, n), max(p, m))
    rr = scr + m  # the residual / tracking error [m]
    tt = rr + m  # a temporary [w]
    g1 = tt + w  # matrix products [w]
    g2 = g1 + w
    if kind == KIND_KTF:
        ea = EI[i, EI_ENG_A]
        st = _advance_model(G, S, i, ea, 0, 0, u, FCT, row, info)
        if st != OK:
            return st
        out = _out(FB, EN, ea)
        for r in range(m):
            yn = out[ESN[so + r]]
            ES[rr + r] = (y[r] - yn) / yn
        xhat = ES[xo : xo + na]
        _gemv(_mat(EP, EI[i, EP_CBAR], m, na), xhat, ES[g1 : g1 + m])  # Cbar xhat
        if anyf:  # a failed sensor is replaced by the filter's prediction Cbar xhat
            for r in range(m):
                if ES[scr + r] != 0.0:
                    ES[rr + r] = ES[g1 + r]
        for r in range(m):
            ES[inn + r] = ES[rr + r] - ES[g1 + r]
        phi = _mat(EP, EI[i, EP_PHI], na, na)
        if EI[i, EI_DESIGN] == 0:  # xhat = Phi xhat + Gamma r
            _gemv(phi, xhat, ES[tt : tt + na])
            _gemv(_mat(EP, EI[i, EP_GAM], na, m), ES[rr : rr + m], ES[g2 : g2 + na])
            for a in range(na):
                ES[xo + a] = ES[tt + a] + ES[g2 + a]
        else:  # xpost = xhat + K innovation; xhat = Phi_p xpost
            _gemv(_mat(EP, EI[i, EP_K], na, m), ES[inn : inn + m], ES[g2 : g2 + na])
            for a in range(na):
                ES[tt + a] = ES[xo + a] + ES[g2 + a]
            _gemv(phi, ES[tt : tt + na], xhat)
        for j in range(p):
            ES[tun + j] = ES[xo + n + j]
        if EI[i, EI_MODE] == 0:
            eb = EI[i, EI_ENG_B]
            st = _advance_model(G, S, i, eb, tun, p, u, FCT, row, info)
            if st != OK:
                return st
            ES[ss + 1] = _out(FB, EN, eb)[EN[eb, 14]]
        else:
            _gemv(_mat(EP, EI[i, EP_CZ], 1, na), xhat, ES[g1 : g1 + 1])
            ES[ss + 1] = out[EN[ea, 14]] * (1.0 + ES[g1])
        return OK
    # CTF and EKF: one onboard model, driven by the current tuner estimates
    ea = EI[i, EI_ENG_A]
    vo = xo + (n if kind == KIND_EKF else 0)
    st = _advance_model(G, S, i, ea, vo, p, u, FCT, row, info)
    if st != OK:
        return st
    out = _out(FB, EN, ea)
    for r in range(m):
        ymr = out[ESN[so + r]]
        v = (y[r] - ymr) / ymr
        if ES[scr + r] != 0.0:
            v = 0.0  # a failed sensor no longer drives the tuners
        ES[inn + r] = v
    ES[ss + 1] = out[EN[ea, 14]]
    lo, hi = EP[sc + 4], EP[sc + 5]
    if kind == KIND_CTF:
        dt = EP[sc]
        xi, xip = EI[i, ES_XI], EI[i, ES_XIP]
        if EI[i, EI_MODE] == 1:  # the onboard model's own speed deviation
            fb = _fb(FB, EN, ea)
            x0 = EI[i, EP_X0]
            for j in range(n):
                ES[xi + j] = fb[8 + j] / EP[x0 + j] - 1.0
        if ES[ss + 5] == 0.0:
            for j in range(n):
                ES[xip + j] = ES[xi + j]
            ES[ss + 5] = 1.0
        # eta = clip(eta + dt Ke e + Kx (xi - xi_prev))
        for j in range(n):
            ES[tt + j] = ES[xi + j] - ES[xip + j]
        _gemv(_mat(EP, EI[i, EP_K], p, m), ES[inn : inn + m], ES[g1 : g1 + p])
        _gemv(_mat(EP, EI[i, EP_KX], p, n), ES[tt : tt + n], ES[g2 : g2 + p])
        for a in range(p):
            v = ES[xo + a] + dt * ES[g1 + a] + ES[g2 + a]
            ES[xo + a] = min(max(v, lo), hi)
        for j in range(n):
            ES[xip + j] = ES[xi + j]
        if EI[i, EI_MODE] == 0:  # xi = Phi xi + Gam eta
            _gemv(_mat(EP, EI[i, EP_PHI], n, n), ES[xi : xi + n], ES[g1 : g1 + n])
            _gemv(_mat(EP, EI[i, EP_GAM], n, p), ES[xo : xo + p], ES[g2 : g2 + n])
            for a in range(n):
                ES[xi + a] = ES[g1 + a] + ES[g2 + a]
        for j in range(p):
            ES[tun + j] = ES[xo + j]
        return OK
    # EKF with its stored gain L: the correction [dN (n shafts), d_eta (p)] = L e
    _gemv(_mat(EP, EI[i, EP_K], na, m), ES[inn : inn + m], ES[g1 : g1 + na])
    fb = _fb(FB, EN, ea)
    for j in range(n):
        fb[8 + j] = fb[8 + j] * (1.0 + ES[g1 + j])
    fb[_offs(fb)[17] + 2] = 0.0  # the N setter: x/out no longer a converged solution
    for j in range(p):
        v = min(max(ES[xo + n + j] + ES[g1 + n + j], lo), hi)
        ES[xo + n + j] = v
        ES[tun + j] = v
    # the gain redesign every relin_s (a trim and a linearization: Python does it between
    # blocks, with the inputs and flight condition of this update; the gain is first used at
    # the next update, as in the Python loop)
    ES[ss + 6] += EP[sc]
    relin = EP[sc + 6]
    if relin > 0.0 and ES[ss + 6] >= relin - 1e-9:
        ES[ss + 6] = 0.0
        RD[i, 0] = 1.0
        RD[i, 1] = row
        for j in range(u.size):
            RD[i, 2 + j] = u[j]
    return OK


@_jit
def _est_step(G, S, i, meas, u, FCT, row, info, y, ym, EVENTS, NEV, RD):
    """TrackingFilter.step of estimator i: screening, update, the checks."""
    EI, ESN, EP, ES = S
    m = EI[i, EI_M]
    s0 = EI[i, EI_SENS]
    for r in range(m):
        y[r] = meas[ESN[s0 + r]]
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    if EP[sc + 2] > 0.0 and ES[ss] > 0.0:
        _screen(G, S, i, y, ym, EVENTS, NEV)
    st = _update(G, S, i, y, u, FCT, row, info, RD)
    if st != OK:
        return st
    ES[ss] += EP[sc]
    finite = math.isfinite(ES[ss + 1])
    tun = EI[i, ES_TUN]
    for j in range(EI[i, EI_P]):
        finite = finite and math.isfinite(ES[tun + j])
    if not finite:
        info[0] = i
        return ERR_EST_NONFINITE
    inn = EI[i, ES_INN]
    worst = abs(ES[inn])
    kw = 0
    for r in range(1, m):
        if abs(ES[inn + r]) > worst:
            worst = abs(ES[inn + r])
            kw = r
    if worst > EP[sc + 1]:
        ES[ss + 7] += EP[sc]
        if ES[ss + 7] >= EP[sc + 7] - 1e-12 or worst > GROSS * EP[sc + 1]:
            info[0] = i
            info[1] = kw
            info[2] = worst
            return ERR_EST_DIVERGED
    else:
        ES[ss + 7] = 0.0
    return OK
