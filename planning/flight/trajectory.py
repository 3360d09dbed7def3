"""A flight's samples: units, the column layout, the kernel that writes a row, the trajectory.

Every flight kernel (:mod:`planning.flight.simulator`, the route followers of
:mod:`planning.flight.guidance` and :mod:`planning.flight.l1`) writes its samples in feet and
radians, one row of :data:`COLUMNS` per sample, with :func:`_write_sample` (also run as a
plain-Python twin by the references of :mod:`planning.flight.reference`); a
:class:`Trajectory` holds the rows and the flight's status.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planning.flight.aircraft import P_ETA
from planning.flight.autopilot import R_H, R_V
from planning.flight.dynamics import (
    I_DA,
    I_DE,
    I_DR,
    I_DT,
    X_P,
    X_PD,
    X_PE,
    X_PHI,
    X_PN,
    X_PSI,
    X_Q,
    X_R,
    X_THETA,
    X_U,
    X_V,
    X_W,
)
from planning.flight.wind import _ground_wind

__all__ = [
    "COLUMNS",
    "DEFAULT_STEPS_PER_SECOND",
    "FT_PER_M",
    "M_PER_FT",
    "N_COL",
    "STATUS_DIVERGED",
    "STATUS_OK",
    "Trajectory",
]


M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT
J_TO_FTLBF = 0.7375621492772654
DEFAULT_STEPS_PER_SECOND = 20  # dt = 0.05 s, also the autopilot's rate (planning.flight.simulator)

STATUS_OK = 0
STATUS_DIVERGED = 1

COLUMNS = (
    "t_s", "east_ft", "north_ft", "alt_ft", "airspeed_fps", "heading_rad",
    "roll_rad", "pitch_rad", "yaw_rad", "u_fps", "v_fps", "w_fps",
    "p_rad_s", "q_rad_s", "r_rad_s", "alpha_rad", "beta_rad",
    "throttle", "elevator", "aileron", "rudder",
    "heading_cmd_rad", "airspeed_cmd_fps", "alt_cmd_ft", "energy_ft_lbf",
    "alt_ref_ft", "airspeed_ref_fps",
    "wind_east_fps", "wind_north_fps", "ground_speed_fps", "air_course_rad",
)
N_COL = len(COLUMNS)
_COL = {c: i for i, c in enumerate(COLUMNS)}

_TWO_PI = 2.0 * math.pi


@njit(error_model="numpy")
def _write_sample(row, t, x, dx, delta, va, alpha, beta, chi_c, v_c, h_c, energy_j, P, wind,
                  windy):
    """Fill one output row (feet, radians) from the state, its derivative and the inputs.

    ``heading_rad`` is the course over the ground; ``air_course_rad`` the direction of the
    velocity through the air (yaw plus sideslip; the camera's footprint follows it), which is
    the course in still air; ``wind_*`` the wind at the aircraft (mean plus gust; ``wind`` is
    read only when ``windy``).
    """
    row[0] = t
    row[1] = x[X_PE] * FT_PER_M
    row[2] = x[X_PN] * FT_PER_M
    row[3] = -x[X_PD] * FT_PER_M
    row[4] = va * FT_PER_M
    chi = math.atan2(dx[X_PE], dx[X_PN])  # course over ground, clockwise from North
    if chi < 0.0:
        chi += _TWO_PI
    row[5] = chi
    row[6] = x[X_PHI]
    row[7] = x[X_THETA]
    row[8] = x[X_PSI] - _TWO_PI * math.floor(x[X_PSI] / _TWO_PI)
    row[9] = x[X_U] * FT_PER_M
    row[10] = x[X_V] * FT_PER_M
    row[11] = x[X_W] * FT_PER_M
    row[12] = x[X_P]
    row[13] = x[X_Q]
    row[14] = x[X_R]
    row[15] = alpha
    row[16] = beta
    row[17] = delta[I_DT]
    row[18] = delta[I_DE]
    row[19] = delta[I_DA]
    row[20] = delta[I_DR]
    row[21] = chi_c
    row[22] = v_c * FT_PER_M
    row[23] = h_c * FT_PER_M
    row[24] = energy_j * J_TO_FTLBF / P[P_ETA]
    row[25] = x[R_H] * FT_PER_M
    row[26] = x[R_V] * FT_PER_M
    row[29] = math.sqrt(dx[X_PN] * dx[X_PN] + dx[X_PE] * dx[X_PE]) * FT_PER_M
    if windy:
        wn, we = _ground_wind(wind, x[X_PHI], x[X_THETA], x[X_PSI])
        row[27] = we * FT_PER_M
        row[28] = wn * FT_PER_M
        air = math.atan2(dx[X_PE] - we, dx[X_PN] - wn)
        if air < 0.0:
            air += _TWO_PI
        row[30] = air
    else:
        row[27] = 0.0
        row[28] = 0.0
        row[30] = chi


@dataclass(frozen=True)
class Trajectory:
    """Sampled closed-loop flight.

    Attributes
    ----------
    data : ndarray of shape (n_samples, n_columns)
        Samples, row 0 at t = 0, in the units of ``columns`` (ft, ft/s, rad, ft*lbf).
    columns : tuple of str
        Column names (:data:`COLUMNS`), e.g. ``traj["east_ft"]``.
    status : int
        :data:`STATUS_OK`, or :data:`STATUS_DIVERGED` if the closed loop left the flight
        envelope (airspeed below half / above 1.5x the envelope, |roll| > 86 deg,
        |pitch| > 80 deg, or non-finite); the samples then stop early.
    dt_s : float
        Integrator step.
    """

    data: np.ndarray
    columns: tuple[str, ...] = COLUMNS
    status: int = STATUS_OK
    dt_s: float = 1.0 / DEFAULT_STEPS_PER_SECOND

    @property
    def diverged(self) -> bool:
        """True when the flight was stopped because the closed loop blew up."""
        return self.status == STATUS_DIVERGED

    @property
    def energy_ft_lbf(self) -> float:
        """Total dissipated energy (§3.4, SPEC §5) at the last sample."""
        return float(self.data[-1, _COL["energy_ft_lbf"]]) if len(self.data) else 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def __len__(self) -> int:
        return self.data.shape[0]
