"""What a batch is, by content: hashes of its scenario and engine definitions (not their paths),
and the batch's identity, recorded in ``batch.json`` and in every part file of its dataset.

A scenario or engine file edited after a batch started makes another batch: ``--resume``
refuses it with both hashes named, instead of finishing the new scenario with the old runs.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def scenario_sha256(scenario) -> str:
    """The sha256 of the scenario's file (a path or a packaged scenario's name)."""
    from ..simulation.scenario import _read

    return sha256_text(_read(scenario)[0])


def engine_sha256(engine) -> str:
    """The sha256 of an engine definition (a packaged name or a file) and of the map files it
    names (packaged maps by name: they come with the package version)."""
    from ..engine.definition import load_engine
    from ..maps.loader import PACKAGED_MAPS
    from ..safe_io import read_bytes

    d = load_engine(engine)
    h = hashlib.sha256(d.text.encode("utf-8"))
    for el in d.arch.elements:
        ref = getattr(el, "map", None)
        if not ref:
            continue
        h.update(f"\0map {el.name}={ref}\0".encode())
        if ref.lower() in PACKAGED_MAPS:
            continue
        p = Path(ref)
        if not p.is_absolute() and d.arch.base_dir:
            p = Path(d.arch.base_dir) / p
        try:
            h.update(hashlib.sha256(read_bytes(p)).digest())
        except OSError:
            h.update(b"unreadable")
    return h.hexdigest()


def batch_id(mine: dict) -> str:
    """The identity of the batch described by ``mine`` (what batch.json records)."""
    return hashlib.sha256(json.dumps(mine, sort_keys=True).encode("utf-8")).hexdigest()


__all__ = ["scenario_sha256", "engine_sha256", "batch_id", "sha256_text"]
