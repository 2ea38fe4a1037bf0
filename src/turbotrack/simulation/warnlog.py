"""Warnings collected per run, not hidden: a run (a scenario, a study's experiment) records the
warnings raised inside it (off-map readings, for instance) and keeps them with its results and
its report. No global warning filter is set anywhere in the library.
"""

from __future__ import annotations

import warnings

MAX_DISTINCT = 20  # distinct messages kept per run; the rest are counted


class WarningLog:
    """A context manager that records every warning raised in its block (the filters are
    restored on exit). :attr:`entries` lists the distinct messages with their category and count,
    in first-seen order; :attr:`dropped` counts the warnings beyond :data:`MAX_DISTINCT` distinct
    ones."""

    def __init__(self):
        self.entries: list[dict] = []
        self.dropped = 0
        self._cm = None
        self._caught = None

    def __enter__(self):
        self._cm = warnings.catch_warnings(record=True)
        self._caught = self._cm.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc):
        caught = self._caught
        self._cm.__exit__(*exc)
        self.add(caught)
        return False

    def add(self, caught) -> None:
        index = {(e["category"], e["message"]): e for e in self.entries}
        for w in caught:
            key = (w.category.__name__, str(w.message))
            if key in index:
                index[key]["count"] += 1
            elif len(self.entries) < MAX_DISTINCT:
                e = {"category": key[0], "message": key[1], "count": 1}
                self.entries.append(e)
                index[key] = e
            else:
                self.dropped += 1

    def to_list(self) -> list:
        out = [dict(e) for e in self.entries]
        if self.dropped:
            out.append(
                {
                    "category": "(more)",
                    "message": f"{self.dropped} more warnings of other messages not kept",
                    "count": self.dropped,
                }
            )
        return out


__all__ = ["WarningLog", "MAX_DISTINCT"]
