import itertools
import pickle

import numpy as np
import pytest

from planning.ga import engine as ga
from planning.ga import island as isl
from planning.ga.registry import KIND_ENGINE, OPERATORS, OperatorSpec

TARGET = np.linspace(-1, 1, 8)


# ---- a cheap synthetic problem (test-only): maximize -|g - target|^2 --------------------


def _blend(parents, problem, rng):
    a, b = parents[0].genome, parents[1].genome
    t = rng.random()
    return [t * a + (1 - t) * b, (1 - t) * a + t * b]


def _jitter(parents, problem, rng):
    return [parents[0].genome + rng.normal(0, problem["sigma"], parents[0].genome.shape)]


OPERATORS.register(OperatorSpec("test_blend", KIND_ENGINE, _blend, arity=2))
OPERATORS.register(OperatorSpec("test_jitter", KIND_ENGINE, _jitter))


class Model:
    feasible_first = False

    def score(self, components, weights):
        return components @ np.asarray(weights)

    def adapt(self, weights, best_components, generation):
        return weights

    def counts(self, components):
        return {"crashed_terrain": 0, "diverged": 0}

    def reference(self, components):
        c = np.asarray(components)
        return np.ones(len(c), dtype=bool), c[:, 0].copy()

    def weight_values(self, weights):
        return {"a": float(weights[0]), "b": float(weights[1])}


def evaluate(genomes):
    g = np.asarray(genomes, dtype=np.float64)
    return ga.Evaluations(np.stack([-((g - TARGET) ** 2).sum(axis=1), np.zeros(len(g))], axis=1))


PARAMS = ga.GaParams(population=12, elites=3, max_generations=40, same_result_limit=10,
                     operations=(ga.Operation(("test_blend", "test_jitter")),))


def make_state(seed=0, island=0):
    rng = np.random.default_rng(seed)
    genomes = rng.normal(0, 2, (PARAMS.population, 8))
    return ga.new_state("seed", "U1", island, genomes, (1.0, 0.0), rng)


def test_elitism_never_lowers_best_and_converges():
    s = make_state()
    recs = isl.run_generations(s, PARAMS, Model(), {"sigma": 0.1}, evaluate, 30)
    best = [r["best_fitness"] for r in recs]
    assert [r["generation"] for r in recs] == list(range(31))
    assert all(b2 >= b1 for b1, b2 in itertools.pairwise(best))
    assert best[-1] > best[0]
    assert np.all(np.diff(s.fitness) <= 0)  # sorted best first


def test_same_seed_same_result_and_resume_from_copy():
    a, b = make_state(5), make_state(5)
    isl.run_generations(a, PARAMS, Model(), {"sigma": 0.1}, evaluate, 10)
    isl.run_generations(b, PARAMS, Model(), {"sigma": 0.1}, evaluate, 4)
    snap = pickle.loads(pickle.dumps(b.copy()))  # a checkpoint
    isl.run_generations(snap, PARAMS, Model(), {"sigma": 0.1}, evaluate, 6)
    np.testing.assert_array_equal(a.genomes, snap.genomes)
    assert a.rng_state == snap.rng_state and a.generation == snap.generation == 10


def test_max_generations_stops():
    p = ga.GaParams(population=6, elites=1, max_generations=3, same_result_limit=99,
                    operations=PARAMS.operations)
    s = ga.new_state("seed", "U", 0, np.zeros((6, 8)), (1.0, 0.0), np.random.default_rng(0))
    recs = isl.run_generations(s, p, Model(), {"sigma": 0.1}, evaluate, 10)
    assert len(recs) == 4 and ga.stopped(s, p)


def test_the_one_loop_stops_at_same_result_when_asked_and_before_a_deadline():
    p = ga.GaParams(population=6, elites=1, max_generations=50, same_result_limit=4,
                    operations=PARAMS.operations)

    def flat(genomes):  # nothing ever improves
        return ga.Evaluations(np.zeros((len(genomes), 2)))

    s = ga.new_state("seed", "U", 0, np.zeros((6, 8)), (1.0, 0.0), np.random.default_rng(0))
    seen = []
    recs = ga.evolve(s, isl.IslandGA(p, Model(), {"sigma": 0.1}, flat), 50,
                     until_same_result=True, on_record=seen.append)
    assert [r["generation"] for r in recs] == list(range(5)) and seen == recs
    assert s.same_result == 4 and ga.stopped(s, p)
    s = ga.new_state("seed", "U", 0, np.zeros((6, 8)), (1.0, 0.0), np.random.default_rng(0))
    assert len(ga.evolve(s, isl.IslandGA(p, Model(), {"sigma": 0.1}, flat), 50,
                         deadline=0.0)) == 1  # generation 0 only


def test_same_result_rule():
    assert ga.same_result(1.0, 2.0, 7) == (2.0, 0)
    assert ga.same_result(1.0, 1.0, 7) == (1.0, 8)
    assert ga.same_result(1.0, 0.5, 0) == (1.0, 1)


class FeasibleFirstModel(Model):
    """Component 0 is the fitness; component 1 > 0 marks a feasible path."""

    feasible_first = True

    def score(self, components, weights):
        return np.asarray(components)[:, 0].copy()

    def counts(self, components):
        return {"crashed_terrain": 0, "diverged": 0}

    def reference(self, components):
        c = np.asarray(components)
        return c[:, 1] > 0, c[:, 0].copy()


def test_feasible_first_ranking():
    comps = np.array([[9.0, 0.0], [2.0, 1.0], [5.0, 1.0], [np.nan, 1.0], [2.0, 1.0],
                      [12.0, 0.0]])
    fitness = comps[:, 0]
    assert ga.rank_order(FeasibleFirstModel(), comps, fitness).tolist() == [2, 1, 4, 3, 5, 0]
    assert ga.rank_order(Model(), comps, fitness).tolist() == [5, 0, 2, 1, 4, 3]
    assert ga.better(1.0, True, 9.0, False, feasible_first=True)
    assert not ga.better(1.0, True, 9.0, False, feasible_first=False)
    assert ga.better(3.0, False, 2.0, False, feasible_first=True)
    assert not ga.better(2.0, True, 2.0, True, feasible_first=True)


def test_same_result_restarts_at_the_first_feasible_best():
    model = FeasibleFirstModel()
    p = ga.GaParams(population=4, elites=1, max_generations=9, same_result_limit=9,
                    operations=PARAMS.operations)
    s = ga.new_state("final", "U", 0, np.zeros((4, 2)), (1.0, 0.0), np.random.default_rng(0))
    isl.evaluate_initial(s, model, lambda g: ga.Evaluations(
        np.array([[10.0, 0.0], [8.0, 0.0], [7.0, 0.0], [6.0, 0.0]])))
    assert not s.best_feasible and s.best_fitness == 10.0
    # the next generation: the old best survives, a worse but feasible child arrives
    isl.advance(s, p, model, np.zeros((3, 2)), ga.Evaluations(
        np.array([[4.0, 1.0], [3.0, 0.0], [2.0, 0.0]])))
    assert s.best_feasible and s.best_fitness == 4.0 and s.same_result == 0
    assert s.components[0].tolist() == [4.0, 1.0]  # the feasible path leads the island
    isl.advance(s, p, model, np.zeros((3, 2)), ga.Evaluations(
        np.array([[20.0, 0.0], [3.0, 0.0], [2.0, 0.0]])))  # fitter, infeasible: no progress
    assert s.best_fitness == 4.0 and s.same_result == 1
    isl.advance(s, p, model, np.zeros((3, 2)), ga.Evaluations(
        np.array([[5.0, 1.0], [3.0, 0.0], [2.0, 0.0]])))
    assert s.best_fitness == 5.0 and s.same_result == 0


def test_roulette_proportional_and_robust():
    rng = np.random.default_rng(1)
    idx = ga.roulette(np.array([-10.0, -10.0, 0.0]), 20000, rng)
    counts = np.bincount(idx, minlength=3) / 20000
    # shifted weights 0.1, 0.1, 10.1
    np.testing.assert_allclose(counts, np.array([0.1, 0.1, 10.1]) / 10.3, atol=0.01)
    idx = ga.roulette(np.array([1.0, -np.inf, 1.0]), 1000, rng)
    assert 1 not in idx and {0, 2} == set(idx)
    assert set(ga.roulette(np.full(3, -np.inf), 100, rng)) <= {0, 1, 2}


def test_migration_moves_best_and_drops_worst():
    model = Model()
    src, dst = make_state(1, island=0), make_state(2, island=1)
    for s in (src, dst):
        isl.evaluate_initial(s, model, evaluate)
    src_best = src.genomes[:2].copy()
    dst_keep = dst.genomes[:-2].copy()
    dst_worst = dst.genomes[-2:].copy()
    m = isl.emigrants(src, 2)
    assert isl.immigrate(dst, model, [m]) == 2
    for g in src_best:
        assert any(np.array_equal(g, h) for h in dst.genomes)
    for g in dst_worst:
        if not any(np.array_equal(g, h) for h in src_best):
            assert not any(np.array_equal(g, h) for h in dst.genomes)
    for g in dst_keep:
        assert any(np.array_equal(g, h) for h in dst.genomes)
    assert np.all(np.diff(dst.fitness) <= 0)
    rec = ga.generation_record(dst, model)
    assert rec["immigrants"] == 2 and ga.generation_record(dst, model)["immigrants"] == 0


def test_pickle_roundtrip_of_exchanged_types():
    s = make_state()
    isl.evaluate_initial(s, Model(), evaluate)
    for obj in (s, isl.emigrants(s, 2), evaluate(s.genomes), ga.Parent(s.genomes[0], 1.0)):
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
    back = pickle.loads(pickle.dumps(s))
    np.testing.assert_array_equal(back.genomes, s.genomes)
    assert back.rng_state == s.rng_state
    assert back.rng().random() == s.rng().random()


def test_registry_and_params_validation():
    assert OPERATORS.get("test_blend").arity == 2
    with pytest.raises(KeyError, match="unknown operator"):
        OPERATORS.get("nope")
    with pytest.raises(ValueError, match="already registered"):
        OPERATORS.register(OperatorSpec("test_blend", KIND_ENGINE, lambda p, q, r: [], arity=2))
    with pytest.raises(ValueError, match="unknown operator 'nope'"):
        ga.GaParams(10, 3, 5, 5, (ga.Operation(("nope",)),))
    with pytest.raises(ValueError, match="unknown operator 'PFFR'"):  # not an engine operator
        ga.GaParams(10, 3, 5, 5, (ga.Operation(("PFFR",)),))
    with pytest.raises(ValueError, match="at least one operation"):
        ga.breed(ga.new_state("seed", "U", 0, np.zeros((4, 2)), 1.0, np.random.default_rng(0)),
                 ga.GaParams(4, 1, 5, 5, ()), None)
    with pytest.raises(ValueError, match="must come first"):
        ga.GaParams(10, 3, 5, 5, (ga.Operation(("test_jitter", "test_blend")),))
    with pytest.raises(ValueError, match="elites"):
        ga.GaParams(3, 3, 5, 5, PARAMS.operations)


def test_elite_rows_float32():
    s = make_state()
    isl.evaluate_initial(s, Model(), evaluate)
    rows = ga.elite_rows(s, 3)
    assert [r["rank"] for r in rows] == [0, 1, 2]
    assert rows[0]["genome"].dtype == np.float32
    assert rows[0]["fitness"] == s.fitness[0]


class DriftingModel(Model):
    """Weights that drift toward the second component; the reference rule only reads the first."""

    def adapt(self, weights, best_components, generation):
        return (weights[0], weights[1] * 3.0 + 1.0)

    def counts(self, components):
        return {"crashed_terrain": 0, "diverged": 0}

    def reference(self, components):
        c = np.asarray(components)
        return c[:, 1] > -1.0, c[:, 0].copy()


def evaluate_two(genomes):
    g = np.asarray(genomes, dtype=np.float64)
    return ga.Evaluations(np.stack([-((g - TARGET) ** 2).sum(axis=1),
                                    -((g + TARGET) ** 2).sum(axis=1)], axis=1))


def test_reference_best_survives_weight_adaptation_and_never_gets_worse():
    s = make_state(3)
    model = DriftingModel()
    recs = isl.run_generations(s, PARAMS, model, {"sigma": 0.3}, evaluate_two, 25, adapt_every=1)
    keys = [(r["best_feasible"], r["best_fitness_ref"]) for r in recs]
    assert all(k2 >= k1 for k1, k2 in itertools.pairwise(keys))
    # by the end the island's weights chase the second component, yet its reference best
    # (first component) is still in the population
    assert s.weights[1] > 1e6
    ok, ref = model.reference(s.components)
    assert (ok[ga.reference_index(s, model)], ref[ga.reference_index(s, model)]) == keys[-1]
    assert int(np.argmax(s.fitness)) != ga.reference_index(s, model)


def test_classical_breeder_counts_operator_use():
    s = make_state(4)
    recs = isl.run_generations(s, PARAMS, Model(), {"sigma": 0.1}, evaluate, 3)
    for r in recs[1:]:
        stats = r["operators"]
        assert set(stats) == {"test_blend", "test_jitter"}
        n_children = PARAMS.population - PARAMS.elites
        assert stats["test_blend"][0] == stats["test_jitter"][0] == n_children
        assert 0 <= stats["test_jitter"][1] <= n_children
