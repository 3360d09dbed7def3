"""``uavplan assign SCENARIO [--json]``: FR-aware distances and the mTSP assignment (§5.3).

Prints the assignment as a table (one row per UAV), or with ``--json`` one JSON object
``{"uavs": [{"uav_id", "dr_order", "path_length_ft", "turn_cost"}, ...], "cost": ...}``.
Exit status: 0 done, 2 bad input (scenario problems, a point the distances cannot use, or an
infeasible assignment; each reason printed, no traceback).
"""

from __future__ import annotations

import json
import sys

import numpy as np

__all__ = ["assign_command", "format_table", "plan_assignment"]

EXIT_OK, EXIT_BAD_INPUT = 0, 2


def plan_assignment(scenario, rng: np.random.Generator | None = None):
    """Distances and mTSP assignment of a loaded scenario (shared DRs split first).

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
        A validated scenario.
    rng : numpy.random.Generator, optional
        The mTSP's stream; default the run's (``orchestrator.streams.mtsp_stream``) from
        ``planner.seed``, so ``assign`` and ``run`` agree.

    Returns
    -------
    table : planning.assignment.distances.DistanceTable
    problem : planning.assignment.problem.MtspProblem
    result : planning.assignment.mtsp.MtspResult

    Raises
    ------
    planning.assignment.problem.InfeasibleAssignmentError
        If no assignment satisfies the constraints.
    """
    import copy

    from planning.assignment.assign import assign
    from planning.assignment.shares import split_large_drs

    scenario, _shares = split_large_drs(scenario)
    if rng is None:
        from orchestrator.streams import mtsp_stream

        def factory():
            return mtsp_stream(scenario.planner.seed)
    else:
        state = copy.deepcopy(rng.bit_generator.state)

        def factory():
            g = np.random.Generator(type(rng.bit_generator)())
            g.bit_generator.state = copy.deepcopy(state)
            return g
    a = assign(scenario, factory)
    return a.table, a.problem, a.result


def format_table(result, problem) -> str:
    """The assignment as a plain-text table, one row per UAV plus a total."""
    head = ("UAV", "DRs", "order", "length_ft", "limit_ft", "turn_deg", "turn_cost")
    rows = [
        (
            u.uav_id,
            str(len(u.dr_ids)),
            " ".join(u.dr_ids) or "-",
            f"{u.path_length_ft:,.0f}",
            "inf" if not np.isfinite(u.max_length_ft) else f"{u.max_length_ft:,.0f}",
            f"{np.degrees(u.turn_angle_rad):.0f}",
            f"{u.turn_cost:,.0f}",
        )
        for u in result.uavs
    ]
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
             for r in [head, *rows]]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.append(
        f"cost {result.cost:,.0f} (alpha = {problem.turn_weight:g}) after "
        f"{len(result.generations)} generations in {result.wall_s:.1f} s")
    return "\n".join(lines)


def assign_command(scenario_path: str, as_json: bool) -> int:
    """Run ``uavplan assign``; returns the exit status.

    Parameters
    ----------
    scenario_path : str
        Scenario YAML file.
    as_json : bool
        Print one JSON object instead of the table.
    """
    from planning.assignment.problem import InfeasibleAssignmentError
    from scenarios.loader import ScenarioError, load_scenario

    try:
        scenario = load_scenario(scenario_path)
    except ScenarioError as exc:
        print(f"{scenario_path}: {len(exc.problems)} problem(s)", file=sys.stderr)
        for problem in exc.problems:
            print(f"  {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        _, problem, result = plan_assignment(scenario)
    except InfeasibleAssignmentError as exc:
        print(f"{scenario_path}: infeasible assignment: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValueError as exc:  # e.g. a DR center inside an (inflated) FR
        print(f"{scenario_path}: distances: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if as_json:
        print(json.dumps(result.to_json()))
    else:
        print(format_table(result, problem))
    return EXIT_OK
