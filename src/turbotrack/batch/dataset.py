"""A batch's results as a Parquet dataset that loses nothing: one small file per finished run.

``OUT/runs/part-<run id>.parquet`` holds the summary row of one run, written under a temporary
name and renamed when complete, by the process that collects the results, as each run finishes.
An interrupted or killed batch keeps every finished run. Each part records, in its Parquet
metadata, its run id, the identity of its batch (:func:`.identity.batch_id`) and the sha256 of
its row; ``--resume`` trusts that content, not the file names (:meth:`RunDataset.verify`): a
part that cannot be read (truncated, emptied), belongs to another run or batch (swapped,
copied) or whose row does not match its checksum (edited, a flipped bit) is moved aside to
``runs/rejected/`` and its run is run again; a file that is no part of the batch (a run id
beyond it, another name) is reported and ignored. ``runs.csv`` and ``summary.json`` are rebuilt
from the verified dataset. A file that cannot be written (a full disk, a read-only folder)
raises :class:`~turbotrack.errors.OutputError` at once.

Speed (a run's part is written by the driver and every part read back once at the end): a
part is written without column statistics or dictionary pages (one row: nothing to skip or
share) and read with :class:`pyarrow.parquet.ParquetFile`, about half the CPU of the defaults
each; and a dataset keeps in memory the checked table of each part it wrote or verified with
the sha256 of the file's bytes: :meth:`RunDataset.read` still reads every part's bytes, but
parses and checks only those whose bytes are not the ones it knows (replaced, edited), so the
end of a batch parses nothing it wrote.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import time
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
MAX_PART_BYTES = 1 << 20  # one row: a few kB
META_RUN, META_BATCH, META_SHA = b"turbotrack.run", b"turbotrack.batch", b"turbotrack.row_sha256"
#: how a part is written: one row, so no statistics or dictionaries to skip by (measured: a
#: third less CPU than the defaults for a 102-column row, the file still plain Parquet)
WRITE_OPTIONS = {"write_statistics": False, "use_dictionary": False, "compression": "none"}


def row_sha256(names, values) -> str:
    """The checksum of one row (names and values as written; floats by their exact repr)."""
    items = []
    for n, v in zip(names, values):
        if isinstance(v, float):
            v = "nan" if math.isnan(v) else float.hex(v)
        items.append([n, v])
    return hashlib.sha256(json.dumps(items, ensure_ascii=True).encode()).hexdigest()


class RunDataset:
    """The dataset under ``folder/runs`` with the columns ``columns`` (in that order), of the
    batch ``identity`` (set by :func:`.montecarlo.check_batch`)."""

    def __init__(self, folder, columns, identity: str = ""):
        self.folder = Path(folder) / "runs"
        self.columns = list(columns)
        self.identity = identity
        fields = []
        for c in self.columns:
            if c in STRING_COLUMNS:
                fields.append(pa.field(c, pa.string()))
            elif c in INT_COLUMNS:
                fields.append(pa.field(c, pa.int64()))
            else:
                fields.append(pa.field(c, pa.float64()))
        self.schema = pa.schema(fields)
        self._known = {}  # part file name -> (sha256 of its bytes, its checked table)

    def _recall(self, path: Path, run: int) -> pa.Table:
        """The checked table (no metadata) of the part ``path`` of run ``run``: from memory
        where the file's bytes are those this dataset wrote or checked, else checked
        (:meth:`check_part`) and remembered."""
        data = self._bytes(path)
        digest = hashlib.sha256(data).digest()
        known = self._known.get(path.name)
        if known is not None and known[0] == digest:
            return known[1]
        table = self._check(data, run).replace_schema_metadata()
        self._known[path.name] = (digest, table)
        return table

    def prepare(self) -> None:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create {self.folder}: {exc.strerror}") from None

    def done(self) -> set:
        """The run ids with a part file (by name: :meth:`verify` checks their content)."""
        if not self.folder.is_dir():
            return set()
        return {int(m.group(1)) for p in self.folder.iterdir() if (m := PART.fullmatch(p.name))}

    def write(self, row: dict) -> Path:
        """Write one run's row (atomically); raises OutputError when it cannot be written."""
        cols, values = {}, []
        for f in self.schema:
            v = row.get(f.name)
            if f.type == pa.float64():
                v = np.nan if v is None else float(v)
            elif f.type == pa.string():
                v = "" if v is None else str(v)
            cols[f.name] = pa.array([v], type=f.type)
            values.append(v)
        run = int(row["run"])
        meta = {
            META_RUN: str(run).encode(),
            META_BATCH: self.identity.encode(),
            META_SHA: row_sha256(self.schema.names, values).encode(),
        }
        table = pa.Table.from_pydict(cols, schema=self.schema.with_metadata(meta))
        path = self.folder / f"part-{run:08d}.parquet"
        self._known.pop(path.name, None)
        buf = pa.BufferOutputStream()
        pq.write_table(table, buf, **WRITE_OPTIONS)
        data = buf.getvalue().to_pybytes()
        with atomic_path(path) as tmp:
            tmp.write_bytes(data)
        self._known[path.name] = (hashlib.sha256(data).digest(), table.replace_schema_metadata())
        return path

    def check_part(self, path: Path, run: int) -> pa.Table:
        """The table of the part ``path`` of run ``run``; raises ValueError saying why it is not
        a valid part of this batch."""
        return self._check(self._bytes(path), run)

    @staticmethod
    def _bytes(path: Path) -> bytes:
        from ..safe_io import read_bytes

        try:
            if path.is_symlink():
                raise ValueError("a symbolic link, not a part file")
            return read_bytes(path, MAX_PART_BYTES)
        except OSError as exc:
            raise ValueError(f"cannot be read: {exc.strerror or exc}") from None

    def _check(self, data: bytes, run: int) -> pa.Table:
        if not data:
            raise ValueError("empty")
        try:
            table = pq.ParquetFile(pa.BufferReader(data)).read()
        except Exception as exc:  # noqa: BLE001 - any failure to parse foreign bytes
            raise ValueError(
                f"not a readable Parquet file ({type(exc).__name__}: truncated?)"
            ) from None
        meta = table.schema.metadata or {}
        if meta.get(META_BATCH, b"").decode(errors="replace") != self.identity:
            raise ValueError("a part of another batch (or of turbotrack 0.2, without checksums)")
        if meta.get(META_RUN) != str(run).encode():
            got = meta.get(META_RUN, b"?").decode(errors="replace")[:20]
            raise ValueError(f"holds run {got}, not run {run} (swapped or renamed)")
        if table.num_rows != 1 or not table.schema.remove_metadata().equals(self.schema):
            raise ValueError("not this batch's columns or not one row")
        values = [table.column(i)[0].as_py() for i in range(table.num_columns)]
        values = [
            math.nan if v is None and t == pa.float64() else v
            for v, t in zip(values, self.schema.types)
        ]
        if values[self.schema.names.index("run")] != run:
            raise ValueError(f"its row is of run {values[self.schema.names.index('run')]}")
        if row_sha256(self.schema.names, values).encode() != meta.get(META_SHA):
            raise ValueError("its row does not match its checksum (edited or corrupted)")
        return table

    def verify(self, runs: int):
        """Check every file of the dataset (see the module docstring): returns (done run ids,
        rejected [(file, reason)] moved aside to ``runs/rejected``, stray [(file, reason)]
        ignored)."""
        done, rejected, stray = set(), [], []
        if not self.folder.is_dir():
            return done, rejected, stray
        for p in sorted(self.folder.iterdir()):
            m = PART.fullmatch(p.name)
            if p.name == "rejected" and p.is_dir():
                continue
            if p.name.startswith(".part-") and ".tmp-" in p.name:
                continue  # a temporary file of a killed writer: never a part
            if m is None:
                stray.append((p.name, "not a part file of a batch"))
                continue
            run = int(m.group(1))
            if run >= runs:
                stray.append((p.name, f"run {run} is beyond the batch's {runs} runs"))
                continue
            try:
                data = self._bytes(p)
                table = self._check(data, run).replace_schema_metadata()
                self._known[p.name] = (hashlib.sha256(data).digest(), table)
            except ValueError as exc:
                rejected.append((p.name, str(exc)))
                self._move_aside(p)
                continue
            done.add(run)
        return done, rejected, stray

    def reject(self, run: int, why: str) -> None:
        """Move run ``run``'s part aside (``runs/rejected``) because ``why``: its run is done
        again (e.g. its time series is missing, :mod:`.series`)."""
        import logging

        p = self.folder / f"part-{int(run):08d}.parquet"
        logging.getLogger("turbotrack").warning(
            f"--resume: {p.name}: {why}: moved to runs/rejected/, its run is redone"
        )
        self._move_aside(p)

    def _move_aside(self, p: Path) -> None:
        self._known.pop(p.name, None)
        aside = self.folder / "rejected"
        try:
            aside.mkdir(exist_ok=True)
            p.replace(aside / f"{p.name}.{time.strftime('%Y%m%dT%H%M%S')}-{time.time_ns() % 10**9}")
        except OSError as exc:
            raise OutputError(f"cannot move the bad part {p} aside: {exc.strerror}") from None

    def read(self, runs: int | None = None) -> pd.DataFrame:
        """Every valid part (run ids below ``runs`` when given), one row each, sorted by run
        id."""
        tables = []
        if self.folder.is_dir():
            for p in sorted(self.folder.iterdir()):
                m = PART.fullmatch(p.name)
                if m is None or (runs is not None and int(m.group(1)) >= runs):
                    continue
                try:
                    tables.append(self._recall(p, int(m.group(1))))
                except ValueError:
                    continue  # moved aside by verify on resume; never mixed in
        if not tables:
            return pd.DataFrame(
                {
                    c: pd.Series(dtype=t.to_pandas_dtype())
                    for c, t in zip(self.schema.names, self.schema.types)
                }
            )
        df = pa.concat_tables(tables).combine_chunks().to_pandas()
        return df.sort_values("run", kind="stable").reset_index(drop=True)


__all__ = ["RunDataset", "row_sha256"]
