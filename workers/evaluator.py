"""The evaluator pool: one actor per cluster CPU, each holding the scenario (SPEC §8).

An :class:`Evaluator` builds its :class:`planning.paths.tasks.EvalResources` once per process
from the :class:`~planning.world.arrays.ScenarioArrays` (put in the object store once by the
driver, so every evaluator on a node maps the same shared-memory copy) and loads the compiled
kernels from numba's on-disk cache (the driver compiled them before the evaluators started,
:mod:`planning.warmup`). It evaluates batches of genomes for a *task*
(:mod:`planning.paths.tasks`: ``evaluate(resources, genomes) -> Evaluations``) and returns
components rows, never fitness: fitness depends on the island's weights and is computed on the
island, so a result does not depend on which evaluator produced it.

:class:`PoolClient` is how an island talks to the pool: a batch is split into one chunk per
evaluator, chunk ``i`` goes to evaluator ``(offset + i) % n``, and the results are joined in
order. :class:`LocalPool` does the same in-process (tests, benchmarks).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np

from planning.ga.engine import Evaluations
from planning.paths.tasks import EvalResources, build_resources, refine_seed_task

if TYPE_CHECKING:
    from ray import ObjectRef

__all__ = ["Evaluator", "LocalPool", "PoolClient", "TaskHandle", "actor_id",
           "evaluator_actor_class"]


class Evaluator:
    """Evaluates batches of genomes; one per CPU when run as an actor.

    Parameters
    ----------
    arrays : planning.world.arrays.ScenarioArrays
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
        """Build resources and load the kernels (one evaluation of ``task``); return seconds."""
        t0 = time.perf_counter()
        res = self.resources
        if task is not None and hasattr(task, "warm_up"):
            task.warm_up(res)
        return time.perf_counter() - t0

    def evaluate(self, task, genomes: np.ndarray, team=None) -> Evaluations:
        """Evaluate ``genomes`` ``(K, G)`` for ``task`` (on the ``team`` map, if given).

        ``busy_s`` is the wall time the batch took in this actor and ``cpu_s`` the CPU time of
        its thread (:func:`time.thread_time`): on a machine where other processes compete for
        the cores the two differ, and their difference is that contention.
        """
        w0, c0 = time.perf_counter(), time.thread_time()
        if team is None:
            ev = task.evaluate(self.resources, np.asarray(genomes))
        else:
            ev = task.evaluate(self.resources, np.asarray(genomes), team=team)
        ev.busy_s = time.perf_counter() - w0
        ev.cpu_s = time.thread_time() - c0
        return ev

    def fly(self, task, genome: np.ndarray):
        """Re-fly one genome of ``task`` keeping trajectory and coverage (final tables)."""
        return task.fly(self.resources, np.asarray(genome), keep=True)

    def member(self, task, genome: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One genome of ``task`` as a team member: its components row and its DR-cell map."""
        from planning.objective.rows import evaluation_row

        ev = task.fly(self.resources, np.asarray(genome), keep=True)
        return evaluation_row(ev, task.uav_task.dr_order), ev.coverage

    def survey(self, task):
        """The survey grid of ``task`` (:class:`planning.paths.tasks.SurveyTask`)."""
        return task.plan(self.resources)

    def route_search(self, task):
        """The route search of ``task`` (:class:`planning.paths.tasks.RouteSearchTask`)."""
        return task.plan(self.resources)

    def refine(self, task):
        """Return ``task`` with its seed plan re-aimed (:func:`refine_seed_task`)."""
        return refine_seed_task(task, self.resources)

    def ping(self) -> bool:
        """Liveness check."""
        return True


#: Evaluators one logical CPU of a Ray node admits (each requests ``1 / EVALUATORS_PER_CPU``).
#: A run starts one evaluator per CPU, so a cluster runs this many runs' evaluators at once
#: before later ones wait for theirs (a run goes on with the first it gets).
EVALUATORS_PER_CPU = 4


def evaluator_actor_class():
    """The Ray actor class of :class:`Evaluator`, spread over the nodes; imports Ray lazily.

    Each requests ``1 / EVALUATORS_PER_CPU`` CPU: Ray's CPUs are admission tokens, and an
    evaluator busy some 70 % of its time (it waits on its islands for the rest) would make
    runs that share a cluster take turns for whole CPUs while the cores idle.
    """
    import ray

    return ray.remote(num_cpus=1 / EVALUATORS_PER_CPU, max_restarts=0,
                      scheduling_strategy="SPREAD")(Evaluator)


# --------------------------------------------------------------------------- pools


def _chunks(n: int, parts: int) -> list[slice]:
    bounds = np.linspace(0, n, min(parts, n) + 1).round().astype(int)
    return [slice(a, b) for a, b in pairwise(bounds.tolist()) if b > a]


@dataclass(frozen=True)
class TaskHandle:
    """An ObjectRef of a task, unwrapped by :class:`PoolClient` before each call.

    Islands receive this instead of the bare ref: Ray would resolve a bare ref passed to the
    island's constructor, and the island would then ship the whole task with every batch.
    """

    ref: ObjectRef[object]  # a task's, or a team map's (``team`` of :meth:`PoolClient.evaluate`)


def _unwrap(task):
    return task.ref if isinstance(task, TaskHandle) else task


class PoolClient:
    """An island's handle on the evaluator pool (picklable: it holds actor handles).

    A chunk whose evaluator died (its actor or its node) is sent again to the next live
    evaluator, so a dead evaluator never blocks or fails a batch while one is left; the dead
    ones are remembered (:attr:`dead`) and reported to the driver, which replaces them
    (:mod:`orchestrator.recovery`). Every evaluator gives the same result for a chunk, so a
    retried batch is the batch an uninterrupted run would have got.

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
        self.dead: set[str] = set()  # actor ids found dead

    def _live(self) -> list:
        live = [h for h in self.handles if actor_id(h) not in self.dead]
        if not live:
            raise RuntimeError("every evaluator of the pool died")
        return live

    def evaluate(self, task, genomes: np.ndarray, offset: int = 0, team=None) -> Evaluations:
        """Evaluate ``genomes`` on the pool; results in input order.

        ``team`` (a :class:`TaskHandle` of the team map, or the map) goes with every chunk.
        """
        import ray
        from ray.exceptions import RayActorError

        live = self._live()
        n = len(live)
        slices = _chunks(len(genomes), n * self.chunks_per_evaluator)
        t = _unwrap(task)
        m = _unwrap(team)
        jobs = [(live[(offset + i) % n], sl) for i, sl in enumerate(slices)]
        refs = [h.evaluate.remote(t, genomes[sl], m) for h, sl in jobs]
        parts: list = [None] * len(refs)
        todo = list(range(len(refs)))
        while todo:
            again = []
            for i in todo:
                try:
                    parts[i] = ray.get(refs[i])
                except RayActorError:
                    self.dead.add(actor_id(jobs[i][0]))
                    again.append(i)
            if again:
                live = self._live()
                for k, i in enumerate(again):
                    h = live[(offset + i + k) % len(live)]
                    jobs[i] = (h, jobs[i][1])
                    refs[i] = h.evaluate.remote(t, genomes[jobs[i][1]], m)
            todo = again
        return Evaluations.concat(parts)


def actor_id(handle) -> str:
    """The id (hex) of an actor handle: how pool clients and the driver name an evaluator."""
    return handle._actor_id.hex()


class LocalPool:
    """In-process stand-in for :class:`PoolClient` over plain :class:`Evaluator` objects."""

    def __init__(self, evaluators: list[Evaluator]):
        self.evaluators = list(evaluators)

    def evaluate(self, task, genomes: np.ndarray, offset: int = 0, team=None) -> Evaluations:
        """Evaluate ``genomes`` in this process, chunked as the Ray pool would."""
        n = len(self.evaluators)
        parts = [self.evaluators[(offset + i) % n].evaluate(_unwrap(task), genomes[sl],
                                                            _unwrap(team))
                 for i, sl in enumerate(_chunks(len(genomes), n))]
        return Evaluations.concat(parts)
