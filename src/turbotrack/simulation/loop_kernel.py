"""The compiled sample loop of :mod:`turbotrack.simulation.compiled` (numba kernels).

One call runs samples k0..k1-1 of a scenario: per sample the sensors (lag, noise, quantization,
faults), every estimator's step (fault screening, KTF / CTF / constant-gain EKF update, their
onboard models' compiled steps), the baseline control (PI governor, limiters, Wf/P3 schedule,
min-select) or the open-loop inputs, the row of the results, and the real engine's step (actuator
dynamics, heat soak, surge check). Everything that depends on time only (profiles, schedules on
PLA, the thrust demand, flight conditions, health, the noise draws) is computed by the caller for
every sample beforehand, with the same Python functions as the Python loop, so the two loops do
the same arithmetic.

Each engine (0 the real one, then the estimators' onboard models) is a slice of the concatenated
buffers ``FB``, ``MB``, ``TAB``, ``IX`` (see :func:`turbotrack.engine.tstep.tstep`): the kernel
steps them in place. Layout constants below are shared with the packer; every state that lives
from one sample to the next is in the arrays passed in, so a run can be cut into blocks.

The kernel stops at the first error and returns its code, the sample and details in ``info``;
the caller turns them into the exceptions of the Python loop, with the same messages.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..engine.tstep import offsets

_jit = numba.njit(cache=True)

# ------------------------------------------------------------------ return codes
OK = 0
ERR_SENSOR_TRUE = 1  # info: sensor, value
ERR_SENSOR_OUT = 2  # info: sensor
ERR_EST_MODEL = 3  # info: estimator, engine, status (tstep status, 6 surge: compressor)
ERR_EST_NONFINITE = 4  # info: estimator
ERR_EST_DIVERGED = 5  # info: estimator, sensor, worst
ERR_THRUST_SIGNAL = 6  # info: value
ERR_INPUT = 7  # info: which (0 wf, 1 a8, 2 wfab), value, kind (0 bad value, 1 no such actuator)
ERR_HEALTH = 8
ERR_ENGINE = 9  # info: status (6 surge: compressor index in info[2])

# ------------------------------------------------------------------ engine table (int64, per engine)
# EN_FB, EN_NFB, EN_MB, EN_NMB, EN_TAB, EN_NTAB, EN_IX, EN_NIX, EN_SUBSTEPS, EN_MAXIT,
# EN_SOAK (offset into ETAB of (so, tg, tau) triples), EN_NSOAK, EN_SURGE (offset into ETAB of
# Rline out slots; stall lines in ESTALL at the same offset), EN_NSURGE, EN_FN (out slot of Fn)
EN_W = 16
# engine floats (per engine): dt, tol, t, key alt, key mach, key dT
EF_W = 6

# ------------------------------------------------------------------ estimator int table
KIND_KTF, KIND_CTF, KIND_EKF = 1, 2, 3
(
    EI_KIND,
    EI_M,
    EI_P,
    EI_NA,  # KTF: augmented state size; CTF: n (design model states); EKF: shafts + tuners
    EI_N,  # design model states (KTF, CTF); EKF: shafts
    EI_ENG_A,  # KTF: the nominal model; CTF, EKF: the onboard model
    EI_ENG_B,  # KTF indirect: the onboard model; else -1
    EI_MODE,  # KTF 0 indirect 1 direct; CTF 0 internal 1 model
    EI_DESIGN,  # KTF 0 continuous 1 discrete
    EI_NHP,
    EI_SENS,  # offset in ESN of the m meas indices, then the m out slots of the model
) = range(11)
EI_W = 11
# estimator float parameters: offsets of each block in EP (absolute), at these EI columns
(
    EP_SCAL,  # dt, diverge_limit, fault_limit, fault_persist_s, lo, hi
    EP_PHI,  # KTF Phi / Phi_p [na, na]; CTF Phi [n, n]
    EP_GAM,  # KTF Gamma [na, m]; CTF Gam [n, p]
    EP_CBAR,  # KTF Cbar [m, na]
    EP_CZ,  # KTF Czbar row 0 [na]
    EP_K,  # KTF discrete K [na, m]; CTF Ke [p, m]; EKF L [na, m]
    EP_KX,  # CTF Kx [p, n]
    EP_TM,  # tuners matrix [nhp, p]
    EP_X0,  # CTF model state: x0 [n]
) = range(11, 20)
EI_FULL = 20
# estimator state (float, absolute offsets in ES at these EI columns): scalars (t, thrust,
# any_failed, any_held, any_over, xi_prev set), tuners [p], innovation [m], failed [m], held [m],
# over_s [m], xhat/eta [na], xi [n], xi_prev [n], scratch [na + 2 m + n]
(ES_SCAL, ES_TUN, ES_INN, ES_FAIL, ES_HELD, ES_OVER, ES_X, ES_XI, ES_XIP, ES_SCR) = range(20, 30)
EI_COLS = 30

# ------------------------------------------------------------------ control
# CP (floats): mode (0 open loop, 1 speed, 2 thrust), realistic (1/0), kp, ki, kp_lim, ki_lim,
# kp_t5, N1d, N2d, T5d, Fnd, n2_max, t5_max, wf_floor, e_clip, lim_band, k_dec, k_acc,
# scale gain min(1, dt / SCALE_TAU), dt, then the Wf/P3 schedule's n grid points and n ratios
C_MODE, C_REAL, C_KP, C_KI, C_KPL, C_KIL, C_KPT5, C_N1D, C_N2D, C_T5D, C_FND = range(11)
C_N2MAX, C_T5MAX, C_FLOOR, C_ECLIP, C_BAND, C_KDEC, C_KACC, C_SGAIN, C_DT, C_NS = range(11, 21)
C_XS = 21
# CS (floats): wf, scale, e, e2, e5, have_prev, N1c_demand, N1c, Fn_demand, active code, capped
CS_WF, CS_SCALE, CS_E, CS_E2, CS_E5, CS_HAVE, CS_DEM, CS_N1C, CS_FND, CS_ACTIVE = range(10)
# per-sample time tables (TT columns): t, pla, alt, mach, theta, n1c demand, n1 cap, Fn demand,
# a8 command (nan: none), ab * r_ab, open-loop wf, open-loop a8
T_T, T_PLA, T_ALT, T_MACH, T_TH, T_DEM, T_CAP, T_FND, T_A8, T_ABR, T_WF, T_OA8 = range(12)
TT_W = 12
# per-sample ints (KT columns): flight key row set on the real engine, health row (-1 unchanged)
K_KEY, K_HP = range(2)

# ------------------------------------------------------------------ sensors
# SP (floats, per sensor row): slot, lag_s, flow slot (-1), flow ref, exponent, noise code
# (0 none, 1 gaussian, 2 uniform), amplitude, quantum
SP_W = 8
# faults (floats, per row): sensor, kind (0 bias, 1 drift, 2 stuck, 3 dropout), t_s, value,
# duration, stuck set (state), stuck value (state)
SF_W = 7
# the run's misc ints (RI): fn_true out slot (truth[0]), thrust source estimator (-1: true),
# meas index of the control signals n1, n2, p3, t5, actuator command per actuator (0 wf, 1 a8,
# 2 wfab) x nact at RI_ACTS, each actuator's "must be positive" flag after them
RI_FN, RI_SRC, RI_N1, RI_N2, RI_P3, RI_T5, RI_NACT, RI_HASA8, RI_HASWFAB, RI_ACTDYN = range(10)
RI_ACTS = 10
# actuator dynamics (AD floats): fuel tau, fuel rate (nan: none), Wf design, a8 tau, a8 rate,
# A8 design (0: none), wf position, a8 position (nan: none)
ACTIVE_OPEN = 6


# ------------------------------------------------------------------ matrix products


@_jit
def _mat(EP, off, r, c):
    """The row-major [r, c] block of EP at off (a view)."""
    return EP[off : off + r * c].reshape((r, c))


@_jit
def _gemv(A, x):
    """A @ x as numpy computes it (BLAS gemv; a one-row matrix as a dot product), so that the
    compiled loop rounds as the Python loop does: a closed loop through the Newton solves
    amplifies a difference in the last bit to 1e-8 or more within seconds."""
    if A.shape[0] == 1:
        y = np.empty(1)
        y[0] = np.dot(A[0], x)
        return y
    return np.dot(A, x)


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
def _eng_step(f, e, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL, info, its):
    """TransientEngine.advance of engine e (the step ``f``, tstep_ptr.tstep_cfunc; heat soak;
    the surge check): 0 or an error status (tstep's, or 6 for a surge, the compressor's index
    in info[2]); info[5], info[6] the step's iterations and evaluations."""
    fb = _fb(FB, EN, e)
    mb = MB[EN[e, 2] : EN[e, 2] + EN[e, 3]]
    tab = TAB[EN[e, 4] : EN[e, 4] + EN[e, 5]]
    ix = IX[EN[e, 6] : EN[e, 6] + EN[e, 7]]
    h = EF[e, 0]
    st = f(
        fb.ctypes.data,
        fb.size,
        mb.ctypes.data,
        mb.size,
        tab.ctypes.data,
        tab.size,
        ix.ctypes.data,
        ix.size,
        h,
        EN[e, 8],
        EF[e, 1],
        EN[e, 9],
        its.ctypes.data,
    )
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
def _set_flight(FB, EN, EF, e, FCT, row):
    """set_flight_condition: the fc vector rebuilt only when the key (alt, mach, dT) changes."""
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
def _advance_model(
    f, its, i, e, V, vo, nv, EI, EP, FB, EN, EF, MB, TAB, IX, ETAB, ESTALL, u, FCT, row, info
):
    """OnboardModel.advance: the inputs u, the flight condition, health = matrix @ tuners
    (V[vo:vo+nv]; nv = 0: health unchanged), one step."""
    fb = _fb(FB, EN, e)
    o = _offs(fb)
    o_u, o_hp = o[2], o[4]
    for j in range(int(fb[6])):
        fb[o_u + j] = u[j]
    _set_flight(FB, EN, EF, e, FCT, row)
    if nv > 0:
        hp = _gemv(_mat(EP, EI[i, EP_TM], int(fb[4]), nv), V[vo : vo + nv])
        for r in range(hp.size):
            fb[o_hp + r] = hp[r]
    st = _eng_step(f, e, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL, info, its)
    if st != 0:
        info[0] = i
        info[1] = e
        info[3] = st
        return ERR_EST_MODEL
    return OK


# ------------------------------------------------------------------ estimators


@_jit
def _model_outputs(i, EI, ESN, EP, ES, FB, EN, ym):
    """The estimator's prediction of its sensors (model_outputs) into ym[0:m]."""
    m = EI[i, EI_M]
    so = EI[i, EI_SENS] + m
    if EI[i, EI_KIND] == KIND_KTF and EI[i, EI_MODE] == 1:
        out = _out(FB, EN, EI[i, EI_ENG_A])
        na = EI[i, EI_NA]
        xo = EI[i, ES_X]
        cx = _gemv(_mat(EP, EI[i, EP_CBAR], m, na), ES[xo : xo + na])
        for r in range(m):
            ym[r] = out[ESN[so + r]] * (1.0 + cx[r])
    else:
        e = EI[i, EI_ENG_B] if EI[i, EI_KIND] == KIND_KTF else EI[i, EI_ENG_A]
        out = _out(FB, EN, e)
        for r in range(m):
            ym[r] = out[ESN[so + r]]


@_jit
def _screen(i, y, EI, ESN, EP, ES, FB, EN, ym, EVENTS, NEV):
    """TrackingFilter._screen (see there), against the model outputs before the update."""
    m = EI[i, EI_M]
    sc = EI[i, EP_SCAL]
    ss = EI[i, ES_SCAL]
    dt, div, lim, persist = EP[sc], EP[sc + 1], EP[sc + 2], EP[sc + 3]
    fail, held, over = EI[i, ES_FAIL], EI[i, ES_HELD], EI[i, ES_OVER]
    _model_outputs(i, EI, ESN, EP, ES, FB, EN, ym)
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
def _update(
    f, its, i, y, u, FCT, row, EI, ESN, EP, ES, FB, EN, EF, MB, TAB, IX, ETAB, ESTALL, info, RD
):
    """The estimator's _update; the sensors not to use (failed, or held this sample) are
    the mask in its scratch."""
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
    rr = scr + m  # the residual / tracking error [m]
    tt = scr + 2 * m  # a temporary [max(na, m)]
    if kind == KIND_KTF:
        ea = EI[i, EI_ENG_A]
        st = _advance_model(
            f,
            its,
            i,
            ea,
            ES,
            0,
            0,
            EI,
            EP,
            FB,
            EN,
            EF,
            MB,
            TAB,
            IX,
            ETAB,
            ESTALL,
            u,
            FCT,
            row,
            info,
        )
        if st != OK:
            return st
        out = _out(FB, EN, ea)
        for r in range(m):
            yn = out[ESN[so + r]]
            ES[rr + r] = (y[r] - yn) / yn
        xhat = ES[xo : xo + na]
        cx = _gemv(_mat(EP, EI[i, EP_CBAR], m, na), xhat)
        if anyf:  # a failed sensor is replaced by the filter's prediction Cbar xhat
            for r in range(m):
                if ES[scr + r] != 0.0:
                    ES[rr + r] = cx[r]
        for r in range(m):
            ES[inn + r] = ES[rr + r] - cx[r]
        phi = _mat(EP, EI[i, EP_PHI], na, na)
        if EI[i, EI_DESIGN] == 0:  # xhat = Phi xhat + Gamma r
            a1 = _gemv(phi, xhat)
            a2 = _gemv(_mat(EP, EI[i, EP_GAM], na, m), ES[rr : rr + m])
            for a in range(na):
                ES[xo + a] = a1[a] + a2[a]
        else:  # xpost = xhat + K innovation; xhat = Phi_p xpost
            ki = _gemv(_mat(EP, EI[i, EP_K], na, m), ES[inn : inn + m])
            for a in range(na):
                ES[tt + a] = ES[xo + a] + ki[a]
            xn = _gemv(phi, ES[tt : tt + na])
            for a in range(na):
                ES[xo + a] = xn[a]
        for j in range(p):
            ES[tun + j] = ES[xo + n + j]
        if EI[i, EI_MODE] == 0:
            eb = EI[i, EI_ENG_B]
            st = _advance_model(
                f,
                its,
                i,
                eb,
                ES,
                tun,
                p,
                EI,
                EP,
                FB,
                EN,
                EF,
                MB,
                TAB,
                IX,
                ETAB,
                ESTALL,
                u,
                FCT,
                row,
                info,
            )
            if st != OK:
                return st
            ES[ss + 1] = _out(FB, EN, eb)[EN[eb, 14]]
        else:
            z = _gemv(_mat(EP, EI[i, EP_CZ], 1, na), ES[xo : xo + na])
            ES[ss + 1] = out[EN[ea, 14]] * (1.0 + z[0])
        return OK
    # CTF and EKF: one onboard model, driven by the current tuner estimates
    ea = EI[i, EI_ENG_A]
    vo = xo + (n if kind == KIND_EKF else 0)
    st = _advance_model(
        f, its, i, ea, ES, vo, p, EI, EP, FB, EN, EF, MB, TAB, IX, ETAB, ESTALL, u, FCT, row, info
    )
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
        ke, kx = EI[i, EP_K], EI[i, EP_KX]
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
        s1 = _gemv(_mat(EP, ke, p, m), ES[inn : inn + m])
        s2 = _gemv(_mat(EP, kx, p, n), ES[tt : tt + n])
        for a in range(p):
            v = ES[xo + a] + dt * s1[a] + s2[a]
            ES[xo + a] = min(max(v, lo), hi)
        for j in range(n):
            ES[xip + j] = ES[xi + j]
        if EI[i, EI_MODE] == 0:  # xi = Phi xi + Gam eta
            a1 = _gemv(_mat(EP, EI[i, EP_PHI], n, n), ES[xi : xi + n])
            a2 = _gemv(_mat(EP, EI[i, EP_GAM], n, p), ES[xo : xo + p])
            for a in range(n):
                ES[xi + a] = a1[a] + a2[a]
        for j in range(p):
            ES[tun + j] = ES[xo + j]
        return OK
    # EKF with its stored gain L: the correction [dN (n shafts), d_eta (p)] = L e
    dx = _gemv(_mat(EP, EI[i, EP_K], na, m), ES[inn : inn + m])
    fb = _fb(FB, EN, ea)
    for j in range(n):
        fb[8 + j] = fb[8 + j] * (1.0 + dx[j])
    fb[_offs(fb)[17] + 2] = 0.0  # the N setter: x/out no longer a converged solution
    for j in range(p):
        v = min(max(ES[xo + n + j] + dx[n + j], lo), hi)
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
def _est_step(
    f,
    its,
    i,
    meas,
    u,
    FCT,
    row,
    EI,
    ESN,
    EP,
    ES,
    FB,
    EN,
    EF,
    MB,
    TAB,
    IX,
    ETAB,
    ESTALL,
    info,
    y,
    ym,
    EVENTS,
    NEV,
    RD,
):
    """TrackingFilter.step of estimator i: screening, update, the checks."""
    m = EI[i, EI_M]
    s0 = EI[i, EI_SENS]
    for r in range(m):
        y[r] = meas[ESN[s0 + r]]
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    if EP[sc + 2] > 0.0 and ES[ss] > 0.0:
        _screen(i, y, EI, ESN, EP, ES, FB, EN, ym, EVENTS, NEV)
    st = _update(
        f, its, i, y, u, FCT, row, EI, ESN, EP, ES, FB, EN, EF, MB, TAB, IX, ETAB, ESTALL, info, RD
    )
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
        info[0] = i
        info[1] = kw
        info[2] = worst
        return ERR_EST_DIVERGED
    return OK


# ------------------------------------------------------------------ sensors, control


@_jit
def _measure(k, t, dt, out, SP, SF, LAG, NZ, meas, info):
    """SensorSet.measure: lag, noise (the draws of sample k), quantization, faults."""
    for s in range(SP.shape[0]):
        x = out[int(SP[s, 0])]
        if not math.isfinite(x):
            info[0] = s
            info[1] = x
            return ERR_SENSOR_TRUE
        lag = SP[s, 1]
        if lag > 0.0:
            if math.isnan(LAG[s]):
                LAG[s] = x
            else:
                tau = lag
                fs = int(SP[s, 2])
                if fs >= 0:
                    w = out[fs] / SP[s, 3]
                    tau *= min(max(w, 0.05), 20.0) ** (-SP[s, 4])
                LAG[s] += (1.0 - math.exp(-dt / tau)) * (x - LAG[s])
            y = LAG[s]
        else:
            y = x
        amp = SP[s, 6]
        if SP[s, 5] != 0.0 and amp > 0.0:
            y += amp * abs(y) * NZ[k, s]
        q = SP[s, 7]
        if q > 0.0:
            y = q * np.rint(y / q)
        for f in range(SF.shape[0]):
            if int(SF[f, 0]) != s:
                continue
            ts, dur = SF[f, 2], SF[f, 4]
            if t >= ts - 1e-9 and (dur == 0.0 or t < ts + dur - 1e-9):
                kind = int(SF[f, 1])
                if kind == 0:
                    y *= 1.0 + SF[f, 3]
                elif kind == 1:
                    y *= 1.0 + SF[f, 3] * (t - ts)
                elif kind == 2:
                    if SF[f, 5] == 0.0:
                        SF[f, 5] = 1.0
                        SF[f, 6] = y
                    y = SF[f, 6]
                else:
                    y = 0.0
        if not math.isfinite(y):
            info[0] = s
            return ERR_SENSOR_OUT
        meas[s] = y
    return OK


@_jit
def _wfp3(CP, n2c):
    """WfP3Schedule.limits: (min, max) Wf/P3 at corrected N2 (numpy.interp's arithmetic)."""
    ns = int(CP[C_NS])
    xs = CP[C_XS : C_XS + ns]
    ys = CP[C_XS + ns : C_XS + 2 * ns]
    if n2c <= xs[0]:
        r = ys[0]
    elif n2c >= xs[ns - 1]:
        r = ys[ns - 1]
    else:
        j = 0
        while j + 1 < ns and xs[j + 1] <= n2c:
            j += 1
        if n2c == xs[j]:
            r = ys[j]
        else:
            r = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]) * (n2c - xs[j]) + ys[j]
    return CP[C_KDEC] * r, CP[C_KACC] * r


@_jit
def _control(k, TT, CP, CS, RI, meas, thrust, info, cmd):
    """SpeedController / ThrustController.step into cmd (wf, a8, wfab); the open loop's inputs
    in open-loop mode. Returns OK or ERR_THRUST_SIGNAL."""
    mode = int(CP[C_MODE])
    if mode == 0:
        cmd[0] = TT[k, T_WF]
        cmd[1] = TT[k, T_OA8]
        cmd[2] = 0.0
        CS[CS_ACTIVE] = ACTIVE_OPEN
        return OK
    dt = CP[C_DT]
    wf = CS[CS_WF]
    th = TT[k, T_TH]
    capped = False
    if mode == 1:
        n1c = meas[RI[RI_N1]] / (CP[C_N1D] * th)
        dem = TT[k, T_DEM]
        if CP[C_REAL] != 0.0:
            cap = TT[k, T_CAP]
            if dem > cap:
                dem = cap
                capped = True
        CS[CS_DEM] = dem
        CS[CS_N1C] = n1c
        e = dem - n1c
    else:
        if not math.isfinite(thrust):
            info[0] = thrust
            return ERR_THRUST_SIGNAL
        dem = TT[k, T_FND]
        CS[CS_FND] = dem
        e = (dem - thrust) / CP[C_FND]
    e = min(max(e, -CP[C_ECLIP]), CP[C_ECLIP])
    e2 = (CP[C_N2MAX] - meas[RI[RI_N2]]) / CP[C_N2D]
    e5 = (CP[C_T5MAX] - meas[RI[RI_T5]]) / CP[C_T5D]
    if CS[CS_HAVE] == 0.0:
        CS[CS_E], CS[CS_E2], CS[CS_E5] = e, e2, e5
        CS[CS_HAVE] = 1.0
    CS[CS_SCALE] += (wf - CS[CS_SCALE]) * CP[C_SGAIN]
    sc = CS[CS_SCALE]
    c_gov = wf + sc * (CP[C_KP] * (e - CS[CS_E]) + CP[C_KI] * dt * e)
    c_n2 = wf + sc * (CP[C_KPL] * (e2 - CS[CS_E2]) + CP[C_KIL] * dt * e2)
    c_t5 = wf + sc * (CP[C_KPT5] * (e5 - CS[CS_E5]) + CP[C_KIL] * dt * e5)
    CS[CS_E], CS[CS_E2], CS[CS_E5] = e, e2, e5
    n2c = meas[RI[RI_N2]] / (CP[C_N2D] * th)
    rmin, rmax = _wfp3(CP, n2c)
    p3 = meas[RI[RI_P3]]
    band = CP[C_BAND]
    inf = math.inf
    c1 = c_n2 if e2 < band else inf
    c2 = c_t5 if e5 < band else inf
    c3 = rmax * p3
    new, act = c_gov, 0
    if c1 < new:
        new, act = c1, 1
    if c2 < new:
        new, act = c2, 2
    if c3 < new:
        new, act = c3, 3
    if act == 0 and capped:
        act = 4
    lo = max(rmin * p3, CP[C_FLOOR])
    if new < lo:
        new, act = lo, 5
    CS[CS_WF] = new
    CS[CS_ACTIVE] = act
    cmd[0] = new
    cmd[1] = TT[k, T_A8]
    cmd[2] = TT[k, T_ABR] * p3
    return OK


@_jit
def _follow(y, cmd, tau, rate, ref, dt):
    """ActuatorDynamics._follow: lag, then rate limit."""
    dy = cmd - y if tau <= 0.0 else (1.0 - math.exp(-dt / tau)) * (cmd - y)
    if not math.isnan(rate) and ref != 0.0 and not math.isnan(ref):
        lim = rate * ref * dt
        dy = max(-lim, min(lim, dy))
    return y + dy


# ------------------------------------------------------------------ the loop


@_jit
def run_block(
    f,
    its,
    k0,
    k1,
    n,
    TT,
    KT,
    HP,
    FCT,
    NZ,
    SP,
    SF,
    LAG,
    CP,
    CS,
    AD,
    RI,
    TRUTH,
    ACTM,
    EN,
    EF,
    FB,
    MB,
    TAB,
    IX,
    ETAB,
    ESTALL,
    EI,
    ESN,
    EP,
    ES,
    TABLE,
    ACT,
    EVENTS,
    NEV,
    RD,
    RS,
    HPC,
    info,
    meas,
    y,
    ym,
    u,
    cmd,
):
    """Samples k0 .. k1 - 1 of the run (the last, n, records its row only). Returns (code, rows
    recorded so far); RS holds what carries over: iterations and evaluations of the last step,
    the flight-key row of the real engine's last step."""
    dt = CP[C_DT]
    ne = EI.shape[0]
    nact = ACTM.size
    rows = k0
    for k in range(k0, k1):
        t = TT[k, T_T]
        hrow = KT[k, K_HP]
        if hrow >= 0:
            for j in range(HPC.size):
                HPC[j] = HP[hrow, j]
        out = _out(FB, EN, 0)
        st = _measure(k, t, dt, out, SP, SF, LAG, NZ, meas, info)
        if st != OK:
            return st, rows
        fn_true = out[RI[RI_FN]]
        if k > 0:
            fb0 = _fb(FB, EN, 0)
            o_u = _offs(fb0)[2]
            for j in range(nact):
                u[j] = fb0[o_u + j]
            prow = int(RS[2])
            for i in range(ne):
                st = _est_step(
                    f,
                    its,
                    i,
                    meas,
                    u,
                    FCT,
                    prow,
                    EI,
                    ESN,
                    EP,
                    ES,
                    FB,
                    EN,
                    EF,
                    MB,
                    TAB,
                    IX,
                    ETAB,
                    ESTALL,
                    info,
                    y,
                    ym,
                    EVENTS,
                    NEV,
                    RD,
                )
                if st != OK:
                    return st, rows
        src = RI[RI_SRC]
        fn_signal = ES[EI[src, ES_SCAL] + 1] if src >= 0 else fn_true
        st = _control(k, TT, CP, CS, RI, meas, fn_signal, info, cmd)
        if st != OK:
            return st, rows
        # the row, in the order of runner._signals() then _estimator_signals()
        c = 0
        for v in (t, TT[k, T_PLA], TT[k, T_ALT], TT[k, T_MACH]):
            TABLE[k, c] = v
            c += 1
        for j in range(nact):
            TABLE[k, c] = cmd[ACTM[j]]
            c += 1
        for j in range(HPC.size):
            TABLE[k, c] = HPC[j]
            c += 1
        for j in range(TRUTH.size):
            TABLE[k, c] = out[TRUTH[j]]
            c += 1
        TABLE[k, c] = CS[CS_DEM]
        TABLE[k, c + 1] = CS[CS_N1C]
        TABLE[k, c + 2] = CS[CS_FND]
        TABLE[k, c + 3] = fn_signal if int(CP[C_MODE]) == 2 else math.nan
        c += 4
        for s in range(meas.size):
            TABLE[k, c] = meas[s]
            c += 1
        TABLE[k, c] = RS[0]
        TABLE[k, c + 1] = RS[1]
        c += 2
        for i in range(ne):
            m, p, ss = EI[i, EI_M], EI[i, EI_P], EI[i, ES_SCAL]
            TABLE[k, c] = ES[ss + 1]
            c += 1
            for j in range(p):
                TABLE[k, c] = ES[EI[i, ES_TUN] + j]
                c += 1
            for j in range(m):
                TABLE[k, c] = ES[EI[i, ES_INN] + j]
                c += 1
            _model_outputs(i, EI, ESN, EP, ES, FB, EN, ym)
            for j in range(m):
                TABLE[k, c] = ym[j]
                c += 1
            for j in range(m):
                TABLE[k, c] = ES[EI[i, ES_FAIL] + j]
                c += 1
        ACT[k] = int(CS[CS_ACTIVE])
        rows = k + 1
        RS[3] = rows
        if k == n:
            return OK, rows
        # the real engine over [t_k, t_k+1]
        row = KT[k, K_KEY]
        _set_flight(FB, EN, EF, 0, FCT, row)
        fb0 = _fb(FB, EN, 0)
        o = _offs(fb0)
        o_u, o_hp = o[2], o[4]
        if hrow >= 0:
            same = True
            for j in range(HPC.size):
                if HPC[j] != fb0[o_hp + j]:
                    same = False
            if not same:
                for j in range(HPC.size):
                    if not math.isfinite(HPC[j]):
                        return ERR_HEALTH, rows
                for j in range(HPC.size):
                    fb0[o_hp + j] = HPC[j]
        wf, a8, wfab = cmd[0], cmd[1], cmd[2]
        if RI[RI_ACTDYN] != 0:
            AD[6] = _follow(AD[6], wf, AD[0], AD[1], AD[2], dt)
            wf = AD[6]
            if RI[RI_HASA8] != 0 and not math.isnan(AD[7]):
                AD[7] = _follow(AD[7], a8, AD[3], AD[4], AD[5], dt)
                a8 = AD[7]
        vals = (wf, a8, wfab)
        for w in range(3):
            slot = RI[RI_ACTS + w]
            v = vals[w]
            if w == 1 and RI[RI_HASA8] == 0:
                continue
            if slot < 0:
                if v == 0.0 and w == 2:
                    continue
                info[0] = w
                info[1] = v
                info[2] = 1
                return ERR_INPUT, rows
            nonneg = RI[RI_ACTS + 3 + w] != 0
            if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not nonneg):
                info[0] = w
                info[1] = v
                info[2] = 0
                return ERR_INPUT, rows
            fb0[o_u + slot] = v
        st = _eng_step(f, 0, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL, info, its)
        if st != 0:
            info[3] = st
            return ERR_ENGINE, rows
        RS[0] = info[5]
        RS[1] = info[6]
        RS[2] = row
        for i in range(ne):
            if RD[i, 0] != 0.0:
                return OK, rows  # an EKF gain to redesign before the next sample
    return OK, rows
