"""Parallel lanes over a region: the geometry of a survey grid (SPEC §11).

A ground station's survey grid covers a polygon with parallel lanes, flown back and forth. The
pieces here are shared by the survey-grid planner (:mod:`planning.paths.survey`) and the final
stage's sweep operators:

- :func:`sweep_direction`: lanes run along the polygon's longest extent — parallel to the edge
  of its convex hull across which the polygon is narrowest (fewest lanes, fewest turns);
- :func:`lane_lines`: the lanes at a given spacing, each the part of one line inside the
  polygon and outside a keep-out area (grown FRs, the ROI's margin), in pieces where the
  polygon is not convex; lane ends are pulled back so that the turn beyond them (one turn
  radius ahead) stays out of the keep-out area too;
- :func:`skip_order`: the order in which a fixed-wing aircraft flies them: consecutive lanes
  at least one turn diameter apart where the grid allows it, since a U-turn onto the
  neighbouring lane is tighter than the aircraft can fly;
- :func:`lane_pattern`: the waypoints of a grid flown in that order from an entry point.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

__all__ = ["Lane", "lane_lines", "lane_pattern", "skip_order", "sweep_direction"]

_PULL_BACK_STEPS = 8  # a lane end is pulled back in this many steps of its turn reach
#: Grids :func:`lane_lines` keeps per process (first in, first out): the survey's candidates,
#: the route search and the final stage's operators ask for the same DR's lanes many times.
_MEMO_SIZE = 2048
_memo: dict = {}
_memo_lock = threading.Lock()


def sweep_direction(polygon: np.ndarray) -> np.ndarray:
    """Unit ``(east, north)`` direction of the lanes: along the polygon's longest extent.

    The direction of the convex hull's edge that minimises the hull's width across it (the
    rotating-calipers minimum width).
    """
    hull = np.asarray(shapely.convex_hull(Polygon(polygon)).exterior.coords)[:-1]
    best, best_w = np.array([0.0, 1.0]), np.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        d = b - a
        n = float(np.hypot(*d))
        if n < 1e-9:
            continue
        d = d / n
        across = (hull - a) @ np.array([-d[1], d[0]])
        w = float(across.max() - across.min())
        if w < best_w - 1e-9:
            best, best_w = d, w
    return best


@dataclass(frozen=True)
class Lane:
    """One line of a grid: its pieces, flown in the lane's own direction.

    Attributes
    ----------
    offset_ft : float
        Across-track position of the line (from the polygon's first line).
    pieces : numpy.ndarray
        ``(m, 2, 2)`` piece end points ``[[start, end], ...]`` along the sweep direction.
    """

    offset_ft: float
    pieces: np.ndarray

    @cached_property
    def length_ft(self) -> float:
        """Length of the pieces."""
        return float(np.hypot(*(self.pieces[:, 1] - self.pieces[:, 0]).T).sum())

    def points(self, forward: bool) -> np.ndarray:
        """``(2 m, 2)`` waypoints of the lane flown forward (along the sweep direction) or back."""
        pts = self.pieces.reshape(-1, 2)
        return pts if forward else pts[::-1]


def lane_lines(polygon: np.ndarray, direction: np.ndarray, spacing_ft: float, *,
               keep_out: BaseGeometry | None = None, turn_reach_ft: float = 0.0,
               phase: float = 0.5, min_piece_ft: float = 0.0,
               inset_ft: float = 0.0, lead_ft: float = 0.0) -> list[Lane]:
    """The lanes over ``polygon`` along ``direction``, ``spacing_ft`` apart.

    Parameters
    ----------
    polygon : numpy.ndarray
        ``(k, 2)`` simple polygon.
    direction : numpy.ndarray
        Unit vector of the lanes (:func:`sweep_direction`).
    spacing_ft : float
        Distance between neighbouring lanes.
    keep_out : shapely geometry, optional
        Where no lane may run and no turn may reach (grown FRs, the outside of the ROI shrunk
        by its margin).
    turn_reach_ft : float
        How far beyond a lane's end the turn reaches; an end whose reach meets ``keep_out``
        is pulled back until it does not.
    phase : float
        Offset of the first line from the polygon's edge, in spacings (0.5: the first lane's
        swath just reaches the edge).
    min_piece_ft : float
        Shorter pieces are dropped.
    inset_ft : float
        Each piece's ends are moved this far inward (a turn that bulges beyond a lane's end
        then stays over the region and images it).
    lead_ft : float
        A lane's first piece starts and its last piece ends this far outside the region (a
        ground station's turnaround distance: the aircraft is straight on the lane before it
        reaches the region), where the keep-out area allows.

    Returns
    -------
    list of Lane
        In across-track order; lines that keep no piece are left out. The same arguments give
        the same lanes, which are kept (read-only pieces) and handed out again in a new list.
    """
    if not spacing_ft > 0:
        raise ValueError(f"spacing_ft must be > 0, got {spacing_ft}")
    poly = np.ascontiguousarray(polygon, dtype=np.float64)
    d = np.ascontiguousarray(direction, dtype=np.float64)
    # keep_out by identity: the entry holds it, so its id cannot be reused while it is kept
    key = (poly.shape, poly.tobytes(), d.tobytes(), float(spacing_ft), id(keep_out),
           float(turn_reach_ft), float(phase), float(min_piece_ft), float(inset_ft),
           float(lead_ft))
    with _memo_lock:
        hit = _memo.get(key)
    if hit is not None and hit[0] is keep_out:
        return list(hit[1])
    lanes = _lane_lines(poly, d, float(spacing_ft), keep_out, float(turn_reach_ft),
                        float(phase), float(min_piece_ft), float(inset_ft), float(lead_ft))
    for ln in lanes:
        ln.pieces.flags.writeable = False
    with _memo_lock:
        if len(_memo) >= _MEMO_SIZE:
            del _memo[next(iter(_memo))]
        _memo[key] = (keep_out, tuple(lanes))
    return lanes


def _lane_lines(poly, d, spacing_ft, keep_out, turn_reach_ft, phase, min_piece_ft, inset_ft,
                lead_ft) -> list[Lane]:
    """:func:`lane_lines`' geometry (its arguments checked and converted)."""
    normal = np.array([-d[1], d[0]])
    area = Polygon(poly)
    if keep_out is not None and not keep_out.is_empty:
        area = area.difference(keep_out)
    along = poly @ d
    across = poly @ normal
    a0, a1 = along.min() - 1.0, along.max() + 1.0
    c0, c1 = across.min(), across.max()
    count = max(1, int(np.ceil((c1 - c0) / spacing_ft - phase + 0.5 - 1e-9)))
    offsets = c0 + (np.arange(count) + phase) * spacing_ft
    offsets = offsets[offsets < c1 + 1e-9] if count > 1 else np.array([0.5 * (c0 + c1)])
    lanes = []
    for c in offsets:
        line = LineString([a0 * d + c * normal, a1 * d + c * normal])
        pieces = []
        for seg in _segments(area.intersection(line)):
            p, q = (seg[0], seg[1]) if (seg[1] - seg[0]) @ d >= 0 else (seg[1], seg[0])
            if inset_ft > 0:
                if float((q - p) @ d) <= 2 * inset_ft + max(min_piece_ft, 1e-6):
                    continue
                p, q = p + inset_ft * d, q - inset_ft * d
            if turn_reach_ft > 0 and keep_out is not None and not keep_out.is_empty:
                p, q = _pull_back(p, q, d, turn_reach_ft, keep_out)
                if p is None:
                    continue
            if float(np.hypot(*(q - p))) >= max(min_piece_ft, 1e-6):
                pieces.append((p, q))
        if pieces:
            pieces.sort(key=lambda pq: float(pq[0] @ d))
            if lead_ft > 0:
                pieces[0] = (_extend(pieces[0][0], -d, lead_ft, turn_reach_ft, keep_out),
                             pieces[0][1])
                pieces[-1] = (pieces[-1][0],
                              _extend(pieces[-1][1], d, lead_ft, turn_reach_ft, keep_out))
            lanes.append(Lane(float(c - c0), np.asarray(pieces, dtype=np.float64)))
    return lanes


def _segments(geom: BaseGeometry) -> list[np.ndarray]:
    """The straight pieces ``(2, 2)`` of a line intersection (points are dropped)."""
    out = []
    for g in getattr(geom, "geoms", [geom]):
        if isinstance(g, LineString) and not g.is_empty:
            c = np.asarray(g.coords)
            out.append(np.stack([c[0], c[-1]]))
        elif hasattr(g, "geoms"):
            out.extend(_segments(g))
    return out


def _pull_back(p, q, d, reach, keep_out):
    """Shorten piece ``p q`` until neither end's turn reach meets ``keep_out``."""
    length = float(np.hypot(*(q - p)))
    step = reach / _PULL_BACK_STEPS

    def clear(end, sign):
        return not keep_out.intersects(LineString([end, end + sign * reach * d]))

    while length > 0 and not clear(q, 1.0):
        q = q - step * d
        length -= step
    while length > 0 and not clear(p, -1.0):
        p = p + step * d
        length -= step
    return (p, q) if length > 0 else (None, None)


def _extend(end, direction, lead, reach, keep_out):
    """``end`` moved up to ``lead`` along ``direction``, keeping its turn reach clear."""
    for f in (1.0, 0.5, 0.25):
        p = end + f * lead * direction
        if keep_out is None or not keep_out.intersects(
                LineString([end, p + reach * direction])):
            return p
    return end


def skip_order(n: int, gap: int) -> list[int]:
    """Order of ``n`` lanes with consecutive lanes at least ``gap`` lanes apart where possible.

    Greedy from lane 0: the next lane is the nearest unflown one at least ``gap`` away (the
    lower index on a tie); when none is left that far, the nearest unflown one (a tighter
    turn, only among the last few lanes). Lane directions alternate whatever the order, so
    every turn is a U-turn at the end where the last lane ended. ``gap <= 1`` is the plain
    back-and-forth order.

    Examples
    --------
    >>> skip_order(8, 3)
    [0, 3, 6, 2, 5, 1, 4, 7]
    >>> skip_order(5, 1)
    [0, 1, 2, 3, 4]
    """
    if gap <= 1 or n <= 2:
        return list(range(n))
    left = set(range(1, n))
    out = [0]
    while left:
        here = out[-1]
        far = [i for i in left if abs(i - here) >= gap]
        pool = far or list(left)
        nxt = min(pool, key=lambda i: (abs(i - here), i))
        out.append(nxt)
        left.remove(nxt)
    return out


def lane_pattern(lanes: list[Lane], order: list[int], first_forward: bool) -> np.ndarray:
    """Waypoints ``(p, 2)`` of ``lanes`` flown in ``order``, alternating direction."""
    pts = []
    forward = first_forward
    for i in order:
        pts.append(lanes[i].points(forward))
        forward = not forward
    return np.vstack(pts) if pts else np.zeros((0, 2))
