"""Map of the collected resolution, rasterized from the ``paths`` table (no re-flight).

The report never re-flies a path (no Ray, and it must stay fast). It rebuilds the coverage
from the recorded samples instead: once per second of each plan path, the camera footprint of
SPEC §5, three nested squares aligned with the ``air_course_rad`` column (the direction
through the air, as the objective uses; it is the course ``heading_rad`` in still air and in
runs written before the column existed), half base edge ``r_k = agl * tan(angle_k / 2)`` with
``agl = alt_ft - terrain_ft``. A DR cell whose centre lies in ring ``k`` gets
``ring_weight_k / max(agl, min_agl_ft)``; every cell keeps its best value over all samples
and all UAVs (the team map). The objective takes a footprint at least once per second *or*
whenever the UAV moved by the inner half edge, so at the usual altitudes this map equals the
planner's; at very low AGL it may show gaps the planner filled.

:func:`coverage_grid` does it with numpy on the window of DR cells under each footprint: a
few tenths of a second for three UAVs over a 1000 x 1000 grid.
"""

from __future__ import annotations

import math

import matplotlib as mpl
import numpy as np

from results.report.data import RunData, Unavailable
from results.report.plotting import DR_COLOR, draw_background, map_limits, new_figure

__all__ = ["coverage_figure", "coverage_grid", "once_per_second", "plan_coverage"]


def once_per_second(t_s) -> np.ndarray:
    """Indices of the first sample of every whole second (``t = 0, 1, 2, ...`` at 0.1 s)."""
    t = np.asarray(t_s, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=np.int64)
    sec = np.floor(t + 1e-6)
    return np.flatnonzero(np.concatenate([[True], sec[1:] != sec[:-1]]))


def coverage_grid(east_ft, north_ft, agl_ft, heading_rad, dr_mask: np.ndarray, cell_ft: float,
                  view_angles_rad, ring_weights, min_agl_ft: float,
                  out: np.ndarray | None = None) -> np.ndarray:
    """Best resolution value per cell of the footprints taken at the given samples.

    Parameters
    ----------
    east_ft, north_ft, agl_ft, heading_rad : array_like
        ``(m,)`` footprint centres, heights above the terrain and headings (clockwise from
        North); each entry is one footprint. Footprints with ``agl <= 0`` are skipped.
    dr_mask : numpy.ndarray
        ``(rows, cols)`` bool, the DR cells (cell ``(i, j)`` has its centre at east
        ``(j + 0.5) c``, north ``(i + 0.5) c``).
    cell_ft : float
        Cell edge ``c``.
    view_angles_rad, ring_weights : sequence of 3 floats
        The sensor's nested view angles (increasing) and ring weights (non-increasing).
    min_agl_ft : float
        Images below it are valued as if taken at it (SPEC §5).
    out : numpy.ndarray, optional
        ``(rows, cols)`` float64 map to update in place (to add more UAVs).

    Returns
    -------
    numpy.ndarray
        ``(rows, cols)`` float64: best ``ring_weight / max(agl, min_agl)`` (1/ft) of each DR
        cell, 0 where never seen and outside the DRs.
    """
    mask = np.asarray(dr_mask, dtype=bool)
    rows, cols = mask.shape
    best = np.zeros(mask.shape) if out is None else out
    e = np.asarray(east_ft, dtype=float)
    n = np.asarray(north_ft, dtype=float)
    agl = np.asarray(agl_ft, dtype=float)
    h = np.asarray(heading_rad, dtype=float)
    tan_half = np.tan(np.asarray(view_angles_rad, dtype=float) / 2.0)
    w = np.asarray(ring_weights, dtype=float)
    # Summed-area table of the mask: skip footprints over no DR cell in O(1).
    sat = np.zeros((rows + 1, cols + 1), dtype=np.int64)
    sat[1:, 1:] = mask.cumsum(axis=0).cumsum(axis=1)
    centre_e = (np.arange(cols) + 0.5) * cell_ft
    centre_n = (np.arange(rows) + 0.5) * cell_ft
    for q in np.flatnonzero(agl > 0.0):
        r1, r2, r3 = agl[q] * tan_half
        s, c = math.sin(h[q]), math.cos(h[q])
        ext = r3 * (abs(s) + abs(c)) * (1.0 + 1e-12) + 1e-9
        j0 = max(0, math.floor((e[q] - ext) / cell_ft - 0.5))
        j1 = min(cols, math.ceil((e[q] + ext) / cell_ft - 0.5) + 1)
        i0 = max(0, math.floor((n[q] - ext) / cell_ft - 0.5))
        i1 = min(rows, math.ceil((n[q] + ext) / cell_ft - 0.5) + 1)
        if j1 <= j0 or i1 <= i0 or sat[i1, j1] - sat[i0, j1] - sat[i1, j0] + sat[i0, j0] == 0:
            continue
        dx = centre_e[j0:j1] - e[q]
        dy = (centre_n[i0:i1] - n[q])[:, None]
        m = np.maximum(np.abs(dx * s + dy * c), np.abs(dx * c - dy * s))
        value = np.where(m <= r1, w[0], np.where(m <= r2, w[1], np.where(m <= r3, w[2], 0.0)))
        value = value / max(agl[q], min_agl_ft)
        window = best[i0:i1, j0:j1]
        np.maximum(window, np.where(mask[i0:i1, j0:j1], value, 0.0), out=window)
    return best


def _footprint_column(paths) -> str:
    """``air_course_rad`` where the table has it (with values), else the course."""
    col = paths.get("air_course_rad")
    return "air_course_rad" if col is not None and col.notna().all() else "heading_rad"


def plan_coverage(data: RunData) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Team coverage of the plan stage and each UAV's own map, ``(rows, cols)`` each."""
    paths = data.plan_paths()
    sc = data.scenario
    if sc is None or data.rasters is None:
        raise Unavailable("no scenario (" + data.missing.get("scenario", "unknown") + ")")
    mask = data.rasters.dr_labels >= 0
    team = np.zeros(mask.shape)
    own = {}
    for uav_id, p in paths.items():
        k = once_per_second(p["t_s"].to_numpy())
        agl = p["alt_ft"].to_numpy()[k] - p["terrain_ft"].to_numpy()[k]
        own[uav_id] = coverage_grid(
            p["east_ft"].to_numpy()[k], p["north_ft"].to_numpy()[k], agl,
            p[_footprint_column(p)].to_numpy()[k], mask, sc.roi.cell_ft, sc.sensor.view_angles_rad,
            sc.sensor.ring_weights, sc.aircraft.min_agl_ft)
        np.maximum(team, own[uav_id], out=team)
    return team, own


def coverage_figure(data: RunData):
    """Team map of the collected resolution over the DR cells, with per-DR figures."""
    team, _ = plan_coverage(data)
    sc, rasters = data.scenario, data.rasters
    mask = rasters.dr_labels >= 0
    cell_area = sc.roi.cell_ft ** 2
    fig = new_figure(8.6, 7.6)
    ax = fig.add_subplot()
    draw_background(ax, data, lighten=0.3, region_alpha=0.0)
    shown = np.where(mask, team, np.nan)
    positive = team[mask & (team > 0)]
    vmax = float(positive.max()) if positive.size else 1.0
    vmin = float(positive.min()) if positive.size else 0.5 * vmax
    if vmin >= vmax:
        vmin = 0.5 * vmax
    # Never-imaged DR cells (value 0, below vmin) white, cells outside every DR transparent.
    cmap = mpl.colormaps["viridis"].with_extremes(under="white", bad=(0.0, 0.0, 0.0, 0.0))
    image = ax.imshow(shown, origin="lower", extent=(0, sc.roi.width_ft, 0, sc.roi.height_ft),
                      cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest", zorder=2)
    fig.colorbar(image, ax=ax, shrink=0.8, extend="min",
                 label="best ring weight / AGL (1/ft); white: DR cell never imaged")
    for r in sc.regions.desired:
        poly = np.vstack([r.polygon, r.polygon[:1]])
        ax.plot(poly[:, 0], poly[:, 1], color=DR_COLOR, linewidth=0.9, zorder=3)
    for p in data.plan_paths().values():
        ax.plot(p["east_ft"], p["north_ft"], color="black", linewidth=0.5, alpha=0.5, zorder=3)
    map_limits(ax, data)
    ax.set_title(f"{data.name}: collected resolution of the {data.plan_stage} paths "
                 "(team, footprints once per second)", fontsize=10)
    labels = rasters.dr_labels
    parts = []
    for k, dr in enumerate(rasters.dr_ids):
        cells = labels == k
        seen = np.count_nonzero(team[cells] > 0)
        parts.append(f"{dr} {100.0 * seen / max(np.count_nonzero(cells), 1):.0f} %")
    ci = float(team[mask].sum() * cell_area)
    note = f"DR area imaged: {', '.join(parts)}. CI of this map: {ci:,.1f} ft"
    summary = data.table("summary")
    if summary is not None:
        row = summary[(summary["stage"] == data.plan_stage) & (summary["uav_id"] == "team")]
        if len(row):
            note += f" (the summary's team info: {float(row['info'].iloc[0]):,.1f} ft)"
    return fig, note + "."
