"""Shortest FR-free polylines between two points, fast enough to call inside an operator.

The final stage's operators re-route a stretch of a path around forbidden regions (PFFR) or
toward a DR centre (PTDR, SRDR) many times per generation. :class:`DetourGraph` precomputes,
once per problem, the visibility graph of the FR polygons grown by a clearance margin (the same
construction as the ``visibility`` distances of [4/8], :mod:`planning.assignment.distances`)
and all shortest paths between its vertices; a query then only tests which vertices its two
end points see and combines ``|p u| + D[u, w] + |w q|``. The query's sight lines are tested on
a raster of the FRs grown by 80 % of the margin (one sample per cell of length), which keeps
a query at a few milliseconds; the vertices' own graph is exact. Vertices outside the region
of interest shrunk by the margin are dropped, so a detour never leaves the ROI (the ROI is
convex, so a straight segment between two points inside it stays inside).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from planning.assignment.distances import _blocked_length, _convex_vertices, inflate_polygon
from planning.world.geometry import points_in_polygon

__all__ = ["DetourGraph", "build_detour_graph"]


@dataclass(frozen=True, eq=False)
class DetourGraph:
    """Visibility graph of the inflated FRs with all-pairs shortest paths.

    Attributes
    ----------
    polygons : tuple of numpy.ndarray
        The FR polygons grown by ``margin_ft`` (counter-clockwise).
    nodes : numpy.ndarray
        ``(V, 2)`` usable convex vertices.
    dist : numpy.ndarray
        ``(V, V)`` shortest FR-free distance between vertices (``inf`` if none).
    pred : numpy.ndarray
        ``(V, V)`` predecessor matrix of those paths.
    box : tuple of float
        ``(east_lo, east_hi, north_lo, north_hi)``: the ROI shrunk by the margin.
    margin_ft : float
    """

    polygons: tuple[np.ndarray, ...]
    nodes: np.ndarray
    dist: np.ndarray
    pred: np.ndarray
    box: tuple[float, float, float, float]
    margin_ft: float
    mask: np.ndarray = field(repr=False)
    cell_ft: float = 20.0

    def inside_box(self, p) -> bool:
        """Whether ``p`` lies in the shrunk ROI."""
        e0, e1, n0, n1 = self.box
        return bool(e0 <= p[0] <= e1 and n0 <= p[1] <= n1)

    def clamp(self, p) -> np.ndarray:
        """``p`` moved into the shrunk ROI."""
        e0, e1, n0, n1 = self.box
        return np.array([min(max(p[0], e0), e1), min(max(p[1], n0), n1)], dtype=np.float64)

    def blocked(self, p) -> bool:
        """Whether ``p`` lies inside an FR grown by 80 % of the margin."""
        i, j = self._cell(np.asarray(p, dtype=np.float64)[None])
        return bool(self.mask[i[0], j[0]])

    def _cell(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = self.mask.shape
        i = np.clip(np.floor(pts[:, 1] / self.cell_ft).astype(np.int64), 0, rows - 1)
        j = np.clip(np.floor(pts[:, 0] / self.cell_ft).astype(np.int64), 0, cols - 1)
        return i, j

    def free(self, p, targets: np.ndarray) -> np.ndarray:
        """``(T,)`` whether each segment ``p -> targets[t]`` avoids the grown FRs.

        A segment is sampled at ``max(2, ceil(length / cell) + 1)`` evenly spaced points
        (both ends included) and blocked where one falls on a masked cell (cells clipped to
        the raster); :func:`_sight_lines` stops at a segment's first blocked sample.
        """
        p = np.asarray(p, dtype=np.float64)
        targets = np.ascontiguousarray(np.asarray(targets, dtype=np.float64).reshape(-1, 2))
        lengths = np.hypot(*(targets - p).T)
        counts = np.maximum(2, np.ceil(lengths / self.cell_ft).astype(np.int64) + 1)
        return _sight_lines(float(p[0]), float(p[1]), targets, counts, self.mask,
                            float(self.cell_ft))

    def segment_free(self, p, q) -> bool:
        """Whether the segment ``p q`` avoids the grown FRs."""
        return bool(self.free(p, np.asarray(q, dtype=np.float64)[None])[0])

    def path(self, p, q) -> np.ndarray | None:
        """Shortest FR-free polyline ``p -> q`` (``(k, 2)``, both ends included), or ``None``.

        ``None`` when an end point lies inside an inflated FR or no FR-free path exists.
        """
        p = np.asarray(p, dtype=np.float64)
        q = np.asarray(q, dtype=np.float64)
        if self.blocked(p) or self.blocked(q):
            return None
        if self.segment_free(p, q):
            return np.stack([p, q])
        if len(self.nodes) == 0:
            return None
        free_p = self.free(p, self.nodes)
        free_q = self.free(q, self.nodes)
        if not free_p.any() or not free_q.any():
            return None
        dp = np.where(free_p, np.hypot(*(self.nodes - p).T), np.inf)
        dq = np.where(free_q, np.hypot(*(self.nodes - q).T), np.inf)
        total = dp[:, None] + self.dist + dq[None, :]
        u, w = np.unravel_index(int(np.argmin(total)), total.shape)
        if not np.isfinite(total[u, w]):
            return None
        chain = [int(w)]
        while chain[-1] != u:
            chain.append(int(self.pred[u, chain[-1]]))
        return np.vstack([p, self.nodes[chain[::-1]], q])


def build_detour_graph(forbidden, roi_ft: tuple[float, float], margin_ft: float,
                       cell_ft: float) -> DetourGraph:
    """The :class:`DetourGraph` of FR polygons ``forbidden`` in an ROI of ``roi_ft``.

    Parameters
    ----------
    forbidden : sequence of array_like
        FR polygons ``(k, 2)``.
    roi_ft : tuple of float
        ``(width, height)``.
    margin_ft : float
        Clearance: FRs are grown by it and the ROI shrunk by it.
    cell_ft : float
        Cell of the sight-line raster (the scenario's).
    """
    polys = tuple(inflate_polygon(np.asarray(p, dtype=np.float64), margin_ft) for p in forbidden)
    box = (margin_ft, roi_ft[0] - margin_ft, margin_ft, roi_ft[1] - margin_ft)
    nodes = _convex_vertices(list(polys)) if polys else np.zeros((0, 2))
    keep = ((nodes[:, 0] >= box[0]) & (nodes[:, 0] <= box[1]) & (nodes[:, 1] >= box[2])
            & (nodes[:, 1] <= box[3]))
    nodes = nodes[keep]
    nv = len(nodes)
    dist = np.full((nv, nv), np.inf)
    pred = np.full((nv, nv), -9999, dtype=np.int64)
    if nv:
        i, j = np.triu_indices(nv, k=1)
        free = _blocked_length(nodes[i], nodes[j], list(polys)) <= 1e-6
        w = np.full((nv, nv), np.inf)
        seg = np.hypot(*(nodes[j] - nodes[i]).T)
        w[i[free], j[free]] = w[j[free], i[free]] = np.maximum(seg[free], 1e-9)
        np.fill_diagonal(w, 0.0)
        graph = np.where(np.isfinite(w), w, 0.0)
        from scipy.sparse.csgraph import shortest_path  # only where used: 0.2-0.6 s

        dist, pred = shortest_path(graph, method="D", directed=False, return_predecessors=True)
        np.fill_diagonal(pred, np.arange(nv))
    return DetourGraph(polys, nodes, dist, pred, box, float(margin_ft),
                       _grown_mask(forbidden, roi_ft, 0.8 * margin_ft, cell_ft), float(cell_ft))


def _grown_mask(forbidden, roi_ft, margin_ft: float, cell_ft: float) -> np.ndarray:
    """Cells whose centre lies in an FR grown by ``margin_ft``."""
    rows, cols = round(roi_ft[1] / cell_ft), round(roi_ft[0] / cell_ft)
    mask = np.zeros((rows, cols), dtype=bool)
    for poly in forbidden:
        grown = inflate_polygon(np.asarray(poly, dtype=np.float64), margin_ft)
        lo, hi = grown.min(axis=0), grown.max(axis=0)
        j0, j1 = max(0, int(lo[0] // cell_ft)), min(cols, int(hi[0] // cell_ft) + 1)
        i0, i1 = max(0, int(lo[1] // cell_ft)), min(rows, int(hi[1] // cell_ft) + 1)
        if j1 <= j0 or i1 <= i0:
            continue
        east, north = np.meshgrid((np.arange(j0, j1) + 0.5) * cell_ft,
                                  (np.arange(i0, i1) + 0.5) * cell_ft)
        mask[i0:i1, j0:j1] |= points_in_polygon(east, north, grown)
    return mask


@njit(cache=True, nogil=True)
def _sight_lines(px, py, targets, counts, mask, cell_ft):
    """Kernel of :meth:`DetourGraph.free`: per target, no sample of ``p -> target`` masked.

    Sample ``k`` of ``counts[t]`` is ``p + k / (counts[t] - 1) * (target - p)``, its cell
    ``floor(north / cell_ft)``, ``floor(east / cell_ft)`` clipped to the mask (the
    floating-point operations of the vectorised form it replaces).
    """
    rows, cols = mask.shape
    out = np.ones(targets.shape[0], dtype=np.bool_)
    for t in range(targets.shape[0]):
        dx = targets[t, 0] - px
        dy = targets[t, 1] - py
        c = counts[t]
        for k in range(c):
            u = k / (c - 1)
            i = min(max(math.floor((py + u * dy) / cell_ft), 0), rows - 1)
            j = min(max(math.floor((px + u * dx) / cell_ft), 0), cols - 1)
            if mask[i, j]:
                out[t] = False
                break
    return out
