"""Output files that never lie: written under a temporary name and renamed when complete, and
one writer per output folder.

- :func:`atomic_path`: a context manager that yields a temporary path in the same folder as the
  target; on success the file is flushed to disk and renamed onto the target (a reader sees the
  old file or the complete new one, never a part); on failure the temporary file is removed and
  :class:`~turbotrack.errors.OutputError` names the file and the reason (a full disk, a
  read-only folder).
- :class:`FolderLock`: ``<folder>/.turbotrack-lock`` holds the writer's process id; a second
  writer refuses with a message naming it; a lock left by a process that no longer runs is taken
  over.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from ..errors import OutputError

LOCK_NAME = ".turbotrack-lock"


@contextlib.contextmanager
def atomic_path(target):
    """Yield a temporary path next to ``target``; rename it onto ``target`` when the block ends
    without error."""
    target = Path(target)
    tmp = target.with_name(f".{target.stem}.tmp-{os.getpid()}{target.suffix}")  # same suffix
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        _remove(tmp)
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    except BaseException:
        _remove(tmp)
        raise


def write_text(target, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def write_csv(target, header, rows) -> Path:
    """Write a CSV file (``header``, then ``rows`` of sequences) atomically."""
    import csv

    with atomic_path(target) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)
    return Path(target)


def save_figure(fig, target, **savefig_kw) -> Path:
    """``fig.savefig`` atomically (the format from the target's suffix)."""
    target = Path(target)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format=target.suffix.lstrip(".") or None, **savefig_kw)
    return target


def save_and_close(fig, target, **savefig_kw) -> Path:
    """:func:`save_figure`, then close the figure whatever happened (a study's one figure)."""
    import matplotlib.pyplot as plt

    try:
        return save_figure(fig, target, **savefig_kw)
    finally:
        plt.close(fig)


@contextlib.contextmanager
def output_folder(out):
    """Create ``out`` (see :func:`prepare_folder`) and hold its :class:`FolderLock` for the
    block: the one way a command claims its output folder."""
    folder = prepare_folder(out)
    with FolderLock(folder):
        yield folder


def _remove(p: Path) -> None:
    try:
        p.unlink()
    except FileNotFoundError:
        pass


def prepare_folder(out) -> Path:
    """Create the output folder (and its parents); an existing file of that name, or a folder
    that cannot be created or written, is an :class:`OutputError`."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"output folder {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {out}: {exc.strerror}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputError(f"output folder {out} is not writable")
    return out


class FolderLock:
    """One writer per output folder (see the module docstring). Use as a context manager."""

    def __init__(self, folder):
        self.path = Path(folder) / LOCK_NAME

    def __enter__(self):
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pid = self._owner()
                if pid is not None and _alive(pid):
                    raise OutputError(
                        f"output folder {self.path.parent} is in use by another turbotrack run "
                        f"(process {pid}); wait for it or choose another --out"
                    ) from None
                _remove(self.path)  # stale: its writer is gone
                continue
            except OSError as exc:
                raise OutputError(
                    f"cannot lock the output folder {self.path.parent}: {exc.strerror}"
                ) from None
            with os.fdopen(fd, "w") as f:
                f.write(str(os.getpid()))
            return self
        raise OutputError(f"cannot lock the output folder {self.path.parent}")

    def __exit__(self, *exc):
        if self._owner() == os.getpid():
            _remove(self.path)
        return False

    def _owner(self):
        try:
            return int(self.path.read_text().strip() or "0") or None
        except (OSError, ValueError):
            return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
