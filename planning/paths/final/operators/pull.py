"""PTDR, PTDR2 and SRDR: bring the path to the DRs it should visit (§5.5.3, §5.5.4, SPEC §7).

PTDR (pull to DR, eq. 9-10)
    For an assigned DR the parent does not visit, the point of its path closest to the DR's
    centre (in the part of the path between the visits of the DRs before and after it in the
    order) at distance ``dist``; ``floor(dist / V)`` headings are changed (eq. 9), starting
    ``floor((r_min |chi_c - chi_cmd| + dist) / V)`` seconds before the closest point (eq. 10;
    ``chi_c`` the bearing from the closest point to the centre, ``chi_cmd`` the *heading
    command* there, §5.5.3). The new stretch flies through the centre (around FRs) and rejoins
    the parent's path as far after the closest point as it started before it.
PTDR2 (pull to DR 2)
    On leaving a DR, turn the next ``K`` (2..4) heading commands toward the next DR of the
    order (from the first command when the next DR is the first one). "Toward" has two
    readings and the kinematic model chooses between them: the DR's bearing from where the
    turn starts (the paper's), or its bearing from where the parent's path passes it closest —
    the K headings shift the rest of the path (which keeps the parent's headings) along that
    direction, so it is the one that brings a path already pointing roughly at the DR, but
    bending past it later, nearer. ``K`` starts at the seconds the aircraft needs to turn that
    far at its turn rate (at least 2: one second's command barely moves the aircraft) and goes
    up to 4; the K headings point along the aim or, turning harder the same way, up to 1.6 rad
    past it. The choice is the one with the closest predicted approach; if none is predicted
    to bring the path nearer, PTDR2 leaves it. Only a next DR the path still approaches
    afterwards (its closest approach comes later) is a candidate: turning toward a DR already
    passed cannot bring the path nearer.
SRDR (steer to the next DR; the paper's thrDR is not defined, SPEC §7 defines it)
    While the next DR of the order is not yet visited, the path is *wandering* as soon as its
    distance to that DR exceeds thrDR, the straight-line distance it can fly (at the top
    commandable airspeed) in the time left for that leg — until the second the seed path
    reached the DR (the problem's schedule). From the first wandering second, SRDR replaces the
    stretch by a direct course to the DR's centre (around FRs), rejoining the parent after it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planning.paths.final.chromosome import continuous, repair
from planning.paths.final.kinematics import fly
from planning.paths.final.operators.common import bearing, unchanged, visit_window
from planning.paths.final.problem import FinalProblem
from planning.paths.final.splice import splice
from planning.paths.final.summary import KIND_DR, FlightSummary

__all__ = ["ptdr", "ptdr2", "srdr", "wandering"]

_LEADS = (0.0, 0.4, 0.8, 1.2, 1.6)  # PTDR2: extra turn past the bearing to the next DR [rad]


def _through(problem: FinalProblem, p, centre, q) -> np.ndarray | None:
    """FR-free via points from ``p`` through ``centre`` to ``q`` (both legs), or ``None``."""
    det = problem.detours
    a = det.path(p, centre)
    b = det.path(centre, q)
    if a is None or b is None:
        return None
    return np.vstack([a[1:], b[1:-1]])


def _rejoin(summary: FlightSummary, problem: FinalProblem, t: int, hi: int) -> int:
    det = problem.detours
    for r in range(t, min(hi, len(summary) - 1) + 1):
        p = summary.position(r)
        if det.inside_box(p) and not det.blocked(p):
            return r
    return -1


def ptdr(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator, target: int | None = None) -> np.ndarray:
    """Pull the path through one assigned DR it misses (module docstring).

    ``target`` picks the DR (its position in the order); by default one of the missed DRs,
    the nearer ones more likely.
    """
    order = problem.task.dr_order
    missed = [j for j, k in enumerate(order) if not summary.dr_visited[k]]
    if target is not None:
        missed = [j for j in missed if j == target]
    if not missed or summary.crashed:
        return unchanged(genome)
    closest = []
    for j in missed:
        lo, hi = visit_window(summary, problem, j)
        track = summary.track(lo, hi)
        d = np.hypot(*(track - problem.arrays.dr_centers[order[j]]).T)
        closest.append((lo + int(np.argmin(d)), float(d.min()), lo, hi))
    w = np.array([1.0 / max(c[1], 1.0) for c in closest])
    pick = int(rng.choice(len(missed), p=w / w.sum()))
    j, (t_c, dist, lo, hi) = missed[pick], closest[pick]
    centre = problem.arrays.dr_centers[order[j]]
    v = max(float(summary.airspeed[t_c]), 1.0)
    n_headings = math.floor(dist / v)  # eq. 9
    chi_c = bearing(summary.position(t_c), centre)
    chi_cmd = float(problem.layout.heading(genome)[min(t_c, problem.layout.n_steps - 1)])
    back = math.floor((problem.turn_radius_ft(v) * abs(math.remainder(chi_c - chi_cmd,
                                                                      2 * math.pi))
                       + dist) / v)  # eq. 10
    t0 = max(lo, t_c - back)
    r = _rejoin(summary, problem, t_c + max(n_headings, t_c - t0), hi)
    if r < 0 or r <= t0:
        return unchanged(genome)
    via = _through(problem, summary.position(t0), centre, summary.position(r))
    if via is None:
        return unchanged(genome)
    cut = splice(genome, summary, problem, t0, via, rejoin=r, rejoin_limit=hi)
    if cut is None:
        return unchanged(genome)
    return repair(cut.genome, problem.layout, summary, problem.terrain)


def ptdr2(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
          rng: np.random.Generator, target: int | None = None) -> np.ndarray:
    """Turn the first headings after leaving a DR toward the next DR (module docstring).

    ``target`` picks the next DR (its position in the order); by default one of the missed
    DRs that follow a DR the path enters (or the first DR), at random.
    """
    order = problem.task.dr_order
    if not order or summary.crashed:
        return unchanged(genome)
    candidates = []  # (first command to turn, next DR, its position in the order)
    if not summary.dr_visited[order[0]]:
        candidates.append((0, order[0], 0))
    for j, (a, b) in enumerate(itertools.pairwise(order), start=1):
        seg = summary.segments_of(KIND_DR, int(a))
        if len(seg) and not summary.dr_visited[b]:
            candidates.append((int(seg[-1, 3]) + 1, b, j))
    track = summary.track()
    candidates = [(t, k) for t, k, j in candidates if t < problem.layout.n_steps
                  and (target is None or j == target)
                  and _closest_after(track, problem.arrays.dr_centers[k], t)]
    if not candidates:
        return unchanged(genome)
    t, k = candidates[int(rng.integers(len(candidates)))]
    layout = problem.layout
    g = np.array(genome, dtype=np.float64)
    h = layout.heading(g)
    centre = problem.arrays.dr_centers[k]
    want = bearing(summary.position(t), centre)
    ref = float(h[t - 1]) if t > 0 else layout.start_heading_rad
    rate = problem.turn.at(float(summary.airspeed[t]))[1]
    # the K that brings the predicted track nearest the DR (K from the turn needed and up)
    t_near = int(np.argmin(np.hypot(*(track - centre).T)))
    horizon = min(layout.n_steps, t_near + 30)
    start = problem.state_at(summary, t)
    speeds = np.repeat(layout.airspeed(g), 5)[t:horizon]
    base = _nearest(problem, start, h[t:horizon], speeds, centre)
    # "toward the next DR": its bearing from here (the paper's reading), or from where the
    # path passes it, the direction the K headings shift the rest of the path most toward it
    aims = [want]
    if float(np.hypot(*(track[t_near] - centre))) > 1.0:
        aims.append(bearing(track[t_near], centre))
    best, choice = base - 1.0, None
    for aim in aims:
        toward = ref + math.remainder(aim - ref, 2 * math.pi)
        turn = math.remainder(aim - float(h[t]), 2 * math.pi)
        side = math.copysign(1.0, turn)
        least = int(min(4, max(2, math.ceil(abs(turn) / rate))))
        for n_turn in range(least, 5):
            for lead in _LEADS:  # toward the DR, or turning harder the same way
                cmds = np.array(h[t:horizon], dtype=np.float64)
                cmds[:n_turn] = toward + side * lead
                d = _nearest(problem, start, cmds, speeds, centre)
                if d < best:
                    best, choice = d, (n_turn, toward + side * lead)
    if choice is None:
        return unchanged(genome)
    h[t:t + choice[0]] = choice[1]
    continuous(h, t, ref)
    return repair(g, layout, summary, problem.terrain)


def _nearest(problem: FinalProblem, start, headings, speeds, centre) -> float:
    """Closest approach to ``centre`` of the predicted track of ``headings``."""
    track, _ = fly(problem.turn, start, headings, speeds[:len(headings)],
                   wind_fps=problem.wind_fps)
    return float(np.hypot(*(track - centre).T).min())


def _closest_after(track: np.ndarray, centre, t: int) -> bool:
    """Whether the path comes closest to ``centre`` at or after second ``t``."""
    return int(np.argmin(np.hypot(*(track - centre).T))) >= t


def wandering(summary: FlightSummary, problem: FinalProblem) -> tuple[int, int] | None:
    """``(second, position in the order)`` of the first wandering second, or ``None``.

    SRDR's trigger (module docstring): the distance to the next unvisited DR of the order
    exceeds thrDR, the straight-line distance flyable at the top airspeed before the seed
    path's arrival time at that DR.
    """
    order = problem.task.dr_order
    v_hi = problem.layout.airspeed_fps[1]
    track = summary.track()
    for j, k in enumerate(order):
        if summary.dr_visited[k]:
            continue
        lo, _ = visit_window(summary, problem, j)
        due = int(problem.schedule_s[j])
        if due <= lo:
            continue
        t = np.arange(lo, min(due, len(track) - 1) + 1)
        d = np.hypot(*(track[t] - problem.arrays.dr_centers[k]).T)
        thr = v_hi * (due - t) + problem.arrays.dr_radius_ft[k]
        bad = np.flatnonzero(d > thr)
        if len(bad):
            return int(t[bad[0]]), j
    return None


def srdr(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator) -> np.ndarray:
    """Replace a wandering stretch by a direct course to the next DR (module docstring)."""
    if summary.crashed:
        return unchanged(genome)
    found = wandering(summary, problem)
    if found is None:
        return unchanged(genome)
    t0, j = found
    k = problem.task.dr_order[j]
    centre = problem.arrays.dr_centers[k]
    _, hi = visit_window(summary, problem, j)
    hi = hi if hi > t0 else len(summary) - 1
    track = summary.track(t0, hi)
    t_c = t0 + int(np.argmin(np.hypot(*(track - centre).T)))
    dist = float(np.hypot(*(summary.position(t0) - centre)))
    v = max(float(summary.airspeed[t0]), 1.0)
    r = _rejoin(summary, problem, max(t_c, t0 + math.ceil(dist / v))
                + math.ceil(2 * problem.arrays.dr_radius_ft[k] / v), hi)
    if r < 0:
        return unchanged(genome)
    via = _through(problem, summary.position(t0), centre, summary.position(r))
    if via is None:
        return unchanged(genome)
    cut = splice(genome, summary, problem, t0, via, rejoin=r, rejoin_limit=hi)
    if cut is None:
        return unchanged(genome)
    return repair(cut.genome, problem.layout, summary, problem.terrain)
