"""The fitness the GAs maximize (§3, SPEC §5), evaluated on the simulated trajectory.

For one UAV, one numba pass over the trajectory samples accumulates every component:

``info`` — collected information CI (§3.1, eq. 4 per cell with SPEC §5's ``tan``
    footprint; :mod:`planning.information`), ft.
``forces`` — attractive minus repellent forces (§3.2) while outside every region,
    integrated over time and scaled to CI units::

        forces = force_scale * ∫ [A_rem(next) / max(d_next, rho_next)
                                  - Σ_j A_j * (1 / max(d_j, rho_j) - 1 / (R * rho_j))+] dt

    ``next`` is the first DR of the assigned order not yet entered, ``A_rem`` its area not
    yet collected (it shrinks as its cells are imaged, so a visited DR stops attracting),
    ``d`` the horizontal distance to a region's centre, ``rho = sqrt(A / pi)`` its equivalent
    radius (no blow-up near a centre), ``j`` runs over the FRs within ``R = REPEL_RANGE``
    equivalent radii (the repulsion is shifted to vanish there, so far FRs add no constant
    offset). The integrand is refreshed once per second and held in between.
``forbidden`` — FR penalty (§3.1, Fig. 3)::

        FR = ∫_{inside FRs} depth_cells * cell_ft * (1 + min_agl / max(agl, 1 ft)) dt   [ft·s]

    ``depth`` is the taxicab distance transform of [1/8] (1 on the border cells); the AGL
    factor is 2 at ``min_agl``, grows without bound as the UAV descends and tends to 1 high up.
``final_dist_ft`` — 3-D distance from the path's end (or crash point) to the final point
    (§3.3).
``energy_ft_lbf`` — dissipated energy (§3.4): the trajectory's cumulative
    ``energy_ft_lbf`` column if present, else the positive increments of
    ``W*alt + W V²/(2 g)`` divided by the propulsive efficiency.
``clearance`` — ``clearance_rate * ∫ max(0, min_agl - agl) dt``, plus, on a crash
    (AGL < 0, the path is infeasible), ``crash_penalty + crash_rate * seconds left``; the
    accumulation of every component stops at the crash sample.

``fitness = w_info*info + w_force*forces - w_forbidden*forbidden
- w_final*final_unit*final_dist_ft - w_energy*energy_ft_lbf - clearance`` (:func:`fitness_of`).

Time integrals use the trajectory's own samples (left rectangle rule: sample ``i`` stands
for ``[t_i, t_{i+1})``), so they do not depend on the sampling rate; footprints are taken at
least once per second (:func:`planning.information.footprint_samples`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import numba
import numpy as np

from planning.information import _apply_footprint, _due, coverage_info, team_coverage
from planning.scenario_arrays import G_FPS2, ScenarioArrays
from planning.terrain import bilinear_height
from planning.weights import Weights

__all__ = [
    "COMPONENT_NAMES",
    "REPEL_RANGE",
    "Commands",
    "Components",
    "Evaluation",
    "Evaluator",
    "TeamEvaluation",
    "UavTask",
    "combine_team",
    "default_model",
    "default_weights",
    "evaluate",
    "evaluate_team",
    "fitness_of",
    "fly",
    "objective_from_trajectory",
    "task_from_scenario",
]

#: FR repulsion acts within this many equivalent radii of an FR's centre (§3.2, see docs).
REPEL_RANGE = 3.0

COMPONENT_NAMES = ("info", "forces", "forbidden", "final_dist_ft", "energy_ft_lbf", "clearance")

# Layout of the kernel's scalar output vector.
_O_FORCES, _O_FR, _O_FR_S, _O_CLEAR, _O_ENERGY, _O_FINAL, _O_CRASHED, _O_CRASH_T, _O_END, \
    _O_NFP, _O_MIN_AGL, _O_LEN, _O_MAX_DT = range(13)
_N_OUT = 13


# ---------------------------------------------------------------------------- tasks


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
    final_tolerance_ft : float
        "Close enough" to the final point for weight adaptation (default 100 ft).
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
    final_tolerance_ft: float = 100.0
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
        if not (self.min_agl_ft >= 0 and self.final_tolerance_ft >= 0
                and self.energy_budget_ft_lbf >= 0):
            raise ValueError("min_agl_ft, final_tolerance_ft and energy_budget_ft_lbf must be >= 0")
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
    scenario : planning.scenario.Scenario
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
        from planning.aircraft import load_aircraft
        from planning.scenario_arrays import LBF_PER_N

        params = load_aircraft(scenario.aircraft.model)
        weight, eff = params.mass * 9.80665 * LBF_PER_N, params.propulsive_efficiency
        if scenario.terrain.method == "file":
            from planning.terrain import make_terrain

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
        final_tolerance_ft=5.0 * scenario.roi.cell_ft,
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


# ---------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Components:
    """The objective's components, reported separately wherever fitness is (SPEC §5, §9)."""

    info: float
    forces: float
    forbidden: float
    final_dist_ft: float
    energy_ft_lbf: float
    clearance: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict keyed by :data:`COMPONENT_NAMES`."""
        return asdict(self)


def fitness_of(components: Components, weights: Weights) -> float:
    """Fitness of SPEC §5 from components and weights.

    ``w_info*CI + w_force*forces - w_forbidden*FR - w_final*dist - w_energy*E - clearance``,
    with ``w_final`` per foot being ``weights.final_per_ft``.
    """
    c = components
    return (weights.info * c.info + weights.force * c.forces - weights.forbidden * c.forbidden
            - weights.final_per_ft * c.final_dist_ft - weights.energy * c.energy_ft_lbf
            - c.clearance)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Everything one evaluation of one UAV path produced. Pickles (it crosses Ray processes).

    Attributes
    ----------
    fitness : float
    components : Components
    forbidden_s : float
        Seconds flown inside FRs.
    dr_collected_ft2 : numpy.ndarray
        ``(K,)`` area of each DR imaged at least once.
    dr_info : numpy.ndarray
        ``(K,)`` CI per DR (sums to ``components.info``).
    dr_entered : numpy.ndarray
        ``(K,)`` bool, the UAV flew over the DR.
    crashed : bool
        AGL went below 0: the path is infeasible.
    crash_t_s : float
        Time of the crash, NaN if none.
    min_agl_ft : float
        Lowest AGL flown (negative at a crash: the AGL of the crash sample).
    n_footprints : int
        Footprints taken.
    path_length_ft : float
        Horizontal length flown (up to the crash).
    trajectory : object or None
        The flown trajectory (kept on request).
    coverage : numpy.ndarray or None
        ``(M,)`` best value per DR cell (kept on request; needed by team evaluation).
    sample_dr, sample_fr : numpy.ndarray or None
        ``(n,)`` int32 DR / FR index under each trajectory sample, -1 outside (with the
        trajectory).
    """

    fitness: float
    components: Components
    forbidden_s: float
    dr_collected_ft2: np.ndarray
    dr_info: np.ndarray
    dr_entered: np.ndarray
    crashed: bool
    crash_t_s: float
    min_agl_ft: float
    n_footprints: int
    path_length_ft: float
    trajectory: object | None = None
    coverage: np.ndarray | None = None
    sample_dr: np.ndarray | None = None
    sample_fr: np.ndarray | None = None

    def lean(self) -> Evaluation:
        """The same evaluation without trajectory, coverage and per-sample regions."""
        return replace(self, trajectory=None, coverage=None, sample_dr=None, sample_fr=None)

    def reweighted(self, weights: Weights) -> Evaluation:
        """The same components under other weights (after adaptation, no re-simulation)."""
        return replace(self, fitness=fitness_of(self.components, weights))


@dataclass(frozen=True, eq=False)
class TeamEvaluation:
    """All UAVs' paths on one shared coverage map (SPEC §1 step 4, §5 multi-UAV).

    Attributes
    ----------
    fitness : float
        Sum over UAVs of their fitness with each UAV's CI replaced by its share of the team
        CI (the cells where it holds the team's best value; ties go to the first UAV).
    info : float
        Team CI: overlap counted once, at its best resolution.
    dr_info, dr_collected_ft2 : numpy.ndarray
        ``(K,)`` per DR on the team map.
    dr_entered : numpy.ndarray
        ``(K,)`` bool, entered by any UAV.
    info_share : numpy.ndarray
        ``(U,)`` each UAV's share of the team CI.
    members : tuple of Evaluation
        Per-UAV evaluations (their own, unshared CI).
    coverage : numpy.ndarray
        ``(M,)`` team map.
    """

    fitness: float
    info: float
    dr_info: np.ndarray
    dr_collected_ft2: np.ndarray
    dr_entered: np.ndarray
    info_share: np.ndarray
    members: tuple[Evaluation, ...]
    coverage: np.ndarray = field(repr=False)


# ---------------------------------------------------------------------------- kernel


@numba.njit(cache=True, nogil=True)
def _objective_kernel(data, col, energy_mode, heights, cell_ft, dr_labels, fr_labels,
                      cell_index, cell_region, row_lo, row_hi, dr_boxes, dr_centers, dr_areas,
                      dr_radius, fr_centers, fr_areas, fr_radius, fr_base, tan_half, ring_w,
                      min_agl, info_dt, order, final_e, final_n, final_alt, force_scale,
                      repel_range, weight_lbf, efficiency, g, coverage, counts, entered,
                      dr_info, out):
    """One pass over the trajectory: CI map, forces, FR penalty, clearance, energy, end.

    ``data`` is ``(n, ncols)``; ``col`` gives the columns of t, east, north, alt, heading and
    (``energy_mode`` 0) cumulative energy or (mode 1) airspeed for §3.4. Writes the scalars
    into ``out`` (layout ``_O_*``); ``coverage``, ``counts``, ``entered`` and ``dr_info`` are
    filled in place.
    """
    c_t = col[0]
    c_e = col[1]
    c_n = col[2]
    c_a = col[3]
    c_h = col[4]
    c_x = col[5]
    ns = data.shape[0]
    rows = dr_labels.shape[0]
    cols = dr_labels.shape[1]
    cell_area = cell_ft * cell_ft
    n_fr = fr_centers.shape[0]
    n_order = order.shape[0]
    forces = 0.0
    fr_pen = 0.0
    fr_s = 0.0
    clear = 0.0
    e_diss = 0.0
    crashed = 0.0
    crash_t = np.nan
    end = ns - 1
    n_fp = 0
    min_agl_seen = 1e300
    length = 0.0
    t_last = 0.0
    e_last = 0.0
    n_last = 0.0
    nxt = 0  # pointer into the assigned order: first DR not yet entered
    t_force = -1e300
    f_now = 0.0
    force_dt = 1.0
    w_over_g = 0.5 * weight_lbf / g
    max_dt = 0.0
    e_prev = 0.0
    pe = 0.0
    pn = 0.0
    if energy_mode == 1 and ns > 0:
        e_prev = weight_lbf * data[0, c_a] + w_over_g * data[0, c_x] * data[0, c_x]
    for q in range(ns):
        tq = data[q, c_t]
        eq = data[q, c_e]
        nq = data[q, c_n]
        aq = data[q, c_a]
        agl = aq - bilinear_height(heights, cell_ft, eq, nq)
        if agl < min_agl_seen:
            min_agl_seen = agl
        if agl < 0.0:  # below the terrain: crash, the path ends here
            crashed = 1.0
            crash_t = tq
            end = q
            break
        dt = data[q + 1, c_t] - tq if q + 1 < ns else 0.0
        if dt > max_dt:
            max_dt = dt
        if q > 0:
            dx = eq - pe
            dy = nq - pn
            length += math.sqrt(dx * dx + dy * dy)
            if energy_mode == 1:  # §3.4: positive increments of potential + kinetic energy
                vq = data[q, c_x]
                e_now = weight_lbf * aq + w_over_g * vq * vq
                if e_now > e_prev:
                    e_diss += (e_now - e_prev) / efficiency
                e_prev = e_now
        pe = eq
        pn = nq
        # Terrain clearance (heavy penalty below min AGL).
        if agl < min_agl:
            clear += (min_agl - agl) * dt
        # Regions under the UAV.
        i = math.floor(nq / cell_ft)
        j = math.floor(eq / cell_ft)
        dl = -1
        fl = -1
        if 0 <= i < rows and 0 <= j < cols:
            dl = dr_labels[i, j]
            fl = fr_labels[i, j]
        if fl >= 0:  # FR penalty (§3.1, Fig. 3): depth times an AGL factor, per second
            fr_pen += fr_base[i, j] * cell_ft * (1.0 + min_agl / max(agl, 1.0)) * dt
            fr_s += dt
        if dl >= 0:
            entered[dl] = True
        if dl < 0 and fl < 0 and dt > 0.0:  # attractive / repellent forces (§3.2)
            if tq - t_force >= force_dt - 1e-9:  # integrand refreshed once per force_dt
                t_force = tq
                while nxt < n_order and entered[order[nxt]]:
                    nxt += 1
                f_now = 0.0
                if nxt < n_order:
                    k = order[nxt]
                    rem = dr_areas[k] - counts[k] * cell_area
                    if rem > 0.0:
                        dx = eq - dr_centers[k, 0]
                        dy = nq - dr_centers[k, 1]
                        f_now += rem / max(math.sqrt(dx * dx + dy * dy), dr_radius[k])
                for m in range(n_fr):  # repulsion, shifted to vanish at repel_range radii
                    dx = eq - fr_centers[m, 0]
                    dy = nq - fr_centers[m, 1]
                    d2 = dx * dx + dy * dy
                    reach = repel_range * fr_radius[m]
                    if d2 < reach * reach:
                        f_now -= fr_areas[m] * (1.0 / max(math.sqrt(d2), fr_radius[m])
                                                - 1.0 / reach)
            forces += force_scale * f_now * dt
        else:
            t_force = -1e300  # re-evaluate on the first sample back outside
        # Collected information (§3.1): footprint at least every info_dt.
        r1 = agl * tan_half[0]
        if q == 0 or _due(tq, eq, nq, t_last, e_last, n_last, r1, info_dt):
            _apply_footprint(eq, nq, data[q, c_h], agl, max(agl, min_agl), tan_half, ring_w,
                             cell_ft, cell_index, cell_region, row_lo, row_hi, dr_boxes,
                             coverage, counts)
            n_fp += 1
            t_last = tq
            e_last = eq
            n_last = nq
    if ns > 0:
        if energy_mode == 0:
            e_diss = data[end, c_x] - data[0, c_x]
        de = data[end, c_e] - final_e
        dn = data[end, c_n] - final_n
        da = data[end, c_a] - final_alt
        out[_O_FINAL] = math.sqrt(de * de + dn * dn + da * da)
    for idx in range(coverage.shape[0]):  # CI per DR = sum of best values * cell area
        dr_info[cell_region[idx]] += coverage[idx]
    for k in range(dr_info.shape[0]):
        dr_info[k] *= cell_area
    out[_O_FORCES] = forces
    out[_O_FR] = fr_pen
    out[_O_FR_S] = fr_s
    out[_O_CLEAR] = clear
    out[_O_ENERGY] = e_diss
    out[_O_CRASHED] = crashed
    out[_O_CRASH_T] = crash_t
    out[_O_END] = end
    out[_O_NFP] = n_fp
    out[_O_MIN_AGL] = min_agl_seen
    out[_O_LEN] = length
    out[_O_MAX_DT] = max_dt


# ---------------------------------------------------------------------------- evaluation


_KERNEL_COLUMNS = ("t_s", "east_ft", "north_ft", "alt_ft", "heading_rad")


def _trajectory_matrix(trajectory) -> tuple[np.ndarray, np.ndarray, int]:
    """``(data, column indices, energy mode)`` for the kernel, copying only if needed.

    A :class:`planning.simulate.Trajectory` (``.data`` + ``.columns``) is passed as is; a
    mapping of columns is stacked into one C-ordered matrix.
    """
    names = getattr(trajectory, "columns", None)
    data = getattr(trajectory, "data", None)
    if isinstance(data, np.ndarray) and data.ndim == 2 and names is not None:
        names = tuple(names)
        missing = [c for c in _KERNEL_COLUMNS if c not in names]
        if missing:
            raise ValueError(f"trajectory has no {missing[0]!r} column")
        if "energy_ft_lbf" in names:
            extra, mode = "energy_ft_lbf", 0
        elif "airspeed_fps" in names:
            extra, mode = "airspeed_fps", 1
        else:
            raise ValueError("trajectory needs an 'energy_ft_lbf' or an 'airspeed_fps' column")
        if data.dtype != np.float64 or not data.flags.c_contiguous:
            data = np.ascontiguousarray(data, dtype=np.float64)
        col = np.array([names.index(c) for c in (*_KERNEL_COLUMNS, extra)], dtype=np.int64)
        return data, col, mode
    stacked = []
    for name in _KERNEL_COLUMNS:
        try:
            stacked.append(np.asarray(trajectory[name], dtype=np.float64))
        except (KeyError, IndexError, ValueError):
            raise ValueError(f"trajectory has no {name!r} column") from None
    mode = -1
    for name, m in (("energy_ft_lbf", 0), ("airspeed_fps", 1)):
        try:
            stacked.append(np.asarray(trajectory[name], dtype=np.float64))
            mode = m
            break
        except (KeyError, IndexError, ValueError):
            continue
    if mode < 0:
        raise ValueError("trajectory needs an 'energy_ft_lbf' or an 'airspeed_fps' column")
    ns = stacked[0].shape
    if len(ns) != 1 or any(c.shape != ns for c in stacked):
        raise ValueError("trajectory columns must be 1-D and of equal length")
    return np.column_stack(stacked), np.arange(6, dtype=np.int64), mode


def objective_from_trajectory(arrays: ScenarioArrays, task: UavTask, weights: Weights,
                              trajectory, *, info_dt_s: float = 1.0,
                              keep_trajectory: bool = False,
                              keep_coverage: bool = False) -> Evaluation:
    """Evaluate the objective on an already flown trajectory (no simulation).

    Parameters
    ----------
    arrays : ScenarioArrays
    task : UavTask
        Supplies the DR order, final point and mission time.
    weights : Weights
    trajectory : Trajectory or mapping
        Anything indexable by column name (``planning.simulate.Trajectory``, a dict of
        arrays, a DataFrame) with ``t_s, east_ft, north_ft, alt_ft, heading_rad`` (course) and
        either ``energy_ft_lbf`` (cumulative, §3.4) or ``airspeed_fps``; ``(n,)`` each,
        sampled at least once per second.
    info_dt_s : float
        Longest time between footprints, in (0, 1].
    keep_trajectory : bool
        Keep the trajectory and the per-sample region indices in the result.
    keep_coverage : bool
        Keep the ``(M,)`` DR-cell map (team evaluation needs it).

    Returns
    -------
    Evaluation

    Raises
    ------
    ValueError
        If a column is missing or of the wrong length, there are no samples, or
        ``info_dt_s`` is out of range.

    Notes
    -----
    The accumulation is jit-compiled by Numba (one pass over the samples).
    """
    if not 0.0 < info_dt_s <= 1.0:
        raise ValueError(
            f"info_dt_s: must be in (0, 1] (at least one footprint per second), got {info_dt_s}")
    data, col, mode = _trajectory_matrix(trajectory)
    ns = data.shape[0]
    if ns == 0:
        raise ValueError("trajectory has no samples")
    coverage = np.zeros(arrays.n_dr_cells)
    counts = np.zeros(arrays.n_dr, dtype=np.int64)
    entered = np.zeros(arrays.n_dr, dtype=np.bool_)
    dr_info = np.zeros(arrays.n_dr)
    out = np.zeros(_N_OUT)
    order = np.asarray(task.dr_order, dtype=np.int64)
    if order.size and order.max() >= arrays.n_dr:
        raise ValueError(f"dr_order {task.dr_order} refers to a DR beyond the {arrays.n_dr} DRs")
    fe, fn, fa = task.final
    _objective_kernel(
        data, col, mode, arrays.heights_ft, arrays.cell_ft, arrays.dr_labels, arrays.fr_labels,
        arrays.dr_cell_index, arrays.dr_cell_region, arrays.dr_row_lo, arrays.dr_row_hi,
        arrays.dr_boxes, arrays.dr_centers, arrays.dr_areas_ft2, arrays.dr_radius_ft,
        arrays.fr_centers, arrays.fr_areas_ft2, arrays.fr_radius_ft, arrays.fr_penalty_base,
        arrays.tan_half, arrays.ring_weights, arrays.min_agl_ft, float(info_dt_s), order,
        fe, fn, fa, arrays.force_scale, REPEL_RANGE, arrays.weight_lbf,
        arrays.propulsive_efficiency, G_FPS2, coverage, counts, entered, dr_info, out,
    )
    if out[_O_MAX_DT] > 1.0 + 1e-9:
        raise ValueError(f"trajectory samples {out[_O_MAX_DT]:.3g} s apart; the objective needs "
                         "at least one sample per second (SPEC §4)")
    ci = float(dr_info.sum())
    collected = counts * arrays.cell_area_ft2
    crashed = bool(out[_O_CRASHED])
    clearance = arrays.clearance_rate * out[_O_CLEAR]
    if crashed:
        t_end = float(data[-1, col[0]])
        left = max(0.0, max(task.mission_time_s, t_end) - out[_O_CRASH_T])
        clearance += arrays.crash_penalty + arrays.crash_rate * left
    comps = Components(info=ci, forces=float(out[_O_FORCES]), forbidden=float(out[_O_FR]),
                       final_dist_ft=float(out[_O_FINAL]), energy_ft_lbf=float(out[_O_ENERGY]),
                       clearance=float(clearance))
    sample_dr = sample_fr = None
    if keep_trajectory:
        sample_dr, sample_fr = _sample_regions(arrays, data[:, col[1]], data[:, col[2]])
    return Evaluation(
        fitness=fitness_of(comps, weights),
        components=comps,
        forbidden_s=float(out[_O_FR_S]),
        dr_collected_ft2=collected,
        dr_info=dr_info,
        dr_entered=entered,
        crashed=crashed,
        crash_t_s=float(out[_O_CRASH_T]),
        min_agl_ft=float(out[_O_MIN_AGL]),
        n_footprints=int(out[_O_NFP]),
        path_length_ft=float(out[_O_LEN]),
        trajectory=trajectory if keep_trajectory else None,
        coverage=coverage if keep_coverage else None,
        sample_dr=sample_dr,
        sample_fr=sample_fr,
    )


def _sample_regions(arrays: ScenarioArrays, east, north) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = arrays.shape
    i = np.floor(np.asarray(north) / arrays.cell_ft).astype(np.int64)
    j = np.floor(np.asarray(east) / arrays.cell_ft).astype(np.int64)
    ok = (i >= 0) & (i < rows) & (j >= 0) & (j < cols)
    dr = np.full(i.shape, -1, dtype=np.int32)
    fr = np.full(i.shape, -1, dtype=np.int32)
    dr[ok] = arrays.dr_labels[i[ok], j[ok]]
    fr[ok] = arrays.fr_labels[i[ok], j[ok]]
    return dr, fr


def default_weights(arrays: ScenarioArrays) -> Weights:
    """The spec's initial weights (SPEC §3 defaults, final point "auto") for ``arrays``."""
    return Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)


def default_model(arrays: ScenarioArrays):
    """The cached closed-loop model of the scenario's aircraft ([2/8])."""
    from planning.aircraft import load_aircraft
    from planning.autopilot import closed_loop_model

    return closed_loop_model(load_aircraft(arrays.aircraft_model))


def fly(model, task: UavTask, commands, *, sample_dt_s: float = 0.1):
    """Fly ``commands`` from the task's start state with the [2/8] simulator."""
    from planning.simulate import simulate

    c = Commands.of(commands)
    e, n, a = task.start
    return simulate(model, east_ft=e, north_ft=n, alt_ft=a, heading_rad=task.start_heading_rad,
                    airspeed_fps=task.start_airspeed_fps, heading_cmd_rad=c.heading_cmd_rad,
                    airspeed_cmd_fps=c.airspeed_cmd_fps, alt_cmd_ft=c.alt_cmd_ft,
                    sample_dt_s=sample_dt_s)


def evaluate(arrays: ScenarioArrays, uav: UavTask, commands, weights: Weights | None = None,
             *, model=None, info_dt_s: float = 1.0, keep_trajectory: bool = False,
             keep_coverage: bool = False) -> Evaluation:
    """Fly the commands with the simulator and evaluate the objective on the trajectory.

    Parameters
    ----------
    arrays : ScenarioArrays
    uav : UavTask
    commands : Commands or compatible
        See :meth:`Commands.of`.
    weights : Weights, optional
        Default: :func:`default_weights` (the spec's initial weights).
    model : ClosedLoopModel, optional
        Default: the cached model of ``arrays.aircraft_model``.
    info_dt_s, keep_trajectory, keep_coverage
        As in :func:`objective_from_trajectory`.

    Returns
    -------
    Evaluation
        A diverged simulation is evaluated up to its last sample and flagged ``crashed``.

    Raises
    ------
    ValueError
        If the commands are malformed or outside the aircraft's trimmed envelope (from the
        simulator).
    """
    model = default_model(arrays) if model is None else model
    weights = default_weights(arrays) if weights is None else weights
    traj = fly(model, uav, commands)
    ev = objective_from_trajectory(arrays, uav, weights, traj, info_dt_s=info_dt_s,
                                   keep_trajectory=keep_trajectory, keep_coverage=keep_coverage)
    return _flag_divergence(ev, traj, arrays, weights, uav)


class Evaluator:
    """Hot-loop evaluation with a reused trajectory buffer (what evaluator actors hold).

    Same results as :func:`evaluate`; the simulator writes into one preallocated buffer
    (``planning.simulate.simulate(..., out=)``) instead of a fresh array per call. One
    evaluator per thread (the buffer is shared between calls); pickles without its buffer.

    Parameters
    ----------
    arrays : ScenarioArrays
    model : ClosedLoopModel, optional
        Default: the cached model of ``arrays.aircraft_model``.
    sample_dt_s : float
        Trajectory sampling (0.1 s, the ``paths`` table's rate).
    """

    def __init__(self, arrays: ScenarioArrays, model=None, *, sample_dt_s: float = 0.1):
        self.arrays = arrays
        self.model = model
        self.sample_dt_s = sample_dt_s
        self._buffer: np.ndarray | None = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_buffer"] = None
        return state

    def fly(self, task: UavTask, commands, *, copy: bool = True):
        """Fly the commands; ``copy=False`` returns a view of the reused buffer."""
        from planning.simulate import COLUMNS, DEFAULT_STEPS_PER_SECOND, Trajectory, simulate

        if self.model is None:
            self.model = default_model(self.arrays)
        c = Commands.of(commands)
        sps = DEFAULT_STEPS_PER_SECOND
        n_rows = c.heading_cmd_rad.size * sps // round(self.sample_dt_s * sps) + 1
        if self._buffer is None or self._buffer.shape[0] < n_rows:
            self._buffer = np.empty((n_rows, len(COLUMNS)))
        e, n, a = task.start
        traj = simulate(self.model, east_ft=e, north_ft=n, alt_ft=a,
                        heading_rad=task.start_heading_rad,
                        airspeed_fps=task.start_airspeed_fps,
                        heading_cmd_rad=c.heading_cmd_rad, airspeed_cmd_fps=c.airspeed_cmd_fps,
                        alt_cmd_ft=c.alt_cmd_ft, sample_dt_s=self.sample_dt_s,
                        steps_per_second=sps, out=self._buffer)
        if not copy:
            return traj
        return Trajectory(traj.data.copy(), COLUMNS, traj.status, traj.dt_s)

    def evaluate(self, task: UavTask, commands, weights: Weights, *, info_dt_s: float = 1.0,
                 keep_trajectory: bool = False, keep_coverage: bool = False) -> Evaluation:
        """Fly and evaluate, as :func:`evaluate`."""
        traj = self.fly(task, commands, copy=keep_trajectory)
        ev = objective_from_trajectory(self.arrays, task, weights, traj, info_dt_s=info_dt_s,
                                       keep_trajectory=keep_trajectory,
                                       keep_coverage=keep_coverage)
        return _flag_divergence(ev, traj, self.arrays, weights, task)


def _flag_divergence(ev: Evaluation, traj, arrays: ScenarioArrays, weights: Weights,
                     task: UavTask) -> Evaluation:
    """A diverged simulation counts as a crash at its last sample."""
    if getattr(traj, "diverged", False) and not ev.crashed:
        t_end = float(traj["t_s"][-1]) if len(traj) else 0.0
        penalty = arrays.crash_penalty + arrays.crash_rate * max(0.0, task.mission_time_s - t_end)
        comps = replace(ev.components, clearance=ev.components.clearance + penalty)
        ev = replace(ev, components=comps, crashed=True, crash_t_s=t_end,
                     fitness=fitness_of(comps, weights))
    return ev


def combine_team(arrays: ScenarioArrays, evaluations: Sequence[Evaluation],
                 weights: Weights | Sequence[Weights]) -> TeamEvaluation:
    """Merge per-UAV evaluations (made with ``keep_coverage=True``) on one shared map.

    Parameters
    ----------
    arrays : ScenarioArrays
    evaluations : sequence of Evaluation
        One per UAV, each with its coverage map.
    weights : Weights or sequence of Weights
        One for all UAVs or one per UAV.

    Returns
    -------
    TeamEvaluation

    Raises
    ------
    ValueError
        If an evaluation has no coverage map.
    """
    evals = tuple(evaluations)
    if not evals or any(ev.coverage is None for ev in evals):
        raise ValueError("team evaluation needs each UAV's coverage map (keep_coverage=True)")
    ws = [weights] * len(evals) if isinstance(weights, Weights) else list(weights)
    if len(ws) != len(evals):
        raise ValueError("one Weights for all UAVs or one per UAV")
    team = team_coverage(ev.coverage for ev in evals)
    info, dr_info, collected = coverage_info(arrays, team)
    stack = np.stack([ev.coverage for ev in evals])
    owner = np.argmax(stack, axis=0)  # first UAV holding the best value
    share = np.bincount(owner, weights=team, minlength=len(evals)) * arrays.cell_area_ft2
    fitness = 0.0
    for ev, w, s in zip(evals, ws, share, strict=True):
        fitness += fitness_of(replace(ev.components, info=float(s)), w)
    entered = np.logical_or.reduce([ev.dr_entered for ev in evals])
    return TeamEvaluation(fitness=float(fitness), info=info, dr_info=dr_info,
                          dr_collected_ft2=collected, dr_entered=entered, info_share=share,
                          members=tuple(ev.lean() for ev in evals), coverage=team)


def evaluate_team(arrays: ScenarioArrays, tasks: Sequence[UavTask], commands: Sequence,
                  weights: Weights | Sequence[Weights], *, model=None,
                  info_dt_s: float = 1.0) -> TeamEvaluation:
    """Fly every UAV's commands and evaluate the team on one shared coverage map.

    Parameters
    ----------
    arrays : ScenarioArrays
    tasks : sequence of UavTask
    commands : sequence
        One command set per task.
    weights : Weights or sequence of Weights
    model : ClosedLoopModel, optional
    info_dt_s : float

    Returns
    -------
    TeamEvaluation
    """
    if len(tasks) != len(commands):
        raise ValueError("one command set per task")
    ws = [weights] * len(tasks) if isinstance(weights, Weights) else list(weights)
    evals = [evaluate(arrays, t, c, w, model=model, info_dt_s=info_dt_s, keep_coverage=True)
             for t, c, w in zip(tasks, commands, ws, strict=True)]
    return combine_team(arrays, evals, ws)
