"""``turbotrack run``: the engine at a glance.

The design point of the reference engine and a table of off-design trims across the flight
envelope, printed to stdout (the command's output, like ``design``) and written to
``OUT/design.json`` and ``OUT/offdesign.csv``. (``make run``, the project's main job, runs the
paper study: ``turbotrack paper``.)
"""

from __future__ import annotations

import json
import logging
import time
import warnings
from pathlib import Path

from .errors import MatchingError
from .engine.model import EngineModel
from .simulation.files import output_folder, write_csv, write_text

_GRID = [
    (alt, mach, n1)
    for alt, mach in (
        (0.0, 0.0),
        (0.0, 0.6),
        (5000.0, 1.0),
        (11000.0, 0.9),
        (11000.0, 1.6),
        (15000.0, 1.8),
    )
    for n1 in (1.0, 0.9, 0.8, 0.7)
]


def main_job(out_dir: str = "turbotrack-out") -> int:
    """Print and write the design point and the off-design table into ``out_dir``."""

    with output_folder(out_dir) as out:
        return _main_job(out)


def _main_job(out: Path) -> int:

    t0 = time.perf_counter()
    engine = EngineModel()
    d = engine.design_point
    print(f"turbotrack: {engine.definition.name}")
    print(
        f"design point (H 0 m, Ma 0): Fn {d.FN / 1e3:.2f} kN, TSFC {d.TSFC * 1e6:.2f} g/(kN s), "
        f"Wf {d.WF:.4f} kg/s, A8 {d.A8:.4f} m2, T3 {d.station('3')['Tt_K']:.1f} K, "
        f"P3 {d.station('3')['Pt_Pa'] / 1e5:.2f} bar"
    )
    write_text(out / "design.json", json.dumps(d.to_dict(), indent=2) + "\n")
    rows = []
    print(
        f"{'H [m]':>8} {'Ma':>5} {'N1':>5} | {'Fn [kN]':>8} {'TSFC':>7} {'Wf':>7} {'T4 [K]':>7} "
        f"{'fan SM':>6} {'HPC SM':>6} {'it':>3}  note"
    )
    for alt, mach, n1 in _GRID:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                p = engine.trim(alt, mach, n1=n1)
            except MatchingError as exc:
                print(f"{alt:8.0f} {mach:5.2f} {n1:5.2f} | failed: {exc}")
                rows.append(
                    {"alt_m": alt, "mach": mach, "n1": n1, "converged": False, "error": str(exc)}
                )
                continue
        tsfc = p.to_dict()["TSFC_kg_N_s"]
        note = "off-map" if caught else ""
        print(
            f"{alt:8.0f} {mach:5.2f} {n1:5.2f} | {p.FN / 1e3:8.2f} "
            f"{(tsfc or 0) * 1e6:7.2f} {p.WF:7.4f} {p.T4:7.1f} {p.FAN_SM:6.3f} {p.HPC_SM:6.3f} "
            f"{p.solver.iterations:3d}  {note}"
        )
        rows.append(
            {
                "alt_m": alt,
                "mach": mach,
                "n1": n1,
                "converged": True,
                "Fn_N": p.FN,
                "TSFC_kg_N_s": tsfc,
                "Wf_kg_s": p.WF,
                "T4_K": p.T4,
                "fan_SM": p.FAN_SM,
                "hpc_SM": p.HPC_SM,
                "iterations": p.solver.iterations,
                "diagnostics": "; ".join(p.solver.diagnostics),
            }
        )
    keys = sorted({k for r in rows for k in r})
    write_csv(out / "offdesign.csv", keys, [[r.get(k, "") for k in keys] for r in rows])
    logging.getLogger(__name__).info(
        f"turbotrack run: wrote {out / 'design.json'} and {out / 'offdesign.csv'} "
        f"in {time.perf_counter() - t0:.1f} s"
    )
    return 0
