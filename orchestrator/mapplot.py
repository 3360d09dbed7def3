"""Scenario map (``uavplan show``): terrain, DRs blue, FRs red, start and final points."""

from __future__ import annotations

from pathlib import Path

from planning.world.scenario import Scenario
from planning.world.terrain import make_terrain

__all__ = ["save_scenario_map"]


def save_scenario_map(scenario: Scenario, png: str | Path, paths=None) -> None:
    """Draw the scenario and save it as PNG.

    Parameters
    ----------
    scenario : Scenario
        What to draw.
    png : str or pathlib.Path
        Output file.
    paths : mapping of str to (east, north) arrays, optional
        Flight paths to overlay, by UAV id.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    terrain = make_terrain(scenario)
    roi = scenario.roi
    fig, ax = plt.subplots(figsize=(8, 7.2), dpi=110)
    image = ax.imshow(
        terrain.heights_ft, origin="lower", cmap="gray", extent=(0, roi.width_ft, 0, roi.height_ft)
    )
    fig.colorbar(image, ax=ax, label="terrain height (ft)", shrink=0.85)
    for regions, color in (
        (scenario.regions.desired, "tab:blue"),
        (scenario.regions.forbidden, "tab:red"),
    ):
        for r in regions:
            ax.add_patch(
                Polygon(
                    r.polygon,
                    closed=True,
                    facecolor=color,
                    edgecolor="black",
                    alpha=0.55,
                    linewidth=0.8,
                )
            )
            ax.annotate(
                r.id, r.center, ha="center", va="center", fontsize=7, color="white", weight="bold"
            )
    for u in scenario.uavs:
        ax.plot(*u.start[:2], marker="^", color="black", markersize=9, linestyle="none")
        ax.plot(
            *u.final[:2],
            marker="s",
            color="gold",
            markeredgecolor="black",
            markersize=7,
            linestyle="none",
        )
    for uav_id, (east, north) in (paths or {}).items():
        ax.plot(east, north, linewidth=1.2, label=uav_id)
    if paths:
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlim(0, roi.width_ft)
    ax.set_ylim(0, roi.height_ft)
    ax.set_xlabel("east (ft)")
    ax.set_ylabel("north (ft)")
    ax.set_title(f"{scenario.name}: DRs blue, FRs red, start ▲, final ■")
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
