"""The SEED_PATH stage (§5.4): chromosome, initial population, operators, decoding.

Chromosome (Fig. 14)
    Three main blocks — heading, airspeed, altitude — each of three parts over the same ``S``
    sub-paths: *step counts* (seconds flown in the sub-path), *values* (heading in rad,
    clockwise from North; airspeed in ft/s; altitude in ft) and *turn-start fractions*: a
    sub-path of ``n`` steps with value ``v`` and fraction ``f`` holds ``v`` for
    ``round(n * (1 - f))`` steps and then turns (ramps) toward the next sub-path's value over the
    remaining steps — the paper's example flies pi/2 for 120 * (1 - 0.15) = 102 s and starts
    turning toward pi/4 at the 103rd second. The genome is the flat float32 vector
    ``[H.steps, H.values, H.fractions, V.steps, ..., A.fractions]`` of length ``9 S``.

Sub-paths (§5.4.1)
    The route start -> DR centers in the mTSP order -> final point follows the FR-avoiding
    polylines of the distance table; each straight piece of it is divided into four equally
    long sub-paths (pieces shorter than :data:`MIN_SPLIT_S` seconds of flight stay whole).
    Consecutive route points bound a *leg*; normalization keeps every leg's total number of
    steps constant (§5.4.3), so every genome decodes to the same mission length ``N``.

Decoding
    Per-second profiles of the three blocks; the heading profile is the 1 s heading command
    (§5.1); airspeed and altitude are averaged over 5 s windows (the paper's "filtering" so
    they do not change within 5 s, §5.2) and clipped to the aircraft envelope and, when the
    terrain is given, to at least terrain + ``min_agl_ft`` under the dead-reckoned track.

Operators (rows of the one operator table, :data:`planning.ga.registry.OPERATORS`)
    ``seed_crossover`` (§5.4.2, Fig. 15): two children exchange whole main blocks or, at the
    finer level, parts of blocks; ``seed_mutation`` (§5.4.3): each gene mutates with the
    mutation rate — heading values by ±U(pi/10, pi/5), airspeed by U(-20, 20) ft/s, altitude
    by U(-200, 200) ft, step counts to a random integer between the part's min and max, turn
    fractions by ±U(0, 0.1) — followed by normalization.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from planning.flight.commands import (
    AIRSPEED_MUTATION_FPS,
    ALTITUDE_MUTATION_FT,
    COMMAND_PERIOD_S,
    TERRAIN_MARGIN_FT,
    FlightEnvelope,
    clear_terrain,
)
from planning.flight.commands import clip_roi as _clip_roi
from planning.ga.engine import GENOME_DTYPE, Operation, Parent

__all__ = [
    "BLOCKS",
    "FRACTION_MAX",
    "MIN_SPLIT_S",
    "PARTS",
    "SUBPATHS_PER_PIECE",
    "SeedCommands",
    "SeedLayout",
    "build_layout",
    "decode",
    "filter_5s",
    "initial_population",
    "normalize",
    "refine_plan",
    "route_legs",
    "seed_crossover",
    "seed_mutation",
    "seed_operations",
]

BLOCKS = ("heading", "airspeed", "altitude")
PARTS = ("steps", "values", "fractions")
SUBPATHS_PER_PIECE = 4  # §5.4.1: each straight path divided into four sub-paths
MIN_SPLIT_S = 8.0  # pieces shorter than this many seconds of flight are not divided
FRACTION_MAX = 0.5  # turn-start fractions are kept in [0, FRACTION_MAX]
MIN_LOITER_S = 12.0  # a DR's share of spare mission time below this is not flown as laps
MIN_SIDE_S = 3.0  # shortest side of a loiter lap
HEADING_MUTATION = (math.pi / 10, math.pi / 5)  # §5.4.3
FRACTION_MUTATION = 0.1


# --------------------------------------------------------------------------- layout


@dataclass(frozen=True, eq=False, kw_only=True)
class SeedLayout(FlightEnvelope):
    """The fixed structure of one UAV's seed-path chromosomes (the operators' ``problem``).

    The :class:`~planning.flight.commands.FlightEnvelope` (start, final point, commandable
    ranges, ROI, mutation rate) and:

    Parameters
    ----------
    leg : numpy.ndarray
        ``(S,)`` leg index of each sub-path (non-decreasing, legs ``0 .. L-1``).
    leg_steps : numpy.ndarray
        ``(L,)`` total steps (seconds) of each leg, kept constant by normalization.
    plan : numpy.ndarray
        ``(9 S,)`` float32: the straight-leg plan itself (first individual of the population).
    targets : numpy.ndarray, optional
        ``(S, 2)`` planned end point (east, north) of each sub-path (for :func:`refine_plan`).
    """

    leg: np.ndarray
    leg_steps: np.ndarray
    plan: np.ndarray
    targets: np.ndarray | None = None

    @property
    def n_segments(self) -> int:
        """Number of sub-paths ``S``."""
        return len(self.leg)

    @property
    def n_genes(self) -> int:
        """Genome length ``9 S``."""
        return 9 * len(self.leg)

    @property
    def n_steps(self) -> int:
        """Mission length ``N`` in 1 s steps of every decoded genome."""
        return int(self.leg_steps.sum())

    def part(self, genome: np.ndarray, block: int, part: int) -> np.ndarray:
        """View of part ``part`` of main block ``block`` of ``genome``."""
        s = len(self.leg)
        k = 3 * block + part
        return genome[..., k * s:(k + 1) * s]


def route_legs(table, point_ids: Sequence[str]) -> list[np.ndarray]:
    """FR-avoiding polylines between consecutive route points, from a distance table.

    Parameters
    ----------
    table : planning.assignment.distances.DistanceTable
        Distances and waypoints between all points.
    point_ids : sequence of str
        The route: start id, the DR ids in visiting order, final id.
    """
    idx = [table.index(p) for p in point_ids]
    return [np.asarray(table.waypoints[a][b], dtype=np.float64) for a, b in pairwise(idx)]


def build_layout(
    uav,
    aircraft,
    legs: Sequence[np.ndarray],
    *,
    roi_ft: tuple[float, float] = (math.inf, math.inf),
    mutation_rate: float = 0.05,
    terrain=None,
    dr_areas_ft2: Sequence[float] | None = None,
) -> SeedLayout:
    """The seed-path layout and straight-leg plan of one UAV (§5.4.1).

    Parameters
    ----------
    uav : planning.world.scenario.Uav
        Start, final point, start airspeed and mission time.
    aircraft : planning.world.scenario.AircraftSpec
        Airspeed range and ``min_agl_ft``.
    legs : sequence of numpy.ndarray
        One ``(k, 2)`` polyline per leg (start -> DR1 -> ... -> final), see :func:`route_legs`.
    roi_ft : tuple of float
        ROI ``(width, height)``.
    mutation_rate : float
        Per-gene mutation probability.
    terrain : planning.world.terrain.Terrain, optional
        If given, the plan's altitude values keep ``min_agl_ft`` + a margin above the highest
        terrain under each sub-path.
    dr_areas_ft2 : sequence of float, optional
        Areas of the route's DRs in visiting order. If given, the mission time left over by
        the straight route is flown as loiter laps over the DRs (our addition, see Notes), so
        the plan lasts the whole mission; otherwise the plan ends with the route.

    Returns
    -------
    SeedLayout

    Raises
    ------
    ValueError
        If there is no leg or a leg has fewer than two points.

    Notes
    -----
    The nominal airspeed is the UAV's start airspeed, raised (within the envelope) if the
    route cannot be flown in the mission time at that speed; the steps of a sub-path are its
    length over that speed, rounded so each leg keeps its rounded total, capped so the whole
    plan fits in the mission time.

    The paper's seed route only passes through the DR centers; when the mission is longer
    than that route, we spend the spare time over the DRs (:func:`_loiter_plan`): square laps
    of side about ``sqrt(area)``, each one leg of four sub-paths, so normalization keeps
    every lap's duration and the GA can reshape them.
    """
    if not legs:
        raise ValueError("a route needs at least one leg")
    lo, hi = aircraft.airspeed_fps
    pieces = []  # (leg, a, b)
    for li, poly in enumerate(legs):
        poly = np.asarray(poly, dtype=np.float64)
        if len(poly) < 2:
            raise ValueError(f"leg {li} has fewer than two points")
        for a, b in pairwise(poly):
            if np.hypot(*(b - a)) > 1e-6:
                pieces.append((li, a, b))
    total_len = sum(float(np.hypot(*(b - a))) for _, a, b in pieces)
    mission_s = float(uav.mission_time_s)
    v_nom = float(np.clip(max(uav.start_airspeed_fps, total_len / max(mission_s, 1.0)), lo, hi))

    mission_steps = math.floor(mission_s)
    route_steps = round(total_len / v_nom)
    slack = mission_steps - route_steps
    loiter = _loiter_plan(slack, dr_areas_ft2, v_nom) if dr_areas_ft2 is not None else {}

    seg_leg, seg_len, seg_head, seg_a, seg_b = [], [], [], [], []
    leg_id = -1
    leg_time: list[float] = []
    lap_legs: list[int] = []

    def add(leg_no, length, heading, a, b):
        seg_leg.append(leg_no)
        seg_len.append(length)
        seg_head.append(heading)
        seg_a.append(a)
        seg_b.append(b)

    last_heading = float(uav.start_heading_rad)
    for li in range(len(legs)):
        leg_id += 1
        leg_time.append(0.0)
        for pl, a, b in pieces:
            if pl != li:
                continue
            d = b - a
            length = float(np.hypot(*d))
            k = SUBPATHS_PER_PIECE if length / v_nom >= MIN_SPLIT_S else 1
            last_heading = math.atan2(d[0], d[1])  # clockwise from North
            for j in range(k):
                add(leg_id, length / k, last_heading, a + d * (j / k), a + d * ((j + 1) / k))
            leg_time[-1] += length / v_nom
        if li in loiter:  # leg li ends at the center of the li-th DR of the order
            center = np.asarray(legs[li], dtype=np.float64)[-1]
            laps, side_s = loiter[li]
            for m in range(laps):
                leg_id += 1
                lap_legs.append(leg_id)
                leg_time.append(4.0 * side_s)
                corner = center.copy()
                for q in range(1, 5):  # right-hand square, rotated a quarter per lap
                    h = last_heading + (m + q) * (math.pi / 2)
                    step = v_nom * side_s * np.array([math.sin(h), math.cos(h)])
                    add(leg_id, v_nom * side_s, math.remainder(h, 2 * math.pi), corner,
                        corner + step)
                    corner = corner + step
    n_legs = leg_id + 1
    leg = np.asarray(seg_leg, dtype=np.int32)
    seg_len = np.asarray(seg_len)
    raw_steps = seg_len / v_nom
    per_leg = np.bincount(leg, minlength=n_legs)
    leg_steps = np.maximum(np.round(leg_time), per_leg).astype(np.int64)
    excess = int(leg_steps.sum()) - mission_steps
    while excess > 0:  # trim the longest legs so the plan fits in the mission time
        i = int(np.argmax(leg_steps - per_leg))
        leg_steps[i] -= 1
        excess -= 1
    if lap_legs and excess < 0:  # rounding: the last loiter lap absorbs what is left
        leg_steps[lap_legs[-1]] -= excess
    steps = _apportion(raw_steps, leg, leg_steps)

    # altitude: linear from start to final altitude along the route, above the terrain
    s_mid = np.cumsum(seg_len) - 0.5 * seg_len
    frac = s_mid / max(total_len, 1e-9)
    alt = uav.start[2] + frac * (uav.final[2] - uav.start[2])
    min_alt = float(aircraft.min_agl_ft)
    if terrain is not None:
        min_alt += terrain.min_ft
        for i, (a, b) in enumerate(zip(seg_a, seg_b, strict=True)):
            t = np.linspace(0.0, 1.0, 16)[:, None]
            pts = a + t * (b - a)
            floor = float(np.max(terrain.height_at(*_clip_roi(pts[:, 0], pts[:, 1], roi_ft))))
            alt[i] = max(alt[i], floor + aircraft.min_agl_ft + TERRAIN_MARGIN_FT)

    s = len(leg)
    plan = np.zeros(9 * s, dtype=GENOME_DTYPE)
    layout = SeedLayout(
        uav_id=uav.id, leg=leg, leg_steps=leg_steps, plan=plan,
        start=tuple(float(v) for v in uav.start), start_heading_rad=float(uav.start_heading_rad),
        start_airspeed_fps=float(uav.start_airspeed_fps),
        final=tuple(float(v) for v in uav.final), airspeed_fps=(float(lo), float(hi)),
        min_alt_ft=min_alt, min_agl_ft=float(aircraft.min_agl_ft), mutation_rate=mutation_rate,
        roi_ft=(float(roi_ft[0]), float(roi_ft[1])),
        targets=np.asarray(seg_b, dtype=np.float64).reshape(-1, 2),
    )
    for b in range(3):
        layout.part(plan, b, 0)[:] = steps
        layout.part(plan, b, 2)[:] = 0.0
    layout.part(plan, 0, 1)[:] = seg_head
    layout.part(plan, 1, 1)[:] = v_nom
    layout.part(plan, 2, 1)[:] = alt
    layout.part(plan, 0, 2)[:] = 0.1  # start turning for the last 10 % of each heading sub-path
    plan[:] = normalize(plan, layout)
    plan.setflags(write=False)
    leg.setflags(write=False)
    leg_steps.setflags(write=False)
    return layout


def _loiter_plan(slack_s: float, dr_areas_ft2, v_fps: float) -> dict[int, tuple[int, float]]:
    """Loiter laps per DR of the order: ``{k: (laps, side_s)}``.

    The mission time the straight route leaves over is shared among the DRs in proportion to
    their areas; at DR ``k`` it is flown as square laps of side about ``sqrt(area)`` starting
    and ending at the center, each lap rotated by a quarter turn, so they sweep the four
    quadrants around the center. Shares shorter than :data:`MIN_LOITER_S` are not flown.
    """
    areas = np.asarray(dr_areas_ft2, dtype=np.float64)
    if slack_s <= 0 or areas.size == 0 or not areas.sum() > 0:
        return {}
    plan = {}
    for k, share in enumerate(slack_s * areas / areas.sum()):
        if share < MIN_LOITER_S:
            continue
        side0 = max(MIN_SIDE_S, math.sqrt(areas[k]) / v_fps)
        laps = max(1, round(share / (4.0 * side0)))
        plan[k] = (laps, share / (4.0 * laps))
    return plan


def _apportion(weights: np.ndarray, leg: np.ndarray, leg_steps: np.ndarray) -> np.ndarray:
    """Integer steps per sub-path, proportional to ``weights`` within each leg.

    Each leg's steps sum to its total and are at least 1 each (largest-remainder rounding, ties
    to the earlier sub-path); integer weights that already sum to the total are kept as they
    are, so normalization is idempotent.
    """
    out = np.zeros(len(weights), dtype=np.int64)
    w_all = np.maximum(np.nan_to_num(np.asarray(weights, dtype=np.float64)), 0.0)
    for li, total in enumerate(leg_steps):
        idx = np.flatnonzero(leg == li)
        if len(idx) == 0:
            continue
        total = int(total)
        if total < len(idx):
            raise ValueError(f"leg {li}: {total} steps for {len(idx)} sub-paths")
        w = w_all[idx]
        share = w / w.sum() * total if w.sum() > 0 else np.full(len(idx), total / len(idx))
        base = np.floor(share + 1e-9).astype(np.int64)
        rest = total - int(base.sum())
        if rest > 0:
            order = np.argsort(-(share - base), kind="stable")[:rest]
            base[order] += 1
        while (base < 1).any():  # at least one step per sub-path, taken from the longest
            base[int(np.argmin(base))] += 1
            base[int(np.argmax(base))] -= 1
        out[idx] = base
    return out


# --------------------------------------------------------------------------- normalization


def normalize(genome: np.ndarray, layout: SeedLayout) -> np.ndarray:
    """Return a valid copy of ``genome`` (§5.4.3 normalization).

    Step counts are made integers >= 1 that sum, within each leg, to the leg's total (the
    paper: "keep the total number of steps between each point constant"); headings are
    wrapped to (-pi, pi]; airspeeds clipped to the envelope; altitudes to at least
    ``min_alt_ft``; fractions to [0, :data:`FRACTION_MAX`]. The result is float32.
    """
    g = np.array(genome, dtype=np.float64)
    for b in range(3):
        steps = layout.part(g, b, 0)
        steps[:] = _apportion(np.maximum(steps, 0.0), layout.leg, layout.leg_steps)
        fr = layout.part(g, b, 2)
        fr[:] = np.clip(np.nan_to_num(fr), 0.0, FRACTION_MAX)
    h = layout.part(g, 0, 1)
    h[:] = np.angle(np.exp(1j * h))
    lo, hi = layout.airspeed_fps
    v = layout.part(g, 1, 1)
    v[:] = np.clip(np.nan_to_num(v, nan=lo), lo, hi)
    a = layout.part(g, 2, 1)
    a[:] = np.maximum(np.nan_to_num(a, nan=layout.min_alt_ft), layout.min_alt_ft)
    return g.astype(GENOME_DTYPE)


# --------------------------------------------------------------------------- population


def refine_plan(layout: SeedLayout, positions) -> SeedLayout:
    """Re-aim the plan's headings along the flown path (our addition to §5.4.1).

    The straight-leg plan is open loop: the aircraft cuts every corner (its turn radius), so
    errors pile up and the plan ends far from the final point. One sequential pass fixes the
    sub-paths in order: the plan is flown up to the start of sub-path ``s`` and ``s`` is
    pointed from where the aircraft actually is toward its planned end point — a pursuit
    guidance computed in advance. A sub-path whose end point is no longer ahead of the
    aircraft by a quarter of its length keeps its heading (an aircraft ahead of schedule would
    otherwise turn back). Steps, airspeeds and altitudes are unchanged. Whether the refined
    plan is better is for the caller to judge (it has the objective).

    Parameters
    ----------
    layout : SeedLayout
        With ``targets``.
    positions : callable
        ``positions(genome, seconds) -> (seconds + 1, 2)``: flown (east, north) at every
        second from the start, flying only the first ``seconds`` of the commands (the caller
        owns the simulator; this module stays free of it).

    Returns
    -------
    SeedLayout
        A copy with the refined ``plan`` (``layout`` itself without ``targets``).
    """
    if layout.targets is None:
        return layout
    h0 = layout.part(layout.plan, 0, 1).astype(np.float64)
    planned_dir = np.stack([np.sin(h0), np.cos(h0)], axis=1)
    steps = layout.part(layout.plan, 0, 0).astype(np.int64)
    starts = np.concatenate([[0], np.cumsum(steps)[:-1]])
    speed = layout.part(layout.plan, 1, 1).astype(np.float64)
    g = layout.plan.astype(np.float64)
    for s in range(1, layout.n_segments):
        p = np.asarray(positions(normalize(g, layout), int(starts[s])), dtype=np.float64)[-1]
        d = layout.targets[s] - p
        if float(d @ planned_dir[s]) > 0.25 * steps[s] * speed[s]:
            layout.part(g, 0, 1)[s] = math.atan2(d[0], d[1])
    plan = normalize(g, layout)
    plan.setflags(write=False)
    return dataclasses.replace(layout, plan=plan)


def initial_population(layout: SeedLayout, size: int, rng: np.random.Generator,
                       rate: float = 0.3) -> np.ndarray:
    """Initial population ``(size, 9 S)``: the straight-leg plan and ``size - 1`` variations.

    The variations are the plan mutated by :func:`seed_mutation`'s rules at the higher
    per-gene ``rate`` (our reading: the paper builds the population from the DR order but does
    not say how the individuals differ).
    """
    pop = np.empty((size, layout.n_genes), dtype=GENOME_DTYPE)
    pop[0] = layout.plan
    for i in range(1, size):
        pop[i] = _mutate(layout.plan, layout, rng, rate)
    return pop


# --------------------------------------------------------------------------- operators


def seed_crossover(parents: Sequence[Parent], problem: SeedLayout,
                   rng: np.random.Generator) -> list[np.ndarray]:
    """Crossover of main blocks or of their parts (§5.4.2, Fig. 15).

    With probability 1/2 the children exchange whole main blocks (each block swapped with
    probability 1/2), otherwise each of the nine parts is swapped with probability 1/2. At
    least one block (part) is always exchanged. Step totals per leg are preserved, and the
    children are normalized.
    """
    a = np.array(parents[0].genome, dtype=np.float64)
    b = np.array(parents[1].genome, dtype=np.float64)
    block_level = rng.random() < 0.5
    n_units = 3 if block_level else 9
    swap = rng.random(n_units) < 0.5
    if not swap.any():
        swap[rng.integers(n_units)] = True
    s = problem.n_segments
    width = 3 * s if block_level else s
    for u in np.flatnonzero(swap):
        sl = slice(u * width, (u + 1) * width)
        a[sl], b[sl] = b[sl].copy(), a[sl].copy()
    return [normalize(a, problem), normalize(b, problem)]


def seed_mutation(parents: Sequence[Parent], problem: SeedLayout,
                  rng: np.random.Generator) -> list[np.ndarray]:
    """Classical mutation of the seed-path stage at ``problem.mutation_rate`` (§5.4.3)."""
    return [_mutate(parents[0].genome, problem, rng, problem.mutation_rate)]


def _mutate(genome: np.ndarray, layout: SeedLayout, rng: np.random.Generator,
            rate: float) -> np.ndarray:
    g = np.array(genome, dtype=np.float64)
    s = layout.n_segments
    hit = rng.random(9 * s) < rate
    # draws for every gene, used where hit: keeps the stream layout independent of the genome
    u = rng.random(9 * s)
    sign = np.where(rng.random(9 * s) < 0.5, -1.0, 1.0)
    for b in range(3):
        for p in range(3):
            k = 3 * b + p
            m = hit[k * s:(k + 1) * s]
            if not m.any():
                continue
            x = layout.part(g, b, p)
            uu = u[k * s:(k + 1) * s][m]
            sg = sign[k * s:(k + 1) * s][m]
            if p == 0:  # steps: a random integer between the part's min and max
                lo, hi = float(x.min()), float(x.max())
                x[m] = np.floor(lo + uu * (hi - lo + 1.0))
            elif p == 2:  # turn-start fraction: +-U(0, 0.1)
                x[m] += sg * uu * FRACTION_MUTATION
            elif b == 0:  # heading: +-U(pi/10, pi/5)
                h_lo, h_hi = HEADING_MUTATION
                x[m] += sg * (h_lo + uu * (h_hi - h_lo))
            elif b == 1:  # airspeed: U(-20, 20) ft/s
                x[m] += (2.0 * uu - 1.0) * AIRSPEED_MUTATION_FPS
            else:  # altitude: U(-200, 200) ft
                x[m] += (2.0 * uu - 1.0) * ALTITUDE_MUTATION_FT
    return normalize(g, layout)


def seed_operations() -> tuple[Operation, ...]:
    """The seed stage's operation list: crossover of two parents, then mutation of each child."""
    return (Operation(("seed_crossover", "seed_mutation"), 1.0),)


# --------------------------------------------------------------------------- decoding


@dataclass(frozen=True)
class SeedCommands:
    """Simulator commands decoded from a seed-path genome.

    Parameters
    ----------
    heading_cmd_rad : numpy.ndarray
        ``(N,)`` heading command per 1 s, continuous (unwrapped), clockwise from North.
    airspeed_cmd_fps : numpy.ndarray
        ``(ceil(N / 5),)`` airspeed command per 5 s.
    alt_cmd_ft : numpy.ndarray
        ``(ceil(N / 5),)`` altitude command per 5 s.
    """

    heading_cmd_rad: np.ndarray
    airspeed_cmd_fps: np.ndarray
    alt_cmd_ft: np.ndarray


def _profile(steps: np.ndarray, values: np.ndarray, fractions: np.ndarray, n_steps: int,
             angular: bool) -> np.ndarray:
    out = np.empty(n_steps, dtype=np.float64)
    t0 = 0
    k = len(steps)
    for s in range(k):
        n = int(steps[s])
        if n <= 0:
            continue
        v = float(values[s])
        nxt = float(values[s + 1]) if s + 1 < k else v
        d = nxt - v
        if angular:
            d = math.remainder(d, 2.0 * math.pi)
        hold = round(n * (1.0 - float(fractions[s]))) if s + 1 < k else n
        seg = np.full(n, v)
        m = n - hold
        if m > 0:
            seg[hold:] = v + d * np.arange(1, m + 1) / (m + 1)
        out[t0:t0 + n] = seg
        t0 += n
    if t0 < n_steps:  # cannot happen for normalized genomes; keep the last value
        out[t0:] = out[t0 - 1] if t0 else float(values[0])
    if angular:
        out = np.unwrap(out)
    return out


def filter_5s(profile: np.ndarray, period: int = COMMAND_PERIOD_S) -> np.ndarray:
    """Return the mean of each ``period``-second window: ``ceil(N / period)`` values."""
    n = len(profile)
    starts = np.arange(0, n, period)
    counts = np.diff(np.append(starts, n))
    return np.add.reduceat(np.asarray(profile, dtype=np.float64), starts) / counts


def decode(genome: np.ndarray, layout: SeedLayout, terrain=None) -> SeedCommands:
    """Simulator commands of a genome.

    Parameters
    ----------
    genome : numpy.ndarray
        ``(9 S,)`` normalized genome.
    layout : SeedLayout
        Its layout.
    terrain : planning.world.terrain.Terrain, optional
        If given, every 5 s altitude command is raised to at least ``min_agl_ft`` +
        :data:`TERRAIN_MARGIN_FT` above the highest terrain under the dead-reckoned track in
        that window and the next (the altitude loop needs time to climb).

    Returns
    -------
    SeedCommands
    """
    g = np.asarray(genome, dtype=np.float64)
    n = layout.n_steps
    parts = [[layout.part(g, b, p) for p in range(3)] for b in range(3)]
    heading = _profile(*parts[0], n, angular=True)
    lo, hi = layout.airspeed_fps
    airspeed_1s = np.clip(_profile(*parts[1], n, angular=False), lo, hi)
    alt_1s = _profile(*parts[2], n, angular=False)
    airspeed = np.clip(filter_5s(airspeed_1s), lo, hi)
    alt = np.maximum(filter_5s(alt_1s), layout.min_alt_ft)
    if terrain is not None:
        alt = clear_terrain(heading, airspeed, alt, layout.start, layout.roi_ft, terrain,
                            layout.min_agl_ft)
    return SeedCommands(heading, airspeed, alt)

