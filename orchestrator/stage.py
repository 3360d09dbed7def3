"""One GA stage of a run on Ray, from its islands' start to each UAV's best path (SPEC §5, §8).

:func:`run_to_end` is what the driver calls per stage: it skips a stage the checkpoint says
finished, finds each UAV's resume epoch on a resume (:mod:`orchestrator.resume_point`), starts
or loads the islands (:mod:`orchestrator.islands`), runs the epoch loop
(:mod:`orchestrator.epoch_loop`, team-aware through :class:`orchestrator.teamwork.TeamTurns`)
and keeps the stage's result in the checkpoint. :func:`best_of` picks a UAV's best path across
its islands by the reference rule (SPEC §5).
"""

from __future__ import annotations

import time

import numpy as np

from orchestrator.epoch_loop import run_stage
from orchestrator.islands import UavStage, islands_ready, start_stage
from orchestrator.teamwork import TeamTurns
from planning.ga import engine as ga
from planning.objective.reference import reference_best
from results.runinfo import utc_now
from results.schemas import TEAM_ID

__all__ = ["best_of", "run_to_end"]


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


def _problem_refs(problems: list | None, arrays: tuple) -> list | None:
    """Each problem in the object store, sharing the run's arrays (None: no problems).

    ``arrays`` is ``(scenario arrays, their ref)``: the problems are put without the arrays
    they hold (:class:`workers.island.SharedProblem`), so the store holds one copy, not one
    per UAV.
    """
    import ray

    from workers.island import SharedProblem

    if problems is None:
        return None
    return [ray.put(SharedProblem(p, *arrays)) for p in problems]


def run_to_end(stage, ctx, reuse=None) -> tuple[dict, list, list]:
    """Start (or load) a stage's islands, run them to the end, pick each UAV's best.

    ``stage`` is an :class:`orchestrator.setups.Stage`, ``ctx`` the session's
    :class:`orchestrator.session.StageContext`. A stage the checkpoint says finished is not
    run again (its best paths come from there); on a resume the others continue from each
    UAV's newest usable epoch checkpoint. Returns ``(best, task refs, island handles per
    UAV)``; the islands keep running, for the next stage to load (``reuse``).
    """
    import ray

    from orchestrator.resume_point import common_epoch, drop_parts, resume_point
    from orchestrator.streams import stage_streams

    name, setups, params = stage.name, stage.setups, stage.params
    problem_refs = _problem_refs(stage.problems, ctx.arrays)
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
    islands_ready(uavs, ctx.island_cls, ctx.faults)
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
