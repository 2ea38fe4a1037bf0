"""warmup's look at numba's cache by file name: under NUMBA_CACHE_DIR only that folder counts
(numba caches there alone; the package's own __pycache__ may hold another tree's files). Before
that rule an empty NUMBA_CACHE_DIR beside a compiled source tree made `turbotrack warmup` say
everything was compiled and skip the parts."""

import turbotrack  # noqa: F401  (the import compiles the engine cycle into the tree's cache)
from turbotrack import warmup


def test_an_empty_numba_cache_dir_holds_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not warmup.cycle_cached()
    for part in warmup.PARTS:
        for module, func in part.sentinels:
            assert not warmup._cached(module, func), (module, func)


def test_the_cache_dir_that_holds_the_index_counts(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    import hashlib
    from pathlib import Path

    engine_dir = str(Path(warmup.__file__).resolve().parent / "engine")
    # numba's folder for a source folder under NUMBA_CACHE_DIR (jit_cache.cache_folders)
    sub = tmp_path / f"engine_{hashlib.sha1(engine_dir.encode()).hexdigest()}"
    sub.mkdir()
    (sub / "cycle.evaluate-123.py311.nbi").write_bytes(b"")
    assert warmup.cycle_cached()


def test_the_python_loop_part_only_for_runs_that_take_it(monkeypatch):
    """``turbotrack paper`` and a plain ``simulate`` compile the engine and the compiled loop
    only; ``--loop python`` or ``--plugin`` (the Python loop's runs) add its own part."""
    import argparse

    from turbotrack.cli import _python_loop_asked

    asked = []
    monkeypatch.setattr(warmup, "cold_parts", lambda names=None: asked.append(names) or [])
    warmup.first_run("paper")
    warmup.first_run("simulate", python_loop=True)
    warmup.first_run("trim", python_loop=True)  # no sample loop at all
    assert asked == [("engine", "loop"), ("engine", "loop", "python_loop"), ("engine",)]
    assert {p.name for p in warmup.PARTS} == {"engine", "loop", "python_loop"}
    monkeypatch.delenv("TURBOTRACK_LOOP", raising=False)
    assert not _python_loop_asked(argparse.Namespace(loop=None, plugin=None))
    assert _python_loop_asked(argparse.Namespace(loop="python", plugin=None))
    assert _python_loop_asked(argparse.Namespace(loop=None, plugin=["my_filters"]))
    monkeypatch.setenv("TURBOTRACK_LOOP", "python")
    assert _python_loop_asked(argparse.Namespace(cmd="paper"))


def test_a_read_only_package_looks_in_numbas_user_wide_folder(tmp_path, monkeypatch):
    """A package folder that cannot be written, no NUMBA_CACHE_DIR: numba caches under its
    user-wide folder, and warmup looks for the index there by name (importing the loop's
    modules to ask their dispatchers compiled the step in this process, before the compile
    workers could)."""
    import hashlib
    import os
    from pathlib import Path

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = Path(warmup.__file__).resolve().parent
    access = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == root else access(p, m))
    func = ("turbotrack.engine.tstep_ptr", "not_compiled_anywhere")
    assert not warmup._cached(*func)
    engine_dir = str(root / "engine")
    sub = tmp_path / "numba" / f"engine_{hashlib.sha1(engine_dir.encode()).hexdigest()}"
    sub.mkdir(parents=True)
    (sub / "tstep_ptr.not_compiled_anywhere-12.py311.nbi").write_bytes(b"")
    assert warmup._cached(*func)
