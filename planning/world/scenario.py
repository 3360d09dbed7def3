"""The scenario model: one frozen, validated dataclass per component (SPEC §3).

Every component checks its own invariants in ``__post_init__`` and raises a single
:class:`ScenarioError` listing *all* of its problems, each with its path relative to the
component (``width_ft: must be > 0``). :class:`Scenario`, defined here, adds the checks that
need several components at once (regions inside the ROI, no overlaps, start/final outside
every region...). Reading YAML and prefixing paths is the loader's job (:mod:`scenarios.loader`);
checks that need the terrain or the flight model live in :mod:`scenarios.validate`.

Every number must be finite (``.inf`` only where a field says so: ``max_path_length_ft``),
and sizes are bounded by the ``MAX_*`` limits, checked before any expensive work.

This module is the public face of the model: it re-exports every name of its parts,

- :mod:`~planning.world.scenario_checks` — :class:`ScenarioError`, the ``MAX_*`` size limits
  and the problem collector every component's check uses;
- :mod:`~planning.world.scenario_world` — the world components (ROI, terrain, aircraft,
  sensor, wind, regions, UAVs, origin);
- :mod:`~planning.world.scenario_planner` — the planner settings (``planner:``).

Units follow SPEC §2: feet, seconds, radians (degrees only where a YAML key says ``_deg``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning.world.geometry import (
    EdgePairBudget,
    TooIntricateError,
    distance_to_polygon,
    point_in_polygon,
    polygons_overlap,
)
from planning.world.scenario_checks import (
    EDGE_PAIRS_PER_VERTEX,
    MAX_MISSION_TIME_S,
    MAX_POLYGON_VERTICES,
    MAX_REGIONS,
    MAX_ROI_CELLS,
    MAX_TOTAL_VERTICES,
    MAX_UAVS,
    ScenarioError,
    _Problems,
)
from planning.world.scenario_planner import (
    FinalSettings,
    IslandSettings,
    MtspSettings,
    PlannerSettings,
    SeedPathSettings,
    SurveySettings,
    WeightSettings,
)
from planning.world.scenario_world import (
    AircraftSpec,
    Origin,
    Region,
    Regions,
    Roi,
    SensorSpec,
    TerrainSpec,
    Uav,
    WindSpec,
)

__all__ = [
    "EDGE_PAIRS_PER_VERTEX",
    "MAX_MISSION_TIME_S",
    "MAX_POLYGON_VERTICES",
    "MAX_REGIONS",
    "MAX_ROI_CELLS",
    "MAX_TOTAL_VERTICES",
    "MAX_UAVS",
    "AircraftSpec",
    "FinalSettings",
    "IslandSettings",
    "MtspSettings",
    "Origin",
    "PlannerSettings",
    "Region",
    "Regions",
    "Roi",
    "Scenario",
    "ScenarioError",
    "SeedPathSettings",
    "SensorSpec",
    "SurveySettings",
    "TerrainSpec",
    "Uav",
    "WeightSettings",
    "WindSpec",
]


@dataclass(frozen=True)
class Scenario:
    """A whole planning problem plus planner settings (SPEC §3, version 1).

    Raises
    ------
    ScenarioError
        With every cross-component problem: regions outside the ROI or overlapping, ids not
        unique, start/final points outside the ROI or inside a region, ``sum(min_drs) > #DR``,
        UAV airspeeds outside the declared range, missions too short to fly start to final
        (over the ground, in the mean wind), more than :data:`MAX_UAVS` UAVs, a mean wind not
        slower than the lowest commandable airspeed.
    """

    name: str
    roi: Roi
    regions: Regions
    uavs: tuple[Uav, ...]
    # frozen dataclasses, immutable defaults (ruff sees that only for the module's own classes)
    terrain: TerrainSpec = TerrainSpec()  # noqa: RUF009
    aircraft: AircraftSpec = AircraftSpec()  # noqa: RUF009
    sensor: SensorSpec = SensorSpec()  # noqa: RUF009
    wind: WindSpec = WindSpec()  # noqa: RUF009
    planner: PlannerSettings = PlannerSettings()  # noqa: RUF009
    origin: Origin | None = None
    version: int = 1
    source_path: Path | None = field(default=None, compare=False, metadata={"internal": True})
    sha256: str | None = field(default=None, compare=False, metadata={"internal": True})

    def __post_init__(self):
        p = _Problems()
        p.check(self.version == 1, "version", f"unsupported version {self.version} (only 1)")
        p.check(bool(str(self.name).strip()), "name", "must not be empty")
        p.check(len(self.uavs) > 0, "uavs", "at least one UAV is needed")
        if len(self.uavs) > MAX_UAVS:  # before the per-UAV checks
            p.append(f"uavs: {len(self.uavs):,} UAVs, more than the limit of {MAX_UAVS:,}")
            p.raise_if_any()
        self._check_ids(p)
        boxes = _bounding_boxes([r for _, _, r in self.regions.all()])
        self._check_regions(p, boxes)
        self._check_uavs(p, boxes)
        p.raise_if_any()

    def _check_ids(self, p: _Problems) -> None:
        seen: dict[str, str] = {}
        for kind, i, region in self.regions.all():
            path = f"regions.{kind}[{i}].id"
            p.check(
                region.id not in seen,
                path,
                f"duplicate id {region.id!r} (also {seen.get(region.id)})",
            )
            seen.setdefault(region.id, path)
        uav_ids: dict[str, int] = {}
        for i, uav in enumerate(self.uavs):
            p.check(
                uav.id not in uav_ids,
                f"uavs[{i}].id",
                f"duplicate id {uav.id!r} (also uavs[{uav_ids.get(uav.id)}])",
            )
            uav_ids.setdefault(uav.id, i)
        # the distance table names the UAVs' points "<uav>.start" and "<uav>.final"
        points = {f"{u.id}.{end}": f"uavs[{i}].{end}" for i, u in enumerate(self.uavs)
                  for end in ("start", "final")}
        for region_id, path in seen.items():
            p.check(region_id not in points, path,
                    f"id {region_id!r} is also the name of {points.get(region_id)}")

    def _check_regions(self, p: _Problems, boxes: np.ndarray) -> None:
        regions = self.regions.all()
        width, height = self.roi.width_ft, self.roi.height_ft
        for kind, i, r in regions:
            e, n = r.polygon[:, 0], r.polygon[:, 1]
            outside = np.flatnonzero((e < 0) | (e > width) | (n < 0) | (n > height))
            p.check(
                not outside.size,
                f"regions.{kind}[{i}].polygon",
                f"vertex {outside[0] if outside.size else 0} outside the ROI "
                f"[0, {width:g}] x [0, {height:g}]",
            )
        self._check_overlaps(p, regions, boxes)
        # Distances and forces use DR centres (§5.3.1, §3.2): a concave DR's centroid may not
        # lie inside an FR.
        n_dr = len(self.regions.desired)
        for i, dr in enumerate(self.regions.desired):
            for k in _regions_holding(regions, boxes, dr.center, first=n_dr):
                p.append(
                    f"regions.desired[{i}].polygon: centre ({dr.center[0]:.0f}, "
                    f"{dr.center[1]:.0f}) lies inside forbidden region {regions[k][2].id}"
                )

    @staticmethod
    def _check_overlaps(p: _Problems, regions: list, boxes: np.ndarray) -> None:
        """Test the pairs of regions whose bounding boxes meet, in file order, for overlap."""
        lo, hi = boxes[:, :2], boxes[:, 2:]
        apart = (lo[:, None] > hi[None]).any(axis=2) | (lo[None] > hi[:, None]).any(axis=2)
        budget = EdgePairBudget(
            EDGE_PAIRS_PER_VERTEX * sum(len(r.polygon) for _, _, r in regions)
        )
        for a, b in zip(*np.nonzero(np.triu(~apart, k=1)), strict=True):
            (ka, ia, ra), (kb, ib, rb) = regions[a], regions[b]
            try:
                overlap = polygons_overlap(ra.polygon, rb.polygon, budget=budget)
            except TooIntricateError as exc:
                p.append(f"regions: too intricate to check for overlaps ({exc}); simplify them")
                return
            p.check(
                not overlap,
                f"regions.{kb}[{ib}].polygon",
                f"overlaps {ra.id} (regions.{ka}[{ia}])",
            )

    def _check_uavs(self, p: _Problems, boxes: np.ndarray) -> None:
        n_dr = len(self.regions.desired)
        total_min = sum(u.min_drs for u in self.uavs)
        p.check(
            total_min <= n_dr,
            "uavs",
            f"sum of min_drs ({total_min}) exceeds the number of desired regions ({n_dr})",
        )
        lo, hi = self.aircraft.airspeed_fps
        wind = self.wind
        p.check(  # else some courses cannot be held at the low end of the airspeed range
            wind.speed_fps < lo, "wind",
            f"mean wind {wind.speed_fps:.4g} ft/s must be slower than the lowest commandable "
            f"airspeed aircraft.airspeed_fps[0] = {lo:g} ft/s")
        for i, u in enumerate(self.uavs):
            for name in ("start", "final"):
                e, n, _ = getattr(u, name)
                path = f"uavs[{i}].{name}"
                if not self.roi.contains(e, n):
                    p.append(f"{path}: ({e:g}, {n:g}) is outside the ROI")
                    continue
                regions = self.regions.all()
                held = _regions_holding(regions, boxes, (e, n))
                for k in held:
                    kind, _, r = regions[k]
                    p.append(f"{path}: inside {kind} region {r.id}")
                margin = self.regions.fr_margin_ft
                for r in self.regions.forbidden:
                    if margin > 0 and not any(regions[k][2] is r for k in held):
                        d = distance_to_polygon((e, n), r.polygon)
                        if d < margin:
                            p.append(f"{path}: {d:.0f} ft from forbidden region {r.id}, inside "
                                     f"its margin (regions.fr_margin_ft = {margin:g} ft)")
            p.check(
                lo <= u.start_airspeed_fps <= hi,
                f"uavs[{i}].start_airspeed_fps",
                f"{u.start_airspeed_fps:g} ft/s outside aircraft.airspeed_fps [{lo:g}, {hi:g}]",
            )
            direct = math.dist(u.start, u.final)
            speed = wind.ground_speed_fps(hi, u.final[0] - u.start[0], u.final[1] - u.start[1])
            at = (f"{hi:g} ft/s" if speed == hi else
                  f"{speed:.4g} ft/s over the ground ({hi:g} ft/s in the mean wind)")
            p.check(
                speed > 0 and direct / speed <= u.mission_time_s,
                f"uavs[{i}].mission_time_s",
                f"{u.mission_time_s:g} s is too short to fly {direct:.0f} ft from start to "
                f"final at {at}",
            )
            p.check(
                direct <= u.max_path_length_ft,
                f"uavs[{i}].max_path_length_ft",
                f"{u.max_path_length_ft:g} ft is shorter than the direct start-final "
                f"distance {direct:.0f} ft",
            )

    # ------------------------------------------------------------------ helpers

    @property
    def base_dir(self) -> Path:
        """Folder that relative paths in the file (the terrain file) are resolved against."""
        return self.source_path.parent if self.source_path is not None else Path.cwd()

    def uav_index(self, uav_id: str) -> int:
        """Index of the UAV with ``uav_id``.

        Raises
        ------
        KeyError
            If no UAV has that id.
        """
        for i, u in enumerate(self.uavs):
            if u.id == uav_id:
                return i
        raise KeyError(uav_id)

    def to_dict(self) -> dict:
        """The resolved scenario as plain YAML/JSON-able data, in the file's own keys."""
        return _to_plain(self)


def _bounding_boxes(regions: list[Region]) -> np.ndarray:
    """``(R, 4)`` bounding boxes ``(east_lo, north_lo, east_hi, north_hi)`` of the regions."""
    boxes = [np.r_[r.polygon.min(axis=0), r.polygon.max(axis=0)] for r in regions]
    return np.array(boxes, dtype=np.float64).reshape(-1, 4)


def _regions_holding(regions: list, boxes: np.ndarray, point, first: int = 0) -> list[int]:
    """Indices ``k >= first`` of the ``(kind, index, region)`` entries holding ``point``.

    Only regions whose bounding box (grown by a rounding margin) holds the point are tested:
    outside it the even-odd test is false anyway.
    """
    pt = np.asarray(point, dtype=np.float64)
    margin = 1e-9 * (1.0 + float(np.abs(boxes).max(initial=0.0)))
    near = (boxes[first:, :2] - margin <= pt).all(axis=1) & (
        pt <= boxes[first:, 2:] + margin
    ).all(axis=1)
    return [
        first + int(k)
        for k in np.flatnonzero(near)
        if point_in_polygon(pt, regions[first + k][2].polygon)
    ]


def _to_plain(obj):
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            if f.metadata.get("internal"):
                continue
            value = getattr(obj, f.name)
            key = f.metadata.get("yaml", f.name)
            if "scale" in f.metadata:
                value = _scaled(value, 1.0 / f.metadata["scale"])
            if value is None and "none" in f.metadata:
                value = f.metadata["none"]
            out[key] = _to_plain(value)
        return out
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple | list):
        return [_to_plain(v) for v in obj]
    if isinstance(obj, float) and math.isinf(obj):
        return None
    return obj


def _scaled(value, factor):
    if isinstance(value, tuple):
        return tuple(round(v * factor, 12) for v in value)
    return round(value * factor, 12)
