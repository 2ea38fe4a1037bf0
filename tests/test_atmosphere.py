"""Tests of turbotrack.atmosphere: ISA table values, offsets, totals, validation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from turbotrack import gas
from turbotrack.atmosphere import FlightCondition, flight_condition, isa, total_conditions
from turbotrack.errors import EnvelopeError


@pytest.mark.parametrize(
    "alt, T_ref, P_ref",
    [
        (0.0, 288.15, 101325.0),
        (5000.0, 255.65, 54019.9),
        (11000.0, 216.65, 22632.0),
        (20000.0, 216.65, 5474.9),
    ],
)
def test_isa_table(alt, T_ref, P_ref):
    Ts, Ps = isa(alt, 0.0)
    assert Ts == pytest.approx(T_ref, abs=1e-9)
    assert Ps == pytest.approx(P_ref, rel=1e-4)


def test_isa_continuous_at_tropopause():
    lo = isa(11000.0 - 1e-6, 0.0)
    hi = isa(11000.0 + 1e-6, 0.0)
    assert lo[0] == pytest.approx(hi[0], abs=1e-8)
    assert lo[1] == pytest.approx(hi[1], rel=1e-9)


def test_isa_offset_changes_temperature_only():
    for alt in (0.0, 7000.0, 15000.0):
        T0, P0 = isa(alt, 0.0)
        T1, P1 = isa(alt, 15.0)
        assert T1 == pytest.approx(T0 + 15.0, abs=1e-12)
        assert P1 == P0
    fc = flight_condition(3000.0, 0.5, dT_K=-10.0)
    assert fc.Ts_K == pytest.approx(288.15 - 19.5 - 10.0, abs=1e-9)
    assert fc.dT_K == -10.0


@pytest.mark.parametrize("mach", [0.05, 0.1, 0.2, 0.3])
def test_totals_vs_constant_gamma_at_low_mach(mach):
    fc = flight_condition(0.0, mach)
    assert fc.Tt_K / fc.Ts_K == pytest.approx(1 + 0.2 * mach**2, rel=2e-3)
    assert fc.Pt_Pa / fc.Ps_Pa == pytest.approx((1 + 0.2 * mach**2) ** 3.5, rel=2e-3)
    assert fc.a_m_s == pytest.approx(math.sqrt(1.4 * 287.05 * 288.15), rel=2e-3)
    assert fc.V_m_s == pytest.approx(mach * fc.a_m_s, rel=1e-12)


@pytest.mark.parametrize("alt, mach", [(0.0, 0.0), (10000.0, 0.85), (15000.0, 2.0), (20000.0, 2.5)])
def test_totals_energy_and_isentrope(alt, mach):
    fc = flight_condition(alt, mach)
    assert gas.h(fc.Tt_K, 0.0) - gas.h(fc.Ts_K, 0.0) == pytest.approx(
        0.5 * fc.V_m_s**2, rel=1e-9, abs=1e-9
    )
    assert gas.entropy(fc.Tt_K, fc.Pt_Pa, 0.0) == pytest.approx(
        gas.entropy(fc.Ts_K, fc.Ps_Pa, 0.0), abs=1e-8
    )
    # consistent with the nozzle kernel run backwards
    if mach > 0:
        Ts, Ps, V = gas.static_from_mach(fc.Tt_K, fc.Pt_Pa, mach, 0.0)
        assert Ts == pytest.approx(fc.Ts_K, rel=1e-9)
        assert Ps == pytest.approx(fc.Ps_Pa, rel=1e-9)
        assert V == pytest.approx(fc.V_m_s, rel=1e-9)


def test_total_conditions_kernel_matches_dataclass():
    fc = flight_condition(9000.0, 0.8, 5.0)
    Tt, Pt, V = total_conditions(fc.Ts_K, fc.Ps_Pa, 0.8)
    assert (Tt, Pt, V) == (fc.Tt_K, fc.Pt_Pa, fc.V_m_s)


def test_flight_condition_is_frozen():
    fc = flight_condition(0.0, 0.0)
    assert isinstance(fc, FlightCondition)
    assert fc.Tt_K == fc.Ts_K and fc.Pt_Pa == fc.Ps_Pa and fc.V_m_s == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        fc.mach = 0.5  # type: ignore[misc]


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(alt_m=-1.0, mach=0.5), "alt_m"),
        (dict(alt_m=20000.1, mach=0.5), "alt_m"),
        (dict(alt_m=math.nan, mach=0.5), "alt_m"),
        (dict(alt_m=math.inf, mach=0.5), "alt_m"),
        (dict(alt_m="high", mach=0.5), "alt_m"),
        (dict(alt_m=1000.0, mach=-0.1), "mach"),
        (dict(alt_m=1000.0, mach=2.6), "mach"),
        (dict(alt_m=1000.0, mach=math.nan), "mach"),
        (dict(alt_m=1000.0, mach=0.5, dT_K=math.nan), "dT_K"),
        (dict(alt_m=15000.0, mach=0.5, dT_K=-30.0), "dT_K"),  # Ts below 200 K
    ],
)
def test_envelope_errors(kwargs, field):
    with pytest.raises(EnvelopeError, match=field):
        flight_condition(**kwargs)


def test_envelope_error_names_range():
    with pytest.raises(EnvelopeError, match=r"\[0, 20000\] m"):
        flight_condition(25000.0, 0.5)
    with pytest.raises(EnvelopeError, match=r"\[0, 2\.5\]"):
        flight_condition(0.0, 3.0)
    with pytest.raises(ValueError):  # EnvelopeError is a ValueError
        flight_condition(0.0, 3.0)


def test_envelope_edges_accepted():
    for alt in (0.0, 20000.0):
        for mach in (0.0, 2.5):
            fc = flight_condition(alt, mach)
            assert math.isfinite(fc.Tt_K) and math.isfinite(fc.Pt_Pa)
