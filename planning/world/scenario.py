"""The scenario model: one frozen, validated dataclass per component (SPEC §3).

Every component checks its own invariants in ``__post_init__`` and raises a single
:class:`ScenarioError` listing *all* of its problems, each with its path relative to the
component (``width_ft: must be > 0``). :class:`Scenario` adds the checks that need several
components at once (regions inside the ROI, no overlaps, start/final outside every region...).
Reading YAML and prefixing paths is the loader's job (:mod:`scenarios.loader`); checks that need
the terrain or the flight model live in :mod:`scenarios.validate`.

Every number must be finite (``.inf`` only where a field says so: ``max_path_length_ft``),
and sizes are bounded by the ``MAX_*`` limits below, checked before any expensive work.

Units follow SPEC §2: feet, seconds, radians (degrees only where a YAML key says ``_deg``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np

from planning.world.geometry import (
    EdgePairBudget,
    TooIntricateError,
    as_polygon,
    distance_to_polygon,
    point_in_polygon,
    polygon_area,
    polygon_centroid,
    polygons_overlap,
    self_intersections,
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


# --------------------------------------------------------------------------- size limits
# Far above any real scenario, low enough that validation stays fast and a run fits in memory.
# The loader also enforces the counts on the YAML event stream, before anything is built.

#: Vertices of one region polygon. The paper's have 5-10; an outline traced from a map at
#: survey resolution has hundreds to a few thousand.
MAX_POLYGON_VERTICES = 10_000
#: Vertices of all regions together: bounds parsing (about 1 s for 100,000 here) and the
#: overlap checks, and keeps the FR edges the distances and operators scan manageable.
MAX_TOTAL_VERTICES = 100_000
#: Desired plus forbidden regions. The overlap check visits every pair whose bounding boxes
#: meet and the mTSP assigns every DR; the paper has 27.
MAX_REGIONS = 500
#: UAVs: each gets ``planner.islands.per_uav`` Ray actors; the paper flies 3.
MAX_UAVS = 100
#: ROI cells. The planner keeps 28 bytes a cell (:mod:`planning.world.arrays`: heights and FR
#: penalty float64, DR and FR labels and the DR-cell index int32) plus about as much again
#: while building them, and diamond-square works on the next ``(2**n + 1)``-square grid: at
#: 16e6 cells (4000 x 4000) that is about 1.2 GB at peak. The paper's ROIs have 1e6.
MAX_ROI_CELLS = 16_000_000
#: Mission time: one heading gene per second (§5.1) and every evaluation simulates all of it;
#: 24 h is 48 times the paper's 1800 s.
MAX_MISSION_TIME_S = 86_400.0
#: Candidate edge pairs per vertex the crossing checks may compare (a
#: :class:`~planning.world.geometry.EdgePairBudget`): a real outline needs a few, so this only
#: refuses contrived ones (thousands of long parallel edges), whose check would take minutes.
#: A polygon of up to 1,001 vertices fits whatever its shape.
EDGE_PAIRS_PER_VERTEX = 500


class ScenarioError(ValueError):
    """A scenario (or one of its components) is invalid.

    Parameters
    ----------
    problems : list of str
        Every problem found, each ``"path: message"``.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))

    def prefixed(self, prefix: str) -> list[str]:
        """The problems with ``prefix`` joined in front of each path."""
        return [_join(prefix, p) for p in self.problems]


def _join(prefix: str, problem: str) -> str:
    if not prefix:
        return problem
    return f"{prefix}{problem}" if problem.startswith("[") else f"{prefix}.{problem}"


class _Problems(list):
    """Collects problems during ``__post_init__`` and raises them together."""

    @classmethod
    def finite(cls, obj) -> _Problems:
        """Start collecting for component ``obj``, first refusing NaN and infinite numbers.

        Raises
        ------
        ScenarioError
            At once, naming every non-finite number in ``obj``'s own fields (later checks
            would only repeat them in other words).
        """
        problems = cls(_non_finite(obj))
        problems.raise_if_any()
        return problems

    def check(self, ok: bool, path: str, message: str) -> None:
        if not ok:
            self.append(f"{path}: {message}")

    def positive(self, obj, *names: str) -> None:
        for name in names:
            value = getattr(obj, name)
            self.check(math.isfinite(value) and value > 0, name, f"must be > 0, got {value}")

    def raise_if_any(self) -> None:
        if self:
            raise ScenarioError(list(self))


def _non_finite(obj) -> list[str]:
    """``"key: must be a finite number, got nan"`` for each NaN or infinity in ``obj``'s fields.

    Looks at float fields and tuples of floats (with the element index); ints are always
    finite, nested components check themselves. A field with metadata ``inf=True`` may be
    ``+inf`` (no limit).
    """
    problems = []
    for f in dataclasses.fields(obj):
        key = f.metadata.get("yaml", f.name)
        allow_inf = f.metadata.get("inf", False)
        for suffix, value in _floats(getattr(obj, f.name)):
            if math.isnan(value) or (math.isinf(value) and not (allow_inf and value > 0)):
                what = "a number (or .inf: no limit)" if allow_inf else "a finite number"
                problems.append(f"{key}{suffix}: must be {what}, got {value}")
    return problems


def _floats(value) -> list[tuple[str, float]]:
    if isinstance(value, float):
        return [("", value)]
    if isinstance(value, tuple):
        return [(f"[{i}]", v) for i, v in enumerate(value) if isinstance(v, float)]
    return []


def _yaml(name: str, **extra) -> dict:
    """Field metadata naming the YAML key when it differs from the attribute."""
    return {"yaml": name, **extra}


# --------------------------------------------------------------------------- world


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


# --------------------------------------------------------------------------- planner


def _check_fraction(p: _Problems, obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        p.check(0.0 <= v <= 1.0, name, f"must be in [0, 1], got {v}")


def _check_ge(p: _Problems, obj, minimum: int, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        p.check(v >= minimum, name, f"must be >= {minimum}, got {v}")


@dataclass(frozen=True)
class MtspSettings:
    """mTSP GA settings (§5.3.2–5.3.7); ``turn_weight`` is alpha of eq. 7.

    Raises
    ------
    ScenarioError
        If a count is too small or ``turn_weight`` is negative.
    """

    population: int = 100
    max_generations: int = 2000
    same_result_limit: int = 200
    turn_weight: float = 0.1

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 4, "population")
        _check_ge(p, self, 1, "max_generations", "same_result_limit")
        p.check(self.turn_weight >= 0, "turn_weight", f"must be >= 0, got {self.turn_weight}")
        p.raise_if_any()


@dataclass(frozen=True)
class SeedPathSettings:
    """Seed-path GA settings (§5.4).

    Raises
    ------
    ScenarioError
        If counts are too small, ``elites >= population`` or the rate is not a fraction.
    """

    population: int = 50
    elites: int = 3
    mutation_rate: float = 0.05
    max_generations: int = 100
    same_result_limit: int = 15

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 2, "population")
        _check_ge(p, self, 0, "elites")
        _check_ge(p, self, 1, "max_generations", "same_result_limit")
        p.check(
            self.elites < self.population,
            "elites",
            f"must be < population ({self.population}), got {self.elites}",
        )
        _check_fraction(p, self, "mutation_rate")
        p.raise_if_any()


@dataclass(frozen=True)
class FinalSettings:
    """Final GA settings (§5.5, SPEC §7).

    ``operators`` names the proposed operators the "proposed" operation applies (PFFR, CALT,
    ATES, SRDR, PTDR, PTDR2, RIDR, PTFP; any order, applied in the pseudo-code's) and the
    information operators of the "information" operation (cut_loops, sweep_new_area,
    fly_fast, descend_imaged; beyond the paper, SPEC §11). Classical crossover and mutation
    are always in the operation list (§5.5.7 line 10); their names may be listed too. An
    empty list means classical operators only. Names are checked against the operator table
    when the scenario is loaded (:mod:`scenarios.validate`). ``team_aware`` (beyond the
    paper, SPEC §11): each UAV's information counts only what it adds to the team map of the
    other UAVs' best plans, refreshed every epoch (the UAVs' epochs then run in step).
    ``route_evaluations`` (beyond the paper, SPEC §15): candidates each UAV's route search
    flies before the GA (:mod:`planning.paths.route_search`; 0: none).

    Raises
    ------
    ScenarioError
        If counts are too small, ``elites >= population`` or an operator is named twice.
    """

    population: int = 50
    elites: int = 3
    mutation_rate: float = 0.05
    max_generations: int = 200
    same_result_limit: int = 20
    operator_repeats: int = 3
    team_aware: bool = True
    route_evaluations: int = 300
    operators: tuple[str, ...] = (
        "PFFR",
        "CALT",
        "ATES",
        "SRDR",
        "PTDR",
        "PTDR2",
        "RIDR",
        "PTFP",
        "cut_loops",
        "sweep_new_area",
        "fly_fast",
        "descend_imaged",
        "crossover",
        "mutation",
    )

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 2, "population")
        _check_ge(p, self, 0, "elites")
        _check_ge(p, self, 1, "max_generations", "same_result_limit", "operator_repeats")
        _check_ge(p, self, 0, "route_evaluations")
        p.check(
            self.elites < self.population,
            "elites",
            f"must be < population ({self.population}), got {self.elites}",
        )
        _check_fraction(p, self, "mutation_rate")
        p.check(len(set(self.operators)) == len(self.operators), "operators",
                "names an operator twice")
        p.raise_if_any()


@dataclass(frozen=True)
class IslandSettings:
    """Island model (SPEC §8): islands per UAV, migration every epoch, topology.

    Raises
    ------
    ScenarioError
        If counts are too small or the topology is unknown.
    """

    per_uav: int = 2
    migration_interval: int = 5
    migrants: int = 2
    topology: Literal["ring", "full"] = "ring"

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 1, "per_uav", "migration_interval")
        _check_ge(p, self, 0, "migrants")
        p.check(
            self.topology in ("ring", "full"),
            "topology",
            f"unknown topology {self.topology!r} (ring or full)",
        )
        p.raise_if_any()

    @property
    def senders(self) -> int:
        """Islands whose migrants one island receives: 1 on a ring, all others when full."""
        if self.per_uav < 2:
            return 0
        return 1 if self.topology == "ring" else self.per_uav - 1

    @property
    def immigrants(self) -> int:
        """Individuals one island receives per migration (``migrants`` from each sender)."""
        return self.migrants * self.senders


@dataclass(frozen=True)
class WeightSettings:
    """Initial objective weights and their adaptation (§3, SPEC §5).

    ``final_point=None`` is the paper's "auto": the mean DR area (§3.3). ``final_slack_ft``
    (beyond the paper): the final-point distance that costs nothing, so that within the
    tolerance of a good plan the GA does not trade information for an end closer still.

    Raises
    ------
    ScenarioError
        If a weight is negative, ``adapt_every < 1`` or ``adapt_factor < 1``.
    """

    info: float = 1.0
    force: float = 0.1
    forbidden: float = 1.0
    final_point: float | None = field(default=None, metadata={"none": "auto"})
    energy: float = 0.01
    adapt_every: int = 10
    adapt_factor: float = 1.5
    final_slack_ft: float = 150.0

    def __post_init__(self):
        p = _Problems.finite(self)
        for name in ("info", "force", "forbidden", "energy"):
            v = getattr(self, name)
            p.check(v >= 0, name, f"must be >= 0, got {v}")
        p.check(
            self.final_point is None or self.final_point >= 0,
            "final_point",
            "must be >= 0 or 'auto'",
        )
        _check_ge(p, self, 1, "adapt_every")
        p.check(self.adapt_factor >= 1, "adapt_factor", f"must be >= 1, got {self.adapt_factor}")
        p.check(self.final_slack_ft >= 0, "final_slack_ft",
                f"must be >= 0, got {self.final_slack_ft}")
        p.raise_if_any()


@dataclass(frozen=True)
class SurveySettings:
    """How the survey grid is made (SPEC §11, :mod:`planning.paths.survey`).

    Parameters
    ----------
    overlap : float
        Lanes overlap by this share of the swath (tracking errors leave no gaps), in [0, 0.5).
    speed_fractions : tuple of float
        Candidate survey airspeeds as fractions of the commandable range (1 = its top).
    agl_factors : tuple of float
        Candidate AGLs as multiples (>= 1) of the AGL at which a full grid just fits (never
        below the lowest legal one).
    lead_turns : tuple of float
        Candidate turnaround distances (lanes begin and end this far outside the DR, so the
        aircraft is straight on them), in turn radii at the survey airspeed, >= 0.
    reserve_s : float
        Seconds kept free at the end of the mission (the capture of the final point).
    spacing_factors : tuple of float
        Candidate lane spacings at the lowest AGL, as shares (in (0, 1]) of the outer
        footprint's spacing; 1 is a first pass with denser-pass lanes where time is left, a
        smaller share one finer grid (:attr:`planning.paths.routes.RouteSpec.spacing_factor`).

    Raises
    ------
    ScenarioError
        On an overlap outside [0, 0.5), no candidates, a fraction outside [0, 1], a factor
        below 1, a negative turnaround distance or a negative reserve.
    """

    overlap: float = 0.05
    speed_fractions: tuple[float, ...] = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1,
                                          0.0)
    agl_factors: tuple[float, ...] = (1.0,)
    lead_turns: tuple[float, ...] = (0.0,)
    reserve_s: float = 10.0
    spacing_factors: tuple[float, ...] = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(0.0 <= self.overlap < 0.5, "overlap", f"must be in [0, 0.5), got {self.overlap}")
        p.check(bool(self.speed_fractions) and all(0.0 <= f <= 1.0 for f in self.speed_fractions),
                "speed_fractions", "must be one or more fractions in [0, 1]")
        p.check(bool(self.agl_factors) and all(f >= 1.0 for f in self.agl_factors),
                "agl_factors", "must be one or more factors >= 1")
        p.check(bool(self.lead_turns) and all(f >= 0.0 for f in self.lead_turns), "lead_turns",
                "must be one or more distances >= 0")
        p.check(self.reserve_s >= 0, "reserve_s", f"must be >= 0, got {self.reserve_s}")
        p.check(bool(self.spacing_factors) and all(0.0 < f <= 1.0 for f in self.spacing_factors),
                "spacing_factors", "must be one or more factors in (0, 1]")
        p.raise_if_any()


@dataclass(frozen=True)
class PlannerSettings:
    """Every planner setting, with defaults, beside the scenario (SPEC §3).

    Raises
    ------
    ScenarioError
        If the seed is negative or the distance method is unknown.
    """

    seed: int = 1
    distance_method: Literal["visibility", "pattern-search"] = "visibility"
    mtsp: MtspSettings = MtspSettings()
    seed_path: SeedPathSettings = SeedPathSettings()
    final: FinalSettings = FinalSettings()
    islands: IslandSettings = IslandSettings()
    weights: WeightSettings = WeightSettings()
    survey: SurveySettings = SurveySettings()

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(self.seed >= 0, "seed", f"must be >= 0, got {self.seed}")
        p.check(
            self.distance_method in ("visibility", "pattern-search"),
            "distance_method",
            f"unknown method {self.distance_method!r} (visibility or pattern-search)",
        )
        _check_counts(p, self)
        p.raise_if_any()


def _check_counts(p: _Problems, planner: PlannerSettings) -> None:
    """The counts that only make sense against a count of another section.

    Immigrants replace an island's worst individuals and must leave its elites alone:
    ``islands.immigrants <= population - elites`` in each GA stage (``elites < population``
    is the stage's own check). Weight adaptation and migration must happen at least once in
    the longer GA stage: ``weights.adapt_every <= max_generations`` and, when islands exchange
    migrants, ``islands.migration_interval < max_generations`` (a UAV's islands migrate after
    an epoch only if it goes on).
    """
    isl = planner.islands
    stages = (("seed_path", planner.seed_path), ("final", planner.final))
    for name, st in stages:
        room = st.population - st.elites
        if isl.immigrants <= room or st.elites >= st.population:
            continue
        who = (f"{isl.migrants} from each of {isl.senders} islands (topology full): "
               f"{isl.immigrants} immigrants" if isl.senders > 1
               else f"{isl.migrants} immigrants")
        p.append(f"islands.migrants: {who} would replace more individuals of an island than "
                 f"{name}.population - {name}.elites = {st.population} - {st.elites} = {room} "
                 "(immigrants replace the worst, never the elites)")
    longest, gens = max(((st.max_generations, n) for n, st in stages), key=lambda x: x[0])
    p.check(planner.weights.adapt_every <= longest, "weights.adapt_every",
            f"must be <= the longer stage's max_generations ({gens}.max_generations = "
            f"{longest}), got {planner.weights.adapt_every}: the weights would never adapt "
            "(adapt_factor: 1 keeps them fixed)")
    if isl.immigrants > 0:
        p.check(isl.migration_interval < longest, "islands.migration_interval",
                f"must be < the longer stage's max_generations ({gens}.max_generations = "
                f"{longest}), got {isl.migration_interval}: islands would never exchange "
                "migrants (migrants: 0 keeps them apart)")


# --------------------------------------------------------------------------- scenario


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
    terrain: TerrainSpec = TerrainSpec()
    aircraft: AircraftSpec = AircraftSpec()
    sensor: SensorSpec = SensorSpec()
    wind: WindSpec = WindSpec()
    planner: PlannerSettings = PlannerSettings()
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
