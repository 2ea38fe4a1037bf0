"""A trim sweep as a table: :meth:`EngineModel.sweep`."""

from __future__ import annotations

import numpy as np

from ..errors import EnvelopeError

DEFAULT_N1 = tuple(np.round(np.linspace(0.6, 1.0, 9), 6))


def sweep(engine, n1=DEFAULT_N1, *, alt_m=None, mach=None, dT_K=None, health=None, outputs=None):
    """Trims of ``engine`` over ``n1`` (fractions of design N1) at one flight condition (default
    the design point's), each warm-started from the one before, as a pandas DataFrame indexed by
    ``n1``: the columns ``outputs`` (default thrust, fuel, T4, the shaft speeds, every
    turbomachine's corrected speed, R-line or pressure ratio and surge margin) plus ``converged``;
    ``df.attrs["units"]`` names the units. A point that does not trim is a row of NaN with
    ``converged`` False (its error in ``df.attrs["errors"]``), never dropped silently."""
    import pandas as pd

    from ..errors import MatchingError
    from ..simulation.warnlog import WarningLog

    d = engine.arch.design
    alt_m = d["alt_m"] if alt_m is None else float(alt_m)
    mach = d["mach"] if mach is None else float(mach)
    dT_K = d["dT_K"] if dT_K is None else float(dT_K)
    n1 = [float(v) for v in np.atleast_1d(n1)]
    if not n1 or not all(0.2 <= v <= 1.4 for v in n1):
        raise EnvelopeError(
            f"sweep: n1 values must be fractions of design N1 in [0.2, 1.4], got {n1}"
        )
    names = list(outputs) if outputs is not None else default_outputs(engine)
    units = {n: engine.arch.resolve(n).unit for n in names}
    rows, errors, guess = [], {}, None
    with WarningLog():
        for v in n1:
            try:
                p = engine.trim(alt_m, mach, dT_K, n1=v, health=health, guess=guess)
            except MatchingError as exc:
                rows.append([np.nan] * len(names) + [False])
                errors[v] = str(exc)
                continue
            guess = p
            rows.append([p.output(n) for n in names] + [True])
    df = pd.DataFrame(rows, columns=names + ["converged"], index=pd.Index(n1, name="n1"))
    df.attrs["units"] = dict(units, n1="-", converged="-")
    df.attrs["flight"] = {"alt_m": alt_m, "mach": mach, "dT_K": dT_K}
    df.attrs["health"] = dict(health or {})
    df.attrs["errors"] = errors
    return df


def default_outputs(engine) -> list[str]:
    a = engine.arch
    names = ["Fn", "Wf", "TSFC"] + [s.speed for s in a.shafts]
    names.append("Tt" + a.elements_of("burner")[0].st_out[0])
    for e in a.elements:
        if e.kind.type == "compressor":
            names += [f"{e.name}_Nc", f"{e.name}_Rline", f"{e.name}_PR", f"{e.name}_SM"]
        elif e.kind.type == "turbine":
            names += [f"{e.name}_PR"]
    return [n for n in names if n in a.outputs or n in a.aliases]
