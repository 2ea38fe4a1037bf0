"""Small-perturbation state-space models of the engine, normalized as the paper's (eq. 1-3).

At a trimmed operating point the model

    d(dx)/dt = A dx + B du + G dh
    dy       = C dx + D du + H dh          (measured outputs, default N1, N2, P3, T5)
    dz       = Cz dx + Dz du + M dh        (unmeasured outputs, default Fn)

is obtained by central differences of the nonlinear model. States x = [N1, N2] (the five algebraic
matching unknowns are re-solved tightly at every perturbed state), inputs u = [Wf, A8], health
h = any subset of the 8 fractional modifiers (the "tuners"; default the paper's fan, HPC, LPT and
HPT efficiencies, in that order).

Normalization (the paper's): every state, input and output is a relative deviation from its
operating-point value, ``dx_j = (x_j - x_j0) / x_j0``; the health modifiers are already fractional
and keep scale 1 (``dh = h - h0``). Thus ``A[i, j] = (d xdot_i / d x_j) * x_j0 / x_i0`` and e.g.
``C[k, j] = (d y_k / d x_j) * x_j0 / y_k0``. The operating-point values are kept in the model
(``x0``, ``u0``, ``y0``, ``z0``, ``h0``) to go back to physical units: ``x = x0 * (1 + dx)``.
Surge margins (``fan_SM``, ``hpc_SM``) are normalized by their value like every other output (a
relative change of the margin); an output whose value is (numerically) zero keeps scale 1.

Step size: the derivatives are central differences with one relative step for every variable (a
step of ``s`` moves a state or input by ``s * x0`` and a health modifier by ``s``). Unless a step is
given it is chosen by a sweep over :data:`SWEEP_STEPS`: the relative Frobenius change of the full
stacked matrix ``[[A B G], [C D H], [Cz Dz M]]`` between neighbouring steps is computed, and the step
whose two neighbours both agree best (the flattest region of the curve) is used. If no two
neighbours agree within :data:`SWEEP_TOL` the derivatives are meaningless (a non-smooth model, a
solver that does not converge tightly) and a :class:`~turbotrack.errors.LinearizationError` (a
``ValueError``) is raised.

PLA: :func:`pla_to_n1c_checked` maps a user-given power lever angle to the corrected fan speed
demand of the baseline schedule (PLA 20 deg idle = 0.6 of design corrected N1, PLA 70 deg =
design, linear in between; the afterburner range 70-115 deg keeps the dry maximum 1.0);
:func:`n1c_to_n1` turns it into the physical fraction of design N1 that :meth:`EngineModel.trim`
takes (``n1 = n1c * sqrt(Tt2 / Tt2_design)``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..atmosphere import flight_condition
from ..control.schedules import PLA_RANGE, pla_to_n1c
from ..engine.dynamics import derivatives
from ..engine.layout import FC_TT, SO_TORQUE, SP_J
from ..errors import EnvelopeError, InputError, LinearizationError, MatchingError
from ..health import DEFAULT_TUNERS, health_vector

__all__ = [
    "LinearModel",
    "linearize",
    "linearize_function",
    "jacobians",
    "sweep_step",
    "pla_to_n1c_checked",
    "n1c_to_n1",
    "linearize_report",
    "observability",
    "OUTPUT_NAMES",
    "SWEEP_STEPS",
    "SWEEP_TOL",
    "STEP_RANGE",
    "DEFAULT_TUNERS",
]

SWEEP_STEPS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5)
SWEEP_TOL = 1e-2  # neighbouring steps must agree to this relative (Frobenius) change
STEP_RANGE = (1e-7, 0.05)  # allowed user-given relative steps (exclusive)
DERIV_TOL = 1e-12  # matching tolerance of every derivative evaluation
DERIV_MAXIT = 60

# the output names of the reference engine that the 0.1 API listed; any name of an engine's output
# registry (EngineModel.outputs()) is accepted
OUTPUT_NAMES = (
    "N1",
    "N2",
    "P2",
    "T2",
    "P21",
    "T21",
    "P13",
    "T13",
    "P3",
    "T3",
    "P4",
    "T4",
    "P45",
    "T45",
    "P5",
    "T5",
    "T46",
    "P6",
    "T6",
    "Ps6c",
    "W2",
    "Fn",
    "Fg",
    "ram_drag",
    "TSFC",
    "BPR",
    "fan_SM",
    "hpc_SM",
)
STATE_NAMES = ("N1", "N2")
INPUT_NAMES = ("Wf", "A8")


# ---------------------------------------------------------------------------- PLA schedule
def pla_to_n1c_checked(pla: float) -> float:
    """Corrected fan speed demand [fraction of design corrected N1] for a PLA [deg] given by a
    user: the baseline schedule :func:`turbotrack.control.schedules.pla_to_n1c` (0.6 at PLA 20
    deg idle, linear to 1.0 at PLA 70 deg maximum dry, flat over the afterburner range 70-115),
    but a PLA outside [20, 115] deg, or not a number, raises :class:`EnvelopeError` (a
    ``ValueError``) where the controller's schedule clamps it (a lever beyond its stop sits at
    the stop; a trim asked at PLA 130 is a mistake)."""
    try:
        p = float(pla)
    except (TypeError, ValueError):
        raise EnvelopeError(f"pla must be a number, got {pla!r}") from None
    lo, hi = PLA_RANGE
    if not math.isfinite(p) or p < lo or p > hi:
        raise EnvelopeError(f"pla = {pla!r} is outside the allowed range [{lo:g}, {hi:g}] deg")
    return pla_to_n1c(p)


def n1c_to_n1(
    engine, n1c: float, alt_m: float = 0.0, mach: float = 0.0, dT_K: float = 0.0
) -> float:
    """Physical N1 [fraction of design N1] of a corrected demand ``n1c`` [-] at a flight condition:
    ``n1c * sqrt(Tt2 / Tt2_design)``."""

    tt2 = flight_condition(alt_m, mach, dT_K).Tt_K
    return float(n1c) * math.sqrt(tt2 / float(engine.data.fc[FC_TT]))


# ---------------------------------------------------------------------------- the model
@dataclass(frozen=True, eq=False)
class LinearModel:
    """A normalized small-perturbation model (the paper's eq. 2) with its operating point.

    Matrices (all normalized, see the module docstring): A [nx, nx], B [nx, nu], G [nx, nh],
    C [ny, nx], D [ny, nu], H [ny, nh], Cz [nz, nx], Dz [nz, nu], M [nz, nh]. Scales: x0 [rpm],
    u0 ([kg/s, m^2]), y0, z0 (the outputs' units, see ``units``), h0 (the tuners' base values;
    their scale is 1). ``step`` is the relative step used, ``sweep`` the sweep report as rows
    (step, relative change to the next smaller step) (empty when the step was given).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    G: np.ndarray
    H: np.ndarray
    M: np.ndarray
    states: tuple = STATE_NAMES
    inputs: tuple = INPUT_NAMES
    outputs: tuple = ("N1", "N2", "P3", "T5")
    unmeasured: tuple = ("Fn",)
    tuners: tuple = DEFAULT_TUNERS
    x0: np.ndarray = field(default=None, repr=False)
    u0: np.ndarray = field(default=None, repr=False)
    units: dict = field(default_factory=dict, repr=False)
    y0: np.ndarray = field(default=None, repr=False)
    z0: np.ndarray = field(default=None, repr=False)
    h0: np.ndarray = field(default=None, repr=False)
    step: float = float("nan")
    sweep: tuple = ()
    alt_m: float = float("nan")
    mach: float = float("nan")
    dT_K: float = 0.0
    health: dict = field(default_factory=dict)
    label: str = ""

    def __post_init__(self):
        for name in ("A", "B", "C", "D", "Cz", "Dz", "G", "H", "M", "x0", "u0", "y0", "z0", "h0"):
            v = getattr(self, name)
            if v is None:
                n = {
                    "x0": len(self.states),
                    "u0": len(self.inputs),
                    "y0": len(self.outputs),
                    "z0": len(self.unmeasured),
                    "h0": len(self.tuners),
                }[name]
                v = np.ones(n) if name != "h0" else np.zeros(n)
            a = np.array(v, dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        nx, nu, ny, nz, nh = (
            len(self.states),
            len(self.inputs),
            len(self.outputs),
            len(self.unmeasured),
            len(self.tuners),
        )
        shapes = {
            "A": (nx, nx),
            "B": (nx, nu),
            "G": (nx, nh),
            "C": (ny, nx),
            "D": (ny, nu),
            "H": (ny, nh),
            "Cz": (nz, nx),
            "Dz": (nz, nu),
            "M": (nz, nh),
        }
        for name, shp in shapes.items():
            a = getattr(self, name)
            if a.size == 0:
                a = np.zeros(shp)
                a.setflags(write=False)
                object.__setattr__(self, name, a)
            elif a.shape != shp:
                raise InputError(f"{name} has shape {a.shape}, expected {shp}")

    # -- views
    def matrices(self, units: str = "normalized") -> dict:
        """A, B, C, D, G, H, Cz, Dz, M in ``units``: ``"normalized"`` (relative deviations, as
        stored) or ``"physical"`` (deviations in the signals' own units: states in rpm, inputs
        in kg/s and m^2, outputs as in ``self.units``; health modifiers stay fractional)."""
        m = {k: getattr(self, k) for k in ("A", "B", "C", "D", "G", "H", "Cz", "Dz", "M")}
        if units == "normalized":
            return {k: np.array(v) for k, v in m.items()}
        if units != "physical":
            raise EnvelopeError(f"units = {units!r} is not one of 'normalized', 'physical'")
        sx, su = _safe_scale(self.x0), _safe_scale(self.u0)
        sy, sz = _safe_scale(self.y0), _safe_scale(self.z0)
        left = {"A": sx, "B": sx, "G": sx, "C": sy, "D": sy, "H": sy, "Cz": sz, "Dz": sz, "M": sz}
        right = {"A": sx, "B": su, "C": sx, "D": su, "Cz": sx, "Dz": su}
        return {
            k: v * left[k][:, None] / (right[k][None, :] if k in right else 1.0)
            for k, v in m.items()
        }

    def ss(self, units: str = "normalized"):
        """python-control StateSpace with named signals: states (the shaft speeds), inputs (the
        continuous actuators, then the tuners), outputs (measured, then unmeasured), in
        ``units`` (see :meth:`matrices`)."""
        import control as ct  # python-control: heavy, only for this method

        m = self.matrices(units)
        Bf = np.hstack([m["B"], m["G"]])
        Cf = np.vstack([m["C"], m["Cz"]])
        Df = np.block([[m["D"], m["H"]], [m["Dz"], m["M"]]])
        return ct.ss(
            m["A"],
            Bf,
            Cf,
            Df,
            states=list(self.states),
            inputs=list(self.inputs) + list(self.tuners),
            outputs=list(self.outputs) + list(self.unmeasured),
            name=self.label.replace(".", "p") or None,
        )

    def signal_units(self, units: str = "normalized") -> dict:
        """The unit of every signal of :meth:`ss` (``"-"`` for a normalized one)."""
        if units == "normalized":
            return {
                n: "-"
                for n in (*self.states, *self.inputs, *self.tuners, *self.outputs, *self.unmeasured)
            }
        d = {n: "rpm" for n in self.states}
        d.update(
            {
                n: {"Wf": "kg/s", "Wfab": "kg/s", "A8": "m^2"}.get(n, self.units.get(n, "-"))
                for n in self.inputs
            }
        )
        d.update({n: "-" for n in self.tuners})
        d.update({n: self.units.get(n, "-") for n in (*self.outputs, *self.unmeasured)})
        return d

    def augmented(self):
        """The paper's eq. (3), tuners as constant states: (Abar, Bbar, Cbar, Dbar, Czbar, Dzbar).

        ``Abar = [[A, G], [0, 0]]``, ``Bbar = [[B], [0]]``, ``Cbar = [C, H]``, ``Dbar = D``,
        ``Czbar = [Cz, M]``, ``Dzbar = Dz``.
        """
        nx, nh, nu = self.A.shape[0], self.G.shape[1], self.B.shape[1]
        Abar = np.block([[self.A, self.G], [np.zeros((nh, nx)), np.zeros((nh, nh))]])
        Bbar = np.vstack([self.B, np.zeros((nh, nu))])
        Cbar = np.hstack([self.C, self.H])
        Czbar = np.hstack([self.Cz, self.M])
        return Abar, Bbar, Cbar, self.D.copy(), Czbar, self.Dz.copy()

    def augmented_ss(self):
        """The augmented model as a python-control StateSpace (inputs Wf, A8; outputs y + z)."""
        import control as ct  # python-control: heavy, only for this method

        Abar, Bbar, Cbar, Dbar, Czbar, Dzbar = self.augmented()
        return ct.ss(
            Abar,
            Bbar,
            np.vstack([Cbar, Czbar]),
            np.vstack([Dbar, Dzbar]),
            states=list(self.states) + list(self.tuners),
            inputs=list(self.inputs),
            outputs=list(self.outputs) + list(self.unmeasured),
        )

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A [rad/s], sorted by decreasing real part (slowest first)."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(-ev.real)]

    def _repr_html_(self) -> str:
        from ..reprs import linear_html

        return linear_html(self)

    def dc_gain(self) -> dict:
        """Steady-state gains (normalized) of outputs to inputs and tuners.

        Returns a dict with ``"y"`` ([ny, nu + nh], -C A^-1 [B G] + [D H]), ``"z"`` ([nz, nu + nh])
        and ``"x"`` ([nx, nu + nh], -A^-1 [B G]); columns are ``inputs + tuners``.
        """
        BG = np.hstack([self.B, self.G])
        X = -np.linalg.solve(self.A, BG)
        return {
            "x": X,
            "y": self.C @ X + np.hstack([self.D, self.H]),
            "z": self.Cz @ X + np.hstack([self.Dz, self.M]),
        }

    def to_physical(self, kind: str, dv) -> np.ndarray:
        """Physical values of normalized deviations ``dv`` of ``kind`` ('x', 'u', 'y', 'z', 'h')."""
        dv = np.asarray(dv, dtype=float)
        if kind == "h":
            return self.h0 + dv
        v0 = {"x": self.x0, "u": self.u0, "y": self.y0, "z": self.z0}[kind]
        return v0 + _safe_scale(v0) * dv

    def to_dict(self) -> dict:
        """The JSON form (lists of floats; names; scales; the step and its sweep)."""
        ev = self.eigenvalues()
        dc = self.dc_gain()
        tl = lambda a: np.asarray(a, dtype=float).tolist()  # noqa: E731
        return {
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "unmeasured": list(self.unmeasured),
            "tuners": list(self.tuners),
            "A": tl(self.A),
            "B": tl(self.B),
            "C": tl(self.C),
            "D": tl(self.D),
            "G": tl(self.G),
            "H": tl(self.H),
            "M": tl(self.M),
            "Cz": tl(self.Cz),
            "Dz": tl(self.Dz),
            "eigenvalues_real": tl(ev.real),
            "eigenvalues_imag": tl(ev.imag),
            "dc_gain_y": tl(dc["y"]),
            "dc_gain_z": tl(dc["z"]),
            "scales": {
                "x0": dict(zip(self.states, tl(self.x0))),
                "u0": dict(zip(self.inputs, tl(self.u0))),
                "y0": dict(zip(self.outputs, tl(self.y0))),
                "z0": dict(zip(self.unmeasured, tl(self.z0))),
                "h0": dict(zip(self.tuners, tl(self.h0))),
            },
            "units": dict(self.units),
            "normalization": "relative deviation from the operating point (health: absolute, scale 1)",
            "step": float(self.step),
            "sweep": [[float(a), float(b)] for a, b in self.sweep],
            "alt_m": float(self.alt_m),
            "mach": float(self.mach),
            "dT_K": float(self.dT_K),
            "health": dict(self.health),
        }


# ---------------------------------------------------------------------------- generic core
def jacobians(
    f: Callable, x0, u0, h0, step: float, *, xscale=None, uscale=None, yscale=None, zscale=None
):
    """Normalized central-difference Jacobians of ``f(x, u, h) -> (xdot, y, z)`` at (x0, u0, h0).

    ``f`` works in physical units. Variable ``x_j`` is moved by ``+-step * xscale_j`` (``xscale``
    defaults to ``x0``), ``u_j`` by ``+-step * uscale_j`` (default ``u0``), ``h_j`` by ``+-step``
    (scale 1). Rows are divided by the output scales: xdot by ``xscale``, y by ``yscale`` (default
    ``|y(x0,u0,h0)|``, 1 where 0), z likewise. Returns (A, B, G, C, D, H, Cz, Dz, M, y0, z0).
    """
    x0 = np.asarray(x0, float)
    u0 = np.asarray(u0, float)
    h0 = np.asarray(h0, float)
    xs = x0 if xscale is None else np.asarray(xscale, float)
    us = u0 if uscale is None else np.asarray(uscale, float)
    _, y0, z0 = f(x0.copy(), u0.copy(), h0.copy())
    y0 = np.asarray(y0, float)
    z0 = np.asarray(z0, float)
    ys = _safe_scale(y0) if yscale is None else np.asarray(yscale, float)
    zs = _safe_scale(z0) if zscale is None else np.asarray(zscale, float)
    nx, nu, nh, ny, nz = x0.size, u0.size, h0.size, y0.size, z0.size

    def column(which, j, scale):
        res = []
        for sgn in (1.0, -1.0):
            x, u, h = x0.copy(), u0.copy(), h0.copy()
            v = {"x": x, "u": u, "h": h}[which]
            v[j] += sgn * step * scale
            xd, y, z = f(x, u, h)
            res.append((np.asarray(xd, float), np.asarray(y, float), np.asarray(z, float)))
        (xp, yp, zp), (xm, ym, zm) = res
        d = 2.0 * step
        return (xp - xm) / d / xs, (yp - ym) / d / ys, (zp - zm) / d / zs

    out = {}
    for which, n, scales in (("x", nx, xs), ("u", nu, us), ("h", nh, np.ones(nh))):
        F = np.zeros((nx, n))
        Y = np.zeros((ny, n))
        Z = np.zeros((nz, n))
        for j in range(n):
            F[:, j], Y[:, j], Z[:, j] = column(which, j, scales[j])
        out[which] = (F, Y, Z)
    A, C, Cz = out["x"]
    B, D, Dz = out["u"]
    G, H, M = out["h"]
    return A, B, G, C, D, H, Cz, Dz, M, y0, z0


def _safe_scale(v):
    v = np.abs(np.asarray(v, float))
    return np.where(v > 1e-12 * max(1.0, float(np.max(v, initial=0.0))), v, 1.0)


def _stack(mats):
    A, B, G, C, D, H, Cz, Dz, M = mats[:9]
    return np.block([[A, B, G], [C, D, H], [Cz, Dz, M]])


def sweep_step(f, x0, u0, h0, steps=SWEEP_STEPS, tol=SWEEP_TOL, **scales):
    """Step-size sweep: Jacobians at every step of ``steps`` (decreasing), relative Frobenius change
    between neighbours, and the step in the flattest region.

    Returns (step, mats, report) where ``mats`` is the :func:`jacobians` tuple at the chosen step and
    ``report`` the rows (step_k, ||S_k - S_k+1||_F / ||S_k+1||_F). The chosen step is the interior
    step whose worse neighbour change is smallest. Raises ``ValueError`` when no two neighbours agree
    within ``tol``.
    """
    steps = tuple(float(s) for s in steps)
    if len(steps) < 3:
        raise InputError(f"a step sweep needs at least 3 steps, got {len(steps)}")
    allm = [jacobians(f, x0, u0, h0, s, **scales) for s in steps]
    S = [_stack(m) for m in allm]
    ch = []
    for k in range(len(steps) - 1):
        num = np.linalg.norm(S[k] - S[k + 1])
        den = np.linalg.norm(S[k + 1])
        ch.append(num / den if den > 0 else (0.0 if num == 0 else math.inf))
    ch = [c if math.isfinite(c) else math.inf for c in ch]
    report = tuple((steps[k], ch[k]) for k in range(len(ch)))
    if not any(c <= tol for c in ch):
        rows = ", ".join(f"{s:.0e}: {c:.2e}" for s, c in report)
        raise LinearizationError(
            "the derivatives are meaningless: no two neighbouring step sizes agree "
            f"within {tol:g} (relative change per step: {rows})"
        )
    score = [max(ch[k - 1], ch[k]) for k in range(1, len(steps) - 1)]
    k = 1 + int(np.argmin(score))
    return steps[k], allm[k], report


def linearize_function(
    f: Callable,
    x0,
    u0,
    h0,
    *,
    step: float | None = None,
    steps=SWEEP_STEPS,
    tol=SWEEP_TOL,
    states=None,
    inputs=None,
    outputs=None,
    unmeasured=None,
    tuners=None,
    **meta,
) -> LinearModel:
    """A :class:`LinearModel` of a generic ``f(x, u, h) -> (xdot, y, z)`` (physical units) at
    (x0, u0, h0), normalized by the values at that point (states and inputs by x0 and u0, outputs
    by |y0|, |z0|, health by 1). ``step`` None runs the sweep (:func:`sweep_step`); a given step
    must lie in the open range :data:`STEP_RANGE`.
    """
    x0 = np.asarray(x0, float)
    u0 = np.asarray(u0, float)
    h0 = np.asarray(h0, float)
    if np.any(x0 == 0) or np.any(u0 == 0):
        raise InputError(
            "x0 and u0: states and inputs are normalized by their values, which must be nonzero"
        )
    if step is None:
        step, mats, report = sweep_step(f, x0, u0, h0, steps, tol)
    else:
        step = _check_step(step)
        mats = jacobians(f, x0, u0, h0, step)
        report = ()
    A, B, G, C, D, H, Cz, Dz, M, y0, z0 = mats
    names = lambda given, p, n: (
        tuple(given) if given is not None else tuple(f"{p}{i}" for i in range(n))
    )  # noqa: E731,E501
    return LinearModel(
        A=A,
        B=B,
        C=C,
        D=D,
        Cz=Cz,
        Dz=Dz,
        G=G,
        H=H,
        M=M,
        states=names(states, "x", x0.size),
        inputs=names(inputs, "u", u0.size),
        outputs=names(outputs, "y", y0.size),
        unmeasured=names(unmeasured, "z", z0.size),
        tuners=names(tuners, "h", h0.size),
        x0=x0,
        u0=u0,
        y0=y0,
        z0=z0,
        h0=h0,
        step=float(step),
        sweep=report,
        **meta,
    )


def _check_step(step):
    try:
        s = float(step)
    except (TypeError, ValueError):
        raise InputError(f"step must be a number, got {step!r}") from None
    lo, hi = STEP_RANGE
    if not (math.isfinite(s) and lo < s < hi):
        raise InputError(
            f"step = {step!r} is outside the allowed range ({lo:g}, {hi:g}) "
            "(relative step of the central differences)"
        )
    return s


# ---------------------------------------------------------------------------- the engine
def _check_names(names, allowed, what):
    names = tuple(names)
    for n in names:
        if n not in allowed:
            raise EnvelopeError(f"unknown {what} {n!r} (allowed: {', '.join(allowed)})")
    if len(set(names)) != len(names):
        raise EnvelopeError(f"duplicate {what} in {names}")
    return names


def _check_outputs(engine, names):
    names = tuple(names)
    for n in names:
        try:
            engine.arch.resolve(n)
        except KeyError:
            raise EnvelopeError(
                f"unknown output {n!r} of engine {engine.name!r} (any name of "
                "EngineModel.outputs(), e.g. N1, P3, T5, Fn)"
            ) from None
    if len(set(names)) != len(names):
        raise EnvelopeError(f"duplicate output in {names}")
    return names


def engine_inputs(engine) -> tuple:
    """The inputs of the linear model: the engine's continuous actuators (afterburner fuel, a
    discontinuous one, is held at the point's value)."""
    return tuple(v.name for v in engine.arch.variables if v.kind == "actuator" and v.predicted)


def engine_function(
    engine, point, tuners=DEFAULT_TUNERS, outputs=("N1", "N2", "P3", "T5"), unmeasured=("Fn",)
):
    """The engine as ``f(x, u, h) -> (xdot [rpm/s], y, z)`` around a trimmed ``point``.

    x = the shaft speeds [rpm], u = the continuous actuators (:func:`engine_inputs`: on the
    reference engine [Wf [kg/s], A8 [m^2]]; afterburner fuel held at the point's), h the values of
    the ``tuners`` (the other health modifiers held at the point's). Every evaluation re-solves the
    algebraic unknowns from the point's solution with a fresh Jacobian to :data:`DERIV_TOL`;
    raises :class:`MatchingError` when a solve fails.
    """
    a = engine.arch
    tuners = _check_names(tuners, a.health_names, "health parameter")
    outputs = _check_outputs(engine, outputs)
    unmeasured = _check_outputs(engine, unmeasured)
    ti = np.array([a.health_names.index(n) for n in tuners], dtype=np.int64)
    yi = np.array([a.slot(n) for n in outputs], dtype=np.int64)
    zi = np.array([a.slot(n) for n in unmeasured], dtype=np.int64)
    d = engine.data
    free = a.algebraic_slots
    res = a.element_residual_slots
    speeds = a.speed_slots
    ui = np.array([a.x_index(n) for n in engine_inputs(engine)], dtype=np.int64)
    torque = np.array([s.oo + SO_TORQUE for s in a.shafts], dtype=np.int64)
    jslots = np.array([s.po + SP_J for s in a.shafts], dtype=np.int64)
    xs, xl, xh = engine.xscale[free], engine.xlo[free], engine.xhi[free]
    hp0 = health_vector(point.health, a.health_names)
    base_x = np.array(point.x, dtype=float)
    fc = np.array(point.fc, dtype=float)
    out = np.zeros(a.n_out)
    J = np.zeros((free.size, free.size))
    dN = np.zeros(speeds.size)

    def f(x, u, h):
        xx = base_x.copy()
        xx[ui] = u
        hp = hp0.copy()
        hp[ti] = h
        status, _, _ = derivatives(
            np.asarray(x, float),
            xx,
            fc,
            hp,
            d.mb,
            a.tab,
            free,
            res,
            speeds,
            torque,
            jslots,
            out,
            J,
            xs,
            xl,
            xh,
            DERIV_TOL,
            DERIV_MAXIT,
            1,
            dN,
        )
        if status != 0:
            state = ", ".join(
                f"{n} {v:.6g}"
                for n, v in zip(
                    [s.speed for s in a.shafts] + list(engine_inputs(engine)), list(x) + list(u)
                )
            )
            raise MatchingError(
                f"matching failed (status {status}) at {state} during the linearization"
            )
        return dN.copy(), out[yi].copy(), out[zi].copy()

    x0 = base_x[speeds].copy()
    u0 = base_x[ui].copy()
    h0 = hp0[ti].copy()
    return f, x0, u0, h0, (tuners, outputs, unmeasured)


def linearize(
    engine,
    point=None,
    *,
    alt_m: float = 0.0,
    mach: float = 0.0,
    dT_K: float = 0.0,
    n1: float | None = None,
    wf: float | None = None,
    pla: float | None = None,
    a8: float | None = None,
    health: Mapping | None = None,
    t4: float | None = None,
    tuners: Sequence[str] = DEFAULT_TUNERS,
    outputs: Sequence[str] = ("N1", "N2", "P3", "T5"),
    unmeasured: Sequence[str] = ("Fn",),
    step: float | None = None,
) -> LinearModel:
    """The normalized state-space model of ``engine`` at an operating point (see module docstring).

    Parameters
    ----------
    engine : EngineModel
    point : OperatingPoint or None
        A trimmed point; None trims one from ``alt_m`` [m], ``mach`` [-], ``dT_K`` [K] and one of
        ``n1`` [fraction of design N1], ``wf`` [kg/s], ``t4`` [K] or ``pla`` [deg] (see
        :func:`pla_to_n1c_checked`); none of them is n1 = 1.0. ``a8`` [m^2] (default the design
        A8), ``health`` a mapping of the 8 modifiers.
    tuners : health parameters whose G, H, M columns are computed (default the paper's four).
    outputs, unmeasured : names from :data:`OUTPUT_NAMES` (measured y and unmeasured z).
    step : relative central-difference step in (1e-7, 0.05); None chooses it by a sweep.

    Raises
    ------
    EnvelopeError
        (a ``ValueError``) on unknown names or bad inputs.
    MatchingError
        when the point does not trim.
    ValueError
        on a bad step or meaningless derivatives.
    """
    tuners = _check_names(tuners, engine.health_names, "health parameter")
    outputs = _check_outputs(engine, outputs)
    unmeasured = _check_outputs(engine, unmeasured)
    both = set(outputs) & set(unmeasured)
    if both:
        raise EnvelopeError(f"outputs and unmeasured share {sorted(both)}")
    if step is not None:
        step = _check_step(step)
    if point is None:
        given = [k for k, v in (("n1", n1), ("wf", wf), ("pla", pla), ("t4", t4)) if v is not None]
        if len(given) > 1:
            raise EnvelopeError(f"give at most one of n1, wf, pla, t4 (got {', '.join(given)})")
        if pla is not None:
            n1 = n1c_to_n1(engine, pla_to_n1c_checked(pla), alt_m, mach, dT_K)
        if wf is None and n1 is None and t4 is None:
            n1 = 1.0
        point = engine.trim(alt_m, mach, dT_K, n1=n1, wf=wf, t4=t4, a8=a8, health=health)
    elif not point.solver.converged:
        raise MatchingError("the given operating point is not converged", point)
    f, x0, u0, h0, _ = engine_function(engine, point, tuners, outputs, unmeasured)
    units = {n: engine.arch.resolve(n).unit for n in outputs + unmeasured}
    return linearize_function(
        f,
        x0,
        u0,
        h0,
        step=step,
        states=tuple(s.speed for s in engine.arch.shafts),
        inputs=engine_inputs(engine),
        units=units,
        outputs=outputs,
        unmeasured=unmeasured,
        tuners=tuners,
        alt_m=point.alt_m,
        mach=point.mach,
        dT_K=point.dT_K,
        health=dict(point.health),
        label=f"H{point.alt_m:.0f}_Ma{point.mach:.3f}",
    )


# ---------------------------------------------------------------------------- analysis
def observability(model: LinearModel) -> dict:
    """Observability of the augmented model (eq. 3: states + tuners, measured outputs y).

    Returns a dict: ``rank`` of the observability matrix O = [Cbar; Cbar Abar; ...; Cbar Abar^(n-1)]
    (normalized coordinates), ``n`` the number of augmented states, ``cond`` the ratio of O's
    largest to smallest singular value, and ``cond_dc`` that of the PBH matrix at s = 0,
    [[A, G], [C, H]] (the tuners are the modes at s = 0; the spool modes are always observable when
    N1 and N2 are measured). ``cond`` grows like |lambda|^(n-1) with the spool eigenvalues, so
    ``cond_dc`` is the better-scaled measure of how well the tuners can be told apart.
    """
    Abar, _, Cbar, *_ = model.augmented()
    n = Abar.shape[0]
    blocks = [Cbar]
    for _ in range(n - 1):
        blocks.append(blocks[-1] @ Abar)
    obs = np.vstack(blocks)
    sv = np.linalg.svd(obs, compute_uv=False)
    tol = sv[0] * max(obs.shape) * np.finfo(float).eps
    rank = int(np.sum(sv > tol))
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    P = np.block([[model.A, model.G], [model.C, model.H]])
    svp = np.linalg.svd(P, compute_uv=False)
    cond_dc = float(svp[0] / svp[-1]) if svp.size and svp[-1] > 0 else math.inf
    return {"rank": rank, "n": n, "cond": cond, "cond_dc": cond_dc}


def _fmt_matrix(name, M, rows, cols, w=10):
    lines = [f"{name} =", " " * 8 + "".join(f"{c:>{w}}" for c in cols)]
    for r, row in zip(rows, np.atleast_2d(M)):
        lines.append(f"{r:>8}" + "".join(f"{v:>{w}.4g}" for v in row))
    return "\n".join(lines)


def linearize_report(model: LinearModel) -> str:
    """Plain-text report of a model: operating point, step sweep, matrices, eigenvalues, DC gains."""
    m = model
    parts = [
        f"Linear model at H {m.alt_m:g} m, Ma {m.mach:g}, dT {m.dT_K:g} K"
        + (f", health {m.health}" if any(m.health.values()) else ""),
        "normalized: relative deviations from the operating point (health modifiers absolute)",
        "operating point: "
        + ", ".join(
            f"{n} {v:.6g}"
            for n, v in zip(
                m.states + m.inputs + m.outputs + m.unmeasured,
                np.concatenate([m.x0, m.u0, m.y0, m.z0]),
            )
        ),
    ]
    if m.sweep:
        parts.append(
            "step sweep (relative Frobenius change to the next smaller step):\n"
            + "\n".join(f"  {s:8.0e}  {c:.3e}" for s, c in m.sweep)
            + f"\nstep used: {m.step:.0e}"
        )
    else:
        parts.append(f"step used: {m.step:.3g} (given)")
    ins = m.inputs + m.tuners
    parts += [
        _fmt_matrix("A", m.A, m.states, m.states),
        _fmt_matrix("B", m.B, m.states, m.inputs),
        _fmt_matrix("G", m.G, m.states, m.tuners),
        _fmt_matrix("C", m.C, m.outputs, m.states),
        _fmt_matrix("D", m.D, m.outputs, m.inputs),
        _fmt_matrix("H", m.H, m.outputs, m.tuners),
    ]
    if m.unmeasured:
        parts += [
            _fmt_matrix("Cz", m.Cz, m.unmeasured, m.states),
            _fmt_matrix("Dz", m.Dz, m.unmeasured, m.inputs),
            _fmt_matrix("M", m.M, m.unmeasured, m.tuners),
        ]
    ev = m.eigenvalues()
    parts.append(
        "eigenvalues [rad/s]: "
        + ", ".join(f"{e.real:.4g}" + (f"{e.imag:+.4g}j" if e.imag else "") for e in ev)
    )
    dc = m.dc_gain()
    parts.append(
        _fmt_matrix(
            "DC gain (outputs / inputs+tuners)",
            np.vstack([dc["y"], dc["z"]]),
            m.outputs + m.unmeasured,
            ins,
        )
    )
    return "\n\n".join(parts) + "\n"


def timed_linearize(engine, **kw):
    """(model, seconds) of :func:`linearize` (for reports)."""
    t = time.perf_counter()
    m = linearize(engine, **kw)
    return m, time.perf_counter() - t
