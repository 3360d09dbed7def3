"""The final stage's main loop (§5.5.7): operation draw, operator_repeats, operator counts."""

import math

import numpy as np
import pytest
from final_world import make_world

from planning.ga import engine as ga
from planning.ga import island as isl
from planning.objective import ObjectiveFitness
from planning.objective.rows import ROW
from planning.paths.final import defects, final_breeder, initial_population, propose
from planning.world.scenario import WeightSettings


class CountingPool:
    """Evaluates in-process and records how often each genome was flown."""

    def __init__(self, world):
        self.world = world
        self.batches = []

    def __call__(self, genomes):
        self.batches.append(np.array(genomes))
        return self.world.task.evaluate(self.world.resources, genomes)


def _setup(repeats, proposed=None):
    w = make_world()
    g0 = w.genome(math.pi / 2)  # straight through the FR, misses DR1
    _row, summ = w.fly(g0)
    kw = {} if proposed is None else {"proposed": proposed}
    problem = w.problem(summ, repeats=repeats, **kw)
    model = ObjectiveFitness(w.uav_task, WeightSettings(), w.arrays.n_dr, w.weights)
    params = ga.GaParams(population=8, elites=2, max_generations=5, same_result_limit=9,
                         operations=(ga.Operation(("final_crossover",)),
                                     ga.Operation(("final_mutation",))))
    rng = np.random.default_rng(11)
    state = ga.new_state("final", "U1", 0, initial_population(g0, w.layout, 8, rng),
                         w.weights, rng)
    pool = CountingPool(w)
    isl.evaluate_initial(state, model, pool)
    return w, problem, model, params, state, pool


@pytest.mark.parametrize("repeats", [1, 2, 3])
def test_operator_repeats_bounds_the_resimulations(repeats):
    w, problem, model, params, state, pool = _setup(repeats)
    pool.batches.clear()
    before = state.evaluations
    brood = final_breeder(state, params, problem, model, 6, pool)
    # one batch for all children, then at most repeats - 1 re-simulation rounds
    assert 1 <= len(pool.batches) <= repeats
    assert len(pool.batches[0]) == 6 and all(len(b) <= 6 for b in pool.batches[1:])
    assert state.evaluations - before == sum(len(b) for b in pool.batches[1:])
    assert brood.genomes.shape == (6, w.layout.n_genes)
    assert len(brood.evaluations.summaries) == 6
    assert all(n >= better >= 0 for n, better in brood.operator_stats.values())


def test_without_proposed_operators_only_crossover_and_mutation_are_used():
    _w, problem, model, params, state, pool = _setup(3, proposed=())
    brood = final_breeder(state, params, problem, model, 6, pool)
    assert set(brood.operator_stats) <= {"crossover", "mutation"}
    assert len(pool.batches) == 2  # initial population + one batch: no re-simulation rounds


def test_propose_fixes_the_fr_in_the_pseudo_codes_order():
    w, problem, _model, _params, state, _pool = _setup(3)
    g0 = state.genomes[0]
    row, summ = w.fly(g0)
    assert defects(summ, row, problem)
    child, used = propose(g0, summ, problem, np.random.default_rng(0))
    assert used[0] == "PFFR" and "PTFP" not in used  # the end is within tolerance already
    row2, _ = w.fly(child)
    assert row2[w.layout.n_steps * 0 + 6] == 0.0  # forbidden_s


def test_propose_pulls_an_end_1000_ft_off_to_the_final_point():
    # the last operator of a round rewrites the headings up to the last second: nothing
    # planned before it may keep it out
    w = make_world(start=(1000.0, 2000.0, 1000.0), final=(15000.0, 2000.0, 1000.0),
                   dr_order=())
    genome = w.genome(math.pi / 2 - math.radians(4.0), alt=1200.0)
    row, summ = w.fly(genome)
    assert row[ROW["final_horizontal_ft"]] > 900.0
    child, used = propose(genome, summ, w.problem(summ), np.random.default_rng(0))
    assert "PTFP" in used
    row2, _ = w.fly(child)
    assert row2[ROW["final_horizontal_ft"]] <= 200.0 and row2[ROW["final_alt_error_ft"]] <= 100.0


def test_an_operator_that_fails_is_skipped_and_counted(monkeypatch):
    from planning.paths.final import breeder

    def broken(*_args, **_kw):
        raise ValueError("a geometry it cannot handle")

    monkeypatch.setattr(breeder, "pffr", broken)
    w, problem, model, params, state, pool = _setup(3)
    g0 = state.genomes[0]
    _row, summ = w.fly(g0)
    failed = []
    _child, used = propose(g0, summ, problem, np.random.default_rng(0), failed)
    assert failed == ["PFFR"] and "PFFR" not in used
    assert used[0] == "CALT"  # PFFR did nothing: the FR is climbed over instead (line 30)
    brood = final_breeder(state, params, problem, model, 6, pool)
    errors, better = brood.operator_stats["PFFR:error"]
    assert errors >= 1 and better == 0


def test_final_stage_converges_to_a_good_plan_in_process():
    _w, problem, model, params, state, pool = _setup(3)
    params = ga.GaParams(population=8, elites=2, max_generations=6, same_result_limit=9,
                         operations=params.operations)
    isl.run_generations(state, params, model, problem, pool, 6, breeder=final_breeder)
    ok, _ = model.reference(state.components)
    assert ok.any()  # some plan meets every tolerance: no FR, DR1 visited, end on the point
