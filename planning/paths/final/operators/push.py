"""PFFR, push from a forbidden region (§5.5.2, eq. 8; SPEC §7).

The parent's flown path enters an FR (or leaves the region of interest, which counts like an
FR, SPEC §5) between seconds ``i_in`` and ``i_out``. PFFR goes ``b`` steps back from the
entry, ``1 <= b <= 8`` growing with the length flown inside relative to the FR's diagonal (a
path near the centre is pushed harder and earlier) — but never less than the seconds a tight
turn takes (the turn radius over the airspeed, plus two), since the aircraft cannot turn away
in less — and from there, at the bearing ``chi_d`` of eq. 8 toward the FR centre, steers
``chi_d + Theta`` with ``pi/2 <= Theta <= pi`` away from the centre. The push is one stretch
that goes around the FR on the side it turned to (the shortest FR-free polyline around the
FRs grown by the clearance margin, :mod:`planning.paths.final.detours`), and the correction
back onto the parent's track starts ``floor(b/2)`` steps before the parent's exit, rejoining
it ``ceil(b/2)`` steps after (or the turn's seconds, if more), at the same time, so the rest
of the path stays as it was (:func:`planning.paths.final.splice.splice` times the stretch by
its airspeed). Outside the ROI the stretch follows the parent's track pulled back inside the
ROI shrunk by the margin.
"""

from __future__ import annotations

import math

import numpy as np

from planning.paths.final.chromosome import continuous, repair
from planning.paths.final.operators.common import bearing, incursions, unchanged
from planning.paths.final.problem import FinalProblem
from planning.paths.final.registry import register
from planning.paths.final.splice import splice
from planning.paths.final.summary import KIND_FR, FlightSummary

__all__ = ["pffr", "push_steps"]

_MAX_BACK_S = 40  # how far before the entry (after the exit) a clear start (rejoin) is sought


def push_steps(inside_ft: float, diagonal_ft: float) -> int:
    """PFFR's ``b`` (1..8): eight times the length flown inside over the FR's diagonal."""
    if diagonal_ft <= 0:
        return 8
    return int(min(8, max(1, math.ceil(8.0 * inside_ft / diagonal_ft))))


def _clear(summary: FlightSummary, problem: FinalProblem, t: int, step: int, limit: int) -> int:
    """The first second from ``t`` (walking by ``step``) whose position a detour can use."""
    n = len(summary)
    det = problem.detours
    for _ in range(limit):
        if not 0 <= t < n:
            break
        p = summary.position(t)
        if det.inside_box(p) and not det.blocked(p):
            return t
        t += step
    return -1


def _pick(segments: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The earliest incursion half the time, else one weighted by its duration."""
    if len(segments) == 1 or rng.random() < 0.5:
        return segments[0]
    w = (segments[:, 3] - segments[:, 2] + 1).astype(np.float64)
    return segments[int(rng.choice(len(segments), p=w / w.sum()))]


@register("PFFR")
def pffr(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator) -> np.ndarray:
    """Push the path out of one FR (or back into the ROI) it enters (module docstring)."""
    segments = incursions(summary)
    if len(segments) == 0 or summary.crashed:
        return unchanged(genome)
    kind, m, i_in, i_out = (int(v) for v in _pick(segments, rng))
    speed = float(np.mean(summary.airspeed[i_in:i_out + 1]))
    inside = (i_out - i_in + 1) * speed
    if kind == KIND_FR:
        diagonal = float(problem.fr_diagonal_ft[m])
        centre = problem.arrays.fr_centers[m]
    else:
        diagonal = 8.0 * speed
        exit_point = summary.position(i_in)
        centre = 2 * exit_point - problem.detours.clamp(exit_point)  # outward of the edge
    b = push_steps(inside, diagonal)
    lead = math.ceil(problem.turn_radius_ft(speed) / speed) + 2  # room to turn away
    j = _clear(summary, problem, i_in - max(b, lead), -1, _MAX_BACK_S)
    r = _clear(summary, problem, i_out + max(b - b // 2, lead), +1, _MAX_BACK_S)
    if j < 0 or r < 0:
        return unchanged(genome)
    det = problem.detours
    p_j, p_r = summary.position(j), summary.position(r)
    if kind == KIND_FR:
        path = det.path(p_j, p_r)
        if path is None:
            return unchanged(genome)
        via = path[1:-1]
    else:
        via = np.array([det.clamp(p) for p in summary.track(j, r)[::3]])[1:]
    cut = splice(genome, summary, problem, j, via, rejoin=r, rejoin_limit=r + 60)
    if cut is None:
        return unchanged(genome)
    g = cut.genome
    # eq. 8: the first command of the push turns at least pi/2 away from the FR centre
    h = problem.layout.heading(g)
    chi_d = bearing(p_j, centre)
    theta = math.remainder(float(h[j]) - chi_d, 2 * math.pi)
    if abs(theta) < math.pi / 2:
        side = math.copysign(1.0, theta) if theta != 0 else float(rng.choice((-1.0, 1.0)))
        h[j] = chi_d + side * math.pi / 2
        continuous(h, j, None if j == 0 else float(h[j - 1]))
    return repair(g, problem.layout, summary, problem.terrain)
