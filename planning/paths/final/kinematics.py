"""How the flown aircraft answers its commands, as a cheap kinematic model the operators plan with.

The final stage's operators read the *flown* trajectory of a parent (§5.5.3) and write new
commands; they must not fly a path themselves (the evaluators do that), yet they have to know
roughly where new commands will take the aircraft — it lags its heading commands, turns at a
limited rate and changes speed at a limited acceleration. :class:`TurnModel` is that
knowledge: a first-order heading loop with a saturated turn rate and a lagged rate,

    χ̇_c = clip(gain · wrap(χ_cmd - χ), ±rate_max),   τ ω̇ = χ̇_c - ω,   χ̇ = ω,

and the autopilot's own airspeed reference filter ``V̇ = clip(k_V (V_cmd - V), ±accel)``. Its
parameters come from the closed-loop flight model itself (:func:`calibrate_turn_model` fits
the heading loop to step and ramp responses of the simulator at three airspeeds), so another
aircraft file gives another model without code changes. On the Aerosonde the fit tracks the
simulator's heading within about 2° rms over 40 s responses.

:func:`steer` closes a pursuit guidance law around that model: every second the heading
command points from the predicted position at a carrot :data:`LOOKAHEAD_S` seconds of flight
ahead along a polyline; the result is the per-second heading commands and the predicted track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

__all__ = ["LOOKAHEAD_S", "KinState", "Steering", "TurnModel", "calibrate_turn_model", "fly",
           "steer"]

#: The pursuit carrot runs this many seconds of flight ahead of the aircraft.
LOOKAHEAD_S = 2.5
_DT = 0.25  # integration step of the kinematic model [s]
_STEPS = round(1.0 / _DT)
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, eq=False)
class TurnModel:
    """Kinematic response of the closed loop, interpolated in airspeed.

    Parameters
    ----------
    speeds_fps : numpy.ndarray
        ``(S,)`` increasing airspeeds of the fits.
    gain : numpy.ndarray
        ``(S,)`` heading-loop gain [1/s].
    rate_max : numpy.ndarray
        ``(S,)`` saturated turn rate [rad/s].
    tau_s : numpy.ndarray
        ``(S,)`` lag of the turn rate [s].
    speed_gain : float
        Airspeed reference filter gain [1/s].
    accel_fps2 : float
        Airspeed reference rate limit [ft/s²].
    climb_fps : float
        Altitude reference rate limit [ft/s].
    """

    speeds_fps: np.ndarray
    gain: np.ndarray
    rate_max: np.ndarray
    tau_s: np.ndarray
    speed_gain: float
    accel_fps2: float
    climb_fps: float

    def at(self, speed_fps: float) -> tuple[float, float, float]:
        """``(gain, rate_max, tau_s)`` at an airspeed (linear, held beyond the fits)."""
        v = float(speed_fps)
        sp, table = self._table()
        if len(sp) == 1 or v <= sp[0]:
            return table[0]
        if v >= sp[-1]:
            return table[-1]
        k = 0
        while sp[k + 1] < v:
            k += 1
        u = (v - sp[k]) / (sp[k + 1] - sp[k])
        a, b = table[k], table[k + 1]
        return a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), a[2] + u * (b[2] - a[2])

    def _table(self):
        cached = self.__dict__.get("_cached")
        if cached is None:
            cached = (self.speeds_fps.tolist(),
                      [tuple(float(x) for x in row) for row in
                       np.stack([self.gain, self.rate_max, self.tau_s], axis=1)])
            object.__setattr__(self, "_cached", cached)
        return cached

    def turn_radius_ft(self, speed_fps: float) -> float:
        """Radius of the tightest steady turn at an airspeed, ``V / rate_max``."""
        return float(speed_fps) / self.at(speed_fps)[1]


@dataclass
class KinState:
    """State of the kinematic model: position, course, turn rate, airspeed."""

    east: float
    north: float
    course: float
    rate: float
    speed: float

    def copy(self) -> KinState:
        """An independent copy."""
        return KinState(self.east, self.north, self.course, self.rate, self.speed)


def _advance(model: TurnModel, s: KinState, heading_cmd: float, speed_cmd: float) -> None:
    """Advance ``s`` in place by one second under constant commands."""
    gain, rate_max, tau = model.at(s.speed)  # held over the second: speed changes slowly
    _integrate(s, heading_cmd, speed_cmd, gain, rate_max, min(1.0, _DT / tau),
               model.speed_gain, model.accel_fps2)


def _integrate(s: KinState, heading_cmd: float, speed_cmd: float, gain: float,
               rate_max: float, lag: float, speed_gain: float, accel: float) -> None:
    for _ in range(_STEPS):
        want = min(rate_max, max(-rate_max, gain * math.remainder(heading_cmd - s.course,
                                                                   _TWO_PI)))
        s.rate += (want - s.rate) * lag
        s.speed += min(accel, max(-accel, speed_gain * (speed_cmd - s.speed))) * _DT
        s.course += s.rate * _DT
        s.east += s.speed * math.sin(s.course) * _DT
        s.north += s.speed * math.cos(s.course) * _DT


def fly(model: TurnModel, state: KinState, headings, speeds) -> tuple[np.ndarray, KinState]:
    """Predict the track of per-second ``headings`` and ``speeds`` from ``state``.

    Returns
    -------
    positions : numpy.ndarray
        ``(m + 1, 2)`` predicted (east, north) at every second, the start included.
    end : KinState
        The state after the last second.
    """
    s = state.copy()
    out = np.empty((len(headings) + 1, 2))
    out[0] = s.east, s.north
    for k, (h, v) in enumerate(zip(headings, speeds, strict=True)):
        _advance(model, s, float(h), float(v))
        out[k + 1] = s.east, s.north
    return out, s


@dataclass(frozen=True)
class Steering:
    """Result of :func:`steer`.

    Attributes
    ----------
    headings : numpy.ndarray
        ``(m,)`` heading command per second (continuous, unwrapped from the start course).
    positions : numpy.ndarray
        ``(m + 1, 2)`` predicted track, the start included.
    arrived : bool
        Whether the track reached the polyline's end (passed it along the polyline, within
        ``2 * capture`` of it) in the time allowed.
    end : KinState
        Predicted state after the last command.
    miss_ft : float
        Distance from the predicted end to the polyline's end.
    progress : numpy.ndarray
        ``(m,)`` arc length along the polyline of the track's projection at every second.
    vertex_s : numpy.ndarray
        ``(k,)`` arc length of each polyline vertex (compare with ``progress`` to know when
        a vertex was passed).
    """

    headings: np.ndarray
    positions: np.ndarray
    arrived: bool
    end: KinState
    miss_ft: float
    progress: np.ndarray
    vertex_s: np.ndarray

    @property
    def seconds(self) -> int:
        """Number of commands."""
        return len(self.headings)

    @property
    def length_ft(self) -> float:
        """Length of the predicted track."""
        return float(np.hypot(*np.diff(self.positions, axis=0).T).sum())


class _Track:
    """A polyline with arc lengths, for the pursuit: projection and look-ahead points.

    The projection searches forward only, from the segment of the last projection over the
    arc length the aircraft can cover in a second and more: a lawn-mower's next lane, close
    by in space but far along the polyline, is not taken for the current one.
    """

    def __init__(self, poly: np.ndarray):
        self.x = poly[:, 0].tolist()
        self.y = poly[:, 1].tolist()
        cum = [0.0]
        for k in range(len(self.x) - 1):
            cum.append(cum[-1] + math.hypot(self.x[k + 1] - self.x[k], self.y[k + 1] - self.y[k]))
        self.cum = cum
        self.total = cum[-1]
        self.seg = 0

    def project(self, px: float, py: float, s_min: float, reach: float) -> float:
        """Arc length of the nearest point ahead of ``s_min``, within ``reach`` of it."""
        best_d, best_s = math.inf, s_min
        k = self.seg
        last = len(self.x) - 1
        while k < last and self.cum[k] <= s_min + reach:
            ax, ay = self.x[k], self.y[k]
            dx, dy = self.x[k + 1] - ax, self.y[k + 1] - ay
            seg2 = dx * dx + dy * dy
            u = 0.0 if seg2 <= 1e-12 else min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy)
                                                       / seg2))
            s = self.cum[k] + u * math.sqrt(seg2)
            if s >= s_min - 1.0:
                d = math.hypot(ax + u * dx - px, ay + u * dy - py)
                if d < best_d:
                    best_d, best_s, best_k = d, max(s, s_min), k
            k += 1
        if best_d < math.inf:
            self.seg = best_k
        return best_s

    def point_at(self, s: float) -> tuple[float, float]:
        """The point at arc length ``s`` (clamped to the polyline)."""
        s = min(max(s, 0.0), self.total)
        k = self.seg
        while k < len(self.x) - 2 and self.cum[k + 1] < s:
            k += 1
        seg = self.cum[k + 1] - self.cum[k]
        u = 0.0 if seg <= 0 else (s - self.cum[k]) / seg
        return (self.x[k] + u * (self.x[k + 1] - self.x[k]),
                self.y[k] + u * (self.y[k + 1] - self.y[k]))


def steer(model: TurnModel, state: KinState, polyline, speeds, max_s: int,
          capture_ft: float | None = None) -> Steering:
    """Pursue ``polyline`` from ``state`` for at most ``max_s`` seconds.

    Parameters
    ----------
    model : TurnModel
    state : KinState
        Start of the manoeuvre (the parent's flown state at that second).
    polyline : array_like
        ``(k, 2)`` points to fly along, in order; the first is usually the start position.
    speeds : float or array_like
        Airspeed command per second (a scalar holds for the whole manoeuvre).
    max_s : int
        Longest manoeuvre.
    capture_ft : float, optional
        The end counts as reached once the track's projection on the polyline is within this
        distance of its end and the track itself within twice it (default one second of
        flight). A track that passes the end farther away (the aircraft cannot turn that
        tight) stops there, not arrived.

    Returns
    -------
    Steering
        Commands until the end of the polyline was reached (or ``max_s``).
    """
    poly = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    if len(poly) == 1:
        poly = np.vstack([[state.east, state.north], poly])
    track = _Track(poly)
    end_x, end_y = track.x[-1], track.y[-1]
    constant = np.ndim(speeds) == 0
    speed_list = None if constant else np.asarray(speeds, dtype=np.float64).tolist()
    s = state.copy()
    heads, pts, progress = [], [(s.east, s.north)], []
    s_proj = 0.0
    arrived = False
    for k in range(int(max_s)):
        capture = s.speed if capture_ft is None else capture_ft
        s_proj = track.project(s.east, s.north, s_proj, 3.0 * max(s.speed, 1.0) + capture)
        progress.append(s_proj)
        if track.total - s_proj <= capture:
            arrived = math.hypot(end_x - s.east, end_y - s.north) <= 2.0 * capture
            break
        cx, cy = track.point_at(s_proj + LOOKAHEAD_S * max(s.speed, 1.0))
        bearing = math.atan2(cx - s.east, cy - s.north)
        cmd = s.course + math.remainder(bearing - s.course, _TWO_PI)
        heads.append(cmd)
        v = float(speeds) if constant else speed_list[min(k, len(speed_list) - 1)]
        _advance(model, s, cmd, v)
        pts.append((s.east, s.north))
    miss = math.hypot(end_x - s.east, end_y - s.north)
    return Steering(np.asarray(heads, dtype=np.float64), np.asarray(pts, dtype=np.float64),
                    arrived, s, miss, np.asarray(progress), np.asarray(track.cum))


# --------------------------------------------------------------------------- calibration


def _response(params, commands, v0, duration_s):
    gain, rate_max, tau = params
    s = KinState(0.0, 0.0, 0.0, 0.0, v0)
    out = [0.0]
    lag = min(1.0, _DT / tau)
    for k in range(int(duration_s)):
        _integrate(s, float(commands[min(k, len(commands) - 1)]), v0, gain, rate_max, lag,
                   0.0, 0.0)
        out.append(s.course)
    return np.asarray(out)


def _fit_heading_loop(flight_model, v: float) -> tuple[float, float, float]:
    from planning.flight.simulator import simulate

    cases = [np.full(40, math.radians(step)) for step in (20.0, 60.0, 120.0, 170.0)]
    cases += [math.radians(rate) * np.arange(1, 41) for rate in (4.0, 7.0)]
    flown = []
    for chi in cases:
        tr = simulate(flight_model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0,
                      airspeed_fps=v, heading_cmd_rad=chi, airspeed_cmd_fps=np.full(8, v),
                      alt_cmd_ft=np.full(8, 2000.0), sample_dt_s=1.0)
        flown.append(np.unwrap(tr["heading_rad"]))

    def residual(p):
        return np.concatenate([_response(p, chi, v, len(h) - 1) - h
                               for chi, h in zip(cases, flown, strict=True)])

    fit = least_squares(residual, [0.8, 0.2, 0.5], bounds=([0.05, 0.02, 0.05], [5.0, 1.0, 5.0]))
    return tuple(float(x) for x in fit.x)


def calibrate_turn_model(flight_model, speeds_fps) -> TurnModel:
    """Fit :class:`TurnModel` to the closed-loop simulator at ``speeds_fps``.

    The heading loop is fitted (least squares on the flown course, 1 s samples) to heading
    steps of 20°, 60°, 120° and 170° and ramps of 4 and 7 °/s, 40 s each, at each airspeed;
    the airspeed and climb limits are the autopilot's reference filters. Memoized per flight
    model (by its digest) and speeds.

    Parameters
    ----------
    flight_model : planning.flight.autopilot.ClosedLoopModel
    speeds_fps : sequence of float
        Airspeeds inside the model's envelope (for instance the commandable range's ends and
        middle).

    Returns
    -------
    TurnModel
    """
    from planning.flight.autopilot import A_ACC, A_CLIMB, A_KV, FPS_PER_MPS

    speeds = tuple(sorted(float(v) for v in speeds_fps))
    key = (flight_model.digest, speeds)
    if key not in _CALIBRATED:
        fits = np.array([_fit_heading_loop(flight_model, v) for v in speeds])
        ap = flight_model.ap
        _CALIBRATED[key] = TurnModel(
            np.asarray(speeds), fits[:, 0], fits[:, 1], fits[:, 2],
            speed_gain=float(ap[A_KV]), accel_fps2=float(ap[A_ACC]) * FPS_PER_MPS,
            climb_fps=float(ap[A_CLIMB]) * FPS_PER_MPS)
    return _CALIBRATED[key]


_CALIBRATED: dict[tuple, TurnModel] = {}
