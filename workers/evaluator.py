"""The evaluator pool: one actor per cluster CPU, each holding the scenario (SPEC §8).

An :class:`Evaluator` is built once per process from the :class:`ScenarioArrays` (put in the
object store once by the driver, so every evaluator on a node maps the same shared-memory
copy) and the aircraft's compiled closed-loop model; its kernels are compiled (or loaded from
numba's cache) by :meth:`Evaluator.warm_up` before the GA starts. It evaluates batches of
genomes for a *task* — any object with ``evaluate(resources, genomes) -> Evaluations`` — and
returns fitness components, never fitness: fitness depends on the island's weights and is
computed on the island, so a result does not depend on which evaluator produced it.

:class:`SeedPathTask` is the task of the seed-path stage: decode the genome
(:func:`planning.seed_path.decode`), fly it (:func:`planning.simulate.simulate`) and score it
(:func:`planning.objective.evaluate`). :class:`ObjectiveFitness` is the matching
:class:`planning.ga.FitnessModel` (weights of :mod:`planning.weights`).

:class:`PoolClient` is how an island talks to the pool: a batch is split into one chunk per
evaluator, chunk ``i`` goes to evaluator ``(offset + i) % n``, and the results are joined in
order. :class:`LocalPool` does the same in-process (tests, ``--cpus 0`` debugging).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np

from planning import ga

__all__ = [
    "COMPONENT_COLUMNS",
    "EvalResources",
    "Evaluator",
    "LocalPool",
    "ObjectiveFitness",
    "PoolClient",
    "SeedPathTask",
    "TaskHandle",
    "build_resources",
    "evaluator_actor_class",
]


# --------------------------------------------------------------------------- evaluator


@dataclass(frozen=True, eq=False)
class EvalResources:
    """What every evaluation reads: scenario arrays, terrain view and flight model."""

    arrays: Any  # planning.scenario_arrays.ScenarioArrays
    terrain: Any  # planning.terrain.Terrain over arrays.heights_ft
    flight_model: Any  # planning.autopilot.ClosedLoopModel
    objective: Any  # planning.objective.Evaluator (reused trajectory buffer)


def build_resources(arrays) -> EvalResources:
    """Build the per-process evaluation resources from the scenario arrays (no copy)."""
    from planning import objective
    from planning.autopilot import closed_loop_model
    from planning.terrain import Terrain

    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    model = closed_loop_model(arrays.aircraft_model)
    return EvalResources(arrays, terrain, model, objective.Evaluator(arrays, model))


class Evaluator:
    """Evaluates batches of genomes; one per CPU when run as an actor.

    Parameters
    ----------
    arrays : planning.scenario_arrays.ScenarioArrays
        The scenario (pass the ObjectRef of one ``ray.put``; Ray resolves it).
    """

    def __init__(self, arrays):
        self.arrays = arrays
        self._resources: EvalResources | None = None

    @property
    def resources(self) -> EvalResources | None:
        """The evaluation resources, built on first use (``None`` without arrays)."""
        if self._resources is None and self.arrays is not None:
            self._resources = build_resources(self.arrays)
        return self._resources

    def warm_up(self, task=None) -> float:
        """Build resources and compile kernels (one evaluation of ``task``); return seconds."""
        t0 = time.perf_counter()
        res = self.resources
        if task is not None and hasattr(task, "warm_up"):
            task.warm_up(res)
        return time.perf_counter() - t0

    def evaluate(self, task, genomes: np.ndarray) -> ga.Evaluations:
        """Evaluate ``genomes`` ``(K, G)`` for ``task``; ``busy_s`` is the time it took."""
        t0 = time.perf_counter()
        ev = task.evaluate(self.resources, np.asarray(genomes))
        ev.busy_s = time.perf_counter() - t0
        return ev

    def fly(self, task, genome: np.ndarray):
        """Re-fly one genome of ``task`` keeping trajectory and coverage (final tables)."""
        return task.fly(self.resources, np.asarray(genome), keep=True)

    def refine(self, task):
        """Return ``task`` with its plan re-aimed by flying it, if that raises its fitness.

        See :func:`planning.seed_path.refine_plan`; fitness under the task's weights.
        """
        import dataclasses

        from planning.objective import Commands
        from planning.seed_path import refine_plan

        res = self.resources
        every = round(1.0 / res.objective.sample_dt_s)

        def positions(genome, seconds):
            c = task.commands(res, genome)
            seconds = max(1, int(seconds))
            m = -(-seconds // 5)
            short = Commands(c.heading_cmd_rad[:seconds], c.airspeed_cmd_fps[:m],
                             c.alt_cmd_ft[:m])
            traj = res.objective.fly(task.uav_task, short, copy=False)
            pos = np.stack([traj["east_ft"][::every], traj["north_ft"][::every]], axis=1)
            if len(pos) < seconds + 1:  # diverged: hold the last position
                pos = np.concatenate([pos, np.repeat(pos[-1:], seconds + 1 - len(pos), axis=0)])
            return pos[:seconds + 1]

        refined = dataclasses.replace(task, layout=refine_plan(task.layout, positions))
        old = task.fly(res, task.layout.plan).fitness  # under the task's initial weights
        new = refined.fly(res, refined.layout.plan).fitness
        return refined if new > old else task

    def ping(self) -> bool:
        """Liveness check."""
        return True


def evaluator_actor_class():
    """The Ray actor class of :class:`Evaluator` (one CPU each); imports Ray lazily."""
    import ray

    return ray.remote(num_cpus=1, max_restarts=0)(Evaluator)


# --------------------------------------------------------------------------- pools


def _chunks(n: int, parts: int) -> list[slice]:
    bounds = np.linspace(0, n, min(parts, n) + 1).round().astype(int)
    return [slice(a, b) for a, b in pairwise(bounds.tolist()) if b > a]


class PoolClient:
    """An island's handle on the evaluator pool (picklable: it holds actor handles).

    Parameters
    ----------
    handles : list of ray.actor.ActorHandle
        The evaluator actors.
    chunks_per_evaluator : int
        A batch is cut into ``chunks_per_evaluator * len(handles)`` chunks.
    """

    def __init__(self, handles: list, chunks_per_evaluator: int = 1):
        self.handles = list(handles)
        self.chunks_per_evaluator = chunks_per_evaluator

    def evaluate(self, task, genomes: np.ndarray, offset: int = 0) -> ga.Evaluations:
        """Evaluate ``genomes`` on the pool; results in input order."""
        import ray

        n = len(self.handles)
        refs = [
            self.handles[(offset + i) % n].evaluate.remote(_unwrap(task), genomes[sl])
            for i, sl in enumerate(_chunks(len(genomes), n * self.chunks_per_evaluator))
        ]
        return ga.Evaluations.concat(ray.get(refs))


class LocalPool:
    """In-process stand-in for :class:`PoolClient` over plain :class:`Evaluator` objects."""

    def __init__(self, evaluators: list[Evaluator]):
        self.evaluators = list(evaluators)

    def evaluate(self, task, genomes: np.ndarray, offset: int = 0) -> ga.Evaluations:
        """Evaluate ``genomes`` in this process, chunked as the Ray pool would."""
        n = len(self.evaluators)
        parts = [self.evaluators[(offset + i) % n].evaluate(_unwrap(task), genomes[sl])
                 for i, sl in enumerate(_chunks(len(genomes), n))]
        return ga.Evaluations.concat(parts)


# --------------------------------------------------------------------------- seed-path stage

#: Columns of the components array the evaluator returns, in order. The first six are the
#: objective's components (SPEC §5, :data:`results.schemas.COMPONENTS`); the rest are what
#: weight adaptation needs (:func:`planning.weights.adapt_weights`), followed by one
#: "entered" flag per assigned DR in visiting order.
COMPONENT_COLUMNS = (
    "info", "forces", "forbidden", "final_dist_ft", "energy_ft_lbf", "clearance",
    "forbidden_s", "crashed", "path_length_ft",
)
N_OBJECTIVE = 6


@dataclass(frozen=True)
class TaskHandle:
    """An ObjectRef of a task, unwrapped by :class:`PoolClient` before each call.

    Islands receive this instead of the bare ref: Ray would resolve a bare ref passed to the
    island's constructor, and the island would then ship the whole task with every batch.
    """

    ref: Any


def _unwrap(task):
    return task.ref if isinstance(task, TaskHandle) else task


@dataclass(frozen=True, eq=False)
class SeedPathTask:
    """Evaluation task of the seed-path stage for one UAV.

    Parameters
    ----------
    layout : planning.seed_path.SeedLayout
        Chromosome layout (decoding).
    uav_task : planning.objective.UavTask
        Start, final point, DR order.
    weights : planning.weights.Weights
        Any weights: the objective needs some, but only the components are returned.
    """

    layout: Any
    uav_task: Any
    weights: Any

    def commands(self, resources: EvalResources, genome: np.ndarray):
        """Decode ``genome`` into :class:`planning.objective.Commands`."""
        from planning.objective import Commands
        from planning.seed_path import decode

        c = decode(genome, self.layout, resources.terrain)
        return Commands(c.heading_cmd_rad, c.airspeed_cmd_fps, c.alt_cmd_ft)

    def fly(self, resources: EvalResources, genome: np.ndarray, *, keep: bool = False):
        """Simulate and score one genome (:meth:`planning.objective.Evaluator.evaluate`)."""
        return resources.objective.evaluate(self.uav_task, self.commands(resources, genome),
                                            self.weights, keep_trajectory=keep,
                                            keep_coverage=keep)

    def row(self, ev) -> np.ndarray:
        """The components row of one :class:`planning.objective.Evaluation`."""
        c = ev.components
        head = [c.info, c.forces, c.forbidden, c.final_dist_ft, c.energy_ft_lbf, c.clearance,
                ev.forbidden_s, float(ev.crashed), ev.path_length_ft]
        entered = [float(bool(ev.dr_entered[k])) for k in self.uav_task.dr_order]
        return np.asarray(head + entered, dtype=np.float64)

    def evaluate(self, resources: EvalResources, genomes: np.ndarray) -> ga.Evaluations:
        """Components ``(K, 9 + #assigned DRs)`` of ``genomes``."""
        rows = [self.row(self.fly(resources, g)) for g in genomes]
        return ga.Evaluations(np.stack(rows))

    def warm_up(self, resources: EvalResources) -> None:
        """Compile the simulator and objective kernels with one flight of the plan."""
        self.fly(resources, self.layout.plan)


@dataclass(frozen=True, eq=False)
class ObjectiveFitness:
    """:class:`planning.ga.FitnessModel` of the objective (SPEC §5, :mod:`planning.weights`).

    Parameters
    ----------
    uav_task : planning.objective.UavTask
        For weight adaptation (assigned DRs, tolerances).
    settings : planning.scenario.WeightSettings
        ``adapt_every`` and ``adapt_factor``.
    n_dr : int
        Number of DRs of the scenario.
    """

    uav_task: Any
    settings: Any
    n_dr: int

    def score(self, components: np.ndarray, weights) -> np.ndarray:
        """``fitness_of`` row by row, vectorized in the same operation order."""
        c = np.asarray(components, dtype=np.float64)
        w = weights
        return (w.info * c[:, 0] + w.force * c[:, 1] - w.forbidden * c[:, 2]
                - w.final_per_ft * c[:, 3] - w.energy * c[:, 4] - c[:, 5])

    def adapt(self, weights, best_components: np.ndarray, generation: int):
        """Adapt ``weights`` to the best individual (:func:`planning.weights.adapt_weights`)."""
        from planning.objective import Components
        from planning.weights import adapt_weights, adaptation_due

        if not adaptation_due(generation, self.settings):
            return weights
        c = np.asarray(best_components, dtype=np.float64)
        entered = np.zeros(self.n_dr, dtype=bool)
        for j, k in enumerate(self.uav_task.dr_order):
            entered[k] = c[len(COMPONENT_COLUMNS) + j] > 0.5
        best = _BestView(Components(*map(float, c[:N_OBJECTIVE])), float(c[6]), entered)
        return adapt_weights(weights, best, self.settings, self.uav_task)

    def weight_values(self, weights) -> dict[str, float]:
        """The five adaptable weights by name."""
        return {k: float(getattr(weights, k))
                for k in ("info", "force", "forbidden", "final_point", "energy")}


@dataclass(frozen=True)
class _BestView:
    """The fields of :class:`planning.objective.Evaluation` that weight adaptation reads."""

    components: Any
    forbidden_s: float
    dr_entered: np.ndarray
