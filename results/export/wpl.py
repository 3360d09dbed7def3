"""MAVLink ``QGC WPL 110`` waypoint files (SPEC §12), one per UAV, written by pymavlink.

The mission items are built as pymavlink ``MISSION_ITEM`` messages and saved by
:class:`pymavlink.mavwp.MAVWPLoader` (the format Mission Planner and QGroundControl read):

- item 0: the home position (``NAV_WAYPOINT``, frame 0, ``current`` 1), as ground stations
  write it; with an ``origin`` the ground under the start (altitude AMSL, m);
- ``DO_CHANGE_SPEED`` (178, frame 2): param1 0 (airspeed), param2 speed m/s, param3 -1;
- ``NAV_WAYPOINT`` (16): frame 0 ``MAV_FRAME_GLOBAL`` (x, y = lat, lon; z altitude above
  mean sea level, m) or frame 3 ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (z above home, m).

Without an ``origin`` the mission is written in the plan's local frame, which MAVLink allows:
frame 4 ``MAV_FRAME_LOCAL_ENU`` with x east, y north, z up in metres from the ROI's ``(0, 0)``
corner at the terrain datum (home: the ground under the start).
"""

from __future__ import annotations

from pathlib import Path

from planning.world.geo import M_PER_FT, require
from results.export.mission import Mission
from results.export.placed import Placed

__all__ = ["MAV_FRAME_LOCAL_ENU", "load_wpl", "wpl_loader"]

MAV_FRAME_LOCAL_ENU = 4
_NAV, _SPEED = 16, 178
_FRAME = {"amsl": 0, "relative": 3}


def wpl_loader(mission: Mission, placed: Placed | None = None, *, home_ground_ft: float = 0.0):
    """A :class:`pymavlink.mavwp.MAVWPLoader` holding the mission (module docstring).

    Parameters
    ----------
    mission : Mission
    placed : Placed, optional
        The mission on WGS84; ``None`` writes the local ENU frame.
    home_ground_ft : float
        Local frame only: the terrain height under the start (the home's z).
    """
    mavwp = require("pymavlink.mavwp", "the wpl export")
    mavutil = require("pymavlink.mavutil", "the wpl export")
    mav = mavutil.mavlink
    loader = mavwp.MAVWPLoader()
    p = mission.points_ft

    def add(frame, command, current, params, xyz):
        seq = loader.count()
        msg = mav.MAVLink_mission_item_message(0, 0, seq, frame, command, current, 1, *params,
                                               *xyz)
        loader.add(msg)

    if placed is not None:
        lat, lon, alt = placed.home
        add(0, _NAV, 1, (0, 0, 0, 0), (lat, lon, alt))
        frame = _FRAME[placed.mode]
        xyz = [(float(placed.lat_deg[k]), float(placed.lon_deg[k]), float(placed.alt_m[k]))
               for k in range(len(p))]
    else:
        add(MAV_FRAME_LOCAL_ENU, _NAV, 1, (0, 0, 0, 0),
            (p[0, 0] * M_PER_FT, p[0, 1] * M_PER_FT, home_ground_ft * M_PER_FT))
        frame = MAV_FRAME_LOCAL_ENU
        xyz = [tuple(float(v) * M_PER_FT for v in p[k]) for k in range(len(p))]
    changes = dict(mission.speed_changes)
    for k in range(len(p)):
        if k in changes:
            add(2, _SPEED, 0, (0, round(changes[k] * M_PER_FT, 2), -1, 0), (0, 0, 0))
        add(frame, _NAV, 0, (0, 0, 0, 0), xyz[k])
    return loader


def load_wpl(path: Path):
    """Read a WPL file back with pymavlink (``MAVWPLoader.load``); the loader."""
    mavwp = require("pymavlink.mavwp", "reading a wpl file")
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    return loader
