import pickle

import numpy as np
import pytest

from planning import objective
from planning.objective import ObjectiveFitness
from planning.objective.rows import ROW_COLUMNS, evaluation_row
from planning.paths.tasks import build_resources
from workers.evaluator import Evaluator, LocalPool, _chunks


@pytest.fixture(scope="module")
def tiny():
    from orchestrator.driver import RunOptions, prepare
    from orchestrator.setups import seed_setups
    from planning.world.arrays import build_scenario_arrays

    prep = prepare(RunOptions("scenarios/tiny.yaml", budget="quick"))
    arrays = build_scenario_arrays(prep.scenario)
    res = build_resources(arrays)
    setups = seed_setups(prep.scenario, prep.table, prep.mtsp, arrays, res.terrain)
    inputs = [(s.problem, s.task, s.weights0, s.model) for s in setups]
    return prep.scenario, arrays, res, inputs


def test_chunks_cover_in_order():
    assert _chunks(7, 3) == [slice(0, 2), slice(2, 5), slice(5, 7)]
    assert _chunks(2, 5) == [slice(0, 1), slice(1, 2)]


def test_seed_task_components_match_objective(tiny):
    _, arrays, res, inputs = tiny
    layout, task, weights, model = inputs[1]
    rng = np.random.default_rng(0)
    from planning.paths.seed_path import initial_population

    genomes = initial_population(layout, 4, rng)
    ev = Evaluator(arrays).evaluate(task, genomes)
    assert ev.components.shape == (4, len(ROW_COLUMNS) + len(task.uav_task.dr_order))
    assert ev.busy_s > 0 and 0 < ev.cpu_s <= ev.busy_s * 1.05 + 1e-3
    for g, row, f in zip(genomes, ev.components, model.score(ev.components, weights),
                         strict=True):
        full = task.fly(res, g)
        assert list(row[:6]) == list(full.components.as_dict().values())
        assert f == objective.fitness_of(full.components, weights)
        assert row[6] == full.forbidden_s
        visited = [bool(full.dr_visited[k]) for k in task.uav_task.dr_order]
        assert list(row[len(ROW_COLUMNS):] > 0.5) == visited
    # any pool size, same numbers
    a = LocalPool([Evaluator(arrays)]).evaluate(task, genomes)
    b = LocalPool([Evaluator(arrays), Evaluator(arrays)]).evaluate(task, genomes, offset=1)
    np.testing.assert_array_equal(a.components, b.components)


def test_adapt_matches_planning_weights(tiny):
    from dataclasses import replace

    from planning.objective.weights import adapt_weights

    scenario, _arrays, res, inputs = tiny
    layout, task, weights, model = inputs[1]
    full = task.fly(res, layout.plan)
    row = evaluation_row(full, task.uav_task.dr_order)
    g = scenario.planner.weights.adapt_every
    assert model.adapt(weights, row, g) == adapt_weights(weights, full,
                                                          scenario.planner.weights, task.uav_task)
    assert model.adapt(weights, row, g + 1) is weights  # not due
    # a path that misses its DRs raises the info weight
    row2 = row.copy()
    row2[len(ROW_COLUMNS):] = 0.0
    factor = scenario.planner.weights.adapt_factor
    assert model.adapt(weights, row2, g).info == weights.info * factor
    assert model.weight_values(replace(weights, info=2.0))["info"] == 2.0


def test_pickle_roundtrip_of_tasks_and_models(tiny):
    _, arrays, _res, inputs = tiny
    layout, task, weights, model = inputs[0]
    for obj in (layout, task, weights, model, task.uav_task):
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
    back = pickle.loads(pickle.dumps(task))
    a = Evaluator(arrays).evaluate(task, layout.plan[None])
    b = Evaluator(pickle.loads(pickle.dumps(arrays))).evaluate(back, layout.plan[None])
    np.testing.assert_array_equal(a.components, b.components)
    assert isinstance(model, ObjectiveFitness)
    # what Evaluator.fly sends back to the driver for the final tables
    full = Evaluator(arrays).fly(task, layout.plan)
    back = pickle.loads(pickle.dumps(full))
    np.testing.assert_array_equal(back.trajectory.data, full.trajectory.data)
    np.testing.assert_array_equal(back.coverage, full.coverage)
