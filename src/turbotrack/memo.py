"""Per-process caches of a run's set-up products, keyed by what they are computed from.

A fleet study runs thousands of short runs of one onboard model in each worker; every run used to
redesign the same things from the same inputs: the controller's Wf/P3 schedule from eight trims
of the onboard model, the filters' stationary noise variances (one design, a few noise levels),
the packaged fleet prior parsed from its TOML, the fleet prior's design where runs start at the
same point. Measured on B7's runs in one process: about 4 of 77 ms of CPU a run. These caches
hand back the first result for equal inputs:

- an engine is keyed by identity, with its ``data`` (the maps, scales and parameters
  :meth:`~turbotrack.engine.model.EngineModel.set_map_shape` and ``set_soak_factors`` replace,
  never edit in place) and both are kept alive by the entry, so that an id is never reused for
  another object while its entry exists and an engine whose data changed misses;
- an operating point by its content (flight condition, health, unknowns; its outputs follow from
  them on a given engine), so the equal start points of two runs share one entry;
- arrays by their bytes, shape and dtype.

Every cache is bounded (the oldest entry goes first) and the values are the objects the first
call made: callers treat them as read-only, as they already did where two filters of a run
shared one design.
"""

from __future__ import annotations

import numpy as np


class Memo:
    """A bounded map of key -> value whose entries also hold the objects ``alive`` whose
    identities are part of the key (checked on a hit)."""

    def __init__(self, size: int = 32):
        self.size = int(size)
        self._d: dict = {}

    def get(self, key, alive=()):
        """The value stored under ``key`` with the same ``alive`` objects, else None."""
        hit = self._d.get((key, tuple(id(a) for a in alive)))
        if hit is None or len(hit[0]) != len(alive):
            return None
        if not all(a is b for a, b in zip(hit[0], alive)):
            return None
        return hit[1]

    def put(self, key, alive, value):
        """Store ``value`` under ``key`` and ``alive``; returns it."""
        k = (key, tuple(id(a) for a in alive))
        if k not in self._d and len(self._d) >= self.size:
            self._d.pop(next(iter(self._d)))
        self._d[k] = (tuple(alive), value)
        return value

    def clear(self) -> None:
        self._d.clear()

    def __len__(self) -> int:
        return len(self._d)


def engine_alive(engine) -> tuple:
    """The objects whose identity keys an engine: the model and its data."""
    return (engine, getattr(engine, "data", None))


def array_key(*arrays) -> tuple:
    """A hashable key of the arrays' contents (None, scalars and strings as they are)."""
    key = []
    for a in arrays:
        if a is None or isinstance(a, (str, bool, int, float)):
            key.append(a)
            continue
        v = np.ascontiguousarray(a)
        key.append((v.dtype.str, v.shape, v.tobytes()))
    return tuple(key)


def point_key(p) -> tuple:
    """A hashable key of an operating point's content (what a design at it depends on)."""
    return (
        float(p.alt_m),
        float(p.mach),
        float(p.dT_K),
        tuple(sorted((str(k), float(v)) for k, v in p.health.items())),
    ) + array_key(p.x, p.fc)


__all__ = ["Memo", "array_key", "engine_alive", "point_key"]
