"""Compile ahead, and say so: the numba code of turbotrack compiles on first use and is cached on
disk (next to the package's source, or under ``NUMBA_CACHE_DIR``). A first command on a cold cache
used to sit silent for a minute; now it says what it compiles and about how long, then reports each
part as it is done. ``turbotrack warmup`` compiles every part ahead (for container images and CI).

The parts, in order (each includes what the ones before it compile):

- ``engine``: gas properties, component maps, the matching solver (sizing and trim);
- ``loop``: the transient step, sensors, control, the KTF and the CTF and the compiled sample
  loop (the other estimator kinds compile on first use: ``kernels.est_step``'s kind flags);
- ``python_loop``: what the Python loop (plug-in estimators, estimator objects, ``--loop
  python``) compiles beyond the compiled loop's functions, which it shares (the sensors' and
  the filters' steps on their own tables have the same types): TransientEngine's entry point
  into the step and the filters' model_outputs, 2 s; only those runs and ``turbotrack warmup``
  compile it.

On two cores or more the transient step and the sample loop kernel compile in two worker
processes (:mod:`turbotrack.compile_workers`), started as the command line imports the package
(:func:`prestart`) or with the parts (:func:`compile_parts`); the ``loop`` part then loads them
from numba's cache. ``Part.workers_s`` are the parts' times so, ``Part.about_s`` in one process.

The time a run spends compiling (numba's compile events, :func:`compile_timer`) is measured on its
own and never counted in a real-time factor.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

_log = logging.getLogger("turbotrack")
_T0 = time.perf_counter()  # as the package's import begins (it imports this module second)


#: with the compile workers (Part.workers_s): measured cold, `turbotrack warmup` from an empty
#: NUMBA_CACHE_DIR (docs/guide/troubleshooting.md)
#: (2 cores, nearly idle, stop 38: import 36 s, engine 6 s, loop 16 s, python_loop 2 s; 61 s
#: wall, 106 s of CPU in all: the parent 33 s, the step's worker 39 s, the loop's 40 s. Stop 37,
#: before the step's parts were C functions of their own (engine.c_calls): import 43 s, engine
#: 7 s, loop 43 s; 97 s wall, 159 s of CPU, the step's worker 71 s)
WORKERS_ENGINE_S, WORKERS_LOOP_S = 6, 16


@dataclass(frozen=True)
class Part:
    name: str
    what: str
    about_s: int  # measured cold on a 2-core machine (see docs/guide/troubleshooting.md)
    # (`turbotrack warmup` from an empty NUMBA_CACHE_DIR on 2 cores, nearly idle, stop 38:
    # import 24 s, engine 10 s, loop 85 s, python_loop 2 s; 123 s wall, 107 s of CPU in all;
    # stop 37: import 26 s, engine 10 s, loop 100 s, 139 s wall, 138 s of CPU. Before the
    # estimator kinds were compiled only where a run has them (kernels.est_step) the loop was
    # 186 s and the Python loop part of it: 228 s wall, 211 s of CPU; about 45 s before issue
    # 22's inlining of the step's, the filters' and the cycle's helpers, which made the sample
    # loop 0.72x as costly: docs/api/transient.md)
    sentinels: tuple  # (module, function) whose on-disk cache says the part is compiled
    # the part's wall time where the step and the loop kernel compile in two worker processes
    # beside this one (turbotrack.compile_workers, 2 cores): the engine shares the cores with
    # them, the loop is what is left of their compile after the engine, then loads them
    workers_s: int = 0


PARTS = (
    Part(
        "engine",
        "the engine model (gas properties, component maps, matching solver)",
        10,
        (("turbotrack.engine.solver", "newton_packed"),),
        WORKERS_ENGINE_S,
    ),
    Part(
        "loop",
        "the sample loop (transient step, sensors, control, KTF/CTF)",
        85,
        (
            ("turbotrack.simulation.loop_kernel", "run_block"),
            ("turbotrack.engine.solver", "newton"),
        ),
        WORKERS_LOOP_S,
    ),
    Part(
        "python_loop",
        "the Python loop (plug-in estimators, estimator objects, --loop python)",
        2,
        (("turbotrack.engine.stepping", "eng_step_at"),),
        2,
    ),
)

# the parts each command needs before it starts (the others compile nothing of their own); a
# command that runs the Python loop needs "python_loop" too (first_run's python_loop)
NEEDS = {
    "design": ("engine",),
    "trim": ("engine",),
    "linearize": ("engine",),
    "map": ("engine",),
    "run": ("engine",),
    "simulate": ("engine", "loop"),
    "paper": ("engine", "loop"),
    "study": ("engine", "loop"),
    "montecarlo": ("engine", "loop"),
    "fmu": ("engine", "loop"),
}


IMPORT_ABOUT_S = 25  # the cycle interpreter, compiled when the package is imported
IMPORT_WORKERS_ABOUT_S = 35  # the same beside the compile workers (:func:`prestart`)


def _index_files(stem: str, func: str) -> bool:
    """Whether numba's cache folders for this package hold an index of ``stem.func``: those
    under ``NUMBA_CACHE_DIR`` where it is set (numba then caches there alone; the package's own
    ``__pycache__`` may hold another tree's), else the package's ``__pycache__`` folders."""
    import os
    from pathlib import Path

    from .jit_cache import cache_folders

    root = Path(__file__).resolve().parent
    folders = cache_folders(root)
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        top = Path(os.path.abspath(user))
        folders = [f for f in folders if top in f.parents]
    return any(any(f.glob(f"{stem}.{func}-*.nbi")) for f in folders)


def cycle_cached() -> bool:
    """Whether numba's cache holds the engine cycle (``engine/cycle.py``'s ``evaluate``), which
    the package compiles as it is imported; a look at file names, before anything is imported."""
    return _index_files("cycle", "evaluate")


def announce_import() -> None:
    """On a cold cache, one line on stderr as the package is imported (before any logging is
    set up): what is compiled and about how long."""
    import os
    import sys

    if os.environ.get("TURBOTRACK_COMPILE_WORKER") or cycle_cached():  # a worker compiles no cycle
        return
    about = IMPORT_WORKERS_ABOUT_S if PRESTARTED else IMPORT_ABOUT_S
    print(
        f"turbotrack: first import: compiling the engine cycle with numba (about "
        f"{about} s on 2 cores, once; then cached; `turbotrack warmup` compiles "
        "everything ahead)",
        file=sys.stderr,
        flush=True,
    )


def _cached(module: str, func: str) -> bool:
    """Whether numba's on-disk cache holds ``module.func``: a look at the index files' names in
    the package's cache folders, before anything is imported (importing the loop's modules
    compiles what they compile at import, the step's compiled entry point among it, before the
    announcement: 86 s unannounced on 2 loaded cores). Where numba caches elsewhere (a read-only
    package folder and no ``NUMBA_CACHE_DIR``: its user-wide folder) the index's name is looked
    for there, in the folder numba's own locator names for the module's file."""
    import os
    from pathlib import Path

    if _index_files(module.rsplit(".", 1)[-1], func):
        return True
    root = Path(__file__).resolve().parent
    if os.environ.get("NUMBA_CACHE_DIR") or os.access(root, os.W_OK):
        return False
    from numba.core import caching

    locator = getattr(caching, "UserWideCacheLocator", None) or caching._UserWideCacheLocator
    src = root.joinpath(*module.split(".")[1:]).with_suffix(".py")
    folder = Path(locator(_cached, str(src)).get_cache_path())
    return any(folder.glob(f"{src.stem}.{func}-*.nbi"))


def cold_parts(names=None) -> list[Part]:
    """The parts (of ``names``, default all) whose compiled code is not in the on-disk cache."""
    return [
        p
        for p in PARTS
        if (names is None or p.name in names) and not all(_cached(*s) for s in p.sentinels)
    ]


def _compile_engine():
    from .engine.model import EngineModel

    engine = EngineModel()
    engine.trim(5000.0, 0.8, n1=0.9)


def _short_p1():
    from .simulation import load_scenario

    return load_scenario("P1").with_changes(duration_s=0.2)


def _compile_loop():
    from .simulation import run_scenario

    run_scenario(_short_p1(), loop="compiled")


def _compile_python_loop():
    from .simulation import run_scenario

    run_scenario(_short_p1(), loop="python")


_RUN = {"engine": _compile_engine, "loop": _compile_loop, "python_loop": _compile_python_loop}


class compile_timer:
    """Measures the time numba spends compiling (or loading from its cache) between ``start()``
    and ``stop()`` (or inside ``with compile_timer() as t:``): ``seconds``, the part of a wall
    time that a real-time factor leaves out."""

    def __init__(self):
        from numba.core import event

        self._event = event
        self._listener = event.TimingListener()
        self.seconds = 0.0
        self._on = False

    def start(self) -> compile_timer:
        self._event.register("numba:compile", self._listener)
        self._on = True
        return self

    def stop(self) -> float:
        if self._on:
            self._event.unregister("numba:compile", self._listener)
            self._on = False
        self.seconds = self._listener.duration if self._listener.done else 0.0
        return self.seconds

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False


def _worker_units(parts) -> list:
    """The units of :mod:`turbotrack.compile_workers` to compile in worker processes beside
    ``parts``: the step and the loop kernel where the ``loop`` part is among them, the
    machine has two cores or more, and the unit is not cached yet."""
    from . import compile_workers as cw

    if not any(p.name == "loop" for p in parts) or not cw.can_run():
        return []
    return [u for u in cw.COMPILE_UNITS if not _cached(*cw.SENTINELS[u])]


def _cfuncs() -> str:
    """Where this process has the cycle's and the step's C functions from: compiled here or
    loaded from numba's cache (for the debug log of :func:`compile_parts`)."""
    import sys

    out = []
    for mod, name in (
        ("engine.cycle_ptr", "evaluate_cfunc"),
        ("engine.tstep", "solve_twice_cfunc"),
        ("engine.tstep", "lin_substep_cfunc"),
        ("engine.tstep_ptr", "tstep_cfunc"),
    ):
        f = getattr(sys.modules.get(f"turbotrack.{mod}"), name, None)
        if f is not None:
            out.append(f"{name} {'loaded' if f.cache_hits else 'compiled'}")
    return f"; {', '.join(out)}" if out else ""


def compile_parts(parts, say=None, announce: bool = True) -> dict:
    """Compile ``parts`` (a list of :class:`Part`), announcing each (``announce``) and its time
    through ``say`` (default the ``turbotrack`` logger at INFO). Returns part name -> seconds.

    With the ``loop`` part, on two cores or more, the transient step and the loop kernel are
    compiled in two worker processes (:mod:`turbotrack.compile_workers`) while this process
    compiles the parts before it; the ``loop`` part then loads them from numba's cache (a
    worker that failed: this process compiles its unit there, as without workers)."""
    from . import compile_workers as cw

    say = say or _log.info
    took = {}
    workers, early = list(PRESTARTED), bool(PRESTARTED)
    PRESTARTED.clear()
    if not any(p.name == "loop" for p in parts):
        cw.stop(workers)
        workers = []
    if not workers:
        workers = cw.start(_worker_units(parts))
    if workers:
        say(
            f"turbotrack:   compiling {' and '.join(cw.COMPILE_UNITS[w.unit][1] for w in workers)} in "
            f"{len(workers)} worker processes meanwhile"
            + (" (started as the package was imported)" if early else "")
        )
    try:
        for p in parts:
            if announce:
                about = p.workers_s if workers else p.about_s
                say(f"turbotrack: compiling {p.what} with numba: about {about} s on 2 cores ...")
            t, cpu = time.perf_counter(), time.process_time()
            if p.name == "loop" and workers:
                cw.join(workers, say)  # the step and the kernel, then the rest here
            with cw.Compiled() as here:
                _RUN[p.name]()
            took[p.name] = time.perf_counter() - t
            _log.debug(
                f"turbotrack:   {p.name} in this process: {time.process_time() - cpu:.1f} s of "
                f"CPU (this process {time.process_time():.1f} s; {time.perf_counter() - _T0:.1f} s "
                f"since the package's import began), {here.summary()}{_cfuncs()}"
            )
            say(f"turbotrack:   {p.name} compiled in {took[p.name]:.0f} s")
    finally:
        cw.stop(workers)
    return took


def first_run(command: str, python_loop: bool = False) -> dict:
    """What the command line does before ``command``: on a cold cache, one line saying what is
    compiled and about how long in all, then the parts one by one (with ``python_loop``, where
    the command is to run the Python loop, that part too). Returns part -> seconds (empty when
    everything was cached)."""
    needs = NEEDS.get(command, ())
    if python_loop and "loop" in needs:
        needs = needs + ("python_loop",)
    cold = cold_parts(needs)
    if not cold:
        return {}
    workers = bool(PRESTARTED) or bool(_worker_units(cold))
    total = sum(p.workers_s if workers else p.about_s for p in cold)
    _log.info(
        f"turbotrack: first run: compiling {' and '.join(p.what for p in cold)} with numba: "
        f"about {total} s on 2 cores, once (then cached; `turbotrack warmup` does this ahead)"
    )
    return compile_parts(cold, announce=False)


def warmup_command(force: bool = False) -> int:
    """``turbotrack warmup``: compile every part into the on-disk cache (all of them with
    ``force``, else the cold ones), and say how long it took."""
    parts = list(PARTS) if force else cold_parts()
    if not parts:
        _log.info("turbotrack warmup: everything is compiled already (numba cache is warm)")
        return 0
    t = time.perf_counter()
    compile_parts(parts)
    _log.info(
        f"turbotrack warmup: done in {time.perf_counter() - t:.0f} s; later runs start at once"
    )
    return 0


__all__ = ["PARTS", "cold_parts", "compile_parts", "compile_timer", "first_run", "warmup_command"]


def command_line_command() -> str | None:
    """The subcommand this process runs where it is the ``turbotrack`` command line (the
    console script, or ``python -m turbotrack.cli``) and will call :func:`first_run` (not
    ``--quiet``, not ``--help`` or ``--version``); else None. Read from ``sys.argv`` as the
    package is imported, before the command line's own parser exists."""
    import os
    import sys

    argv = list(sys.argv)
    orig = list(getattr(sys, "orig_argv", []))
    if "-m" in orig and orig[orig.index("-m") + 1 : orig.index("-m") + 2] == ["turbotrack.cli"]:
        argv = orig[orig.index("-m") + 1 :]
    elif os.path.basename(argv[0] if argv else "") != "turbotrack":
        return None
    args = iter(argv[1:])
    for a in args:
        if a in ("-q", "--quiet", "-h", "--help", "--version"):
            return None
        if a == "--plugin":
            next(args, None)  # its value
        elif not a.startswith("-"):
            return a
    return None


#: the compile workers started as the package was imported (:func:`prestart`), for first_run
PRESTARTED: list = []


def prestart() -> None:
    """On a cold cache, as the package is imported by a command line that will compile the
    sample loop (``NEEDS``, or ``warmup``), start the compile workers of the step and the loop
    (:mod:`turbotrack.compile_workers`) now, beside the import's own compile of the cycle (25 s
    on one core, the other idle); :func:`compile_parts` takes them over. Workers not taken over
    are stopped as the process exits."""
    import atexit

    cmd = command_line_command()
    if cmd != "warmup" and "loop" not in NEEDS.get(cmd, ()):
        return
    from . import compile_workers as cw

    loop = next(p for p in PARTS if p.name == "loop")
    if all(_cached(*s) for s in loop.sentinels):
        return
    PRESTARTED.extend(cw.start(_worker_units([loop])))
    atexit.register(cw.stop, PRESTARTED)


if not cycle_cached():  # on import (turbotrack/__init__ imports this module second)
    prestart()
announce_import()
