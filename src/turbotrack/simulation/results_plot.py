"""The figure of one run (:meth:`Results.plot`): a dashboard of ten panels, or one panel into a
given Matplotlib axes. It uses no pyplot state and sets no backend: in Jupyter the returned figure
shows inline, in a script it is saved to a file. Every series has a label."""

from __future__ import annotations

import numpy as np

from .run_metrics import STARTUP_S, results_estimators, thrust_error


def _lab(res, n):
    return f"{n} [{res.signals[n].unit}]"


def _legend(ax):
    if any(not ln.get_label().startswith("_") for ln in ax.lines):
        ax.legend(loc="best", fontsize=8)


def draw_pla(res, ax):
    ax.plot(res["t"], res["PLA"], "k", label="PLA")
    ax.set_ylabel(_lab(res, "PLA"))


def draw_thrust(res, ax):
    t = res["t"]
    ax.plot(t, res["Fn"] / 1e3, label="true Fn")
    for name in results_estimators(res):
        ax.plot(t, res[f"Fn_{name}"] / 1e3, ":", label=f"{name} estimate")
    if "Fn_demand" in res.signals and np.isfinite(res["Fn_demand"]).any():
        ax.plot(t, res["Fn_demand"] / 1e3, "--", label="demand")
    ax.set_ylabel("Fn [kN]")
    _legend(ax)


def draw_error(res, ax):
    """Each estimator's relative thrust error [%], the start-up shaded."""
    t = res["t"]
    for name in results_estimators(res):
        ax.plot(t, thrust_error(res, name), label=f"{name} error")
    ax.axhline(0.0, color="0.5", lw=0.6, label="_zero")
    if res.n:
        ax.axvspan(t[0], t[0] + STARTUP_S, color="0.9", label="_start-up")
    ax.set_ylabel("thrust error [%]")
    _legend(ax)


def draw_speeds(res, ax):
    for n in ("N1", "N2", "N", "N3"):
        if n in res.signals:
            ax.plot(res["t"], res[n], label=n)
    ax.set_ylabel("speed [rpm]")
    _legend(ax)


def draw_actuators(res, ax):
    t = res["t"]
    for n in ("Wf", "Wfab"):
        if n in res.signals:
            ax.plot(t, res[n], label=_lab(res, n))
    if "A8" in res.signals:
        a = ax.twinx()
        a.plot(t, res["A8"], "g:", label=_lab(res, "A8"))
        a.set_ylabel(_lab(res, "A8"))
        a.legend(loc="lower right", fontsize=8)
    ax.set_ylabel("fuel [kg/s]")
    _legend(ax)


def draw_temperatures(res, ax):
    ax.plot(res["t"], res["T4"], label="T4")
    if "meas_T5" in res.signals:
        ax.plot(res["t"], res["meas_T5"], label="T5 (sensor)")
    ax.set_ylabel("temperature [K]")
    _legend(ax)


def draw_margins(res, ax):
    for n in res.signals:
        if n.endswith("_SM") and not n.startswith("meas_"):
            ax.plot(res["t"], res[n], label=n[:-3])
    ax.set_ylabel("surge margin [-]")
    _legend(ax)


def draw_flight(res, ax):
    ax.plot(res["t"], res["alt"] / 1e3, label="H [km]")
    ax.plot(res["t"], res["Mach"], label="Ma [-]")
    ax.set_ylabel("flight condition")
    _legend(ax)


def draw_health(res, ax):
    for n, sg in res.signals.items():
        if sg.description.startswith("health modifier") and np.any(res[n] != 0):
            ax.plot(res["t"], 100 * res[n], label=n)
    ax.set_ylabel("health [%]")
    _legend(ax)


def draw_tuners(res, ax):
    """Each filter's tuner estimates [%] (what the filter believes the health is)."""
    for name in results_estimators(res):
        for n, sg in res.signals.items():
            if n.startswith(f"{name}_") and sg.description.startswith(f"{name} tuner estimate"):
                ax.plot(res["t"], 100 * res[n], lw=0.8, label=n)
    ax.set_ylabel("tuner estimates [%]")
    if ax.lines:
        ax.legend(loc="best", fontsize=6, ncol=2)


PANELS = {
    "pla": draw_pla,
    "thrust": draw_thrust,
    "error": draw_error,
    "speeds": draw_speeds,
    "actuators": draw_actuators,
    "temperatures": draw_temperatures,
    "margins": draw_margins,
    "flight": draw_flight,
    "health": draw_health,
    "tuners": draw_tuners,
}
DASHBOARD = (
    "pla",
    "thrust",
    "error",
    "speeds",
    "actuators",
    "temperatures",
    "margins",
    "flight",
    "health",
    "tuners",
)


def dashboard(res, title=None):
    """A new figure with every panel of :data:`DASHBOARD` (5 rows of 2)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 13))
    axs = fig.subplots(5, 2, sharex=True)
    for ax, key in zip(axs.ravel(), DASHBOARD):
        PANELS[key](res, ax)
        ax.grid(True, alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    ttl = title or f"scenario {res.scenario}"
    if res.error:
        ttl += f" - STOPPED at t = {res.error.get('time_s', float('nan')):.2f} s"
    fig.suptitle(ttl)
    fig.tight_layout()
    return fig


def panel(res, ax, kind: str):
    """Draw one panel (a key of :data:`PANELS`) into ``ax``; returns ``ax.figure``."""
    from ..errors import TurbotrackError

    if kind not in PANELS:
        raise TurbotrackError(f"plot kind {kind!r}: expected one of {', '.join(PANELS)}")
    PANELS[kind](res, ax)
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)
    return ax.figure
