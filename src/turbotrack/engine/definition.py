"""Engine definition files (TOML): loading, validation, and the packaged reference engine.

An engine definition holds the design-point cycle of a two-spool mixed-flow afterburning turbofan
(see ``engine/data/reference.toml`` for the schema, one table a component). Every field is checked on
load; a malformed or incomplete file raises :class:`~turbotrack.errors.EngineDefinitionError`
naming the file, the field and what is wrong.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

from ..errors import EngineDefinitionError

# field: (table, key, kind, low, high)   kind 'f' float, 's' str;  bounds inclusive
_SCHEMA = {
    "name": ("engine", "name", "s", None, None),
    "alt_m": ("design", "alt_m", "f", 0.0, 20000.0),
    "mach": ("design", "mach", "f", 0.0, 2.5),
    "dT_K": ("design", "dT_K", "f", -60.0, 60.0),
    "W2": ("design", "W2_kg_s", "f", 1.0, 1000.0),
    "BPR": ("design", "BPR", "f", 0.05, 10.0),
    "T4": ("design", "T4_K", "f", 900.0, 2200.0),
    "N1": ("design", "N1_rpm", "f", 100.0, 100000.0),
    "N2": ("design", "N2_rpm", "f", 100.0, 100000.0),
    "fan_map": ("fan", "map", "s", None, None),
    "fan_pr": ("fan", "pr", "f", 1.05, 10.0),
    "fan_eff": ("fan", "eff", "f", 0.5, 0.99),
    "hpc_map": ("hpc", "map", "s", None, None),
    "hpc_pr": ("hpc", "pr", "f", 1.05, 30.0),
    "hpc_eff": ("hpc", "eff", "f", 0.5, 0.99),
    "burner_eff": ("burner", "eff", "f", 0.5, 1.0),
    "burner_dp": ("burner", "dp", "f", 0.0, 0.3),
    "LHV": ("burner", "LHV_J_kg", "f", 1.0e7, 1.5e8),
    "hpt_map": ("hpt", "map", "s", None, None),
    "hpt_eff": ("hpt", "eff", "f", 0.5, 0.99),
    "lpt_map": ("lpt", "map", "s", None, None),
    "lpt_eff": ("lpt", "eff", "f", 0.5, 0.99),
    "mech_lp": ("shafts", "mech_eff_lp", "f", 0.8, 1.0),
    "mech_hp": ("shafts", "mech_eff_hp", "f", 0.8, 1.0),
    "J_lp": ("shafts", "J_lp_kg_m2", "f", 1e-3, 1e3),
    "J_hp": ("shafts", "J_hp_kg_m2", "f", 1e-3, 1e3),
    "bypass_dp": ("ducts", "bypass_dp", "f", 0.0, 0.3),
    "core_dp": ("ducts", "core_dp", "f", 0.0, 0.3),
    "mixer_core_mach": ("mixer", "core_mach", "f", 0.05, 0.9),
    "ab_dp": ("afterburner", "dp_dry", "f", 0.0, 0.3),
    "ab_eff": ("afterburner", "eff", "f", 0.5, 1.0),
    "ab_T_max": ("afterburner", "T_max_K", "f", 1000.0, 2400.0),
    "nozzle_cv": ("nozzle", "cv", "f", 0.8, 1.0),
}


@dataclass(frozen=True)
class EngineDefinition:
    """Design data of one engine (units as in the TOML keys). Build with :func:`load_engine`."""

    name: str
    alt_m: float
    mach: float
    dT_K: float
    W2: float
    BPR: float
    T4: float
    N1: float
    N2: float
    fan_map: str
    fan_pr: float
    fan_eff: float
    hpc_map: str
    hpc_pr: float
    hpc_eff: float
    burner_eff: float
    burner_dp: float
    LHV: float
    hpt_map: str
    hpt_eff: float
    lpt_map: str
    lpt_eff: float
    mech_lp: float
    mech_hp: float
    J_lp: float
    J_hp: float
    bypass_dp: float
    core_dp: float
    mixer_core_mach: float
    ab_dp: float
    ab_eff: float
    ab_T_max: float
    nozzle_cv: float
    source: str = "<reference>"
    sha256: str = ""

    def replace(self, **changes) -> "EngineDefinition":
        """A copy with some fields changed (validated like a file)."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data.update(changes)
        for key, value in changes.items():
            if key in _SCHEMA:
                _check(key, value, self.source)
        return EngineDefinition(**data)


def _check(field: str, value, source: str):
    table, key, kind, lo, hi = _SCHEMA[field]
    where = f"{source}: [{table}] {key}"
    if kind == "s":
        if not isinstance(value, str) or not value:
            raise EngineDefinitionError(f"{where} must be a non-empty string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise EngineDefinitionError(f"{where} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or not (lo <= value <= hi):
        raise EngineDefinitionError(f"{where} = {value!r} is outside the allowed range [{lo}, {hi}]")
    return value


def parse_engine(text: str, source: str = "<string>") -> EngineDefinition:
    """Parse and validate the TOML text of an engine definition."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise EngineDefinitionError(f"{source}: not valid TOML: {exc}") from None
    known_tables = {t for t, *_ in _SCHEMA.values()}
    for table, body in doc.items():
        if table not in known_tables:
            raise EngineDefinitionError(
                f"{source}: unknown table [{table}] (allowed: {', '.join(sorted(known_tables))})")
        if not isinstance(body, dict):
            raise EngineDefinitionError(f"{source}: [{table}] must be a table")
        allowed = {k for t, k, *_ in _SCHEMA.values() if t == table}
        for key in body:
            if key not in allowed:
                raise EngineDefinitionError(
                    f"{source}: unknown field [{table}] {key} (allowed: {', '.join(sorted(allowed))})")
    values = {}
    for field, (table, key, *_rest) in _SCHEMA.items():
        if table not in doc or key not in doc[table]:
            raise EngineDefinitionError(f"{source}: missing field [{table}] {key}")
        values[field] = _check(field, doc[table][key], source)
    return EngineDefinition(**values, source=source,
                            sha256=hashlib.sha256(text.encode()).hexdigest())


def reference_engine_text() -> str:
    """The TOML text of the packaged reference engine."""
    return resources.files("turbotrack.engine").joinpath("data/reference.toml").read_text()


def load_engine(path: str | Path | None = None) -> EngineDefinition:
    """Load an engine definition file; ``None`` gives the packaged reference engine."""
    if path is None:
        return parse_engine(reference_engine_text(), "reference.toml")
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise EngineDefinitionError(f"{p}: cannot read engine file: {exc.strerror}") from None
    return parse_engine(text, str(p))
