"""Every row a run writes, built in one place (SPEC §9).

The driver and the stage runner decide *when* a table is written; this module decides *what*
its rows hold:

- ``distances``, ``assignment`` and ``mtsp_generations``: the assignment's tables, written once
  before Ray starts (:func:`write_assignment_tables`; ``assignment`` rows carry each DR's or
  share's polygon);
- ``generations``, ``elites`` and ``operators``: one epoch of a GA stage from its islands'
  records (:func:`generation_rows`, :func:`elite_rows`, :func:`operator_rows`), and the single
  generation of a survey-only run (:func:`survey_ga_rows`) in the same layout
  (:func:`generation_row`), so that a survey run holds the tables a GA run holds;
- ``paths`` and ``summary``: each UAV's best path of a stage, re-flown on an evaluator with its
  trajectory (0.1 s samples) and coverage kept (:func:`write_plan`): ``paths`` one row per
  sample (``terrain_ft`` bilinear under the path, ``region_id`` the DR or FR id under the
  sample, null outside), ``summary`` one row per UAV plus the ``team`` row (team CI on the
  shared map, DRs visited by anyone, sums of time in FRs / outside the ROI, energy and length,
  the worst final errors and the lowest AGL, fitness under the base weights) and the seconds
  ledger (SPEC §15: the ``ledger_*_s`` columns, the team row their sums), and ``dr_ledger``
  per DR (and part) the team's information against its cap (:func:`stage_ledger`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from planning.objective.clearance import edge_clearance_ft, fr_clearance_ft
from planning.objective.evaluation import Evaluation
from planning.objective.ledger import LEDGER_COLUMNS, TeamLedger, seconds_ledger, turn_rate_limits
from planning.objective.rows import crash_counts
from planning.objective.team import combine_team
from planning.world.arrays import ScenarioArrays
from planning.world.terrain import Terrain
from results.schemas import COMPONENTS, PATH_COLUMNS, TEAM_ID, WEIGHTS

__all__ = [
    "assignment_rows",
    "elite_rows",
    "generation_row",
    "generation_rows",
    "operator_rows",
    "path_columns",
    "stage_ledger",
    "summary_rows",
    "survey_ga_rows",
    "write_assignment_tables",
    "write_plan",
]


# --------------------------------------------------------------------------- assignment


def assignment_rows(scenario, mtsp) -> list[dict]:
    """The ``assignment`` table: the mTSP's rows, with each DR's (or share's) polygon."""
    polygon = {r.id: np.asarray(r.polygon).tolist() for r in scenario.regions.desired}
    return [{**row, "dr_polygons": [polygon[k] for k in row["dr_order"]]}
            for row in mtsp.assignment_rows()]


def write_assignment_tables(writer, scenario, table, mtsp) -> None:
    """``distances``, ``assignment`` and ``mtsp_generations`` (part ``0``)."""
    writer.write("distances", table.rows(), part="0")
    writer.write("assignment", assignment_rows(scenario, mtsp), part="0")
    writer.write("mtsp_generations", mtsp.generation_rows(), part="0")


# --------------------------------------------------------------------------- GA stages


def generation_row(stage: str, uav_id: str, island: int, generation: int, *, best: float,
                   mean: float, std: float, worst: float, best_ref: float,
                   best_feasible: bool, evaluations: int, immigrants: int,
                   crashes: Mapping[str, int], wall_s: float, components: Sequence[float],
                   weights: Mapping[str, float]) -> dict:
    """One ``generations`` row: fitness statistics, the best's components, the weights.

    ``components`` are in :data:`results.schemas.COMPONENTS` order, ``weights`` by name.
    """
    return {"stage": stage, "uav_id": uav_id, "island": island, "generation": generation,
            "best_fitness": best, "mean_fitness": mean, "std_fitness": std,
            "worst_fitness": worst, "best_fitness_ref": best_ref, "best_feasible": best_feasible,
            "evaluations": evaluations, "immigrants": immigrants,
            "crashed_terrain": crashes["crashed_terrain"], "diverged": crashes["diverged"],
            "wall_s": wall_s,
            **{c: float(components[k]) for k, c in enumerate(COMPONENTS)},
            **{"w_" + w: float(weights[w]) for w in WEIGHTS}}


def generation_rows(stage: str, uav_id: str, records: list[dict]) -> list[dict]:
    """``generations`` rows of an epoch: one per :func:`planning.ga.engine.generation_record`."""
    return [generation_row(stage, uav_id, r["island"], r["generation"], best=r["best_fitness"],
                           mean=r["mean_fitness"], std=r["std_fitness"],
                           worst=r["worst_fitness"], best_ref=r["best_fitness_ref"],
                           best_feasible=r["best_feasible"], evaluations=r["evaluations"],
                           immigrants=r["immigrants"], crashes=r, wall_s=r["wall_s"],
                           components=r["components"], weights=r["weights"])
            for r in records]


def _elite_row(stage: str, uav_id: str, island: int, generation: int, rank: int,
               fitness: float, components: Sequence[float], genome) -> dict:
    return {"stage": stage, "uav_id": uav_id, "island": island, "generation": generation,
            "rank": rank, "fitness": fitness,
            **{c: float(components[k]) for k, c in enumerate(COMPONENTS)},
            "genome": np.asarray(genome, dtype=np.float32)}


def elite_rows(stage: str, uav_id: str, elites: list[dict]) -> list[dict]:
    """``elites`` rows of an epoch: one per :func:`planning.ga.engine.elite_rows` entry."""
    return [_elite_row(stage, uav_id, e["island"], e["generation"], e["rank"], e["fitness"],
                       e["components"], e["genome"]) for e in elites]


def operator_rows(stage: str, uav_id: str, records: list[dict]) -> list[dict]:
    """``operators`` rows of an epoch: applications and improvements per operator.

    One row per generation and operator (:attr:`planning.ga.engine.Brood.operator_stats`).
    """
    return [{"stage": stage, "uav_id": uav_id, "island": r["island"],
             "generation": r["generation"], "operator": name, "applications": int(n),
             "improved": int(better)}
            for r in records for name, (n, better) in sorted(r.get("operators", {}).items())]


def survey_ga_rows(stage: str, plans: Sequence, picks: Mapping[str, dict], weights0,
                   wall_s: float) -> tuple[list[dict], list[dict]]:
    """``generations`` and ``elites`` rows of a survey-only run: generation 0, one per UAV.

    The plan (a :class:`~planning.paths.survey.SurveyPlan`) is the one individual: best,
    mean and worst fitness are its fitness under the base weights (``picks``,
    :func:`orchestrator.survey_stage.survey_picks`); ``evaluations`` the candidates flown for
    it; ``wall_s`` the stage's time.
    """
    weights = {w: getattr(weights0, w) for w in WEIGHTS}
    gens, elites = [], []
    for plan in plans:
        pick = picks[plan.uav_id]
        f, row = pick["fitness_ref"], pick["components"]
        gens.append(generation_row(stage, plan.uav_id, 0, 0, best=f, mean=f, std=0.0, worst=f,
                                   best_ref=f, best_feasible=pick["feasible"],
                                   evaluations=len(plan.candidates), immigrants=0,
                                   crashes=crash_counts(row[None]), wall_s=float(wall_s),
                                   components=row, weights=weights))
        elites.append(_elite_row(stage, plan.uav_id, 0, 0, 0, f, row, plan.genome))
    return gens, elites


# --------------------------------------------------------------------------- plans


def write_plan(writer, stage: str, uav_tasks, flights, arrays, terrain, base_weights, bounds,
               fr_polygons, turn) -> list[dict]:
    """``paths``, ``summary`` and ``dr_ledger`` of a stage's re-flown best paths.

    ``turn`` is the run's calibrated turn model (the ledger's turn rates). Returns the
    ``summary`` rows.
    """
    for task, ev in zip(uav_tasks, flights, strict=True):
        writer.write("paths", path_columns(stage, task.uav_id, ev, arrays, terrain), part="0")
    ledger = stage_ledger(uav_tasks, flights, arrays, turn)
    rows = summary_rows(stage, uav_tasks, flights, arrays, base_weights, bounds, fr_polygons,
                        ledger=ledger)
    writer.write("summary", rows, part="0")
    writer.write("dr_ledger", ledger.drs.rows(stage), part="0")
    return rows


def stage_ledger(uav_tasks: Sequence, flights: Sequence[Evaluation], arrays: ScenarioArrays,
                 turn) -> TeamLedger:
    """The seconds ledger of a stage's flown paths (SPEC §15, :mod:`planning.objective.ledger`).

    Each UAV's maximum turn rate is the turn model's at every sample's airspeed.
    """
    rates = [turn_rate_limits(turn, ev.trajectory["airspeed_fps"]) for ev in flights]
    return seconds_ledger(arrays, uav_tasks, [ev.trajectory for ev in flights], rates)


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
                 bounds: tuple[Sequence[float], float], fr_polygons=(), *,
                 ledger: TeamLedger | None = None) -> list[dict]:
    """``summary`` rows of one stage: one per UAV, then ``team`` (module docstring).

    ``uav_tasks`` are the UAVs' :class:`~planning.objective.task.UavTask` (id, assigned DRs,
    mission time); ``bounds`` each UAV's information bound and the team's (SPEC §11);
    ``fr_polygons`` the FRs, for the exact clearances (:mod:`planning.objective.clearance`);
    ``ledger`` the stage's seconds ledger (:func:`stage_ledger`; without it the ledger
    columns are NaN).
    """
    rows = []
    nan_row = dict.fromkeys(LEDGER_COLUMNS, float("nan"))
    uav_ledgers = [u.row() for u in ledger.uavs] if ledger else [nan_row] * len(uav_tasks)
    uav_bounds, team_bound = bounds
    roi = (arrays.shape[1] * arrays.cell_ft, arrays.shape[0] * arrays.cell_ft)
    for task, ev, bound, seconds in zip(uav_tasks, evals, uav_bounds, uav_ledgers,
                                        strict=True):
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
            **seconds,
        })
    team = combine_team(arrays, evals, base_weights)
    assigned = sorted({k for task in uav_tasks for k in task.dr_order})
    rows.append({
        "stage": stage, "uav_id": TEAM_ID, "info": team.info,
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
        **(ledger.team_row() if ledger else nan_row),
    })
    return rows
