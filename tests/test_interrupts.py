"""An interrupt that arrives inside a finalizer or a weakref callback is not lost (the SIGINT
tests of test_reliability failed now and then while numba compiled: llvmlite's finalizers run
all the time then, and Python drops an exception raised in one)."""

import gc
import os
import signal
import sys
import time
import weakref

import pytest

from turbotrack.batch.cluster import interrupt_on_sigterm


class _SignalsInFinalizer:
    def __init__(self, sig):
        self.sig = sig

    def __del__(self):
        os.kill(os.getpid(), self.sig)
        time.sleep(0.01)  # the handler runs here, inside the finalizer


class _Plain:
    pass


def _signal_in_weakref_callback(sig):
    def callback(_ref):
        os.kill(os.getpid(), sig)
        time.sleep(0.01)  # the handler runs here, inside the callback

    obj = _Plain()
    ref = weakref.ref(obj, callback)
    del obj  # the callback runs
    return ref


def _interrupted_after_finalizer(sig, where="finalizer") -> bool:
    try:
        if where == "finalizer":
            obj = _SignalsInFinalizer(sig)
            del obj
        else:
            _signal_in_weakref_callback(sig)
        gc.collect()
        t0 = time.time()
        while time.time() - t0 < 2.0:  # the signal sent again, outside the finalizer
            time.sleep(0.01)
    except KeyboardInterrupt:
        return True
    return False


@pytest.mark.parametrize("where", ["finalizer", "weakref callback"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_a_finalizer_still_interrupts(sig, where):
    hook = sys.unraisablehook
    with interrupt_on_sigterm():
        assert _interrupted_after_finalizer(sig, where)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert sys.unraisablehook is hook


def test_python_alone_drops_it(monkeypatch):
    """What the handler mends: Python's own SIGINT handler raises in the finalizer, where the
    exception is handed to sys.unraisablehook and dropped (recorded here instead of printed)."""
    dropped = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: dropped.append(u.exc_type))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert not _interrupted_after_finalizer(signal.SIGINT)
    assert dropped == [KeyboardInterrupt]
