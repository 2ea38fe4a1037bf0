"""One home for errors: every exception and warning class of the package is defined in
turbotrack.errors, exported from turbotrack, derives from the project's base and a built-in, and
is still importable from where it used to live."""

import ast
import importlib
import inspect
import warnings
from pathlib import Path

import pytest

import turbotrack
from turbotrack import errors

SRC = Path(turbotrack.__file__).resolve().parent

# where each class lived before it moved to turbotrack.errors: those imports keep working
OLD_HOMES = {
    "TransientError": "turbotrack.engine.transient",
    "TransientSurgeError": "turbotrack.engine.transient",
    "EstimatorError": "turbotrack.estimation.base",
    "SensorError": "turbotrack.sensors",
    "SimulationError": "turbotrack.simulation.runner",
    "ScenarioError": "turbotrack.simulation.scenario",
    "ClusterError": "turbotrack.batch.cluster",
}


def _classes():
    return [
        obj
        for name, obj in vars(errors).items()
        if inspect.isclass(obj)
        and issubclass(obj, BaseException)
        and obj.__module__ == errors.__name__
    ]


def test_every_exception_class_is_defined_in_errors():
    """No module of the package but errors.py defines a class deriving from an exception."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "errors.py" and path.parent == SRC:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                bases = [ast.unparse(b) for b in node.bases]
                if any(b.endswith(("Error", "Warning", "Exception", "Interrupted")) for b in bases):
                    found.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name}")
    assert not found, found


def test_errors_exported_and_derived():
    classes = _classes()
    assert len(classes) >= 18
    assert sorted(c.__name__ for c in classes) == sorted(errors.__all__)
    for c in classes:
        assert getattr(turbotrack, c.__name__) is c, c
        assert c.__name__ in turbotrack.__all__
        if issubclass(c, Warning):
            assert issubclass(c, errors.TurbotrackWarning) and issubclass(c, UserWarning), c
            continue
        assert issubclass(c, errors.TurbotrackError), c
        if c in (errors.TurbotrackError, errors.Interrupted):
            continue  # Interrupted: on purpose no ValueError/RuntimeError (see errors.py)
        builtins = [
            b
            for b in c.__mro__
            if b.__module__ == "builtins" and b not in (Exception, BaseException, object)
        ]
        assert builtins, f"{c.__name__} derives from no built-in beyond Exception"


@pytest.mark.parametrize("name, module", sorted(OLD_HOMES.items()))
def test_old_import_locations_still_work(name, module):
    assert getattr(importlib.import_module(module), name) is getattr(errors, name)


def test_bad_input_errors_are_value_errors():
    for c in (
        errors.InputError,
        errors.EnvelopeError,
        errors.ScenarioError,
        errors.SensorError,
        errors.EngineDefinitionError,
        errors.LinearizationError,
    ):
        with pytest.raises(ValueError):
            raise c("x")


def test_old_top_level_linearize_name_warns():
    with pytest.warns(
        DeprecationWarning,
        match=r"turbotrack\.linearize is deprecated: use turbotrack\.state_space",
    ):
        f = turbotrack.linearize
    assert f is turbotrack.state_space
    assert "linearize" not in turbotrack.__all__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(AttributeError):
            turbotrack.no_such_name  # noqa: B018
