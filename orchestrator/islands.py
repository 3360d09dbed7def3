"""A GA stage's islands on the driver side: what they need, start, load and repair (SPEC §8).

The driver hands :func:`start_stage` one :class:`UavSetup` per UAV (its evaluation task, the
operators' problem, the fitness model, the initial weights and how to draw an initial
population); ``islands.per_uav`` islands per UAV are started on their own random streams (on
the run's island hosts, :mod:`orchestrator.island_hosts`), or the previous stage's running
islands load the stage, from a resume's epoch checkpoints where given. :class:`UavStage` is
one UAV's stage as the driver keeps it: its island handles, their states at the start of the
running epoch and what an island is loaded with. An island found lost, before the stage's
first epoch (:func:`islands_ready`) or when an epoch fails (:func:`restore_epoch`), is
replaced by a fresh island (on a fresh host: a lost host loses all its islands) and loaded
with those states (:mod:`orchestrator.recovery`). The epoch loop itself is
:mod:`orchestrator.epoch_loop`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from orchestrator.recovery import retry_lost
from planning.ga import engine as ga

if TYPE_CHECKING:
    from planning.objective.fitness import ObjectiveFitness
    from planning.objective.weights import Weights
    from planning.paths.final.problem import FinalProblem
    from planning.paths.seed_path import SeedLayout
    from planning.paths.tasks import PathTask

__all__ = ["UavSetup", "UavStage", "islands_ready", "restore_epoch", "start_stage"]


@dataclass(frozen=True, eq=False)
class UavSetup:
    """What one UAV's islands need in one stage.

    Parameters
    ----------
    uav_id : str
    task : planning.paths.tasks.PathTask
        The evaluation task (seed or final stage); put in the object store once.
    problem : planning.paths.seed_path.SeedLayout or planning.paths.final.problem.FinalProblem
        The operators' ``problem``.
    model : planning.objective.fitness.ObjectiveFitness
        Scores rows, adapts weights, ranks by the reference rule.
    weights0 : planning.objective.weights.Weights
        Initial weights of every island.
    population : callable
        ``population(rng) -> (P, G)`` initial genomes of one island, from its own stream.
    n_assigned : int
        DRs assigned to the UAV (the progress lines count visits against it).
    references : dict
        What the progress lines show the information against: ``survey_info`` (the UAV's
        survey grid) and ``info_bound`` (SPEC §11), where known.
    """

    uav_id: str
    task: PathTask
    problem: SeedLayout | FinalProblem
    model: ObjectiveFitness
    weights0: Weights
    population: Callable[[np.random.Generator], np.ndarray]
    n_assigned: int
    references: dict = field(default_factory=dict)


@dataclass
class UavStage:
    """One UAV's GA stage on the driver side.

    ``states`` are the islands' states at the start of the running epoch (the last
    checkpoint): what a failed epoch restarts from. ``load_args`` are the arguments of
    :meth:`workers.island.IslandRunner.load` after the state (a replacement island gets them).
    """

    setup: UavSetup
    params: ga.GaParams
    islands: list  # island handles (orchestrator.island_hosts.IslandHandle)
    states: list = field(default_factory=list)
    load_args: tuple = ()
    epoch: int = 0  # the running epoch
    stopped: bool = False
    generation: int = -1
    retries: int = 0
    team: tuple | None = None  # the last team map handed to the islands (set_team's arguments)

    @property
    def uav_id(self) -> str:
        """The UAV."""
        return self.setup.uav_id


def start_stage(stage: str, setups: list[UavSetup], params: ga.GaParams, cfg, pool,
                task_refs: list, streams: list[list[np.random.Generator]], island_cls,
                breeder: ga.Breeder = ga.classical_breeder,
                problem_refs: list | None = None,
                reuse: list[list] | None = None,
                restored: dict | None = None, faults=None) -> list[UavStage]:
    """Start (or load) ``cfg.islands.per_uav`` islands per UAV for ``stage``.

    ``task_refs[j]`` is the object-store ref of ``setups[j].task`` (wrapped so it travels by
    reference); ``problem_refs[j]``, if given, replaces ``setups[j].problem`` in the island's
    arguments (a ref Ray resolves once, when the island receives it). ``reuse[j]``, if given,
    are running islands of UAV ``j`` (the previous stage's) that load this stage
    instead of new ones starting; one that was lost since (its node left the cluster) is
    replaced by a fresh island and the replacement recorded in ``faults``. ``restored[uav_id]``,
    if given, is the UAV's :class:`~orchestrator.checkpoint.EpochCheckpoint` to continue from
    (``uavplan resume``).
    """
    from workers.evaluator import TaskHandle

    out = []
    for j, s in enumerate(setups):
        problem = s.problem if problem_refs is None else problem_refs[j]
        load_args = (params, s.model, problem, pool, TaskHandle(task_refs[j]),
                     cfg.weights.adapt_every, params.elites, breeder)
        ckpt = (restored or {}).get(s.uav_id)
        if ckpt is not None:
            states = list(ckpt.states)
        else:
            states = [ga.new_state(stage, s.uav_id, i, s.population(streams[j][i]), s.weights0,
                                   streams[j][i]) for i in range(cfg.islands.per_uav)]
        if reuse is not None:
            handles = list(reuse[j])
        else:
            handles = [island_cls.remote(state, *load_args, name=f"{s.uav_id}/{i}")
                       for i, state in enumerate(states)]
        u = UavStage(s, params, handles, [st.copy() for st in states], load_args)
        if ckpt is not None:
            u.epoch, u.stopped = ckpt.epoch + 1, ckpt.stopped
            u.generation = min(st.generation for st in states)
        out.append(u)
    if reuse is not None:
        for u in out:
            _load_islands(u, island_cls, faults)
    return out


def _load_islands(u: UavStage, island_cls, faults, which=None) -> None:
    """Load ``u.states`` into ``u``'s islands (``which`` of them; all by default).

    An island that turns out lost (its node left the cluster) is replaced by a fresh island and
    loaded again; a replacement Ray placed on a node it did not yet know was dead is replaced
    in turn, a little later, up to ``MAX_RETRIES`` times.
    """
    attempts = []

    def recover(failed):
        attempts.append(failed)
        time.sleep(2.0 * len(attempts))  # let the cluster notice the lost node
        for i in failed:
            _replace_island(u, i, island_cls, faults)

    retry_lost(range(len(u.islands)) if which is None else which,
               lambda i: u.islands[i].load.remote(u.states[i].copy(), *u.load_args), recover)


def islands_ready(uavs: list[UavStage], island_cls, faults) -> None:
    """Wait until every island answers; one lost since it was loaded is replaced and loaded.

    A node's death is noticed by missed heartbeats, seconds after it happened: an island on
    it may take its load and then die before the stage's first epoch.
    """
    def recover(failed):
        for j, i in failed:
            _replace_island(uavs[j], i, island_cls, faults)
        for j in sorted({j for j, _ in failed}):
            _load_islands(uavs[j], island_cls, faults, which=[i for k, i in failed if k == j])

    retry_lost([(j, i) for j, u in enumerate(uavs) for i in range(len(u.islands))],
               lambda key: uavs[key[0]].islands[key[1]].ping.remote(), recover)


def _replace_island(u: UavStage, i: int, island_cls, faults) -> None:
    """Put a fresh, empty island in place of ``u``'s lost island ``i``.

    ``island_cls`` is the run's :class:`~orchestrator.island_hosts.IslandHosts`: the lost
    island's host is replaced (once) and the island starts again on the replacement.
    """
    h = u.islands[i]
    if faults is not None:
        faults.add("island_replaced", stage=u.states[i].stage, uav=u.uav_id, island=i,
                   actor=h.host_id)
    u.islands[i] = island_cls.replace(h, faults)


def restore_epoch(u: UavStage, island_cls, exc: BaseException, faults) -> None:
    """Put every island of ``u`` back at the start of its epoch (fresh islands where dead)."""
    import ray

    u.retries += 1
    ok = []
    for ref in [h.ping.remote() for h in u.islands]:
        try:
            ok.append(bool(ray.get(ref, timeout=60)))
        except Exception:  # dead (or hung): replace it
            ok.append(False)
    for i in range(len(u.islands)):
        if not ok[i]:
            _replace_island(u, i, island_cls, faults)
    _load_islands(u, island_cls, faults)
    if u.team is not None:  # loading clears it: the epoch restarts under the same team map
        ray.get([h.set_team.remote(*u.team) for h in u.islands])
    if faults is not None:
        faults.add("epoch_retried", stage=u.states[0].stage, uav=u.uav_id, epoch=u.epoch,
                   error=f"{type(exc).__name__}: {str(exc)[:200]}")
