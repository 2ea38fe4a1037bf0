"""The compiled sample loop of :mod:`turbotrack.simulation.compiled` (numba kernels).

One call runs samples k0..k1-1 of a scenario: per sample the sensors (lag, noise, quantization,
faults), every estimator's step (:mod:`loop_estimators`: fault screening, the KTF / CTF / EKF
update, their onboard models' compiled steps), the baseline control (PI governor, limiters, Wf/P3 schedule,
min-select) or the open-loop inputs, the row of the results, and the real engine's step (actuator
dynamics, heat soak, surge check). Everything that depends on time only (profiles, schedules on
PLA, the thrust demand, flight conditions, health, the noise draws) is computed by the caller for
every sample beforehand, with the same Python functions as the Python loop, so the two loops do
the same arithmetic.

The array layout is :mod:`loop_layout`, shared with the packer; every state that lives from one
sample to the next is in the arrays passed in, so a run can be cut into blocks (and is: 500
samples a call, or up to an EKF's gain redesign, which the caller does in Python).

The kernel stops at the first error and returns its code, the sample and details in ``info``;
the caller turns them into the exceptions of the Python loop, with the same messages.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .loop_estimators import _eng_step, _est_step, _fb, _model_outputs, _offs, _out, _set_flight
from .loop_layout import (
    ACTIVE_OPEN,
    CS_ACTIVE,
    CS_DEM,
    CS_E,
    CS_E2,
    CS_E5,
    CS_FND,
    CS_HAVE,
    CS_N1C,
    CS_SCALE,
    CS_WF,
    C_BAND,
    C_DT,
    C_ECLIP,
    C_FLOOR,
    C_FND,
    C_KACC,
    C_KDEC,
    C_KI,
    C_KIL,
    C_KP,
    C_KPL,
    C_KPT5,
    C_MODE,
    C_N1D,
    C_N2D,
    C_N2MAX,
    C_NS,
    C_REAL,
    C_SGAIN,
    C_T5D,
    C_T5MAX,
    C_XS,
    EI_M,
    EI_P,
    ERR_ENGINE,
    ERR_HEALTH,
    ERR_INPUT,
    ERR_SENSOR_OUT,
    ERR_SENSOR_TRUE,
    ERR_THRUST_SIGNAL,
    ES_FAIL,
    ES_INN,
    ES_SCAL,
    ES_TUN,
    K_HP,
    K_KEY,
    OK,
    RI_ACTDYN,
    RI_ACTS,
    RI_FN,
    RI_HASA8,
    RI_N1,
    RI_N2,
    RI_P3,
    RI_SRC,
    RI_T5,
    T_A8,
    T_ABR,
    T_ALT,
    T_CAP,
    T_DEM,
    T_FND,
    T_MACH,
    T_OA8,
    T_PLA,
    T_T,
    T_TH,
    T_WF,
)

_jit = numba.njit(cache=True)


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
    G = (its, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL)  # the engines (loop_estimators)
    S = (EI, ESN, EP, ES)  # the estimators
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
                st = _est_step(G, S, i, meas, u, FCT, prow, info, y, ym, EVENTS, NEV, RD)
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
            _model_outputs(G, S, i, ym)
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
        _set_flight(G, 0, FCT, row)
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
        st = _eng_step(G, 0, info)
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
