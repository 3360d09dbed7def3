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
they are (:class:`planning.objective.executed.RobustnessTask`). The follower is in the study's part
name (``part-<follower>-<gusts>-<draws>-<hash>``; ``follower``, ``follower-to-end`` or
``open-loop``) and printed. A mission flown by the follower ends at the first pass of its
final point within the tolerances (:func:`planning.objective.executed.ended_at_final`: an
aircraft early at its slowest airspeed has finished there; circling, its tightest turn is wider
than the tolerance); ``--to-mission-end`` flies every mission on to its mission time instead.

Exit status: 0 done, 2 bad input (not a finished run, no checkpoint, bad arguments), 1
failure.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time

import numpy as np

from orchestrator.missions import mission_task, study_world
from orchestrator.options import add_ray_arguments, command_args
from orchestrator.run import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, problems_to_stderr
from orchestrator.run_plan import Plan, RobustnessError, load_plan

__all__ = ["add_robustness_arguments", "robustness_command", "run_robustness", "study_rows"]

def _study_part(gusts: str, draws: int, east: float, north: float,
                follower: str = "open-loop") -> str:
    digest = hashlib.sha256(f"{gusts}:{draws}:{east!r}:{north!r}".encode()).hexdigest()[:12]
    return f"{follower}-{gusts}-{draws}-{digest}"


def study_rows(summary: list[dict], *, gusts: str, draws: int, wind, seed: int,
               wind_seed: int, plan_wind, wall_s: float,
               ends: str = "final point") -> list[dict]:
    """``robustness`` table rows of one study (schema in :mod:`results.schemas`)."""
    return [{"gusts": gusts, "draws": draws, "wind_east_fps": wind.east_fps,
             "wind_north_fps": wind.north_fps, "plan_wind_east_fps": plan_wind[0],
             "plan_wind_north_fps": plan_wind[1], "seed": seed, "wind_seed": wind_seed,
             **{k: v for k, v in row.items() if k != "draws"}, "wall_s": wall_s,
             "ends": ends}
            for row in summary]


def run_robustness(plan: Plan, draws: int, gusts: str, wind_fps=None, *, pool=None,
                   progress=None, open_loop: bool = False,
                   to_mission_end: bool = False) -> list[dict]:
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
    to_mission_end : bool
        Fly every mission on to its mission time (default: a mission ends at the first pass
        of its final point within the tolerances,
        :func:`planning.objective.executed.ended_at_final`).
    """
    from planning.objective.executed import RobustnessTask
    from planning.objective.robustness import summarize_draws
    from workers.evaluator import Evaluator, LocalPool

    sc = plan.scenario
    seed = sc.planner.seed
    w = study_world(plan, gusts, seed, wind_fps)
    wind = w.wind
    if open_loop:
        task = RobustnessTask(tuple(plan.tasks), tuple(plan.commands), wind, w.entropy, w.key,
                              w.forbidden, plan.weights)
    else:
        task = mission_task(plan, wind, w.entropy, w.key, w.forbidden, progress=progress,
                            end_at_final=not to_mission_end)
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
                      wall_s=wall,
                      ends="mission time" if open_loop or to_mission_end else "final point")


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
    parser.add_argument("--to-mission-end", action="store_true",
                        help="fly every mission on to its mission time, circling the final "
                             "point after an early arrival (default: a mission ends at the "
                             "first pass of its final point within the tolerances)")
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
                   f"{'info p05':>12}{'FR clear min':>14}{'final p95':>11}{'early':>8}"]
    for r in rows:
        lines.append(f"{r['uav_id']:<8}{r['share_ok']:>8.1%}{r['share_fr_free']:>8.1%}"
                     f"{r['share_final_ok']:>8.1%}{r['share_dr_visited']:>8.1%}"
                     f"{r['share_agl_ok']:>8.1%}{r['info_p05']:>12.1f}"
                     f"{r['fr_clearance_min_ft']:>13.0f}ft{r['final_error_p95_ft']:>9.0f}ft"
                     f"{r['share_early']:>8.1%}")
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
        from planning.warmup import start_warm_up

        # compile the kernels in wind not yet in the cache, side by side, so the evaluators
        # only load them
        ready = start_warm_up(wind=True, workers=args.cpus, skip_warmed=True).result()["total_s"]
        progress.log(f"robustness: kernels ready in {ready:.1f} s")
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
                                  progress=progress, open_loop=args.open_loop,
                                  to_mission_end=args.to_mission_end)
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
                         "open-loop" if args.open_loop
                         else "follower-to-end" if args.to_mission_end else "follower"))
    print("follower: " + ("open loop (the genomes' commands)" if args.open_loop
                          else "waypoint follower (the missions)"))
    print(_format(rows))
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(robustness_command(sys.argv[1:]))
