"""Clearances of a flown path, on the exact geometry ([13/14], SPEC §5).

The objective checks FRs and the ROI on the cell raster; the summary reports how far the
ground track actually kept from them, from the polygons themselves:

- ``fr_clearance_ft``: the least horizontal distance from the track to any FR polygon — the
  distance of the 0.1 s polyline to the FRs when it stays outside them all, else minus the
  deepest incursion (the largest distance of a sample inside an FR to its boundary);
- ``edge_clearance_ft``: the least distance of a sample to the ROI's edge (negative
  outside), leaving out the samples near the path's start and final points, which may lie
  on the edge (:data:`~planning.world.arrays.EDGE_EXEMPT_MARGINS` edge margins around
  them, as the objective does).

A plan meets the margins when ``fr_clearance_ft >= regions.fr_margin_ft`` and
``edge_clearance_ft >= roi.edge_margin_ft``. :func:`region_seconds` counts the seconds a track
spends inside the FR polygons and outside the ROI itself (SPEC §7 on the exact regions, not the
grown raster the planner keeps its margins with): what an exported mission, flown by another
follower than the plan, is held to.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from planning.world.arrays import EDGE_EXEMPT_MARGINS

__all__ = ["edge_clearance_ft", "fr_clearance_ft", "region_seconds"]


def fr_clearance_ft(east, north, fr_polygons: Sequence[np.ndarray]) -> float:
    """Signed least distance of the track to the FR polygons (module docstring); inf if none."""
    e = np.asarray(east, dtype=np.float64)
    n = np.asarray(north, dtype=np.float64)
    if not len(fr_polygons) or not len(e):
        return float("inf")
    union = _union(fr_polygons)
    inside = shapely.contains_xy(union, e, n)
    if inside.any():
        boundary = union.boundary
        pts = shapely.points(e[inside], n[inside])
        return -float(shapely.distance(pts, boundary).max())
    track = LineString(np.stack([e, n], axis=1)) if len(e) > 1 else Point(e[0], n[0])
    return float(track.distance(union))


def edge_clearance_ft(east, north, roi_ft: tuple[float, float], start, final,
                      edge_margin_ft: float) -> float:
    """Least signed distance of the track's samples to the ROI's edge (module docstring)."""
    e = np.asarray(east, dtype=np.float64)
    n = np.asarray(north, dtype=np.float64)
    w, h = roi_ft
    d = np.minimum(np.minimum(e, w - e), np.minimum(n, h - n))
    keep = _away_from_ends(e, n, start, final, edge_margin_ft)
    return float(d[keep].min()) if keep.any() else float("inf")


def _union(fr_polygons: Sequence[np.ndarray]):
    """The FRs as one shapely geometry."""
    return shapely.union_all([Polygon(np.asarray(q, dtype=np.float64)) for q in fr_polygons])


def _away_from_ends(e, n, start, final, edge_margin_ft: float) -> np.ndarray:
    """Mask of the samples outside the exemption discs around the start and final points.

    The discs have :data:`EDGE_EXEMPT_MARGINS` edge margins of radius: the points may lie on
    the ROI's edge.
    """
    keep = np.ones(len(e), dtype=bool)
    r = EDGE_EXEMPT_MARGINS * float(edge_margin_ft)
    if r > 0:
        for p in (start, final):
            keep &= np.hypot(e - p[0], n - p[1]) > r
    return keep


def region_seconds(east, north, dt_s: float, fr_polygons: Sequence[np.ndarray],
                   roi_ft: tuple[float, float], start, final,
                   edge_margin_ft: float) -> tuple[float, float]:
    """Seconds inside an FR polygon and outside the ROI rectangle, of samples ``dt_s`` apart.

    The samples near the path's start and final points are not counted outside the ROI (the
    discs of :func:`edge_clearance_ft`: the points may lie on the edge, and an autopilot
    circles its last waypoint).

    Returns
    -------
    tuple of float
        ``(forbidden_s, outside_roi_s)``.
    """
    e = np.asarray(east, dtype=np.float64)
    n = np.asarray(north, dtype=np.float64)
    inside = np.zeros(len(e), dtype=bool)
    if len(fr_polygons) and len(e):
        inside = shapely.contains_xy(_union(fr_polygons), e, n)
    w, h = roi_ft
    out = (e < 0.0) | (n < 0.0) | (e > w) | (n > h)
    out &= _away_from_ends(e, n, start, final, edge_margin_ft)
    return float(inside.sum()) * dt_s, float(out.sum()) * dt_s
