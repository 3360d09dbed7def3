"""One UAV's planning task and the commands that fly it (§5.1, §5.2, SPEC §5, §7).

:class:`UavTask` is what the path stages know of a UAV after the mTSP: start state, final
point, mission time, assigned DRs in visiting order, and the tolerances of a good plan
(:class:`Tolerances`, SPEC §7). :class:`Commands` are the autopilot commands of one path: a
heading per second, an airspeed and an altitude per 5 s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from planning.world.arrays import G_FPS2, ScenarioArrays

__all__ = ["Commands", "Tolerances", "UavTask", "task_from_scenario"]

#: A DR counts as visited after this many seconds of ground track inside it (SPEC §5).
VISIT_S = 2.0


@dataclass(frozen=True)
class Tolerances:
    """The end-of-mission tolerances of a good plan (SPEC §7).

    Parameters
    ----------
    final_horizontal_ft : float
        Largest horizontal distance from the path's end to the final point (200 ft).
    final_alt_ft : float
        Largest altitude difference at the end (100 ft).

    Raises
    ------
    ValueError
        If a tolerance is negative or not finite.
    """

    final_horizontal_ft: float = 200.0
    final_alt_ft: float = 100.0

    def __post_init__(self):
        for name in ("final_horizontal_ft", "final_alt_ft"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"tolerances.{name}: must be finite and >= 0, got {v}")

    def final_ok(self, horizontal_ft, alt_error_ft):
        """Whether an end ``horizontal_ft`` and ``alt_error_ft`` off is within tolerance."""
        return (np.asarray(horizontal_ft) <= self.final_horizontal_ft) & (
            np.asarray(alt_error_ft) <= self.final_alt_ft)


@dataclass(frozen=True)
class UavTask:
    """One UAV's planning task after the mTSP: where it starts, ends, and which DRs, in order.

    Parameters
    ----------
    uav_id : str
    start : (float, float, float)
        Start ``(east, north, alt)`` in ft.
    start_heading_rad : float
        Clockwise from North.
    start_airspeed_fps : float
    final : (float, float, float)
        Final point ``(east, north, alt)``.
    mission_time_s : float
    dr_order : tuple of int
        0-based DR indices in visiting order (from the mTSP).
    min_agl_ft : float
    tolerances : Tolerances
        What a good plan meets at its end (SPEC §7): the reference rule and weight
        adaptation both use it.
    energy_budget_ft_lbf : float
        "Too much energy" above this for weight adaptation (default: never).

    Raises
    ------
    ValueError
        If a value is not finite, the mission time or airspeed is not positive, or
        ``dr_order`` repeats or has negative indices.
    """

    uav_id: str
    start: tuple[float, float, float]
    start_heading_rad: float
    start_airspeed_fps: float
    final: tuple[float, float, float]
    mission_time_s: float
    dr_order: tuple[int, ...]
    min_agl_ft: float = 300.0
    tolerances: Tolerances = Tolerances()
    energy_budget_ft_lbf: float = math.inf

    def __post_init__(self):
        start = tuple(float(v) for v in self.start)
        final = tuple(float(v) for v in self.final)
        order = tuple(int(k) for k in self.dr_order)
        if len(start) != 3 or len(final) != 3 or not all(map(math.isfinite, start + final)):
            raise ValueError("start and final must be finite (east, north, alt) triples")
        if not (math.isfinite(self.mission_time_s) and self.mission_time_s > 0):
            raise ValueError(f"mission_time_s: must be > 0, got {self.mission_time_s}")
        if not (math.isfinite(self.start_airspeed_fps) and self.start_airspeed_fps > 0):
            raise ValueError("start_airspeed_fps: must be > 0")
        if not math.isfinite(self.start_heading_rad):
            raise ValueError("start_heading_rad: must be finite")
        if len(set(order)) != len(order) or any(k < 0 for k in order):
            raise ValueError(f"dr_order: must be distinct non-negative DR indices, got {order}")
        if not (self.min_agl_ft >= 0 and self.energy_budget_ft_lbf >= 0):
            raise ValueError("min_agl_ft and energy_budget_ft_lbf must be >= 0")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "final", final)
        object.__setattr__(self, "dr_order", order)

    @property
    def n_heading_commands(self) -> int:
        """Heading commands, one per second (§5.1)."""
        return math.ceil(self.mission_time_s - 1e-9)

    @property
    def n_block_commands(self) -> int:
        """Airspeed and altitude commands, one per 5 s (§5.2)."""
        return math.ceil(self.n_heading_commands / 5)


def _energy_budget(weight_lbf: float, efficiency: float, start_alt: float, final_alt: float,
                   relief_ft: float, v_lo: float, v_hi: float, mission_s: float) -> float:
    """"Too much energy" threshold (docs/decisions.md, Objective).

    The climb the mission needs (start to final altitude, if higher) plus one climb over the
    terrain relief, plus one full acceleration across the airspeed range, plus a
    manoeuvring allowance of one 100 ft climb per 5 minutes, all divided by the efficiency.
    """
    climb = max(0.0, final_alt - start_alt) + relief_ft + 100.0 * mission_s / 300.0
    kinetic = 0.5 * weight_lbf / G_FPS2 * (v_hi**2 - v_lo**2)
    return (weight_lbf * climb + kinetic) / efficiency


def task_from_scenario(scenario, uav_index: int, dr_order, *,
                       arrays: ScenarioArrays | None = None) -> UavTask:
    """The :class:`UavTask` of UAV ``uav_index`` with its assigned DRs.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
    uav_index : int
        Index into ``scenario.uavs``.
    dr_order : sequence of int or str
        Assigned DRs in visiting order, as 0-based indices or DR ids.
    arrays : ScenarioArrays, optional
        Supplies aircraft weight, efficiency and terrain relief for the energy budget;
        derived from the scenario if omitted.

    Returns
    -------
    UavTask

    Raises
    ------
    ValueError
        If a DR id is unknown or an index is out of range.
    """
    uav = scenario.uavs[uav_index]
    ids = [r.id for r in scenario.regions.desired]
    order = []
    for k in dr_order:
        if isinstance(k, str):
            if k not in ids:
                raise ValueError(f"unknown DR id {k!r}")
            k = ids.index(k)
        if not 0 <= int(k) < len(ids):
            raise ValueError(f"DR index {k} out of range (0..{len(ids) - 1})")
        order.append(int(k))
    if arrays is not None:
        weight, eff = arrays.weight_lbf, arrays.propulsive_efficiency
        relief = float(arrays.heights_ft.max() - arrays.heights_ft.min())
    else:
        from planning.flight.aircraft import load_aircraft
        from planning.world.arrays import LBF_PER_N

        params = load_aircraft(scenario.aircraft.model)
        weight, eff = params.mass * 9.80665 * LBF_PER_N, params.propulsive_efficiency
        if scenario.terrain.method == "file":
            from planning.world.terrain import make_terrain

            t = make_terrain(scenario)
            relief = t.max_ft - t.min_ft
        else:
            relief = scenario.terrain.max_ft - scenario.terrain.min_ft
    lo, hi = scenario.aircraft.airspeed_fps
    budget = _energy_budget(weight, eff, uav.start[2], uav.final[2], relief, lo, hi,
                            uav.mission_time_s)
    return UavTask(
        uav_id=uav.id,
        start=tuple(uav.start),
        start_heading_rad=uav.start_heading_rad,
        start_airspeed_fps=uav.start_airspeed_fps,
        final=tuple(uav.final),
        mission_time_s=uav.mission_time_s,
        dr_order=tuple(order),
        min_agl_ft=scenario.aircraft.min_agl_ft,
        energy_budget_ft_lbf=budget,
    )


@dataclass(frozen=True, eq=False)
class Commands:
    """Autopilot commands of one path (§5.1, §5.2).

    Parameters
    ----------
    heading_cmd_rad : numpy.ndarray
        ``(N,)`` one per second.
    airspeed_cmd_fps, alt_cmd_ft : numpy.ndarray
        ``(ceil(N / 5),)`` one per 5 s.

    Raises
    ------
    ValueError
        If the lengths do not match or a value is not finite.
    """

    heading_cmd_rad: np.ndarray
    airspeed_cmd_fps: np.ndarray
    alt_cmd_ft: np.ndarray

    def __post_init__(self):
        h = np.ascontiguousarray(self.heading_cmd_rad, dtype=np.float64)
        v = np.ascontiguousarray(self.airspeed_cmd_fps, dtype=np.float64)
        a = np.ascontiguousarray(self.alt_cmd_ft, dtype=np.float64)
        if h.ndim != 1 or v.shape != a.shape or v.shape != (math.ceil(h.size / 5),):
            raise ValueError("commands: need N headings and ceil(N/5) airspeeds and altitudes")
        if not (np.isfinite(h).all() and np.isfinite(v).all() and np.isfinite(a).all()):
            raise ValueError("commands must be finite")
        object.__setattr__(self, "heading_cmd_rad", h)
        object.__setattr__(self, "airspeed_cmd_fps", v)
        object.__setattr__(self, "alt_cmd_ft", a)

    @classmethod
    def of(cls, commands) -> Commands:
        """Coerce commands to :class:`Commands`.

        Accepts a :class:`Commands`, an object with the three attributes, a mapping, or a
        ``(heading, airspeed, alt)`` triple.
        """
        if isinstance(commands, cls):
            return commands
        if isinstance(commands, Mapping):
            return cls(commands["heading_cmd_rad"], commands["airspeed_cmd_fps"],
                       commands["alt_cmd_ft"])
        if hasattr(commands, "heading_cmd_rad"):
            return cls(commands.heading_cmd_rad, commands.airspeed_cmd_fps, commands.alt_cmd_ft)
        h, v, a = commands
        return cls(h, v, a)


