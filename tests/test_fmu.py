"""The FMU: `turbotrack fmu` writes an FMI 2.0 co-simulation FMU of the engine with its control
and a tracking filter; FMPy (a real FMI client) runs it on a PLA ramp and an altitude and Mach
change, and it gives what turbotrack's own simulate gives on the same inputs, to the last bit."""

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    from turbotrack.cli import main

    path = tmp_path_factory.mktemp("fmu") / "engine.fmu"
    args = ["fmu", "--out", str(path), "--pla", "60", "--estimator", "KTF", "--dt", "0.02"]
    assert main(args) == 0
    return path


def test_the_fmu_describes_itself(fmu):
    md = fmpy.read_model_description(str(fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    causality = {v.name: v.causality for v in md.modelVariables}
    assert {k for k, c in causality.items() if c == "input"} == {"PLA", "alt", "Mach"}
    assert {"Fn", "N1", "N2", "T4", "Wf", "Fn_est"} <= {
        k for k, c in causality.items() if c == "output"
    }


def test_fmu_in_fmpy_equals_simulate(fmu):
    from turbotrack.fmu import scenario_table, simulate_inputs

    dt = 0.02
    t = np.round(np.arange(0.0, 4.0 + dt / 2, dt), 10)
    pla = np.interp(t, [0, 0.5, 1.5, 4], [60, 60, 68, 68])
    alt = np.interp(t, [0, 2, 4], [0, 0, 300])
    mach = np.interp(t, [0, 2, 4], [0, 0, 0.1])
    inputs = np.array(
        list(zip(t, pla, alt, mach)),
        dtype=[("time", float), ("PLA", float), ("alt", float), ("Mach", float)],
    )
    out = fmpy.simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=float(t[-1]),
        step_size=dt,
        output_interval=dt,
        input=inputs,
        output=["Fn", "N1", "N2", "T4", "Fn_est"],
        fmi_type="CoSimulation",
    )
    res = simulate_inputs(scenario_table(pla=60.0, estimator="KTF", dt=dt), t, pla, alt, mach)
    assert len(out) == len(res) == len(t)
    assert np.array_equal(out["time"], res["t"])
    assert res["Fn"][-1] > 1.05 * res["Fn"][0]  # the run does something
    for fmu_name, name in (
        ("Fn", "Fn"),
        ("N1", "N1"),
        ("N2", "N2"),
        ("T4", "T4"),
        ("Fn_est", "Fn_KTF"),
    ):
        assert np.array_equal(out[fmu_name], res[name]), fmu_name  # the same loop, bit for bit


def test_fmu_refuses_bad_input(tmp_path):
    from turbotrack.cli import main

    assert main(["fmu", "--out", str(tmp_path / "x.zip")]) == 2
    assert main(["fmu", "--out", str(tmp_path / "x.fmu"), "--dt", "0.5"]) == 2
    assert main(["fmu", "--out", str(tmp_path / "x.fmu"), "--engine", "reference-real"]) == 2
