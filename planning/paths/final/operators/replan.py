"""Information operators: turn seconds that image nothing new into imaging (SPEC §11).

Beyond the paper. Over DR area not yet imaged, information comes at a rate set by the
airspeed alone (SPEC §11); a path loses where it loops in open country, re-images a strip at
the same resolution, or flies slower than it could. Each operator here finds such a moment of
its parent's *flown* path, second ``t0``, keeps the parent's commands before it, and re-plans
the rest of the mission from the parent's exact flown state there with the route engine
(:mod:`planning.paths.routes`): lanes spaced by the footprint over the DR area still to gain —
the cells the parent has not imaged by ``t0`` and, team-aware, the other UAVs' best plans have
not either (``problem.team_coverage``) — the assigned DRs not yet visited, then the final
point on time. The rest is flown by the 6-DOF route follower, so the child is what was
planned.

- ``cut_loops``: from the first stretch outside every DR where the track makes little
  headway (a loop, a loiter before the final point), the saved seconds spent on new area;
- ``sweep_new_area``: from the entry into a DR that still has area to gain, lanes over it
  first;
- ``fly_fast``: from a DR entry, the rest at the top of the airspeed range;
- ``descend_imaged``: from the exit of a DR whose area is all imaged at the parent's height,
  a lower, denser pass where time allows.

All four share :func:`replan_rest`; what they choose is drawn from the island's Generator.
"""

from __future__ import annotations

import numpy as np

from planning.flight.commands import COMMAND_PERIOD_S
from planning.flight.simulator import FT_PER_M, state_after
from planning.flight.wind import Wind
from planning.objective.information import collect_information
from planning.paths.final.chromosome import decode
from planning.paths.final.operators.common import unchanged
from planning.paths.final.problem import FinalProblem
from planning.paths.final.summary import KIND_DR, FlightSummary
from planning.paths.routes import (
    GAIN_SHARE,
    RouteContext,
    RouteSpec,
    RouteStart,
    fit_grids,
    plan_genome,
    route_of,
    to_gain,
)

__all__ = ["cut_loops", "descend_imaged", "fly_fast", "replan_rest", "sweep_new_area"]

_MIN_LEFT_S = 60  # a re-plan needs at least this much mission left
_LOOP_WINDOW_S = 30  # a loop: this long outside every DR with little headway
_HEADWAY = 0.5  # ... less than this share of the distance flown
_EXTRA_DRS = 2  # at most this many DRs beyond the assigned ones


def _covered(summary: FlightSummary, problem: FinalProblem, t0: int) -> np.ndarray:
    """Best value per DR cell imaged by the parent before ``t0`` and by the other UAVs."""
    n = min(t0, len(summary))
    cov, _counts = collect_information(problem.arrays, summary.east[:n], summary.north[:n],
                                       np.maximum(summary.agl[:n], 0.0), summary.course[:n],
                                       None if problem.team_coverage is None
                                       else problem.team_coverage.copy())
    return cov


def _targets(summary: FlightSummary, problem: FinalProblem, t0: int, covered: np.ndarray,
             agl: float, rng: np.random.Generator, first: int | None = None) -> list[int]:
    """The DRs to cover from ``t0``, in order.

    ``first`` (if any), then the assigned DRs the parent has not visited by ``t0``, in the
    assigned order; then up to :data:`_EXTRA_DRS` more DRs with area to gain, drawn by area
    to gain over distance and put where they lengthen the tour least: assigned DRs already
    visited, and, where the other UAVs' plans are known (``problem.team_coverage``), any
    other DR — the team map says which of its cells another UAV images already.
    """
    order = [int(k) for k in problem.task.dr_order]
    visited_by_t0 = {int(k) for k, _a, b in _stays(summary) if b < t0}
    drs = [k for k in order if k not in visited_by_t0]
    if first is not None:
        drs = [first] + [k for k in drs if k != first]
    share = to_gain(problem.arrays, covered, agl)
    centres = problem.arrays.dr_centers
    here = summary.position(t0)
    pool = range(problem.arrays.n_dr) if problem.team_coverage is not None else order
    spare = [k for k in pool if k not in drs and share[k] >= GAIN_SHARE]
    if spare:
        dist = np.hypot(*(centres[spare] - here).T)
        value = share[spare] * problem.arrays.dr_areas_ft2[spare] / np.maximum(dist, 1000.0)
        picks = rng.choice(len(spare), size=min(_EXTRA_DRS, len(spare)), replace=False,
                           p=value / value.sum())
        final = np.asarray(problem.task.final[:2])
        for i in np.atleast_1d(picks):
            k = spare[int(i)]
            chain = [here, *[centres[d] for d in drs], final]
            cost = [np.hypot(*(centres[k] - chain[j])) + np.hypot(*(chain[j + 1] - centres[k]))
                    - np.hypot(*(chain[j + 1] - chain[j])) for j in range(len(chain) - 1)]
            lo = 1 if first is not None else 0
            j = lo + int(np.argmin(cost[lo:])) if len(cost) > lo else len(drs)
            drs.insert(j, k)
    return drs


def _stays(summary: FlightSummary):
    """``(DR, first, last)`` of every stay inside a DR."""
    return [(int(k), int(a), int(b)) for _kind, k, a, b in summary.segments_of(KIND_DR)]


def _block(t: int) -> int:
    """``t`` rounded down to a 5 s command block."""
    return int(t) // COMMAND_PERIOD_S * COMMAND_PERIOD_S


def replan_rest(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem, t0: int,
                spec: RouteSpec, rng: np.random.Generator, *, first: int | None = None,
                densify: bool = True) -> np.ndarray:
    """The parent's commands before ``t0``, then the rest re-planned (module docstring).

    Parameters
    ----------
    genome, summary : numpy.ndarray, FlightSummary
        The parent and its flown path.
    problem : FinalProblem
    t0 : int
        Second to re-plan from (rounded down to a 5 s block).
    spec : RouteSpec
        Airspeed, AGL and turnaround distance of the new lanes.
    rng : numpy.random.Generator
    first : int, optional
        A DR to cover first.
    densify : bool
        Add denser passes when time is left.

    Returns
    -------
    numpy.ndarray
        The child genome (float32), or the parent's when too little mission is left.
    """
    layout, task = problem.layout, problem.task
    t0 = _block(t0)
    if t0 < COMMAND_PERIOD_S or t0 > layout.n_steps - _MIN_LEFT_S or summary.crashed:
        return unchanged(genome)
    c = decode(genome, layout, problem.terrain)
    e, n, a = task.start
    state = state_after(problem.flight_model, east_ft=e, north_ft=n, alt_ft=a,
                        heading_rad=task.start_heading_rad,
                        airspeed_fps=task.start_airspeed_fps, heading_cmd_rad=c.heading_cmd_rad,
                        airspeed_cmd_fps=c.airspeed_cmd_fps, alt_cmd_ft=c.alt_cmd_ft, t_s=t0,
                        wind=Wind(*problem.wind_fps))  # as the evaluator flew the parent
    from planning.flight.dynamics import X_PE, X_PN

    position = np.array([state[X_PE], state[X_PN]]) * FT_PER_M
    covered = _covered(summary, problem, t0)
    drs = _targets(summary, problem, t0, covered, spec.agl, rng, first)
    start = RouteStart(t0, position, state, np.asarray(genome, dtype=np.float64), covered)
    ctx = RouteContext(task, layout, problem.survey_area, problem.turn, problem.flight_model,
                       problem.arrays, problem.terrain, problem.survey_settings, start)
    grids, loops = fit_grids(ctx, drs, spec, densify=densify, kinematic=True)
    route, _points = route_of(ctx, grids, spec, loops)
    return plan_genome(ctx, route)


def _spec(summary: FlightSummary, problem: FinalProblem, rng: np.random.Generator, *,
          speed: float | None = None, agl_factor: float = 1.0) -> RouteSpec:
    """A route spec drawn around the parent's own: its AGL over DRs, a speed, a turnaround."""
    lo, hi = problem.layout.airspeed_fps
    over = summary.dr >= 0
    # the height the parent holds over DRs (its terrain following rides above its target)
    agl = float(np.percentile(summary.agl[over] if over.any() else summary.agl, 20))
    floor = problem.layout.min_agl_ft + 120.0
    agl = max(floor, agl * agl_factor * float(rng.choice((0.9, 1.0, 1.0, 1.15))))
    if speed is None:
        speed = float(rng.choice((hi, hi, lo + 0.6 * (hi - lo))))
    return RouteSpec(speed, agl, float(rng.choice((0.0, 0.0, 1.0))))


def cut_loops(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
              rng: np.random.Generator) -> np.ndarray:
    """Re-plan from the first loop in open country (module docstring)."""
    n = len(summary)
    w = _LOOP_WINDOW_S
    if n <= w + _MIN_LEFT_S:
        return unchanged(genome)
    track = summary.track()
    step = np.hypot(*np.diff(track, axis=0).T)
    flown = np.convolve(step, np.ones(w), mode="valid")  # ft flown in [t, t + w)
    headway = np.hypot(*(track[w:] - track[:-w]).T)
    outside = np.convolve((summary.dr < 0).astype(np.float64), np.ones(w), mode="valid")[:-1]
    loop = (headway < _HEADWAY * np.maximum(flown, 1.0)) & (outside >= w - 1)
    hits = np.flatnonzero(loop[COMMAND_PERIOD_S:]) + COMMAND_PERIOD_S
    if not len(hits):
        return unchanged(genome)
    return replan_rest(genome, summary, problem, int(hits[0]), _spec(summary, problem, rng),
                       rng)


def sweep_new_area(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
                   rng: np.random.Generator) -> np.ndarray:
    """Re-plan from the entry into a DR that still has area to gain, lanes over it first."""
    stays = [(k, a, b) for k, a, b in _stays(summary)
             if summary.dr_collected[k] < 0.97 and b - a >= 5]
    if not stays:
        return unchanged(genome)
    k, a, _b = stays[int(rng.integers(len(stays)))]
    spec = _spec(summary, problem, rng)
    return replan_rest(genome, summary, problem, max(a - 5, COMMAND_PERIOD_S), spec, rng,
                       first=k)


def fly_fast(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
             rng: np.random.Generator) -> np.ndarray:
    """Re-plan from a DR entry flown below the top airspeed, at the top airspeed."""
    hi = problem.layout.airspeed_fps[1]
    stays = [(k, a, b) for k, a, b in _stays(summary)
             if b > a and float(np.mean(summary.airspeed[a:b + 1])) < 0.95 * hi]
    if not stays:
        return unchanged(genome)
    k, a, _b = stays[int(rng.integers(len(stays)))]
    spec = _spec(summary, problem, rng, speed=hi)
    return replan_rest(genome, summary, problem, max(a - 5, COMMAND_PERIOD_S), spec, rng,
                       first=k)


def descend_imaged(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
                   rng: np.random.Generator) -> np.ndarray:
    """From the exit of an imaged DR, the rest lower and denser where time allows."""
    stays = [(k, a, b) for k, a, b in _stays(summary) if summary.dr_collected[k] >= 0.97]
    if not stays:
        return unchanged(genome)
    k, _a, b = stays[int(rng.integers(len(stays)))]
    spec = _spec(summary, problem, rng, agl_factor=0.7)
    return replan_rest(genome, summary, problem, max(b - 20, COMMAND_PERIOD_S), spec, rng,
                       first=k)
