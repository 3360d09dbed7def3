"""Convergence of the GA stages: fitness per island and stage against generation.

Per UAV two panels: ``best_fitness`` and ``mean_fitness`` of every island (each under its
island's own adapted weights, so islands are not comparable there), and ``best_fitness_ref``,
the island's best under the reference rule (feasible first, then fitness under the base
weights; SPEC §5), which *is* comparable across islands and never gets worse under the rule
(a drop of its value where the dots start is the step from infeasible to feasible). Stages
follow each other along the x axis (the final stage's generation 0 right after the seed
stage's last); the axes are scaled to the best lines (a mean far below them is clipped);
migration epochs (every ``planner.islands.migration_interval`` generations, from
``run.json``'s ``settings``) are dotted vertical lines.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from results.report.data import RunData, ordered_stages
from results.report.plotting import new_figure

__all__ = ["convergence_figure", "stage_offsets"]

_ISLAND_COLORS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02",
                  "#a6761d", "#666666")


def stage_offsets(gens) -> dict[str, int]:
    """The x offset of each stage's generation 0: stages laid end to end."""
    out, at = {}, 0
    for stage in ordered_stages(gens["stage"].unique()):
        out[stage] = at
        at += int(gens.loc[gens["stage"] == stage, "generation"].max()) + 1
    return out


def _limits(values: np.ndarray) -> tuple[float, float] | None:
    """Y limits around the best lines (means far below them are clipped, not squashed)."""
    v = values[np.isfinite(values)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo if hi > lo else max(abs(hi) * 0.1, 1.0)
    return lo - 0.6 * span, hi + 0.15 * span


def convergence_figure(data: RunData):
    """Best and mean fitness, and the reference best, per island and stage (module doc)."""
    (gens,) = data.require("generations")
    interval = data.setting("islands", "migration_interval")
    uavs = [u for u in data.uav_ids if (gens["uav_id"] == u).any()]
    offsets = stage_offsets(gens)
    fig = new_figure(11.0, 2.7 * len(uavs) + 0.7)
    axes = fig.subplots(len(uavs), 2, squeeze=False)
    for uav_id, (ax_f, ax_r) in zip(uavs, axes, strict=True):
        g = gens[gens["uav_id"] == uav_id]
        for stage, off in offsets.items():
            gs = g[g["stage"] == stage]
            if gs.empty:
                continue
            last = int(gs["generation"].max())
            for ax in (ax_f, ax_r):
                if off > 0:
                    ax.axvline(off - 0.5, color="black", linewidth=1.0)
                    ax.annotate(f"{stage} stage", (off - 0.5, 1.0), xycoords=("data",
                                "axes fraction"), xytext=(3, -3), textcoords="offset points",
                                ha="left", va="top", fontsize=7)
                if interval:
                    for m in range(int(interval), last + 1, int(interval)):
                        ax.axvline(off + m, color="grey", linestyle=":", linewidth=0.7,
                                   zorder=0)
            for island, gi in gs.groupby("island", sort=True):
                color = _ISLAND_COLORS[int(island) % len(_ISLAND_COLORS)]
                x = gi["generation"].to_numpy() + off
                label = f"island {island}" if off == min(offsets.values()) else None
                ax_f.plot(x, gi["best_fitness"], color=color, linewidth=1.4, label=label)
                ax_f.plot(x, gi["mean_fitness"], color=color, linewidth=0.9, linestyle="--")
                ax_r.plot(x, gi["best_fitness_ref"], color=color, linewidth=1.4, label=label)
                feas = gi["best_feasible"].to_numpy(dtype=bool)
                if feas.any():
                    ax_r.plot(x[feas], gi["best_fitness_ref"].to_numpy()[feas], marker="o",
                              markersize=3, linestyle="none", color=color)
        for ax, values in ((ax_f, g["best_fitness"].to_numpy()),
                           (ax_r, g["best_fitness_ref"].to_numpy())):
            lims = _limits(values)
            if lims is not None:
                ax.set_ylim(*lims)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.grid(True, linewidth=0.3, alpha=0.6)
            ax.legend(loc="lower right", fontsize=7)
            ax.set_ylabel("fitness")
        ax_f.set_title(f"{uav_id}: best (solid) and mean (dashed), island weights",
                       fontsize=9, loc="left")
        ax_r.set_title(f"{uav_id}: reference best (base weights; dots: feasible)",
                       fontsize=9, loc="left")
    for ax in axes[-1]:
        ax.set_xlabel("generation (stages end to end)")
    extra = f", dotted: migration every {interval} generations" if interval else ""
    fig.suptitle(f"{data.name}: convergence per island{extra}", fontsize=10)
    note = "" if interval else "no migration interval in run.json: epochs not marked."
    return fig, note
