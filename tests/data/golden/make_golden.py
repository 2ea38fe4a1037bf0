"""Regenerate the golden data of the reference engine from a release (public API only).

Run it with the release to freeze on the path, e.g. from a worktree of that release:
    PYTHONPATH=<worktree>/src python tests/data/golden/make_golden.py <commit> tests/data/golden
Writes reference_design.json (the design point's JSON) and reference_P1.parquet (every column of
the P1 run: true and estimated thrust, sensors, tuners, inputs).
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


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
