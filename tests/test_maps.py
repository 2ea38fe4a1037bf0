"""Tests of turbotrack.maps: packaged data, interpolation, off-map codes, scaling, validation."""

from __future__ import annotations

import copy
import json
from importlib import resources

import numba
import numpy as np
import pytest

from turbotrack.errors import EngineDefinitionError
from turbotrack.maps import (
    OFFMAP_X_HIGH,
    OFFMAP_X_LOW,
    OFFMAP_Y_HIGH,
    OFFMAP_Y_LOW,
    PACKAGED_MAPS,
    CompressorMap,
    TurbineMap,
    compressor_read,
    compressor_read_scaled,
    compressor_scalars,
    describe_offmap,
    interp2,
    load_map,
    offmap_code,
    surge_pressure_ratio_and_flow,
    turbine_read,
    turbine_read_scaled,
    turbine_scalars,
)

COMPRESSORS = ("axi5", "hpcmap", "ncp01", "fanmap", "lpcmap")
TURBINES = ("hpt1269", "lpt2269", "hptmap", "lptmap")


def _data_dir():
    return resources.files("turbotrack.maps").joinpath("data")


def _tables(m):
    if isinstance(m, CompressorMap):
        return {"wc": m.wc, "pr": m.pr, "eff": m.eff}
    return {"wp": m.wp, "eff": m.eff}


def _axes(m):
    a = m.arrays()
    return a[0], a[1]


# ------------------------------------------------------------------------------------------
# packaged data
# ------------------------------------------------------------------------------------------


def test_packaged_maps_load():
    assert set(PACKAGED_MAPS) == set(COMPRESSORS) | set(TURBINES)
    for name in COMPRESSORS:
        m = load_map(name)
        assert isinstance(m, CompressorMap)
        assert m.rline_stall == 1.0
        assert "Apache-2.0" in m.license
        assert "om-pycycle 4.4.0" in m.source or "OpenMDAO/pyCycle at commit 65faca6" in m.source
    for name in TURBINES:
        m = load_map(name)
        assert isinstance(m, TurbineMap)
        assert m.np_map_design == 100.0 and m.pr_map_design == 6.0
    assert load_map("AXI5") is load_map("axi5")  # cached, case-insensitive


def test_expected_shapes_and_design_points():
    shapes = {
        "axi5": (10, 9),
        "hpcmap": (14, 11),
        "ncp01": (11, 12),
        "hpt1269": (6, 20),
        "lpt2269": (7, 20),
        "fanmap": (14, 11),
        "lpcmap": (14, 11),
        "hptmap": (6, 20),
        "lptmap": (7, 20),
    }
    for name, shape in shapes.items():
        m = load_map(name)
        for t in _tables(m).values():
            assert t.shape == shape
    hpc = load_map("hpcmap")  # design point key "PR" instead of "PRmap"
    assert hpc.pr_map_design_stated == pytest.approx(10.894)
    assert (hpc.nc_map_design, hpc.rline_design) == (0.976, 2.05)
    fan = load_map("axi5")
    assert fan.pr_map_design_stated == 5.2
    assert fan.design_read().pr == 5.2  # design point on a node
    assert load_map("ncp01").pr_map_design_stated is None


def test_arrays_are_numba_friendly():
    for name in PACKAGED_MAPS:
        arrs = load_map(name).arrays()
        assert len(arrs) == 5
        assert [a.ndim for a in arrs] == [1, 1, 2, 2, 2]
        for a in arrs:
            assert a.dtype == np.float64 and a.flags.c_contiguous and not a.flags.writeable
    t = load_map("hpt1269").arrays()
    assert t[3] is t[4]


def test_load_from_path(tmp_path):
    src = _data_dir().joinpath("axi5.json").read_text()
    p = tmp_path / "myfan.json"
    p.write_text(src)
    m = load_map(p)
    ref = load_map("axi5")
    assert isinstance(m, CompressorMap) and m.name == "AXI5"
    for a, b in zip(m.arrays(), ref.arrays()):
        np.testing.assert_array_equal(a, b)
    assert load_map(str(p)).name == "AXI5"


def test_notice():
    notice = _data_dir().joinpath("NOTICE").read_text()
    assert "Apache-2.0" in notice and "Apache License, Version 2.0" in notice
    assert "om-pycycle" in notice and "4.4.0" in notice
    for name in PACKAGED_MAPS:
        assert f"{name}.json" in notice


# ------------------------------------------------------------------------------------------
# interpolation
# ------------------------------------------------------------------------------------------


def test_exact_at_nodes_all_tables():
    for name in PACKAGED_MAPS:
        m = load_map(name)
        xa, ya = _axes(m)
        for tname, t in _tables(m).items():
            for i, x in enumerate(xa):
                for j, y in enumerate(ya):
                    assert interp2(xa, ya, t, x, y) == t[i, j], (name, tname, i, j)


def test_compressor_and_turbine_read_match_interp2():
    c = load_map("hpcmap")
    m = c.arrays()
    for x, y in [(0.976, 2.05), (0.55, 1.1), (1.2, 3.3), (0.3, 0.8)]:
        wc, pr, eff, code = compressor_read(m, x, y)
        assert wc == pytest.approx(interp2(m[0], m[1], m[2], x, y), rel=1e-14)
        assert pr == pytest.approx(interp2(m[0], m[1], m[3], x, y), rel=1e-14)
        assert eff == pytest.approx(interp2(m[0], m[1], m[4], x, y), rel=1e-14)
        assert code == offmap_code(m[0], m[1], x, y)
    t = load_map("lpt2269")
    m = t.arrays()
    for x, y in [(100.0, 6.0), (65.0, 3.1), (125.0, 9.0)]:
        wp, eff, code = turbine_read(m, x, y)
        assert wp == pytest.approx(interp2(m[0], m[1], m[2], x, y), rel=1e-14)
        assert eff == pytest.approx(interp2(m[0], m[1], m[3], x, y), rel=1e-14)
        assert t.read(x, y) == (wp, eff, code)


def test_reproduces_bilinear_exactly_on_and_off_table():
    xa = np.array([0.0, 0.3, 0.35, 1.0, 1.7, 2.0])
    ya = np.array([-1.0, 0.5, 0.6, 2.0, 5.0])
    f = lambda x, y: 1.5 - 2.0 * x + 0.7 * y + 3.1 * x * y
    table = f(xa[:, None], ya[None, :])
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-1.0, 3.0, 300), rng.uniform(-3.0, 7.0, 300)])
    for x, y in pts:
        assert interp2(xa, ya, table, x, y) == pytest.approx(f(x, y), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 7])
def test_short_axes(n):
    xa = np.linspace(0.0, 1.0, n) ** 1.3
    ya = np.array([0.0, 0.4, 1.0, 1.2])
    f = lambda x, y: 2.0 + x - 0.5 * y + x * y
    table = np.ascontiguousarray(f(xa[:, None], ya[None, :]))
    for x in (-0.3, 0.0, 0.21, 0.5, 1.0, 1.4):
        for y in (-0.2, 0.3, 1.1, 1.5):
            assert interp2(xa, ya, table, x, y) == pytest.approx(f(x, y), abs=1e-12)


def test_reproduces_quadratics_inside():
    xa = np.array([0.0, 0.2, 0.5, 0.6, 1.0, 1.3])
    ya = np.array([1.0, 1.5, 2.5, 3.0, 4.0])
    f = lambda x, y: (1 + x - 2 * x**2) * (0.5 - y + 0.3 * y**2)
    table = f(xa[:, None], ya[None, :])
    rng = np.random.default_rng(2)
    for x, y in zip(rng.uniform(0, 1.3, 200), rng.uniform(1, 4, 200)):
        assert interp2(xa, ya, table, x, y) == pytest.approx(f(x, y), rel=1e-11, abs=1e-12)


def test_smooth_function_accuracy():
    # sin(2x) exp(y/2) on non-uniform grids: third-order convergence of the max error
    f = lambda x, y: np.sin(2 * x) * np.exp(0.5 * y)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 2, 1000), rng.uniform(-2, 2, 1000)])
    errs = []
    for n in (21, 41):
        xa = np.linspace(0.0, 2.0, n)
        xa[1:-1] += 0.2 * (xa[1] - xa[0]) * np.sin(7 * xa[1:-1])
        ya = np.linspace(-2.0, 2.0, n)
        ya[1:-1] += 0.2 * (ya[1] - ya[0]) * np.cos(5 * ya[1:-1])
        table = f(xa[:, None], ya[None, :])
        errs.append(max(abs(interp2(xa, ya, table, x, y) - f(x, y)) for x, y in pts))
    assert errs[0] < 3e-3
    assert errs[1] < 3e-4
    assert errs[0] / errs[1] > 6.0  # ~2**3


def _slopes(fun, x0, h=1e-7):
    left = (fun(x0) - fun(x0 - h)) / h
    right = (fun(x0 + h) - fun(x0)) / h
    return left, right


def test_c1_across_nodes():
    # smooth slices of the fan map: wc along speed at an R-line node and between R-line nodes,
    # pr along R-line at a speed between nodes
    m = load_map("axi5")
    xa, ya = _axes(m)
    for y in (2.0, 1.9):
        for k in (3, 7):
            left, right = _slopes(lambda x, y=y: interp2(xa, ya, m.wc, x, y), xa[k])
            assert right == pytest.approx(left, rel=1e-3)
    for x in (0.93, 1.0):
        for k in (2, 5):
            left, right = _slopes(lambda y, x=x: interp2(xa, ya, m.pr, x, y), ya[k])
            assert right == pytest.approx(left, rel=1e-3)
    t = load_map("lpt2269")
    xa, ya = _axes(t)
    left, right = _slopes(lambda p: interp2(xa, ya, t.eff, 95.0, p), ya[8])
    assert right == pytest.approx(left, rel=1e-3)


def test_c1_across_table_edges():
    m = load_map("hpcmap")
    xa, ya = _axes(m)
    for edge in (xa[0], xa[-1]):
        left, right = _slopes(lambda x: interp2(xa, ya, m.wc, x, 2.0), edge)
        assert right == pytest.approx(left, rel=1e-3)
    for edge in (ya[0], ya[-1]):
        left, right = _slopes(lambda y: interp2(xa, ya, m.pr, 0.9, y), edge)
        assert right == pytest.approx(left, rel=1e-3)


def test_linear_extrapolation_outside():
    for name in PACKAGED_MAPS:
        m = load_map(name)
        xa, ya = _axes(m)
        t = _tables(m)["eff"]
        y = 0.5 * (ya[2] + ya[3])
        # beyond either end in x the function is a straight line continuing the edge slope
        for edge, sign in ((xa[0], -1.0), (xa[-1], 1.0)):
            span = xa[-1] - xa[0]
            g = [interp2(xa, ya, t, edge + sign * d * span, y) for d in (0.0, 0.1, 0.2, 0.5)]
            slope = (g[1] - g[0]) / (0.1 * span)
            assert g[2] == pytest.approx(g[0] + slope * 0.2 * span, rel=1e-10, abs=1e-12)
            assert g[3] == pytest.approx(g[0] + slope * 0.5 * span, rel=1e-10, abs=1e-12)
            inner = interp2(xa, ya, t, edge - sign * 1e-7 * span, y)
            assert (g[0] - inner) / (1e-7 * span) == pytest.approx(slope, rel=1e-3, abs=1e-6)
        # and in y, the edge value with the edge slope (one-sided three-point difference)
        i = 1
        h0, h1 = ya[1] - ya[0], ya[2] - ya[1]
        d0 = (
            -(2 * h0 + h1) / (h0 * (h0 + h1)) * t[i, 0]
            + (h0 + h1) / (h0 * h1) * t[i, 1]
            - h0 / (h1 * (h0 + h1)) * t[i, 2]
        )
        for dy in (0.1, 1.0, 3.0):
            assert interp2(xa, ya, t, xa[i], ya[0] - dy) == pytest.approx(
                t[i, 0] - d0 * dy, rel=1e-12
            )


# ------------------------------------------------------------------------------------------
# off-map codes and texts
# ------------------------------------------------------------------------------------------


def test_offmap_codes():
    m = load_map("axi5")
    xa, ya = _axes(m)
    assert offmap_code(xa, ya, 1.0, 2.0) == 0
    assert offmap_code(xa, ya, xa[0], ya[0]) == 0 and offmap_code(xa, ya, xa[-1], ya[-1]) == 0
    assert offmap_code(xa, ya, 0.35, 2.0) == OFFMAP_X_LOW == 1
    assert offmap_code(xa, ya, 1.2, 2.0) == OFFMAP_X_HIGH == 2
    assert offmap_code(xa, ya, 1.0, 0.9) == OFFMAP_Y_LOW == 4
    assert offmap_code(xa, ya, 1.0, 2.7) == OFFMAP_Y_HIGH == 8
    assert offmap_code(xa, ya, 0.35, 0.9) == 5
    assert offmap_code(xa, ya, 1.2, 2.7) == 10
    assert offmap_code(xa, ya, np.nan, 2.0) != 0
    assert compressor_read(m.arrays(), 1.2, 0.9)[3] == 6
    t = load_map("hpt1269")
    assert turbine_read(t.arrays(), 100.0, 9.0)[2] == OFFMAP_Y_HIGH
    assert t.read(50.0, 2.0).code == OFFMAP_X_LOW | OFFMAP_Y_LOW


def test_describe_offmap():
    m = load_map("axi5")
    assert describe_offmap(0, m, 1.0, 2.0) == []
    lines = describe_offmap(m.read(0.35, 2.0).code, m, 0.35, 2.0)
    assert lines == ["fan map: corrected speed 0.35 below table range [0.4, 1.1]"]
    lines = describe_offmap(10, m, 1.2, 2.7, component="Fan")
    assert lines == [
        "Fan map: corrected speed 1.2 above table range [0.4, 1.1]",
        "Fan map: R-line 2.7 above table range [1, 2.6]",
    ]
    t = load_map("lpt2269")
    lines = describe_offmap(t.read(100.0, 2.5).code, t, 100.0, 2.5)
    assert lines == ["lpt map: pressure ratio 2.5 below table range [3, 8]"]


# ------------------------------------------------------------------------------------------
# scaling and surge line
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", COMPRESSORS)
def test_compressor_scalars_reproduce_design(name):
    c = load_map(name)
    pr_d, eff_d, wc_d, nc_d = 3.4, 0.87, 112.5, 8950.0
    s = compressor_scalars(c, pr_d, eff_d, wc_d, nc_d)
    assert s.s_nc * nc_d == pytest.approx(c.nc_map_design, rel=1e-15)
    wc, pr, eff, code = compressor_read_scaled(c.arrays(), *s, nc_d, c.rline_design)
    assert code == 0
    assert wc == pytest.approx(wc_d, rel=1e-14)
    assert pr == pytest.approx(pr_d, rel=1e-14)
    assert eff == pytest.approx(eff_d, rel=1e-14)
    # same thing by hand from the unscaled read
    wcm, prm, effm, _ = c.read(s.s_nc * nc_d, c.rline_design)
    assert s.s_wc * wcm == pytest.approx(wc_d, rel=1e-14)
    assert s.s_pr * (prm - 1.0) + 1.0 == pytest.approx(pr_d, rel=1e-14)
    assert s.s_eff * effm == pytest.approx(eff_d, rel=1e-14)


@pytest.mark.parametrize("name", TURBINES)
def test_turbine_scalars_reproduce_design(name):
    t = load_map(name)
    pr_d, eff_d, wp_d, np_d = 2.8, 0.91, 3.7, 1.0
    s = turbine_scalars(t, pr_d, eff_d, wp_d, np_d)
    assert 1.0 + s.s_pr * (pr_d - 1.0) == pytest.approx(t.pr_map_design, rel=1e-15)
    assert s.s_np * np_d == pytest.approx(t.np_map_design, rel=1e-15)
    wp, eff, code = turbine_read_scaled(t.arrays(), *s, np_d, pr_d)
    assert code == 0
    assert wp == pytest.approx(wp_d, rel=1e-14)
    assert eff == pytest.approx(eff_d, rel=1e-14)


def test_scalars_reject_bad_design_values():
    with pytest.raises(EngineDefinitionError):
        compressor_scalars(load_map("axi5"), 0.9, 0.8, 100.0, 1.0)
    with pytest.raises(EngineDefinitionError):
        turbine_scalars(load_map("hpt1269"), 3.0, float("nan"), 10.0, 1.0)
    with pytest.raises(TypeError):
        compressor_scalars(load_map("hpt1269"), 3.0, 0.8, 100.0, 1.0)


def test_surge_line_read():
    for name in COMPRESSORS:
        c = load_map(name)
        m = c.arrays()
        for i, nc in enumerate(c.nc_axis):
            wc_s, pr_s = surge_pressure_ratio_and_flow(m, nc)
            assert wc_s == c.wc[i, 0] and pr_s == c.pr[i, 0]
        wc_s, pr_s = surge_pressure_ratio_and_flow(m, 0.93, c.rline_stall)
        wc, pr, _, _ = c.read(0.93, c.rline_stall)
        assert (wc_s, pr_s) == (wc, pr)


def test_kernels_callable_from_njit():
    @numba.njit
    def loop(m, n):
        acc = 0.0
        for k in range(n):
            wc, pr, eff, code = compressor_read(m, 0.6 + 0.5 * k / n, 1.0 + 1.5 * k / n)
            acc += wc + pr + eff + code
        return acc

    m = load_map("axi5").arrays()
    ref = sum(sum(load_map("axi5").read(0.6 + 0.5 * k / 50, 1.0 + 1.5 * k / 50)) for k in range(50))
    assert loop(m, 50) == pytest.approx(ref, rel=1e-12)


# ------------------------------------------------------------------------------------------
# validation of malformed files
# ------------------------------------------------------------------------------------------


def _raw(name):
    return json.loads(_data_dir().joinpath(f"{name}.json").read_text())


def _expect_error(tmp_path, data, *fragments, text=None):
    p = tmp_path / "bad_map.json"
    p.write_text(text if text is not None else json.dumps(data))
    with pytest.raises(EngineDefinitionError) as exc:
        load_map(p)
    msg = str(exc.value)
    assert "bad_map.json" in msg
    for frag in fragments:
        assert frag in msg, msg
    return msg


def test_missing_table(tmp_path):
    d = _raw("axi5")
    del d["tables"]["effMap"]
    _expect_error(tmp_path, d, "tables.effMap", "missing")
    d = _raw("hpt1269")
    del d["tables"]["WpMap"]["values"]
    _expect_error(tmp_path, d, "tables.WpMap.values")


def test_non_increasing_axis(tmp_path):
    d = _raw("axi5")
    v = d["axes"]["RlineMap"]["values"]
    v[3] = v[2]
    _expect_error(tmp_path, d, "axes.RlineMap.values", "strictly increasing")
    d = _raw("lpt2269")
    d["axes"]["NpMap"]["values"] = d["axes"]["NpMap"]["values"][::-1]
    _expect_error(tmp_path, d, "axes.NpMap.values", "strictly increasing")


def test_wrong_shape(tmp_path):
    d = _raw("hpcmap")
    d["tables"]["PRmap"]["values"] = d["tables"]["PRmap"]["values"][:-1]
    _expect_error(tmp_path, d, "tables.PRmap.values", "shape")
    d = _raw("axi5")
    d["tables"]["WcMap"]["values"][2] = d["tables"]["WcMap"]["values"][2][:-1]  # ragged
    _expect_error(tmp_path, d, "tables.WcMap.values")
    d = _raw("axi5")
    d["tables"]["WcMap"]["values"] = np.array(d["tables"]["WcMap"]["values"]).T.tolist()
    _expect_error(tmp_path, d, "tables.WcMap.values", "shape")


def test_other_malformed_files(tmp_path):
    d = _raw("axi5")
    d["kind"] = "nozzle"
    _expect_error(tmp_path, d, "kind")
    d = _raw("axi5")
    d["tables"]["PRmap"]["values"][0][0] = "x"
    _expect_error(tmp_path, d, "tables.PRmap.values")
    _expect_error(tmp_path, None, "not valid JSON", text='{"kind": "compressor", "axes": [')
    txt = _data_dir().joinpath("ncp01.json").read_text().replace("1129.0825", "NaN", 1)
    _expect_error(tmp_path, None, "tables.WcMap.values", "non-finite", text=txt)
    d = _raw("hpt1269")
    d["map_design_point"]["PRmap"] = 12.0
    _expect_error(tmp_path, d, "map_design_point.PRmap", "outside")
    d = _raw("hpt1269")
    del d["map_design_point"]["NpMap"]
    _expect_error(tmp_path, d, "map_design_point.NpMap", "missing")
    d = _raw("axi5")
    d["axes"]["NcMap"]["values"] = [1.0]
    _expect_error(tmp_path, d, "axes.NcMap.values")
    d = copy.deepcopy(_raw("axi5"))
    d["tables"]["effMap"]["shape"] = ["RlineMap", "NcMap"]
    _expect_error(tmp_path, d, "tables.effMap.shape")
    with pytest.raises(EngineDefinitionError, match="packaged"):
        load_map(tmp_path / "does_not_exist.json")


def test_packaged_json_unchanged_schema():
    # the packaged JSON files keep their original schema (hpcmap writes "PR" in the design point)
    assert "PR" in _raw("hpcmap")["map_design_point"]
    for name in PACKAGED_MAPS:
        assert _raw(name)["kind"] in ("compressor", "turbine")
