"""The paper study's metrics under each integrator of the transient step, against the reference
solution (issue 22's criterion: the estimation errors move by less than 0.002 percentage points).

    python benchmarks/paper_step_ab.py OUT [run [KIND ...] | compare]
    python benchmarks/paper_step_ab.py OUT against OTHER_TREE [KIND ...]

``run`` (the default) runs the full study (no figures, one process) into OUT/KIND for each KIND
(default all of :data:`KINDS`): ``heun`` and ``lintrap`` as the step of the real engine and of the
filters' onboard models; ``ref`` and ``ref_lintrap``: the real engine integrated by the reference
solution of turbotrack.engine.step_accuracy (dt / 16, Newton tolerance 1e-11), the onboard models
at dt with Heun or lintrap. ``compare`` (also done after ``run``) prints, for each pair, the
percent metrics (keys with ``pct``, the tuners' left out: their overshoot is relative to a 0.1 %
step) that moved by more than 0.002 points, the largest first, and the thrust-error summary:
the largest |heun - ref| and |lintrap - ref| over the thrust-error metrics (the integration error
each default leaves in the study's thrust errors, the truth being the reference).

``against OTHER_TREE`` runs the study with OTHER_TREE's sources and its default step into
OUT/base, and with this tree's KINDs (default its default, :data:`DEFAULT`) into OUT/KIND, and
prints for each KIND the percent metrics that moved by more than 0.002 points from the base (a
change of the step or the model against the tree before it: the issue's 0.002-pp criterion).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

RUN = r"""
import sys
from turbotrack.engine import tstep
kind, out = sys.argv[1], sys.argv[2]
if kind != "base":
    tstep.DEFAULT_METHOD = {"ref": "heun", "ref_lintrap": "lintrap"}.get(kind, kind)
if kind.startswith("ref"):
    from turbotrack.engine.transient import TransientEngine
    from turbotrack.simulation import runner

    def reference_engine(engine, p0, dt, substeps=1, **kw):
        kw.pop("method", None)
        return TransientEngine(engine, p0, dt=dt, substeps=16, tol=1e-11, method="heun", **kw)

    runner.TransientEngine = reference_engine  # the real engine only
from turbotrack.study.paper import run_study
run_study(out, quick=False, progress=False, figures=False, report=False, workers=1)
"""
KINDS = ("heun", "lintrap", "ref", "ref_lintrap")
PAIRS = (
    ("heun", "lintrap"),
    ("ref", "heun"),
    ("ref", "lintrap"),
    ("ref_lintrap", "lintrap"),
    ("ref", "ref_lintrap"),
)
LIMIT = 0.002
DEFAULT = "lintrap"


def leaves(a, b, path=()):
    """(|b - a|, path, a, b) of every numeric leaf both documents have."""
    if isinstance(a, dict):
        for k, v in a.items():
            if k not in ("commit", "timing", "version", "warnings") and k in b:
                yield from leaves(v, b[k], path + (k,))
    elif isinstance(a, list) and isinstance(b, list):
        for i, (u, v) in enumerate(zip(a, b)):
            yield from leaves(u, v, path + (str(i),))
    elif isinstance(a, (int, float)) and not isinstance(a, bool) and isinstance(b, (int, float)):
        yield abs(b - a), "/".join(path), a, b


def is_pct(name):
    return "pct" in name and "/tuners/" not in name


def is_thrust(name):
    return name.split("/")[-1].endswith("error_pct") or "error_pct/" in name


def compare(out):
    docs = {
        k: json.loads((out / k / "metrics.json").read_text()) for k in KINDS if (out / k).is_dir()
    }
    for x, y in PAIRS:
        if x not in docs or y not in docs:
            continue
        moved = sorted((r for r in leaves(docs[x], docs[y]) if is_pct(r[1])), reverse=True)
        big = [r for r in moved if r[0] > LIMIT]
        thrust = [r for r in moved if is_thrust(r[1])]
        print(
            f"{x} -> {y}: {len(big)} of {len(moved)} metrics moved > {LIMIT} points; "
            f"thrust errors: {sum(r[0] > LIMIT for r in thrust)} of {len(thrust)} > {LIMIT}, "
            f"largest {max((r[0] for r in thrust), default=0):.4f}"
        )
        for d, name, a, b in big[:25]:
            print(f"  {d:.4f}  {name}  {a:.6g} -> {b:.6g}")
    if {"ref", "heun", "lintrap"} <= docs.keys():
        h = {n: (d, a, b) for d, n, a, b in leaves(docs["ref"], docs["heun"]) if is_pct(n)}
        lt = {n: (d, a, b) for d, n, a, b in leaves(docs["ref"], docs["lintrap"]) if is_pct(n)}
        for label, pick in (("thrust errors", is_thrust), ("all pct metrics", lambda n: True)):
            names = [n for n in h if n in lt and pick(n)]
            mh, ml = max(h[n][0] for n in names), max(lt[n][0] for n in names)
            worse = [n for n in names if lt[n][0] > max(h[n][0], LIMIT)]
            print(
                f"against ref, {label} ({len(names)}): max |heun - ref| {mh:.4f}, "
                f"max |lintrap - ref| {ml:.4f}; lintrap further than heun and > {LIMIT}: "
                f"{len(worse)}"
            )
            top = sorted(names, key=lambda n: -max(h[n][0], lt[n][0]))[:12]
            for n in top:
                print(f"  heun {h[n][0]:.4f}  lintrap {lt[n][0]:.4f}  ref {h[n][1]:.6g}  {n}")


def moved_from(base, doc):
    """(count over LIMIT, count, the largest moves) of the percent metrics from base to doc."""
    moved = sorted((r for r in leaves(base, doc) if is_pct(r[1])), reverse=True)
    return sum(r[0] > LIMIT for r in moved), len(moved), moved[:10]


def against(out, other, kinds):
    runs = [("base", Path(other))] + [(k, HERE) for k in kinds]
    for kind, tree in runs:
        env = dict(os.environ, PYTHONPATH=str(tree / "src"))
        subprocess.run([sys.executable, "-c", RUN, kind, str(out / kind)], check=True, env=env)
    base = json.loads((out / "base" / "metrics.json").read_text())
    for kind in kinds:
        doc = json.loads((out / kind / "metrics.json").read_text())
        big, n, top = moved_from(base, doc)
        print(f"base -> {kind}: {big} of {n} percent metrics moved > {LIMIT} points; largest:")
        for d, name, a, b in top:
            print(f"  {d:.5f}  {name}  {a:.6g} -> {b:.6g}")


def main():
    out = Path(sys.argv[1])
    what = sys.argv[2] if len(sys.argv) > 2 else "run"
    if what == "against":
        return against(out, sys.argv[3], sys.argv[4:] or [DEFAULT])
    if what == "run":
        for kind in sys.argv[3:] or KINDS:
            subprocess.run([sys.executable, "-c", RUN, kind, str(out / kind)], check=True)
    compare(out)


if __name__ == "__main__":
    main()
