"""The engine with its control (and optionally a tracking filter) as an FMI 2.0 co-simulation FMU.

:class:`EngineStepper` runs turbotrack's sample loop one sample at a time, the steps of the
Python loop of :func:`turbotrack.simulation.run_scenario` in the same order (measure, the
estimator's step, the controller's step, the engine's transient step), so that an FMU driven
with the same inputs gives what ``simulate`` gives. :func:`build_fmu` (``turbotrack fmu``)
writes an FMU with pythonfmu (the ``fmi`` extra): its model is a small generated Python class
that holds an :class:`EngineStepper`; the tool that imports the FMU runs it with a Python that
has turbotrack installed.

The FMU's variables: inputs ``PLA`` [deg], ``alt`` [m], ``Mach`` [-] (their start values the
initial operating point); outputs ``Fn`` [N], ``N1``, ``N2`` [rpm], ``T4``, ``T5`` [K], ``P3``
[Pa], ``Wf`` [kg/s], ``A8`` [m^2] (where the engine has them) and, with an estimator,
``Fn_est`` [N]; parameter ``dt`` [s] (the internal step; a communication step is a whole number
of internal steps). The model is the Python loop's: deterministic, no sensor noise.
"""

from __future__ import annotations

import math
from pathlib import Path


from .errors import TurbotrackError

OUTPUTS = ("Fn", "N1", "N2", "T4", "T5", "P3", "Wf", "A8")
MAX_STEPS = 1_000_000


def scenario_table(engine=None, pla=50.0, alt_m=0.0, mach=0.0, estimator="none", dt=0.02) -> dict:
    """The scenario of an FMU (and of the ``simulate`` run it is checked against): speed control,
    no noise, the given start and estimator."""
    d = {
        "name": "fmu",
        "duration_s": 3600.0,
        "dt_s": float(dt),
        "control": {"mode": "speed"},
        "profiles": {"pla_deg": float(pla), "alt_m": float(alt_m), "mach": float(mach)},
        "sensors": {"noise": "none"},
        "estimators": [] if estimator in (None, "none") else [{"kind": estimator}],
    }
    if engine is not None:
        d["engine"] = str(engine)
    return d


class EngineStepper:
    """One sample at a time of the Python loop (see the module docstring)."""

    def __init__(self, table: dict):
        from .control.baseline import SpeedController
        from .engine.effects import scatter_deltas
        from .engine.model import EngineModel
        from .engine.transient import TransientEngine
        from .simulation import runner as R
        from .simulation.scenario import parse_scenario

        sc = parse_scenario(table, "FMU")
        engine = EngineModel(sc.engine, effects=sc.real_effects)
        if engine.arch.effects:
            raise TurbotrackError(
                f"engine {engine.name!r} has real-engine effects ({', '.join(engine.arch.effects)}): "
                "the FMU runs the onboard model's engine only"
            )
        onboard = R._onboard(sc, engine)
        self.sc, self.engine, self.dt = sc, engine, sc.dt_s
        self.controller = SpeedController(onboard, self.dt, law=sc.law)
        self.sensors = R._sensor_set(sc.sensors, engine)
        hp = sc.health.value(0.0) + scatter_deltas(engine.arch, sc.scatter_seed)
        p0 = R._initial_point(engine, sc, self.controller, hp)
        self.sim = TransientEngine(engine, p0, dt=self.dt, substeps=sc.substeps)
        self.controller.reset(p0.output("Wf"))
        self.estimators = R._build_estimators(onboard, sc, p0)
        names = self.sensors.names
        self._est_idx = [[names.index(n) for n in e.sensor_names] for e in self.estimators]
        self.u_prev = tuple(float(v) for v in p0.u)
        self.flight_prev = self.sim.flight
        self.k = 0
        self._sample()

    def output(self, name: str) -> float:
        """An output of the engine now (``Fn``, ``N1``, ...; ``Fn_est`` the estimate)."""
        if name == "Fn_est":
            return float(self.estimators[0].thrust) if self.estimators else math.nan
        if name in ("Wf", "A8"):
            return (
                float(self.sim.u[self.engine.arch.actuator_names.index(name)])
                if (name in self.engine.arch.actuator_names)
                else math.nan
            )
        try:
            return float(self.sim.output(name))
        except (KeyError, TurbotrackError):
            return math.nan

    def _sample(self) -> None:
        """The first half of a sample at t = k dt: measure, and (k > 0) the estimators' step;
        what the outputs at t show."""
        from .engine.layout import FC_TT

        sim, t = self.sim, self.k * self.dt
        meas_l = self.sensors.measure(sim.out, self.dt, t).tolist()
        self._meas = dict(zip(self.sensors.names, meas_l))
        fc = sim.flight
        self._air = {"alt_m": fc[0], "mach": fc[1], "T2": float(sim.fc[FC_TT])}
        if self.k > 0:
            for est, ix in zip(self.estimators, self._est_idx):
                est.step([meas_l[i] for i in ix], self.u_prev, self.flight_prev)

    def step(self, pla: float, alt_m: float, mach: float) -> None:
        """The rest of the sample at t = k dt with the inputs at t (the controller's step, the
        engine's step to t + dt), then the first half of the next one."""
        sim = self.sim
        wf, a8, wfab = self.controller.step(pla, self._meas, self._air, None)
        sim.set_flight_condition(alt_m, mach, self.sc.dT_K)
        sim.set_inputs(wf, a8, wfab)
        sim.advance()
        self.u_prev = tuple(float(v) for v in sim.u)
        self.flight_prev = sim.flight
        self.k += 1
        if self.k > MAX_STEPS:
            raise TurbotrackError(f"the FMU ran {MAX_STEPS} internal steps: restart it")
        self._sample()


_SLAVE = '''"""turbotrack engine FMU (generated by `turbotrack fmu`): {title}."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

TABLE = {table!r}
OUTPUTS = {outputs!r}


class {cls}(Fmi2Slave):
    author = "turbotrack"
    description = {title!r}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p = TABLE["profiles"]
        self.PLA, self.alt, self.Mach = p["pla_deg"], p["alt_m"], p["mach"]
        self.dt = TABLE["dt_s"]
        for name in ("PLA", "alt", "Mach"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.register_variable(
            Real("dt", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        )
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self._stepper = None

    def exit_initialization_mode(self):
        from turbotrack.fmu import EngineStepper

        table = dict(TABLE, dt_s=float(self.dt))
        table["profiles"] = dict(pla_deg=self.PLA, alt_m=self.alt, mach=self.Mach)
        self._stepper = EngineStepper(table)
        self._publish()

    def _publish(self):
        for name in OUTPUTS:
            setattr(self, name, self._stepper.output(name))

    def do_step(self, current_time, step_size):
        n = round(step_size / self.dt)
        if n < 1 or abs(n * self.dt - step_size) > 1e-9 * max(1.0, step_size):
            self.log(f"step {{step_size}} s is not a multiple of dt = {{self.dt}} s")
            return False
        for _ in range(n):
            self._stepper.step(self.PLA, self.alt, self.Mach)
        self._publish()
        return True
'''


def slave_source(table: dict, cls: str = "TurbotrackEngine") -> str:
    """The Python source of the FMU's model class for the scenario ``table``."""
    est = table["estimators"][0]["kind"] if table["estimators"] else None
    outputs = OUTPUTS + (("Fn_est",) if est else ())
    title = f"engine {table.get('engine', 'reference')} with its speed control" + (
        f" and the {est}" if est else ""
    )
    return _SLAVE.format(table=table, outputs=outputs, cls=cls, title=title)


def build_fmu(out, table: dict) -> Path:
    """Write the FMU for the scenario ``table`` (see :func:`scenario_table`) to ``out``."""
    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        raise TurbotrackError(
            "turbotrack fmu needs pythonfmu: pip install 'turbotrack[fmi]' (or pythonfmu)"
        ) from None
    import tempfile

    out = Path(out)
    if out.suffix != ".fmu":
        raise TurbotrackError(f"--out {out}: an FMU file ends in .fmu")
    EngineStepper(table)  # a bad engine or start fails here, in one line, not inside a tool
    out.parent.mkdir(parents=True, exist_ok=True)
    import hashlib
    import sys

    source = slave_source(table)
    # the slave's module is imported by name, in the builder's process and in the tool's: a name
    # of its own per content, so that two FMUs of one process never share a stale module
    module = "turbotrack_fmu_" + hashlib.sha256(source.encode()).hexdigest()[:16]
    with tempfile.TemporaryDirectory(prefix="turbotrack_fmu_") as tmp:
        script = Path(tmp) / f"{module}.py"
        script.write_text(source)
        try:
            built = Path(FmuBuilder.build_FMU(script, dest=tmp))
        finally:
            sys.modules.pop(module, None)
            if tmp in sys.path:
                sys.path.remove(tmp)
        data = built.read_bytes()
    from .simulation.files import atomic_path

    with atomic_path(out) as t:
        Path(t).write_bytes(data)
    return out


def fmu_command(out=None, *, engine=None, alt_m=0.0, mach=0.0, pla=50.0, estimator="none", dt=0.02):
    """``turbotrack fmu``: build the FMU and say what it holds."""
    import logging

    out = Path(out) if out else Path("turbotrack-out") / "TurbotrackEngine.fmu"
    if not 0.001 <= dt <= 0.1:
        raise TurbotrackError(f"--dt {dt}: the internal step must be in [0.001, 0.1] s")
    table = scenario_table(engine, pla, alt_m, mach, estimator, dt)
    path = build_fmu(out, table)
    outs = OUTPUTS + (("Fn_est",) if estimator not in (None, "none") else ())
    logging.getLogger("turbotrack").info(
        f"turbotrack fmu: wrote {path} (FMI 2.0 co-simulation; inputs PLA, alt, Mach; outputs "
        f"{', '.join(outs)}; step a multiple of dt = {dt} s)"
    )
    return 0


def simulate_inputs(table: dict, t, pla, alt, mach):
    """``simulate``'s run of ``table`` with the inputs as piecewise-linear profiles over the
    times ``t`` (the check of an FMU against turbotrack's own loop): its Results."""
    from .simulation import run_scenario
    from .simulation.scenario import parse_scenario

    d = dict(table, duration_s=float(t[-1]))
    d["profiles"] = {
        "pla_deg": [[float(a), float(b)] for a, b in zip(t, pla)],
        "alt_m": [[float(a), float(b)] for a, b in zip(t, alt)],
        "mach": [[float(a), float(b)] for a, b in zip(t, mach)],
    }
    return run_scenario(parse_scenario(d, "FMU check"), loop="python")


__all__ = ["EngineStepper", "build_fmu", "fmu_command", "scenario_table", "simulate_inputs"]
