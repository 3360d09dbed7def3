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

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = [
    "AIRSPEED_MUTATION_FPS",
    "ALTITUDE_MUTATION_FT",
    "COMMAND_PERIOD_S",
    "TERRAIN_MARGIN_FT",
    "FlightEnvelope",
    "clear_terrain",
    "clip_roi",
]

COMMAND_PERIOD_S = 5  # airspeed and altitude commands every 5 s (§5.2)
AIRSPEED_MUTATION_FPS = 20.0  # airspeed mutation U(-20, 20) ft/s (§5.4.3)
ALTITUDE_MUTATION_FT = 200.0  # altitude mutation U(-200, 200) ft (§5.4.3)
TERRAIN_MARGIN_FT = 100.0  # extra clearance over the dead-reckoned track when clipping


@dataclass(frozen=True, eq=False, kw_only=True)
class FlightEnvelope:
    """What one UAV's genomes may command: the fields both stages' layouts share.

    :class:`planning.paths.seed_path.SeedLayout` and
    :class:`planning.paths.final.chromosome.FinalLayout` extend it with their chromosome's
    shape (keyword-only fields).

    Parameters
    ----------
    uav_id : str
        The UAV.
    start : tuple of float
        ``(east_ft, north_ft, alt_ft)`` start position.
    start_heading_rad, start_airspeed_fps : float
        Initial state.
    final : tuple of float
        ``(east_ft, north_ft, alt_ft)`` final point.
    airspeed_fps : tuple of float
        Commandable airspeed range ``(lo, hi)``.
    min_alt_ft : float
        Lowest altitude command (terrain minimum + minimum AGL).
    min_agl_ft : float
        Terrain clearance the decoders keep under the dead-reckoned track.
    roi_ft : tuple of float
        ``(width_ft, height_ft)`` of the region of interest (terrain look-ups stay inside).
    mutation_rate : float
        Per-gene (seed stage) or per-5 s-block (final stage) mutation probability (5 %,
        §5.4.3).
    """

    uav_id: str
    start: tuple[float, float, float]
    start_heading_rad: float
    start_airspeed_fps: float
    final: tuple[float, float, float]
    airspeed_fps: tuple[float, float]
    min_alt_ft: float
    min_agl_ft: float
    roi_ft: tuple[float, float] = (math.inf, math.inf)
    mutation_rate: float = 0.05

    def envelope(self) -> dict:
        """The envelope's fields by name: of a layout, what the other stage's layout builds on."""
        return {f.name: getattr(self, f.name) for f in fields(FlightEnvelope)}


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
