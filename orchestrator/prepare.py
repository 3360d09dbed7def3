"""Before Ray: load, validate, configure, distances and the mTSP (SPEC §1 steps 1-2, §6).

Nothing here starts Ray or writes a file: a bad scenario or an infeasible assignment stops a
run before it has a run directory. Meanwhile child processes (one per core) compile the
kernel groups the run needs into numba's cache (:mod:`planning.warmup`).
"""

from __future__ import annotations

import time

from orchestrator.options import Prepared, RunOptions
from orchestrator.streams import mtsp_stream

__all__ = ["configure", "prepare", "wait_for_kernels"]


def prepare(options: RunOptions, progress=None, *, warm: bool = False) -> Prepared:
    """Load, validate, configure, compute distances and solve the mTSP (no Ray, no files).

    With ``warm``, once the scenario is valid child processes start compiling the kernel
    groups the run needs (the wind group only in wind) into numba's cache, side by side, one
    per core (at most ``--cpus``; :func:`planning.warmup.start_warm_up`), in parallel with the
    distances and the mTSP; :func:`orchestrator.driver.execute` waits for it before
    the evaluators start.

    Raises
    ------
    scenarios.loader.ScenarioError
        If the scenario is invalid.
    ValueError
        If the budget or seed is invalid.
    planning.assignment.problem.InfeasibleAssignmentError
        If no assignment satisfies the constraints.
    """
    from planning.assignment.assign import assign
    from scenarios.loader import load_scenario

    t0 = time.perf_counter()
    scenario, shares = configure(load_scenario(options.scenario), options)
    future = None
    if warm:
        from planning.warmup import start_warm_up

        future = start_warm_up(wind=scenario.wind.speed_fps > 0.0, workers=options.cpus,
                               skip_warmed=True)
    t1 = time.perf_counter()
    a = assign(scenario, lambda: mtsp_stream(scenario.planner.seed))
    table, result = a.table, a.result
    if progress:
        progress.log(f"distances: {len(table.ids)} points ({table.method}) in "
                     f"{a.distances_s:.1f} s")
        progress.log(f"mtsp: cost {result.cost:.0f} after {len(result.generations)} generations "
                     f"in {a.mtsp_s:.1f} s ({a.workload} workload): " + "; ".join(
                         f"{u.uav_id} {'-'.join(u.dr_ids)}" for u in result.uavs))
    return Prepared(options, scenario, table, result,
                    {"load_s": t1 - t0, "distances_s": a.distances_s, "mtsp_s": a.mtsp_s},
                    future, a.workload, shares)


def configure(scenario, options: RunOptions):
    """The scenario as the run plans it: ``--budget`` and ``--seed`` applied, shared DRs split.

    Returns ``(scenario, shares)``, ``shares`` mapping each split DR's id to its parts' ids
    (:func:`planning.assignment.shares.split_large_drs`). Deterministic: a resume configures
    the file again and gets the same scenario.
    """
    from orchestrator.budget import apply_budget
    from planning.assignment.shares import split_large_drs

    return split_large_drs(apply_budget(scenario, options.budget, options.seed))


def wait_for_kernels(prep: Prepared, progress) -> dict:
    """Wait for the kernel warm-up :func:`prepare` started (or warm them here); its timings."""
    t0 = time.perf_counter()
    if prep.warm_up is not None:
        timings = prep.warm_up.result()
    else:
        from planning.warmup import warm_kernels

        timings = warm_kernels(wind=prep.scenario.wind.speed_fps > 0.0)
    waited = time.perf_counter() - t0
    if progress and timings.get("warmed") and not timings["compile_cpu_s"]:  # all skipped
        progress.log(f"kernels: in the cache already (waited {waited:.1f} s)")
    elif progress:
        progress.log(f"kernels: compiled or loaded in {timings['total_s']:.1f} s "
                     f"(waited {waited:.1f} s)")
    return {**timings, "waited_s": waited}
