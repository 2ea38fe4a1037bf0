"""Linear models for other tools: a python-control ``StateSpace`` with named signals, and files
for MATLAB (``.mat``) and NumPy (``.npz``).

:func:`state_space` is the package's top-level ``turbotrack.linearize``: an operating point given
as a power lever angle, a fan speed or a turbine inlet temperature, health values at that point,
the model in normalized or physical units. :func:`save_model` writes a model with its operating
point, signal names and units; :func:`load_model_file` reads either format back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import EnvelopeError
from .linearize import DEFAULT_TUNERS, LinearModel, linearize

UNITS = ("normalized", "physical")
FORMATS = (".npz", ".mat")


def state_space(
    engine=None,
    point=None,
    *,
    alt_m: float = 0.0,
    mach: float = 0.0,
    dT_K: float = 0.0,
    pla: float | None = None,
    n1: float | None = None,
    t4: float | None = None,
    wf: float | None = None,
    health: Mapping | None = None,
    tuners: Sequence[str] = DEFAULT_TUNERS,
    outputs: Sequence[str] = ("N1", "N2", "P3", "T5"),
    unmeasured: Sequence[str] = ("Fn",),
    units: str = "normalized",
    step: float | None = None,
):
    """The small-perturbation model of an engine at an operating point as a python-control
    ``StateSpace``.

    ``engine``: an :class:`~turbotrack.EngineModel`, a packaged engine name or a definition
    file (default the reference engine). The point: ``point`` (a trimmed OperatingPoint), or
    ``alt_m`` [m], ``mach`` [-], ``dT_K`` [K] and one of ``pla`` [deg], ``n1`` [fraction of
    design N1], ``t4`` [K] or ``wf`` [kg/s] (none: n1 = 1). ``health``: modifier values at the
    point (``{"hpc_eff": -0.01}``). ``tuners``: the health parameters that become inputs after the
    actuators. ``units``: ``"normalized"`` (relative deviations, the paper's) or
    ``"physical"`` (rpm, kg/s, m^2, Pa, K, N; tuners fractional).

    Signals are named: states = the shaft speeds, inputs = actuators + tuners, outputs =
    ``outputs`` + ``unmeasured``. For the matrices with the operating point and the sweep, use
    :func:`turbotrack.linear.linearize` (a :class:`LinearModel`).
    """
    return linear_model(
        engine,
        point,
        alt_m=alt_m,
        mach=mach,
        dT_K=dT_K,
        pla=pla,
        n1=n1,
        t4=t4,
        wf=wf,
        health=health,
        tuners=tuners,
        outputs=outputs,
        unmeasured=unmeasured,
        step=step,
    ).ss(_units(units))


def linear_model(engine=None, point=None, **kw) -> LinearModel:
    """:func:`turbotrack.linear.linearize` with ``engine`` also a name or a file."""
    from ..engine.model import EngineModel

    if not isinstance(engine, EngineModel):
        engine = EngineModel(engine)
    return linearize(engine, point, **kw)


def _units(units):
    if units not in UNITS:
        raise EnvelopeError(f"units = {units!r} is not one of {', '.join(UNITS)}")
    return units


def model_arrays(model: LinearModel, units: str = "normalized") -> dict:
    """What :func:`save_model` writes: the full state-space matrices (``A, B, C, D`` of
    :meth:`LinearModel.ss`), the split ones (``B_u, G, C_y, D_u, H, Cz, Dz, M``), the signal
    names and units, the operating point values and the flight condition."""
    units = _units(units)
    sys = model.ss(units)
    m = model.matrices(units)
    su = model.signal_units(units)
    names = {
        "states": list(model.states),
        "inputs": list(model.inputs) + list(model.tuners),
        "outputs": list(model.outputs) + list(model.unmeasured),
    }
    d = {
        "A": np.asarray(sys.A),
        "B": np.asarray(sys.B),
        "C": np.asarray(sys.C),
        "D": np.asarray(sys.D),
        "B_u": m["B"],
        "G": m["G"],
        "C_y": m["C"],
        "D_u": m["D"],
        "H": m["H"],
        "Cz": m["Cz"],
        "Dz": m["Dz"],
        "M": m["M"],
        "x0": np.asarray(model.x0),
        "u0": np.asarray(model.u0),
        "y0": np.asarray(model.y0),
        "z0": np.asarray(model.z0),
        "h0": np.asarray(model.h0),
        "alt_m": float(model.alt_m),
        "mach": float(model.mach),
        "dT_K": float(model.dT_K),
        "units": units,
    }
    for k, v in names.items():
        d[k] = np.array(v, dtype=object if not v else None)
        d[k + "_units"] = np.array([su[n] for n in v])
    return d


def save_model(model: LinearModel, path, units: str = "normalized") -> Path:
    """Write ``model`` to ``path``: ``.npz`` (``numpy.load``) or ``.mat`` (MATLAB, with
    ``scipy.io.savemat``; ``scipy.io.loadmat`` reads it back), atomically."""
    from ..simulation.files import atomic_path

    path = Path(path)
    if path.suffix not in FORMATS:
        raise EnvelopeError(
            f"--out {path}: the format follows the suffix, one of {', '.join(FORMATS)}"
        )
    from ..simulation.files import prepare_folder

    prepare_folder(path.parent if str(path.parent) else ".")
    d = model_arrays(model, units)
    with atomic_path(path) as tmp:
        if path.suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(f, **d)
        else:
            import scipy.io

            scipy.io.savemat(tmp, d)
    return path


def load_model_file(path) -> dict:
    """The arrays of a file written by :func:`save_model` (names as lists of str)."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    else:
        import scipy.io

        d = {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}
    out = {}
    for k, v in d.items():
        if k in ("states", "inputs", "outputs") or k.endswith("_units") or k == "units":
            out[k] = [str(s).strip() for s in np.atleast_1d(v)]
            if k == "units":
                out[k] = out[k][0]
        elif k in ("alt_m", "mach", "dT_K"):
            out[k] = float(np.asarray(v).ravel()[0])
        else:
            out[k] = np.asarray(v, dtype=float)
            if k in ("x0", "u0", "y0", "z0", "h0"):
                out[k] = out[k].ravel()
    return out


__all__ = [
    "state_space",
    "linear_model",
    "save_model",
    "load_model_file",
    "model_arrays",
    "UNITS",
    "FORMATS",
]
