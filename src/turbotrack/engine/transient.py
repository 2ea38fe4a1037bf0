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

from . import layout as L
from .design import fc_array
from . import tstep as T
from .dynamics import FREE_TRANSIENT
from .solver import STATUS_TEXT
from ..atmosphere import flight_condition
from ..errors import EnvelopeError, MatchingError
from ..health import health_vector

DT_DEFAULT = 0.02  # the paper's sample time [s]
_tstep = T.tstep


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
        return {"type": type(self).__name__, "message": str(self), "time_s": self.time,
                "where": self.where, "why": self.why, "status": self.status}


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
    tol, maxit :
        Newton tolerance (max-norm of the normalised residuals) and iteration limit per solve.
        The default 1e-8 moves a PLA step response by < 3e-9 (N1, N2), < 3e-8 (T5) and < 2e-7
        (surge margins) relative to 1e-10, for two fewer cycle evaluations a step.
    """

    def __init__(self, engine, point=None, *, dt: float = DT_DEFAULT, substeps: int = 1,
                 tol: float = 1e-8, maxit: int = 30):
        if point is None:
            point = engine.design_point
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= 0.5):
            raise EnvelopeError(f"dt = {dt!r} s is outside (0, 0.5] s")
        if not (isinstance(substeps, int) and 1 <= substeps <= 100):
            raise EnvelopeError(f"substeps = {substeps!r} must be an integer in [1, 100]")
        self.engine = engine
        self.dt = float(dt)
        self.substeps = substeps
        self.tol = float(tol)
        self.maxit = int(maxit)
        d = engine.data
        self._prm = d.prm
        self._maps = d.maps
        # all state of the compiled step lives in one flat buffer (see engine/tstep.py); the
        # public arrays N, x, u, fc, hp, out are views into it
        fb = np.zeros(T.F_SIZE)
        self._fb = fb
        self._mb = T.pack_constants(d.prm, d.maps)
        self._N = fb[T.F_N:T.F_N + 2]
        self._x = fb[T.F_X:T.F_X + L.N_X]
        self._u = fb[T.F_U:T.F_U + L.N_U]
        self._fc = fb[T.F_FC:T.F_FC + L.N_FC]
        self._hp = fb[T.F_HP:T.F_HP + L.N_HEALTH]
        self._out = fb[T.F_OUT:T.F_OUT + L.N_OUT]
        self._flags = fb[T.F_FLAGS:T.F_FLAGS + 3]
        self._xscale = fb[T.F_XSCALE:T.F_XSCALE + 5]
        self._xlo = fb[T.F_XLO:T.F_XLO + 5]
        self._xhi = fb[T.F_XHI:T.F_XHI + 5]
        self._xscale[:] = engine.xscale[FREE_TRANSIENT]
        self._xlo[:] = engine.xlo[FREE_TRANSIENT]
        self._xhi[:] = engine.xhi[FREE_TRANSIENT]
        fb[T.F_PSCALE:T.F_PSCALE + T.NP] = (engine.xscale[L.X_N1], engine.xscale[L.X_N2],
                                            engine.xscale[L.X_WF], d.prm[L.P_D_A8])
        self._x[:] = point.x
        self._N[:] = (point.x[L.X_N1], point.x[L.X_N2])
        self._u[:] = point.u
        self._fc[:] = point.fc
        self._hp[:] = health_vector(point.health)
        self._out[:] = point.out
        self._fc_key = (point.alt_m, point.mach, point.dT_K)
        self.t = 0.0
        self.last_iterations = 0
        self.last_evaluations = 0

    # the public state arrays: views into the step's buffer (assigning copies into it)
    def _setter(name):
        def fset(self, value):
            getattr(self, name)[:] = value
            self._flags[2] = 0.0   # x/out no longer known to be a converged solution
        return fset

    N = property(lambda self: self._N, _setter("_N"), doc="Spool speeds N1, N2 [rpm].")
    x = property(lambda self: self._x, _setter("_x"), doc="Matching unknowns (layout X_*).")
    u = property(lambda self: self._u, _setter("_u"), doc="Inputs Wf [kg/s], A8 [m^2], Wfab [kg/s].")
    fc = property(lambda self: self._fc, _setter("_fc"), doc="Flight-condition vector.")
    hp = property(lambda self: self._hp, _setter("_hp"), doc="Health modifiers.")
    out = property(lambda self: self._out, _setter("_out"), doc="Outputs (layout O_*).")
    del _setter

    # ------------------------------------------------------------------ inputs
    def set_inputs(self, wf: float | None = None, a8: float | None = None,
                   wfab: float | None = None) -> None:
        """Set the engine inputs held over the next step: wf [kg/s], a8 [m^2], wfab [kg/s]."""
        for slot, name, v in ((L.U_WF, "wf", wf), (L.U_A8, "a8", a8), (L.U_WFAB, "wfab", wfab)):
            if v is None:
                continue
            v = float(v)
            if not math.isfinite(v) or v < 0.0 or (v == 0.0 and slot != L.U_WFAB):
                raise EnvelopeError(f"input {name} = {v!r} at t = {self.t:.3f} s must be finite "
                                    "and positive")
            self.u[slot] = v

    def set_flight_condition(self, alt_m: float, mach: float, dT_K: float = 0.0) -> None:
        """Set the flight condition (H [m], Ma [-], ISA offset [K]); rebuilt only on change."""
        key = (float(alt_m), float(mach), float(dT_K))
        if key != self._fc_key:
            self.fc[:] = fc_array(flight_condition(*key))
            self._fc_key = key

    def set_health(self, health) -> None:
        """Set the 8 health modifiers (a mapping name -> value or an 8-vector)."""
        if isinstance(health, np.ndarray) and health.shape == (L.N_HEALTH,):
            if not np.all(np.isfinite(health)):
                raise EnvelopeError(f"non-finite health vector at t = {self.t:.3f} s")
            self.hp[:] = health
        else:
            self.hp[:] = health_vector(health)

    @property
    def flight(self) -> tuple:
        """(alt_m, mach, dT_K) of the current flight condition."""
        return self._fc_key

    # ------------------------------------------------------------------ state
    @property
    def N1(self) -> float:
        """Fan spool speed [rpm]."""
        return float(self.N[0])

    @property
    def N2(self) -> float:
        """Core spool speed [rpm]."""
        return float(self.N[1])

    def output(self, name: str) -> float:
        """A scalar output by its layout name (``'FN'``, ``'FAN_SM'``, ``'T_RANGE'``...)."""
        key = name.upper()
        if key not in L.OUT_NAMES:
            raise KeyError(f"unknown output {name!r}")
        return float(self.out[getattr(L, "O_" + key)])

    def station(self, s: str) -> dict:
        """Pt [Pa], Tt [K], W [kg/s], FAR [-] of station ``s`` at the current state."""
        return L.station_dict(self.out, s)

    def where(self) -> dict:
        """The current flight condition, speeds and inputs (for diagnostics)."""
        alt, mach, dT = self._fc_key
        return {"alt_m": alt, "mach": mach, "dT_K": dT, "N1_rpm": self.N1, "N2_rpm": self.N2,
                "Wf_kg_s": float(self.u[L.U_WF]), "A8_m2": float(self.u[L.U_A8]),
                "Wfab_kg_s": float(self.u[L.U_WFAB])}

    # ------------------------------------------------------------------ stepping
    def advance(self, dt: float | None = None) -> int:
        """Advance by ``dt`` [s] (default the fixed step). Returns the Newton iterations used.

        Raises :class:`TransientError` when the matching fails (state left at the last good step).
        """
        h = self.dt if dt is None else float(dt)
        st, it, nev = _tstep(self._fb, self._mb, h, self.substeps, self.tol, self.maxit)
        if st != 0:
            # the compiled step has restored N, x and out to the last good state
            why = STATUS_TEXT[st] if st < len(STATUS_TEXT) else "non-finite or negative spool speed"
            w = self.where()
            raise TransientError(
                f"transient step failed at t = {self.t:.3f} s (H {w['alt_m']:.0f} m, "
                f"Ma {w['mach']:.3f}, N1 {w['N1_rpm']:.1f} rpm, N2 {w['N2_rpm']:.1f} rpm, "
                f"Wf {w['Wf_kg_s']:.4f} kg/s, A8 {w['A8_m2']:.4f} m2, "
                f"Wfab {w['Wfab_kg_s']:.4f} kg/s): {why}", self.t, w, why, int(st))
        self.t += h
        self.last_iterations = it
        self.last_evaluations = nev
        return it


EngineSimulator = TransientEngine

__all__ = ["TransientEngine", "EngineSimulator", "TransientError", "DT_DEFAULT"]
