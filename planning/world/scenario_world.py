"""The scenario's world components (SPEC §3): ROI, terrain, aircraft, sensor, wind, regions, UAVs.

One frozen dataclass per component, each checking its own invariants in ``__post_init__``
and raising one :class:`~planning.world.scenario_checks.ScenarioError` with all of its
problems (:mod:`planning.world.scenario_checks`). :class:`~planning.world.scenario.Scenario`
(which re-exports them) checks what needs several at once.

Units follow SPEC §2: feet, seconds, radians (degrees only where a YAML key says ``_deg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from planning.world.geometry import (
    EdgePairBudget,
    TooIntricateError,
    as_polygon,
    polygon_area,
    polygon_centroid,
    self_intersections,
)
from planning.world.scenario_checks import (
    EDGE_PAIRS_PER_VERTEX,
    MAX_MISSION_TIME_S,
    MAX_POLYGON_VERTICES,
    MAX_REGIONS,
    MAX_ROI_CELLS,
    MAX_TOTAL_VERTICES,
    ScenarioError,
    _Problems,
    _yaml,
)

__all__ = [
    "AircraftSpec",
    "Origin",
    "Region",
    "Regions",
    "Roi",
    "SensorSpec",
    "TerrainSpec",
    "Uav",
    "WindSpec",
]


@dataclass(frozen=True)
class Roi:
    """Region of interest ``[0, width] x [0, height]`` in (east, north), in square cells.

    ``edge_margin_ft``: paths keep this far inside the ROI's edge (the strip along it counts
    as outside, SPEC §5), except near their own start and final points, which may lie on the
    edge (:data:`planning.world.arrays.EDGE_EXEMPT_MARGINS` margins around them).

    Raises
    ------
    ScenarioError
        If a size is not finite and positive, the grid has more than :data:`MAX_ROI_CELLS`
        cells, the sides are not whole multiples of ``cell_ft``, or the edge margin is
        negative or leaves less than half of either side.
    """

    width_ft: float
    height_ft: float
    cell_ft: float = 20.0
    edge_margin_ft: float = 100.0

    def __post_init__(self):
        p = _Problems.finite(self)
        p.positive(self, "width_ft", "height_ft", "cell_ft")
        p.check(self.edge_margin_ft >= 0, "edge_margin_ft",
                f"must be >= 0, got {self.edge_margin_ft:g}")
        if p:
            p.raise_if_any()
        cells = (self.width_ft / self.cell_ft) * (self.height_ft / self.cell_ft)
        if cells > MAX_ROI_CELLS:  # before anything rounds or allocates by the cell count
            p.append(
                f"cell_ft: {self.width_ft:g} x {self.height_ft:g} ft in {self.cell_ft:g} ft cells "
                f"is {cells:.3g} cells, more than the limit of {MAX_ROI_CELLS:,} (memory)"
            )
            p.raise_if_any()
        for name in ("width_ft", "height_ft"):
            cells = getattr(self, name) / self.cell_ft
            p.check(
                abs(cells - round(cells)) < 1e-9,
                name,
                f"must be a whole number of cells of {self.cell_ft:g} ft",
            )
            p.check(  # the terrain interpolates between cells: two a side at least
                cells >= 2 - 1e-9,
                name,
                f"must be at least two cells of {self.cell_ft:g} ft, got {getattr(self, name):g}",
            )
        p.check(4 * self.edge_margin_ft <= min(self.width_ft, self.height_ft), "edge_margin_ft",
                f"{self.edge_margin_ft:g} ft leaves less than half of the ROI's shorter side")
        p.raise_if_any()

    @property
    def shape(self) -> tuple[int, int]:
        """Cell-grid shape ``(rows, cols)``; row ``i`` is north, column ``j`` is east."""
        return round(self.height_ft / self.cell_ft), round(self.width_ft / self.cell_ft)

    @property
    def n_cells(self) -> int:
        """Number of cells in the grid."""
        rows, cols = self.shape
        return rows * cols

    def contains(self, east: float, north: float) -> bool:
        """Whether the point is in the closed ROI rectangle."""
        return 0.0 <= east <= self.width_ft and 0.0 <= north <= self.height_ft


@dataclass(frozen=True)
class TerrainSpec:
    """How the terrain is made: diamond-square (§6) or read from a ``.npy`` file.

    Raises
    ------
    ScenarioError
        If the method is unknown, ``roughness`` is outside (0, 1], the height range is empty,
        or ``file`` is missing for the file method.
    """

    method: Literal["diamond-square", "file"] = "diamond-square"
    seed: int = 0
    roughness: float = 0.55
    min_ft: float = 0.0
    max_ft: float = 1200.0
    file: str | None = None

    def __post_init__(self):
        p = _Problems.finite(self)
        if self.file is not None and self.method == "diamond-square":
            object.__setattr__(self, "method", "file")
        p.check(
            self.method in ("diamond-square", "file"),
            "method",
            f"unknown terrain method {self.method!r} (diamond-square or file)",
        )
        p.check(
            0.0 < self.roughness <= 1.0, "roughness", f"must be in (0, 1], got {self.roughness}"
        )
        p.check(0 <= self.seed < 2**63, "seed", f"must be in [0, 2**63), got {self.seed}")
        p.check(
            self.max_ft > self.min_ft,
            "max_ft",
            f"must be greater than min_ft ({self.min_ft:g}), got {self.max_ft:g}",
        )
        p.check(self.method != "file" or bool(self.file), "file", "required for method 'file'")
        p.check("\0" not in (self.file or ""), "file", "must not contain a NUL character")
        p.raise_if_any()


@dataclass(frozen=True)
class AircraftSpec:
    """Which aircraft flies, the airspeed range the planner may command, and the AGL floor.

    Raises
    ------
    ScenarioError
        If the airspeed range is empty or not positive, or ``min_agl_ft`` is negative.
    """

    model: str = "aerosonde"
    airspeed_fps: tuple[float, float] = (55.0, 95.0)
    min_agl_ft: float = 300.0

    def __post_init__(self):
        p = _Problems.finite(self)
        lo, hi = self.airspeed_fps
        p.check(
            0 < lo < hi, "airspeed_fps", f"must be [low, high] with 0 < low < high, got {[lo, hi]}"
        )
        p.check(self.min_agl_ft >= 0, "min_agl_ft", f"must be >= 0, got {self.min_agl_ft}")
        p.check(bool(self.model), "model", "must name an aircraft")
        p.raise_if_any()

    @property
    def cruise_fps(self) -> float:
        """Mid-range airspeed, used where the plan needs one nominal speed."""
        return 0.5 * (self.airspeed_fps[0] + self.airspeed_fps[1])


@dataclass(frozen=True)
class SensorSpec:
    """Fixed downward camera: three nested square footprints (§3.1, Fig. 2).

    Ring ``k`` has half base edge ``agl * tan(view_angle_k / 2)`` (SPEC §5) and resolution
    weight ``alpha_k`` (eq. 5: ``alpha_1 >= alpha_2 >= alpha_3``).

    Raises
    ------
    ScenarioError
        If angles are not increasing within (0, 180) deg or weights are not non-increasing
        and positive.
    """

    view_angles_rad: tuple[float, float, float] = field(
        default=(math.radians(10), math.radians(20), math.radians(30)),
        metadata=_yaml("view_angles_deg", scale=math.pi / 180.0),
    )
    ring_weights: tuple[float, float, float] = (1.0, 0.6, 0.3)

    def __post_init__(self):
        p = _Problems.finite(self)
        a = self.view_angles_rad
        p.check(
            0 < a[0] < a[1] < a[2] < math.pi,
            "view_angles_deg",
            "must be increasing and inside (0, 180)",
        )
        w = self.ring_weights
        p.check(
            w[0] >= w[1] >= w[2] > 0,
            "ring_weights",
            "must be positive and non-increasing (eq. 5: alpha_1 >= alpha_2 >= alpha_3)",
        )
        p.raise_if_any()


@dataclass(frozen=True)
class WindSpec:
    """Mean wind and turbulence the UAVs fly in (SPEC §13).

    ``east_fps``/``north_fps`` is the mean wind, the direction the air moves *toward* (a wind
    from the west is ``east_fps > 0``); the planner plans every path for it. ``gusts`` is the
    Dryden turbulence level (MIL-F-8785C) that ``uavplan robustness`` re-flies the plan in
    by default, its white noise spawned from the run seed and ``seed``.

    Raises
    ------
    ScenarioError
        If a number is not finite, the level is unknown or the seed is out of range.
    """

    east_fps: float = 0.0
    north_fps: float = 0.0
    gusts: Literal["none", "light", "moderate"] = "none"
    seed: int = 0

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(self.gusts in ("none", "light", "moderate"), "gusts",
                f"must be one of none, light, moderate, got {self.gusts!r}")
        p.check(0 <= self.seed < 2**63, "seed", f"must be in [0, 2**63), got {self.seed}")
        p.raise_if_any()

    @property
    def speed_fps(self) -> float:
        """Mean wind speed."""
        return math.hypot(self.east_fps, self.north_fps)

    def ground_speed_fps(self, airspeed_fps: float, east: float, north: float) -> float:
        """Ground speed along the direction ``(east, north)`` at ``airspeed_fps`` (wind triangle).

        ``airspeed_fps`` itself in still air or for a zero direction; 0 if the cross wind is
        as fast as the aircraft (:func:`planning.flight.wind.ground_speed`).
        """
        from planning.flight.wind import ground_speed

        return ground_speed(airspeed_fps, self.east_fps, self.north_fps, east, north)


@dataclass(frozen=True, eq=False)
class Region:
    """A desired (DR) or forbidden (FR) region: a simple polygon in (east, north) ft.

    Raises
    ------
    ScenarioError
        If the polygon has more than :data:`MAX_POLYGON_VERTICES` or fewer than 3 vertices, a
        vertex that is not finite, zero area, crosses itself, or is too intricate to check.
    """

    id: str
    polygon: np.ndarray = field(metadata={"kind": "polygon"})

    def __post_init__(self):
        n = len(self.polygon)
        if n > MAX_POLYGON_VERTICES:  # before any geometry
            raise ScenarioError(
                [f"polygon: {n:,} vertices, more than the limit of {MAX_POLYGON_VERTICES:,}"]
            )
        p = _Problems()
        poly = as_polygon(self.polygon)
        poly.setflags(write=False)
        object.__setattr__(self, "polygon", poly)
        p.check(bool(self.id), "id", "must not be empty")
        bad = np.flatnonzero(~np.isfinite(poly).all(axis=1))
        if bad.size:
            p.append(f"polygon[{bad[0]}]: must be finite numbers, got {poly[bad[0]].tolist()}")
            p.raise_if_any()
        p.check(len(poly) >= 3, "polygon", f"needs at least 3 vertices, got {len(poly)}")
        if len(poly) >= 3:
            self._check_simple(p, poly)
        p.raise_if_any()

    @staticmethod
    def _check_simple(p: _Problems, poly: np.ndarray) -> None:
        budget = EdgePairBudget(EDGE_PAIRS_PER_VERTEX * len(poly))
        try:
            crossings = self_intersections(poly, budget=budget)
        except TooIntricateError as exc:
            p.append(f"polygon: too intricate to check for crossings ({exc}); simplify it")
            return
        p.check(
            not crossings,
            "polygon",
            "self-intersecting (edges " + ", ".join(f"{i}-{j}" for i, j in crossings[:3]) + ")",
        )
        if not crossings:
            with np.errstate(over="ignore", invalid="ignore"):  # absurd coordinates: NaN area
                area = polygon_area(poly)
            p.check(area > 0 or math.isnan(area), "polygon", "has zero area")

    def __eq__(self, other):
        if not isinstance(other, Region):
            return NotImplemented
        return self.id == other.id and np.array_equal(self.polygon, other.polygon)

    __hash__ = None

    @cached_property
    def center(self) -> np.ndarray:
        """Area centroid ``(east, north)`` in ft."""
        return polygon_centroid(self.polygon)

    @cached_property
    def area_ft2(self) -> float:
        """Polygon area in ft² (the rasterized area is in :mod:`planning.world.regions`)."""
        return polygon_area(self.polygon)


@dataclass(frozen=True)
class Regions:
    """Desired and forbidden regions, in file order (their index is their raster label).

    ``fr_margin_ft``: paths keep this far from every FR (SPEC §5, [13/14]): the objective,
    the operators, the survey and the summary treat each FR grown by it as forbidden.

    Raises
    ------
    ScenarioError
        If there is no desired region, more than :data:`MAX_REGIONS` regions or more than
        :data:`MAX_TOTAL_VERTICES` vertices in all.
    """

    desired: tuple[Region, ...] = ()
    forbidden: tuple[Region, ...] = ()
    fr_margin_ft: float = 100.0

    def __post_init__(self):
        p = _Problems()
        p.check(math.isfinite(self.fr_margin_ft) and self.fr_margin_ft >= 0, "fr_margin_ft",
                f"must be a finite number >= 0, got {self.fr_margin_ft}")
        p.check(len(self.desired) > 0, "desired", "at least one desired region is needed")
        n_dr, n_fr = len(self.desired), len(self.forbidden)
        p.check(
            n_dr + n_fr <= MAX_REGIONS,
            "desired" if n_dr > MAX_REGIONS else "forbidden",
            f"{n_dr:,} desired and {n_fr:,} forbidden regions, more than the limit of "
            f"{MAX_REGIONS:,} in all",
        )
        total = 0
        for kind, i, region in self.all():
            total += len(region.polygon)
            if total > MAX_TOTAL_VERTICES:
                p.append(
                    f"{kind}[{i}].polygon: brings the regions to {total:,} vertices, more than "
                    f"the limit of {MAX_TOTAL_VERTICES:,} in all"
                )
                break
        p.raise_if_any()

    def all(self) -> list[tuple[str, int, Region]]:
        """``(kind, index, region)`` for every region, DRs first."""
        return [("desired", i, r) for i, r in enumerate(self.desired)] + [
            ("forbidden", i, r) for i, r in enumerate(self.forbidden)
        ]


@dataclass(frozen=True)
class Uav:
    """One UAV's mission: start state, final point, time and assignment limits.

    Raises
    ------
    ScenarioError
        If a number is not finite (``max_path_length_ft`` may be ``.inf``: no limit), times,
        speeds or limits are not positive, the mission is longer than
        :data:`MAX_MISSION_TIME_S`, or ``min_drs > max_drs``.
    """

    id: str
    start: tuple[float, float, float]
    final: tuple[float, float, float]
    mission_time_s: float
    start_heading_rad: float = field(
        default=0.0, metadata=_yaml("start_heading_deg", scale=math.pi / 180.0)
    )
    start_airspeed_fps: float = 70.0
    min_drs: int = 1
    max_drs: int = 1000
    max_path_length_ft: float = field(default=math.inf, metadata={"inf": True})

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(bool(self.id), "id", "must not be empty")
        p.positive(self, "mission_time_s", "start_airspeed_fps")
        p.check(
            self.mission_time_s <= MAX_MISSION_TIME_S,
            "mission_time_s",
            f"{self.mission_time_s:g} s is more than the limit of {MAX_MISSION_TIME_S:g} s (24 h)",
        )
        p.check(self.max_path_length_ft > 0, "max_path_length_ft", "must be > 0")
        p.check(self.min_drs >= 0, "min_drs", f"must be >= 0, got {self.min_drs}")
        p.check(self.max_drs >= 1, "max_drs", f"must be >= 1, got {self.max_drs}")
        p.check(
            self.min_drs <= self.max_drs,
            "min_drs",
            f"must be <= max_drs ({self.max_drs}), got {self.min_drs}",
        )
        p.raise_if_any()

    @property
    def mission_steps(self) -> int:
        """Number of 1 s heading-command intervals (§5.1)."""
        return math.ceil(self.mission_time_s)


@dataclass(frozen=True)
class Origin:
    """Where the ROI lies on the Earth (SPEC §12): its ``(0, 0)`` corner on WGS84.

    The ROI's ``(east, north)`` plane is the local East-North-Up tangent plane at the corner
    (:mod:`planning.world.geo`); altitudes above the terrain datum are above mean sea level
    plus ``alt_amsl_ft``.

    Raises
    ------
    ScenarioError
        If a number is not finite, the latitude is outside [-85, 85] deg (the tangent plane
        degenerates toward the poles) or the longitude outside [-180, 180] deg.
    """

    lat_deg: float
    lon_deg: float
    alt_amsl_ft: float = 0.0

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(-85.0 <= self.lat_deg <= 85.0, "lat_deg",
                f"must be in [-85, 85] deg, got {self.lat_deg:g}")
        p.check(-180.0 <= self.lon_deg <= 180.0, "lon_deg",
                f"must be in [-180, 180] deg, got {self.lon_deg:g}")
        p.raise_if_any()
