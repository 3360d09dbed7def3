"""Fleet scenarios of any size, feasible by construction (SPEC §16).

``uavplan scenario generate --uavs N --drs M --frs K --roi-ft L --seed S`` writes a version-1
scenario (SPEC §3) that the project's own loader accepts, in the style of the shipped paper
scenarios (:mod:`scenarios.generate_paper`): irregular star-shaped polygons of varied size in
a square ROI over diamond-square terrain. Everything follows from the parameters and one
:class:`numpy.random.Generator` seeded with ``S``: the same parameters give the same bytes.

How the scenario is built (``docs/decisions.md``, "Fleet scenario generator"):

- **Grid.** ``cell_ft``: the smallest whole number of feet, at least 20 ft (the paper's), that
  divides ``L`` and keeps the grid at most :data:`MAX_SIDE_CELLS` cells a side (the paper's
  1000 x 1000 grid; ``L / 1000`` when no whole number does). A cell counts as imaged when its
  centre lies in a footprint, so a cell must stay small beside the footprint (the inner ring's
  edge is 52 ft at the 300 ft minimum AGL, the outer swath 225 ft at the assignment's 420 ft):
  up to a 52,000 ft side the cells are at most 52 ft.
- **Bases.** UAV ``i`` starts and ends at its base, on the ROI's border: the bases are spread
  evenly (random phase) along the square :data:`EDGE_EXEMPT_MARGINS` edge margins inside the
  edge, where the edge strip's exemption around a path's own start and final points reaches
  the edge. It starts heading for the ROI's centre at 70 ft/s, ``start_alt`` = the terrain's
  top + ``min_agl_ft`` + 500 ft (rounded up to 100 ft), and ends 200–500 ft higher.
- **Regions.** DRs, then FRs, as discs placed by rejection sampling with clearances, one
  polygon inside each disc (:func:`scenarios.generate_paper.random_polygon`): between two discs
  ``2 (fr_margin_ft + cell diagonal / 2) + CORRIDOR_FT`` (two grown FR rasters still leave a
  corridor), from the ROI's edge ``edge_margin_ft + fr_margin_ft + cell diagonal / 2 +
  CORRIDOR_FT``, from every base :data:`FR_BASE_CLEARANCE_FT` (an FR) or
  :data:`DR_BASE_CLEARANCE_FT` (a DR). Radii scale with the room per region ``L / sqrt(M+K)``,
  capped at the paper scenarios' sizes and never below three cells.
- **Mission time.** The same for every UAV, from a reference assignment of the DRs that the
  mTSP itself could return (between ``min_drs`` and ``ceil(M/N)`` DRs a UAV, the least total
  base-to-centre distance: :func:`reference_shares`) and a nearest-neighbour tour through each
  share's DR centres from the base back to it (:func:`mission_time_s`)::

      T_j = SAFETY * (tour_j + area_j / (LANE_EFFICIENCY * w)) / V + RESERVE_S
      mission_time_s = max_j T_j, rounded up to a whole minute

  ``V`` the cruise airspeed (the middle of ``aircraft.airspeed_fps``); ``area_j / (LANE_EFFICIENCY
  * w)`` is the assignment's own imaging workload (:mod:`planning.assignment.shares`: ``w`` the
  outer footprint's swath at ``min_agl_ft + SERVICE_AGL_MARGIN_FT``). ``max_path_length_ft`` is
  the mission time at cruise (what the mTSP uses anyway), so the reference assignment, imaging
  included, fits the mTSP's path-length limit with a ``SAFETY`` margin for FR detours, climbs
  and turns: the mTSP has a feasible assignment, and every tour it may return is flyable to
  the final point at cruise within the mission time.
- **DRs per UAV.** With ``q = M // N``: ``min_drs = max(q - 1, min(q, 1))`` (one when a UAV
  has one or two DRs to its share, none when there are fewer DRs than UAVs), ``max_drs =
  ceil(M / N) + 1``; so ``sum(min_drs) <= M <= sum(max_drs)``.

The text is validated by :func:`scenarios.loader.parse_scenario` and
:func:`scenarios.validate.check_environment` before :func:`generate` returns it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planning.assignment.shares import LANE_EFFICIENCY, SERVICE_AGL_MARGIN_FT
from planning.world.arrays import EDGE_EXEMPT_MARGINS
from planning.world.geometry import polygon_area, polygon_centroid
from planning.world.scenario import (
    MAX_MISSION_TIME_S,
    MAX_REGIONS,
    MAX_UAVS,
    AircraftSpec,
    Regions,
    Roi,
    SensorSpec,
)
from scenarios.generate_paper import PLANNER_LINES, random_polygon

__all__ = [
    "CORRIDOR_FT",
    "DR_BASE_CLEARANCE_FT",
    "FR_BASE_CLEARANCE_FT",
    "MAX_ROI_FT",
    "MAX_SIDE_CELLS",
    "RESERVE_S",
    "SAFETY",
    "SERVICE_AGL_FT",
    "GeneratedScenario",
    "GeneratorError",
    "GeneratorParams",
    "generate",
    "mission_time_s",
    "reference_shares",
    "render",
    "write_scenario",
]

#: Most cells along a side of the ROI: the paper's grid (20,000 ft in 20 ft cells).
MAX_SIDE_CELLS = 1000
#: Finest cell: the paper's 20 ft.
MIN_CELL_FT = 20.0
#: Largest ROI side the generator makes (190 miles; a 24 h mission crosses 8 million ft).
MAX_ROI_FT = 1_000_000.0
#: Free width left between two regions' grown keep-out areas, and between one and the edge strip.
CORRIDOR_FT = 150.0
#: No FR closer than this to a base (start and final point): room to climb out, turn and
#: loiter (the route engine's loiter circle has a radius of about 635 ft) clear of FRs.
FR_BASE_CLEARANCE_FT = 1500.0
#: No DR closer than this to a base (a start or final point may not lie in a region).
DR_BASE_CLEARANCE_FT = 600.0
#: Safety factor of the mission-time estimate (FR detours, climbs, turns onto the lanes).
SAFETY = 1.3
#: Seconds added to every mission (the altitude change and the capture of the final point).
RESERVE_S = 120.0
#: Candidates drawn per rejection-sampling batch and batches per region.
_BATCH, _BATCHES = 256, 80
#: Largest DR / FR disc radius (the paper scenarios'), and as a share of ``L / sqrt(M + K)``.
_DR_RADIUS_CAP_FT, _FR_RADIUS_CAP_FT = 1700.0, 1200.0
_DR_RADIUS_SHARE, _FR_RADIUS_SHARE = 0.32, 0.22
#: Smallest radius over the largest, per kind (the paper's ranges: 900-1700, 500-1200).
_DR_SPREAD, _FR_SPREAD = 0.55, 0.45
#: Smallest disc radius in cells (a DR must hold cells to image), and in feet.
_MIN_RADIUS_CELLS, _DR_MIN_FT, _FR_MIN_FT = 3.0, 250.0, 150.0

# What the generated files fly and see: the shipped defaults, written out in every file.
_AIRCRAFT = AircraftSpec()
_SENSOR = SensorSpec()
_EDGE_MARGIN_FT = next(f.default for f in dataclasses.fields(Roi) if f.name == "edge_margin_ft")
_FR_MARGIN_FT = next(f.default for f in dataclasses.fields(Regions) if f.name == "fr_margin_ft")
SERVICE_AGL_FT = _AIRCRAFT.min_agl_ft + SERVICE_AGL_MARGIN_FT
_START_AIRSPEED_FPS = 70.0
_OPTIONS = {"uavs": "--uavs", "drs": "--drs", "frs": "--frs", "roi_ft": "--roi-ft",
            "seed": "--seed", "name": "--name"}
_PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


class GeneratorError(ValueError):
    """Parameters the generator cannot make a scenario from.

    Parameters
    ----------
    problems : list of (str, str)
        ``(field, message)`` per problem; ``field`` is a :class:`GeneratorParams` field.
    """

    def __init__(self, problems: list[tuple[str, str]]):
        self.problems = list(problems)
        super().__init__("\n".join(f"{f}: {m}" for f, m in self.problems))

    def option_lines(self) -> list[str]:
        """The problems as ``--option: message``, naming the command-line option."""
        return [f"{_OPTIONS.get(f, f)}: {m}" for f, m in self.problems]


def _is_int(x) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


@dataclass(frozen=True)
class GeneratorParams:
    """What ``uavplan scenario generate`` is given (validated on construction).

    Parameters
    ----------
    uavs : int
        Fleet size, 1 to :data:`planning.world.scenario.MAX_UAVS`.
    drs : int
        Desired regions, at least 1.
    frs : int
        Forbidden regions, at least 0; ``drs + frs <= MAX_REGIONS``.
    roi_ft : float
        Side of the square ROI in ft, finite, positive, at most :data:`MAX_ROI_FT`.
    seed : int
        Seed of the generator, ``>= 0``.
    name : str, optional
        The scenario's ``name`` (default ``gen-<N>uav-<M>dr-<K>fr-<L>ft-s<S>``).

    Raises
    ------
    GeneratorError
        With every problem, each naming its field.
    """

    uavs: int
    drs: int
    frs: int
    roi_ft: float
    seed: int
    name: str | None = None

    def __post_init__(self):
        problems: list[tuple[str, str]] = []

        def whole(field: str, low: int, high: int | None = None) -> bool:
            v = getattr(self, field)
            if not _is_int(v):
                problems.append((field, f"must be a whole number, got {v!r}"))
                return False
            if v < low:
                problems.append((field, f"must be at least {low}, got {v}"))
                return False
            if high is not None and v > high:
                problems.append((field, f"must be at most {high}, got {v}"))
                return False
            return True

        whole("uavs", 1, MAX_UAVS)
        ok = whole("drs", 1, MAX_REGIONS) & whole("frs", 0, MAX_REGIONS)
        if ok and self.drs + self.frs > MAX_REGIONS:
            problems.append(("frs", f"--drs {self.drs} and --frs {self.frs} make more than the "
                                    f"limit of {MAX_REGIONS} regions in all"))
        whole("seed", 0)
        L = self.roi_ft
        if isinstance(L, bool) or not isinstance(L, int | float | np.integer | np.floating):
            problems.append(("roi_ft", f"must be a number of feet, got {L!r}"))
        elif not (math.isfinite(L) and 0 < L <= MAX_ROI_FT):
            problems.append(("roi_ft", f"must be a side in (0, {MAX_ROI_FT:,.0f}] ft, got {L}"))
        else:
            object.__setattr__(self, "roi_ft", float(L))
        if self.name is not None and (not isinstance(self.name, str) or not self.name.strip()
                                      or not self.name.isprintable() or len(self.name) > 200):
            problems.append(("name", f"must be a non-empty printable name of at most 200 "
                                     f"characters, got {self.name!r}"))
        if problems:
            raise GeneratorError(problems)

    @property
    def scenario_name(self) -> str:
        """The scenario's ``name``."""
        if self.name is not None:
            return self.name
        return (f"gen-{self.uavs}uav-{self.drs}dr-{self.frs}fr-{_num(self.roi_ft)}ft-"
                f"s{self.seed}")

    @property
    def command(self) -> str:
        """The command line that makes this scenario."""
        line = (f"uavplan scenario generate --uavs {self.uavs} --drs {self.drs} --frs {self.frs} "
                f"--roi-ft {_num(self.roi_ft)} --seed {self.seed}")
        if self.name is not None:
            line += f" --name {_quoted(self.name)}"
        return line


@dataclass(frozen=True)
class GeneratedScenario:
    """A generated scenario's text and the figures it was made from.

    Attributes
    ----------
    params : GeneratorParams
    text : str
        The YAML document.
    cell_ft, mission_time_s, max_path_length_ft : float
    shares : tuple of tuple of int
        Per UAV, the reference share of DR indices the mission time was estimated for.
    tours_ft, areas_ft2, times_s : tuple of float
        Per UAV: the reference tour, the share's DR area, and ``T_j``.
    """

    params: GeneratorParams
    text: str
    cell_ft: float
    mission_time_s: float
    max_path_length_ft: float
    shares: tuple[tuple[int, ...], ...]
    tours_ft: tuple[float, ...]
    areas_ft2: tuple[float, ...]
    times_s: tuple[float, ...]


# --------------------------------------------------------------------------- sizes


def cell_size_ft(side_ft: float) -> float:
    """The grid's cell edge for a square side (module docstring, "Grid")."""
    low = max(MIN_CELL_FT, side_ft / MAX_SIDE_CELLS)
    if float(side_ft).is_integer():
        side = int(side_ft)
        first = math.ceil(low - 1e-9)
        for c in range(first, 2 * first + 1):
            if side % c == 0:
                return float(c)
    cells = max(2, min(MAX_SIDE_CELLS, math.floor(side_ft / MIN_CELL_FT)))
    return side_ft / cells


def swath_ft() -> float:
    """The assignment's imaging swath: ``2 h tan(a_3 / 2)`` at :data:`SERVICE_AGL_FT`."""
    return 2.0 * SERVICE_AGL_FT * math.tan(_SENSOR.view_angles_rad[2] / 2.0)


def mission_time_s(tour_ft: float, area_ft2: float) -> float:
    """``T_j`` of a UAV's share (module docstring, "Mission time"), before rounding.

    Parameters
    ----------
    tour_ft : float
        The share's tour from the base through the DR centres and back.
    area_ft2 : float
        The share's DR area.

    Returns
    -------
    float
        ``SAFETY * (tour + area / (LANE_EFFICIENCY * swath)) / cruise + RESERVE_S`` in s.
    """
    service_ft = area_ft2 / (LANE_EFFICIENCY * swath_ft())
    return SAFETY * (tour_ft + service_ft) / _AIRCRAFT.cruise_fps + RESERVE_S


@dataclass(frozen=True)
class _Clearances:
    cell_ft: float
    gap_ft: float  # between two region discs
    edge_ft: float  # from a disc to the ROI's edge
    radii: dict  # kind -> (low, high)


def _clearances(p: GeneratorParams, cell: float) -> _Clearances:
    half_diag = cell * math.sqrt(0.5)
    gap = 2.0 * (_FR_MARGIN_FT + half_diag) + CORRIDOR_FT
    edge = _EDGE_MARGIN_FT + _FR_MARGIN_FT + half_diag + CORRIDOR_FT
    room = p.roi_ft / math.sqrt(p.drs + p.frs)
    radii = {}
    for kind, cap, share, spread, floor in (
        ("DR", _DR_RADIUS_CAP_FT, _DR_RADIUS_SHARE, _DR_SPREAD, _DR_MIN_FT),
        ("FR", _FR_RADIUS_CAP_FT, _FR_RADIUS_SHARE, _FR_SPREAD, _FR_MIN_FT),
    ):
        low_ft = max(floor, _MIN_RADIUS_CELLS * cell)
        high = max(min(cap, share * room), low_ft / spread)
        radii[kind] = (spread * high, high)
    return _Clearances(cell, gap, edge, radii)


class _NoRoom(Exception):
    """A region disc found no place (internal: :func:`plan` explains it)."""


def _suggest_side(p: GeneratorParams) -> float | None:
    """The first side of 1.25, 1.25², … times ``L`` (whole 1000 ft) where this seed fits."""
    side = p.roi_ft
    for _ in range(12):
        side = 1000.0 * math.ceil(side * 1.25 / 1000.0)
        if side > MAX_ROI_FT:
            return None
        try:
            _layout(dataclasses.replace(p, roi_ft=side))
        except _NoRoom:
            continue
        return side
    return None


def _too_small(p: GeneratorParams, c: _Clearances) -> GeneratorError:
    suggest = _suggest_side(p)
    hint = f"; try --roi-ft {_num(suggest)} or more" if suggest else ""
    return GeneratorError([(
        "roi_ft",
        f"{_num(p.roi_ft)} ft is too small for {p.drs} DRs and {p.frs} FRs with their "
        f"clearances ({_num(round(c.gap_ft))} ft between regions, {_num(round(c.edge_ft))} ft "
        f"from the edge, {_num(FR_BASE_CLEARANCE_FT)} ft from each of the {p.uavs} bases to "
        f"an FR, {_num(DR_BASE_CLEARANCE_FT)} ft to a DR){hint}",
    )])


# --------------------------------------------------------------------------- layout


def _bases(p: GeneratorParams, rng: np.random.Generator) -> np.ndarray:
    """``(N, 2)`` base points spread evenly along the inset border (module docstring)."""
    inset = EDGE_EXEMPT_MARGINS * _EDGE_MARGIN_FT
    side = p.roi_ft - 2.0 * inset
    phase = rng.uniform(0.0, 1.0)
    out = []
    for i in range(p.uavs):
        t = ((phase + i) / p.uavs % 1.0) * 4.0 * side
        k, s = int(t // side) % 4, t % side
        e, n = [(s, 0.0), (side, s), (side - s, side), (0.0, side - s)][k]
        out.append((round(inset + e), round(inset + n)))
    return np.array(out, dtype=np.float64)


def _place(p: GeneratorParams, c: _Clearances, bases: np.ndarray,
           rng: np.random.Generator) -> list[tuple[str, np.ndarray, float]]:
    """Non-overlapping discs ``(kind, centre, radius)``, DRs first (rejection sampling).

    Raises
    ------
    _NoRoom
        If a disc finds no place (the ROI is too small for the regions).
    """
    L = p.roi_ft
    placed_c = np.empty((0, 2))
    placed_r = np.empty(0)
    discs = []
    for kind in ["DR"] * p.drs + ["FR"] * p.frs:
        lo, hi = c.radii[kind]
        keep = FR_BASE_CLEARANCE_FT if kind == "FR" else DR_BASE_CLEARANCE_FT
        for _ in range(_BATCHES):
            r = rng.uniform(lo, hi, _BATCH)
            span = L - 2.0 * (r + c.edge_ft)
            u = rng.uniform(0.0, 1.0, (_BATCH, 2))
            if (span <= 0).all():
                continue
            centre = (r + c.edge_ft)[:, None] + u * np.maximum(span, 0.0)[:, None]
            ok = span > 0
            d_base = np.hypot(*(centre[:, None, :] - bases[None, :, :]).transpose(2, 0, 1))
            ok &= (d_base >= keep + r[:, None]).all(axis=1)
            if len(placed_r):
                d = np.hypot(*(centre[:, None, :] - placed_c[None, :, :]).transpose(2, 0, 1))
                ok &= (d >= r[:, None] + placed_r[None, :] + c.gap_ft).all(axis=1)
            hits = np.flatnonzero(ok)
            if hits.size:
                k = hits[0]
                placed_c = np.vstack([placed_c, centre[k]])
                placed_r = np.append(placed_r, r[k])
                discs.append((kind, centre[k], float(r[k])))
                break
        else:
            raise _NoRoom
    return discs


def reference_shares(bases: np.ndarray, centres: np.ndarray, min_drs: int,
                     cap: int) -> list[list[int]]:
    """A DR assignment the mTSP could return: the least total base-to-centre distance.

    Parameters
    ----------
    bases : ndarray, shape (N, 2)
        The UAVs' bases.
    centres : ndarray, shape (M, 2)
        The DRs' centroids.
    min_drs, cap : int
        Fewest and most DRs a UAV gets (``N * min_drs <= M <= N * cap``).

    Returns
    -------
    list of list of int
        Per UAV, its DR indices in increasing order; every DR in exactly one share.

    Notes
    -----
    A linear assignment of the DRs to ``cap`` slots per UAV, the first ``min_drs`` of which
    carry a bonus larger than any distance sum, so that every UAV gets at least ``min_drs``.
    """
    from scipy.optimize import linear_sum_assignment

    n, m = len(bases), len(centres)
    d = np.hypot(*(centres[:, None, :] - bases[None, :, :]).transpose(2, 0, 1))  # (M, N)
    bonus = np.where(np.arange(cap) < min_drs, 2.0 * m * (float(d.max()) + 1.0), 0.0)
    cost = (d[:, :, None] - bonus[None, None, :]).reshape(m, n * cap)
    rows, cols = linear_sum_assignment(cost)
    shares: list[list[int]] = [[] for _ in range(n)]
    for dr, slot in sorted(zip(rows.tolist(), cols.tolist(), strict=True)):
        shares[slot // cap].append(dr)
    return shares


def _tour_ft(base: np.ndarray, points: np.ndarray) -> float:
    """Nearest-neighbour tour from ``base`` through ``points`` and back (Euclidean)."""
    here, left, total = base, list(range(len(points))), 0.0
    while left:
        k = min(left, key=lambda i: (math.dist(here, points[i]), i))
        total += math.dist(here, points[k])
        here = points[k]
        left.remove(k)
    return total + math.dist(here, base)


def _dr_bounds(p: GeneratorParams) -> tuple[int, int]:
    q = p.drs // p.uavs
    return max(q - 1, min(q, 1)), math.ceil(p.drs / p.uavs) + 1


# --------------------------------------------------------------------------- text


def _num(x: float) -> str:
    x = float(x)
    return str(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


def _quoted(name: str) -> str:
    return name if _PLAIN_NAME.fullmatch(name) else json.dumps(name)


def _pairs(poly: np.ndarray) -> str:
    return "[" + ", ".join(f"[{int(e)}, {int(n)}]" for e, n in poly) + "]"


def _heading_deg(point: np.ndarray, side: float) -> int:
    """Compass heading (clockwise from North) from ``point`` to the ROI's centre."""
    de, dn = 0.5 * side - point[0], 0.5 * side - point[1]
    return round(math.degrees(math.atan2(de, dn))) % 360


def _terrain_top_ft(side: float) -> float:
    """Highest terrain: 6 % of the side, in 100 ft steps, within [200, 1200] ft."""
    return min(1200.0, max(200.0, 100.0 * round(0.0006 * side)))


def _layout(p: GeneratorParams):
    """Every random draw of the scenario, in order: ``(terrain seed, climbs, bases, polygons)``.

    Raises
    ------
    _NoRoom
        If the regions do not fit.
    """
    rng = np.random.default_rng(p.seed)
    c = _clearances(p, cell_size_ft(p.roi_ft))
    terrain_seed = int(rng.integers(0, 2**31))
    climbs = 100.0 * rng.integers(2, 6, p.uavs)
    bases = _bases(p, rng)
    discs = _place(p, c, bases, rng)
    polygons = [(kind, random_polygon(centre, r, rng)) for kind, centre, r in discs]
    return terrain_seed, climbs, bases, polygons


def plan(params: GeneratorParams) -> GeneratedScenario:
    """The scenario of ``params`` (not yet validated by the loader; see :func:`generate`).

    Raises
    ------
    GeneratorError
        If the ROI is too small for the regions, or the missions would be longer than
        :data:`planning.world.scenario.MAX_MISSION_TIME_S`.
    """
    p = params
    try:
        terrain_seed, climbs, bases, polygons = _layout(p)
    except _NoRoom:
        raise _too_small(p, _clearances(p, cell_size_ft(p.roi_ft))) from None
    cell = cell_size_ft(p.roi_ft)
    top = _terrain_top_ft(p.roi_ft)
    start_alt = 100.0 * math.ceil((top + _AIRCRAFT.min_agl_ft + 500.0) / 100.0)
    desired = [poly for kind, poly in polygons if kind == "DR"]
    forbidden = [poly for kind, poly in polygons if kind == "FR"]

    centres = np.array([polygon_centroid(poly) for poly in desired])
    areas = np.array([polygon_area(poly) for poly in desired])
    min_drs, max_drs = _dr_bounds(p)
    shares = reference_shares(bases, centres, min_drs, math.ceil(p.drs / p.uavs))
    tours = [_tour_ft(bases[j], centres[s]) for j, s in enumerate(shares)]
    share_areas = [float(areas[s].sum()) for s in shares]
    times = [mission_time_s(t, a) for t, a in zip(tours, share_areas, strict=True)]
    worst = int(np.argmax(times))
    mission = 60.0 * math.ceil(max(times) / 60.0)
    if mission > MAX_MISSION_TIME_S:
        raise GeneratorError([(
            "drs",
            f"{p.drs} DRs for {p.uavs} UAVs over {_num(p.roi_ft)} ft need missions of "
            f"{mission:,.0f} s, more than the limit of {MAX_MISSION_TIME_S:,.0f} s (24 h): "
            "fewer DRs per UAV (--drs), more UAVs (--uavs) or a smaller --roi-ft",
        )])
    cruise = _AIRCRAFT.cruise_fps
    max_length = mission * cruise

    a, s = _AIRCRAFT, _SENSOR
    angles = ", ".join(_num(round(math.degrees(x), 9)) for x in s.view_angles_rad)
    lines = [
        f"# Fleet scenario (SPEC §16): {p.uavs} UAVs, {p.drs} DRs, {p.frs} FRs over a "
        f"{_num(p.roi_ft)} ft square in {_num(cell)} ft cells.",
        f"# Generated by `{p.command}`; same arguments, same bytes.",
        f"# mission_time_s = ceil_60s({SAFETY:g} * (tour + DR area / ({LANE_EFFICIENCY:g} * "
        f"{swath_ft():.0f} ft swath at {_num(SERVICE_AGL_FT)} ft AGL)) / {_num(cruise)} ft/s + "
        f"{_num(RESERVE_S)} s); largest share UAV{worst + 1}: "
        f"{len(shares[worst])} DRs, tour {tours[worst]:,.0f} ft, area "
        f"{share_areas[worst]:,.0f} ft^2, {times[worst]:.0f} s.",
        "version: 1",
        f"name: {_quoted(p.scenario_name)}",
        f"roi: {{width_ft: {_num(p.roi_ft)}, height_ft: {_num(p.roi_ft)}, cell_ft: {_num(cell)}, "
        f"edge_margin_ft: {_num(_EDGE_MARGIN_FT)}}}",
        f"terrain: {{method: diamond-square, seed: {terrain_seed}, roughness: 0.55, min_ft: 0, "
        f"max_ft: {_num(top)}}}",
        f"aircraft: {{model: {a.model}, airspeed_fps: [{_num(a.airspeed_fps[0])}, "
        f"{_num(a.airspeed_fps[1])}], min_agl_ft: {_num(a.min_agl_ft)}}}",
        f"sensor: {{view_angles_deg: [{angles}], ring_weights: "
        f"[{', '.join(f'{w:.1f}' for w in s.ring_weights)}]}}",
        "regions:",
        f"  fr_margin_ft: {_num(_FR_MARGIN_FT)}",
        "  desired:",
        *[f"    - {{id: DR{i + 1}, polygon: {_pairs(q)}}}" for i, q in enumerate(desired)],
        "  forbidden:" + ("" if forbidden else " []"),
        *[f"    - {{id: FR{i + 1}, polygon: {_pairs(q)}}}" for i, q in enumerate(forbidden)],
        "uavs:",
    ]
    for j, base in enumerate(bases):
        e, n = int(base[0]), int(base[1])
        lines.append(
            f"  - {{id: UAV{j + 1}, start: [{e}, {n}, {_num(start_alt)}], start_heading_deg: "
            f"{_heading_deg(base, p.roi_ft)}, start_airspeed_fps: {_num(_START_AIRSPEED_FPS)}, "
            f"final: [{e}, {n}, {_num(start_alt + climbs[j])}], mission_time_s: "
            f"{_num(mission)}, min_drs: {min_drs}, max_drs: {max_drs}, max_path_length_ft: "
            f"{_num(max_length)}}}"
        )
    lines += PLANNER_LINES
    return GeneratedScenario(
        params=p, text="\n".join(lines) + "\n", cell_ft=cell, mission_time_s=mission,
        max_path_length_ft=max_length, shares=tuple(tuple(s) for s in shares),
        tours_ft=tuple(tours), areas_ft2=tuple(share_areas), times_s=tuple(times),
    )


def write_scenario(text: str, path: str | os.PathLike) -> None:
    """Write ``text`` to ``path`` whole or not at all (a temporary file beside it, renamed).

    Raises
    ------
    OSError
        If the folder cannot be written; ``path`` is then left as it was.
    """
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def render(params: GeneratorParams) -> str:
    """The YAML text of ``params``' scenario, validated (:func:`generate`)."""
    return generate(params).text


def generate(params: GeneratorParams) -> GeneratedScenario:
    """The scenario of ``params``, validated by the project's loader and environment checks.

    Raises
    ------
    GeneratorError
        If the parameters admit no scenario (:func:`plan`).
    RuntimeError
        If the loader refuses the generated text (a bug of the generator).
    """
    from scenarios.loader import ScenarioError, parse_scenario
    from scenarios.validate import check_environment

    made = plan(params)
    try:
        problems = check_environment(parse_scenario(made.text))
    except ScenarioError as exc:
        problems = exc.problems
    if problems:
        raise RuntimeError("the generated scenario does not validate (a generator bug):\n  "
                           + "\n  ".join(problems))
    return made
