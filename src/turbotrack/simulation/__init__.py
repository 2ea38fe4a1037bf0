"""Closed-loop simulation: scenario files, the runner, results, health profiles.

Example::

    from turbotrack.simulation import run_scenario
    res = run_scenario("P1")              # a packaged scenario, or a path to a TOML file
    df = res.to_dataframe()
    res.write("out"); res.plot("out/P1.png")
"""

from .health_profiles import HealthEvent, HealthProfile, paper_sequence
from .results import Results, Signal
from .runner import SimulationError, run_scenario, simulate_command
from .scenario import Profile, Scenario, ScenarioError, load_scenario, parse_scenario

__all__ = [
    "run_scenario",
    "simulate_command",
    "SimulationError",
    "Results",
    "Signal",
    "Scenario",
    "ScenarioError",
    "Profile",
    "load_scenario",
    "parse_scenario",
    "HealthEvent",
    "HealthProfile",
    "paper_sequence",
]
