"""Re-fly a plan's waypoint missions through a waypoint follower under gust draws (SPEC §14).

The robustness study (:mod:`orchestrator.robustness`) flies a plan as an autopilot flies it:
each UAV's exported waypoint mission (:mod:`results.export`, timed in the mean wind) flown by
:func:`planning.flight.l1.fly_l1` on the 6-DOF and autopilot, in the mean wind and Dryden gusts;
each mission ends at the first pass of its final point within the tolerances
(:func:`ended_at_final`), and each flight is scored by the objective as the planner scores its
paths
(:func:`planning.objective.kernel.objective_from_trajectory`) and the draw's row is
:func:`planning.objective.robustness.draw_row`'s, so the study's figures are the open-loop
study's (:class:`RobustnessTask`: each UAV's planned commands re-flown open loop, ``--open-loop``),
flown closed loop on position.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MissionRobustnessTask", "MissionStart", "RobustnessTask", "ended_at_final"]

#: The first pass of the final point is looked for from this many seconds before the follower
#: took it as reached (its projection leads the aircraft by ``lead_s``, 2 s in the missions).
PASS_LOOKBACK_S = 5.0


def ended_at_final(flight, task):
    """``flight`` ended where it first passes its final point within the tolerances.

    A mission ends at its final point (SPEC §7: the path ends there, within the UAV's mission
    time): an aircraft that reaches it early, at the slowest airspeed and still ahead of time in
    a lasting gust, has finished its mission there. It cannot wait within the tolerance instead:
    its tightest circle at that airspeed (228 ft on paper-s1-wind) is wider than the 200 ft the
    tolerance allows, so a UAV 5 s early ended a chord of that circle away. The pass is the
    closest approach to the final point's ground position after the follower took the last
    waypoint as reached (from :data:`PASS_LOOKBACK_S` before it); if the aircraft is then
    within the final tolerances (horizontal and altitude, :class:`~planning.objective.task.
    Tolerances`) before the mission time, the trajectory ends at that sample, else it is flown
    on to the mission time as before.

    Parameters
    ----------
    flight : planning.flight.guidance.RouteFlight
        A mission flown to its mission time (its last waypoint the final point).
    task : planning.objective.task.UavTask
        Final point, tolerances and mission time.

    Returns
    -------
    planning.flight.guidance.RouteFlight
        ``flight`` itself, or a copy whose trajectory stops at the pass (commands unchanged).
    """
    tr = flight.trajectory
    t_arr = float(flight.vertex_s[-1])
    if not flight.arrived or not math.isfinite(t_arr) or tr.diverged or len(tr.data) < 2:
        return flight
    t = tr["t_s"]
    d = np.hypot(tr["east_ft"] - task.final[0], tr["north_ft"] - task.final[1])
    i0 = int(np.searchsorted(t, t_arr - PASS_LOOKBACK_S))
    i1 = int(np.searchsorted(t, t_arr))  # >= i0: t is sorted
    rising = np.flatnonzero(np.diff(d[i1:]) > 0.0)
    if not len(rising):
        return flight
    j = i1 + int(rising[0])
    i = i0 + int(np.argmin(d[i0:j + 1]))
    alt_err = abs(float(tr["alt_ft"][i]) - task.final[2])
    if t[i] >= task.mission_time_s - 1e-9 or not bool(task.tolerances.final_ok(d[i], alt_err)):
        return flight
    return dataclasses.replace(flight, trajectory=dataclasses.replace(tr, data=tr.data[:i + 1]))


class _GustDraws:
    """What both gust studies share: a draw's noise streams and the pool's ``evaluate``.

    A subclass has ``entropy`` and ``spawn_key`` and flies one draw in ``fly_draw``; its
    "genomes" are draw numbers, so a draw is the same whichever evaluator flies it.
    """

    def generator(self, draw: int, uav: int) -> np.random.Generator:
        """The white-noise Generator of UAV ``uav`` in draw ``draw``."""
        from planning.objective.robustness import gust_generator

        return gust_generator(self.entropy, self.spawn_key, draw, uav)

    def evaluate(self, resources, genomes: np.ndarray):
        """Rows of the draws whose numbers are ``genomes[:, 0]``."""
        from planning.ga.engine import Evaluations

        draws = np.asarray(genomes).reshape(len(genomes), -1)[:, 0]
        return Evaluations(np.stack([self.fly_draw(resources, int(d)) for d in draws]))


@dataclass(frozen=True)
class MissionStart:
    """A UAV's start and the length of its flight.

    Parameters
    ----------
    east_ft, north_ft, alt_ft, heading_rad, airspeed_fps : float
        Trimmed level flight at the start.
    duration_s : int
        Seconds flown (the mission time, rounded up).
    """

    east_ft: float
    north_ft: float
    alt_ft: float
    heading_rad: float
    airspeed_fps: float
    duration_s: int


@dataclass(frozen=True, eq=False)
class MissionRobustnessTask(_GustDraws):
    """Gust draws of the waypoint missions flown by a waypoint follower (module docstring).

    Draw ``d`` of UAV ``j`` takes its white noise from ``SeedSequence(entropy,
    spawn_key=(*spawn_key, d, j))``, the open-loop study's streams.

    Parameters
    ----------
    uav_tasks : tuple of UavTask
        The UAVs, in scenario order.
    routes : tuple of planning.flight.guidance.Route
        Each UAV's mission (:func:`results.export.check.mission_route`).
    starts : tuple of MissionStart
    turn_model : planning.paths.final.kinematics.TurnModel
        The calibrated turn model (the follower's anticipation).
    airspeed_range_fps : tuple of float
    loiter_radius_ft : float
        Circle after the last waypoint.
    wind : planning.flight.wind.Wind
        Mean wind and gust level.
    entropy : int
    spawn_key : tuple of int
    forbidden : tuple of numpy.ndarray
        FR polygons, for the FR clearance.
    weights : Weights
    follower : {"pursuit", "l1"}
        :func:`planning.flight.guidance.fly_route` (carrot and lead ``pursuit_s``) or
        :func:`planning.flight.l1.fly_l1`.
    pursuit_s : tuple of float
        The pursuit follower's carrot and lead seconds (the export check's).
    capture_ft : float
        The last waypoint counts as reached this far before it (the followers' ``capture_ft``):
        0, so that a required time of arrival flies to the final point itself — with the
        default capture (a second at the top speed) and the follower's lead the aircraft
        turned onto its circle some 3 s and 150 ft early, and ended a circle's radius away.
    agl_guard_ft : float
        The autopilot's terrain floor above each UAV's lowest AGL on its routes
        (:meth:`planning.flight.guidance.Route.above`): the missions carry it already, and
        routes re-planned online (:mod:`planning.objective.replan`) get it too.
    end_at_final : bool
        A mission ends where it first passes its final point within the tolerances
        (:func:`ended_at_final`); False: every flight is flown on to the mission time,
        circling the final point after an early arrival (the rule before, for comparison).

    Raises
    ------
    ValueError
        If the UAVs, routes and starts disagree in number.
    """

    uav_tasks: tuple
    routes: tuple
    starts: tuple
    turn_model: object
    airspeed_range_fps: tuple
    loiter_radius_ft: float
    wind: object
    entropy: int
    spawn_key: tuple
    forbidden: tuple
    weights: object
    follower: str = "pursuit"
    pursuit_s: tuple = (2.0, 2.0)
    capture_ft: float = 0.0
    agl_guard_ft: float = 0.0
    end_at_final: bool = True

    def __post_init__(self):
        n = len(self.uav_tasks)
        if not n or len(self.routes) != n or len(self.starts) != n:
            raise ValueError("mission robustness: one route and start per UAV, at least one")

    def fly(self, resources, draw: int, uav: int, duration_s: int | None = None):
        """The flight (a :class:`~planning.flight.guidance.RouteFlight`) of one UAV, one draw.

        Flown for the mission time (or ``duration_s``), then ended at the final point's pass
        where :attr:`end_at_final` (:meth:`ended`).
        """
        from planning.flight.guidance import fly_route
        from planning.flight.l1 import fly_l1
        from planning.flight.simulator import DEFAULT_STEPS_PER_SECOND

        s = self.starts[uav]
        n = s.duration_s if duration_s is None else int(duration_s)
        noise = self.wind.noise(self.generator(draw, uav), n, DEFAULT_STEPS_PER_SECOND)
        arrays = resources.arrays
        kw = dict(east_ft=s.east_ft, north_ft=s.north_ft, alt_ft=s.alt_ft,
                  heading_rad=s.heading_rad, airspeed_fps=s.airspeed_fps, duration_s=n,
                  heights_ft=arrays.heights_ft, cell_ft=arrays.cell_ft,
                  airspeed_range_fps=tuple(self.airspeed_range_fps),
                  loiter_radius_ft=self.loiter_radius_ft, capture_ft=self.capture_ft,
                  wind=self.wind, gust_noise=noise)
        if self.follower == "l1":
            flight = fly_l1(resources.flight_model, self.routes[uav], self.turn_model, **kw)
        else:
            flight = fly_route(resources.flight_model, self.routes[uav],
                               lookahead_s=self.pursuit_s[0], lead_s=self.pursuit_s[1], **kw)
        return self.ended(flight, self.uav_tasks[uav]) if duration_s is None else flight

    def ended(self, flight, task):
        """``flight`` of ``task`` ended at its final point's pass (where :attr:`end_at_final`)."""
        return ended_at_final(flight, task) if self.end_at_final else flight

    def fly_draw(self, resources, draw: int) -> np.ndarray:
        """One draw's row (:func:`planning.objective.robustness.draw_row`)."""
        from planning.objective.kernel import objective_from_trajectory
        from planning.objective.robustness import score_draw

        flown = []
        for j, task in enumerate(self.uav_tasks):
            traj = self.fly(resources, draw, j).trajectory
            flown.append((objective_from_trajectory(resources.arrays, task, self.weights, traj,
                                                    keep_coverage=True), traj))
        return score_draw(resources.arrays, self.uav_tasks, flown, self.forbidden,
                          self.weights)

    def warm_up(self, resources) -> None:
        """Compile (or load) the follower's kernel with a short flight of the first UAV."""
        self.fly(resources, 0, 0, duration_s=5)


@dataclass(frozen=True, eq=False)
class RobustnessTask(_GustDraws):
    """Re-fly a plan under gust realisations: one row of figures per draw (SPEC §13).

    Draw ``d`` flies every UAV's commands in ``wind`` (mean wind and gust level), UAV ``j``'s
    white noise from ``SeedSequence(entropy, spawn_key=(*spawn_key, d, j))``: a draw is the
    same whichever evaluator flies it and however the draws are chunked.

    Parameters
    ----------
    uav_tasks : tuple of UavTask
        The UAVs, in scenario order.
    commands : tuple of Commands
        Each UAV's planned commands (course, airspeed, altitude).
    wind : planning.flight.wind.Wind
        Mean wind and gust level of the re-flights.
    entropy : int
        Entropy of the run's seed sequence (``SeedSequence(run seed).entropy``).
    spawn_key : tuple of int
        The gust streams' place in the run's spawn tree (:mod:`orchestrator.streams`).
    forbidden : tuple of numpy.ndarray
        FR polygons, for the FR clearance.
    weights : Weights
        Whatever weights (only the components are read).

    Raises
    ------
    ValueError
        If the UAVs and commands disagree in number.
    """

    uav_tasks: tuple
    commands: tuple
    wind: object
    entropy: int
    spawn_key: tuple
    forbidden: tuple
    weights: object

    def __post_init__(self):
        if len(self.uav_tasks) != len(self.commands) or not self.uav_tasks:
            raise ValueError("robustness: one Commands per UAV task, at least one")

    def fly_draw(self, resources, draw: int) -> np.ndarray:
        """One draw's row (:func:`planning.objective.robustness.draw_row`)."""
        from planning.flight.simulator import DEFAULT_STEPS_PER_SECOND
        from planning.objective.robustness import score_draw

        flown = []
        for j, (task, cmd) in enumerate(zip(self.uav_tasks, self.commands, strict=True)):
            noise = self.wind.noise(self.generator(draw, j), cmd.heading_cmd_rad.size,
                                    DEFAULT_STEPS_PER_SECOND)
            flown.append(resources.objective.evaluate_flight(
                task, cmd, self.weights, keep_coverage=True, wind=self.wind, gust_noise=noise))
        return score_draw(resources.arrays, self.uav_tasks, flown, self.forbidden,
                          self.weights)

    def warm_up(self, resources) -> None:
        """Compile (or load) the kernels with one short flight of the first UAV."""
        from planning.flight.simulator import DEFAULT_STEPS_PER_SECOND
        from planning.objective.clearance import fr_clearance_ft
        from planning.objective.task import Commands

        task, cmd = self.uav_tasks[0], self.commands[0]
        short = Commands(cmd.heading_cmd_rad[:5], cmd.airspeed_cmd_fps[:1], cmd.alt_cmd_ft[:1])
        noise = self.wind.noise(self.generator(0, 0), 5, DEFAULT_STEPS_PER_SECOND)
        _ev, traj = resources.objective.evaluate_flight(task, short, self.weights,
                                                        wind=self.wind, gust_noise=noise)
        fr_clearance_ft(traj["east_ft"], traj["north_ft"], self.forbidden)
