"""``uavplan robustness RUN_DIR --draws N [--gusts light|moderate]``: the plan in turbulence.

A plan is made for the scenario's mean wind (SPEC §13). This command re-flies the finished
run's plan — each UAV's best final genome (the survey grid of a ``--planner survey`` run),
decoded exactly as the run decoded it — under
``N`` realisations of the Dryden gusts, on the evaluator pool (one actor per CPU, as in a run),
and reports per UAV and for the team the share of draws that keep every tolerance of a good
plan, the 5th-percentile information and the worst FR clearance (and each tolerance's share on
its own: :func:`planning.objective.robustness.summarize_draws`). The figures go to the table
``robustness`` of the run directory (one row per UAV and ``team`` per study; a study is the
gust level, the number of draws and the mean wind; running the same study again replaces its
rows) and are printed; ``uavplan report`` shows them.

The white noise of draw ``d`` and UAV ``j`` is spawned from the run seed and ``wind.seed``
(:func:`orchestrator.streams.gust_spawn_key`), so a study is reproducible and does not depend
on the number of evaluators. ``--gusts`` defaults to the scenario's ``wind.gusts`` (``light``
when that is ``none``); ``--wind EAST NORTH`` re-flies the plan in another mean wind than the
one it was made for (e.g. a still-air plan in the wind it will meet).

How the plan is flown (SPEC §14, execution): by default as an autopilot flies it, each UAV's
exported waypoint mission (:func:`results.export.build_mission`, timed in the mean wind by
:func:`results.export.check.timed_mission`) flown by the export check's waypoint follower
(:mod:`planning.objective.executed`; the pursuit follower until the L1 one holds dense
missions); with ``--open-loop`` the genome's commands re-flown as
they are (:class:`planning.paths.tasks.RobustnessTask`). The follower is in the study's part
name (``part-<follower>-<gusts>-<draws>-<hash>``; ``follower`` or ``open-loop``) and printed.

Exit status: 0 done, 2 bad input (not a finished run, no checkpoint, bad arguments), 1
failure.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.options import add_ray_arguments, command_args
from orchestrator.run import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, problems_to_stderr

__all__ = ["AGL_GUARD_FT", "ARRIVAL_WINDOW_S", "Plan", "RobustnessError",
           "add_robustness_arguments", "load_plan", "robustness_command", "run_robustness",
           "study_rows"]

#: The executed missions' autopilot holds at least this far above the UAV's lowest AGL (a
#: terrain-following floor, :meth:`planning.flight.guidance.Route.above`): plans fly down to
#: 20 ft above it, and light gusts move the altitude loop by some 40 ft.
AGL_GUARD_FT = 50.0
#: ... and flies its last this many seconds to a required time of arrival, the mission's end
#: (:meth:`planning.flight.guidance.Route.on_time`).
ARRIVAL_WINDOW_S = 300.0


class RobustnessError(ValueError):
    """The run directory or the arguments do not allow the study (the message says why)."""


@dataclass
class Plan:
    """A finished run's final plan, ready to re-fly.

    Attributes
    ----------
    run_dir : pathlib.Path
    info : dict
        ``run.json``.
    scenario : planning.world.scenario.Scenario
        After the run's budget and seed.
    arrays : planning.world.arrays.ScenarioArrays
    tasks : list of planning.objective.task.UavTask
    commands : list of planning.objective.task.Commands
    weights : planning.objective.weights.Weights
        The scenario's base weights.
    """

    run_dir: Path
    info: dict
    scenario: object
    arrays: object
    tasks: list
    commands: list
    weights: object


def load_plan(run_dir) -> Plan:
    """The plan of a finished run: its scenario copy, checkpoint and plan genomes.

    The plan is the final stage's best path of every UAV (the checkpoint's), or for a
    ``--planner survey`` run the survey grid (the ``elites`` table's survey row), decoded by
    the final stage's layout as the run decoded it.

    Raises
    ------
    RobustnessError
        If the folder is not a finished run or its checkpoint is gone.
    """
    import results
    from orchestrator.checkpoint import Checkpoint, CheckpointError
    from orchestrator.options import STAGE_FINAL, STAGE_SEED, RunOptions
    from orchestrator.prepare import configure
    from orchestrator.rundir import read_run
    from orchestrator.setups import DecoderTerrain, final_tasks, seed_setup, seed_setups
    from planning.objective import Weights
    from planning.world.arrays import build_scenario_arrays
    from planning.world.terrain import Terrain
    from scenarios.loader import ScenarioError, load_scenario

    run_dir, info = read_run(run_dir, RobustnessError)
    if info.get("status") != "done":
        raise RobustnessError(f"{run_dir}: the run is not finished (status "
                              f"{info.get('status')!r}); there is no plan to re-fly")
    ckpt = Checkpoint(run_dir)
    try:
        table, mtsp = ckpt.load_prepared()
    except CheckpointError as exc:
        raise RobustnessError(f"{run_dir}: no usable checkpoint ({exc})") from None
    stage = (info.get("result") or {}).get("stage", STAGE_FINAL)
    if stage == STAGE_FINAL:
        done = ckpt.load_done(STAGE_FINAL)
        if done is None:
            raise RobustnessError(f"{run_dir}: the checkpoint holds no finished final stage")
        genomes = {u: b["genome"] for u, b in done[0].items()}
    else:  # a survey-only run: its one plan per UAV is in the elites table
        try:
            el = results.load(run_dir, "elites")
        except FileNotFoundError:
            raise RobustnessError(f"{run_dir}: no elites table") from None
        el = el[(el.stage == stage) & (el["rank"] == 0)]
        genomes = {r.uav_id: np.asarray(r.genome, dtype=np.float32)
                   for r in el.itertuples(index=False)}
    options = RunOptions(run_dir / "scenario.yaml", budget=info.get("budget"),
                         seed=info.get("seed"), planner=info.get("planner", "ga"))
    try:
        scenario, _shares = configure(load_scenario(options.scenario), options)
    except ScenarioError as exc:
        raise RobustnessError(f"{run_dir}/scenario.yaml: " + "; ".join(exc.problems)) from None
    arrays = build_scenario_arrays(scenario)
    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    weights0 = Weights.from_settings(scenario.planner.weights, arrays)
    setups = seed_setups(scenario, table, mtsp, arrays, terrain)
    refined = ckpt.load_setups(STAGE_SEED)
    if refined is not None:  # the plans the run re-aimed (layouts are the same either way)
        setups = [seed_setup(t, s.model, weights0, 1) for t, s in zip(refined, setups,
                                                                      strict=True)]
    tasks, commands = [], []
    for final in final_tasks(scenario, setups, weights0):
        uav = final.uav_task
        if uav.uav_id not in genomes:
            raise RobustnessError(f"{run_dir}: no {stage} plan of {uav.uav_id}")
        tasks.append(uav)
        commands.append(final.commands(DecoderTerrain(terrain), genomes[uav.uav_id]))
    return Plan(run_dir, info, scenario, arrays, tasks, commands, weights0)


def _study_part(gusts: str, draws: int, east: float, north: float,
                follower: str = "open-loop") -> str:
    digest = hashlib.sha256(f"{gusts}:{draws}:{east!r}:{north!r}".encode()).hexdigest()[:12]
    return f"{follower}-{gusts}-{draws}-{digest}"


def study_rows(summary: list[dict], *, gusts: str, draws: int, wind, seed: int,
               wind_seed: int, plan_wind, wall_s: float) -> list[dict]:
    """``robustness`` table rows of one study (schema in :mod:`results.schemas`)."""
    return [{"gusts": gusts, "draws": draws, "wind_east_fps": wind.east_fps,
             "wind_north_fps": wind.north_fps, "plan_wind_east_fps": plan_wind[0],
             "plan_wind_north_fps": plan_wind[1], "seed": seed, "wind_seed": wind_seed,
             **{k: v for k, v in row.items() if k != "draws"}, "wall_s": wall_s}
            for row in summary]


def run_robustness(plan: Plan, draws: int, gusts: str, wind_fps=None, *, pool=None,
                   progress=None, open_loop: bool = False) -> list[dict]:
    """Fly ``draws`` gust realisations of ``plan`` on ``pool``; the study's table rows.

    Parameters
    ----------
    plan : Plan
    draws : int
    gusts : {"light", "moderate"}
    wind_fps : (float, float), optional
        Mean wind ``(east, north)``; default the scenario's.
    pool : optional
        Anything with ``evaluate(task, genomes)`` (:class:`workers.evaluator.PoolClient` or
        :class:`~workers.evaluator.LocalPool`); default one in-process evaluator.
    open_loop : bool
        Re-fly the genomes' commands (the default flies the waypoint missions through the
        follower, :func:`mission_task`).
    """
    from orchestrator.streams import gust_spawn_key
    from planning.flight.wind import Wind
    from planning.objective.robustness import summarize_draws
    from planning.paths.tasks import RobustnessTask
    from workers.evaluator import Evaluator, LocalPool

    sc = plan.scenario
    east, north = (sc.wind.east_fps, sc.wind.north_fps) if wind_fps is None else wind_fps
    wind = Wind(float(east), float(north), gusts)
    seed = sc.planner.seed
    entropy, key = gust_spawn_key(seed, sc.wind.seed)
    forbidden = tuple(r.polygon for r in sc.regions.forbidden)
    if open_loop:
        task = RobustnessTask(tuple(plan.tasks), tuple(plan.commands), wind, entropy, key,
                              forbidden, plan.weights)
    else:
        task = mission_task(plan, wind, entropy, key, forbidden, progress=progress)
    pool = LocalPool([Evaluator(plan.arrays)]) if pool is None else pool
    t0 = time.perf_counter()
    rows = pool.evaluate(task, np.arange(draws, dtype=np.float64).reshape(-1, 1)).components
    wall = time.perf_counter() - t0
    if progress:
        progress.log(f"robustness: {draws} draws of {gusts} gusts "
                     f"({'open loop' if open_loop else 'follower'}) in {wall:.1f} s")
    summary = summarize_draws(rows, [t.uav_id for t in plan.tasks])
    return study_rows(summary, gusts=gusts, draws=draws, wind=wind, seed=seed,
                      wind_seed=sc.wind.seed, plan_wind=(sc.wind.east_fps, sc.wind.north_fps),
                      wall_s=wall)


def mission_task(plan: Plan, wind, entropy: int, key: tuple, forbidden: tuple, *,
                 progress=None):
    """The :class:`~planning.objective.executed.MissionRobustnessTask` of a run's plan.

    The missions are the export's (default tolerance; timed in the scenario's mean wind), flown
    by the export check's default follower (:data:`results.export.check.FOLLOWERS`) with the
    autopilot's floor of :data:`AGL_GUARD_FT` over the lowest AGL
    (:meth:`~planning.flight.guidance.Route.above`), the last :data:`ARRIVAL_WINDOW_S` of each
    to a required time of arrival, the mission's end
    (:meth:`~planning.flight.guidance.Route.on_time`).
    """
    from planning.flight.guidance import LOITER_TURNS
    from planning.objective.executed import MissionRobustnessTask, MissionStart
    from planning.paths.simplify import Keepout
    from results.export import DEFAULT_TOLERANCE_FT
    from results.export.check import (
        FOLLOWERS,
        MISSION_LEAD_S,
        MISSION_LOOKAHEAD_S,
        _model,
        _turn_model,
        mission_route,
        timed_mission,
    )
    from results.export.mission import build_mission
    from results.export.plan import read_plan

    t0 = time.perf_counter()
    rp = read_plan(plan.run_dir)
    sc = rp.scenario
    model = _model(rp.arrays)
    keepout = Keepout(rp.arrays.fr_labels, rp.arrays.cell_ft)
    v_range = sc.aircraft.airspeed_fps
    routes, starts = [], []
    for task in plan.tasks:
        uav = sc.uavs[sc.uav_index(task.uav_id)]
        m = timed_mission(rp, build_mission(task.uav_id, rp.paths[task.uav_id],
                                            DEFAULT_TOLERANCE_FT, keepout, v_range,
                                            final_ft=uav.final), model=model)
        routes.append(mission_route(m).on_time(uav.mission_time_s, ARRIVAL_WINDOW_S)
                      .above(task.min_agl_ft + AGL_GUARD_FT))
        e, n, a = uav.start
        starts.append(MissionStart(e, n, a, uav.start_heading_rad, uav.start_airspeed_fps,
                                   int(np.ceil(uav.mission_time_s - 1e-9))))
    lo, hi = v_range
    turn = _turn_model(model, lo, hi)
    if progress:
        progress.log(f"robustness: waypoint missions timed in {time.perf_counter() - t0:.1f} s")
    return MissionRobustnessTask(tuple(plan.tasks), tuple(routes), tuple(starts), turn,
                                 (float(lo), float(hi)), LOITER_TURNS * turn.turn_radius_ft(hi),
                                 wind, entropy, key, forbidden, plan.weights,
                                 follower=FOLLOWERS[0],
                                 pursuit_s=(MISSION_LOOKAHEAD_S, MISSION_LEAD_S))


def add_robustness_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``robustness`` arguments to ``parser``."""
    parser.add_argument("run_dir", help="run directory of a finished run")
    parser.add_argument("--draws", type=int, default=200, metavar="N",
                        help="gust realisations to fly (default 200)")
    parser.add_argument("--gusts", choices=("light", "moderate"),
                        help="Dryden level (default: the scenario's wind.gusts, else light)")
    parser.add_argument("--wind", type=float, nargs=2, metavar=("EAST_FPS", "NORTH_FPS"),
                        help="mean wind to fly in (default: the scenario's, the plan's own)")
    add_ray_arguments(parser)
    parser.add_argument("--open-loop", action="store_true",
                        help="re-fly the genomes' commands as they are (default: the waypoint "
                             "missions through the follower, as an autopilot flies them)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def _check(args, plan: Plan) -> tuple[str, tuple[float, float] | None]:
    if args.draws < 1:
        raise RobustnessError(f"--draws: must be >= 1, got {args.draws}")
    if args.cpus is not None and args.cpus < 1:
        raise RobustnessError(f"--cpus: must be >= 1, got {args.cpus}")
    gusts = args.gusts or (plan.scenario.wind.gusts if plan.scenario.wind.gusts != "none"
                           else "light")
    wind = None
    if args.wind is not None:
        east, north = args.wind
        lo = plan.scenario.aircraft.airspeed_fps[0]
        if not (np.isfinite(east) and np.isfinite(north)) or np.hypot(east, north) >= lo:
            raise RobustnessError(f"--wind: must be finite and slower than {lo:g} ft/s "
                                  f"(aircraft.airspeed_fps[0]), got {east:g} {north:g}")
        wind = (float(east), float(north))
    return gusts, wind


def _format(rows: list[dict]) -> str:
    r0 = rows[0]
    head = (f"robustness: {r0['draws']} draws, {r0['gusts']} gusts, mean wind "
            f"({r0['wind_east_fps']:g}, {r0['wind_north_fps']:g}) ft/s (plan made for "
            f"({r0['plan_wind_east_fps']:g}, {r0['plan_wind_north_fps']:g}))")
    lines = [head, f"{'uav':<8}{'all ok':>8}{'no FR':>8}{'final':>8}{'DRs':>8}{'AGL':>8}"
                   f"{'info p05':>12}{'FR clear min':>14}{'final p95':>11}"]
    for r in rows:
        lines.append(f"{r['uav_id']:<8}{r['share_ok']:>8.1%}{r['share_fr_free']:>8.1%}"
                     f"{r['share_final_ok']:>8.1%}{r['share_dr_visited']:>8.1%}"
                     f"{r['share_agl_ok']:>8.1%}{r['info_p05']:>12.1f}"
                     f"{r['fr_clearance_min_ft']:>13.0f}ft{r['final_error_p95_ft']:>9.0f}ft")
    return "\n".join(lines)


def robustness_command(args) -> int:
    """Run ``uavplan robustness`` with parsed arguments (or an argv list); the exit code."""
    from orchestrator.progress import Progress
    from orchestrator.session import RaySession
    from results.writer import ResultsWriter

    args = command_args(args, "uavplan robustness", add_robustness_arguments)
    try:
        plan = load_plan(args.run_dir)
        gusts, wind = _check(args, plan)
    except RobustnessError as exc:
        problems_to_stderr(args.run_dir, [str(exc)])
        return EXIT_BAD_INPUT
    progress = Progress(quiet=args.quiet)
    try:
        from planning.warmup import warm_kernels

        # compile (or load) the kernels in wind here once, so the evaluators only load them
        progress.log(f"robustness: kernels ready in {warm_kernels(wind=True)['total_s']:.1f} s")
        with RaySession(args.address, args.cpus) as session:
            import ray

            from workers.evaluator import PoolClient, evaluator_actor_class

            n = args.cpus or session.n_cpus()
            arrays_ref = ray.put(plan.arrays)
            cls = evaluator_actor_class()
            handles = [cls.remote(arrays_ref) for _ in range(n)]
            ray.get([h.warm_up.remote() for h in handles])
            progress.log(f"robustness: {n} evaluators ready")
            rows = run_robustness(plan, args.draws, gusts, wind, pool=PoolClient(handles),
                                  progress=progress, open_loop=args.open_loop)
            for h in handles:
                ray.kill(h)
    except KeyboardInterrupt:
        raise
    except Exception:  # reported: exit 1
        import traceback

        traceback.print_exc()
        return EXIT_FAILURE
    r0 = rows[0]
    ResultsWriter(plan.run_dir).write(
        "robustness", rows,
        part=_study_part(gusts, args.draws, r0["wind_east_fps"], r0["wind_north_fps"],
                         "open-loop" if args.open_loop else "follower"))
    print("follower: " + ("open loop (the genomes' commands)" if args.open_loop
                          else "waypoint follower (the missions)"))
    print(_format(rows))
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(robustness_command(sys.argv[1:]))
