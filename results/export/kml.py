"""KML for Google Earth and other viewers (SPEC §12): one file for the whole run, by simplekml.

Per UAV, in a folder of its own:

- the planned flight as a ``gx:Track``: the final path every second, with its time stamps
  (the run's creation time + the path's ``t_s``, UTC) and absolute altitudes (m above mean sea
  level, ``altitudeMode`` absolute);
- the exported mission's waypoints as a ``LineString`` (absolute altitudes).

The DRs (blue) and FRs (red) are ground polygons (``clampToGround``).
"""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np

from planning.world.geo import M_PER_FT, LocalFrame, require
from results.export.placed import Placed

__all__ = ["TRACK_STEP_S", "kml_text"]

#: Seconds between the track's samples.
TRACK_STEP_S = 1.0
_DR_COLOR, _FR_COLOR = "7fff7f1f", "7f2828d6"  # aabbggrr: blue, red, half transparent
_UAV_COLORS = ("ffb4771f", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c")


def kml_text(plan, placed: list[Placed], frame: LocalFrame) -> str:
    """The KML document of a run (module docstring).

    Parameters
    ----------
    plan : results.export.plan.RunPlan
    placed : list of Placed
        Each UAV's mission on WGS84 (scenario order).
    frame : LocalFrame
    """
    simplekml = require("simplekml", "the kml export")
    kml = simplekml.Kml(name=f"{plan.scenario.name} (uavplan)")
    start = _start_time(plan.info)
    for k, pm in enumerate(placed):
        uav_id = pm.mission.uav_id
        color = _UAV_COLORS[k % len(_UAV_COLORS)]
        folder = kml.newfolder(name=uav_id)
        path = plan.paths[uav_id]
        t = path["t_s"].to_numpy()
        every = max(1, round(TRACK_STEP_S / max(float(np.median(np.diff(t))), 1e-9)))
        rows = np.r_[np.arange(0, len(t), every), len(t) - 1] if (len(t) - 1) % every else \
            np.arange(0, len(t), every)
        lon, lat = frame.lonlat(path["east_ft"].to_numpy()[rows],
                                path["north_ft"].to_numpy()[rows])
        alt = frame.amsl_ft(path["alt_ft"].to_numpy()[rows]) * M_PER_FT
        track = folder.newgxtrack(name=f"{uav_id} planned flight")
        track.altitudemode = simplekml.AltitudeMode.absolute
        track.newwhen([(start + timedelta(seconds=float(s))).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
                       for s in t[rows]])
        track.newgxcoord([(float(o), float(a), float(h))
                          for o, a, h in zip(lon, lat, alt, strict=True)])
        track.style.linestyle.color = color
        track.style.linestyle.width = 3
        line = folder.newlinestring(name=f"{uav_id} mission ({pm.mission.n_waypoints} waypoints)")
        line.altitudemode = simplekml.AltitudeMode.absolute
        line.coords = [(float(o), float(a), float(h)) for o, a, h in
                       zip(pm.lon_deg, pm.lat_deg, pm.amsl_m, strict=True)]
        line.style.linestyle.color = color
        line.style.linestyle.width = 1
    for kind, regions, color in (("DR", plan.scenario.regions.desired, _DR_COLOR),
                                 ("FR", plan.scenario.regions.forbidden, _FR_COLOR)):
        folder = kml.newfolder(name=f"{kind}s")
        for region in regions:
            lon, lat = frame.lonlat(region.polygon[:, 0], region.polygon[:, 1])
            ring = [(float(o), float(a)) for o, a in zip(lon, lat, strict=True)]
            poly = folder.newpolygon(name=region.id, outerboundaryis=[*ring, ring[0]])
            poly.altitudemode = simplekml.AltitudeMode.clamptoground
            poly.style.polystyle.color = color
            poly.style.linestyle.color = color[2:].rjust(8, "f")
    return kml.kml()


def _start_time(info: dict) -> datetime:
    """When the run was created (``run.json``), the tracks' time zero; else the Unix epoch."""
    try:
        return datetime.fromisoformat(str(info["created_utc"])).astimezone(UTC)
    except (KeyError, ValueError):
        return datetime(1970, 1, 1, tzinfo=UTC)
