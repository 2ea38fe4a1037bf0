"""Keep numba's on-disk cache true to the package's source.

Numba keys a cached function to its own file only: a function that calls into another file (the
trim solver into the cycle interpreter, the step behind :mod:`turbotrack.engine.tstep_ptr` into
``tstep.py``, the loop kernel into the estimators' layout constants) is loaded from the cache
unchanged after that other file was edited, and runs the old code without a word. So, when the
package is imported, :func:`check` hashes every ``.py`` file of the package and compares the hash
with the one stamped next to the caches; when they differ it removes the package's cache files
(``*.nbi``, ``*.nbc``) and stamps the new hash: the next calls compile afresh (about a minute).
An installed, unchanged package finds its stamp and does nothing beyond the hash (a few ms); a
package folder that cannot be written is left as it is (its source cannot have changed either).

:func:`serialize_saves` makes numba's write of a cache entry whole and exclusive between
processes: a first run compiles in worker processes beside its own
(:mod:`turbotrack.compile_workers`), and numba's own save (read the index, pick the first free
data file name, write the index, then the data) lets two processes that save different
signatures of one function at once both pick ``<name>.1.nbc`` (the index then names the other's
code), and a reader between the two writes finds the entry without its data.
"""

from __future__ import annotations

import hashlib
import itertools
import os
from pathlib import Path

STAMP = "turbotrack-jit.stamp"
SAVE_LOCK = "turbotrack-save.lock"  # in each numba cache folder (serialize_saves)


def source_hash(root: Path) -> str:
    """sha256 over the relative paths and contents of every ``.py`` file under ``root``."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()


def cache_folders(root: Path) -> list[Path]:
    """Where numba keeps this package's caches: the ``__pycache__`` folders under ``root`` and,
    with ``NUMBA_CACHE_DIR``, the folder numba names there for each source folder
    (``<name>_<sha1 of its absolute path>``, as numba's cache locator does)."""
    folders = [p for p in root.rglob("__pycache__") if p.is_dir()]
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        sources = {os.path.dirname(os.path.abspath(p)) for p in root.rglob("*.py")}
        for d in sources:
            sub = f"{os.path.split(d)[-1]}_{hashlib.sha1(d.encode()).hexdigest()}"
            folders.append(Path(os.path.abspath(user)) / sub)
    return [f for f in folders if f.is_dir()]


def check(root: Path | None = None) -> bool:
    """Remove the package's numba caches when its source changed since they were stamped.
    Returns True when caches were removed."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    stamp = root / "__pycache__" / STAMP
    try:
        digest = source_hash(root)
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        for folder in cache_folders(root):
            for f in folder.iterdir():
                if f.suffix in (".nbi", ".nbc"):
                    f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{STAMP}.{os.getpid()}")
        tmp.write_text(digest + "\n")
        tmp.replace(stamp)
        return True
    except OSError:  # a read-only installation: nothing can have changed there
        return False


def _locked_save(self, key, data):
    """numba's ``IndexDataCacheFile.save`` under an exclusive lock on the cache folder's
    :data:`SAVE_LOCK`, the data file written before the index that names it."""
    import fcntl

    try:
        fd = os.open(os.path.join(self._cache_path, SAVE_LOCK), os.O_CREAT | os.O_RDWR, 0o644)
    except OSError:  # no lock to be had: numba's own save
        return _numba_save(self, key, data)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        overloads = self._load_index()
        name = overloads.get(key)
        if name is None:
            used = set(overloads.values())
            name = next(n for n in map(self._data_name, itertools.count(1)) if n not in used)
        self._save_data(name, data)
        overloads[key] = name
        self._save_index(overloads)
    finally:
        os.close(fd)  # releases the lock


_numba_save = None


def serialize_saves() -> None:
    """Put :func:`_locked_save` in the place of numba's save of a cache entry (once; not where
    there is no ``fcntl``, off Unix)."""
    global _numba_save
    try:
        import fcntl  # noqa: F401
    except ImportError:
        return
    from numba.core.caching import IndexDataCacheFile

    if IndexDataCacheFile.save is not _locked_save:
        _numba_save = IndexDataCacheFile.save
        IndexDataCacheFile.save = _locked_save


check()  # on import (turbotrack/__init__ imports this module first)
serialize_saves()
