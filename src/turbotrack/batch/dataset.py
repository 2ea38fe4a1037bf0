"""A batch's results as a Parquet dataset that loses nothing: one small file per finished run.

``OUT/runs/part-<run id>.parquet`` holds the summary row of one run, written under a temporary
name and renamed when complete, by the process that collects the results, as each run finishes.
An interrupted or killed batch keeps every finished run; which runs are done is read back from
the file names (``--resume`` runs only the missing ids); ``runs.csv`` and ``summary.json`` are
rebuilt from the dataset. A file that cannot be written (a full disk, a read-only folder) raises
:class:`~turbotrack.errors.OutputError` at once.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import OutputError
from ..simulation.files import atomic_path

PART = re.compile(r"part-(\d{8})\.parquet")
STRING_COLUMNS = ("error", "status")
INT_COLUMNS = ("run", "noise_seed")


class RunDataset:
    """The dataset under ``folder/runs`` with the columns ``columns`` (in that order)."""

    def __init__(self, folder, columns):
        self.folder = Path(folder) / "runs"
        self.columns = list(columns)
        fields = []
        for c in self.columns:
            if c in STRING_COLUMNS:
                fields.append(pa.field(c, pa.string()))
            elif c in INT_COLUMNS:
                fields.append(pa.field(c, pa.int64()))
            else:
                fields.append(pa.field(c, pa.float64()))
        self.schema = pa.schema(fields)

    def prepare(self) -> None:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create {self.folder}: {exc.strerror}") from None

    def done(self) -> set:
        """The run ids with a complete part file."""
        if not self.folder.is_dir():
            return set()
        return {int(m.group(1)) for p in self.folder.iterdir() if (m := PART.fullmatch(p.name))}

    def write(self, row: dict) -> Path:
        """Write one run's row (atomically); raises OutputError when it cannot be written."""
        cols = {}
        for f in self.schema:
            v = row.get(f.name)
            if f.type == pa.float64():
                v = np.nan if v is None else float(v)
            elif f.type == pa.string():
                v = "" if v is None else str(v)
            cols[f.name] = pa.array([v], type=f.type)
        table = pa.Table.from_pydict(cols, schema=self.schema)
        path = self.folder / f"part-{int(row['run']):08d}.parquet"
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        return path

    def read(self) -> pd.DataFrame:
        """Every finished run, one row each, sorted by run id."""
        parts = sorted(p for p in self.folder.glob("part-*.parquet") if PART.fullmatch(p.name))
        if not parts:
            return pd.DataFrame(
                {
                    c: pd.Series(dtype=t.to_pandas_dtype())
                    for c, t in zip(self.schema.names, self.schema.types)
                }
            )
        tables = [pq.read_table(p, schema=self.schema) for p in parts]
        df = pa.concat_tables(tables).to_pandas()
        return df.sort_values("run", kind="stable").reset_index(drop=True)


__all__ = ["RunDataset"]
