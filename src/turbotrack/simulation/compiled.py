"""The compiled sample loop: packs a run for :func:`loop_kernel.run_block` and runs it in blocks.

Packing moves no state: the sensor set, the control, the actuators keep their params and state
in flat arrays that the kernel takes as they are; the engines (the real one and the estimators'
onboard models) adopt slices of one concatenated buffer and float table, the estimators slices
of the concatenated parameter and state arrays (``adopt``): the kernel steps the objects' own
state, the components' own compiled steps (sensors.measure, control.baseline.govern,
actuators.actuate, engine.stepping.eng_step, estimation.kernels.est_step). After a run the
objects are where the driver loop (runner._python_loop, which calls the same steps one sample at
a time) would have left them.

Used by :func:`turbotrack.simulation.runner.run_scenario` when everything in the run has a
compiled step: estimators with a ``compiled_kind`` (KTF, CTF, EKF: an EKF that redesigns its gain
stops the kernel after the sample that asks, Python trims and linearizes, the kernel goes on with
the new gain; a plug-in :class:`~turbotrack.estimation.CompiledLawFilter`), the baseline control
(:class:`~turbotrack.control.SpeedController`, :class:`~turbotrack.control.ThrustController`)
built by the runner or the open loop, the real engine's actuators Wf, A8, Wfab. Otherwise (a
plug-in with a Python ``_update``, another controller, estimator objects passed in) the run takes
the driver loop: :func:`why_python` says why. ``TURBOTRACK_LOOP=python`` (or
``run_scenario(..., loop="python")``) forces the driver loop.

Everything that depends on time only is computed here for every sample with the driver loop's own
functions (profiles, health, flight conditions, PLA schedules, the thrust demand, the sensor
noise draws in the generator's order). The rows equal the driver loop's bit for bit
(``tests/test_compiled_loop.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ..atmosphere import flight_condition
from ..control.baseline import (
    ACTIVE_NAMES,
    CONTROL,
    CONTROL_IN,
    CONTROL_STATE,
    SpeedController,
    ThrustController,
)
from ..control.schedules import PLA_MAX_DRY, ab_fraction, theta2
from ..engine.design import fc_array
from ..engine.layout import FC_BLEED, FC_OFFTAKE, FC_TT, NOMINAL
from ..engine.transient import engine_tables
from ..errors import EnvelopeError
from ..estimation import layout as L
from ..estimation.base import EVENT_ROOM
from . import loop_layout as K
from .actuators import ACTUATOR_STATE, ACTUATORS
from .loop_kernel import run_block
from .loop_kinds import loop_flags
from .scenario import Profile
from ..errors import Interrupted

BLOCK = 500  # samples per kernel call (10 s simulated: progress, Ctrl-C between blocks)
LOOPS = ("auto", "compiled", "python")


def why_python(sc, controller, estimators, extra, engine) -> str | None:
    """Why this run cannot take the compiled loop (None: it can)."""
    if extra:
        return "estimator objects passed to run_scenario run in the Python loop"
    if controller is not None and type(controller) not in (SpeedController, ThrustController):
        return f"controller {type(controller).__name__} is not the baseline control"
    for e in estimators:
        if not e.compiled_kind:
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
    """One run (the parts :func:`turbotrack.simulation.runner._build_run` made) packed for the
    kernel; :meth:`run` fills the results and returns the error (or None) and the time reached,
    like the Python loop. The sensors, the control, the actuators and the engines are stepped in
    their own arrays (the engines' buffers adopted into one concatenated buffer)."""

    def __init__(self, r):
        self.sc, self.sim, self.ctrl = r.sc, r.sim, r.controller
        self.ests, self.sensors, self.act_dyn, self.res = r.estimators, r.sensors, r.act_dyn, r.res
        sc, engine = r.sc, r.sim.engine
        self.n = n = sc.n_steps
        self.ts = np.arange(n + 1) * sc.dt_s
        self._time_tables(sc, r.sim, r.scatter)
        self._control_tables(sc, r.controller, engine)
        self._engines(r.sim, r.estimators)
        self._estimators(r.estimators, r.sensors)
        self._misc(sc, r.controller, r.estimators, r.sensors, engine, r.act_dyn)
        self.ROWL = (r.row.blocks, r.row.estimators, r.row.truth)
        # last: the noise draws (nothing after this may fail: the generator has moved)
        self.NZ = _noise_draws(r.sensors, n)

    # ------------------------------------------------------------------ packing
    def _time_tables(self, sc, sim, scatter):
        """The per-sample tables: t, the profiles, the health rows, the flight-key rows."""
        n, ts = self.n, self.ts
        TT = np.full((n + 1, K.TT_W), np.nan)
        TT[:, K.T_T] = ts
        TT[:, K.T_PLA] = _profile(sc.pla, ts)
        TT[:, K.T_ALT] = _profile(sc.alt, ts)
        TT[:, K.T_MACH] = _profile(sc.mach, ts)
        KT = np.full((n + 1, 2), -1, dtype=np.int64)
        # health: evaluated where it changes, as the Python loop does
        hp_rows = []
        until = -math.inf
        for k in range(n + 1):
            t = k * sc.dt_s
            if t >= until:
                hp_rows.append(sc.health.value(t) + scatter)
                KT[k, K.K_HP] = len(hp_rows) - 1
                until = sc.health.steady_until(t)
        self.HP = np.array(hp_rows, dtype=np.float64).reshape(len(hp_rows), -1)
        # flight conditions: row 0 the initial key; a row per change of the key (the real
        # engine rebuilds its fc vector only then, set_flight_condition)
        key0, dem0 = tuple(sim.flight), tuple(sim.demands)
        dT = float(sc.dT_K)
        alt, mach = TT[:, K.T_ALT], TT[:, K.T_MACH]
        # the runtime demands of each sample (customer bleed [kg/s], offtake [W]; -1 nominal)
        bleed, off = (
            np.full(n + 1, NOMINAL) if p is None else _profile(p, ts) * scale
            for p, scale in ((sc.bleed, 1.0), (sc.offtake, 1e3))
        )

        def changed(v, v0):
            return v != np.concatenate([[v0], v[:-1]])

        change = changed(alt, key0[0]) | changed(mach, key0[1])
        change |= changed(bleed, dem0[0]) | changed(off, dem0[1])
        if dT != key0[2]:
            change[0] = True
        fct = [(*key0, *fc_array(flight_condition(*key0), *dem0))]
        for k in np.flatnonzero(change).tolist():
            key = (float(alt[k]), float(mach[k]), dT)
            fct.append((*key, *fc_array(flight_condition(*key), bleed[k], off[k])))
        KT[:, K.K_KEY] = np.cumsum(change)
        # what the control sees at sample k: the key and fc the real engine holds (the trim's
        # fc until the first change)
        rows_before = np.concatenate([[0], KT[:-1, K.K_KEY]])
        fct_a = np.array(fct, dtype=np.float64)
        t2_of_row = fct_a[:, 3 + FC_TT].copy()
        t2_of_row[0] = float(sim.fc[FC_TT])
        self.air = np.column_stack(
            [fct_a[rows_before, 0], fct_a[rows_before, 1], t2_of_row[rows_before]]
        )
        self.FCT, self.TT, self.KT = fct_a, TT, KT

    def _misc(self, sc, controller, estimators, sensors, engine, act_dyn):
        """The run's ints (RI), the actuators' arrays, the outputs and the work arrays."""
        a = engine.arch
        names = sensors.names
        RI = np.full(K.RI_ACTS + 6, -1, dtype=np.int64)
        RI[K.RI_FN] = a.slot("Fn")
        RI[K.RI_SRC] = next((i for i, e in enumerate(estimators) if e.name == sc.thrust_signal), -1)
        if controller is not None:
            sigs = (controller.sig_n1, controller.sig_n2, controller.sig_p3, controller.sig_t5)
            for col, sig in zip((K.RI_N1, K.RI_N2, K.RI_P3, K.RI_T5), sigs):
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
                RI[K.RI_NONNEG + w] = int(not a.variables[a.actuator_slots[slot]].predicted)
        self.RI = RI
        self.ACTM = np.array([("Wf", "A8", "Wfab").index(nm) for nm in acts], dtype=np.int64)
        if act_dyn is not None:
            self.ACTR = (act_dyn.params, act_dyn.state)
        else:
            self.ACTR = (np.full(ACTUATORS.width, np.nan), np.full(ACTUATOR_STATE.width, np.nan))
        self.ACT = np.zeros(self.n + 1, dtype=np.int64)
        # room for EVENT_ROOM declarations or re-admissions per sensor and estimator
        nev = max(1, EVENT_ROOM * sum(len(e.sensor_names) for e in estimators))
        self.EVENTS = np.zeros((nev, K.FAULT_EVENT.width))
        self.NEV = np.zeros(1)
        self.RD = np.zeros((max(len(estimators), 1), K.REDESIGN.u + len(acts)))
        self.RS = np.zeros(K.RUN.width)
        self.HPC = np.zeros(len(a.health_names))
        self.info = np.zeros(K.INFO.width)
        mmax = max([len(e.sensor_names) for e in estimators] + [1])
        self.W = (
            np.zeros(len(names)),
            np.zeros(mmax),
            np.zeros(mmax),
            np.zeros(len(acts)),
            np.zeros(3),
            self.info,
        )

    def _control_tables(self, sc, c, engine):
        """The control's own arrays (or the open loop's), and its time-only inputs in TT."""
        TT, ts, air = self.TT, self.ts, self.air
        if c is None:
            CP = np.zeros(CONTROL.xs)
            CP[CONTROL.dt] = sc.dt_s
            TT[:, K.T_WF] = _profile(sc.wf, ts)
            if sc.a8 is not None:
                TT[:, K.T_OA8] = _profile(sc.a8, ts)
            elif "A8" in engine.arch.actuator_names:
                TT[:, K.T_OA8] = float(self.sim.engine.design_point.output("A8"))
            self.CTL = (CP, np.full(CONTROL_STATE.width, np.nan), np.zeros(CONTROL_IN.width))
            return
        self.CTL = (c.params, c.state, np.zeros(CONTROL_IN.width))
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

    def _engines(self, sim, estimators):
        """The engines (the real one, then each estimator's models) in one table; their
        buffers adopted into one concatenated buffer, which the kernel steps."""
        self.sims = [sim]
        self.est_engines = []
        for e in estimators:
            self.est_engines.append(len(self.sims))
            self.sims += e.models
        self.G = engine_tables(self.sims)  # the engines' state is the kernel's from now on
        self.EF = self.G[2]

    def _estimators(self, estimators, sensors):
        """The estimators' tables concatenated (their offsets shifted); each estimator adopts
        its slices of EP and ES: the kernel steps the estimators' own state."""
        names = sensors.names
        tables, esn, eps, ess = [], [], [], []
        op = os = 0
        for i, e in enumerate(estimators):
            T = e.table[0].copy()
            m = len(e.sensor_names)
            for col in L.EP_COLS:
                T[col] += op
            for col in L.ES_COLS:
                T[col] += os
            for col in L.ENG_COLS:
                if T[col] >= 0:
                    T[col] += self.est_engines[i]
            T[L.EI_SENS] = sum(len(x) for x in esn)
            esn.append([names.index(s) for s in e.sensor_names] + e.sensor_table[m:].tolist())
            tables.append(T)
            eps.append(e.params)
            ess.append(e.state)
            op += e.params.size
            os += e.state.size
        self.EI = np.array(tables, dtype=np.int64).reshape(len(tables), L.EI_COLS)
        # the optional kinds the kernel has (a copy of run_block per set of them: loop_kinds)
        self.KF = loop_flags(self.EI[:, L.EI_KIND].tolist())
        self.ESN = np.array([j for x in esn for j in x], dtype=np.int64)
        self.EP = np.concatenate(eps + [np.zeros(1)])
        self.ES = np.concatenate(ess + [np.zeros(1)])
        for i, e in enumerate(estimators):
            sl = slice(self.EI[i, L.EP_SCAL], self.EI[i, L.EP_SCAL] + e.params.size)
            ss = slice(self.EI[i, L.ES_SCAL], self.EI[i, L.ES_SCAL] + e.state.size)
            e.adopt(self.EP[sl], self.ES[ss])

    # ------------------------------------------------------------------ running
    def run(self, bar):
        """Run to the end (or the first error); returns (error or None, t reached)."""
        k, code = 0, K.OK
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
            k = int(self.RS[K.RUN.rows])  # the rows the kernel finished before the interrupt
            self._finish(k)
            t = float(self.ts[min(k, self.n)])
            return Interrupted(f"interrupted at t = {t:.2f} s"), t
        self._finish(k)
        t = float(self.ts[min(k, self.n)])
        if code == K.OK:
            return None, t
        return self._error(code, k), t

    def _block(self, k0, k1):
        G = self.G
        S = (self.EI, self.ESN, self.EP, self.ES)
        sens = self.sensors
        OUT = (self.res.table, self.ACT, self.EVENTS, self.NEV, self.RD, self.RS, self.HPC)
        return run_block(
            k0,
            k1,
            self.n,
            float(self.sc.dt_s),
            (self.TT, self.KT, self.HP, self.FCT, self.NZ),
            (sens.params, sens.state, sens.fault_table, sens.fault_rows),
            self.CTL,
            self.ACTR,
            self.RI,
            self.ACTM,
            G,
            S,
            OUT,
            self.ROWL,
            self.W,
            self.KF,
        )

    def _redesign(self):
        """The EKF gain redesigns the kernel asked for (with the inputs and flight condition of
        the update that asked): the estimator writes the new gain into its parameters, which the
        kernel uses from the next update on."""
        R = K.REDESIGN
        for i in np.flatnonzero(self.RD[: len(self.ests), R.asked]).tolist():
            row = int(self.RD[i, R.flight_row])
            fcr = self.FCT[row]
            flight = tuple(float(v) for v in fcr[:3]) + (
                float(fcr[3 + FC_BLEED]),
                float(fcr[3 + FC_OFFTAKE]),
            )
            self.ests[i].redesign(tuple(float(v) for v in self.RD[i, R.u :]), flight)
            self.RD[i, R.asked] = 0.0

    def _finish(self, rows):
        """The rows recorded; the engines' time and flight key, the estimators' state (the
        sensors', the control's, the actuators' and the engines' buffers are the kernel's)."""
        res = self.res
        res.n = rows
        res.active[:rows] = [ACTIVE_NAMES[c] for c in self.ACT[:rows].tolist()]
        sim = self.sim
        sim.last_iterations = int(self.RS[K.RUN.iterations])
        sim.last_evaluations = int(self.RS[K.RUN.evaluations])
        for i, e in enumerate(self.ests):  # the sensors the screening declared failed
            e.record_events(self.EVENTS, int(self.NEV[0]), index=i)

    def _error(self, code, k):
        """The exception the Python loop raises for the kernel's stop ``code`` at sample k."""
        info, F = self.info, K.INFO
        t = float(self.ts[k])
        if code in (K.ERR_SENSOR_TRUE, K.ERR_SENSOR_OUT):
            sn = self.sensors.sensors[int(info[F.who])]
            true = float(info[F.detail]) if code == K.ERR_SENSOR_TRUE else None
            return sn.nonfinite_error(t, true)
        if code in (K.ERR_EST_MODEL, K.ERR_EST_NONFINITE, K.ERR_EST_DIVERGED):
            return self._estimator_error(code)
        if code == K.ERR_EST_KIND:  # cannot be: self.KF has every kind of the run
            e = self.ests[int(info[F.who])]
            return RuntimeError(f"estimator {e.name}: the loop was compiled without its kind")
        if code == K.ERR_THRUST_SIGNAL:
            ThrustController.check_thrust_signal(float(info[F.who]))  # raises its ValueError
        sim = self.sim
        try:  # the engine's own checks raise the Python loop's errors
            if code == K.ERR_HEALTH:
                sim.set_health(self.HPC.copy())
            elif code == K.ERR_INPUT:
                sim.set_inputs(**{("wf", "a8", "wfab")[int(info[F.who])]: float(info[F.detail])})
        except EnvelopeError as exc:
            return exc
        st = int(info[F.status])
        return sim.surge_error(int(info[F.extra])) if st == 6 else sim.step_error(st)

    def _estimator_error(self, code):
        info, F = self.info, K.INFO
        e = self.ests[int(info[F.who])]
        if code == K.ERR_EST_MODEL:
            s = self.sims[int(info[F.detail])]
            st = int(info[F.status])
            exc = s.surge_error(int(info[F.extra])) if st == 6 else s.step_error(st)
            err = e.model_error(exc)
            err.__cause__ = exc
            return err
        if code == K.ERR_EST_NONFINITE:
            return e.nonfinite_error()
        return e.diverged_error(int(info[F.detail]), float(info[F.extra]))


def _noise_draws(sensors, n) -> np.ndarray:
    """Every sample's noise draws [n + 1, sensors], in the order the Python loop makes them
    (SensorSet.draws sample by sample)."""
    ss = sensors.sensors
    noisy = [s for s, sn in enumerate(ss) if sn.noisy]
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
                NZ[k] = sensors.draws()
    return NZ


def _profile(p, ts) -> np.ndarray:
    """A scenario profile at the times ts, as ``float(p(t))`` gives them."""
    if isinstance(p, Profile):
        if len(p.t) == 1:
            return np.full(ts.size, float(p.v[0]))
        return np.interp(ts, p.t, p.v)
    return np.array([float(p(t)) for t in ts.tolist()])
