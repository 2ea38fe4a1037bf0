"""The benchmark's cases: what each suite runs, as data.

A case is one flight condition and manoeuvre (and, for the ``faults`` and ``effects`` suites, one
fault or one effect); an evaluation runs every case of its suites on every engine of the fleet
(``paper`` and ``effects`` cases on their one nominal engine). Every case ends on a settled
steady window (its last :data:`SETTLED_WINDOW_S`), the steady error's window.

- ``fleet``: :data:`FLEET_CONDITIONS`, from a sea-level hot day to 12 km, Ma 1.5 and a low-power
  descent: steady holds (a health step of :data:`STEP_FRACTION` times B1's wear pattern at
  :data:`STEP_T`, the t90's step), a PLA transient, a Mach sweep and an altitude sweep;
- ``faults``: sensor faults (bias, drift, stuck, dropout) and an abrupt component fault on fleet
  engines at two conditions (the stuck sensor with a throttle pull-back after it: stuck in a
  steady hold it is undetectable in principle, :data:`STUCK_DELAY_S`);
- ``effects``: each effect of the real engine that the onboard model (``--onboard``) leaves
  out, alone, added to what the model knows (study B8's comparison), on the nominal engine at
  B8's two conditions through a PLA excursion;
- ``paper``: the paper's run sets P1, P2, P5, P6 (study/paper.py), ideal and realistic.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ScenarioError

CASE_SUITES = ("paper", "fleet", "effects", "faults")
DURATION_S = 6.0  # fleet and faults cases [s]
SETTLED_WINDOW_S = 1.0  # the settled steady window: the last second of a case [s]
STEP_T = 3.0  # the health step of the steady holds, and the faults' onset [s]
STEP_FRACTION = 0.25  # the step: this fraction of B1's wear pattern, on every engine


@dataclass(frozen=True)
class BenchmarkCase:
    """One case: ``id`` (unique), its suite, a label, the run length [s] and profiles
    (``pla_deg``, ``alt_m``, ``mach``: a number or [[t_s, value], ...]; ``dT_K`` a number), the
    health step time (None: no step), the sensor fault or component fault (``fault``: a
    ``[[sensors.faults]]`` table or ``{"health": name, "delta": d}``), the one effect of the real
    engine (``effect``), the paper experiment (``paper``: (setting, id)), and whether it is drawn
    on every engine of the fleet (``fleet``)."""

    id: str
    suite: str
    label: str
    duration_s: float = DURATION_S
    profiles: dict = field(default_factory=dict)
    step_t: float | None = None
    fault: dict | None = None
    effect: str | None = None
    paper: tuple | None = None
    fleet: bool = True

    @property
    def steady_window(self) -> tuple:
        return (self.duration_s - SETTLED_WINDOW_S, self.duration_s)


def _hold(cid, label, alt, mach, pla, dT=0.0):
    prof = {"pla_deg": pla, "alt_m": alt, "mach": mach}
    if dT:
        prof["dT_K"] = dT
    return BenchmarkCase(cid, "fleet", label, profiles=prof, step_t=STEP_T)


#: the fleet suite's flight conditions
FLEET_CONDITIONS = (
    _hold(
        "sl_hot_day", "sea level, static, ISA+20 K, PLA 70 (hot-day take-off)", 0.0, 0.0, 70.0, 20.0
    ),
    _hold("sl_takeoff", "sea level, Ma 0.25, PLA 70 (take-off roll)", 0.0, 0.25, 70.0),
    _hold("climb_4km", "4 km, Ma 0.5, PLA 70 (climb)", 4000.0, 0.5, 70.0),
    _hold("cruise_8km", "8 km, Ma 0.8, PLA 62 (cruise)", 8000.0, 0.8, 62.0),
    _hold("cruise_11km", "11 km, Ma 0.85, PLA 60 (high cruise)", 11000.0, 0.85, 60.0),
    _hold("super_12km", "12 km, Ma 1.5, PLA 70 (supersonic)", 12000.0, 1.5, 70.0),
    _hold("descent_6km", "6 km, Ma 0.6, PLA 35 (low-power descent)", 6000.0, 0.6, 35.0),
    BenchmarkCase(
        "pla_transient",
        "fleet",
        "sea level, static: PLA 70 -> 45 -> 70",
        profiles={
            "pla_deg": [[0.0, 70.0], [1.5, 70.0], [2.0, 45.0], [3.0, 45.0], [3.5, 70.0]],
            "alt_m": 0.0,
            "mach": 0.0,
        },
    ),
    BenchmarkCase(
        "mach_sweep",
        "fleet",
        "8 km, PLA 65: Ma 0.6 -> 0.9 over 3 s",
        profiles={"pla_deg": 65.0, "alt_m": 8000.0, "mach": [[0.0, 0.6], [1.5, 0.6], [4.5, 0.9]]},
    ),
    BenchmarkCase(
        "alt_sweep",
        "fleet",
        "Ma 0.7, PLA 65: 5 -> 6 km over 3 s",
        profiles={
            "pla_deg": 65.0,
            "alt_m": [[0.0, 5000.0], [1.5, 5000.0], [4.5, 6000.0]],
            "mach": 0.7,
        },
    ),
)

_FAULT_CONDITIONS = (
    ("sl", "sea level, static, PLA 70", {"pla_deg": 70.0, "alt_m": 0.0, "mach": 0.0}),
    ("cruise", "8 km, Ma 0.8, PLA 62", {"pla_deg": 62.0, "alt_m": 8000.0, "mach": 0.8}),
)
_FAULTS = (
    ("T5_bias", "T5 bias +3 %", {"sensor": "T5", "kind": "bias", "t_s": STEP_T, "value": 0.03}),
    (
        "P3_drift",
        "P3 drift +1 %/s",
        {"sensor": "P3", "kind": "drift", "t_s": STEP_T, "value": 0.01},
    ),
    (
        "N2_stuck",
        "N2 stuck, then PLA -10 deg",
        {"sensor": "N2", "kind": "stuck", "t_s": STEP_T},
    ),
    ("T5_dropout", "T5 dropout", {"sensor": "T5", "kind": "dropout", "t_s": STEP_T}),
    ("hpt_step", "HPT efficiency -2 % (abrupt)", {"health": "hpt_eff", "delta": -0.02}),
)
#: the throttle manoeuvre after a stuck sensor [s, deg]: a sensor stuck at its reading in a
#: steady hold reads what it would have read (to its noise) until the engine moves, so no
#: screening can see it there; the stuck case pulls PLA back by this much over
#: STUCK_MANOEUVRE_S, starting STUCK_DELAY_S after the onset, and holds it to the end
STUCK_DELAY_S = 0.5
STUCK_MANOEUVRE_S = 0.5
STUCK_PLA_STEP_DEG = -10.0


def stuck_pla_profile(pla: float, t_s: float) -> list:
    """The PLA profile [[t [s], PLA [deg]], ...] of a hold at ``pla`` [deg] with the
    throttle manoeuvre after a sensor stuck at ``t_s`` [s] (see :data:`STUCK_DELAY_S`)."""
    t1 = float(t_s) + STUCK_DELAY_S
    return [[0.0, pla], [t1, pla], [t1 + STUCK_MANOEUVRE_S, pla + STUCK_PLA_STEP_DEG]]


def _fault_profiles(prof: dict, fault: dict) -> dict:
    """A faults case's profiles: the condition's, with the throttle manoeuvre after a stuck
    sensor (:func:`stuck_pla_profile`)."""
    if fault.get("kind") != "stuck":
        return dict(prof)
    return {**prof, "pla_deg": stuck_pla_profile(float(prof["pla_deg"]), fault["t_s"])}


FAULT_CASES = tuple(
    BenchmarkCase(
        f"{fid}_{cid}",
        "faults",
        f"{flab}, {clab}",
        profiles=_fault_profiles(prof, f),
        step_t=STEP_T if "health" in f else None,
        fault=f,
    )
    for cid, clab, prof in _FAULT_CONDITIONS
    for fid, flab, f in _FAULTS
)

#: the effects suite's conditions (study B8's), through a PLA 70 -> 50 -> 70 excursion
_B8_PLA = [[0.0, 70.0], [2.0, 70.0], [2.5, 50.0], [4.0, 50.0], [4.5, 70.0]]
EFFECT_CONDITIONS = (("H0_M0", "sea level, static", 0.0, 0.0), ("H5_M1", "5 km, Ma 1", 5000.0, 1.0))
PAPER_RUNS = ("P1", "P2", "P5", "P6")
PAPER_SETTINGS = ("ideal", "realistic")


def effect_cases(effects) -> tuple:
    """The effects suite's cases for the real engine's configured ``effects``."""
    return tuple(
        BenchmarkCase(
            f"{fx}_{cid}",
            "effects",
            f"{fx} alone, {clab}",
            duration_s=8.0,
            profiles={"pla_deg": _B8_PLA, "alt_m": alt, "mach": mach},
            effect=fx,
            fleet=False,
        )
        for fx in effects
        for cid, clab, alt, mach in EFFECT_CONDITIONS
    )


def paper_cases(quick: bool) -> tuple:
    """The paper suite's cases (their scenarios are study/paper.py's; the duration is that
    of the quick or full run sets)."""
    dur = {"P1": 10.0, "P2": 10.0, "P5": 20.0, "P6": 10.0} if quick else {}
    out = []
    for setting in PAPER_SETTINGS:
        for p in PAPER_RUNS:
            out.append(
                BenchmarkCase(
                    f"{setting}_{p}",
                    "paper",
                    f"paper {p}, {setting} setting",
                    duration_s=dur.get(p, 70.0 if p == "P5" else 30.0),
                    paper=(setting, p),
                    fleet=False,
                )
            )
    return tuple(out)


#: the cases of --quick per suite (ids)
QUICK_CASES = {
    "fleet": ("sl_hot_day", "descent_6km", "pla_transient"),
    "faults": ("T5_bias_sl", "hpt_step_sl"),
    "effects": ("heat_soak_H0_M0", "sensor_bias_H0_M0"),  # unknown to every onboard model
    "paper": ("ideal_P1", "realistic_P1"),
}


def suite_cases(suite: str, quick: bool = False, effects=()) -> tuple:
    """The cases of ``suite`` (the --quick subset with ``quick``); ``effects``: the real
    engine's configured effects (the effects suite)."""
    if suite == "fleet":
        cases = FLEET_CONDITIONS
    elif suite == "faults":
        cases = FAULT_CASES
    elif suite == "effects":
        cases = effect_cases(effects)
    elif suite == "paper":
        cases = paper_cases(quick)
    else:
        raise ScenarioError(f"suite = {suite!r} must be one of {', '.join(CASE_SUITES)}")
    if quick:
        cases = tuple(c for c in cases if c.id in QUICK_CASES[suite]) or cases[:2]
    return cases


__all__ = [
    "BenchmarkCase",
    "CASE_SUITES",
    "FLEET_CONDITIONS",
    "FAULT_CASES",
    "suite_cases",
    "stuck_pla_profile",
    "STEP_FRACTION",
]
