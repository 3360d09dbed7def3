"""A run's plan as the aircraft fly it: the export's waypoint missions under the executed autopilot.

:func:`mission_task` builds the :class:`~planning.objective.executed.MissionRobustnessTask`
that ``robustness`` and ``fly`` fly: each UAV's exported mission (timed in the mean wind),
the follower, the terrain-following floor and the required time of arrival below.
:func:`rest_route` makes the same kind of mission of a re-planned rest's flown path (the GA
after ``fly``'s re-plans, :func:`replan_ga`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from orchestrator.run_plan import Plan

__all__ = ["AGL_GUARD_FT", "ARRIVAL_WINDOW_S", "StudyWorld", "mission_task", "replan_ga",
           "rest_route", "study_world"]

#: The executed missions' autopilot holds at least this far above the UAV's lowest AGL (a
#: terrain-following floor, :meth:`planning.flight.guidance.Route.above`), the decoder's own
#: terrain margin: plans fly down to 20 ft above the lowest AGL, light gusts move the altitude
#: loop by some 40 ft, and the floor follows the route's centre line while the aircraft
#: overshoots its corners (on paper-s1-wind UAV1 over a ridge 20 ft higher than the route's):
#: at 50 ft the lowest AGL of 40 light draws came within 4 ft of the limit (3 of 40 below it),
#: at 100 ft 35 ft above it.
AGL_GUARD_FT = 100.0
#: ... and flies its last this many seconds to a required time of arrival, the mission's end
#: (:meth:`planning.flight.guidance.Route.on_time`).
ARRIVAL_WINDOW_S = 300.0


@dataclass(frozen=True)
class StudyWorld:
    """What a gust study of a run flies in: the wind, the gusts' streams, the FR polygons.

    Attributes
    ----------
    wind : planning.flight.wind.Wind
        Mean wind and gust level.
    entropy : int
    key : tuple of int
        The gust streams' entropy and place in the run's spawn tree
        (:func:`orchestrator.streams.gust_spawn_key`).
    forbidden : tuple of numpy.ndarray
        The scenario's FR polygons (for the FR clearance).
    """

    wind: object
    entropy: int
    key: tuple
    forbidden: tuple


def study_world(plan: Plan, gusts: str, seed: int, wind_fps=None) -> StudyWorld:
    """The :class:`StudyWorld` of ``robustness`` and ``fly`` on a run's plan.

    ``wind_fps`` ``(east, north)`` replaces the scenario's mean wind; ``seed`` is the gust
    streams' run seed.
    """
    from orchestrator.streams import gust_spawn_key
    from planning.flight.wind import Wind

    sc = plan.scenario
    east, north = (sc.wind.east_fps, sc.wind.north_fps) if wind_fps is None else wind_fps
    entropy, key = gust_spawn_key(seed, sc.wind.seed)
    return StudyWorld(Wind(float(east), float(north), gusts), entropy, key,
                      tuple(r.polygon for r in sc.regions.forbidden))


def mission_task(plan: Plan, wind, entropy: int, key: tuple, forbidden: tuple, *,
                 progress=None, end_at_final: bool = True):
    """The :class:`~planning.objective.executed.MissionRobustnessTask` of a run's plan.

    The missions are the export's (default tolerance; timed in the scenario's mean wind), flown
    by the export check's default follower (:data:`results.export.check.FOLLOWERS`) with the
    autopilot's floor of :data:`AGL_GUARD_FT` over the lowest AGL
    (:meth:`~planning.flight.guidance.Route.above`), the last :data:`ARRIVAL_WINDOW_S` of each
    to a required time of arrival, the mission's end
    (:meth:`~planning.flight.guidance.Route.on_time`); each mission ends at the first pass of
    its final point within the tolerances unless ``end_at_final`` is False
    (:func:`~planning.objective.executed.ended_at_final`).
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
        routes.append(_as_flown(mission_route(m), task))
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
                                 pursuit_s=(MISSION_LOOKAHEAD_S, MISSION_LEAD_S),
                                 agl_guard_ft=AGL_GUARD_FT, end_at_final=end_at_final)


def rest_route(path, task, world):
    """The waypoint route of a re-planned rest's flown path, as :func:`mission_task` makes one.

    The export's mission (:func:`results.export.mission.build_mission`: the default
    tolerance, never into an FR cell of ``world``'s regions nor out of the ROI, the final
    point last, airspeeds timed like the path), its segments at their end waypoints'
    altitudes (:func:`results.export.check.mission_route`), the last
    :data:`ARRIVAL_WINDOW_S` to a required time of arrival at the mission's end and the floor
    :data:`AGL_GUARD_FT` over the lowest AGL. Not timed again on the 6-DOF (the export's
    :func:`~results.export.check.timed_mission`): the re-plan flies it once from the state
    to check it.

    Parameters
    ----------
    path : mapping
        ``t_s, east_ft, north_ft, alt_ft`` of the rest as flown (from the switch).
    task : planning.objective.task.UavTask
        The UAV's task (final point, mission time, lowest AGL).
    world : planning.paths.online.World
        The regions as they are then.
    """
    from planning.paths.simplify import Keepout
    from results.export import DEFAULT_TOLERANCE_FT
    from results.export.check import mission_route
    from results.export.mission import build_mission

    arrays = world.arrays
    m = build_mission(task.uav_id, path, DEFAULT_TOLERANCE_FT,
                      Keepout(arrays.fr_labels, arrays.cell_ft),
                      tuple(world.scenario.aircraft.airspeed_fps), final_ft=task.final)
    return _as_flown(mission_route(m), task)


def _as_flown(route, task):
    """``route`` as every executed mission flies it: timed and floored.

    Its last :data:`ARRIVAL_WINDOW_S` to a required time of arrival at the mission's end, and
    :data:`AGL_GUARD_FT` over the UAV's lowest AGL.
    """
    return route.on_time(task.mission_time_s, ARRIVAL_WINDOW_S).above(
        task.min_agl_ft + AGL_GUARD_FT)


def replan_ga(wall_s: float, generations, seed: int):
    """The :class:`~planning.objective.replan_ga.ReplanGa` of ``fly --replan-s``.

    Its streams are the study seed's (:func:`orchestrator.streams.replan_spawn_key`), its
    routes :func:`rest_route`'s.
    """
    from orchestrator.streams import replan_spawn_key
    from planning.objective.replan_ga import ReplanGa

    entropy, key = replan_spawn_key(seed)
    return ReplanGa(float(wall_s), None if generations is None else int(generations), entropy,
                    key, rest_route)
