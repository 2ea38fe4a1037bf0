"""Element types: what each accepts in a definition file, what it solves and sizes, what it outputs.

An element type is registered once here (:func:`register`); its off-design physics is one kernel in
:mod:`turbotrack.engine.components` called by one branch of the interpreter
:func:`turbotrack.engine.cycle.evaluate`. A registration states:

- ``ports``: the TOML keys naming its inlet and outlet stations;
- ``params``: its fields with kind, range, default and unit (checked on load, errors name the
  element and the field);
- ``prm``: the names of its slots in the parameter vector (the kernel reads them in this order);
- ``outputs``: its named outputs (suffix, unit, description; ``{in}``/``{out}`` stand for station
  names, otherwise the name is ``<element>_<suffix>``), in the order the kernel writes them;
- ``unknown`` / ``residual`` / ``actuator``: what it adds to the matching problem;
- ``design``: the sizing function, called in flow order with the design inlet station(s); it
  fills its ``prm`` slots, its outlet station(s) and the design value of its unknown.

Units: SI (K, Pa, kg/s, m^2, J/kg, W), speeds in rpm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from . import layout as L
from .components import (
    P_STD,
    T_STD,
    burner,
    compressor,
    inlet_recovery,
    mix_streams,
    mixer,
    nozzle_convergent,
    sonic_temperature,
    static_from_total,
    subsonic_static,
    turbine,
)
from .effects import (
    REYNOLDS_EXPONENT,
    REYNOLDS_FIXED_LOSS,
    REYNOLDS_NUMBER,
    reynolds_c,
    rni,
)
from .map_shape import MS_PRM
from .bleeds import design_cooling, design_ports, mix_in
from .soak import METAL_CP
from ..errors import EngineDefinitionError
from ..gas.thermo import T_from_h, T_from_phi, gas_R, h, phi
from ..maps.interp import compressor_read_f, map_block, turbine_read_f

REQUIRED = object()


@dataclass(frozen=True)
class Param:
    """One field of an element: kind 'f' number, 's' string, 'b' bool, 'c' choice."""

    kind: str  # 'f' number, 'fm' number or the word "mixer", 's', 'b', 'c', 't' table
    lo: float | None = None
    hi: float | None = None
    default: object = REQUIRED
    unit: str = "-"
    doc: str = ""
    choices: tuple = ()


@dataclass(frozen=True)
class Unknown:
    """An algebraic unknown of the matching: name suffix, unit, bounds (absolute, or fractions of
    the design value)."""

    suffix: str
    unit: str
    lo: float
    hi: float
    lo_rel: bool = False  # the bound is a fraction of the design value
    hi_rel: bool = False


@dataclass(frozen=True)
class Actuator:
    """An engine input owned by the element: default name, unit, whether the transient step may
    predict through its changes (False for a discontinuous one, such as afterburner light-off)."""

    name: str
    unit: str
    predicted: bool
    param: str = ""  # the field that makes it fixed instead (e.g. area = "fixed")


@dataclass
class ElementType:
    type: str
    code: int
    ports_in: tuple
    ports_out: tuple
    params: dict
    prm: tuple
    outputs: tuple
    design: object = None
    unknown: Unknown | None = None
    residual: str | None = None
    actuator: Actuator | None = None
    turbomachine: str | None = None  # 'compressor' / 'turbine': has a map, a shaft and health
    doc: str = ""
    extra: dict = field(default_factory=dict)


ELEMENT_TYPES: dict[str, ElementType] = {}


def register(t: ElementType) -> ElementType:
    """Add an element type (its ``type`` is the name used in definition files)."""
    ELEMENT_TYPES[t.type] = t
    return t


# ============================================================================ design helpers
class DesignContext:
    """What the sizing walk carries from element to element (see :mod:`turbotrack.engine.design`)."""

    def __init__(self, arch, fc, maps, W_design, bpr=None):
        self.arch = arch
        self.bpr = bpr  # the bypass ratio tried when a splitter has BPR = "mixer"
        self.fc = fc
        self.maps = maps  # element name -> loaded map object
        self.W = W_design  # the design inlet flow [kg/s]
        self.st = {}  # station -> (W, Pt, Tt, FAR)
        self.prm = [0.0] * arch.n_prm
        self.x = {}  # unknown/actuator name -> design value
        self.comp_power = {}  # shaft -> compressor power [W] sized so far
        self.turb_done = {}
        self.extra = {}  # element name -> dict of design by-products

    def set(self, el, key, value):
        self.prm[el.po + el.kind.prm.index(key)] = float(value)

    def fail(self, el, msg):
        raise EngineDefinitionError(
            f"{self.arch.source}: element {el.name!r} ({el.kind.type}): {msg}"
        )


# ---------------------------------------------------------------- effects shared by elements
# (turbotrack.engine.effects; each is on only where configured and switched on)
REYNOLDS_PARAMS = {
    "reynolds": Param(
        "b",
        default=False,
        doc="Reynolds-number-index corrections of efficiency and flow capacity (effect "
        "'reynolds'; NASA TD2's correlation, referenced to the design point)",
    ),
    "reynolds_exponent": Param(
        "f",
        0.0,
        0.5,
        default=REYNOLDS_EXPONENT,
        doc="exponent n of (1 - eta)/(1 - eta_d) = (a + (1 - a) Re_d^n)/(a + (1 - a) Re^n), "
        "Re = Re_d RNI/RNI_d (TD2: 0.2)",
    ),
    "reynolds_fixed_loss": Param(
        "f",
        0.0,
        0.9,
        default=REYNOLDS_FIXED_LOSS,
        doc="its Reynolds-independent part a (TD2: 0.35)",
    ),
    "reynolds_number": Param(
        "f",
        1.0e4,
        1.0e8,
        default=REYNOLDS_NUMBER,
        doc="its design Reynolds number Re_d = w/(mu r_mean) (TD2's reference: 2e6)",
    ),
}
SOAK_PARAMS = {
    "soak_mass_kg": Param(
        "f",
        0.1,
        1.0e4,
        default=None,
        unit="kg",
        doc="metal mass exchanging heat with the gas (effect 'heat_soak'; with soak_tau_s)",
    ),
    "soak_tau_s": Param(
        "f",
        0.5,
        2000.0,
        default=None,
        unit="s",
        doc="its heat-soak time constant at the design flow, m c / (h A)",
    ),
}
REYNOLDS_PRM = ("re_ref", "re_eff", "re_n", "re_c")
SOAK_PRM = ("soak_hA", "soak_mc")
SOAK_OUTPUTS = (
    ("Tgas", "K", "exit gas temperature before the heat exchange with the metal"),
    ("Tmetal", "K", "metal temperature (the gas temperature where in equilibrium)"),
    ("Qsoak", "W", "heat from the gas to the metal"),
    ("soak_tau", "s", "heat-soak time constant at the present flow (0: no heat soak)"),
)


def _effects_design(el, c, Tt, Pt, eff):
    """Fill the Reynolds and heat-soak slots of a turbomachine or burner at its design inlet."""
    fx = c.arch.effects
    if "re_ref" in el.kind.prm:
        on = el.p["reynolds"] and "reynolds" in fx
        c.set(el, "re_ref", rni(Tt, Pt) if on else 0.0)
        c.set(el, "re_eff", eff)
        c.set(el, "re_n", el.p["reynolds_exponent"])
        c.set(
            el,
            "re_c",
            reynolds_c(
                el.p["reynolds_fixed_loss"], el.p["reynolds_exponent"], el.p["reynolds_number"]
            ),
        )
    m, tau = el.p["soak_mass_kg"], el.p["soak_tau_s"]
    if (m is None) != (tau is None):
        c.fail(el, "heat soak needs both soak_mass_kg and soak_tau_s")
    on = m is not None and "heat_soak" in fx
    mc = m * METAL_CP if on else 0.0
    c.set(el, "soak_hA", mc / tau if on else 0.0)
    c.set(el, "soak_mc", mc)


def _compressor_scalars(mo, m, pr, eff, W, Tt, Pt, N):
    """Scalars (s_nc, s_wc, s_pr, s_eff) that put the map's design point on the cycle's."""
    theta, delta = Tt / T_STD, Pt / P_STD
    nc = N / math.sqrt(theta)
    wc = W * math.sqrt(theta) / delta
    wc_m, pr_m, eff_m, _ = compressor_read_f(map_block(m), 0, mo.nc_map_design, mo.rline_design)
    return (mo.nc_map_design / nc, wc / wc_m, (pr - 1.0) / (pr_m - 1.0), eff / eff_m)


def _turbine_design(mo, m, Tt, Pt, far, W, N, power, eff):
    """Pressure ratio that delivers ``power`` [W] at efficiency ``eff``, and the map scalars
    (s_np, s_wp, s_pr, s_eff)."""
    dh = power / W
    R = gas_R(far)
    h_in = h(Tt, far)
    h_is = h_in - dh / eff
    T_is = T_from_h(h_is, far, Tt * 0.8)
    pr = math.exp((phi(Tt, far) - phi(T_is, far)) / R)
    wp_m, eff_m, _ = turbine_read_f(map_block(m), 0, mo.np_map_design, mo.pr_map_design)
    s_np = mo.np_map_design * math.sqrt(Tt) / N
    s_wp = W * math.sqrt(Tt) / Pt / wp_m
    s_pr = (mo.pr_map_design - 1.0) / (pr - 1.0)
    return pr, (s_np, s_wp, s_pr, eff / eff_m)


# ============================================================================ inlet
INLET_TABLE_MAX = 8


def recovery_from_table(mach, ma, rec):
    """Recovery [-] at ``mach`` from table columns ``ma``, ``rec``: linear between rows, held
    beyond the ends (the compiled cycle reads the same table the same way)."""
    return float(np.interp(mach, ma, rec))


def _inlet_design(el, c):
    mode = el.p["recovery"]
    table = el.p["recovery_table"]
    if mode == "table":
        if table is None:
            c.fail(el, 'recovery = "table" needs recovery_table = [[Ma, recovery], ...]')
        if len(table) > INLET_TABLE_MAX:
            c.fail(el, f"recovery_table has {len(table)} rows (at most {INLET_TABLE_MAX})")
        if "inlet_table" not in c.arch.effects:
            mode = "mil-e-5008b"  # the effect switched off: the standard's recovery
    elif table is not None:
        c.fail(el, 'recovery_table is given but recovery is not "table"')
    c.set(el, "mode", {"mil-e-5008b": 0.0, "none": 1.0, "table": 2.0}[mode])
    if mode == "table":
        c.set(el, "n_table", len(table))
        for k, (ma, r) in enumerate(table):
            c.set(el, f"ma{k}", ma)
            c.set(el, f"rec{k}", r)
    ma0 = c.fc[L.FC_MACH]
    rec = {"mil-e-5008b": inlet_recovery(ma0), "none": 1.0}.get(mode)
    if rec is None:
        rec = recovery_from_table(ma0, [r[0] for r in table], [r[1] for r in table])
    c.st[el.st_in[0]] = (c.W, c.fc[L.FC_PT], c.fc[L.FC_TT], 0.0)
    c.st[el.st_out[0]] = (c.W, c.fc[L.FC_PT] * rec, c.fc[L.FC_TT], 0.0)


register(
    ElementType(
        "inlet",
        L.T_INLET,
        ("in",),
        ("out",),
        {
            "recovery": Param(
                "c",
                default="mil-e-5008b",
                choices=("mil-e-5008b", "none", "table"),
                doc="total-pressure recovery: MIL-E-5008B (1 up to Ma 1, then "
                "1 - 0.075 (Ma - 1)^1.35), none (1 everywhere) or table (recovery_table; "
                "effect 'inlet_table', MIL-E-5008B where it is switched off)",
            ),
            "recovery_table": Param(
                "t",
                0.3,
                1.0,
                default=None,
                doc="[[Ma, recovery], ...], 2 to 8 rows, Mach increasing; linear between rows, "
                "held beyond the ends",
            ),
        },
        ("mode", "n_table")
        + tuple(f"ma{k}" for k in range(INLET_TABLE_MAX))
        + tuple(f"rec{k}" for k in range(INLET_TABLE_MAX)),
        (("recovery", "-", "inlet total-pressure recovery"),),
        _inlet_design,
        doc="free stream to the engine face; its flow is set by the first compressor",
    )
)


# ============================================================================ compressor
def _compressor_design(el, c):
    mo = c.maps[el.name]
    m = mo.arrays()
    W, Pt, Tt, far = c.st[el.st_in[0]]
    N = el.shaft.design_rpm
    s = _compressor_scalars(mo, m, el.p["pr"], el.p["eff"], W, Tt, Pt, N)
    for k, v in zip(("s_nc", "s_wc", "s_pr", "s_eff"), s):
        c.set(el, k, v)
    c.set(el, "r_stall", mo.rline_stall)
    c.set(el, "w_scale", W)
    _effects_design(el, c, Tt, Pt, el.p["eff"])
    bleed = "bleed" in c.arch.effects
    frac = el.p["bleed_frac"] if bleed else 0.0
    bleed_W = el.p["bleed_kg_s"] if bleed else 0.0
    cool = el.cool_drawn if "cooling" in c.arch.effects else 0.0
    c.set(el, "bleed_frac", frac)
    c.set(el, "bleed_W", bleed_W)
    c.set(el, "cool_frac", cool)
    W_exit = W * (1.0 - frac - cool) - bleed_W
    if W_exit < 0.5 * W:
        c.fail(
            el,
            f"bleed and cooling take {100 * (1 - W_exit / W):.1f} % of its design flow "
            "(at most 50 %)",
        )
    Wm, Tt_o, Pt_o, dh, *_ = compressor(
        Tt, Pt, N, mo.rline_design, *s, 0.0, 0.0, map_block(m), 0, mo.rline_stall, 0.0
    )
    taken, saved = design_ports(el, c, W, Pt, Pt_o, h(Tt, far), dh, Tt_o, far)
    if W_exit - taken < 0.5 * W:
        c.fail(el, "bleed ports, bleed and cooling take more than half its design flow")
    c.st[el.st_out[0]] = (W_exit - taken, Pt_o, Tt_o, far)
    c.x[el.unknown_name] = mo.rline_design
    c.comp_power[el.shaft.name] = c.comp_power.get(el.shaft.name, 0.0) + (
        W * dh - saved if el.ports else W * dh
    )


register(
    ElementType(
        "compressor",
        L.T_COMPRESSOR,
        ("in",),
        ("out",),
        {
            "map": Param(
                "s",
                doc="compressor map: a packaged name or a file path (relative to the "
                "definition file)",
            ),
            "pr": Param("f", 1.01, 40.0, unit="-", doc="design total pressure ratio"),
            "eff": Param("f", 0.5, 0.99, unit="-", doc="design adiabatic efficiency"),
            "bleed_frac": Param(
                "f",
                0.0,
                0.3,
                default=0.0,
                doc="customer bleed overboard, a fraction of the exit flow (effect 'bleed')",
            ),
            "bleed_kg_s": Param(
                "f",
                0.0,
                1000.0,
                default=0.0,
                unit="kg/s",
                doc="customer bleed overboard, a constant flow (effect 'bleed'; at most half "
                "the flow is taken)",
            ),
            "bleeds": Param(
                "pc",
                default=None,
                doc="bleed ports between stages: [{name, frac_W_in, frac_Pt_rise, frac_work, "
                "to | to_station, enters}, ...] (turbotrack.engine.bleeds)",
            ),
            **REYNOLDS_PARAMS,
            **SOAK_PARAMS,
        },
        ("s_nc", "s_wc", "s_pr", "s_eff", "r_stall", "w_scale", "bleed_frac", "bleed_W")
        + ("cool_frac",)
        + REYNOLDS_PRM
        + SOAK_PRM
        + MS_PRM,
        (
            ("PR", "-", "total pressure ratio"),
            ("eff", "-", "adiabatic efficiency"),
            ("Nc", "-", "map corrected speed"),
            ("Rline", "-", "map R-line"),
            ("SM", "-", "surge margin at constant corrected speed, (PR/Wc)_surge/(PR/Wc) - 1"),
            ("Wc", "kg/s", "corrected inlet flow"),
            ("pwr", "W", "power absorbed"),
            ("Wmap", "kg/s", "flow the map passes"),
            ("offmap", "-", "off-map code (0 on the map)"),
            ("bleed", "kg/s", "customer bleed overboard"),
            ("Wcool", "kg/s", "turbine cooling air drawn from its exit"),
            ("RNI", "-", "Reynolds number index of its inlet (0 where its correction is off)"),
        )
        + SOAK_OUTPUTS,
        _compressor_design,
        unknown=Unknown("rline", "-", 0.0, 4.5),
        residual="flow",
        turbomachine="compressor",
        doc="a compressor (fan, booster, HPC) on its scaled map; the first one downstream of the inlet "
        "sets the engine's flow, every other one adds the residual map flow - flow arriving",
    )
)


# ============================================================================ splitter
def _splitter_design(el, c):
    W, Pt, Tt, far = c.st[el.st_in[0]]
    bpr = c.bpr if el.p["BPR"] == "mixer" else el.p["BPR"]
    W_core = W / (1.0 + bpr)
    c.st[el.st_out[0]] = (W_core, Pt, Tt, far)
    c.st[el.st_out[1]] = (W - W_core, Pt, Tt, far)
    c.x[el.unknown_name] = bpr


register(
    ElementType(
        "splitter",
        L.T_SPLITTER,
        ("in",),
        ("core", "bypass"),
        {
            "BPR": Param(
                "fm",
                0.01,
                20.0,
                unit="-",
                doc='design bypass ratio, or "mixer": the bypass ratio that balances the static '
                "pressures at a downstream mixer whose entry areas are given",
            )
        },
        (),
        (("BPR", "-", "bypass ratio"),),
        _splitter_design,
        unknown=Unknown("BPR", "-", 0.01, 10.0, hi_rel=True),
        doc="splits a stream into core and bypass at the bypass ratio (an unknown off design)",
    )
)


# ============================================================================ duct
def _duct_design(el, c):
    W, Pt, Tt, far = c.st[el.st_in[0]]
    c.set(el, "dp", el.p["dp"])
    Pt_o = Pt * (1.0 - el.p["dp"])
    taken, _ = design_ports(el, c, W, Pt_o, Pt_o, h(Tt, far), 0.0, Tt, far)
    c.st[el.st_out[0]] = (W - taken, Pt_o, Tt, far)


register(
    ElementType(
        "duct",
        L.T_DUCT,
        ("in",),
        ("out",),
        {
            "dp": Param("f", 0.0, 0.3, default=0.0, doc="total pressure loss fraction"),
            "bleeds": Param(
                "pd",
                default=None,
                doc="bleed ports at its exit state: [{name, frac_W_in, to | to_station, "
                "enters}, ...] (turbotrack.engine.bleeds)",
            ),
        },
        ("dp",),
        (),
        _duct_design,
        doc="a duct with a constant total pressure loss fraction",
    )
)


# ============================================================================ burner
def _burner_design(el, c):
    W, Pt, Tt, far = c.st[el.st_in[0]]
    eff, lhv, t4 = el.p["eff"], el.p["LHV_J_kg"], el.p["T_out_K"]
    c.set(el, "eff", eff)
    c.set(el, "dp", el.p["dp"])
    c.set(el, "lhv", lhv)
    if burner(W, Tt, far, 1e-6 * W, eff, lhv)[1] >= t4:
        c.fail(el, f"T_out_K = {t4} K is not above the inlet temperature {Tt:.1f} K")

    def t4_err(wf):
        return burner(W, Tt, far, wf, eff, lhv)[1] - t4

    if t4_err(0.07 * W) < 0.0:
        c.fail(el, f"T_out_K = {t4} K needs a fuel-air ratio above 0.07")
    Wf = brentq(t4_err, 1e-6 * W, 0.07 * W, xtol=1e-14, rtol=1e-15)
    W4, Tt4, far4 = burner(W, Tt, far, Wf, eff, lhv)
    c.set(el, "w_scale", W4)
    _effects_design(el, c, Tt, Pt, eff)
    c.st[el.st_out[0]] = (W4, Pt * (1.0 - el.p["dp"]), Tt4, far4)
    c.x[el.actuator_name] = Wf


register(
    ElementType(
        "burner",
        L.T_BURNER,
        ("in",),
        ("out",),
        {
            "eff": Param("f", 0.5, 1.0, doc="combustion efficiency"),
            "dp": Param("f", 0.0, 0.3, doc="total pressure loss fraction"),
            "fuel": Param(
                "fuel",
                default=None,
                doc='the fuel: a packaged name ("jet-a", "jp-7", "pycycle-jet-a", '
                '"pycycle-jp-7") or {C, H, hf_J_mol}; its heat release follows from its '
                "enthalpy of formation and its products (turbotrack.gas.fuels); instead of "
                "LHV_J_kg",
            ),
            "LHV_J_kg": Param(
                "f",
                1.0e7,
                1.5e8,
                default=None,
                unit="J/kg",
                doc="fuel lower heating value (instead of fuel; 43 MJ/kg where neither is given)",
            ),
            "T_out_K": Param(
                "f",
                900.0,
                2300.0,
                unit="K",
                doc="design exit temperature: sizes the design fuel-air ratio",
            ),
            **SOAK_PARAMS,
        },
        ("eff", "dp", "lhv", "w_scale") + SOAK_PRM,
        (("Wf", "kg/s", "fuel flow"), ("FAR", "-", "exit fuel-air ratio")) + SOAK_OUTPUTS,
        _burner_design,
        actuator=Actuator("Wf", "kg/s", True),
        doc="main burner: fuel flow (an actuator) burnt at a combustion efficiency",
    )
)


# ============================================================================ turbine
def _turbine_scalars(mo, m, Tt, Pt, W, N, pr, eff):
    """Map scalars (s_np, s_wp, s_pr, s_eff) that put the map's design point at pressure ratio pr."""
    wp_m, eff_m, _ = turbine_read_f(map_block(m), 0, mo.np_map_design, mo.pr_map_design)
    s_np = mo.np_map_design * math.sqrt(Tt) / N
    s_wp = W * math.sqrt(Tt) / Pt / wp_m
    return (s_np, s_wp, (mo.pr_map_design - 1.0) / (pr - 1.0), eff / eff_m)


def _turbine_power_need(el, c):
    """The power [W] this turbine delivers at design: the shaft's compressor power and offtake
    over the mechanical efficiency less what its other turbines deliver; None where it gives
    its pressure ratio (``pr``)."""
    sh = el.shaft
    turbs = [t for t in c.arch.elements if t.shaft is sh and t.kind.type == "turbine"]
    free = [t.name for t in turbs if t.p["pr"] is None]
    if len(free) != 1:
        c.fail(
            el,
            f"shaft {sh.name!r} has {len(turbs)} turbines, {len(free)} of them without a "
            "design pr: all but one give pr (the one without closes the power balance)",
        )
    if el.p["pr"] is not None:
        return None
    if turbs[-1] is not el:
        c.fail(el, f"the turbine without pr must be the last of shaft {sh.name!r} in flow order")
    offtake = sh.offtake_W if "offtake" in c.arch.effects else 0.0
    need = (c.comp_power.get(sh.name, 0.0) + offtake) / sh.mech_eff - c.turb_done.get(sh.name, 0.0)
    if need <= 0.0:
        c.fail(el, f"shaft {sh.name!r}: no compressor power left to deliver at design")
    return need


def _turbine_pr_for(el, c, need, W, Pt, Tt, far, eff):
    """The pressure ratio at which the main flow and the cooling flows deliver ``need`` [W]."""
    R, h_in, phi_in = gas_R(far), h(Tt, far), phi(Tt, far)

    def power(pr):
        T_is = T_from_phi(phi_in - R * math.log(pr), far, Tt * pr**-0.25)
        return W * eff * (h_in - h(T_is, far)) + sum(
            f[0] * f[3] for f in design_cooling(el, c, Pt, Pt / pr, eff, check=False)
        )

    if power(50.0) < need:
        c.fail(el, f"no pressure ratio up to 50 delivers the shaft power {need:.0f} W")
    return brentq(lambda pr: power(pr) - need, 1.0 + 1e-9, 50.0, xtol=1e-14, rtol=1e-15)


def _turbine_design_el(el, c):
    mo = c.maps[el.name]
    m = mo.arrays()
    W, Pt, Tt, far = c.st[el.st_in[0]]
    sh = el.shaft
    N = sh.design_rpm
    eff = el.p["eff"]
    need = _turbine_power_need(el, c)
    if need is None or el.inflows:
        pr = el.p["pr"] if need is None else _turbine_pr_for(el, c, need, W, Pt, Tt, far, eff)
        s = _turbine_scalars(mo, m, Tt, Pt, W, N, pr, eff)
    else:
        pr, s = _turbine_design(mo, m, Tt, Pt, far, W, N, need, eff)
    if not (pr > 1.0 and math.isfinite(pr)):
        c.fail(el, f"no pressure ratio delivers the shaft power {need:.0f} W")
    for k, v in zip(("s_np", "s_wp", "s_pr", "s_eff"), s):
        c.set(el, k, v)
    c.set(el, "w_scale", W)
    _effects_design(el, c, Tt, Pt, eff)
    _, Tt_o, Pt_o, dh, *_ = turbine(Tt, Pt, far, N, pr, *s, 0.0, 0.0, map_block(m), 0, 0.0)
    frac = el.p["cooling_frac"] if "cooling" in c.arch.effects else 0.0
    c.set(el, "cool_frac", frac)
    W_o, far_o = W, far
    if frac > 0.0:
        src = c.arch.element(el.p["cooling_from"])
        W_src = c.st[src.st_in[0]][0]
        _, Pc, Tc, farc = c.st[src.st_out[0]]
        if Pc < Pt_o:
            c.fail(
                el,
                f"cooling_from = {src.name!r}: its exit pressure ({Pc / 1e3:.2f} kPa at design) "
                f"is below this turbine's exit pressure ({Pt_o / 1e3:.2f} kPa), where the air "
                "enters: it cannot flow there",
            )
        W_o, Tt_o, far_o = mix_streams(W, Tt_o, far, frac * W_src, Tc, farc)
    P = W * dh
    if el.inflows:
        flows = design_cooling(el, c, Pt, Pt_o, eff)
        P += sum(f[0] * f[3] for f in flows)
        W_o, _, Tt_o, far_o = mix_in(
            W_o, Pt_o, Tt_o, far_o, [(f[0], 0.0, T_after(f), f[2]) for f in flows]
        )
    c.turb_done[sh.name] = c.turb_done.get(sh.name, 0.0) + P
    c.st[el.st_out[0]] = (W_o, Pt_o, Tt_o, far_o)
    c.x[el.unknown_name] = pr


def T_after(f):
    """Temperature of a cooling flow (W, Tt, FAR, specific work) after its work."""
    return T_from_h(h(f[1], f[2]) - f[3], f[2], f[1])


register(
    ElementType(
        "turbine",
        L.T_TURBINE,
        ("in",),
        ("out",),
        {
            "map": Param("s", doc="turbine map: a packaged name or a file path"),
            "eff": Param("f", 0.5, 0.99, doc="design adiabatic efficiency"),
            "pr": Param(
                "f",
                1.01,
                20.0,
                default=None,
                doc="design pressure ratio; on a shaft with several turbines all but the last "
                "give it (the last closes the shaft's power balance)",
            ),
            "cooling_from": Param(
                "s",
                default=None,
                doc="the compressor whose exit supplies its cooling air (effect 'cooling')",
            ),
            "cooling_frac": Param(
                "f",
                0.0,
                0.3,
                default=0.0,
                doc="cooling air, a fraction of that compressor's flow; it mixes in at this "
                "turbine's exit (does no work here, does in the turbines downstream)",
            ),
            **REYNOLDS_PARAMS,
            **SOAK_PARAMS,
        },
        ("s_np", "s_wp", "s_pr", "s_eff", "w_scale", "cool_frac")
        + REYNOLDS_PRM
        + SOAK_PRM
        + MS_PRM,
        (
            ("PR", "-", "total pressure ratio (inlet/exit)"),
            ("eff", "-", "adiabatic efficiency"),
            ("Np", "%", "map corrected speed"),
            ("pwr", "W", "power delivered"),
            ("Wmap", "kg/s", "flow the map passes"),
            ("offmap", "-", "off-map code (0 on the map)"),
            ("Wcool", "kg/s", "cooling air mixed in at its exit"),
            ("RNI", "-", "Reynolds number index of its inlet (0 where its correction is off)"),
        )
        + SOAK_OUTPUTS,
        _turbine_design_el,
        unknown=Unknown("pr", "-", 1.001, 20.0),
        residual="flow",
        turbomachine="turbine",
        doc="a turbine on its scaled map; its design pressure ratio delivers its shaft's power",
    )
)


# ============================================================================ mixer
def _mixer_design(el, c):
    W1, Pt1, Tt1, far1 = c.st[el.st_in[0]]
    W2, Pt2, Tt2, far2 = c.st[el.st_in[1]]
    mach = el.p["core_mach"]
    areas = (el.p["A_core_m2"], el.p["A_bypass_m2"])
    if (mach is None) == (areas == (None, None)) or (None in areas and areas != (None, None)):
        c.fail(
            el,
            "give either core_mach (the areas are sized) or both A_core_m2 and "
            'A_bypass_m2 (then a splitter upstream has BPR = "mixer")',
        )
    if mach is not None:

        def mach_err(ts):
            return static_from_total(Tt1, Pt1, far1, ts)[3] - mach

        Ts1 = brentq(mach_err, 0.5 * Tt1, Tt1 * (1.0 - 1e-9), xtol=1e-12, rtol=1e-15)
        Ps1, V1, flux1, _ = static_from_total(Tt1, Pt1, far1, Ts1)
        A1 = W1 / flux1
        if Ps1 >= Pt2:
            c.fail(
                el,
                f"core_mach = {mach}: the core static pressure at the mixer ({Ps1:.0f} Pa) "
                f"is not below the bypass total pressure ({Pt2:.0f} Pa); the streams cannot "
                "be matched (lower the fan pressure ratio or raise core_mach)",
            )
        R = gas_R(far2)
        Ts2 = T_from_phi(phi(Tt2, far2) + R * math.log(Ps1 / Pt2), far2, Tt2)
        Ps2, V2, flux2, M2 = static_from_total(Tt2, Pt2, far2, Ts2)
        if M2 >= 1.0:
            c.fail(el, "the bypass stream at the mixer would be supersonic")
        A2 = W2 / flux2
        mismatch = 0.0
    else:
        # given areas: the static states they give; the mismatch is what BPR = "mixer" zeroes
        A1, A2 = areas
        Ps1, V1, M1, x1 = subsonic_static(W1, A1, Tt1, Pt1, far1)
        Ps2, V2, M2, x2 = subsonic_static(W2, A2, Tt2, Pt2, far2)
        mismatch = (Ps2 - Ps1) / Ps1 + x2 - x1
    c.set(el, "A_core", A1)
    c.set(el, "A_bypass", A2)
    c.set(el, "ps_scale", Ps1)
    W6, Tt6, Pt6, far6, *_ = mixer(W1, Tt1, far1, Ps1, V1, A1, W2, Tt2, far2, Ps2, V2, A2)
    c.st[el.st_out[0]] = (W6, Pt6, Tt6, far6)
    c.extra[el.name] = {"A_core": A1, "A_bypass": A2, "A_out": A1 + A2, "ps_mismatch": mismatch}


register(
    ElementType(
        "mixer",
        L.T_MIXER,
        ("core", "bypass"),
        ("out",),
        {
            "core_mach": Param(
                "f",
                0.05,
                0.9,
                default=None,
                doc="core entry Mach number at design; the bypass entry area follows from "
                "equal static pressures",
            ),
            "A_core_m2": Param(
                "f",
                1e-4,
                100.0,
                default=None,
                unit="m^2",
                doc="core entry area (instead of core_mach; with A_bypass_m2)",
            ),
            "A_bypass_m2": Param(
                "f",
                1e-4,
                100.0,
                default=None,
                unit="m^2",
                doc="bypass entry area (instead of core_mach; with A_core_m2)",
            ),
        },
        ("A_core", "A_bypass", "ps_scale"),
        (
            ("Ps{core}", "Pa", "static pressure of the core stream at the mixer entry"),
            ("Ps{bypass}", "Pa", "static pressure of the bypass stream at the mixer entry"),
            ("M{core}", "-", "core entry Mach number"),
            ("M{bypass}", "-", "bypass entry Mach number"),
            ("M{out}", "-", "mixed-stream Mach number"),
            ("Ps{out}", "Pa", "mixed-stream static pressure"),
            ("V{core}", "m/s", "core entry velocity"),
            ("V{bypass}", "m/s", "bypass entry velocity"),
            ("V{out}", "m/s", "mixed-stream velocity"),
        ),
        _mixer_design,
        residual="ps",
        doc="constant-area complete mixing (mass, energy, momentum); residual: equal entry static "
        "pressures",
    )
)


# ============================================================================ afterburner
def _ab_design(el, c):
    W, Pt, Tt, far = c.st[el.st_in[0]]
    for b in c.arch.elements_of("burner"):
        if el.p["T_max_K"] <= b.p["T_out_K"]:
            c.fail(
                el,
                f"T_max_K = {el.p['T_max_K']} K is not above T_out_K = "
                f"{b.p['T_out_K']} K of the burner {b.name!r}: a lit afterburner would cool "
                "the gas (allowed: above T_out_K, up to 2400 K)",
            )
    c.set(el, "dp", el.p["dp_dry"])
    c.set(el, "eff", el.p["eff"])
    c.set(el, "lhv", el.p["LHV_J_kg"])
    c.set(el, "T_max", el.p["T_max_K"])
    c.st[el.st_out[0]] = (W, Pt * (1.0 - el.p["dp_dry"]), Tt, far)
    c.x[el.actuator_name] = 0.0


register(
    ElementType(
        "afterburner",
        L.T_AFTERBURNER,
        ("in",),
        ("out",),
        {
            "dp_dry": Param("f", 0.0, 0.3, doc="unlit total pressure loss fraction"),
            "eff": Param("f", 0.5, 1.0, doc="combustion efficiency"),
            "fuel": Param(
                "fuel",
                default=None,
                doc='the fuel: a packaged name ("jet-a", "jp-7", "pycycle-jet-a", '
                '"pycycle-jp-7") or {C, H, hf_J_mol}; its heat release follows from its '
                "enthalpy of formation and its products (turbotrack.gas.fuels); instead of "
                "LHV_J_kg",
            ),
            "LHV_J_kg": Param(
                "f",
                1.0e7,
                1.5e8,
                default=None,
                unit="J/kg",
                doc="fuel lower heating value (instead of fuel; 43 MJ/kg where neither is given)",
            ),
            "T_max_K": Param(
                "f", 1000.0, 2400.0, unit="K", doc="maximum exit temperature (control)"
            ),
        },
        ("dp", "eff", "lhv", "T_max"),
        (("Wf", "kg/s", "afterburner fuel flow"),),
        _ab_design,
        actuator=Actuator("Wfab", "kg/s", False),
        doc="afterburner, unlit at design; lit, a Rayleigh heat-addition loss at the inlet Mach "
        "number (of the mixer upstream, if any) adds to the dry loss",
    )
)


# ============================================================================ nozzle
def _nozzle_design(el, c):
    W, Pt, Tt, far = c.st[el.st_in[0]]
    cv = el.p["cv"]
    Pamb = c.fc[L.FC_PS]
    c.set(el, "cv", cv)
    c.set(el, "w_scale", W)
    if el.p["kind"] == "convergent":
        A8 = W / nozzle_convergent(Tt, Pt, far, 1.0, Pamb, cv)[0]
        A9 = A8
    else:
        Ps_s, _, flux_s, _ = static_from_total(Tt, Pt, far, sonic_temperature(Tt, far))
        A8 = W / flux_s
        if Ps_s <= Pamb:
            A9 = A8  # not choked at design: a convergent nozzle in effect
        else:
            R = gas_R(far)
            Ts9 = T_from_phi(phi(Tt, far) + R * math.log(Pamb / Pt), far, Tt * (Pamb / Pt) ** 0.25)
            A9 = W / static_from_total(Tt, Pt, far, Ts9)[2]
    c.set(el, "A_fixed", A8)
    c.set(el, "A_exit", A9)
    c.st[el.st_out[0]] = (W, Pt, Tt, far)
    if el.actuator_name:
        c.x[el.actuator_name] = A8
    c.extra[el.name] = {"A_throat": A8, "A_exit": A9}


register(
    ElementType(
        "nozzle",
        L.T_NOZZLE,
        ("in",),
        ("out",),
        {
            "kind": Param(
                "c",
                default="convergent",
                choices=("convergent", "convergent-divergent"),
                doc="convergent, or convergent-divergent (exit area sized for full expansion "
                "to ambient at design, kept off design)",
            ),
            "area": Param(
                "c",
                default="variable",
                choices=("variable", "fixed"),
                doc="throat area: an actuator (variable, A8) or fixed at its design value",
            ),
            "cv": Param("f", 0.8, 1.0, default=0.98, doc="velocity coefficient"),
        },
        ("cv", "w_scale", "A_fixed", "A_exit"),
        (
            ("A{out}", "m^2", "throat area"),
            ("Ps{out}", "Pa", "static pressure at the throat"),
            ("V{out}", "m/s", "jet velocity at the throat (actual for a convergent nozzle)"),
            ("choked", "-", "1 if the throat is choked"),
            ("Wcap", "kg/s", "flow the throat passes"),
            ("Fg", "N", "gross thrust of this nozzle"),
            ("Ps_exit", "Pa", "static pressure at the exit"),
            ("V_exit", "m/s", "actual exit velocity"),
            ("M_exit", "-", "exit Mach number (convergent-divergent)"),
        ),
        _nozzle_design,
        residual="flow",
        actuator=Actuator("A8", "m^2", True, param="area"),
        doc="convergent or convergent-divergent nozzle sized to pass the design flow; gross thrust "
        "includes the pressure term",
    )
)
