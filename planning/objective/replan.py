"""The mission as flown, re-planned online at each event (SPEC §14): one gust draw.

:class:`FlyTask` flies every UAV's waypoint mission (the robustness study's
:class:`~planning.objective.executed.MissionRobustnessTask`: the export's missions through the
pursuit follower, in the mean wind and the draw's Dryden gusts, streams spawned from the run
seed) and, at each event time ``at_s`` (:mod:`scenarios.events`):

1. the switch time ``T = at_s + latency`` rounded up to the 5 s command period; the latency is
   fixed (``latency_s``) or the re-plan's own wall time (tried at 5 s, or with the GA on at
   its budget rounded up to the command period, then at the measured wall time rounded up,
   until the re-plan fits it);
2. every UAV's executed state at ``T`` (the flight so far, in the draw's gusts), the team's
   executed coverage up to ``T`` on the regions as they are then
   (:func:`planning.paths.online.world_at`), the DRs re-assigned
   (:func:`planning.paths.online.reassign`), a route-engine route of the rest from each state
   (:func:`planning.paths.online.replan_route`; made again with a wider keep-out margin where
   its flight, predicted in the mean wind, keeps under :data:`CLEAR_SLACK_FT` beyond the FR
   and ROI-edge margins: :meth:`FlyTask._clear_route`), then, with the GA on (:attr:`FlyTask.ga`,
   ``--replan-s``), the final GA warm-started from each new route within the event's wall
   budget, its route kept only where it keeps every tolerance the route kept and gathers more
   information (:mod:`planning.objective.replan_ga`);
3. each UAV's mission becomes the old one up to ``T`` followed by the new route
   (:func:`planning.paths.online.splice_route`), and the whole mission is flown again from the
   start in the same gusts: up to ``T`` it is the old flight (the follower's look-ahead sees
   the new route at most its carrot's seconds early), after ``T`` the new plan flown on.

A mission ends at the first pass of its final point within the tolerances
(:func:`planning.objective.executed.ended_at_final`); a UAV whose mission has ended before a
switch is not re-planned (no time left, no DR given to it).

A gusty flight cannot be continued from a state (the Dryden filters' state is the kernel's
own), which is why the spliced mission is re-flown from the start: the turbulence stays one
continuous realisation. The tolerances after each event are
:func:`planning.objective.after_event.score_events`'.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from planning.flight.commands import COMMAND_PERIOD_S, TERRAIN_MARGIN_FT
from planning.objective.after_event import score_events, world_task
from planning.objective.replan_ga import NO_GA, GaResult, ReplanGa
from planning.paths.online import (
    UavNow,
    dr_done,
    escape_point,
    reassign,
    replan_route,
    rest_of,
    splice_route,
    wider,
)

__all__ = ["DrawOutcome", "FlyTask", "switch_time"]

_LATENCY_TRIES = 4  # re-plans per event when the latency is the re-plan's own wall time
#: The GA's share of the event's wall budget (:meth:`FlyTask._deadline`): at 10 s the GA ended
#: 0.03-0.09 s after its deadline and the acceptance flights took 0.25 s more, so a re-plan at
#: the whole budget overran a latency of the budget and was run again at 15 s.
_GA_SHARE = 0.9
#: A team-mate takes on a given-up DR only if its route, flown from its state in the mean
#: wind, ends within this share of the final tolerances (the prediction starts from a trimmed
#: state, not the aircraft's own: its end can be some 100 ft off in altitude).
_TAKE_SHARE = 0.5
#: A re-planned route's flight, predicted in the mean wind, keeps this much beyond the
#: objective's FR and ROI-edge margins, or is made again with the route engine's keep-out
#: margin wider by each of :data:`WIDER_FT` in turn (:meth:`FlyTask._clear_route`). On the
#: 30 drawn draws (``--replan-s 0``) 100 ft kept every tolerance in 23 (16 before); 200 ft
#: with a third width fixed paper-s1-wind seed 2 (102 ft predicted, 90 ft inside FR8 flown)
#: but kept paper-s2 in 6 of 10 against 7: the wider routes moved the final arrivals.
CLEAR_SLACK_FT = 100.0
WIDER_FT = (150.0, 300.0)


def switch_time(at_s: float, latency_s: float) -> int:
    """``at_s + latency_s`` rounded up to the command period (a mission second)."""
    return int(math.ceil((at_s + latency_s) / COMMAND_PERIOD_S - 1e-9) * COMMAND_PERIOD_S)


@dataclass
class DrawOutcome:
    """What one draw gives.

    Attributes
    ----------
    draw : int
    flights : list
        Each UAV's final executed :class:`~planning.flight.guidance.RouteFlight`.
    plan_ids : list of numpy.ndarray
        Per UAV, per trajectory sample: 0 before the first switch, ``k`` after the switch of
        event time ``k``.
    replans : list of dict
        One per event time and UAV (the ``replans`` table's columns, less the study's).
    team_info : float
        Team information of the executed mission (final regions).
    ok : bool
        Every tolerance kept after every event by every UAV.
    """

    draw: int
    flights: list
    plan_ids: list
    replans: list
    team_info: float
    ok: bool


@dataclass(frozen=True, eq=False)
class FlyTask:
    """Executed missions with online re-planning (module docstring).

    Parameters
    ----------
    mission : planning.objective.executed.MissionRobustnessTask
        The run's missions, follower, wind, gust streams and weights.
    worlds : tuple of planning.paths.online.World
        ``worlds[0]`` the scenario's regions at 0 s, then one per event time, in order.
    events : tuple of str
        Per event time (``worlds[1:]``), what happens (``add PFR1, remove FR13``).
    latency_s : float or None
        Fixed latency, s; None: the re-plan's own wall time, rounded up.
    speed_fraction : float
        Lane airspeed of the re-planned routes, as a share of the range.
    ga : ReplanGa
        The final GA warm-started from each re-planned route (default: off,
        :mod:`planning.objective.replan_ga`).
    """

    mission: object
    worlds: tuple
    events: tuple
    latency_s: float | None = None
    speed_fraction: float = 0.7
    ga: ReplanGa = NO_GA
    _wide: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        if len(self.events) != len(self.worlds) - 1:
            raise ValueError("fly task: one event line per event time")

    # ----------------------------------------------------------------- one draw

    def fly_draw(self, resources, draw: int) -> DrawOutcome:
        """Fly draw ``draw``: the missions, re-planned at every event time (module docstring).

        The re-plans' progress is the caller's to print, from the outcome's ``replans`` rows
        (``uavplan fly`` does, per draw).
        """
        m = self.mission
        n = len(m.uav_tasks)
        w0 = self.worlds[0]
        assigned = [tuple(w0.dr_ids[k] for k in t.dr_order) for t in m.uav_tasks]
        flights = [m.fly(resources, draw, j) for j in range(n)]
        switches: list[list[tuple[int, int]]] = [[] for _ in range(n)]
        rows, history = [], []
        end_s = max(t.mission_time_s for t in m.uav_tasks)
        for k, world in enumerate(self.worlds[1:], start=1):
            if world.t_s >= end_s - COMMAND_PERIOD_S:
                break
            latency = self._first_latency()
            for _ in range(_LATENCY_TRIES):
                t_switch = switch_time(world.t_s, latency)
                wall0 = time.perf_counter()
                plans, new_assigned, ga = self._replan(world, resources, flights, assigned,
                                                       t_switch, m.routes, draw, k,
                                                       self._deadline(wall0, latency))
                wall = time.perf_counter() - wall0
                if self.latency_s is not None or wall <= latency:
                    break
                latency = switch_time(0.0, wall)
            old = flights
            routes = list(m.routes)
            for j, plan in enumerate(plans):
                if plan is None:
                    continue
                route, _escaping, position = plan
                if route is None:  # kept
                    continue
                routes[j] = splice_route(routes[j], old[j].vertex_s, t_switch, position, route)
                switches[j].append((t_switch, k))
            m = dataclasses.replace(m, routes=tuple(routes))
            flights = [m.fly(resources, draw, j) for j in range(n)]
            history.append(dict(k=k, world=world, t_switch=t_switch, latency=latency,
                                wall=wall, assigned=new_assigned,
                                escaping=[p is not None and p[1] for p in plans]))
            rows += self._replan_rows(k, world, t_switch, latency, wall, old, flights,
                                      new_assigned, plans, ga)
            assigned = new_assigned
        scores, team_info, ok = score_events(self.worlds, m.uav_tasks, flights, history,
                                             resources.terrain)
        by_key = {(s["event"], s["uav_id"]): s for s in scores}
        for r in rows:
            r.update(by_key[(r["event"], r["uav_id"])])
        plan_ids = []
        for j, f in enumerate(flights):
            t = f.trajectory["t_s"]
            ids = np.zeros(len(t), dtype=np.int32)
            for t_sw, k in switches[j]:
                ids[t >= t_sw] = k
            plan_ids.append(ids)
        return DrawOutcome(int(draw), flights, plan_ids, rows, team_info, ok)

    # ----------------------------------------------------------------- pieces

    def _first_latency(self) -> float:
        """The latency of an event's first re-plan: fixed, else 5 s, or the GA's budget.

        With the GA the re-plan's wall is about its budget: the budget rounded up to the
        command period, so that the re-plan is not run again at every 5 s up to it.
        """
        if self.latency_s is not None:
            return float(self.latency_s)
        if self.ga.on:
            return float(switch_time(0.0, self.ga.wall_s))
        return COMMAND_PERIOD_S

    def _deadline(self, wall0: float, latency: float) -> float | None:
        """When the GA of a re-plan started at ``wall0`` must end (None: no wall budget).

        :data:`_GA_SHARE` of the budget, and with the re-plan's own latency of at most that
        latency (the re-plan must end before the switch it is planned for): the rest is for
        the acceptance flights and the error of the GA's estimate of a generation's duration,
        so that one try is enough.
        """
        if not (self.ga.on and self.ga.timed):
            return None
        budget = self.ga.wall_s if self.latency_s is not None else min(self.ga.wall_s, latency)
        return wall0 + _GA_SHARE * budget

    def _replan(self, world, resources, flights, assigned, t_switch: int, routes, draw: int = 0,
                event: int = 0, deadline: float | None = None):
        """Per UAV ``(route, escaping, position)`` (None if it cannot re-plan), the DRs, the GA.

        ``routes`` are the routes being flown (``flights``' own: the mission's, spliced at
        every earlier re-plan), whose rest a UAV keeps where it still holds. With the GA on
        (:attr:`ga`), each route-engine route is handed to it
        (:func:`planning.objective.replan_ga.warm_start_event`, ``deadline`` its wall
        deadline); the third value is its :class:`~planning.objective.replan_ga.GaResult` per
        UAV.
        """
        from planning.flight.simulator import initial_state
        from planning.objective.kernel import objective_from_trajectory
        from planning.objective.weights import Weights

        m = self.mission
        arrays = world.arrays
        weights = Weights.from_settings(world.scenario.planner.weights, arrays)
        covered = np.zeros(arrays.n_dr_cells)
        states = []
        for j, (task, f) in enumerate(zip(m.uav_tasks, flights, strict=True)):
            traj = f.trajectory
            t = traj["t_s"]
            i = int(np.searchsorted(t, t_switch - 1e-6))
            if i >= len(t) or f.trajectory.diverged:  # ended (at its final point) or lost
                states.append(None)
                continue
            cut = dataclasses.replace(traj, data=traj.data[:i + 1])
            ev = objective_from_trajectory(arrays, world_task(task, world, assigned[j]),
                                           weights, cut, keep_coverage=True)
            covered = np.maximum(covered, ev.coverage)
            states.append(traj.data[i])
        done = dr_done(arrays, covered)
        open_ = {d for k, d in enumerate(world.dr_ids) if not done[k]}
        held = {d for drs in assigned for d in drs}
        now = []
        for j, task in enumerate(m.uav_tasks):
            s = states[j]
            pos = (np.asarray(task.start[:2], dtype=np.float64) if s is None
                   else np.array([s[1], s[2]]))
            left = 0.0 if s is None else max(0.0, task.mission_time_s - t_switch)
            now.append(UavNow(pos, np.asarray(task.final[:2], dtype=np.float64), left,
                              tuple(d for d in assigned[j] if d in open_)))
        popups = [d for d in world.dr_ids if d in open_ and d not in held]
        lo, hi = arrays.airspeed_range_fps
        lane_v = lo + self.speed_fraction * (hi - lo)
        agl = arrays.min_agl_ft + TERRAIN_MARGIN_FT + 20.0
        spacing = 2.0 * agl * float(arrays.tan_half[-1]) * (
            1.0 - world.scenario.planner.survey.overlap)
        centres = {d: np.asarray(arrays.dr_centers[k], dtype=np.float64)
                   for k, d in enumerate(world.dr_ids)}
        imaging = {d: float(arrays.dr_areas_ft2[k]) / (spacing * lane_v)
                   for k, d in enumerate(world.dr_ids)}
        new_assigned = reassign(now, popups, centres, imaging, float(hi))
        plans = []
        fit = {}  # per re-planned UAV: (task from its state, state, position, course)
        given_up = []
        col = {c: i for i, c in enumerate(flights[0].trajectory.columns)}
        for j, task in enumerate(m.uav_tasks):
            s = states[j]
            if s is None or now[j].left_s <= COMMAND_PERIOD_S:
                plans.append(None)
                new_assigned[j] = assigned[j]
                continue
            pos = now[j].position
            v = float(np.clip(s[col["airspeed_fps"]], lo, hi))
            course = float(s[col["heading_rad"]])
            state = initial_state(resources.flight_model, east_ft=pos[0], north_ft=pos[1],
                                  alt_ft=float(s[col["alt_ft"]]), heading_rad=course,
                                  airspeed_fps=v, wind=m.wind.mean())
            start = (float(pos[0]), float(pos[1]), float(s[col["alt_ft"]]))
            t = dataclasses.replace(task, start=start, start_heading_rad=course,
                                    start_airspeed_fps=v)
            fit[j] = (t, state, pos, course)
            if tuple(new_assigned[j]) == now[j].drs and self._still_good(
                    world, task, resources, rest_of(routes[j], flights[j].vertex_s,
                                                    t_switch, pos), state, t_switch):
                plans.append((None, False, pos))  # the old plan holds: kept as it is
                continue
            route, escaping, drs = self._fit(world, resources, covered, t_switch, task,
                                             fit[j], list(new_assigned[j]))
            given_up += [(d, j) for d in new_assigned[j] if d not in drs]
            new_assigned[j] = tuple(drs)
            plans.append((route, escaping, pos))
        for d, giver in given_up:  # to the team-mate with the most time whose route fits it
            for j in sorted(fit, key=lambda j: -now[j].left_s):
                if j == giver:
                    continue
                task = m.uav_tasks[j]
                route, escaping, drs = self._fit(world, resources, covered, t_switch, task,
                                                 fit[j], [*new_assigned[j], d], drop=False)
                if drs:
                    new_assigned[j] = tuple(drs)
                    plans[j] = (route, escaping, fit[j][2])
                    break
        new_assigned = [tuple(d) for d in new_assigned]
        ga = [GaResult() for _ in m.uav_tasks]
        if self.ga.on:
            ga = self._warm_start(world, resources, flights, routes, plans, fit, covered,
                                  t_switch, new_assigned, (draw, event, deadline))
        return plans, new_assigned, ga

    def _warm_start(self, world, resources, flights, routes, plans, fit, covered,
                    t_switch: int, assigned, when) -> list:
        """The GA after the re-plan (:func:`~planning.objective.replan_ga.warm_start_event`).

        A kept GA route replaces the UAV's plan in ``plans``; ``when`` is ``(draw, event,
        deadline)``.
        """
        from planning.objective.replan_ga import UavRest, warm_start_event

        rests = []
        for j, task in enumerate(self.mission.uav_tasks):
            if j not in fit or plans[j] is None:
                rests.append(None)
                continue
            start_task, state, pos, _course = fit[j]
            route, escaping, _pos = plans[j]
            replanned = route is not None
            if not replanned:
                route = rest_of(routes[j], flights[j].vertex_s, t_switch, pos)

            def fly(r, state=state, task=task):
                return self._fly(resources, r, state, t_switch, task)

            rests.append(UavRest(task, start_task, tuple(assigned[j]), route, fly,
                                 replanned and not escaping))
        out = warm_start_event(self.ga, world, resources, rests, covered, t_switch,
                               self.mission.turn_model, *when)
        for j, (route, _result) in enumerate(out):
            if route is not None:
                plans[j] = (route, False, plans[j][2])
        return [result for _route, result in out]

    def _fit(self, world, resources, covered, t_switch: int, task, fit, drs, *,
             drop: bool = True):
        """A route over ``drs`` from the UAV's state: ``(route, escaping, DRs kept)``.

        A route that, flown in the mean wind, misses the final point gives up its last DR and
        is fitted again (``drop``), until it ends on time or has none left; without ``drop`` a
        route ending beyond :data:`_TAKE_SHARE` of the tolerances is refused
        (``(None, False, [])``).
        """
        state = fit[1]
        flown = {}  # id(route) -> its predicted end errors: each route is flown once

        def errors(r):
            if id(r) not in flown:
                f = self._fly(resources, r, state, t_switch, task)
                flown[id(r)] = (r, _end_errors(f, task), f.trajectory)
            return flown[id(r)][1]

        def check(r):
            miss, _alt, early = errors(r)
            return miss, early

        drs = list(drs)
        while True:
            route, escaping = self._clear_route(world, resources, covered, t_switch, task, fit,
                                                drs, check, flown)
            miss, alt, early = errors(route)
            tol = task.tolerances
            if not drop:  # a DR taken on must leave the prediction's error a margin
                if miss <= _TAKE_SHARE * tol.final_horizontal_ft and (
                        alt <= _TAKE_SHARE * tol.final_alt_ft):
                    return route, escaping, drs
                return None, False, []
            if early or bool(tol.final_ok(miss, alt)):
                return route, escaping, drs
            if not drs:
                return route, escaping, drs
            drs.pop()  # the last of the order: the one the route reaches latest

    def _clear_route(self, world, resources, covered, t_switch: int, task, fit, drs, check,
                     flown):
        """The route engine's route, made again in wider worlds where it flies too close.

        The route over ``drs`` is flown from the state in the mean wind (``check``, whose
        flights ``flown`` caches by ``id(route)``: ``(route, end errors, trajectory)``); if
        that flight keeps less than :data:`CLEAR_SLACK_FT` beyond the objective's margins
        from an FR or the ROI's edge (a lane's turn about beside an FR swung 400 ft wide on
        paper-s3), the route is made again with the keep-out margin :data:`WIDER_FT` wider
        (:func:`planning.paths.online.wider`), where the UAV is outside that margin; the first
        that keeps the slack is taken, else the one keeping the most. No widening while
        escaping an FR. ``(route, escaping)``.
        """
        m = self.mission
        t, state, pos, course = fit
        best = None
        for extra in (0.0, *WIDER_FT):
            w = world if extra == 0.0 else _wider(world, extra, self._wide)
            if extra and escape_point(pos, w.fr_polygons, w.area.margin_ft) is not None:
                break
            route, escaping = replan_route(w, t, state, t_switch, pos, drs, covered,
                                           m.turn_model, resources.flight_model,
                                           resources.terrain, course_rad=course,
                                           speed_fraction=self.speed_fraction, check=check,
                                           agl_floor_ft=task.min_agl_ft + m.agl_guard_ft)
            if escaping:
                return route, escaping
            check(route)
            slack = _slack(world, task, flown[id(route)][2])
            if best is None or slack > best[0]:
                best = (slack, route, escaping)
            if slack >= CLEAR_SLACK_FT:
                break
        return best[1], best[2]

    def _fly(self, resources, route, state, t_switch: int, task):
        """``route`` flown from ``state`` at ``t_switch`` in the mean wind to the mission's end.

        A :class:`~planning.flight.guidance.RouteFlight`: the re-plan's prediction.
        """
        from planning.flight.guidance import fly_route

        m = self.mission
        arrays = resources.arrays
        n = max(1, math.ceil(task.mission_time_s - t_switch - 1e-9))
        return fly_route(resources.flight_model, route, east_ft=0.0, north_ft=0.0, alt_ft=0.0,
                         heading_rad=0.0, airspeed_fps=float(m.airspeed_range_fps[0]),
                         duration_s=n, heights_ft=arrays.heights_ft, cell_ft=arrays.cell_ft,
                         airspeed_range_fps=tuple(m.airspeed_range_fps),
                         loiter_radius_ft=m.loiter_radius_ft, capture_ft=m.capture_ft,
                         lookahead_s=m.pursuit_s[0],
                         lead_s=m.pursuit_s[1], state=state, t0_s=int(t_switch),
                         wind=m.wind.mean())

    def _still_good(self, world, task, resources, rest, state, t_switch: int) -> bool:
        """Whether the old plan's rest holds.

        Flown from ``state`` in the mean wind, it keeps out of ``world``'s FRs and ends on
        its final point (as the mission ends: :meth:`~planning.objective.executed.
        MissionRobustnessTask.ended`).
        """
        from planning.objective.kernel import sample_regions

        tr = self.mission.ended(self._fly(resources, rest, state, t_switch, task),
                                task).trajectory
        if tr.diverged:
            return False
        _dr, fr = sample_regions(world.arrays, tr["east_ft"], tr["north_ft"])
        end = np.hypot(tr["east_ft"][-1] - task.final[0], tr["north_ft"][-1] - task.final[1])
        return bool((fr < 0).all() and end <= task.tolerances.final_horizontal_ft)

    def _replan_rows(self, k, world, t_switch, latency, wall, old, new, assigned, plans, ga):
        """The ``replans`` rows of one event time: information of the old rest and the new.

        ``ga``: per UAV, its :class:`~planning.objective.replan_ga.GaResult`.
        """
        from planning.objective.kernel import objective_from_trajectory
        from planning.objective.team import combine_team
        from planning.objective.weights import Weights

        m = self.mission
        arrays = world.arrays
        weights = Weights.from_settings(world.scenario.planner.weights, arrays)

        def evals(flights):
            return [objective_from_trajectory(arrays, world_task(t, world, assigned[j]),
                                              weights, f.trajectory, keep_coverage=True)
                    for j, (t, f) in enumerate(zip(m.uav_tasks, flights, strict=True))]

        ev_old, ev_new = evals(old), evals(new)
        team_old = combine_team(arrays, ev_old, weights).info
        team_new = combine_team(arrays, ev_new, weights).info
        rows = []
        for j, task in enumerate(m.uav_tasks):
            rows.append({
                "event": k, "events": self.events[k - 1], "uav_id": task.uav_id,
                "at_s": world.t_s, "latency_s": float(latency), "t0_s": float(t_switch),
                "wall_s": float(wall),
                "replanned": plans[j] is not None and plans[j][0] is not None,
                "escaping": bool(plans[j] is not None and plans[j][1]),
                "drs": ",".join(assigned[j]),
                "info_old": float(ev_old[j].components.info),
                "info_new": float(ev_new[j].components.info),
                "old_forbidden_s": float(ev_old[j].forbidden_s),
                "team_info_old": float(team_old), "team_info_new": float(team_new),
                **ga[j].row()})
        return rows


def _end_errors(f, task) -> tuple[float, float, bool]:
    """``(horizontal, altitude error at the end, arrived early)`` of the predicted flight ``f``.

    Early: the route's end was reached more than a command period before the mission's.
    """
    tr = f.trajectory
    if tr.diverged:
        return math.inf, math.inf, False
    early = bool(f.arrived and f.vertex_s[-1] < task.mission_time_s - COMMAND_PERIOD_S)
    return (float(np.hypot(tr["east_ft"][-1] - task.final[0],
                           tr["north_ft"][-1] - task.final[1])),
            float(abs(tr["alt_ft"][-1] - task.final[2])), early)


def _wider(world, extra_ft: float, cache: dict):
    """:func:`planning.paths.online.wider`, once per world and width (``cache``)."""
    key = (id(world), float(extra_ft))
    if key not in cache:
        cache[key] = (world, wider(world, extra_ft))  # the world kept: its id stays its own
    return cache[key][1]


def _slack(world, task, tr) -> float:
    """Least slack, ft, of a predicted track beyond the objective's FR and ROI-edge margins.

    The signed clearance to ``world``'s FR polygons less ``regions.fr_margin_ft``, and the
    least distance to the ROI's edge (the start's and final point's discs excepted, as the
    objective has them) less ``roi.edge_margin_ft``; -inf for a diverged flight.
    """
    from planning.objective.clearance import edge_clearance_ft, fr_clearance_ft

    if tr.diverged:
        return -math.inf
    arrays = world.arrays
    e, n = tr["east_ft"], tr["north_ft"]
    roi = world.scenario.roi
    edge_m = float(arrays.edge_margin_ft)
    return float(min(fr_clearance_ft(e, n, world.fr_polygons) - float(arrays.fr_margin_ft),
                     edge_clearance_ft(e, n, (roi.width_ft, roi.height_ft), task.start,
                                       task.final, edge_m) - edge_m))
