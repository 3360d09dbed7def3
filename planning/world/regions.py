"""Region rasters on the cell grid: DR/FR labels, centres, areas, and the FR penalty base map.

A cell belongs to a polygon when its centre does (SPEC §2). Labels are the region's 0-based
index in file order, ``-1`` outside. The FR penalty base map is the 4-connectivity (taxicab)
distance transform of each FR mask: 1 on the FR's border cells, growing toward its centre
(§3.1, Fig. 3a), 0 outside every FR.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planning.world.scenario import Region, Roi, Scenario

__all__ = ["RegionRasters", "grown_forbidden", "label_grid", "penalty_base", "rasterize",
           "taxicab_depth"]


@dataclass(frozen=True, eq=False)
class RegionRasters:
    """Label grids and per-region figures of one scenario (all arrays read-only).

    Attributes
    ----------
    cell_ft : float
        Cell edge.
    dr_labels, fr_labels : numpy.ndarray
        ``(rows, cols)`` int32: index of the DR / FR containing the cell centre, ``-1`` if none.
    dr_ids, fr_ids : tuple of str
        Region ids in label order.
    dr_centers, fr_centers : numpy.ndarray
        ``(K, 2)`` polygon centroids ``(east, north)`` in ft.
    dr_cell_counts, fr_cell_counts : numpy.ndarray
        ``(K,)`` int64 number of cells of each region.
    dr_areas_ft2, fr_areas_ft2 : numpy.ndarray
        ``(K,)`` rasterized areas, cell count times cell area.
    fr_penalty_base : numpy.ndarray
        ``(rows, cols)`` float64 taxicab depth inside FRs (1 at the border), 0 outside.
    """

    cell_ft: float
    dr_labels: np.ndarray
    fr_labels: np.ndarray
    dr_ids: tuple[str, ...]
    fr_ids: tuple[str, ...]
    dr_centers: np.ndarray
    fr_centers: np.ndarray
    dr_cell_counts: np.ndarray
    fr_cell_counts: np.ndarray
    dr_areas_ft2: np.ndarray
    fr_areas_ft2: np.ndarray
    fr_penalty_base: np.ndarray

    def __post_init__(self):
        for name in (
            "dr_labels",
            "fr_labels",
            "dr_centers",
            "fr_centers",
            "dr_cell_counts",
            "fr_cell_counts",
            "dr_areas_ft2",
            "fr_areas_ft2",
            "fr_penalty_base",
        ):
            getattr(self, name).setflags(write=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(rows, cols)``."""
        return self.dr_labels.shape


def label_grid(roi: Roi, regions: tuple[Region, ...]) -> np.ndarray:
    """Label each cell with the index of the region containing its centre (``-1`` if none).

    Only the cells inside each polygon's bounding box are tested, a row at a time
    (:func:`_inside_rows`).
    """
    rows, cols = roi.shape
    c = roi.cell_ft
    labels = np.full((rows, cols), -1, dtype=np.int32)
    for k, region in enumerate(regions):
        lo, hi = region.polygon.min(axis=0), region.polygon.max(axis=0)
        j0, j1 = max(0, int(np.floor(lo[0] / c - 0.5))), min(cols, int(np.ceil(hi[0] / c + 0.5)))
        i0, i1 = max(0, int(np.floor(lo[1] / c - 0.5))), min(rows, int(np.ceil(hi[1] / c + 0.5)))
        if j1 <= j0 or i1 <= i0:
            continue
        east, north = (np.arange(j0, j1) + 0.5) * c, (np.arange(i0, i1) + 0.5) * c
        inside = _inside_rows(region.polygon, east, north)
        labels[i0:i1, j0:j1][inside] = k
    return labels


def _inside_rows(poly: np.ndarray, east: np.ndarray, north: np.ndarray) -> np.ndarray:
    """:func:`planning.world.geometry.points_in_polygon` on the grid ``north x east``.

    The same even-odd rule with the same arithmetic, so the same cells, but by scanline: for
    each row the edges it straddles give their crossing eastings once, sorted, and a cell is
    inside when an odd number of them lie east of it. That costs (rows x edges) instead of
    (cells x edges): a 5,000-vertex region over 90,000 cells takes milliseconds, not seconds.
    """
    e0, n0 = poly[:, 0], poly[:, 1]
    e1, n1 = np.roll(e0, -1), np.roll(n0, -1)
    inside = np.zeros((len(north), len(east)), dtype=bool)
    for i, y in enumerate(north):
        s = (n0 > y) != (n1 > y)  # never true for a horizontal edge
        if not s.any():
            continue
        crossings = np.sort(e0[s] + (y - n0[s]) * (e1[s] - e0[s]) / (n1[s] - n0[s]))
        east_of = len(crossings) - np.searchsorted(crossings, east, side="right")
        inside[i] = east_of % 2 == 1
    return inside


def taxicab_depth(mask: np.ndarray) -> np.ndarray:
    """4-connectivity distance from each ``True`` cell to the nearest ``False`` cell.

    Cells beyond the grid count as outside, so a region touching the ROI edge still has depth 1
    there (§3.1, Fig. 3a).
    """
    from scipy import ndimage  # scipy's import is 0.2-0.6 s: only where used

    padded = np.pad(mask, 1, constant_values=False)
    depth = ndimage.distance_transform_cdt(padded, metric="taxicab")
    return depth[1:-1, 1:-1].astype(np.float64)


def grown_forbidden(scenario: Scenario) -> tuple[np.ndarray, ...]:
    """The FR polygons grown by ``regions.fr_margin_ft`` plus half a cell's diagonal.

    What the rasters mark forbidden ([13/14]): a cell is an FR cell when its centre lies
    within the margin of an FR, and the extra half diagonal makes that conservative — every
    point of a cell outside the grown polygons is at least the margin from every FR.
    Without a margin, the FR polygons themselves.
    """
    margin = scenario.regions.fr_margin_ft
    polys = [np.asarray(r.polygon, dtype=np.float64) for r in scenario.regions.forbidden]
    if margin <= 0:
        return tuple(polys)
    from shapely.geometry import Polygon

    # the buffer's arcs are polygons inside the true circles: 0.3 ft more covers them
    grow = margin + scenario.roi.cell_ft * math.sqrt(0.5) + 0.3
    return tuple(np.asarray(Polygon(p).buffer(grow, quad_segs=16).exterior.coords)[:-1]
                 for p in polys)


def rasterize(scenario: Scenario) -> RegionRasters:
    """Rasterize the scenario's DRs and FRs (grown by the FR margin) on its cell grid."""
    roi = scenario.roi
    desired, forbidden = scenario.regions.desired, scenario.regions.forbidden
    dr_labels = label_grid(roi, desired)
    fr_labels = label_grid(roi, tuple(_Outline(p) for p in grown_forbidden(scenario)))
    cell_area = roi.cell_ft**2
    dr_counts = np.bincount(dr_labels[dr_labels >= 0], minlength=len(desired)).astype(np.int64)
    fr_counts = np.bincount(fr_labels[fr_labels >= 0], minlength=len(forbidden)).astype(np.int64)
    return RegionRasters(
        cell_ft=roi.cell_ft,
        dr_labels=dr_labels,
        fr_labels=fr_labels,
        dr_ids=tuple(r.id for r in desired),
        fr_ids=tuple(r.id for r in forbidden),
        dr_centers=_centers(desired),
        fr_centers=_centers(forbidden),
        dr_cell_counts=dr_counts,
        fr_cell_counts=fr_counts,
        dr_areas_ft2=dr_counts * cell_area,
        fr_areas_ft2=fr_counts * cell_area,
        fr_penalty_base=penalty_base(fr_labels, len(forbidden)),
    )


class _Outline:
    """A polygon where :func:`label_grid` wants a region (the grown FRs)."""

    def __init__(self, polygon: np.ndarray):
        self.polygon = polygon


def penalty_base(labels: np.ndarray, count: int) -> np.ndarray:
    """The FR penalty base map of labels ``0 .. count-1``: taxicab depth, 0 outside (§3.1).

    Each FR on its own, so that two FRs a cell apart keep their borders.
    """
    from scipy import ndimage  # scipy's import is 0.2-0.6 s: only where used

    base = np.zeros(labels.shape)
    for k, box in enumerate(ndimage.find_objects(labels + 1, max_label=count)):
        if box is not None:
            mask = labels[box] == k
            base[box][mask] = taxicab_depth(mask)[mask]
    return base


def _centers(regions: tuple[Region, ...]) -> np.ndarray:
    return np.array([r.center for r in regions], dtype=np.float64).reshape(-1, 2)
