"""Arrow schemas of the result tables (SPEC §9).

Each table is described by a :class:`TableSpec`: its full Arrow schema (the columns an analyst
sees after :func:`results.load`), the columns it is hive-partitioned by (they live in the
directory names ``stage=seed/uav_id=UAV1/`` and not inside the part files) and its key, the
columns that identify one row.

Fitness components are reported everywhere fitness is (SPEC §5): :data:`COMPONENTS`. The
objective weights in force are reported beside them with a ``w_`` prefix: :data:`WEIGHTS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa

__all__ = [
    "COMPONENTS",
    "LATER_TABLES",
    "LEDGER_COLUMNS",
    "PATH_COLUMNS",
    "TABLES",
    "TEAM_ID",
    "WEIGHTS",
    "TableSpec",
    "file_schema",
    "table_spec",
]

#: ``uav_id`` of the rows about the whole team (``summary``; ``generations`` of a team-aware
#: stage, SPEC §15).
TEAM_ID = "team"

#: Fitness components of one path, in the order of the fitness formula (SPEC §5).
COMPONENTS: tuple[str, ...] = (
    "info",
    "forces",
    "forbidden",
    "final_dist_ft",
    "energy_ft_lbf",
    "clearance",
)

#: Objective weights (``planner.weights`` of the scenario), reported as ``w_<name>``.
WEIGHTS: tuple[str, ...] = ("info", "force", "forbidden", "final_point", "energy")

#: The seconds ledger's ``summary`` columns (SPEC §15), as
#: :data:`planning.objective.ledger.LEDGER_COLUMNS` (kept equal by a test; no import of
#: ``planning`` here).
LEDGER_COLUMNS: tuple[str, ...] = (
    "ledger_new_dr_s", "ledger_reimaged_dr_s", "ledger_turn_s", "ledger_transit_s",
    "ledger_other_s",
)

#: Columns of the ``paths`` table after ``uav_id`` (SPEC §9), in order.
PATH_COLUMNS: tuple[str, ...] = (
    "t_s", "east_ft", "north_ft", "alt_ft", "terrain_ft", "airspeed_fps", "heading_rad",
    "roll_rad", "pitch_rad", "yaw_rad", "u_fps", "v_fps", "w_fps", "p_rad_s", "q_rad_s",
    "r_rad_s", "alpha_rad", "beta_rad", "throttle", "elevator", "aileron", "rudder",
    "heading_cmd_rad", "airspeed_cmd_fps", "alt_cmd_ft",
    # wind (SPEC §13): at the aircraft (mean plus gust), the speed over the ground, and the
    # direction through the air the camera's footprint follows (the course in still air)
    "wind_east_fps", "wind_north_fps", "ground_speed_fps", "air_course_rad",
)


@dataclass(frozen=True)
class TableSpec:
    """One result table.

    Parameters
    ----------
    name : str
        Directory name under ``run_dir/tables``.
    schema : pyarrow.Schema
        Every column, partition columns included.
    partition_by : tuple of str
        Hive partition columns, outermost first (string columns).
    key : tuple of str
        Columns identifying one row; :func:`results.load` sorts by them.
    """

    name: str
    schema: pa.Schema
    partition_by: tuple[str, ...] = ()
    key: tuple[str, ...] = ()


def _components(prefix: str = "") -> list[pa.Field]:
    return [pa.field(prefix + c, pa.float64()) for c in COMPONENTS]


def _weights() -> list[pa.Field]:
    return [pa.field("w_" + w, pa.float64()) for w in WEIGHTS]


_STR = pa.string()
_F64 = pa.float64()
_I32 = pa.int32()

TABLES: dict[str, TableSpec] = {
    t.name: t
    for t in (
        TableSpec(
            "distances",
            pa.schema([
                ("from_id", _STR), ("to_id", _STR), ("distance_ft", _F64), ("method", _STR),
                # polyline vertices [[east, north], ...] including both end points
                ("waypoints", pa.list_(pa.list_(_F64))),
            ]),
            key=("from_id", "to_id"),
        ),
        TableSpec(
            "assignment",
            pa.schema([
                ("uav_id", _STR), ("dr_order", pa.list_(_STR)), ("path_length_ft", _F64),
                ("turn_cost", _F64), ("mtsp_generations", _I32),
                # each DR's (or shared DR part's, "DRk.p") polygon, in dr_order
                ("dr_polygons", pa.list_(pa.list_(pa.list_(_F64)))),
            ]),
            key=("uav_id",),
        ),
        TableSpec(
            "mtsp_generations",
            pa.schema([
                ("generation", _I32), ("best_cost", _F64), ("mean_cost", _F64),
                ("feasible_fraction", _F64),
            ]),
            key=("generation",),
        ),
        TableSpec(
            "generations",
            pa.schema([
                ("stage", _STR), ("uav_id", _STR), ("island", _I32), ("generation", _I32),
                ("best_fitness", _F64), ("mean_fitness", _F64), ("std_fitness", _F64),
                ("worst_fitness", _F64),
                # the island's best under the reference rule (SPEC §5): feasible first, then
                # fitness under the scenario's base weights; never worse under elitism
                ("best_fitness_ref", _F64), ("best_feasible", pa.bool_()),
                *_components(),
                *_weights(),
                ("evaluations", pa.int64()),  # cumulative evaluations of this island
                ("immigrants", _I32),  # individuals received by migration before this generation
                # paths of this generation's population that crashed, by reason (infeasible):
                ("crashed_terrain", _I32),  # below the ground
                ("diverged", _I32),  # the simulation failed numerically (envelope, NaN)
                ("wall_s", _F64),  # seconds since the island was loaded with this stage
            ]),
            partition_by=("stage", "uav_id"),
            key=("stage", "uav_id", "island", "generation"),
        ),
        TableSpec(
            "elites",
            pa.schema([
                ("stage", _STR), ("uav_id", _STR), ("island", _I32), ("generation", _I32),
                ("rank", _I32), ("fitness", _F64),
                *_components(),
                ("genome", pa.list_(pa.float32())),
            ]),
            partition_by=("stage", "uav_id"),
            key=("stage", "uav_id", "island", "generation", "rank"),
        ),
        TableSpec(
            "operators",
            pa.schema([
                ("stage", _STR), ("uav_id", _STR), ("island", _I32), ("generation", _I32),
                ("operator", _STR),
                ("applications", pa.int64()),  # times the operator changed a child
                ("improved", pa.int64()),  # of those, children that beat their parent
            ]),
            partition_by=("stage",),
            key=("stage", "uav_id", "island", "generation", "operator"),
        ),
        TableSpec(
            "paths",
            pa.schema([
                ("stage", _STR), ("uav_id", _STR),
                *[pa.field(c, _F64) for c in PATH_COLUMNS],
                ("region_id", _STR),  # null outside every region
            ]),
            partition_by=("stage", "uav_id"),
            key=("stage", "uav_id", "t_s"),
        ),
        TableSpec(
            "summary",
            pa.schema([
                ("stage", _STR), ("uav_id", _STR), ("info", _F64), ("dr_visited", _I32),
                ("dr_assigned", _I32), ("forbidden_s", _F64), ("outside_roi_s", _F64),
                ("final_error_ft", _F64),  # horizontal distance from the final point
                ("final_alt_error_ft", _F64),  # |altitude - final altitude| at the end
                ("min_agl_ft", _F64), ("energy_ft_lbf", _F64), ("path_length_ft", _F64),
                ("mission_time_s", _F64),
                ("fitness_ref", _F64),  # fitness under the scenario's base weights
                ("info_bound", _F64),  # upper bound of the UAV's (team's) info (SPEC §11)
                ("over_dr_s", _F64),  # seconds with the ground track inside a DR
                ("over_new_dr_s", _F64),  # of those, the cell just ahead of the inner ring can gain
                # least distance from the ground track to an FR polygon (negative inside) and
                # to the ROI's edge (near start and final excepted), exact geometry
                ("fr_clearance_ft", _F64), ("edge_clearance_ft", _F64),
                # the seconds ledger (SPEC §15, planning.objective.ledger): every second of the
                # mission in one class, on the team map in time order; they add up to
                # max(mission_time_s, flown seconds) per UAV
                *[pa.field(c, _F64) for c in LEDGER_COLUMNS],
            ]),
            partition_by=("stage",),
            key=("stage", "uav_id"),
        ),
        TableSpec(
            "dr_ledger",  # per DR (or shared DR part) of a stage: information against its cap
            pa.schema([
                ("stage", _STR), ("dr_id", _STR),
                ("info", _F64),  # CI the team gathered there (final team map); sums to team info
                ("cap", _F64),  # every cell at its best value, w_1 / min_agl (SPEC §11)
                ("share", _F64),  # info / cap
                ("over_s", _F64),  # seconds any UAV's ground track spent over it, all added
                ("new_s", _F64),  # of those, ledger_new_dr_s seconds
            ]),
            partition_by=("stage",),
            key=("stage", "dr_id"),
        ),
        TableSpec(
            "robustness",  # `uavplan robustness`: the final plan re-flown in gusts (SPEC §13)
            pa.schema([
                # the study: gust level, number of draws, the mean wind flown in
                ("gusts", _STR), ("draws", _I32), ("wind_east_fps", _F64),
                ("wind_north_fps", _F64),
                ("plan_wind_east_fps", _F64), ("plan_wind_north_fps", _F64),  # planned for
                ("seed", pa.int64()), ("wind_seed", pa.int64()),  # the noise's streams
                ("uav_id", _STR),  # a UAV, or "team" (all UAVs in the same draw)
                # shares of the draws that keep every tolerance, and each one on its own
                ("share_ok", _F64), ("share_fr_free", _F64), ("share_final_ok", _F64),
                ("share_dr_visited", _F64), ("share_agl_ok", _F64),
                ("info_p05", _F64), ("info_median", _F64),  # collected information
                # signed distance of the track to the nearest FR boundary (< 0 inside)
                ("fr_clearance_min_ft", _F64), ("fr_clearance_p05_ft", _F64),
                ("final_error_p95_ft", _F64), ("final_alt_error_p95_ft", _F64),
                ("min_agl_ft", _F64),  # the lowest of all draws
                ("wall_s", _F64),  # the study's flight time on the pool
                # draws whose mission ended at its final point before the mission time, and
                # the most seconds early (SPEC §14; null in studies before the rule)
                ("share_early", _F64), ("early_s_max", _F64),
                ("ends", _STR),  # "final point" (the default) or "mission time" (--to-mission-end)
            ]),
            key=("gusts", "draws", "wind_east_fps", "wind_north_fps", "uav_id"),
        ),
        TableSpec(
            "executed",  # `uavplan fly`: the missions as flown, re-planned online (SPEC §14)
            pa.schema([
                ("study", _STR),  # gusts, draws, latency, seed and events of the study
                ("draw", _I32),  # the gust draw
                ("plan_id", _I32),  # 0: the run's plan; k: the re-plan of event time k
                ("uav_id", _STR),
                *[pa.field(c, _F64) for c in PATH_COLUMNS],
                ("region_id", _STR),  # under the sample, regions as at the end; null outside
            ]),
            partition_by=("uav_id",),
            key=("study", "draw", "uav_id", "t_s"),
        ),
        TableSpec(
            "replans",  # `uavplan fly`: one row per draw, event time and UAV (SPEC §14)
            pa.schema([
                ("study", _STR), ("gusts", _STR), ("draws", _I32), ("seed", pa.int64()),
                ("draw", _I32),
                ("event", _I32),  # event time, 1-based, in the order they happen
                ("events", _STR),  # what happens then ("add forbidden PFR1; remove FR13")
                ("uav_id", _STR),
                ("at_s", _F64),  # when the planner learns of it
                ("latency_s", _F64),  # fixed, or the re-plan's wall time rounded up to 5 s
                ("t0_s", _F64),  # the switch: the new plan flies from the state here
                ("wall_s", _F64),  # the team's re-plan wall time
                ("replanned", pa.bool_()),  # false: the UAV had no time or state left
                ("escaping", pa.bool_()),  # the new plan starts by leaving an FR
                ("drs", _STR),  # the DRs given to the UAV, in order (comma-separated ids)
                # the UAV's information over the mission on the regions as they are then:
                # its flight with the old plan's rest, with the new plan's (same gusts)
                ("info_old", _F64), ("info_new", _F64),
                ("old_forbidden_s", _F64),  # FR seconds the old plan's rest would have flown
                ("team_info_old", _F64), ("team_info_new", _F64),
                # the GA warm-started from the route (--replan-s; 0 and NaN where none ran)
                ("ga_generations", _I32),  # generations after generation 0
                ("ga_wall_s", _F64),  # its wall seconds, acceptance flights included
                ("ga_kept", pa.bool_()),  # its route replaced the route engine's
                # predicted information on the team map: the route's, the GA route's
                ("ga_info_before", _F64), ("ga_info_after", _F64),
                # tolerances from at_s to the end, regions as they are at each moment
                ("escape_s", _F64),  # seconds leaving a pop-up FR it was caught in (apart)
                ("forbidden_s", _F64), ("outside_roi_s", _F64),  # escape excepted
                ("fr_clearance_ft", _F64),  # signed, to the FR polygons present (< 0 inside)
                ("dr_ok", pa.bool_()),  # its DRs (still present at the end) all imaged
                ("final_error_ft", _F64), ("final_alt_error_ft", _F64),
                ("final_ok", pa.bool_()), ("min_agl_ft", _F64), ("agl_ok", pa.bool_()),
                ("ok", pa.bool_()),  # every tolerance above
                ("info", _F64),  # the UAV's executed information (final regions)
                ("team_info", _F64),  # the team's executed information (final regions)
            ]),
            key=("study", "draw", "event", "uav_id"),
        ),
    )
}


#: Tables a run does not write: later commands add them to its directory (robustness, fly).
LATER_TABLES: tuple[str, ...] = ("robustness", "executed", "replans")


def table_spec(name: str) -> TableSpec:
    """Return the :class:`TableSpec` of table ``name``.

    Raises
    ------
    KeyError
        If there is no such table (the message lists the known ones).
    """
    try:
        return TABLES[name]
    except KeyError:
        raise KeyError(f"unknown table {name!r}; known: {', '.join(TABLES)}") from None


def file_schema(name: str) -> pa.Schema:
    """Return the schema of one part file of ``name``: all columns but the partition ones."""
    spec = table_spec(name)
    return pa.schema([f for f in spec.schema if f.name not in spec.partition_by])
