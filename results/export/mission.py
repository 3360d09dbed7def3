"""One UAV's exported mission: waypoints simplified from its flown path, and their airspeeds.

A ground station's mission is a list of waypoints (position and altitude) with speed changes
between them; the autopilot tracks the lines between the waypoints. :func:`build_mission`
turns a UAV's final path (``tables/paths``, 0.1 s samples) into one:

- waypoints: the samples :func:`planning.paths.simplify.simplify` keeps (the polyline stays
  within the tolerance of the flown path, never meets an FR cell nor leaves the ROI), with the
  path's altitude at each, and the UAV's final point last (the plan ends within the SPEC §7
  tolerance of it; the mission ends on it: where the path passed nearest it in its last
  :data:`FINAL_HOOK_S` and then turned away, the samples after that pass go, so the mission
  does not end on a hook back to the point); a waypoint's altitude is the one to reach there
  (MAVLink ``NAV_WAYPOINT``), so a segment flies at its end's altitude;
- airspeeds: timed like the plan. Segment ``k`` should end when the plan passed its end
  waypoint, so its speed is its length over the time left to then, given the speeds already
  chosen (the error carries forward, so the mission does not drift from the plan's timing),
  clipped to the commandable range and rounded to 0.1 m/s (what a ground station shows). A
  new speed is issued (a ``DO_CHANGE_SPEED`` item) only where it differs from the current one
  by at least ``speed_step_fps``. With no wind the ground speed is the airspeed, and the
  mission ends on the final point when the plan does.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planning.paths.simplify import Keepout, simplify
from planning.world.geo import FT_PER_M, M_PER_FT

__all__ = ["SPEED_QUANTUM_MPS", "SPEED_STEP_FPS", "Mission", "build_mission", "quantized",
           "retimed", "timed_speeds"]

#: A new airspeed is commanded only when it differs this much from the current one.
SPEED_STEP_FPS = 3.0
#: Airspeeds are written to 0.1 m/s.
SPEED_QUANTUM_MPS = 0.1
#: The mission's end looks this far back along the path for its nearest pass to the final point.
FINAL_HOOK_S = 30.0


@dataclass(frozen=True, eq=False)
class Mission:
    """Waypoints and airspeeds of one UAV (module docstring).

    Parameters
    ----------
    uav_id : str
    points_ft : numpy.ndarray
        ``(k, 3)`` waypoints ``(east, north, alt)``, altitude above the terrain datum, ft.
    t_s : numpy.ndarray
        ``(k,)`` when the plan passed each waypoint.
    airspeed_fps : numpy.ndarray
        ``(k - 1,)`` airspeed commanded on each segment.
    n_samples : int
        Samples of the flown path the waypoints were chosen from.
    tolerance_ft : float
    speed_step_fps : float
        Smallest airspeed change the mission commands.

    Raises
    ------
    ValueError
        On inconsistent shapes or non-finite values.
    """

    uav_id: str
    points_ft: np.ndarray
    t_s: np.ndarray
    airspeed_fps: np.ndarray
    n_samples: int
    tolerance_ft: float
    speed_step_fps: float = SPEED_STEP_FPS

    def __post_init__(self):
        p = np.asarray(self.points_ft, dtype=np.float64)
        t = np.asarray(self.t_s, dtype=np.float64)
        v = np.asarray(self.airspeed_fps, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or t.shape != (len(p),) or \
                v.shape != (len(p) - 1,):
            raise ValueError("mission: need (k >= 2, 3) points, (k,) times, (k - 1,) speeds")
        if not (np.isfinite(p).all() and np.isfinite(t).all() and (v > 0).all()):
            raise ValueError("mission: points and times must be finite, speeds positive")
        object.__setattr__(self, "points_ft", p)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "airspeed_fps", v)

    @property
    def n_waypoints(self) -> int:
        """Number of waypoints."""
        return len(self.points_ft)

    @property
    def speed_changes(self) -> list[tuple[int, float]]:
        """``(segment, airspeed)`` where a new airspeed is commanded (segment 0 always)."""
        v = self.airspeed_fps
        return [(0, float(v[0]))] + [(k, float(v[k])) for k in range(1, len(v))
                                     if v[k] != v[k - 1]]

    @property
    def length_ft(self) -> float:
        """Horizontal length of the polyline."""
        return float(np.hypot(*np.diff(self.points_ft[:, :2], axis=0).T).sum())


def build_mission(uav_id: str, path, tolerance_ft: float, keepout: Keepout | None,
                  airspeed_range_fps: tuple[float, float], *,
                  speed_step_fps: float = SPEED_STEP_FPS, final_ft=None) -> Mission:
    """The mission of one UAV from its flown path (module docstring).

    Parameters
    ----------
    uav_id : str
    path : pandas.DataFrame or mapping
        ``t_s, east_ft, north_ft, alt_ft`` of the flown path, in time order.
    tolerance_ft : float
        Simplification tolerance (3-D).
    keepout : Keepout or None
        Forbidden cells and the ROI.
    airspeed_range_fps : (float, float)
        Commandable airspeeds.
    speed_step_fps : float
        Smallest airspeed change worth a ``DO_CHANGE_SPEED`` item.
    final_ft : (float, float, float), optional
        The UAV's final point. The mission ends on it, not where the plan ended (within the
        final-point tolerance of it): it is added at the path's end time, before the
        simplification, after the path's last sample, or after the sample of the last
        :data:`FINAL_HOOK_S` horizontally nearest it where the path then turns away (a plan that
        passed its final point and came back: an autopilot flying that hook cuts it and arrives
        early).

    Returns
    -------
    Mission
    """
    t = np.asarray(path["t_s"], dtype=np.float64)
    pts = np.column_stack([np.asarray(path[c], dtype=np.float64)
                           for c in ("east_ft", "north_ft", "alt_ft")])
    n_samples = len(pts)
    if final_ft is not None and np.linalg.norm(pts[-1] - np.asarray(final_ft)) > 1e-6:
        end = _nearest_pass(t, pts, final_ft)
        pts = np.vstack([pts[:end + 1], np.asarray(final_ft, dtype=np.float64)])
        t = np.r_[t[:end + 1], t[-1]]
    keep = simplify(pts, tolerance_ft, keepout)
    wp, tw = pts[keep], t[keep]
    speeds = timed_speeds(wp, tw, airspeed_range_fps, speed_step_fps)
    return Mission(uav_id, wp, tw, speeds, n_samples, float(tolerance_ft), float(speed_step_fps))


def _nearest_pass(t: np.ndarray, pts: np.ndarray, final_ft) -> int:
    """Index of the last sample the mission keeps before its final point (:func:`build_mission`)."""
    late = np.flatnonzero(t >= t[-1] - FINAL_HOOK_S)
    d = np.hypot(pts[late, 0] - final_ft[0], pts[late, 1] - final_ft[1])
    return int(late[np.argmin(d)])


def retimed(mission: Mission, airspeed_range_fps: tuple[float, float], aim_s) -> Mission:
    """``mission`` with its airspeeds chosen to reach the waypoints at times ``aim_s``.

    :func:`results.export.check.timed_mission` aims early where the flown mission was late.
    """
    speeds = timed_speeds(mission.points_ft, np.asarray(aim_s, dtype=np.float64),
                          airspeed_range_fps, mission.speed_step_fps)
    return replace(mission, airspeed_fps=speeds)


def timed_speeds(points_ft: np.ndarray, t_s: np.ndarray, airspeed_range_fps,
                 speed_step_fps) -> np.ndarray:
    """Airspeed per segment so that each waypoint is reached at ``t_s``.

    ``v_k`` is what reaches waypoint ``k + 1`` at ``t_s[k + 1]`` from when waypoint ``k`` is
    reached with the speeds before it (``length / v`` per segment), clipped, kept unless it
    differs by ``speed_step_fps`` from the current one, rounded to :data:`SPEED_QUANTUM_MPS`
    (module docstring).
    """
    lengths = np.hypot(*np.diff(points_ft[:, :2], axis=0).T)
    lo_q, hi_q = _quantized_range(airspeed_range_fps)
    speeds = np.empty(len(lengths))
    clock = t_s[0]
    current = None
    for k, length in enumerate(lengths):
        need = length / max(t_s[k + 1] - clock, 1e-3)
        need = min(max(need, lo_q), hi_q)
        if current is None or abs(need - current) >= speed_step_fps:
            current = float(quantized(need, airspeed_range_fps))
        speeds[k] = current
        clock += length / current
    return speeds


def quantized(speed_fps, airspeed_range_fps):
    """Airspeeds rounded to :data:`SPEED_QUANTUM_MPS`, inside the range after rounding."""
    lo_q, hi_q = _quantized_range(airspeed_range_fps)
    quantum = SPEED_QUANTUM_MPS * FT_PER_M
    v = np.round(np.asarray(speed_fps, dtype=np.float64) * M_PER_FT / SPEED_QUANTUM_MPS)
    return np.clip(v * quantum, lo_q, hi_q)


def _quantized_range(airspeed_range_fps) -> tuple[float, float]:
    """The commandable range's ends on the quantum grid (inside the range)."""
    lo, hi = airspeed_range_fps
    quantum = SPEED_QUANTUM_MPS * FT_PER_M
    return (float(np.ceil(lo / quantum - 1e-9) * quantum),
            float(np.floor(hi / quantum + 1e-9) * quantum))
