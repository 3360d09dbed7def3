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
from planning.paths.final.splice import splice
from planning.paths.final.summary import KIND_FR, FlightSummary

__all__ = ["pffr", "push_steps"]

_MAX_BACK_S = 40  # how far before the entry (after the exit) a clear start (rejoin) is sought
_WIDER_S = (0, 10, 25)  # further seconds before the entry and after the exit, if late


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
    best = None
    for extra in _WIDER_S:  # the paper's push first, then starting earlier, rejoining later
        cut = _push(genome, summary, problem, kind, i_in - max(b, lead) - extra,
                    i_out + max(b - b // 2, lead) + extra)
        if cut is not None and (best is None or abs(cut[1]) < abs(best[1])):
            best = cut
        if best is not None and abs(best[1]) <= 2:
            break
    if best is None:
        return unchanged(genome)
    g, _, j = best
    # eq. 8: the first command of the push turns at least pi/2 away from the FR centre
    h = problem.layout.heading(g)
    chi_d = bearing(summary.position(j), centre)
    theta = math.remainder(float(h[j]) - chi_d, 2 * math.pi)
    if abs(theta) < math.pi / 2:
        side = math.copysign(1.0, theta) if theta != 0 else float(rng.choice((-1.0, 1.0)))
        h[j] = chi_d + side * math.pi / 2
        continuous(h, j, None if j == 0 else float(h[j - 1]))
    return repair(g, problem.layout, summary, problem.terrain)


def _push(genome, summary: FlightSummary, problem: FinalProblem, kind: int, j0: int,
          r0: int) -> tuple[np.ndarray, int, int] | None:
    """One push stretch from near ``j0`` to near ``r0``: ``(genome, seconds late, start)``.

    An incursion that lasts to the end of the mission has no rejoin point: the stretch then
    ends at the mission's end, inside the ROI.
    """
    n = problem.layout.n_steps
    det = problem.detours
    j = _clear(summary, problem, j0, -1, _MAX_BACK_S)
    if j < 0:
        return None
    r = _clear(summary, problem, r0, +1, _MAX_BACK_S)
    if r < 0 and r0 < len(summary) - 1 - _MAX_BACK_S:
        return None
    end = r if r >= 0 else min(n, len(summary) - 1)
    if kind == KIND_FR:
        target = summary.position(end) if r >= 0 else det.clamp(summary.position(end))
        path = det.path(summary.position(j), target)
        if path is None:
            return None
        via = path[1:-1] if r >= 0 else path[1:]
    else:
        via = np.array([det.clamp(p) for p in summary.track(j, end)[::3]])[1:]
    if r >= 0:
        cut = splice(genome, summary, problem, j, via, rejoin=r, rejoin_limit=r + 60)
    else:
        cut = splice(genome, summary, problem, j, via, arrive_s=n)
    if cut is None:
        return None
    return cut.genome, cut.late_s, j
