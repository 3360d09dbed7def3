"""Maps of a run: the plan in 2D and 3D, and the mTSP assignment (paper Figs. 19–37).

Each function takes a :class:`~results.report.data.RunData` and returns ``(figure, note)``;
it raises :class:`~results.report.data.Unavailable` when the run lacks what it needs.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 - registers the "3d" projection

from results.report.data import RunData
from results.report.plotting import (
    DR_COLOR,
    FR_COLOR,
    draw_background,
    map_limits,
    new_figure,
)

__all__ = ["assignment_map", "plan_map", "plan_map_3d"]

#: How faint the seed path is drawn under the final one.
SEED_ALPHA = 0.45


def _order_labels(ax, data: RunData, colors: dict[str, str]) -> None:
    """Visiting order number of each assigned DR at its centre, in its UAV's colour."""
    centers = data.dr_centers()
    for uav_id, order in data.dr_orders().items():
        for k, dr in enumerate(order, start=1):
            if dr in centers:
                e, n = centers[dr]
                ax.annotate(str(k), (e, n), ha="center", va="center", fontsize=8,
                            color="white", weight="bold", zorder=6,
                            bbox={"boxstyle": "circle,pad=0.25", "facecolor":
                                  colors.get(uav_id, "black"), "edgecolor": "black",
                                  "linewidth": 0.6})


def _end_markers(ax, east, north, color, zorder=5) -> None:
    ax.plot(east[0], north[0], marker="^", markersize=10, color=color,
            markeredgecolor="black", markeredgewidth=0.7, linestyle="none", zorder=zorder)
    ax.plot(east[-1], north[-1], marker="s", markersize=8, color=color,
            markeredgecolor="black", markeredgewidth=0.7, linestyle="none", zorder=zorder)


def plan_map(data: RunData):
    """2D map of the plan: terrain, regions, each UAV's path, its seed path faintly beside it.

    Start ▲ and end ■ of each path in the UAV's colour; the scenario's final points as hollow
    black squares; DR visiting order (``assignment.dr_order``) as numbers at the DR centres.
    """
    paths = data.plan_paths()
    stage = data.plan_stage
    colors = data.colors
    fig = new_figure(8.2, 7.6)
    ax = fig.add_subplot()
    draw_background(ax, data)
    seeds = {}
    if stage != "seed" and "seed" in data.path_stages:
        seeds = {u: p for u in paths if (p := data.path("seed", u)) is not None}
    for uav_id, p in seeds.items():
        ax.plot(p["east_ft"], p["north_ft"], color=colors[uav_id], linewidth=1.2,
                alpha=SEED_ALPHA, linestyle=(0, (4, 2)), zorder=2)
    handles = []
    for uav_id, p in paths.items():
        e, n = p["east_ft"].to_numpy(), p["north_ft"].to_numpy()
        (line,) = ax.plot(e, n, color=colors[uav_id], linewidth=1.8, zorder=4, label=uav_id)
        _end_markers(ax, e, n, colors[uav_id])
        handles.append(line)
    if data.scenario is not None:
        for u in data.scenario.uavs:
            ax.plot(u.final[0], u.final[1], marker="s", markersize=12, markerfacecolor="none",
                    markeredgecolor="black", markeredgewidth=1.0, linestyle="none", zorder=6)
    _order_labels(ax, data, colors)
    handles += [
        Line2D([], [], color="grey", marker="^", markeredgecolor="black", linestyle="none",
               label="start"),
        Line2D([], [], color="grey", marker="s", markeredgecolor="black", linestyle="none",
               label="end of path"),
        Line2D([], [], color="black", marker="s", markerfacecolor="none", linestyle="none",
               label="final point"),
    ]
    if seeds:
        handles.append(Line2D([], [], color="grey", alpha=SEED_ALPHA, linestyle=(0, (4, 2)),
                              label="seed path"))
    ax.legend(handles=handles, loc="upper right", fontsize=7.5, framealpha=0.85)
    map_limits(ax, data, paths.values())
    ax.set_title(f"{data.name}: {stage} paths (DRs blue, FRs red, numbers: visiting order)",
                 fontsize=10)
    note = "" if stage == "final" else f"no final stage yet: the {stage} paths are shown."
    return fig, note


def plan_map_3d(data: RunData, max_cells: int = 60):
    """3D view of the plan over the terrain (terrain subsampled to at most ``max_cells``)."""
    paths = data.plan_paths()
    colors = data.colors
    fig = new_figure(8.5, 6.8)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)  # paths above the terrain
    z_top = max(float(p["alt_ft"].max()) for p in paths.values())
    z_low = 0.0
    if data.terrain is not None:
        h = data.terrain.heights_ft
        cell = data.terrain.cell_ft
        step = max(1, math.ceil(max(h.shape) / max_cells))
        rows = np.arange(0, h.shape[0], step)
        cols = np.arange(0, h.shape[1], step)
        ee, nn = np.meshgrid((cols + 0.5) * cell, (rows + 0.5) * cell)
        zz = h[np.ix_(rows, cols)]
        ax.plot_surface(ee, nn, zz, cmap="gist_earth", vmin=zz.min() - 0.3 * np.ptp(zz),
                        vmax=zz.max() + 0.3 * np.ptp(zz), linewidth=0, antialiased=False,
                        alpha=0.55, rstride=1, cstride=1, shade=True, zorder=1)
        z_low = float(h.min())
    if data.scenario is not None:
        for regions, color in ((data.scenario.regions.desired, DR_COLOR),
                               (data.scenario.regions.forbidden, FR_COLOR)):
            for r in regions:
                poly = np.vstack([r.polygon, r.polygon[:1]])
                ax.plot(poly[:, 0], poly[:, 1], np.full(len(poly), z_low), color=color,
                        linewidth=1.2, zorder=2)
    for uav_id, p in paths.items():
        q = p.iloc[::10]  # one sample per second is plenty at this scale
        e, n, a = q["east_ft"].to_numpy(), q["north_ft"].to_numpy(), q["alt_ft"].to_numpy()
        e, n, a = (np.append(x, p[c].iloc[-1]) for x, c in
                   ((e, "east_ft"), (n, "north_ft"), (a, "alt_ft")))
        ax.plot(e, n, a, color=colors[uav_id], linewidth=1.6, label=uav_id, zorder=5)
        ax.scatter([e[0]], [n[0]], [a[0]], marker="^", s=50, color=colors[uav_id],
                   edgecolors="black", depthshade=False, zorder=6)
        ax.scatter([e[-1]], [n[-1]], [a[-1]], marker="s", s=40, color=colors[uav_id],
                   edgecolors="black", depthshade=False, zorder=6)
    if data.scenario is not None:
        ax.set_xlim(0, data.scenario.roi.width_ft)
        ax.set_ylim(0, data.scenario.roi.height_ft)
        ax.set_box_aspect((1.0, data.scenario.roi.height_ft / data.scenario.roi.width_ft, 0.45))
    ax.set_zlim(z_low, z_top * 1.05)
    ax.set_xlabel("east (ft)", fontsize=8)
    ax.set_ylabel("north (ft)", fontsize=8)
    ax.set_zlabel("altitude (ft)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.view_init(elev=28, azim=-60)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{data.name}: {data.plan_stage} paths over the terrain", fontsize=10)
    return fig, ""


def _route_polyline(distances, a: str, b: str, points: dict) -> tuple[np.ndarray, bool]:
    """Waypoints from ``a`` to ``b`` (the reverse pair reversed); straight if neither is known.

    Returns the ``(k, 2)`` polyline and whether it came from the table.
    """
    for src, dst, flip in ((a, b, False), (b, a, True)):
        hit = distances.get((src, dst))
        if hit is not None and len(hit) >= 2:
            w = np.asarray([np.asarray(v, dtype=float) for v in hit])
            return (w[::-1] if flip else w), True
    if a in points and b in points:
        return np.vstack([points[a], points[b]]), False
    return np.empty((0, 2)), False


def assignment_map(data: RunData):
    """The mTSP result: each UAV's route start → DRs → final along the ``distances`` polylines."""
    (assignment,) = data.require("assignment")
    colors = data.colors
    table = data.table("distances")
    distances = {}
    if table is not None:
        distances = {(str(r.from_id), str(r.to_id)): r.waypoints for r in table.itertuples()}
    points = dict(data.dr_centers())
    if data.scenario is not None:
        for u in data.scenario.uavs:
            points[f"{u.id}.start"] = np.asarray(u.start[:2], dtype=float)
            points[f"{u.id}.final"] = np.asarray(u.final[:2], dtype=float)
    fig = new_figure(8.2, 7.6)
    ax = fig.add_subplot()
    draw_background(ax, data, lighten=0.45)
    straight = 0
    lines = []
    for r in assignment.itertuples():
        uav_id = str(r.uav_id)
        order = [str(d) for d in (r.dr_order if r.dr_order is not None else [])]
        stops = [f"{uav_id}.start", *order, f"{uav_id}.final"]
        pieces = []
        for a, b in itertools.pairwise(stops):
            w, known = _route_polyline(distances, a, b, points)
            straight += (not known) and len(w) > 0
            pieces.append(w)
        route = np.vstack([w for w in pieces if len(w)]) if any(len(w) for w in pieces) else None
        color = colors.get(uav_id, "black")
        label = f"{uav_id}: {len(order)} DRs, {r.path_length_ft:,.0f} ft"
        if route is None:
            continue
        lines.append(route)
        ax.plot(route[:, 0], route[:, 1], color=color, linewidth=2.0, label=label, zorder=4)
        for w in pieces:  # a direction arrow in the middle of every leg
            if len(w) < 2:
                continue
            k = (len(w) - 2) // 2
            a, b = w[k], w[k + 1]
            if np.hypot(*(b - a)) > 1e-6:
                mid, step = (a + b) / 2, (b - a) * 0.05
                ax.annotate("", xy=mid + step, xytext=mid - step,
                            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.5},
                            zorder=5)
        _end_markers(ax, route[:, 0], route[:, 1], color)
    _order_labels(ax, data, colors)
    ax.legend(loc="upper right", fontsize=7.5, framealpha=0.85)
    map_limits(ax, data, [{"east_ft": w[:, 0], "north_ft": w[:, 1]} for w in lines])
    ax.set_title(f"{data.name}: mTSP assignment (start → DRs → final)", fontsize=10)
    notes = []
    if table is None:
        notes.append("no `distances` table: legs drawn as straight lines between centres.")
    elif straight:
        notes.append(f"{straight} legs are not in the `distances` table: drawn straight.")
    return fig, " ".join(notes)
