"""One engine in time: the Python wrapper of the compiled transient step.

:class:`TransientEngine` keeps the state of one simulated engine (spool speeds N1, N2 [rpm], the
warm-started algebraic unknowns and the kept Jacobian of the matching solve), its current inputs
(Wf [kg/s], A8 [m^2], Wfab [kg/s]), flight condition (H [m], Ma [-], dT [K]) and health (the 8
fractional modifiers), and advances it by a fixed step with
:mod:`turbotrack.engine.dynamics` (Heun's method, 2nd order; see that module for why it is
stable and accurate at the 0.02 s step). Inputs, flight condition and health may change between
steps; the flight-condition vector is rebuilt only when (H, Ma, dT) change.

The step itself is :func:`turbotrack.engine.tstep.tstep`, the same Heun integration with a tangent
predictor for the algebraic unknowns, no re-evaluation of an unchanged converged point, and all
state in one flat buffer (``N``, ``x``, ``u``, ``fc``, ``hp`` and ``out`` are views into it: change
them in place or by assignment, never rebind the views). Changing ``x`` or ``out`` in place between
steps is not detected; assign them (``sim.x = ...``) to make the next step re-evaluate.

A failed Newton solve raises :class:`TransientError` saying when (simulated time), where (flight
condition, speeds, inputs) and why (the solver's message); the engine keeps the last good state.

Example::

    engine = EngineModel()
    sim = TransientEngine(engine, engine.trim(0, 0, n1=0.9))
    sim.set_inputs(wf=1.2)
    for _ in range(100):
        sim.advance()
    print(sim.t, sim.N1, sim.output("FN"))
"""

from __future__ import annotations

import math

import numpy as np

from .design import fc_array
from . import layout as L
from . import tstep as T
from . import stepping as _stepping
from .stepping import EF, EN, FB_FLAGS, FBO, INFO, ITS, SOAK, SURGE, step_at_entry, table_addresses
from .solver import STATUS_TEXT
from ..atmosphere import flight_condition
from ..errors import EnvelopeError, TransientError, TransientSurgeError
from ..health import health_vector

_ITERATIONS = INFO.iterations


DT_DEFAULT = 0.02  # the paper's sample time [s]


class TransientEngine:
    """The state of one engine advanced at a fixed step.

    Parameters
    ----------
    engine : EngineModel
        The engine model (design data, maps, scales).
    point : OperatingPoint, optional
        The starting point (a trim); default the engine's design point. Its speeds, algebraic
        unknowns, inputs, flight condition and health become the initial state.
    dt : float
        Step [s] (default 0.02 s).
    substeps : int
        Sub-steps per step (the engine integrates at dt / substeps, either method).
    method : str
        The integrator (:data:`turbotrack.engine.tstep.METHODS`; default
        :data:`turbotrack.engine.tstep.DEFAULT_METHOD`, read when the engine is made):
        ``"lintrap"`` (the default: one solve a step on the kept Jacobian, about 1.6 cycle
        evaluations, see :mod:`turbotrack.engine.tstep`) or
        ``"heun"`` (the reference: Heun's method, every stage solved to ``tol``) or ``"lin1"``
        (the one-evaluation step: lintrap accepting an evaluation below ``tstep.ACCEPT_1``,
        3e-6, its residual carried into the next step's prediction; about 1.3 evaluations).
    tol, maxit :
        Newton tolerance (max-norm of the normalised residuals) and iteration limit per solve.
        ``lintrap`` accepts a step whose residual is below ``max(tol, tstep.LOOSE)`` (LOOSE
        3e-7: its error budget is set by it, not by ``tol``); ``heun`` solves to ``tol``.
        The default 1e-8 moves a PLA step response by < 3e-9 (N1, N2), < 3e-8 (T5) and < 2e-7
        (surge margins) relative to 1e-10, for two fewer cycle evaluations a step.
    """

    def __init__(
        self,
        engine,
        point=None,
        *,
        dt: float = DT_DEFAULT,
        substeps: int = 1,
        tol: float = 1e-8,
        maxit: int = 30,
        method: str | None = None,
    ):
        if point is None:
            point = engine.design_point
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= 0.5):
            raise EnvelopeError(f"dt = {dt!r} s is outside (0, 0.5] s")
        if not (isinstance(substeps, int) and 1 <= substeps <= 100):
            raise EnvelopeError(f"substeps = {substeps!r} must be an integer in [1, 100]")
        method = T.DEFAULT_METHOD if method is None else method
        if method not in T.METHODS:
            raise EnvelopeError(f"method = {method!r} must be one of {', '.join(T.METHODS)}")
        self.engine = engine
        self.method = method
        self.dt = float(dt)
        self.substeps = substeps
        self.tol = float(tol)
        self.maxit = int(maxit)
        a = engine.arch
        d = engine.data
        self.arch = a
        self._mb = d.mb
        self._tab = a.tab
        self._ix = T.index_lists(a)
        self._info = np.zeros(INFO.width)  # the last step's details (layout INFO)
        self._table = None  # the addresses of this engine as compiled code steps it
        self._table_arrays = None  # (engine_tables on its own buffer and floats)
        nx, nf = len(a.variables), len(a.algebraic_slots)
        pslots = [s.xo for s in a.shafts] + [
            i for i, v in enumerate(a.variables) if v.kind == "actuator" and v.predicted
        ]
        nact, nsh, nhp = len(a.actuator_slots), len(a.shafts), len(a.health_names)
        sizes = (nx, nf, len(pslots), a.n_out, nhp, nsh, nact)
        off = T.offsets(*sizes)
        # all state of the compiled step lives in one flat buffer (see engine/tstep.py); the
        # public arrays N, x, u, fc, hp, out are views into it
        fb = np.zeros(off[-1])
        fb[: len(sizes)] = sizes
        fb[T.H_METHOD] = T.METHODS.index(method)
        self._fb = fb
        self._views(fb)
        alg = a.algebraic_slots
        fb[off[FBO.xscale] : off[FBO.xscale] + nf] = engine.xscale[alg]
        fb[off[FBO.xlo] : off[FBO.xlo] + nf] = engine.xlo[alg]
        fb[off[FBO.xhi] : off[FBO.xhi] + nf] = engine.xhi[alg]
        fb[off[FBO.pscale] : off[FBO.pscale] + len(pslots)] = engine.xscale[pslots]
        self._act = {n: i for i, n in enumerate(a.actuator_names)}
        self._x[:] = point.x
        self._N[:] = point.x[a.speed_slots]
        self._u[:] = point.u
        self._fc[:] = point.fc
        self._hp[:] = health_vector(point.health, a.health_names)
        self._out[:] = point.out
        # the compiled step's floats (layout EF: step, tolerance, time, flight key)
        self.floats = np.array([self.dt, self.tol, 0.0, point.alt_m, point.mach, point.dT_K])
        # heat soak (turbotrack.engine.soak): (x slot of T_metal, out slot of the gas temperature,
        # out slot of the time constant); the metal starts in equilibrium with the trimmed gas
        self._soak = [
            (e.so, a.slot(e.name + "_Tgas"), a.slot(e.name + "_soak_tau"))
            for e in a.elements
            if e.so >= 0
        ]
        for so, tg, _ in self._soak:
            self._x[so] = self._out[tg] if point.x[so] <= 0.0 else point.x[so]
        if self._soak:
            self._flags[FB_FLAGS.converged] = 0.0
        # surge lines: (compressor, R-line slot in out, R-line of the surge line)
        self._surge = [
            (e.name, a.slot(e.name + "_Rline"), float(d.prm[e.po + e.kind.prm.index("r_stall")]))
            for e in a.elements_of("compressor")
        ]

    def _views(self, fb):
        """N, x, u, fc, hp, out and the flags as views of the buffer fb."""
        a = self.arch
        off = T.offsets(*(int(v) for v in fb[:7]))
        sizes = {"N": len(a.shafts), "x": len(a.variables), "u": len(a.actuator_slots)}
        sizes.update(fc=L.N_FC, hp=len(a.health_names), out=a.n_out, flags=FB_FLAGS.width)
        self._fb = fb
        self._table = None  # the buffer moved: the compiled table is rebuilt on the next step
        for name, size in sizes.items():
            o = off[getattr(FBO, name)]
            setattr(self, "_" + name, fb[o : o + size])

    # ------------------------------------------------------------------ the compiled state
    @property
    def buffer(self) -> np.ndarray:
        """The compiled step's state (one flat buffer; N, x, u, fc, hp, out are views of it)."""
        return self._fb

    @property
    def tables(self) -> tuple:
        """What the compiled step reads besides the buffer: (map blocks, element table, index
        lists)."""
        return self._mb, self._tab, self._ix

    @property
    def soak_slots(self) -> list:
        """Heat soak: (x slot of a metal temperature, out slot of its gas temperature, out slot
        of its time constant) per soaked element."""
        return list(self._soak)

    @property
    def surge_lines(self) -> list:
        """(compressor, out slot of its R-line, the R-line of its surge line) per compressor."""
        return list(self._surge)

    def adopt(self, buf: np.ndarray) -> None:
        """Move the state into ``buf`` (a float64 array of the buffer's size, e.g. a slice of a
        run's concatenated buffers) and keep it there: the engine's arrays become views of it,
        so a compiled loop that steps ``buf`` steps this engine."""
        buf[:] = self._fb
        self._views(buf)

    def adopt_floats(self, row: np.ndarray) -> None:
        """Move the time and flight key (layout EF) into ``row`` (a row of a run's engine
        floats) and keep them there."""
        row[:] = self.floats
        self.floats = row
        self._table = None

    t = property(
        lambda self: float(self.floats[EF.t]),
        lambda self, v: self.floats.__setitem__(EF.t, v),
        doc="Simulated time [s].",
    )

    # the public state arrays: views into the step's buffer (assigning copies into it)
    def _setter(name):
        def fset(self, value):
            getattr(self, name)[:] = value
            self._flags[FB_FLAGS.converged] = 0.0  # x/out no longer a converged solution

        return fset

    N = property(lambda self: self._N, _setter("_N"), doc="Shaft speeds [rpm].")
    x = property(lambda self: self._x, _setter("_x"), doc="Unknown vector (architecture order).")
    u = property(
        lambda self: self._u,
        _setter("_u"),
        doc="Actuators (fuel flows [kg/s], nozzle areas [m^2]; ``actuator_names``).",
    )
    fc = property(lambda self: self._fc, _setter("_fc"), doc="Flight-condition vector.")
    hp = property(lambda self: self._hp, _setter("_hp"), doc="Health modifiers.")
    out = property(lambda self: self._out, _setter("_out"), doc="Outputs (the registry's slots).")
    del _setter

    @property
    def actuator_names(self) -> tuple:
        return self.arch.actuator_names

    # ------------------------------------------------------------------ inputs
    def set_inputs(
        self, wf: float | None = None, a8: float | None = None, wfab: float | None = None, **others
    ) -> None:
        """Set the engine inputs held over the next step: wf [kg/s] main fuel, a8 [m^2] nozzle
        throat, wfab [kg/s] afterburner fuel (engines that have them), other actuators by name."""
        vals = dict(others)
        for name, v in (("Wf", wf), ("A8", a8), ("Wfab", wfab)):
            if v is not None:
                vals[name] = v
        for name, v in vals.items():
            if name not in self._act:
                if v == 0.0 and name == "Wfab":
                    continue
                raise EnvelopeError(
                    f"input {name} at t = {self.t:.3f} s: engine "
                    f"{self.arch.name!r} has no such actuator (actuators: "
                    f"{', '.join(self._act)})"
                )
            v = float(v)
            slot = self._act[name]
            nonneg = not self.arch.variables[self.arch.actuator_slots[slot]].predicted
            if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not nonneg):
                raise EnvelopeError(
                    f"input {name.lower()} = {v!r} at t = {self.t:.3f} s must be "
                    "finite and positive"
                )
            self.u[slot] = v

    def input(self, name: str) -> float:
        """The current value of actuator ``name``."""
        return float(self.u[self._act[name]])

    def set_flight_condition(self, alt_m: float, mach: float, dT_K: float = 0.0) -> None:
        """Set the flight condition (H [m], Ma [-], ISA offset [K]); rebuilt only on change."""
        key = (float(alt_m), float(mach), float(dT_K))
        if key != self.flight:
            self.fc[: L.FC_BLEED] = fc_array(flight_condition(*key))[: L.FC_BLEED]
            self.floats[EF.alt : EF.dT + 1] = key

    def set_demands(self, bleed_kg_s: float = L.NOMINAL, offtake_W: float = L.NOMINAL) -> None:
        """Set the runtime demands: customer bleed [kg/s] and power offtake [W] (below 0: the
        definition's nominal value); an engine that reads no such demand
        (``arch.demand_targets``) ignores it."""
        for v, name in ((bleed_kg_s, "customer bleed"), (offtake_W, "power offtake")):
            if not math.isfinite(v):
                raise EnvelopeError(f"{name} demand = {v!r} at t = {self.t:.3f} s must be finite")
        self.fc[L.FC_BLEED] = bleed_kg_s if bleed_kg_s >= 0.0 else L.NOMINAL
        self.fc[L.FC_OFFTAKE] = offtake_W if offtake_W >= 0.0 else L.NOMINAL

    @property
    def demands(self) -> tuple:
        """(customer bleed [kg/s], power offtake [W]) demanded (-1: the nominal values)."""
        return float(self.fc[L.FC_BLEED]), float(self.fc[L.FC_OFFTAKE])

    def set_health(self, health) -> None:
        """Set the health modifiers (a mapping name -> value or a vector in ``health_names``)."""
        n = len(self.arch.health_names)
        if isinstance(health, np.ndarray) and health.shape == (n,):
            if not np.all(np.isfinite(health)):
                raise EnvelopeError(f"non-finite health vector at t = {self.t:.3f} s")
            self.hp[:] = health
        else:
            self.hp[:] = health_vector(health, self.arch.health_names)

    @property
    def flight(self) -> tuple:
        """(alt_m, mach, dT_K) of the current flight condition."""
        return tuple(float(v) for v in self.floats[EF.alt : EF.dT + 1])

    # ------------------------------------------------------------------ state
    @property
    def N1(self) -> float:
        """Speed of the first shaft [rpm]."""
        return float(self.N[0])

    @property
    def N2(self) -> float:
        """Speed of the second shaft [rpm] (the first on a single-spool engine)."""
        return float(self.N[min(1, self.N.size - 1)])

    def output(self, name: str) -> float:
        """An output by its registry name (``'Fn'``, ``'fan_SM'``, ``'Tt5'``...; matched
        case-insensitively, so ``'FN'`` works)."""
        return float(self.out[self.arch.slot(name)])

    def station(self, s: str) -> dict:
        """Pt [Pa], Tt [K], W [kg/s], FAR [-] of station ``s`` at the current state."""
        return self.arch.station_dict(self.out, s)

    def where(self) -> dict:
        """The current flight condition, speeds and inputs (for diagnostics)."""
        alt, mach, dT = self.flight
        w = {"alt_m": alt, "mach": mach, "dT_K": dT}
        for sh, n in zip(self.arch.shafts, self.N):
            w[f"{sh.speed}_rpm"] = float(n)
        for name, v in zip(self.arch.actuator_names, self.u):
            w[f"{name}_{'kg_s' if name.startswith('W') else 'm2'}"] = float(v)
        return w

    @staticmethod
    def _state_text(w) -> str:
        parts = []
        for k, v in w.items():
            if k.endswith("_rpm"):
                parts.append(f"{k[:-4]} {v:.1f} rpm")
            elif k.endswith("_kg_s"):
                parts.append(f"{k[:-5]} {v:.4f} kg/s")
            elif k.endswith("_m2"):
                parts.append(f"{k[:-3]} {v:.4f} m2")
        return ", ".join(parts)

    # ------------------------------------------------------------------ stepping
    def advance(self, dt: float | None = None) -> int:
        """Advance by ``dt`` [s] (default the fixed step). Returns the Newton iterations used.

        Raises :class:`TransientError` when the matching fails (state left at the last good step).
        """
        table = self._table
        if table is None:
            table = self._own_table()
        step = _stepping.STEP_AT or step_at_entry()  # the compiled step's entry point
        if dt is None:
            st = step(table, 0)
        else:
            self.floats[EF.dt] = float(dt)
            try:
                st = step(table, 0)
            finally:
                self.floats[EF.dt] = self.dt
        if st != 0:
            if st != SURGE:
                # the compiled step has restored N, x and out to the last good state
                raise self.step_error(st)
            raise self.surge_error(int(self._info[INFO.extra]))  # the state is the surge point
        return int(self._info[_ITERATIONS])  # the step advanced t (floats)

    # the last step's solver counts (read from the step's info; compiled runs set them)
    def _count(k):
        def fset(self, v):
            self._info[k] = v

        return property(lambda self: int(self._info[k]), fset)

    last_iterations = _count(INFO.iterations)
    last_evaluations = _count(INFO.evaluations)
    del _count

    def _own_table(self):
        """This engine alone as compiled code steps it: the addresses of engine_tables' G on its
        own buffer and floats (:func:`turbotrack.engine.stepping.table_addresses`); G is kept
        alive with them, and both are dropped when the buffer or the floats move."""
        if self._table is None:
            self._table_arrays = engine_tables([self], adopt=False)
            self._table = table_addresses(self._table_arrays, self._info)
        return self._table

    def step_error(self, st: int) -> TransientError:
        """The error of a failed step with solver status ``st`` (the state at the last good
        step, as the compiled step leaves it)."""
        why = STATUS_TEXT[st] if st < len(STATUS_TEXT) else "non-finite or negative spool speed"
        w = self.where()
        state = self._state_text(w)
        return TransientError(
            f"transient step failed at t = {self.t:.3f} s (H {w['alt_m']:.0f} m, "
            f"Ma {w['mach']:.3f}, {state}): {why}",
            self.t,
            w,
            why,
            int(st),
        )

    def surge_error(self, j: int) -> TransientSurgeError:
        """The error of a step that left compressor ``j`` (in ``elements_of('compressor')``
        order) beyond its surge line (the state is the surge point)."""
        name, slot, stall = self._surge[j]
        w = self.where()
        why = f"the {name} crossed its surge line (R-line {self._out[slot]:.3f} < {stall:.2f})"
        return TransientSurgeError(
            f"transient step from t = {self.t:.3f} s (H {w['alt_m']:.0f} m, "
            f"Ma {w['mach']:.3f}, {self._state_text(w)}): {why}; the state is left at "
            "the surge point",
            self.t,
            w,
            why,
            6,
        )


def engine_tables(sims, adopt: bool = True) -> tuple:
    """The engines ``sims`` (TransientEngine) as compiled code steps them:
    ``(its, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL)`` (layouts :data:`EN`, :data:`EF`; ``its`` the
    int64[2] of a step's iterations and evaluations). Each engine adopts its slice of the
    concatenated buffer FB: stepping FB steps the engines. Their times and flight keys are
    in EF, which each engine adopts too (its ``t`` and ``flight`` are EF's)."""
    ENT = np.zeros((len(sims), EN.width), dtype=np.int64)
    EFT = np.zeros((len(sims), EF.width))
    parts, etab, estall = [[], [], [], []], [], []
    o = [0, 0, 0, 0]
    for e, s in enumerate(sims):
        for j, arr in enumerate((s.buffer, *s.tables)):
            ENT[e, (EN.fb, EN.mb, EN.tab, EN.ix)[j]] = o[j]
            ENT[e, (EN.nfb, EN.nmb, EN.ntab, EN.nix)[j]] = arr.size
            o[j] += arr.size
            parts[j].append(arr)
        ENT[e, EN.substeps], ENT[e, EN.maxit] = s.substeps, s.maxit
        ENT[e, EN.soak], ENT[e, EN.nsoak] = len(etab), len(s.soak_slots)
        for so, tg, tau in s.soak_slots:  # layout SOAK
            etab += [so, tg, tau]
            estall += [0.0] * SOAK.width
        ENT[e, EN.surge], ENT[e, EN.nsurge] = len(etab), len(s.surge_lines)
        for _, slot, stall in s.surge_lines:
            etab.append(slot)
            estall.append(stall)
        ENT[e, EN.fn] = s.arch.slot("Fn")
        EFT[e] = s.floats
    if adopt:
        FB = np.concatenate(parts[0])
        for e, s in enumerate(sims):
            s.adopt(FB[ENT[e, EN.fb] : ENT[e, EN.fb] + ENT[e, EN.nfb]])
            s.adopt_floats(EFT[e])
    else:  # one engine, on its own buffer and floats
        FB = sims[0].buffer
        EFT = sims[0].floats.reshape(1, EF.width)
    return (
        np.zeros(ITS.width, dtype=np.int64),
        ENT,
        EFT,
        FB,
        np.concatenate(parts[1]),
        np.concatenate(parts[2]).astype(np.int64),
        np.concatenate(parts[3]).astype(np.int64),
        np.array(etab, dtype=np.int64),
        np.array(estall, dtype=np.float64),
    )


EngineSimulator = TransientEngine

__all__ = [
    "TransientEngine",
    "EngineSimulator",
    "TransientError",
    "TransientSurgeError",
    "DT_DEFAULT",
]
