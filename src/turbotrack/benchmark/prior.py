"""The benchmark's fleet prior (``data/fleet_prior.toml``): what stays unknown to every onboard
model, as data. :func:`load_prior` reads and checks it; a user's own prior file may replace it."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from ..errors import ScenarioError

HEALTH_KINDS = ("eff", "flow")
SENSOR_KINDS = ("speed", "pressure", "temperature", "fuel_flow")
_RANGES = {
    ("scatter", "eff_std"): (0.0, 0.05),
    ("scatter", "flow_std"): (0.0, 0.05),
    ("scatter", "clip_sigma"): (1.0, 10.0),
    ("wear", "fraction_lo"): (0.0, 1.5),
    ("wear", "fraction_hi"): (0.0, 1.5),
    ("map_shape", "flow_std"): (0.0, 0.05),
    ("map_shape", "eff_std"): (0.0, 0.05),
    ("sensor_bias", "speed"): (0.0, 0.05),
    ("sensor_bias", "pressure"): (0.0, 0.05),
    ("sensor_bias", "temperature"): (0.0, 0.05),
    ("sensor_bias", "fuel_flow"): (0.0, 0.05),
    ("heat_soak", "tau_std"): (0.0, 0.3),
}


def _check(doc: dict, src: str) -> dict:
    for (table, key), (lo, hi) in _RANGES.items():
        v = doc.get(table, {}).get(key)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not lo <= v <= hi:
            raise ScenarioError(f"{src}: [{table}] {key} = {v!r} must be a number in [{lo}, {hi}]")
    w = doc["wear"]
    if w["fraction_lo"] > w["fraction_hi"]:
        raise ScenarioError(f"{src}: [wear] fraction_lo must be <= fraction_hi")
    k = doc["heat_soak"]["tau_std"] * doc["scatter"]["clip_sigma"]
    if k >= 1.0:
        raise ScenarioError(
            f"{src}: [heat_soak] tau_std times [scatter] clip_sigma = {k:g} must be < 1 (the "
            "smallest factor of a soak time constant, 1 - tau_std clip_sigma, must stay > 0)"
        )
    pattern = w.get("pattern")
    if not isinstance(pattern, dict) or not all(
        isinstance(v, (int, float)) and -0.2 <= v <= 0.2 for v in pattern.values()
    ):
        raise ScenarioError(f"{src}: [wear] pattern must map health names to deltas in [-0.2, 0.2]")
    amps = doc.get("noise", {}).get("amplitudes")
    if (
        not isinstance(amps, list)
        or not amps
        or not all(isinstance(a, (int, float)) and 0.0 <= a <= 0.05 for a in amps)
    ):
        raise ScenarioError(f"{src}: [noise] amplitudes must be a list of fractions in [0, 0.05]")
    return doc


def load_prior(path: str | Path | None = None) -> dict:
    """The fleet prior as a dict of tables (``scatter``, ``wear``, ``map_shape``, ``sensor_bias``,
    ``heat_soak``, ``noise``): the packaged one, or the TOML file at ``path``."""

    if path is None:
        src = "fleet_prior.toml"
        text = resources.files(__package__).joinpath("data", src).read_text()
    else:
        src = str(path)
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ScenarioError(f"fleet prior {src}: cannot be read ({exc.strerror})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"fleet prior {src}: not valid TOML ({exc})") from None
    return _check(doc, src)


def sensor_kind(name: str) -> str:
    """The prior's bias class of a sensor name: speed (N*), fuel_flow (Wf*), pressure (P*, Ps*),
    temperature (T*)."""

    if name.startswith("N"):
        return "speed"
    if name.startswith("Wf"):
        return "fuel_flow"
    if name.startswith("P"):
        return "pressure"
    if name.startswith("T"):
        return "temperature"
    raise ScenarioError(f"sensor {name!r}: no bias class (speed N*, Wf*, P*, T*)")
