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

In a mean wind the model flies as the 6-DOF's course loop does (:mod:`planning.flight.wind`):
the commands are courses, each turned into the heading that makes it good in the wind (the
wind-triangle crab), the heading loop above turns through the air, and the track is the air
track plus the wind × t; the state's course is the course over the ground. In still air it
is the plain model, bit for bit.

:func:`steer` closes a pursuit guidance law around that model: every second the heading
command points from the predicted position at a carrot :data:`LOOKAHEAD_S` seconds of flight
ahead along a polyline; the result is the per-second heading commands and the predicted track.

The per-second loops run in private numba kernels (``@numba.njit(cache=True, nogil=True)``):
:func:`_steer` (the pursuit, with its forward-only projection and carrot), :func:`_fly` (the
open-loop prediction) and :func:`_respond` (the calibration's responses) step the same
integrator :func:`_integrate` and read the turn model through :func:`_turn_params`, the
interpolation of :meth:`TurnModel.at`. :func:`steer` and :func:`fly` are typed Python
wrappers: they convert their inputs to C-contiguous float64 arrays and plain floats (one
compiled signature per kernel) and build the result objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from planning.flight.pursuit import _max, _min, _point_at, _project, _wrap

__all__ = ["LOOKAHEAD_S", "KinState", "Steering", "TurnModel", "calibrate_turn_model", "fly",
           "steer"]

#: The pursuit carrot runs this many seconds of flight ahead of the aircraft.
LOOKAHEAD_S = 2.5
_DT = 0.25  # integration step of the kinematic model [s]
_STEPS = round(1.0 / _DT)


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

    def _kernel_args(self):
        """``(speeds, gain, rate_max, tau, speed_gain, accel)`` as the kernels take them.

        Writable C-contiguous float64 copies and plain floats, made once per model (the model
        is frozen; like :meth:`_table`, this assumes its arrays are not changed in place).
        """
        cached = self.__dict__.get("_kernel_cached")
        if cached is None:
            arrays = [np.array(a, dtype=np.float64).reshape(-1)
                      for a in (self.speeds_fps, self.gain, self.rate_max, self.tau_s)]
            if len({len(a) for a in arrays}) != 1 or not len(arrays[0]):
                raise ValueError("TurnModel: speeds_fps, gain, rate_max and tau_s must be "
                                 "non-empty and of one length")
            cached = (*arrays, float(self.speed_gain), float(self.accel_fps2))
            object.__setattr__(self, "_kernel_cached", cached)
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


# --------------------------------------------------------------------------- kernels
#
# The kernels carry the state as five floats ``(east, north, course, rate, speed)``. The
# pursuit geometry (``_project``, ``_point_at``, ``_wrap``, ``_min``, ``_max``) is shared
# with the 6-DOF route follower (:mod:`planning.flight.pursuit`).


@numba.njit(cache=True, nogil=True)
def _turn_params(speeds, gain, rate_max, tau, v):
    """``(gain, rate_max, tau)`` at airspeed ``v``: :meth:`TurnModel.at` on the arrays."""
    n = speeds.shape[0]
    if n == 1 or v <= speeds[0]:
        return gain[0], rate_max[0], tau[0]
    if v >= speeds[n - 1]:
        return gain[n - 1], rate_max[n - 1], tau[n - 1]
    k = 0
    while speeds[k + 1] < v:
        k += 1
    u = (v - speeds[k]) / (speeds[k + 1] - speeds[k])
    return (gain[k] + u * (gain[k + 1] - gain[k]),
            rate_max[k] + u * (rate_max[k + 1] - rate_max[k]),
            tau[k] + u * (tau[k + 1] - tau[k]))


@numba.njit(cache=True, nogil=True)
def _integrate(east, north, course, rate, speed, heading_cmd, speed_cmd, gain, rate_max, lag,
               speed_gain, accel, wind_e=0.0, wind_n=0.0):
    """One second of the model under constant commands and parameters; the new state.

    ``course`` is the heading through the air; the position moves with the air mass (the
    wind ``(wind_e, wind_n)`` ft/s added to the air velocity; still air by default).
    """
    for _ in range(_STEPS):
        want = _min(rate_max, _max(-rate_max, gain * _wrap(heading_cmd - course)))
        rate += (want - rate) * lag
        speed += _min(accel, _max(-accel, speed_gain * (speed_cmd - speed))) * _DT
        course += rate * _DT
        east += speed * math.sin(course) * _DT
        north += speed * math.cos(course) * _DT
        east += wind_e * _DT
        north += wind_n * _DT
    return east, north, course, rate, speed


@numba.njit(cache=True, nogil=True)
def _heading_of(course, speed, wind_e, wind_n):
    """Heading that makes good ``course`` at ``speed`` in the wind (the 6-DOF's course loop).

    ``course - asin(w_perp / V)``, ``w_perp`` the wind across the course to the right,
    clamped as :func:`planning.flight.wind._heading_for_course` does; ``course`` itself in
    still air.
    """
    if wind_e == 0.0 and wind_n == 0.0:
        return course
    s = (-wind_n * math.sin(course) + wind_e * math.cos(course)) / _max(speed, 1.0)
    return course - math.asin(_min(1.0, _max(-1.0, s)))


@numba.njit(cache=True, nogil=True)
def _course_of(heading, speed, wind_e, wind_n):
    """Course over the ground at ``heading`` and ``speed`` in the wind (near ``heading``)."""
    if wind_e == 0.0 and wind_n == 0.0:
        return heading
    chi = math.atan2(speed * math.sin(heading) + wind_e, speed * math.cos(heading) + wind_n)
    return heading + _wrap(chi - heading)


@numba.njit(cache=True, nogil=True)
def _advance(east, north, course, rate, speed, heading_cmd, speed_cmd, speeds, gain, rate_max,
             tau, speed_gain, accel, wind_e, wind_n):
    """One second with the turn model at the current airspeed (held over the second).

    ``course`` and ``heading_cmd`` are courses over the ground, as the 6-DOF's course loop
    takes them: the command becomes the heading that makes it good in the mean wind (at the
    current airspeed, once per second), the heading loop turns through the air, the track is
    the air track plus the wind; the course returned is the new ground course. In still air
    heading and course are one and this is the plain model, bit for bit.
    """
    g, r, t = _turn_params(speeds, gain, rate_max, tau, speed)
    psi = _heading_of(course, speed, wind_e, wind_n)
    psi_c = _heading_of(heading_cmd, speed, wind_e, wind_n)
    east, north, psi, rate, speed = _integrate(east, north, psi, rate, speed, psi_c, speed_cmd,
                                               g, r, _min(1.0, _DT / t), speed_gain, accel,
                                               wind_e, wind_n)
    return east, north, _course_of(psi, speed, wind_e, wind_n), rate, speed


@numba.njit(cache=True, nogil=True)
def _fly(east, north, course, rate, speed, headings, speed_cmds, speeds, gain, rate_max, tau,
         speed_gain, accel, wind_e, wind_n):
    """Kernel of :func:`fly`: ``(positions (m + 1, 2), east, north, course, rate, speed)``."""
    m = headings.shape[0]
    out = np.empty((m + 1, 2))
    out[0, 0] = east
    out[0, 1] = north
    for k in range(m):
        east, north, course, rate, speed = _advance(
            east, north, course, rate, speed, headings[k], speed_cmds[k], speeds, gain,
            rate_max, tau, speed_gain, accel, wind_e, wind_n)
        out[k + 1, 0] = east
        out[k + 1, 1] = north
    return out, east, north, course, rate, speed


@numba.njit(cache=True, nogil=True)
def _steer(poly, east, north, course, rate, speed, speed_cmds, max_s, has_capture, capture_ft,
           lookahead_s, lead_s, speeds, gain, rate_max, tau, speed_gain, accel, wind_e, wind_n):
    """Kernel of :func:`steer`.

    Returns
    -------
    tuple
        ``(headings (max_s,), positions (max_s + 1, 2), progress (max_s,), vertex_s (k,),
        n_headings, n_progress, arrived, status, east, north, course, rate, speed)``: the
        first ``n_headings`` commands, ``n_headings + 1`` positions and ``n_progress``
        projections are the result; ``status`` is 1 when a speed command was needed but
        ``speed_cmds`` is empty, else 0.
    """
    k_in = poly.shape[0]
    n = 2 if k_in == 1 else k_in
    x = np.empty(n)
    y = np.empty(n)
    if k_in == 1:  # a single point: from the start position to it
        x[0] = east
        y[0] = north
        x[1] = poly[0, 0]
        y[1] = poly[0, 1]
    else:
        for i in range(n):
            x[i] = poly[i, 0]
            y[i] = poly[i, 1]
    cum = np.empty(n)
    cum[0] = 0.0
    for i in range(n - 1):
        cum[i + 1] = cum[i] + math.hypot(x[i + 1] - x[i], y[i + 1] - y[i])
    total = cum[n - 1]
    end_x = x[n - 1]
    end_y = y[n - 1]

    steps = max(max_s, 0)
    heads = np.empty(steps)
    pts = np.empty((steps + 1, 2))
    progress = np.empty(steps)
    pts[0, 0] = east
    pts[0, 1] = north
    n_speeds = speed_cmds.shape[0]
    seg = 0
    s_proj = 0.0
    n_heads = 0
    n_prog = 0
    arrived = False
    status = 0
    for k in range(steps):
        capture = capture_ft if has_capture else speed
        # plan from where the aircraft will be when the command takes hold (lead_s ahead)
        pe = east + lead_s * speed * math.sin(course)
        pn = north + lead_s * speed * math.cos(course)
        s_proj, seg = _project(x, y, cum, seg, pe, pn, s_proj,
                               3.0 * _max(speed, 1.0) + capture)
        progress[n_prog] = s_proj
        n_prog += 1
        if total - s_proj <= capture:
            arrived = math.hypot(end_x - east, end_y - north) <= 2.0 * capture
            break
        cx, cy = _point_at(x, y, cum, seg, s_proj + lookahead_s * _max(speed, 1.0))
        bearing = math.atan2(cx - pe, cy - pn)
        cmd = course + _wrap(bearing - course)
        heads[n_heads] = cmd
        n_heads += 1
        if n_speeds == 0:
            status = 1
            break
        east, north, course, rate, speed = _advance(
            east, north, course, rate, speed, cmd, speed_cmds[min(k, n_speeds - 1)], speeds,
            gain, rate_max, tau, speed_gain, accel, wind_e, wind_n)
        pts[n_heads, 0] = east
        pts[n_heads, 1] = north
    return (heads, pts, progress, cum, n_heads, n_prog, arrived, status,
            east, north, course, rate, speed)


@numba.njit(cache=True, nogil=True)
def _respond(commands, v0, duration_s, gain, rate_max, lag):
    """Kernel of :func:`_response`: the course at every second from rest at ``v0``."""
    steps = max(duration_s, 0)
    out = np.empty(steps + 1)
    out[0] = 0.0
    east = north = course = rate = 0.0
    speed = v0
    n = commands.shape[0]
    for k in range(steps):
        east, north, course, rate, speed = _integrate(
            east, north, course, rate, speed, commands[min(k, n - 1)], v0, gain, rate_max,
            lag, 0.0, 0.0)
        out[k + 1] = course
    return out


# --------------------------------------------------------------------------- wrappers


def _f64(a) -> np.ndarray:
    """``a`` as a writable C-contiguous float64 array (so the kernels see one array type)."""
    out = np.ascontiguousarray(a, dtype=np.float64)
    return out if out.flags.writeable else out.copy()


def fly(model: TurnModel, state: KinState, headings, speeds, *,
        wind_fps: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, KinState]:
    """Predict the track of per-second ``headings`` and ``speeds`` from ``state``.

    Parameters
    ----------
    model : TurnModel
    state : KinState
        Start of the prediction (not changed).
    headings : array_like
        ``(m,)`` heading command per second [rad].
    speeds : array_like
        ``(m,)`` airspeed command per second [ft/s].
    wind_fps : tuple of float
        Mean wind ``(east, north)``: the commands are courses made good in it, the track
        drifts with it (:func:`_advance`). Still air by default.

    Returns
    -------
    positions : numpy.ndarray
        ``(m + 1, 2)`` predicted (east, north) at every second, the start included.
    end : KinState
        The state after the last second.

    Raises
    ------
    ValueError
        When ``headings`` and ``speeds`` differ in length.
    TypeError
        When either is a scalar.
    """
    if np.ndim(headings) == 0 or np.ndim(speeds) == 0:
        raise TypeError("fly: headings and speeds must be sequences")
    h = _f64(headings).reshape(-1)
    v = _f64(speeds).reshape(-1)
    if len(h) != len(v):
        raise ValueError(f"fly: {len(h)} headings but {len(v)} speeds")
    out, east, north, course, rate, speed = _fly(
        float(state.east), float(state.north), float(state.course), float(state.rate),
        float(state.speed), h, v, *model._kernel_args(), *_wind_args(wind_fps))
    return out, KinState(east, north, course, rate, speed)


def _wind_args(wind_fps) -> tuple[float, float]:
    """``(east, north)`` wind as the kernels take it (plain floats, finite)."""
    e, n = (float(x) for x in wind_fps)
    if not (math.isfinite(e) and math.isfinite(n)):
        raise ValueError(f"wind_fps: must be finite, got {wind_fps!r}")
    return e, n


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


def steer(model: TurnModel, state: KinState, polyline, speeds, max_s: int,
          capture_ft: float | None = None, *, lookahead_s: float = LOOKAHEAD_S,
          lead_s: float = 0.0, wind_fps: tuple[float, float] = (0.0, 0.0)) -> Steering:
    """Pursue ``polyline`` from ``state`` for at most ``max_s`` seconds.

    Every second the track is projected on the polyline, forward only: from the segment of
    the last projection, over segments starting within three seconds of flight plus the
    capture distance of the last projection's arc length, so a lawn-mower's next lane, close
    by in space but far along the polyline, is not taken for the current one. The heading
    command points at the carrot :data:`LOOKAHEAD_S` seconds of flight ahead of the
    projection.

    Parameters
    ----------
    model : TurnModel
    state : KinState
        Start of the manoeuvre (the parent's flown state at that second).
    polyline : array_like
        ``(k, 2)`` points to fly along, in order; the first is usually the start position (a
        single point is flown to from the start position).
    speeds : float or array_like
        Airspeed command per second (a scalar holds for the whole manoeuvre; the last of a
        shorter array holds after it).
    max_s : int
        Longest manoeuvre.
    capture_ft : float, optional
        The end counts as reached once the track's projection on the polyline is within this
        distance of its end and the track itself within twice it (default one second of
        flight). A track that passes the end farther away (the aircraft cannot turn that
        tight) stops there, not arrived.
    lookahead_s : float
        The carrot's distance ahead, in seconds of flight (:data:`LOOKAHEAD_S`).
    lead_s : float
        Project and aim from the position this many seconds of flight ahead on the course
        (0: from the predicted position itself); with the 6-DOF route follower's values it
        predicts that follower (:mod:`planning.flight.guidance`).
    wind_fps : tuple of float
        Mean wind ``(east, north)``: the heading commands are courses made good in it and
        the track drifts with it, as the 6-DOF's course loop flies them (:func:`fly`).

    Returns
    -------
    Steering
        Commands until the end of the polyline was reached (or ``max_s``).

    Raises
    ------
    IndexError
        When the polyline has no point, or ``speeds`` is empty and a command is needed.
    """
    poly = _f64(polyline).reshape(-1, 2)
    if not len(poly):
        raise IndexError("steer: the polyline has no points")
    speed_cmds = (np.full(1, float(speeds)) if np.ndim(speeds) == 0
                  else _f64(speeds).reshape(-1))
    has_capture = capture_ft is not None
    (heads, pts, progress, cum, n_heads, n_prog, arrived, status,
     east, north, course, rate, speed) = _steer(
        poly, float(state.east), float(state.north), float(state.course), float(state.rate),
        float(state.speed), speed_cmds, int(max_s), has_capture,
        float(capture_ft) if has_capture else 0.0, float(lookahead_s), float(lead_s),
        *model._kernel_args(), *_wind_args(wind_fps))
    if status:
        raise IndexError("steer: no airspeed command (empty speeds)")
    miss = math.hypot(float(poly[-1, 0]) - east, float(poly[-1, 1]) - north)
    return Steering(heads[:n_heads], pts[:n_heads + 1], bool(arrived),
                    KinState(east, north, course, rate, speed), miss, progress[:n_prog], cum)


# --------------------------------------------------------------------------- calibration


def _response(params, commands, v0, duration_s):
    gain, rate_max, tau = params
    commands = _f64(commands).reshape(-1)
    if not len(commands) and int(duration_s) > 0:
        raise IndexError("_response: no heading commands")
    return _respond(commands, float(v0), int(duration_s), float(gain), float(rate_max),
                    float(min(1.0, _DT / tau)))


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

    from scipy.optimize import least_squares  # scipy's import is 0.2-0.6 s: only where used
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
