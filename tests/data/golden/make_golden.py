"""Regenerate the golden data of the reference engine from a release (public API only).

Run it with the release to freeze on the path, e.g. from a worktree of that release:
    PYTHONPATH=<worktree>/src python tests/data/golden/make_golden.py <commit> tests/data/golden
Writes reference_design.json (the design point's JSON), reference_P1.parquet (every column of
the P1 run: true and estimated thrust, sensors, tuners, inputs) and reference_P2.parquet,
reference_P5.parquet (the true and estimated thrust and the filters' tuners of P2 and P5; the
shaft speeds too from release 0.3 on, which the step's budget bounds), each
run in the Python loop (``TURBOTRACK_LOOP=python`` unless set; releases before 0.3 have no
other), so that the compiled loop's tests compare the two loops too.

Two sets are kept (tests/golden_compare.py): release 0.1's in tests/data/golden (the design
point and the runs of Heun's step, the reference integrator, unchanged by name since) and
release 0.3's in tests/data/golden/0.3 (the runs of the default step, ``lintrap``; written with
``--runs-only``: the design point has no integrator in it and stays 0.1's):
    PYTHONPATH=src python tests/data/golden/make_golden.py <commit> tests/data/golden/0.3 --runs-only

Each file records the platform it was computed on (:func:`platform_fingerprint`): the same
release gives the same numbers to the last bit only on the same platform (the BLAS kernels
numpy picks for the CPU, the libraries' versions); the tests compare to 1e-9 where the platform
is the golden data's and by the cross-platform criteria of tests/golden_compare.py elsewhere.
"""

import json
import os
import platform
import sys
from pathlib import Path

import turbotrack
from turbotrack import EngineModel
from turbotrack.simulation import load_scenario, run_scenario


def platform_fingerprint() -> dict:
    """What decides the last bits of a run: CPU, its vector extensions (numpy's and OpenBLAS's
    kernels are chosen by them), Python and the numeric libraries' versions."""
    import numba
    import numpy
    import scipy

    cpu, flags = platform.processor(), set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
            elif line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    except OSError:
        pass
    simd = sorted(f for f in flags if f.startswith(("avx", "fma", "sse4")))
    return {
        "machine": platform.machine(),
        "cpu": cpu,
        "simd": simd,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
    }


def main(commit: str, out: str, design: bool = True) -> None:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    engine = EngineModel()
    if design:
        d = engine.design_point.to_dict()
        d["_source"] = {
            "commit": commit,
            "module": turbotrack.__file__,
            "platform": platform_fingerprint(),
        }
        (out / "reference_design.json").write_text(json.dumps(d, indent=1, sort_keys=True))
    res = run_scenario(load_scenario("P1"), engine)
    df = res.to_dataframe().reset_index()
    df.attrs = {"commit": commit, "platform": json.dumps(platform_fingerprint())}
    df.to_parquet(out / "reference_P1.parquet")
    print("golden data of", commit, "from", turbotrack.__file__, "rows", len(df), "cols", len(df.columns))
    thrust_and_tuners(commit, out, engine)


def thrust_and_tuners(commit, out, engine, names=("P2", "P5")) -> None:
    """The thrust and tuner columns of the runs ``names`` (the compiled loop's 1e-9 check)."""
    for name in names:
        df = run_scenario(load_scenario(name), engine).to_dataframe().reset_index()
        keep = [c for c in df.columns if c.startswith("Fn") or c.endswith("_eff")]
        keep = [c for c in keep if c == "Fn" or c.startswith(("Fn_", "KTF_", "CTF_"))]
        df = df[["t"] + [c for c in ("N1", "N2") if c in df.columns] + keep]
        df.attrs = {"commit": commit, "platform": json.dumps(platform_fingerprint())}
        df.to_parquet(out / f"reference_{name}.parquet")
        print("golden", name, "rows", len(df), "cols", list(df.columns))


if __name__ == "__main__":
    os.environ.setdefault("TURBOTRACK_LOOP", "python")
    main(sys.argv[1], sys.argv[2], design="--runs-only" not in sys.argv[3:])
