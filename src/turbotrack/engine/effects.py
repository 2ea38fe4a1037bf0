"""Effects a real engine has and a lean onboard model leaves out, switchable per definition.

Every effect is configured by data in the definition file (fields of its elements and shafts, or a
table of its own) and switched by name:

============== ========================================================== ======================
effect          what it does (where it is configured)                      source
============== ========================================================== ======================
reynolds        Reynolds-number-index corrections of efficiency and flow   NASA TD2 (SP-290);
                capacity of every turbomachine with ``reynolds = true``    flow from head, below
inlet_table     the inlet's total-pressure recovery from its table          measured/assumed data
                ``recovery_table`` instead of MIL-E-5008B
bleed           customer bleed overboard from a compressor exit             --
                (``bleed_frac`` of its exit flow plus ``bleed_kg_s``); a
                cycle's own bleed ports (``bleeds``) are not customer
                bleed: they are part of its cycle, always on
offtake         shaft power extraction (``offtake_kW`` of a shaft),         --
                constant in absolute terms
demands         the customer bleed and power offtake follow a scenario's    aircraft bus
                ``[inputs]`` profiles (``bleed_kg_s``, ``offtake_kW``)
                instead of their nominal values (configured wherever
                customer bleed or offtake is)
cooling         turbine cooling air drawn from a compressor exit            Walsh & Fletcher
                (``cooling_from``, ``cooling_frac`` of a turbine)           (2004), ch. 5
heat_soak       metal temperatures of elements with ``soak_mass_kg`` and    Dittus-Boelter; see
                ``soak_tau_s`` as states exchanging heat with the gas       :mod:`.soak`
actuators       fuel metering valve and nozzle actuator lags and rate       ``[actuators]``
                limits (``[actuators]``)
sensor_dynamics sensor lags, a thermocouple's depending on the flow         ``[sensor_dynamics]``
                (``[sensor_dynamics.<sensor>]``)
scatter         fixed per-engine deltas of every health modifier            ``[scatter]``
                (manufacturing scatter, ``[scatter]``)
soak_scatter    the serial's thermal scatter: every soaking element's       ``[scatter]``
                ``soak_tau_s`` times a per-engine factor (``[scatter]``     ``soak_tau_std``
                ``soak_tau_std``, drawn from its seed; :func:`soak_tau_factors`)
map_shape       a smooth per-engine distortion of every turbomachine map's  ``[map_shape]``; see
                corrected flow and efficiency (``[map_shape]``)             :mod:`.map_shape`
sensor_bias     a fixed per-engine bias of every sensor, a fraction of its  ``[sensor_bias]``
                reading drawn per sensor class (``[sensor_bias]``)
============== ========================================================== ======================

``[effects]`` in the definition switches them (``name = true/false``); an effect that is
configured and not switched off is on. :func:`turbotrack.engine.definition.load_engine` takes
``effects=`` (a list of names, ``"all"``, ``"none"`` or a fidelity level ``"lean"``,
``"informed"``, ``"full"``: :data:`FIDELITY`) to keep a subset: the *lean*
onboard model of a definition (``"lean"``) leaves out what an onboard model cannot know or does not
model (``LEAN_OFF``: Reynolds corrections, heat soak, customer bleed and the runtime demands,
actuator and sensor dynamics, and the :data:`UNKNOWNS` of the engine's serial: scatter, thermal
scatter, map-shape error, sensor bias) and keeps the cooling flows, bleed ports, (nominal) power
offtake and inlet table of its cycle.

**Thermal scatter** (effect ``soak_scatter``): the heat soak's time constants of one serial are
not the drawing's. ``tau = m c / (h A)``: the metal mass m is a drawing quantity (castings and
forgings within a few per cent), the heat transfer h A is not (tip and seal clearances, surface
roughness, the cooling and leakage flows of one build), so the serial's factor multiplies
``soak_tau_s`` (h A divided by it) and leaves ``soak_mass_kg`` as drawn: the heat a transient
stores is the nominal one, its rate is the serial's. Each soaking element's factor is
``1 + soak_tau_std z``, z normal from the stream ``default_rng([seed, crc32("soak:" + element)])``
clipped to +-``clip_sigma`` (:func:`soak_tau_factors`; the definition's ``[scatter] seed`` and
``soak_tau_std``, 3 sigma; the benchmark's fleet draws its own serial per engine:
:mod:`turbotrack.benchmark.draw`). A run gives the factors to its real engine
(:meth:`turbotrack.engine.model.EngineModel.with_soak_factors`, the prm's ``soak_hA`` only: the
trims are the same) and to an onboard model that has the effect on: only ``full``, the
diagnostic oracle of the thermal unknown.

**Reynolds number index** (RNI) of a turbomachine's inlet: ``RNI = delta / (sqrt(theta) mu/mu_0)``
with delta, theta the inlet total pressure and temperature over ISA sea level and mu the
Sutherland viscosity (mu_0 at 288.15 K): Re = rho V L / mu at fixed corrected speed and flow.
Efficiency: the Reynolds correction of NASA's turbine design program TD2 (td2-2.f, line 2771;
NASA SP-290 Vol. 1, p. 62, as NASA's Python port cites it: github.com/nasa/turbo-design,
``turbodesign/loss/turbine/TD2.py``, class ``TD2_Reynolds_Correction``), which multiplies a blade
row's loss by ``(0.35 + 0.65 * 18.21) / (0.35 + 0.65 Re^0.2)`` with Re = w / (mu r_mean) and
18.21 = (2e6)^0.2, the reference Reynolds number 2e6 (the top of the NASA/NACA turbine survey's
range, Re = w / (mu r_mean) from 1e4 to 2e6: J. Eng. Power 86(3): 296, 1964). Written with the
Reynolds-independent part ``a`` (0.35: ``reynolds_fixed_loss``), the exponent ``n`` (0.2:
``reynolds_exponent``) and the design Reynolds number ``Re_d`` (2e6, TD2's reference:
``reynolds_number``), applied to the whole loss 1 - eta at r = RNI / RNI_d (Re = Re_d r)::

    (1 - eta) / (1 - eta_d) = (a + (1 - a) Re_d^n) / (a + (1 - a) (Re_d r)^n)
                            = (1 + c) / (c + r^n),      c = a / ((1 - a) Re_d^n)

(c = 0: Wassell's 1968 (RNI_d / RNI)^n, J. Eng. Power 90: 149-156; TD2's defaults give
c = 0.0296, 3 % less extra loss than that at RNI 0.4). Referenced to the design point's RNI (the
model is matched at design, where the correction is zero) and applied below it only (above the
design RNI the blading is taken as hydraulically rough: no further gain). Flow capacity: at
constant speed the work coefficient follows the efficiency and the flow coefficient its square
root along a throttle line,
so ``dW/W = 0.5 d(eta)/eta`` (the ratio of the flow and head corrections of Strub et al. 1987,
J. Turbomach. 109: 541-544).
"""

from __future__ import annotations

import math
import zlib

import numba
import numpy as np

from ..errors import EngineDefinitionError

EFFECTS = (
    "reynolds",
    "inlet_table",
    "bleed",
    "offtake",
    "demands",
    "cooling",
    "heat_soak",
    "actuators",
    "sensor_dynamics",
    "scatter",
    "soak_scatter",
    "map_shape",
    "sensor_bias",
)

#: what stays unknown to an onboard model: the effects of one engine's serial (manufacturing
#: scatter, thermal scatter, map-shape error, sensor bias); the ``full`` level alone is given
#: the serial's thermal scatter (a diagnostic oracle, see :data:`FIDELITY`)
UNKNOWNS = ("scatter", "soak_scatter", "map_shape", "sensor_bias")
# what the lean real-time onboard model of a definition leaves out (``effects="lean"``): the
# effects it cannot know or does not model, the runtime demands among them (it keeps its nominal
# offtake); cooling flows, bleed ports, power offtake and an inlet table stay (they are part of
# the cycle the model is built from)
LEAN_OFF = ("reynolds", "heat_soak", "bleed", "demands", "actuators", "sensor_dynamics") + UNKNOWNS
#: the onboard fidelity levels (an ``effects`` selection each): the effects each leaves out of the
#: definition's. ``lean``: today's real-time model; ``informed``: knows what a FADEC knows (the
#: customer bleed and power offtake demands over the aircraft bus, the Reynolds corrections of the
#: flight condition, the nominal actuator and sensor dynamics, the nominal heat soak: a FADEC's
#: thermal model); ``full``: informed plus the serial's own soak time constants (effect
#: ``soak_scatter``: the run gives it the real engine's), an oracle of the thermal unknown that no
#: real onboard model has, for diagnosis only.
FIDELITY = {
    "lean": LEAN_OFF,
    "informed": UNKNOWNS,
    "full": tuple(x for x in UNKNOWNS if x != "soak_scatter"),
}
#: every named effects selection
SELECTIONS = ("all", "none") + tuple(FIDELITY)

MU_REF = 1.7894e-5  # [Pa s] air viscosity at 288.15 K (Sutherland)
SUTHERLAND_S = 110.4  # [K]
# the Reynolds correction's defaults: NASA TD2 (td2-2.f line 2771; see the module)
REYNOLDS_EXPONENT = 0.2  # n
REYNOLDS_FIXED_LOSS = 0.35  # a, the Reynolds-independent part
REYNOLDS_NUMBER = 2.0e6  # Re_d, w / (mu r_mean) at design: TD2's reference, 18.21 = Re^0.2
REYNOLDS_FLOW_RATIO = 0.5  # dW/W over d(eta)/eta

# [actuators]: fields, range, unit, meaning
ACTUATOR_FIELDS = {
    "fuel_tau_s": (0.0, 2.0, "s", "fuel metering valve first-order lag"),
    "fuel_rate": (0.01, 100.0, "1/s", "fuel metering valve rate limit [design fuel flow per s]"),
    "a8_tau_s": (0.0, 2.0, "s", "nozzle area actuator first-order lag"),
    "a8_rate": (0.01, 100.0, "1/s", "nozzle area actuator rate limit [design A8 per s]"),
}
# [sensor_dynamics.<sensor>]
SENSOR_FIELDS = {
    "tau_s": (0.0, 10.0, "s", "first-order time constant at the design flow"),
    "flow": (None, None, "-", "the station flow the time constant depends on (e.g. W5)"),
    "exponent": (0.0, 1.5, "-", "tau = tau_s (W / W_design)^-exponent"),
}
# [scatter]
SCATTER_FIELDS = {
    "seed": (0, 2**63 - 1, "-", "the engine's serial: seeds the fixed deltas"),
    "eff_std": (0.0, 0.02, "-", "standard deviation of each efficiency modifier's delta"),
    "flow_std": (0.0, 0.02, "-", "standard deviation of each flow modifier's delta"),
    "soak_tau_std": (
        0.0,
        0.3,
        "-",
        "1-sigma of each soaking element's soak_tau_s factor (thermal scatter), clipped to 3 sigma",
    ),
}
#: the definition's thermal scatter is clipped to this many sigma (the fleet's: its prior's)
SOAK_CLIP_SIGMA = 3.0
# [map_shape] (turbotrack.engine.map_shape)
MAP_SHAPE_FIELDS = {
    "seed": (0, 2**63 - 1, "-", "the engine's serial: seeds the distortion of every map"),
    "flow_std": (0.0, 0.02, "-", "1-sigma of the corrected-flow deviation at the maps' corners"),
    "eff_std": (0.0, 0.02, "-", "1-sigma of the efficiency deviation [points/100] there"),
}
#: the sensor classes of [sensor_bias] (turbotrack.benchmark.prior.sensor_kind)
SENSOR_CLASSES = ("speed", "pressure", "temperature", "fuel_flow")
# [sensor_bias]
SENSOR_BIAS_FIELDS = {
    "seed": (0, 2**63 - 1, "-", "the engine's serial: seeds the bias of every sensor"),
    "speed": (0.0, 0.01, "-", "1-sigma bias of the speed sensors (N*) [fraction]"),
    "pressure": (0.0, 0.01, "-", "1-sigma bias of the pressure sensors (P*, Ps*) [fraction]"),
    "temperature": (0.0, 0.01, "-", "1-sigma bias of the temperature sensors (T*) [fraction]"),
    "fuel_flow": (0.0, 0.01, "-", "1-sigma bias of the fuel flow meter (Wf*) [fraction]"),
}
#: the largest bias of a sensor [fraction of its reading]; a draw is clipped to it
SENSOR_BIAS_MAX = 0.05


@numba.njit(cache=True)
def viscosity(T):
    """Air dynamic viscosity [Pa s] at T [K] (Sutherland's law)."""
    t = T / 288.15  # t ** 1.5 as t sqrt(t): a sqrt, not a pow (one per turbomachine evaluation)
    return MU_REF * t * math.sqrt(t) * (288.15 + SUTHERLAND_S) / (T + SUTHERLAND_S)


@numba.njit(cache=True)
def rni(Tt, Pt):
    """Reynolds number index of a stream [-] (1 at ISA sea level static)."""
    return (Pt / 101325.0) / (math.sqrt(Tt / 288.15) * viscosity(Tt) / MU_REF)


def reynolds_c(a: float, n: float, re_design: float) -> float:
    """c = a / ((1 - a) Re_d^n) of the loss ratio (see the module)."""
    return a / ((1.0 - a) * re_design**n)


#: c of the defaults (TD2's constants)
REYNOLDS_C = reynolds_c(REYNOLDS_FIXED_LOSS, REYNOLDS_EXPONENT, REYNOLDS_NUMBER)


@numba.njit(cache=True)
def loss_ratio(r, n, c):
    """(1 - eta) / (1 - eta_d) at RNI / RNI_d = r: (1 + c) / (c + r^n) below the design RNI, 1 at
    and above it (see the module)."""
    if r >= 1.0:
        return 1.0
    return (1.0 + c) / (c + r**n)


@numba.njit(cache=True)
def _modifiers(r, eff_design, n, c):
    """(d_eff, d_flow) [-] at RNI / RNI_design = r."""
    if r >= 1.0:
        return 0.0, 0.0
    eff = 1.0 - (1.0 - eff_design) * loss_ratio(r, n, c)
    d_eff = eff / eff_design - 1.0
    return d_eff, REYNOLDS_FLOW_RATIO * d_eff


@numba.njit(cache=True)
def reynolds_modifiers(Tt, Pt, rni_design, eff_design, n=REYNOLDS_EXPONENT, c=REYNOLDS_C):
    """(d_eff, d_flow) [-] of a turbomachine at inlet Tt [K], Pt [Pa] (see the module)."""
    return _modifiers(rni(Tt, Pt) / rni_design, eff_design, n, c)


@numba.njit(cache=True)
def corrected_health(hp, ho, Tt, Pt, prm, pr):
    """A turbomachine's health modifiers hp[ho], hp[ho + 1] with its Reynolds correction added
    (prm[pr:pr + 4] = design RNI (0: off), design efficiency, exponent n, c), and its inlet RNI
    (0 where off): (d_eff, d_flow, RNI)."""
    d_eff = hp[ho]
    d_flow = hp[ho + 1]
    if prm[pr] <= 0.0:
        return d_eff, d_flow, 0.0
    ri = rni(Tt, Pt)
    de, df = _modifiers(ri / prm[pr], prm[pr + 1], prm[pr + 2], prm[pr + 3])
    return d_eff + de, d_flow + df, ri


def select(configured: set, switches: dict, requested, src: str) -> frozenset:
    """The effects on: the configured ones not switched off in ``[effects]``, narrowed to
    ``requested`` (None: all, "all", "none" or names)."""

    on = {e for e in configured if switches.get(e, True)}
    if requested is None or requested == "all":
        return frozenset(on)
    if requested == "none":
        return frozenset()
    if isinstance(requested, str) and requested in FIDELITY:
        return frozenset(on - set(FIDELITY[requested]))
    if isinstance(requested, str):
        requested = [requested]
    bad = [r for r in requested if r not in EFFECTS]
    if bad:
        raise EngineDefinitionError(
            f"{src}: unknown effect {bad[0]!r} (effects: {', '.join(EFFECTS)}, or "
            f"{' / '.join(SELECTIONS)})"
        )
    return frozenset(on & set(requested))


def scatter_deltas(arch, seed=None):
    """The fixed per-engine deltas of the health modifiers [-] (effect ``scatter``): normal,
    standard deviation ``eff_std`` for ``*_eff`` and ``flow_std`` for ``*_flow``, drawn from the
    serial ``seed`` (default the definition's ``[scatter] seed``); zeros where scatter is off."""

    names = arch.health_names
    if "scatter" not in arch.effects:
        return np.zeros(len(names))
    t = arch.effect_tables["scatter"]
    rng = np.random.default_rng(t["seed"] if seed is None else seed)
    z = rng.standard_normal(len(names))
    std = np.array([t["eff_std"] if n.endswith("_eff") else t["flow_std"] for n in names])
    return z * std


def soak_elements(arch) -> list:
    """The names of the elements with heat soak configured (``soak_mass_kg``, ``soak_tau_s``),
    in element order."""
    return [e.name for e in arch.elements if e.p.get("soak_tau_s") is not None]


def soak_tau_factors(arch, seed, tau_std, clip_sigma=SOAK_CLIP_SIGMA, where="soak_scatter"):
    """The serial ``seed``'s thermal scatter (see the module): {element: factor of its
    ``soak_tau_s``}, ``1 + tau_std z`` with z normal from ``default_rng([seed,
    crc32("soak:" + element)])`` clipped to +-``clip_sigma``, for every soaking element
    (:func:`soak_elements`; the same element has the same factor whatever else the engine has).
    Raises :class:`EngineDefinitionError` naming ``where`` for a bad seed, a std outside [0, 0.3],
    a clip outside [1, 10] or a product ``tau_std * clip_sigma`` of 1 or more (a factor <= 0)."""

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise EngineDefinitionError(f"{where}: seed = {seed!r} must be an integer in [0, 2^63)")
    lo, hi = SCATTER_FIELDS["soak_tau_std"][:2]
    for name, v, a, b in (("tau_std", tau_std, lo, hi), ("clip_sigma", clip_sigma, 1.0, 10.0)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not a <= v <= b:
            raise EngineDefinitionError(f"{where}: {name} = {v!r} must be a number in [{a}, {b}]")
    if tau_std * clip_sigma >= 1.0:
        raise EngineDefinitionError(
            f"{where}: tau_std * clip_sigma = {tau_std * clip_sigma:g} must be < 1 (the "
            "smallest factor 1 - tau_std clip_sigma of a time constant must stay > 0)"
        )
    out = {}
    for n in soak_elements(arch):
        z = np.random.default_rng([int(seed), zlib.crc32(("soak:" + n).encode())]).standard_normal()
        out[n] = float(1.0 + tau_std * np.clip(z, -clip_sigma, clip_sigma))
    return out


def definition_soak_factors(arch, seed=None):
    """The thermal scatter of the definition's serial (``[scatter] seed``, or ``seed``, and
    ``soak_tau_std``, clipped to :data:`SOAK_CLIP_SIGMA`) where effects ``soak_scatter`` and
    ``heat_soak`` are on, else None."""
    if "soak_scatter" not in arch.effects or "heat_soak" not in arch.effects:
        return None
    t = arch.effect_tables["scatter"]
    return soak_tau_factors(
        arch, t["seed"] if seed is None else seed, t["soak_tau_std"], where="[scatter]"
    )


def sensor_class(name: str):
    """The [sensor_bias] class of a sensor name (speed N*, fuel_flow Wf*, pressure P*/Ps*,
    temperature T*), or None (flows, component outputs: no bias drawn)."""
    for prefix, cls in (
        ("N", "speed"),
        ("Wf", "fuel_flow"),
        ("P", "pressure"),
        ("T", "temperature"),
    ):
        if name.startswith(prefix):
            return cls
    return None


def sensor_biases(arch, names, seed=None) -> dict:
    """The fixed per-engine bias of each sensor ``names`` [fraction of the reading] (effect
    ``sensor_bias``): normal, 1-sigma the ``[sensor_bias]`` amplitude of its class
    (:func:`sensor_class`), clipped to +-:data:`SENSOR_BIAS_MAX`, drawn from the stream
    ``default_rng([seed, crc32(name)])`` (the same sensor has the same bias in every sensor
    set); ``seed`` defaults to the definition's. Empty where the effect is off."""

    if "sensor_bias" not in arch.effects:
        return {}
    t = arch.effect_tables["sensor_bias"]
    seed = t["seed"] if seed is None else int(seed)
    out = {}
    for n in names:
        cls = sensor_class(n)
        if cls is None or t[cls] == 0.0:
            continue
        z = np.random.default_rng([seed, zlib.crc32(n.encode())]).standard_normal()
        out[n] = float(np.clip(z * t[cls], -SENSOR_BIAS_MAX, SENSOR_BIAS_MAX))
    return out
