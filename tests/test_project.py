"""Project basics: one version, the licence files, the citation."""

import re
import tomllib
from pathlib import Path

import turbotrack
from turbotrack.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_version_in_one_place(capsys):
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" in pyproject["project"]["dynamic"]
    assert pyproject["tool"]["setuptools"]["dynamic"]["version"]["attr"] == "turbotrack.__version__"
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"turbotrack {turbotrack.__version__}"
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: {re.escape(turbotrack.__version__)}$", cff, re.M)
    assert f"## {turbotrack.__version__.split('.dev')[0]}" in (ROOT / "CHANGELOG.md").read_text()


def test_licence_and_notice_files():
    assert "Apache License" in (ROOT / "LICENSE").read_text()
    notice = (ROOT / "NOTICE").read_text()
    assert "om-pycycle 4.4.0" in notice and "NASA/TP-2002-211556" in notice
    assert (ROOT / "src" / "turbotrack" / "py.typed").is_file()


def test_numba_caches_are_dropped_when_the_source_changes(tmp_path, monkeypatch):
    """jit_cache.check: numba keys a cache to its function's own file only, so the package's
    caches go when any of its .py files changed since they were stamped (here on a model package
    folder: in-tree __pycache__ and a NUMBA_CACHE_DIR mirror)."""
    import hashlib
    import os

    from turbotrack import jit_cache

    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    user = tmp_path / "numba-cache"
    d = os.path.abspath(pkg / "sub")
    mirror = user / f"sub_{hashlib.sha1(d.encode()).hexdigest()}"
    mirror.mkdir(parents=True)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(user))

    def caches():
        return sorted(
            p.name for p in [*pkg.rglob("*"), *user.rglob("*")] if p.suffix in (".nbi", ".nbc")
        )

    def put():
        for f in (pkg / "sub" / "__pycache__" / "b.f-1.py311.nbi", mirror / "b.g-3.py311.nbc"):
            f.write_bytes(b"cache")

    put()
    assert jit_cache.check(pkg) is True and caches() == []  # no stamp yet: dropped, stamped
    put()
    assert jit_cache.check(pkg) is False and len(caches()) == 2  # same source: kept
    (pkg / "a.py").write_text("x = 3\n")  # another file than the cached function's
    assert jit_cache.check(pkg) is True and caches() == []
    put()
    assert jit_cache.check(pkg) is False and len(caches()) == 2
