"""Where a cold numba compile spends its time: run in a fresh interpreter with an empty
``NUMBA_CACHE_DIR``, it imports turbotrack, sizes the engine and trims a point, then runs one
second of scenario P1 in the compiled loop (what ``turbotrack.bench.bench_compile(loop=True)``
times), and prints the wall time of each phase, the compiler's passes (exclusive seconds, from
numba's ``numba:run_pass`` events), the functions (exclusive seconds, number of compiled
signatures) and LLVM's share per library: function passes, module passes over the library with
its callees' libraries linked in, machine code (the callees' code is optimized and compiled again
in every caller's library: the comment above ``tstep._inl``).

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_profile.py [JSON_OUT]
"""

import collections
import json
import resource
import sys
import time

from numba.core import codegen, event

T0 = time.perf_counter()
_stack = []
excl = collections.defaultdict(float)
passes = collections.defaultdict(float)
sigs = collections.defaultdict(list)
lib = collections.defaultdict(lambda: [0.0, 0.0, 0.0, 0, 0])  # fopt, modopt, mc, linked, fns


class _Passes(event.Listener):
    def on_start(self, ev):
        d = ev.data
        key = f"{d['module']}.{d['qualname']}"
        _stack.append([key, d["args"], d["name"].split(" [")[0], time.perf_counter(), 0.0])

    def on_end(self, ev):
        key, args, name, start, child = _stack.pop()
        dt = time.perf_counter() - start
        excl[key] += dt - child
        passes[name] += dt - child
        if name == "native_lowering":
            sigs[key].append(args)
        if _stack:
            _stack[-1][4] += dt


def _timed(cls, attr, slot, before=None):
    orig = getattr(cls, attr)

    def wrapper(self, *a):
        r = lib[self.name]
        if before:
            before(self, r)
        t = time.perf_counter()
        out = orig(self, *a)
        r[slot] += time.perf_counter() - t
        return out

    setattr(cls, attr, wrapper)


def _linked(self, r):
    r[3] = len(self._linking_libraries)
    r[4] = sum(1 for f in self._final_module.functions if not f.is_declaration)


def main():
    event.register("numba:run_pass", _Passes())
    _timed(codegen.CPUCodeLibrary, "_optimize_functions", 0)
    _timed(codegen.CPUCodeLibrary, "_optimize_final_module", 1, _linked)
    _timed(codegen.JITCodeLibrary, "_finalize_specific", 2)
    phase = {}
    import turbotrack  # noqa: F401

    phase["import"] = time.perf_counter() - T0
    t = time.perf_counter()
    from turbotrack import EngineModel

    EngineModel().trim(5000.0, 0.8, n1=0.9)
    phase["engine"] = time.perf_counter() - t
    t = time.perf_counter()
    from turbotrack.simulation import load_scenario, run_scenario

    run_scenario(load_scenario("P1").with_changes(duration_s=1.0), loop="compiled")
    phase["loop"] = time.perf_counter() - t
    phase["total"] = time.perf_counter() - T0
    ru = resource.getrusage(resource.RUSAGE_SELF)
    phase["cpu"] = ru.ru_utime + ru.ru_stime
    print(" ".join(f"{k} {v:.1f} s" for k, v in phase.items()))
    print(
        "passes:",
        ", ".join(f"{k} {v:.1f}" for k, v in sorted(passes.items(), key=lambda kv: -kv[1])[:6]),
    )
    tot = [sum(r[i] for r in lib.values()) for i in range(3)]
    nfn = sum(r[4] for r in lib.values())
    print(
        f"LLVM: function passes {tot[0]:.1f} s, module passes {tot[1]:.1f} s, machine code "
        f"{tot[2]:.1f} s over {len(lib)} libraries holding {nfn} function bodies"
    )
    print("functions (exclusive s, signatures):")
    for k, v in sorted(excl.items(), key=lambda kv: -kv[1])[:25]:
        print(f"  {v:6.2f} {len(sigs.get(k, [])):2d} {k}")
    print("libraries (module passes + machine code s, linked libraries, function bodies):")
    for k, r in sorted(lib.items(), key=lambda kv: -(kv[1][1] + kv[1][2]))[:15]:
        print(f"  {r[1] + r[2]:6.2f} {r[3]:3d} {r[4]:4d} {k}")
    if len(sys.argv) > 1:
        with open(sys.argv[1], "w") as f:
            json.dump({"phase": phase, "excl": excl, "passes": passes, "sigs": sigs, "lib": lib}, f)


if __name__ == "__main__":
    main()
