"""An upper bound of the information a UAV can collect (SPEC §11), reported beside every plan.

Over DR area not yet imaged, a UAV collects ``ci_per_ft`` information per foot flown
(``2 Σ_k w_k (tan(a_k/2) − tan(a_{k−1}/2))``, independent of altitude), so at most
``ci_per_ft · V_max`` per second; and no DR cell is worth more than ``cell_area · w_1 /
min_agl`` (every DR cell counts: a UAV's information includes any DR it images, assigned
or not). The UAV must also get from its start through its assigned DRs to its final point,
which takes at least ``tour / V_max`` seconds in which it images nothing new; so

    bound = min( T_over · ci_per_ft · V_max ,  Σ_{DR cells} cell_area · w_1 / min_agl ),
    T_over = mission_time − tour / V_max.

``tour`` here is the shortest polyline from the start through a point of each assigned DR's
convex hull, in the assigned order, to the final point, FRs ignored: it is no longer than the
FR-free tour of SPEC §11, so the bound stays an upper bound (``docs/decisions.md``). The team
bound is the smaller of the sum of the UAVs' time bounds and the cap of every DR cell.

In a mean wind ``w`` (SPEC §13) the aircraft moves over the ground at up to ``V_max + |w|``
(flying downwind), so ``V_max`` above is that top ground speed: the footprint sweeps ground
at the ground speed and the tour is flown at no more than it, so the bound stays an upper
bound; in still air it is ``V_max`` itself.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from planning.world.arrays import ScenarioArrays

__all__ = ["info_bound", "team_info_bound", "time_bound", "touring_length"]

_ROUNDS = 50


def _best_on_hull(hull: Polygon, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of convex ``hull`` that minimises ``|a x| + |x b|``."""
    from scipy.optimize import minimize_scalar  # scipy's import is 0.2-0.6 s: only where used

    seg = LineString([a, b]) if np.hypot(*(b - a)) > 1e-9 else Point(a)
    if seg.intersects(hull):  # the straight line already passes: any point on it
        inter = seg.intersection(hull)
        return np.asarray(inter.centroid.coords[0])
    coords = np.asarray(hull.exterior.coords)
    best, best_cost = coords[0], math.inf
    for p, q in itertools.pairwise(coords):
        def cost(u, p=p, q=q):
            x = p + u * (q - p)
            return float(np.hypot(*(x - a)) + np.hypot(*(x - b)))

        r = minimize_scalar(cost, bounds=(0.0, 1.0), method="bounded",
                            options={"xatol": 1e-6})
        if r.fun < best_cost:
            best, best_cost = p + r.x * (q - p), float(r.fun)
    return np.asarray(best, dtype=np.float64)


def touring_length(start, polygons: Sequence[np.ndarray], final) -> float:
    """Shortest ``start -> (a point of each polygon's convex hull, in order) -> final``.

    The touring-polygons problem in a fixed order: each waypoint moved in turn to its best
    point given its neighbours, until the length no longer falls (a convex problem; the
    rounds converge to its minimum).
    """
    a = np.asarray(start, dtype=np.float64)[:2]
    b = np.asarray(final, dtype=np.float64)[:2]
    if not len(polygons):
        return float(np.hypot(*(b - a)))
    hulls = [Polygon(np.asarray(p, dtype=np.float64)).convex_hull for p in polygons]
    pts = [np.asarray(h.centroid.coords[0]) for h in hulls]

    def length():
        chain = [a, *pts, b]
        return float(sum(np.hypot(*(q - p)) for p, q in itertools.pairwise(chain)))

    best = length()
    for _ in range(_ROUNDS):
        for j, h in enumerate(hulls):
            prev = a if j == 0 else pts[j - 1]
            nxt = b if j == len(hulls) - 1 else pts[j + 1]
            pts[j] = _best_on_hull(h, prev, nxt)
        now = length()
        if best - now < 1e-6 * max(best, 1.0):
            best = min(best, now)
            break
        best = now
    return best


def time_bound(arrays: ScenarioArrays, task, dr_polygons: Sequence[np.ndarray],
               v_max_fps: float) -> float:
    """``T_over · ci_per_ft · V_max``: the most a UAV can image in the time it has.

    ``V_max`` is the top ground speed: ``v_max_fps`` (the top airspeed) plus the mean wind's
    speed.
    """
    v_top = v_max_fps + math.hypot(arrays.wind_east_fps, arrays.wind_north_fps)
    order = list(task.dr_order)
    tour = touring_length(task.start, [dr_polygons[k] for k in order], task.final)
    t_over = max(0.0, task.mission_time_s - tour / v_top)
    return float(t_over * arrays.ci_per_ft * v_top)


def info_bound(arrays: ScenarioArrays, task, dr_polygons: Sequence[np.ndarray],
               v_max_fps: float) -> float:
    """The information bound of one UAV (module docstring).

    Parameters
    ----------
    arrays : ScenarioArrays
    task : planning.objective.task.UavTask
        Start, final point, mission time and the assigned DRs (``dr_order``).
    dr_polygons : sequence of numpy.ndarray
        Every DR's polygon, scenario order.
    v_max_fps : float
        Top of the commandable airspeed range (the scenario's mean wind is added to it).
    """
    # every DR cell, not only the assigned ones: a UAV's information counts each DR it images
    # (the final stage lets it image a team-mate's DR where that pays), so only all cells cap it
    return float(min(time_bound(arrays, task, dr_polygons, v_max_fps), arrays.max_info))


def team_info_bound(arrays: ScenarioArrays, tasks, dr_polygons: Sequence[np.ndarray],
                    v_max_fps: float) -> float:
    """Team bound: the UAVs' time bounds added, capped by every DR cell at its best value."""
    total = sum(time_bound(arrays, t, dr_polygons, v_max_fps) for t in tasks)
    return float(min(total, arrays.max_info))
