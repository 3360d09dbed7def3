"""Where a route enters and leaves each DR's grid, and the transits between them (SPEC §11, §15).

The route engine (:mod:`planning.paths.routes`) flies each DR's lanes in skip order
(:func:`planning.paths.lanes.skip_order`). A grid can be entered at four corners: from either
outermost lane, flown either way along the lanes; each choice fixes where the grid is left.

- :func:`grid_pattern`: DR by DR, the corner that makes the transit in plus the way on to the
  next DR's centroid shortest (the engine's rule);
- :func:`route_patterns`: every DR's corner at once (dynamic programming over the route's
  DRs, four states each): the shortest sum of straight transits from the start, between the
  grids and to the final point, each also charged the arc of the turns at its ends (one turn
  radius per radian turned onto the transit and onto the next lane) — the survey's rule
  (:attr:`planning.paths.routes.RouteSpec.route_entries`): its candidates are flown and
  scored, so a corner that leads the follower too near an FR is never chosen;
- :func:`transit_path`: the FR-free polyline of a transit on the detour graph.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from planning.paths.lanes import Lane, lane_pattern, skip_order

__all__ = ["grid_pattern", "grid_patterns", "route_patterns", "transit_path"]


def grid_pattern(lanes: Sequence[Lane], gap: int, entry: np.ndarray,
                 exit_to: np.ndarray) -> np.ndarray:
    """The waypoints of ``lanes`` (skip order with ``gap``) from the best of four corners.

    The corner whose first waypoint is nearest ``entry`` and last nearest ``exit_to`` (the
    sum of the two distances); ``(0, 2)`` when there are no lanes.
    """
    best, best_cost = np.zeros((0, 2)), math.inf
    for pts in grid_patterns(lanes, gap):
        cost = float(np.hypot(*(pts[0] - entry)) + np.hypot(*(pts[-1] - exit_to)))
        if cost < best_cost:
            best, best_cost = pts, cost
    return best


def grid_patterns(lanes: Sequence[Lane], gap: int) -> list[np.ndarray]:
    """The four ways to fly ``lanes`` (in skip order with ``gap``): their waypoints.

    In the order: first lane first, forward then back; last lane first, forward then back.
    Empty when there are no lanes.
    """
    if not lanes:
        return []
    lanes = sorted(lanes, key=lambda ln: ln.offset_ft)
    out = []
    for reverse in (False, True):
        seq = lanes[::-1] if reverse else lanes
        order = skip_order(len(seq), gap)
        for forward in (True, False):
            out.append(lane_pattern(seq, order, forward))
    return out


def _turn(u: np.ndarray, v: np.ndarray) -> float:
    """Angle (rad) between directions ``u`` and ``v`` (0 when either is a point)."""
    nu, nv = float(np.hypot(*u)), float(np.hypot(*v))
    if nu < 1e-6 or nv < 1e-6:
        return 0.0
    return math.acos(max(-1.0, min(1.0, float(u @ v) / (nu * nv))))


def _leg_cost(a: np.ndarray | None, p: np.ndarray, q: np.ndarray, b: np.ndarray | None,
              radius: float) -> float:
    """Feet of the straight transit ``p -> q``, after a segment ``a -> p``, before ``q -> b``."""
    d = q - p
    cost = float(np.hypot(*d))
    if a is not None:
        cost += radius * _turn(p - a, d)
    if b is not None:
        cost += radius * _turn(d, b - q)
    return cost


def route_patterns(start: np.ndarray, options: Sequence[Sequence[np.ndarray]],
                   final: np.ndarray, radius: float) -> list[np.ndarray]:
    """One pattern per grid (of its ``options``) making the route's transits shortest.

    Parameters
    ----------
    start, final : numpy.ndarray
        ``(east, north)`` where the route begins and ends.
    options : sequence of sequence of numpy.ndarray
        Per grid in visiting order its candidate waypoint arrays (:func:`grid_patterns`);
        a grid without options is skipped (an empty array in the result).
    radius : float
        Turn radius charged per radian turned at a transit's ends (ft).

    Returns
    -------
    list of numpy.ndarray
        The chosen pattern per grid (ties: the earlier option).
    """
    start = np.asarray(start, dtype=np.float64)
    final = np.asarray(final, dtype=np.float64)
    live = [j for j, opts in enumerate(options) if len(opts)]
    out = [np.zeros((0, 2)) for _ in options]
    if not live:
        return out
    # cost[i]: shortest route to the end of option i of the current grid; back pointers
    first = options[live[0]]
    cost = [_leg_cost(None, start, o[0], o[1] if len(o) > 1 else None, radius) for o in first]
    back: list[list[int]] = []
    for jp, jn in itertools.pairwise(live):
        prev, nxt = options[jp], options[jn]
        new, ptr = [], []
        for o in nxt:
            b = o[1] if len(o) > 1 else None
            best, arg = math.inf, 0
            for i, p in enumerate(prev):
                a = p[-2] if len(p) > 1 else None
                c = cost[i] + _leg_cost(a, p[-1], o[0], b, radius)
                if c < best:
                    best, arg = c, i
            new.append(best)
            ptr.append(arg)
        cost = new
        back.append(ptr)
    last = options[live[-1]]
    total = [c + _leg_cost(o[-2] if len(o) > 1 else None, o[-1], final, None, radius)
             for c, o in zip(cost, last, strict=True)]
    i = int(np.argmin(total))
    picks = [i]
    for ptr in reversed(back):
        i = ptr[i]
        picks.append(i)
    for j, i in zip(live, reversed(picks), strict=True):
        out[j] = options[j][i]
    return out


def transit_path(area, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """FR-free polyline ``p -> q`` without ``p`` (straight if no detour is found).

    ``area`` is the route's :class:`~planning.paths.survey_area.SurveyArea` (its detour graph).
    The polyline keeps inside the margin of the ROI's edge: a ``p`` or ``q`` on the edge strip
    (a start or final point on the ROI's corner) is left or reached straight from its nearest
    point inside.
    """
    outer = area.detours.clamp(p)
    inner = area.detours.clamp(q)
    path = area.detours.path(outer, inner)
    if path is None:
        return q[None]
    first = 0 if np.hypot(*(outer - p)) > 1e-6 else 1
    last = len(path) if np.hypot(*(inner - q)) > 1e-6 else len(path) - 1
    return np.vstack([path[first:last], q[None]])
