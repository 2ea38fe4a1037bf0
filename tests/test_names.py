"""One meaning per name: no public top-level name (function, class, constant) is defined in two
modules of the package, and no public name is bound to two different objects of the package; the
two PLA schedules that used to share the name ``pla_to_n1c`` differ on purpose and only outside
the lever's range."""

import ast
import collections
import importlib
import math
import pkgutil
import sys
import types
from pathlib import Path

import pytest

import turbotrack

SRC = Path(turbotrack.__file__).resolve().parent

# Names still defined twice, each in files another change of release 0.3 is rewriting (the
# coordinator folds them into one definition after merging): name -> the modules, and why.
PENDING = {
    "PAPER_Q": {"turbotrack.estimation.ekf", "turbotrack.estimation.ktf"},  # one value, twice
    "PAPER_R": {"turbotrack.estimation.ekf", "turbotrack.estimation.ktf"},  # one value, twice
    "RPM_PER_RAD_S": {"turbotrack.engine.dynamics", "turbotrack.engine.tstep"},  # one value
    # each C symbol's own name and signature (two symbols; the loop rewrite owns tstep_ptr)
    "SYMBOL": {"turbotrack.engine.cycle_ptr", "turbotrack.engine.tstep_ptr"},
    "SIGNATURE": {
        "turbotrack.engine.cycle_ptr",
        "turbotrack.engine.tstep_ptr",
        "turbotrack.estimation.laws",
    },
    # element kinds vs estimator kinds: two registries, to be named register_element and
    # register_estimator by the changes that own engine/elements.py and estimation/base.py
    "register": {"turbotrack.engine.elements", "turbotrack.estimation.base"},
}


def defined_twice(src_root=SRC) -> dict:
    """Public top-level names (def, class, assignment) defined in more than one module under
    ``src_root``: name -> set of modules."""
    where = collections.defaultdict(set)
    for mod, path in _walk(src_root):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names = [node.name]
            elif isinstance(node, ast.Assign):
                names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names = [node.target.id]
            else:
                names = []
            for n in names:
                if not n.startswith("_"):
                    where[n].add(mod)
    return {n: m for n, m in where.items() if len(m) > 1}


def _walk(root):
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        if not any(p.startswith("_") for p in parts):
            yield ".".join(parts), path


def test_no_public_name_defined_in_two_modules():
    dup = defined_twice()
    new = {n: sorted(m) for n, m in dup.items() if PENDING.get(n) != m}
    assert not new, f"names defined in more than one module: {new}"


def test_the_check_finds_a_doubled_name(tmp_path):
    """The check is able to fail: a package with a constant and a function defined twice."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text('DEFAULT = ("x",)\n\ndef f():\n    pass\n\n_private = 1\n')
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text('DEFAULT = ("x",)\n\ndef f(y):\n    pass\n\n_private = 2\n')
    assert defined_twice(pkg) == {"DEFAULT": {"pkg.a", "pkg.sub.b"}, "f": {"pkg.a", "pkg.sub.b"}}


def bound_twice() -> dict:
    """Public names that two modules of the package bind to different functions or classes of
    the package (an alias such as the 0.2 ``turbotrack.linearize`` = ``state_space`` next to
    ``turbotrack.linear.linearize``); submodules as attributes of their package are not names."""
    for m in pkgutil.walk_packages(turbotrack.__path__, "turbotrack."):
        if not any(p.startswith("_") for p in m.name.split(".")):
            importlib.import_module(m.name)
    objs = collections.defaultdict(dict)
    for mname, mod in sorted(sys.modules.items()):
        if not (mname == "turbotrack" or mname.startswith("turbotrack.")) or mod is None:
            continue
        for k, v in vars(mod).items():
            if k.startswith("_") or isinstance(v, types.ModuleType):
                continue
            if callable(v) and str(getattr(v, "__module__", "")).startswith("turbotrack"):
                objs[k].setdefault(id(v), set()).add(mname)
    return {k: d for k, d in objs.items() if len(d) > 1}


def test_no_public_name_bound_to_two_objects():
    twice = bound_twice()
    new = {k: sorted(sorted(s) for s in d.values()) for k, d in twice.items() if k not in PENDING}
    assert not new, f"one name, two objects: {new}"


def test_linearize_has_one_meaning():
    from turbotrack.linear import LinearModel, linearize, state_space

    assert turbotrack.state_space is state_space
    assert "linearize" not in vars(turbotrack)  # the 0.2 alias is a deprecated __getattr__
    assert linearize.__annotations__["return"] in (LinearModel, "LinearModel")


def test_default_tuners_defined_once():
    from turbotrack import estimation, health, linear

    assert estimation.DEFAULT_TUNERS is health.DEFAULT_TUNERS is linear.DEFAULT_TUNERS


def _old_linear_pla_to_n1c(pla):
    """turbotrack.linear.pla_to_n1c of release 0.2, verbatim, within its range."""
    p = float(pla)
    return 0.6 + 0.4 * (min(p, 70.0) - 20.0) / 50.0


def test_pla_schedules_differ_only_outside_the_lever_range():
    """control.schedules.pla_to_n1c is the controller's schedule: a lever beyond its stops reads
    as at the stop (clamped, never an error inside a run); linear.pla_to_n1c_checked is the same
    schedule for a user-given PLA (trim, linearize): outside [20, 115] deg it raises."""
    from turbotrack.control.schedules import PLA_RANGE, pla_to_n1c
    from turbotrack.errors import EnvelopeError
    from turbotrack.linear import pla_to_n1c_checked

    lo, hi = PLA_RANGE
    assert (lo, hi) == (20.0, 115.0)
    grid = [lo + (hi - lo) * k / 900 for k in range(901)] + [20, 45, 70, 70.0000001, 115]
    for p in grid:  # inside the range: bit for bit the same, and the same as 0.2's
        assert pla_to_n1c_checked(p) == pla_to_n1c(p) == _old_linear_pla_to_n1c(p), p
    for p, clamped in ((0.0, 0.6), (19.9, 0.6), (115.1, 1.0), (130.0, 1.0)):
        assert pla_to_n1c(p) == clamped
        with pytest.raises(EnvelopeError, match=r"pla = .* outside the allowed range \[20, 115\]"):
            pla_to_n1c_checked(p)
    for bad in (math.nan, math.inf, "x", None):
        with pytest.raises(EnvelopeError, match="pla"):
            pla_to_n1c_checked(bad)
