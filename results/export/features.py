"""GeoJSON (RFC 7946) FeatureCollection of a run (SPEC §12), built with the geojson package.

- per UAV, one ``LineString`` feature: the exported mission's waypoints as
  ``[lon, lat, altitude]``, properties ``uav_id``, ``kind: "mission"``, ``t_s`` (when the
  plan passes each waypoint), ``airspeed_mps`` (per segment), ``altitude`` (``"amsl_m"``),
  ``tolerance_ft``;
- per region, a ``Polygon`` feature (``kind``: ``"desired"`` or ``"forbidden"``, ``id``).

RFC 7946 says a third coordinate is a height above the WGS84 ellipsoid; the altitudes here
are above mean sea level, as the terrain's and every ground station's are (no geoid model is
applied), and the ``altitude`` property says so.
"""

from __future__ import annotations

import numpy as np

from planning.world.geo import M_PER_FT, LocalFrame, require
from results.export.placed import Placed

__all__ = ["feature_collection"]


def feature_collection(plan, placed: list[Placed], frame: LocalFrame):
    """The run's :class:`geojson.FeatureCollection` (module docstring)."""
    geojson = require("geojson", "the geojson export")
    features = []
    for pm in placed:
        m = pm.mission
        coords = [(float(o), float(a), round(float(h), 3))
                  for o, a, h in zip(pm.lon_deg, pm.lat_deg, pm.amsl_m, strict=True)]
        features.append(geojson.Feature(
            geometry=geojson.LineString(coords, precision=9),
            properties={"uav_id": m.uav_id, "kind": "mission", "altitude": "amsl_m",
                        "t_s": [round(float(t), 1) for t in m.t_s],
                        "airspeed_mps": [round(float(v) * M_PER_FT, 2) for v in m.airspeed_fps],
                        "tolerance_ft": m.tolerance_ft}))
    for kind, regions in (("desired", plan.scenario.regions.desired),
                          ("forbidden", plan.scenario.regions.forbidden)):
        for region in regions:
            lon, lat = frame.lonlat(region.polygon[:, 0], region.polygon[:, 1])
            ring = [(float(o), float(a)) for o, a in zip(lon, lat, strict=True)]
            if _signed_area(np.array(ring)) < 0:  # RFC 7946: exterior rings counterclockwise
                ring = ring[::-1]
            features.append(geojson.Feature(
                geometry=geojson.Polygon([[*ring, ring[0]]], precision=9),
                properties={"kind": kind, "id": region.id}))
    return geojson.FeatureCollection(features, name=plan.scenario.name)


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
