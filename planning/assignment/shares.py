"""Shared DRs and imaging workload: the assignment knows how long a DR takes to image.

Beyond the paper (SPEC §11). The paper's mTSP (§5.3) weighs a DR by the distance to its
centre only, and gives every DR to exactly one UAV; so a field far larger than a UAV can image
in its mission goes to one UAV while others, with time to spare, fly straight to their final
points. Two changes, both from the geometry:

- **Imaging workload.** Every DR costs the lanes it takes to image it:
  ``service = area / (swath * efficiency)``, the outer footprint's swath at the lowest route
  AGL (:data:`SERVICE_AGL_MARGIN_FT` above the minimum) and :data:`LANE_EFFICIENCY` for the
  turns between lanes. The mTSP sees it as half a DR's service added to every distance into
  and out of the DR (:func:`with_service`): each tour through a DR is ``service`` longer, so
  the path-length limit (mission time x cruise) now holds the imaging too and the assignment
  balances the work. The services are scaled down together where they would not fit the
  UAVs' time in all, so a feasible assignment stays possible.
- **Shares.** A DR whose imaging alone would take more than :data:`MAX_SHARE` of the
  largest UAV's spare length is split into parts — strips along its lanes' direction (so each
  part keeps whole lanes), of equal area, as many as needed and at most one per UAV — named
  ``DRk.1``, ``DRk.2``, … and assigned like DRs (an area decomposition in the spirit of DARP,
  Kapoutsis et al. 2017, on the polygon rather than the cell grid: every part is contiguous,
  reachable and sized to what a UAV images).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from shapely.geometry import LineString, Polygon
from shapely.ops import split

__all__ = ["LANE_EFFICIENCY", "MAX_SHARE", "SERVICE_AGL_MARGIN_FT", "service_lengths",
           "split_large_drs", "with_service"]

#: Share of a survey's time on lanes (the rest turns between them), for the workload.
LANE_EFFICIENCY = 0.5
#: The workload's AGL: this far above the minimum AGL (the route engine's lowest height).
SERVICE_AGL_MARGIN_FT = 120.0
#: A DR whose imaging takes more than this share of a UAV's spare length is shared.
MAX_SHARE = 0.6
_GAP_FT = 0.005  # half the gap between two parts of a DR
_FIT = 0.5  # services are scaled to at most this share of the UAVs' spare lengths in all


def _swath_ft(scenario) -> float:
    agl = scenario.aircraft.min_agl_ft + SERVICE_AGL_MARGIN_FT
    half = math.tan(max(scenario.sensor.view_angles_rad) / 2.0)
    return 2.0 * agl * half


def _spare_ft(scenario) -> list[float]:
    """Per UAV: mission time at cruise less the straight flight from start to final."""
    lo, hi = scenario.aircraft.airspeed_fps
    cruise = 0.5 * (lo + hi)
    out = []
    for u in scenario.uavs:
        limit = min(float(u.max_path_length_ft), float(u.mission_time_s) * cruise)
        out.append(max(0.0, limit - math.hypot(u.final[0] - u.start[0],
                                               u.final[1] - u.start[1])))
    return out


def service_lengths(scenario) -> np.ndarray:
    """``(K,)`` imaging length of every DR (module docstring), scaled to fit in all."""
    swath = _swath_ft(scenario)
    areas = np.array([Polygon(r.polygon).area for r in scenario.regions.desired])
    service = areas / (swath * LANE_EFFICIENCY)
    room = _FIT * sum(_spare_ft(scenario))
    total = float(service.sum())
    return service * min(1.0, room / total) if total > 0 else service


def with_service(problem, service_ft: np.ndarray):
    """The mTSP instance with each DR's service added to its distances (module docstring).

    ``service_ft`` is ``(K,)`` in the order of ``problem.dr_indices``; half of it goes on every
    distance into and out of the DR's point, so any tour through it is that much longer.
    """
    d = np.array(problem.distance_ft, dtype=np.float64)
    half = np.zeros(len(d))
    half[list(problem.dr_indices)] = 0.5 * np.asarray(service_ft, dtype=np.float64)
    d = d + half[:, None] + half[None, :]
    np.fill_diagonal(d, 0.0)
    return dataclasses.replace(problem, distance_ft=d)


def _strips(poly: Polygon, direction: np.ndarray, parts: int) -> list[Polygon]:
    """``poly`` cut by lines along ``direction`` into ``parts`` strips of equal area."""
    normal = np.array([-direction[1], direction[0]])
    coords = np.asarray(poly.exterior.coords)
    across = coords @ normal
    along = coords @ direction
    a0, a1 = along.min() - 10.0, along.max() + 10.0
    c0, c1 = float(across.min()), float(across.max())

    def below(c):  # area of the polygon on the low side of the line at offset c
        if c <= c0:
            return 0.0
        if c >= c1:
            return poly.area
        band = Polygon([a0 * direction + c0 * normal - normal, a1 * direction + c0 * normal
                        - normal, a1 * direction + c * normal, a0 * direction + c * normal])
        return poly.intersection(band).area

    cuts = []
    for i in range(1, parts):
        want = poly.area * i / parts
        lo, hi = c0, c1
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if below(mid) < want else (lo, mid)
        cuts.append(0.5 * (lo + hi))
    pieces = [poly]
    for c in cuts:
        line = LineString([a0 * direction + c * normal, a1 * direction + c * normal])
        nxt = []
        for p in pieces:
            nxt.extend(g for g in split(p, line).geoms if g.area > 1.0)
        pieces = nxt
    return sorted(pieces, key=lambda g: float(np.asarray(g.centroid.coords[0]) @ normal))


def split_large_drs(scenario):
    """The scenario with every DR too large for one UAV split into shares (module docstring).

    Returns ``(scenario, shares)``: ``shares`` maps each split DR's id to its parts' ids (the
    scenario itself and ``{}`` when nothing is split). Parts keep the DR's id with a suffix
    (``DR3.1``, ``DR3.2``, …) and replace it in the DR list at its place.
    """
    from planning.paths.lanes import sweep_direction
    from planning.world.scenario import Region, Regions

    spare = _spare_ft(scenario)
    if len(scenario.uavs) < 2 or not spare or max(spare) <= 0:
        return scenario, {}
    service = service_lengths(scenario)
    largest = max(spare)
    desired, shares = [], {}
    for r, s in zip(scenario.regions.desired, service, strict=True):
        parts = min(len(scenario.uavs), math.ceil(s / (MAX_SHARE * largest)))
        if parts < 2:
            desired.append(r)
            continue
        poly = Polygon(r.polygon)
        pieces = _strips(poly, sweep_direction(np.asarray(r.polygon)), parts)
        for i, piece in enumerate(pieces, start=1):
            # parts must not touch (regions may not overlap): a hair's gap between them
            piece = piece.buffer(-_GAP_FT, join_style="mitre")
            ring = np.asarray(piece.exterior.coords)[:-1]
            desired.append(Region(f"{r.id}.{i}", np.round(ring, 3)))
        shares[r.id] = [f"{r.id}.{i}" for i in range(1, len(pieces) + 1)]
    if not shares:
        return scenario, {}
    regions = Regions(tuple(desired), scenario.regions.forbidden)
    return dataclasses.replace(scenario, regions=regions), shares
