"""Planar polygon geometry in the (east, north) ground plane.

Small, exact predicates used by scenario validation, rasterization and the FR-aware
distances (§5.3.1). Polygons are ``(k, 2)`` float arrays of (east_ft, north_ft) vertices,
open (the last vertex is not repeated), in either orientation.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "EdgePairBudget",
    "TooIntricateError",
    "as_polygon",
    "distance_to_polygon",
    "point_in_polygon",
    "points_in_polygon",
    "polygon_area",
    "polygon_centroid",
    "polygons_overlap",
    "segment_crosses_polygon",
    "segments_intersect",
    "self_intersections",
]

_EPS = 1e-9


class TooIntricateError(ValueError):
    """A crossing test would compare more edge pairs than its :class:`EdgePairBudget` allows."""


class EdgePairBudget:
    """How many candidate edge pairs the crossing tests sharing it may still compare.

    The sweep of :func:`self_intersections` and :func:`polygons_overlap` compares only edges
    whose boxes meet: a few per edge for real outlines, but all pairs for contrived ones
    (thousands of long, parallel, closely packed edges). A budget bounds that worst case.

    Parameters
    ----------
    pairs : int
        Pairs allowed in all.
    """

    def __init__(self, pairs: int):
        self.left = int(pairs)

    def spend(self, pairs: int) -> None:
        """Take ``pairs`` from the budget.

        Raises
        ------
        TooIntricateError
            If fewer are left.
        """
        if pairs > self.left:
            raise TooIntricateError(f"{pairs:,} candidate edge pairs, {self.left:,} allowed")
        self.left -= pairs


def as_polygon(vertices) -> np.ndarray:
    """Return ``vertices`` as a ``(k, 2)`` float64 array, dropping a repeated closing vertex.

    Raises
    ------
    ValueError
        If the input is not a sequence of (east, north) pairs.
    """
    poly = np.asarray(vertices, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise ValueError("a polygon is a list of [east, north] pairs")
    if len(poly) > 1 and np.array_equal(poly[0], poly[-1]):
        poly = poly[:-1]
    return poly


def distance_to_polygon(point, poly: np.ndarray) -> float:
    """Distance from ``point`` to the boundary of ``poly`` (the nearest edge), ft."""
    p = np.asarray(point, dtype=np.float64)[:2]
    a = np.asarray(poly, dtype=np.float64)
    b = np.roll(a, -1, axis=0)
    d = b - a
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    u = np.clip(np.sum((p - a) * d, axis=1) / length2, 0.0, 1.0)
    nearest = a + u[:, None] * d
    return float(np.min(np.hypot(*(nearest - p).T)))


def polygon_area(poly: np.ndarray) -> float:
    """Unsigned area by the shoelace formula."""
    e, n = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(e, np.roll(n, -1)) - np.dot(n, np.roll(e, -1))))


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid ``(east, north)`` of a simple polygon."""
    e, n = poly[:, 0], poly[:, 1]
    e1, n1 = np.roll(e, -1), np.roll(n, -1)
    cross = e * n1 - e1 * n
    a = cross.sum() / 2.0
    if abs(a) < _EPS:
        return poly.mean(axis=0)
    return np.array([((e + e1) * cross).sum(), ((n + n1) * cross).sum()]) / (6.0 * a)


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment(a, b, p) -> bool:
    return (
        min(a[0], b[0]) - _EPS <= p[0] <= max(a[0], b[0]) + _EPS
        and min(a[1], b[1]) - _EPS <= p[1] <= max(a[1], b[1]) + _EPS
    )


def segments_intersect(a, b, c, d, *, proper: bool = False) -> bool:
    """Whether segment ``ab`` meets segment ``cd``.

    Parameters
    ----------
    a, b, c, d : array_like
        End points ``(east, north)``.
    proper : bool
        If true, only a crossing at a single interior point of both segments counts;
        touching at an end point or collinear overlap does not.
    """
    o1, o2 = _orient(a, b, c), _orient(a, b, d)
    o3, o4 = _orient(c, d, a), _orient(c, d, b)
    if proper:
        return o1 * o2 < -_EPS and o3 * o4 < -_EPS
    if ((o1 > _EPS and o2 < -_EPS) or (o1 < -_EPS and o2 > _EPS)) and (
        (o3 > _EPS and o4 < -_EPS) or (o3 < -_EPS and o4 > _EPS)
    ):
        return True
    return (
        (abs(o1) <= _EPS and _on_segment(a, b, c))
        or (abs(o2) <= _EPS and _on_segment(a, b, d))
        or (abs(o3) <= _EPS and _on_segment(c, d, a))
        or (abs(o4) <= _EPS and _on_segment(c, d, b))
    )


def self_intersections(
    poly: np.ndarray, *, budget: EdgePairBudget | None = None
) -> list[tuple[int, int]]:
    """Pairs of non-adjacent edges ``(i, j)``, ``i < j``, that meet; empty for a simple polygon.

    Edge ``i`` joins vertex ``i`` to vertex ``i + 1`` (cyclically). Repeated vertices make
    zero-length edges, which are reported against their neighbours. The pairs are sorted and
    are exactly those :func:`segments_intersect` finds, but only edges whose bounding boxes
    meet are tested (:func:`_box_pairs`), vectorized: a 10,000-vertex outline takes
    milliseconds (the all-pairs loop took over two minutes at 5,000 vertices).

    Raises
    ------
    TooIntricateError
        If ``budget`` is given and the sweep needs more candidate pairs than it has left.
    """
    k = len(poly)
    edges = _edges(poly)
    degenerate = np.isclose(edges[:2], edges[2:]).all(axis=0)  # np.allclose(a, b) per edge
    hits = [(int(i), (int(i) + 1) % k) for i in np.flatnonzero(degenerate)]
    for i, j in _box_pairs(edges, budget):
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        keep = (hi != lo + 1) & ~((lo == 0) & (hi == k - 1)) & ~degenerate[lo]
        lo, hi = lo[keep], hi[keep]
        meet = _segments_meet(edges, lo, hi)
        hits.extend(zip(lo[meet].tolist(), hi[meet].tolist(), strict=True))
    return sorted(hits)


def _edges(poly: np.ndarray) -> np.ndarray:
    """``(4, k)`` rows ``a_east, a_north, b_east, b_north``; edge ``i`` starts at vertex ``i``."""
    return np.ascontiguousarray(np.hstack([poly, np.roll(poly, -1, axis=0)]).T)


# Candidate edge pairs tested per vectorized batch: small enough for the temporaries (about
# 20 arrays of 8 bytes a pair, ~10 MB) to stay in cache, large enough to amortize numpy calls.
_PAIR_BATCH = 1 << 16


def _box_pairs(edges: np.ndarray, budget: EdgePairBudget | None = None):
    """Yield index arrays ``(i, j)`` of every unordered pair of edges whose boxes meet.

    A sweep: boxes (grown by _EPS, as :func:`segments_intersect` tolerates) sorted by their
    low end along the axis where fewer of them overlap; each box is paired with the boxes
    starting inside its extent, then the pairs are filtered on the other axis. The work is
    proportional to the pairs overlapping along the sweep axis: a small multiple of the edge
    count for real outlines, all pairs only for contrived ones (thousands of long, parallel,
    closely packed edges).
    """
    lo, hi = np.minimum(edges[:2], edges[2:]), np.maximum(edges[:2], edges[2:])
    n = lo.shape[1]
    best = None
    for axis in (0, 1):
        order = np.argsort(lo[axis], kind="stable")
        stop = np.searchsorted(lo[axis, order], hi[axis, order] + _EPS, side="right")
        counts = np.maximum(stop - np.arange(n) - 1, 0)
        if best is None or counts.sum() < best[2].sum():
            best = (axis, order, counts)
    axis, order, counts = best
    if budget is not None:
        budget.spend(int(counts.sum()))
    other = 1 - axis
    for p, q in _ranges(counts):
        i, j = order[p], order[q]
        near = (lo[other, j] <= hi[other, i] + _EPS) & (lo[other, i] <= hi[other, j] + _EPS)
        yield i[near], j[near]


def _ranges(counts: np.ndarray):
    """Yield ``(p, q)`` batches of the pairs ``q = p + 1 .. p + counts[p]``, in order."""
    ends = np.cumsum(counts)
    begins = ends - counts
    p0, n = 0, len(counts)
    while p0 < n:
        p1 = max(p0 + 1, int(np.searchsorted(ends, begins[p0] + _PAIR_BATCH, side="right")))
        total = int(ends[p1 - 1] - begins[p0])
        if total:
            p = np.repeat(np.arange(p0, p1), counts[p0:p1])
            q = p + 1 + np.arange(total) - np.repeat(begins[p0:p1] - begins[p0], counts[p0:p1])
            yield p, q
        p0 = p1


def _segments_meet(edges: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Vectorized :func:`segments_intersect` (not ``proper``) of edges ``i[m]`` and ``j[m]``.

    The same arithmetic as the scalar version, so the same answers; the touching cases are
    only worked out for the pairs with an orientation within _EPS of zero.
    """
    ax, ay, bx, by = edges[:, i]
    cx, cy, dx, dy = edges[:, j]
    ux, uy, vx, vy = bx - ax, by - ay, dx - cx, dy - cy
    o1 = ux * (cy - ay) - uy * (cx - ax)  # _orient(a, b, c)
    o2 = ux * (dy - ay) - uy * (dx - ax)  # _orient(a, b, d)
    o3 = vx * (ay - cy) - vy * (ax - cx)  # _orient(c, d, a)
    o4 = vx * (by - cy) - vy * (bx - cx)  # _orient(c, d, b)
    meet = (((o1 > _EPS) & (o2 < -_EPS)) | ((o1 < -_EPS) & (o2 > _EPS))) & (
        ((o3 > _EPS) & (o4 < -_EPS)) | ((o3 < -_EPS) & (o4 > _EPS))
    )
    near = np.flatnonzero(
        (np.abs(o1) <= _EPS) | (np.abs(o2) <= _EPS) | (np.abs(o3) <= _EPS) | (np.abs(o4) <= _EPS)
    )
    if near.size:
        a, b = np.stack([ax[near], ay[near]]), np.stack([bx[near], by[near]])
        c, d = np.stack([cx[near], cy[near]]), np.stack([dx[near], dy[near]])
        meet[near] |= (
            ((np.abs(o1[near]) <= _EPS) & _within(a, b, c))
            | ((np.abs(o2[near]) <= _EPS) & _within(a, b, d))
            | ((np.abs(o3[near]) <= _EPS) & _within(c, d, a))
            | ((np.abs(o4[near]) <= _EPS) & _within(c, d, b))
        )
    return meet


def _within(a, b, p) -> np.ndarray:
    """Vectorized :func:`_on_segment`: ``p`` inside the box of ``ab`` grown by _EPS."""
    return (
        (np.minimum(a[0], b[0]) - _EPS <= p[0])
        & (p[0] <= np.maximum(a[0], b[0]) + _EPS)
        & (np.minimum(a[1], b[1]) - _EPS <= p[1])
        & (p[1] <= np.maximum(a[1], b[1]) + _EPS)
    )


def points_in_polygon(east: np.ndarray, north: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Vectorized even-odd point-in-polygon test.

    Parameters
    ----------
    east, north : numpy.ndarray
        Query coordinates, any (equal) shape.
    poly : numpy.ndarray
        ``(k, 2)`` polygon.

    Returns
    -------
    numpy.ndarray
        Boolean array of the query shape; points exactly on an edge may fall either way.
    """
    inside = np.zeros(np.shape(east), dtype=bool)
    k = len(poly)
    for i in range(k):
        e0, n0 = poly[i]
        e1, n1 = poly[(i + 1) % k]
        if n0 == n1:
            continue
        straddles = (n0 > north) != (n1 > north)
        e_cross = e0 + (north - n0) * (e1 - e0) / (n1 - n0)
        inside ^= straddles & (east < e_cross)
    return inside


def point_in_polygon(point, poly: np.ndarray) -> bool:
    """Whether ``point = (east, north)`` lies inside ``poly`` (even-odd rule).

    The answer of :func:`points_in_polygon` for one point, vectorized over the edges instead.
    """
    east, north = np.float64(point[0]), np.float64(point[1])
    e0, n0 = poly[:, 0], poly[:, 1]
    e1, n1 = np.roll(e0, -1), np.roll(n0, -1)
    s = (n0 > north) != (n1 > north)  # never true for a horizontal edge
    e_cross = e0[s] + (north - n0[s]) * (e1[s] - e0[s]) / (n1[s] - n0[s])
    return bool(np.count_nonzero(east < e_cross) % 2)


def polygons_overlap(
    p: np.ndarray, q: np.ndarray, *, budget: EdgePairBudget | None = None
) -> bool:
    """Whether two simple polygons share interior area or touch along their boundaries.

    The edges of each polygon that reach the other's bounding box are swept together
    (:func:`_box_pairs`); only pairs with one edge from each polygon are tested.

    Raises
    ------
    TooIntricateError
        If ``budget`` is given and the sweep needs more candidate pairs than it has left.
    """
    ep, eq = _near_box(_edges(p), q), _near_box(_edges(q), p)
    if ep.size and eq.size:
        edges = np.hstack([ep, eq])
        for i, j in _box_pairs(edges, budget):
            mixed = (i < ep.shape[1]) != (j < ep.shape[1])
            if _segments_meet(edges, i[mixed], j[mixed]).any():
                return True
    return point_in_polygon(p[0], q) or point_in_polygon(q[0], p)


def _near_box(edges: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """The edges (columns) whose box meets the bounding box of ``poly`` (within _EPS)."""
    lo, hi = poly.min(axis=0) - _EPS, poly.max(axis=0) + _EPS
    e_lo, e_hi = np.minimum(edges[:2], edges[2:]), np.maximum(edges[:2], edges[2:])
    keep = (e_lo[0] <= hi[0]) & (e_hi[0] >= lo[0]) & (e_lo[1] <= hi[1]) & (e_hi[1] >= lo[1])
    return edges[:, keep]


def segment_crosses_polygon(a, b, poly: np.ndarray) -> bool:
    """Whether the open segment ``ab`` passes through the interior of ``poly``.

    Grazing a vertex or running along an edge does not count; this is what a path that may
    touch, but not enter, a forbidden region needs.
    """
    k = len(poly)
    for i in range(k):
        if segments_intersect(a, b, poly[i], poly[(i + 1) % k], proper=True):
            return True
    # No proper crossing: the segment is inside iff some interior sample of it is.
    samples = np.array([a, b], dtype=np.float64)
    ts = np.linspace(0.0, 1.0, 9)[1:-1]
    pts = samples[0] + ts[:, None] * (samples[1] - samples[0])
    return bool(points_in_polygon(pts[:, 0], pts[:, 1], poly).any())
