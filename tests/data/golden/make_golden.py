"""Regenerate the golden data of the reference engine from a release (public API only).

Run it with the release to freeze on the path, e.g. from a worktree of that release:
    PYTHONPATH=<worktree>/src python tests/data/golden/make_golden.py <commit> tests/data/golden
Writes reference_design.json (the design point's JSON), reference_P1.parquet (every column of
the P1 run: true and estimated thrust, sensors, tuners, inputs) and reference_P2.parquet,
reference_P5.parquet (the true and estimated thrust and the filters' tuners of P2 and P5).
"""

import json
import sys
from pathlib import Path

import turbotrack
from turbotrack import EngineModel
from turbotrack.simulation import load_scenario, run_scenario


def main(commit: str, out: str) -> None:
    out = Path(out)
    engine = EngineModel()
    d = engine.design_point.to_dict()
    d["_source"] = {"commit": commit, "module": turbotrack.__file__}
    (out / "reference_design.json").write_text(json.dumps(d, indent=1, sort_keys=True))
    res = run_scenario(load_scenario("P1"), engine)
    df = res.to_dataframe()
    df.attrs = {"commit": commit}
    df.to_parquet(out / "reference_P1.parquet")
    print("golden data of", commit, "from", turbotrack.__file__, "rows", len(df), "cols", len(df.columns))
    thrust_and_tuners(commit, out, engine)


def thrust_and_tuners(commit, out, engine, names=("P2", "P5")) -> None:
    """The thrust and tuner columns of the runs ``names`` (the compiled loop's 1e-9 check)."""
    for name in names:
        df = run_scenario(load_scenario(name), engine).to_dataframe()
        keep = [c for c in df.columns if c.startswith("Fn") or c.endswith("_eff")]
        keep = [c for c in keep if c == "Fn" or c.startswith(("Fn_", "KTF_", "CTF_"))]
        df = df[["t"] + keep]
        df.attrs = {"commit": commit}
        df.to_parquet(out / f"reference_{name}.parquet")
        print("golden", name, "rows", len(df), "cols", list(df.columns))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
