import itertools
import pickle
import time

import numpy as np
import pytest
from workers_helpers import PARAMS, SyntheticModel, SyntheticTask, make_state

from planning.ga import engine as ga
from workers.evaluator import Evaluator, LocalPool, PoolClient, TaskHandle
from workers.island import EpochReport, IslandRunner


@pytest.fixture
def synthetic():
    return SyntheticTask(np.linspace(-1, 1, 6)), SyntheticModel(), PARAMS


def _runner(synthetic, island=0, n_eval=1):
    task, model, params = synthetic
    pool = LocalPool([Evaluator(arrays=None) for _ in range(n_eval)])
    return IslandRunner(make_state(island), params, model, None, pool, task, None, 3)


def test_epoch_records_and_elites(synthetic):
    r = _runner(synthetic)
    rep = r.run_epoch(4)
    assert [x["generation"] for x in rep.records] == [0, 1, 2, 3, 4]
    assert rep.evaluations == 10 + 4 * 7
    assert [e["rank"] for e in rep.elites] == [0, 1, 2] * 5  # every generation
    assert [e["generation"] for e in rep.elites] == [g for g in range(5) for _ in range(3)]
    assert rep.elites[-3]["fitness"] == rep.best_fitness
    assert [e["fitness"] for e in rep.elites[::3]] == [x["best_fitness"] for x in rep.records]
    rep2 = r.run_epoch(4)
    assert [x["generation"] for x in rep2.records] == [5, 6, 7, 8]
    best = [x["best_fitness"] for x in rep.records + rep2.records]
    assert all(b >= a for a, b in itertools.pairwise(best))  # elitism
    rep3 = r.run_epoch(10)
    assert rep3.generation == 12 and rep3.stopped


def test_pool_size_does_not_change_results(synthetic):
    a, b = _runner(synthetic, n_eval=1), _runner(synthetic, n_eval=3)
    a.run_epoch(6)
    b.run_epoch(6)
    np.testing.assert_array_equal(a.state.genomes, b.state.genomes)


def test_migration_between_runners(synthetic):
    a, b = _runner(synthetic, 0), _runner(synthetic, 1)
    a.run_epoch(3)
    b.run_epoch(0)
    sent = a.emigrants(2)
    worst_b = b.state.genomes[-2:].copy()
    assert b.immigrate(sent) == 2
    for g in sent.genomes:
        assert any(np.array_equal(g, h) for h in b.state.genomes)
    for g in worst_b:
        assert not any(np.array_equal(g, h) for h in b.state.genomes)
    rep = b.run_epoch(1)
    assert rep.records[0]["immigrants"] == 2


def test_pickle_roundtrip_of_messages(synthetic):
    r = _runner(synthetic)
    rep = r.run_epoch(2)
    for obj in (rep, r.emigrants(2), r.get_state(), synthetic[0], synthetic[2],
                TaskHandle("ref"), PoolClient([]), ga.Evaluations(np.zeros((2, 6)), None, 1.0)):
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
    back = pickle.loads(pickle.dumps(rep))
    assert isinstance(back, EpochReport) and back.records[0]["generation"] == 0


@pytest.mark.ray
def test_ray_islands_and_pool(ray_session):
    import workers_helpers
    from ray import cloudpickle

    from orchestrator.island_hosts import IslandHosts
    from workers.evaluator import evaluator_actor_class

    cloudpickle.register_pickle_by_value(workers_helpers)  # workers cannot import tests/
    ray = ray_session
    layout = workers_helpers.seed_layout()
    task = SyntheticTask(layout.plan.astype(np.float64) + 1.0)
    model, params = SyntheticModel(), workers_helpers.SEED_PARAMS
    evaluators = [evaluator_actor_class().remote(None) for _ in range(2)]
    hosts = IslandHosts(2, 2)  # one island on each host: migrants travel between processes
    try:
        pool = PoolClient(evaluators)
        islands = [hosts.remote(workers_helpers.seed_state(layout, i), params, model, layout,
                                pool, TaskHandle(ray.put(task)), None, 3) for i in range(2)]
        assert islands[0].host_id != islands[1].host_id
        reps = ray.get([h.run_epoch.remote(3) for h in islands])
        assert [r.generation for r in reps] == [3, 3]
        out = [h.emigrants.remote(2) for h in islands]
        n = ray.get([islands[1].immigrate.remote(out[0]), islands[0].immigrate.remote(out[1])])
        assert n == [2, 2]
        best0 = ray.get(out[0]).genomes[0]
        state1 = ray.get(islands[1].get_state.remote())
        assert any(np.array_equal(best0, g) for g in state1.genomes)
        # the same islands in-process give the same populations
        local = [IslandRunner(workers_helpers.seed_state(layout, i), params, model, layout,
                              LocalPool([Evaluator(None)]), task, None, 3) for i in range(2)]
        for r in local:
            r.run_epoch(3)
        local[1].immigrate(local[0].emigrants(2))
        np.testing.assert_array_equal(state1.genomes, local[1].state.genomes)
    finally:
        hosts.kill()
        for e in evaluators:
            ray.kill(e)


@pytest.mark.ray
def test_islands_on_shared_hosts_run_as_actors_did(ray_session):
    """Three islands on one host: each runs its calls in order and gives the in-process result.

    Calls are sent without waiting (an epoch, the states read, the next epoch...), as the
    epoch loop sends them; a killed host's islands come back, together, on one fresh host.
    """
    import workers_helpers
    from ray import cloudpickle

    from orchestrator.island_hosts import IslandHosts
    from orchestrator.recovery import FaultLog
    from workers.evaluator import evaluator_actor_class

    cloudpickle.register_pickle_by_value(workers_helpers)
    ray = ray_session
    layout = workers_helpers.seed_layout()
    task = SyntheticTask(layout.plan.astype(np.float64) + 1.0)
    model, params = SyntheticModel(), workers_helpers.SEED_PARAMS
    evaluators = [evaluator_actor_class().remote(None) for _ in range(2)]
    hosts = IslandHosts(1, 3)
    try:
        pool = PoolClient(evaluators)
        args = (params, model, layout, pool, TaskHandle(ray.put(task)), None, 3)
        islands = [hosts.remote(workers_helpers.seed_state(layout, i), *args, name=f"U/{i}")
                   for i in range(3)]
        refs = [[h.run_epoch.remote(1), h.get_state.remote(), h.run_epoch.remote(2),
                 h.get_state.remote()] for h in islands]
        got = [ray.get(r) for r in refs]
        assert [[g[0].generation, g[1].generation, g[2].generation, g[3].generation]
                for g in got] == [[1, 1, 3, 3]] * 3
        local = [IslandRunner(workers_helpers.seed_state(layout, i), params, model, layout,
                              LocalPool([Evaluator(None)]), task, None, 3) for i in range(3)]
        for r, g in zip(local, got, strict=True):
            r.run_epoch(1)
            np.testing.assert_array_equal(g[1].genomes, r.state.genomes)
            r.run_epoch(2)
            np.testing.assert_array_equal(g[3].genomes, r.state.genomes)
        assert ray.get(hosts.hosts[0].islands.remote()) == 3
        islands[0].kill()
        # ray.kill only asks for the kill: a call already on its way may still be answered.
        deadline = time.monotonic() + 60.0
        with pytest.raises(ray.exceptions.RayActorError):
            while time.monotonic() < deadline:
                ray.get(islands[1].ping.remote())
                time.sleep(0.05)
        log = FaultLog()
        again = [hosts.replace(h, log) for h in islands]
        assert len({h.host_id for h in again}) == 1 and again[0].host_id != islands[0].host_id
        assert [e["islands"] for e in log.events] == [["U/0", "U/1", "U/2"]]
        assert ray.get([h.ping.remote() for h in again]) == [True] * 3
    finally:
        hosts.kill()
        for e in evaluators:
            ray.kill(e)


@pytest.mark.ray
def test_a_shared_problem_travels_without_its_arrays(ray_session):
    """The problem's arrays stay out of its bytes and come back from the one stored copy."""
    from workers.island import SharedProblem

    ray = ray_session
    arrays = {"heights": np.arange(1_000_000, dtype=np.float64)}  # a ScenarioArrays stand-in
    problem = {"arrays": arrays, "again": arrays, "own": np.ones(3)}
    shared = SharedProblem(problem, arrays, ray.put(arrays))
    assert len(shared.data) < 10_000  # 8 MB of arrays left out
    back = ray.get(ray.put(shared)).resolve()
    assert back["arrays"] is back["again"]
    np.testing.assert_array_equal(back["arrays"]["heights"], arrays["heights"])
    assert not back["arrays"]["heights"].flags.writeable  # read in place from the store
    np.testing.assert_array_equal(back["own"], np.ones(3))
