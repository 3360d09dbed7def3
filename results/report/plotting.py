"""Shared drawing helpers of the report: figures on the Agg canvas, terrain, regions, PNGs.

Figures are plain :class:`matplotlib.figure.Figure` objects attached to an Agg canvas: no
pyplot state, no window, safe in a notebook or a server. PNGs are written at the figure's own
dpi and without a tight bounding box, so a point's pixel in the file is its display
coordinate (``ax.transData``) in the figure, which the tests rely on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LightSource
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

__all__ = [
    "DPI",
    "DR_COLOR",
    "FR_COLOR",
    "TERRAIN_COLOR",
    "draw_background",
    "geo_ticks",
    "map_limits",
    "new_figure",
    "region_spans",
    "save_png",
    "terrain_rgb",
]

#: Resolution of every figure (dots per inch).
DPI = 110
#: Desired regions are blue, forbidden regions red (as ``uavplan show``).
DR_COLOR = "#1f77b4"
FR_COLOR = "#d62728"
#: Terrain in profiles.
TERRAIN_COLOR = "#8c6d46"


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure with constrained layout on its own Agg canvas."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as PNG at its own dpi (no tight box, no software tag); return the path."""
    fig.savefig(path, dpi=fig.dpi, format="png", metadata={"Software": None})
    return path


def terrain_rgb(terrain, lighten: float = 0.0) -> np.ndarray:
    """Grey hillshade of the terrain, ``(rows, cols, 3)`` in [0, 1], row 0 = south.

    Light from the north-west, blended with the height (higher = lighter), kept in the upper
    half of the grey range so coloured paths and regions stay readable; ``lighten`` in [0, 1]
    fades it further toward white.
    """
    h = np.asarray(terrain.heights_ft, dtype=float)
    # LightSource assumes image rows (row 0 at the top, north); our row 0 is south.
    shade = np.flipud(LightSource(azdeg=315, altdeg=45).hillshade(
        np.flipud(h), vert_exag=2.0, dx=terrain.cell_ft, dy=terrain.cell_ft))
    span = float(h.max() - h.min())
    elev = (h - h.min()) / span if span > 0 else np.zeros_like(h)
    grey = 0.5 + 0.45 * (0.6 * shade + 0.4 * elev)
    grey = grey + (1.0 - grey) * float(lighten)
    return np.repeat(grey[:, :, None], 3, axis=2)


def draw_background(ax, data, *, lighten: float = 0.0, labels: bool = True,
                    region_alpha: float = 0.35, regions=None) -> None:
    """Terrain shading, the ROI outline and the regions (DRs blue, FRs red) on a map axes.

    ``regions``: ``(desired, forbidden)`` to draw instead of the scenario's own (the regions
    as they are after some events).
    """
    sc = data.scenario
    if sc is None:
        return
    if regions is None:
        regions = (sc.regions.desired, sc.regions.forbidden)
    width, height = sc.roi.width_ft, sc.roi.height_ft
    if data.terrain is not None:
        ax.imshow(terrain_rgb(data.terrain, lighten), origin="lower", interpolation="bilinear",
                  extent=(0, width, 0, height), zorder=0)
    ax.add_patch(Rectangle((0, 0), width, height, fill=False, edgecolor="black",
                           linestyle="--", linewidth=0.7, zorder=1))
    for group, color in zip(regions, (DR_COLOR, FR_COLOR), strict=True):
        for r in group:
            ax.add_patch(Polygon(np.asarray(r.polygon), closed=True, facecolor=color,
                                 edgecolor=color, alpha=region_alpha, linewidth=1.0, zorder=1))
            if labels:
                c = r.center
                ax.annotate(r.id, (c[0], c[1]), xytext=(0, -14), textcoords="offset points",
                            ha="center", va="center", fontsize=6.5, color=color,
                            weight="bold", zorder=3)


def map_limits(ax, data, paths=()) -> None:
    """Equal-aspect limits covering the ROI and every path, with a small margin."""
    xs, ys = [], []
    if data.scenario is not None:
        xs += [0.0, data.scenario.roi.width_ft]
        ys += [0.0, data.scenario.roi.height_ft]
    for p in paths:
        xs += [float(np.nanmin(p["east_ft"])), float(np.nanmax(p["east_ft"]))]
        ys += [float(np.nanmin(p["north_ft"])), float(np.nanmax(p["north_ft"]))]
    if not xs:
        return
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    pad = 0.03 * max(x1 - x0, y1 - y0, 1.0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("east (ft)")
    ax.set_ylabel("north (ft)")
    if data.scenario is not None:
        geo_ticks(ax, data.scenario)


def geo_ticks(ax, scenario) -> bool:
    """Label a map's axes in longitude and latitude when the scenario has an ``origin``.

    The map stays in the ROI's tangent plane (ft); ticks sit at round longitudes along the
    ROI's middle latitude and at round latitudes along its middle longitude (over a ROI the
    meridians and parallels are straight and square to the axes to well under a tick's
    width). Returns whether it did (not without an origin or without pyproj).
    """
    from matplotlib.ticker import MaxNLocator

    from planning.world.geo import GeoUnavailable, LocalFrame

    if getattr(scenario, "origin", None) is None:
        return False
    frame = LocalFrame(scenario.origin)
    mid_e, mid_n = 0.5 * scenario.roi.width_ft, 0.5 * scenario.roi.height_ft
    try:
        mid_lon, mid_lat = (float(v) for v in frame.lonlat(mid_e, mid_n))
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        lon_lim, _ = frame.lonlat(np.array([x0, x1]), np.array([mid_n, mid_n]))
        _, lat_lim = frame.lonlat(np.array([mid_e, mid_e]), np.array([y0, y1]))
    except GeoUnavailable:
        return False
    lons = [v for v in MaxNLocator(5).tick_values(*lon_lim) if lon_lim[0] <= v <= lon_lim[1]]
    lats = [v for v in MaxNLocator(5).tick_values(*lat_lim) if lat_lim[0] <= v <= lat_lim[1]]
    east, _ = frame.local(np.array(lons), np.full(len(lons), mid_lat))
    _, north = frame.local(np.full(len(lats), mid_lon), np.array(lats))
    ax.set_xticks(east, [_degrees(v, "E", "W") for v in lons])
    ax.set_yticks(north, [_degrees(v, "N", "S") for v in lats])
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.tick_params(axis="x", labelsize=7)
    ax.set_xlabel("longitude (WGS84)")
    ax.set_ylabel("latitude (WGS84)")
    return True


def _degrees(value: float, positive: str, negative: str) -> str:
    return f"{abs(value):.4f}°{positive if value >= 0 else negative}"


def region_spans(t_s, region_id, ids) -> list[tuple[float, float]]:
    """Time intervals ``[t0, t1)`` the path spends in the regions ``ids`` (a set of ids).

    A sample stands for ``[t_i, t_i+1)``, as in the objective's time integrals.
    """
    t = np.asarray(t_s, dtype=float)
    inside = np.array([r in ids for r in region_id], dtype=bool)
    if not inside.any():
        return []
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    edges = np.diff(np.concatenate([[False], inside, [False]]).astype(np.int8))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(t[a]), float(t[b - 1] + dt)) for a, b in zip(starts, ends, strict=True)]
