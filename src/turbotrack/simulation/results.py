"""Results of a run: labelled, unit-carrying time series, DataFrame, CSV / Parquet, plot.

Row k is the engine at time t_k = k dt: the true state (thrust, speeds, T4, surge margins) and the
measured sensors at t_k, the inputs, flight condition and health applied over [t_k, t_k + dt]
(the commands the controller computed from those measurements), and the solver effort of the step
that brought the engine to t_k.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Signal:
    """One column: name, unit, description."""

    name: str
    unit: str
    description: str


class Results:
    """Time series of one run.

    Attributes: ``signals`` (name -> :class:`Signal`), ``data`` (name -> numpy array), ``scenario``
    (its name), ``error`` (None, or the dict of the error that stopped the run), ``meta`` (dict).
    Access a series by ``results["Fn"]``; ``results.units["Fn"]`` is its unit.
    """

    def __init__(self, signals, n_rows: int, scenario: str = "", meta=None):
        self.signals = {s.name: s for s in signals}
        self._table = np.full((n_rows, len(self.signals)), np.nan)
        self._buf = {name: self._table[:, j] for j, name in enumerate(self.signals)}
        self.active = np.empty(n_rows, dtype=object)
        self.n = 0
        self.scenario = scenario
        self.error = None
        self.meta = dict(meta or {})

    # ------------------------------------------------------------------ filling
    def append(self, row: dict, active: str = "") -> None:
        """Append one row given as a mapping name -> value (missing names stay NaN)."""
        k = self.n
        for name, v in row.items():
            self._buf[name][k] = v
        self.active[k] = active
        self.n += 1

    @property
    def table(self) -> np.ndarray:
        """The rows [n_rows, signals] in the order of ``signals`` (writable: a compiled loop
        writes its rows here, then sets :attr:`n`)."""
        return self._table

    def append_values(self, values, active: str = "") -> None:
        """Append one row given as the values of every signal, in the order of ``signals``."""
        self._table[self.n] = values
        self.active[self.n] = active
        self.n += 1

    # ------------------------------------------------------------------ access
    @property
    def data(self) -> dict:
        return {k: v[: self.n] for k, v in self._buf.items()}

    @property
    def units(self) -> dict:
        return {k: s.unit for k, s in self.signals.items()}

    @property
    def names(self) -> list[str]:
        return list(self.signals)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "active":
            return self.active[: self.n]
        return self._buf[name][: self.n]

    def __len__(self) -> int:
        return self.n

    @property
    def completed(self) -> bool:
        return self.error is None

    def at(self, t: float) -> int:
        """Index of the row nearest to time t [s]."""
        return int(np.argmin(np.abs(self["t"] - t)))

    def mean(self, name: str, t0: float, t1: float) -> float:
        """Mean of a series over t0 <= t <= t1 [s]."""
        t = self["t"]
        m = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        return float(np.mean(self[name][m]))

    # ------------------------------------------------------------------ export
    def to_dataframe(self):
        """A pandas DataFrame (columns the signal names, plus 'active' the limiting loop);
        ``df.attrs['units']`` and ``df.attrs['descriptions']`` carry the labels."""
        import pandas as pd

        df = pd.DataFrame(self.data)
        df["active"] = self["active"].astype(str)
        df.attrs["units"] = dict(self.units, active="-")
        df.attrs["descriptions"] = {k: s.description for k, s in self.signals.items()}
        df.attrs["scenario"] = self.scenario
        return df

    def summary(self) -> dict:
        """A JSON-ready summary: scenario, rows, duration, error, meta, units."""
        t = self["t"]
        return {
            "scenario": self.scenario,
            "completed": self.completed,
            "rows": self.n,
            "t_end_s": float(t[-1]) if self.n else None,
            "error": self.error,
            "meta": self.meta,
            "signals": {
                k: {"unit": s.unit, "description": s.description} for k, s in self.signals.items()
            },
        }

    def write(
        self, out_dir, stem: str | None = None, parquet: bool = True, summary: bool = True
    ) -> dict:
        """Write ``<stem>.csv`` (header ``name [unit]``), ``<stem>.parquet`` (units in the schema
        metadata) and, last, ``<stem>_summary.json`` into ``out_dir``. Each file is written under
        a temporary name and renamed when complete; a file that cannot be written raises
        :class:`~turbotrack.errors.OutputError`. Returns name -> path."""
        from .files import atomic_path, prepare_folder

        out = prepare_folder(out_dir)
        stem = stem or (self.scenario or "results")
        df = self.to_dataframe()
        paths = {}
        csv = df.rename(columns={c: f"{c} [{df.attrs['units'][c]}]" for c in df.columns})
        paths["csv"] = out / f"{stem}.csv"
        with atomic_path(paths["csv"]) as tmp:
            csv.to_csv(tmp, index=False, float_format="%.10g")
        if parquet:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            md = dict(table.schema.metadata or {})
            md[b"turbotrack.units"] = json.dumps(df.attrs["units"]).encode()
            md[b"turbotrack.scenario"] = str(self.scenario).encode()
            table = table.replace_schema_metadata(md)
            paths["parquet"] = out / f"{stem}.parquet"
            with atomic_path(paths["parquet"]) as tmp:
                pq.write_table(table, tmp)
        if summary:
            paths["summary"] = self.write_summary(out, stem, paths)
        return paths

    def write_summary(self, out_dir, stem: str, files: dict) -> Path:
        """Write ``<stem>_summary.json`` (atomically, after every other file): ``completed`` is
        true only when the run finished and every file in ``files`` was written."""
        from .files import write_text

        doc = _jsonable(self.summary())
        doc["files"] = {k: str(v) for k, v in files.items()}
        path = Path(out_dir) / f"{stem}_summary.json"
        write_text(path, json.dumps(doc, indent=2) + "\n")
        return path

    def plot(self, path, title: str | None = None):
        """A PNG of the main signals: PLA, thrust, speeds, fuel/A8, T4/T5, margins, flight
        condition and health. Returns the path."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = self["t"]
        fig, axs = plt.subplots(4, 2, figsize=(12, 11), sharex=True)
        ax = axs.ravel()

        def lab(n):
            return f"{n} [{self.signals[n].unit}]"

        ax[0].plot(t, self["PLA"], "k")
        ax[0].set_ylabel(lab("PLA"))
        ax[1].plot(t, self["Fn"] / 1e3, label="true Fn")
        for name in self.signals:
            if name.startswith("Fn_") and name != "Fn_demand":
                ax[1].plot(t, self[name] / 1e3, ":", label=f"{name[3:]} estimate")
        if "Fn_demand" in self.signals and np.isfinite(self["Fn_demand"]).any():
            ax[1].plot(t, self["Fn_demand"] / 1e3, "--", label="demand")
        ax[1].set_ylabel("Fn [kN]")
        ax[1].legend(loc="best", fontsize=8)
        speeds = [n for n in ("N1", "N2", "N", "N3") if n in self.signals]
        for n in speeds:
            ax[2].plot(t, self[n], label=n)
        ax[2].set_ylabel("speed [rpm]")
        ax[2].legend(loc="best", fontsize=8)
        for n in ("Wf", "Wfab"):
            if n in self.signals:
                ax[3].plot(t, self[n], label=lab(n))
        if "A8" in self.signals:
            a = ax[3].twinx()
            a.plot(t, self["A8"], "g:", label=lab("A8"))
            a.set_ylabel(lab("A8"))
        ax[3].set_ylabel("fuel [kg/s]")
        ax[3].legend(loc="best", fontsize=8)
        ax[4].plot(t, self["T4"], label="T4")
        if "meas_T5" in self.signals:
            ax[4].plot(t, self["meas_T5"], label="T5 (sensor)")
        ax[4].set_ylabel("temperature [K]")
        ax[4].legend(loc="best", fontsize=8)
        for n in self.signals:
            if n.endswith("_SM") and not n.startswith("meas_"):
                ax[5].plot(t, self[n], label=n[:-3])
        ax[5].set_ylabel("surge margin [-]")
        ax[5].legend(loc="best", fontsize=8)
        ax[6].plot(t, self["alt"] / 1e3, label="H [km]")
        ax[6].plot(t, self["Mach"], label="Ma [-]")
        ax[6].legend(loc="best", fontsize=8)
        ax[6].set_ylabel("flight condition")
        health = [
            n for n, sg in self.signals.items() if sg.description.startswith("health modifier")
        ]
        for n in health:
            y = self[n]
            if np.any(y != 0):
                ax[7].plot(t, 100 * y, label=n)
        ax[7].set_ylabel("health [%]")
        if ax[7].lines:
            ax[7].legend(loc="best", fontsize=8)
        for a_ in axs[-1]:
            a_.set_xlabel("t [s]")
        for a_ in ax:
            a_.grid(True, alpha=0.3)
        ttl = title or f"scenario {self.scenario}"
        if self.error:
            ttl += f" - STOPPED at t = {self.error.get('time_s', float('nan')):.2f} s"
        fig.suptitle(ttl)
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)
        return Path(path)


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, float)):
        v = float(o)
        return v if math.isfinite(v) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


__all__ = ["Results", "Signal"]
