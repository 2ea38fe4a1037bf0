"""An interrupt that arrives inside a finalizer is not lost (the SIGINT tests of
test_reliability failed now and then while numba compiled: llvmlite's finalizers run all the
time then, and Python drops an exception raised in one)."""

import gc
import os
import signal
import time

import pytest

from turbotrack.batch.cluster import interrupt_on_sigterm


class _SignalsInFinalizer:
    def __init__(self, sig):
        self.sig = sig

    def __del__(self):
        os.kill(os.getpid(), self.sig)
        time.sleep(0.01)  # the handler runs here, inside the finalizer


def _interrupted_after_finalizer(sig) -> bool:
    try:
        obj = _SignalsInFinalizer(sig)
        del obj
        gc.collect()
        t0 = time.time()
        while time.time() - t0 < 2.0:  # the signal sent again, outside the finalizer
            time.sleep(0.01)
    except KeyboardInterrupt:
        return True
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_a_finalizer_still_interrupts(sig):
    with interrupt_on_sigterm():
        assert _interrupted_after_finalizer(sig)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_python_alone_drops_it():
    """What the handler mends: Python's own SIGINT handler raises in the finalizer, where the
    exception is printed and dropped."""
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert not _interrupted_after_finalizer(signal.SIGINT)
