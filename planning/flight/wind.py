"""Wind in the flight model: a constant mean wind plus Dryden gusts (SPEC §13).

The aircraft moves with the air mass (Beard & McLain, "Small Unmanned Aircraft", ch. 2.3 and
4.4). Its states ``u, v, w`` stay the body-frame components of the velocity over the ground,
so the navigation and force equations are unchanged; the aerodynamic forces, the airspeed
``V_a``, the angle of attack and the sideslip come from the *relative* wind
``(u_r, v_r, w_r) = (u, v, w) - (u_w, v_w, w_w)``, with the wind in body axes

    (u_w, v_w, w_w) = R_b^n(phi, theta, psi)^T (w_n, w_e, w_d) + (u_g, v_g, w_g):

the mean wind ``(w_n, w_e, w_d)``, fixed in the ground frame and rotated into the body frame at
every Runge-Kutta stage, plus the gust ``(u_g, v_g, w_g)`` along the body axes from the Dryden
model of :mod:`planning.flight.dryden` (held over each integration step). The digital autopilot
sees the relative velocities too (its trims and gains are air-relative), and its lateral loop
holds the *course*: a course command ``chi_c`` becomes the heading (yaw) command

    psi_c = chi_c - asin(w_perp / V_a),   w_perp = -w_n sin(chi_c) + w_e cos(chi_c),

the wind-triangle crab angle of the mean wind (:func:`_heading_for_course`), updated with the
command once per second at the airspeed reference. In still air ``w_perp`` is exactly 0, so
the heading command is the course command and every operation of a still-air flight is
today's (``docs/decisions.md``, Wind).

The kernels carry the wind as one float64 vector (layout ``W_*`` below): the mean wind, the
current gust, the Dryden filter states and their per-second coefficients. :class:`Wind` is the
validated description (feet per second, gust level) and builds that vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["GUST_LEVELS", "N_NOISE", "N_WIND", "Wind", "ground_speed"]

M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT

#: Gust levels of the scenario key ``wind.gusts`` (MIL-F-8785C's light and moderate).
GUST_LEVELS = ("none", "light", "moderate")
#: Standard normal draws per integration step: 1 for the longitudinal Dryden filter, 2 each
#: for the lateral and vertical ones (:mod:`planning.flight.dryden`).
N_NOISE = 5

# Wind vector layout (SI: m/s, m).
W_N = 0  # mean wind, north component (the direction the air moves toward)
W_E = 1  # mean wind, east
W_D = 2  # mean wind, down
W_UG = 3  # current gust along the body x axis
W_VG = 4  # ... body y
W_WG = 5  # ... body z
W_ON = 6  # 1.0 when there is any wind (mean or gusts), else 0.0: still air skips it all
W_LEVEL = 7  # gust level: index into GUST_LEVELS (0 = none)
W_XU = 8  # Dryden filter states: longitudinal (the gust itself)
W_XV = 9  # lateral, two states (controllable canonical form)
W_XW = 11  # vertical, two states
W_CU = 13  # longitudinal coefficients: transition, noise gain
W_CV = 15  # lateral: transition (4, row-major), noise Cholesky factor (l11, l21, l22),
W_CW = 24  # output gains (on x1, x2); vertical likewise
N_WIND = 33


@njit(inline="always")
def _body_wind(wind, sphi, cphi, sth, cth, spsi, cpsi):
    """The wind along the body axes: the mean wind rotated into the body frame plus the gust."""
    wn = wind[W_N]
    we = wind[W_E]
    wd = wind[W_D]
    uw = cth * cpsi * wn + cth * spsi * we - sth * wd + wind[W_UG]
    vw = ((sphi * sth * cpsi - cphi * spsi) * wn + (sphi * sth * spsi + cphi * cpsi) * we
          + sphi * cth * wd + wind[W_VG])
    ww = ((cphi * sth * cpsi + sphi * spsi) * wn + (cphi * sth * spsi - sphi * cpsi) * we
          + cphi * cth * wd + wind[W_WG])
    return uw, vw, ww


@njit(inline="always")
def _ground_wind(wind, phi, theta, psi):
    """North and east components of the wind at the aircraft: mean plus the rotated gust."""
    wn = wind[W_N]
    we = wind[W_E]
    if wind[W_LEVEL] > 0.0:
        sphi = math.sin(phi)
        cphi = math.cos(phi)
        sth = math.sin(theta)
        cth = math.cos(theta)
        spsi = math.sin(psi)
        cpsi = math.cos(psi)
        ug = wind[W_UG]
        vg = wind[W_VG]
        wg = wind[W_WG]
        wn += (cth * cpsi * ug + (sphi * sth * cpsi - cphi * spsi) * vg
               + (cphi * sth * cpsi + sphi * spsi) * wg)
        we += (cth * spsi * ug + (sphi * sth * spsi + cphi * cpsi) * vg
               + (cphi * sth * spsi - sphi * cpsi) * wg)
    return wn, we


@njit(inline="always")
def _heading_for_course(chi_c, va, wind):
    """Heading command that makes good the course ``chi_c`` at airspeed ``va`` in the mean wind.

    ``psi = chi - asin(w_perp / va)`` with ``w_perp`` the mean wind across the course (to the
    right); ``w_perp / va`` is clamped to [-1, 1] (a cross wind as fast as the aircraft: fly
    straight into it). Exactly ``chi_c`` in still air.
    """
    chi = 1.0 * chi_c  # float64 even for a float32 gene (numba keeps float() float32)
    w_perp = -wind[W_N] * math.sin(chi) + wind[W_E] * math.cos(chi)
    s = w_perp / va
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    return chi - math.asin(s)


def ground_speed(airspeed_fps, east_fps: float, north_fps: float, dir_east, dir_north):
    """Ground speed along a course at an airspeed in a mean wind (the wind triangle).

    Along the unit course ``c = (dir_east, dir_north) / |.|`` with air speed ``V`` and wind
    ``w``: ``w·c + sqrt(V² − |w × c|²)`` — the aircraft crabs into the cross wind and makes
    good the rest. 0 where the cross wind is as fast as the aircraft or the head wind faster;
    ``V`` itself for a zero direction, and exactly ``V`` in still air.

    Parameters
    ----------
    airspeed_fps : float or array_like
        ``V``.
    east_fps, north_fps : float
        Mean wind (the direction the air moves toward).
    dir_east, dir_north : float or array_like
        Course direction (any length; broadcast with ``airspeed_fps``).

    Returns
    -------
    float or numpy.ndarray
        A float for scalar input.

    Examples
    --------
    >>> ground_speed(70.0, 20.0, 0.0, 1.0, 0.0), ground_speed(70.0, 20.0, 0.0, -1.0, 0.0)
    (90.0, 50.0)
    >>> round(float(ground_speed(70.0, 20.0, 0.0, 0.0, 1.0)), 3)
    67.082
    """
    v = np.asarray(airspeed_fps, dtype=np.float64)
    de = np.asarray(dir_east, dtype=np.float64)
    dn = np.asarray(dir_north, dtype=np.float64)
    if east_fps == 0.0 and north_fps == 0.0:
        out = np.broadcast_to(v, np.broadcast_shapes(v.shape, de.shape, dn.shape)).copy()
    else:
        norm = np.hypot(de, dn)
        safe = np.where(norm > 0.0, norm, 1.0)
        along = (east_fps * de + north_fps * dn) / safe
        across = (east_fps * dn - north_fps * de) / safe
        rest = np.sqrt(np.maximum(v * v - across * across, 0.0))
        out = np.where(norm > 0.0,
                       np.where(np.abs(across) >= v, 0.0, np.maximum(0.0, along + rest)), v)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class Wind:
    """The wind a flight meets: a constant mean wind and a gust level.

    Parameters
    ----------
    east_fps, north_fps : float
        Mean wind [ft/s], the direction the air moves toward (a wind "from the west" has
        ``east_fps > 0``).
    gusts : {"none", "light", "moderate"}
        Dryden turbulence level (:mod:`planning.flight.dryden`); anything but ``"none"``
        needs white noise (:meth:`noise`) for each flight.

    Raises
    ------
    ValueError
        If a component is not finite or the level is unknown.
    """

    east_fps: float = 0.0
    north_fps: float = 0.0
    gusts: str = "none"

    def __post_init__(self):
        for name in ("east_fps", "north_fps"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise ValueError(f"wind.{name}: must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.gusts not in GUST_LEVELS:
            raise ValueError(f"wind.gusts: must be one of {', '.join(GUST_LEVELS)}, "
                             f"got {self.gusts!r}")

    @property
    def still(self) -> bool:
        """True for still air (no mean wind, no gusts): the flight is today's, bit for bit."""
        return self.east_fps == 0.0 and self.north_fps == 0.0 and self.gusts == "none"

    @property
    def gusty(self) -> bool:
        """True when the flight needs white noise."""
        return self.gusts != "none"

    @property
    def speed_fps(self) -> float:
        """Mean wind speed."""
        return math.hypot(self.east_fps, self.north_fps)

    def ground_speed_fps(self, airspeed_fps, dir_east, dir_north):
        """Ground speed along a course in the mean wind (:func:`ground_speed`)."""
        return ground_speed(airspeed_fps, self.east_fps, self.north_fps, dir_east, dir_north)

    def mean(self) -> Wind:
        """The same mean wind without gusts (what the planner plans for)."""
        return Wind(self.east_fps, self.north_fps)

    def state(self) -> np.ndarray:
        """A fresh kernel wind vector (``N_WIND`` floats, SI, filters at rest)."""
        w = np.zeros(N_WIND)
        w[W_N] = self.north_fps * M_PER_FT
        w[W_E] = self.east_fps * M_PER_FT
        w[W_LEVEL] = float(GUST_LEVELS.index(self.gusts))
        w[W_ON] = 0.0 if self.still else 1.0
        return w

    def noise(self, rng: np.random.Generator, duration_s: int,
              steps_per_second: int) -> np.ndarray:
        """White noise for one flight of ``duration_s`` seconds: ``(steps + 1, N_NOISE)``.

        Row 0 draws the filters' stationary start, row ``k`` drives step ``k``. Empty
        (``(0, N_NOISE)``) without gusts.

        Parameters
        ----------
        rng : numpy.random.Generator
            The flight's own stream (e.g. :func:`orchestrator.streams.gust_stream`).
        duration_s : int
            Seconds of heading commands.
        steps_per_second : int
            The simulator's rate.
        """
        if not self.gusty:
            return np.empty((0, N_NOISE))
        n = int(duration_s) * int(steps_per_second) + 1
        return rng.standard_normal((n, N_NOISE))
