"""The leaderboard: ``leaderboard.json`` (one stable shape, for others to read),
``leaderboard.md`` and ``leaderboard.html`` (error distributions per condition, each estimator
against the limit).

``leaderboard.json``::

    {"suites": [...], "split": "test", "seed": S, "onboard": "informed", "sensors": "paper",
     "engines": N, "quick": false, "prior": {...the fleet prior...},
     "conditions": {CONDITION: {"suite", "label", "engines"}},
     "estimators": {NAME: {"kind", "cost_us_per_sample", "loop", "sensors",
                           "conditions": {CONDITION: {"runs", "steady_p50_pct", "steady_p95_pct",
                              "steady_max_pct", "transient_peak_p95_pct", "coverage95",
                              "limit_p95_pct", "ratio_to_limit", "limit_here_p95_pct",
                              "ratio_to_limit_here", ... (metrics.condition_metrics)}}}},
     "runs", "failed", "timing", "completed", "limit",
     "envelopes": {CASE: {"t_s": [...], NAME: {"runs", "p05", "p50", "p95"}}}}

``envelopes``: the transient error envelopes of the fleet cases whose PLA moves
(:mod:`turbotrack.benchmark.traces`): per time, the 5 / 50 / 95 % points of e_F [%] over the
fleet's runs that the estimator finished.

``limit_p95_pct`` is the 95th percentile of |e_F| over the fleet of the best estimator to first
order: the linear-Gaussian posterior (:mod:`turbotrack.benchmark.limit`; 1.96 times its thrust
standard deviation at one noise amplitude, the fleet's mixture of amplitudes here), and
``ratio_to_limit`` the estimator's ``steady_p95_pct`` over it; both are null where no limit is
computed (the suites other than fleet). ``limit_here_p95_pct`` is the p95 that estimator has on
the very engines evaluated (:mod:`turbotrack.benchmark.sample_limit`: their drawn unknowns, the
noise integrated out) and ``ratio_to_limit_here`` the ratio to it: with few engines the sample's
p95 differs from the prior's by sampling, and this ratio takes that out.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math

import numpy as np

from ..simulation.files import layout_done, write_text
from ..study.metrics import finite_or_none
from . import metrics as M
from .runs import RUN_METRICS

SHAPE_KEYS = (
    "steady_p50_pct",
    "steady_p95_pct",
    "steady_max_pct",
    "transient_peak_p95_pct",
    "coverage95",
    "limit_p95_pct",
    "ratio_to_limit",
    "limit_here_p95_pct",
    "ratio_to_limit_here",
)


def build_leaderboard(spec, pri, cases, df, names, cost, sensors, timing, limits=None) -> dict:
    """The leaderboard document (see the module docstring); ``limits``: case id -> the
    limit's p95 [%] over the prior, or {"p95_pct": it, "here_p95_pct": the limit's estimator's
    p95 on the engines evaluated} (:func:`.runs.condition_limit`), where one is computed."""
    limits = {k: v if isinstance(v, dict) else {"p95_pct": v} for k, v in (limits or {}).items()}
    here = {k: v.get("here_p95_pct") for k, v in limits.items()}
    limits = {k: v.get("p95_pct") for k, v in limits.items()}
    ok = df[df["status"] == "ok"]
    conds = {}
    for c in cases:
        conds[c.id] = {
            "suite": c.suite,
            "label": c.label,
            "engines": spec.n_engines() if c.fleet else 1,
        }
    ests = {}
    for t in spec.tables:
        n = t["name"]
        per = {}
        for ci, c in enumerate(cases):
            sub = ok[ok["case"] == ci]
            rows = {m: sub[f"{n}_{m}"].to_numpy(float) for m in RUN_METRICS}
            cm = M.condition_metrics(
                {
                    "steady": rows["steady_pct"],
                    "peak": rows["peak_pct"],
                    "iae": rows["iae_pct_s"],
                    "t90": rows["t90_s"],
                    "t90_missed": rows["t90_missed"],
                    "noise": rows["noise_pct"],
                    "false_alarms": rows["false_alarms"],
                    "missed": rows["missed"],
                    "latency": rows["latency_s"],
                    "coverage": rows["coverage"],
                    "width": rows["width_pct"],
                    "nll": rows["nll"],
                }
            )
            cm["runs"] = int(np.isfinite(rows["steady_pct"]).sum())
            cm["diverged"] = int(np.nansum(rows["diverged"]))
            cm["failed"] = int(((df["case"] == ci) & (df["status"] != "ok")).sum())
            lim = limits.get(c.id)
            cm["limit_p95_pct"] = lim
            p95 = cm["steady_p95_pct"]
            cm["ratio_to_limit"] = p95 / lim if lim and p95 is not None else None
            lh = here.get(c.id)
            cm["limit_here_p95_pct"] = lh
            cm["ratio_to_limit_here"] = p95 / lh if lh and p95 is not None else None
            per[c.id] = cm
        cst = cost.get(n, {})
        loops = ok["loop_compiled"].to_numpy(float)
        ests[n] = {
            "kind": t["kind"],
            # what the benchmark set on it (evaluate.BENCHMARK_SETTINGS), e.g. the EKF's relin_s
            "settings": {k: v for k, v in t.items() if k not in ("kind", "name", "sensors")},
            "cost_us_per_sample": cst.get("cost_us_per_sample"),
            "loop": cst.get("loop"),
            "runs_loop": (
                None
                if loops.size == 0
                else (
                    "compiled"
                    if np.all(loops == 1)
                    else "python"
                    if np.all(loops == 0)
                    else "mixed"
                )
            ),
            "sensors": list(sensors),
            "conditions": per,
        }
    have_limit = any(v is not None for v in limits.values())
    for c in cases:
        conds[c.id]["limit_p95_pct"] = limits.get(c.id)
        conds[c.id]["limit_here_p95_pct"] = here.get(c.id)
    doc = {
        "benchmark": "turbotrack evaluate",
        "suites": list(spec.suites),
        "split": spec.split,
        "seed": spec.seed,
        "onboard": spec.onboard,
        "sensors": spec.sensors,
        "sensor_names": list(sensors),
        "engines": spec.n_engines(),
        "quick": spec.quick,
        "prior": pri,
        "limit": (
            "turbotrack.benchmark.limit.thrust_limit at each fleet case's settled condition "
            "(realistic control, the settled window, the fleet's sensor suite): the 95th "
            "percentile of |e_F| over the fleet (its noise amplitudes in equal shares) of the "
            "linear-Gaussian posterior; steady-state fleet cases only. limit_here: the p95 of "
            "the posterior mean's error on the engines evaluated (their drawn scatter, wear, "
            "map shape and biases; the noise integrated out: turbotrack.benchmark."
            "sample_limit), the limit those engines allow"
            if have_limit
            else None
        ),
        "conditions": conds,
        "estimators": ests,
        "runs": int(len(df)),
        "failed": int((df["status"] != "ok").sum()),
        "timing": timing,
    }
    return finite_or_none(doc)


def _fmt(v, nd=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, int):
        return str(v)
    return f"{v:.{nd}f}"


def markdown(doc) -> str:
    lines = [
        "# Thrust-estimator leaderboard",
        "",
        f"Suites {', '.join(doc['suites'])}; split `{doc['split']}`, seed {doc['seed']}, "
        f"{doc['engines']} engines; onboard model `{doc['onboard']}`; sensors "
        f"`{doc['sensors']}` ({', '.join(doc['sensor_names'])}); "
        f"{doc['runs']} runs ({doc['failed']} failed)" + (" (quick)" if doc["quick"] else "") + ".",
        "",
        "Thrust error |e_F| [%] over the fleet: settled steady p50 / p95 / max, transient peak "
        "p95, t90 after the health step p50 [s], 95 % interval coverage, the limit (the fleet's "
        "p95 of the linear-Gaussian posterior, turbotrack.benchmark.limit) and the steady p95's "
        "ratio to it, and the limit on these engines (the posterior mean's p95 on the engines "
        "evaluated, turbotrack.benchmark.sample_limit: on few engines the two differ by "
        "sampling) and the ratio to that"
        + ("" if doc["limit"] else " (no limit computed: -)")
        + ".",
        "",
    ]
    lines.append("| estimator | cost [us/sample] | loop |")
    lines.append("|---|---:|---|")
    for n, e in doc["estimators"].items():
        lines.append(f"| {n} | {_fmt(e['cost_us_per_sample'], 1)} | {e['loop'] or '-'} |")
    lines.append("")
    for cid, c in doc["conditions"].items():
        lines += [
            f"## {cid}: {c['label']}",
            "",
            "| estimator | steady p50 | p95 | max | peak p95 | t90 p50 | false alarms | missed "
            "| coverage95 | limit p95 | ratio | limit here | ratio here |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for n, e in doc["estimators"].items():
            m = e["conditions"][cid]
            lines.append(
                f"| {n} | {_fmt(m['steady_p50_pct'])} | {_fmt(m['steady_p95_pct'])} | "
                f"{_fmt(m['steady_max_pct'])} | {_fmt(m['transient_peak_p95_pct'])} | "
                f"{_fmt(m['t90_p50_s'], 2)} | {m['false_alarms']} | "
                f"{_fmt(m['missed_detections'])} | {_fmt(m['coverage95'])} | "
                f"{_fmt(m['limit_p95_pct'])} | {_fmt(m['ratio_to_limit'], 2)} | "
                f"{_fmt(m.get('limit_here_p95_pct'))} | {_fmt(m.get('ratio_to_limit_here'), 2)} |"
            )
        lines.append("")
    return "\n".join(lines)


def _figure_png(doc, df, cases) -> str:
    """Boxes of |steady error| per condition and estimator (log scale), the limit as a mark;
    base64 PNG."""
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    ok = df[df["status"] == "ok"]
    names = list(doc["estimators"])
    fig, axs = plt.subplots(2, 1, figsize=(max(8, 1.1 * len(cases)), 8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    w = 0.8 / max(1, len(names))
    for ax, col, title in (
        (axs[0], "steady_pct", "|settled steady thrust error| [%]"),
        (axs[1], "peak_pct", "transient peak |thrust error| after start-up [%]"),
    ):
        for j, n in enumerate(names):
            data = []
            for ci in range(len(cases)):
                v = np.abs(ok.loc[ok["case"] == ci, f"{n}_{col}"].to_numpy(float))
                v = v[np.isfinite(v) & (v > 0)]
                data.append(v if v.size else np.array([np.nan]))
            pos = np.arange(len(cases)) + (j - (len(names) - 1) / 2) * w
            bp = ax.boxplot(data, positions=pos, widths=0.9 * w, patch_artist=True, whis=(5, 95))
            for b in bp["boxes"]:
                b.set_facecolor(colors[j % len(colors)])
                b.set_alpha(0.5)
            ax.plot([], [], "s", color=colors[j % len(colors)], alpha=0.5, label=n)
        if col == "steady_pct":
            for ci, c in enumerate(cases):
                lim = doc["estimators"][names[0]]["conditions"][c.id]["limit_p95_pct"]
                if lim:
                    ax.plot([ci - 0.45, ci + 0.45], [lim, lim], "k--", lw=1)
            ax.plot([], [], "k--", lw=1, label="limit (1.96 sigma)")
        ax.set_xticks(np.arange(len(cases)), [c.id for c in cases], fontsize=7, rotation=30)
        ax.set_yscale("log")
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=min(5, len(names) + 1))
    fig.tight_layout()
    layout_done(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _envelope_png(doc) -> str:
    """One panel per traced case: each estimator's 5-95 % band of e_F over the fleet against
    time, its median as a line; base64 PNG ("" when there is none)."""
    env = {cid: e for cid, e in (doc.get("envelopes") or {}).items() if len(e) > 1}
    if not env:
        return ""
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axs = plt.subplots(len(env), 1, figsize=(9, 3.6 * len(env)), squeeze=False)
    for ax, (cid, e) in zip(axs[:, 0], env.items()):
        t = np.asarray(e["t_s"])
        for j, n in enumerate(doc["estimators"]):
            if n not in e:
                continue
            c = colors[j % len(colors)]
            ax.fill_between(t, e[n]["p05"], e[n]["p95"], color=c, alpha=0.2, lw=0)
            ax.plot(t, e[n]["p50"], color=c, lw=1.2, label=f"{n} ({e[n]['runs']} runs)")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_title(f"{cid}: {doc['conditions'][cid]['label']}", fontsize=9)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.set_ylabel("e_F [%]: median, 5-95 % band", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    layout_done(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def html_page(doc, df, cases) -> str:
    md = markdown(doc)
    body = []
    for line in md.splitlines():
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("|---"):
            continue
        elif line.startswith("|"):
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        elif line:
            body.append(f"<p>{html.escape(line)}</p>")
    out, in_table = [], False
    for b in body:
        if b.startswith("<tr>") and not in_table:
            out.append("<table>")
            in_table = True
        if not b.startswith("<tr>") and in_table:
            out.append("</table>")
            in_table = False
        out.append(b)
    if in_table:
        out.append("</table>")
    img = ""
    if len(df):
        img = (
            "<h2>Error distributions per condition (boxes: quartiles; whiskers: 5-95 %; "
            "dashes: the limit)</h2>"
            f'<img alt="error distributions" src="data:image/png;base64,{_figure_png(doc, df, cases)}">'
        )
    env = _envelope_png(doc)
    if env:
        img += (
            "<h2>Transient error envelopes (the fleet's 5-95 % band of e_F and its median "
            "against time; an estimator the run stopped is left out of that run)</h2>"
            f'<img alt="transient error envelopes" src="data:image/png;base64,{env}">'
        )
    style = "body{font-family:sans-serif;max-width:1200px}td{padding:2px 8px;text-align:right}"
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>turbotrack leaderboard</title>"
        f"<style>{style}</style></head><body>{out[0]}{img}{''.join(out[1:])}</body></html>\n"
    )


def write_leaderboard(out, doc, df, cases) -> None:
    """``leaderboard.json``, ``leaderboard.md``, ``leaderboard.html`` in ``out``."""
    write_text(out / "leaderboard.json", json.dumps(doc, indent=2) + "\n")
    write_text(out / "leaderboard.md", markdown(doc) + "\n")
    write_text(out / "leaderboard.html", html_page(doc, df, cases))


def summary_lines(doc) -> list:
    lines = []
    for n, e in doc["estimators"].items():
        p95 = [
            m["steady_p95_pct"] for m in e["conditions"].values() if m["steady_p95_pct"] is not None
        ]
        worst = max(p95) if p95 else None
        lines.append(
            f"  {n}: steady |e_F| p95 worst condition {_fmt(worst)} %, "
            f"{_fmt(e['cost_us_per_sample'], 1)} us/sample ({e['loop'] or '-'} loop)"
        )
    return lines


__all__ = ["build_leaderboard", "write_leaderboard", "markdown", "SHAPE_KEYS"]
