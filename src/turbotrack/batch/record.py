"""The record of one run of a command that writes many files into a folder (``paper``, ``study``).

Within :func:`run_record`, SIGTERM interrupts like SIGINT. At the start, while the folder is
locked, ``<name>_summary.json`` says ``completed: false`` and the previous run's completion
records (the files a reader takes as "this folder is complete": ``metrics.json``, ``B1.json``...)
are renamed ``*.previous``; so an interrupted run never leaves a mix of old and new files that
looks complete. At the end the summary says ``completed: true`` and the ``.previous`` files go;
on an interrupt it says ``completed: false``, ``interrupted: true``, with the files this run
wrote, and :class:`~turbotrack.errors.Interrupted` is raised (the command ends with 130).
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import time
from pathlib import Path

from ..errors import Interrupted, OutputError
from .cluster import interrupt_on_sigterm


def _written_since(out: Path, t0_ns: int, skip: set) -> list:
    files = []
    for root, _dirs, names in os.walk(out):
        for n in names:
            p = Path(root) / n
            rel = str(p.relative_to(out))
            if rel in skip or n.startswith("."):
                continue
            with contextlib.suppress(OSError):
                if p.lstat().st_mtime_ns >= t0_ns:
                    files.append(rel)
    return sorted(files)


@contextlib.contextmanager
def run_record(out, name: str, records=()):
    """See the module docstring: ``name`` names the summary (``<name>_summary.json``),
    ``records`` the completion records of a previous run (relative to ``out``)."""
    from ..simulation.files import write_text

    out = Path(out)
    summary = out / f"{name}_summary.json"
    t0, t0_ns = time.perf_counter(), time.time_ns() - 1_000_000
    started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    previous = []
    try:  # the previous run's summary, put back if this run fails before writing anything
        old_summary = summary.read_bytes() if summary.is_file() else None
    except OSError:
        old_summary = None
    for r in records:
        p = out / r
        if p.exists():
            try:
                p.replace(p.with_name(p.name + ".previous"))
            except OSError as exc:
                raise OutputError(f"cannot move the previous {p} aside: {exc.strerror}") from None
            previous.append(r + ".previous")
    doc = {"command": name, "completed": False, "started_utc": started, "previous": previous}

    def write(**kw):
        d = {**doc, **kw, "wall_s": round(time.perf_counter() - t0, 3)}
        skip = {summary.name, *previous}
        d["files"] = _written_since(out, t0_ns, skip)
        write_text(summary, json.dumps(d, indent=2) + "\n")

    write()
    try:
        with interrupt_on_sigterm():
            yield
    except KeyboardInterrupt:
        write(interrupted=True)
        raise Interrupted(
            f"interrupted: {out} is incomplete ({summary.name} lists the files of this run; "
            "run the command again to redo it)"
        ) from None
    except BaseException as exc:
        with contextlib.suppress(Exception):
            if not _written_since(out, t0_ns, {summary.name, *previous}):
                _undo(out, summary, old_summary, previous)  # bad input: nothing was written
            else:
                write(error=f"{type(exc).__name__}: {exc}"[:500])
        raise
    for p in previous:
        with contextlib.suppress(OSError):
            (out / p).unlink()
    write(completed=True, previous=[])


def _undo(out: Path, summary: Path, old_summary, previous) -> None:
    """The folder as it was: the previous records and summary back in place."""
    for p in previous:
        (out / p).replace(out / p[: -len(".previous")])
    if old_summary is None:
        summary.unlink()
    else:
        summary.write_bytes(old_summary)


__all__ = ["run_record"]
