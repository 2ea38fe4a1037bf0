"""Figures of the paper study, in the manner of the paper's Figs. 7-12 (PNG and SVG).

Each thrust figure has two columns (open loop: speed control, both filters on one engine; closed
loop: one run per filter, the thrust loop closed on its own estimate) and two rows: the thrust
(true and estimated) and, underneath, the estimation error e_F in percent, since the errors are
small against the thrust. Degradation (or transient) events are marked with vertical lines.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..engine.model import EngineModel
from ..simulation.files import atomic_path, save_figure
from ..study.matched import tradeoff_figure
from ..study.metrics import thrust_error_pct
from .mapview import map_figure

COLORS = {"true": "black", "KTF": "tab:blue", "CTF": "tab:red"}
STYLES = {"KTF": "--", "CTF": "-."}
SENSOR_LABEL = {"N1": "N1 [rpm]", "N2": "N2 [rpm]", "P3": "P3 [kPa]", "T5": "T46 = T5 [K]"}
SENSOR_SCALE = {"N1": 1.0, "N2": 1.0, "P3": 1e-3, "T5": 1.0}
TUNER_LABEL = {
    "fan_eff": "fan efficiency",
    "hpc_eff": "HPC efficiency",
    "lpt_eff": "LPT efficiency",
    "hpt_eff": "HPT efficiency",
}
DPI = 100
#: the SVG files' text is text (<text> in the figure's font family, DejaVu Sans, then the
#: viewer's sans-serif), not each glyph's outline: selectable and searchable, a fifth smaller,
#: and a fifth cheaper to write (0.45 of the study's 2.3 CPU s of SVG saves)
SVG_RC = {"svg.fonttype": "none"}


def _plt():
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    return plt


def _events(ax, exp, labels=True):
    """Vertical lines at the events; labels above the axes (outside the curves)."""
    tr = ax.get_xaxis_transform()
    for t, lab in zip(exp.events, exp.event_labels):
        ax.axvline(t, color="0.45", lw=0.9, ls=":", zorder=0, gid=f"event: {lab}")
        if labels:
            ax.text(
                t, 1.01, lab, transform=tr, va="bottom", ha="center", fontsize=7.5, color="0.25"
            )


def _plain(ax):
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    ax.grid(True, alpha=0.3)


SMOOTH_S = 0.5  # moving-average window of the thrust panels of noisy runs [s]
WIDTH = {"KTF": 2.4, "CTF": 1.2}  # the KTF wider, under the CTF: both stay visible


def _noisy(r) -> bool:
    return r.meta.get("noise", "none") != "none" and float(r.meta.get("amplitude") or 0) > 0


def _smooth(r, y):
    """A centred moving average over SMOOTH_S of a noisy run's thrust (raw otherwise)."""
    if not _noisy(r):
        return y
    n = max(int(round(SMOOTH_S / float(r.meta["dt_s"]))), 1)
    k = np.ones(n) / n
    pad = np.concatenate([np.full(n // 2, y[0]), y, np.full(n - 1 - n // 2, y[-1])])
    return np.convolve(pad, k, mode="valid")


def _filter_lines(a_f, a_e, r, f, avg, err_label):
    """Filter ``f``'s thrust estimate (averaged like the truth) and its error e_F (raw)."""

    a_f.plot(
        r["t"],
        _smooth(r, r[f"Fn_{f}"]) / 1e3,
        STYLES[f],
        color=COLORS[f],
        lw=WIDTH.get(f, 1.2),
        label=f"F_{f} (estimate)" + avg,
    )
    a_e.plot(
        r["t"], thrust_error_pct(r[f"Fn_{f}"], r["Fn"]), color=COLORS[f], lw=1.0, label=err_label
    )


def _thrust_column(axs, runs, exp, loop, filters):
    """runs: filter -> Results (closed loop) or one Results for all (open loop). With sensor
    noise the thrust panel shows SMOOTH_S moving averages (the raw true thrust in light grey);
    the error panel stays raw."""
    a_f, a_e = axs
    first = runs if loop == "open_loop" else runs[filters[0]]
    avg = f" ({SMOOTH_S:g} s average)" if _noisy(first) else ""
    if loop == "open_loop":
        r = runs
        if avg:
            a_f.plot(r["t"], r["Fn"] / 1e3, color="0.8", lw=0.6, label="F_e (true, raw)")
        a_f.plot(
            r["t"],
            _smooth(r, r["Fn"]) / 1e3,
            color=COLORS["true"],
            lw=1.6,
            label="F_e (true)" + avg,
        )
        for f in filters:
            _filter_lines(a_f, a_e, r, f, avg, f)
        a_f.set_title("open loop (speed control, both filters on one engine)", fontsize=9.5, pad=16)
    else:
        for f in filters:
            r = runs[f]
            a_f.plot(
                r["t"],
                _smooth(r, r["Fn"]) / 1e3,
                color=COLORS[f],
                lw=1.6,
                alpha=0.45,
                label=f"F_e, loop on {f}" + avg,
            )
            _filter_lines(a_f, a_e, r, f, avg, f"{f} (own loop)")
        a_f.set_title(
            "closed loop on the estimated thrust (one run per filter)", fontsize=9.5, pad=16
        )
    a_f.set_ylabel("net thrust [kN]")
    a_e.set_ylabel("e_F = (F_est - F_e) / F_e [%]")
    a_e.axhline(0.0, color="0.6", lw=0.7, gid="zero")
    a_e.set_xlabel("time t [s]")
    for a in (a_f, a_e):
        _plain(a)
    # fixed places (loc="best" searches every vertex of every line: a second per figure): the
    # thrust is highest before the first event (the lower left is free), the error smallest
    a_f.legend(loc="lower left", fontsize=7.5, framealpha=0.85)
    a_e.legend(loc="upper left", fontsize=7.5, framealpha=0.85)


def _error_ylim(axs_e, runs_all, filters, t0=1.0):
    """A common error axis for both columns, from the errors after start-up (robust to the first
    samples)."""
    vals = []
    for r, fs in runs_all:
        m = r["t"] >= t0
        for f in fs:
            vals.append(np.abs(100 * (r[f"Fn_{f}"] - r["Fn"]) / r["Fn"])[m])
    v = np.concatenate(vals) if vals else np.array([1.0])
    lim = float(np.nanmax(v)) * 1.15 or 1e-3
    for a in axs_e:
        a.set_ylim(-lim, lim)
        _startup_inset(a, lim, t0)


def _startup_inset(ax, lim, t0):
    """Where the start-up (t < t0) leaves the common error axis, an inset shows it whole, and
    the axis says so: nothing is clipped unannounced."""
    lines = [ln for ln in ax.get_lines() if np.asarray(ln.get_xdata()).size > 2]
    peak = 0.0
    for ln in lines:
        x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
        m = x < t0
        if m.any():
            peak = max(peak, float(np.nanmax(np.abs(y[m]))))
    if peak <= lim:
        return
    ins = ax.inset_axes([0.62, 0.56, 0.35, 0.4])
    for ln in lines:
        x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
        m = x <= 2.0 * t0
        ins.plot(x[m], y[m], color=ln.get_color(), lw=0.9, gid=f"{ln.get_label()} (inset)")
    ins.axhline(0.0, color="0.6", lw=0.6, gid="zero (inset)")
    ins.set_title(f"start-up, t < {2 * t0:g} s (full range)", fontsize=6.5)
    ins.tick_params(labelsize=6)
    ins.grid(True, alpha=0.3)
    ax.text(
        0.01,
        0.02,
        f"axis scaled to t >= {t0:g} s; start-up peak {peak:.2f} % (inset)",
        transform=ax.transAxes,
        fontsize=6.5,
        color="0.3",
    )
    ax.legend(loc="lower right", fontsize=7.5, framealpha=0.85)  # the inset takes the top right


def thrust_figure(exp, path_stem: Path, filters=("KTF", "CTF"), flight_panel=False):
    """Thrust true vs estimated with the error panel underneath, open and closed loop."""
    plt = _plt()
    rows = 3 if flight_panel else 2
    ratios = [2.2, 1.6, 1.2] if flight_panel else [2.2, 1.6]
    fig, axs = plt.subplots(
        rows, 2, figsize=(13, 3.0 * rows + 0.6), sharex=True, gridspec_kw={"height_ratios": ratios}
    )
    _thrust_column(axs[:2, 0], exp.runs["open_loop"], exp, "open_loop", filters)
    _thrust_column(axs[:2, 1], exp.runs["closed_loop"], exp, "closed_loop", filters)
    _error_ylim(
        axs[1, :],
        [(exp.runs["open_loop"], filters)] + [(exp.runs["closed_loop"][f], (f,)) for f in filters],
        filters,
    )
    if flight_panel:
        for j, r in enumerate((exp.runs["open_loop"], exp.runs["closed_loop"]["CTF"])):
            a = axs[2, j]
            a.plot(r["t"], r["PLA"], color="tab:green", label="PLA [deg]")
            a.plot(r["t"], 10 * r["Mach"], color="tab:purple", label="10 x Mach [-]")
            a.plot(r["t"], r["alt"] / 100, color="tab:brown", label="altitude [100 m]")
            a.set_ylabel("flight condition")
            a.set_xlabel("time t [s]")
            a.legend(loc="center right", fontsize=7.5)
            _plain(a)
        axs[1, 0].set_xlabel("")
        axs[1, 1].set_xlabel("")
    for a in axs.ravel():
        _events(a, exp, labels=(a in axs[0]))
    fig.suptitle(f"{exp.id} ({exp.figure} of the paper): {exp.title}", fontsize=12)
    fig.tight_layout()
    return _save(fig, path_stem)


def settings_figure(
    ideal: dict, realistic: dict, path_stem: Path, ids=("P1", "P2", "P5"), lean: dict | None = None
):
    """The thrust error e_F of both filters (open loop) in the ideal setting (left), the
    realistic one (informed onboard models) and, with ``lean``, the realistic one with lean
    onboard models (right), one row per experiment: the settings side by side."""

    plt = _plt()
    cols = [("ideal", ideal), ("realistic (informed)", realistic)]
    if lean is not None:
        cols.append(("realistic (lean)", lean))
    nc = len(cols)
    fig, axs = plt.subplots(len(ids), nc, figsize=(6.5 * nc, 2.7 * len(ids) + 0.8), squeeze=False)
    for i, k in enumerate(ids):
        for j, (setting, exps) in enumerate(cols):
            exp = exps[k]
            r = exp.runs["open_loop"]
            a = axs[i, j]
            for f in ("KTF", "CTF"):
                a.plot(
                    r["t"],
                    thrust_error_pct(r[f"Fn_{f}"], r["Fn"]),
                    STYLES[f],
                    color=COLORS[f],
                    lw=WIDTH.get(f, 1.2),
                    label=f,
                )
            a.axhline(0.0, color="0.6", lw=0.7, gid="zero")
            a.set_ylabel(f"{k}: e_F [%]")
            a.set_title(f"{k} {setting}: {exp.title}", fontsize=9, pad=14)
            _events(a, exp)
            _plain(a)
            a.legend(loc="upper left", fontsize=7.5, framealpha=0.85)
        for j in range(nc):
            axs[i, j].set_xlabel("time t [s]")
    fig.suptitle(
        "Thrust error e_F, open loop: ideal setting (the real engine is the model) and "
        "realistic setting (reference-real, flow wear; informed"
        + (" and lean" if lean is not None else "")
        + " onboard models)",
        fontsize=11,
    )
    fig.tight_layout()
    return _save(fig, path_stem)


def tuner_figure(exp, path_stem: Path):
    """P3 (Fig. 9): the CTF tuner estimates against the true efficiency deltas (KTF thin)."""
    plt = _plt()
    r = exp.runs["open_loop"]
    fig, axs = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for a, h in zip(axs.ravel(), ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff")):
        a.plot(r["t"], 100 * r[h], color=COLORS["true"], lw=1.8, label="true delta")
        a.plot(r["t"], 100 * r[f"CTF_{h}"], color=COLORS["CTF"], lw=1.2, label="CTF estimate")
        a.plot(
            r["t"],
            100 * r[f"KTF_{h}"],
            STYLES["KTF"],
            color=COLORS["KTF"],
            lw=0.9,
            alpha=0.8,
            label="KTF estimate",
        )
        a.set_title(TUNER_LABEL[h], fontsize=10)
        a.set_ylabel("efficiency delta [%]")
        _plain(a)
        _events(a, exp, labels=False)
    for a in axs[1]:
        a.set_xlabel("time t [s]")
    axs[0, 0].legend(loc="lower left", fontsize=8)
    fig.suptitle(
        "P3 (Fig. 9): tuner estimates at the design point (view of the P1 open-loop "
        "run); dotted lines: degradation steps fan, LPT, HPC, HPT",
        fontsize=11,
    )
    fig.tight_layout()
    return _save(fig, path_stem)


def tracking_figure(exp, path_stem: Path, filt="CTF"):
    """P4 (Fig. 10): measured outputs of the engine and of the onboard model under the CTF,
    with the residual (y_engine - y_model) / y_engine underneath each."""
    plt = _plt()
    r = exp.runs["open_loop"]
    fig, axs = plt.subplots(
        4, 2, figsize=(12, 9), sharex=True, gridspec_kw={"height_ratios": [2, 1, 2, 1]}
    )
    for k, s in enumerate(("N1", "N2", "P3", "T5")):
        row, col = 2 * (k // 2), k % 2
        a, b = axs[row, col], axs[row + 1, col]
        sc = SENSOR_SCALE[s]
        a.plot(r["t"], sc * r[f"meas_{s}"], color=COLORS["true"], lw=1.8, label="engine (sensor)")
        a.plot(
            r["t"],
            sc * r[f"{filt}_y_{s}"],
            "--",
            color=COLORS[filt],
            lw=1.2,
            label=f"onboard model ({filt})",
        )
        a.set_ylabel(SENSOR_LABEL[s])
        a.legend(loc="lower left", fontsize=7.5, framealpha=0.85)
        b.plot(
            r["t"],
            100 * (r[f"meas_{s}"] - r[f"{filt}_y_{s}"]) / r[f"meas_{s}"],
            color=COLORS[filt],
            lw=1.0,
            gid=f"residual {s} ({filt})",
        )
        b.axhline(0, color="0.6", lw=0.7, gid="zero")
        b.set_ylabel("residual [%]")
        m = r["t"] >= 1.0
        lim = (
            1.15
            * float(np.max(np.abs(100 * (r[f"meas_{s}"] - r[f"{filt}_y_{s}"]) / r[f"meas_{s}"])[m]))
            or 1e-4
        )
        b.set_ylim(-lim, lim)
        for x in (a, b):
            _plain(x)
            _events(x, exp, labels=False)
    for a in axs[-1]:
        a.set_xlabel("time t [s]")
    fig.suptitle(
        "P4 (Fig. 10): measured outputs tracked by the CTF's onboard model at the design "
        "point (view of the P1 open-loop run)",
        fontsize=11,
    )
    fig.tight_layout()
    return _save(fig, path_stem)


def _save(fig, stem: Path) -> dict:
    plt = _plt()
    stem = Path(stem)

    stem.parent.mkdir(parents=True, exist_ok=True)
    png, svg = stem.with_suffix(".png"), stem.with_suffix(".svg")
    data = stem.with_suffix(".parquet")
    import matplotlib  # matplotlib: heavy, only for figures

    try:
        save_figure(fig, png, dpi=DPI)
        with matplotlib.rc_context(SVG_RC):
            save_figure(fig, svg)
        save_series(fig, data)
    finally:
        plt.close(fig)
    return {"png": png, "svg": svg, "parquet": data}


def figure_series(fig):
    """Every line drawn in ``fig`` as one long table: panel (index and y label), series (the
    line's label; for a line kept out of the legend, its name given as the line's ``gid``, e.g.
    ``event: PLA step`` or ``zero``), x, y: the data behind the figure, exactly as plotted."""
    import pandas as pd  # pandas: heavy, only for this table

    panel, plabel, series, xs, ys = [], [], [], [], []
    for k, ax in enumerate(fig.axes):
        for j, line in enumerate(ax.get_lines()):
            x = np.asarray(line.get_xdata(), dtype=float)
            y = np.asarray(line.get_ydata(), dtype=float)
            if x.size == 0:
                continue
            x, y = np.broadcast_arrays(x, y)  # a scalar beside an array, as a DataFrame takes it
            label = line.get_label()
            name = label if not label.startswith("_") else (line.get_gid() or f"line {j}")
            panel.append(np.full(x.size, k, dtype=np.int64))
            plabel.append((ax.get_ylabel() or ax.get_title(), x.size))
            series.append((name, x.size))
            xs.append(x.ravel())
            ys.append(y.ravel())
    if not xs:
        return pd.DataFrame(columns=["panel", "panel_label", "series", "x", "y"])
    # one table built at once (a frame per line and a concat took 50 ms a figure)
    return pd.DataFrame(
        {
            "panel": np.concatenate(panel),
            "panel_label": _repeat_text(plabel),
            "series": _repeat_text(series),
            "x": np.concatenate(xs),
            "y": np.concatenate(ys),
        }
    )


def _repeat_text(pairs) -> np.ndarray:
    """An object column of each (text, count) repeated count times."""
    out = np.empty(sum(n for _, n in pairs), dtype=object)
    i = 0
    for text, n in pairs:
        out[i : i + n] = text
        i += n
    return out


def save_series(fig, path) -> Path:
    """:func:`figure_series` of ``fig`` to a Parquet file (atomically)."""

    with atomic_path(path) as tmp:
        figure_series(fig).to_parquet(tmp, index=False)
    return Path(path)


def figure_jobs(exps: dict, out_dir, engine=None, matched=None, realistic=None, lean=None) -> list:
    """The study's figures as (key, function, args): module-level functions of picklable
    arguments, so they can run on a cluster's workers. ``realistic``: the realistic setting's
    experiments (adds its P2 figure and the side-by-side error figure); ``lean``: the realistic
    setting's with lean onboard models (a third column of that figure)."""
    out = Path(out_dir)
    jobs = [
        ("fig_p1", thrust_figure, (exps["P1"], out / "fig_p1_design_point")),
        ("fig_p2", thrust_figure, (exps["P2"], out / "fig_p2_off_design")),
        ("fig_p3", tuner_figure, (_open_loop(exps["P1"]), out / "fig_p3_tuners")),
        ("fig_p4", tracking_figure, (_open_loop(exps["P1"]), out / "fig_p4_tracking")),
        ("fig_p5", _transient_figure, (exps["P5"], out / "fig_p5_transients")),
        ("fig_p6", thrust_figure, (exps["P6"], out / "fig_p6_sensor_noise")),
    ]
    if realistic is not None:
        jobs += [
            ("fig_p2_realistic", thrust_figure, (realistic["P2"], out / "fig_p2_realistic")),
            (
                "fig_settings",
                settings_figure,
                (
                    *(_open_loops(d, _SETTINGS_IDS) for d in (exps, realistic)),
                    out / "fig_settings",
                    _SETTINGS_IDS,
                    None if lean is None else _open_loops(lean, _SETTINGS_IDS),
                ),
            ),
        ]
    if matched is not None:
        jobs.append(("fig_p6_tradeoff", tradeoff_figure, (matched, out / "fig_p6_tradeoff")))
    if engine is not None:
        runs = [
            ("P1 open loop", exps["P1"].runs["open_loop"]),
            ("P5 open loop", exps["P5"].runs["open_loop"]),
        ]
        for name in [e.name for e in engine.arch.elements_of("compressor")][:3]:
            jobs.append(
                (
                    f"fig_map_{name}",
                    map_study_figure,
                    (engine.definition, name, runs, out / f"fig_map_{name}"),
                )
            )
    return jobs


_SETTINGS_IDS = ("P1", "P2", "P5")


def _open_loop(exp):
    """``exp`` with its open-loop run alone (what a figure of it alone draws: its arguments
    travel to a worker, the closed-loop runs need not)."""
    return replace(exp, runs={k: r for k, r in exp.runs.items() if k == "open_loop"})


def _open_loops(exps: dict, ids) -> dict:
    return {k: _open_loop(exps[k]) for k in ids}


# what each figure of the study needs: the runs (setting, experiment, loop) it draws, or
# "matched" (the P6 matched comparison); the maps need the ideal P1 and P5 open-loop runs
_BOTH = ("open_loop", "closed_loop")
FIGURE_NEEDS = {
    "fig_p1": tuple(("ideal", "P1", lp) for lp in _BOTH),
    "fig_p2": tuple(("ideal", "P2", lp) for lp in _BOTH),
    "fig_p3": (("ideal", "P1", "open_loop"),),
    "fig_p4": (("ideal", "P1", "open_loop"),),
    "fig_p5": tuple(("ideal", "P5", lp) for lp in _BOTH),
    "fig_p6": tuple(("ideal", "P6", lp) for lp in _BOTH),
    "fig_p2_realistic": tuple(("realistic", "P2", lp) for lp in _BOTH),
    "fig_settings": tuple(
        (st, k, "open_loop")
        for st in ("ideal", "realistic", "realistic_lean")
        for k in ("P1", "P2", "P5")
    ),
    "fig_p6_tradeoff": ("matched",),
    "maps": (("ideal", "P1", "open_loop"), ("ideal", "P5", "open_loop")),
}


def figure_keys(jobs_key: str) -> str:
    """The FIGURE_NEEDS entry of a figure job key (the map figures share "maps")."""
    return "maps" if jobs_key.startswith("fig_map_") else jobs_key


def submit_figure_jobs(client, jobs: list, scattered: dict, priority: int = 0) -> list:
    """Submit figure jobs (key, function, args) to a Dask client; every argument object travels
    to the workers once (``scattered`` caches its future by id). Returns [(key, future)]."""

    def ship(a):
        if isinstance(a, (str, int, float, Path)) or a is None:
            return a
        if id(a) not in scattered:
            # one future per object: scatter() of a bare dict or list would scatter its items
            # under their own keys (two dicts with the same keys would share them)
            scattered[id(a)] = (client.scatter([a], hash=False)[0], a)
        return scattered[id(a)][0]

    from ..batch.plain import plain_call  # deferred: batch pulls in pandas and pyarrow

    return [
        (
            key,
            client.submit(plain_call, fn, *[ship(a) for a in args], pure=False, priority=priority),
        )
        for key, fn, args in jobs
    ]


def figure_results(futs, out_dir) -> dict:
    """The files of figure jobs run on workers (:func:`submit_figure_jobs`): key -> {format:
    path}, each answer decoded from plain data and held to the figures' shape (paths inside
    ``out_dir``); raises :class:`~turbotrack.errors.ResultRefused`."""
    from ..batch.plain import answer  # deferred: batch pulls in pandas and pyarrow
    from ..errors import ResultRefused

    root = Path(out_dir).resolve()
    out = {}
    for key, f in futs:
        files = answer(f, f"figure {key}")
        if not isinstance(files, dict) or not all(
            isinstance(k, str)
            and isinstance(p, (str, Path))
            and Path(p).resolve().is_relative_to(root)
            for k, p in files.items()
        ):
            raise ResultRefused(f"figure {key}: not the files of a figure in {root}")
        out[key] = files
    return out


def _transient_figure(exp, stem):
    return thrust_figure(exp, stem, flight_panel=True)


def make_figures(
    exps: dict, out_dir, engine=None, matched=None, client=None, realistic=None, lean=None
) -> dict:
    """All figures of the study into ``out_dir``: name -> {'png', 'svg', 'parquet'}; keys fig_p1
    ... fig_p6 in the order of the paper (Figs. 7-12), then the P6 trade-off and the maps. With a
    Dask ``client`` the figures are drawn on its workers in parallel."""
    jobs = figure_jobs(exps, out_dir, engine, matched, realistic, lean)
    if client is None:
        return {key: fn(*args) for key, fn, args in jobs}
    # the runs travel to the workers once each, not inside every task's graph
    futs = submit_figure_jobs(client, jobs, {})
    return figure_results(futs, out_dir)


_ENGINES = {}


def map_study_figure(definition, name, runs, stem):
    """The map of compressor ``name`` with the trim-sweep operating line and ``runs`` (label,
    Results) on it (see :mod:`turbotrack.report.mapview`)."""

    if definition.sha256 not in _ENGINES:
        _ENGINES[definition.sha256] = EngineModel(definition)
    fig, ax = _plt().subplots(figsize=(7.5, 5.5))
    map_figure(_ENGINES[definition.sha256], name, None, runs=runs, ax=ax)
    fig.tight_layout()
    return _save(fig, stem)


__all__ = [
    "make_figures",
    "thrust_figure",
    "tuner_figure",
    "tracking_figure",
    "settings_figure",
    "figure_series",
    "save_series",
    "map_study_figure",
    "figure_jobs",
    "submit_figure_jobs",
    "FIGURE_NEEDS",
]
