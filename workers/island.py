"""Island actors: light coordinators that hold one GA population and its random stream (SPEC §8).

An :class:`IslandRunner` owns one :class:`planning.ga.engine.IslandState` and runs whole epochs
of ``migration_interval`` generations of the one GA loop (:func:`planning.ga.engine.evolve`,
with the stage's :class:`planning.ga.island.IslandGA`): it breeds children with its own
Generator (cheap, on the island; the stage's *breeder*, :data:`planning.ga.engine.Breeder`) and
sends them to the evaluator pool (:class:`workers.evaluator.PoolClient`), where the simulation
and objective run. The final stage's breeder sends a proposed child back to the pool after each
application of its operators (§5.5.7). Islands request no CPU (``num_cpus=0``): they sleep in
``ray.get`` while the evaluators work.

The class is plain Python (usable in-process, as the tests and a serial runner do). The
controller (the driver) restores an island by handing it an
:class:`~planning.ga.engine.IslandState` (Ray's "controller restores the actor" pattern).

A run packs its islands into few processes: an :class:`IslandHost` (a threaded Ray actor,
:func:`island_host_class`, which imports Ray lazily) holds several runners by key and runs
each island's calls one at a time, in the order the driver made them, while the islands of
other keys run alongside (they sleep in ``ray.get`` on the evaluators). The driver's side,
one handle per island, is :mod:`orchestrator.island_hosts`.
"""

from __future__ import annotations

import copy
import io
import pickle
import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from planning.ga import engine as ga
from planning.ga import island as isl

if TYPE_CHECKING:
    from planning.paths.final.problem import FinalProblem
    from planning.paths.seed_path import SeedLayout
    from planning.paths.tasks import PathTask
    from workers.evaluator import TaskHandle

__all__ = ["ISLAND_CALLS", "EpochReport", "IslandHost", "IslandRunner", "SharedProblem",
           "island_host_class"]


@dataclass
class EpochReport:
    """What an island returns after an epoch (small, picklable).

    Parameters
    ----------
    island : int
        Island index within its UAV.
    generation : int
        Last evaluated generation.
    records : list of dict
        One :func:`planning.ga.engine.generation_record` per generation run in the epoch, with
        ``wall_s`` (seconds since the island started) added.
    elites : list of dict
        :func:`planning.ga.engine.elite_rows` (best ``n_elites_rows``) of every generation run.
    stopped : bool
        Whether the island met its stopping rule (SameResult limit or max generations).
    best_fitness : float
        Current best fitness (under the island's weights).
    best_fitness_ref, best_feasible : float, bool
        The island's best under the reference rule (SPEC §5): its fitness under the base
        weights and whether it is feasible.
    eval_s : float
        Evaluator busy (wall) seconds spent on this island's batches during the epoch.
    eval_cpu_s : float
        Evaluator CPU seconds (thread time) spent on them.
    evaluations : int
        Evaluations requested during the epoch.
    dead_evaluators : list of str
        Actor ids of evaluators the island's pool client found dead (it retried their chunks
        elsewhere); the driver replaces them.
    """

    island: int
    generation: int
    records: list[dict] = field(default_factory=list)
    elites: list[dict] = field(default_factory=list)
    stopped: bool = False
    best_fitness: float = float("nan")
    best_fitness_ref: float = float("nan")
    best_feasible: bool = False
    eval_s: float = 0.0
    eval_cpu_s: float = 0.0
    evaluations: int = 0
    dead_evaluators: list = field(default_factory=list)


class _ArraysPickler(pickle.Pickler):
    """Pickles an object with one given object (the scenario arrays) left out, by name."""

    def __init__(self, file, arrays):
        super().__init__(file, protocol=5)
        self._arrays = arrays

    def persistent_id(self, obj):
        return "arrays" if obj is self._arrays else None


class _ArraysUnpickler(pickle.Unpickler):
    """Unpickles what :class:`_ArraysPickler` wrote, putting ``arrays`` back."""

    def __init__(self, file, arrays):
        super().__init__(file)
        self._arrays = arrays

    def persistent_load(self, pid):
        if pid != "arrays":
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return self._arrays


class SharedProblem:
    """A stage's ``problem`` whose scenario arrays travel apart, shared by every island.

    The final stage's problem holds the run's :class:`~planning.world.arrays.ScenarioArrays`
    (27 MB at 16 UAVs over a 1,000 x 1,000 cell ROI); put in the object store one problem per
    UAV, each held its own copy, and the driver wrote them all (its RSS counts the pages). A
    shared problem is the problem pickled without them and the ref of the one copy the
    evaluators use: :meth:`resolve` reads that copy in place (Ray maps it, no copy), so the
    problem an island gets is the one it would have got.

    Parameters
    ----------
    problem : object
        The problem (pickled here, the arrays left out where ``problem`` refers to them).
    arrays : planning.world.arrays.ScenarioArrays
        The run's arrays, the object ``arrays_ref`` holds.
    arrays_ref : ray.ObjectRef
        Their ref in the object store (nested: Ray passes it as it is).
    """

    def __init__(self, problem, arrays, arrays_ref):
        buf = io.BytesIO()
        _ArraysPickler(buf, arrays).dump(problem)
        self.data = buf.getvalue()
        self.arrays_ref = arrays_ref

    def resolve(self):
        """The problem, with the shared arrays in place."""
        import ray

        return _ArraysUnpickler(io.BytesIO(self.data), ray.get(self.arrays_ref)).load()


class IslandRunner:
    """One island of the island model.

    Constructed with the arguments of :meth:`load`, or empty (the driver starts the actors
    early, while the evaluators warm up, and loads a stage into them later).

    Parameters
    ----------
    state : planning.ga.engine.IslandState
        Initial (or restored) state.
    params : planning.ga.engine.GaParams
        GA parameters of the stage.
    model : planning.ga.engine.FitnessModel
        Scores components under the island's weights and adapts them.
    problem : planning.paths.seed_path.SeedLayout or planning.paths.final.problem.FinalProblem
        The operators' ``problem`` (the seed stage's layout, the final stage's problem), or a
        :class:`SharedProblem` of it.
    pool : workers.evaluator.PoolClient
        Where genomes are evaluated.
    task : workers.evaluator.TaskHandle or planning.paths.tasks.PathTask
        The evaluation task (or a handle on its Ray ObjectRef) passed to the pool with every
        batch.
    adapt_every : int or None
        Weight adaptation period in generations (``None`` = never).
    n_elites_rows : int
        Elites written per generation to the ``elites`` table.
    breeder : planning.ga.engine.Breeder
        How the stage breeds and evaluates children (default: classical, one evaluation).
    """

    def __init__(self, *args, **kwargs):
        if args or kwargs:
            self.load(*args, **kwargs)

    def load(self, state: ga.IslandState, params: ga.GaParams, model: ga.FitnessModel,
             problem: SeedLayout | FinalProblem, pool, task: TaskHandle | PathTask,
             adapt_every: int | None = None, n_elites_rows: int = 3,
             breeder: ga.Breeder = ga.classical_breeder) -> None:
        """Make this island one of another stage (the arguments of the constructor).

        A run's islands serve both GA stages: loading the final stage into the seed stage's
        actors saves starting new processes.
        """
        if isinstance(problem, SharedProblem):
            problem = problem.resolve()
        self.state = state
        self.params = params
        self.model = model
        self.problem = problem
        self.pool = pool
        self.task = task
        self.adapt_every = adapt_every
        self.n_elites_rows = n_elites_rows
        self.breeder = breeder
        self._t0 = time.perf_counter()
        self._eval_s = 0.0
        self._eval_cpu_s = 0.0
        self.team = None
        self._team_changed = False

    def set_team(self, handle, coverage: np.ndarray) -> None:
        """Evaluate against the other UAVs' team map from the next epoch on (team-aware).

        ``handle`` (a :class:`workers.evaluator.TaskHandle` of the map's ObjectRef) goes with
        every batch to the evaluators; ``coverage`` (the map itself, resolved by Ray) is what
        the operators read (``problem.team_coverage``). The population is evaluated again at
        the start of the next epoch, under the new map.
        """
        import dataclasses

        self.team = handle
        if hasattr(self.problem, "team_coverage"):
            self.problem = dataclasses.replace(self.problem, team_coverage=coverage)
        self._team_changed = True

    def _evaluate(self, genomes: np.ndarray) -> ga.Evaluations:
        if self.team is None:
            ev = self.pool.evaluate(self.task, genomes, offset=self.state.island)
        else:
            ev = self.pool.evaluate(self.task, genomes, offset=self.state.island,
                                    team=self.team)
        self._eval_s += ev.busy_s
        self._eval_cpu_s += ev.cpu_s
        return ev

    def run_epoch(self, n_generations: int) -> EpochReport:
        """Run up to ``n_generations`` generations (plus generation 0 if not yet evaluated)."""
        self._eval_s = self._eval_cpu_s = 0.0
        evals0 = self.state.evaluations
        report = EpochReport(island=self.state.island, generation=self.state.generation)
        s, p = self.state, self.params
        records, elites = [], []

        def keep(rec):
            rec["wall_s"] = time.perf_counter() - self._t0
            records.append(rec)
            elites.extend(ga.elite_rows(s, self.n_elites_rows))

        strategy = isl.IslandGA(p, self.model, self.problem, self._evaluate, self.adapt_every,
                                self.breeder)
        if s.generation >= 0 and self._team_changed:  # the objective changed: rows are stale
            ga.reevaluate(s, strategy)
        self._team_changed = False
        ga.evolve(s, strategy, n_generations, on_record=keep)
        report.records = records
        report.elites = elites
        report.generation = self.state.generation
        report.stopped = ga.stopped(self.state, self.params)
        report.best_fitness = float(self.state.fitness[0])
        feasible, fitness_ref = self.model.reference(self.state.components)
        r = ga.reference_index(self.state, self.model)
        report.best_fitness_ref = float(fitness_ref[r])
        report.best_feasible = bool(feasible[r])
        report.eval_s = self._eval_s
        report.eval_cpu_s = self._eval_cpu_s
        report.evaluations = self.state.evaluations - evals0
        report.dead_evaluators = sorted(getattr(self.pool, "dead", ()))
        return report

    def emigrants(self, k: int) -> isl.Migrants:
        """Copies of the island's best ``k`` individuals."""
        return isl.emigrants(self.state, k)

    def immigrate(self, *arrivals: isl.Migrants) -> int:
        """Let ``arrivals`` replace the worst individuals; return how many came in.

        Each sender's :class:`~planning.ga.island.Migrants` is a separate argument so that Ray
        resolves their ObjectRefs (it does not look inside containers).
        """
        return isl.immigrate(self.state, self.model, list(arrivals))

    def get_state(self) -> ga.IslandState:
        """The island's whole state (for checkpoints and the final result)."""
        return self.state

    def set_state(self, state: ga.IslandState) -> None:
        """Restore the island from a checkpointed state."""
        self.state = state

    def set_pool(self, pool) -> None:
        """Use another evaluator pool from the next batch on (dead evaluators replaced)."""
        self.pool = pool

    def ping(self) -> bool:
        """Liveness check (the driver waits for every island before the GA clock starts)."""
        return True

    def best(self) -> tuple[np.ndarray, float, np.ndarray]:
        """``(genome, fitness, components)`` of the current best individual."""
        s = self.state
        return s.genomes[0].copy(), float(s.fitness[0]), s.components[0].copy()


#: What a host lets the driver call on one of its islands (:meth:`IslandHost.call`).
ISLAND_CALLS = frozenset({"load", "set_team", "run_epoch", "emigrants", "immigrate",
                          "get_state", "set_state", "set_pool", "ping", "best"})


class IslandHost:
    """Several islands (:class:`IslandRunner`) in one process, keyed by the driver.

    A threaded Ray actor runs calls side by side and does not promise their order, so every
    call carries its island's sequence number: a call waits until its island's previous call
    has returned, and then runs alone on that island. Islands of different keys run
    concurrently (each in its own thread, mostly asleep in ``ray.get``). A call's result is
    deep-copied before the island's next call may start: Ray serialises a result after the
    method returned, while the next call may already be changing the island.
    """

    def __init__(self):
        self._islands: dict[int, IslandRunner] = {}
        self._next: dict[int, int] = {}  # key -> the sequence number allowed to run next
        self._turn = threading.Condition()

    def call(self, key: int, seq: int, method: str, *args):
        """Run ``method(*args)`` on island ``key`` as its call number ``seq``; its result.

        Call ``0`` of a key creates the island (an empty :class:`IslandRunner`). ``args`` are
        separate arguments so that Ray resolves ObjectRefs among them.

        Raises
        ------
        ValueError
            If ``method`` is not one of :data:`ISLAND_CALLS`.
        """
        if method not in ISLAND_CALLS:
            raise ValueError(f"not an island call: {method!r}")
        with self._turn:
            self._turn.wait_for(lambda: self._next.get(key, 0) == seq)
        try:
            island = self._islands.setdefault(key, IslandRunner())
            return copy.deepcopy(getattr(island, method)(*args))
        finally:
            with self._turn:
                self._next[key] = seq + 1
                self._turn.notify_all()

    def islands(self) -> int:
        """How many islands the host holds."""
        return len(self._islands)


def island_host_class(max_concurrency: int):
    """The Ray actor class of :class:`IslandHost` (``num_cpus=0``); imports Ray lazily.

    ``max_concurrency`` is the threads of each host: at least the calls its islands can have
    outstanding at once (:mod:`orchestrator.island_hosts`).
    """
    import ray

    return ray.remote(num_cpus=0, max_restarts=0, max_concurrency=max_concurrency)(IslandHost)
