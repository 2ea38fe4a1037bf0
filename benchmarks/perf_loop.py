"""Where P1's compiled loop spends its CPU, by compiled function: ``perf`` samples with numba's
symbols named.

    python benchmarks/perf_loop.py [RUNS] [TOP]

Runs P1 once (loads the caches), writes ``/tmp/perf-<pid>.map`` (the address and size of every
function in the object code of numba's libraries, read by ``nm -S`` from each library's object
code as it is loaded, so ``perf report`` names the compiled functions), attaches ``perf
record`` (5 kHz) to this process for RUNS more runs (default 20; the runs' set-up in Python is
in the samples too) and prints the TOP (default 40) symbols by share of the samples, numba's
mangled names shortened to module.function. Needs ``perf``, ``nm`` (binutils) and a kernel
that lets this user sample its own processes (perf_event_paranoid <= 2). An inlined function
has no samples of its own: its caller has them. Before stop 36 the sizes were the gaps to the
next symbol, which gave code without a symbol of its own to the function before it:
``map_shape.deviation``, which returns at once where the map-shape error is off, had 6-10 % of
the samples of the staircase's step, 0.3 % with the true sizes.
"""

import collections
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

from numba.core import codegen
from numba.core.registry import cpu_target

# the object code of every numba library loaded or compiled from here on (before turbotrack is
# imported: it loads its compiled functions as it is imported)
OBJECTS = []
_set_object = codegen.CPUCodeLibrary._set_compiled_object


def _keep_object(self, value):
    OBJECTS.append(value)
    return _set_object(self, value)


codegen.CPUCodeLibrary._set_compiled_object = _keep_object

from turbotrack import EngineModel  # noqa: E402
from turbotrack.simulation import run_scenario  # noqa: E402


def _symbols(obj: bytes, tmp: str) -> list:
    """(name, size) of the defined functions of one library's object code (``nm -S``)."""
    path = os.path.join(tmp, "lib.o")
    with open(path, "wb") as fh:
        fh.write(obj)
    out = subprocess.run(["nm", "-S", "--defined-only", path], capture_output=True, text=True)
    syms = []
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTwW" and int(parts[1], 16) > 0:
            syms.append((parts[3], int(parts[1], 16)))
    return syms


def write_perf_map() -> str:
    """/tmp/perf-<pid>.map of every function of numba's libraries: its address in the JIT
    engine and its size in its object code."""
    eng = cpu_target.target_context.codegen()._engine
    syms = {}
    with tempfile.TemporaryDirectory() as tmp:
        for obj in OBJECTS:
            for name, size in _symbols(obj, tmp):
                try:
                    a = eng.get_function_address(name)
                except Exception:
                    a = 0
                if a:
                    syms[a] = (size, name)
    path = f"/tmp/perf-{os.getpid()}.map"
    with open(path, "w") as fh:
        for a, (size, name) in sorted(syms.items()):
            fh.write(f"{a:x} {size:x} {name}\n")
    return path


def short(sym: str) -> str:
    """A numba symbol (_ZN<len>name...) as module.function without the package."""
    if not sym.startswith("_ZN"):
        return sym
    s, parts = sym[3:], []
    while s and s[0].isdigit():
        n = re.match(r"\d+", s).group(0)
        s = s[len(n) :]
        parts.append(s[: int(n)])
        s = s[int(n) :]
    return ".".join(parts[1:]) or sym


def report(data: str, top: int) -> None:
    out = subprocess.run(
        ["perf", "report", "-i", data, "--no-children", "--sort", "sym", "--stdio"],
        capture_output=True,
        text=True,
    ).stdout
    share = collections.Counter()
    for line in out.splitlines():
        m = re.match(r"\s+([\d.]+)%\s+\[.\]\s+(.*)", line)
        if m:
            share[short(m.group(2).strip())] += float(m.group(1))
    for name, pct in share.most_common(top):
        print(f"{pct:6.2f} %  {name[:100]}")


def main():
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    top = int(sys.argv[2]) if len(sys.argv) > 2 else 40
    e = EngineModel()
    run_scenario("P1", e, loop="compiled")
    write_perf_map()
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        rec = subprocess.Popen(
            ["perf", "record", "-F", "5000", "-p", str(os.getpid()), "-o", data],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(1.0)
        t = time.process_time()
        for _ in range(runs):
            run_scenario("P1", e, loop="compiled")
        cpu = time.process_time() - t
        rec.send_signal(signal.SIGINT)
        rec.wait()
        print(f"{runs} runs of P1, {cpu:.2f} s CPU")
        report(data, top)


if __name__ == "__main__":
    main()
