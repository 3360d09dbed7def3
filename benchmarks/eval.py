"""``uavplan bench eval``: time one full evaluation (simulation + objective) of an 1800 s path.

The path flies over paper-s1 through as many DRs as fit (greedy nearest-first from the start of
UAV1), sweeping each with three parallel legs, then heads for the final point: most of its time is
spent imaging, the costly case for the objective. Its heading commands come from a kinematic
pursuit of those waypoints (no planner involved), so the benchmark depends on nothing but
the scenario, the simulator and the objective.

Timing is on one core (the process is pinned to one CPU where the OS allows), after a
warm-up that compiles or loads every numba kernel. ``eval_ms`` is the median of full
evaluations through :class:`planning.objective.Evaluator` (the GA's hot path, buffer reused);
``sim_ms`` and ``objective_ms`` are medians of the two parts timed separately on the same
path; ``*_cpu_ms`` are the same medians in thread CPU time (less sensitive to other
processes on a shared machine; ``load_average_1min`` says how shared it was);
``evaluate_fn_ms`` is the convenience :func:`planning.objective.evaluator` (fresh arrays per
call).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import load_average

__all__ = ["bench_commands", "main", "run"]

_SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper-s1.yaml"


def _pin_one_core() -> int | None:
    try:
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpus[-1]})
        return cpus[-1]
    except (AttributeError, OSError):  # not Linux
        return None


def _route(arrays, task, budget_ft: float) -> tuple[list[tuple[float, float]], list[int]]:
    """Waypoints: nearest-first DRs, each swept by three legs across its bounding box.

    As many DRs as fit in ``budget_ft`` of flight, including the way to the final point.
    """
    pos = np.array(task.start[:2])
    final = np.array(task.final[:2])
    left = list(range(arrays.n_dr))
    pts: list[tuple[float, float]] = []
    order: list[int] = []
    length = 0.0
    while left:
        k = min(left, key=lambda i: float(np.hypot(*(arrays.dr_centers[i] - pos))))
        left.remove(k)
        e0, e1, n0, n1 = arrays.dr_boxes[k]
        legs = []
        for leg, frac in enumerate((0.2, 0.5, 0.8)):
            north = n0 + frac * (n1 - n0)
            a, b = (e0 - 300.0, e1 + 300.0) if leg % 2 == 0 else (e1 + 300.0, e0 - 300.0)
            legs += [(a, north), (b, north)]
        path = np.array([pos, *legs])
        extra = float(np.hypot(*np.diff(path, axis=0).T).sum())
        if length + extra + float(np.hypot(*(path[-1] - final))) > budget_ft and order:
            break
        length += extra
        pts += legs
        order.append(k)
        pos = path[-1]
    pts.append(tuple(final))
    return pts, order


def bench_commands(arrays, task, *, airspeed_fps: float = 75.0, alt_ft: float = 2000.0):
    """Heading/airspeed/altitude commands of the benchmark path (kinematic pursuit).

    Returns
    -------
    heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft : numpy.ndarray
        ``(N,)`` and ``(ceil(N/5),)`` for ``N = mission_time_s``.
    dr_order : list of int
        The DRs the route sweeps.
    """
    n = task.n_heading_commands
    pts, order = _route(arrays, task, 0.85 * airspeed_fps * n)
    e, nn = task.start[0], task.start[1]
    psi = task.start_heading_rad
    max_turn = math.radians(6.0)  # per second (about 14 deg of bank at 75 ft/s)
    w = 0
    heading = np.empty(n)
    for s in range(n):
        te, tn = pts[w]
        while w < len(pts) - 1 and math.hypot(te - e, tn - nn) < 800.0:
            w += 1
            te, tn = pts[w]
        want = math.atan2(te - e, tn - nn)
        d = (want - psi + math.pi) % (2 * math.pi) - math.pi
        psi += max(-max_turn, min(max_turn, d))
        heading[s] = psi % (2 * math.pi)
        e += airspeed_fps * math.sin(psi)
        nn += airspeed_fps * math.cos(psi)
    n5 = math.ceil(n / 5)
    return heading, np.full(n5, airspeed_fps), np.full(n5, alt_ft), order


def _median_ms(fn, repeats: int, clock=time.perf_counter) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append((clock() - t0) * 1e3)
    return statistics.median(times), times


def run(scenario_path: str | Path = _SCENARIO, *, repeats: int = 30, pin: bool = True) -> dict:
    """Run the benchmark and return its figures as one JSON-able dict.

    Parameters
    ----------
    scenario_path : str or Path
        Scenario (default paper-s1).
    repeats : int
        Timed repetitions per figure (medians are reported).
    pin : bool
        Pin the process to one CPU first.

    Returns
    -------
    dict
        ``eval_ms`` (median full evaluation), ``sim_ms``, ``objective_ms``,
        ``evaluations_per_second``, ``objective_fraction`` and context figures.
    """
    cpu = _pin_one_core() if pin else None
    from planning.objective import (
        Evaluator,
        evaluate,
        objective_from_trajectory,
        task_from_scenario,
    )
    from planning.objective.weights import Weights
    from planning.world.arrays import build_scenario_arrays
    from scenarios.loader import load_scenario

    t0 = time.perf_counter()
    scenario = load_scenario(scenario_path)
    arrays = build_scenario_arrays(scenario)
    setup_s = time.perf_counter() - t0
    probe = task_from_scenario(scenario, 0, [], arrays=arrays)
    heading, airspeed, alt, order = bench_commands(arrays, probe)
    task = task_from_scenario(scenario, 0, order, arrays=arrays)
    weights = Weights.from_settings(scenario.planner.weights, arrays)
    commands = (heading, airspeed, alt)
    evaluator = Evaluator(arrays)

    t0 = time.perf_counter()
    ev = evaluator.evaluate(task, commands, weights, keep_trajectory=True)  # warm-up
    warmup_s = time.perf_counter() - t0
    for _ in range(3):
        evaluator.evaluate(task, commands, weights)
    traj = ev.trajectory

    eval_ms, eval_all = _median_ms(lambda: evaluator.evaluate(task, commands, weights), repeats)
    sim_ms, _ = _median_ms(lambda: evaluator.fly(task, commands, copy=False), repeats)
    obj_ms, _ = _median_ms(lambda: objective_from_trajectory(arrays, task, weights, traj), repeats)
    # CPU time of this thread: robust against other processes time-slicing the core.
    eval_cpu_ms, _ = _median_ms(lambda: evaluator.evaluate(task, commands, weights), repeats,
                                time.thread_time)
    obj_cpu_ms, _ = _median_ms(lambda: objective_from_trajectory(arrays, task, weights, traj),
                               repeats, time.thread_time)
    fn_ms, _ = _median_ms(lambda: evaluate(arrays, task, commands, weights,
                                           model=evaluator.model), max(5, repeats // 3))
    inside = ev.sample_dr >= 0
    return {
        "benchmark": "eval",
        "scenario": scenario.name,
        "mission_time_s": task.mission_time_s,
        "samples": len(traj),
        "eval_ms": round(eval_ms, 3),
        "eval_p90_ms": round(float(np.percentile(eval_all, 90)), 3),
        "sim_ms": round(sim_ms, 3),
        "objective_ms": round(obj_ms, 3),
        "objective_fraction": round(obj_ms / eval_ms, 3),
        "evaluations_per_second": round(1e3 / eval_ms, 1),
        "eval_cpu_ms": round(eval_cpu_ms, 3),
        "objective_cpu_ms": round(obj_cpu_ms, 3),
        "evaluate_fn_ms": round(fn_ms, 3),
        "load_average_1min": load_average(),
        "targets": {"eval_ms": 25.0, "objective_fraction": 0.30},
        "fitness": ev.fitness,
        "components": ev.components.as_dict(),
        "dr_order": list(task.dr_order),
        "dr_visited": int(ev.dr_visited.sum()),
        "time_over_dr_fraction": round(float(inside.mean()), 3),
        "footprints": ev.n_footprints,
        "dr_cells": arrays.n_dr_cells,
        "crashed": ev.crashed,
        "repeats": repeats,
        "cpu": cpu,
        "setup_s": round(setup_s, 3),
        "warmup_s": round(warmup_s, 3),
    }


def main(argv=None) -> int:
    """Print :func:`run`'s figures as one JSON object on stdout."""
    parser = argparse.ArgumentParser(prog="uavplan bench eval", description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default=str(_SCENARIO))
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--no-pin", action="store_true", help="do not pin to one CPU")
    args = parser.parse_args(argv)
    result = run(args.scenario, repeats=args.repeats, pin=not args.no_pin)
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
