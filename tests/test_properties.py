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


# --- issue 24: trust boundaries ----------------------------------------------------------

from turbotrack.batch.cluster import ClusterError, TLSFiles, check_scheduler  # noqa: E402
from turbotrack.batch.dataset import RunDataset, row_sha256  # noqa: E402
from turbotrack.batch.results import ResultRefused, check_row, unpack  # noqa: E402
from turbotrack.plugins import PluginError, load_class  # noqa: E402
from turbotrack.safe_io import loads_json, loads_toml, number_in  # noqa: E402

_DS = RunDataset("/nonexistent", ["run", "noise_seed", "status", "error", "wall_s", "x"])
_BASE = {"run": 2, "noise_seed": 7}
row_values = st.one_of(
    scalars, st.binary(max_size=8), st.lists(scalars, max_size=3), st.integers(2**63, 2**70)
)


@given(st.text(max_size=60))
def test_any_scheduler_text_is_an_address_or_a_cluster_error(text):
    try:
        a = check_scheduler(text)
    except ClusterError:
        return
    assert a.startswith("tcp://")  # without certificates only tcp:// gets through


@given(st.sampled_from(["tcp", "tls", "http", "inproc", "ucx", "ws", ""]), st.text(max_size=20))
def test_scheduler_schemes(scheme, rest):
    try:
        a = check_scheduler(f"{scheme}://{rest}", TLSFiles())
    except ClusterError:
        return
    assert a.startswith("tcp://")  # tls:// needs certificates, the others are refused


@given(st.binary(max_size=200))
def test_random_bytes_are_no_result(raw):
    try:
        row = unpack(raw)
    except ResultRefused:
        return
    try:
        check_row(row, _BASE, _DS)
    except ResultRefused:
        return


@given(st.dictionaries(st.sampled_from(_DS.columns + ["y", ""]), row_values, max_size=8))
def test_random_rows_are_refused_or_valid(d):
    import msgpack

    try:
        raw = msgpack.packb(d)
    except (OverflowError, TypeError):  # not even msgpack: a worker cannot send it
        return
    try:
        row = check_row(unpack(raw), _BASE, _DS)
    except ResultRefused:
        return
    assert row["run"] == 2 and row["noise_seed"] == 7 and row["status"] in ("ok", "failed")
    assert (row["status"] == "ok") == (row["error"] == "")
    for k in ("wall_s", "x"):
        assert row.get(k) is None or math.isfinite(row[k])


@given(st.lists(st.floats(allow_nan=True), min_size=1, max_size=5), st.integers(0, 4), st.data())
def test_a_changed_value_changes_the_row_checksum(values, i, data):
    i = i % len(values)
    names = [f"c{k}" for k in range(len(values))]
    other = data.draw(st.floats(allow_nan=True))
    if math.isnan(other) and math.isnan(values[i]):
        return  # every NaN is written "nan" whatever its sign bit: a NaN carries no value
    if other == values[i] and math.copysign(1, other) == math.copysign(1, values[i]):
        return  # the same value (0.0 and -0.0 differ: their repr does)
    changed = list(values)
    changed[i] = other
    assert row_sha256(names, values) != row_sha256(names, changed)


@given(st.text(max_size=80))
def test_random_plugin_paths_raise_only_plugin_errors(text):
    with pytest.raises(PluginError):
        load_class(text)  # never allowed here: nothing is imported


@given(st.text(max_size=200))
def test_random_text_parses_or_is_a_value_error(text):
    for f in (loads_toml, loads_json):
        try:
            f(text)
        except ValueError:
            pass


@given(st.integers(4301, 6000))
def test_integers_over_4300_digits_are_value_errors(n):
    with pytest.raises(ValueError, match="more than 4300 digits"):
        loads_toml(f"x = {'9' * n}")
    with pytest.raises(ValueError, match="more than 4300 digits"):
        loads_json("9" * n)


@given(st.one_of(scalars, st.integers(10**300, 10**400)))
def test_number_in_accepts_only_finite_numbers_in_range(v):
    try:
        x = number_in(v, "n1", 0.1, 1.3)
    except ValueError as exc:
        assert "n1" in str(exc)
        return
    assert 0.1 <= x <= 1.3
