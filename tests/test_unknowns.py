"""What stays unknown to every onboard model: the map-shape error (turbotrack.engine.map_shape) and
the sensor bias (effect sensor_bias), in the engine, the sensors, the scenario and both loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from turbotrack.engine import map_shape as ms
from turbotrack.engine import layout as L
from turbotrack.engine.cycle import evaluate
from turbotrack.engine.definition import load_engine, packaged_engine_text, parse_engine
from turbotrack.engine.effects import FIDELITY, UNKNOWNS, sensor_biases
from turbotrack.engine.model import EngineModel
from turbotrack.errors import EngineDefinitionError, EnvelopeError, ScenarioError, SensorError
from turbotrack.health import health_vector
from turbotrack.sensors import Sensor, SensorSet
from turbotrack.simulation.runner import run_scenario
from turbotrack.simulation.scenario import parse_scenario

REAL = "reference-real"
NO_SHAPE = [
    "reynolds",
    "inlet_table",
    "bleed",
    "offtake",
    "cooling",
    "heat_soak",
    "actuators",
    "sensor_dynamics",
    "scatter",
    "sensor_bias",
]


@pytest.fixture(scope="module")
def real():
    return EngineModel(REAL)


@pytest.fixture(scope="module")
def plain():
    """The real engine without its map-shape error (every other effect on)."""
    return EngineModel(REAL, effects=NO_SHAPE)


def _slots(model):
    return np.concatenate(
        [
            np.asarray(model.data.prm[ms._offset(e) : ms._offset(e) + len(ms.MS_PRM)])
            for e in ms.turbomachines(model.arch)
        ]
    )


# ------------------------------------------------------------------ the effects as data
def test_the_unknowns_are_effects_no_onboard_model_has():
    assert {"scatter", "soak_scatter", "map_shape", "sensor_bias"} <= set(UNKNOWNS)
    for level, off in FIDELITY.items():
        # the full level is the oracle of the thermal scatter (tests/test_soak_scatter.py)
        given = {"soak_scatter"} if level == "full" else set()
        assert set(UNKNOWNS) - given <= set(off), level
        arch = load_engine(REAL, effects=level)
        assert set(UNKNOWNS) & arch.effects == given, level
    t = load_engine(REAL).arch.effect_tables
    assert t["map_shape"] == {"seed": 2026, "flow_std": 0.005, "eff_std": 0.005}
    assert t["sensor_bias"]["temperature"] == 0.005 and t["sensor_bias"]["speed"] == 0.0005


@pytest.mark.parametrize(
    "table, match",
    [
        (
            "[map_shape]\nseed = 1\nflow_std = 0.03\n",
            r"\[map_shape\] flow_std = 0.03 .*\[0.0, 0.02\]",
        ),
        ("[map_shape]\nflow_std = 0.01\n", r"\[map_shape\]: seed .* is missing"),
        ("[map_shape]\nseed = 1\nwobble = 1.0\n", r"unknown field \[map_shape\] wobble"),
        ("[sensor_bias]\nseed = 1\npressure = 0.02\n", r"\[sensor_bias\] pressure = 0.02"),
        ("[sensor_bias]\nseed = -1\n", r"\[sensor_bias\] seed = -1 must be an integer"),
    ],
)
def test_bad_tables_name_the_field_and_the_range(table, match):
    text = packaged_engine_text("reference").replace("[control]", table + "\n[control]", 1)
    with pytest.raises(EngineDefinitionError, match=match):
        parse_engine(text, "bad")


# ------------------------------------------------------------------ map shape: the engine
def test_map_shape_off_is_zero_and_the_same_engine(real, plain):
    """Like a scatter the definition's map shape belongs to a serial: a model of the definition
    has none; a run's real engine gets it (the scenario tests below)."""
    assert not _slots(plain).any() and not _slots(real).any() and real.map_shape is None
    assert ms.definition_draw(real.arch) == (2026, 0.005, 0.005)
    assert ms.definition_draw(plain.arch) is None
    on = real.with_map_shape(*ms.definition_draw(real.arch))
    assert _slots(on).any() and on.map_shape == (2026, 0.005, 0.005) and real.map_shape is None
    off = on.with_map_shape(None)
    assert not _slots(off).any() and off.map_shape is None
    a, b = off.trim(3000.0, 0.6, n1=0.92), plain.trim(3000.0, 0.6, n1=0.92)
    assert np.array_equal(a.out, b.out)
    # zero amplitudes are off too
    assert not _slots(plain.with_map_shape(5, 0.0, 0.0)).any()


def test_map_shape_reproducible_per_seed_and_distinct_across_seeds(plain):
    a, b, c = (plain.with_map_shape(s, 0.005, 0.005) for s in (7, 7, 8))
    assert np.array_equal(_slots(a), _slots(b))
    assert not np.allclose(_slots(a), _slots(c))
    pa, pb, pc = (m.trim(0.0, 0.0, n1=0.9) for m in (a, b, c))
    assert np.array_equal(pa.out, pb.out)
    assert abs(pa.Fn / pc.Fn - 1.0) > 1e-5
    # the engine is rewritten, not rebuilt: the same architecture, maps and sizes
    assert a.arch is plain.arch and a.data.maps is plain.data.maps
    assert a.data.prm.size == plain.data.prm.size and a.data.mb.size == plain.data.mb.size
    # the draw of one component does not depend on the others
    assert np.array_equal(ms.coefficients("fan", 7, 0.005, 0.005)[0], _slots(a)[1:7])
    with pytest.raises(EnvelopeError, match=r"flow_std = 0.5 .*\[0, 0.02\]"):
        plain.set_map_shape(1, 0.5, 0.0)


def _corners(model, e):
    mb = model.data.mb
    mk = int(mb[L.MB_MAPS + e.map_index])
    ox, nx, oy, ny = (int(mb[mk + j]) for j in range(4))
    xs, ys = (mb[ox], mb[ox + nx - 1]), (mb[oy], mb[oy + ny - 1])
    return mk, [(x, y) for x in xs for y in ys], (0.5 * sum(xs), 0.5 * sum(ys))


def test_one_sigma_at_the_maps_corners_is_the_amplitude(plain):
    """Over N = 1500 seeds the sample standard deviation of a normal has a relative standard
    error 1/sqrt(2 N) = 1.8 %: each corner's (4 per map, 4 maps, flow and efficiency) within
    4 standard errors (7.3 %) of flow_std / eff_std; the map's centre at half of them."""
    n, fs, es = 1500, 0.004, 0.006
    tol = 4.0 / math.sqrt(2 * n)
    for e in ms.turbomachines(plain.arch):
        mk, corners, centre = _corners(plain, e)
        o = ms._offset(e)
        dev = np.zeros((n, len(corners) + 1, 2))
        for s in range(n):
            prm = ms.write(plain.arch, plain.data.prm, s, fs, es)
            for j, (x, y) in enumerate(corners + [centre]):
                dev[s, j] = ms.deviation(plain.data.mb, mk, prm, o, x, y)
        std = dev.std(axis=0)
        assert np.all(np.abs(std[:4, 0] / fs - 1.0) < tol), (e.name, std[:4, 0] / fs)
        assert np.all(np.abs(std[:4, 1] / es - 1.0) < tol), (e.name, std[:4, 1] / es)
        assert abs(std[4, 0] / fs - 0.5) < 0.5 * tol and abs(std[4, 1] / es - 0.5) < 0.5 * tol
        assert abs(np.mean(dev[:, 0, 0])) < 4.0 * fs / math.sqrt(n)  # unbiased


def test_local_std_is_the_distortion_as_health_deltas(plain):
    """At a point the distorted engine evaluates as the undistorted one with local_deviation's
    health deltas (to round-off), and their standard deviation over seeds is local_std."""
    p = plain.trim(6000.0, 0.7, n1=0.88)
    n = 400
    devs = []
    for s in range(n):
        m = plain.with_map_shape(100 + s, 0.005, 0.005)
        d = ms.local_deviation(m, p)
        devs.append([d[k] for k in plain.health_names])
        if s < 3:
            out_shape, out_health = np.zeros_like(p.out), np.zeros_like(p.out)
            evaluate(
                p.x,
                p.fc,
                np.zeros(len(plain.health_names)),
                m.data.prm,
                plain.arch.tab,
                m.data.mb,
                out_shape,
            )
            # at the same unknowns the distorted engine reads its maps where its own evaluation
            # says (a distorted fan moves the HPC's corrected speed): the deltas there
            hp = health_vector(ms.local_deviation(m, out_shape), plain.health_names)
            evaluate(p.x, p.fc, hp, plain.data.prm, plain.arch.tab, plain.data.mb, out_health)
            rel = np.abs(out_shape - out_health) / np.maximum(np.abs(out_shape), 1.0)
            assert rel.max() < 1e-9, int(np.argmax(rel))
    sd = np.std(devs, axis=0)
    want = ms.local_std(plain, p, 0.005, 0.005)
    tol = 4.0 / math.sqrt(2 * n)
    for k, name in enumerate(plain.health_names):
        assert abs(sd[k] / want[name] - 1.0) < tol, (name, sd[k], want[name])
    # an amplitude scales it; a dict of outputs gives the same
    names = [
        f"{e.name}_{c}"
        for e in ms.turbomachines(plain.arch)
        for c in (("Nc", "Rline") if e.kind.turbomachine == "compressor" else ("Np", "PR"))
    ]
    d = {k: p.output(k) for k in names}
    half = ms.local_std(plain, d, 0.0025, 0.0025)
    assert half == pytest.approx({k: 0.5 * v for k, v in want.items()}, rel=1e-12)
    with pytest.raises(EngineDefinitionError, match="must be an EngineModel or an Engine"):
        ms.local_std(plain.arch, p, 0.005, 0.005)
    with pytest.raises(EngineDefinitionError, match=r"eff_std = -0.1 must be a number"):
        ms.local_std(plain, p, 0.005, -0.1)


# ------------------------------------------------------------------ sensor bias
def test_a_biased_sensor_reads_value_times_one_plus_b():
    arch = load_engine("reference").arch
    out = np.zeros(arch.n_out)
    s = Sensor("P3", bias=-1e-3, arch=arch)
    out[s.slot] = 1.2345e6
    assert s.read(out, 0.02, np.random.default_rng(0)) == 1.2345e6 * (1.0 - 1e-3)
    ss = SensorSet(["N1", "P3"], bias={"N1": 3e-4}, arch=arch)
    out[ss.sensors[0].slot] = 9000.0
    assert list(ss.measure(out)) == [9000.0 * (1.0 + 3e-4), 1.2345e6]
    with pytest.raises(SensorError, match=r"bias = 0.06 is outside the allowed range"):
        Sensor("N1", bias=0.06, arch=arch)
    with pytest.raises(SensorError, match="bias of 'T5': not a sensor of the set"):
        SensorSet(["N1"], bias={"T5": 0.01}, arch=arch)


def test_the_definitions_bias_draw_per_sensor_class():
    """Over 4000 serials each class's sample standard deviation within 4 standard errors
    (1/sqrt(2 N) = 1.1 %, so 4.5 %) of its amplitude; a sensor's bias does not depend on the
    other sensors of the set; flows get none."""
    arch = load_engine(REAL).arch
    t = arch.effect_tables["sensor_bias"]
    names = ["N1", "N2", "P3", "Ps3", "T5", "T25", "Wf", "W5"]
    n = 4000
    draws = np.array([[sensor_biases(arch, names, s).get(k, 0.0) for k in names] for s in range(n)])
    tol = 4.0 / math.sqrt(2 * n)
    for k, name in enumerate(names[:-1]):
        cls = {"N": "speed", "P": "pressure", "T": "temperature", "W": "fuel_flow"}[name[0]]
        assert abs(draws[:, k].std() / t[cls] - 1.0) < tol, name
    assert not draws[:, -1].any()  # W5: no class
    assert abs(np.corrcoef(draws[:, 0], draws[:, 1])[0, 1]) < 4.0 / math.sqrt(n)
    assert sensor_biases(arch, ["T5"], 3) == {"T5": sensor_biases(arch, names, 3)["T5"]}
    assert sensor_biases(arch, ["T5"]) == sensor_biases(arch, ["T5"], t["seed"])
    assert sensor_biases(load_engine(REAL, effects="informed").arch, names) == {}


# ------------------------------------------------------------------ the scenario and both loops
def _scenario(**extra):
    d = {
        "name": "unknowns",
        "duration_s": 0.6,
        "engine": REAL,
        "profiles": {"pla_deg": [[0.0, 60.0], [0.2, 66.0]], "alt_m": 2000.0, "mach": 0.4},
        "sensors": {"names": ["N1", "N2", "P3", "T5"]},
        "real_engine": {"effects": [e for e in NO_SHAPE if e != "sensor_bias"]},
    }
    for k, v in extra.items():
        d[k] = d.get(k, {}) | v if isinstance(v, dict) else v
    return parse_scenario(d, "test")


def test_scenario_tables_parse_and_check_their_ranges():
    sc = _scenario(
        real_engine={"effects": "all", "map_shape": {"seed": 11}},
        sensors={"names": ["N1", "P3"], "bias": {"N1": 3e-4, "P3": -1e-3}},
    )
    assert sc.map_shape == {"seed": 11, "flow_std": 0.005, "eff_std": 0.005}  # the definition's
    assert sc.sensors.bias == {"N1": 3e-4, "P3": -1e-3}
    assert sc.real_engine().map_shape == (11, 0.005, 0.005)
    assert _scenario(real_engine={"effects": "all"}).real_engine().map_shape == (2026, 0.005, 0.005)
    assert _scenario().real_engine().map_shape is None  # the effect off, none given
    bad = [
        (
            {"sensors": {"bias": {"N1": 0.08}}},
            r"sensors.bias.N1 = 0.08 is outside .*\[-0.05, 0.05\]",
        ),
        ({"sensors": {"bias": {"T3": 0.01}}}, "sensors.bias.T3: not a sensor of this scenario"),
        (
            {"real_engine": {"map_shape": {"seed": 1, "flow_std": 0.1}}},
            r"flow_std = 0.1 .*\[0, 0.02\]",
        ),
        ({"real_engine": {"map_shape": {"flow_std": 0.01}}}, "map_shape.seed .* is missing"),
        (
            {"real_engine": {"map_shape": {"seed": 1, "eff": 0.01}}},
            "unknown key real_engine.map_shape.eff",
        ),
    ]
    for extra, match in bad:
        with pytest.raises(ScenarioError, match=match):
            _scenario(**extra)
    plain = _scenario(engine="reference", real_engine={"effects": "all"})
    with pytest.raises(ScenarioError, match="map_shape.flow_std is missing"):
        _scenario(engine="reference", real_engine={"effects": "all", "map_shape": {"seed": 2}})
    assert plain.map_shape is None and plain.sensors.bias == {}


def _both(sc):
    return [run_scenario(sc, loop=loop) for loop in ("python", "compiled")]


def test_both_loops_see_the_map_shape_and_the_sensor_bias():
    base = _scenario()
    sc = _scenario(
        real_engine={"map_shape": {"seed": 11, "flow_std": 0.005, "eff_std": 0.005}},
        sensors={"bias": {"N1": 3e-4, "P3": -1e-3}},
    )
    r0 = run_scenario(base, loop="compiled")
    a, b = _both(sc)
    assert a.meta["loop"] == "python" and b.meta["loop"] == "compiled"
    for name in a.names:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    meta = b.meta["real_engine"]
    assert meta["map_shape"] == {"seed": 11, "flow_std": 0.005, "eff_std": 0.005}
    assert meta["sensor_bias"] == {"N1": 3e-4, "P3": -1e-3}
    assert b.meta["onboard_model"]["is_real_engine"] is False
    # the map shape moves the engine; the bias the readings, exactly value (1 + b)
    assert abs(b["Fn"][0] / r0["Fn"][0] - 1.0) > 1e-5
    for r in (a, b):
        assert np.array_equal(r["meas_N1"], r["N1"] * (1.0 + 3e-4))
        assert np.array_equal(r["meas_N2"], r["N2"])
    # the definition's draw where the effect is on; the scenario's value over it
    drawn = run_scenario(
        _scenario(real_engine={"effects": NO_SHAPE}, sensors={"bias": {"N1": 1e-4}})
    )
    bias = drawn.meta["real_engine"]["sensor_bias"]
    want = sensor_biases(load_engine(REAL).arch, ["N2", "T5"])
    assert bias["N1"] == 1e-4 and bias["N2"] == want["N2"] and bias["T5"] == want["T5"]
