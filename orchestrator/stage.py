"""One GA stage of a run on Ray: islands per UAV, epochs, migration, tables (SPEC §8, §9).

The driver hands :func:`start_stage` one :class:`UavSetup` per UAV (its evaluation task, the
operators' problem, the fitness model, the initial weights and how to draw an initial
population); ``islands.per_uav`` island actors per UAV are started on their own random
streams. :func:`run_stage` runs them epoch by epoch: as soon as all islands of a UAV have
finished epoch ``e``, their ``generations``, ``elites`` and ``operators`` rows are written
(part ``e<e>``), the islands exchange migrants (each island's best ``migrants`` replace its
neighbours' worst, ring or fully connected) and start epoch ``e + 1`` while other UAVs'
islands keep the evaluators busy. Within a UAV migration is epoch-synchronous, so the result
does not depend on timing. A UAV stops when all its islands met the SameResult rule or
``max_generations``. :func:`best_of` picks a UAV's best path across its islands by the
reference rule (SPEC §5).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from orchestrator.recovery import MAX_RETRIES, get_owned, is_fault, retry_lost
from orchestrator.streams import migration_sources
from orchestrator.tables import elite_rows as elites_of
from orchestrator.tables import generation_rows, operator_rows
from orchestrator.teamwork import TeamTurns
from planning.ga import engine as ga
from planning.objective.reference import reference_best
from planning.objective.rows import ROW, ROW_COLUMNS
from results.runinfo import utc_now
from results.schemas import TEAM_ID
from workers.evaluator import actor_id

if TYPE_CHECKING:
    from planning.objective.fitness import ObjectiveFitness
    from planning.objective.weights import Weights
    from planning.paths.final.problem import FinalProblem
    from planning.paths.seed_path import SeedLayout
    from planning.paths.tasks import PathTask

__all__ = ["UavSetup", "UavStage", "best_of", "run_stage", "run_to_end", "start_stage"]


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
    islands: list  # actor handles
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
    """Start (or load) ``cfg.islands.per_uav`` island actors per UAV for ``stage``.

    ``task_refs[j]`` is the object-store ref of ``setups[j].task`` (wrapped so it travels by
    reference); ``problem_refs[j]``, if given, replaces ``setups[j].problem`` in the actor's
    arguments (a ref Ray resolves once, when the island receives it). ``reuse[j]``, if given,
    are running island actors of UAV ``j`` (the previous stage's) that load this stage
    instead of new ones starting; one that was lost since (its node left the cluster) is
    replaced by a fresh actor and the replacement recorded in ``faults``. ``restored[uav_id]``,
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
            handles = [island_cls.remote(state, *load_args) for state in states]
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

    An island that turns out lost (its node left the cluster) is replaced by a fresh actor and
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


def _islands_ready(uavs: list[UavStage], island_cls, faults) -> None:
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
    """Put a fresh, empty island actor in place of ``u``'s lost island ``i``."""
    import ray

    h = u.islands[i]
    if faults is not None:
        faults.add("island_replaced", stage=u.states[i].stage, uav=u.uav_id, island=i,
                   actor=actor_id(h))
    ray.kill(h, no_restart=True)
    u.islands[i] = island_cls.remote()


def _progress_row(u: UavStage, rep) -> dict:
    """What the progress lines show of an island: its reference best (SPEC §5, §10)."""
    last = rep.records[-1] if rep.records else None
    row = {"uav_id": u.uav_id, "island": rep.island, "generation": rep.generation,
           "max_generations": u.params.max_generations, "stopped": rep.stopped,
           "best_fitness_ref": rep.best_fitness_ref, "best_feasible": rep.best_feasible}
    if last is not None:
        c = last["ref_components"]
        row.update(info=float(c[ROW["info"]]),
                   forbidden_s=float(c[ROW["forbidden_s"]] + c[ROW["outside_roi_s"]]),
                   final_error_ft=float(c[ROW["final_horizontal_ft"]]),
                   dr_visited=int(np.sum(c[len(ROW_COLUMNS):] > 0.5)),
                   dr_assigned=u.setup.n_assigned)
    row.update(u.setup.references)
    return row


def _launch(u: UavStage, generations: int) -> list:
    """Start the UAV's next epoch on its islands; the refs of their reports."""
    return [h.run_epoch.remote(generations) for h in u.islands]


def _migrate_and_continue(u: UavStage, islands_cfg, sources: list, generations: int,
                          go: bool = True):
    """After an epoch: migration, the next epoch (unless stopped, or not ``go``), the states.

    The islands' states are asked for between the migration and the next epoch (an actor runs
    a caller's calls in order), so they are the start of the next epoch: what the checkpoint
    holds. Without ``go`` the next epoch waits for the team maps (:func:`run_stage`).
    """
    import ray

    if not u.stopped and islands_cfg.migrants > 0 and len(u.islands) > 1:
        out = ray.get([h.emigrants.remote(islands_cfg.migrants) for h in u.islands])
        ray.get([h.immigrate.remote(*[out[i] for i in sources[j]])
                 for j, h in enumerate(u.islands)])
    state_refs = [h.get_state.remote() for h in u.islands]
    return (None if u.stopped or not go else _launch(u, generations)), state_refs


def _restore(u: UavStage, island_cls, exc: BaseException, faults) -> None:
    """Put every island of ``u`` back at the start of its epoch (fresh actors where dead)."""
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


def _share_pool(uavs: list[UavStage], evaluators) -> None:
    """Every island (and every future replacement) uses the evaluator set's live pool."""
    pool = evaluators.client()
    for v in uavs:
        v.load_args = (*v.load_args[:3], pool, *v.load_args[4:])
        for h in v.islands:
            h.set_pool.remote(pool)


def _recover(u: UavStage, uavs: list[UavStage], evaluators, island_cls, exc, faults) -> None:
    """After a lost actor: the evaluators checked (and replaced), ``u``'s epoch restored."""
    evaluators.check(faults)
    _share_pool(uavs, evaluators)
    _restore(u, island_cls, exc, faults)


def _share_team(active: list[UavStage], maps: list) -> None:
    """Hand each UAV of ``active`` its team map (the other UAVs' best plans, SPEC §11)."""
    import ray

    from workers.evaluator import TaskHandle

    calls = []
    for u, m in zip(active, maps, strict=True):
        ref = ray.put(m)
        u.team = (TaskHandle(ref), ref)
        calls += [h.set_team.remote(*u.team) for h in u.islands]
    ray.get(calls)


def _start_turn(turns, uavs: list[UavStage], gens: int, stage: str, evaluators,
                injector) -> dict:
    """Maps for the next class with a UAV still running, and its epoch launched."""
    active = turns.next_class(uavs)
    if not active:
        return {}
    _share_team(active, turns.maps(uavs, active))
    pending = {}
    for u in active:
        pending[u.uav_id] = _launch(u, gens)
        if injector is not None:
            injector(stage, u, evaluators)
    return pending


def run_stage(stage: str, uavs: list[UavStage], islands_cfg, writer, progress,
              evaluators, *, checkpoint=None, faults=None, island_cls=None,
              injector=None, turns=None) -> dict[str, float]:
    """Epoch loop of one GA stage over every UAV (module docstring); runtime figures.

    ``turns`` (:class:`orchestrator.teamwork.TeamTurns`), if given, makes the stage
    team-aware (SPEC §11, §15): within an epoch the conflict classes run in turn, each UAV of
    a class under the team map of every other UAV's freshest best plan, so no UAV's gain is
    undone by a team-mate's move in the same epoch and the result stays a function of the
    seed alone. A turn's team rows are written (``generations``, ``uav_id = "team"``) before
    its UAVs' checkpoints, so a resumed run finds no team row without its UAVs' epoch.

    ``evaluators`` is the run's :class:`~orchestrator.recovery.EvaluatorSet`. With
    ``checkpoint`` (:class:`~orchestrator.checkpoint.Checkpoint`) every UAV epoch is
    checkpointed after its table parts; a UAV epoch that fails because an actor, a worker or
    a node was lost is run again from its start (:mod:`orchestrator.recovery`), events going
    to ``faults``. ``injector(stage, uav_stage, evaluators)``, if given, is called after every
    epoch launch (fault-injection tests).
    """
    import ray


    t0 = time.perf_counter()
    ck0 = checkpoint.seconds if checkpoint is not None else 0.0
    n_evaluators = len(evaluators.handles)
    busy = cpu = 0.0
    evals = 0
    sources = {u.uav_id: migration_sources(islands_cfg.topology, len(u.islands)) for u in uavs}
    gens_per_epoch = islands_cfg.migration_interval
    latest: dict[tuple[str, int], dict] = {}
    by_id = {u.uav_id: u for u in uavs}
    lockstep = turns is not None
    held: list = []  # a turn's (UAV, states) whose checkpoints wait for the team rows
    turn_reports: dict = {}
    if lockstep:
        pending = _start_turn(turns, uavs, gens_per_epoch, stage, evaluators, injector)
    else:
        pending = {u.uav_id: _launch(u, gens_per_epoch) for u in uavs if not u.stopped}
        for u in uavs:
            if injector is not None and u.uav_id in pending:
                injector(stage, u, evaluators)
    ready: set = set()
    while pending:
        waiting = [r for refs in pending.values() for r in refs if r not in ready]
        if waiting:  # block (no polling) until at least one more island finishes its epoch
            done, _ = ray.wait(waiting, num_returns=1)
            ready.update(done)
            done, _ = ray.wait(waiting, num_returns=len(waiting), timeout=0)
            ready.update(done)
        if evaluators.ready(faults):  # replacements warmed up: every island gets them
            _share_pool(uavs, evaluators)
        for uav_id in [k for k, refs in pending.items() if all(r in ready for r in refs)]:
            refs = pending.pop(uav_id)
            ready.difference_update(refs)
            u = by_id[uav_id]
            try:
                reports = ray.get(refs)
                u.generation = min(rep.generation for rep in reports)
                u.stopped = all(rep.stopped for rep in reports)
                following, state_refs = _migrate_and_continue(u, islands_cfg, sources[uav_id],
                                                              gens_per_epoch, go=not lockstep)
            except Exception as exc:
                if not is_fault(exc) or u.retries >= MAX_RETRIES:
                    raise
                _recover(u, uavs, evaluators, island_cls, exc, faults)
                pending[uav_id] = _launch(u, gens_per_epoch)
                continue
            rows, elite_rows, op_rows, shown = [], [], [], []
            for rep in reports:
                rows += generation_rows(stage, uav_id, rep.records)
                elite_rows += elites_of(stage, uav_id, rep.elites)
                op_rows += operator_rows(stage, uav_id, rep.records)
                busy += rep.eval_s
                cpu += rep.eval_cpu_s
                evals += rep.evaluations
                evaluators.replace(rep.dead_evaluators, faults)
                row = _progress_row(u, rep)
                latest[(uav_id, rep.island)] = row
                shown.append(row)
            part = f"e{u.epoch:05d}"
            writer.write("generations", rows, part=part)
            writer.write("elites", elite_rows, part=part)
            writer.write("operators", op_rows, part=f"{uav_id}-{part}")
            t_ck = time.perf_counter()
            try:
                states = [get_owned(r) for r in state_refs]
            except Exception as exc:
                if not is_fault(exc) or u.retries >= MAX_RETRIES:
                    raise
                _recover(u, uavs, evaluators, island_cls, exc, faults)  # parts rewritten
                pending[uav_id] = _launch(u, gens_per_epoch)
                continue
            if checkpoint is not None:  # its cost: fetching the states and writing them
                checkpoint.seconds += time.perf_counter() - t_ck
                if lockstep:
                    held.append((u, states, u.epoch, u.stopped))
                else:
                    checkpoint.save_epoch(stage, uav_id, u.epoch, states, u.stopped)
            u.states, u.epoch, u.retries = states, u.epoch + 1, 0
            if following is not None:
                pending[uav_id] = following
                if injector is not None:
                    injector(stage, u, evaluators)
            if lockstep:
                turn_reports[uav_id] = reports
            if lockstep and not pending:  # the class's turn is over: team rows, next class
                turn, epoch = turns.turn, u.epoch - 1
                writer.write("generations", turns.close_turn(uavs, turn_reports),
                             part=f"c{turn}-e{epoch:05d}")
                if checkpoint is not None:  # the team kept, then the class's epochs
                    t_ck = time.perf_counter()
                    checkpoint.save_team(stage, epoch, turns.saved())
                    for v, st, ep, stopped in held:
                        checkpoint.save_epoch(stage, v.uav_id, ep, st, stopped)
                    checkpoint.seconds += time.perf_counter() - t_ck
                held, turn_reports = [], {}
                pending = _start_turn(turns, uavs, gens_per_epoch, stage, evaluators, injector)
            if progress:
                wall = time.perf_counter() - t0
                left = sum(v.params.max_generations - max(v.generation, 0)
                           for v in uavs if not v.stopped)
                done = sum(max(v.generation, 0) for v in uavs)
                eta = wall / max(done, 1) * left
                progress.epoch(stage, list(latest.values()) if progress.tty else shown,
                               evals / max(wall, 1e-9), eta)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "eval_busy_s": busy, "eval_cpu_s": cpu,
            "contention_s": max(0.0, busy - cpu), "evaluations": evals,
            "epochs": max(u.epoch for u in uavs) if uavs else 0,
            "evals_per_s": evals / max(wall, 1e-9),
            "utilization": busy / max(wall * n_evaluators, 1e-9),
            "cpu_utilization": cpu / max(wall * n_evaluators, 1e-9),
            "checkpoint_s": checkpoint.seconds - ck0 if checkpoint is not None else 0.0,
            "team_serial_s": turns.serial_s if lockstep else 0.0,
            "team_turns": turns.turns_run if lockstep else 0,
            "team_turns_rejected": turns.rejected if lockstep else 0,
            "team_info_mismatch": turns.mismatch if lockstep else 0.0}


def best_of(u: UavStage) -> dict:
    """A UAV's best path across its islands, by the reference rule (SPEC §5).

    Each island's reference best is kept by elitism; among them the feasible ones come first,
    then the higher fitness under the base weights; ties go to the lower island index. Read
    from the states the driver fetched after the UAV's last epoch (``u.states``, what its
    checkpoint holds), so an island lost after it finished costs nothing.
    """
    states = u.states
    model = u.setup.model
    picks = [ga.reference_index(s, model) for s in states]
    keys = [model.reference(s.components[i:i + 1]) for s, i in zip(states, picks, strict=True)]
    k = reference_best(np.array([f[0] for f, _ in keys]), np.array([r[0] for _, r in keys]))
    s, i = states[k], picks[k]
    return {"island": k, "index": i, "fitness": float(s.fitness[i]),
            "fitness_ref": float(keys[k][1][0]), "feasible": bool(keys[k][0][0]),
            "genome": s.genomes[i].copy(), "components": s.components[i].copy(),
            "weights": s.weights, "generation": s.generation}


def run_to_end(stage, ctx, reuse=None) -> tuple[dict, list, list]:
    """Start (or load) a stage's islands, run them to the end, pick each UAV's best.

    ``stage`` is an :class:`orchestrator.setups.Stage`, ``ctx`` the session's
    :class:`orchestrator.session.StageContext`. A stage the checkpoint says finished is not
    run again (its best paths come from there); on a resume the others continue from each
    UAV's newest usable epoch checkpoint. Returns ``(best, task refs, island handles per
    UAV)``; the islands keep running, for the next stage to load (``reuse``).
    """
    import ray

    from orchestrator.checkpoint import common_epoch, drop_parts, resume_point
    from orchestrator.streams import stage_streams

    name, setups, params = stage.name, stage.setups, stage.params
    problem_refs = None if stage.problems is None else [ray.put(p) for p in stage.problems]
    cfg = ctx.prep.scenario.planner
    task_refs = [ray.put(s.task) for s in setups]
    done = ctx.checkpoint.load_done(name) if ctx.resume else None
    if done is not None:
        best, stats = done
        ctx.info["runtime"][name] = {**stats, "resumed": "stage already done"}
        ctx.progress and ctx.progress.log(f"{name}: done before the resume")
        return best, task_refs, reuse
    restored = team_saved = None
    if ctx.resume:
        restored = {}
        lockstep = stage.team_aware and len(setups) > 1  # the UAVs resume from one epoch
        at_most = (common_epoch(ctx.checkpoint, name, [s.uav_id for s in setups])
                   if lockstep else None)
        if lockstep:  # back to an epoch whose team kept loads too; later team rows go
            ids = [s.uav_id for s in setups]
            while at_most >= 0 and (team_saved := ctx.checkpoint.load_team(name,
                                                                           at_most)) is None:
                at_most = common_epoch(ctx.checkpoint, name, ids, at_most - 1)
            drop_parts(ctx.checkpoint, name, TEAM_ID, at_most)
        for s in setups:
            point = resume_point(ctx.checkpoint, name, s.uav_id, at_most)
            if point.checkpoint is not None:
                restored[s.uav_id] = point.checkpoint
            ctx.faults.add("resumed", stage=name, uav=s.uav_id,
                           epoch=None if point.checkpoint is None else point.checkpoint.epoch,
                           parts_removed=len(point.removed), skipped=point.skipped)
    t0 = time.perf_counter()
    streams = stage_streams(cfg.seed, stage.stream, len(setups), cfg.islands.per_uav)
    uavs = start_stage(name, setups, params, cfg, ctx.evaluators.client(), task_refs, streams,
                       ctx.island_cls, stage.breeder, problem_refs, reuse, restored,
                       ctx.faults)
    _islands_ready(uavs, ctx.island_cls, ctx.faults)
    ctx.info["timings"][f"{name}_islands_s"] = time.perf_counter() - t0
    ctx.progress and ctx.progress.log(
        f"{name}: {len(uavs)} UAVs x {cfg.islands.per_uav} islands, population "
        f"{params.population}, up to {params.max_generations} generations")
    turns = None
    if stage.team_aware and len(setups) > 1:
        turns = TeamTurns(name, stage.coordination.arrays, stage.coordination.classes,
                          ctx.evaluators, task_refs, setups[0].weights0.as_dict(), ctx.faults)
        turns.restore(team_saved)
        ctx.info["team_classes"] = [[setups[j].uav_id for j in c] for c in turns.classes]
    started = utc_now(timespec="milliseconds")
    stats = run_stage(name, uavs, cfg.islands, ctx.writer, ctx.progress, ctx.evaluators,
                      checkpoint=ctx.checkpoint, faults=ctx.faults,
                      island_cls=ctx.island_cls, injector=ctx.injector, turns=turns)
    stats["started_utc"] = started  # time to quality: rows' wall_s count from here
    ctx.progress and ctx.progress.close()
    ctx.info["timings"][f"{name}_s"] = stats["wall_s"]
    ctx.info["runtime"][name] = stats
    best = (turns.best_team(uavs, best_of) if turns is not None
            else {u.uav_id: best_of(u) for u in uavs})
    ctx.checkpoint.save_done(name, best, stats)
    return best, task_refs, [u.islands for u in uavs]
