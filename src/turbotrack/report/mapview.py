"""Where an engine runs on its component maps: ``turbotrack map COMPONENT``.

A compressor map is drawn as its speed lines (corrected flow against pressure ratio, one line per
tabulated corrected speed), the surge line (the map's stall R-line) and efficiency contours; a
turbine map as its speed lines (pressure ratio against corrected flow) and efficiency contours.
Everything is in the map's own, unscaled units: the engine reads its maps through the design-point
scalars, so the operating points are placed where the engine reads the table.

On the map go the operating line of a trim sweep (N1 from 60 % to 100 % at the design flight
condition, the default) and the operating points of runs (results files written by ``simulate``:
a compressor's ``<name>_Nc`` and ``<name>_Rline`` columns).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import EnvelopeError
from ..errors import MatchingError
from ..engine.model import EngineModel
from ..simulation.files import prepare_folder, save_figure
from ..simulation.warnlog import WarningLog

SWEEP_N1 = tuple(np.linspace(0.6, 1.0, 9))


def trim_sweep(engine, n1=SWEEP_N1) -> list:
    """Trims at the design flight condition over ``n1`` (fractions of design N1); points that
    do not trim are left out. Off-map warnings are collected, not shown."""

    d = engine.arch.design
    pts = []
    with WarningLog():
        for v in n1:
            try:
                pts.append(engine.trim(d["alt_m"], d["mach"], d["dT_K"], n1=float(v)))
            except MatchingError:
                continue
    return pts


def _map_xy(mo, x, y):
    """Plot coordinates of a map reading at map coordinates (x, y)."""
    r = mo.read(x, y)
    return (r.wc, r.pr) if mo.kind == "compressor" else (y, r.wp)


def _run_points(path, name, mo):
    import pandas as pd  # pandas: heavy, only for this table

    if hasattr(path, "signals"):  # a Results object in memory
        path = {c: path[c] for c in (f"{name}_Nc", f"{name}_Rline") if c in path.signals}
        if len(path) < 2 or mo.kind != "compressor":
            raise EnvelopeError(f"the run has no map coordinates of {name!r}")
        return np.array([_map_xy(mo, x, y) for x, y in zip(*path.values())])
    path = Path(path)
    if mo.kind != "compressor":
        raise EnvelopeError(
            f"--run: results record the compressors' map coordinates; {name!r} "
            "is a turbine (its map shows the trim sweep)"
        )
    if not path.is_file():
        raise EnvelopeError(f"--run {path}: no such results file (a .parquet or .csv of simulate)")
    if path.suffix not in (".parquet", ".csv"):
        raise EnvelopeError(f"--run {path}: a results file of simulate is .parquet or .csv")
    try:
        df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the user's input
        raise EnvelopeError(
            f"--run {path}: cannot read it as results ({type(exc).__name__}: {exc})"
        ) from None
    df.columns = [str(c).split(" [")[0] for c in df.columns]  # the CSV header is 'name [unit]'
    cx, cy = f"{name}_Nc", f"{name}_Rline"
    if cx not in df.columns or cy not in df.columns:
        raise EnvelopeError(
            f"--run {path}: no columns {cx}, {cy} (results of a run of this "
            "engine, written by turbotrack 0.2 or later)"
        )
    return np.array([_map_xy(mo, x, y) for x, y in zip(df[cx], df[cy])])


def map_figure(engine, name: str, path, runs=(), sweep: bool = True, ax=None) -> Path | None:
    """Draw the map of component ``name`` of ``engine`` with the trim-sweep operating line
    (``sweep``) and the operating points of the results files ``runs`` (paths, or
    (label, path) pairs); save it to ``path`` (PNG or SVG, atomically) unless an ``ax`` is
    given. Returns the path."""
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    maps = engine.data.map_objects
    if name not in maps:
        raise EnvelopeError(f"no component {name!r} with a map (components: {', '.join(maps)})")
    mo = maps[name]
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(7.5, 5.5))
    if mo.kind == "compressor":
        X, Y, E = mo.wc, mo.pr, mo.eff
        for i, nc in enumerate(mo.nc_axis):
            ax.plot(X[i], Y[i], color="0.45", lw=0.9)
            ax.annotate(f"{nc:g}", (X[i, -1], Y[i, -1]), fontsize=7, color="0.35")
        stall = np.array([_map_xy(mo, nc, mo.rline_stall) for nc in mo.nc_axis])
        ax.plot(stall[:, 0], stall[:, 1], "r-", lw=1.8, label="surge line")
        ax.set_xlabel("corrected flow (map units)")
        ax.set_ylabel("pressure ratio (map units)")
    else:
        X, Y, E = np.broadcast_to(mo.pr_axis, mo.wp.shape), mo.wp, mo.eff
        for i, npc in enumerate(mo.np_axis):
            ax.plot(X[i], Y[i], color="0.45", lw=0.9)
            ax.annotate(f"{npc:g} %", (X[i, -1], Y[i, -1]), fontsize=7, color="0.35")
        ax.set_xlabel("pressure ratio (map units)")
        ax.set_ylabel("corrected flow (map units)")
    emax = float(np.max(E))
    levels = [lv for lv in emax - np.array([0.2, 0.1, 0.06, 0.04, 0.02, 0.01]) if lv > 0]
    # contours on the map's own curvilinear grid (speed line x R-line), not a triangulation
    cs = ax.contour(
        np.asarray(X), np.asarray(Y), np.asarray(E), levels=levels, cmap="viridis", linewidths=0.8
    )
    ax.clabel(cs, fontsize=7, fmt="%.3f")
    if sweep:
        pts = trim_sweep(engine)
        if pts:
            xy = np.array([_map_xy(mo, *engine.map_coordinates(p, name)) for p in pts])
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                "bo-",
                ms=4,
                lw=1.4,
                label="operating line (trims, N1 60-100 %, design flight condition)",
            )
    for k, run in enumerate(runs):
        label, rpath = run if isinstance(run, tuple) else (Path(str(run)).stem, run)
        xy = _run_points(rpath, name, mo)
        ax.plot(xy[:, 0], xy[:, 1], ".", ms=3, color=f"C{(k + 1) % 10}", label=f"run {label}")
    d = engine.design_point
    dx, dy = _map_xy(mo, *engine.map_coordinates(d, name))
    ax.plot([dx], [dy], "k*", ms=12, label="design point")
    ax.set_title(f"{engine.name}: {name} map ({mo.name})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    if not own:
        return None

    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)


def map_command(component, engine=None, runs=(), out=None, sweep=True) -> Path:
    """What ``turbotrack map COMPONENT [--engine ...] [--run RESULTS ...] [--out FILE]`` does."""

    engine = EngineModel(engine)
    path = Path(out) if out else Path("turbotrack-out") / f"map_{component}.png"
    if path.suffix not in (".png", ".svg"):
        raise EnvelopeError(f"--out {path}: a .png or .svg file")
    if path.parent and not path.parent.exists():
        prepare_folder(path.parent)
    return map_figure(engine, component, path, runs=runs, sweep=sweep)


__all__ = ["map_figure", "map_command", "trim_sweep"]
