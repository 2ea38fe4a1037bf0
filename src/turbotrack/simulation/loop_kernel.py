"""The compiled sample loop of :mod:`turbotrack.simulation.compiled` (numba kernels).

One call runs samples k0..k1-1 of a scenario: per sample the sensors
(:func:`turbotrack.sensors.measure`), every estimator's step (:func:`turbotrack.estimation.kernels.est_step`), the
baseline control (:func:`turbotrack.control.baseline.govern`) or the open-loop inputs, the row
of the results (:class:`turbotrack.simulation.row.RowLayout`), and the real engine's step
(:func:`turbotrack.simulation.actuators.actuate`, the transient step, heat soak, surge check).
Those are the components' own compiled steps, on the components' own arrays: the Python
objects call the same functions. Everything that depends on time only (profiles, schedules on
PLA, the thrust demand, flight conditions, health, the noise draws) is computed by the caller
for every sample beforehand, with the same Python functions as the Python loop.

Every state that lives from one sample to the next is in the arrays passed in, so a run can be
cut into blocks (and is: 500 samples a call, or up to an EKF's gain redesign, which the caller
does in Python). The kernel stops at the first error and returns its code, the sample and
details in ``info`` (layout :data:`loop_layout.INFO`); the caller turns them into the Python
loop's exceptions, with the same messages.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..layouts import declare

from ..control.baseline import CONTROL, CONTROL_IN, CONTROL_STATE, govern
from ..sensors import ERR_TRUE
from ..sensors import OK as SENSOR_OK
from ..sensors import measure
from .actuators import actuate
from ..engine.cycle_ptr import unowned as _u
from ..engine.stepping import _fb_of, _offs0, _out_of
from ..engine.stepping import eng_step as _eng_step
from ..engine.stepping import set_flight as _set_flight
from ..estimation.kernels import _model_outputs
from ..estimation.kernels import est_step as _est_step
from .loop_layout import (
    ACTIVE_OPEN,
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
    EST_SCALARS,
    FBO,
    INFO,
    K_HP,
    K_KEY,
    OK,
    REDESIGN,
    RI_ACTDYN,
    RI_ACTS,
    RI_FN,
    RI_HASA8,
    RI_N1,
    RI_N2,
    RI_NONNEG,
    RI_P3,
    RI_SRC,
    RI_T5,
    RUN,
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
from .row import EST_ROW, ROW, ROW_CTL, ROW_HEAD, ROW_SOLVER

_jit = numba.njit(cache=True)
# _estimate, _control, _record, _set_inputs and _real_step, one caller each, are inlined into
# _run_block (_estimate, a thin loop, was the first): a separately compiled function
# is a library of its own, and numba re-optimizes and generates the machine code of a callee's
# whole call tree (here every estimator's step) again in each caller's library
_inl = numba.njit(cache=True, inline="always")
#: the commands of a sample (the control's or the open loop's)
CMD = declare("CMD", "wf a8 wfab")
MODE_THRUST = 2  # CONTROL.mode of the thrust loop (1 speed, 0 the open loop)
# the real engine's row in the engine table (the estimators' models follow); an int64 scalar, not
# the literal 0, so stepping's functions compile once for it and the estimators' rows (numba
# compiles a function once per literal argument value)
REAL = np.int64(0)


@_inl
def _control(k, TT, CP, CS, CIN, RI, meas, thrust, info, cmd):
    """The baseline control's step into cmd (wf, a8, wfab), or the open loop's inputs (CP's
    mode 0). Returns OK or ERR_THRUST_SIGNAL."""
    mode = int(CP[CONTROL.mode])
    if mode == 0:
        cmd[CMD.wf] = TT[k, T_WF]
        cmd[CMD.a8] = TT[k, T_OA8]
        cmd[CMD.wfab] = 0.0
        CS[CONTROL_STATE.active] = ACTIVE_OPEN
        return OK
    if mode == 2 and not math.isfinite(thrust):
        info[INFO.who] = thrust
        return ERR_THRUST_SIGNAL
    CIN[CONTROL_IN.n1] = meas[RI[RI_N1]]
    CIN[CONTROL_IN.n2] = meas[RI[RI_N2]]
    CIN[CONTROL_IN.p3] = meas[RI[RI_P3]]
    CIN[CONTROL_IN.t5] = meas[RI[RI_T5]]
    CIN[CONTROL_IN.theta] = TT[k, T_TH]
    CIN[CONTROL_IN.n1c_demand] = TT[k, T_DEM]
    CIN[CONTROL_IN.n1_cap] = TT[k, T_CAP]
    CIN[CONTROL_IN.fn_demand] = TT[k, T_FND]
    CIN[CONTROL_IN.thrust] = thrust
    cmd[CMD.wf] = govern(CP, CS, CIN)
    cmd[CMD.a8] = TT[k, T_A8]
    cmd[CMD.wfab] = TT[k, T_ABR] * CIN[CONTROL_IN.p3]
    return OK


@_inl
def _record(k, TT, OUT, ROWL, ACTM, out, CP, CS, cmd, fn_signal, meas, G, S, ym):
    """Row k of the results (the offsets of RowLayout)."""
    TABLE, _, _, _, _, RS, HPC = OUT
    RB, ER, TRUTH = ROWL
    EI, _, _, ES = S
    h = RB[ROW.head]
    TABLE[k, h + ROW_HEAD.t] = TT[k, T_T]
    TABLE[k, h + ROW_HEAD.PLA] = TT[k, T_PLA]
    TABLE[k, h + ROW_HEAD.alt] = TT[k, T_ALT]
    TABLE[k, h + ROW_HEAD.Mach] = TT[k, T_MACH]
    for j in range(ACTM.size):
        TABLE[k, RB[ROW.act] + j] = cmd[ACTM[j]]
    for j in range(HPC.size):
        TABLE[k, RB[ROW.hp] + j] = HPC[j]
    for j in range(TRUTH.size):
        TABLE[k, RB[ROW.truth] + j] = out[TRUTH[j]]
    c = RB[ROW.ctl]
    TABLE[k, c + ROW_CTL.N1c_demand] = CS[CONTROL_STATE.N1c_demand]
    TABLE[k, c + ROW_CTL.N1c] = CS[CONTROL_STATE.N1c]
    TABLE[k, c + ROW_CTL.Fn_demand] = CS[CONTROL_STATE.Fn_demand]
    thrust_mode = int(CP[CONTROL.mode]) == MODE_THRUST
    TABLE[k, c + ROW_CTL.thrust_signal] = fn_signal if thrust_mode else math.nan
    for s in range(meas.size):
        TABLE[k, RB[ROW.meas] + s] = meas[s]
    TABLE[k, RB[ROW.solver] + ROW_SOLVER.iterations] = RS[RUN.iterations]
    TABLE[k, RB[ROW.solver] + ROW_SOLVER.evaluations] = RS[RUN.evaluations]
    for i in range(EI.shape[0]):
        m, p, ss = EI[i, EI_M], EI[i, EI_P], EI[i, ES_SCAL]
        TABLE[k, ER[i, EST_ROW.thrust]] = ES[ss + EST_SCALARS.thrust]
        TABLE[k, ER[i, EST_ROW.fn_std]] = ES[ss + EST_SCALARS.fn_std]
        for j in range(p):
            TABLE[k, ER[i, EST_ROW.tuners] + j] = ES[EI[i, ES_TUN] + j]
        for j in range(m):
            TABLE[k, ER[i, EST_ROW.innovation] + j] = ES[EI[i, ES_INN] + j]
        _model_outputs(G, S, i, ym)
        for j in range(m):
            TABLE[k, ER[i, EST_ROW.model] + j] = ym[j]
        for j in range(m):
            TABLE[k, ER[i, EST_ROW.failed] + j] = ES[EI[i, ES_FAIL] + j]


@_inl
def _set_inputs(fb0, o_u, RI, cmd, AP, AS, info):
    """The real engine's inputs for the next step: the commands through the actuators (where
    the engine has their dynamics), checked as TransientEngine.set_inputs checks them."""
    wf, a8, wfab = cmd[CMD.wf], cmd[CMD.a8], cmd[CMD.wfab]
    if RI[RI_ACTDYN] != 0:
        wf, a8f = actuate(AP, AS, wf, a8 if RI[RI_HASA8] != 0 else math.nan)
        if RI[RI_HASA8] != 0 and not math.isnan(a8f):
            a8 = a8f
    vals = (wf, a8, wfab)
    for w in range(3):
        slot = RI[RI_ACTS + w]
        v = vals[w]
        if w == 1 and RI[RI_HASA8] == 0:
            continue
        if slot < 0:
            if v == 0.0 and w == 2:
                continue
            info[INFO.who] = w
            info[INFO.detail] = v
            info[INFO.extra] = 1
            return ERR_INPUT
        nonneg = RI[RI_NONNEG + w] != 0
        if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not nonneg):
            info[INFO.who] = w
            info[INFO.detail] = v
            info[INFO.extra] = 0
            return ERR_INPUT
        fb0[o_u + slot] = v
    return OK


@_inl
def _real_step(k, KT, FCT, HPC, hrow, RI, cmd, AP, AS, G, info, RS):
    """The real engine over [t_k, t_k+1]: flight condition, health, inputs, the step."""
    row = KT[k, K_KEY]
    _set_flight(G, REAL, FCT, row)
    fb0 = _fb_of(G, REAL)
    o = _offs0(fb0)
    o_u, o_hp = o[FBO.u], o[FBO.hp]
    if hrow >= 0:
        same = True
        for j in range(HPC.size):
            if HPC[j] != fb0[o_hp + j]:
                same = False
        if not same:
            for j in range(HPC.size):
                if not math.isfinite(HPC[j]):
                    return ERR_HEALTH
            for j in range(HPC.size):
                fb0[o_hp + j] = HPC[j]
    st = _set_inputs(fb0, o_u, RI, cmd, AP, AS, info)
    if st != OK:
        return st
    st = _eng_step(G, REAL, info)
    if st != 0:
        info[INFO.status] = st
        return ERR_ENGINE
    RS[RUN.iterations] = info[INFO.iterations]
    RS[RUN.evaluations] = info[INFO.evaluations]
    RS[RUN.flight_row] = row
    return OK


@_inl
def _estimate(G, S, meas, u, FCT, RS, info, W, OUT, KF):
    """Every estimator's step with the real engine's inputs of the last step (KF: est_step's
    kind flags)."""
    EI, _, _, _ = S
    _, y, ym, _, _, _ = W
    _, _, EVENTS, NEV, RD, _, _ = OUT
    fb0 = _fb_of(G, REAL)
    o_u = _offs0(fb0)[FBO.u]
    for j in range(u.size):
        u[j] = fb0[o_u + j]
    prow = int(RS[RUN.flight_row])
    for i in range(EI.shape[0]):
        st = _est_step(G, S, i, meas, u, FCT, prow, info, y, ym, EVENTS, NEV, RD, *KF)
        if st != OK:
            return st
    return OK


@_jit
def run_block(k0, k1, n, dt, TIME, SEN, CTL, ACTR, RI, ACTM, G, S, OUT, ROWL, W, KF):
    """Samples k0 .. k1 - 1 of the run (:func:`_run_block`, inlined) on the same arrays without
    their owners (:func:`turbotrack.engine.cycle_ptr.unowned`; the caller holds them): numba
    then counts no references inside, where the atomic increments and decrements of the owned
    arrays' were about 10 % of P1's sample loop (perf, CPU samples in NRT_incref / NRT_decref).
    _run_block inlined: compiled as a library of its own it was optimized and compiled to
    machine code twice, in its library and again in run_block's (3.2 s of a 144 s cold compile).

    KF: the estimators' kind flags (:func:`turbotrack.estimation.layout.kind_flags`), a tuple of
    None or int64: the loop compiles once per set of the optional kinds it runs."""
    return _run_block(
        k0,
        k1,
        n,
        dt,
        _u(TIME),
        _u(SEN),
        _u(CTL),
        _u(ACTR),
        _u(RI),
        _u(ACTM),
        _u(G),
        _u(S),
        _u(OUT),
        _u(ROWL),
        _u(W),
        KF,
    )


@_inl
def _run_block(k0, k1, n, dt, TIME, SEN, CTL, ACTR, RI, ACTM, G, S, OUT, ROWL, W, KF):
    """Samples k0 .. k1 - 1 of the run (the last, n, records its row only). Returns (code, rows
    recorded so far); RS (in OUT, layout RUN) holds what carries over.

    TIME = (TT, KT, HP, FCT, NZ) the per-sample tables; SEN = the sensor set's (params, state,
    faults, fault rows); CTL = the control's (params, state, inputs); ACTR = the actuators'
    (params, state); G, S the engines (engine.stepping) and the estimators (estimation.kernels); OUT = (TABLE, ACT,
    EVENTS, NEV, RD, RS, HPC); ROWL = the row layout's (blocks, estimators, truth slots);
    W = (meas, y, ym, u, cmd, info) work arrays."""
    TT, KT, HP, FCT, NZ = TIME
    SP, SS, SF, SFR = SEN
    CP, CS, CIN = CTL
    AP, AS = ACTR
    _, ACT, _, _, RD, RS, HPC = OUT
    meas, _, ym, u, cmd, info = W
    EI, _, _, ES = S
    ne = EI.shape[0]
    rows = k0
    for k in range(k0, k1):
        t = TT[k, T_T]
        hrow = KT[k, K_HP]
        if hrow >= 0:
            for j in range(HPC.size):
                HPC[j] = HP[hrow, j]
        out = _out_of(G, REAL)
        st = measure(SP, SS, SF, SFR, out, dt, t, NZ[k], meas, info)
        if st != SENSOR_OK:
            return (ERR_SENSOR_TRUE if st == ERR_TRUE else ERR_SENSOR_OUT), rows
        if k > 0:
            st = _estimate(G, S, meas, u, FCT, RS, info, W, OUT, KF)
            if st != OK:
                return st, rows
        src = RI[RI_SRC]
        fn_true = out[RI[RI_FN]]
        fn_signal = ES[EI[src, ES_SCAL] + EST_SCALARS.thrust] if src >= 0 else fn_true
        st = _control(k, TT, CP, CS, CIN, RI, meas, fn_signal, info, cmd)
        if st != OK:
            return st, rows
        _record(k, TT, OUT, ROWL, ACTM, out, CP, CS, cmd, fn_signal, meas, G, S, ym)
        ACT[k] = int(CS[CONTROL_STATE.active])
        rows = k + 1
        RS[RUN.rows] = rows
        if k == n:
            return OK, rows
        st = _real_step(k, KT, FCT, HPC, hrow, RI, cmd, AP, AS, G, info, RS)
        if st != OK:
            return st, rows
        for i in range(ne):
            if RD[i, REDESIGN.asked] != 0.0:
                return OK, rows  # an EKF gain to redesign before the next sample
    return OK, rows
