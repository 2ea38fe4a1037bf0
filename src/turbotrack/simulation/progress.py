"""Progress of long runs, drawn by tqdm on stderr: only when stderr is a terminal (quiet in logs,
pipes and CI) and only for runs longer than ``delay_s`` of wall time."""

from __future__ import annotations

import sys

from tqdm import tqdm


class ProgressBar:
    """``update(done)`` with ``done`` in [0, total] (absolute, not an increment); ``label`` may be
    changed between updates; ``close()`` ends the bar. ``enabled=False`` never draws."""

    def __init__(
        self, total: int, label: str = "", enabled: bool = True, delay_s: float = 2.0, stream=None
    ):
        self.total = max(int(total), 1)
        self._label = label
        stream = stream if stream is not None else sys.stderr
        # disable=None: tqdm draws only on a terminal
        self._bar = tqdm(
            total=self.total,
            desc=label,
            file=stream,
            delay=delay_s,
            disable=None if enabled else True,
            leave=False,
            dynamic_ncols=True,
            mininterval=0.2,
        )
        self._done = 0

    @property
    def label(self) -> str:
        return self._label

    @label.setter
    def label(self, text: str) -> None:
        self._label = text
        self._bar.set_description_str(text, refresh=False)

    @property
    def drawn(self) -> bool:
        """Whether the bar is drawn (a terminal, and enabled)."""
        return not self._bar.disable

    def update(self, done: int) -> None:
        done = min(max(int(done), 0), self.total)
        if done > self._done:
            self._bar.update(done - self._done)
            self._done = done

    def close(self) -> None:
        self._bar.close()
