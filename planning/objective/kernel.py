"""The objective's one-pass kernel over a flown trajectory (§3, SPEC §5).

For one UAV, one numba pass over the trajectory samples accumulates every component:

``info`` — collected information CI (§3.1, eq. 4 per cell with SPEC §5's ``tan``
    footprint; :mod:`planning.objective.information`), ft.
``forces`` — attractive minus repellent forces (§3.2) while outside every region,
    integrated over time and scaled to CI units::

        forces = force_scale * ∫ [A_rem(next) / max(d_next, rho_next)
                                  - Σ_j A_j * (1 / max(d_j, rho_j) - 1 / (R * rho_j))+] dt

    ``next`` is the first DR of the assigned order not yet *visited* (SPEC §5: at least
    :data:`~planning.objective.task.VISIT_S` seconds of ground track inside it in a row),
    ``A_rem`` its area not yet collected (it shrinks as its cells are imaged, so an imaged
    DR stops attracting), ``d`` the horizontal distance to a region's centre,
    ``rho = sqrt(A / pi)`` its equivalent radius (no blow-up near a centre), ``j`` runs over
    the FRs within ``R = REPEL_RANGE`` equivalent radii (the repulsion is shifted to vanish
    there, so far FRs add no constant offset). The integrand is refreshed once per second and
    held in between.
``forbidden`` — FR penalty (§3.1, Fig. 3) inside the FRs grown by ``regions.fr_margin_ft``
    (the raster of :func:`planning.world.regions.grown_forbidden`)::

        FR = ∫_{inside FRs} depth_cells * cell_ft * (1 + min_agl / max(agl, 1 ft)) dt   [ft·s]

    ``depth`` is the taxicab distance transform of [1/8] (1 on the border cells); the AGL
    factor is 2 at ``min_agl``, grows without bound as the UAV descends and tends to 1 high
    up. Flight outside the region of interest shrunk by ``roi.edge_margin_ft`` counts the
    same way (SPEC §5), with ``depth`` the number of cells beyond that (east and north added,
    taxicab) — except near the path's own start and final points, which may lie on the edge.
``final_dist_ft`` — 3-D distance from the path's end (or crash point) to the final point
    (§3.3).
``energy_ft_lbf`` — dissipated energy (§3.4): the trajectory's cumulative
    ``energy_ft_lbf`` column if present, else the positive increments of
    ``W*alt + W V²/(2 g)`` divided by the propulsive efficiency.
``clearance`` — ``clearance_rate * ∫ max(0, min_agl - agl) dt``, plus, on a crash
    (AGL < 0, the path is infeasible), ``crash_penalty + crash_rate * seconds left``; the
    accumulation of every component stops at the crash sample.

Time integrals use the trajectory's own samples (left rectangle rule: sample ``i`` stands
for ``[t_i, t_{i+1})``), so they do not depend on the sampling rate; footprints are taken at
least once per second (:func:`planning.objective.information.footprint_samples`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from planning.objective.evaluation import Components, Evaluation
from planning.objective.information import _apply_footprint, _due, _new_ahead
from planning.objective.task import VISIT_S, UavTask
from planning.objective.weights import Weights
from planning.world.arrays import EDGE_EXEMPT_MARGINS, G_FPS2, ScenarioArrays
from planning.world.terrain import bilinear_height

__all__ = ["REPEL_RANGE", "objective_from_trajectory", "sample_regions"]

#: FR repulsion acts within this many equivalent radii of an FR's centre (§3.2, see docs).
REPEL_RANGE = 3.0

# Layout of the kernel's scalar output vector.
(_O_FORCES, _O_FR, _O_FR_S, _O_ROI_S, _O_CLEAR, _O_ENERGY, _O_FINAL, _O_FINAL_H, _O_FINAL_A,
 _O_CRASHED, _O_CRASH_T, _O_END, _O_NFP, _O_MIN_AGL, _O_LEN, _O_MAX_DT, _O_OVER_DR,
 _O_OVER_NEW) = range(18)
_N_OUT = 18


@numba.njit(cache=True, nogil=True, inline="always")
def _cells_beyond(x, size, cell_ft):
    """Cells between ``x`` and the interval ``[0, size]`` (0 inside, 1 just beyond an edge)."""
    if x < 0.0:
        return math.floor(-x / cell_ft) + 1.0
    if x > size:
        return math.floor((x - size) / cell_ft) + 1.0
    return 0.0


class _KernelScene(NamedTuple):
    """What :func:`_objective_kernel` reads of the scenario (one per evaluation, no copies).

    Rasters (``heights``, ``dr_labels``, ``fr_labels``, cell maps and row spans of the
    :class:`~planning.world.arrays.ScenarioArrays`), per-region geometry (boxes, centres,
    areas, equivalent radii, the FR penalty base), the footprint rings (``tan_half``,
    ``ring_w``), ``min_agl`` [ft], the force scale, the aircraft's weight [lbf] and
    propulsive efficiency, ``g`` [ft/s^2] and the ROI edge margin ``edge_m`` [ft].
    """

    heights: np.ndarray
    cell_ft: float
    dr_labels: np.ndarray
    fr_labels: np.ndarray
    cell_index: np.ndarray
    cell_region: np.ndarray
    row_lo: np.ndarray
    row_hi: np.ndarray
    dr_boxes: np.ndarray
    dr_centers: np.ndarray
    dr_areas: np.ndarray
    dr_radius: np.ndarray
    fr_centers: np.ndarray
    fr_areas: np.ndarray
    fr_radius: np.ndarray
    fr_base: np.ndarray
    tan_half: np.ndarray
    ring_w: np.ndarray
    min_agl: float
    force_scale: float
    weight_lbf: float
    efficiency: float
    g: float
    edge_m: float


class _KernelMission(NamedTuple):
    """What :func:`_objective_kernel` reads of the UAV's task.

    ``info_dt`` [s] between footprints, ``visit_s`` [s] inside a DR that make a visit, the
    assigned DR ``order``, the final point (``final_e``, ``final_n``, ``final_alt``) [ft], the
    repulsion range (in equivalent radii) and the ROI-edge ``exempt`` discs of start and end.
    """

    info_dt: float
    visit_s: float
    order: np.ndarray
    final_e: float
    final_n: float
    final_alt: float
    repel_range: float
    exempt: np.ndarray


class _KernelWork(NamedTuple):
    """What :func:`_objective_kernel` fills in place.

    The coverage map and its counts, the visited flags, seconds inside each DR, information
    per DR and the scalars ``out``.
    """

    coverage: np.ndarray
    counts: np.ndarray
    visited: np.ndarray
    inside_s: np.ndarray
    dr_info: np.ndarray
    out: np.ndarray


@numba.njit(cache=True, nogil=True)
def _objective_kernel(data, col, energy_mode, scene, mission, work):
    """One pass over the trajectory: CI map, forces, FR/ROI penalty, clearance, energy, end.

    ``data`` is ``(n, ncols)``; ``col`` gives the columns of t, east, north, alt, heading and
    (``energy_mode`` 0) cumulative energy or (mode 1) airspeed for §3.4. ``scene``
    (:class:`_KernelScene`) and ``mission`` (:class:`_KernelMission`) are read; ``work``
    (:class:`_KernelWork`) is written: the scalars into ``out`` (layout ``_O_*``), and
    ``coverage``, ``counts``, ``visited``, ``inside_s`` and ``dr_info`` in place.
    """
    heights = scene.heights
    cell_ft = scene.cell_ft
    dr_labels = scene.dr_labels
    fr_labels = scene.fr_labels
    cell_index = scene.cell_index
    cell_region = scene.cell_region
    row_lo = scene.row_lo
    row_hi = scene.row_hi
    dr_boxes = scene.dr_boxes
    dr_centers = scene.dr_centers
    dr_areas = scene.dr_areas
    dr_radius = scene.dr_radius
    fr_centers = scene.fr_centers
    fr_areas = scene.fr_areas
    fr_radius = scene.fr_radius
    fr_base = scene.fr_base
    tan_half = scene.tan_half
    ring_w = scene.ring_w
    min_agl = scene.min_agl
    force_scale = scene.force_scale
    weight_lbf = scene.weight_lbf
    efficiency = scene.efficiency
    g = scene.g
    edge_m = scene.edge_m
    info_dt = mission.info_dt
    visit_s = mission.visit_s
    order = mission.order
    final_e = mission.final_e
    final_n = mission.final_n
    final_alt = mission.final_alt
    repel_range = mission.repel_range
    exempt = mission.exempt
    coverage = work.coverage
    counts = work.counts
    visited = work.visited
    inside_s = work.inside_s
    dr_info = work.dr_info
    out = work.out
    c_t = col[0]
    c_e = col[1]
    c_n = col[2]
    c_a = col[3]
    c_h = col[4]
    c_x = col[5]
    ns = data.shape[0]
    rows = dr_labels.shape[0]
    cols = dr_labels.shape[1]
    width = cols * cell_ft
    height = rows * cell_ft
    cell_area = cell_ft * cell_ft
    n_fr = fr_centers.shape[0]
    n_order = order.shape[0]
    forces = 0.0
    fr_pen = 0.0
    fr_s = 0.0
    roi_s = 0.0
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
    nxt = 0  # pointer into the assigned order: first DR not yet visited
    stay_dr = -1  # DR under the previous sample and how long the UAV has been in it
    stay_s = 0.0
    t_force = -1e300
    f_now = 0.0
    force_dt = 1.0
    w_over_g = 0.5 * weight_lbf / g
    max_dt = 0.0
    over_dr = 0.0
    over_new = 0.0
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
        agl_factor = 1.0 + min_agl / max(agl, 1.0)
        # Regions under the UAV.
        i = math.floor(nq / cell_ft)
        j = math.floor(eq / cell_ft)
        dl = -1
        fl = -1
        if 0 <= i < rows and 0 <= j < cols:
            dl = dr_labels[i, j]
            fl = fr_labels[i, j]
        if fl >= 0:  # FR penalty (§3.1, Fig. 3): depth times an AGL factor, per second
            fr_pen += fr_base[i, j] * cell_ft * agl_factor * dt
            fr_s += dt
        beyond = (_cells_beyond(eq - edge_m, width - 2.0 * edge_m, cell_ft)
                  + _cells_beyond(nq - edge_m, height - 2.0 * edge_m, cell_ft))
        if beyond > 0.0 and edge_m > 0.0:  # the edge strip is crossed near start and final
            for z in range(exempt.shape[0]):
                dx = eq - exempt[z, 0]
                dy = nq - exempt[z, 1]
                if dx * dx + dy * dy <= exempt[z, 2] * exempt[z, 2]:
                    beyond = 0.0
                    break
        if beyond > 0.0:  # outside the ROI (less its edge margin) counts like an FR (SPEC §5)
            fr_pen += beyond * cell_ft * agl_factor * dt
            roi_s += dt
        if dl >= 0:  # visited: one stay of at least visit_s seconds (SPEC §5)
            inside_s[dl] += dt
            # over new DR area (SPEC §11): the inner ring's leading edge sweeps cells holding
            # less than it would give them from here
            over_dr += dt
            if _new_ahead(eq, nq, data[q, c_h], agl, min_agl, ring_w[0], tan_half[0], cell_ft,
                          cell_index, coverage):
                over_new += dt
            if dl != stay_dr:
                stay_dr = dl
                stay_s = 0.0
            stay_s += dt
            if stay_s >= visit_s - 1e-9:
                visited[dl] = True
        else:
            stay_dr = -1
        if dl < 0 and fl < 0 and dt > 0.0:  # attractive / repellent forces (§3.2)
            if tq - t_force >= force_dt - 1e-9:  # integrand refreshed once per force_dt
                t_force = tq
                while nxt < n_order and visited[order[nxt]]:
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
        out[_O_FINAL_H] = math.sqrt(de * de + dn * dn)
        out[_O_FINAL_A] = abs(da)
    for idx in range(coverage.shape[0]):  # CI per DR = sum of best values * cell area
        dr_info[cell_region[idx]] += coverage[idx]
    for k in range(dr_info.shape[0]):
        dr_info[k] *= cell_area
    out[_O_FORCES] = forces
    out[_O_FR] = fr_pen
    out[_O_FR_S] = fr_s
    out[_O_ROI_S] = roi_s
    out[_O_CLEAR] = clear
    out[_O_ENERGY] = e_diss
    out[_O_CRASHED] = crashed
    out[_O_CRASH_T] = crash_t
    out[_O_END] = end
    out[_O_NFP] = n_fp
    out[_O_MIN_AGL] = min_agl_seen
    out[_O_LEN] = length
    out[_O_MAX_DT] = max_dt
    out[_O_OVER_DR] = over_dr
    out[_O_OVER_NEW] = over_new


_KERNEL_COLUMNS = ("t_s", "east_ft", "north_ft", "alt_ft", "heading_rad")
#: The footprint's orientation: the body's direction through the air when the trajectory has
#: it (the camera is fixed to the airframe, which crabs into a cross wind; SPEC §13), else the
#: course. In still air the two columns are equal.
_FOOTPRINT_COLUMN = "air_course_rad"


def _kernel_columns(names) -> tuple[str, ...]:
    if _FOOTPRINT_COLUMN in names:
        return (*_KERNEL_COLUMNS[:4], _FOOTPRINT_COLUMN)
    return _KERNEL_COLUMNS


def _kernel_scene(arrays: ScenarioArrays) -> _KernelScene:
    """The :class:`_KernelScene` of a scenario (views of its arrays, no copies)."""
    return _KernelScene(
        arrays.heights_ft, arrays.cell_ft, arrays.dr_labels, arrays.fr_labels,
        arrays.dr_cell_index, arrays.dr_cell_region, arrays.dr_row_lo, arrays.dr_row_hi,
        arrays.dr_boxes, arrays.dr_centers, arrays.dr_areas_ft2, arrays.dr_radius_ft,
        arrays.fr_centers, arrays.fr_areas_ft2, arrays.fr_radius_ft, arrays.fr_penalty_base,
        arrays.tan_half, arrays.ring_weights, arrays.min_agl_ft, arrays.force_scale,
        arrays.weight_lbf, arrays.propulsive_efficiency, G_FPS2, float(arrays.edge_margin_ft))


def _edge_exemptions(arrays: ScenarioArrays, task: UavTask) -> np.ndarray:
    """``(2, 3)`` discs ``(east, north, radius)`` around the task's start and final point.

    A path may cross the ROI's edge strip there (its start or end may lie on the edge):
    within :data:`~planning.world.arrays.EDGE_EXEMPT_MARGINS` margins of them.
    """
    r = EDGE_EXEMPT_MARGINS * float(arrays.edge_margin_ft)
    return np.array([[task.start[0], task.start[1], r], [task.final[0], task.final[1], r]],
                    dtype=np.float64)


def _trajectory_matrix(trajectory) -> tuple[np.ndarray, np.ndarray, int]:
    """``(data, column indices, energy mode)`` for the kernel, copying only if needed.

    A :class:`planning.flight.simulator.Trajectory` (``.data`` + ``.columns``) is passed as is; a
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
        col = np.array([names.index(c) for c in (*_kernel_columns(names), extra)],
                       dtype=np.int64)
        return data, col, mode
    stacked = []
    keys = getattr(trajectory, "keys", None)
    wanted = _kernel_columns(set(keys())) if callable(keys) else _KERNEL_COLUMNS
    for name in wanted:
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
                              keep_coverage: bool = False,
                              base_coverage: np.ndarray | None = None) -> Evaluation:
    """Evaluate the objective on an already flown trajectory (no simulation).

    Parameters
    ----------
    arrays : ScenarioArrays
    task : UavTask
        Supplies the DR order, final point and mission time.
    weights : Weights
    trajectory : Trajectory or mapping
        Anything indexable by column name (``planning.flight.simulator.Trajectory``, a dict of
        arrays, a DataFrame) with ``t_s, east_ft, north_ft, alt_ft, heading_rad`` (course) and
        either ``energy_ft_lbf`` (cumulative, §3.4) or ``airspeed_fps``; ``(n,)`` each,
        sampled at least once per second. The footprints are aligned with
        ``air_course_rad`` (the direction through the air) where the trajectory has it,
        else with the course.
    info_dt_s : float
        Longest time between footprints, in (0, 1].
    keep_trajectory : bool
        Keep the trajectory and the per-sample region indices in the result.
    keep_coverage : bool
        Keep the ``(M,)`` DR-cell map (team evaluation needs it).
    base_coverage : numpy.ndarray, optional
        ``(M,)`` the team map of the other UAVs' plans (team-aware information, SPEC §11): the
        path's map starts from it, so CI counts only what the path adds to it — a cell another
        UAV imaged better is worth nothing, one it imaged worse is worth the improvement —
        and a DR's collected area (the attraction of §3.2, ``dr_collected_ft2``) includes what
        the team imaged. Visits are the path's own.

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
    if base_coverage is None:
        coverage = np.zeros(arrays.n_dr_cells)
        counts = np.zeros(arrays.n_dr, dtype=np.int64)
    else:
        coverage = np.array(base_coverage, dtype=np.float64)
        if coverage.shape != (arrays.n_dr_cells,):
            raise ValueError("base_coverage must hold one value per DR cell")
        counts = np.bincount(arrays.dr_cell_region[coverage > 0],
                             minlength=arrays.n_dr).astype(np.int64)
    visited = np.zeros(arrays.n_dr, dtype=np.bool_)
    inside_s = np.zeros(arrays.n_dr)
    dr_info = np.zeros(arrays.n_dr)
    out = np.zeros(_N_OUT)
    order = np.asarray(task.dr_order, dtype=np.int64)
    if order.size and order.max() >= arrays.n_dr:
        raise ValueError(f"dr_order {task.dr_order} refers to a DR beyond the {arrays.n_dr} DRs")
    fe, fn, fa = task.final
    scene = _kernel_scene(arrays)
    mission = _KernelMission(float(info_dt_s), VISIT_S, order, fe, fn, fa, REPEL_RANGE,
                             _edge_exemptions(arrays, task))
    _objective_kernel(data, col, mode, scene, mission,
                      _KernelWork(coverage, counts, visited, inside_s, dr_info, out))
    if base_coverage is not None:  # CI = what the path adds to the team's map
        base_info = np.bincount(arrays.dr_cell_region, weights=base_coverage,
                                minlength=arrays.n_dr) * arrays.cell_area_ft2
        dr_info = np.maximum(dr_info - base_info, 0.0)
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
        sample_dr, sample_fr = sample_regions(arrays, data[:, col[1]], data[:, col[2]])
    return Evaluation(
        fitness=weights.fitness(comps),
        components=comps,
        forbidden_s=float(out[_O_FR_S]),
        outside_roi_s=float(out[_O_ROI_S]),
        final_horizontal_ft=float(out[_O_FINAL_H]),
        final_alt_error_ft=float(out[_O_FINAL_A]),
        dr_collected_ft2=collected,
        dr_info=dr_info,
        dr_visited=visited,
        dr_inside_s=inside_s,
        crashed=crashed,
        crash_t_s=float(out[_O_CRASH_T]),
        min_agl_ft=float(out[_O_MIN_AGL]),
        n_footprints=int(out[_O_NFP]),
        path_length_ft=float(out[_O_LEN]),
        over_dr_s=float(out[_O_OVER_DR]),
        over_new_dr_s=float(out[_O_OVER_NEW]),
        trajectory=trajectory if keep_trajectory else None,
        coverage=coverage if keep_coverage else None,
        sample_dr=sample_dr,
        sample_fr=sample_fr,
    )


def sample_regions(arrays: ScenarioArrays, east, north) -> tuple[np.ndarray, np.ndarray]:
    """DR and FR index under each ``(east, north)`` (``-1`` outside), ``int32`` arrays."""
    rows, cols = arrays.shape
    i = np.floor(np.asarray(north) / arrays.cell_ft).astype(np.int64)
    j = np.floor(np.asarray(east) / arrays.cell_ft).astype(np.int64)
    ok = (i >= 0) & (i < rows) & (j >= 0) & (j < cols)
    dr = np.full(i.shape, -1, dtype=np.int32)
    fr = np.full(i.shape, -1, dtype=np.int32)
    dr[ok] = arrays.dr_labels[i[ok], j[ok]]
    fr[ok] = arrays.fr_labels[i[ok], j[ok]]
    return dr, fr
