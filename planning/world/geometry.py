"""Planar polygon geometry in the (east, north) ground plane.

Small, exact predicates used by scenario validation, rasterization and the FR-aware
distances (§5.3.1). Polygons are ``(k, 2)`` float arrays of (east_ft, north_ft) vertices,
open (the last vertex is not repeated), in either orientation.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "as_polygon",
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


def self_intersections(poly: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of non-adjacent edges ``(i, j)`` that meet; empty for a simple polygon.

    Edge ``i`` joins vertex ``i`` to vertex ``i + 1`` (cyclically). Repeated vertices make
    zero-length edges, which are reported against their neighbours.
    """
    k = len(poly)
    hits = []
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        if np.allclose(a, b):
            hits.append((i, (i + 1) % k))
            continue
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue  # adjacent edges share a vertex by construction
            if segments_intersect(a, b, poly[j], poly[(j + 1) % k]):
                hits.append((i, j))
    return hits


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
    """Whether ``point = (east, north)`` lies inside ``poly`` (even-odd rule)."""
    return bool(points_in_polygon(np.float64(point[0]), np.float64(point[1]), poly))


def polygons_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether two simple polygons share interior area or touch along their boundaries."""
    for i in range(len(p)):
        for j in range(len(q)):
            if segments_intersect(p[i], p[(i + 1) % len(p)], q[j], q[(j + 1) % len(q)]):
                return True
    return point_in_polygon(p[0], q) or point_in_polygon(q[0], p)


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
