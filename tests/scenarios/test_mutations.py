"""Property test: validation never raises anything but ScenarioError on mutated scenarios."""

import copy

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planning.world.scenario import Scenario
from scenarios import shipped
from scenarios.loader import ScenarioError, parse_scenario
from scenarios.validate import check_environment

BASE = yaml.safe_load(shipped("tiny").read_text())

junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True),
    st.text(max_size=5),
    st.lists(st.integers(-5, 7000), max_size=4),
    st.lists(st.lists(st.floats(-100, 7000), min_size=0, max_size=3), max_size=5),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


PATHS = [p for p in _paths(BASE) if p]


def _mutate(data, path, value, action):
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    last = path[-1]
    if action == "delete":
        del node[last]
    elif action == "rename" and isinstance(node, dict):
        node[f"{last}x"] = node.pop(last)
    else:
        node[last] = value
    return data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mutations=st.lists(
        st.tuples(st.sampled_from(PATHS), junk, st.sampled_from(["set", "delete", "rename"])),
        min_size=1,
        max_size=3,
    )
)
def test_validation_raises_only_scenario_error(mutations):
    data = BASE
    for path, value, action in mutations:
        try:
            data = _mutate(data, path, value, action)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed the parent
    try:
        scenario = parse_scenario(yaml.safe_dump(data), source_path=shipped("tiny"))
    except ScenarioError as exc:
        assert exc.problems and all(isinstance(p, str) and ": " in p for p in exc.problems)
        return
    assert isinstance(scenario, Scenario)
    problems = check_environment(scenario)
    assert all(isinstance(p, str) for p in problems)
