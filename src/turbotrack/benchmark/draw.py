"""One engine of the fleet, drawn from the fleet prior (:mod:`.prior`).

Engine ``i`` of a split (:func:`.splits.engine_seed`) draws, in this order:

- manufacturing scatter of every health modifier: normal, 1 sigma ``scatter.eff_std`` on the
  ``*_eff`` and ``scatter.flow_std`` on the ``*_flow`` ones, clipped to ``clip_sigma``;
- wear: a fraction U(``wear.fraction_lo``, ``wear.fraction_hi``) of ``wear.pattern`` (study
  B1's), the same fraction on every entry, added to the scatter (the engine as it comes in);
- the map-shape seed (the engine's smooth distortion of each component map; its amplitudes are
  the prior's ``map_shape`` table);
- a fixed bias of every sensor of :data:`BIAS_SENSORS`, normal with the prior's 1 sigma of its
  class (:func:`.prior.sensor_kind`), clipped like the scatter;
- the sensor-noise amplitude (one of ``noise.amplitudes``) and the noise seed;
- the thermal-scatter seed (the engine's serial of its soak time constants: each soaking
  element's ``soak_tau_s`` times ``1 + heat_soak.tau_std z``, z clipped like the scatter,
  :func:`turbotrack.engine.effects.soak_tau_factors`), drawn last so that the draws above are
  those of the fleet before it had one.

The draw does not depend on the suite, the sensors scored or the estimators, so every case and
every sensor suite sees the same engine ``i``.
"""

from __future__ import annotations

import numpy as np

from .prior import sensor_kind
from .splits import engine_seed

#: the sensors whose bias every engine draws (the production suite's and the paper's, in a fixed
#: order: a suite's sensors read their biases from this draw)
BIAS_SENSORS = ("N1", "N2", "P3", "T5", "T25", "T3", "P13", "Wf_total")


def draw_engine(prior: dict, split: str, seed: int, i: int, health_names) -> dict:
    """Engine ``i``'s draw as a flat dict of numbers: ``engine``, ``h_<name>`` (initial health
    deviation [-]: scatter + wear), ``wear_fraction``, ``map_seed``, ``bias_<sensor>`` [-],
    ``noise_amplitude`` [-], ``noise_seed``, ``soak_seed``."""

    rng = np.random.default_rng(engine_seed(split, seed, i))
    sc = prior["scatter"]
    std = np.array([sc["flow_std"] if n.endswith("_flow") else sc["eff_std"] for n in health_names])
    k = float(sc["clip_sigma"])
    scatter = np.clip(rng.normal(0.0, 1.0, len(health_names)), -k, k) * std
    w = prior["wear"]
    wear = float(rng.uniform(w["fraction_lo"], w["fraction_hi"]))
    pattern = w["pattern"]
    out = {"engine": int(i), "wear_fraction": wear}
    for n, s in zip(health_names, scatter):
        out[f"h_{n}"] = float(s) + wear * float(pattern.get(n, 0.0))
    out["map_seed"] = int(rng.integers(0, 2**31 - 1))
    bias_std = np.array([prior["sensor_bias"][sensor_kind(s)] for s in BIAS_SENSORS])
    bias = np.clip(rng.normal(0.0, 1.0, len(BIAS_SENSORS)), -k, k) * bias_std
    for s, b in zip(BIAS_SENSORS, bias):
        out[f"bias_{s}"] = float(b)
    amps = prior["noise"]["amplitudes"]
    out["noise_amplitude"] = float(amps[int(rng.integers(0, len(amps)))])
    out["noise_seed"] = int(rng.integers(0, 2**31 - 1))
    out["soak_seed"] = int(rng.integers(0, 2**31 - 1))
    return out


def draw_columns(health_names) -> list:
    """The dataset columns of a draw (in :func:`draw_engine`'s order)."""
    cols = ["engine", "wear_fraction"] + [f"h_{n}" for n in health_names] + ["map_seed"]
    cols += [f"bias_{s}" for s in BIAS_SENSORS]
    return cols + ["noise_amplitude", "noise_seed", "soak_seed"]


__all__ = ["draw_engine", "draw_columns", "BIAS_SENSORS"]
