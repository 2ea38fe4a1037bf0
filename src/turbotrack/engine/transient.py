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
from . import tstep as T
from .tstep_ptr import step as _step
from .soak import advance_metal
from .solver import STATUS_TEXT
from ..atmosphere import flight_condition
from ..errors import EnvelopeError, MatchingError, SurgeError
from ..health import health_vector

DT_DEFAULT = 0.02  # the paper's sample time [s]


class TransientError(MatchingError):
    """The matching solve failed during a transient step.

    Attributes: ``time`` [s] the simulated time at the start of the failed step, ``where`` a dict
    (alt_m, mach, N1_rpm, N2_rpm, Wf_kg_s, A8_m2, Wfab_kg_s), ``why`` the solver message,
    ``status`` the solver status code.
    """

    def __init__(self, message, time, where, why, status):
        super().__init__(message)
        self.time = time
        self.where = where
        self.why = why
        self.status = status

    def to_dict(self) -> dict:
        return {
            "type": type(self).__name__,
            "message": str(self),
            "time_s": self.time,
            "where": self.where,
            "why": self.why,
            "status": self.status,
        }


class TransientSurgeError(TransientError, SurgeError):
    """A transient step ended with a compressor beyond its surge line (the message names it)."""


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
        Heun sub-steps per step (the engine integrates at dt / substeps).
    method : str
        The integrator (:data:`turbotrack.engine.tstep.METHODS`; default
        :data:`turbotrack.engine.tstep.DEFAULT_METHOD`, read when the engine is made):
        ``"lintrap"`` (one cycle evaluation a step, see :mod:`turbotrack.engine.tstep`) or
        ``"heun"`` (the reference: Heun's method, every stage solved to ``tol``).
    tol, maxit :
        Newton tolerance (max-norm of the normalised residuals) and iteration limit per solve.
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
        self._info = np.zeros(2, dtype=np.int64)  # iterations, evaluations of the last step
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
        (o_n, o_x, o_u, o_fc, o_hp, o_out, o_j, o_g, o_xs, o_xl, o_xh, o_ps, *rest) = off
        self._N = fb[o_n : o_n + nsh]
        self._x = fb[o_x : o_x + nx]
        self._u = fb[o_u : o_u + nact]
        self._fc = fb[o_fc : o_fc + 6]
        self._hp = fb[o_hp : o_hp + nhp]
        self._out = fb[o_out : o_out + a.n_out]
        self._flags = fb[rest[5] : rest[5] + 3]
        alg = a.algebraic_slots
        fb[o_xs : o_xs + nf] = engine.xscale[alg]
        fb[o_xl : o_xl + nf] = engine.xlo[alg]
        fb[o_xh : o_xh + nf] = engine.xhi[alg]
        fb[o_ps : o_ps + len(pslots)] = engine.xscale[pslots]
        self._act = {n: i for i, n in enumerate(a.actuator_names)}
        self._x[:] = point.x
        self._N[:] = point.x[a.speed_slots]
        self._u[:] = point.u
        self._fc[:] = point.fc
        self._hp[:] = health_vector(point.health, a.health_names)
        self._out[:] = point.out
        self._fc_key = (point.alt_m, point.mach, point.dT_K)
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
            self._flags[2] = 0.0
        # surge lines: (compressor, R-line slot in out, R-line of the surge line)
        self._surge = [
            (e.name, a.slot(e.name + "_Rline"), float(d.prm[e.po + 4]))
            for e in a.elements_of("compressor")
        ]
        self.t = 0.0
        self.last_iterations = 0
        self.last_evaluations = 0

    # the public state arrays: views into the step's buffer (assigning copies into it)
    def _setter(name):
        def fset(self, value):
            getattr(self, name)[:] = value
            self._flags[2] = 0.0  # x/out no longer known to be a converged solution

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
        if key != self._fc_key:
            self.fc[:] = fc_array(flight_condition(*key))
            self._fc_key = key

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
        return self._fc_key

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
        alt, mach, dT = self._fc_key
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
        h = self.dt if dt is None else float(dt)
        info = self._info
        st = _step(
            self._fb, self._mb, self._tab, self._ix, h, self.substeps, self.tol, self.maxit, info
        )
        it, nev = int(info[0]), int(info[1])
        if st != 0:
            # the compiled step has restored N, x and out to the last good state
            raise self.step_error(st)
        self.last_iterations = it
        self.last_evaluations = nev
        out = self._out
        if self._soak:
            # the metal temperatures over the step (operator splitting: the gas path was
            # integrated at the metal temperatures of the step's start, the metal now follows
            # the gas of the step's end; the next step's first stage reuses this step's
            # converged solution, an O(dt / tau) lag of the heat flux, tau >= 0.5 s)
            x = self._x
            for so, tg, tau in self._soak:
                x[so] = advance_metal(x[so], out[tg], out[tau], h)
        for j, (_, slot, stall) in enumerate(self._surge):
            if out[slot] < stall:
                raise self.surge_error(j)
        self.t += h
        return it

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


EngineSimulator = TransientEngine

__all__ = [
    "TransientEngine",
    "EngineSimulator",
    "TransientError",
    "TransientSurgeError",
    "DT_DEFAULT",
]
