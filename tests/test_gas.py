"""Tests of turbotrack.gas against Cantera and against hand calculations.

Two Cantera references are used:

* ``nasa9``: an ideal-gas mixture in Cantera of the NASA/TP-2002-211556
  9-coefficient species data (the data turbotrack uses). N2 and O2 are read
  from Cantera's own ``airNASA9.yaml``; Ar (cp = 5/2 R, identical in both
  databases) from ``nasa_gas.yaml``; CO2 and H2O, which Cantera ships only as
  7-coefficient fits, are built from ``turbotrack.gas.coefficients.NASA9``.
  This checks the mixing, units, references and fuel-air-ratio algebra to 0.1 %
  (in practice to ~1e-9).
* ``nasa7``: Cantera's ``nasa_gas.yaml`` (7-coefficient fits of McBride,
  Gordon & Reno, NASA TM-4513, 1993) for all five species: an independent
  data set. Its high-range fits deviate from the newer 9-coefficient fits by
  up to ~0.4 % in cp (e.g. N2 at 1200 K), so the tolerances there are wider.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

ct = pytest.importorskip("cantera")

from turbotrack import gas  # noqa: E402
from turbotrack.gas import coefficients as C  # noqa: E402

FARS = [0.0, 0.01, 0.03, 0.05, 0.068]
TGRID = np.linspace(200.0, 2400.0, 45)
T_ANCHOR = 300.0


def _species_nasa9_from_turbotrack(name: str):
    """A Cantera species with the turbotrack NASA9 coefficients (CO2, H2O)."""
    lo, hi = C.NASA9[name]
    coeffs = np.concatenate([[2.0, C.T_LOW, C.T_MID], lo, [C.T_MID, C.T_HIGH], hi])
    sp = ct.Species(name, {"CO2": {"C": 1, "O": 2}, "H2O": {"H": 2, "O": 1}}[name])
    sp.thermo = ct.Nasa9PolyMultiTempRegion(C.T_LOW, C.T_HIGH, ct.one_atm, coeffs)
    return sp


@pytest.fixture(scope="module")
def sol_nasa7():
    sp = {s.name: s for s in ct.Species.list_from_file("nasa_gas.yaml")}
    return ct.Solution(thermo="ideal-gas", species=[sp[n] for n in C.SPECIES])


@pytest.fixture(scope="module")
def sol_nasa9():
    sp9 = {s.name: s for s in ct.Species.list_from_file("airNASA9.yaml")}
    sp7 = {s.name: s for s in ct.Species.list_from_file("nasa_gas.yaml")}
    species = [
        sp9["N2"],
        sp9["O2"],
        sp7["Ar"],
        _species_nasa9_from_turbotrack("CO2"),
        _species_nasa9_from_turbotrack("H2O"),
    ]
    return ct.Solution(thermo="ideal-gas", species=species)


def _mass_fractions(far: float) -> dict:
    y = (C.Y_AIR + far * C.DELTA_MASS) / (1.0 + far)
    assert np.all(y >= -1e-15)
    return dict(zip(C.SPECIES, np.maximum(y, 0.0)))


def _errors(sol, far):
    """Max relative errors (cp, h - h(300 K), phi - phi(300 K)) over TGRID."""
    Y = _mass_fractions(far)
    sol.TPY = T_ANCHOR, ct.one_atm, Y
    h0, s0 = sol.enthalpy_mass, sol.entropy_mass
    ecp = edh = eds = 0.0
    for T in TGRID:
        sol.TPY = T, ct.one_atm, Y
        ecp = max(ecp, abs(gas.cp(T, far) / sol.cp_mass - 1.0))
        if abs(T - T_ANCHOR) >= 50.0:
            dh = gas.h(T, far) - gas.h(T_ANCHOR, far)
            edh = max(edh, abs(dh / (sol.enthalpy_mass - h0) - 1.0))
            dphi = gas.phi(T, far) - gas.phi(T_ANCHOR, far)
            eds = max(eds, abs(dphi / (sol.entropy_mass - s0) - 1.0))
    return ecp, edh, eds


# ----------------------------------------------------------------------------- data
def test_transcription_n2_o2_matches_cantera_nasa9():
    sp9 = {s.name: s for s in ct.Species.list_from_file("airNASA9.yaml")}
    for name in ("N2", "O2"):
        got = np.concatenate([C.NASA9[name][0], C.NASA9[name][1]])
        ref = sp9[name].thermo.coeffs
        # Cantera layout: [n_regions, then per region T_lo, T_hi, 9 coefficients]
        ref_lo = ref[3:12]
        ref_hi = ref[14:23]
        np.testing.assert_allclose(got, np.concatenate([ref_lo, ref_hi]), rtol=1e-9)


@pytest.mark.parametrize("name", C.SPECIES)
def test_species_cp_close_to_independent_nasa7_fits(name):
    sp7 = {s.name: s for s in ct.Species.list_from_file("nasa_gas.yaml")}[name]
    a = C.NASA9_ARRAY[C.SPECIES.index(name)]
    for T in TGRID:
        c = a[0 if T < C.T_MID else 1]
        cp9 = c[0] / T**2 + c[1] / T + c[2] + c[3] * T + c[4] * T**2 + c[5] * T**3 + c[6] * T**4
        assert cp9 * ct.gas_constant == pytest.approx(sp7.thermo.cp(T), rel=5e-3)


# ----------------------------------------------------------------------------- mixture vs Cantera
@pytest.mark.parametrize("far", FARS)
def test_mixture_vs_cantera_nasa9(sol_nasa9, far):
    ecp, edh, eds = _errors(sol_nasa9, far)
    assert ecp < 1e-3 and edh < 1e-3 and eds < 1e-3
    assert max(ecp, edh, eds) < 1e-8  # same data: only round-off remains


@pytest.mark.parametrize("far", FARS)
def test_mixture_vs_cantera_nasa7(sol_nasa7, far):
    ecp, edh, eds = _errors(sol_nasa7, far)
    assert ecp < 4e-3  # fit-to-fit difference of the two NASA databases
    assert edh < 1.5e-3
    assert eds < 1e-3


@pytest.mark.parametrize("far", FARS)
def test_gas_constant_vs_cantera(sol_nasa7, far):
    sol_nasa7.TPY = 300.0, ct.one_atm, _mass_fractions(far)
    R_ct = ct.gas_constant / sol_nasa7.mean_molecular_weight
    assert gas.gas_R(far) == pytest.approx(R_ct, rel=1e-9)


def test_far_stoich_vs_cantera(sol_nasa7):
    sp = {s.name: s for s in ct.Species.list_from_file("nasa_gas.yaml")}
    sol = ct.Solution(thermo="ideal-gas", species=[sp[n] for n in (*C.SPECIES, "Jet-A(g)")])
    air = dict(zip(C.SPECIES, C.X_AIR))
    sol.set_equivalence_ratio(1.0, "Jet-A(g):1", air)
    y_fuel = sol.Y[sol.species_index("Jet-A(g)")]
    assert gas.FAR_STOICH == pytest.approx(y_fuel / (1.0 - y_fuel), rel=1e-9)
    assert gas.FAR_STOICH == pytest.approx(0.068, rel=0.01)


def test_delta_is_mass_conserving():
    assert C.DELTA_MASS.sum() == pytest.approx(1.0, abs=1e-12)
    assert C.X_AIR.sum() == pytest.approx(1.0, abs=1e-15)


# ----------------------------------------------------------------------------- references
@pytest.mark.parametrize("far", FARS)
def test_reference_state(far):
    assert abs(gas.h(gas.T_REF, far)) < 1e-6
    assert abs(gas.phi(gas.T_REF, far)) < 1e-9
    assert gas.entropy(gas.T_REF, gas.P_REF, far) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("far", [0.0, 0.068])
def test_continuity_at_1000K(far):
    lo, hi = 1000.0 * (1 - 1e-12), 1000.0 * (1 + 1e-12)
    assert gas.h(hi, far) == pytest.approx(gas.h(lo, far), rel=1e-9)
    assert gas.phi(hi, far) == pytest.approx(gas.phi(lo, far), rel=1e-9)
    assert gas.cp(hi, far) == pytest.approx(gas.cp(lo, far), rel=1e-7)


def test_derivatives_consistent():
    for far in (0.0, 0.05):
        for T in (250.0, 700.0, 1500.0, 2300.0):
            d = 1e-3
            dh = (gas.h(T + d, far) - gas.h(T - d, far)) / (2 * d)
            dphi = (gas.phi(T + d, far) - gas.phi(T - d, far)) / (2 * d)
            assert dh == pytest.approx(gas.cp(T, far), rel=1e-7)
            assert dphi == pytest.approx(gas.cp(T, far) / T, rel=1e-7)


def test_hand_calculation_air_300K():
    g = gas.gamma(300.0, 0.0)
    assert g == pytest.approx(1.4, rel=5e-3)
    assert gas.gas_R(0.0) == pytest.approx(287.05, rel=1e-4)
    assert gas.cp(300.0, 0.0) == pytest.approx(1005.0, rel=3e-3)
    # constant-cp estimate of h(400 K) - h(300 K)
    assert gas.h(400.0, 0.0) - gas.h(300.0, 0.0) == pytest.approx(1007.0 * 100.0, rel=5e-3)


def test_gamma_falls_with_temperature_and_far():
    assert gas.gamma(1500.0, 0.0) < gas.gamma(300.0, 0.0)
    assert gas.gamma(1500.0, 0.068) < gas.gamma(1500.0, 0.0)


# ----------------------------------------------------------------------------- inversions
@pytest.mark.parametrize("far", FARS)
def test_round_trips(far):
    for T in np.linspace(200.0, 2400.0, 89):
        for guess in (T * 0.7, T * 1.3, 300.0, 2000.0, -1.0, math.nan):
            assert gas.T_from_h(gas.h(T, far), far, guess) == pytest.approx(T, rel=1e-9)
            assert gas.T_from_phi(gas.phi(T, far), far, guess) == pytest.approx(T, rel=1e-9)


def test_inversions_clamp_and_nan():
    assert gas.T_from_h(1e9, 0.0, 300.0) == 6000.0
    assert gas.T_from_h(-1e9, 0.0, 300.0) == 150.0
    assert math.isnan(gas.T_from_h(math.nan, 0.0, 300.0))
    assert math.isnan(gas.T_from_phi(math.nan, 0.0, 300.0))


@pytest.mark.parametrize("far", [0.0, 0.03, 0.068])
def test_isentropic(far):
    R = gas.gas_R(far)
    for T1, pr in ((288.15, 30.0), (800.0, 1.0 / 8.0), (1800.0, 0.2), (250.0, 1.0)):
        T2 = gas.T_isentropic(T1, pr, far)
        assert gas.phi(T2, far) - gas.phi(T1, far) == pytest.approx(R * math.log(pr), abs=1e-8)
        s1 = gas.entropy(T1, 1e5, far)
        s2 = gas.entropy(T2, 1e5 * pr, far)
        assert s2 == pytest.approx(s1, abs=1e-8)
    # constant-gamma estimate at low temperature for air
    T2 = gas.T_isentropic(288.15, 1.1, 0.0)
    assert T2 == pytest.approx(288.15 * 1.1 ** (0.4 / 1.4), rel=2e-4)


# ----------------------------------------------------------------------------- flow
@pytest.mark.parametrize("far", [0.0, 0.068])
def test_static_from_mach(far):
    Tt, Pt = 1200.0, 5e5
    R = gas.gas_R(far)
    Ts, Ps, V = gas.static_from_mach(Tt, Pt, 1e-4, far)
    assert Ts == pytest.approx(Tt, rel=1e-8)
    assert Ps == pytest.approx(Pt, rel=1e-8)
    Ts, Ps, V = gas.static_from_mach(Tt, Pt, 0.0, far)
    assert (Ts, Ps, V) == (pytest.approx(Tt, rel=1e-14), pytest.approx(Pt, rel=1e-14), 0.0)
    for M in (0.3, 0.8, 1.0, 1.5, 2.5):
        Ts, Ps, V = gas.static_from_mach(Tt, Pt, M, far)
        assert gas.h(Tt, far) - gas.h(Ts, far) == pytest.approx(0.5 * V * V, rel=1e-10)
        assert V == pytest.approx(M * math.sqrt(gas.gamma(Ts, far) * R * Ts), rel=1e-12)
        assert gas.entropy(Ts, Ps, far) == pytest.approx(gas.entropy(Tt, Pt, far), abs=1e-8)


def test_static_from_mach_constant_gamma_limit():
    # cold air: nearly calorically perfect, closed form within 0.1 %
    Tt, Pt, M = 300.0, 1e5, 0.5
    Ts, Ps, V = gas.static_from_mach(Tt, Pt, M, 0.0)
    g = gas.gamma(300.0, 0.0)
    assert Ts == pytest.approx(Tt / (1 + 0.5 * (g - 1) * M * M), rel=1e-3)
    assert Ps == pytest.approx(Pt * (Ts / Tt) ** (g / (g - 1)), rel=1e-3)


@pytest.mark.parametrize("far", [0.0, 0.05])
@pytest.mark.parametrize("Tt", [300.0, 1600.0])
def test_flow_function_peaks_at_mach_one(far, Tt):
    f = [gas.flow_density_mach(Tt, 2e5, M, far) for M in (0.9, 0.999, 1.0, 1.001, 1.1)]
    assert f[2] > f[0] and f[2] > f[4]
    assert f[2] >= f[1] and f[2] >= f[3]
    Ts, Ps, V = gas.static_from_mach(Tt, 2e5, 0.5, far)
    assert gas.flow_density_mach(Tt, 2e5, 0.5, far) == pytest.approx(
        Ps / (gas.gas_R(far) * Ts) * V, rel=1e-14
    )


def test_package_does_not_import_cantera():
    import subprocess
    import sys

    code = (
        "import sys, turbotrack.gas, turbotrack.gas.thermo; "
        "sys.exit(1 if 'cantera' in sys.modules else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
