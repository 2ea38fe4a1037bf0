"""Rich displays for Jupyter (``_repr_html_``): an engine, an operating point, the results of a run
and a linear model each show as a small labelled table instead of ``<object at 0x...>``. Plain
HTML, no styles or scripts: it renders in Jupyter, VS Code and the docs site alike."""

from __future__ import annotations

import math
from html import escape

import numpy as np


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return "-"
        return f"{v:.6g}"
    return escape(str(v))


def _table(rows, header=None) -> str:
    h = ""
    if header:
        h = "<tr>" + "".join(f"<th>{escape(str(c))}</th>" for c in header) + "</tr>"
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table>{h}{body}</table>"


def _title(kind: str, name: str) -> str:
    return f"<p><b>{escape(kind)}</b> {escape(name)}</p>"


def engine_html(engine) -> str:
    """The engine: its elements in flow order, its shafts, its design point in brief."""
    a = engine.arch
    d = engine.design_point
    elements = [
        (e["name"], e["type"], " ".join(e.get("in", [])) + " -> " + " ".join(e.get("out", [])))
        for e in a.describe()
        if e["type"] != "shaft"
    ]
    shafts = [(s.name, s.speed, " ".join(s.elements), s.design_rpm) for s in a.shafts]
    design = [
        ("H [m]", d.alt_m),
        ("Ma [-]", d.mach),
        ("Fn [N]", d.Fn),
        ("Wf [kg/s]", d.Wf),
        ("T4 [K]", d.T4),
    ]
    return (
        _title("EngineModel", engine.name)
        + _table(design, ("design point", "value"))
        + _table(elements, ("element", "type", "stations"))
        + _table(shafts, ("shaft", "speed", "elements", "design [rpm]"))
        + f"<p>health modifiers: {escape(', '.join(engine.health_names))}; "
        f"{len(engine.outputs())} outputs (engine.outputs())</p>"
    )


def point_html(p) -> str:
    """An operating point: flight condition, solver, thrust, fuel, speeds, margins, stations."""
    d = p.to_dict()
    head = [
        ("H [m]", p.alt_m),
        ("Ma [-]", p.mach),
        ("converged", d["converged"]),
        ("iterations", d["iterations"]),
        ("Fn [N]", d["Fn_N"]),
        ("Wf [kg/s]", d["Wf_kg_s"]),
        ("T4 [K]", d["T4_K"]),
    ]
    head += [(f"{s.speed} [rpm]", d[s.speed + "_rpm"]) for s in p.arch.shafts]
    head += [
        (f"{e.name} SM [-]", d[e.name]["surge_margin"]) for e in p.arch.elements_of("compressor")
    ]
    if p.health:
        head.append(("health", ", ".join(f"{k}={v:+g}" for k, v in p.health.items())))
    st = [(s, v["Pt_Pa"], v["Tt_K"], v["W_kg_s"], v["FAR"]) for s, v in d["stations"].items()]
    return (
        _title("OperatingPoint", "")
        + _table(head, ("", "value"))
        + _table(st, ("station", "Pt [Pa]", "Tt [K]", "W [kg/s]", "FAR [-]"))
    )


def results_html(res) -> str:
    """A run: its size and state, and each estimator's thrust error."""
    t = res["t"]
    rt = res.meta.get("realtime_factor")
    head = [
        ("rows", res.n),
        ("t [s]", f"{t[0]:.3g} to {t[-1]:.4g}" if res.n else "-"),
        ("completed", res.completed),
        ("loop", res.meta.get("loop", "-")),
        ("real-time factor", rt if rt is not None else "-"),
        ("signals", len(res.signals)),
    ]
    if res.error:
        head.append(("error", res.error.get("message", "")))
    err = res.thrust_errors()
    rows = [
        (n, m["steady_pct"], m["peak_pct"], m["peak_t_s"], m["rms_pct"]) for n, m in err.items()
    ]
    out = _title("Results", res.scenario) + _table(head, ("", "value"))
    if rows:
        out += _table(rows, ("thrust error", "steady [%]", "peak [%]", "peak at [s]", "RMS [%]"))
    return out


def _matrix(name, m, rows, cols) -> str:
    body = [[r] + list(m[i]) for i, r in enumerate(rows)]
    return f"<p>{escape(name)}</p>" + _table(body, [""] + list(cols))


def linear_html(model) -> str:
    """A linear model: where it was taken, its eigenvalues, and A, B, C, D with named rows."""
    ev = model.eigenvalues()
    head = [
        ("H [m]", model.alt_m),
        ("Ma [-]", model.mach),
        ("states", ", ".join(model.states)),
        ("inputs", ", ".join(model.inputs)),
        ("outputs", ", ".join(model.outputs) + " | " + ", ".join(model.unmeasured)),
        ("tuners", ", ".join(model.tuners)),
        ("eigenvalues [rad/s]", ", ".join(f"{complex(e):.4g}" for e in ev)),
    ]
    return (
        _title("LinearModel", model.label)
        + _table(head, ("", "value"))
        + _matrix("A", model.A, model.states, model.states)
        + _matrix("B", model.B, model.states, model.inputs)
        + _matrix("C", model.C, model.outputs, model.states)
        + _matrix("D", model.D, model.outputs, model.inputs)
    )


__all__ = ["engine_html", "point_html", "results_html", "linear_html"]
