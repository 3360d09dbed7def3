"""Waypoints from a flown path: the fewest the tolerance allows, never into an FR (SPEC §12).

A ground station flies a list of waypoints, not a path sampled every 0.1 s. :func:`simplify`
keeps a subset of the path's samples (always the first and the last) such that

- every sample between two kept ones is within ``tolerance_ft`` (3-D: east, north, altitude)
  of the segment joining them. Then every point of the segment is also within the tolerance
  of the flown path: the path runs continuously from one end of the segment to the other, so
  each point of the segment is the foot of some path point within the tolerance of it. The
  polyline and the path are within the tolerance of each other both ways (Hausdorff);
- no segment meets a forbidden cell or leaves the ROI (:class:`Keepout`), unless the flown
  path itself does there, in which case consecutive samples are kept (the path as flown).

The choice is greedy (from each kept sample, the farthest sample that still passes, found by
doubling and bisection), as in the classic "reach as far as the corridor allows" line
simplifications; it keeps no more than a few waypoints over the optimum on flown paths, and
costs ``O(n log n)`` distance evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Keepout", "segment_distances", "simplify"]


@dataclass(frozen=True, eq=False)
class Keepout:
    """Where no segment may go: forbidden cells and outside the ROI.

    Parameters
    ----------
    fr_labels : numpy.ndarray
        ``(rows, cols)`` FR index per cell, ``-1`` outside every FR (the objective's raster,
        :class:`planning.world.arrays.ScenarioArrays`), so "in an FR" means what the objective
        counts.
    cell_ft : float
        Cell edge.

    Raises
    ------
    ValueError
        If the raster is not 2-D or the cell not positive.
    """

    fr_labels: np.ndarray
    cell_ft: float

    def __post_init__(self):
        labels = np.asarray(self.fr_labels)
        if labels.ndim != 2 or not self.cell_ft > 0:
            raise ValueError("keepout: fr_labels must be 2-D and cell_ft > 0")
        object.__setattr__(self, "fr_labels", labels)

    @property
    def size_ft(self) -> tuple[float, float]:
        """ROI ``(width, height)``."""
        rows, cols = self.fr_labels.shape
        return cols * self.cell_ft, rows * self.cell_ft

    def blocked(self, east, north) -> np.ndarray:
        """Whether each point is outside the ROI or in a forbidden cell."""
        e = np.asarray(east, dtype=np.float64)
        n = np.asarray(north, dtype=np.float64)
        width, height = self.size_ft
        out = (e < 0) | (e > width) | (n < 0) | (n > height)
        rows, cols = self.fr_labels.shape
        i = np.clip(np.floor(n / self.cell_ft).astype(np.int64), 0, rows - 1)
        j = np.clip(np.floor(e / self.cell_ft).astype(np.int64), 0, cols - 1)
        return out | (self.fr_labels[i, j] >= 0)

    def crosses(self, a, b) -> bool:
        """Whether the segment ``a -> b`` (``(east, north)``) meets a blocked point.

        Tested at spacing ``cell_ft / 4`` and both ends: a segment cannot pass through a cell
        without a test point in it unless it only clips a corner by less than a quarter cell.
        """
        a = np.asarray(a, dtype=np.float64)[:2]
        b = np.asarray(b, dtype=np.float64)[:2]
        k = max(2, int(np.ceil(np.hypot(*(b - a)) / (0.25 * self.cell_ft))) + 1)
        s = np.linspace(0.0, 1.0, k)[:, None]
        p = a + s * (b - a)
        return bool(self.blocked(p[:, 0], p[:, 1]).any())


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance of each row of ``points`` to the segment ``a -> b`` (any dimension)."""
    d = b - a
    dd = float(d @ d)
    rel = points - a
    t = np.zeros(len(points)) if dd == 0.0 else np.clip(rel @ d / dd, 0.0, 1.0)
    return np.linalg.norm(rel - t[:, None] * d, axis=1)


def simplify(points, tolerance_ft: float, keepout: Keepout | None = None) -> np.ndarray:
    """Indices of the samples of ``points`` to keep as waypoints (module docstring).

    Parameters
    ----------
    points : array_like
        ``(n, 3)`` path samples ``(east, north, alt)`` in ft, in flight order, ``n >= 2``.
    tolerance_ft : float
        Largest distance between a sample and the segment that replaces it, ``> 0``.
    keepout : Keepout, optional
        Forbidden cells and the ROI; without it only the tolerance is checked.

    Returns
    -------
    numpy.ndarray
        Increasing ``int64`` indices, starting with 0 and ending with ``n - 1``.

    Raises
    ------
    ValueError
        If ``points`` is not ``(n >= 2, 3)`` finite or the tolerance is not positive.
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.isfinite(p).all():
        raise ValueError("simplify: points must be (n >= 2, 3) finite (east, north, alt)")
    if not tolerance_ft > 0:
        raise ValueError(f"simplify: tolerance_ft must be > 0, got {tolerance_ft}")
    n = len(p)

    def fits(i: int, j: int) -> bool:
        return j == i + 1 or bool(
            segment_distances(p[i + 1:j], p[i], p[j]).max() <= tolerance_ft)

    def clear(i: int, j: int) -> bool:
        return j == i + 1 or keepout is None or not keepout.crosses(p[i], p[j])

    keep = [0]
    i = 0
    while i < n - 1:
        # doubling: the first step that no longer fits bounds the reach
        good, step = i + 1, 1
        while good < n - 1:
            j = min(i + 2 * step, n - 1)
            if not fits(i, j):
                bad = j
                break
            good, step = j, 2 * step
        else:
            bad = None
        if bad is not None:  # bisection between the last fit and the first misfit
            while bad - good > 1:
                mid = (good + bad) // 2
                if fits(i, mid):
                    good = mid
                else:
                    bad = mid
        while not clear(i, good):  # back off until the segment stays out of FRs and the ROI
            good -= 1
            while not fits(i, good):
                good -= 1
        keep.append(good)
        i = good
    return np.asarray(keep, dtype=np.int64)
