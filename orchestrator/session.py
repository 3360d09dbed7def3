"""The Ray side of a run: the session, the evaluators and islands, what stages share (SPEC §8).

:class:`RaySession` starts a local loopback Ray (or joins a cluster) and shuts down only what
it started. :func:`start_workers` puts the scenario arrays in the object store once, starts
one evaluator actor per CPU (they load the compiled kernels from the cache) and the islands'
hosts meanwhile (a few processes holding every island, :mod:`orchestrator.island_hosts`),
and re-aims each UAV's straight-leg plan by flying it
(:func:`planning.paths.seed_path.refine_plan`, kept if it raises the plan's fitness).
:class:`StageContext` is what every stage of the session shares.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

# imported before Ray starts (a job's working directory is unpacked again once it connects)
from orchestrator.island_hosts import IslandHosts, host_count

if TYPE_CHECKING:
    from collections.abc import Callable

    from orchestrator.checkpoint import Checkpoint
    from orchestrator.island_hosts import IslandHandle
    from orchestrator.islands import UavStage
    from orchestrator.options import Prepared
    from orchestrator.progress import Progress
    from orchestrator.recovery import EvaluatorSet, FaultLog
    from results.writer import ResultsWriter

__all__ = ["RaySession", "StageContext", "Workers", "reflown", "start_workers"]


class RaySession:
    """Starts a local loopback Ray (or joins a cluster) and shuts down only what it started."""

    def __init__(self, address: str | None, cpus: int | None):
        self.address = address
        self.cpus = cpus
        self.started = False

    def __enter__(self):
        import ray

        if ray.is_initialized():
            return self
        address = self.address or os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=True)
        else:
            from orchestrator.local_ray import start_local_ray

            start_local_ray(self.cpus or os.cpu_count() or 1)
        self.started = True
        return self

    def __exit__(self, *exc):
        if self.started:
            import ray

            ray.shutdown()
        return False

    @staticmethod
    def n_cpus() -> int:
        """CPUs of the cluster Ray is connected to (at least 1)."""
        import ray

        return max(1, int(ray.cluster_resources().get("CPU", 1)))


@dataclass
class StageContext:
    """What every stage of one Ray session shares."""

    prep: Prepared
    evaluators: EvaluatorSet
    writer: ResultsWriter
    progress: Progress | None
    info: dict  # run.json, kept current
    checkpoint: Checkpoint
    faults: FaultLog
    island_cls: IslandHosts  # starts and replaces islands (on the run's island hosts)
    #: the scenario arrays and their ref in the object store (the evaluators' copy), which
    #: the final stage's problems share (:class:`workers.island.SharedProblem`)
    arrays: tuple
    #: a fault injector, ``injector(stage, uav, evaluators)`` (tests, orchestrator.faults)
    injector: Callable[[str, UavStage, EvaluatorSet], None] | None = None
    resume: bool = False


@dataclass
class Workers:
    """The session's actors: the evaluator pool, the island hosts and the first islands."""

    evaluators: EvaluatorSet
    island_cls: IslandHosts
    islands: list[list[IslandHandle]]  # per UAV, ``islands.per_uav`` islands
    arrays_ref: object  # the scenario arrays in the object store


def start_workers(prep: Prepared, arrays, seed_setups: list, session: RaySession,
                  checkpoint: Checkpoint, faults: FaultLog, info: dict, progress=None, *,
                  resume: bool = False) -> tuple[Workers, list]:
    """Start the evaluators and the islands; re-aim each UAV's plan. ``(workers, refined)``.

    ``refined`` are the seed setups' tasks after :func:`planning.paths.seed_path.refine_plan`
    (from the checkpoint on a resume). The timings and runtime figures go into ``info``.
    """
    import ray

    from orchestrator.options import STAGE_SEED
    from orchestrator.recovery import EvaluatorSet, owned
    from workers.evaluator import PoolClient, evaluator_actor_class

    t1 = time.perf_counter()
    n_eval = prep.options.cpus or session.n_cpus()
    arrays_ref = ray.put(arrays)
    evaluator_cls = evaluator_actor_class()
    warm_task = ray.put(seed_setups[0].task)

    def evaluator():
        h = evaluator_cls.remote(arrays_ref)
        return h, h.warm_up.remote(warm_task)

    evaluators = EvaluatorSet.start(n_eval, evaluator, PoolClient)
    # the islands' hosts start while the evaluators warm up; stages load into the islands
    per_uav = prep.scenario.planner.islands.per_uav
    n_islands = per_uav * len(seed_setups)
    island_cls = IslandHosts(host_count(n_islands, n_eval), n_islands)
    islands = [[island_cls.remote(name=f"{s.uav_id}/{i}") for i in range(per_uav)]
               for s in seed_setups]
    evaluators.wait_for_one(faults)  # on a shared cluster the others may come later
    handles, warm = evaluators.handles, evaluators.warm_up_s
    info["timings"]["first_evaluator_s"] = time.perf_counter() - t1
    refined = checkpoint.load_setups(STAGE_SEED) if resume else None
    if refined is None:  # re-aim each UAV's plan on the evaluators: refine_plan
        refined = owned(ray.get([handles[j % len(handles)].refine.remote(s.task)
                                 for j, s in enumerate(seed_setups)]))
        checkpoint.save_setups(STAGE_SEED, refined)
    info["timings"]["ray_start_s"] = time.perf_counter() - t1
    info["runtime"].update({"evaluators": n_eval, "evaluators_at_start": len(handles),
                            "island_hosts": len(island_cls.hosts),
                            "address": prep.options.address
                            or os.environ.get("RAY_ADDRESS") or "local",
                            "evaluator_warm_up_s": max(warm),
                            "nodes": sorted({n["NodeManagerAddress"] for n in
                                             ray.nodes() if n["Alive"]})})
    progress and progress.log(f"ray: {len(handles)} of {n_eval} evaluators ready in "
                              f"{info['timings']['ray_start_s']:.1f} s")
    return Workers(evaluators, island_cls, islands, arrays_ref), refined


def reflown(evaluators, task_refs, genomes, faults=None) -> list:
    """Re-fly each UAV's genome on the evaluators, trajectory and coverage kept.

    ``evaluators`` is the run's :class:`~orchestrator.recovery.EvaluatorSet`: a flight whose
    evaluator was lost is flown again on a live one (the dead replaced first).
    """
    flights = evaluators.spread(range(len(genomes)),
                                lambda h, j: h.fly.remote(task_refs[j], genomes[j]), faults)
    return [flights[j] for j in range(len(genomes))]
