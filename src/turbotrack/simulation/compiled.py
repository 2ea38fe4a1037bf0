"""The compiled sample loop: packs a run for :func:`loop_kernel.run_block`, runs it in blocks,
and hands back what the Python loop would have left (rows, errors, the objects' states).

Used by :func:`turbotrack.simulation.runner.run_scenario` when everything in the run has a
compiled counterpart: the scenario's own estimators of the registered kinds KTF, CTF and EKF (an
EKF that redesigns its gain: the kernel stops after the sample that asks, Python trims and
linearizes as the filter does, the kernel goes on with the new gain), the baseline control
(:class:`~turbotrack.control.SpeedController`, :class:`~turbotrack.control.ThrustController`)
built by the runner or the open loop, the real engine's actuators Wf, A8, Wfab. Otherwise (a
user-written estimator or controller, estimator objects passed in) the run takes the Python
loop: :func:`why_python` says why. ``TURBOTRACK_LOOP=python`` (or ``run_scenario(...,
loop="python")``) forces the Python loop.

Everything that depends on time only is computed here for every sample with the Python loop's own
functions (profiles, health, flight conditions, PLA schedules, the thrust demand, the sensor
noise draws in the generator's order), so both loops do the same arithmetic; the kernel does
what depends on the state, its matrix products through BLAS as numpy's (``loop_kernel._gemv``).
The rows equal the Python loop's bit for bit (``tests/test_compiled_loop.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ..atmosphere import flight_condition
from ..control.baseline import SCALE_TAU, SpeedController, ThrustController
from ..control.schedules import PLA_MAX_DRY, ab_fraction, theta2
from ..engine.design import fc_array
from ..engine.layout import FC_TT
from ..errors import EnvelopeError
from . import loop_layout as K
from .loop_kernel import run_block
from .scenario import Profile

BLOCK = 500  # samples per kernel call (10 s simulated: progress, Ctrl-C between blocks)
ACTIVE_NAMES = (
    "governor",
    "N2 limit",
    "T5 limit",
    "acceleration",
    "N1 limit",
    "deceleration",
    "open loop",
)
LOOPS = ("auto", "compiled", "python")


def why_python(sc, controller, estimators, extra, engine) -> str | None:
    """Why this run cannot take the compiled loop (None: it can)."""
    from ..estimation.ctf import ControllerTrackingFilter
    from ..estimation.ekf import ExtendedKalmanFilter
    from ..estimation.ktf import KalmanTrackingFilter

    if extra:
        return "estimator objects passed to run_scenario run in the Python loop"
    if controller is not None and type(controller) not in (SpeedController, ThrustController):
        return f"controller {type(controller).__name__} is not the baseline control"
    kinds = (KalmanTrackingFilter, ControllerTrackingFilter, ExtendedKalmanFilter)
    for e in estimators:
        if type(e) not in kinds:
            return f"estimator {e.name} ({type(e).__name__}) has no compiled step"
    acts = engine.arch.actuator_names
    if any(a not in ("Wf", "A8", "Wfab") for a in acts):
        return f"actuators {', '.join(acts)}: the compiled loop knows Wf, A8, Wfab"
    if "A8" not in acts and controller is None and sc.a8 is not None:
        return "an A8 profile for an engine without a variable nozzle"
    mode = "fuel" if controller is None else controller.mode
    if mode != sc.mode:
        return f"a {mode}-mode controller in a {sc.mode}-mode scenario"
    return None


class CompiledRun:
    """One run packed for the kernel; :meth:`run` fills ``res`` and returns the error (or None)
    and the time reached, like the Python loop."""

    def __init__(self, sc, sim, controller, estimators, sensors, act_dyn, scatter, res, p0):
        self.sc, self.sim, self.ctrl = sc, sim, controller
        self.ests, self.sensors, self.act_dyn, self.res = estimators, sensors, act_dyn, res
        engine = sim.engine
        a = engine.arch
        n = sc.n_steps
        self.n = n
        dt = sc.dt_s
        ts = np.arange(n + 1) * dt
        self.ts = ts
        prof = {"pla": sc.pla, "alt": sc.alt, "mach": sc.mach}
        vals = {k: _profile(p, ts) for k, p in prof.items()}
        TT = np.full((n + 1, K.TT_W), np.nan)
        TT[:, K.T_T] = ts
        TT[:, K.T_PLA] = vals["pla"]
        TT[:, K.T_ALT] = vals["alt"]
        TT[:, K.T_MACH] = vals["mach"]
        KT = np.full((n + 1, 2), -1, dtype=np.int64)
        # health: evaluated where it changes, as the Python loop does
        hp_rows = []
        until = -math.inf
        for k in range(n + 1):
            t = k * dt
            if t >= until:
                hp_rows.append(sc.health.value(t) + scatter)
                KT[k, K.K_HP] = len(hp_rows) - 1
                until = sc.health.steady_until(t)
        self.HP = np.array(hp_rows, dtype=np.float64).reshape(len(hp_rows), -1)
        # flight conditions: row 0 the initial key; a row per change of the key (the real
        # engine rebuilds its fc vector only then, set_flight_condition)
        key0 = tuple(sim.flight)
        dT = float(sc.dT_K)
        alt, mach = TT[:, K.T_ALT], TT[:, K.T_MACH]
        prev_alt = np.concatenate([[key0[0]], alt[:-1]])
        prev_mach = np.concatenate([[key0[1]], mach[:-1]])
        change = (alt != prev_alt) | (mach != prev_mach)
        if dT != key0[2]:
            change[0] = True
        fct = [(*key0, *fc_array(flight_condition(*key0)))]
        for k in np.flatnonzero(change).tolist():
            key = (float(alt[k]), float(mach[k]), dT)
            fct.append((*key, *fc_array(flight_condition(*key))))
        KT[:, K.K_KEY] = np.cumsum(change)
        # what the control sees at sample k: the key and fc the real engine holds (the trim's
        # fc until the first change)
        rows_before = np.concatenate([[0], KT[:-1, K.K_KEY]])
        fct_a = np.array(fct, dtype=np.float64)
        t2_of_row = fct_a[:, 3 + FC_TT].copy()
        t2_of_row[0] = float(sim.fc[FC_TT])
        air = np.column_stack(
            [fct_a[rows_before, 0], fct_a[rows_before, 1], t2_of_row[rows_before]]
        )
        self.FCT = fct_a
        self.TT, self.KT = TT, KT
        self._control_tables(sc, controller, engine, ts, air)
        self._engines(sim, estimators)
        self._estimators(estimators, sensors)
        # misc ints
        names = sensors.names
        RI = np.full(K.RI_ACTS + 6, -1, dtype=np.int64)
        RI[K.RI_FN] = a.slot("Fn")
        src = next((i for i, e in enumerate(estimators) if e.name == sc.thrust_signal), -1)
        RI[K.RI_SRC] = src
        if controller is not None:
            for col, sig in zip(
                (K.RI_N1, K.RI_N2, K.RI_P3, K.RI_T5),
                (controller.sig_n1, controller.sig_n2, controller.sig_p3, controller.sig_t5),
            ):
                RI[col] = names.index(sig)
        acts = a.actuator_names
        RI[K.RI_NACT] = len(acts)
        RI[K.RI_HASA8] = int("A8" in acts)
        RI[K.RI_HASWFAB] = int("Wfab" in acts)
        RI[K.RI_ACTDYN] = int(act_dyn is not None)
        for w, nm in enumerate(("Wf", "A8", "Wfab")):
            if nm in acts:
                slot = acts.index(nm)
                RI[K.RI_ACTS + w] = slot
                RI[K.RI_ACTS + 3 + w] = int(not a.variables[a.actuator_slots[slot]].predicted)
        self.RI = RI
        self.ACTM = np.array([("Wf", "A8", "Wfab").index(nm) for nm in acts], dtype=np.int64)
        from .runner import truth_signals

        self.TRUTH = np.array([a.slot(o) for _, o, _, _ in truth_signals(engine)], dtype=np.int64)
        AD = np.full(8, np.nan)
        if act_dyn is not None:
            for j, nm in enumerate(("Wf", "A8")):
                tau, rate, ref = act_dyn._spec[nm]
                AD[3 * j] = tau
                AD[3 * j + 1] = np.nan if rate is None else rate
                AD[3 * j + 2] = np.nan if ref is None else ref
            AD[6] = act_dyn.y["Wf"]
            AD[7] = np.nan if act_dyn.y["A8"] is None else act_dyn.y["A8"]
        self.AD = AD
        self.ACT = np.zeros(n + 1, dtype=np.int64)
        # a sensor is declared failed once per estimator at most: room for every declaration
        self.EVENTS = np.zeros((max(1, sum(len(e.sensor_names) for e in estimators)), 5))
        self.NEV = np.zeros(1)
        self.RD = np.zeros((max(len(estimators), 1), 2 + len(acts)))
        self.RS = np.array([0.0, 0.0, 0.0, 0.0])
        self.HPC = np.zeros(len(a.health_names))
        self.info = np.zeros(8)
        mmax = max([len(e.sensor_names) for e in estimators] + [1])
        self.meas = np.zeros(len(names))
        self.y = np.zeros(mmax)
        self.ym = np.zeros(mmax)
        self.u = np.zeros(len(acts))
        self.cmd = np.zeros(3)
        self.its = np.zeros(2, dtype=np.int64)
        # last: the noise draws (nothing after this may fail: the generator has moved)
        self._sensor_tables(sensors, n)

    # ------------------------------------------------------------------ packing
    def _control_tables(self, sc, c, engine, ts, air):
        TT = self.TT
        CP = np.zeros(K.C_XS)
        CS = np.full(10, np.nan)
        CP[K.C_DT] = sc.dt_s
        if c is None:
            CP[K.C_MODE] = 0
            TT[:, K.T_WF] = _profile(sc.wf, ts)
            if sc.a8 is not None:
                TT[:, K.T_OA8] = _profile(sc.a8, ts)
            elif "A8" in engine.arch.actuator_names:
                TT[:, K.T_OA8] = float(self.sim.engine.design_point.output("A8"))
            self.CP, self.CS = CP, CS
            return
        CP[K.C_MODE] = 2 if isinstance(c, ThrustController) else 1
        CP[K.C_REAL] = float(c.law == "realistic")
        CP[K.C_KP], CP[K.C_KI], CP[K.C_KPL], CP[K.C_KIL] = c.kp, c.ki, c.kp_lim, c.ki_lim
        CP[K.C_KPT5], CP[K.C_N1D], CP[K.C_N2D], CP[K.C_T5D] = c.kp_t5, c.N1d, c.N2d, c.T5d
        CP[K.C_FND] = getattr(c, "Fnd", np.nan)
        CP[K.C_N2MAX], CP[K.C_T5MAX], CP[K.C_FLOOR] = c.n2_max, c.t5_max, c.wf_floor
        CP[K.C_ECLIP], CP[K.C_BAND] = c.e_clip, c.lim_band
        s = c.schedule
        CP[K.C_KDEC], CP[K.C_KACC] = s.k_dec, s.k_acc
        CP[K.C_SGAIN] = min(1.0, c.dt / SCALE_TAU)
        CP[K.C_DT] = c.dt
        CP[K.C_NS] = len(s._x)
        CP = np.concatenate([CP, np.array(s._x, float), np.array(s._y, float)])
        thrust = isinstance(c, ThrustController)
        pla = TT[:, K.T_PLA]
        # each schedule at each distinct input (the same calls as the controller's, fewer)
        th_u, th_i = np.unique(air[:, 2], return_inverse=True)
        th = np.array([theta2(float(v)) for v in th_u])
        TT[:, K.T_TH] = th[th_i]
        if thrust:
            keys = np.column_stack([np.minimum(pla, PLA_MAX_DRY), air[:, 0], air[:, 1]])
            ku, ki = np.unique(keys, axis=0, return_inverse=True)
            dem = np.array([c.demand(*map(float, row)) for row in ku])
            TT[:, K.T_FND] = dem[ki.ravel()]
        else:
            cap = np.array([c.n1_max / (c.N1d * v) for v in th.tolist()])
            TT[:, K.T_CAP] = cap[th_i]
        pu, pi = np.unique(pla, return_inverse=True)
        sched = []
        for v in pu.tolist():
            ab = ab_fraction(v)
            a8 = c.a8_demand(v, ab)
            sched.append((c.n1c_demand(v), np.nan if a8 is None else a8, ab * c.r_ab))
        sched = np.array(sched, dtype=np.float64).reshape(len(pu), 3)
        if not thrust:
            TT[:, K.T_DEM] = sched[pi, 0]
        TT[:, K.T_A8] = sched[pi, 1]
        TT[:, K.T_ABR] = sched[pi, 2]
        CS[K.CS_WF] = c.wf
        CS[K.CS_SCALE] = c._scale
        CS[K.CS_HAVE] = 0.0 if c._e is None else 1.0
        if c._e is not None:
            CS[K.CS_E], CS[K.CS_E2], CS[K.CS_E5] = c._e, c._e2, c._e5
        CS[K.CS_DEM] = c.last.get("N1c_demand", np.nan)
        CS[K.CS_N1C] = c.last.get("N1c", np.nan)
        CS[K.CS_FND] = c.last.get("Fn_demand", np.nan)
        self.CP, self.CS = CP, CS

    def _sensor_tables(self, sensors, n):
        ss = sensors.sensors
        SP = np.zeros((len(ss), K.SP_W))
        faults = []
        self._fault_of = []
        code = {"none": 0, "gaussian": 1, "uniform": 2}
        for s, sn in enumerate(ss):
            SP[s] = (
                sn.slot,
                sn.lag_s,
                sn._flow_slot,
                sn.lag_flow_ref or 1.0,
                sn.lag_exponent,
                code[sn.noise],
                sn.amplitude,
                sn.quantum,
            )
            kinds = ("bias", "drift", "stuck", "dropout")
            for j, f in enumerate(sn.faults):
                faults.append((s, kinds.index(f.kind), f.t_s, f.value, f.duration_s, 0.0, 0.0))
                self._fault_of.append((sn, j))  # row -> (sensor, its index in Sensor._stuck)
        self.SP = SP
        self.SF = np.array(faults, dtype=np.float64).reshape(len(faults), K.SF_W)
        self.LAG = np.array([np.nan if sn._y is None else sn._y for sn in ss], dtype=np.float64)
        # the noise draws, in the order the Python loop makes them
        noisy = [s for s, sn in enumerate(ss) if sn.noise != "none" and sn.amplitude > 0.0]
        NZ = np.zeros((n + 1, len(ss)))
        if noisy:
            rng = sensors.rng
            kinds = {ss[s].noise for s in noisy}
            if kinds == {"gaussian"}:
                NZ[:, noisy] = rng.standard_normal((n + 1) * len(noisy)).reshape(n + 1, -1)
            elif kinds == {"uniform"}:
                NZ[:, noisy] = rng.uniform(-1.0, 1.0, (n + 1) * len(noisy)).reshape(n + 1, -1)
            else:
                for k in range(n + 1):
                    for s in noisy:
                        g = ss[s].noise == "gaussian"
                        NZ[k, s] = rng.standard_normal() if g else rng.uniform(-1.0, 1.0)
        self.NZ = NZ

    def _engines(self, sim, estimators):
        sims = [sim]
        self.est_engines = []
        for e in estimators:
            if e.kind == "KTF":
                a = len(sims)
                sims.append(e.nominal.sim)
                b = -1
                if e.onboard is not None:
                    b = len(sims)
                    sims.append(e.onboard.sim)
                self.est_engines.append((a, b))
            else:
                self.est_engines.append((len(sims), -1))
                sims.append(e.onboard.sim)
        self.sims = sims
        EN = np.zeros((len(sims), K.EN_W), dtype=np.int64)
        EF = np.zeros((len(sims), K.EF_W))
        fbs, mbs, tabs, ixs, etab, estall = [], [], [], [], [], []
        o = [0, 0, 0, 0]
        for e, s in enumerate(sims):
            parts = (s._fb, s._mb, s._tab, s._ix)
            for j, arr in enumerate(parts):
                EN[e, 2 * j] = o[j]
                EN[e, 2 * j + 1] = arr.size
                o[j] += arr.size
            fbs.append(s._fb)
            mbs.append(s._mb)
            tabs.append(s._tab)
            ixs.append(s._ix)
            EN[e, 8], EN[e, 9] = s.substeps, s.maxit
            EN[e, 10] = len(etab)
            EN[e, 11] = len(s._soak)
            for so, tg, tau in s._soak:
                etab += [so, tg, tau]
                estall += [0.0, 0.0, 0.0]
            EN[e, 12] = len(etab)
            EN[e, 13] = len(s._surge)
            for _, slot, stall in s._surge:
                etab.append(slot)
                estall.append(stall)
            EN[e, 14] = s.arch.slot("Fn")
            EF[e] = (s.dt, s.tol, s.t, *s.flight)
        self.EN, self.EF = EN, EF
        self.FB = np.concatenate(fbs)
        self.MB = np.concatenate(mbs)
        self.TAB = np.concatenate(tabs).astype(np.int64)
        self.IX = np.concatenate(ixs).astype(np.int64)
        self.ETAB = np.array(etab, dtype=np.int64)
        self.ESTALL = np.array(estall, dtype=np.float64)

    def _estimators(self, estimators, sensors):
        ne = len(estimators)
        EI = np.zeros((max(ne, 1), K.EI_COLS), dtype=np.int64)[:ne]
        ESN, EP, ES = [], [], []

        def put(buf, arr):
            off = len(buf)
            buf.extend(np.asarray(arr, dtype=float).ravel().tolist())
            return off

        names = sensors.names
        for i, e in enumerate(estimators):
            m, p = len(e.sensor_names), len(e.tuner_names)
            a, b = self.est_engines[i]
            ob = e.nominal if e.kind == "KTF" else e.onboard
            EI[i, K.EI_M], EI[i, K.EI_P], EI[i, K.EI_ENG_A], EI[i, K.EI_ENG_B] = m, p, a, b
            EI[i, K.EI_NHP] = len(ob.sim.hp)
            EI[i, K.EI_SENS] = len(ESN)
            ESN += [names.index(s) for s in e.sensor_names]
            ESN += [int(v) for v in ob.sensor_slots]
            lo, hi = 0.0, 0.0
            tm = (e.onboard or e.nominal).tuners.matrix
            if e.kind == "KTF":
                c = e.core
                na = c.Abar.shape[0]
                EI[i, K.EI_KIND], EI[i, K.EI_NA], EI[i, K.EI_N] = K.KIND_KTF, na, c.n
                EI[i, K.EI_MODE] = int(e.mode == "direct")
                EI[i, K.EI_DESIGN] = int(c.design == "discrete")
                EI[i, K.EP_PHI] = put(EP, c.Phi if c.design == "continuous" else c.Phi_p)
                EI[i, K.EP_GAM] = put(EP, c.Gamma if c.design == "continuous" else [0.0])
                EI[i, K.EP_CBAR] = put(EP, c.Cbar)
                EI[i, K.EP_CZ] = put(EP, c.Czbar[0])
                EI[i, K.EP_K] = put(EP, c.K)
                x, nx, nxi = c.xhat, na, 0
            elif e.kind == "CTF":
                c = e.core
                nn = c.Kx.shape[1]
                EI[i, K.EI_KIND], EI[i, K.EI_NA], EI[i, K.EI_N] = K.KIND_CTF, nn, nn
                EI[i, K.EI_MODE] = int(c.state == "model")
                internal = c.state == "internal"
                EI[i, K.EP_PHI] = put(EP, c.Phi if internal else [0.0])
                EI[i, K.EP_GAM] = put(EP, c.Gam if internal else [0.0])
                EI[i, K.EP_K] = put(EP, c.Ke)
                EI[i, K.EP_KX] = put(EP, c.Kx)
                EI[i, K.EP_X0] = put(EP, e._x0)
                lo, hi = c.lo, c.hi
                x, nx, nxi = c.eta, p, nn
            else:  # EKF
                ns = e.onboard.sim.N.size
                EI[i, K.EI_KIND], EI[i, K.EI_NA], EI[i, K.EI_N] = K.KIND_EKF, ns + p, ns
                EI[i, K.EP_K] = put(EP, e.L)
                lo, hi = e.lo, e.hi
                x, nx, nxi = np.concatenate([np.zeros(ns), e.eta]), ns + p, 0
            EI[i, K.EP_TM] = put(EP, tm)
            relin = e.relin_s if e.kind == "EKF" else 0.0
            EI[i, K.EP_SCAL] = put(
                EP,
                [
                    e.dt,
                    e.diverge_limit,
                    e.fault_limit,
                    e.fault_persist_s,
                    lo,
                    hi,
                    relin,
                    e.diverge_persist_s,
                ],
            )
            xi_set = 0.0
            xi = np.zeros(nxi)
            xip = np.zeros(nxi)
            if e.kind == "CTF":
                xi = e.core.xi
                if e.core._xi_prev is not None:
                    xip, xi_set = e.core._xi_prev, 1.0
            scal = [
                e.t,
                e._thrust,
                float(e._any_failed),
                float(e._any_held),
                float(e._any_over),
                xi_set,
                getattr(e, "_since", 0.0),
                e._diverge_s,
            ]
            EI[i, K.ES_SCAL] = put(ES, scal)
            EI[i, K.ES_TUN] = put(ES, e._tuners)
            EI[i, K.ES_INN] = put(ES, e._innovation)
            EI[i, K.ES_FAIL] = put(ES, e._failed)
            EI[i, K.ES_HELD] = put(ES, e._held)
            EI[i, K.ES_OVER] = put(ES, e._over_s)
            EI[i, K.ES_X] = put(ES, np.asarray(x, float)[:nx])
            EI[i, K.ES_XI] = put(ES, xi)
            EI[i, K.ES_XIP] = put(ES, xip)
            w = max(EI[i, K.EI_NA], EI[i, K.EI_N], p, m)
            EI[i, K.ES_SCR] = put(ES, np.zeros(2 * m + 3 * w))  # see loop_estimators._update
        self.EI = np.ascontiguousarray(EI)
        self.ESN = np.array(ESN, dtype=np.int64)
        self.EP = np.array(EP + [0.0], dtype=np.float64)
        self.ES = np.array(ES + [0.0], dtype=np.float64)

    # ------------------------------------------------------------------ running
    def run(self, bar):
        """Run to the end (or the first error); returns (error or None, t reached)."""
        k, code = 0, K.OK
        res = self.res
        try:
            while k <= self.n:
                k1 = min(k + BLOCK, self.n + 1)
                code, rows = self._block(k, k1)
                k = rows
                self._redesign()
                bar.update(min(rows, self.n))
                if code != K.OK or rows == self.n + 1:
                    break
        except KeyboardInterrupt:
            from ..errors import Interrupted

            k = int(self.RS[3])  # the rows the kernel finished before the interrupt
            self._finish(k)
            t = float(self.ts[min(k, self.n)])
            return Interrupted(f"interrupted at t = {t:.2f} s"), t
        self._finish(k)
        t = float(self.ts[min(k, self.n)])
        if code == K.OK:
            return None, t
        res.n = k
        return self._error(code, k), t

    def _block(self, k0, k1):
        return run_block(
            self.its,
            k0,
            k1,
            self.n,
            self.TT,
            self.KT,
            self.HP,
            self.FCT,
            self.NZ,
            self.SP,
            self.SF,
            self.LAG,
            self.CP,
            self.CS,
            self.AD,
            self.RI,
            self.TRUTH,
            self.ACTM,
            self.EN,
            self.EF,
            self.FB,
            self.MB,
            self.TAB,
            self.IX,
            self.ETAB,
            self.ESTALL,
            self.EI,
            self.ESN,
            self.EP,
            self.ES,
            self.res._table,
            self.ACT,
            self.EVENTS,
            self.NEV,
            self.RD,
            self.RS,
            self.HPC,
            self.info,
            self.meas,
            self.y,
            self.ym,
            self.u,
            self.cmd,
        )

    def _redesign(self):
        """The EKF gain redesigns the kernel asked for (ExtendedKalmanFilter._redesign with the
        inputs, flight condition and tuners of the update that asked), written back into the
        gain the kernel uses from the next update on."""
        for i in np.flatnonzero(self.RD[: len(self.ests), 0]).tolist():
            e = self.ests[i]
            EI, ES = self.EI, self.ES
            n = EI[i, K.EI_N]
            e.eta = ES[EI[i, K.ES_X] + n : EI[i, K.ES_X] + EI[i, K.EI_NA]].copy()
            e._since = 0.0
            row = int(self.RD[i, 1])
            flight = tuple(float(v) for v in self.FCT[row, :3])
            e._redesign(tuple(float(v) for v in self.RD[i, 2:]), flight)
            L = np.asarray(e.L, dtype=np.float64)
            off = EI[i, K.EP_K]
            self.EP[off : off + L.size] = L.ravel()
            self.RD[i, 0] = 0.0

    def _finish(self, rows):
        """Rows and every object's state back where the Python loop would have left them."""
        res = self.res
        res.n = rows
        res.active[:rows] = [ACTIVE_NAMES[c] for c in self.ACT[:rows].tolist()]
        for e, s in enumerate(self.sims):
            o = self.EN[e]
            s._fb[:] = self.FB[o[0] : o[0] + o[1]]
            s.t = float(self.EF[e, 2])
            s._fc_key = tuple(float(v) for v in self.EF[e, 3:6])
        sim = self.sim
        sim.last_iterations, sim.last_evaluations = int(self.RS[0]), int(self.RS[1])
        for s, sn in enumerate(self.sensors.sensors):
            sn._y = None if math.isnan(self.LAG[s]) else float(self.LAG[s])
        for (sn, j), row in zip(self._fault_of, self.SF):
            if row[5] != 0.0:  # a stuck value, as Sensor._stuck holds it
                sn._stuck[j] = float(row[6])
        c = self.ctrl
        if c is not None:
            CS = self.CS
            c.wf, c._scale = float(CS[K.CS_WF]), float(CS[K.CS_SCALE])
            if CS[K.CS_HAVE] != 0.0:
                c._e, c._e2, c._e5 = (float(CS[j]) for j in (K.CS_E, K.CS_E2, K.CS_E5))
            for key, j in (("N1c_demand", K.CS_DEM), ("N1c", K.CS_N1C), ("Fn_demand", K.CS_FND)):
                if not math.isnan(CS[j]):
                    c.last[key] = float(CS[j])
            if rows > 0:
                c.last["active"] = ACTIVE_NAMES[int(self.ACT[rows - 1])]
        if self.act_dyn is not None:
            self.act_dyn.y["Wf"] = float(self.AD[6])
            if self.act_dyn.y["A8"] is not None:
                self.act_dyn.y["A8"] = float(self.AD[7])
        self._sync_estimators()

    def _sync_estimators(self):
        EI, ES = self.EI, self.ES
        for i, e in enumerate(self.ests):
            m, p = len(e.sensor_names), len(e.tuner_names)

            def get(col, size, i=i):
                return ES[EI[i, col] : EI[i, col] + size].copy()

            ss = EI[i, K.ES_SCAL]
            e.t, e._thrust = float(ES[ss]), float(ES[ss + 1])
            e._any_failed, e._any_held, e._any_over = (bool(ES[ss + j]) for j in (2, 3, 4))
            e._diverge_s = float(ES[ss + 7])
            e._tuners = get(K.ES_TUN, p)
            e._innovation = get(K.ES_INN, m)
            e._failed = get(K.ES_FAIL, m) != 0.0
            e._held = get(K.ES_HELD, m) != 0.0
            e._over_s = get(K.ES_OVER, m)
            na = EI[i, K.EI_NA]
            if e.kind == "KTF":
                e.core.xhat = get(K.ES_X, na)
                e.core.innovation = e._innovation.copy()
            elif e.kind == "CTF":
                e.core.eta = get(K.ES_X, p)
                e.core.xi = get(K.ES_XI, EI[i, K.EI_N])
                if ES[ss + 5] != 0.0:
                    e.core._xi_prev = get(K.ES_XIP, EI[i, K.EI_N])
            else:
                e.eta = get(K.ES_X, na)[EI[i, K.EI_N] :]
                e._since = float(ES[ss + 6])
        for j in range(min(int(self.NEV[0]), self.EVENTS.shape[0])):
            i, t, s, dev, gross = self.EVENTS[j]
            e = self.ests[int(i)]
            e.fault_events.append(
                {
                    "time_s": round(float(t), 6),
                    "sensor": e.sensor_names[int(s)],
                    "deviation": float(dev),
                    "kind": "gross" if gross else "persistent",
                }
            )

    def _error(self, code, k):
        """The exception the Python loop raises for the kernel's stop ``code`` at sample k."""

        info = self.info
        t = float(self.ts[k])
        if code in (K.ERR_SENSOR_TRUE, K.ERR_SENSOR_OUT):
            sn = self.sensors.sensors[int(info[0])]
            return sn.nonfinite_error(t, float(info[1]) if code == K.ERR_SENSOR_TRUE else None)
        if code in (K.ERR_EST_MODEL, K.ERR_EST_NONFINITE, K.ERR_EST_DIVERGED):
            e = self.ests[int(info[0])]
            if code == K.ERR_EST_MODEL:
                s = self.sims[int(info[1])]
                st = int(info[3])
                exc = s.surge_error(int(info[2])) if st == 6 else s.step_error(st)
                err = e.model_error(exc)
                err.__cause__ = exc
                return err
            if code == K.ERR_EST_NONFINITE:
                return e.nonfinite_error()
            return e.diverged_error(int(info[1]), float(info[2]))
        if code == K.ERR_THRUST_SIGNAL:
            ThrustController.check_thrust_signal(float(info[0]))  # raises its ValueError
        sim = self.sim
        try:  # the engine's own checks raise the Python loop's errors
            if code == K.ERR_HEALTH:
                sim.set_health(self.HPC.copy())
            elif code == K.ERR_INPUT:
                sim.set_inputs(**{("wf", "a8", "wfab")[int(info[0])]: float(info[1])})
        except EnvelopeError as exc:
            return exc
        st = int(info[3])
        return sim.surge_error(int(info[2])) if st == 6 else sim.step_error(st)


def _profile(p, ts) -> np.ndarray:
    """A scenario profile at the times ts, as ``float(p(t))`` gives them."""
    if isinstance(p, Profile):
        if len(p.t) == 1:
            return np.full(ts.size, float(p.v[0]))
        return np.interp(ts, p.t, p.v)
    return np.array([float(p(t)) for t in ts.tolist()])
