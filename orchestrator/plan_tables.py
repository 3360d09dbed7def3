"""The ``paths`` and ``summary`` tables of a stage's best paths (SPEC §9).

Each UAV's best path of a stage is re-flown on an evaluator with its trajectory (0.1 s
samples) and coverage kept; these functions turn those evaluations into table rows:
``paths`` one row per sample (``terrain_ft`` bilinear under the path, ``region_id`` the DR or
FR id under the sample, null outside), ``summary`` one row per UAV plus the ``team`` row (team
CI on the shared map, DRs visited by anyone, sums of time in FRs / outside the ROI, energy and
length, the worst final errors and the lowest AGL, fitness under the base weights).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planning.objective.clearance import edge_clearance_ft, fr_clearance_ft
from planning.objective.evaluation import Evaluation
from planning.objective.team import combine_team
from planning.world.arrays import ScenarioArrays
from planning.world.terrain import Terrain
from results.schemas import PATH_COLUMNS

__all__ = ["path_columns", "summary_rows"]


def path_columns(stage: str, uav_id: str, ev: Evaluation, arrays: ScenarioArrays,
                 terrain: Terrain) -> dict[str, list | np.ndarray]:
    """``paths`` columns of one re-flown path (an evaluation with its trajectory)."""
    traj = ev.trajectory
    n = len(traj)
    height, width = arrays.shape[0] * arrays.cell_ft, arrays.shape[1] * arrays.cell_ft
    cols: dict[str, list | np.ndarray] = {"stage": [stage] * n, "uav_id": [uav_id] * n}
    for c in PATH_COLUMNS:
        if c == "terrain_ft":
            cols[c] = np.asarray(terrain.height_at(np.clip(traj["east_ft"], 0, width),
                                                   np.clip(traj["north_ft"], 0, height)),
                                 dtype=np.float64)
        else:
            cols[c] = np.asarray(traj[c], dtype=np.float64)
    region_ids = np.array([*arrays.dr_ids, *arrays.fr_ids, None], dtype=object)
    n_dr = arrays.n_dr
    idx = np.where(ev.sample_dr >= 0, ev.sample_dr,
                   np.where(ev.sample_fr >= 0, n_dr + ev.sample_fr, len(region_ids) - 1))
    cols["region_id"] = region_ids[idx].tolist()
    return cols


def summary_rows(stage: str, uav_tasks: Sequence, evals: Sequence[Evaluation],
                 arrays: ScenarioArrays, base_weights,
                 bounds: tuple[Sequence[float], float], fr_polygons=()) -> list[dict]:
    """``summary`` rows of one stage: one per UAV, then ``team`` (module docstring).

    ``uav_tasks`` are the UAVs' :class:`~planning.objective.task.UavTask` (id, assigned DRs,
    mission time); ``bounds`` each UAV's information bound and the team's (SPEC §11);
    ``fr_polygons`` the FRs, for the exact clearances (:mod:`planning.objective.clearance`).
    """
    rows = []
    uav_bounds, team_bound = bounds
    roi = (arrays.shape[1] * arrays.cell_ft, arrays.shape[0] * arrays.cell_ft)
    for task, ev, bound in zip(uav_tasks, evals, uav_bounds, strict=True):
        order = task.dr_order
        e, n = ev.trajectory["east_ft"], ev.trajectory["north_ft"]
        rows.append({
            "stage": stage, "uav_id": task.uav_id, "info": ev.components.info,
            "dr_visited": int(sum(bool(ev.dr_visited[k]) for k in order)),
            "dr_assigned": len(order), "forbidden_s": ev.forbidden_s,
            "outside_roi_s": ev.outside_roi_s, "final_error_ft": ev.final_horizontal_ft,
            "final_alt_error_ft": ev.final_alt_error_ft, "min_agl_ft": ev.min_agl_ft,
            "energy_ft_lbf": ev.components.energy_ft_lbf, "path_length_ft": ev.path_length_ft,
            "mission_time_s": float(task.mission_time_s),
            "fitness_ref": base_weights.fitness(ev.components), "info_bound": float(bound),
            "over_dr_s": ev.over_dr_s, "over_new_dr_s": ev.over_new_dr_s,
            "fr_clearance_ft": fr_clearance_ft(e, n, fr_polygons),
            "edge_clearance_ft": edge_clearance_ft(e, n, roi, task.start, task.final,
                                                   arrays.edge_margin_ft),
        })
    team = combine_team(arrays, evals, base_weights)
    assigned = sorted({k for task in uav_tasks for k in task.dr_order})
    rows.append({
        "stage": stage, "uav_id": "team", "info": team.info,
        "dr_visited": int(sum(bool(team.dr_visited[k]) for k in assigned)),
        "dr_assigned": sum(r["dr_assigned"] for r in rows),
        "forbidden_s": sum(r["forbidden_s"] for r in rows),
        "outside_roi_s": sum(r["outside_roi_s"] for r in rows),
        "final_error_ft": max(r["final_error_ft"] for r in rows),
        "final_alt_error_ft": max(r["final_alt_error_ft"] for r in rows),
        "min_agl_ft": min(r["min_agl_ft"] for r in rows),
        "energy_ft_lbf": sum(r["energy_ft_lbf"] for r in rows),
        "path_length_ft": sum(r["path_length_ft"] for r in rows),
        "mission_time_s": max(r["mission_time_s"] for r in rows),
        "fitness_ref": team.fitness, "info_bound": float(team_bound),
        "over_dr_s": sum(r["over_dr_s"] for r in rows),
        "over_new_dr_s": sum(r["over_new_dr_s"] for r in rows),
        "fr_clearance_ft": min(r["fr_clearance_ft"] for r in rows),
        "edge_clearance_ft": min(r["edge_clearance_ft"] for r in rows),
    })
    return rows
