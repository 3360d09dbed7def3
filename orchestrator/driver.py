"""The Ray driver: the whole planning pipeline of one run (SPEC §1, §8, §9).

1. :func:`orchestrator.prepare.prepare`: load and validate the scenario, apply ``--budget``
   and ``--seed``, FR-aware distances (§5.3.1) and the mTSP (§5.3.2-5.3.7), in this process
   (no Ray, nothing written; a bad scenario or an infeasible assignment stops here).
   Meanwhile a child process compiles the flight and objective kernels (:mod:`planning.warmup`).
2. :func:`execute`: claim the run directory and ``run.json`` (:mod:`orchestrator.rundir`),
   write the assignment's tables, build the scenario arrays and the seed setups
   (:mod:`orchestrator.setups`).
3. Start (or join) Ray, the evaluators and the islands (:mod:`orchestrator.session`); re-aim
   each UAV's straight-leg plan by flying it.
4. The survey grid of every UAV (SPEC §11, :mod:`orchestrator.survey_stage`), then each
   UAV's route search from it (SPEC §15, :mod:`orchestrator.route_stage`).
5. Seed-path stage (§5.4), then the final stage (§5.5) seeded from each UAV's best seed path
   and its survey grid, each on islands with migration (:mod:`orchestrator.stage`).
6. Each UAV's best path of every stage (by the reference rule, SPEC §5) is re-flown: the
   ``paths`` and ``summary`` tables (:mod:`orchestrator.tables`); ``run.json``'s result is the
   last stage's.

Every random stream is spawned from the run seed (:mod:`orchestrator.streams`), so a run's
result depends only on its seed and settings — not on the number of CPUs or on scheduling.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from orchestrator.options import (
    PLANNERS,
    STAGE_FINAL,
    STAGE_SEED,
    Prepared,
    RunOptions,
    RunOutcome,
)
from orchestrator.prepare import configure, prepare, wait_for_kernels
from orchestrator.route_stage import search_routes
from orchestrator.session import RaySession, StageContext, reflown, start_workers
from orchestrator.setups import (
    final_setups,
    final_stage,
    final_tasks,
    info_bounds,
    seed_setup,
    seed_setups,
    seed_stage,
    survey_area,
    turn_model,
)
from orchestrator.stage import run_to_end
from orchestrator.streams import migration_sources, route_streams, stage_streams
from orchestrator.survey_stage import STAGE_SURVEY, plan_surveys, survey_picks
from orchestrator.tables import survey_ga_rows, write_assignment_tables, write_plan

__all__ = [
    "PLANNERS",
    "STAGE_FINAL",
    "STAGE_SEED",
    "Prepared",
    "RunOptions",
    "RunOutcome",
    "configure",
    "execute",
    "migration_sources",
    "prepare",
    "stage_streams",
]


@dataclass
class _Plan:
    """One stage's plan as the tables take it: per UAV its task, re-flown best and pick."""

    stage: str
    uav_tasks: list
    flights: list
    best: dict


def execute(prep: Prepared, progress=None, *, resume: bool = False,
            run_dir: Path | None = None, injector=None) -> RunOutcome:
    """Run everything after :func:`prepare`: run directory, Ray, GA stages, tables.

    ``run.json`` says ``running`` while the run goes, ``done`` at the end and ``failed`` (with
    the error) if an exception escapes; the exception is re-raised. Every UAV epoch is
    checkpointed (:mod:`orchestrator.checkpoint`). With ``resume``, ``run_dir`` is an existing
    run directory whose checkpoint the run continues from (:mod:`orchestrator.resume`).
    ``injector`` is a fault injector for tests (:mod:`orchestrator.faults`).
    """
    from orchestrator.checkpoint import Checkpoint
    from orchestrator.recovery import FaultLog
    from orchestrator.rundir import close_run, open_run, write_inputs
    from results.writer import ResultsWriter

    run_dir, info = open_run(prep, run_dir, resume=resume)
    writer, checkpoint = ResultsWriter(run_dir), Checkpoint(run_dir)
    faults = FaultLog(list(info.get("faults", [])))
    try:
        if not resume:
            write_inputs(run_dir, prep.scenario)
            write_assignment_tables(writer, prep.scenario, prep.table, prep.mtsp)
            checkpoint.save_prepared(prep.table, prep.mtsp)
        world = _World.build(prep, info, progress)
        t1 = time.perf_counter()
        with RaySession(prep.options.address, prep.options.cpus) as session:
            info["timings"]["ray_init_s"] = time.perf_counter() - t1
            workers, refined = start_workers(prep, world.arrays, world.seed_setups, session,
                                             checkpoint, faults, info, progress, resume=resume)
            ctx = StageContext(prep, workers.evaluators, writer, progress, info, checkpoint,
                               faults, workers.island_cls, (world.arrays, workers.arrays_ref),
                               injector, resume)
            plans, _ = _plan(ctx, world, refined, workers.islands)
            t2 = time.perf_counter()
            _stop(workers.evaluators, workers.island_cls)
        summaries = {p.stage: write_plan(writer, p.stage, p.uav_tasks, p.flights, world.arrays,
                                         world.terrain, world.weights0, world.bounds,
                                         world.fr_polygons, world.turn) for p in plans}
        info["timings"]["tables_s"] = time.perf_counter() - t2
        info["result"] = _result(plans[-1], summaries)
        close_run(run_dir, info, faults)
        if progress:
            for st, rows in summaries.items():
                progress.summary(st, rows)
            progress.log(f"done -> {run_dir}")
        return RunOutcome(run_dir, plans[-1].best, {k: v for k, v in info["runtime"].items()
                                                    if isinstance(v, dict)})
    except BaseException as exc:
        close_run(run_dir, info, faults, exc)
        raise


@dataclass
class _World:
    """What every stage of a run reads: the scenario arrays and what is derived from them."""

    scenario: object
    arrays: object  # planning.world.arrays.ScenarioArrays
    terrain: object  # planning.world.terrain.Terrain
    weights0: object  # planning.objective.weights.Weights: the scenario's base weights
    seed_setups: list
    fr_polygons: list
    bounds: tuple | None = None  # each UAV's information bound and the team's (SPEC §11)
    turn: object = None  # the calibrated turn model (planning.paths.final.kinematics.TurnModel)

    @classmethod
    def build(cls, prep: Prepared, info: dict, progress) -> _World:
        """Arrays, terrain, base weights and seed setups; then wait for the kernels."""
        from planning.objective import Weights
        from planning.world import Terrain, build_scenario_arrays

        t0 = time.perf_counter()
        sc = prep.scenario
        arrays = build_scenario_arrays(sc)
        terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
        world = cls(sc, arrays, terrain, Weights.from_settings(sc.planner.weights, arrays),
                    seed_setups(sc, prep.table, prep.mtsp, arrays, terrain),
                    [r.polygon for r in sc.regions.forbidden])
        info["timings"]["arrays_s"] = time.perf_counter() - t0
        info["kernels"] = wait_for_kernels(prep, progress)
        return world


def _plan(ctx: StageContext, world: _World, refined: list, islands: list):
    """The survey grid, then (``--planner ga``) the seed and final stages; ``(plans, islands)``.

    ``plans`` are in table order (seed, survey, final; survey alone with ``--planner
    survey``), ``islands`` the actors still running.
    """
    import ray

    sc, info, weights0 = world.scenario, ctx.info, world.weights0
    seeds = [seed_setup(t, s.model, weights0, sc.planner.seed_path.population)
             for t, s in zip(refined, world.seed_setups, strict=True)]
    uav_tasks = [st.task.uav_task for st in seeds]
    world.bounds = info_bounds(sc, world.arrays, uav_tasks)
    t2 = time.perf_counter()
    turn = world.turn = turn_model(world.arrays)
    tasks = final_tasks(sc, seeds, weights0)
    area = survey_area(sc, world.arrays, turn)
    surveys = plan_surveys(ctx.evaluators, tasks, area, turn, sc.planner.survey, ctx.faults)
    survey_flights = reflown(ctx.evaluators, [ray.put(t) for t in tasks],
                             [p.genome for p in surveys], ctx.faults)
    info["timings"]["survey_s"] = time.perf_counter() - t2
    picks = survey_picks(surveys, weights0, uav_tasks[0].tolerances, sc.aircraft.min_agl_ft)
    plans = [_Plan(STAGE_SURVEY, uav_tasks, survey_flights, picks)]
    ctx.progress and ctx.progress.log(
        f"survey: planned in {info['timings']['survey_s']:.1f} s: " + "; ".join(
            f"{p.uav_id} info {p.row[0]:.0f} ({p.airspeed_fps:.0f} ft/s, "
            f"{p.agl_ft:.0f} ft AGL, lanes {sum(p.lanes_kept)}/{sum(p.lanes_total)})"
            for p in surveys))
    refs = {p.uav_id: {"survey_info": float(p.row[0]), "info_bound": b}
            for p, b in zip(surveys, world.bounds[0], strict=True)}
    seeds = [replace(st, references=refs[st.uav_id]) for st in seeds]
    if ctx.prep.options.planner == "survey":
        gens, elites = survey_ga_rows(STAGE_SURVEY, surveys, picks, weights0,
                                      info["timings"]["survey_s"])
        ctx.writer.write("generations", gens, part="e00000")
        ctx.writer.write("elites", elites, part="e00000")
        ctx.writer.ensure("operators")
        return plans, islands
    routes = _route_search(ctx, world, tasks, surveys, survey_flights, area, seeds)
    seed_best, seed_flights, islands = _fly_stage(ctx, seed_stage(sc, seeds), islands)
    plans.insert(0, _Plan(STAGE_SEED, uav_tasks, seed_flights, seed_best))
    t2 = time.perf_counter()
    setups, problems = final_setups(sc, world.arrays, seeds, seed_best, seed_flights, weights0,
                                    world.terrain, turn=turn, surveys=surveys,
                                    survey_flights=survey_flights, routes=routes)
    info["timings"]["final_setup_s"] = time.perf_counter() - t2
    final = final_stage(sc, setups, problems, world.arrays)
    final_best, final_flights, islands = _fly_stage(ctx, final, islands)
    plans.append(_Plan(STAGE_FINAL, uav_tasks, final_flights, final_best))
    return plans, islands


def _route_search(ctx: StageContext, world: _World, tasks, surveys, survey_flights, area,
                  seeds):
    """Each UAV's route search from its survey grid (SPEC §15); None when switched off."""
    sc, info = world.scenario, ctx.info
    evaluations = sc.planner.final.route_evaluations
    if evaluations <= 0:
        return None
    t0 = time.perf_counter()
    routes = search_routes(ctx.evaluators, tasks, surveys, survey_flights, area, world.turn,
                           sc.planner.survey, evaluations,
                           route_streams(sc.planner.seed, len(tasks)),
                           [st.model for st in seeds], world.arrays, ctx.faults)
    info["timings"]["route_search_s"] = time.perf_counter() - t0
    info["route_search"] = routes.record
    rec = routes.record
    ctx.progress and ctx.progress.log(
        f"route search: {evaluations} candidates per UAV in "
        f"{info['timings']['route_search_s']:.1f} s; team info {rec['team_info_before']:.0f} "
        f"-> {rec['team_info_after']:.0f}; " + "; ".join(
            f"{u} {r['start_info']:.0f} -> {r['info']:.0f}{'' if r['kept'] else ' (not kept)'}"
            for u, r in rec["uavs"].items()))
    return routes


def _fly_stage(ctx: StageContext, stage, islands: list):
    """Run ``stage`` to the end on ``islands``, re-fly each UAV's best.

    Returns ``(best, flights, islands)``.
    """
    best, task_refs, islands = run_to_end(stage, ctx, reuse=islands)
    genomes = [best[s.uav_id]["genome"] for s in stage.setups]
    return best, reflown(ctx.evaluators, task_refs, genomes, ctx.faults), islands


def _stop(evaluators, hosts) -> None:
    """End the session's actors (evaluators and every island host)."""
    evaluators.kill()
    hosts.kill()


def _result(plan: _Plan, summaries: dict) -> dict:
    """``run.json``'s ``result``: the last stage's plan, team figures and every summary."""
    team = summaries[plan.stage][-1]
    return {
        "stage": plan.stage, "team_info": team["info"], "team_fitness_ref": team["fitness_ref"],
        "team_info_bound": team["info_bound"],
        "best": {k: {"island": v["island"], "fitness_ref": v["fitness_ref"],
                     "feasible": v["feasible"], "generation": v["generation"]}
                 for k, v in plan.best.items()},
        "summary": {st: rows for st, rows in summaries.items()},
    }
