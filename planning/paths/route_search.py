"""Search over the route engine's own parameters, where a survey grid is not a local optimum.

At the level of headings per second a survey grid is a local optimum: a mutation of a few
seconds' headings breaks a lane and images less (SPEC §15). The grid is not optimal at the
level of the route engine's parameters, though: one lane airspeed and spacing for every DR of
a UAV (:func:`planning.paths.survey.plan_survey` chooses them per UAV), each DR's lanes along
the direction that covers most, the mTSP's DR order. :func:`search_route` searches those —

- per DR: its lanes' airspeed (one step of :data:`SPEED_STEP` of the commandable range), its
  lane spacing (one step of :data:`SPACING_STEP` of the footprint's, in
  [:data:`SPACING_MIN`, 1]) and its lane direction (along the DR's longest extent, across
  it);
- the DR order: two neighbours swapped, a stretch reversed;
- with a team map (the other UAVs' plans), whether lanes are cut to the cells the team has
  not imaged (:class:`~planning.paths.routes.RouteStart` ``covered``), and a DR of another
  UAV's with area still to gain taken on (its lanes cut to that area: a hand-over of what a
  team-mate leaves unimaged, the team-mate's plan unchanged) or dropped again — at most
  :data:`EXTRA_DRS` such DRs are candidates, by area to gain over distance;

each candidate fitted to the time left, flown by the 6-DOF route follower into a final-stage
genome (:func:`planning.paths.routes.plan_genome`) and scored by the objective on the team
map, like any path. It is a first-improvement hill climb from the survey's own choice: the
moves of a round in an order drawn from the caller's Generator, a candidate kept when it is
feasible (the reference rule's tolerances) and gathers more information than the incumbent
while its reference fitness (base weights) stays at or above the start's — the survey's
order of merit, and the final GA's never falls. When a round keeps nothing (a local
optimum of single moves), the rest of the evaluations go to two moves at once from the
incumbent, drawn from the Generator. The heading-level operators of the final GA then
refine the result.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from planning.objective.reference import reference_scores
from planning.objective.rows import ROW
from planning.paths.routes import (
    GAIN_SHARE,
    DrSpec,
    RouteContext,
    RouteSpec,
    fit_grids,
    lanes_flown,
    plan_genome,
    route_of,
    to_gain,
)

__all__ = ["CLIMB_SHARES", "EXTRA_DRS", "SPACING_MIN", "SPACING_STEP", "SPEED_STEP",
           "RouteChoice", "RouteSearchResult", "search_route"]

#: A lane-airspeed move: this share of the commandable range.
SPEED_STEP = 0.1
#: A lane-spacing move: this share of the outer footprint's spacing.
SPACING_STEP = 0.1
#: The finest lane spacing tried, as a share of the footprint's.
SPACING_MIN = 0.4
#: Shares of the climb to the final altitude tried over the last lanes
#: (:attr:`planning.paths.routes.RouteSpec.climb_share`).
CLIMB_SHARES = (0.0, 0.5, 1.0)
_IDLE_DRAWS = 50  # kicks in a row that find nothing new end the search
#: DRs beyond the assigned ones a search may take on (the most area to gain over distance).
EXTRA_DRS = 3


@dataclass(frozen=True)
class RouteChoice:
    """One point of the search: a route's parameters (the "route genome").

    Attributes
    ----------
    route : RouteSpec
        AGL, turnaround distance and transit airspeed (shared by every DR).
    order : tuple of int
        The DRs in visiting order (scenario indices).
    drs : tuple of DrSpec
        Per DR of ``order``: its lanes' airspeed, spacing and direction.
    densify : bool
        Denser-pass lanes where time is left (on DRs at the full spacing).
    trim : bool
        Lanes cut to the cells the team map leaves to gain.
    """

    route: RouteSpec
    order: tuple[int, ...]
    drs: tuple[DrSpec, ...]
    densify: bool = False
    trim: bool = False

    @classmethod
    def uniform(cls, spec: RouteSpec, order, densify: bool) -> RouteChoice:
        """Every DR flown with ``spec``'s lane airspeed and spacing (a survey grid)."""
        return cls(spec, tuple(int(k) for k in order),
                   tuple(DrSpec(spec.speed, spec.spacing_factor) for _ in order), densify)

    def describe(self) -> dict:
        """The choice as plain data (the search's record)."""
        return {"order": list(self.order), "trim": self.trim, "densify": self.densify,
                "speed_fps": [round(d.speed, 3) for d in self.drs],
                "spacing_factor": [round(d.spacing_factor, 3) for d in self.drs],
                "direction": [d.direction for d in self.drs]}


@dataclass(frozen=True, eq=False)
class RouteSearchResult:
    """The best route found, flown and scored.

    Attributes
    ----------
    choice : RouteChoice
    genome : numpy.ndarray
        Its final-stage genome (float32).
    row : numpy.ndarray
        Its components row, information on the team map the search was given.
    start_row : numpy.ndarray
        The starting choice's row on the same map.
    evaluations : int
        Candidates flown (the start included).
    accepted : int
        Moves kept.
    lanes_kept, lanes_total : tuple of int
        Per DR of the choice's order (:func:`planning.paths.routes.lanes_flown`).
    """

    choice: RouteChoice
    genome: np.ndarray
    row: np.ndarray
    start_row: np.ndarray
    evaluations: int
    accepted: int
    lanes_kept: tuple[int, ...]
    lanes_total: tuple[int, ...]


@dataclass(frozen=True)
class _Neighbourhood:
    """What the moves of one UAV's search may use."""

    speeds: tuple[float, float]  # commandable airspeed range
    team: bool  # a team map is known
    assigned: frozenset = frozenset()  # the UAV's own DRs (never dropped)
    extras: tuple[int, ...] = ()  # other DRs it may take on
    centres: np.ndarray | None = None  # DR centres (east, north)
    ends: tuple = ()  # (start, final) positions


def _moves(choice: RouteChoice, hood: _Neighbourhood) -> list[RouteChoice]:
    """Every neighbour of ``choice`` (module docstring), deduplicated, in a fixed order."""
    lo, hi = hood.speeds
    step_v = SPEED_STEP * (hi - lo)
    out = []
    for i, d in enumerate(choice.drs):
        def with_dr(new, i=i):
            return replace(choice, drs=(*choice.drs[:i], new, *choice.drs[i + 1:]))
        for dv in (step_v, -step_v):
            v = min(hi, max(lo, d.speed + dv))
            if abs(v - d.speed) > 1e-9:
                out.append(with_dr(replace(d, speed=v)))
        for ds in (-SPACING_STEP, SPACING_STEP):
            f = round(min(1.0, max(SPACING_MIN, d.spacing_factor + ds)), 6)
            if abs(f - d.spacing_factor) > 1e-9:
                out.append(with_dr(replace(d, spacing_factor=f)))
        for direction in (0, 1):
            if direction != d.direction:
                out.append(with_dr(replace(d, direction=direction)))
    n = len(choice.order)
    for i in range(n - 1):  # two neighbours swapped
        idx = list(range(n))
        idx[i], idx[i + 1] = idx[i + 1], idx[i]
        out.append(_reordered(choice, idx))
    for i in range(n - 2):  # a stretch of three or more reversed
        for j in range(i + 3, n + 1):
            out.append(_reordered(choice, list(range(i)) + list(range(j - 1, i - 1, -1))
                                  + list(range(j, n))))
    for share in CLIMB_SHARES:
        if share != choice.route.climb_share:
            out.append(replace(choice, route=replace(choice.route, climb_share=share)))
    if hood.team:
        out.append(replace(choice, trim=not choice.trim))
    for k in hood.extras:
        if k not in choice.order:  # taken on where it lengthens the tour least
            out.append(_with_extra(choice, k, hood))
    for i, k in enumerate(choice.order):
        if k not in hood.assigned:  # dropped again
            out.append(replace(choice, order=choice.order[:i] + choice.order[i + 1:],
                               drs=choice.drs[:i] + choice.drs[i + 1:]))
    return out


def _with_extra(choice: RouteChoice, k: int, hood: _Neighbourhood) -> RouteChoice:
    """``choice`` with DR ``k`` inserted where the tour of DR centres grows least, trimmed."""
    c = hood.centres
    chain = [np.asarray(hood.ends[0]), *[c[d] for d in choice.order], np.asarray(hood.ends[1])]
    cost = [float(np.hypot(*(c[k] - a)) + np.hypot(*(b - c[k])) - np.hypot(*(b - a)))
            for a, b in itertools.pairwise(chain)]
    j = int(np.argmin(cost))
    own = DrSpec(choice.route.speed, choice.route.spacing_factor)
    return replace(choice, order=(*choice.order[:j], k, *choice.order[j:]),
                   drs=(*choice.drs[:j], own, *choice.drs[j:]), trim=True)


def _extras(ctx: RouteContext, team: np.ndarray, order, agl: float) -> tuple[int, ...]:
    """Other DRs with area to gain under the team map: most area over distance first."""
    arr = ctx.arrays
    gain = to_gain(arr, team, agl)
    spare = [k for k in range(arr.n_dr) if k not in order and gain[k] >= GAIN_SHARE]
    if not spare:
        return ()
    here = np.asarray(ctx.start.position, dtype=np.float64)
    final = np.asarray(ctx.task.final[:2], dtype=np.float64)
    c = arr.dr_centers[spare]
    detour = np.hypot(*(c - here).T) + np.hypot(*(c - final).T)
    value = gain[spare] * arr.dr_areas_ft2[spare] / np.maximum(detour, 1000.0)
    return tuple(int(spare[i]) for i in np.argsort(-value, kind="stable")[:EXTRA_DRS])


def _reordered(choice: RouteChoice, idx: list[int]) -> RouteChoice:
    return replace(choice, order=tuple(choice.order[i] for i in idx),
                   drs=tuple(choice.drs[i] for i in idx))


def _plan(ctx: RouteContext, choice: RouteChoice, team: np.ndarray | None):
    """``(genome, grids)`` of a choice: fitted to the time, flown by the 6-DOF."""
    if choice.trim and team is not None:
        ctx = replace(ctx, start=replace(ctx.start, covered=team))
    per_dr = dict(zip(choice.order, choice.drs, strict=True))
    grids, loops = fit_grids(ctx, choice.order, choice.route, densify=choice.densify,
                             per_dr=per_dr)
    route, _points = route_of(ctx, grids, choice.route, loops)
    return plan_genome(ctx, route), grids


def search_route(ctx: RouteContext, final_task, resources, start: RouteChoice,
                 evaluations: int, rng: np.random.Generator,
                 team: np.ndarray | None = None) -> RouteSearchResult:
    """The best route found from ``start`` within ``evaluations`` flights (module docstring).

    Parameters
    ----------
    ctx : RouteContext
        The UAV's route context (from the mission's start).
    final_task : planning.paths.tasks.FinalPathTask
        Scores a candidate (its ``evaluate``, on the team map).
    resources : planning.paths.tasks.EvalResources
    start : RouteChoice
        Where the climb starts (the survey grid's choice).
    evaluations : int
        Candidates to fly at most, the start included (>= 1).
    rng : numpy.random.Generator
        Orders each round's moves.
    team : numpy.ndarray, optional
        ``(M,)`` the other UAVs' team map: information is what a candidate adds to it.

    Returns
    -------
    RouteSearchResult
    """
    task = final_task.uav_task
    weights = final_task.weights
    hood = _Neighbourhood(ctx.layout.airspeed_fps, team is not None)
    if team is not None:
        hood = replace(hood, assigned=frozenset(int(k) for k in task.dr_order),
                       extras=_extras(ctx, team, start.order, start.route.agl),
                       centres=ctx.arrays.dr_centers,
                       ends=(np.asarray(ctx.start.position, dtype=np.float64),
                             np.asarray(task.final[:2], dtype=np.float64)))

    def score(choice):
        genome, grids = _plan(ctx, choice, team)
        row = final_task.evaluate(resources, genome[None], team=team).components[0]
        ok, ref = reference_scores(row[None], weights, task.tolerances, task.min_agl_ft)
        return bool(ok[0]), float(ref[0]), genome, row, grids

    ok0, ref0, best_genome, best_row, best_grids = score(start)
    start_row, best, used, kept = best_row, start, 1, 0
    best_key = (ok0, float(best_row[ROW["info"]]))
    seen = {start}

    def better(ok, ref, row):
        return ok and ref >= ref0 and (ok, float(row[ROW["info"]])) > best_key

    climbing, idle = True, 0
    while used < evaluations and idle < _IDLE_DRAWS:
        if climbing:  # every single move, in a drawn order; the first better one is kept
            moves = [m for m in _moves(best, hood) if m not in seen]
            order = [moves[int(k)] for k in rng.permutation(len(moves))]
        else:  # a kick: two moves at once
            first = _moves(best, hood)
            mid = first[int(rng.integers(len(first)))]
            second = [m for m in _moves(mid, hood) if m not in seen]
            order = [second[int(rng.integers(len(second)))]] if second else []
        idle = 0 if order else idle + 1
        climbing = False
        for cand in order:
            if used >= evaluations:
                break
            seen.add(cand)
            ok, ref, genome, row, grids = score(cand)
            used += 1
            if better(ok, ref, row):
                best_key, best_genome, best_row, best_grids, best = (
                    (ok, float(row[ROW["info"]])), genome, row, grids, cand)
                kept += 1
                climbing = True
                break
    kept_lanes, total = lanes_flown(best_grids)
    return RouteSearchResult(best, best_genome, best_row, start_row, used, kept, kept_lanes,
                             total)

