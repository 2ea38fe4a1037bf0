"""The cold compile in worker processes (turbotrack.compile_workers, issue 22): the loop's
signature built without a run against the one a run compiles, a worker's stub symbols, the
parent's fallback when a worker fails or is killed, an interrupt, numba's cache writes made
whole between processes. A cold compile itself (about a minute on 2 cores) is measured in
docs/guide/troubleshooting.md, not here."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from turbotrack import compile_workers as cw
from turbotrack import warmup

SRC = str(Path(cw.__file__).resolve().parents[1])


def test_the_loop_signature_is_the_one_a_run_compiles():
    from turbotrack.simulation.loop_kernel import run_block
    from turbotrack.simulation.loop_signature import run_block_signature

    warmup._compile_loop()  # a short P1 run in the compiled loop (KTF, CTF)
    assert run_block_signature() in run_block.signatures, run_block.signatures
    from turbotrack.estimation import layout as L

    assert run_block_signature((L.KIND_EKF,)) != run_block_signature()  # the kinds count


def test_the_symbol_names_are_the_modules():
    import llvmlite.binding as llvm
    from turbotrack.engine import cycle_ptr, tstep, tstep_ptr

    assert cw.CYCLE_SYMBOL == cycle_ptr.SYMBOL and cw.STEP_SYMBOL == tstep_ptr.SYMBOL
    assert cycle_ptr.evaluate_cfunc is not None and tstep_ptr.tstep_cfunc is not None
    # the step's parts behind their own symbols (engine.c_calls), registered to their cfuncs
    assert llvm.address_of_symbol(cw.SOLVE_SYMBOL) == tstep.solve_twice_cfunc.address
    assert llvm.address_of_symbol(cw.LIN_SUBSTEP_SYMBOL) == tstep.lin_substep_cfunc.address


def _in_worker(unit: str, code: str, tmp_path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=SRC, NUMBA_CACHE_DIR=str(tmp_path))
    env[cw.WORKER_ENV] = unit
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


def test_a_loop_worker_stubs_the_cycle_and_the_step(tmp_path):
    code = (
        "import llvmlite.binding as llvm\n"
        "from turbotrack import compile_workers as cw\n"
        "from turbotrack.engine import cycle_ptr, tstep, tstep_ptr\n"
        "from turbotrack.simulation import loop_kernel\n"  # imports the step's module too
        "assert cycle_ptr.evaluate_cfunc is None and tstep_ptr.tstep_cfunc is None\n"
        "assert tstep.solve_twice_cfunc is None and tstep.lin_substep_cfunc is None\n"
        "for s in (cycle_ptr.SYMBOL, tstep_ptr.SYMBOL, cw.SOLVE_SYMBOL, cw.LIN_SUBSTEP_SYMBOL):\n"
        "    assert llvm.address_of_symbol(s) == cw.stub_address(), s\n"
        "print('ok')\n"
    )
    r = _in_worker("loop", code, tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
    assert "first import" not in r.stderr  # a worker announces no compile of the cycle
    assert not list(tmp_path.rglob("*.nbi"))  # and compiled nothing as it imported


def test_a_step_worker_stubs_the_cycle_only(tmp_path):
    code = (
        "import llvmlite.binding as llvm\n"
        "from turbotrack import compile_workers as cw\n"
        "from turbotrack.engine import cycle_ptr\n"
        "assert cycle_ptr.evaluate_cfunc is None\n"
        "assert llvm.address_of_symbol(cycle_ptr.SYMBOL) == cw.stub_address()\n"
        "for s in (cw.STEP_SYMBOL, cw.SOLVE_SYMBOL, cw.LIN_SUBSTEP_SYMBOL):\n"
        "    assert not cw.stubbed(s), s\n"
        "print('ok')\n"
    )
    r = _in_worker("step", code, tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def _fake_python(tmp_path, body: str) -> str:
    exe = tmp_path / "python"
    exe.write_text("#!/bin/sh\n" + body + "\n")
    exe.chmod(0o755)
    return str(exe)


@pytest.mark.parametrize(
    "body, why",
    [
        ("echo 'RuntimeError: no memory' >&2; exit 1", "exit status 1: RuntimeError: no memory"),
        ("kill -9 $$", "killed by signal 9"),
        ('echo \'{"unit": "other"}\'', "exit status 0"),  # the report of another unit
    ],
)
def test_a_failed_worker_is_logged_and_its_unit_compiled_here(tmp_path, monkeypatch, body, why):
    monkeypatch.setattr(sys, "executable", _fake_python(tmp_path, body))
    ran = []
    monkeypatch.setitem(warmup._RUN, "loop", lambda: ran.append("loop"))
    monkeypatch.setattr(warmup, "_worker_units", lambda parts: ["step", "loop"])
    said = []
    loop = next(p for p in warmup.PARTS if p.name == "loop")
    took = warmup.compile_parts([loop], say=said.append, announce=False)
    assert ran == ["loop"] and set(took) == {"loop"}
    failed = [s for s in said if "failed" in s]
    assert len(failed) == 2, said
    assert all(f"({why}); compiling it in this process" in s for s in failed), failed


def test_an_interrupt_stops_the_workers(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "executable", _fake_python(tmp_path, "sleep 60"))
    workers = cw.start(["step", "loop"])

    def interrupted(seconds):  # Ctrl-C where join waits for the workers
        raise KeyboardInterrupt

    monkeypatch.setattr(cw.time, "sleep", interrupted)
    with pytest.raises(KeyboardInterrupt):
        cw.join(workers)
    assert all(w.proc.returncode is not None for w in workers)  # killed and reaped


def test_a_worker_exits_when_its_parent_is_gone(tmp_path):
    # a parent that starts a process watching it (compile_workers._exit_with_parent), then dies
    child = (
        "import time; from turbotrack.compile_workers import _exit_with_parent; "
        "_exit_with_parent(); time.sleep(60)"
    )
    parent = (
        "import os, subprocess, sys\n"
        f"p = subprocess.Popen([sys.executable, '-c', {child!r}])\n"
        "print(p.pid, flush=True)\n"
        "os._exit(0)\n"
    )
    env = dict(os.environ, PYTHONPATH=SRC)
    r = subprocess.run([sys.executable, "-c", parent], env=env, capture_output=True, text=True)
    pid = int(r.stdout.split()[0])

    def alive():
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except OSError:
            return False
        return state != "Z"

    t = time.time()
    while alive() and time.time() - t < 10:
        time.sleep(0.1)
    assert not alive()


@pytest.mark.parametrize(
    "argv, orig, cmd",
    [
        (["/venv/bin/turbotrack", "paper", "--out", "x"], None, "paper"),
        (["/venv/bin/turbotrack", "-v", "--plugin", "my_mod", "simulate", "P1"], None, "simulate"),
        (["/venv/bin/turbotrack", "-q", "paper"], None, None),  # quiet: no first_run
        (["/venv/bin/turbotrack", "--help"], None, None),
        (["-m", "warmup"], ["python", "-m", "turbotrack.cli", "warmup"], "warmup"),
        (["-m", "paper"], ["python", "-m", "other.cli", "paper"], None),
        (["/usr/bin/pytest", "paper"], None, None),
    ],
)
def test_the_command_line_command_read_at_import(monkeypatch, argv, orig, cmd):
    monkeypatch.setattr(sys, "argv", argv)
    monkeypatch.setattr(sys, "orig_argv", orig or ["python", *argv])
    assert warmup.command_line_command() == cmd


def test_cache_saves_write_the_data_before_the_index(tmp_path):
    from numba.core.caching import IndexDataCacheFile

    from turbotrack import jit_cache

    assert IndexDataCacheFile.save is jit_cache._locked_save  # installed on import
    f = IndexDataCacheFile(str(tmp_path), "mod.func-1.py311", "stamp")
    seen = []
    save_index = f._save_index

    def checked(overloads):  # every data file the index names exists already
        seen.append(all((tmp_path / n).is_file() for n in overloads.values()))
        save_index(overloads)

    f._save_index = checked
    f.save(("sig a",), b"code a")
    f.save(("sig b",), b"code b")
    f.save(("sig a",), b"code a2")  # the same key: its file rewritten
    assert seen == [True, True, True]
    assert f.load(("sig a",)) == b"code a2" and f.load(("sig b",)) == b"code b"
    assert len(list(tmp_path.glob("*.nbc"))) == 2
