"""The engine model: design, steady-state trim and labelled operating points (Python layer).

The compiled kernels (cycle, solver) work on flat arrays; this module builds them from an engine
definition, validates the inputs, runs the Newton solver and turns its output into an
:class:`OperatingPoint` with named stations and performance figures.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import layout as L
from .definition import EngineDefinition, load_engine
from .design import DesignData, fc_array, size_engine
from .solver import STATUS_TEXT, newton
from ..atmosphere import flight_condition
from ..errors import EnvelopeError, MatchingError, OffMapWarning, SurgeError
from ..health import health_dict, health_vector
from ..maps import describe_offmap

_RES_SLOTS = np.arange(L.N_RES, dtype=np.int64)
_MAP_SLOTS = ((L.O_OFF_FAN, 0, L.O_FAN_NC, L.O_FAN_RLINE), (L.O_OFF_HPC, 1, L.O_HPC_NC, L.O_HPC_RLINE),
              (L.O_OFF_HPT, 2, L.O_HPT_NP, None), (L.O_OFF_LPT, 3, L.O_LPT_NP, None))


@dataclass(frozen=True)
class SolverResult:
    """How a matching solve went."""

    converged: bool
    status: int
    message: str
    iterations: int
    residual_norm: float      # max-norm of the normalised residuals [-]
    evaluations: int
    residuals: dict           # name -> normalised residual [-]
    diagnostics: tuple = ()   # off-map readings and other remarks (text)


@dataclass(frozen=True)
class OperatingPoint:
    """A matched steady operating point, labelled. Units: SI, speeds in rpm."""

    alt_m: float
    mach: float
    dT_K: float
    health: dict
    x: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    fc: np.ndarray = field(repr=False)
    out: np.ndarray = field(repr=False)
    solver: SolverResult = field(repr=False)

    def __getattr__(self, name):
        key = "O_" + name.upper()
        if hasattr(L, key) and name.upper() in L.OUT_NAMES:
            return float(self.out[getattr(L, key)])
        raise AttributeError(name)

    def station(self, s: str) -> dict:
        """Pt [Pa], Tt [K], W [kg/s], FAR [-] of station ``s`` ('2', '21', '3', ..., '6c', '8')."""
        return L.station_dict(self.out, s)

    @property
    def T4(self) -> float:
        """Burner exit total temperature [K]."""
        return self.station("4")["Tt_K"]

    def to_dict(self) -> dict:
        """The JSON form (the CLI's ``--json``)."""
        o = self.out
        return {
            "converged": self.solver.converged,
            "iterations": self.solver.iterations,
            "residual_norm": self.solver.residual_norm,
            "message": self.solver.message,
            "diagnostics": list(self.solver.diagnostics),
            "alt_m": self.alt_m, "mach": self.mach, "dT_K": self.dT_K,
            "health": self.health,
            "Fn_N": float(o[L.O_FN]), "Fg_N": float(o[L.O_FG]), "ram_drag_N": float(o[L.O_RAM_DRAG]),
            "Wf_kg_s": float(o[L.O_WF]), "Wfab_kg_s": float(o[L.O_WFAB]), "A8_m2": float(o[L.O_A8]),
            "TSFC_kg_N_s": float(o[L.O_TSFC]) if math.isfinite(o[L.O_TSFC]) else None,
            "BPR": float(o[L.O_BPR]),
            "W2_kg_s": self.station("2")["W_kg_s"],
            "N1_rpm": float(o[L.O_N1]), "N2_rpm": float(o[L.O_N2]), "T4_K": self.T4,
            "fan": {"PR": float(o[L.O_FAN_PR]), "eff": float(o[L.O_FAN_EFF]),
                    "Nc_map": float(o[L.O_FAN_NC]), "Rline": float(o[L.O_FAN_RLINE]),
                    "surge_margin": float(o[L.O_FAN_SM]), "power_W": float(o[L.O_FAN_PWR])},
            "hpc": {"PR": float(o[L.O_HPC_PR]), "eff": float(o[L.O_HPC_EFF]),
                    "Nc_map": float(o[L.O_HPC_NC]), "Rline": float(o[L.O_HPC_RLINE]),
                    "surge_margin": float(o[L.O_HPC_SM]), "power_W": float(o[L.O_HPC_PWR])},
            "hpt": {"PR": float(o[L.O_HPT_PR]), "eff": float(o[L.O_HPT_EFF]),
                    "Np_map_pct": float(o[L.O_HPT_NP]), "power_W": float(o[L.O_HPT_PWR])},
            "lpt": {"PR": float(o[L.O_LPT_PR]), "eff": float(o[L.O_LPT_EFF]),
                    "Np_map_pct": float(o[L.O_LPT_NP]), "power_W": float(o[L.O_LPT_PWR])},
            "nozzle": {"choked": bool(o[L.O_NOZ_CHOKED] > 0.5), "Ps8_Pa": float(o[L.O_PS8]),
                       "V8_m_s": float(o[L.O_V8])},
            "mixer": {"M6c": float(o[L.O_M6C]), "M16": float(o[L.O_M16]), "M6": float(o[L.O_M6]),
                      "Ps6c_Pa": float(o[L.O_PS6C]), "Ps16_Pa": float(o[L.O_PS16])},
            "stations": {s: self.station(s) for s in L.STATIONS},
        }


class EngineModel:
    """The nonlinear component-level model of one engine.

    Parameters
    ----------
    definition : EngineDefinition, str, Path or None
        The engine (a loaded definition or a TOML path); ``None`` is the packaged reference engine.
    """

    def __init__(self, definition: EngineDefinition | str | None = None):
        if not isinstance(definition, EngineDefinition):
            definition = load_engine(definition)
        self.definition = definition
        self.data: DesignData = size_engine(definition)
        d = self.data
        p = d.prm
        self.xscale = np.array([p[L.P_D_N1], p[L.P_D_N2], p[L.P_D_RFAN], p[L.P_D_BPR], p[L.P_D_RHPC],
                                p[L.P_D_PRHPT], p[L.P_D_PRLPT], p[L.P_D_WF]])
        self.xlo = np.array([0.05 * p[L.P_D_N1], 0.2 * p[L.P_D_N2], 0.0, 0.01, 0.0, 1.001, 1.001,
                             1e-5 * p[L.P_D_WF]])
        self.xhi = np.array([1.4 * p[L.P_D_N1], 1.4 * p[L.P_D_N2], 4.5, 10.0 * p[L.P_D_BPR], 4.5,
                             20.0, 20.0, 6.0 * p[L.P_D_WF]])
        self._J = np.zeros((L.N_X, L.N_X))
        self.design_point = self._point(d.x.copy(), d.u.copy(), d.fc.copy(), np.zeros(L.N_HEALTH),
                                        d.out.copy(), definition.alt_m, definition.mach,
                                        definition.dT_K,
                                        SolverResult(True, 0, "design point (sized)", 0,
                                                     float(np.max(np.abs(d.out[:L.N_RES]))), 1,
                                                     self._residual_dict(d.out)))

    # ------------------------------------------------------------------ public API
    @property
    def maps(self):
        """The (fan, hpc, hpt, lpt) map tuples of the compiled loop."""
        return self.data.maps

    def trim(self, alt_m: float = 0.0, mach: float = 0.0, dT_K: float = 0.0, *,
             wf: float | None = None, a8: float | None = None, wfab: float = 0.0,
             n1: float | None = None, n2: float | None = None, t4: float | None = None,
             t5: float | None = None, fn: float | None = None, health=None, guess: OperatingPoint | None = None, tol: float = 1e-10,
             maxit: int = 60, check: bool = True) -> OperatingPoint:
        """A steady operating point.

        Driven either by the inputs (``wf`` [kg/s] main fuel flow) or by one target: ``n1`` or
        ``n2`` [fraction of design N1 or N2], ``t4`` [K] burner exit or ``t5`` [K] LPT exit
        temperature, or ``fn`` [N] net thrust (then ``wf`` is solved). ``a8`` [m^2] nozzle throat area (default the design A8), ``wfab`` [kg/s]
        afterburner fuel, ``health`` a mapping of the 8 modifiers, ``guess`` a neighbouring point to
        start from (warm start). Raises :class:`MatchingError` when the solve fails,
        :class:`SurgeError` when the point is beyond a surge line, :class:`EnvelopeError` on bad
        input; warns :class:`OffMapWarning` when a map is read outside its table.
        """
        fc_obj = flight_condition(alt_m, mach, dT_K)
        fc = fc_array(fc_obj)
        hp = health_vector(health)
        d = self.data
        targets = [k for k, v in (("wf", wf), ("n1", n1), ("n2", n2), ("t4", t4), ("t5", t5),
                                  ("fn", fn)) if v is not None]
        if len(targets) != 1:
            raise EnvelopeError("give exactly one of wf (fuel flow), n1, n2, t4, t5 or fn "
                                f"(got {', '.join(targets) or 'none'})")
        a8 = d.u[L.U_A8] if a8 is None else _positive("a8", a8, 0.1 * d.u[L.U_A8], 5 * d.u[L.U_A8])
        wfab = _positive("wfab", wfab, 0.0, 10.0 * d.prm[L.P_D_WF], allow_zero=True)
        x = (guess.x.copy() if guess is not None else self._generic_guess(fc, n1))
        u = np.array([0.0, a8, wfab])
        target_slot, target, tscale = -1, 0.0, 1.0
        if wf is not None:
            wf = _positive("wf", wf, 1e-4 * d.prm[L.P_D_WF], 6.0 * d.prm[L.P_D_WF])
            x[L.X_WF] = wf
            free = np.arange(0, 7)
        elif n1 is not None:
            n1 = _positive("n1", n1, 0.1, 1.3)
            x[L.X_N1] = n1 * d.prm[L.P_D_N1]
            free = np.arange(1, 8)
        elif n2 is not None:
            n2 = _positive("n2", n2, 0.2, 1.3)
            x[L.X_N2] = n2 * d.prm[L.P_D_N2]
            free = np.array([0, 2, 3, 4, 5, 6, 7])
        else:
            free = np.arange(0, 8)
            if t4 is not None:
                t4 = _positive("t4", t4, 700.0, 2300.0)
                target_slot, target, tscale = L.station_slot(L.S4, L.STT), t4, d.prm[L.P_D_T4]
            elif t5 is not None:
                t5 = _positive("t5", t5, 400.0, 2000.0)
                target_slot, target, tscale = L.station_slot(L.S5, L.STT), t5, d.prm[L.P_D_T4]
            else:
                fn = _positive("fn", fn, 0.01 * d.prm[L.P_D_FN], 3.0 * d.prm[L.P_D_FN])
                target_slot, target, tscale = L.O_FN, fn, d.prm[L.P_D_FN]
        free = free.astype(np.int64)
        res_slots = _RES_SLOTS
        out = np.zeros(L.N_OUT)
        if guess is not None:
            # warm start: one finite-difference Jacobian, then Broyden updates; a fresh
            # Jacobian every iteration from the same start if that does not converge
            x0 = x.copy()
            status, it, norm, nev = self._solve(x, free, res_slots, target_slot, target, tscale,
                                                u, fc, hp, out, tol, maxit, jac_mode=1)
            if status != 0:
                x[:] = x0
                status, it2, norm, nev2 = self._solve(x, free, res_slots, target_slot, target,
                                                      tscale, u, fc, hp, out, tol, maxit)
                it, nev = it + it2, nev + nev2
        else:
            status, it, norm, nev = self._solve(x, free, res_slots, target_slot, target, tscale,
                                                u, fc, hp, out, tol, maxit)
        if status != 0 and guess is None:
            status, it, norm, nev, x, out = self._continuation(
                x, free, res_slots, target_slot, target, tscale, u, fc, hp, tol, maxit, n1, it, nev)
        u[L.U_WF] = x[L.X_WF]
        solver = SolverResult(status == 0, status, STATUS_TEXT[status], int(it), float(norm),
                              int(nev), self._residual_dict(out), tuple(self._diagnostics(out)))
        point = self._point(x, u, fc, hp, out, alt_m, mach, dT_K, solver)
        if check:
            self._check(point)
        return point

    def design_areas(self) -> dict:
        """Areas sized at design [m^2]: mixer core entry, bypass entry, mixed stream, throat A8."""
        p = self.data.prm
        return {"A6c": float(p[L.P_A6C]), "A16": float(p[L.P_A16]), "A6": float(p[L.P_A6]),
                "A8": float(self.data.u[L.U_A8])}

    def map_scalars(self) -> dict:
        """The map scalars computed at design, per component."""
        p = self.data.prm
        return {name: {k: float(p[getattr(L, f"P_{name.upper()}_{k.upper()}")]) for k in keys}
                for name, keys in (("fan", ("snc", "swc", "spr", "seff")),
                                   ("hpc", ("snc", "swc", "spr", "seff")),
                                   ("hpt", ("snp", "swp", "spr", "seff")),
                                   ("lpt", ("snp", "swp", "spr", "seff")))}

    # ------------------------------------------------------------------ internals
    def _solve(self, x, free, res_slots, target_slot, target, tscale, u, fc, hp, out, tol, maxit,
               jac_mode=0):
        d = self.data
        n = free.size
        J = np.zeros((n, n))
        fan_m, hpc_m, hpt_m, lpt_m = d.maps
        return newton(x, free, self.xscale[free], self.xlo[free], self.xhi[free], res_slots,
                      target_slot, target, tscale, u, fc, hp, d.prm, fan_m, hpc_m, hpt_m, lpt_m,
                      out, J, tol, maxit, 0.2, jac_mode)

    def _generic_guess(self, fc, n1):
        """Design unknowns moved to the corrected speed of the request (a cold start)."""
        d = self.data
        x = d.x.copy()
        theta = math.sqrt(fc[L.FC_TT] / d.fc[L.FC_TT])
        if n1 is not None:
            nc = n1 / theta
            x[L.X_N2] = d.x[L.X_N2] * theta * (nc ** 0.45)
            x[L.X_WF] = d.x[L.X_WF] * (nc ** 3) * (fc[L.FC_PT] / d.fc[L.FC_PT]) * theta
        return x

    def _continuation(self, x_fail, free, res_slots, target_slot, target, tscale, u, fc, hp, tol,
                      maxit, n1, it0, nev0):
        """March from the design point to the request in small steps (homotopy on the flight
        condition, the target and the inputs), each solve warm-started from the previous one."""
        d = self.data
        it_tot, nev_tot = it0, nev0
        x = d.x.copy()
        out = np.zeros(L.N_OUT)
        u_goal = u.copy()
        x_goal = x_fail.copy()
        design_target = (d.out[target_slot] if target_slot >= 0 else 0.0)
        status, norm = 1, math.inf
        for k in range(1, 41):
            s = k / 40.0
            fck = d.fc + s * (fc - d.fc)
            uk = d.u + s * (u_goal - d.u)
            for i in range(L.N_X):
                if i not in free:
                    x[i] = d.x[i] + s * (x_goal[i] - d.x[i])
            tk = design_target + s * (target - design_target)
            hk = s * hp
            status, it, norm, nev = self._solve(x, free, res_slots, target_slot, tk, tscale, uk, fck,
                                                hk, out, tol, maxit)
            it_tot += it
            nev_tot += nev
            if status != 0:
                break
        return status, it_tot, norm, nev_tot, x, out

    def _residual_dict(self, out):
        return {n: float(out[i]) for i, n in enumerate(L.RESIDUAL_NAMES)}

    def _diagnostics(self, out):
        msgs = []
        for slot, k, xs, ys in _MAP_SLOTS:
            code = int(out[slot])
            if code:
                mo = self.data.map_objects[k]
                if ys is None:
                    yval = 1.0 + self.data.prm[(L.P_HPT_SPR, L.P_LPT_SPR)[k - 2]] * (
                        out[(L.O_HPT_PR, L.O_LPT_PR)[k - 2]] - 1.0)
                else:
                    yval = out[ys]
                msgs.extend(describe_offmap(code, mo, float(out[xs]), float(yval)))
        if out[L.O_FN] <= 0.0:
            msgs.append("net thrust not positive (ram drag exceeds gross thrust): TSFC undefined")
        if out[L.O_OFF_MIX]:
            msgs.append("mixer: a stream cannot pass its entry area subsonically")
        if out[L.O_T_RANGE]:
            msgs.append(f"gas temperature {out[L.O_T_RANGE]:.0f} K outside the validated "
                        "200-2400 K range of the gas properties")
        return msgs

    def _point(self, x, u, fc, hp, out, alt_m, mach, dT_K, solver):
        for a in (x, u, fc, out):
            a.setflags(write=False)
        return OperatingPoint(float(alt_m), float(mach), float(dT_K), health_dict(hp), x, u, fc,
                              out, solver)

    def _check(self, p: OperatingPoint):
        where = f"H {p.alt_m:.0f} m, Ma {p.mach:.3f}"
        if not p.solver.converged:
            worst = max(p.solver.residuals, key=lambda k: abs(p.solver.residuals[k]))
            extra = ("; " + "; ".join(p.solver.diagnostics)) if p.solver.diagnostics else ""
            raise MatchingError(
                f"trim at {where} did not converge: {p.solver.message} after "
                f"{p.solver.iterations} iterations, residual {p.solver.residual_norm:.2e} "
                f"(worst: {worst}){extra}", p)
        out = p.out
        finite = np.isfinite(out)
        finite[L.O_TSFC] = True  # infinite where the net thrust is not positive (documented)
        if not finite.all():
            raise MatchingError(f"trim at {where} produced non-finite values", p)
        for name, slot, rslot in (("fan", L.O_FAN_RLINE, L.P_FAN_RSTALL),
                                  ("HPC", L.O_HPC_RLINE, L.P_HPC_RSTALL)):
            if out[slot] < self.data.prm[rslot]:
                raise SurgeError(f"trim at {where}: the {name} operates beyond its surge line "
                                 f"(R-line {out[slot]:.3f} < {self.data.prm[rslot]:.2f})", p)
        if out[L.O_OFF_MIX] or out[L.O_T_RANGE]:
            raise MatchingError(f"trim at {where}: " + "; ".join(p.solver.diagnostics), p)
        if any(out[slot] for slot, *_ in _MAP_SLOTS):
            warnings.warn(f"trim at {where}: " + "; ".join(p.solver.diagnostics), OffMapWarning,
                          stacklevel=3)


def _positive(name, value, lo, hi, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise EnvelopeError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < lo or v > hi or (v == 0.0 and not allow_zero):
        raise EnvelopeError(f"{name} = {value!r} is outside the allowed range [{lo:.6g}, {hi:.6g}]")
    return v
