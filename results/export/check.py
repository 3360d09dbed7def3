"""Is the exported mission flyable? Re-fly each UAV's waypoint list through the 6-DOF.

``uavplan export --check`` flies each :class:`~results.export.mission.Mission` the way an
autopilot flies a ground station's mission (SPEC §14, execution): the L1 waypoint follower
:func:`planning.flight.l1.fly_l1` on the LQR autopilot and the 6-DOF, which anticipates each
turn with the calibrated turn radius (``follower="l1"``; not yet the default: on the dense
polylines of a survey mission it loses the route, docs/decisions.md), or the pursuit follower
:func:`planning.flight.guidance.fly_route` with its carrot and lead
:data:`MISSION_LOOKAHEAD_S`, :data:`MISSION_LEAD_S` (``follower="pursuit"``, the default), in the
scenario's mean wind (the plan's; gusts are the robustness study's), from the UAV's start
state, holding each segment's airspeed (the ``DO_CHANGE_SPEED`` items) and its end waypoint's
altitude, for the mission time; after the last waypoint it circles it (radius
:data:`~planning.flight.guidance.LOITER_TURNS` tightest turns at the top airspeed, from the
calibrated turn model), as an autopilot loiters at the end of a mission. The flight is scored
by the objective exactly as the planner scores its paths
(:func:`planning.objective.kernel.objective_from_trajectory`, the run's base weights) and set
against the plan's ``summary`` row: seconds in FRs and outside the ROI, final error, DRs
visited, lowest AGL, and the information collected.

A mission passes when it meets every tolerance of SPEC §7 (0 s in FRs and outside the ROI,
final error within 200 ft horizontally and 100 ft in altitude, every assigned DR visited, no
clearance violation, no crash) and collects at least :data:`INFO_TARGET` of the plan's
information. FRs and the ROI are the scenario's own polygons here
(:func:`planning.objective.clearance.region_seconds`), not the grown raster the planner
scores with: the planner keeps its paths ``regions.fr_margin_ft`` / ``roi.edge_margin_ft``
away ([13/14]) so that an autopilot flying the mission may deviate by up to that much. How
much of the margins the flight kept is reported beside (``fr_clearance_ft``,
``edge_clearance_ft``, :attr:`MissionCheck.margins_kept`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from results.export.mission import Mission
from results.export.plan import RunPlan

__all__ = ["FOLLOWERS", "INFO_TARGET", "TIMING_PASSES", "MissionCheck", "check_mission",
           "check_plan", "fly_mission", "mean_wind", "mission_route", "timed_mission"]

#: The waypoint followers a mission can be flown with (the first is the default).
FOLLOWERS = ("pursuit", "l1")
#: Share of the plan's information the re-flown mission must collect.
INFO_TARGET = 0.90
#: Flights :func:`timed_mission` makes to time the airspeeds.
TIMING_PASSES = 4
#: Share of a waypoint's lateness the next pass aims earlier by.
TIMING_GAIN = 0.7
#: The arrival is timed on the segments of the plan's last this many seconds, each window tried
#: (the one ending nearest the final point kept): a plan ending at the bottom or the top of the
#: airspeed range has little speed to give in the last 180 s (paper-s3 quick seed 3 UAV1 came
#: 41 s early and circled outside the ROI, paper-s1-wind UAV2 and UAV3 ended 324–376 ft off).
END_WINDOWS_S = (180.0, 400.0, 600.0)
#: Bisection steps of the arrival timing.
ARRIVAL_STEPS = 10
#: The check's waypoint follower: carrot and lead seconds (the planner's route follower flies
#: 3 s / 1 s). A ground station's mission is a polyline of the flown path, turns included; at
#: 1 s of lead the follower overshoots each turn it meets (a survey plan has hundreds, at up to
#: the top airspeed) and arrives late: paper-s2 UAV1 (95 ft/s, 445 waypoints) ended 2,240 ft
#: short of its final point (cross-track 93 ft at the 90th percentile, 251 ft at the 99th); at
#: 2 s / 2 s it arrives 8 s early (59 ft, 144 ft). Scanned: carrot 1.5–4 s, lead 1–3 s (a
#: lead scaled with the airspeed was tried and dropped: no better over the nine paper missions).
MISSION_LOOKAHEAD_S = 2.0
MISSION_LEAD_S = 2.0


@dataclass(frozen=True)
class MissionCheck:
    """The re-flown mission of one UAV against its plan (module docstring).

    Attributes
    ----------
    uav_id : str
    waypoints, samples : int
        Waypoints of the mission; samples of the flown path they came from.
    forbidden_s, outside_roi_s : float
        Seconds in FRs and outside the ROI (the scenario's polygons, module docstring).
    final_error_ft, final_alt_error_ft : float
        Horizontal and altitude distance from the flight's end to the final point.
    dr_visited, dr_assigned : int
        Assigned DRs visited (SPEC §5: 2 s inside) and assigned.
    min_agl_ft : float
    crashed : bool
    arrival_s : float
        When the last waypoint was reached (NaN if never).
    info, plan_info : float
        Information of the re-flown mission and of the plan (``summary``).
    plan_forbidden_s, plan_outside_roi_s, plan_final_error_ft, plan_final_alt_error_ft : float
        The plan's figures (``summary``), for comparison.
    plan_dr_visited : int
    min_agl_limit_ft : float
        ``aircraft.min_agl_ft``.
    fr_clearance_ft, edge_clearance_ft : float
        Least distance of the flight to the FRs and to the ROI's edge (exact geometry,
        negative inside an FR / outside the ROI; :mod:`planning.objective.clearance`).
    fr_margin_ft, edge_margin_ft : float
        The scenario's margins the plan kept.
    """

    uav_id: str
    waypoints: int
    samples: int
    forbidden_s: float
    outside_roi_s: float
    final_error_ft: float
    final_alt_error_ft: float
    dr_visited: int
    dr_assigned: int
    min_agl_ft: float
    crashed: bool
    arrival_s: float
    info: float
    plan_info: float
    plan_forbidden_s: float
    plan_outside_roi_s: float
    plan_final_error_ft: float
    plan_final_alt_error_ft: float
    plan_dr_visited: int
    min_agl_limit_ft: float
    final_tolerance_ft: float = 200.0
    final_alt_tolerance_ft: float = 100.0
    fr_clearance_ft: float = math.inf
    edge_clearance_ft: float = math.inf
    fr_margin_ft: float = 0.0
    edge_margin_ft: float = 0.0

    @property
    def margins_kept(self) -> bool:
        """The flight kept the planner's FR and edge margins (not a tolerance: reported)."""
        return (self.fr_clearance_ft >= self.fr_margin_ft
                and self.edge_clearance_ft >= self.edge_margin_ft)

    @property
    def info_ratio(self) -> float:
        """Information of the mission over the plan's."""
        return self.info / self.plan_info if self.plan_info > 0 else math.nan

    @property
    def tolerances_met(self) -> bool:
        """Every tolerance of SPEC §7."""
        return (not self.crashed and self.forbidden_s == 0.0 and self.outside_roi_s == 0.0
                and self.final_error_ft <= self.final_tolerance_ft
                and self.final_alt_error_ft <= self.final_alt_tolerance_ft
                and self.dr_visited == self.dr_assigned
                and self.min_agl_ft >= self.min_agl_limit_ft)

    @property
    def passed(self) -> bool:
        """Tolerances met and at least :data:`INFO_TARGET` of the plan's information."""
        return self.tolerances_met and self.info_ratio >= INFO_TARGET

    def as_dict(self) -> dict:
        """Plain dict with the derived figures, for JSON."""
        return {**asdict(self), "info_ratio": self.info_ratio,
                "tolerances_met": self.tolerances_met, "margins_kept": self.margins_kept,
                "passed": self.passed}


def check_mission(plan: RunPlan, mission: Mission, *, model=None, weights=None,
                  keep_flight: bool = False, follower: str = "pursuit"):
    """Re-fly one mission and score it (module docstring).

    Parameters
    ----------
    plan : RunPlan
    mission : Mission
    model : planning.flight.autopilot.ClosedLoopModel, optional
        Default: the scenario's aircraft.
    weights : planning.objective.weights.Weights, optional
        Default: the run's base weights.
    keep_flight : bool
        Also return the :class:`~planning.flight.guidance.RouteFlight`.
    follower : {"pursuit", "l1"}
        The waypoint follower (:func:`fly_mission`).

    Returns
    -------
    MissionCheck, or (MissionCheck, RouteFlight) with ``keep_flight``
    """
    from planning.objective.clearance import edge_clearance_ft, fr_clearance_ft, region_seconds
    from planning.objective.kernel import objective_from_trajectory
    from planning.objective.task import task_from_scenario

    scenario, arrays = plan.scenario, plan.arrays
    i = scenario.uav_index(mission.uav_id)
    task = task_from_scenario(scenario, i, plan.dr_orders[mission.uav_id], arrays=arrays)
    model = model if model is not None else _model(arrays)
    weights = weights if weights is not None else _weights(scenario, arrays)
    flight = fly_mission(plan, mission, model=model, follower=follower)
    ev = objective_from_trajectory(arrays, task, weights, flight.trajectory)
    row = plan.summary.get(mission.uav_id, {})
    tol = task.tolerances
    traj = flight.trajectory
    e, n = traj["east_ft"], traj["north_ft"]
    frs = [r.polygon for r in scenario.regions.forbidden]
    roi = (scenario.roi.width_ft, scenario.roi.height_ft)
    dt = float(traj["t_s"][1] - traj["t_s"][0]) if len(traj) > 1 else 0.0
    forbidden_s, outside_s = region_seconds(e, n, dt, frs, roi, task.start, task.final,
                                            arrays.edge_margin_ft)
    result = MissionCheck(
        uav_id=mission.uav_id, waypoints=mission.n_waypoints, samples=mission.n_samples,
        forbidden_s=forbidden_s, outside_roi_s=outside_s,
        final_error_ft=ev.final_horizontal_ft, final_alt_error_ft=ev.final_alt_error_ft,
        dr_visited=int(sum(bool(ev.dr_visited[k]) for k in task.dr_order)),
        dr_assigned=len(task.dr_order), min_agl_ft=ev.min_agl_ft, crashed=ev.crashed,
        arrival_s=float(flight.vertex_s[-1]), info=ev.components.info,
        plan_info=float(row.get("info", math.nan)),
        plan_forbidden_s=float(row.get("forbidden_s", math.nan)),
        plan_outside_roi_s=float(row.get("outside_roi_s", math.nan)),
        plan_final_error_ft=float(row.get("final_error_ft", math.nan)),
        plan_final_alt_error_ft=float(row.get("final_alt_error_ft", math.nan)),
        plan_dr_visited=int(row.get("dr_visited", -1)),
        min_agl_limit_ft=float(scenario.aircraft.min_agl_ft),
        final_tolerance_ft=tol.final_horizontal_ft, final_alt_tolerance_ft=tol.final_alt_ft,
        fr_clearance_ft=fr_clearance_ft(e, n, frs),
        edge_clearance_ft=edge_clearance_ft(e, n, roi, task.start, task.final,
                                            arrays.edge_margin_ft),
        fr_margin_ft=arrays.fr_margin_ft, edge_margin_ft=arrays.edge_margin_ft)
    return (result, flight) if keep_flight else result


def fly_mission(plan: RunPlan, mission: Mission, *, model=None, follower: str = "pursuit",
                wind=None, gust_noise=None):
    """Fly ``mission`` with the waypoint follower from its UAV's start (module docstring).

    Parameters
    ----------
    plan : RunPlan
    mission : Mission
    model : planning.flight.autopilot.ClosedLoopModel, optional
        Default: the scenario's aircraft.
    follower : {"pursuit", "l1"}
        :func:`planning.flight.l1.fly_l1` or :func:`planning.flight.guidance.fly_route`.
    wind : planning.flight.wind.Wind, optional
        Default: the scenario's mean wind (no gusts).
    gust_noise : numpy.ndarray, optional
        White noise of the gusts, with a gusty ``wind``.

    Returns
    -------
    planning.flight.guidance.RouteFlight

    Raises
    ------
    ValueError
        On an unknown follower.
    """
    from planning.flight.guidance import LOITER_TURNS, fly_route
    from planning.flight.l1 import fly_l1

    if follower not in FOLLOWERS:
        raise ValueError(f"follower: one of {', '.join(FOLLOWERS)}, got {follower!r}")
    scenario, arrays = plan.scenario, plan.arrays
    uav = scenario.uavs[scenario.uav_index(mission.uav_id)]
    model = model if model is not None else _model(arrays)
    lo, hi = scenario.aircraft.airspeed_fps
    turn = _turn_model(model, lo, hi)
    wind = mean_wind(scenario) if wind is None else wind
    e, n, a = uav.start
    kw = dict(east_ft=e, north_ft=n, alt_ft=a, heading_rad=uav.start_heading_rad,
              airspeed_fps=uav.start_airspeed_fps,
              duration_s=math.ceil(uav.mission_time_s - 1e-9), heights_ft=arrays.heights_ft,
              cell_ft=arrays.cell_ft, airspeed_range_fps=(lo, hi),
              loiter_radius_ft=LOITER_TURNS * turn.turn_radius_ft(hi), capture_ft=0.0,
              wind=wind, gust_noise=gust_noise)
    if follower == "l1":
        return fly_l1(model, mission_route(mission), turn, **kw)
    return fly_route(model, mission_route(mission), lookahead_s=MISSION_LOOKAHEAD_S,
                     lead_s=MISSION_LEAD_S, **kw)


def mission_route(mission: Mission):
    """The :class:`~planning.flight.guidance.Route` of a mission.

    Each segment flies at its end waypoint's altitude and its ``DO_CHANGE_SPEED`` airspeed.
    """
    from planning.flight.guidance import Route

    pts = mission.points_ft
    return Route(points_ft=pts[:, :2], airspeed_fps=mission.airspeed_fps, alt_ft=pts[1:, 2],
                 agl_ft=np.nan)


def mean_wind(scenario):
    """The scenario's mean wind, without gusts (what the plan was made for)."""
    from planning.flight.wind import Wind

    return Wind(float(scenario.wind.east_fps), float(scenario.wind.north_fps))


_TURNS: dict = {}


def _turn_model(model, lo: float, hi: float):
    """The calibrated turn model at ``(lo, mid, hi)`` (cached per flight model)."""
    from planning.paths.final.kinematics import calibrate_turn_model

    key = (getattr(model, "digest", id(model)), float(lo), float(hi))
    if key not in _TURNS:
        _TURNS[key] = calibrate_turn_model(model, (lo, 0.5 * (lo + hi), hi))
    return _TURNS[key]


def timed_mission(plan: RunPlan, mission: Mission, *, passes: int = TIMING_PASSES,
                  model=None, follower: str = "pursuit") -> Mission:
    """Time the airspeeds of ``mission`` on the 6-DOF, so that it ends when the plan does.

    The aircraft lags its speed commands and flies its own turns, so a mission whose
    airspeeds are the segments' lengths over the plan's times arrives late (by some 10 s in
    300 s), and the final point is missed by as many seconds of flight. Two steps:

    1. ``passes`` times: fly the mission (:func:`fly_mission`), measure when each waypoint was
       passed (the flight's closest approach, to 0.1 s), aim :data:`TIMING_GAIN` of the
       lateness earlier and choose the airspeeds again
       (:func:`results.export.mission.retimed`); keep the pass with the least mean lateness.
    2. The arrival: scale the airspeeds of the segments of the plan's last
       :data:`END_WINDOWS_S` seconds by one factor in [0.8, 1.25], found by bisection on the
       arrival time (late: route left over the speed; early: seconds circling), so that the
       mission reaches its last waypoint as the mission time runs out; keep, of the flights
       that stay out of FR cells and inside the ROI (if any do), the one that ends nearest
       the final point (an early arrival circles the last waypoint, which leaves the ROI when
       the final point is on its edge).

    A waypoint never reached counts as late by the route left to it (from where the flight
    ended) over the top airspeed. The flights are ``follower``'s, in the mean wind
    (:func:`fly_mission`).

    Returns
    -------
    Mission
        The same waypoints with the timed airspeeds.
    """
    from results.export.mission import retimed

    model = model if model is not None else _model(plan.arrays)
    v_range = plan.scenario.aircraft.airspeed_fps
    aim = mission.t_s.copy()
    best, best_late = mission, math.inf
    current = mission
    for _ in range(passes):
        late = _lateness(current, fly_mission(plan, current, model=model, follower=follower),
                         v_range[1])
        if float(np.mean(np.abs(late))) < best_late:
            best, best_late = current, float(np.mean(np.abs(late)))
        aim = np.maximum.accumulate(aim - TIMING_GAIN * late)
        current = retimed(mission, v_range, aim)
    return _time_arrival(plan, best, model, follower)


def _time_arrival(plan: RunPlan, mission: Mission, model, follower: str) -> Mission:
    """Step 2 of :func:`timed_mission`."""
    from planning.paths.simplify import Keepout

    scenario = plan.scenario
    uav = scenario.uavs[scenario.uav_index(mission.uav_id)]
    final = np.asarray(uav.final)
    t_end = math.ceil(uav.mission_time_s - 1e-9)
    keepout = Keepout(plan.arrays.fr_labels, plan.arrays.cell_ft)
    tried: dict[bytes, tuple[bool, float, Mission, float]] = {}  # by airspeeds: flown once
    for window in END_WINDOWS_S:
        tail = np.flatnonzero(mission.t_s[1:] > mission.t_s[-1] - window)
        tail = tail if tail.size else np.array([len(mission.airspeed_fps) - 1])
        _bisect_arrival(plan, mission, model, follower, tail, keepout, final, t_end, tried)
    return min(tried.values(), key=lambda item: item[:2])[2]


def _bisect_arrival(plan, mission, model, follower, tail, keepout, final, t_end,
                    tried) -> None:
    """One window of :func:`_time_arrival`: its flights go to ``tried``.

    ``tried`` is keyed by the airspeeds flown, so a mission another window (or scale 1)
    already flew is not flown again: ``(blocked, end's distance, mission, lateness)``.
    """
    from results.export.mission import quantized

    v_range = plan.scenario.aircraft.airspeed_fps

    def fly(scale: float) -> float:
        v = mission.airspeed_fps.copy()
        v[tail] = quantized(v[tail] * scale, v_range)
        key = v.tobytes()
        if key not in tried:
            m = replace(mission, airspeed_fps=v)
            flight = fly_mission(plan, m, model=model, follower=follower)
            traj = flight.trajectory
            end = np.array([traj["east_ft"][-1], traj["north_ft"][-1], traj["alt_ft"][-1]])
            blocked = keepout.blocked(traj["east_ft"], traj["north_ft"]).any()
            arrival = float(flight.vertex_s[-1])
            late = (arrival - t_end if math.isfinite(arrival)
                    else float(np.hypot(*(end[:2] - final[:2]))) / max(float(v[-1]), 1.0))
            tried[key] = (bool(blocked), float(np.linalg.norm(end - final)), m, late)
        return tried[key][3]

    lo, hi = 0.8, 1.25
    f_lo, f_hi = fly(lo), fly(hi)
    fly(1.0)
    if f_lo > 0 > f_hi:  # slow is late, fast is early: bisect on the arrival time
        for _ in range(ARRIVAL_STEPS):
            mid = 0.5 * (lo + hi)
            if fly(mid) > 0:
                lo = mid
            else:
                hi = mid


def _lateness(mission: Mission, flight, v_max: float) -> np.ndarray:
    """Seconds each waypoint was passed after the plan passed it (see :func:`timed_mission`).

    The passing time of waypoint ``k`` is the flight's closest approach to it between the
    follower's passing of waypoints ``k - 1`` and ``k + 1`` (whole seconds).
    """
    traj = flight.trajectory
    t = np.asarray(traj["t_s"], dtype=np.float64)
    xy = np.column_stack([traj["east_ft"], traj["north_ft"]])
    pts = mission.points_ft[:, :2]
    reached = flight.vertex_s.astype(np.float64)
    late = np.zeros(len(pts))
    missing = ~np.isfinite(reached)
    k_end = int(np.flatnonzero(missing)[0]) if missing.any() else len(pts)
    for k in range(1, k_end):
        lo = reached[k - 1]
        hi = reached[k + 1] if k + 1 < k_end else reached[k] + 2.0
        window = np.flatnonzero((t >= lo) & (t <= hi))
        if window.size == 0:
            late[k] = reached[k] - mission.t_s[k]
            continue
        d = np.hypot(*(xy[window] - pts[k]).T)
        late[k] = t[window[np.argmin(d)]] - mission.t_s[k]
    if k_end < len(pts):
        end = xy[-1]
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[k_end:], axis=0).T))])
        left = float(np.hypot(*(pts[k_end] - end))) + along  # route left to each waypoint
        late[k_end:] = t[-1] + left / v_max - mission.t_s[k_end:]
    return late


def check_plan(plan: RunPlan, missions: list[Mission], *,
               follower: str = "pursuit") -> list[MissionCheck]:
    """:func:`check_mission` for every mission (one flight model and weights for all)."""
    model = _model(plan.arrays)
    weights = _weights(plan.scenario, plan.arrays)
    return [check_mission(plan, m, model=model, weights=weights, follower=follower)
            for m in missions]


def _model(arrays):
    from planning.objective.evaluator import default_model

    return default_model(arrays)


def _weights(scenario, arrays):
    from planning.objective import Weights

    return Weights.from_settings(scenario.planner.weights, arrays)
