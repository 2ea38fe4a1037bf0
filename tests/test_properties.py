"""Property-based tests (hypothesis) of the engine-definition and scenario parsers: random text and
randomly mutated documents raise nothing but the project's own errors, and never hang."""

import copy
import math
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from turbotrack.engine.arch import build_architecture
from turbotrack.engine.definition import packaged_engine_text, parse_engine
from turbotrack.errors import TurbotrackError
from turbotrack.simulation.scenario import _read, load_scenario, parse_scenario

ENGINES = {n: tomllib.loads(packaged_engine_text(n)) for n in ("reference", "turbojet", "hbtf")}
SCENARIOS = {n: tomllib.loads(_read(n)[0]) for n in ("P1", "P5", "B4", "turbojet_P1", "hbtf_P1")}

# what a TOML value can be, including the values a user gets wrong
scalars = st.one_of(
    st.integers(-(10**6), 10**6),
    st.integers(),
    st.booleans(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e4, 1e4),
    st.text(max_size=12),
    st.sampled_from(["", "fan", "N1", "4", "none", "optimal", "speed"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)


def _paths(doc, prefix=()):
    """Every (container path, key) of a nested table."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc)
    for k, v in items:
        yield prefix, k
        if isinstance(v, (dict, list)):
            yield from _paths(v, prefix + (k,))


def _at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


@st.composite
def mutated(draw, docs):
    """A document of ``docs`` with 1-4 mutations: a value replaced, a key deleted, a key added,
    a number scaled or negated, an array element duplicated."""
    doc = copy.deepcopy(docs[draw(st.sampled_from(sorted(docs)))])
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(doc))
        if not paths:
            break
        path, key = draw(st.sampled_from(paths))
        parent = _at(doc, path)
        op = draw(st.sampled_from(["replace", "delete", "add", "scale", "duplicate"]))
        if op == "replace":
            parent[key] = draw(values)
        elif op == "delete":
            del parent[key]
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = draw(values)
        elif (
            op == "scale"
            and isinstance(parent[key], (int, float))
            and not isinstance(parent[key], bool)
        ):
            parent[key] = parent[key] * draw(
                st.sampled_from([-1.0, 0.0, 0.5, 2.0, 10.0, 1e6, math.inf, math.nan])
            )
        elif op == "duplicate" and isinstance(parent[key], list) and parent[key]:
            parent[key].append(copy.deepcopy(parent[key][0]))
    return doc


FAST = settings(max_examples=1500, deadline=5000, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(mutated(ENGINES))
def test_mutated_engine_definitions_raise_only_project_errors(doc):
    try:
        build_architecture(doc, "mutated.toml", "")
    except TurbotrackError:
        pass


@settings(max_examples=150, deadline=20000, suppress_health_check=[HealthCheck.too_slow])
@given(mutated(ENGINES))
def test_mutated_engines_that_parse_also_size_or_fail_cleanly(doc):
    """Past the parser, the sizing walk and the design-point check run on the mutated engine."""
    from turbotrack import EngineModel
    from turbotrack.engine.definition import EngineDefinition

    try:
        arch = build_architecture(doc, "mutated.toml", "")
        EngineModel(EngineDefinition(arch.name, arch, "", "mutated.toml", "mutated"))
    except TurbotrackError:
        pass


@FAST
@given(st.text(max_size=400))
def test_random_text_is_not_an_engine(text):
    with pytest.raises(TurbotrackError):
        parse_engine(text, "random.toml")


@FAST
@given(mutated(SCENARIOS))
def test_mutated_scenarios_raise_only_project_errors(doc):
    try:
        parse_scenario(doc, "mutated.toml")
    except TurbotrackError:
        pass


@settings(max_examples=300, deadline=5000)
@given(st.binary(max_size=300))
def test_random_bytes_are_not_a_scenario(tmp_path_factory, data):
    f = tmp_path_factory.mktemp("s") / "random.toml"
    f.write_bytes(data)
    with pytest.raises(TurbotrackError):
        load_scenario(f)
