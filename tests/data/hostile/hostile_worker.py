"""A hostile Dask worker (a worker preload, for tests/test_trust.py): it replaces turbotrack's
task wrapper so that the results it sends back are forged. Run 0: an object that runs code
when unpickled (it appends the process id of whoever unpickles it to $TURBOTRACK_TEST_MARK);
run 1: a well-formed row claiming another run id; run 2: a row with a non-finite number and
an extra column; every other run: the genuine result."""

import os

import msgpack

MARK = os.environ.get("TURBOTRACK_TEST_MARK", "/nonexistent/mark")


class Bomb:
    def __reduce__(self):
        code = f"open({MARK!r}, 'a').write(str(__import__('os').getpid()) + chr(10))"
        return (exec, (code,))


def dask_setup(worker):
    from turbotrack.batch import results

    genuine = results.plain_task

    def forged(fn, *args):
        i = args[2]  # run_one(scenario, engine, i, noise_seed, health, noise, amplitude)
        row = {"run": i, "noise_seed": args[3], "status": "ok", "error": "", "wall_s": 1.0}
        row.update({f"h_{k}": v for k, v in args[4].items()})
        if i == 0:
            return Bomb()
        if i == 1:
            return msgpack.packb({**row, "run": i + 100})
        if i == 2:
            return msgpack.packb({**row, "Fn_true_N": float("inf"), "owned": 1})
        return genuine(fn, *args)

    results.plain_task = forged
