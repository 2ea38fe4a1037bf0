"""The estimators' one compiled step (numba): the screening, the KTF / CTF / EKF / prior filter
updates and a plug-in's compiled law, the divergence guard. :meth:`TrackingFilter.step
<turbotrack.estimation.base.TrackingFilter.step>` calls :func:`est_step` on the estimator's own
tables, the compiled sample loop (:func:`turbotrack.simulation.loop_kernel.run_block`) on the
run's concatenated ones: the same function on the same arrays (the objects' arrays are views of
the run's).

The engines are :mod:`turbotrack.engine.stepping`'s table ``G``. An estimator's parameters,
state and scratch are slices of ``EP`` and ``ES`` at the offsets of its row in ``EI``;
``S = (EI, ESN, EP, ES)`` (:mod:`turbotrack.estimation.layout`; ESN: the m indices of its
sensors in the measurement vector, then the m output slots of its model). Nothing here
allocates: the small matrix products write into the scratch (:func:`_gemv`, no BLAS call).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..engine.stepping import (
    EN,
    FB_FLAGS,
    FBO,
    FC_ROW,
    H_NACT,
    H_NHP,
    _fb_of,
    _offs0,
    _out,
    _out_of,
)
from ..engine.stepping import eng_step as _eng_step
from ..engine.tstep_solve import as_matrix
from ..engine.stepping import set_flight as _set_flight
from .layout import (
    EI_DESIGN,
    EI_ENG_A,
    EI_ENG_B,
    EI_KIND,
    EI_LAW,
    EI_M,
    EI_MODE,
    EI_N,
    EI_NA,
    EI_NLP,
    EI_NLS,
    EI_P,
    EI_SENS,
    EP_CBAR,
    EP_CZ,
    EP_DROP,
    EP_GAM,
    EP_K,
    EP_KX,
    EP_LAW,
    EP_PHI,
    EP_SCAL,
    EP_SLAG,
    EP_SOAK,
    EP_TM,
    EP_X0,
    ERR_EST_DIVERGED,
    ERR_EST_KIND,
    ERR_EST_MODEL,
    ERR_EST_NONFINITE,
    ES_AGR,
    ES_COV,
    ES_FAIL,
    ES_FRZ,
    ES_HELD,
    ES_INN,
    ES_LAGY,
    ES_LAW,
    ES_OVER,
    ES_SCAL,
    ES_SCR,
    ES_SIG,
    ES_TUN,
    ES_X,
    ES_XI,
    ES_XIP,
    EST_PARAMS,
    EST_SCALARS,
    EVENT_GROSS,
    EVENT_PERSISTENT,
    EVENT_READMITTED,
    FAULT_EVENT,
    GROSS,
    INFO,
    KIND_CTF,
    KIND_EKF,
    KIND_KTF,
    KIND_LAW,
    KIND_LEARNED,
    KIND_PRIOR,
    OK,
    REDESIGN,
)
from .laws import call_law
from .learned_kernel import LEARN, MODE_HYBRID
from .learned_kernel import correct as _learned_correct
from ..sensors import SENSOR, lag_step

_jit = numba.njit(cache=True)
# the accessors, the small matrix product and the filters' per-sample helpers (the onboard
# models' advance and sensing, the screening's parts, the guard), inlined into their callers
# (numba's inline="always", at the IR: the same arithmetic): each call of a separately compiled
# function passes the engine and estimator tables (13 arrays, about 90 scalar arguments) and
# returns its views reference-counted; the estimators' functions were about 12 % of the CPU
# samples of P1's compiled loop (perf), of which most outside any arithmetic. The KTF's and the
# CTF's updates (one caller each, est_step) too; the other kinds' stay calls
_inl = numba.njit(cache=True, inline="always")
# int64 / bool scalars where a call passes a constant: numba compiles a function once per literal
# argument value (a literal 0 and a run-time index were two compiled copies); a variable that
# starts as a literal (jk = -1, then a sensor index) is one too: numba's type inference
# compiles the callee for the literal before it unifies the variable's definitions
# (_start_pending, _event, _pending_move were compiled twice each)
_0, _1, _NO, _YES = np.int64(0), np.int64(1), np.bool_(False), np.bool_(True)
_NONE = np.int64(-1)

# ------------------------------------------------------------------ matrix products


@_inl
def _mat(EP, off, r, c):
    """The row-major [r, c] block of EP at off (a view: :func:`~turbotrack.engine.tstep_solve.
    as_matrix`, a carray of the same memory, about 1 ns, where numba's slice and reshape took
    about 50; a filter step takes 4-5)."""
    return as_matrix(EP, off, r, c)


@_inl
def _gemv(A, x, out):
    """out = A @ x for the filters' small fixed matrices (A [r, c], out not x): a plain loop
    (measured: numba's BLAS gemv call 200 ns with the view, the loop 6-25 ns; a filter step
    makes 4-5 of them). Both loops call this one step, so they round alike."""
    r, c = A.shape
    for a in range(r):
        acc = 0.0
        for k in range(c):
            acc += A[a, k] * x[k]
        out[a] = acc


# ------------------------------------------------------------------ onboard models


@_inl
def _advance_model(G, S, i, e, vo, nv, u, FCT, row, info):
    """An onboard model's step: the inputs u, the flight condition, health = matrix @ tuners
    (ES[vo:vo+nv]; nv = 0: health unchanged), one step."""
    EI, _, EP, ES = S
    fb = _fb_of(G, e)
    o = _offs0(fb)
    o_u, o_hp = o[FBO.u], o[FBO.hp]
    for j in range(int(fb[H_NACT])):
        fb[o_u + j] = u[j]
    _set_flight(G, e, FCT, row)
    if nv > 0:
        nhp = int(fb[H_NHP])
        _gemv(_mat(EP, EI[i, EP_TM], nhp, nv), ES[vo : vo + nv], fb[o_hp : o_hp + nhp])
    st = _eng_step(G, e, info)
    if st != 0:
        info[INFO.who] = i
        info[INFO.detail] = e
        info[INFO.status] = st
        return ERR_EST_MODEL
    return OK


@_inl
def _sense(G, S, i, e, half):
    """The onboard sensor models (EP_SLAG: the nominal sensors, :func:`turbotrack.sensors.
    lag_step`, the real sensors' own lag step) advanced on the outputs of model e just stepped
    (half 0: the model at EI_ENG_A, 1: at EI_ENG_B; their states in ES_LAGY)."""
    _, ENT, _, FB, _, _, _, _, _ = G
    EI, ESN, EP, ES = S
    m = EI[i, EI_M]
    so = EI[i, EI_SENS] + m
    out = _out(FB, ENT, e)
    pl, lo, w = EI[i, EP_SLAG], EI[i, ES_LAGY] + half * m, SENSOR.width
    dt = EP[EI[i, EP_SCAL] + EST_PARAMS.dt]
    for r in range(m):
        x = out[ESN[so + r]]
        lag_step(EP[pl + r * w : pl + (r + 1) * w], ES[lo + r : lo + r + 1], out, x, dt)


@_inl
def _sensed(G, S, i, e, half, r):
    """Sensor r as the onboard sensor model of model e reads it (:func:`_sense`): its lag state,
    or the model's output itself where the sensor has no lag (or before the first step)."""
    _, ENT, _, FB, _, _, _, _, _ = G
    EI, ESN, _, ES = S
    m = EI[i, EI_M]
    v = ES[EI[i, ES_LAGY] + half * m + r]
    if math.isnan(v):
        return _out(FB, ENT, e)[ESN[EI[i, EI_SENS] + m + r]]
    return v


@_inl
def _lag_known(S, i, r):
    """Whether the onboard sensor model of sensor r has a lag (then the guard gives it no
    sensor-lag allowance: the filter compares like with like)."""
    EI, _, EP, _ = S
    return EP[EI[i, EP_SLAG] + r * SENSOR.width + SENSOR.lag_s] > 0.0


# ------------------------------------------------------------------ estimators


@_inl
def _model_outputs(G, S, i, ym):
    """The estimator's prediction of its sensors (model_outputs) into ym[0:m], through its
    onboard sensor models (:func:`_sensed`; the prior filter's with its sensor-bias
    estimates)."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    kind = EI[i, EI_KIND]
    if kind == KIND_KTF and EI[i, EI_MODE] == 1:
        ea = EI[i, EI_ENG_A]
        na = EI[i, EI_NA]
        xo = EI[i, ES_X]
        _gemv(_mat(EP, EI[i, EP_CBAR], m, na), ES[xo : xo + na], ym[:m])
        for r in range(m):
            ym[r] = _sensed(G, S, i, ea, _0, r) * (1.0 + ym[r])
    else:
        half = 1 if kind == KIND_KTF else 0
        e = EI[i, EI_ENG_B] if kind == KIND_KTF else EI[i, EI_ENG_A]
        for r in range(m):
            ym[r] = _sensed(G, S, i, e, half, r)
        if kind == KIND_PRIOR and EI[i, EI_MODE] == 1:
            bo = EI[i, ES_X] + EI[i, EI_N] + EI[i, EI_P]
            for r in range(m):
                ym[r] = ym[r] * (1.0 + ES[bo + r])


@_inl
def screen_step(S, i, y, ym, EVENTS, NEV):
    """What runs before an update against the model outputs ym: the transient allowances
    (:func:`_rates`, :func:`_measured_lag`), the screening where it is on (fault_limit > 0)."""
    _rates(S, i, ym)
    _measured_lag(S, i, y)
    if _screening_on(S, i):
        screen(S, i, y, ym, EVENTS, NEV)


@_inl
def _screening_on(S, i):
    """Whether estimator i screens its sensors (fault_limit > 0)."""
    EI, _, EP, _ = S
    return EP[EI[i, EP_SCAL] + EST_PARAMS.fault_limit] > 0.0


@_inl
def _bare(S, i, r):
    """Sensor r's bare threshold [-]: fault_sigma times its innovation std (the larger of the
    variance the screening measures and, for the prior filter, its own S_rr), never below
    fault_limit."""
    EI, _, EP, ES = S
    sc = EI[i, EP_SCAL]
    v = ES[EI[i, ES_SIG] + r]
    if EI[i, EI_KIND] == KIND_PRIOR:
        v = max(v, ES[EI[i, ES_XI] + r])
    return max(EP[sc + EST_PARAMS.fault_sigma] * math.sqrt(v), EP[sc + EST_PARAMS.fault_limit])


@_inl
def _fast(S, i, r):
    """Sensor r's bare threshold plus its sensor-lag allowance: beyond the bare one and within
    this, a reading is held out of the update (a fast transient the model cannot follow)."""
    EI, _, _, ES = S
    return _bare(S, i, r) + ES[EI[i, ES_SIG] + EI[i, EI_M] + r]


@_inl
def _threshold(S, i, r):
    """Sensor r's screening threshold [-]: the bare one plus its transient allowances (sensor
    lag and heat soak: their errors add)."""
    EI, _, _, ES = S
    o, m = EI[i, ES_SIG], EI[i, EI_M]
    return _bare(S, i, r) + ES[o + m + r] + ES[o + 3 * m + r]


@_inl
def _rates(S, i, ym):
    """The transient allowances of every sensor: the error a dynamics of time constant tau that
    the model does not know would make, |ym - lag_tau(ym)| / |ym| (a shorter one errs less,
    after a step or along a ramp), for tau = fault_lag_s (sensor lags: ES_SIG[m:2m], the lag
    at [2m:3m]) and tau = fault_soak_s (heat soak, times the sensor's soak fraction EP_SOAK: the
    part of a change the soak leaves behind; [3m:4m], the lag at [4m:5m])."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    sc, sig, soak = EI[i, EP_SCAL], EI[i, ES_SIG], EI[i, EP_SOAK]
    dt = EP[sc + EST_PARAMS.dt]
    for q in range(2):
        tau = EP[sc + (EST_PARAMS.fault_lag_s if q == 0 else EST_PARAMS.fault_soak_s)]
        o = sig + (1 + 2 * q) * m
        if not (tau > 0.0):
            continue
        a = 1.0 - math.exp(-dt / tau)
        for r in range(m):
            gain = 1.0 if q == 0 else EP[soak + r]
            lp = ES[o + m + r]
            lp = ym[r] if lp == 0.0 else lp + a * (ym[r] - lp)
            ES[o + m + r] = lp
            ES[o + r] = gain * abs(ym[r] - lp) / abs(ym[r])


#: the smoothing [s] of the measured rate behind the divergence guard's lag allowance
#: (:func:`_measured_lag`)
GUARD_RATE_S = 0.1


@_inl
def _measured_lag(S, i, y):
    """The divergence guard's sensor-lag allowance from the measurements (ES_SIG[5m:6m]; the
    smoothed readings at [6m:7m]): a first-order lag tau the model lacks errs by exactly
    tau |dy/dt| / |y| (y = lag(x): x - y = tau dy/dt), with tau = fault_lag_s and the rate
    smoothed over GUARD_RATE_S. An unstable filter swings its model's outputs, not the
    engine's readings: this bound stays at the readings' own rate where the model-based one
    (:func:`_rates`) grows with the filter's swings."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    sc, sig = EI[i, EP_SCAL], EI[i, ES_SIG]
    tau = EP[sc + EST_PARAMS.fault_lag_s]
    a = 1.0 - math.exp(-EP[sc + EST_PARAMS.dt] / GUARD_RATE_S)
    for r in range(m):
        lp = ES[sig + 6 * m + r]
        lp = y[r] if lp == 0.0 else lp + a * (y[r] - lp)
        ES[sig + 6 * m + r] = lp
        ES[sig + 5 * m + r] = tau * abs(y[r] - lp) / (GUARD_RATE_S * abs(lp)) if lp != 0.0 else 0.0


#: an engine move: a sample in which the readings of at least two sensors jumped against a
#: steady model (each by more than JUMP_SIGMA stds of its own sample-to-sample change plus
#: JUMP_FLOOR, the model's output moving by less than half of that). A sensor fault moves one
#: reading; an abrupt change of the engine (a health step) moves several at once, the fast
#: pressures first, and the filter takes seconds to follow it. For SHARE_S after an engine
#: move a sensor alone beyond its threshold is the filter catching up with the engine, not a
#: fault: it is not counted towards a declaration and stays in the update (a gross deviation,
#: beyond the divergence limit, is still declared at once), and the variances learn from every
#: reading, as before arming (the filter's misfit after the move is a new one: a four-tuner
#: CTF's on a health change it cannot represent stays beyond the old threshold; gated, the CTF
#: declared it when the window ended on 4 of 100 dev engines in the descent). Measured on 100 dev engines
#: (fleet holds, production sensors, KTF / CTF / EKF): every false alarm in the steady holds
#: came after the 3 s health step, the excursions starting 0.06-1.8 s after it (the CTF's
#: latest), the step's first sample moving P3 by 0.3-0.4 % and T3 / T25 / P13 by 0.05-0.2 %
#: on the noise-free engines (their thresholds at the 0.5 % floor)
SHARE_S = 2.0
#: an engine move's jump, in stds of a sensor's sample-to-sample change of its deviation d
JUMP_SIGMA = 4.0
#: an engine move's jump [-]: at least this change of d in one sample (a noise-free engine's
#: own d moves 0.01-0.02 % a sample at steady conditions, after the step too); no model output
#: may move by more than this in that sample either (in a throttle ramp the model moves every
#: sample)
JUMP_FLOOR = 0.0005
#: an engine move is looked for at steady conditions only: every sensor's sensor-lag allowance
#: (:func:`_rates`, the model output's change against its lag of fault_lag_s) below this [-]
#: (measured at the fleet holds' health step: 0.03-0.84 %, the CTF still converging in the
#: descent; in the paper's P5 PLA ramps 1-19 %, where a move was found without this guard and
#: the filters' results moved; after the faults suite's stuck-sensor pull-back, too)
MOVE_STEADY = 0.02


#: an engine move seen in one reading: after a health step with the paper's four sensors (N1,
#: N2, P3, T5) only P3 jumps within a sample (0.38 % on dev's noise-free engines at 8 km); the
#: thermocouple's lag and the spools' inertia hold T5 and N1 to 0.02 % and 0.005 % a sample, so
#: the two-sensor rule never fires and the filters (P3 held out as the one sensor beyond its
#: threshold) declared P3 failed 0.06-0.2 s after the step. One reading jumping against a steady
#: model is therefore a pending move for CONFIRM_S: that sensor is held out of the update but
#: not declared; the move is confirmed (the SHARE_S window opens) once another sensor's
#: deviation d has moved from its value before the jump, in two consecutive samples while the
#: model stays steady (MOVE_STEADY, JUMP_FLOOR: what moves the model moves the readings too; a
#: model moving drops the pending move), by more than JUMP_SIGMA stds of its sample-to-sample
#: change plus RESPONSE_FLOOR plus RESPONSE_MODEL times its model output's own change since the
#: jump plus its change in the sample (the engine's response the model does not have: a
#: sensor fault held out of the update moves no other deviation); else the sensor's count goes
#: on (a fault that starts with a jump is declared CONFIRM_S after it, not after
#: fault_persist_s). Measured on dev (noise-free engines, 8 km, KTF-opt): T5's d +0.041 % and
#: N1's -0.009 % two samples after the step, +0.061 % and -0.014 % after three. 100 dev
#: engines, fleet holds, paper sensors: runs with a false alarm over KTF, CTF, KTF-opt,
#: CTF-opt, EKF and OpenModel 59 -> 5 (KTF-opt 3 at 11 km, where T5 responds at 0.013 % a
#: sample; with 0.2 s and RESPONSE_MODEL 0.5 those were confirmed, but the faults suite's T5
#: bias was missed in 8 more of its 240 runs, 20 dev engines, 6 filters, 2 conditions, instead
#: of 2 more)
CONFIRM_S = 0.1
#: a pending move's response [-]: another sensor's change of d since the jump, beyond its noise
#: (JUMP_SIGMA stds of its sample-to-sample change), by at least this
RESPONSE_FLOOR = 0.0002
#: a pending move's response: plus this fraction of the sensor's model-output change since the
#: jump and its whole change in the sample [-/-]. Where the engine's control answers the fault
#: (a T5 bias of +3 % at sea level meets the T5 limiter: the fuel is cut), readings and model
#: move together; the model's prediction of a sample takes the input of the sample before, so
#: d moves by up to the model's change in a sample plus its transient error. Measured on dev
#: engine 0 (faults suite, CTF, as screened): P3's d moved 0.055 % and 0.086 % two and three
#: samples after the bias while its model output moved 0.023 % and 0.070 % (0.020 % and
#: 0.047 % in the sample); with the readings' change against RESPONSE_FLOOR alone the move
#: was confirmed and the CTF missed that bias on 7 more of 20 dev engines
RESPONSE_MODEL = 1.0


@_inl
def _moves(S, i, y, ym):
    """Whether the engine moved this sample (:data:`SHARE_S`): at steady conditions
    (:data:`MOVE_STEADY`, no model output moving by JUMP_FLOOR, in this sample and the next),
    the readings of at least two sensors (not failed) jumped against the model, or one did and
    another sensor's deviation responded within :data:`CONFIRM_S` (a pending move). Keeps each sensor's
    reading and model output (ES_SIG[7m:8m], [8m:9m]) for the next sample and the variance of
    its sample-to-sample change of d (at [9m:10m]; an exponential average, time constant
    fault_window_s, of that change squared, clipped at JUMP_SIGMA stds or JUMP_FLOOR: a jump
    does not widen it); the end of the window after the last move at [10m], a jump awaiting
    the next sample's steady model at [10m + 1], a pending move's sensor + 1 (0: none) at
    [10m + 2], its jump's time at [10m + 3], whether a deviation responded last sample at
    [10m + 4], each sensor's 1 + d before the jump at [10m + 5:11m + 5] and its model output
    then at [11m + 5:12m + 5]."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    sc, sig = EI[i, EP_SCAL], EI[i, ES_SIG]
    yp, mp, pk = sig + 7 * m, sig + 8 * m, sig + 10 * m + 2
    dt = EP[sc + EST_PARAMS.dt]
    t_read = ES[EI[i, ES_SCAL] + EST_SCALARS.t] + dt
    a = min(1.0, dt / EP[sc + EST_PARAMS.fault_window_s])
    steady = _move_steady(S, i, ym)
    # a jump seen last sample is a move if the model stays steady this one too (in a throttle
    # step's first sample the readings move before the model, which catches up in the next)
    cand = sig + 10 * m + 1
    moved = ES[cand] != 0.0 and steady
    ES[cand] = 0.0
    if ES[pk] != 0.0:  # a pending move: has another reading responded?
        moved = _pending_move(S, i, y, ym, steady, moved, t_read)
    jumps, jk = _jumps(S, i, y, ym, steady, a)
    if steady and jumps == 1 and ES[pk] == 0.0 and not moved:  # one reading: a pending move
        _start_pending(S, i, jk, t_read)
    for r in range(m):
        ES[yp + r] = y[r]
        ES[mp + r] = ym[r]
    if steady and jumps >= 2:
        ES[cand] = 1.0
    return moved


@_inl
def _move_steady(S, i, ym):
    """Steady conditions for an engine move: every sensor-lag allowance below
    :data:`MOVE_STEADY` and no model output moved by :data:`JUMP_FLOOR` since the last sample."""
    EI, _, _, ES = S
    m = EI[i, EI_M]
    sig = EI[i, ES_SIG]
    mp = sig + 8 * m
    steady = _YES
    for r in range(m):
        if ES[sig + m + r] > MOVE_STEADY:
            steady = _NO
        if ES[mp + r] != 0.0 and abs(ym[r] / ES[mp + r] - 1.0) > JUMP_FLOOR:
            steady = _NO
    return steady


@_jit
def _responded(S, i, y, ym, k):
    """Whether a sensor other than the pending move's k has moved its deviation from its value
    before the jump by more than its noise, RESPONSE_FLOOR and the model's own changes
    (:data:`RESPONSE_MODEL`)."""
    EI, _, _, ES = S
    m = EI[i, EI_M]
    sig, fail = EI[i, ES_SIG], EI[i, ES_FAIL]
    mp, vn, yr = sig + 8 * m, sig + 9 * m, sig + 10 * m + 5
    mr = yr + m
    resp = False
    for r in range(m):
        if r != k and ES[fail + r] == 0.0 and ES[yr + r] != 0.0 and ym[r] != 0.0:
            dm = abs(ym[r] / ES[mr + r] - 1.0)  # the model's change since the jump
            ds = abs(ym[r] / ES[mp + r] - 1.0)  # and in this sample
            lim = JUMP_SIGMA * math.sqrt(ES[vn + r]) + RESPONSE_FLOOR + RESPONSE_MODEL * dm + ds
            if abs(y[r] / ym[r] / ES[yr + r] - 1.0) > lim:
                resp = True
    return resp


@_jit
def _pending_move(S, i, y, ym, steady, moved, t_read):
    """A pending move's sample (:data:`CONFIRM_S`): confirmed (returns True) once another
    reading has responded in two consecutive samples at steady conditions; dropped when
    confirmed, when the model moves, or after CONFIRM_S. Returns ``moved``."""
    EI, _, _, ES = S
    m = EI[i, EI_M]
    sig = EI[i, ES_SIG]
    pk, pt, pr = sig + 10 * m + 2, sig + 10 * m + 3, sig + 10 * m + 4
    resp = _responded(S, i, y, ym, int(ES[pk]) - 1)
    if resp and ES[pr] != 0.0 and steady:
        moved = True
    ES[pr] = 1.0 if resp else 0.0
    # the model must stay steady until the move is confirmed (what moves the model, the
    # control answering the fault or a throttle step, moves the readings too)
    if moved or not steady or t_read >= ES[pt] + CONFIRM_S - 1e-9:
        ES[pk] = 0.0
        ES[pr] = 0.0
    return moved


@_inl
def _jumps(S, i, y, ym, steady, a):
    """(how many readings jumped against a steady model this sample, the last of them); the
    variances of the sample-to-sample change of d learn (weight ``a``, the jump clipped), not
    while a move is pending (its response does not widen the noise it is judged by)."""
    EI, _, _, ES = S
    m = EI[i, EI_M]
    sig, fail = EI[i, ES_SIG], EI[i, ES_FAIL]
    yp, mp, vn = sig + 7 * m, sig + 8 * m, sig + 9 * m
    jumps = 0
    jk = _NONE
    learn = ES[sig + 10 * m + 2] == 0.0
    for r in range(m):
        if ES[mp + r] != 0.0 and ym[r] != 0.0 and ES[fail + r] == 0.0:
            dd = y[r] / ym[r] - ES[yp + r] / ES[mp + r]
            dm = abs(ym[r] / ES[mp + r] - 1.0)
            lim = JUMP_SIGMA * math.sqrt(ES[vn + r]) + JUMP_FLOOR
            if steady and abs(dd) > lim and dm <= 0.5 * abs(dd):
                jumps += 1
                jk = r
            q = min(dd * dd, max(JUMP_SIGMA * JUMP_SIGMA * ES[vn + r], JUMP_FLOOR * JUMP_FLOOR))
            if learn:
                ES[vn + r] += a * (q - ES[vn + r])
    return jumps, jk


@_jit
def _start_pending(S, i, jk, t_read):
    """Sensor jk's jump becomes a pending move: its time, and every sensor's 1 + d and model
    output before the jump, kept."""
    EI, _, _, ES = S
    m = EI[i, EI_M]
    sig = EI[i, ES_SIG]
    yp, mp, pk = sig + 7 * m, sig + 8 * m, sig + 10 * m + 2
    yr = sig + 10 * m + 5
    ES[pk] = jk + 1.0
    ES[pk + 1] = t_read
    ES[pk + 2] = 0.0
    for r in range(m):
        ES[yr + r] = ES[yp + r] / ES[mp + r] if ES[mp + r] != 0.0 else 0.0  # 1 + d before
        ES[yr + m + r] = ES[mp + r]


@_inl
def _pending(S, i, k):
    """Whether sensor k's jump is a pending engine move (:data:`CONFIRM_S`): not declared."""
    EI, _, _, ES = S
    return ES[EI[i, ES_SIG] + 10 * EI[i, EI_M] + 2] == k + 1.0


@_jit
def _event(S, i, k, dev, kind, EVENTS, NEV):
    """A screening event (layout FAULT_EVENT) into EVENTS[NEV] (counted beyond its rows),
    stamped with the time of the reading it judged: the estimator's clock EST_SCALARS.t is the
    start of the step (guard advances it after the update), the reading is taken dt later."""
    EI, _, EP, ES = S
    n = int(NEV[0])
    if n < EVENTS.shape[0]:
        V = FAULT_EVENT
        EVENTS[n, V.estimator] = i
        EVENTS[n, V.time] = ES[EI[i, ES_SCAL] + EST_SCALARS.t] + EP[EI[i, EP_SCAL] + EST_PARAMS.dt]
        EVENTS[n, V.sensor] = k
        EVENTS[n, V.deviation] = dev
        EVENTS[n, V.gross] = kind
    NEV[0] += 1


#: once armed, the innovation variances learn only from the samples within this fraction of
#: their bare threshold (fault_sigma / 2 = 2.5 stds by default) plus the sensor-lag allowance
#: where both the model's outputs and the readings move (the smaller of :func:`_rates`' and
#: :func:`_measured_lag`'s, as the divergence guard: a throttle transient, not the filter's
#: own convergence after the start-up), at most the whole bare threshold. At 1 (the bare threshold
#: itself, also at steady conditions) a slow sensor drift widened its own threshold as fast
#: as it grew (its d^2 fed the variance while it stayed within 5 stds, and 5 stds of its own
#: history grow with it): the fleet's P3 drift was missed by every filter
LEARN_GATE = 0.5


@_inl
def _learn(S, i, y, ym, tau, skip_over):
    """The measured innovation variances: an exponential average (time constant tau [s]) of
    d^2, d = y / ym - 1, over the sensors not failed (nor, ``skip_over``, beyond
    :data:`LEARN_GATE` of their bare threshold plus their sensor-lag allowance, at most the
    bare threshold, this sample: a fault or a slow drift does not widen it)."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    sig, fail = EI[i, ES_SIG], EI[i, ES_FAIL]
    a = min(1.0, EP[EI[i, EP_SCAL] + EST_PARAMS.dt] / tau)
    for r in range(m):
        if ES[fail + r] != 0.0:
            continue
        d = y[r] / ym[r] - 1.0
        if skip_over:  # the gate: LEARN_GATE of the bare threshold, all of it in a transient
            lag = min(ES[sig + m + r], ES[sig + 5 * m + r])
            b = _bare(S, i, r)
            if abs(d) > min(b, LEARN_GATE * b + lag):
                continue
        ES[sig + r] += a * (d * d - ES[sig + r])


#: before arming, the innovation variances average d^2 over this fraction of fault_window_s
#: (their time constant): the variance the screening arms with is that of the last part of
#: the settled window (the part before it weighs e^-4 = 2 %). With fault_window_s itself (37 %
#: from before the window) the filter's own convergence from the healthy model (|d| of 1-3 %
#: in the first second on a fleet engine) stayed in the thresholds long after arming (the
#: slow learning after it, ten times fault_window_s): on a noise-free fleet engine the KTF's
#: P3 threshold was 4.3 % at 2 s with |d| 0.13 %, the CTF's 0.76 % with |d| 0.01 %
ARM_LEARN_FRAC = 0.25


@_jit
def _arm(S, i, y, ym):
    """Before arming: learn the innovation variances (time constant ARM_LEARN_FRAC times
    fault_window_s); arm once
    t >= fault_arm_s and every |d| has stayed within fault_sigma * fault_limit (the filter has
    converged onto the engine; plus the transient allowance) for fault_window_s without a
    break; the heat-soak allowance then starts from the converged outputs. Returns whether armed."""
    EI, _, EP, ES = S
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    P, Z = EST_PARAMS, EST_SCALARS
    win = EP[sc + P.fault_window_s]
    _learn(S, i, y, ym, ARM_LEARN_FRAC * win, _NO)
    lim = EP[sc + P.fault_sigma] * EP[sc + P.fault_limit]
    m = EI[i, EI_M]
    inside = True
    for r in range(m):
        if not (abs(y[r] / ym[r] - 1.0) <= lim + ES[EI[i, ES_SIG] + m + r]):
            inside = False
    ES[ss + Z.settled_s] = ES[ss + Z.settled_s] + EP[sc + P.dt] if inside else 0.0
    if ES[ss + Z.t] >= EP[sc + P.fault_arm_s] - 1e-12 and ES[ss + Z.settled_s] >= win - 1e-12:
        ES[ss + Z.armed] = 1.0
        o = EI[i, ES_SIG]
        for r in range(m):  # the heat-soak lag starts at the converged outputs
            ES[o + 3 * m + r] = 0.0
            ES[o + 4 * m + r] = ym[r]
    return ES[ss + Z.armed] != 0.0


@_jit
def _readmit(S, i, y, ym, EVENTS, NEV):
    """A failed sensor within its threshold for fault_readmit_s without a break is re-admitted
    (its held tuner freed, an EVENT_READMITTED event); fault_readmit_s 0: never."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    fail, agr, frz, drop = EI[i, ES_FAIL], EI[i, ES_AGR], EI[i, ES_FRZ], EI[i, EP_DROP]
    tr = EP[sc + EST_PARAMS.fault_readmit_s]
    anyf = False
    for r in range(m):
        if ES[fail + r] == 0.0:
            continue
        d = y[r] / ym[r] - 1.0
        if tr > 0.0 and abs(d) <= _threshold(S, i, r):
            ES[agr + r] += EP[sc + EST_PARAMS.dt]
        else:
            ES[agr + r] = 0.0
        if tr > 0.0 and ES[agr + r] >= tr - 1e-12:
            ES[fail + r] = 0.0
            ES[agr + r] = 0.0
            j = int(EP[drop + r])
            if j >= 0:
                ES[frz + j] = math.nan
            _event(S, i, r, d, EVENT_READMITTED, EVENTS, NEV)
        else:
            anyf = True
    ES[ss + EST_SCALARS.any_failed] = 1.0 if anyf else 0.0


@_jit
def screen(S, i, y, ym, EVENTS, NEV):
    """Sensor-fault screening before the update (TrackingFilter's docstring), against the model
    outputs ym: d = y / ym - 1 per sensor, normalized by its threshold (:func:`_threshold`:
    fault_sigma innovation stds, at least fault_limit, plus the transient allowance of
    :func:`_rates`). Armed only once the filter has
    converged (:func:`_arm`). Exactly one sensor beyond its threshold while every other is
    within half of its own is held out of this update, declared failed after fault_persist_s
    (or at once beyond diverge_limit plus its allowances), the event in EVENTS[NEV]; a declared fault holds the
    tuner that sensor observed best (EP_DROP: the one least observable without it) at its
    value; a failed sensor that agrees again is re-admitted (:func:`_readmit`). Once armed the
    variances keep learning, slowly (ten times fault_window_s), from the samples within their
    thresholds. A reading beyond its bare threshold but within its transient allowance is held
    out of the update without counting."""
    EI, _, EP, ES = S
    m = EI[i, EI_M]
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    P, Z = EST_PARAMS, EST_SCALARS
    fail, held, over = EI[i, ES_FAIL], EI[i, ES_HELD], EI[i, ES_OVER]
    t_read = ES[ss + Z.t] + EP[sc + P.dt]  # the reading's time (as the events')
    share = EI[i, ES_SIG] + 10 * m  # the end of the window after the last engine move
    if _moves(S, i, y, ym):
        ES[share] = t_read + SHARE_S
    if ES[ss + Z.armed] == 0.0 and not _arm(S, i, y, ym):
        return
    if ES[ss + Z.any_failed] != 0.0:
        _readmit(S, i, y, ym, EVENTS, NEV)
    # a reading beyond its bare threshold but within its sensor-lag allowance: held out of this
    # update (the model cannot follow that transient), not counted towards a fault
    ES[held : held + m] = 0.0
    ES[ss + Z.any_held] = 0.0
    for r in range(m):
        if ES[fail + r] == 0.0:
            d = abs(y[r] / ym[r] - 1.0)
            if d > _bare(S, i, r) and d <= _fast(S, i, r):
                ES[held + r] = 1.0
                ES[ss + Z.any_held] = 1.0
    moved = t_read < ES[share]  # within SHARE_S of an engine move: every reading teaches
    _learn(S, i, y, ym, 10.0 * EP[sc + P.fault_window_s], not moved)
    if ES[ss + Z.any_failed] == 0.0 and _usual(S, i, y, ym, m):
        if ES[ss + Z.any_over] != 0.0:  # the usual sample: no count
            ES[over : over + m] = 0.0
            ES[ss + Z.any_over] = 0.0
        return
    k = _one_off(S, i, y, ym, m)
    if k < 0:
        ES[over : over + m] = 0.0
        return
    div = EP[sc + P.diverge_limit] + _threshold(S, i, k) - _bare(S, i, k)  # + the allowances
    dk = abs(y[k] / ym[k] - 1.0)
    if dk <= div and moved:  # the filter following an engine move: no count
        ES[over : over + m] = 0.0
        ES[ss + Z.any_over] = 0.0
        return
    for r in range(m):
        if r != k:
            ES[over + r] = 0.0
    ES[over + k] += EP[sc + P.dt]
    ES[ss + Z.any_over] = 1.0
    persisted = ES[over + k] >= EP[sc + P.fault_persist_s] - 1e-12 and not _pending(S, i, k)
    if dk > div or persisted:
        ES[fail + k] = 1.0
        ES[EI[i, ES_AGR] + k] = 0.0
        ES[ss + Z.any_failed] = 1.0
        j = int(EP[EI[i, EP_DROP] + k])
        if j >= 0 and not math.isfinite(ES[EI[i, ES_FRZ] + j]):
            ES[EI[i, ES_FRZ] + j] = ES[EI[i, ES_TUN] + j]
        kind = EVENT_GROSS if dk > div else EVENT_PERSISTENT
        _event(S, i, k, y[k] / ym[k] - 1.0, kind, EVENTS, NEV)
    else:
        ES[held + k] = 1.0
        ES[ss + Z.any_held] = 1.0


@_inl
def _usual(S, i, y, ym, m):
    """No sensor beyond its threshold (relative to the model output)."""
    for r in range(m):
        if not (abs(y[r] - ym[r]) <= _threshold(S, i, r) * abs(ym[r])):
            return False
    return True


@_inl
def _one_off(S, i, y, ym, m):
    """The one sensor (not failed) beyond its threshold while every other is within half of
    its own; else -1."""
    EI, _, _, ES = S
    fail = EI[i, ES_FAIL]
    nover = 0
    k = _NONE
    for r in range(m):
        z = 0.0 if ES[fail + r] != 0.0 else abs(y[r] / ym[r] - 1.0) / _threshold(S, i, r)
        if z > 1.0:
            nover += 1
            if k < 0:
                k = r
    if nover != 1:
        return _NONE
    for r in range(m):
        z = 0.0 if ES[fail + r] != 0.0 else abs(y[r] / ym[r] - 1.0) / _threshold(S, i, r)
        if not (z > 1.0) and not (z < 0.5):
            return _NONE
    return k


@_inl
def _hold(S, i, xo):
    """The tuners a declared fault holds (ES_FRZ finite) back at their values, in the tuner
    block of the kind's state at ES[xo:xo+p]."""
    EI, _, _, ES = S
    if ES[EI[i, ES_SCAL] + EST_SCALARS.any_failed] == 0.0:
        return
    frz = EI[i, ES_FRZ]
    for j in range(EI[i, EI_P]):
        v = ES[frz + j]
        if math.isfinite(v):
            ES[xo + j] = v


@_inl
def _scratch(S, i):
    """The scratch of estimator i: [mask (m), residual (m), tt, g1, g2 (w each)], w = max(na, n,
    p, m); the mask (1: a sensor not to use, failed or held this sample) filled. Returns the
    offsets (rr, tt, g1, g2) and whether any sensor is masked."""
    EI, _, _, ES = S
    m, p, na, n = EI[i, EI_M], EI[i, EI_P], EI[i, EI_NA], EI[i, EI_N]
    scr, fail, held = EI[i, ES_SCR], EI[i, ES_FAIL], EI[i, ES_HELD]
    use_held = ES[EI[i, ES_SCAL] + EST_SCALARS.any_held] != 0.0
    anyf = False
    for r in range(m):
        off = ES[fail + r] != 0.0 or (use_held and ES[held + r] != 0.0)
        ES[scr + r] = 1.0 if off else 0.0
        anyf = anyf or off
    w = max(max(na, n), max(p, m))
    rr = scr + m
    return rr, rr + m, rr + m + w, rr + m + 2 * w, anyf


@_inl
def _update_ktf(G, S, i, y, u, FCT, row, info):
    """The KTF: the nominal model's residual r = (y - y_nom) / y_nom (a masked sensor replaced
    by the prediction Cbar xhat), the innovation r - Cbar xhat, the state update (continuous
    design: xhat = Phi xhat + Gamma r; discrete: xhat = Phi_p (xhat + K innovation)), the tuners
    and the thrust (indirect: the onboard model at the tuners; direct: F_nom (1 + Cz xhat))."""
    _, ENT, _, FB, _, _, _, _, _ = G
    EI, ESN, EP, ES = S
    m, p, na, n = EI[i, EI_M], EI[i, EI_P], EI[i, EI_NA], EI[i, EI_N]
    ss, xo, inn, tun, scr = EI[i, ES_SCAL], EI[i, ES_X], EI[i, ES_INN], EI[i, ES_TUN], EI[i, ES_SCR]
    rr, tt, g1, g2, anyf = _scratch(S, i)
    ea = EI[i, EI_ENG_A]
    st = _advance_model(G, S, i, ea, _0, _0, u, FCT, row, info)
    if st != OK:
        return st
    _sense(G, S, i, ea, _0)
    out = _out(FB, ENT, ea)
    for r in range(m):
        yn = _sensed(G, S, i, ea, _0, r)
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
    _hold(S, i, xo + n)
    for j in range(p):
        ES[tun + j] = ES[xo + n + j]
    if EI[i, EI_MODE] == 0:
        eb = EI[i, EI_ENG_B]
        st = _advance_model(G, S, i, eb, tun, p, u, FCT, row, info)
        if st != OK:
            return st
        _sense(G, S, i, eb, _1)
        ES[ss + EST_SCALARS.thrust] = _out(FB, ENT, eb)[ENT[eb, EN.fn]]
    else:
        _gemv(_mat(EP, EI[i, EP_CZ], _1, na), xhat, ES[g1 : g1 + 1])
        ES[ss + EST_SCALARS.thrust] = out[ENT[ea, EN.fn]] * (1.0 + ES[g1])
    return OK


@_inl
def _track(G, S, i, vo, y, u, FCT, row, info):
    """A tracker on one onboard model (CTF, EKF, a compiled law): the model advanced with the
    health of the tuners at ES[vo:vo+p], the tracking error e = (y - y_m) / y_m (0 for a masked
    sensor) into the innovation, the thrust the model's."""
    _, ENT, _, FB, _, _, _, _, _ = G
    EI, ESN, EP, ES = S
    m, p = EI[i, EI_M], EI[i, EI_P]
    inn, scr = EI[i, ES_INN], EI[i, ES_SCR]
    _scratch(S, i)
    ea = EI[i, EI_ENG_A]
    st = _advance_model(G, S, i, ea, vo, p, u, FCT, row, info)
    if st != OK:
        return st
    _sense(G, S, i, ea, _0)
    out = _out(FB, ENT, ea)
    for r in range(m):
        ymr = _sensed(G, S, i, ea, _0, r)
        v = (y[r] - ymr) / ymr
        if ES[scr + r] != 0.0:
            v = 0.0  # a failed sensor no longer drives the tuners
        ES[inn + r] = v
    ES[EI[i, ES_SCAL] + EST_SCALARS.thrust] = out[ENT[ea, EN.fn]]
    return OK


@_inl
def _update_ctf(G, S, i, y, u, FCT, row, info):
    """The CTF: eta = clip(eta + dt Ke e + Kx (xi - xi_prev)); xi the design model's state
    (internal: xi = Phi xi + Gam eta) or the onboard model's speed deviation (model)."""
    EI, _, EP, ES = S
    m, p, n = EI[i, EI_M], EI[i, EI_P], EI[i, EI_N]
    xo, inn, tun = EI[i, ES_X], EI[i, ES_INN], EI[i, ES_TUN]
    st = _track(G, S, i, xo, y, u, FCT, row, info)
    if st != OK:
        return st
    rr, tt, g1, g2, anyf = _scratch(S, i)
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    dt, lo, hi = EP[sc + EST_PARAMS.dt], EP[sc + EST_PARAMS.lo], EP[sc + EST_PARAMS.hi]
    xi, xip = EI[i, ES_XI], EI[i, ES_XIP]
    if EI[i, EI_MODE] == 1:  # the onboard model's own speed deviation
        fb = _fb_of(G, EI[i, EI_ENG_A])
        o_n = _offs0(fb)[FBO.N]
        x0 = EI[i, EP_X0]
        for j in range(n):
            ES[xi + j] = fb[o_n + j] / EP[x0 + j] - 1.0
    if ES[ss + EST_SCALARS.xi_set] == 0.0:
        for j in range(n):
            ES[xip + j] = ES[xi + j]
        ES[ss + EST_SCALARS.xi_set] = 1.0
    for j in range(n):
        ES[tt + j] = ES[xi + j] - ES[xip + j]
    _gemv(_mat(EP, EI[i, EP_K], p, m), ES[inn : inn + m], ES[g1 : g1 + p])
    _gemv(_mat(EP, EI[i, EP_KX], p, n), ES[tt : tt + n], ES[g2 : g2 + p])
    for a in range(p):
        v = ES[xo + a] + dt * ES[g1 + a] + ES[g2 + a]
        ES[xo + a] = min(max(v, lo), hi)
    _hold(S, i, xo)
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


#: the EKF's (and the prior EKF's) speed correction (a fraction of each speed) above which its
#: model solves at the corrected speeds before its next step; a smaller one is left to the
#: step, whose predictor takes the speeds' change from the last evaluation as it takes the
#: integration's (the linearly implicit step then needs no solve: the EKF on P1 2.97 -> 1.0
#: evaluations a step, P5 4.97 -> 3.56)
EKF_SOLVE_DN = 5e-3


@_jit
def _correct_speeds(G, EI, i, ES, g, n):
    """The onboard model's speeds N (1 + dN), dN = ES[g : g + n]; a correction above
    EKF_SOLVE_DN is solved at the corrected speeds first, as a set speed is (the N setter
    clears ``converged``), a smaller one is left to the step's predictor."""
    fb = _fb_of(G, EI[i, EI_ENG_A])
    o = _offs0(fb)
    big = False
    for j in range(n):
        fb[o[FBO.N] + j] = fb[o[FBO.N] + j] * (1.0 + ES[g + j])
        big = big or abs(ES[g + j]) > EKF_SOLVE_DN
    if big:
        fb[o[FBO.flags] + FB_FLAGS.converged] = 0.0


@_jit
def _update_ekf(G, S, i, y, u, FCT, row, info, RD):
    """The EKF with its stored gain L: the correction [dN (shafts), d_eta (p)] = L e of the
    onboard model's speeds (a correction above EKF_SOLVE_DN solved at the corrected speeds
    first) and the tuners (clipped); a gain redesign asked every relin_s (a trim
    and a linearization: Python does it, with the inputs and flight condition of this update;
    the gain is first used at the next update)."""
    EI, _, EP, ES = S
    m, p, na, n = EI[i, EI_M], EI[i, EI_P], EI[i, EI_NA], EI[i, EI_N]
    xo, inn, tun = EI[i, ES_X], EI[i, ES_INN], EI[i, ES_TUN]
    st = _track(G, S, i, xo + n, y, u, FCT, row, info)
    if st != OK:
        return st
    rr, tt, g1, g2, anyf = _scratch(S, i)
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    P, Z = EST_PARAMS, EST_SCALARS
    lo, hi = EP[sc + P.lo], EP[sc + P.hi]
    _gemv(_mat(EP, EI[i, EP_K], na, m), ES[inn : inn + m], ES[g1 : g1 + na])
    _correct_speeds(G, EI, i, ES, g1, n)
    for j in range(p):
        ES[xo + n + j] = min(max(ES[xo + n + j] + ES[g1 + n + j], lo), hi)
    _hold(S, i, xo + n)
    for j in range(p):
        ES[tun + j] = ES[xo + n + j]
    ES[ss + Z.since] += EP[sc + P.dt]
    relin = EP[sc + P.relin_s]
    if relin > 0.0 and ES[ss + Z.since] >= relin - 1e-9:
        ES[ss + Z.since] = 0.0
        RD[i, REDESIGN.asked] = 1.0
        RD[i, REDESIGN.flight_row] = row
        for j in range(u.size):
            RD[i, REDESIGN.u + j] = u[j]
    return OK


@_jit
def kalman_predict(Phi, Qd, P, T):
    """The covariance prediction P = Phi P Phi' + Qd in place (T: an [nz, nz] scratch; the upper
    triangle computed, mirrored: P stays symmetric)."""
    nz = P.shape[0]
    for a in range(nz):
        for c in range(nz):
            acc = 0.0
            for k in range(nz):
                acc += Phi[a, k] * P[k, c]
            T[a, c] = acc
    for a in range(nz):
        for c in range(a, nz):
            acc = Qd[a, c]
            for k in range(nz):
                acc += T[a, k] * Phi[c, k]
            P[a, c] = acc
            P[c, a] = acc


@_jit
def kalman_update(H, Rd, mask, nu, P, dz, ph, svar):
    """The measurement update with a diagonal R (Rd [m]), one sensor at a time: for every
    sensor r not masked (mask[r] == 0), S_r = H_r P H_r' + R_r, K = P H_r' / S_r, dz += K (nu_r -
    H_r dz), P -= K S_r K' (the sequential form of the batch update, exact for a diagonal R).
    dz [nz] is set to the correction, ph [nz] is scratch, svar [m] receives every sensor's
    prior S_rr (before any of this sample's updates)."""
    m, nz = H.shape
    for r in range(m):
        acc = Rd[r]
        for a in range(nz):
            h = H[r, a]
            if h != 0.0:
                for c in range(nz):
                    acc += h * P[a, c] * H[r, c]
        svar[r] = acc
    for a in range(nz):
        dz[a] = 0.0
    for r in range(m):
        if mask[r] != 0.0:
            continue
        s_r = Rd[r]
        res = nu[r]
        for a in range(nz):
            acc = 0.0
            for c in range(nz):
                acc += P[a, c] * H[r, c]
            ph[a] = acc
            s_r += H[r, a] * acc
            res -= H[r, a] * dz[a]
        if not (s_r > 0.0):
            continue
        for a in range(nz):
            dz[a] += ph[a] * res / s_r
        for a in range(nz):
            ka = ph[a] / s_r
            for c in range(nz):
                P[a, c] -= ka * ph[c]


#: the prior filter's per-sensor blocks: ES_XI [PRIOR_XI * m] = S_rr (its prior innovation
#: variances, read by the screening), the measured noise variance, the last two innovations,
#: how many innovations the variance has seen, the R of this sample; EP_GAM = [R0 (m), then
#: PRIOR_GAM scalars (noise_adapt_s, wear_follows_noise), the model-form regimes: count,
#: fallback std, then per regime PRIOR_REGIME values: (attribute, lo, hi) x 2 and its std]
#: (prior_ekf.py packs them)
PRIOR_XI = 6
PRIOR_GAM = 2
PRIOR_REGIME = 7
#: a regime attribute read from the flight condition (else an output slot of the model)
PRIOR_ATTR_ALT, PRIOR_ATTR_MACH = -1.0, -2.0
#: an innovation's second difference beyond this many of its std counts this much
PRIOR_NOISE_CLIP = 4.0


@_jit
def _prior_noise(EP, ES, gam, xi, inn, scr, m, dt):
    """The R of this sample (at ES[xi + 5m]): each sensor's R0 or, where noise_adapt_s > 0,
    the larger of R0 and its measured noise variance: an exponential average (time constant
    noise_adapt_s; the running mean over its first samples) of d^2 / 6, d the second
    difference of its innovation (white noise of variance v has var(d) = 6 v; the model's
    slow errors and the manoeuvre's curvature mostly cancel), d clipped at PRIOR_NOISE_CLIP
    of its std (a fault's step does not widen it). A masked sensor restarts its history."""
    tau = EP[gam + m]
    for r in range(m):
        r0 = EP[gam + r]
        if not (tau > 0.0):
            ES[xi + 5 * m + r] = r0
            continue
        v, p1, p2, c = xi + m + r, xi + 2 * m + r, xi + 3 * m + r, xi + 4 * m + r
        if ES[scr + r] != 0.0:
            ES[c] = 0.0
        else:
            nu = ES[inn + r]
            if ES[c] >= 2.0:
                d = nu - 2.0 * ES[p1] + ES[p2]
                lim = PRIOR_NOISE_CLIP * PRIOR_NOISE_CLIP * 6.0 * max(ES[v], r0)
                q = min(d * d, lim) / 6.0
                n = ES[c] - 1.0
                ES[v] += max(dt / tau, 1.0 / n) * (q - ES[v])
            ES[p2] = ES[p1]
            ES[p1] = nu
            ES[c] += 1.0
        ES[xi + 5 * m + r] = max(r0, ES[v]) if ES[c] >= 3.0 else r0


@_jit
def _prior_wear(EP, ES, Pm, qo, gam, xi, m, n, p, nz):
    """The health's random walk of this sample follows the measured noise (wear_follows_noise
    w > 0): Qd's health block times 1 + w (rho - 1), rho the mean over the sensors of R / R0 (the
    prediction added Qd once: this adds the rest). With w = 1 the health's gain, and so the time
    it takes to follow a wear step, is what noise_std and wear_rate design, whatever the
    sensors' noise; the speeds' and biases' gains fall with the noise (a noisier engine's thrust
    estimate jitters less)."""
    w = EP[gam + m + 1]
    if not (w > 0.0):
        return
    rho = 0.0
    for r in range(m):
        rho += ES[xi + 5 * m + r] / EP[gam + r]
    f = w * (rho / m - 1.0)
    Qd = _mat(EP, qo, nz, nz)
    for j in range(n, n + p):
        Pm[j, j] += f * Qd[j, j]


@_jit
def _prior_model_form(G, EP, e, gam, m, FCT, row, start):
    """The model-form term of this sample: the std of the first regime (of the table at
    EP[gam + m + PRIOR_GAM:]) whose bounds hold the current operating point (the flight condition's
    altitude or Mach, the onboard model's outputs), the fallback where none does; ``start``
    (the start point's) where the table is empty."""
    o = gam + m + PRIOR_GAM
    nreg = int(EP[o])
    if nreg <= 0:
        return start
    out = _out_of(G, e)
    for k in range(nreg):
        b = o + 2 + k * PRIOR_REGIME
        inside = True
        for j in range(2):
            a, lo, hi = EP[b + 3 * j], EP[b + 3 * j + 1], EP[b + 3 * j + 2]
            if a == PRIOR_ATTR_ALT:
                x = FCT[row, FC_ROW.alt]
            elif a == PRIOR_ATTR_MACH:
                x = FCT[row, FC_ROW.mach]
            else:
                x = out[int(a)]
            if not (lo <= x <= hi):
                inside = False
        if inside:
            return EP[b + 6]
    return EP[o + 1]


#: the heat-soak term's block in EP_GAM (after the regimes): count, the filter's memory [s]
#: (the longest correlation time counted), then per soaking element
#: PRIOR_SOAK values (the onboard model's output slots of its Qsoak, exit flow, Tgas and
#: soak_tau; its relative heat-rate std), then per element m flags (1: the sensor reads behind
#: it); :mod:`.prior_ekf` ``soak_noise``
PRIOR_SOAK = 5
#: the hot gas's cp [J/(kg K)] of the soak deficit Q / (W cp T) (1100-1250 from 800 to 1600 K)
PRIOR_SOAK_CP = 1150.0


@_jit
def _prior_soak(G, EP, ES, e, gam, xi, m, dt):
    """The heat soak's share of this sample's R (ES[xi + 5m:], after :func:`_prior_noise` and
    :func:`_prior_wear`): each soaking element k of the onboard model takes from its exit gas the
    relative enthalpy eps_k = Q_k / (W_k cp T_gas,k) (its outputs of this step); the serial's
    soak rate is the drawing's within a relative std s_k (the fleet prior's soak scatter), so a
    temperature sensor behind it reads an error of std s_k |eps_k| that stays as long as the
    metal soaks: correlated over its time constant tau_k (the output soak_tau), but at most
    over the filter's own memory T (a longer-lived error is a bias over the time the health
    estimate averages), it counts as white noise of the same low-frequency density,
    2 min(tau_k, T) / dt (s_k eps_k)^2, added to R (0 where the model is settled: Q = 0)."""
    o = gam + m + PRIOR_GAM
    b = o + 2 + int(EP[o]) * PRIOR_REGIME
    ns = int(EP[b])
    if ns <= 0:
        return
    mem = EP[b + 1]
    out = _out_of(G, e)
    c = b + 2
    for _k in range(ns):
        q, w = out[int(EP[c])], out[int(EP[c + 1])]
        tg, tau = out[int(EP[c + 2])], min(out[int(EP[c + 3])], mem)
        if w > 0.0 and tg > 0.0 and tau > 0.0:
            eps = EP[c + 4] * q / (w * PRIOR_SOAK_CP * tg)
            v = 2.0 * tau / dt * eps * eps
            for r in range(m):
                if EP[c + PRIOR_SOAK + r] != 0.0:
                    ES[xi + 5 * m + r] += v
        c += PRIOR_SOAK + m


@_jit
def _prior_lags(S, i, go, nl, m):
    """The correction of the onboard sensor models' lag states (ES_LAGY, the model at
    EI_ENG_A): the q-th lagged sensor (:func:`_lag_known`, in sensor order) times 1 + dl_q,
    dl = ES[go:go + nl] (the filter's lag states, :mod:`.prior_ekf` ``sensor_lags``)."""
    EI, _, _, ES = S
    lo = EI[i, ES_LAGY]
    q = 0
    for r in range(m):
        if q >= nl:
            return
        if _lag_known(S, i, r):
            v = ES[lo + r]
            if not math.isnan(v):
                ES[lo + r] = v * (1.0 + ES[go + q])
            q += 1


@_jit
def _update_prior(G, S, i, y, u, FCT, row, info, RD):
    """The prior Kalman filter (:mod:`turbotrack.estimation.prior_ekf`) over z = [dN (n
    shafts), h (p health parameters), b (m sensor biases, EI_MODE 1)]: the onboard model
    advanced at the health estimate (the nonlinear prediction of the speeds), the covariance
    predicted with the stored Jacobians (P = Phi P Phi' + Qd), the innovation nu = (1 + e) /
    (1 + b) - 1 of every sensor not masked processed one at a time (R diagonal: S_r = H_r P H_r'
    + R_r, K = P H_r' / S_r, P -= K S_r K'; R_r the measured noise where it exceeds R0:
    :func:`_prior_noise`; the health's random walk scaled with it: :func:`_prior_wear`), the
    correction of the speeds (N (1 + dN)), the health (clipped to
    the bounds), the biases and the lagged sensors' lag states (:func:`_prior_lags`; z ends
    with their errors where the filter has them); the thrust F_model (1 + cz dz) and its std F sqrt(cz P cz' +
    s_mf^2), s_mf the model-form term of the current operating point
    (:func:`_prior_model_form`); S_rr of every sensor (prior P) kept for the screening (at
    ES_XI). A Jacobian refresh is asked every relin_s (Python relinearizes, as for the EKF)."""
    EI, _, EP, ES = S
    m, p, nz, n = EI[i, EI_M], EI[i, EI_P], EI[i, EI_NA], EI[i, EI_N]
    nb = m if EI[i, EI_MODE] == 1 else 0
    xo, inn, tun, scr = EI[i, ES_X], EI[i, ES_INN], EI[i, ES_TUN], EI[i, ES_SCR]
    st = _track(G, S, i, xo + n, y, u, FCT, row, info)
    if st != OK:
        return st
    rr, tt, g1, g2, anyf = _scratch(S, i)
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    P_, Z = EST_PARAMS, EST_SCALARS
    Pm = _mat(ES, EI[i, ES_COV], nz, nz)
    kalman_predict(
        _mat(EP, EI[i, EP_PHI], nz, nz),
        _mat(EP, EI[i, EP_K], nz, nz),
        Pm,
        _mat(ES, EI[i, ES_XIP], nz, nz),
    )
    # the innovations (bias removed)
    for r in range(m):
        if nb > 0 and ES[scr + r] == 0.0:
            ES[inn + r] = (1.0 + ES[inn + r]) / (1.0 + ES[xo + n + p + r]) - 1.0
    xi, gam = EI[i, ES_XI], EI[i, EP_GAM]
    _prior_noise(EP, ES, gam, xi, inn, scr, m, EP[sc + P_.dt])
    _prior_wear(EP, ES, Pm, EI[i, EP_K], gam, xi, m, n, p, nz)
    _prior_soak(G, EP, ES, EI[i, EI_ENG_A], gam, xi, m, EP[sc + P_.dt])
    kalman_update(
        _mat(EP, EI[i, EP_CBAR], m, nz),
        ES[xi + 5 * m : xi + 6 * m],
        ES[scr : scr + m],
        ES[inn : inn + m],
        Pm,
        ES[g1 : g1 + nz],
        ES[g2 : g2 + nz],
        ES[xi : xi + m],
    )
    # the correction: speeds (the model's own), health (clipped), biases
    _correct_speeds(G, EI, i, ES, g1, n)
    lo, hi = EP[sc + P_.lo], EP[sc + P_.hi]
    for j in range(p):
        ES[xo + n + j] = min(max(ES[xo + n + j] + ES[g1 + n + j], lo), hi)
    for r in range(nb):
        ES[xo + n + p + r] += ES[g1 + n + p + r]
    _prior_lags(S, i, g1 + n + p + nb, nz - n - p - nb, m)
    for j in range(p):
        ES[tun + j] = ES[xo + n + j]
    cz = EI[i, EP_CZ]
    dF = 0.0
    var = 0.0
    for a in range(nz):
        dF += EP[cz + a] * ES[g1 + a]
        acc = 0.0
        for c in range(nz):
            acc += Pm[a, c] * EP[cz + c]
        var += EP[cz + a] * acc
    F = ES[ss + Z.thrust] * (1.0 + dF)
    ES[ss + Z.thrust] = F
    # the model-form term (0: none) of the current operating point
    mf = _prior_model_form(G, EP, EI[i, EI_ENG_A], gam, m, FCT, row, EP[sc + P_.fn_std_rel])
    ES[ss + Z.fn_std] = abs(F) * math.sqrt(max(var, 0.0) + mf * mf)
    ES[ss + Z.since] += EP[sc + P_.dt]
    relin = EP[sc + P_.relin_s]
    if relin > 0.0 and ES[ss + Z.since] >= relin - 1e-9:
        ES[ss + Z.since] = 0.0
        RD[i, REDESIGN.asked] = 1.0
        RD[i, REDESIGN.flight_row] = row
        for j in range(u.size):
            RD[i, REDESIGN.u + j] = u[j]
    return OK


@_jit
def _update_law(G, S, i, y, u, FCT, row, info):
    """A plug-in's compiled law (:mod:`turbotrack.estimation.laws`) on one onboard model: the
    model at the tuners, the tracking errors, then law(params, state, e, tuners, dt)."""
    EI, _, EP, ES = S
    m, p = EI[i, EI_M], EI[i, EI_P]
    inn, tun = EI[i, ES_INN], EI[i, ES_TUN]
    st = _track(G, S, i, tun, y, u, FCT, row, info)
    if st != OK:
        return st
    lp, ls = EI[i, EP_LAW], EI[i, ES_LAW]
    call_law(
        EI[i, EI_LAW],
        EP[lp : lp + EI[i, EI_NLP]],
        ES[ls : ls + EI[i, EI_NLS]],
        ES[inn : inn + m],
        ES[tun : tun + p],
        EP[EI[i, EP_SCAL] + EST_PARAMS.dt],
    )
    return OK


@_jit
def _update_learned(G, S, i, y, u, FCT, row, info):
    """A learned estimator (:mod:`.learned_kernel`): the hybrid's CTF step, then the learned
    correction of its thrust (and its std); the direct one's learned model alone (its onboard
    model is not stepped: its innovations stay 0)."""
    EI, _, EP, ES = S
    lp, ls = EI[i, EP_LAW], EI[i, ES_LAW]
    if EP[lp + LEARN.mode] == MODE_HYBRID:
        st = _update_ctf(G, S, i, y, u, FCT, row, info)
        if st != OK:
            return st
    ss, fo, to = EI[i, ES_SCAL], EI[i, ES_FAIL], EI[i, ES_TUN]
    m, p = EI[i, EI_M], EI[i, EI_P]
    fm = ES[ss + EST_SCALARS.thrust]
    f, s = _learned_correct(EP, lp, ES, ls, FCT, row, y, ES[fo : fo + m], ES[to : to + p], fm)
    ES[ss + EST_SCALARS.thrust] = f
    ES[ss + EST_SCALARS.fn_std] = s
    return OK


@_inl
def guard(S, i, info):
    """After an update: the time advanced, the checks (a finite thrust and tuners; the worst
    innovation beyond diverge_limit for diverge_persist_s, or beyond GROSS times it at once,
    less the sensor-lag allowance of a sensor whose lag the onboard model lacks (the smaller of
    :func:`_rates`' and :func:`_measured_lag`'s; none where its sensor model has the lag:
    :func:`_sense`); a reading the screening holds out,
    in a transient the model cannot follow, has none), and the raw worst innovation beyond
    diverge_limit for fault_lag_s + diverge_persist_s whatever the allowance.
    Returns OK, ERR_EST_NONFINITE or ERR_EST_DIVERGED (the sensor and the worst in info)."""
    EI, _, EP, ES = S
    sc, ss = EI[i, EP_SCAL], EI[i, ES_SCAL]
    P, Z = EST_PARAMS, EST_SCALARS
    ES[ss + Z.t] += EP[sc + P.dt]
    kind = EI[i, EI_KIND]
    if kind != KIND_PRIOR and kind != KIND_LEARNED:  # a constant relative std (KTF, EKF) or none
        rel = EP[sc + P.fn_std_rel]
        ES[ss + Z.fn_std] = abs(ES[ss + Z.thrust]) * rel if rel > 0.0 else math.nan
    finite = math.isfinite(ES[ss + Z.thrust])
    tun = EI[i, ES_TUN]
    for j in range(EI[i, EI_P]):
        finite = finite and math.isfinite(ES[tun + j])
    if not finite:
        info[INFO.who] = i
        return ERR_EST_NONFINITE
    inn, m = EI[i, ES_INN], EI[i, EI_M]
    # the worst innovation beyond its sensor-lag allowance, given where the onboard sensor
    # model has no lag (a lag the model lacks; the smaller of _rates' bound from the model's
    # outputs and _measured_lag's from the readings), none where it has one
    sig = EI[i, ES_SIG]
    worst, over, kw = 0.0, -math.inf, 0
    raw, kr = 0.0, 0
    for r in range(m):
        a = abs(ES[inn + r])
        if a > raw:
            raw, kr = a, r
        if not _lag_known(S, i, r):  # the smaller of the model's and the measured bound
            a -= min(ES[sig + m + r], ES[sig + 5 * m + r])
        if a > over:
            over, worst, kw = a, abs(ES[inn + r]), r
    lim = EP[sc + P.diverge_limit]
    # a lag the model lacks explains a mismatch for a few of its time constants, not longer:
    # the raw innovation beyond the limit for fault_lag_s + diverge_persist_s is divergence
    # whatever the allowance says (an unstable filter's own swings would raise its allowance)
    if raw > lim:
        ES[ss + Z.diverge_raw_s] += EP[sc + P.dt]
        if (
            ES[ss + Z.diverge_raw_s]
            >= EP[sc + P.diverge_persist_s] + EP[sc + P.fault_lag_s] - 1e-12
        ):
            info[INFO.who] = i
            info[INFO.detail] = kr
            info[INFO.extra] = raw
            return ERR_EST_DIVERGED
    else:
        ES[ss + Z.diverge_raw_s] = 0.0
    if over > lim:
        ES[ss + Z.diverge_s] += EP[sc + P.dt]
        if ES[ss + Z.diverge_s] >= EP[sc + P.diverge_persist_s] - 1e-12 or over > GROSS * lim:
            info[INFO.who] = i
            info[INFO.detail] = kw
            info[INFO.extra] = worst
            return ERR_EST_DIVERGED
    else:
        ES[ss + Z.diverge_s] = 0.0
    return OK


@_jit
def est_step(G, S, i, meas, u, FCT, row, info, y, ym, EVENTS, NEV, RD, ekf, prior, learned, law):
    """One step of estimator i (TrackingFilter.step): its measurements from meas, the
    screening, the update by its kind, the checks.

    ``ekf``, ``prior``, ``learned``, ``law``: None, or any integer where this compiled copy is
    to update that kind (:func:`turbotrack.estimation.layout.kind_flags`; the KTF's and the
    CTF's updates are always in). Numba prunes a branch on an argument typed none before type
    inference (``if ekf is not None``, here in est_step's own body: its callees are inlined
    after the pruning), so a copy compiled with None never types nor compiles that kind's
    update and its callees. An estimator of a kind left out returns ERR_EST_KIND."""
    EI, ESN, EP, ES = S
    m = EI[i, EI_M]
    s0 = EI[i, EI_SENS]
    for r in range(m):
        y[r] = meas[ESN[s0 + r]]
    ss = EI[i, ES_SCAL]
    if ES[ss + EST_SCALARS.t] > 0.0:
        _model_outputs(G, S, i, ym)
        screen_step(S, i, y, ym, EVENTS, NEV)
    kind = EI[i, EI_KIND]
    st = ERR_EST_KIND
    if kind == KIND_KTF:
        st = _update_ktf(G, S, i, y, u, FCT, row, info)
    elif kind == KIND_CTF:
        st = _update_ctf(G, S, i, y, u, FCT, row, info)
    if ekf is not None:
        if kind == KIND_EKF:
            st = _update_ekf(G, S, i, y, u, FCT, row, info, RD)
    if prior is not None:
        if kind == KIND_PRIOR:
            st = _update_prior(G, S, i, y, u, FCT, row, info, RD)
    if learned is not None:
        if kind == KIND_LEARNED:
            st = _update_learned(G, S, i, y, u, FCT, row, info)
    if law is not None:
        if kind == KIND_LAW:
            st = _update_law(G, S, i, y, u, FCT, row, info)
    if st != OK:
        if st == ERR_EST_KIND:
            info[INFO.who] = i
        return st
    return guard(S, i, info)


@_jit
def model_outputs(G, S, i, ym):
    """The estimator's prediction of its sensors (TrackingFilter.model_outputs) into ym[0:m]."""
    _model_outputs(G, S, i, ym)
