"""Collected information (CI, §3.1 eq. 1–6 with SPEC §5's corrections).

The camera is fixed under the UAV; its footprint is three nested squares aligned with the
heading, with half base edge ``r_k = agl * tan(angle_k / 2)`` (SPEC §5; the paper's eq. 1–3
``cos(angle) * altitude`` would make the outer ring the smallest). A DR cell whose centre
lies in ring ``k`` (ring 1 = inner square, the best) of a footprint taken at height ``agl``
gets the resolution value ``alpha_k / agl``; every cell keeps the best value it was ever
seen with (§3.1: a later, better image replaces an earlier one), and

    CI = sum over DR cells of best value * cell area          [ft² / ft = ft]

Images taken below ``min_agl_ft`` are valued as if taken at ``min_agl_ft`` (the footprint
itself keeps its true, smaller size): illegal low flight buys no resolution.

The map holds one value per DR cell (the compact DR-cell map of
:class:`~planning.world.arrays.ScenarioArrays`), so resetting it costs #DR cells. A team
map is the element-wise maximum of the UAVs' maps (SPEC §5, multi-UAV).

The numba kernels are private; :func:`collect_information` is their typed entry point and
:func:`reference_coverage` is the pure-Python twin used by the agreement test.

Footprint sampling (:func:`footprint_samples`): a footprint is taken at the first sample,
then whenever at least ``info_dt_s`` (1 s) has passed since the last one **or** the UAV has
moved by at least the inner ring's half edge ``r_1``. The second rule keeps the inner
(best) ring's swath gap-free at low AGL, where 1 s of flight is longer than the inner
square; at the paper's altitudes the 1 s rule dominates. Footprints are placed at the
trajectory's own samples (0.1 s from the simulator), no interpolation.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planning.world.arrays import ScenarioArrays

__all__ = [
    "collect_information",
    "coverage_info",
    "dr_cell_centres",
    "footprint_samples",
    "new_coverage",
    "reference_coverage",
    "team_coverage",
    "team_shares",
]

_EPS_T = 1e-9


@numba.njit(cache=True, nogil=True, inline="always")
def _inside(j, dy, r, east, s, c, cell_ft):
    """Whether the centre of cell column ``j`` on a row ``dy`` off the UAV is in square ``r``."""
    dx = (j + 0.5) * cell_ft - east
    a = abs(dx * s + dy * c)
    b = abs(dx * c - dy * s)
    return (a if a > b else b) <= r


@numba.njit(cache=True, nogil=True)
def _row_span(dy, r, east, s, c, inv_s, inv_c, ext, cell_ft):
    """Columns ``(j0, j1)`` whose centres lie in the square of half edge ``r`` on one row.

    The square is the heading-aligned ``|dx*s + dy*c| <= r`` (along track) and
    ``|dx*c - dy*s| <= r`` (across track); on a row it is one interval of ``dx``, clamped to
    the footprint's half extent ``ext``. Ends that fall within a (generous) float-error bound
    of a cell centre are settled with the exact per-cell test, so the span is exactly the
    set of cells the per-cell rule accepts, near-axis headings included. Empty spans have
    ``j1 < j0``. ``inv_s`` and ``inv_c`` are ``1/s`` and ``1/c`` (unused below 1e-9).
    """
    lim = ext + cell_ft
    xlo = -lim
    xhi = lim
    scale = 1.0
    scan = False
    if abs(s) < 1e-9:  # along-track edges parallel to the row: decide the row exactly
        m = abs(dy * c)
        slack = lim * abs(s) + 1e-12 * (r + abs(dy))
        if m > r + slack:
            return 0, -1
        scan = m >= r - slack
    else:
        a0 = (-r - dy * c) * inv_s
        a1 = (r - dy * c) * inv_s
        xlo = max(xlo, min(a0, a1))
        xhi = min(xhi, max(a0, a1))
        scale = max(scale, abs(inv_s))
    if abs(c) < 1e-9:  # across-track edges parallel to the row
        m = abs(dy * s)
        slack = lim * abs(c) + 1e-12 * (r + abs(dy))
        if m > r + slack:
            return 0, -1
        scan = scan or m >= r - slack
    else:
        b0 = (-r + dy * s) * inv_c
        b1 = (r + dy * s) * inv_c
        xlo = max(xlo, min(b0, b1))
        xhi = min(xhi, max(b0, b1))
        scale = max(scale, abs(inv_c))
    inv_cell = 1.0 / cell_ft
    # Generous bound (cells) on the float error of the interval ends (~1000x round-off).
    tol = 1e-12 * (r + abs(dy) + abs(east) + lim) * scale * inv_cell
    if scan or tol > 0.25:  # borderline or ill-conditioned row: scan its cells exactly
        if tol > 0.25:  # the computed ends mean nothing: scan the whole clamped row
            xlo = -lim
            xhi = lim
        j0 = math.ceil((east + xlo) * inv_cell - 0.5) - 1
        j1 = math.floor((east + xhi) * inv_cell - 0.5) + 1
        while j0 <= j1 and not _inside(j0, dy, r, east, s, c, cell_ft):
            j0 += 1
        while j1 >= j0 and not _inside(j1, dy, r, east, s, c, cell_ft):
            j1 -= 1
        return j0, j1
    u0 = (east + xlo) * inv_cell - 0.5
    u1 = (east + xhi) * inv_cell - 0.5
    if u0 > u1:
        if u0 - u1 > tol:
            return 0, -1
        # Borderline empty: scan the few candidate cells exactly.
        j0 = math.floor(u1) - 1
        j1 = math.ceil(u0) + 1
        while j0 <= j1 and not _inside(j0, dy, r, east, s, c, cell_ft):
            j0 += 1
        while j1 >= j0 and not _inside(j1, dy, r, east, s, c, cell_ft):
            j1 -= 1
        return j0, j1
    j0 = math.ceil(u0)
    j1 = math.floor(u1)
    f0 = j0 - u0
    if f0 < tol or f0 > 1.0 - tol:
        while j0 <= j1 and not _inside(j0, dy, r, east, s, c, cell_ft):
            j0 += 1
        while _inside(j0 - 1, dy, r, east, s, c, cell_ft):
            j0 -= 1
    f1 = u1 - j1
    if f1 < tol or f1 > 1.0 - tol:
        while j1 >= j0 and not _inside(j1, dy, r, east, s, c, cell_ft):
            j1 -= 1
        while _inside(j1 + 1, dy, r, east, s, c, cell_ft):
            j1 += 1
    return j0, j1


@numba.njit(cache=True, nogil=True, inline="always")
def _improvable(value, agl, min_agl, ring_w0):
    """Whether a DR cell holding ``value`` can still gain from a UAV at height ``agl``.

    It holds less than the inner ring would give it from there (``ring_w0 / max(agl,
    min_agl)``, the images below ``min_agl`` valued at ``min_agl``).
    """
    return value < ring_w0 / max(agl, min_agl) * (1.0 - 1e-9)


@numba.njit(cache=True, nogil=True, inline="always")
def _new_ahead(east, north, heading, agl, min_agl, ring_w0, tan1, cell_ft, cell_index,
               coverage):
    """Whether the inner ring's leading edge sweeps DR area still to gain (SPEC §11).

    The cell judged is one cell beyond the inner ring's front edge, ``r1 + cell_ft`` ahead
    along the footprint heading: the UAV's own earlier footprints on its way there (spaced at
    most ``r1``) never reach it, so a first pass counts as new and a second pass, by itself or
    a team-mate, does not. (The cell *under* the UAV is always inside its own last footprint's
    inner ring, so it cannot tell a first pass from a second.) ``False`` when that cell is
    not a DR cell: the last ``r1`` of a pass images nothing new on the track. Both
    ``over_new_dr_s`` (:mod:`~planning.objective.kernel`) and the seconds ledger's ``new_dr``
    (:mod:`~planning.objective.ledger`) count with it.
    """
    ahead = agl * tan1 + cell_ft
    i = math.floor((north + ahead * math.cos(heading)) / cell_ft)
    j = math.floor((east + ahead * math.sin(heading)) / cell_ft)
    if i < 0 or j < 0 or i >= cell_index.shape[0] or j >= cell_index.shape[1]:
        return False
    idx = cell_index[i, j]
    if idx < 0:
        return False
    return _improvable(coverage[idx], agl, min_agl, ring_w0)


@numba.njit(cache=True, nogil=True, inline="always")
def _update_run(i, ja, jb, val, cell_index, cell_region, coverage, counts):
    """Keep the best value (§3.1) on cells ``ja..jb`` of row ``i``; count first sightings."""
    improved = 0
    for j in range(ja, jb + 1):
        idx = cell_index[i, j]
        if idx >= 0:
            old = coverage[idx]
            if val > old:
                if old == 0.0:
                    counts[cell_region[idx]] += 1
                coverage[idx] = val
                improved += 1
    return improved


@numba.njit(cache=True, nogil=True)
def _apply_footprint(east, north, heading, agl, value_agl, tan_half, ring_w, cell_ft,
                     cell_index, cell_region, row_lo, row_hi, dr_boxes, coverage, counts):
    """Apply one footprint (eq. 4 per cell) to the compact DR-cell map in place.

    Skipped at once if its bounding box misses every DR's box; otherwise only rows holding
    DR cells are visited, and on each row the nested ring spans (inner ring 1 = best) are
    clipped to the row's DR span. Returns the number of cells whose value improved.
    """
    if agl <= 0.0:
        return 0
    r1 = agl * tan_half[0]
    r2 = agl * tan_half[1]
    r3 = agl * tan_half[2]
    s = math.sin(heading)  # forward unit vector (east, north) = (sin h, cos h)
    c = math.cos(heading)  # right unit vector (east, north) = (cos h, -sin h)
    ext = r3 * (abs(s) + abs(c)) * (1.0 + 1e-12) + 1e-9  # outer bound, conservative
    hit = False
    for k in range(dr_boxes.shape[0]):
        if (east + ext >= dr_boxes[k, 0] and east - ext <= dr_boxes[k, 1]
                and north + ext >= dr_boxes[k, 2] and north - ext <= dr_boxes[k, 3]):
            hit = True
            break
    if not hit:
        return 0
    rows = cell_index.shape[0]
    cols = cell_index.shape[1]
    i0 = max(0, math.ceil((north - ext) / cell_ft - 0.5) - 1)
    i1 = min(rows - 1, math.floor((north + ext) / cell_ft - 0.5) + 1)
    v1 = ring_w[0] / value_agl
    v2 = ring_w[1] / value_agl
    v3 = ring_w[2] / value_agl
    inv_s = 1.0 / s if abs(s) >= 1e-9 else 0.0
    inv_c = 1.0 / c if abs(c) >= 1e-9 else 0.0
    j_min = math.floor((east - ext) / cell_ft - 0.5)  # footprint's column range
    j_max = math.ceil((east + ext) / cell_ft - 0.5)
    reach2 = r2 * (abs(s) + abs(c)) * (1.0 + 1e-12) + 1e-9  # conservative row reach
    reach1 = r1 * (abs(s) + abs(c)) * (1.0 + 1e-12) + 1e-9
    improved = 0
    for i in range(i0, i1 + 1):
        lo = max(row_lo[i], 0, j_min)
        hi = min(row_hi[i], cols - 1, j_max)
        if lo > hi:  # no DR cell of this row under the footprint's box
            continue
        dy = (i + 0.5) * cell_ft - north
        a3, b3 = _row_span(dy, r3, east, s, c, inv_s, inv_c, ext, cell_ft)
        if b3 < a3 or b3 < lo or a3 > hi:
            continue
        a2, b2 = 0, -1
        if abs(dy) <= reach2:
            a2, b2 = _row_span(dy, r2, east, s, c, inv_s, inv_c, ext, cell_ft)
        if b2 < a2:  # ring 3 only on this row
            improved += _update_run(i, max(a3, lo), min(b3, hi), v3, cell_index, cell_region,
                                    coverage, counts)
            continue
        a1, b1 = 0, -1
        if abs(dy) <= reach1:
            a1, b1 = _row_span(dy, r1, east, s, c, inv_s, inv_c, ext, cell_ft)
        if b1 < a1:  # no inner-ring cell: split ring 2 at its middle, nothing between
            a1 = b2 + 1
            b1 = b2
        improved += _update_run(i, max(a3, lo), min(a2 - 1, hi), v3, cell_index, cell_region,
                                coverage, counts)
        improved += _update_run(i, max(a2, lo), min(a1 - 1, hi), v2, cell_index, cell_region,
                                coverage, counts)
        improved += _update_run(i, max(a1, lo), min(b1, hi), v1, cell_index, cell_region,
                                coverage, counts)
        improved += _update_run(i, max(b1 + 1, lo), min(b2, hi), v2, cell_index, cell_region,
                                coverage, counts)
        improved += _update_run(i, max(b2 + 1, lo), min(b3, hi), v3, cell_index, cell_region,
                                coverage, counts)
    return improved


@numba.njit(cache=True, nogil=True)
def _collect_many(east, north, heading, agl, min_agl, tan_half, ring_w, cell_ft, cell_index,
                  cell_region, row_lo, row_hi, dr_boxes, coverage, counts):
    for q in range(east.shape[0]):
        _apply_footprint(east[q], north[q], heading[q], agl[q], max(agl[q], min_agl), tan_half,
                         ring_w, cell_ft, cell_index, cell_region, row_lo, row_hi, dr_boxes,
                         coverage, counts)


@numba.njit(cache=True, nogil=True)
def _due(t, e, n, t_last, e_last, n_last, r1, info_dt):
    """Footprint due: ``info_dt`` elapsed or moved by ``r1`` since the last footprint."""
    if t - t_last >= info_dt - _EPS_T:
        return True
    de = e - e_last
    dn = n - n_last
    return de * de + dn * dn >= r1 * r1


@numba.njit(cache=True, nogil=True)
def _select(t, e, n, agl, tan1, info_dt, out):
    count = 0
    t_last = 0.0
    e_last = 0.0
    n_last = 0.0
    for q in range(t.shape[0]):
        if q == 0 or _due(t[q], e[q], n[q], t_last, e_last, n_last, max(agl[q], 0.0) * tan1,
                          info_dt):
            out[count] = q
            count += 1
            t_last = t[q]
            e_last = e[q]
            n_last = n[q]
    return count


# ---------------------------------------------------------------------- public wrappers


def new_coverage(arrays: ScenarioArrays) -> np.ndarray:
    """A fresh compact DR-cell map, ``(M,)`` float64 zeros (nothing collected)."""
    return np.zeros(arrays.n_dr_cells)


def footprint_samples(arrays: ScenarioArrays, t_s, east_ft, north_ft, agl_ft,
                      info_dt_s: float = 1.0) -> np.ndarray:
    """Indices of the trajectory samples where footprints are taken.

    Parameters
    ----------
    arrays : ScenarioArrays
    t_s, east_ft, north_ft, agl_ft : array_like
        ``(n,)`` samples of the flown trajectory, increasing in time.
    info_dt_s : float
        Longest time between footprints (at most 1 s, §3.1 / SPEC §4).

    Returns
    -------
    numpy.ndarray
        ``(m,)`` int64 sample indices, the first is 0.

    Notes
    -----
    This routine is jit-compiled by Numba.
    """
    t = np.asarray(t_s, dtype=np.float64)
    e = np.asarray(east_ft, dtype=np.float64)
    n = np.asarray(north_ft, dtype=np.float64)
    a = np.asarray(agl_ft, dtype=np.float64)
    out = np.empty(t.shape[0], dtype=np.int64)
    m = _select(t, e, n, a, float(arrays.tan_half[0]), float(info_dt_s), out)
    return out[:m].copy()


def collect_information(arrays: ScenarioArrays, east_ft, north_ft, agl_ft, heading_rad,
                        coverage: np.ndarray | None = None,
                        counts: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Apply one footprint per given sample to a DR-cell map (kept best value per cell).

    Parameters
    ----------
    arrays : ScenarioArrays
    east_ft, north_ft, agl_ft, heading_rad : array_like
        ``(m,)`` footprint centres, heights above the terrain under the UAV, and headings
        (clockwise from North); every entry is one footprint.
    coverage : numpy.ndarray, optional
        ``(M,)`` float64 map to update in place; a fresh one if omitted.
    counts : numpy.ndarray, optional
        ``(K,)`` int64 number of collected (value > 0) cells per DR, updated in place; it must
        agree with ``coverage`` (recomputed from it if omitted).

    Returns
    -------
    coverage : numpy.ndarray
        ``(M,)`` best value per DR cell (``alpha_k / agl``, 1/ft), 0 where never seen.
    counts : numpy.ndarray
        ``(K,)`` collected cells per DR.

    Notes
    -----
    This routine is jit-compiled by Numba.
    """
    e = np.ascontiguousarray(east_ft, dtype=np.float64)
    n = np.ascontiguousarray(north_ft, dtype=np.float64)
    a = np.ascontiguousarray(agl_ft, dtype=np.float64)
    h = np.ascontiguousarray(heading_rad, dtype=np.float64)
    if not (e.shape == n.shape == a.shape == h.shape) or e.ndim != 1:
        raise ValueError("east, north, agl and heading must be equal-length 1-D arrays")
    cov = new_coverage(arrays) if coverage is None else coverage
    if cov.shape != (arrays.n_dr_cells,) or cov.dtype != np.float64:
        raise ValueError("coverage must be a float64 array of one value per DR cell")
    if counts is None:
        counts = np.bincount(arrays.dr_cell_region[cov > 0], minlength=arrays.n_dr).astype(np.int64)
    _collect_many(e, n, h, a, float(arrays.min_agl_ft), arrays.tan_half, arrays.ring_weights,
                  float(arrays.cell_ft), arrays.dr_cell_index, arrays.dr_cell_region,
                  arrays.dr_row_lo, arrays.dr_row_hi, arrays.dr_boxes, cov, counts)
    return cov, counts


def coverage_info(arrays: ScenarioArrays,
                  coverage: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """CI of a DR-cell map, in total and per DR.

    Returns
    -------
    ci : float
        ``sum(best value) * cell area`` (ft).
    dr_info : numpy.ndarray
        ``(K,)`` CI per DR.
    dr_collected_ft2 : numpy.ndarray
        ``(K,)`` area of each DR's cells seen at least once.
    """
    area = arrays.cell_area_ft2
    dr_info = np.bincount(arrays.dr_cell_region, weights=coverage, minlength=arrays.n_dr) * area
    seen = np.bincount(arrays.dr_cell_region, weights=(coverage > 0).astype(np.float64),
                       minlength=arrays.n_dr) * area
    return float(dr_info.sum()), dr_info, seen


def dr_cell_centres(arrays: ScenarioArrays) -> np.ndarray:
    """``(M, 2)`` east/north centre of every compact DR cell."""
    rows, cols = np.nonzero(arrays.dr_cell_index >= 0)
    order = arrays.dr_cell_index[rows, cols]
    out = np.empty((len(order), 2), dtype=np.float64)
    out[order, 0] = (cols + 0.5) * arrays.cell_ft
    out[order, 1] = (rows + 0.5) * arrays.cell_ft
    return out


def team_shares(arrays: ScenarioArrays, coverages) -> tuple[np.ndarray, np.ndarray]:
    """The team map and each UAV's share of its CI: ``(team (M,), shares (U,))``.

    Each cell is credited once, to the first UAV holding its best value (SPEC §11).
    """
    stack = np.stack([np.asarray(c, dtype=np.float64) for c in coverages])
    team = stack.max(axis=0)
    owner = np.argmax(stack, axis=0)
    shares = np.bincount(owner, weights=team, minlength=len(stack)) * arrays.cell_area_ft2
    return team, shares


def team_coverage(coverages) -> np.ndarray:
    """Team DR-cell map: each cell's best value over all UAVs' maps (SPEC §5)."""
    maps = list(coverages)
    if not maps:
        raise ValueError("at least one coverage map is needed")
    out = maps[0].copy()
    for m in maps[1:]:
        np.maximum(out, m, out=out)
    return out


def reference_coverage(arrays: ScenarioArrays, east_ft, north_ft, agl_ft, heading_rad,
                       coverage: np.ndarray | None = None) -> np.ndarray:
    """Pure-Python twin of :func:`collect_information` (tests only: slow, obviously right).

    Every footprint is tested against every DR cell centre, with no bounding boxes.
    """
    ce, cn = dr_cell_centres(arrays).T
    cov = np.zeros(arrays.n_dr_cells) if coverage is None else coverage.copy()
    for e, n, agl, h in zip(east_ft, north_ft, agl_ft, heading_rad, strict=True):
        if agl <= 0:
            continue
        s, c = math.sin(h), math.cos(h)
        dx, dy = ce - e, cn - n
        m = np.maximum(np.abs(dx * s + dy * c), np.abs(dx * c - dy * s))
        value_agl = max(agl, arrays.min_agl_ft)
        vals = np.zeros_like(m)
        for k in (2, 1, 0):  # inner ring last, so it wins
            vals[m <= agl * arrays.tan_half[k]] = arrays.ring_weights[k] / value_agl
        np.maximum(cov, vals, out=cov)
    return cov
