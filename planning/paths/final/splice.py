"""Replace a stretch of a path by a planned one that rejoins the parent in place and in time.

Every re-routing operator of the final stage (PFFR, PTDR, SRDR, RIDR, PTFP) does the same thing
with different geometry: from the parent's *flown* state at second ``t0`` (§5.5.3: the heading
command, not the heading, at the mutation point — the aircraft lags), fly through some points and
reach the parent's own position at second ``rejoin``, so that the rest of the path "stays as it
was" (§5.5.2) — arriving along the parent's course there, through a lead-in point behind it, so the
parent's commands that follow need no turn. Heading commands are time-indexed, so arriving late or
early would shift everything after the stretch; :func:`splice` therefore also sets the stretch's
airspeed so the predicted arrival is at ``rejoin``, within the commandable range. The prediction is
the kinematic model of :mod:`planning.paths.final.kinematics`; the evaluators' re-simulation then
tells how well it worked, and the next application of the operators corrects what is left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.flight.commands import COMMAND_PERIOD_S
from planning.paths.final.chromosome import continuous
from planning.paths.final.kinematics import Steering, steer
from planning.paths.final.problem import FinalProblem
from planning.paths.final.summary import FlightSummary

__all__ = ["LEAD_IN", "Splice", "splice", "write_speed"]

#: The stretch reaches the rejoin point along the parent's course from this many turn radii.
LEAD_IN = 1.5


@dataclass(frozen=True)
class Splice:
    """A planned stretch written into a genome.

    Attributes
    ----------
    genome : numpy.ndarray
        The new genome (float64; the caller repairs it).
    t0, t1 : int
        The commands of seconds ``[t0, t1)`` were replaced.
    steering : Steering
        The predicted track of the stretch.
    speed_fps : float
        Airspeed commanded over the stretch.
    arrive_s : int or None
        The second the stretch was to arrive at (the rejoin second it ended up with).
    late_s : float
        Predicted arrival minus ``arrive_s`` (0 without a requested arrival).
    """

    genome: np.ndarray
    t0: int
    t1: int
    steering: Steering
    speed_fps: float
    arrive_s: int | None
    late_s: float

    @property
    def on_time(self) -> bool:
        """Whether the predicted arrival is within 2 s of the requested one."""
        return abs(self.late_s) <= 2


def write_speed(genome: np.ndarray, problem: FinalProblem, t0: int, t1: int,
                speed_fps: float) -> None:
    """Set the airspeed commands of the 5 s blocks overlapping ``[t0, t1)``, in place."""
    v = problem.layout.airspeed(genome)
    b0 = max(0, t0 // COMMAND_PERIOD_S)
    b1 = min(len(v), -(-t1 // COMMAND_PERIOD_S))
    lo, hi = problem.layout.airspeed_fps
    v[b0:b1] = min(max(speed_fps, lo), hi)


def splice(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem, t0: int,
           via, rejoin: int | None = None, *, arrive_s: int | None = None,
           speed_fps: float | None = None, rejoin_limit: int | None = None) -> Splice | None:
    """Plan ``t0 -> via -> (parent at rejoin)`` and write it into a copy of ``genome``.

    Parameters
    ----------
    genome : numpy.ndarray
        The parent's genome.
    summary : FlightSummary
        The parent's flown path.
    problem : FinalProblem
    t0 : int
        First second replaced (the parent's flown state there is the start).
    via : array_like
        ``(k, 2)`` points to fly through, in order (may be empty).
    rejoin : int, optional
        Second at which the new stretch reaches the parent's position again; the parent's
        commands from there on are kept. Without it the stretch ends at ``via[-1]``.
    arrive_s : int, optional
        Requested arrival second at the end of the stretch (default ``rejoin``); the airspeed
        is chosen so the prediction arrives then, if the commandable range allows.
    speed_fps : float, optional
        Fixed airspeed instead (no time matching).
    rejoin_limit : int, optional
        If the stretch would arrive late even at the top airspeed, it may rejoin the parent
        later, up to this second: the parent's track between the two rejoin points is cut
        short (flown straight, around FRs), which gives the time back. If it would arrive
        early even at the lowest airspeed, it rejoins where the parent is when it arrives.

    Returns
    -------
    Splice or None
        ``None`` when the stretch cannot be planned (no second left, or the prediction never
        reaches its end).
    """
    layout = problem.layout
    n = layout.n_steps
    t0 = int(max(0, min(t0, n - 1)))
    via = np.asarray(via, dtype=np.float64).reshape(-1, 2)
    if rejoin is None:
        got = _plan(summary, problem, t0, via, None, arrive_s, speed_fps)
        return None if got is None else _write(genome, problem, t0, *got, arrive_s)
    rejoin = int(min(rejoin, len(summary) - 1, n))
    if rejoin <= t0:
        return None
    limit = rejoin if rejoin_limit is None else int(max(rejoin, min(rejoin_limit,
                                                                    len(summary) - 1, n)))
    start = via[-1] if len(via) else summary.position(t0)
    best = None
    for _ in range(5):
        found = _aligned_rejoin(summary, problem, start, rejoin, limit)
        if found is None:
            break
        r, bridge = found
        got = _plan(summary, problem, t0, np.vstack([via, bridge]), r, None, speed_fps)
        if got is not None:
            late = t0 + got[0].seconds - r
            if best is None or abs(late) < abs(best[2]):
                best = (got, r, late)
            if abs(late) <= 2:
                break
            # late: rejoin later (cut the parent's track short); early: where the parent is
            # when the stretch arrives
            rejoin = r + max(2, int(np.ceil(1.5 * late))) if late > 0 else max(
                t0 + 1, r + int(np.floor(late)))
        else:
            rejoin = r + 6  # could not follow the turns into it: rejoin later
        if rejoin > limit:
            break
    if best is None:
        return None
    (st, speed), r, _ = best
    return _write(genome, problem, t0, st, speed, r)


def _aligned_rejoin(summary, problem, start, r0: int, limit: int):
    """``(rejoin, bridge)``: the first rejoin second from ``r0`` reached along its course.

    The bridge is the FR-free polyline from ``start`` to the parent's position at the rejoin
    second (its inner points); the rejoin is accepted when the bridge's last leg points within
    45° of the parent's course there, else the best one up to ``limit`` is taken. ``None`` if
    no rejoin point can be reached.
    """
    det = problem.detours
    best, best_angle = None, np.inf
    for r in range(r0, limit + 1, 3):
        p = summary.position(r)
        if not det.inside_box(p) or det.blocked(p):
            continue
        if det.segment_free(start, p):
            path = np.vstack([start, p])
        else:
            path = det.path(start, p)
            if path is None:
                continue
        leg = path[-1] - path[-2]
        c = float(summary.course[r])
        angle = abs(np.arctan2(np.sin(np.arctan2(leg[0], leg[1]) - c),
                               np.cos(np.arctan2(leg[0], leg[1]) - c)))
        if angle < best_angle:
            best, best_angle = (r, path[1:-1]), angle
        if angle <= np.pi / 4:
            break
    return best


def _plan(summary, problem, t0, via, rejoin, arrive_s, speed_fps):
    """Steer ``t0 -> via -> rejoin`` and match the arrival time; ``(steering, speed)``."""
    layout = problem.layout
    n = layout.n_steps
    points = [via]
    if rejoin is not None:
        points.append(_lead_in(summary, problem, rejoin))
        points.append(summary.track(rejoin, rejoin))
    poly = np.vstack([summary.track(t0, t0), *points])
    if len(poly) < 2:
        return None
    arrive = rejoin if arrive_s is None else arrive_s
    start = problem.state_at(summary, t0)
    lo, hi = layout.airspeed_fps
    budget = 3 * (n - t0)  # planning may run past the end; only [t0, n) is written
    if speed_fps is not None:
        speed = float(speed_fps)
        st = steer(problem.turn, start, poly, speed, budget, wind_fps=problem.wind_fps)
    else:
        speed = float(min(max(start.speed, lo), hi))
        st = steer(problem.turn, start, poly, speed, budget, wind_fps=problem.wind_fps)
        if arrive is not None and st.arrived and st.seconds > 0:
            for _ in range(2):  # time matching: scale the speed to the predicted length
                want = max(1, arrive - t0)
                new = float(min(max(speed * st.seconds / want, lo), hi))
                if abs(new - speed) < 0.5:
                    break
                trial = steer(problem.turn, start, poly, new, budget,
                              wind_fps=problem.wind_fps)
                if not trial.arrived:  # too fast to follow the turns: keep the slower one
                    break
                speed, st = new, trial
    if not st.arrived or st.seconds == 0:
        return None
    return st, speed


def _lead_in(summary, problem, rejoin: int) -> np.ndarray:
    """A point behind the rejoin point along the parent's course there (``(0 or 1, 2)``).

    Flying through it first makes the stretch arrive on the parent's course, so the parent's
    commands that follow do not start with a turn (a U-turn would shift all the rest). It is
    ``LEAD_IN`` turn radii back, or less where that point or its leg is not clear.
    """
    p = summary.position(rejoin)
    c = float(summary.course[rejoin])
    back = np.array([np.sin(c), np.cos(c)])
    det = problem.detours
    for f in (LEAD_IN, 0.5 * LEAD_IN):
        q = p - f * problem.turn_radius_ft(float(summary.airspeed[rejoin])) * back
        if det.inside_box(q) and not det.blocked(q) and det.segment_free(q, p):
            return q[None]
    return np.zeros((0, 2))


def _write(genome, problem, t0, st, speed, arrive) -> Splice:
    layout = problem.layout
    n = layout.n_steps
    g = np.array(genome, dtype=np.float64)
    h = layout.heading(g)
    t1 = min(n, t0 + st.seconds)
    h[t0:t1] = st.headings[:t1 - t0]
    continuous(h, t0)
    write_speed(g, problem, t0, t1, speed)
    late = 0.0 if arrive is None else float(t0 + st.seconds - arrive)
    return Splice(g, t0, t1, st, speed, arrive, late)
