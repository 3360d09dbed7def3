"""One-screen text summary of a validated scenario (``uavplan validate``)."""

from __future__ import annotations

import math

from planning.world.regions import rasterize
from planning.world.scenario import Scenario
from planning.world.terrain import make_terrain

__all__ = ["scenario_summary"]


def scenario_summary(scenario: Scenario) -> str:
    """ROI, terrain range, regions with areas, UAVs and planner seed, as plain text."""
    roi, terrain = scenario.roi, make_terrain(scenario)
    rasters = rasterize(scenario)
    rows, cols = roi.shape
    t = scenario.terrain
    source = (
        f"file {t.file}"
        if t.method == "file"
        else f"diamond-square seed {t.seed}, roughness {t.roughness:g}"
    )
    lo, hi = scenario.aircraft.airspeed_fps
    lines = [
        f"scenario {scenario.name} (version {scenario.version}) is valid",
        f"ROI       {roi.width_ft:g} x {roi.height_ft:g} ft, "
        f"{roi.cell_ft:g} ft cells ({rows} x {cols})",
        f"terrain   {source}: {terrain.min_ft:.0f} .. {terrain.max_ft:.0f} ft",
        f"aircraft  {scenario.aircraft.model}, airspeed {lo:g} .. {hi:g} ft/s, "
        f"min AGL {scenario.aircraft.min_agl_ft:g} ft",
    ]
    for kind, regions, areas in (
        ("desired", scenario.regions.desired, rasters.dr_areas_ft2),
        ("forbidden", scenario.regions.forbidden, rasters.fr_areas_ft2),
    ):
        total = float(areas.sum())
        lines.append(f"{kind:9s} {len(regions)} regions, {total / 1e6:.2f} million ft² in cells")
        cells = [f"{r.id} {a / 1e6:.2f}" for r, a in zip(regions, areas, strict=True)]
        for k in range(0, len(cells), 6):
            lines.append("            " + "  ".join(cells[k : k + 6]))
    lines.append(f"UAVs      {len(scenario.uavs)}")
    for u in scenario.uavs:
        limit = "" if math.isinf(u.max_path_length_ft) else f", path <= {u.max_path_length_ft:g} ft"
        lines.append(
            f"  {u.id}: start ({u.start[0]:g}, {u.start[1]:g}, {u.start[2]:g}) heading "
            f"{math.degrees(u.start_heading_rad):g} deg at {u.start_airspeed_fps:g} ft/s -> final "
            f"({u.final[0]:g}, {u.final[1]:g}, {u.final[2]:g}); {u.mission_time_s:g} s, "
            f"DRs {u.min_drs}..{u.max_drs}{limit}"
        )
    lines.append(
        f"planner   seed {scenario.planner.seed}, distances {scenario.planner.distance_method}"
    )
    lines.extend(_origin_lines(scenario))
    return "\n".join(lines)


def _origin_lines(scenario: Scenario) -> list[str]:
    """Where the ROI lies (its corners on WGS84), if the scenario has an ``origin``."""
    o = scenario.origin
    if o is None:
        return ["origin    none: the ROI is in a local frame only (`uavplan export` writes "
                "qgc, kml and geojson only with an origin; wpl in the local frame)"]
    from planning.world.geo import GeoUnavailable, LocalFrame

    lines = [f"origin    ROI (0, 0) at {o.lat_deg:.6f}, {o.lon_deg:.6f} (WGS84 lat, lon), "
             f"terrain datum {o.alt_amsl_ft:g} ft AMSL"]
    try:
        corners = LocalFrame(o).corners(scenario.roi)
    except GeoUnavailable as exc:
        return [*lines, f"          corner coordinates: {exc}"]
    lines.append("corners   " + "  ".join(f"{name} {lat:.6f}, {lon:.6f}"
                                          for name, lat, lon in corners))
    return lines
