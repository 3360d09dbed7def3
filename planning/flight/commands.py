"""The command grid both GA stages write for the autopilot (§5.1, §5.2, §5.4.3).

A path is flown from a heading command per second and airspeed and altitude commands per
:data:`COMMAND_PERIOD_S` seconds (the paper's 5 s "filtering", §5.2). Both stages' decoders
end by raising the altitude commands over the terrain under the dead-reckoned track
(:func:`clear_terrain`), and both stages' mutations move airspeed and altitude commands by the
paper's steps (§5.4.3). The seed-path stage (:mod:`planning.paths.seed_path`), the final
stage (:mod:`planning.paths.final`) and the route follower (:mod:`planning.flight.guidance`)
share these from here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "AIRSPEED_MUTATION_FPS",
    "ALTITUDE_MUTATION_FT",
    "COMMAND_PERIOD_S",
    "TERRAIN_MARGIN_FT",
    "clear_terrain",
    "clip_roi",
]

COMMAND_PERIOD_S = 5  # airspeed and altitude commands every 5 s (§5.2)
AIRSPEED_MUTATION_FPS = 20.0  # airspeed mutation U(-20, 20) ft/s (§5.4.3)
ALTITUDE_MUTATION_FT = 200.0  # altitude mutation U(-200, 200) ft (§5.4.3)
TERRAIN_MARGIN_FT = 100.0  # extra clearance over the dead-reckoned track when clipping


def clip_roi(east, north, roi_ft: tuple[float, float]):
    """``(east, north)`` clamped to the ROI ``[0, width] x [0, height]`` (terrain look-ups)."""
    return np.clip(east, 0.0, roi_ft[0]), np.clip(north, 0.0, roi_ft[1])


def clear_terrain(heading: np.ndarray, airspeed: np.ndarray, alt: np.ndarray, start,
                  roi_ft: tuple[float, float], terrain, min_agl_ft: float,
                  margin_ft: float = TERRAIN_MARGIN_FT) -> np.ndarray:
    """Raise 5 s altitude commands to clear the terrain under the dead-reckoned track.

    Each command becomes at least ``min_agl_ft + margin_ft`` above the highest terrain under
    the track of its own window and the next one (the altitude loop needs time to climb);
    the track is dead-reckoned from ``start`` with the heading per second and the airspeed per
    5 s. Both stages' decoders end with this, so no decoded command flies into the ground.

    Parameters
    ----------
    heading : numpy.ndarray
        ``(N,)`` heading command per second.
    airspeed, alt : numpy.ndarray
        ``(ceil(N / 5),)`` airspeed and altitude commands.
    start : sequence of float
        ``(east, north, ...)`` start position.
    roi_ft : tuple of float
        ``(width, height)``: terrain look-ups are clamped to the ROI.
    terrain : planning.world.terrain.Terrain
    min_agl_ft, margin_ft : float

    Returns
    -------
    numpy.ndarray
        The raised altitude commands (a new array).
    """
    n = len(heading)
    v = np.repeat(airspeed, COMMAND_PERIOD_S)[:n]
    east = start[0] + np.cumsum(v * np.sin(heading))
    north = start[1] + np.cumsum(v * np.cos(heading))
    ground = np.asarray(terrain.height_at(*clip_roi(east, north, roi_ft)))
    window = np.maximum.reduceat(ground, np.arange(0, n, COMMAND_PERIOD_S))
    ahead = np.maximum(window, np.append(window[1:], window[-1:]))
    return np.maximum(alt, ahead + min_agl_ft + margin_ft)
