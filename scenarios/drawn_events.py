"""Pop-up events drawn at random across a run's planned paths, for studies (SPEC §14).

:func:`random_events` draws a schedule of pop-up FRs across the paths a run planned
(:func:`paths_from_table` reads them from its ``paths`` table) and pop-up DRs in free area,
each drawn event checked against the rules of :mod:`scenarios.events` as it is added
(:class:`~scenarios.events.EventChecker`), so every schedule it returns is valid.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from planning.world.geometry import distance_to_polygon, point_in_polygon, polygons_overlap
from planning.world.scenario import Region, Scenario, ScenarioError
from scenarios.events import Event, EventChecker, EventSchedule, schedule_problems

__all__ = ["END_CLEARANCE_SHARE", "paths_from_table", "random_events"]


def paths_from_table(paths, stage: str | None = None) -> dict[str, np.ndarray]:
    """``{uav_id: (N, 3) [t_s, east_ft, north_ft]}`` from a ``paths`` table (pandas).

    ``stage`` picks one stage (``final``, ``seed``, ``survey``...); by default the last stage
    of the table in the order ``seed``, ``survey``, ``final`` that it has.
    """
    if stage is None:
        stages = set(paths["stage"].astype(str))
        stage = next((s for s in ("final", "survey", "seed") if s in stages), None)
        if stage is None:
            stage = sorted(stages)[-1]
    rows = paths[paths["stage"].astype(str) == stage]
    return {str(uav): g.sort_values("t_s")[["t_s", "east_ft", "north_ft"]].to_numpy(float)
            for uav, g in rows.groupby(rows["uav_id"].astype(str), sort=True)}



def random_events(scenario: Scenario, paths_by_uav: Mapping[str, np.ndarray],
                  rng: np.random.Generator, n_frs: int, n_drs: int, *, n_removals: int = 0,
                  fr_radius_ft: tuple[float, float] | None = None,
                  dr_radius_ft: tuple[float, float] | None = None,
                  max_tries: int = 2_000) -> EventSchedule:
    """Draw a valid schedule of pop-up FRs across planned paths and pop-up DRs in free area.

    Each pop-up FR is centred on a sample of a planned path flown at least a minute after
    the FR's ``at_s`` (drawn in the first 60 % of that UAV's path), away from every region,
    from the UAV's position at ``at_s`` and from every start and final point
    (:data:`END_CLEARANCE_SHARE`): the UAV would fly through it under its old plan.
    Each pop-up DR lies in the free area (``regions.fr_margin_ft`` from every region ever
    present, ``roi.edge_margin_ft`` inside the ROI), popping up in the first half of the
    shortest mission. Removals take a region present at their time (an FR of the scenario or
    a pop-up). Every draw is checked with the rules of :func:`load_events` as it is
    accepted, and the whole schedule again at the end.

    Parameters
    ----------
    scenario : Scenario
        A valid scenario.
    paths_by_uav : mapping of str to array_like
        ``{uav_id: (N, 3) [t_s, east_ft, north_ft]}``, the planned paths' samples in time
        order (:func:`paths_from_table` makes them from a run's ``paths`` table).
    rng : numpy.random.Generator
        The draws' only source of randomness.
    n_frs, n_drs, n_removals : int
        How many pop-up FRs, pop-up DRs and removals.
    fr_radius_ft, dr_radius_ft : (float, float), optional
        Radius range of the pop-ups (star-shaped polygons of 5 to 8 vertices); by default
        1.5 % to 3.5 % (FRs) and 3 % to 5 % (DRs) of the ROI's shorter side.
    max_tries : int
        Draws per event before giving up.

    Returns
    -------
    EventSchedule
        Valid for ``scenario``; pop-ups named ``PFR1``, ``PDR1``... (skipping taken ids).

    Raises
    ------
    ValueError
        If an event cannot be placed in ``max_tries`` draws (paths that never leave the
        regions, a scenario without free area), or a path is not ``(N, 3)``.
    """
    side = min(scenario.roi.width_ft, scenario.roi.height_ft)
    fr_radius = fr_radius_ft or (0.015 * side, 0.035 * side)
    dr_radius = dr_radius_ft or (0.03 * side, 0.05 * side)
    paths = {}
    for uav_id, samples in paths_by_uav.items():
        arr = np.asarray(samples, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) < 2:
            raise ValueError(f"path of {uav_id}: expected (N, 3) [t_s, east_ft, north_ft] "
                             f"samples, got shape {arr.shape}")
        paths[str(uav_id)] = arr
    if n_frs and not paths:
        raise ValueError("pop-up FRs across planned paths need at least one path")
    drawer = _Drawer(scenario, rng, max_tries)
    for _ in range(n_frs):
        drawer.place(lambda: drawer.fr_candidate(paths, fr_radius), "a pop-up FR")
    for _ in range(n_drs):
        drawer.place(lambda: drawer.dr_candidate(dr_radius), "a pop-up DR")
    for _ in range(n_removals):
        drawer.place(drawer.removal_candidate, "a removal")
    ordered = EventSchedule(tuple(drawer.events)).events
    schedule = EventSchedule(tuple(dataclasses.replace(e, index=i) for i, e in enumerate(ordered)))
    problems = schedule_problems(schedule.events, scenario)
    if problems:  # pragma: no cover - every event was checked as it was accepted
        raise AssertionError("random_events drew an invalid schedule: " + "; ".join(problems))
    return schedule


#: A drawn pop-up FR keeps this share of the ROI's shorter side from every start and final
#: point (2,000 ft on the paper's ROI): an FR drawn across a homeward leg 676 ft from a final
#: point on the ROI's corner (paper-s3) left a fixed-wing aircraft no room to approach and
#: circle it, a different kind of event than a path blocked on the way.
END_CLEARANCE_SHARE = 0.1


class _Drawer:
    """The state of one :func:`random_events` draw: the events accepted so far."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator, max_tries: int):
        self.scenario, self.rng, self.max_tries = scenario, rng, max_tries
        self.events: list[Event] = []
        self.taken = {r.id for _, _, r in scenario.regions.all()} | {
            f"{u.id}.{end}" for u in scenario.uavs for end in ("start", "final")}
        self.checker = EventChecker(scenario)

    def place(self, candidate, what: str) -> None:
        for _ in range(self.max_tries):
            event = candidate()
            if event is None:
                continue
            trial = [*self.events, dataclasses.replace(event, index=len(self.events))]
            listed = EventSchedule(tuple(trial)).events
            if not self.checker.run(listed, uncertain=set()):
                self.events = trial
                if event.kind == "add":
                    self.taken.add(event.id)
                return
        raise ValueError(f"random_events: could not place {what} in {self.max_tries} draws")

    def _new_id(self, prefix: str) -> str:
        k = 1
        while f"{prefix}{k}" in self.taken:
            k += 1
        return f"{prefix}{k}"

    def _polygon(self, centre, radius: tuple[float, float]) -> np.ndarray:
        """A star-shaped (hence simple) polygon of 5 to 8 vertices around ``centre``."""
        rng = self.rng
        k = int(rng.integers(5, 9))
        r = rng.uniform(*radius)
        step = 2 * np.pi / k
        angles = rng.uniform(0, 2 * np.pi) + step * (np.arange(k) + rng.uniform(-0.3, 0.3, k))
        radii = r * rng.uniform(0.7, 1.0, k)
        pts = np.c_[centre[0] + radii * np.sin(angles), centre[1] + radii * np.cos(angles)]
        return np.round(pts)

    def _all_regions(self) -> list[Region]:
        return [r for _, _, r in self.scenario.regions.all()] + [
            e.region for e in self.events if e.kind == "add"]

    def _clear_of_regions(self, poly: np.ndarray, gap: float) -> bool:
        """Whether ``poly`` keeps ``gap`` from every region ever present (scenario and pop-ups)."""
        lo, hi = poly.min(axis=0) - gap, poly.max(axis=0) + gap
        for r in self._all_regions():
            if (r.polygon.min(axis=0) > hi).any() or (r.polygon.max(axis=0) < lo).any():
                continue  # farther than the gap
            if polygons_overlap(poly, r.polygon):
                return False
            d = min(min(distance_to_polygon(v, r.polygon) for v in poly),
                    min(distance_to_polygon(v, poly) for v in r.polygon))
            if d < gap:
                return False
        return True

    def _inside_roi(self, poly: np.ndarray) -> bool:
        roi = self.scenario.roi
        m = roi.edge_margin_ft
        return bool((poly[:, 0] >= m).all() and (poly[:, 0] <= roi.width_ft - m).all()
                    and (poly[:, 1] >= m).all() and (poly[:, 1] <= roi.height_ft - m).all())

    def fr_candidate(self, paths: dict[str, np.ndarray], radius) -> Event | None:
        rng, sc = self.rng, self.scenario
        uav_id = list(paths)[int(rng.integers(len(paths)))]
        path = paths[uav_id]
        t = path[:, 0]
        end = min(t[-1], max(u.mission_time_s for u in sc.uavs))
        at_s = float(round(rng.uniform(0.1, 0.6) * end))
        later = np.flatnonzero((t >= at_s + 60.0) & (t <= 0.9 * t[-1]))
        if not later.size:
            return None
        centre = path[later[int(rng.integers(later.size))], 1:]
        poly = self._polygon(centre, radius)
        margin = sc.regions.fr_margin_ft
        if not self._inside_roi(poly) or not self._clear_of_regions(poly, margin):
            return None
        here = path[min(int(np.searchsorted(t, at_s)), len(path) - 1), 1:]
        if point_in_polygon(here, poly) or distance_to_polygon(here, poly) < 2 * margin:
            return None  # ahead of the UAV, not under it
        keep = END_CLEARANCE_SHARE * min(sc.roi.width_ft, sc.roi.height_ft)
        ends = [p[:2] for u in sc.uavs for p in (u.start, u.final)]
        if any(point_in_polygon(e, poly) or distance_to_polygon(e, poly) < keep for e in ends):
            return None  # across a path, not across a start's climb-out or a final approach
        return _event(at_s, "forbidden", self._new_id("PFR"), poly)

    def dr_candidate(self, radius) -> Event | None:
        rng, sc = self.rng, self.scenario
        roi = sc.roi
        centre = (rng.uniform(0, roi.width_ft), rng.uniform(0, roi.height_ft))
        poly = self._polygon(centre, radius)
        if not self._inside_roi(poly) or not self._clear_of_regions(poly,
                                                                    sc.regions.fr_margin_ft):
            return None
        at_s = float(round(rng.uniform(0.05, 0.5) * min(u.mission_time_s for u in sc.uavs)))
        return _event(at_s, "desired", self._new_id("PDR"), poly)

    def removal_candidate(self) -> Event | None:
        rng, sc = self.rng, self.scenario
        at_s = float(round(rng.uniform(0.1, 0.8) * min(u.mission_time_s for u in sc.uavs)))
        desired, forbidden = EventSchedule(tuple(self.events)).regions_at(sc, at_s)
        pool = list(forbidden) + [r for r in desired if r.id.startswith("PDR")]
        if not pool:
            return None
        target = pool[int(rng.integers(len(pool)))]
        return Event(at_s=at_s, kind="remove", id=target.id)


def _event(at_s: float, kind: str, ident: str, poly: np.ndarray) -> Event | None:
    try:
        return Event(at_s=at_s, kind="add", id=ident, region_kind=kind, polygon=poly)
    except ScenarioError:  # a rounded outline that degenerated: draw again
        return None
