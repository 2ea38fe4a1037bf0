"""The cold compile of the sample loop in worker processes, two at a time (issue 22: a first run
on 2 cores left one idle while numba compiled on the other).

The compiled code is three units that reach one another only through C symbol names (the cycle
behind :mod:`turbotrack.engine.cycle_ptr`, the step behind :mod:`turbotrack.engine.tstep_ptr`,
the sample loop :func:`turbotrack.simulation.loop_kernel.run_block` that calls both), each in
numba's on-disk cache on its own. That cache holds relocatable object code, linked to the
symbols when a process loads it. So a worker compiles a unit with the other units' symbols
registered to a stub (the address of libc's ``abort``: nothing compiled runs in a worker, and a
call would stop it rather than compute), writes it to the cache and exits; the parent, which has
the real symbols, loads it from there. The units:

- ``step``: :func:`turbotrack.engine.tstep_ptr.tstep_cfunc` (compiled as its module is
  imported; the cycle a stub), with the step's two large parts before it, each a C function of
  its own behind its symbol (:data:`SOLVE_SYMBOL`, :data:`LIN_SUBSTEP_SYMBOL`:
  :mod:`turbotrack.engine.c_calls`), compiled as :mod:`turbotrack.engine.tstep` is imported;
- ``loop``: run_block for the types of a P1 run
  (:func:`turbotrack.simulation.loop_signature.run_block_signature`; the cycle and the step
  stubs), with every estimator step, the sensors, the control beneath it.

:func:`start` starts a worker per unit, :func:`join` waits for them; a worker that fails or is
killed is logged, and the parent compiles that unit itself when it gets to it (numba finds no
entry for it; an entry is written whole or not at all, :func:`turbotrack.jit_cache.check`). A
worker exits when its parent is gone; an interrupt of the parent stops its workers.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import tempfile
import threading
import time

_log = logging.getLogger("turbotrack")

#: the environment variable that makes a process a compile worker: the unit it compiles
WORKER_ENV = "TURBOTRACK_COMPILE_WORKER"
# the units' C symbols, named here once (engine.cycle_ptr.SYMBOL, engine.tstep_ptr.SYMBOL): this
# module imports nothing of the package, so the workers' stubs are set before those modules load
CYCLE_SYMBOL = "turbotrack_cycle_evaluate_v1"
STEP_SYMBOL = "turbotrack_tstep_v1"
# the step's parts (engine.tstep.solve_twice_cfunc, lin_substep_cfunc; engine.c_calls), compiled
# with the step and stubs in the loop's worker
SOLVE_SYMBOL = "turbotrack_tstep_solve_v1"
LIN_SUBSTEP_SYMBOL = "turbotrack_tstep_lin_substep_v1"
#: each unit's stubbed symbols (the units compiled elsewhere) and what it is, for the log
COMPILE_UNITS = {
    "step": ((CYCLE_SYMBOL,), "the transient step"),
    "loop": (
        (CYCLE_SYMBOL, STEP_SYMBOL, SOLVE_SYMBOL, LIN_SUBSTEP_SYMBOL),
        "the sample loop kernel",
    ),
}
#: the cache index that says a unit is compiled (module, function), as warmup's sentinels
SENTINELS = {
    "step": ("turbotrack.engine.tstep_ptr", "tstep_cfunc"),
    "loop": ("turbotrack.simulation.loop_kernel", "run_block"),
}


def worker_unit() -> str | None:
    """The unit this process compiles as a worker (None: not a worker)."""
    return os.environ.get(WORKER_ENV) or None


def stub_address() -> int:
    """The address a worker registers a stubbed symbol to: libc's ``abort``."""
    import ctypes

    return ctypes.cast(ctypes.CDLL(None).abort, ctypes.c_void_p).value


def stubbed(symbol: str) -> bool:
    """Whether ``symbol`` is compiled in another process (this one a worker whose unit calls
    it); if so it is registered to :func:`stub_address` here, and its module compiles nothing."""
    unit = worker_unit()
    if unit is None or symbol not in COMPILE_UNITS.get(unit, ((), ""))[0]:
        return False
    import llvmlite.binding as llvm

    llvm.add_symbol(symbol, stub_address())
    return True


# ---------------------------------------------------------------------- in the worker
def _compile(unit: str) -> None:
    if unit == "step":
        from .engine import tstep_ptr  # the cfunc compiles (into the cache) as it is defined

        if tstep_ptr.tstep_cfunc is None:
            raise RuntimeError("the step is stubbed in its own worker")
    elif unit == "loop":
        from .simulation.loop_kernel import run_block
        from .simulation.loop_signature import run_block_signature

        run_block.compile(run_block_signature())
    else:
        raise ValueError(f"no compile unit {unit!r} (units: {', '.join(COMPILE_UNITS)})")


def _exit_with_parent() -> None:
    """Exit (at once, status 3) when the parent process is gone (killed before it could stop
    this worker)."""
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(3)

    threading.Thread(target=watch, daemon=True).start()


class Compiled:
    """numba's compile events in this process while it is on (``with Compiled() as c:``): each
    function compiled (not loaded from the cache) as ``(module.qualname, seconds, depth)``, inner
    ones first (their seconds inside their callers'; depth 0: compiled from Python)."""

    def __init__(self):
        from numba.core import event

        self.done, self._open, self._event = [], [], event
        rec = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                rec._open.append(time.perf_counter())

            def on_end(self, ev):
                t = time.perf_counter() - rec._open.pop()
                d = ev.data["dispatcher"].py_func
                name = f"{d.__module__}.{d.__qualname__}"
                rec.done.append((name, round(t, 2), len(rec._open)))

        self._listener = _Listener()

    def __enter__(self):
        self._event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc):
        self._event.unregister("numba:compile", self._listener)
        return False

    def summary(self) -> str:
        """The functions compiled from Python with their seconds, and how many in all."""
        top = ", ".join(
            f"{n.removeprefix('turbotrack.')} {s:.1f} s" for n, s, d in self.done if d == 0
        )
        return f"{len(self.done)} functions ({top or 'none'})"


def worker_main(argv=None) -> int:
    """A worker: compile the unit ``argv[0]`` (also in the environment, :data:`WORKER_ENV`,
    which the package's import reads first) and print what it compiled as one JSON line."""
    unit = (argv if argv is not None else sys.argv[1:])[0]
    if unit != worker_unit():
        raise SystemExit(f"compile worker {unit!r}: run it through compile_workers.start")
    _exit_with_parent()
    t = time.perf_counter()
    with Compiled() as compiled:
        _compile(unit)
    out = {
        "unit": unit,
        "seconds": round(time.perf_counter() - t, 2),
        "cpu_s": round(time.process_time(), 2),  # the whole process's, its imports included
        "compiled": compiled.done,
    }
    print(json.dumps(out), flush=True)
    return 0


# ---------------------------------------------------------------------- in the parent
class Worker:
    """A worker process compiling ``unit``; its output in temporary files (no pipe to fill)."""

    def __init__(self, unit: str):
        import turbotrack

        self.unit = unit
        self.out = tempfile.TemporaryFile()
        self.err = tempfile.TemporaryFile()
        env = dict(os.environ)
        env[WORKER_ENV] = unit
        # this process's turbotrack first (sys.path may have been set up inside the process)
        here = os.path.dirname(os.path.dirname(os.path.abspath(turbotrack.__file__)))
        env["PYTHONPATH"] = os.pathsep.join([here] + [p for p in [env.get("PYTHONPATH")] if p])
        code = "import sys; from turbotrack.compile_workers import worker_main; "
        cmd = [sys.executable, "-c", code + "sys.exit(worker_main())", unit]
        self.t0 = time.perf_counter()
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=self.out, stderr=self.err, env=env
        )
        self.seconds = None
        self.report = None

    def wait(self) -> bool:
        """Wait for the worker; True when it compiled its unit (exit 0 and its report)."""
        rc = self.proc.wait()
        self.seconds = time.perf_counter() - self.t0
        self.out.seek(0)
        lines = self.out.read().decode(errors="replace").strip().splitlines()
        try:
            self.report = json.loads(lines[-1]) if rc == 0 and lines else None
        except ValueError:
            self.report = None
        return self.report is not None and self.report.get("unit") == self.unit

    def why(self) -> str:
        """The exit status and the last line the worker wrote on stderr."""
        self.err.seek(0)
        tail = self.err.read().decode(errors="replace").strip().splitlines()
        rc = self.proc.returncode
        what = f"killed by signal {-rc}" if rc is not None and rc < 0 else f"exit status {rc}"
        return what + (f": {tail[-1]}" if tail else "")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.out.close()
        self.err.close()


def can_run() -> bool:
    """Workers help where this process may use two cores or more and numba caches on disk
    (``TURBOTRACK_COMPILE_WORKERS=0`` turns them off)."""
    if os.environ.get("TURBOTRACK_COMPILE_WORKERS", "1") == "0" or worker_unit() is not None:
        return False
    from numba.core import config

    if config.DISABLE_JIT:
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return cores >= 2


def start(units) -> list[Worker]:
    """A worker for each of ``units`` (names of :data:`COMPILE_UNITS`), started now."""
    workers = []
    try:
        for u in units:
            workers.append(Worker(u))
    except BaseException:
        stop(workers)
        raise
    return workers


def join(workers, say=None) -> dict:
    """Wait for ``workers``; log (``say``, default the ``turbotrack`` logger at INFO) each one's
    time, or why it failed (its unit is then compiled in this process). Returns unit -> seconds
    for those that compiled. An interrupt stops them all."""
    say = say or _log.info
    done = {}
    pending = list(workers)
    try:
        while pending:  # each one said as it ends (its time that of its exit, to 50 ms)
            ended = [w for w in pending if w.proc.poll() is not None]
            if not ended:
                time.sleep(0.05)
            for w in ended:
                pending.remove(w)
                what = COMPILE_UNITS[w.unit][1]
                if w.wait():
                    done[w.unit] = w.seconds
                    r = w.report
                    names = ", ".join(
                        f"{c[0].removeprefix('turbotrack.')} {c[1]:.1f}" for c in r["compiled"]
                    )
                    _log.debug(
                        f"turbotrack:   worker {w.unit}: {r['cpu_s']:.1f} s of CPU, "
                        f"{len(r['compiled'])} functions compiled (s, inner first): {names}"
                    )
                    say(f"turbotrack:   {what} compiled in a worker process in {w.seconds:.0f} s")
                else:
                    say(
                        f"turbotrack:   the worker compiling {what} failed ({w.why()}); "
                        "compiling it in this process"
                    )
    finally:
        stop(workers)
    return done


def stop(workers) -> None:
    """Kill the workers still running and wait for them."""
    for w in workers:
        w.stop()
