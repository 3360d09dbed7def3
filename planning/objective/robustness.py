"""How robust a plan is: re-flown under gust realisations, which tolerances it keeps (SPEC §13).

A plan is made for the mean wind; the aircraft meets turbulence. :func:`draw_row` scores one
realisation of it — every UAV's commands flown through its own Dryden gusts
(:mod:`planning.flight.dryden`) — and :func:`summarize_draws` turns the rows of many
realisations into, per UAV and for the team, the share of draws that keep every tolerance of
a good plan (SPEC §7, :func:`planning.objective.reference.feasible_rows`; for the team: every
UAV in the same draw), the 5th-percentile information, and the worst FR clearance.

FR clearance (:func:`fr_clearance_ft`) is the smallest signed horizontal distance from the
flown ground track (every sample) to the boundary of any forbidden region: positive outside
all of them, negative inside one (how deep the track went).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planning.objective.evaluation import Evaluation
from planning.objective.reference import feasible_rows
from planning.objective.rows import evaluation_row
from planning.objective.task import UavTask

__all__ = ["METRICS", "draw_row", "fr_clearance_ft", "summarize_draws"]

#: Per-UAV figures of one draw, in row order (then the same for the team). The first five are
#: 1/0 flags: every tolerance kept, and each on its own: 0 s inside FRs and outside the ROI,
#: the final point within its tolerances, every assigned DR visited, never below the minimum
#: AGL (and no crash).
METRICS = ("ok", "fr_free", "final_ok", "dr_visited", "agl_ok", "info", "fr_clearance_ft",
           "final_error_ft", "final_alt_error_ft", "min_agl_ft")
_FLAGS = METRICS[:5]
_M = {m: i for i, m in enumerate(METRICS)}


@numba.njit(cache=True, nogil=True)
def _min_clearance(east, north, vx, vy, start, boxes):
    """Smallest signed distance from the points to the polygons (negative inside one).

    Polygon ``k`` has vertices ``vx/vy[start[k]:start[k + 1]]``; ``boxes[k]`` is its bounding
    box ``(e_lo, n_lo, e_hi, n_hi)``. A polygon whose box is farther from a point than the
    best clearance found so far cannot lower it and is skipped.
    """
    best = np.inf
    n_poly = start.shape[0] - 1
    for i in range(east.shape[0]):
        px = east[i]
        py = north[i]
        for k in range(n_poly):
            dx = max(boxes[k, 0] - px, 0.0, px - boxes[k, 2])
            dy = max(boxes[k, 1] - py, 0.0, py - boxes[k, 3])
            if best >= 0.0 and dx * dx + dy * dy >= best * best:
                continue
            d2 = np.inf
            inside = False
            a = start[k]
            b = start[k + 1]
            jx = vx[b - 1]
            jy = vy[b - 1]
            for j in range(a, b):
                ix = vx[j]
                iy = vy[j]
                ex = ix - jx
                ey = iy - jy
                ll = ex * ex + ey * ey
                t = 0.0
                if ll > 0.0:
                    t = ((px - jx) * ex + (py - jy) * ey) / ll
                    t = min(max(t, 0.0), 1.0)
                gx = jx + t * ex - px
                gy = jy + t * ey - py
                g2 = gx * gx + gy * gy
                if g2 < d2:
                    d2 = g2
                if (iy > py) != (jy > py) and px < (jx - ix) * (py - iy) / (jy - iy) + ix:
                    inside = not inside
                jx = ix
                jy = iy
            d = -math.sqrt(d2) if inside else math.sqrt(d2)
            if d < best:
                best = d
    return best


def fr_clearance_ft(east_ft, north_ft, forbidden) -> float:
    """Smallest signed distance [ft] from the track to any FR boundary (module docstring).

    Parameters
    ----------
    east_ft, north_ft : array_like
        ``(n,)`` ground track.
    forbidden : sequence of numpy.ndarray
        FR polygons, ``(k, 2)`` (east, north) each.

    Returns
    -------
    float
        ``inf`` without FRs or samples.
    """
    polys = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in forbidden]
    if not polys:
        return math.inf
    start = np.cumsum([0] + [len(p) for p in polys]).astype(np.int64)
    v = np.concatenate(polys)
    boxes = np.array([np.r_[p.min(axis=0), p.max(axis=0)] for p in polys])
    return float(_min_clearance(np.ascontiguousarray(east_ft, dtype=np.float64),
                                np.ascontiguousarray(north_ft, dtype=np.float64),
                                np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]),
                                start, boxes))


def _uav_figures(ev: Evaluation, task: UavTask, min_agl_ft: float, clearance: float) -> list:
    row = evaluation_row(ev, task.dr_order)
    ok = bool(feasible_rows(row, task.tolerances, min_agl_ft)[0])
    fr_free = ev.forbidden_s <= 0.0 and ev.outside_roi_s <= 0.0
    final_ok = bool(task.tolerances.final_ok(ev.final_horizontal_ft, ev.final_alt_error_ft))
    visited = all(bool(ev.dr_visited[k]) for k in task.dr_order)
    agl_ok = ev.min_agl_ft >= min_agl_ft and not ev.crashed
    return [float(ok), float(fr_free), float(final_ok), float(visited), float(agl_ok),
            ev.components.info, clearance, ev.final_horizontal_ft, ev.final_alt_error_ft,
            ev.min_agl_ft]


def draw_row(evaluations, tasks, clearances, team_info: float, min_agl_ft: float) -> np.ndarray:
    """One draw's row: :data:`METRICS` per UAV (scenario order), then the team's.

    The team keeps a tolerance when every UAV does (in the same draw); its information is
    ``team_info``, its clearance and AGL the smallest, its final errors the largest.

    Parameters
    ----------
    evaluations : sequence of Evaluation
        Each UAV's flight in this draw.
    tasks : sequence of UavTask
    clearances : sequence of float
        Each flight's :func:`fr_clearance_ft`.
    team_info : float
        Team information of the draw (shared coverage counted once).
    min_agl_ft : float
        The scenario's minimum AGL (a tolerance).
    """
    per = [_uav_figures(ev, t, min_agl_ft, c)
           for ev, t, c in zip(evaluations, tasks, clearances, strict=True)]
    arr = np.array(per, dtype=np.float64)
    team = [*arr[:, :len(_FLAGS)].min(axis=0), team_info,
            arr[:, _M["fr_clearance_ft"]].min(), arr[:, _M["final_error_ft"]].max(),
            arr[:, _M["final_alt_error_ft"]].max(), arr[:, _M["min_agl_ft"]].min()]
    return np.concatenate([arr.ravel(), np.asarray(team, dtype=np.float64)])


def summarize_draws(rows: np.ndarray, uav_ids) -> list[dict]:
    """Per UAV and ``team``: shares, percentiles and worst cases over the draws' rows.

    Returns one dict per UAV (then ``team``) with ``uav_id``, ``draws``, ``share_ok`` (every
    tolerance kept), the share of draws keeping each tolerance on its own (``share_fr_free``,
    ``share_final_ok``, ``share_dr_visited``, ``share_agl_ok``, see :data:`METRICS`),
    ``info_p05`` and ``info_median``, ``fr_clearance_min_ft`` (the worst draw) and
    ``fr_clearance_p05_ft``, ``final_error_p95_ft``, ``final_alt_error_p95_ft`` and
    ``min_agl_ft`` (the lowest of all draws).
    """
    r = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    ids = [*uav_ids, "team"]
    k = len(METRICS)
    if r.shape[1] != k * len(ids):
        raise ValueError(f"rows have {r.shape[1]} columns, expected {k * len(ids)}")
    out = []
    for j, uav in enumerate(ids):
        m = r[:, j * k:(j + 1) * k]
        col = {name: m[:, i] for i, name in enumerate(METRICS)}
        entry = {"uav_id": uav, "draws": len(m)}
        for flag in _FLAGS:
            entry[f"share_{flag}"] = float(np.mean(col[flag] > 0.5))
        entry.update(
            info_p05=float(np.percentile(col["info"], 5)),
            info_median=float(np.median(col["info"])),
            fr_clearance_min_ft=float(col["fr_clearance_ft"].min()),
            fr_clearance_p05_ft=float(np.percentile(col["fr_clearance_ft"], 5)),
            final_error_p95_ft=float(np.percentile(col["final_error_ft"], 95)),
            final_alt_error_p95_ft=float(np.percentile(col["final_alt_error_ft"], 95)),
            min_agl_ft=float(col["min_agl_ft"].min()),
        )
        out.append(entry)
    return out
