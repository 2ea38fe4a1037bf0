"""Results of a run: labelled, unit-carrying time series, DataFrame, CSV / Parquet, plot.

Row k is the engine at time t_k = k dt: the true state (thrust, speeds, T4, surge margins) and the
measured sensors at t_k, the inputs, flight condition and health applied over [t_k, t_k + dt]
(the commands the controller computed from those measurements), and the solver effort of the step
that brought the engine to t_k.
"""

from __future__ import annotations

import json
import math
import os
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
        """A pandas DataFrame indexed by time (the index ``t`` [s]; its columns the other signal
        names, plus ``active``, the limiting control loop); ``df.attrs['units']`` (name -> unit,
        ``t`` included) and ``df.attrs['descriptions']`` carry the labels.
        ``df.reset_index()`` gives ``t`` as a column."""
        import pandas as pd

        data = self.data
        df = pd.DataFrame(data, index=pd.Index(data.pop("t"), name="t"))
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
            "thrust_errors": self.thrust_errors(),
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
        df = self.to_dataframe().reset_index()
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

    def plot(self, path=None, *, ax=None, kind: str = "thrust", title: str | None = None):
        """The run's figure; returns the Matplotlib figure (no backend is set, no pyplot state is
        kept: in Jupyter it shows inline).

        Without ``ax``: a dashboard of ten panels (PLA, thrust and each estimate, each
        estimator's thrust error, speeds, fuel and A8, T4/T5, surge margins, flight condition,
        health, the filters' tuner estimates), saved to ``path`` when one is given. With ``ax``
        (a Matplotlib axes): one panel drawn into it, ``kind`` one of ``pla``, ``thrust``,
        ``error``, ``speeds``, ``actuators``, ``temperatures``, ``margins``, ``flight``,
        ``health``, ``tuners``."""
        from .results_plot import dashboard, panel

        if ax is not None:
            fig = panel(self, ax, kind)
        else:
            fig = dashboard(self, title)
        if isinstance(path, (str, os.PathLike)) and Path(path).suffix:
            from .files import save_figure

            save_figure(fig, path, dpi=90)  # atomic, and without a second layout draw
        elif path is not None:
            fig.savefig(path, dpi=90)  # a file-like object, or a name matplotlib completes
        return fig

    def thrust_errors(self, startup_s: float = 1.0) -> dict:
        """Each estimator's thrust error against the true thrust [%]: name -> ``steady_pct``
        (mean over the second half of the last plateau), ``peak_pct`` (largest magnitude after
        the start-up, signed) and its ``peak_t_s``, ``rms_pct`` (after the start-up),
        ``steady_window_s``; see :mod:`turbotrack.simulation.run_metrics`."""
        from .run_metrics import thrust_errors

        return thrust_errors(self, startup_s)

    def _repr_html_(self) -> str:
        from ..reprs import results_html

        return results_html(self)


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
