"""A mission placed on the Earth: WGS84 positions and altitudes in the chosen frame.

Every geographic format writes the same numbers, computed here once:

- positions: :class:`planning.world.geo.LocalFrame` (the ROI's tangent plane at ``origin``);
- altitudes (metres), by ``mode``: ``amsl`` — above mean sea level, the path's altitude
  above the terrain datum plus ``origin.alt_amsl_ft`` (MAVLink ``MAV_FRAME_GLOBAL``,
  QGroundControl "Absolute"); ``relative`` — above the home position (MAVLink
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT``, QGroundControl "Relative");
- the home position: the ground under the UAV's start (terrain height there, AMSL), which is
  what an autopilot takes as home when it is switched on at the start point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.world.geo import M_PER_FT, LocalFrame
from results.export.mission import Mission

__all__ = ["ALTITUDE_MODES", "Placed", "place"]

#: Altitude frames of the exported waypoints.
ALTITUDE_MODES = ("amsl", "relative")


@dataclass(frozen=True, eq=False)
class Placed:
    """One mission on WGS84 (module docstring).

    Attributes
    ----------
    mission : Mission
    lat_deg, lon_deg : numpy.ndarray
        ``(k,)`` waypoint positions.
    alt_m : numpy.ndarray
        ``(k,)`` waypoint altitudes in ``mode``.
    amsl_m : numpy.ndarray
        ``(k,)`` the same altitudes above mean sea level.
    home : tuple of float
        ``(lat, lon, altitude AMSL in m)`` of the home position.
    mode : str
        ``amsl`` or ``relative``.
    """

    mission: Mission
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    alt_m: np.ndarray
    amsl_m: np.ndarray
    home: tuple[float, float, float]
    mode: str


def place(mission: Mission, frame: LocalFrame, terrain, mode: str = "amsl") -> Placed:
    """Place ``mission`` on the Earth (module docstring).

    Parameters
    ----------
    mission : Mission
    frame : LocalFrame
    terrain : planning.world.terrain.Terrain
        For the home position's ground height.
    mode : {"amsl", "relative"}

    Raises
    ------
    ValueError
        If ``mode`` is unknown.
    """
    if mode not in ALTITUDE_MODES:
        raise ValueError(f"altitude mode must be one of {ALTITUDE_MODES}, got {mode!r}")
    p = mission.points_ft
    lon, lat = frame.lonlat(p[:, 0], p[:, 1])
    amsl_m = frame.amsl_ft(p[:, 2]) * M_PER_FT
    start = p[0]
    home_lon, home_lat = frame.lonlat(start[0], start[1])
    home_m = float(frame.amsl_ft(terrain.height_at(start[0], start[1]))) * M_PER_FT
    alt_m = amsl_m if mode == "amsl" else amsl_m - home_m
    return Placed(mission, np.asarray(lat), np.asarray(lon), alt_m, amsl_m,
                  (float(home_lat), float(home_lon), home_m), mode)
