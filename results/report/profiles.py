"""Profiles of the plan: altitude and airspeed against time (Fig. 22), east–altitude (Fig. 21).

Each function takes a :class:`~results.report.data.RunData` and returns ``(figure, note)``.
Time spent in FRs is shaded red and in DRs blue, from the ``paths`` table's ``region_id``.
"""

from __future__ import annotations

import numpy as np

from results.report.data import RunData
from results.report.plotting import DR_COLOR, FR_COLOR, TERRAIN_COLOR, new_figure, region_spans

__all__ = ["east_altitude_profiles", "time_profiles"]


def _region_ids(data: RunData) -> tuple[set[str], set[str]]:
    if data.scenario is not None:
        return ({r.id for r in data.scenario.regions.desired},
                {r.id for r in data.scenario.regions.forbidden})
    return set(), set()


def _shade_regions(ax, p, dr_ids, fr_ids) -> None:
    rid = p["region_id"].where(p["region_id"].notna(), None).tolist()
    for ids, color in ((dr_ids, DR_COLOR), (fr_ids, FR_COLOR)):
        for t0, t1 in region_spans(p["t_s"], rid, ids):
            ax.axvspan(t0, t1, color=color, alpha=0.15, linewidth=0, zorder=0)


def time_profiles(data: RunData):
    """Per UAV: altitude (with command, terrain, minimum AGL) and airspeed (with command)."""
    paths = data.plan_paths()
    colors = data.colors
    dr_ids, fr_ids = _region_ids(data)
    min_agl = data.scenario.aircraft.min_agl_ft if data.scenario is not None else None
    envelope = tuple(data.scenario.aircraft.airspeed_fps) if data.scenario is not None else ()
    fig = new_figure(11.0, 2.6 * len(paths) + 0.6)
    axes = fig.subplots(len(paths), 2, squeeze=False, sharex=True)
    for (uav_id, p), (ax_alt, ax_v) in zip(paths.items(), axes, strict=True):
        t = p["t_s"].to_numpy()
        terrain = p["terrain_ft"].to_numpy()
        ax_alt.fill_between(t, 0, terrain, color=TERRAIN_COLOR, alpha=0.35, linewidth=0,
                            label="terrain under the UAV")
        if min_agl is not None:
            ax_alt.plot(t, terrain + min_agl, color=TERRAIN_COLOR, linestyle=":",
                        linewidth=1.0, label=f"terrain + min AGL ({min_agl:g} ft)")
        ax_alt.plot(t, p["alt_cmd_ft"], color="black", linestyle="--", linewidth=0.9,
                    drawstyle="steps-post", label="altitude command")
        ax_alt.plot(t, p["alt_ft"], color=colors[uav_id], linewidth=1.6, label="altitude")
        ax_alt.set_ylabel("altitude (ft)")
        ax_alt.set_title(f"{uav_id}: altitude", fontsize=9, loc="left")
        ax_v.plot(t, p["airspeed_cmd_fps"], color="black", linestyle="--", linewidth=0.9,
                  drawstyle="steps-post", label="airspeed command")
        ax_v.plot(t, p["airspeed_fps"], color=colors[uav_id], linewidth=1.6, label="airspeed")
        for v in envelope:
            ax_v.axhline(v, color="grey", linestyle=":", linewidth=0.9)
        ax_v.set_ylabel("airspeed (ft/s)")
        ax_v.set_title(f"{uav_id}: airspeed (dotted: planner's range)", fontsize=9, loc="left")
        for ax in (ax_alt, ax_v):
            _shade_regions(ax, p, dr_ids, fr_ids)
            ax.grid(True, linewidth=0.3, alpha=0.6)
            ax.legend(loc="lower right", fontsize=6.5, ncol=2, framealpha=0.8)
            ax.set_xlim(t[0], t[-1])
        ax_alt.set_ylim(bottom=0)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(f"{data.name}: {data.plan_stage} paths against time "
                 "(shaded: inside a DR blue, an FR red)", fontsize=10)
    return fig, ""


def east_altitude_profiles(data: RunData):
    """Per UAV: altitude and the terrain under the path against east (side view)."""
    paths = data.plan_paths()
    colors = data.colors
    _, fr_ids = _region_ids(data)
    uavs = {u.id: u for u in data.scenario.uavs} if data.scenario is not None else {}
    fig = new_figure(11.0, 2.4 * len(paths) + 0.6)
    axes = fig.subplots(len(paths), 1, squeeze=False, sharex=True)[:, 0]
    for (uav_id, p), ax in zip(paths.items(), axes, strict=True):
        e = p["east_ft"].to_numpy()
        ax.plot(e, p["terrain_ft"], color=TERRAIN_COLOR, linewidth=0.8,
                label="terrain under the UAV")
        ax.plot(e, p["alt_ft"], color=colors[uav_id], linewidth=1.4, label="altitude")
        in_fr = np.asarray([r in fr_ids for r in p["region_id"]], dtype=bool)
        if in_fr.any():
            ax.plot(e[in_fr], p["alt_ft"].to_numpy()[in_fr], linestyle="none", marker=".",
                    markersize=2.5, color=FR_COLOR, label="inside an FR")
        ax.plot(e[0], p["alt_ft"].iloc[0], marker="^", markersize=9, color=colors[uav_id],
                markeredgecolor="black", linestyle="none", label="start")
        ax.plot(e[-1], p["alt_ft"].iloc[-1], marker="s", markersize=7, color=colors[uav_id],
                markeredgecolor="black", linestyle="none", label="end")
        u = uavs.get(uav_id)
        if u is not None:
            ax.plot(u.final[0], u.final[2], marker="s", markersize=11, markerfacecolor="none",
                    markeredgecolor="black", linestyle="none", label="final point")
        ax.set_ylabel("altitude (ft)")
        ax.set_title(uav_id, fontsize=9, loc="left")
        ax.set_ylim(bottom=0)
        ax.grid(True, linewidth=0.3, alpha=0.6)
        ax.legend(loc="lower right", fontsize=6.5, ncol=3, framealpha=0.8)
    axes[-1].set_xlabel("east (ft)")
    fig.suptitle(f"{data.name}: east–altitude profile of the {data.plan_stage} paths",
                 fontsize=10)
    return fig, ""
