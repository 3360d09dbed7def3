"""``uavplan fly RUN_DIR``: the mission as flown, re-planned online when regions pop up (SPEC §14).

Each gust draw flies every UAV's waypoint mission of the run's final plan (the robustness
study's missions and follower, :func:`orchestrator.missions.mission_task`) on the 6-DOF in
the scenario's mean wind and Dryden gusts (streams spawned from the run seed, or ``--seed``);
at each event time of the events (``--events FILE``, else the scenario's own ``events:`` key)
the UAVs are re-planned from their executed states (:mod:`planning.objective.replan`) and fly
on; the tolerances after every event are scored against the regions as they are then
(:mod:`planning.objective.after_event`).

Tables (new parts in the run directory; the same study again replaces its own parts):
``executed`` (the flown tracks of the first ``--tracks`` draws, like ``paths``, with ``draw`` and
``plan_id``) and ``replans`` (one row per draw, event time and UAV). A study is named by its gust
level, draws, latency, seed and the events' digest (the ``study`` column, the part names).
Its validated events document is kept beside them as ``fly/<study>.events.yaml``
(:func:`results.runinfo.fly_events_path`): the report draws the pop-ups from the run alone.

The draws run in a local process pool (``--cpus`` workers, loopback only: no network at all);
one draw, or ``--cpus 1``, runs in this process. Exit status: 0 done, 2 bad input (not a
finished run, a bad events file: every problem named, nothing written), 1 failure.

After each route-engine re-plan the final GA runs warm-started from the route, in process,
within ``--replan-s`` wall seconds per event time, route engine included (default 10, SPEC §14;
0: no GA, the route engine's re-plan alone), and its result is kept only where the route it
gives keeps every tolerance the route kept and gathers more information
(:mod:`planning.objective.replan_ga`). With the default latency the first try's latency is the
budget rounded up to the 5 s command period. ``--replan-generations N`` caps the GA at N
generations and no longer stops it on the wall budget: with a fixed ``--latency-s`` the study
is then the same on every machine (with the wall budget alone it depends on the machine's
speed). The study's figures, with the comparison against a plan made knowing every event from
the start, are ``uavplan bench fly``'s (:mod:`benchmarks.fly`).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time

import numpy as np

from orchestrator.options import command_args
from orchestrator.run import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, problems_to_stderr

__all__ = ["add_fly_arguments", "build_fly_task", "fly_command", "run_draws", "write_events"]

#: Draws whose flown tracks go to the ``executed`` table by default.
DEFAULT_TRACKS = 10
#: The GA's wall budget per event time, s (SPEC §14).
DEFAULT_REPLAN_S = 10.0


def add_fly_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``fly`` arguments to ``parser``."""
    parser.add_argument("run_dir", help="run directory of a finished run")
    parser.add_argument("--events", metavar="FILE",
                        help="events file (default: the scenario's own events: key)")
    parser.add_argument("--gusts", choices=("none", "light", "moderate"),
                        help="Dryden level (default: the scenario's wind.gusts)")
    parser.add_argument("--draws", type=int, default=1, metavar="N",
                        help="gust draws to fly (default 1)")
    parser.add_argument("--latency-s", type=float, metavar="L",
                        help="fixed re-plan latency, s (default: the re-plan's own wall time "
                             "rounded up to the next 5 s command period)")
    parser.add_argument("--replan-s", type=float, default=DEFAULT_REPLAN_S, metavar="S",
                        help=f"wall budget of the GA after each re-plan, s per event time "
                             f"(default {DEFAULT_REPLAN_S:g}; 0: no GA)")
    parser.add_argument("--replan-generations", type=int, metavar="N",
                        help="cap the GA at N generations and not on the wall budget "
                             "(reproducible; default: the run's final-stage cap)")
    parser.add_argument("--seed", type=int, metavar="S",
                        help="seed of the gust streams (default: the run's seed)")
    parser.add_argument("--tracks", type=int, default=DEFAULT_TRACKS, metavar="K",
                        help=f"draws whose tracks go to the executed table (default "
                             f"{DEFAULT_TRACKS})")
    parser.add_argument("--cpus", type=int, metavar="N",
                        help="worker processes (default: all CPUs, at most one per draw)")
    parser.add_argument("--to-mission-end", action="store_true",
                        help="fly every mission on to its mission time, circling the final "
                             "point after an early arrival (default: a mission ends at the "
                             "first pass of its final point within the tolerances)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


class FlyError(ValueError):
    """The arguments or the events do not allow the study (the problems say why)."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


def _event_lines(schedule) -> list[tuple[float, str, tuple]]:
    """Per event time: ``(at_s, what happens, ids popping up)``."""
    out = []
    for t in schedule.times_s:
        evs = [e for e in schedule if e.at_s == t]
        what = "; ".join(f"add {e.region_kind} {e.id}" if e.kind == "add" else f"remove {e.id}"
                         for e in evs)
        out.append((t, what, tuple(e.id for e in evs if e.kind == "add")))
    return out


def build_fly_task(plan, schedule, gusts: str, seed: int, latency_s=None, replan_s=0.0,
                   replan_generations=None, to_mission_end: bool = False):
    """The :class:`~planning.objective.replan.FlyTask` of a run's plan and events.

    Each mission ends at the first pass of its final point within the tolerances
    (:func:`planning.objective.executed.ended_at_final`) unless ``to_mission_end``.
    """
    from orchestrator.missions import mission_task, replan_ga, study_world
    from planning.objective.replan import FlyTask
    from planning.paths.online import world_at
    from scenarios.events import EventSchedule

    sc = plan.scenario
    w = study_world(plan, gusts, seed)
    mission = mission_task(plan, w.wind, w.entropy, w.key, w.forbidden,
                           end_at_final=not to_mission_end)
    turn = mission.turn_model
    lines = _event_lines(schedule)
    worlds = [world_at(sc, EventSchedule(), 0.0, turn)]
    worlds += [world_at(sc, schedule, t, turn, popups=ids) for t, _what, ids in lines]
    return FlyTask(mission, tuple(worlds), tuple(w for _t, w, _i in lines), latency_s,
                   ga=replan_ga(replan_s, replan_generations, seed))


# --------------------------------------------------------------------------- the draws

_WORKER: dict = {}


def _init_worker(task, arrays, tracks: int) -> None:
    from planning.paths.tasks import build_resources

    _WORKER.update(task=task, resources=build_resources(arrays), tracks=tracks)


def _fly_one(draw: int):
    out = _WORKER["task"].fly_draw(_WORKER["resources"], draw)
    if draw >= _WORKER["tracks"]:
        out.flights = None
        out.plan_ids = None
    return out


def run_draws(task, arrays, draws: int, *, cpus: int = 1, tracks: int = DEFAULT_TRACKS,
              progress=None) -> list:
    """The :class:`~planning.objective.replan.DrawOutcome` of draws ``0 .. draws - 1``, in order.

    ``cpus > 1`` flies them in a local process pool (spawned workers; each loads the kernels
    from the cache), else in this process.
    """
    n = max(1, min(int(cpus), int(draws)))
    if n == 1:
        _init_worker(task, arrays, tracks)
        outs = []
        for d in range(draws):
            outs.append(_fly_one(d))
            if progress:
                _log_draw(progress, task, outs[-1])
        return outs
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"), initializer=_init_worker,
                             initargs=(task, arrays, tracks)) as pool:
        outs = []
        for out in pool.map(_fly_one, range(draws)):
            outs.append(out)
            if progress:
                _log_draw(progress, task, out)
    return outs


def _log_draw(progress, task, out) -> None:
    by_event: dict[int, list] = {}
    for r in out.replans:
        by_event.setdefault(r["event"], []).append(r)
    for k, rows in sorted(by_event.items()):
        r0 = rows[0]
        kept = sum(r["ok"] for r in rows)
        esc = sum(r["escape_s"] for r in rows)
        ga = [r for r in rows if np.isfinite(r["ga_info_before"])]
        ga_note = (f", GA {sum(r['ga_generations'] for r in ga)} generation(s) kept "
                   f"{sum(r['ga_kept'] for r in ga)}/{len(ga)}" if ga else "")
        progress.log(f"fly: draw {out.draw} event {k} at {r0['at_s']:g} s ({r0['events']}): "
                     f"re-plan {r0['wall_s']:.1f} s{ga_note}, latency {r0['latency_s']:g} s, "
                     f"switch at {r0['t0_s']:g} s; {kept}/{len(rows)} UAVs keep every "
                     f"tolerance after it{f', {esc:.1f} s escaping' if esc else ''}")
    progress.log(f"fly: draw {out.draw} done: team info {out.team_info:.0f}, "
                 f"{'every tolerance kept' if out.ok else 'a tolerance missed'}")


# --------------------------------------------------------------------------- tables


def study_name(gusts: str, draws: int, latency_s, seed: int, schedule, replan_s=0.0,
               replan_generations=None, to_mission_end: bool = False) -> str:
    """The study's name: its settings and the events' digest (the GA's where it is on).

    ``-T`` marks a study flown on to the mission time (``--to-mission-end``).
    """
    doc = json.dumps(schedule.to_dict(), sort_keys=True)
    ga = f":{replan_s!r}:{replan_generations!r}" if replan_s > 0 else ""
    end = ":to-end" if to_mission_end else ""
    digest = hashlib.sha256(f"{gusts}:{draws}:{latency_s!r}:{seed}:{doc}{ga}{end}".encode())
    lat = "auto" if latency_s is None else f"{latency_s:g}"
    gen = "" if replan_generations is None else f"g{replan_generations}"
    tag = f"-G{replan_s:g}{gen}" if replan_s > 0 else ""
    tag += "-T" if to_mission_end else ""
    return f"{gusts}-{draws}-L{lat}{tag}-s{seed}-{digest.hexdigest()[:10]}"


def write_events(run_dir, study: str, schedule) -> None:
    """Keep the study's validated events (:meth:`EventSchedule.to_dict`, an events file)."""
    import yaml

    from results.runinfo import fly_events_path
    from results.writer import atomic_write_bytes

    text = f"# uavplan fly: the events of study {study}\n" + yaml.safe_dump(
        {"version": 1, **schedule.to_dict()}, sort_keys=False)
    atomic_write_bytes(fly_events_path(run_dir, study), text.encode("utf-8"))


def executed_columns(study: str, out, task, terrain) -> list[dict]:
    """``executed`` columns of one draw, per UAV."""
    from planning.objective.kernel import sample_regions
    from results.schemas import PATH_COLUMNS

    world = task.worlds[0]
    for w in task.worlds[1:]:
        if w.t_s < max(t.mission_time_s for t in task.mission.uav_tasks):
            world = w
    arrays = world.arrays
    height, width = arrays.shape[0] * arrays.cell_ft, arrays.shape[1] * arrays.cell_ft
    region_ids = np.array([*arrays.dr_ids, *arrays.fr_ids, None], dtype=object)
    cols_out = []
    for j, (t, f) in enumerate(zip(task.mission.uav_tasks, out.flights, strict=True)):
        traj = f.trajectory
        n = len(traj)
        cols = {"study": [study] * n, "draw": np.full(n, out.draw, dtype=np.int32),
                "plan_id": out.plan_ids[j], "uav_id": [t.uav_id] * n}
        for c in PATH_COLUMNS:
            if c == "terrain_ft":
                cols[c] = np.asarray(terrain.height_at(np.clip(traj["east_ft"], 0, width),
                                                       np.clip(traj["north_ft"], 0, height)))
            else:
                cols[c] = np.asarray(traj[c], dtype=np.float64)
        dr, fr = sample_regions(arrays, traj["east_ft"], traj["north_ft"])
        idx = np.where(dr >= 0, dr, np.where(fr >= 0, arrays.n_dr + fr, len(region_ids) - 1))
        cols["region_id"] = region_ids[idx].tolist()
        cols_out.append(cols)
    return cols_out


def replan_rows(study: str, gusts: str, draws: int, seed: int, outs) -> list[dict]:
    """``replans`` rows of every draw."""
    return [{"study": study, "gusts": gusts, "draws": draws, "seed": seed, "draw": o.draw, **r}
            for o in outs for r in o.replans]


def summary_lines(outs, task) -> list[str]:
    """The study's figures: re-plan wall time, tolerances kept, team information."""
    rows = [{**r, "draw": o.draw} for o in outs for r in o.replans]
    lines = [f"fly: {len(outs)} draws, {len(task.events)} event time(s)"]
    for k, what in enumerate(task.events, start=1):
        ev = [r for r in rows if r["event"] == k]
        if not ev:
            lines.append(f"  event {k} ({what}): after the mission's end, not re-planned")
            continue
        walls = np.array(sorted({(r["draw"], r["wall_s"]) for r in ev}))[:, 1]
        by_draw: dict[int, bool] = {}
        for r in ev:
            by_draw[r["draw"]] = by_draw.get(r["draw"], True) and r["ok"]
        lines.append(f"  event {k} at {ev[0]['at_s']:g} s ({what}): re-plan wall p50 "
                     f"{np.percentile(walls, 50):.1f} s, p95 {np.percentile(walls, 95):.1f} s; "
                     f"draws keeping every tolerance after it {np.mean(list(by_draw.values())):.0%}"
                     f"; escape {max(r['escape_s'] for r in ev):.1f} s at most")
    info = np.array([o.team_info for o in outs])
    kept = (f"every tolerance after every event: {np.mean([o.ok for o in outs]):.0%} of draws"
            if task.events else "no events: the missions flown as planned")
    lines.append(f"  {kept}; team info median {np.median(info):.0f} (p05 "
                 f"{np.percentile(info, 5):.0f})")
    ga = [r for r in rows if np.isfinite(r["ga_info_before"])]
    if ga:
        lines.append(f"  GA after the re-plans: {len(ga)} run(s), kept "
                     f"{sum(r['ga_kept'] for r in ga)}, generations p50 "
                     f"{np.percentile([r['ga_generations'] for r in ga], 50):g}")
    return lines


# --------------------------------------------------------------------------- the command


def _inputs(args):
    """``(plan, schedule, gusts, seed)`` or :class:`FlyError`."""
    from orchestrator.run_plan import RobustnessError, load_plan
    from planning.world.scenario import ScenarioError
    from scenarios.events import load_events, scenario_events

    problems = []
    if args.draws < 1:
        problems.append(f"--draws: must be >= 1, got {args.draws}")
    if args.latency_s is not None and not (np.isfinite(args.latency_s)
                                           and args.latency_s >= 0):
        problems.append(f"--latency-s: must be a finite number >= 0, got {args.latency_s:g}")
    if not (np.isfinite(args.replan_s) and args.replan_s >= 0):
        problems.append(f"--replan-s: must be a finite number >= 0, got {args.replan_s:g}")
    if args.replan_generations is not None and args.replan_generations < 0:
        problems.append(f"--replan-generations: must be >= 0, got {args.replan_generations}")
    if args.cpus is not None and args.cpus < 1:
        problems.append(f"--cpus: must be >= 1, got {args.cpus}")
    if args.tracks < 0:
        problems.append(f"--tracks: must be >= 0, got {args.tracks}")
    if problems:
        raise FlyError(problems)
    try:
        plan = load_plan(args.run_dir)
    except RobustnessError as exc:
        raise FlyError([str(exc)]) from None
    sc = plan.scenario
    try:
        schedule = (load_events(args.events, sc) if args.events is not None
                    else scenario_events(sc))
    except ScenarioError as exc:
        if args.events is not None:  # the file names itself in the heading line
            raise FlyError(list(exc.problems)) from None
        raise FlyError([f"the scenario's events: key: {p}" for p in exc.problems]) from None
    gusts = args.gusts or sc.wind.gusts
    seed = int(sc.planner.seed if args.seed is None else args.seed)
    return plan, schedule, gusts, seed


def fly_command(args) -> int:
    """Run ``uavplan fly`` with parsed arguments (or an argv list); the exit code."""
    from orchestrator.progress import Progress
    from results.writer import ResultsWriter

    args = command_args(args, "uavplan fly", add_fly_arguments)
    try:
        plan, schedule, gusts, seed = _inputs(args)
    except FlyError as exc:
        problems_to_stderr(args.events or args.run_dir, exc.problems)
        return EXIT_BAD_INPUT
    progress = Progress(quiet=args.quiet)
    try:
        from planning.paths.tasks import build_resources
        from planning.warmup import start_warm_up

        t0 = time.perf_counter()
        ready = start_warm_up(wind=True, workers=args.cpus, skip_warmed=True).result()["total_s"]
        progress.log(f"fly: kernels ready in {ready:.1f} s")
        task = build_fly_task(plan, schedule, gusts, seed, args.latency_s, args.replan_s,
                              args.replan_generations, args.to_mission_end)
        progress.log(f"fly: missions and {len(task.worlds) - 1} event world(s) ready in "
                     f"{time.perf_counter() - t0:.1f} s")
        for line in schedule.summary_lines(plan.scenario):
            progress.log(f"fly: {line}")
        cpus = args.cpus or os.cpu_count() or 1
        outs = run_draws(task, plan.arrays, args.draws, cpus=cpus, tracks=args.tracks,
                         progress=progress)
        study = study_name(gusts, args.draws, args.latency_s, seed, schedule, args.replan_s,
                           args.replan_generations, args.to_mission_end)
        write_events(plan.run_dir, study, schedule)  # before the tables that name it
        writer = ResultsWriter(plan.run_dir)
        terrain = build_resources(plan.arrays).terrain
        for o in outs:
            if o.flights is None:
                continue
            for cols in executed_columns(study, o, task, terrain):
                writer.write("executed", cols, part=f"{study}-d{o.draw:05d}")
        writer.write("replans", replan_rows(study, gusts, args.draws, seed, outs), part=study)
    except KeyboardInterrupt:
        raise
    except Exception:  # reported: exit 1
        import traceback

        traceback.print_exc()
        return EXIT_FAILURE
    print(f"study {study}")
    print("\n".join(summary_lines(outs, task)))
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(fly_command(sys.argv[1:]))
