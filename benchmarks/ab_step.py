"""A/B of the transient step against another tree, alternating in one run (the machines are
noisy: compare medians and their ratio).

    python benchmarks/ab_step.py OTHER_TREE [ROUNDS] [METHOD ...]

runs ``turbotrack.bench.bench_transient`` (reference engine and reference-real) in a fresh
interpreter per measurement, alternately with OTHER_TREE/src and this tree's src on the path
(this tree once per METHOD, default its default), and prints the series, medians and ratios.
"""

import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
CODE = (
    "import json, sys; from turbotrack.bench import bench_transient as b; m = sys.argv[1] or None; "
    "kw = {'method': m} if m else {}; r = b(3, **kw); "
    "r['real_step_us'] = b(3, engine='reference-real', **kw)['step_us']; print(json.dumps(r))"
)


def measure(tree, method=""):
    env = {"PYTHONPATH": str(Path(tree) / "src"), "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-c", CODE, method], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    other = sys.argv[1]
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    methods = sys.argv[3:] or [""]
    series = {"other": []} | {f"this:{m or 'default'}": [] for m in methods}
    for _ in range(rounds):
        series["other"].append(measure(other))
        for m in methods:
            series[f"this:{m or 'default'}"].append(measure(HERE, m))
    base = series["other"]
    for key in ("step_us", "real_step_us", "step_evaluations"):
        if key not in base[0]:
            base_med = None
        else:
            base_med = statistics.median(r[key] for r in base)
        for name, rs in series.items():
            if key not in rs[0]:
                continue
            med = statistics.median(r[key] for r in rs)
            ratio = f"{med / base_med:.3f}" if base_med else "-"
            vals = ", ".join(f"{r[key]:g}" for r in rs)
            print(f"{key:18s} {name:16s} median {med:9.3f}  ratio {ratio:>6s}  ({vals})")


if __name__ == "__main__":
    main()
