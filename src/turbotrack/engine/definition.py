"""Engine definition files (TOML): loading, validation, and the packaged engines.

A definition file describes the architecture (``[[elements]]`` joined by named stations,
``[[shafts]]``), the design point and what it sizes (``[design]``) and the control defaults
(``[control]``); see :mod:`turbotrack.engine.arch` for the graph it becomes and
``engine/data/reference.toml`` for a commented example. Every field is checked on load; a
malformed or incomplete file raises :class:`~turbotrack.errors.EngineDefinitionError` naming the
file, the element and the field.

Packaged engines (by name): ``reference`` (the paper's two-spool mixed-flow afterburning
turbofan), ``turbojet`` (the single-spool turbojet of the pyCycle example cycles) and ``hbtf``
(a two-spool separate-flow high-bypass turbofan of the CFM56 class); ``reference-real`` is the
reference engine with the effects a real engine has and the lean model leaves out
(:mod:`turbotrack.engine.effects`): its lean version (``effects="none"``) is ``reference``.
"""

from __future__ import annotations

import functools
import hashlib
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .arch import Architecture, build_architecture
from ..errors import EngineDefinitionError
from ..safe_io import loads_toml, read_text

PACKAGED_ENGINES = ("reference", "reference-real", "turbojet", "hbtf", "pycycle-hbtf")


@dataclass(frozen=True)
class EngineDefinition:
    """One engine definition: its architecture, source and text. Build with :func:`load_engine`."""

    name: str
    arch: Architecture
    text: str
    source: str = "<reference>"
    sha256: str = ""
    base_dir: str = ""

    @property
    def effects(self) -> frozenset:
        """The effects on (:mod:`turbotrack.engine.effects`)."""
        return self.arch.effects

    def with_effects(self, effects) -> "EngineDefinition":
        """The same definition with only ``effects`` on (names, "all" or "none"; "none" is the
        lean onboard model of the definition)."""
        return parse_engine(self.text, self.source, self.base_dir, effects=effects)

    @property
    def design(self) -> dict:
        """The design point: alt_m [m], mach [-], dT_K [K], and W_kg_s or Fn_N."""
        return self.arch.design

    @property
    def alt_m(self) -> float:
        return self.arch.design["alt_m"]

    @property
    def mach(self) -> float:
        return self.arch.design["mach"]

    @property
    def dT_K(self) -> float:
        return self.arch.design["dT_K"]


def parse_engine(
    text: str, source: str = "<string>", base_dir: str = "", effects=None
) -> EngineDefinition:
    """Parse and validate the TOML text of an engine definition (map paths resolve relative to
    ``base_dir``); ``effects`` keeps a subset of its effects on (names, "all" or "none")."""
    if len(text) > 2_000_000:
        raise EngineDefinitionError(
            f"{source}: {len(text)} characters: an engine definition is at most 2 000 000"
        )
    try:
        doc = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise EngineDefinitionError(f"{source}: not valid TOML: {exc}") from None
    except ValueError as exc:  # nested too deeply, an integer over 4300 digits
        raise EngineDefinitionError(f"{source}: not an engine definition: {exc}") from None
    arch = build_architecture(doc, source, base_dir, effects)
    key = text
    if arch.effects != arch.configured:  # a subset: another engine than the file's
        key += "\n# effects: " + ",".join(sorted(arch.effects))
    return EngineDefinition(
        arch.name, arch, text, source, hashlib.sha256(key.encode()).hexdigest(), base_dir
    )


def packaged_engine_text(name: str = "reference") -> str:
    """The TOML text of a packaged engine (``reference``, ``turbojet``, ``hbtf``)."""
    if name not in PACKAGED_ENGINES:
        raise EngineDefinitionError(
            f"unknown packaged engine {name!r} (packaged: {', '.join(PACKAGED_ENGINES)})"
        )
    return resources.files("turbotrack.engine").joinpath(f"data/{name}.toml").read_text("utf-8")


def reference_engine_text() -> str:
    """The TOML text of the packaged reference engine."""
    return packaged_engine_text("reference")


def load_engine(path: str | Path | None = None, effects=None) -> EngineDefinition:
    """Load an engine definition: a file path, a packaged engine's name, or ``None`` (the
    reference engine); ``effects`` keeps a subset of its effects on (names, "all" or "none")."""
    if path is None:
        path = "reference"
    if isinstance(path, str) and path in PACKAGED_ENGINES:
        try:
            key = _effects_key(effects)
        except TypeError:  # not a collection of names: parse_engine says what is wrong
            return parse_engine(packaged_engine_text(path), f"{path}.toml", effects=effects)
        return _packaged(path, key)
    p = Path(path)
    try:
        text = read_text(p, limit=2_000_000)  # a regular file, its size checked first
    except UnicodeDecodeError:
        raise EngineDefinitionError(f"{p}: engine file is not UTF-8 text") from None
    except OSError as exc:
        hint = "" if p.suffix else f" (packaged engines: {', '.join(PACKAGED_ENGINES)})"
        raise EngineDefinitionError(f"{p}: cannot read engine file: {exc.strerror}{hint}") from None
    return parse_engine(text, str(p), str(p.parent), effects=effects)


def _effects_key(effects):
    """``effects`` as a hashable key (a name, "all", "none", None or a collection of names)."""
    if effects is None or isinstance(effects, str):
        return effects
    key = tuple(sorted(effects))
    hash(key)  # a TypeError for names that are not strings
    return key


@functools.lru_cache(maxsize=32)
def _packaged(name: str, effects):
    """A packaged engine's definition, parsed once a process for each effects selection (a
    definition is immutable; a fleet study loads the same two for every run)."""
    return parse_engine(
        packaged_engine_text(name),
        f"{name}.toml",
        effects=list(effects) if isinstance(effects, tuple) else effects,
    )
