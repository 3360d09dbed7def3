"""ATES and CALT: the altitude operators (§5.5.5, §5.5.6; SPEC §7).

ATES (ascend to escape)
    Where the parent's AGL falls below the critical level (minimum AGL + 150 ft), raise the
    altitude commands ahead of it — from as many seconds before as the climb takes at the
    autopilot's climb rate, plus settling — to the highest terrain of that stretch + the
    critical level + 50 ft. If the energy the climb costs under the base weights is larger than
    the clearance penalty it avoids, turn away instead: the stretch is re-routed around the
    high ground on the side where the terrain is lower.
CALT (change altitude), called beside another operator (§5.5.7 lines 30, 38, 42):
    ``focus="fr"`` (with PFFR): climb over an FR that cannot be avoided (the paper's CALT
    always ascends there), by the amount that lowers the FR penalty (its AGL factor) most net
    of the energy it costs;
    ``focus="dr"`` (with PTDR): over a DR, descend for resolution or climb for a wider
    footprint, whichever gives more collected information on the parent's own track over that
    DR (estimated with the footprint rule of §3.1 on the DR's cells) net of the energy (of the
    climb, or of climbing back after a descent);
    ``focus="final"`` (with PTFP): reach the final point's altitude ``A`` seconds before the
    end, ``A`` the climb or descent time plus settling.
    Registered alone, CALT picks its focus from the parent: an FR it flies through first, else
    a final altitude out of tolerance, else a DR.
"""

from __future__ import annotations

import math

import numpy as np

from planning.flight.commands import COMMAND_PERIOD_S
from planning.objective.information import collect_information
from planning.paths.final.chromosome import repair
from planning.paths.final.operators.common import incursions, unchanged
from planning.paths.final.problem import FinalProblem
from planning.paths.final.splice import splice
from planning.paths.final.summary import KIND_DR, KIND_FR, FlightSummary

__all__ = ["SETTLE_S", "altitude_gain", "ates", "calt", "critical_stretch"]

#: Seconds the altitude loop needs to settle after a climb or descent (docs/decisions.md).
SETTLE_S = 20
_DR_OFFSETS_FT = (-400.0, -200.0, 0.0, 200.0, 400.0, 700.0)
_FR_CLIMBS_FT = (0.0, 200.0, 400.0, 700.0, 1000.0)


def _climb_s(problem: FinalProblem, dh_ft: float) -> int:
    """Seconds to change altitude by ``dh_ft`` (80 % of the climb-rate limit) plus settling."""
    return math.ceil(abs(dh_ft) / (0.8 * problem.turn.climb_fps)) + SETTLE_S


def _raise(g: np.ndarray, problem: FinalProblem, t0: int, t1: int, floor_ft) -> None:
    """Altitude commands of the blocks overlapping ``[t0, t1)`` to at least ``floor_ft``."""
    a = problem.layout.altitude(g)
    b0, b1 = max(0, t0 // COMMAND_PERIOD_S), min(len(a), -(-t1 // COMMAND_PERIOD_S))
    a[b0:b1] = np.maximum(a[b0:b1], floor_ft)


def _energy(problem: FinalProblem, climb_ft: float) -> float:
    """Fitness cost of climbing ``climb_ft`` under the base weights (§3.4)."""
    arr = problem.arrays
    return problem.base_weights.energy * arr.weight_lbf * max(climb_ft, 0.0) / (
        arr.propulsive_efficiency)


# --------------------------------------------------------------------------- ATES


def critical_stretch(summary: FlightSummary, problem: FinalProblem) -> tuple[int, int] | None:
    """First and last second of the first stretch below the critical AGL, or ``None``."""
    low = np.flatnonzero(summary.agl < problem.critical_agl_ft)
    if not len(low):
        return None
    breaks = np.flatnonzero(np.diff(low) > 1)
    end = low[breaks[0]] if len(breaks) else low[-1]
    return int(low[0]), int(end)


def ates(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator) -> np.ndarray:
    """Climb ahead of terrain the path skims (or turn away), module docstring."""
    found = critical_stretch(summary, problem)
    if found is None:
        return unchanged(genome)
    t_a, t_b = found
    n = len(summary)
    lo, hi = max(0, t_a - 10), min(n - 1, t_b + 10)
    ground = summary.alt[lo:hi + 1].astype(np.float64) - summary.agl[lo:hi + 1]
    target = float(ground.max()) + problem.critical_agl_ft + 50.0
    climb = target - float(summary.alt[t_a])
    arr = problem.arrays
    deficit = np.maximum(0.0, arr.min_agl_ft - summary.agl[lo:hi + 1].astype(np.float64))
    penalty = arr.clearance_rate * float(deficit.sum())
    if summary.crashed or (summary.agl[lo:hi + 1] < 0).any():
        penalty += arr.crash_penalty
    if _energy(problem, climb) > penalty and penalty > 0:
        turned = _turn_away(genome, summary, problem, t_a, t_b)
        if turned is not None:
            return turned
    g = np.array(genome, dtype=np.float64)
    _raise(g, problem, t_a - _climb_s(problem, climb), t_b + SETTLE_S, target)
    return repair(g, problem.layout, summary, problem.terrain)


def _turn_away(genome, summary, problem, t_a, t_b) -> np.ndarray | None:
    """Re-route ``[t_a, t_b]`` around the high ground on its lower side."""
    r = problem.turn_radius_ft()
    mid = (t_a + t_b) // 2
    p = summary.position(mid)
    c = float(summary.course[mid])
    normal = np.array([math.cos(c), -math.sin(c)])  # to the right of the course
    sides = [p + s * 2.5 * r * normal for s in (1.0, -1.0)]
    heights = [float(problem.terrain.height_at(*problem.detours.clamp(q))) for q in sides]
    via = problem.detours.clamp(sides[int(np.argmin(heights))])[None]
    t0 = max(0, t_a - 10)
    cut = splice(genome, summary, problem, t0, via, rejoin=t_b + (t_a - t0) + 10)
    if cut is None:
        return None
    return repair(cut.genome, problem.layout, summary, problem.terrain)


# --------------------------------------------------------------------------- CALT

_GAIN_SAMPLES = 150  # footprints an altitude estimate takes at most


def altitude_gain(summary: FlightSummary, problem: FinalProblem, dr: int, t0: int, t1: int,
                  offsets_ft=_DR_OFFSETS_FT) -> tuple[np.ndarray, np.ndarray]:
    """Estimated CI of DR ``dr`` from the parent's track ``[t0, t1]`` at altitude offsets.

    The objective's own footprint rule (:func:`~planning.objective.information.
    collect_information`, §3.1 with SPEC §5) applied to the track's per-second samples with
    their AGL shifted by each offset (never below the minimum AGL): the same cells, rings
    and resolution values the evaluation will count, on the parent's ground track.

    Returns
    -------
    offsets, info : numpy.ndarray
        The offsets tried and the estimated CI of each, ``(O,)``.
    """
    arr = problem.arrays
    offsets = np.asarray(offsets_ft, dtype=np.float64)
    if t1 < t0:
        return offsets, np.zeros(len(offsets))
    # at most _GAIN_SAMPLES footprints: the estimate compares offsets, its cost stays small
    window = slice(t0, t1 + 1, max(1, (t1 - t0 + 1) // _GAIN_SAMPLES))
    e, n = summary.east[window], summary.north[window]
    agl, course = summary.agl[window].astype(np.float64), summary.course[window]
    mine = arr.dr_cell_region == dr
    info = np.empty(len(offsets))
    for i, off in enumerate(offsets):
        cov, _ = collect_information(arr, e, n, np.maximum(agl + off, arr.min_agl_ft), course)
        info[i] = cov[mine].sum() * arr.cell_area_ft2
    return offsets, info


def _profile_energy(problem: FinalProblem, alt_cmd: np.ndarray) -> float:
    """§3.4 energy of an altitude-command profile: its climbs, under the base weights."""
    return _energy(problem, float(np.sum(np.maximum(np.diff(alt_cmd), 0.0))))


def _calt_dr(genome, summary, problem, dr) -> np.ndarray:
    seg = summary.segments_of(KIND_DR, dr)
    if not len(seg):
        return unchanged(genome)
    t0, t1 = int(seg[:, 2].min()), int(seg[:, 3].max())
    offsets, info = altitude_gain(summary, problem, dr, max(0, t0 - 5),
                                  min(len(summary) - 1, t1 + 5))
    layout = problem.layout
    a = layout.altitude(np.asarray(genome, dtype=np.float64)).copy()
    level = float(np.mean(summary.alt[t0:t1 + 1]))
    candidates = []
    for off, ci in zip(offsets, info, strict=True):
        new = a.copy()
        lead = _climb_s(problem, off)
        b0 = max(0, (t0 - lead) // COMMAND_PERIOD_S)
        b1 = min(len(a), -(-(t1 + 1) // COMMAND_PERIOD_S))
        new[b0:b1] = max(level + off, layout.min_alt_ft)
        # a lower level is climbed back from after the DR (the profile's own climbs count)
        cost = _profile_energy(problem, np.concatenate([[layout.start[2]], new])) - \
            _profile_energy(problem, np.concatenate([[layout.start[2]], a]))
        candidates.append((problem.base_weights.info * ci - cost, off, new))
    base = next(c for c in candidates if c[1] == 0.0)
    gain, off, new = max(candidates, key=lambda c: c[0])
    if off == 0.0 or gain <= base[0]:
        return unchanged(genome)
    g = np.array(genome, dtype=np.float64)
    layout.altitude(g)[:] = new
    return repair(g, layout, summary, problem.terrain)


def _calt_fr(genome, summary, problem) -> np.ndarray:
    segs = [s for s in incursions(summary) if s[0] == KIND_FR]
    if not segs:
        return unchanged(genome)
    arr = problem.arrays
    best_total, best_g = -np.inf, None
    for _, _m, t0, t1 in segs:
        e = summary.east[t0:t1 + 1].astype(np.float64)
        n = summary.north[t0:t1 + 1].astype(np.float64)
        i = np.clip((n // arr.cell_ft).astype(np.int64), 0, arr.shape[0] - 1)
        j = np.clip((e // arr.cell_ft).astype(np.int64), 0, arr.shape[1] - 1)
        depth = arr.fr_penalty_base[i, j] * arr.cell_ft
        agl = np.maximum(summary.agl[t0:t1 + 1].astype(np.float64), 1.0)
        base = np.sum(depth * (1.0 + arr.min_agl_ft / agl))
        gains = [problem.base_weights.forbidden * (base - np.sum(
            depth * (1.0 + arr.min_agl_ft / (agl + dh)))) - _energy(problem, dh)
            for dh in _FR_CLIMBS_FT]
        k = int(np.argmax(gains[1:])) + 1  # the paper's CALT ascends over an FR (§5.5.6)
        if best_g is None or gains[k] > best_total:
            dh = _FR_CLIMBS_FT[k]
            g = np.array(genome, dtype=np.float64)
            _raise(g, problem, int(t0) - _climb_s(problem, dh), int(t1) + 1,
                   float(summary.alt[t0:t1 + 1].max()) + dh)
            best_total, best_g = gains[k], g
    if best_g is None:
        return unchanged(genome)
    return repair(best_g, problem.layout, summary, problem.terrain)


def _calt_final(genome, summary, problem) -> np.ndarray:
    layout = problem.layout
    n = layout.n_steps
    final_alt = layout.final[2]
    probe = max(0, min(len(summary) - 1, n - 120))
    lead = _climb_s(problem, final_alt - float(summary.alt[probe])) + 10
    g = np.array(genome, dtype=np.float64)
    a = layout.altitude(g)
    b0 = max(0, (n - lead) // COMMAND_PERIOD_S)
    a[b0:] = final_alt
    return repair(g, layout, summary, problem.terrain)


def calt(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator, focus: str | None = None, dr: int | None = None
         ) -> np.ndarray:
    """Change the altitude for the objective ``focus`` calls for (module docstring).

    Parameters
    ----------
    focus : {"fr", "dr", "final"}, optional
        What CALT is called beside (PFFR, PTDR, PTFP); default: chosen from the parent.
    dr : int, optional
        With ``focus="dr"``: the DR (index); default one of the assigned DRs the parent flies
        over, the least collected more likely.
    """
    if summary.crashed:
        return unchanged(genome)
    if focus is None:
        if any(s[0] == KIND_FR for s in incursions(summary)):
            focus = "fr"
        elif abs(float(summary.alt[-1]) - problem.layout.final[2]) > (
                problem.task.tolerances.final_alt_ft):
            focus = "final"
        else:
            focus = "dr"
    if focus == "fr":
        return _calt_fr(genome, summary, problem)
    if focus == "final":
        return _calt_final(genome, summary, problem)
    if focus != "dr":
        raise ValueError(f"CALT focus must be 'fr', 'dr' or 'final', got {focus!r}")
    if dr is None:
        over = [int(k) for k in problem.task.dr_order if len(summary.segments_of(KIND_DR, k))]
        if not over:
            return unchanged(genome)
        w = 1.05 - summary.dr_collected[over].astype(np.float64)
        dr = over[int(rng.choice(len(over), p=w / w.sum()))]
    return _calt_dr(genome, summary, problem, int(dr))

