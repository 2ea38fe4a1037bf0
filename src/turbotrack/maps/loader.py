"""Loading, validation and design-point scaling of component maps.

A map file is JSON with the schema of the packaged files in ``turbotrack/maps/data``::

    {"name": str, "kind": "compressor" | "turbine", "source": str, "license": str,
     "map_design_point": {...},
     "axes":   {AXIS: {"unit": str, "values": [float, ...]}, ...},
     "tables": {TABLE: {"unit": str, "shape": [AXIS_X, AXIS_Y], "values": [[float, ...], ...]}},
     "RlineStall": float}                                 # compressors only, default 1.0

compressor: axes ``NcMap`` (x), ``RlineMap`` (y); tables ``WcMap``, ``PRmap``, ``effMap``;
design point ``NcMap``, ``RlineMap`` (optionally ``PRmap`` or ``PR``: informational only).
turbine: axes ``NpMap`` (x, percent), ``PRmap`` (y); tables ``WpMap``, ``effMap``; design point
``NpMap``, ``PRmap``. Tables are indexed ``[x_index][y_index]``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

from turbotrack.errors import EngineDefinitionError
from turbotrack.safe_io import loads_json, read_text

from .interp import (
    OFFMAP_X_HIGH,
    OFFMAP_X_LOW,
    OFFMAP_Y_HIGH,
    OFFMAP_Y_LOW,
    compressor_read,
    turbine_read,
)

MAX_MAP_BYTES = 16_000_000  # a map file larger than this is refused before it is read

__all__ = [
    "PACKAGED_MAPS",
    "CompressorMap",
    "TurbineMap",
    "CompressorPoint",
    "TurbinePoint",
    "CompressorScalars",
    "TurbineScalars",
    "load_map",
    "compressor_scalars",
    "turbine_scalars",
    "describe_offmap",
]

#: Names of the maps shipped in ``turbotrack/maps/data`` (file ``<name>.json``).
PACKAGED_MAPS = (
    "axi5",
    "hpcmap",
    "ncp01",
    "hpt1269",
    "lpt2269",
    "fanmap",
    "lpcmap",
    "hptmap",
    "lptmap",
)


def _frozen_array(a) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
    arr.setflags(write=False)
    return arr


class CompressorPoint(NamedTuple):
    """Unscaled compressor map values at a map point, plus the off-map code."""

    wc: float
    pr: float
    eff: float
    code: int


class TurbinePoint(NamedTuple):
    """Unscaled turbine map values at a map point, plus the off-map code."""

    wp: float
    eff: float
    code: int


@dataclass(frozen=True, eq=False)
class CompressorMap:
    """A compressor map on R-lines (one alpha slice). Arrays are read-only, C-contiguous float64.

    ``wc``, ``pr``, ``eff`` have shape ``(len(nc_axis), len(rline_axis))``. ``nc_map_design`` and
    ``rline_design`` are the map point used for scaling; ``rline_stall`` is the surge line.
    ``pr_map_design_stated`` is the design pressure ratio written in the file, if any (not used:
    scaling reads the table at the design point).
    """

    name: str
    source: str
    license: str
    nc_axis: np.ndarray
    rline_axis: np.ndarray
    wc: np.ndarray
    pr: np.ndarray
    eff: np.ndarray
    nc_map_design: float
    rline_design: float
    rline_stall: float = 1.0
    role: str = ""
    pr_map_design_stated: float | None = None
    path: str = ""

    kind = "compressor"
    x_label = "corrected speed"
    y_label = "R-line"

    def arrays(self):
        """Numba-friendly tuple ``(nc_axis, rline_axis, wc, pr, eff)`` for the ``interp`` kernels."""
        return (self.nc_axis, self.rline_axis, self.wc, self.pr, self.eff)

    def read(self, nc_map: float, rline: float) -> CompressorPoint:
        """Unscaled map values ``(wc, pr, eff, code)`` at ``(nc_map, rline)`` (Python convenience)."""
        wc, pr, eff, code = compressor_read(self.arrays(), float(nc_map), float(rline))
        return CompressorPoint(float(wc), float(pr), float(eff), int(code))

    def design_read(self) -> CompressorPoint:
        """Map values at the map design point ``(nc_map_design, rline_design)``."""
        return self.read(self.nc_map_design, self.rline_design)

    def __repr__(self) -> str:
        return (
            f"CompressorMap(name={self.name!r}, nc={len(self.nc_axis)} "
            f"[{self.nc_axis[0]:g}, {self.nc_axis[-1]:g}], rline={len(self.rline_axis)} "
            f"[{self.rline_axis[0]:g}, {self.rline_axis[-1]:g}])"
        )


@dataclass(frozen=True, eq=False)
class TurbineMap:
    """A turbine map (one alpha slice). Arrays are read-only, C-contiguous float64.

    ``np_axis`` is corrected speed in percent of the map design speed, ``pr_axis`` the total
    pressure ratio (inlet/exit); ``wp``, ``eff`` have shape ``(len(np_axis), len(pr_axis))``.
    """

    name: str
    source: str
    license: str
    np_axis: np.ndarray
    pr_axis: np.ndarray
    wp: np.ndarray
    eff: np.ndarray
    np_map_design: float
    pr_map_design: float
    role: str = ""
    path: str = ""

    kind = "turbine"
    x_label = "corrected speed (percent)"
    y_label = "pressure ratio"

    def arrays(self):
        """Numba-friendly tuple ``(np_axis, pr_axis, wp, eff, eff)`` (5th repeats ``eff`` so the
        tuple has the same shape as a compressor's)."""
        return (self.np_axis, self.pr_axis, self.wp, self.eff, self.eff)

    def read(self, np_map: float, pr_map: float) -> TurbinePoint:
        """Unscaled map values ``(wp, eff, code)`` at ``(np_map [%], pr_map)`` (Python convenience)."""
        wp, eff, code = turbine_read(self.arrays(), float(np_map), float(pr_map))
        return TurbinePoint(float(wp), float(eff), int(code))

    def design_read(self) -> TurbinePoint:
        """Map values at the map design point ``(np_map_design, pr_map_design)``."""
        return self.read(self.np_map_design, self.pr_map_design)

    def __repr__(self) -> str:
        return (
            f"TurbineMap(name={self.name!r}, np={len(self.np_axis)} "
            f"[{self.np_axis[0]:g}, {self.np_axis[-1]:g}], pr={len(self.pr_axis)} "
            f"[{self.pr_axis[0]:g}, {self.pr_axis[-1]:g}])"
        )


# --------------------------------------------------------------------------------------------
# loading and validation
# --------------------------------------------------------------------------------------------

_SPEC = {
    "compressor": {
        "axes": ("NcMap", "RlineMap"),
        "tables": ("WcMap", "PRmap", "effMap"),
        "design": ("NcMap", "RlineMap"),
    },
    "turbine": {
        "axes": ("NpMap", "PRmap"),
        "tables": ("WpMap", "effMap"),
        "design": ("NpMap", "PRmap"),
    },
}


def _fail(src: str, field: str, msg: str):
    raise EngineDefinitionError(f"map file {src}: field '{field}': {msg}")


def _number(src, field, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(src, field, f"expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        _fail(src, field, f"value {v!r} is not finite")
    return f


def _string(src, d, key, default=""):
    v = d.get(key, default)
    if not isinstance(v, str):
        _fail(src, key, f"expected a string, got {type(v).__name__}")
    return v


def _section(src, d, key) -> dict:
    if key not in d:
        _fail(src, key, "missing")
    v = d[key]
    if not isinstance(v, dict):
        _fail(src, key, f"expected an object, got {type(v).__name__}")
    return v


def _float_array(src, field, values, ndim) -> np.ndarray:
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        _fail(
            src,
            field,
            "expected "
            + ("a list of numbers" if ndim == 1 else "a rectangular list of lists of numbers"),
        )
    if arr.ndim != ndim:
        _fail(src, field, f"expected a {ndim}-D array of numbers, got {arr.ndim}-D")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        _fail(src, field, f"non-finite value at index {tuple(int(i) for i in bad)}")
    return arr


def _axis(src, axes, name) -> np.ndarray:
    field = f"axes.{name}"
    if name not in axes:
        _fail(src, field, "missing")
    ax = axes[name]
    if not isinstance(ax, dict) or "values" not in ax:
        _fail(src, field + ".values", "missing")
    arr = _float_array(src, field + ".values", ax["values"], 1)
    if arr.size < 2:
        _fail(src, field + ".values", f"needs at least 2 values, got {arr.size}")
    d = np.diff(arr)
    if np.any(d <= 0.0):
        k = int(np.argmax(d <= 0.0))
        _fail(
            src,
            field + ".values",
            f"not strictly increasing (values[{k}] = {arr[k]:g}, values[{k + 1}] = {arr[k + 1]:g})",
        )
    return arr


def _table(src, tables, name, axis_names, shape) -> np.ndarray:
    field = f"tables.{name}"
    if name not in tables:
        _fail(src, field, "missing")
    tb = tables[name]
    if not isinstance(tb, dict) or "values" not in tb:
        _fail(src, field + ".values", "missing")
    if "shape" in tb and list(tb["shape"]) != list(axis_names):
        _fail(src, field + ".shape", f"expected {list(axis_names)}, got {tb['shape']!r}")
    arr = _float_array(src, field + ".values", tb["values"], 2)
    if arr.shape != shape:
        _fail(
            src,
            field + ".values",
            f"shape {arr.shape} does not match the axes {axis_names[0]} x {axis_names[1]} {shape}",
        )
    return arr


def _design_value(src, dp, key, axis, axis_name):
    field = f"map_design_point.{key}"
    if key not in dp:
        _fail(src, field, "missing")
    v = _number(src, field, dp[key])
    if not axis[0] <= v <= axis[-1]:
        _fail(src, field, f"{v:g} outside the {axis_name} axis range [{axis[0]:g}, {axis[-1]:g}]")
    return v


def _check_tables(src, kind, tabs, xa, ya, xd, yd) -> None:
    """What the interpolation and the design-point scaling divide by: a flow table > 0
    everywhere, an efficiency table in [0, 1] and > 0 (a compressor's PR > 1) on the grid cell
    of the design point."""
    flow = "WcMap" if kind == "compressor" else "WpMap"
    bad = np.argwhere(tabs[flow] <= 0.0)
    if bad.size:
        _fail(
            src,
            f"tables.{flow}.values",
            f"flow {tabs[flow][tuple(bad[0])]:g} at index "
            f"{tuple(int(i) for i in bad[0])} is not positive",
        )
    eff = tabs["effMap"]
    bad = np.argwhere((eff < 0.0) | (eff > 1.0))
    if bad.size:
        _fail(
            src,
            "tables.effMap.values",
            f"efficiency {eff[tuple(bad[0])]:g} at index "
            f"{tuple(int(i) for i in bad[0])} is outside [0, 1]",
        )
    i = min(max(int(np.searchsorted(xa, xd)), 1), xa.size - 1)
    j = min(max(int(np.searchsorted(ya, yd)), 1), ya.size - 1)
    cell = (slice(i - 1, i + 1), slice(j - 1, j + 1))
    if not np.all(eff[cell] > 0.0):
        _fail(src, "tables.effMap.values", "efficiency is zero around the design point")
    if kind == "compressor" and not np.all(tabs["PRmap"][cell] > 1.0):
        _fail(src, "tables.PRmap.values", "pressure ratio is not above 1 around the design point")


def _parse(data, src: str, default_name: str):
    if not isinstance(data, dict):
        _fail(src, "<root>", "expected a JSON object")
    kind = data.get("kind")
    if kind not in _SPEC:
        _fail(src, "kind", f"expected 'compressor' or 'turbine', got {kind!r}")
    spec = _SPEC[kind]
    name = _string(src, data, "name", default_name) or default_name
    source = _string(src, data, "source")
    lic = _string(src, data, "license")
    role = _string(src, data, "suggested_role")
    axes = _section(src, data, "axes")
    tables = _section(src, data, "tables")
    dp = _section(src, data, "map_design_point")
    xn, yn = spec["axes"]
    xa = _axis(src, axes, xn)
    ya = _axis(src, axes, yn)
    shape = (xa.size, ya.size)
    tabs = {t: _table(src, tables, t, (xn, yn), shape) for t in spec["tables"]}
    xd = _design_value(src, dp, spec["design"][0], xa, xn)
    yd = _design_value(src, dp, spec["design"][1], ya, yn)
    _check_tables(src, kind, tabs, xa, ya, xd, yd)
    if kind == "compressor":
        stated = None
        for key in ("PRmap", "PR"):  # hpcmap.json writes "PR", the others "PRmap"
            if key in dp:
                stated = _number(src, f"map_design_point.{key}", dp[key])
                break
        rstall = _number(src, "RlineStall", data.get("RlineStall", 1.0))
        if not ya[0] <= rstall <= ya[-1]:
            _fail(
                src,
                "RlineStall",
                f"{rstall:g} outside the RlineMap axis range [{ya[0]:g}, {ya[-1]:g}]",
            )
        return CompressorMap(
            name=name,
            source=source,
            license=lic,
            nc_axis=_frozen_array(xa),
            rline_axis=_frozen_array(ya),
            wc=_frozen_array(tabs["WcMap"]),
            pr=_frozen_array(tabs["PRmap"]),
            eff=_frozen_array(tabs["effMap"]),
            nc_map_design=xd,
            rline_design=yd,
            rline_stall=rstall,
            role=role,
            pr_map_design_stated=stated,
            path=src,
        )
    return TurbineMap(
        name=name,
        source=source,
        license=lic,
        np_axis=_frozen_array(xa),
        pr_axis=_frozen_array(ya),
        wp=_frozen_array(tabs["WpMap"]),
        eff=_frozen_array(tabs["effMap"]),
        np_map_design=xd,
        pr_map_design=yd,
        role=role,
        path=src,
    )


def _load_text(text: str, src: str, default_name: str):
    try:
        data = loads_json(text)
    except json.JSONDecodeError as exc:
        raise EngineDefinitionError(f"map file {src}: not valid JSON ({exc})") from None
    except ValueError as exc:  # nested too deeply, an integer over 4300 digits
        raise EngineDefinitionError(f"map file {src}: not a map: {exc}") from None
    return _parse(data, src, default_name)


@lru_cache(maxsize=None)
def _load_packaged(name: str):
    res = resources.files("turbotrack.maps").joinpath("data", f"{name}.json")
    return _load_text(res.read_text(encoding="utf-8"), f"<packaged {name}.json>", name)


def load_map(name_or_path: str | os.PathLike) -> CompressorMap | TurbineMap:
    """Load a component map.

    ``name_or_path`` is a packaged map name (one of :data:`PACKAGED_MAPS`, case-insensitive; read
    through ``importlib.resources``) or the path of a JSON file with the same schema. The file is
    validated: ``kind`` is ``compressor`` or ``turbine``; the required axes, tables and design
    point are present; axes have at least two strictly increasing finite values; table shapes match
    the axes; all values are finite; the design point (and compressor ``RlineStall``) lies inside
    the axis ranges. A malformed file raises :class:`~turbotrack.errors.EngineDefinitionError`
    whose message names the file and the field.
    """
    if isinstance(name_or_path, str) and name_or_path.lower() in PACKAGED_MAPS:
        return _load_packaged(name_or_path.lower())
    path = Path(name_or_path)
    try:
        text = read_text(path, limit=MAX_MAP_BYTES)  # a regular file, size checked first
    except FileNotFoundError:
        raise EngineDefinitionError(
            f"map {str(name_or_path)!r}: no such file, and not a packaged map "
            f"(packaged: {', '.join(PACKAGED_MAPS)})"
        ) from None
    except UnicodeDecodeError as exc:
        raise EngineDefinitionError(f"map file {path}: cannot be read ({exc})") from None
    except OSError as exc:
        raise EngineDefinitionError(
            f"map file {path}: cannot be read: {exc.strerror or exc}"
        ) from None
    return _load_text(text, str(path), path.stem)


# --------------------------------------------------------------------------------------------
# design-point scaling
# --------------------------------------------------------------------------------------------


class CompressorScalars(NamedTuple):
    """Compressor map scalars (a NamedTuple of floats: can be passed to numba kernels).

    Directions, with ``Nc`` the cycle corrected speed (in whatever unit the engine uses for
    ``nc_design``) and ``*Map`` the unscaled map values:

    * ``s_nc``: cycle -> map, ``NcMap = s_nc * Nc``
    * ``s_wc``: map -> cycle, ``Wc = s_wc * WcMap``
    * ``s_pr``: map -> cycle, ``PR = s_pr * (PRmap - 1) + 1``
    * ``s_eff``: map -> cycle, ``eff = s_eff * effMap``
    """

    s_nc: float
    s_wc: float
    s_pr: float
    s_eff: float


class TurbineScalars(NamedTuple):
    """Turbine map scalars (a NamedTuple of floats: can be passed to numba kernels).

    Directions, with ``Np``, ``PR`` the cycle corrected speed and pressure ratio:

    * ``s_np``: cycle -> map, ``NpMap = s_np * Np`` (NpMap in percent)
    * ``s_pr``: cycle -> map, ``PRmap = 1 + s_pr * (PR - 1)``
    * ``s_wp``: map -> cycle, ``Wp = s_wp * WpMap``
    * ``s_eff``: map -> cycle, ``eff = s_eff * effMap``
    """

    s_np: float
    s_pr: float
    s_wp: float
    s_eff: float


def _positive(name, v):
    v = float(v)
    if not (math.isfinite(v) and v > 0.0):
        raise EngineDefinitionError(
            f"map scaling: {name} must be a positive finite number, got {v!r}"
        )
    return v


def compressor_scalars(
    cmap: CompressorMap, pr_design: float, eff_design: float, wc_design: float, nc_design: float
) -> CompressorScalars:
    """Scalars that make ``cmap`` hit the cycle design point.

    The map is read at its design point ``(nc_map_design, rline_design)`` giving
    ``wc_map_d, pr_map_d, eff_map_d``; then ``s_nc = nc_map_design / nc_design``,
    ``s_wc = wc_design / wc_map_d``, ``s_pr = (pr_design - 1) / (pr_map_d - 1)``,
    ``s_eff = eff_design / eff_map_d``. Off design apply ``NcMap = s_nc*Nc`` (cycle -> map) and
    ``Wc = s_wc*WcMap``, ``PR = s_pr*(PRmap - 1) + 1``, ``eff = s_eff*effMap`` (map -> cycle).
    """
    if not isinstance(cmap, CompressorMap):
        raise TypeError(f"compressor_scalars needs a CompressorMap, got {type(cmap).__name__}")
    pr_design = float(pr_design)
    if not (math.isfinite(pr_design) and pr_design > 1.0):
        raise EngineDefinitionError(
            f"map scaling ({cmap.name}): pr_design must exceed 1, got {pr_design!r}"
        )
    eff_design = _positive("eff_design", eff_design)
    wc_design = _positive("wc_design", wc_design)
    nc_design = _positive("nc_design", nc_design)
    wc_d, pr_d, eff_d, _ = cmap.design_read()
    if not pr_d > 1.0:
        raise EngineDefinitionError(
            f"map scaling ({cmap.name}): map pressure ratio at the design point is {pr_d!r}"
        )
    return CompressorScalars(
        s_nc=cmap.nc_map_design / nc_design,
        s_wc=wc_design / wc_d,
        s_pr=(pr_design - 1.0) / (pr_d - 1.0),
        s_eff=eff_design / eff_d,
    )


def turbine_scalars(
    tmap: TurbineMap, pr_design: float, eff_design: float, wp_design: float, np_design: float
) -> TurbineScalars:
    """Scalars that make ``tmap`` hit the cycle design point.

    The map is read at its design point ``(np_map_design, pr_map_design)`` giving
    ``wp_map_d, eff_map_d``; then ``s_np = np_map_design / np_design`` (cycle -> map, percent),
    ``s_pr = (pr_map_design - 1) / (pr_design - 1)`` (cycle -> map: ``PRmap = 1 + s_pr*(PR - 1)``),
    ``s_wp = wp_design / wp_map_d`` and ``s_eff = eff_design / eff_map_d`` (map -> cycle:
    ``Wp = s_wp*WpMap``, ``eff = s_eff*effMap``). Note ``s_pr`` goes the opposite way to the
    compressor's.
    """
    if not isinstance(tmap, TurbineMap):
        raise TypeError(f"turbine_scalars needs a TurbineMap, got {type(tmap).__name__}")
    pr_design = float(pr_design)
    if not (math.isfinite(pr_design) and pr_design > 1.0):
        raise EngineDefinitionError(
            f"map scaling ({tmap.name}): pr_design must exceed 1, got {pr_design!r}"
        )
    eff_design = _positive("eff_design", eff_design)
    wp_design = _positive("wp_design", wp_design)
    np_design = _positive("np_design", np_design)
    wp_d, eff_d, _ = tmap.design_read()
    return TurbineScalars(
        s_np=tmap.np_map_design / np_design,
        s_pr=(tmap.pr_map_design - 1.0) / (pr_design - 1.0),
        s_wp=wp_design / wp_d,
        s_eff=eff_design / eff_d,
    )


# --------------------------------------------------------------------------------------------
# diagnostics
# --------------------------------------------------------------------------------------------


def describe_offmap(
    code: int, map: CompressorMap | TurbineMap, x: float, y: float, component: str | None = None
) -> list[str]:
    """Human-readable lines for an off-map ``code`` from a read at map coordinates ``(x, y)``.

    One line per offending axis, e.g. ``"fan map: corrected speed 0.35 below table range
    [0.4, 1.1]"``. The label is ``component`` if given, else the map's suggested role, else its
    name. Code 0 gives an empty list.
    """
    code = int(code)
    label = component or map.role or map.name
    xa, ya = map.arrays()[0], map.arrays()[1]
    out = []
    for bit, axis_label, v, ax, word in (
        (OFFMAP_X_LOW, map.x_label, x, xa, "below"),
        (OFFMAP_X_HIGH, map.x_label, x, xa, "above"),
        (OFFMAP_Y_LOW, map.y_label, y, ya, "below"),
        (OFFMAP_Y_HIGH, map.y_label, y, ya, "above"),
    ):
        if code & bit:
            out.append(
                f"{label} map: {axis_label} {float(v):.4g} {word} table range "
                f"[{float(ax[0]):.4g}, {float(ax[-1]):.4g}]"
            )
    return out
