"""QGroundControl ``.plan`` files (SPEC §12), one per UAV.

Written to QGroundControl's documented Plan file format (version 1, mission version 2,
geoFence version 2): ``mission.items`` are ``SimpleItem`` objects, each one MAVLink mission
item (``command``, ``frame``, seven ``params``, ``autoContinue``, ``doJumpId``):

- ``DO_CHANGE_SPEED`` (178, frame 2 ``MAV_FRAME_MISSION``): params ``[0 (airspeed), speed m/s,
  -1 (throttle unchanged), 0, 0, 0, 0]``, before the first waypoint and after each waypoint
  where the next segment's airspeed changes;
- ``NAV_WAYPOINT`` (16): params ``[0 (no hold), 0 (default acceptance radius), 0 (pass
  through), null (yaw unchanged), lat, lon, altitude m]`` with frame 0
  ``MAV_FRAME_GLOBAL`` (``AltitudeMode`` 2, "Absolute": above mean sea level) or frame 3
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (``AltitudeMode`` 1, "Relative": above home);

``plannedHomePosition`` is the ground under the start, ``vehicleType`` 1 (``MAV_TYPE_FIXED_WING``),
``firmwareType`` a ``MAV_AUTOPILOT`` value (3 ArduPilot, 12 PX4), ``cruiseSpeed`` the mission's
mean airspeed. Every FR is an exclusion polygon of ``geoFence.polygons`` (``inclusion``
false), vertices as ``[lat, lon]``.
"""

from __future__ import annotations

import json
import math

import numpy as np

from planning.world.geo import M_PER_FT, LocalFrame
from results.export.placed import Placed

__all__ = ["FIRMWARE", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_NAV_WAYPOINT", "plan_document",
           "plan_json"]

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_TYPE_FIXED_WING = 1
#: ``--firmware`` names and their ``MAV_AUTOPILOT`` values.
FIRMWARE = {"ardupilot": 3, "px4": 12, "generic": 0}
# QGroundControl's altitude modes (QGroundControlQmlGlobal::AltMode)
_QGC_ALT_MODE = {"relative": 1, "amsl": 2}
_FRAME = {"relative": MAV_FRAME_GLOBAL_RELATIVE_ALT, "amsl": MAV_FRAME_GLOBAL}


def plan_document(placed: Placed, frame: LocalFrame, forbidden, *,
                  firmware: str = "ardupilot") -> dict:
    """The ``.plan`` JSON object of one mission (module docstring).

    Parameters
    ----------
    placed : Placed
    frame : LocalFrame
        For the FR polygons.
    forbidden : sequence of planning.world.scenario.Region
        The FRs.
    firmware : str
        A key of :data:`FIRMWARE`.
    """
    m = placed.mission
    items = []

    def add(command, frame_id, params, **extra):
        items.append({**extra, "autoContinue": True, "command": command,
                      "doJumpId": len(items) + 1, "frame": frame_id,
                      "params": [None if isinstance(p, float) and math.isnan(p) else p
                                 for p in params], "type": "SimpleItem"})

    changes = dict(m.speed_changes)
    nav_frame = _FRAME[placed.mode]
    for k in range(m.n_waypoints):
        if k in changes:  # the airspeed of segment k, set before its start waypoint is left
            add(MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION,
                [0, round(changes[k] * M_PER_FT, 2), -1, 0, 0, 0, 0])
        alt = round(float(placed.alt_m[k]), 3)
        add(MAV_CMD_NAV_WAYPOINT, nav_frame,
            [0, 0, 0, math.nan, float(placed.lat_deg[k]), float(placed.lon_deg[k]), alt],
            AMSLAltAboveTerrain=None, Altitude=alt, AltitudeMode=_QGC_ALT_MODE[placed.mode])
    polygons = []
    for region in forbidden:
        lon, lat = frame.lonlat(region.polygon[:, 0], region.polygon[:, 1])
        polygons.append({"inclusion": False, "polygon": [[float(a), float(o)]
                                                         for a, o in zip(lat, lon, strict=True)],
                         "version": 1})
    cruise = float(np.average(m.airspeed_fps, weights=np.diff(m.t_s) + 1e-9)) * M_PER_FT
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": polygons, "version": 2},
        "groundStation": "uavplan",
        "mission": {
            "cruiseSpeed": round(cruise, 2),
            "firmwareType": FIRMWARE[firmware],
            "globalPlanAltitudeMode": _QGC_ALT_MODE[placed.mode],
            "hoverSpeed": 5,
            "items": items,
            "plannedHomePosition": [placed.home[0], placed.home[1], round(placed.home[2], 3)],
            "vehicleType": MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def plan_json(placed: Placed, frame: LocalFrame, forbidden, *, firmware: str = "ardupilot"
              ) -> str:
    """:func:`plan_document` as indented JSON text."""
    return json.dumps(plan_document(placed, frame, forbidden, firmware=firmware), indent=4,
                      allow_nan=False) + "\n"
