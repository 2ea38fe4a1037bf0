"""A tiny text progress bar on stderr (no dependency), shown only on runs longer than a few
seconds: it stays silent for the first ``delay_s`` of wall time."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``update(done)`` with ``done`` in [0, total]; ``close()`` ends the line if one was drawn."""

    def __init__(self, total: int, label: str = "", enabled: bool = True, delay_s: float = 2.0,
                 stream=None, width: int = 30):
        self.total = max(int(total), 1)
        self.label = label
        self.enabled = enabled
        self.delay_s = delay_s
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self._t0 = time.perf_counter()
        self._last = 0.0
        self.drawn = False

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        el = now - self._t0
        if el < self.delay_s or (now - self._last < 0.2 and done < self.total):
            return
        self._last = now
        f = min(max(done / self.total, 0.0), 1.0)
        n = int(round(f * self.width))
        eta = el * (1.0 - f) / f if f > 0 else float("nan")
        self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (self.width - n)}] {100 * f:5.1f} % "
                          f"{el:6.1f} s elapsed, {eta:5.1f} s left")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.update(self.total)
            self.stream.write("\n")
            self.stream.flush()
