import numpy as np

import planning.paths.seed_path  # noqa: F401  (registers the seed operators)
from planning.ga import engine as ga
from planning.ga.registry import KIND_ENGINE, OPERATORS, OperatorSpec


class SyntheticTask:
    """Test-only evaluation task: components = [-(g - target)^2 sum, 0, 0, 0, 0, 0]."""

    def __init__(self, target):
        self.target = np.asarray(target, dtype=np.float64)

    def evaluate(self, resources, genomes):
        g = np.asarray(genomes, dtype=np.float64)
        comps = np.zeros((len(g), 6))
        comps[:, 0] = -((g - self.target) ** 2).sum(axis=1)
        return ga.Evaluations(comps)


class SyntheticModel:
    feasible_first = False

    def score(self, components, weights):
        return np.asarray(components)[:, 0] * weights

    def adapt(self, weights, best_components, generation):
        return weights

    def counts(self, components):
        return {"crashed_terrain": 0, "diverged": 0}

    def reference(self, components):
        c = np.asarray(components)
        return np.ones(len(c), dtype=bool), c[:, 0].copy()

    def weight_values(self, weights):
        return {"info": weights, "force": 0.0, "forbidden": 0.0, "final_point": 0.0,
                "energy": 0.0}


def _blend(parents, problem, rng):
    a, b = parents[0].genome, parents[1].genome
    t = rng.random()
    return [t * a + (1 - t) * b, (1 - t) * a + t * b]


def _jitter(parents, problem, rng):
    return [parents[0].genome + rng.normal(0, 0.1, parents[0].genome.shape)]


OPERATORS.register(OperatorSpec("test_w_blend", KIND_ENGINE, _blend, arity=2))
OPERATORS.register(OperatorSpec("test_w_jitter", KIND_ENGINE, _jitter))


PARAMS = ga.GaParams(population=10, elites=3, max_generations=12, same_result_limit=50,
                     operations=(ga.Operation(("test_w_blend", "test_w_jitter")),))


def make_state(island, seed=0):
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed).spawn(4)[island]))
    return ga.new_state("seed", "U", island, rng.normal(0, 2, (PARAMS.population, 6)), 1.0, rng)


def seed_layout():
    """A small real seed-path layout (the operators' problem) for Ray tests."""
    from types import SimpleNamespace

    from planning.paths.seed_path import build_layout

    uav = SimpleNamespace(id="U", start=(0.0, 0.0, 1200.0), final=(0.0, 0.0, 1300.0),
                          mission_time_s=400, start_heading_rad=0.3, start_airspeed_fps=70.0)
    aircraft = SimpleNamespace(airspeed_fps=(55.0, 95.0), min_agl_ft=300.0)
    legs = [np.array([[0.0, 0.0], [0.0, 7000.0]]), np.array([[0.0, 7000.0], [0.0, 0.0]])]
    return build_layout(uav, aircraft, legs)


def seed_state(layout, island, seed=0):
    from planning.paths.seed_path import initial_population

    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed).spawn(4)[island]))
    return ga.new_state("seed", "U", island, initial_population(layout, 10, rng), 1.0, rng)


SEED_PARAMS = ga.GaParams(population=10, elites=3, max_generations=12, same_result_limit=50,
                          operations=(ga.Operation(("seed_crossover", "seed_mutation")),))
