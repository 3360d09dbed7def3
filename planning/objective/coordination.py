"""Team coordination of the final stage: who may step together, and the team's standing (SPEC §15).

The final stage's UAVs each optimise the information their path *adds* to the team map of
the others' plans (team-aware CI, SPEC §11). If two UAVs that can reach the same DR area
move in the same epoch, each values cells against the other's *old* plan: both claim the
same unimaged strip and the team counts it once (the gain of one is undone by the other).
The stage therefore steps the UAVs Gauss–Seidel fashion: within an epoch the *classes* of a
colouring of the conflict graph take turns, each under the team map of everyone's freshest
plan; UAVs of one class cannot reach a common DR cell, so they step in parallel without
interfering.

With a fixed map of the others, a UAV's fitness is the team's fitness less a constant (the
others' information and terms), so its island's reference best — which elitism never loses —
is also the team's best over that UAV's moves: the team's information and reference fitness
never fall from one turn to the next (:func:`team_standing` measures them under one map).

- :func:`reach_mask`: the DR cells a UAV can image within its mission time (an ellipse with
  foci at its start and final point, grown by a footprint).
- :func:`conflict_classes`: greedy colouring of the conflict graph, in UAV order.
- :func:`team_standing`: the team's information and reference fitness under one consistent
  map (each cell credited once, to the first UAV holding its best value).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planning.objective.information import dr_cell_centres, team_shares
from planning.objective.rows import ROW
from planning.world.arrays import ScenarioArrays

__all__ = ["FOOTPRINT_AGL_FACTOR", "TeamStanding", "conflict_classes", "reach_mask",
           "team_maps_without_each", "team_standing"]

#: The footprint a reach is grown by: the outer view cone at this many times the minimum AGL
#: (an over-estimate costs parallelism only; an under-estimate would let two UAVs of one
#: class image a common cell).
FOOTPRINT_AGL_FACTOR = 10.0


def reach_mask(arrays: ScenarioArrays, start_ft: Sequence[float], final_ft: Sequence[float],
               mission_time_s: float, ground_speed_fps: float,
               footprint_ft: float) -> np.ndarray:
    """``(M,)`` bool: the DR cells a UAV can image within its mission time.

    A cell is reachable when a path start → cell → final point no longer than
    ``ground_speed_fps * mission_time_s`` passes within ``footprint_ft`` of it:
    ``|s - c| + |c - f| <= V T + 2 r`` (the ellipse with foci ``s`` and ``f``, grown).

    Parameters
    ----------
    arrays : ScenarioArrays
    start_ft, final_ft : sequence of float
        East, north of the start and final points (further entries ignored).
    mission_time_s : float
    ground_speed_fps : float
        The fastest ground speed (top airspeed plus the mean wind's speed).
    footprint_ft : float
        How far from its track a UAV can image.
    """
    c = dr_cell_centres(arrays)
    s = np.asarray(start_ft[:2], dtype=np.float64)
    f = np.asarray(final_ft[:2], dtype=np.float64)
    d = np.hypot(*(c - s).T) + np.hypot(*(c - f).T)
    return d <= ground_speed_fps * mission_time_s + 2.0 * footprint_ft


def conflict_classes(reach: Sequence[np.ndarray]) -> list[list[int]]:
    """Colour the conflict graph greedily in UAV order: classes of UAVs that may step together.

    UAVs ``i`` and ``j`` conflict when their reach masks share a DR cell. UAV ``j`` joins the
    first class holding none of its neighbours (deterministic: a function of the geometry).

    Returns
    -------
    list of list of int
        UAV indices per class, in turn order (every UAV exactly once).
    """
    masks = [np.asarray(m, dtype=bool) for m in reach]
    classes: list[list[int]] = []
    for j, mj in enumerate(masks):
        for cls in classes:
            if not any(np.any(mj & masks[i]) for i in cls):
                cls.append(j)
                break
        else:
            classes.append([j])
    return classes


@dataclass(frozen=True)
class TeamStanding:
    """The team's figures under one consistent map.

    Attributes
    ----------
    info : float
        Team CI: every DR cell once, at its best value over the UAVs' maps.
    fitness_ref : float
        Sum of the UAVs' reference fitnesses (base weights), each UAV's CI replaced by its
        share of the team's (the cells it holds the best value of; ties to the first UAV).
    feasible : bool
        Every UAV's path feasible under the reference rule.
    own_info : float
        Sum of the UAVs' own CI, each on its own map (``own_info - info``: counted twice).
    shares : numpy.ndarray
        ``(U,)`` each UAV's share of ``info``.
    """

    info: float
    fitness_ref: float
    feasible: bool
    own_info: float
    shares: np.ndarray

    def key(self) -> tuple[bool, float]:
        """The reference rule's order: feasible first, then the fitness."""
        return (self.feasible, self.fitness_ref)


def team_standing(arrays: ScenarioArrays, models: Sequence, rows: Sequence[np.ndarray],
                  coverages: Sequence[np.ndarray]) -> TeamStanding:
    """The team's information and reference fitness under one map (module docstring).

    Parameters
    ----------
    arrays : ScenarioArrays
    models : sequence of planning.objective.fitness.ObjectiveFitness
        Per UAV: its reference rule (``reference(rows) -> (feasible, fitness_ref)``).
    rows : sequence of numpy.ndarray
        Per UAV: its plan's components row (its CI may be against any map: it is replaced).
    coverages : sequence of numpy.ndarray
        Per UAV: its plan's own ``(M,)`` DR-cell map.
    """
    team, shares = team_shares(arrays, coverages)
    feasible, fitness = True, 0.0
    for model, row, share in zip(models, rows, shares, strict=True):
        r = np.array(row, dtype=np.float64, copy=True)[None, :]
        r[0, ROW["info"]] = share
        ok, ref = model.reference(r)
        feasible &= bool(ok[0])
        fitness += float(ref[0])
    area = arrays.cell_area_ft2
    own = sum(float(np.sum(c, dtype=np.float64)) for c in coverages)
    return TeamStanding(info=float(team.sum() * area), fitness_ref=float(fitness),
                        feasible=bool(feasible), own_info=own * area, shares=shares)


def team_maps_without_each(coverages) -> list[np.ndarray | None]:
    """Per UAV, the team map of every *other* UAV's map (None for a team of one).

    The leave-one-out maps of :func:`planning.objective.information.team_coverage` from
    running maxima from both ends: ``3 N`` cell-wise maxima for ``N`` UAVs instead of
    ``N (N - 1)``. A maximum is exact, so each map equals ``team_coverage`` of the others bit
    for bit (the team turns' maps at 16 UAVs: 45 maxima instead of 240).
    """
    maps = list(coverages)
    n = len(maps)
    if n < 2:
        return [None] * n
    before = [None, maps[0].copy()]  # before[i]: the maximum of maps[:i]
    for m in maps[1:-1]:
        before.append(np.maximum(before[-1], m))
    out: list[np.ndarray | None] = [None] * n
    out[-1] = before[-1]
    after = maps[-1].copy()  # the maximum of maps[i + 1:]
    for i in range(n - 2, -1, -1):
        out[i] = after.copy() if before[i] is None else np.maximum(before[i], after)
        np.maximum(after, maps[i], out=after)
    return out
