"""Output files that never lie: written under a temporary name and renamed when complete, and
one writer per output folder.

- :func:`atomic_path`: a context manager that yields a temporary path in the same folder as the
  target; on success the file is flushed to disk and renamed onto the target (a reader sees the
  old file or the complete new one, never a part); on failure the temporary file is removed and
  :class:`~turbotrack.errors.OutputError` names the file and the reason (a full disk, a
  read-only folder).
  The temporary file is created exclusively (``O_EXCL``, ``O_NOFOLLOW``) under a random name
  before anything writes to it: a symbolic link planted at a temporary name is never followed.
- :class:`FolderLock`: ``<folder>/.turbotrack-lock`` holds the writer's process id and an
  advisory lock (``flock``) that the kernel releases when the process ends, however it ends; a
  second writer refuses with a message naming the process; a lock left by a process that no
  longer runs is free to take, and taking it is atomic (of two writers that find it stale, one
  gets it).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

from ..errors import OutputError

LOCK_NAME = ".turbotrack-lock"


@contextlib.contextmanager
def atomic_path(target):
    """Yield a temporary path next to ``target``; rename it onto ``target`` when the block ends
    without error."""
    target = Path(target)
    try:
        tmp = _exclusive_temp(target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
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


def _exclusive_temp(target: Path) -> Path:
    """Create an empty temporary file next to ``target`` (same suffix, for writers that go by
    it), exclusively and without following a symbolic link; returns its path."""
    flags = os.O_CREAT | os.O_EXCL | os.O_WRONLY | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(16):
        tmp = target.with_name(
            f".{target.stem}.tmp-{os.getpid()}-{secrets.token_hex(6)}{target.suffix}"
        )
        try:
            os.close(os.open(tmp, flags, 0o644))
            return tmp
        except FileExistsError:
            continue  # a file (or a planted link) of that name: another name
    raise OSError(f"no free temporary name next to {target}")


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


def layout_done(fig) -> None:
    """Drop the placeholder layout engine that ``fig.tight_layout()`` leaves on a figure.

    With any layout engine set, ``savefig`` draws the whole figure once (rendering disabled) to
    lay it out before it draws it into the file; a placeholder engine lays out nothing, so that
    first draw is wasted: a third of the time of a study's PNG and SVG saves. Without it the
    files are byte for byte the same (tests/test_figure_save.py). A real engine (constrained,
    tight) is kept: it needs the draw."""
    from matplotlib.layout_engine import PlaceHolderLayoutEngine  # matplotlib: only for figures

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        fig.set_layout_engine(None)


def save_figure(fig, target, **savefig_kw) -> Path:
    """``fig.savefig`` atomically (the format from the target's suffix), without the wasted
    layout draw of a figure already laid out (:func:`layout_done`)."""
    target = Path(target)
    layout_done(fig)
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
        self._fd = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # not POSIX: the process id alone
            fcntl = None
        for _ in range(20):
            try:
                fd = os.open(
                    self.path, os.O_CREAT | os.O_RDWR | getattr(os, "O_NOFOLLOW", 0), 0o644
                )
            except OSError as exc:
                raise OutputError(
                    f"cannot create the lock file {self.path}: {exc.strerror}"
                ) from None
            try:
                if fcntl is not None:
                    try:
                        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    except BlockingIOError:
                        pid = self._owner()
                        raise OutputError(
                            f"output folder {self.path.parent} is in use by another turbotrack "
                            f"run (process {pid if pid else '?'}, lock {self.path}); wait for it "
                            "or choose another --out"
                        ) from None
                    try:  # the file we locked may have been removed by its last holder
                        same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                    except FileNotFoundError:
                        same = False
                    if not same:
                        os.close(fd)
                        continue
                else:
                    pid = self._owner()
                    if pid is not None and pid != os.getpid() and _alive(pid):
                        raise OutputError(
                            f"output folder {self.path.parent} is in use by another turbotrack "
                            f"run (process {pid}); wait for it or choose another --out"
                        )
                os.ftruncate(fd, 0)
                os.write(fd, str(os.getpid()).encode())
                os.fsync(fd)
            except OutputError:
                os.close(fd)
                raise
            except OSError as exc:
                os.close(fd)
                raise OutputError(
                    f"cannot write the lock file {self.path}: {exc.strerror}"
                ) from None
            self._fd = fd
            return self
        raise OutputError(f"cannot lock the output folder {self.path.parent} ({self.path})")

    def __exit__(self, *exc):
        if self._fd is not None:
            if self._owner() == os.getpid():
                _remove(self.path)  # removed while still locked: a waiter re-checks the inode
            os.close(self._fd)  # releases the flock
            self._fd = None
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
