"""The seconds ledger (SPEC §15): where every second of a UAV's mission goes.

Over DR area not yet imaged, a UAV gathers information at a rate set by its airspeed alone
(SPEC §11); every other second is spent on something else. The ledger puts each second of a
UAV's mission into exactly one of five classes, tested in this order (the first that holds):

``new_dr``
    The ground track is over a DR and the inner ring's leading edge sweeps DR area nobody has
    yet imaged at the value this UAV could give it from here: the cell ``r1 + cell_ft`` ahead
    along the footprint heading holds less than the inner ring's ``ring_w1 / max(agl,
    min_agl)`` on the **team map at that moment** — the same test as ``over_new_dr_s``
    (:func:`planning.objective.information._new_ahead`), applied to the team's map instead of
    the UAV's own. (The cell *under* the UAV is always inside its own last footprint's inner
    ring, footprints being at most ``r1`` and 1 s apart, so it cannot tell a first pass from a
    second one.) The last ``r1 + cell_ft`` of a pass, when the cell ahead is outside the DR,
    image nothing new on the track: ``reimaged_dr``.
``turn``
    The course turns faster than half the UAV's maximum turn rate at its airspeed (the
    saturated rate of the calibrated :class:`~planning.paths.final.kinematics.TurnModel`),
    and the second is not ``new_dr``: a turn that still images new area counts as new.
``reimaged_dr``
    Over a DR cell (not turning) that is already held at an equal or better value.
``transit``
    Outside every DR, not turning, and closing on where the UAV goes next at at least half
    its speed (the course within 60° of the direction to the goal): the goal is the centre
    of the first DR of its assigned order not yet *visited* (SPEC §5: at least
    :data:`~planning.objective.task.VISIT_S` s inside it in a row; the kernel's attraction
    pointer), or the final point once every assigned DR is visited — until the UAV is within
    the final-point tolerance of it.
``other``
    The rest: straight flight away from the goal, gentle curves that are not on the way,
    time near the final point, and the seconds after a crash or after the trajectory's end
    up to the mission time.

**The team's map and "anyone".** The team's map evolves in time: all UAVs' trajectory
samples are taken in the order of time, and at equal times in the team's (scenario) order,
so UAV 1's footprint at ``t`` is applied before UAV 2 asks at ``t``. A sample is judged
*before* its own footprint is applied, exactly as in the objective's kernel. So area counts
as new for the first UAV to sweep it (at that value), whoever that is in the team's order,
and a later pass over it — by the same UAV or another — is re-imaging. (Two UAVs flying the
same line less than about ``r1 / V`` apart in time both count the leading edge as new: their
footprints, a second apart, leave the cell ahead of the second one open. A formation that
close does not occur in a plan.) For one UAV alone, ``new_dr`` equals the summary's
``over_new_dr_s`` exactly; in a team it is at most that.

Time integrals are the objective's: sample ``i`` stands for ``[t_i, t_{i+1})`` (the last for
none), the turn rate of ``[t_i, t_{i+1})`` is the wrapped course difference over that
interval. The five classes add up to the mission's seconds,
``max(mission_time_s, t_last - t_0)``.

The per-DR ledger (:class:`DrLedger`): per DR (a part ``DRk.p`` of a shared DR is a DR of
its own in the scenario arrays, SPEC §11) the information the team gathered there (on the
final team map, the same map as the summary's team CI), its cap — every cell at its best
value, ``cell_area · w_1 / max(min_agl, 1 ft)``, the per-DR share of the bound's cap
``ScenarioArrays.max_info`` —, the seconds any UAV spent over it and the new seconds.

The team pass is one numba loop (:func:`_team_pass`) over the objective's own helpers
(the footprint rule, its schedule, the improvable test, the terrain height); the rest is
numpy. No Ray.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numba
import numpy as np

from planning.objective.information import (
    _apply_footprint,
    _due,
    _new_ahead,
    coverage_info,
    new_coverage,
)
from planning.objective.kernel import _kernel_scene, _trajectory_matrix
from planning.objective.task import VISIT_S
from planning.world.arrays import ScenarioArrays
from planning.world.terrain import bilinear_height

__all__ = [
    "CLOSING_COS",
    "LEDGER_CLASSES",
    "LEDGER_COLUMNS",
    "TURN_SHARE",
    "DrLedger",
    "TeamLedger",
    "UavLedger",
    "dr_caps",
    "seconds_ledger",
    "turn_rate_limits",
]

#: The five classes, in the order of the ``summary`` columns; codes 0..4 in ``classes``.
LEDGER_CLASSES: tuple[str, ...] = ("new_dr", "reimaged_dr", "turn", "transit", "other")
#: The ``summary`` columns (seconds per class).
LEDGER_COLUMNS: tuple[str, ...] = tuple(f"ledger_{c}_s" for c in LEDGER_CLASSES)
#: A second is a turn above this share of the maximum turn rate.
TURN_SHARE = 0.5
#: Transit closes on the goal at least at this share of the speed (course within 60°).
CLOSING_COS = 0.5

_NEW, _REIMAGED, _TURN, _TRANSIT, _OTHER = range(5)
# flags of the team pass
_UNFLOWN, _OUTSIDE, _OVER_OLD, _OVER_NEW = -1, 0, 1, 2


@numba.njit(cache=True, nogil=True)
def _team_pass(data, owner, order, n_uav, scene, info_dt, coverage, flag, region):
    """All UAVs' samples on one team map, in the order ``order`` (time, then team order).

    ``data`` ``(N, 5)``: time, east, north, altitude and footprint heading of every UAV's
    samples, concatenated; ``owner`` ``(N,)`` the UAV of each. Writes per sample ``flag``
    (``-1`` not flown: at or after a crash; ``0`` outside DRs; ``1`` over a DR cell already
    held at the value; ``2`` over a DR cell still improvable, judged before the sample's own
    footprint) and ``region`` (DR index or -1); ``coverage`` ends as the team map.
    """
    heights = scene.heights
    cell_ft = scene.cell_ft
    dr_labels = scene.dr_labels
    cell_index = scene.cell_index
    tan_half = scene.tan_half
    ring_w = scene.ring_w
    min_agl = scene.min_agl
    rows = dr_labels.shape[0]
    cols = dr_labels.shape[1]
    counts = np.zeros(scene.dr_boxes.shape[0], dtype=np.int64)
    alive = np.ones(n_uav, dtype=np.bool_)
    started = np.zeros(n_uav, dtype=np.bool_)
    t_last = np.zeros(n_uav)
    e_last = np.zeros(n_uav)
    n_last = np.zeros(n_uav)
    for k in range(order.shape[0]):
        s = order[k]
        u = owner[s]
        flag[s] = -1
        region[s] = -1
        if not alive[u]:
            continue
        tq = data[s, 0]
        eq = data[s, 1]
        nq = data[s, 2]
        agl = data[s, 3] - bilinear_height(heights, cell_ft, eq, nq)
        if agl < 0.0:  # a crash ends the path, as in the objective's kernel
            alive[u] = False
            continue
        i = math.floor(nq / cell_ft)
        j = math.floor(eq / cell_ft)
        dl = -1
        if 0 <= i < rows and 0 <= j < cols:
            dl = dr_labels[i, j]
        region[s] = dl
        flag[s] = 0
        if dl >= 0:
            new = _new_ahead(eq, nq, data[s, 4], agl, min_agl, ring_w[0], tan_half[0], cell_ft,
                             cell_index, coverage)
            flag[s] = _OVER_NEW if new else _OVER_OLD
        r1 = agl * tan_half[0]
        if not started[u] or _due(tq, eq, nq, t_last[u], e_last[u], n_last[u], r1, info_dt):
            _apply_footprint(eq, nq, data[s, 4], agl, max(agl, min_agl), tan_half, ring_w,
                             cell_ft, cell_index, scene.cell_region, scene.row_lo, scene.row_hi,
                             scene.dr_boxes, coverage, counts)
            started[u] = True
            t_last[u] = tq
            e_last[u] = eq
            n_last[u] = nq


@dataclass(frozen=True, eq=False)
class UavLedger:
    """One UAV's seconds by class (module docstring).

    Attributes
    ----------
    uav_id : str
    seconds : numpy.ndarray
        ``(5,)`` seconds per class, :data:`LEDGER_CLASSES` order; they add up to
        ``mission_s``.
    mission_s : float
        ``max(mission_time_s, t_last - t_0)``.
    classes : numpy.ndarray
        ``(n,)`` int8 class code of each trajectory sample (``LEDGER_CLASSES`` index; the
        samples after a crash are ``other``).
    """

    uav_id: str
    seconds: np.ndarray
    mission_s: float
    classes: np.ndarray = field(repr=False)

    def row(self) -> dict[str, float]:
        """``{ledger_<class>_s: seconds}`` (:data:`LEDGER_COLUMNS`)."""
        return {c: float(v) for c, v in zip(LEDGER_COLUMNS, self.seconds, strict=True)}

    def shares(self) -> dict[str, float]:
        """``{class: share of the mission's seconds}``."""
        total = float(self.seconds.sum())
        return {c: (float(v) / total if total > 0 else math.nan)
                for c, v in zip(LEDGER_CLASSES, self.seconds, strict=True)}


@dataclass(frozen=True, eq=False)
class DrLedger:
    """Per DR (or DR part) of the scenario arrays: the team's information and its cap.

    Attributes
    ----------
    dr_ids : tuple of str
    info : numpy.ndarray
        ``(K,)`` CI the team gathered in each DR (final team map), ft; sums to the team CI.
    cap : numpy.ndarray
        ``(K,)`` every cell of the DR at its best value (:func:`dr_caps`), ft.
    over_s : numpy.ndarray
        ``(K,)`` seconds any UAV's ground track spent over the DR, all UAVs added.
    new_s : numpy.ndarray
        ``(K,)`` of those, the ``new_dr`` seconds.
    """

    dr_ids: tuple[str, ...]
    info: np.ndarray
    cap: np.ndarray
    over_s: np.ndarray
    new_s: np.ndarray

    def rows(self, stage: str) -> list[dict]:
        """``dr_ledger`` rows of one stage (``share = info / cap``, NaN for an empty DR)."""
        return [{"stage": stage, "dr_id": d, "info": float(i), "cap": float(c),
                 "share": float(i / c) if c > 0 else math.nan, "over_s": float(o),
                 "new_s": float(n)}
                for d, i, c, o, n in zip(self.dr_ids, self.info, self.cap, self.over_s,
                                         self.new_s, strict=True)]


@dataclass(frozen=True, eq=False)
class TeamLedger:
    """The ledger of every UAV of a team, per DR, and the team map it was counted on."""

    uavs: tuple[UavLedger, ...]
    drs: DrLedger
    coverage: np.ndarray = field(repr=False)

    def team_row(self) -> dict[str, float]:
        """The ``team`` row: each class summed over the UAVs."""
        total = np.sum([u.seconds for u in self.uavs], axis=0)
        return {c: float(v) for c, v in zip(LEDGER_COLUMNS, total, strict=True)}


def dr_caps(arrays: ScenarioArrays) -> np.ndarray:
    """``(K,)`` each DR's cap: its cells at ``w_1 / max(min_agl, 1 ft)`` (sums to ``max_info``)."""
    return arrays.dr_areas_ft2 * float(arrays.ring_weights[0]) / max(arrays.min_agl_ft, 1.0)


def turn_rate_limits(turn, airspeed_fps) -> np.ndarray:
    """The maximum turn rate [rad/s] at each airspeed, from a calibrated turn model.

    ``turn`` is a :class:`~planning.paths.final.kinematics.TurnModel` (its ``speeds_fps`` and
    saturated ``rate_max``): linear in airspeed, held beyond the fitted speeds (as
    ``TurnModel.at``).
    """
    return np.interp(np.asarray(airspeed_fps, dtype=np.float64),
                     np.asarray(turn.speeds_fps, dtype=np.float64),
                     np.asarray(turn.rate_max, dtype=np.float64))


def _visit_samples(region: np.ndarray, dt: np.ndarray, n_dr: int) -> np.ndarray:
    """``(K,)`` first sample at which each DR counts as visited (``len(region)`` if never).

    The kernel's rule: a stay (consecutive samples over one DR) is visited at the sample whose
    interval brings it to :data:`VISIT_S` seconds.
    """
    n = len(region)
    first = np.full(n_dr, n, dtype=np.int64)
    if n == 0:
        return first
    cuts = np.flatnonzero(np.diff(region) != 0) + 1
    for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [n]]), strict=True):
        k = int(region[a])
        if k < 0 or first[k] <= a:
            continue
        stay = np.cumsum(dt[a:b])  # sequential, as the kernel's running stay
        hits = np.flatnonzero(stay >= VISIT_S - 1e-9)
        if hits.size:
            first[k] = a + int(hits[0])
    return first


def _goals(arrays: ScenarioArrays, task, region, dt) -> tuple[np.ndarray, np.ndarray]:
    """``(n, 2)`` goal of each sample and ``(n,)`` whether it is the final point."""
    n = len(region)
    order = np.asarray(task.dr_order, dtype=np.int64)
    visit = _visit_samples(region, dt, arrays.n_dr)
    done = np.maximum.accumulate(visit[order]) if order.size else np.zeros(0, np.int64)
    nxt = np.searchsorted(done, np.arange(n), side="right")  # first assigned DR not visited
    points = np.vstack([arrays.dr_centers[order].reshape(-1, 2),
                        np.asarray(task.final[:2], dtype=np.float64)[None]])
    return points[nxt], nxt == order.size


def _classify(arrays: ScenarioArrays, task, t, e, n, course, flag, region,
              rate_max) -> np.ndarray:
    """``(n,)`` class code of every sample of one UAV (module docstring)."""
    count = len(t)
    dt = np.zeros(count)
    dt[:-1] = np.diff(t)
    rate = np.zeros(count)
    with np.errstate(divide="ignore", invalid="ignore"):
        step = (np.diff(course) + math.pi) % (2.0 * math.pi) - math.pi
        rate[:-1] = np.where(dt[:-1] > 0, step / dt[:-1], 0.0)
    turning = np.abs(rate) > TURN_SHARE * np.broadcast_to(rate_max, (count,))
    goal, final = _goals(arrays, task, region, dt)
    to_e, to_n = goal[:, 0] - e, goal[:, 1] - n
    dist = np.hypot(to_e, to_n)
    with np.errstate(divide="ignore", invalid="ignore"):
        closing = (np.sin(course) * to_e + np.cos(course) * to_n) >= CLOSING_COS * dist
    closing &= ~final | (dist > task.tolerances.final_horizontal_ft)
    out = np.full(count, _OTHER, dtype=np.int8)
    flown = flag >= 0
    over = flag >= _OVER_OLD
    out[flown & ~over & ~turning & closing] = _TRANSIT
    out[flown & over] = _REIMAGED
    out[flown & turning] = _TURN
    out[flag == _OVER_NEW] = _NEW
    return out


def seconds_ledger(arrays: ScenarioArrays, tasks: Sequence, trajectories: Sequence,
                   max_turn_rates: Sequence, *, info_dt_s: float = 1.0) -> TeamLedger:
    """The seconds ledger of a team (module docstring).

    Parameters
    ----------
    arrays : ScenarioArrays
    tasks : sequence of UavTask
        One per UAV, in the team's order (ties in time go to the earlier UAV): id, assigned
        DR order, final point and tolerance, mission time.
    trajectories : sequence
        The flown trajectories (what :func:`~planning.objective.kernel.objective_from_trajectory`
        takes: a ``Trajectory`` or a mapping of columns), one per task.
    max_turn_rates : sequence
        Per UAV the maximum turn rate [rad/s]: a float, or ``(n,)`` one per sample
        (:func:`turn_rate_limits` of the turn model at the samples' airspeed).
    info_dt_s : float
        Longest time between footprints, as the objective's (1 s).

    Returns
    -------
    TeamLedger
    """
    tasks = list(tasks)
    trajectories = list(trajectories)
    if not (len(tasks) == len(trajectories) == len(max_turn_rates)) or not tasks:
        raise ValueError("one task, one trajectory and one turn rate per UAV, at least one UAV")
    blocks, courses = [], []
    for traj in trajectories:
        data, col, _mode = _trajectory_matrix(traj)
        if data.shape[0] == 0:
            raise ValueError("trajectory has no samples")
        blocks.append(np.ascontiguousarray(data[:, col[:5]]))
        courses.append(np.asarray(traj["heading_rad"], dtype=np.float64))
    data = np.concatenate(blocks)
    sizes = np.array([len(b) for b in blocks])
    owner = np.repeat(np.arange(len(blocks), dtype=np.int64), sizes)
    order = np.lexsort((np.arange(len(data)), owner, data[:, 0])).astype(np.int64)
    coverage = new_coverage(arrays)
    flag = np.empty(len(data), dtype=np.int8)
    region = np.empty(len(data), dtype=np.int32)
    _team_pass(data, owner, order, len(blocks), _kernel_scene(arrays), float(info_dt_s),
               coverage, flag, region)
    uavs = []
    over_s = np.zeros(arrays.n_dr)
    new_s = np.zeros(arrays.n_dr)
    start = 0
    for task, block, course, rate_max in zip(tasks, blocks, courses, max_turn_rates,
                                             strict=True):
        end = start + len(block)
        f, r = flag[start:end], region[start:end]
        t = block[:, 0]
        classes = _classify(arrays, task, t, block[:, 1], block[:, 2], course, f, r,
                            np.asarray(rate_max, dtype=np.float64))
        dt = np.zeros(len(t))
        dt[:-1] = np.diff(t)
        seconds = np.bincount(classes, weights=dt, minlength=len(LEDGER_CLASSES))
        mission = max(float(task.mission_time_s), float(t[-1] - t[0]))
        seconds[_OTHER] += max(0.0, mission - float(t[-1] - t[0]))  # after the end
        uavs.append(UavLedger(task.uav_id, seconds, mission, classes))
        over = f >= _OVER_OLD
        over_s += np.bincount(r[over], weights=dt[over], minlength=arrays.n_dr)
        new = classes == _NEW
        new_s += np.bincount(r[new], weights=dt[new], minlength=arrays.n_dr)
        start = end
    _ci, dr_info, _seen = coverage_info(arrays, coverage)
    drs = DrLedger(tuple(arrays.dr_ids), dr_info, dr_caps(arrays), over_s, new_s)
    return TeamLedger(tuple(uavs), drs, coverage)
