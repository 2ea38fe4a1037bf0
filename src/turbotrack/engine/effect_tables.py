"""Parsing of the effects of a definition file: which are configured, their own tables.

See :mod:`turbotrack.engine.effects` for what each effect is. Errors name the file, the table and
the field, with the allowed range.
"""

from __future__ import annotations

import math

from .effects import (
    ACTUATOR_FIELDS,
    EFFECTS,
    MAP_SHAPE_FIELDS,
    SCATTER_FIELDS,
    SENSOR_BIAS_FIELDS,
    SENSOR_CLASSES,
    SENSOR_FIELDS,
)
from ..errors import EngineDefinitionError


def _err(src, msg):
    raise EngineDefinitionError(f"{src}: {msg}")


def _table(doc, src, key):
    t = doc.get(key, {})
    if not isinstance(t, dict):
        _err(src, f"[{key}] must be a table")
    return t


def _number(src, where, v, lo, hi, integer=False):
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or not math.isfinite(v) or not lo <= v <= hi:
        kind = "an integer" if integer else "a number"
        _err(src, f"{where} = {v!r} must be {kind} in the allowed range [{lo}, {hi}]")
    return v if integer else float(v)


def _fields(src, where, t, spec):
    out = {}
    for k, v in t.items():
        if k not in spec:
            _err(src, f"unknown field {where} {k} (allowed: {', '.join(sorted(spec))})")
        lo, hi, _, _ = spec[k]
        if lo is None:  # a name
            if not isinstance(v, str) or not v:
                _err(src, f"{where} {k} must be a non-empty string, got {v!r}")
            out[k] = v
        else:
            out[k] = _number(src, f"{where} {k}", v, lo, hi, integer=isinstance(lo, int))
    return out


def parse_switches(doc, src) -> dict:
    """``[effects]``: name -> bool."""
    t = _table(doc, src, "effects")
    for k, v in t.items():
        if k not in EFFECTS:
            _err(src, f"unknown effect [effects] {k} (effects: {', '.join(EFFECTS)})")
        if not isinstance(v, bool):
            _err(src, f"[effects] {k} must be true or false, got {v!r}")
    return dict(t)


def _inlet_effects(e, src) -> set:
    """The inlet's recovery table (``inlet_table``), checked."""
    p = e.p
    table = p.get("recovery_table")
    if p.get("recovery") == "table":
        if table is None:
            _err(
                src,
                f'element {e.name!r} (inlet): recovery = "table" needs '
                "recovery_table = [[Ma, recovery], ...]",
            )
        if len(table) > 8:
            _err(
                src,
                f"element {e.name!r} (inlet): recovery_table has {len(table)} rows (at most 8)",
            )
        return {"inlet_table"}
    if table is not None:
        _err(
            src,
            f"element {e.name!r} (inlet): recovery_table is given but recovery is not "
            '"table" (the table would be ignored)',
        )
    return set()


def _turbine_cooling(e, elements, by_name, src) -> set:
    """A turbine's cooling air (``cooling``): the cross reference checked, the compressor's
    ``cool_drawn`` and the turbine's ``flag`` (1 + the compressor's index) recorded."""
    p = e.p
    frm, frac = p.get("cooling_from"), p.get("cooling_frac", 0.0)
    if (frm is None) != (frac == 0.0):
        _err(
            src,
            f"element {e.name!r} (turbine): cooling needs both cooling_from (a "
            "compressor) and cooling_frac > 0",
        )
    if frm is None:
        return set()
    if frm not in by_name or by_name[frm][1].kind.type != "compressor":
        comps = [x.name for x in elements if x.kind.type == "compressor"]
        _err(
            src,
            f"element {e.name!r} (turbine): cooling_from = {frm!r} is not a compressor "
            f"(compressors: {', '.join(comps)})",
        )
    i_src, c = by_name[frm]
    if i_src > elements.index(e):
        _err(src, f"element {e.name!r} (turbine): cooling_from = {frm!r} is downstream of it")
    c.cool_drawn += frac
    e.flag = 1 + i_src
    return {"cooling"}


def _element_effects(e, elements, by_name, src) -> set:
    """The effects one element configures."""
    p = e.p
    configured = {"reynolds"} if p.get("reynolds") else set()
    if e.kind.type == "inlet":
        configured |= _inlet_effects(e, src)
    if (p.get("soak_mass_kg") is None) != (p.get("soak_tau_s") is None):
        _err(src, f"element {e.name!r}: heat soak needs both soak_mass_kg and soak_tau_s")
    if p.get("bleed_frac", 0.0) > 0.0 or p.get("bleed_kg_s", 0.0) > 0.0:
        configured.add("bleed")
    if p.get("soak_mass_kg") is not None or p.get("soak_tau_s") is not None:
        configured.add("heat_soak")
    if e.kind.type == "turbine":
        configured |= _turbine_cooling(e, elements, by_name, src)
    return configured


def _sensor_dynamics(sd, src) -> dict:
    sens = {}
    for name, t in sd.items():
        if not isinstance(t, dict):
            _err(src, f"[sensor_dynamics.{name}] must be a table (tau_s, flow, exponent)")
        f = _fields(src, f"[sensor_dynamics.{name}]", t, SENSOR_FIELDS)
        if "tau_s" not in f:
            _err(src, f"[sensor_dynamics.{name}]: tau_s is missing")
        if ("flow" in f) != ("exponent" in f):
            _err(src, f"[sensor_dynamics.{name}]: give flow and exponent together")
        sens[name] = f
    return sens


def _seeded(doc, src, key, spec, defaults, configured, tables):
    """A table with a seed (the engine's serial) and amplitudes: [scatter], [map_shape],
    [sensor_bias]."""
    t = _table(doc, src, key)
    if not t:
        return
    f = _fields(src, f"[{key}]", t, spec)
    if "seed" not in f:
        _err(src, f"[{key}]: seed (the engine's serial) is missing")
    tables[key] = defaults | f
    configured.add(key)


def _own_tables(doc, src) -> tuple:
    """(effects configured by their own tables, the tables): [actuators], [sensor_dynamics],
    [scatter], [map_shape], [sensor_bias]."""
    configured, tables = set(), {}
    act = _table(doc, src, "actuators")
    if act:
        tables["actuators"] = _fields(src, "[actuators]", act, ACTUATOR_FIELDS)
        configured.add("actuators")
    sd = _table(doc, src, "sensor_dynamics")
    if sd:
        tables["sensor_dynamics"] = _sensor_dynamics(sd, src)
        configured.add("sensor_dynamics")
    amp = {"eff_std": 0.0, "flow_std": 0.0}
    _seeded(doc, src, "scatter", SCATTER_FIELDS, amp | {"soak_tau_std": 0.0}, configured, tables)
    if tables.get("scatter", {}).get("soak_tau_std", 0.0) > 0.0:
        configured.add("soak_scatter")  # the serial's thermal scatter (effects.soak_tau_factors)
    _seeded(doc, src, "map_shape", MAP_SHAPE_FIELDS, amp, configured, tables)
    bias = dict.fromkeys(SENSOR_CLASSES, 0.0)
    _seeded(doc, src, "sensor_bias", SENSOR_BIAS_FIELDS, bias, configured, tables)
    return configured, tables


def parse_effect_tables(doc, src, elements, shafts):
    """(configured effects, tables) of a definition; validates the cross references (a turbine's
    ``cooling_from``) and records the cooling air each compressor supplies."""
    configured = set()
    by_name = {e.name: (i, e) for i, e in enumerate(elements)}
    for e in elements:
        configured |= _element_effects(e, elements, by_name, src)
    if any(sh.offtake_W > 0.0 for sh in shafts):
        configured.add("offtake")
    if configured & {"bleed", "offtake"}:  # their runtime demands ([inputs] profiles)
        configured.add("demands")
    own, tables = _own_tables(doc, src)
    if "soak_scatter" in own and "heat_soak" not in configured:
        _err(
            src,
            "[scatter] soak_tau_std: no element has heat soak (soak_mass_kg and soak_tau_s) for "
            "the thermal scatter to act on",
        )
    return configured | own, tables
