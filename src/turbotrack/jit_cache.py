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
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP = "turbotrack-jit.stamp"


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


check()  # on import (turbotrack/__init__ imports this module first)
