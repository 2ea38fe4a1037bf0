"""Bleed ports and the flows they feed: parsing and linking (the cycle in engine/cycle.py).

A compressor or a duct lists its bleed ports (``bleeds = [{...}, ...]``). Each port takes a
fraction of the element's *inlet* mass flow; on a compressor it leaves between stages, at a
fraction of the element's total-pressure rise and of its specific work (enthalpy rise), on a duct
at the duct's exit state. A port's air goes

- overboard (``to = "overboard"``, the default);
- to a turbine's cooling (``to = "<turbine>"``), entering where the turbine's expansion still has
  the fraction ``enters`` of its total-pressure drop ahead of it: ``"inlet"`` (1, non-chargeable:
  it expands through the whole turbine and does work there) or ``"exit"`` (0, chargeable: it
  mixes in after the rotor and works only downstream), or a number in between;
- into a named station (``to_station = "<station>"``): mixed into that stream at its total
  pressure, where the element fed by the station takes it in.

Each port is a station of its own, ``<element>_<port>`` (its W, Pt, Tt, FAR are outputs). At the
design point a port whose pressure is below the pressure where it enters is a definition error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import layout as L
from ..errors import EngineDefinitionError
from ..gas.thermo import T_from_h, T_from_phi, gas_R, h, phi

PORT_FIELDS = {
    "name": "the port's name (an identifier; its station is <element>_<name>)",
    "frac_W_in": "its flow, a fraction of the element's inlet mass flow [0, 0.5]",
    "frac_Pt_rise": "compressor: where it leaves, a fraction of the element's total-pressure rise "
    "(0 inlet, 1 exit; default 1)",
    "frac_work": "compressor: the fraction of the element's specific work (enthalpy rise) its air "
    "has received (0 inlet, 1 exit; default 1)",
    "to": '"overboard" (default) or the name of the turbine it cools',
    "enters": 'turbine cooling: "inlet" (non-chargeable), "exit" (chargeable) or the fraction of '
    "the turbine's total-pressure drop still ahead of it where it enters (1 inlet, 0 exit)",
    "to_station": "instead of to: the station into whose stream it is mixed",
    "schedule": "compressor, instead of frac_W_in: [[x, frac_W_in], ...], its flow fraction "
    "against x (schedule_on), 2 to 8 rows, linear between rows, held beyond the ends (a "
    "variable bleed valve)",
    "schedule_on": "the schedule's variable x: \"Nc\" (default), the compressor's corrected "
    'speed (a fraction of its design value), or "rline", its map R-line (1 the surge line)',
}
SCHEDULE_ON = {"Nc": 0.0, "rline": 1.0}
PORT_PRM_NAMES = (
    ("frac_W_in", "frac_Pt_rise", "frac_work", "nc_design", "n_schedule")
    + tuple(f"nc{k}" for k in range(L.PORT_SCHED_MAX))
    + tuple(f"frac{k}" for k in range(L.PORT_SCHED_MAX))
    + ("schedule_on",)
)
MAX_PORTS = 8  # ports of one element, and inflows of one element
# element types whose inlet stream can take a port's air (to_station): not a compressor (the
# first one sets the flow), not a mixer's second inlet
RECEIVERS = ("duct", "burner", "nozzle", "splitter", "afterburner")


@dataclass
class Port:
    """One bleed port (fractions as in the module docstring)."""

    name: str
    owner: object  # the Element it leaves
    station: str  # its station name
    frac_W_in: float
    frac_Pt_rise: float
    frac_work: float
    to: str  # "overboard" or an element name
    to_station: str | None
    enters: float  # turbine cooling: fraction of the turbine's Pt drop ahead of it
    schedule: tuple | None = None  # ((x, frac_W_in), ...)
    schedule_on: str = "Nc"  # its x: "Nc" (corrected speed, fraction of design) or "rline"
    row: int = -1  # its row in the port table of tab


def _err(src, msg):
    raise EngineDefinitionError(f"{src}: {msg}")


def _frac(src, where, v, lo, hi):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _err(src, f"{where} must be a number, got {v!r}")
    if not lo <= v <= hi:
        _err(src, f"{where} = {v!r} is outside the allowed range [{lo}, {hi}]")
    return float(v)


def _enters(src, where, v):
    if v in ("inlet", "exit"):
        return 1.0 if v == "inlet" else 0.0
    if isinstance(v, str):
        _err(src, f'{where} = {v!r} is not "inlet", "exit" or a number in [0, 1]')
    return _frac(src, where, v, 0.0, 1.0)


def _schedule(src, where, v, on):
    rows = v if isinstance(v, list) else None
    if (
        rows is None
        or not 2 <= len(rows) <= L.PORT_SCHED_MAX
        or not all(isinstance(r, list) and len(r) == 2 for r in rows)
    ):
        _err(src, f"{where} must be 2 to {L.PORT_SCHED_MAX} rows [{on}, frac_W_in], got {v!r}")
    hi = 2.0 if on == "Nc" else 10.0
    xs = [_frac(src, f"{where} {on}", r[0], 0.0, hi) for r in rows]
    ys = [_frac(src, f"{where} frac_W_in", r[1], 0.0, 0.5) for r in rows]
    if any(b <= a for a, b in zip(xs, xs[1:])):
        _err(src, f"{where}: the values of {on} must increase strictly, got {xs}")
    return tuple(zip(xs, ys))


def _destination(src, w, t):
    """(to, to_station) of a port table, checked."""
    if "to" in t and "to_station" in t:
        _err(src, f"{w}: give to or to_station, not both")
    to = t.get("to", "overboard")
    if not isinstance(to, str) or not (to == "overboard" or to.isidentifier()):
        _err(src, f'{w}: to must be "overboard" or a turbine name, got {to!r}')
    st = t.get("to_station")
    if st is not None and (not isinstance(st, str) or not st or " " in st):
        _err(src, f"{w}: to_station must be a station name, got {st!r}")
    if "enters" in t and (to == "overboard" or st is not None):
        _err(src, f"{w}: enters applies to turbine cooling (to = a turbine) only")
    return to, st


def _parse_port(src, where, i, t, allowed, names):
    w = f"{where} #{i + 1}"
    for k in t:
        if k not in allowed:
            _err(src, f"{w}: unknown field {k!r} (allowed: {', '.join(sorted(allowed))})")
    name = t.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        _err(src, f"{w}: name must be an identifier, got {name!r}")
    if name in names:
        _err(src, f"{where}: port {name!r} is defined twice")
    names.add(name)
    w = f"{where} {name!r}"
    if ("frac_W_in" in t) == ("schedule" in t):
        _err(src, f"{w}: give frac_W_in ({PORT_FIELDS['frac_W_in']}) or schedule, one of them")
    on = t.get("schedule_on", "Nc")
    if not isinstance(on, str) or on not in SCHEDULE_ON:
        _err(src, f'{w}: schedule_on = {on!r} is not "Nc" or "rline"')
    if "schedule_on" in t and "schedule" not in t:
        _err(src, f"{w}: schedule_on applies to a port with a schedule")
    sched = _schedule(src, f"{w}: schedule", t["schedule"], on) if "schedule" in t else None
    to, st = _destination(src, w, t)
    fw = sched[-1][1] if sched else _frac(src, f"{w}: frac_W_in", t["frac_W_in"], 0.0, 0.5)
    return {
        "name": name,
        "frac_W_in": fw,
        "schedule": sched,
        "schedule_on": on,
        "frac_Pt_rise": _frac(src, f"{w}: frac_Pt_rise", t.get("frac_Pt_rise", 1.0), 0, 1),
        "frac_work": _frac(src, f"{w}: frac_work", t.get("frac_work", 1.0), 0.0, 1.0),
        "to": to,
        "to_station": st,
        "enters": _enters(src, f"{w}: enters", t.get("enters", "exit")),
    }


def parse_ports(src, where, v, compressor: bool) -> tuple:
    """The checked port list of one element (a tuple of field dicts; linked later)."""
    if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
        _err(src, f"{where} must be a list of tables {{name = ..., frac_W_in = ...}}, got {v!r}")
    if len(v) > MAX_PORTS:
        _err(src, f"{where}: {len(v)} ports (at most {MAX_PORTS})")
    allowed = set(PORT_FIELDS) - (
        set() if compressor else {"frac_Pt_rise", "frac_work", "schedule", "schedule_on"}
    )
    names = set()
    return tuple(_parse_port(src, where, i, t, allowed, names) for i, t in enumerate(v))


def _receiver(src, w, port, elements, fed_by, by_name):
    """The element that takes a port's air in (None: overboard)."""
    if port.to_station is not None:
        recv = fed_by.get(port.to_station)
        if recv is None or recv.kind.type not in RECEIVERS:
            _err(
                src,
                f"{w}: to_station = {port.to_station!r} must be a station that feeds "
                f"a {', '.join(RECEIVERS)} (its stream takes the air in)",
            )
        if recv.st_in[0] != port.to_station:
            _err(src, f"{w}: to_station = {port.to_station!r} is not a first inlet")
        return recv
    if port.to == "overboard":
        return None
    t = by_name.get(port.to)
    if t is None or t.kind.type != "turbine":
        turbs = [x.name for x in elements if x.kind.type == "turbine"]
        _err(
            src,
            f"{w}: to = {port.to!r} is not a turbine (turbines: {', '.join(turbs)}; "
            'or "overboard", or to_station)',
        )
    return t


def _check_counts(src, e):
    if len(e.inflows) > MAX_PORTS:
        _err(src, f"element {e.name!r}: {len(e.inflows)} bleed inflows (at most {MAX_PORTS})")
    taken = sum(max(y for _, y in pt.schedule) if pt.schedule else pt.frac_W_in for pt in e.ports)
    if taken > 0.5:
        _err(src, f"element {e.name!r}: its bleed ports take {taken:g} of its flow (at most 0.5)")


def link_ports(elements, src) -> None:
    """Make the Port objects of every element (``e.ports``) and hand each to the element that
    takes its air (``e.inflows``; turbine cooling, or the element fed by ``to_station``)."""
    by_name = {e.name: e for e in elements}
    fed_by = {s: e for e in elements for s in e.st_in}
    stations = {s for e in elements for s in (*e.st_in, *e.st_out)}
    for e in elements:
        e.ports, e.inflows = [], []
    for e in elements:
        for d in e.p.get("bleeds") or ():
            st = f"{e.name}_{d['name']}"
            if st in stations:
                _err(src, f"element {e.name!r}: bleed port {d['name']!r}: station {st!r} exists")
            stations.add(st)
            port = Port(owner=e, station=st, **d)
            e.ports.append(port)
            w = f"element {e.name!r}: bleed port {d['name']!r}"
            recv = _receiver(src, w, port, elements, fed_by, by_name)
            if recv is not None:
                recv.inflows.append(port)
    for e in elements:
        _check_counts(src, e)


# ---------------------------------------------------------------- design walk (engine/design.py)
def design_ports(el, c, W, Pt, Pt_o, h_in, dh, Tt_o, far):
    """Size the ports of ``el`` at design: fill their prm slots and their stations (inlet flow
    W, inlet and exit Pt, inlet enthalpy h_in, specific work dh, exit Tt_o). Returns (the flow
    they take, the power their air does not absorb: sum W_b (1 - frac_work) dh)."""
    taken = saved = 0.0
    for k, pt in enumerate(el.ports):
        o = el.xpo + L.N_PORT_PRM * k
        frac = pt.frac_W_in
        c.prm[o : o + 3] = [frac, pt.frac_Pt_rise, pt.frac_work]
        if pt.schedule:
            mo = c.maps[el.name]
            c.prm[o + L.PORT_NC] = mo.nc_map_design
            c.prm[o + L.PORT_NS] = len(pt.schedule)
            for j, (x, y) in enumerate(pt.schedule):
                c.prm[o + L.PORT_X0 + j] = x
                c.prm[o + L.PORT_Y0 + j] = y
            c.prm[o + L.PORT_VAR] = SCHEDULE_ON[pt.schedule_on]
            # at design: its design speed, or the map's design R-line
            x_d = 1.0 if pt.schedule_on == "Nc" else mo.rline_design
            frac = float(np.interp(x_d, *zip(*pt.schedule)))
        Wb = frac * W
        Pb = Pt + pt.frac_Pt_rise * (Pt_o - Pt)
        Tb = Tt_o if pt.frac_work == 1.0 else T_from_h(h_in + pt.frac_work * dh, far, Tt_o)
        c.st[pt.station] = (Wb, Pb, Tb, far)
        taken += Wb
        saved += Wb * (1.0 - pt.frac_work) * dh
    return taken, saved


def _check_pressure(el, c, pt, P_at, where):
    Pb = c.st[pt.station][1]
    if Pb < P_at:
        c.fail(
            el,
            f"bleed port {pt.owner.name}.{pt.name} ({Pb / 1e3:.2f} kPa at design) is below the "
            f"pressure where it enters {where} ({P_at / 1e3:.2f} kPa): its air cannot flow there "
            "(take it from a later stage, a higher frac_Pt_rise, or let it enter later)",
        )


def design_mix(el, c):
    """The inlet stream of ``el`` with its ports' air mixed in (to_station), at design: checks
    the pressures, fills the inflow prm slots and returns the mixed station tuple."""
    W, Pt, Tt, far = c.st[el.st_in[0]]
    for k, pt in enumerate(el.inflows):
        c.prm[el.xpo + L.N_PORT_PRM * len(el.ports) + k] = 0.0
        _check_pressure(el, c, pt, Pt, f"station {el.st_in[0]!r}")
    return mix_in(W, Pt, Tt, far, [c.st[pt.station] for pt in el.inflows])


def mix_in(W, Pt, Tt, far, streams):
    """Stream (W, Pt, Tt, FAR) with ``streams`` mixed in at its total pressure (mass, energy and
    fuel conserved), as the compiled cycle does it."""
    fuel = W * far / (1.0 + far)
    H = W * h(Tt, far)
    for Wc, _, Tc, fc in streams:
        W += Wc
        fuel += Wc * fc / (1.0 + fc)
        H += Wc * h(Tc, fc)
    far_m = fuel / (W - fuel)
    return (W, Pt, T_from_h(H / W, far_m, Tt), far_m)


def cooling_work(Tc, Pc_at, Pt_o, farc, eff):
    """Specific work [J/kg] of cooling air at Tc entering at pressure Pc_at and expanding to the
    turbine exit pressure Pt_o at the turbine's efficiency eff."""
    if Pc_at <= Pt_o:
        return 0.0
    R = gas_R(farc)
    guess = Tc * math.sqrt(math.sqrt(Pt_o / Pc_at))  # (Pt_o / Pc_at) ** 0.25 without a pow
    T_is = T_from_phi(phi(Tc, farc) - R * math.log(Pc_at / Pt_o), farc, guess)
    return eff * (h(Tc, farc) - h(T_is, farc))


def design_cooling(el, c, Pt, Pt_o, eff, check=True):
    """Turbine ``el`` at design: fill its inflows' entry fractions, check their pressures;
    returns [(W, Tt, FAR, specific work)] of its cooling flows."""
    flows = []
    for k, pt in enumerate(el.inflows):
        c.prm[el.xpo + L.N_PORT_PRM * len(el.ports) + k] = pt.enters
        P_at = Pt_o + pt.enters * (Pt - Pt_o)
        where = "at the inlet of" if pt.enters == 1.0 else "into"
        if check:
            _check_pressure(el, c, pt, P_at, f"{where} turbine {el.name!r}")
        Wc, Pc, Tc, fc = c.st[pt.station]
        flows.append((Wc, Tc, fc, cooling_work(Tc, P_at, Pt_o, fc, eff)))
    return flows
