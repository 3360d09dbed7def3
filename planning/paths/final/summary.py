"""What the final stage's operators read of a flown path: a per-second trajectory summary.

The operators of §5.5 work on the *simulated* trajectory of their parent, not on its commands
(the aircraft lags them, §5.5.3). The evaluator that flies a genome builds a
:class:`FlightSummary` beside its components row and returns both, so an operator never
re-flies a path. One sample per second (the heading-command rate): position, altitude, AGL,
course, airspeed, the region under the UAV, whether it is outside the ROI, and the *segments*
— entry and exit second of every stay inside a DR, an FR or outside the ROI — plus per-DR
coverage and visits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.objective.evaluation import Evaluation
from planning.objective.kernel import sample_regions
from planning.world.arrays import ScenarioArrays
from planning.world.terrain import Terrain

__all__ = ["KIND_DR", "KIND_FR", "KIND_OUT", "FlightSummary", "summarize"]

KIND_DR, KIND_FR, KIND_OUT = 0, 1, 2


@dataclass(frozen=True, eq=False)
class FlightSummary:
    """A flown path, once per second (row ``t`` is second ``t``; row 0 is the start).

    Attributes
    ----------
    east, north, alt, agl, course, airspeed : numpy.ndarray
        ``(n,)`` float32: position (ft), altitude above the datum and above the terrain,
        course over ground (rad, clockwise from North), airspeed (ft/s). ``n`` is the mission
        length + 1, shorter after a crash.
    dr, fr : numpy.ndarray
        ``(n,)`` int16 DR / FR index under the UAV, -1 outside.
    outside : numpy.ndarray
        ``(n,)`` bool, outside the region of interest.
    segments : numpy.ndarray
        ``(S, 4)`` int32 rows ``(kind, region, first, last)``: every run of consecutive
        seconds inside DR ``region`` (kind :data:`KIND_DR`), FR ``region`` (:data:`KIND_FR`)
        or outside the ROI (:data:`KIND_OUT`, region -1), in time order; ``last`` inclusive.
    dr_collected : numpy.ndarray
        ``(K,)`` float32 fraction of each DR's cells imaged.
    dr_visited : numpy.ndarray
        ``(K,)`` bool, visited (SPEC §5: at least 2 s inside in one stay).
    crashed : bool
    """

    east: np.ndarray
    north: np.ndarray
    alt: np.ndarray
    agl: np.ndarray
    course: np.ndarray
    airspeed: np.ndarray
    dr: np.ndarray
    fr: np.ndarray
    outside: np.ndarray
    segments: np.ndarray
    dr_collected: np.ndarray
    dr_visited: np.ndarray
    crashed: bool

    def __len__(self) -> int:
        return len(self.east)

    def position(self, t: int) -> np.ndarray:
        """``(east, north)`` at second ``t`` (clamped to the flown samples)."""
        t = int(min(max(t, 0), len(self.east) - 1))
        return np.array([self.east[t], self.north[t]], dtype=np.float64)

    def track(self, t0: int = 0, t1: int | None = None) -> np.ndarray:
        """``(m, 2)`` positions of seconds ``t0 .. t1`` (inclusive; clamped)."""
        n = len(self.east)
        t1 = n - 1 if t1 is None else min(int(t1), n - 1)
        t0 = max(0, int(t0))
        return np.stack([self.east[t0:t1 + 1], self.north[t0:t1 + 1]], axis=1).astype(
            np.float64)

    def segments_of(self, kind: int, region: int | None = None) -> np.ndarray:
        """The segments of one kind (and region), ``(s, 4)``."""
        s = self.segments[self.segments[:, 0] == kind]
        return s if region is None else s[s[:, 1] == region]


def _runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """``(label, first, last)`` of every run of equal labels >= 0."""
    out = []
    n = len(labels)
    if n == 0:
        return out
    edges = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [n - 1]])
    for a, b in zip(starts, ends, strict=True):
        if labels[a] >= 0:
            out.append((int(labels[a]), int(a), int(b)))
    return out


def _merge(segs: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Join segments of one region that touch or overlap in seconds (sorted input)."""
    out: list[list[int]] = []
    for kind, k, a, b in segs:
        if out and out[-1][0] == kind and out[-1][1] == k and a <= out[-1][3] + 1:
            out[-1][3] = max(out[-1][3], b)
        else:
            out.append([kind, k, a, b])
    return [tuple(s) for s in out]


def summarize(ev: Evaluation, trajectory, arrays: ScenarioArrays,
              sample_dt_s: float = 0.1) -> FlightSummary:
    """Per-second summary of a flown path and its evaluation.

    Positions, altitudes and speeds are the samples at whole seconds; regions are decided on
    every sample of the trajectory, so a stay shorter than a second (a corner clip) still
    makes a segment, and the region of second ``t`` is the one of any sample in
    ``[t, t + 1)`` (an FR before a DR before outside the ROI).

    Parameters
    ----------
    ev : Evaluation
        The path's evaluation (visits and coverage come from it).
    trajectory : planning.flight.simulator.Trajectory
        The flown trajectory, sampled every ``sample_dt_s`` (may be a view of a reused buffer:
        everything needed is copied).
    arrays : ScenarioArrays
    sample_dt_s : float
        The trajectory's sampling interval (it must divide 1 s).

    Returns
    -------
    FlightSummary
    """
    every = max(1, round(1.0 / sample_dt_s))
    e_all = np.asarray(trajectory["east_ft"], dtype=np.float64)
    n_all = np.asarray(trajectory["north_ft"], dtype=np.float64)
    east, north = e_all[::every], n_all[::every]
    alt = np.asarray(trajectory["alt_ft"][::every], dtype=np.float64)
    ground = Terrain(arrays.heights_ft, arrays.cell_ft).height_at(east, north)
    dr_all, fr_all = sample_regions(arrays, e_all, n_all)
    height, width = arrays.shape[0] * arrays.cell_ft, arrays.shape[1] * arrays.cell_ft
    out_all = (e_all < 0) | (e_all > width) | (n_all < 0) | (n_all > height)
    second = np.arange(len(e_all)) // every
    n = len(east)
    segs = [(KIND_DR, k, second[a], second[b]) for k, a, b in _runs(dr_all.astype(np.int64))]
    segs += [(KIND_FR, k, second[a], second[b]) for k, a, b in _runs(fr_all.astype(np.int64))]
    segs += [(KIND_OUT, -1, second[a], second[b])
             for _, a, b in _runs(np.where(out_all, 0, -1))]
    segs = _merge(sorted((kind, k, min(a, n - 1), min(b, n - 1)) for kind, k, a, b in segs))
    segs.sort(key=lambda s: (s[2], s[0]))
    dr = np.full(n, -1, dtype=np.int16)
    fr = np.full(n, -1, dtype=np.int16)
    outside = np.zeros(n, dtype=bool)
    for kind, k, a, b in segs:
        if kind == KIND_DR:
            dr[a:b + 1] = k
        elif kind == KIND_FR:
            fr[a:b + 1] = k
        else:
            outside[a:b + 1] = True
    cells = np.maximum(arrays.dr_cell_counts, 1)
    f32 = np.float32
    return FlightSummary(
        east=east.astype(f32), north=north.astype(f32), alt=alt.astype(f32),
        agl=(alt - np.asarray(ground)).astype(f32),
        course=np.asarray(trajectory["heading_rad"][::every], dtype=f32),
        airspeed=np.asarray(trajectory["airspeed_fps"][::every], dtype=f32),
        dr=dr, fr=fr, outside=outside,
        segments=np.asarray(segs, dtype=np.int32).reshape(-1, 4),
        dr_collected=(ev.dr_collected_ft2 / (cells * arrays.cell_area_ft2)).astype(f32),
        dr_visited=np.asarray(ev.dr_visited, dtype=bool).copy(),
        crashed=bool(ev.crashed),
    )
