"""Plug-ins are code: which ones may be imported, and importing them safely.

A scenario's ``kind = "package.module:ClassName"`` names a class to import, and importing a
module runs its code with the rights of the user who runs turbotrack. A data file alone (a
scenario someone sent, a batch folder) must not be able to make that happen, so a plug-in's
module is imported only when its import path is one of:

- an entry point in the ``turbotrack.estimators`` group of an installed package (the package's
  author registered it; installing the package was the user's decision);
- a module (``package.module``) or import path (``package.module:ClassName``) the user allowed:
  on the command line (``turbotrack --plugin package.module ...``), in the API
  (:func:`allow`), or in the environment variable ``TURBOTRACK_PLUGINS`` (comma-separated; set
  by :func:`allow` for the worker processes of a local cluster; set it on the workers of a
  remote one).

The import path is checked (dotted identifiers, ``module:Class``) before anything is imported;
a module is found on ``sys.path`` only: a plug-in next to a scenario file is not found because
the scenario is there, only when the user puts its folder on ``PYTHONPATH``. Whatever the
import raises, ``SystemExit`` included, ends in one :class:`PluginError` line.
"""

from __future__ import annotations

import os
import re

from .errors import PluginError

GROUP = "turbotrack.estimators"
ENV = "TURBOTRACK_PLUGINS"
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
_allowed: set[str] = set()


def _check_path(path: str) -> tuple[str, str]:
    if not isinstance(path, str):
        raise PluginError(f"plug-in {path!r}: an import path is a string 'package.module:Class'")
    mod, sep, cls = path.partition(":")
    if not sep or not _PATH.fullmatch(mod) or not _PATH.fullmatch(cls) or "." in cls:
        raise PluginError(
            f"plug-in {path[:80]!r} is not an import path: give 'package.module:ClassName'"
        )
    return mod, cls


def allow(*paths: str) -> None:
    """Allow the plug-ins of these modules (``package.module``) or import paths
    (``package.module:ClassName``), in this process and the worker processes it starts."""
    for p in paths:
        if ":" in p:
            _check_path(p)
        elif not _PATH.fullmatch(p or ""):
            raise PluginError(f"--plugin {p[:80]!r} is not a module name (package.module)")
        _allowed.add(p)
    env = {x for x in os.environ.get(ENV, "").split(",") if x}
    os.environ[ENV] = ",".join(sorted(env | _allowed))


def registered() -> set[str]:
    """The import paths registered as entry points of the ``turbotrack.estimators`` group."""
    from importlib.metadata import entry_points

    try:
        return {ep.value.replace(" ", "") for ep in entry_points(group=GROUP)}
    except Exception:  # noqa: BLE001 - a broken installed distribution is no plug-in
        return set()


def is_allowed(path: str) -> bool:
    mod, _ = _check_path(path)
    allowed = _allowed | {x.strip() for x in os.environ.get(ENV, "").split(",") if x.strip()}
    own = mod == "turbotrack" or mod.startswith("turbotrack.")  # this package: not foreign code
    return own or path in allowed or mod in allowed or path in registered()


def load_class(path: str, what: str = "estimator"):
    """The class named by ``path`` (``package.module:ClassName``), imported only if allowed
    (see the module docstring). Raises :class:`PluginError`."""
    import importlib

    mod_name, cls_name = _check_path(path)
    if not is_allowed(path):
        raise PluginError(
            f"{what} {path!r} is a plug-in: importing it runs the code of module {mod_name!r}, "
            f"so it must be allowed by you, not only named in a file: run with --plugin "
            f"{mod_name} (API: turbotrack.plugins.allow({mod_name!r})), or register it as an "
            f"entry point in the {GROUP!r} group"
        )
    try:
        mod = importlib.import_module(mod_name)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - any failure of the user's code
        kind = "exited" if isinstance(exc, SystemExit) else type(exc).__name__
        raise PluginError(
            f"cannot import {mod_name!r} for {what} {path!r}: {kind}: {str(exc)[:200]}"
        ) from None
    cls = getattr(mod, cls_name, None)
    if cls is None:
        raise PluginError(f"module {mod_name!r} has no {cls_name!r} ({what} {path!r})")
    return cls


__all__ = ["allow", "load_class", "is_allowed", "registered", "PluginError", "GROUP", "ENV"]
