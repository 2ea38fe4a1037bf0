"""The engine model: design, steady-state trim and labelled operating points (Python layer).

The compiled kernels (the element interpreter, the solver) work on flat arrays laid out by the
engine's architecture (:mod:`turbotrack.engine.arch`); this module sizes the engine from its
definition, validates the inputs, runs the Newton solver on named unknowns and residuals and turns
its output into an :class:`OperatingPoint` whose outputs are read by name.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import layout as L
from . import map_shape as map_shape_mod
from .arch import Architecture
from .definition import EngineDefinition, load_engine
from .design import DesignData, fc_array, size_engine
from .solver import STATUS_TEXT, newton_packed
from ..atmosphere import flight_condition
from ..errors import EnvelopeError, MatchingError, OffMapError, OffMapWarning, SurgeError
from ..health import health_dict, health_vector
from ..maps import describe_offmap

# How far beyond a map's table a converged point may read, as a fraction of the axis span: within
# it the point is returned with an OffMapWarning (the maps extend linearly, C1 across the edge);
# beyond it the trim fails with OffMapError (the extrapolation no longer describes the machine).
OFFMAP_MARGIN = 0.10
# A converged point whose mass flow or total pressure at some station exceeds this multiple of
# the design value is far from anything the maps were scaled for (a sea-level Ma 2.5 point, say):
# it is returned with a diagnostic naming the station and the ratio.
FAR_BEYOND_DESIGN = 2.0


@dataclass(frozen=True)
class SolverResult:
    """How a matching solve went."""

    converged: bool
    status: int
    message: str
    iterations: int
    residual_norm: float  # max-norm of the normalised residuals [-]
    evaluations: int
    residuals: dict  # name -> normalised residual [-]
    diagnostics: tuple = ()  # off-map readings and other remarks (text)


@dataclass(frozen=True)
class OperatingPoint:
    """A matched steady operating point, labelled. Units: SI, speeds in rpm.

    Every output of the engine's registry is an attribute (``p.Fn``, ``p.Tt4``, ``p.fan_SM``;
    names are also matched case-insensitively, so ``p.FN`` works); :meth:`output` reads one by name
    and ``dir(p)`` lists them.
    """

    alt_m: float
    mach: float
    dT_K: float
    health: dict
    x: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    fc: np.ndarray = field(repr=False)
    out: np.ndarray = field(repr=False)
    solver: SolverResult = field(repr=False)
    arch: Architecture = field(repr=False, default=None)

    def __getattr__(self, name):
        if name.startswith("_") or name in ("arch",):
            raise AttributeError(name)
        try:
            return float(self.out[self.arch.slot(name)])
        except KeyError:
            raise AttributeError(name) from None

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.arch.outputs) | set(self.arch.aliases))

    def output(self, name: str) -> float:
        """The output ``name`` of the registry (see :meth:`EngineModel.outputs`)."""
        return float(self.out[self.arch.slot(name)])

    def station(self, s: str) -> dict:
        """Pt [Pa], Tt [K], W [kg/s], FAR [-] of station ``s`` ('2', '21', '3', ..., '6c', '8')."""
        return self.arch.station_dict(self.out, s)

    def _repr_html_(self) -> str:
        from ..reprs import point_html

        return point_html(self)

    @property
    def T4(self) -> float:
        """Exit total temperature of the (first) burner [K]."""
        return self.station(self.arch.elements_of("burner")[0].st_out[0])["Tt_K"]

    def to_dict(self) -> dict:
        """The JSON form (the CLI's ``--json``)."""
        a = self.arch
        o = self.out
        f = lambda name: float(o[a.slot(name)])  # noqa: E731
        burner = a.elements_of("burner")[0]
        inlet = a.elements_of("inlet")[0]
        d = {
            "converged": self.solver.converged,
            "iterations": self.solver.iterations,
            "residual_norm": self.solver.residual_norm,
            "message": self.solver.message,
            "diagnostics": list(self.solver.diagnostics),
            "alt_m": self.alt_m,
            "mach": self.mach,
            "dT_K": self.dT_K,
            "health": self.health,
            "Fn_N": f("Fn"),
            "Fg_N": f("Fg"),
            "ram_drag_N": f("ram_drag"),
            "Wf_kg_s": f(burner.name + "_Wf"),
            "TSFC_kg_N_s": f("TSFC") if math.isfinite(f("TSFC")) else None,
            "negative_thrust": bool(f("Fn") <= 0.0),
        }
        for e in a.elements_of("afterburner"):
            d["Wfab_kg_s"] = f(e.name + "_Wf")
        for e in a.elements_of("nozzle"):
            if e.actuator_name:
                d[f"{e.actuator_name}_m2"] = f(f"A{e.st_out[0]}")
        if "BPR" in a.aliases or "BPR" in a.outputs:
            d["BPR"] = f("BPR")
        d[f"W{inlet.st_out[0]}_kg_s"] = self.station(inlet.st_out[0])["W_kg_s"]
        for sh in a.shafts:
            d[f"{sh.speed}_rpm"] = f(sh.speed)
        d[f"T{burner.st_out[0]}_K"] = self.station(burner.st_out[0])["Tt_K"]
        for e in a.elements:
            n = e.name
            if e.kind.type == "compressor":
                d[n] = {
                    "PR": f(n + "_PR"),
                    "eff": f(n + "_eff"),
                    "Nc_map": f(n + "_Nc"),
                    "Rline": f(n + "_Rline"),
                    "surge_margin": f(n + "_SM"),
                    "power_W": f(n + "_pwr"),
                }
            elif e.kind.type == "turbine":
                d[n] = {
                    "PR": f(n + "_PR"),
                    "eff": f(n + "_eff"),
                    "Np_map_pct": f(n + "_Np"),
                    "power_W": f(n + "_pwr"),
                }
            elif e.kind.type == "nozzle":
                s = e.st_out[0]
                d[n] = {
                    "choked": bool(f(n + "_choked") > 0.5),
                    f"Ps{s}_Pa": f(f"Ps{s}"),
                    f"V{s}_m_s": f(f"V{s}"),
                    "Fg_N": f(n + "_Fg"),
                }
            elif e.kind.type == "mixer":
                c, b, s = e.st_in[0], e.st_in[1], e.st_out[0]
                d[n] = {
                    f"M{c}": f(f"M{c}"),
                    f"M{b}": f(f"M{b}"),
                    f"M{s}": f(f"M{s}"),
                    f"Ps{c}_Pa": f(f"Ps{c}"),
                    f"Ps{b}_Pa": f(f"Ps{b}"),
                }
        d["stations"] = {s: self.station(s) for s in a.stations}
        d["architecture"] = a.describe()
        return d


class EngineModel:
    """The nonlinear component-level model of one engine.

    Parameters
    ----------
    definition : EngineDefinition, str, Path or None
        The engine: a loaded definition, a packaged engine's name (``'reference'``,
        ``'turbojet'``, ``'hbtf'``, ``'reference-real'``) or a TOML path; ``None`` is the packaged
        reference engine.
    effects : None, "all", "none" or a list of names
        Keep only these of the definition's effects on (:mod:`turbotrack.engine.effects`);
        ``"none"`` is the lean onboard model of the definition.
    """

    def __init__(self, definition: EngineDefinition | str | None = None, effects=None):
        if not isinstance(definition, EngineDefinition):
            definition = load_engine(definition, effects=effects)
        elif effects is not None:
            definition = definition.with_effects(effects)
        self.definition = definition
        self.arch: Architecture = definition.arch
        self.data: DesignData = size_engine(self.arch)
        a, d = self.arch, self.data
        main_wf = d.x[a.x_index(a.elements_of("burner")[0].actuator_name)]
        n = len(a.variables)
        self.xscale, self.xlo, self.xhi = np.zeros(n), np.zeros(n), np.zeros(n)
        for i, v in enumerate(a.variables):
            ref = d.x[i]
            if v.kind == "actuator" and not v.predicted:
                ref = main_wf  # afterburner fuel: scaled by the main fuel flow
            elif v.kind == "soak":
                ref = 1000.0  # metal temperatures [K]: held by the solver, never solved for
            self.xscale[i] = ref
            self.xlo[i] = v.lo * ref if v.lo_rel else v.lo
            self.xhi[i] = v.hi * ref if v.hi_rel else v.hi
        self.health_names = a.health_names
        self.fuel_slot = a.x_index(a.elements_of("burner")[0].actuator_name)
        self._res_slots = a.residual_slots
        # what every trim needs, looked up once
        self._speeds = [int(i) for i in a.speed_slots]
        self._alg = [int(i) for i in a.algebraic_slots]
        self._other_acts = [int(i) for i in a.actuator_slots if i != self.fuel_slot]
        self._t4_slot = a.station_slot(a.elements_of("burner")[0].st_out[0], L.STT)
        self._t5_slot = a.station_slot("5", L.STT) if "5" in a.stations else -1
        self._offmap_spec = [
            (
                e.name,
                a.slot(e.name + "_offmap"),
                e.kind.turbomachine,
                a.slot(e.name + ("_Nc" if e.kind.turbomachine == "compressor" else "_Np")),
                a.slot(e.name + ("_Rline" if e.kind.turbomachine == "compressor" else "_PR")),
                e.po + 2,
            )
            for e in a.elements
            if e.kind.turbomachine
        ]
        self._surge_spec = [
            (e.name, a.slot(e.name + "_Rline"), float(d.prm[e.po + 4]))
            for e in a.elements_of("compressor")
        ]
        self.design_point = self._point(
            d.x.copy(),
            d.fc.copy(),
            np.zeros(len(a.health_names)),
            d.out.copy(),
            a.design["alt_m"],
            a.design["mach"],
            a.design["dT_K"],
            SolverResult(
                True,
                0,
                "design point (sized)",
                0,
                float(np.max(np.abs(d.out[self._res_slots]))),
                1,
                self._residual_dict(d.out),
            ),
        )
        st = [a.station_slot(s_, 0) for s_ in a.stations]
        self._st_w = np.array(st, dtype=np.int64) + L.SW
        self._st_p = np.array(st, dtype=np.int64) + L.SPT
        self._design_w = d.out[self._st_w].copy()
        self._design_p = d.out[self._st_p].copy()
        inlet = next(e for e in a.elements if e.kind.type == "inlet")
        self._pt0_slot = a.station_slot(inlet.st_in[0], L.SPT)

    # ------------------------------------------------------------------ public API
    @property
    def name(self) -> str:
        return self.definition.name

    def __repr__(self) -> str:
        a = self.arch
        return f"<EngineModel {self.name}: {len(a.elements)} elements, {len(a.shafts)} shafts>"

    def _repr_html_(self) -> str:
        from ..reprs import engine_html

        return engine_html(self)

    def sweep(self, n1=None, **kw):
        """Trims over ``n1`` (fractions of design N1, default 0.6 to 1.0 in 9 points) at one
        flight condition, as a pandas DataFrame indexed by ``n1`` (see
        :func:`turbotrack.engine.sweep.sweep`: ``alt_m``, ``mach``, ``dT_K``, ``health``,
        ``outputs``)."""
        from .sweep import DEFAULT_N1, sweep

        return sweep(self, DEFAULT_N1 if n1 is None else n1, **kw)

    def outputs(self) -> list:
        """The output registry: [(name, unit, description)] in slot order."""
        return [
            (o.name, o.unit, o.description)
            for o in sorted(self.arch.outputs.values(), key=lambda o: o.slot)
        ]

    def slot(self, name: str) -> int:
        """Index in ``out`` of the output ``name`` (for compiled consumers)."""
        return self.arch.slot(name)

    @property
    def maps(self):
        """The compiled map tuple."""
        return self.data.maps

    @property
    def map_shape(self):
        """The map-shape error this engine has (:mod:`turbotrack.engine.map_shape`): (seed,
        flow_std, eff_std) as :meth:`set_map_shape` gave it, or None. Like a scatter, the
        definition's ``[map_shape]`` is a property of one serial: a run gives it to its real
        engine (turbotrack.simulation.runner), a model of the definition does not have it."""
        return getattr(self, "_map_shape", None)

    def set_map_shape(self, seed=None, flow_std: float = 0.0, eff_std: float = 0.0) -> None:
        """Give this engine the map-shape error of serial ``seed`` at the amplitudes (1-sigma at
        the maps' corners: corrected flow [-], efficiency [-, 0.005 = 0.5 points]); ``seed`` None
        removes it. Rewrites the parameter arrays only (no resizing; the compiled code is the
        same): trims and TransientEngines made afterwards see it. The design point stays the
        undistorted engine's."""
        if seed is not None:
            seed, flow_std, eff_std = map_shape_mod.check_amplitudes(
                seed, flow_std, eff_std, "set_map_shape:", EnvelopeError
            )
        self.data = map_shape_mod.apply(self.arch, self.data, seed, flow_std, eff_std)
        self._map_shape = None if seed is None else (seed, flow_std, eff_std)

    def with_map_shape(self, seed=None, flow_std: float = 0.0, eff_std: float = 0.0):
        """A copy of this engine with the map-shape error of :meth:`set_map_shape` (this one
        unchanged; the copy shares its definition, maps and scales)."""
        other = copy.copy(self)
        other.set_map_shape(seed, flow_std, eff_std)
        return other

    @property
    def soak_factors(self):
        """The thermal scatter this engine has (effect ``soak_scatter``,
        :func:`turbotrack.engine.effects.soak_tau_factors`): {element: factor of its
        ``soak_tau_s``} as :meth:`set_soak_factors` gave it, or None. Like the map-shape error a
        property of one serial: a run gives it to its real engine."""
        return getattr(self, "_soak_factors", None)

    def set_soak_factors(self, factors=None) -> None:
        """Give this engine's soaking elements the time constants ``soak_tau_s`` times
        ``factors`` ({element: factor > 0}; None: the definition's). Rewrites the heat soak's
        ``soak_hA`` parameters only (:func:`turbotrack.engine.soak.apply_factors`): the trims are
        the same, transients made afterwards see it."""
        from . import soak

        if factors is not None:
            factors = soak.check_factors(self.arch, factors, "set_soak_factors:")
        self.data = soak.apply_factors(self.arch, self.data, factors)
        self._soak_factors = factors or None

    def with_soak_factors(self, factors=None):
        """A copy of this engine with the thermal scatter of :meth:`set_soak_factors` (this one
        unchanged)."""
        other = copy.copy(self)
        other.set_soak_factors(factors)
        return other

    def trim(
        self,
        alt_m: float = 0.0,
        mach: float = 0.0,
        dT_K: float = 0.0,
        *,
        wf: float | None = None,
        a8: float | None = None,
        wfab: float = 0.0,
        n1: float | None = None,
        n2: float | None = None,
        t4: float | None = None,
        t5: float | None = None,
        fn: float | None = None,
        health=None,
        guess: OperatingPoint | None = None,
        tol: float = 1e-10,
        maxit: int = 60,
        check: bool = True,
        inputs: dict | None = None,
        bleed_kg_s: float | None = None,
        offtake_kW: float | None = None,
    ) -> OperatingPoint:
        """A steady operating point.

        Driven either by the inputs (``wf`` [kg/s] main fuel flow) or by one target: ``n1`` or
        ``n2`` [fraction of the design speed of the first or second shaft], ``t4`` [K] burner exit
        or ``t5`` [K] station-5 temperature, or ``fn`` [N] net thrust (then the fuel flow is
        solved). ``a8`` [m^2] nozzle throat area (default the design value; engines with a variable
        nozzle), ``wfab`` [kg/s] afterburner fuel, ``inputs`` other actuators by name, ``health`` a
        mapping of the engine's modifiers, ``guess`` a neighbouring point to start from (warm
        start), ``bleed_kg_s`` [kg/s] and ``offtake_kW`` [kW] the customer bleed and power offtake
        demands (default the definition's nominal values; an engine without effect ``demands``
        ignores them, see ``arch.demand_targets``). Raises :class:`MatchingError` when the solve
        fails, :class:`SurgeError` when the point is beyond a surge line, :class:`EnvelopeError` on bad input; warns
        :class:`OffMapWarning` when a map is read outside its table.
        """
        fc_obj = flight_condition(alt_m, mach, dT_K)
        fc = fc_array(fc_obj, *_demands(bleed_kg_s, offtake_kW))
        a = self.arch
        hp = health_vector(health, a.health_names)
        targets = [
            k
            for k, v in (("wf", wf), ("n1", n1), ("n2", n2), ("t4", t4), ("t5", t5), ("fn", fn))
            if v is not None
        ]
        if len(targets) != 1:
            raise EnvelopeError(
                "give exactly one of wf (fuel flow), n1, n2, t4, t5 or fn "
                f"(got {', '.join(targets) or 'none'})"
            )
        if n1 is not None:  # bounded before the guess uses it (1e308 would overflow)
            n1 = _positive("n1", n1, 0.1, 1.3)
        x = guess.x.copy() if guess is not None else self._generic_guess(fc, n1)
        self._set_actuators(x, inputs, a8, wfab)
        free, target_slot, target, tscale = self._free_unknowns(x, wf, n1, n2, t4, t5, fn, fc)
        out = np.zeros(a.n_out)
        status, it, norm, nev, x, out = self._trim_solve(
            x, free, target_slot, target, tscale, fc, hp, out, tol, maxit, guess is not None
        )
        solver = SolverResult(
            status == 0,
            status,
            STATUS_TEXT[status],
            int(it),
            float(norm),
            int(nev),
            self._residual_dict(out),
            tuple(self._diagnostics(out)),
        )
        point = self._point(x, fc, hp, out, alt_m, mach, dT_K, solver)
        if check:
            self._check(point)
        return point

    def _set_actuators(self, x, inputs, a8, wfab):
        """The trim's settable actuators (other than the fuel flow) into x, checked."""
        a, d = self.arch, self.data
        acts = dict(inputs or {})
        if a8 is not None:
            acts["A8"] = a8
        if wfab:
            acts["Wfab"] = wfab
        for i in self._other_acts:
            x[i] = d.x[i]
        for name, v in acts.items():
            try:
                i = a.x_index(name)
            except KeyError:
                raise EnvelopeError(
                    f"engine {a.name!r} has no actuator {name!r} (actuators: "
                    f"{', '.join(a.actuator_names)})"
                ) from None
            var = a.variables[i]
            if var.kind != "actuator" or i == self.fuel_slot:
                raise EnvelopeError(
                    f"{name!r} is not a settable input here (actuators: "
                    f"{', '.join(n for n in a.actuator_names if n != a.variables[self.fuel_slot].name)})"
                )
            if var.predicted:
                x[i] = _positive(name.lower(), v, 0.1 * d.x[i], 5 * d.x[i])
            else:
                x[i] = _positive(name.lower(), v, 0.0, 10.0 * d.x[self.fuel_slot], allow_zero=True)

    def _free_unknowns(self, x, wf, n1, n2, t4, t5, fn, fc):
        """The unknowns the trim solves and its target residual (slot, value, scale) for the one
        given driver; a fixed speed or fuel flow goes into x."""
        a, d = self.arch, self.data
        speeds = self._speeds
        alg = self._alg
        fs = self.fuel_slot
        target_slot, target, tscale = -1, 0.0, 1.0
        if wf is not None:
            x[fs] = _positive("wf", wf, 1e-4 * d.x[fs], 6.0 * d.x[fs])
            free = speeds + alg
        elif n1 is not None:
            x[speeds[0]] = _positive("n1", n1, 0.1, 1.3) * d.x[speeds[0]]
            free = speeds[1:] + alg + [fs]
        elif n2 is not None:
            if len(speeds) < 2:
                raise EnvelopeError(f"n2: engine {a.name!r} has one shaft (use n1)")
            x[speeds[1]] = _positive("n2", n2, 0.2, 1.3) * d.x[speeds[1]]
            free = [speeds[0]] + speeds[2:] + alg + [fs]
        else:
            free = speeds + alg + [fs]
            target_slot, target, tscale = self._target(t4, t5, fn, fc)
        return np.array(free, dtype=np.int64), target_slot, target, tscale

    def _target(self, t4, t5, fn, fc):
        """(slot, value, scale) of the trim's temperature or thrust target at flight condition
        ``fc``."""
        a, d = self.arch, self.data
        t4_slot = self._t4_slot
        if t4 is not None:
            t4 = _positive("t4", t4, 700.0, 2300.0)
            return t4_slot, t4, d.out[t4_slot]
        if t5 is not None:
            if self._t5_slot < 0:
                raise EnvelopeError(f"t5: engine {a.name!r} has no station 5")
            t5 = _positive("t5", t5, 400.0, 2000.0)
            return self._t5_slot, t5, d.out[t4_slot]
        # relative to the envelope: a cruise-designed engine makes several times its design
        # thrust at sea level; the design thrust scaled by the inlet total pressure (thrust at a
        # corrected power setting goes with it), never tighter than 3x the design thrust
        k = fc[L.FC_PT] / d.fc[L.FC_PT]
        fn = _positive("fn", fn, 0.01 * d.Fn * min(1.0, k), 3.0 * d.Fn * max(1.0, k))
        return L.G_FN, fn, d.Fn

    def _trim_solve(self, x, free, target_slot, target, tscale, fc, hp, out, tol, maxit, warm):
        """The trim's solve: from a warm start one Jacobian then Broyden updates (a fresh
        Jacobian every iteration from the same start if that fails), else fresh Jacobians with
        a continuation from the design point on failure. Returns (status, iterations, norm,
        evaluations, x, out)."""
        if warm:
            x0 = x.copy()
            status, it, norm, nev = self._solve(
                x, free, target_slot, target, tscale, fc, hp, out, tol, maxit, jac_mode=1
            )
            if status != 0:
                x[:] = x0
                status, it2, norm, nev2 = self._solve(
                    x, free, target_slot, target, tscale, fc, hp, out, tol, maxit
                )
                it, nev = it + it2, nev + nev2
            return status, it, norm, nev, x, out
        status, it, norm, nev = self._solve(
            x, free, target_slot, target, tscale, fc, hp, out, tol, maxit
        )
        if status != 0:
            return self._continuation(
                x, free, target_slot, target, tscale, fc, hp, tol, maxit, it, nev
            )
        return status, it, norm, nev, x, out

    def design_areas(self) -> dict:
        """Areas sized at design [m^2]: mixer entries and mixed stream, nozzle throats (and exits)."""
        res = {}
        for e in self.arch.elements:
            ex = self.data.extra.get(e.name, {})
            if e.kind.type == "mixer":
                c, b, s = e.st_in[0], e.st_in[1], e.st_out[0]
                res.update({f"A{c}": ex["A_core"], f"A{b}": ex["A_bypass"], f"A{s}": ex["A_out"]})
            elif e.kind.type == "nozzle":
                res[f"A{e.st_out[0]}"] = ex["A_throat"]
                if e.p["kind"] != "convergent":
                    res[f"A{e.st_out[0]}_exit"] = ex["A_exit"]
        return {k: float(v) for k, v in res.items()}

    def map_scalars(self) -> dict:
        """The map scalars computed at design, per turbomachine."""
        p = self.data.prm
        return {
            e.name: {
                k.replace("s_", "s"): float(p[e.po + j])
                for j, k in enumerate(e.kind.prm)
                if k.startswith("s_")
            }
            for e in self.arch.elements
            if e.kind.turbomachine
        }

    # ------------------------------------------------------------------ internals
    def _solve(self, x, free, target_slot, target, tscale, fc, hp, out, tol, maxit, jac_mode=0):
        n = free.size
        J = np.zeros((n, n))
        return newton_packed(
            x,
            free,
            self.xscale[free],
            self.xlo[free],
            self.xhi[free],
            self._res_slots,
            target_slot,
            target,
            tscale,
            fc,
            hp,
            self.data.mb,
            self.arch.tab,
            out,
            J,
            tol,
            maxit,
            0.2,
            jac_mode,
        )

    def _generic_guess(self, fc, n1):
        """Design unknowns moved to the corrected speed of the request (a cold start)."""
        d = self.data
        x = d.x.copy()
        theta = math.sqrt(fc[L.FC_TT] / d.fc[L.FC_TT])
        if n1 is not None:
            nc = n1 / theta
            for i in self.arch.speed_slots[1:]:
                x[i] = d.x[i] * theta * (nc**0.45)
            x[self.fuel_slot] = (
                d.x[self.fuel_slot] * (nc**3) * (fc[L.FC_PT] / d.fc[L.FC_PT]) * theta
            )
        return x

    def _continuation(
        self, x_fail, free, target_slot, target, tscale, fc, hp, tol, maxit, it0, nev0
    ):
        """March from the design point to the request in small steps (homotopy on the flight
        condition, the target and the inputs), each solve warm-started from the previous one."""
        d = self.data
        it_tot, nev_tot = it0, nev0
        x = d.x.copy()
        out = np.zeros(self.arch.n_out)
        x_goal = x_fail.copy()
        design_target = d.out[target_slot] if target_slot >= 0 else 0.0
        status, norm = 1, math.inf
        fixed = [i for i in range(x.size) if i not in free]
        for k in range(1, 41):
            s = k / 40.0
            fck = d.fc + s * (fc - d.fc)
            fck[L.FC_BLEED :] = fc[L.FC_BLEED :]  # the demands: the target's (-1 nominal)
            for i in fixed:
                x[i] = d.x[i] + s * (x_goal[i] - d.x[i])
            tk = design_target + s * (target - design_target)
            hk = s * hp
            status, it, norm, nev = self._solve(
                x, free, target_slot, tk, tscale, fck, hk, out, tol, maxit
            )
            it_tot += it
            nev_tot += nev
            if status != 0:
                break
        return status, it_tot, norm, nev_tot, x, out

    def _residual_dict(self, out):
        return {n: float(out[L.N_GLOBAL + i]) for i, n in enumerate(self.arch.residuals)}

    def map_coordinates(self, point, name: str) -> tuple:
        """Where the turbomachine ``name`` reads its map at ``point`` (an OperatingPoint or an
        ``out`` vector), in the map's own (unscaled) coordinates: (corrected speed, R-line) of a
        compressor map, (corrected speed [%], pressure ratio) of a turbine map."""
        out = point.out if hasattr(point, "out") else point
        for el, _off, kind, xs, ys, spr in self._offmap_spec:
            if el == name:
                y = out[ys] if kind == "compressor" else 1.0 + self.data.prm[spr] * (out[ys] - 1.0)
                return float(out[xs]), float(y)
        names = [spec[0] for spec in self._offmap_spec]
        raise EnvelopeError(f"no turbomachine {name!r} with a map (components: {', '.join(names)})")

    def _offmap(self, out):
        """[(element, code, x, y, map object)] of the turbomachines read outside their tables."""
        res = []
        for name, off, kind, xs, ys, spr in self._offmap_spec:
            code = int(out[off])
            if not code:
                continue
            yv = out[ys] if kind == "compressor" else 1.0 + self.data.prm[spr] * (out[ys] - 1.0)
            res.append((name, code, float(out[xs]), float(yv), self.data.map_objects[name]))
        return res

    def _diagnostics(self, out):
        msgs = []
        for _, code, xv, yv, mo in self._offmap(out):
            msgs.extend(describe_offmap(code, mo, xv, yv))
        if out[L.G_FN] <= 0.0:
            msgs.append("net thrust not positive (ram drag exceeds gross thrust): TSFC undefined")
        if out[L.G_OFF_MIX]:
            msgs.append("mixer: a stream cannot pass its entry area subsonically")
        if hasattr(self, "_design_w"):
            for what, slots, ref in (
                ("mass flow", self._st_w, self._design_w),
                ("total pressure", self._st_p, self._design_p),
            ):
                # a bleed port closed at design (a valve's schedule) has no design value
                r = np.divide(out[slots], ref, out=np.zeros(len(ref)), where=ref > 0.0)
                # relative to the flight condition: flows and pressures go with the inlet
                # total pressure (a cruise-designed engine at sea level), never tighter
                r /= max(1.0, out[self._pt0_slot] / self.data.out[self._pt0_slot])
                k = int(np.argmax(r))
                if r[k] > FAR_BEYOND_DESIGN:
                    msgs.append(
                        f"station {self.arch.stations[k]}: {what} {r[k]:.2f}x its design "
                        f"value (far beyond design, above {FAR_BEYOND_DESIGN:.0f}x: check "
                        "the flight condition)"
                    )
        if out[L.G_T_RANGE]:
            msgs.append(
                f"gas temperature {out[L.G_T_RANGE]:.0f} K outside the validated "
                "200-2400 K range of the gas properties"
            )
        return msgs

    def _point(self, x, fc, hp, out, alt_m, mach, dT_K, solver):
        u = x[self.arch.actuator_slots]
        for arr in (x, u, fc, out):
            arr.setflags(write=False)
        return OperatingPoint(
            float(alt_m),
            float(mach),
            float(dT_K),
            health_dict(hp, self.arch.health_names),
            x,
            u,
            fc,
            out,
            solver,
            self.arch,
        )

    def _check(self, p: OperatingPoint):
        where = f"H {p.alt_m:.0f} m, Ma {p.mach:.3f}"
        if not p.solver.converged:
            worst = max(p.solver.residuals, key=lambda k: abs(p.solver.residuals[k]))
            extra = ("; " + "; ".join(p.solver.diagnostics)) if p.solver.diagnostics else ""
            raise MatchingError(
                f"trim at {where} did not converge: {p.solver.message} after "
                f"{p.solver.iterations} iterations, residual {p.solver.residual_norm:.2e} "
                f"(worst: {worst}){extra}",
                p,
            )
        out = p.out
        finite = np.isfinite(out)
        finite[L.G_TSFC] = True  # infinite where the net thrust is not positive (documented)
        if not finite.all():
            raise MatchingError(f"trim at {where} produced non-finite values", p)
        for name, slot, stall in self._surge_spec:
            r = out[slot]
            if r < stall:
                raise SurgeError(
                    f"trim at {where}: the {name} operates beyond its surge line "
                    f"(R-line {r:.3f} < {stall:.2f})",
                    p,
                )
        if out[L.G_OFF_MIX] or out[L.G_T_RANGE]:
            raise MatchingError(f"trim at {where}: " + "; ".join(p.solver.diagnostics), p)
        far = self._beyond_margin(out)
        if far:
            raise OffMapError(
                f"trim at {where}: " + "; ".join(far) + f" (more than "
                f"{self.arch.offmap_margin:.0%} of the axis span beyond the table; the "
                "definition's [engine] offmap_margin sets it)",
                p,
            )
        if any(out[spec[1]] for spec in self._offmap_spec):
            warnings.warn(
                f"trim at {where}: " + "; ".join(p.solver.diagnostics), OffMapWarning, stacklevel=3
            )

    def _beyond_margin(self, out) -> list:
        """Texts for each map read further beyond its table than the engine's margin (a fraction
        of the span, OFFMAP_MARGIN by default; none where it extrapolates)."""
        msgs = []
        for name, _code, xv, yv, mo in self._offmap(out):
            xa, ya = mo.arrays()[0], mo.arrays()[1]
            for v, ax, label in ((xv, xa, mo.x_label), (yv, ya, mo.y_label)):
                span = float(ax[-1] - ax[0])
                d = max(float(ax[0]) - v, v - float(ax[-1]), 0.0)
                if d > self.arch.offmap_margin * span:
                    msgs.append(
                        f"the {name} map reads {label} {v:.4g}, {d / span:.0%} of the "
                        f"span beyond its table [{float(ax[0]):.4g}, {float(ax[-1]):.4g}]"
                    )
        return msgs


def _demands(bleed_kg_s, offtake_kW) -> tuple:
    """The fc vector's demand entries (customer bleed [kg/s], offtake [W]; -1: nominal)."""
    out = []
    for name, v, scale in (("bleed_kg_s", bleed_kg_s, 1.0), ("offtake_kW", offtake_kW, 1e3)):
        if v is None:
            out.append(L.NOMINAL)
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v < math.inf:
            raise EnvelopeError(f"{name} = {v!r} must be a finite number >= 0")
        out.append(float(v) * scale)
    return tuple(out)


def _positive(name, value, lo, hi, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise EnvelopeError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < lo or v > hi or (v == 0.0 and not allow_zero):
        raise EnvelopeError(f"{name} = {value!r} is outside the allowed range [{lo:.6g}, {hi:.6g}]")
    return v
