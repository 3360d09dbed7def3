"""The mTSP instance of the DR assignment (paper §5.3.2, eq. 7) and its feasibility.

The multi-UAV problem is reduced to one single-UAV problem per UAV: which UAV visits which DR,
and in which order. Objective (eq. 7, our reading of its turn term, see ``docs/decisions.md``)::

    cost = sum_j  L_j * (1 + alpha * theta_j / pi)

where ``L_j`` is UAV j's path length (start -> its DRs -> final, FR-aware distances) and
``theta_j`` the sum of its turn angles at the DR centers it visits (Fig. 4; 0 = straight on,
pi = U-turn; the start and final points carry no turn). ``alpha`` is the turn weight as a
fraction of the path length: one U-turn costs ``alpha * L_j``. Constraints: each DR to exactly
one UAV, ``min_drs_j <= |DRs_j| <= max_drs_j`` and ``L_j <= max_length_ft_j``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planning.assignment.chromosome import decode, encode
from planning.assignment.kernels import _route_eval

__all__ = [
    "InfeasibleAssignmentError",
    "MtspProblem",
    "check_feasibility",
    "cruise_airspeed_fps",
    "problem_from_scenario",
    "scenario_points",
    "turn_angles",
]


class InfeasibleAssignmentError(ValueError):
    """The assignment problem has no solution; the message names the reason."""


def _frozen(a, dtype) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.flags.writeable = False
    return arr


def turn_angles(coords: np.ndarray, waypoints=None) -> np.ndarray:
    """Turn angle ``T[a, k, b]`` at point ``k`` when arriving from ``a`` and leaving to ``b``.

    The angle between the incoming and the outgoing leg (Fig. 4), in [0, pi]; 0 is straight
    on. Legs are straight lines between the points, or, with ``waypoints``, the last and first
    segment of the FR-avoiding polylines. A zero-length leg has no direction and gives 0.

    Parameters
    ----------
    coords : numpy.ndarray
        ``(P, 2)`` point coordinates.
    waypoints : nested sequence of numpy.ndarray, optional
        ``waypoints[i][j]`` the ``(k, 2)`` polyline from ``i`` to ``j``.

    Returns
    -------
    numpy.ndarray
        ``(P, P, P)`` angles in radians.
    """
    pts = np.asarray(coords, dtype=np.float64)
    p = len(pts)
    arrive = pts[None, :, :] - pts[:, None, :]  # arrive[a, k]: direction a -> k
    depart = arrive.copy()  # depart[k, b]: direction k -> b
    if waypoints is not None:
        for i in range(p):
            for j in range(p):
                w = np.asarray(waypoints[i][j])
                if len(w) >= 2:
                    depart[i, j] = w[1] - w[0]
                    arrive[i, j] = w[-1] - w[-2]
    arrive = _unit(arrive)
    depart = _unit(depart)
    dots = np.einsum("akx,kbx->akb", arrive, depart)
    valid = (np.abs(arrive).sum(-1)[:, :, None] > 0) & (np.abs(depart).sum(-1)[None] > 0)
    return np.where(valid, np.arccos(np.clip(dots, -1.0, 1.0)), 0.0)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > 1e-12, v / np.where(norm > 1e-12, norm, 1.0), 0.0)


@dataclass(frozen=True, eq=False)
class MtspProblem:
    """One mTSP instance (eq. 7), independent of the scenario file.

    Parameters
    ----------
    distance_ft : numpy.ndarray
        ``(P, P)`` symmetric, finite, non-negative distances between all points.
    starts, finals : sequence of int
        Per UAV, the point index of its start and final point.
    min_drs, max_drs : sequence of int
        Per UAV, the bounds on its number of DRs.
    max_length_ft : sequence of float
        Per UAV, the path-length limit, already ``min(max_path_length_ft, mission_time *
        cruise airspeed)``; ``inf`` for none.
    dr_indices : sequence of int
        Point indices of the DR centers; DR-x (label ``x + 1``) is ``dr_indices[x - 1]``.
    coords : numpy.ndarray
        ``(P, 2)`` point coordinates, for the turn angles.
    turn_weight : float
        alpha of eq. 7, as a fraction of the path length per pi of turning.
    point_ids, uav_ids : sequence of str, optional
        Names; default ``P0, P1, ...`` and ``UAV1, UAV2, ...``.
    waypoints : nested sequence, optional
        Polylines between the points; if given, turn angles use their end segments.
    penalty : float
        Cost per foot over a length limit inside the GA (feasibility is still ranked first).

    Raises
    ------
    ValueError
        If shapes, indices or values are inconsistent.
    """

    distance_ft: np.ndarray
    starts: tuple[int, ...]
    finals: tuple[int, ...]
    min_drs: tuple[int, ...]
    max_drs: tuple[int, ...]
    max_length_ft: tuple[float, ...]
    dr_indices: tuple[int, ...]
    coords: np.ndarray
    turn_weight: float = 0.0
    point_ids: tuple[str, ...] | None = None
    uav_ids: tuple[str, ...] | None = None
    waypoints: object = field(default=None, repr=False, compare=False)
    penalty: float = 100.0
    turn: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        d = _frozen(self.distance_ft, np.float64)
        object.__setattr__(self, "distance_ft", d)
        object.__setattr__(self, "coords", _frozen(self.coords, np.float64))
        for name in ("starts", "finals", "min_drs", "max_drs", "dr_indices"):
            object.__setattr__(self, name, tuple(int(v) for v in getattr(self, name)))
        object.__setattr__(self, "max_length_ft", tuple(float(v) for v in self.max_length_ft))
        object.__setattr__(self, "turn_weight", float(self.turn_weight))
        self._validate()
        p, m = len(d), len(self.starts)
        if self.point_ids is None:
            object.__setattr__(self, "point_ids", tuple(f"P{i}" for i in range(p)))
        if self.uav_ids is None:
            object.__setattr__(self, "uav_ids", tuple(f"UAV{j + 1}" for j in range(m)))
        object.__setattr__(self, "point_ids", tuple(self.point_ids))
        object.__setattr__(self, "uav_ids", tuple(self.uav_ids))
        if len(self.point_ids) != p or len(self.uav_ids) != m:
            raise ValueError("point_ids must name every point and uav_ids every UAV")
        turn = turn_angles(self.coords, self.waypoints) if self.turn_weight > 0 else np.zeros(
            (1, 1, 1))
        object.__setattr__(self, "turn", _frozen(turn, np.float64))

    def _validate(self):
        d = self.distance_ft
        p = len(d)
        if d.ndim != 2 or d.shape != (p, p):
            raise ValueError(f"distance_ft must be square, got shape {d.shape}")
        if not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ValueError("distance_ft must be finite and non-negative")
        if not np.allclose(d, d.T, rtol=1e-9, atol=1e-9):
            raise ValueError("distance_ft must be symmetric")
        if self.coords.shape != (p, 2):
            raise ValueError(f"coords must be ({p}, 2), got {self.coords.shape}")
        m = len(self.starts)
        if m == 0:
            raise ValueError("at least one UAV is needed")
        for name in ("finals", "min_drs", "max_drs", "max_length_ft"):
            if len(getattr(self, name)) != m:
                raise ValueError(f"{name} must have one entry per UAV ({m})")
        idx = np.array(self.starts + self.finals + self.dr_indices, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= p):
            raise ValueError("point indices out of range")
        drs = set(self.dr_indices)
        if len(drs) != len(self.dr_indices):
            raise ValueError("dr_indices must be distinct")
        if drs & (set(self.starts) | set(self.finals)):
            raise ValueError("a DR cannot also be a start or final point")
        for j in range(m):
            if not 0 <= self.min_drs[j] <= self.max_drs[j]:
                raise ValueError(f"UAV {j}: need 0 <= min_drs <= max_drs")
            if not self.max_length_ft[j] > 0:
                raise ValueError(f"UAV {j}: max_length_ft must be positive")
        if not (np.isfinite(self.turn_weight) and self.turn_weight >= 0):
            raise ValueError("turn_weight must be >= 0")
        if not self.penalty > 0:
            raise ValueError("penalty must be positive")

    # ----------------------------------------------------------------- sizes and encodings

    @property
    def n_uavs(self) -> int:
        """Number of UAVs (salesmen)."""
        return len(self.starts)

    @property
    def n_drs(self) -> int:
        """Number of DRs (cities)."""
        return len(self.dr_indices)

    def labels_to_points(self, labels: np.ndarray) -> np.ndarray:
        """Point indices of DR labels (label ``x + 1`` is DR-x, Fig. 5)."""
        return np.asarray(self.dr_indices, dtype=np.int64)[np.asarray(labels) - 2]

    def to_routes(self, chromosome: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chromosome -> ``(routes (m, #DR), lens (m,))`` of point indices, for the kernels."""
        parts = decode(chromosome)
        if len(parts) != self.n_uavs:
            raise ValueError(f"chromosome has {len(parts)} UAVs, problem has {self.n_uavs}")
        routes = np.zeros((self.n_uavs, max(self.n_drs, 1)), dtype=np.int64)
        lens = np.zeros(self.n_uavs, dtype=np.int64)
        for j, r in enumerate(parts):
            routes[j, : len(r)] = self.labels_to_points(r)
            lens[j] = len(r)
        return routes, lens

    def from_routes(self, routes: np.ndarray, lens: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_routes`."""
        label_of = np.zeros(len(self.distance_ft), dtype=np.int64)
        label_of[list(self.dr_indices)] = np.arange(2, self.n_drs + 2)
        return encode([label_of[routes[j, : lens[j]]] for j in range(self.n_uavs)])

    def kernel_args(self) -> tuple:
        """Arguments of the compiled kernels, in their order."""
        return (
            self.distance_ft,
            self.turn,
            self.turn_weight > 0,
            self.turn_weight,
            self.penalty,
            np.asarray(self.starts, dtype=np.int64),
            np.asarray(self.finals, dtype=np.int64),
            np.asarray(self.min_drs, dtype=np.int64),
            np.asarray(self.max_drs, dtype=np.int64),
            np.asarray(self.max_length_ft, dtype=np.float64),
        )

    # ----------------------------------------------------------------- objective (eq. 7)

    def tour(self, j: int, points: Sequence[int]) -> tuple[float, float]:
        """``(L_j, theta_j)`` of UAV ``j`` flying ``start -> points -> final``."""
        r = np.asarray(points, dtype=np.int64)
        length, theta = _route_eval(
            self.distance_ft, self.turn, self.turn_weight > 0, self.starts[j], self.finals[j],
            r, len(r))
        return float(length), float(theta)

    def evaluate(self, chromosome: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        """Score a chromosome.

        Returns
        -------
        cost : float
            Eq. 7 objective (path lengths plus turn penalty), no constraint terms.
        violation : float
            Total length excess in ft plus, per missing or extra DR, the largest length limit
            (0 when feasible).
        lengths, thetas : numpy.ndarray
            Per UAV path length and summed turn angle.
        """
        parts = decode(chromosome)
        lengths = np.empty(self.n_uavs)
        thetas = np.empty(self.n_uavs)
        violation = 0.0
        for j, r in enumerate(parts):
            lengths[j], thetas[j] = self.tour(j, self.labels_to_points(r))
            violation += max(lengths[j] - self.max_length_ft[j], 0.0)
            bad = max(self.min_drs[j] - len(r), 0) + max(len(r) - self.max_drs[j], 0)
            violation += bad * (1.0 + float(np.max(self.distance_ft)))
        cost = float(np.sum(lengths + self.turn_cost(lengths, thetas)))
        return cost, violation, lengths, thetas

    def turn_cost(self, length, theta):
        """Turn term of eq. 7 for path length(s) ``L`` and summed turn angle(s) ``theta``.

        ``alpha * L * theta / pi``: alpha is a fraction of the path length per pi of turning.
        """
        return self.turn_weight * np.asarray(length) * np.asarray(theta) / np.pi


# --------------------------------------------------------------------------- feasibility


def check_feasibility(problem: MtspProblem) -> None:
    """Reject problems that provably have no feasible assignment.

    Raises
    ------
    InfeasibleAssignmentError
        Naming the first reason found: count bounds that cannot add up to ``#DR``, a UAV
        that cannot fly start -> final within its limit, a UAV that cannot reach ``min_drs``
        DRs, or a DR that no UAV can reach within its limit.
    """
    n, d = problem.n_drs, problem.distance_ft
    lo, hi = sum(problem.min_drs), sum(problem.max_drs)
    if lo > n:
        raise InfeasibleAssignmentError(
            f"sum of min_drs ({lo}) exceeds the number of DRs ({n})")
    if hi < n:
        raise InfeasibleAssignmentError(
            f"sum of max_drs ({hi}) is less than the number of DRs ({n})")
    drs = np.asarray(problem.dr_indices, dtype=np.int64)
    reach = np.zeros((problem.n_uavs, n), dtype=bool)
    for j, uav in enumerate(problem.uav_ids):
        s, f, limit = problem.starts[j], problem.finals[j], problem.max_length_ft[j]
        if d[s, f] > limit:
            raise InfeasibleAssignmentError(
                f"{uav} cannot fly from its start to its final point within its path limit "
                f"({d[s, f]:.0f} ft > {limit:.0f} ft)")
        reach[j] = d[s, drs] + d[drs, f] <= limit
        if reach[j].sum() < problem.min_drs[j]:
            raise InfeasibleAssignmentError(
                f"{uav} can reach only {int(reach[j].sum())} DRs within its path limit "
                f"({limit:.0f} ft), fewer than its min_drs ({problem.min_drs[j]})")
    for x in range(n):
        if not reach[:, x].any():
            raise InfeasibleAssignmentError(
                f"{problem.point_ids[drs[x]]} cannot be reached by any UAV within its path "
                "limit")


# --------------------------------------------------------------------------- scenario adapter


def cruise_airspeed_fps(scenario) -> float:
    """Cruise airspeed for the mission-time limit: the middle of ``aircraft.airspeed_fps``."""
    lo, hi = scenario.aircraft.airspeed_fps
    return 0.5 * (float(lo) + float(hi))


def scenario_points(scenario) -> tuple[np.ndarray, tuple[str, ...]]:
    """Points of the distance matrix: every UAV's start, then every DR center, then finals.

    Ids are ``<uav>.start``, the DR ids, and ``<uav>.final``.
    """
    ids, pts = [], []
    for u in scenario.uavs:
        ids.append(f"{u.id}.start")
        pts.append(u.start[:2])
    for r in scenario.regions.desired:
        ids.append(r.id)
        pts.append(r.center[:2])
    for u in scenario.uavs:
        ids.append(f"{u.id}.final")
        pts.append(u.final[:2])
    return np.asarray(pts, dtype=np.float64), tuple(ids)


def problem_from_scenario(scenario, table, turn_weight: float | None = None) -> MtspProblem:
    """Build the mTSP of a scenario from its distance table.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
        Uses ``uavs`` (start, final, min/max_drs, max_path_length_ft, mission_time_s),
        ``regions.desired`` (ids), ``aircraft.airspeed_fps`` and ``planner.mtsp.turn_weight``.
    table : planning.assignment.distances.DistanceTable
        Distances over the points of :func:`scenario_points` (any order; matched by id).
    turn_weight : float, optional
        Overrides ``planner.mtsp.turn_weight``.

    Returns
    -------
    MtspProblem
        With ``max_length_ft_j = min(max_path_length_ft_j, mission_time_s_j * cruise)``,
        cruise being :func:`cruise_airspeed_fps`.
    """
    cruise = cruise_airspeed_fps(scenario)
    index = {pid: i for i, pid in enumerate(table.ids)}
    uavs = scenario.uavs
    coords = np.array([table.waypoints[i][i][0] for i in range(len(table.ids))])
    alpha = scenario.planner.mtsp.turn_weight if turn_weight is None else turn_weight
    return MtspProblem(
        distance_ft=table.distance_ft,
        starts=tuple(index[f"{u.id}.start"] for u in uavs),
        finals=tuple(index[f"{u.id}.final"] for u in uavs),
        min_drs=tuple(u.min_drs for u in uavs),
        max_drs=tuple(u.max_drs for u in uavs),
        max_length_ft=tuple(min(float(u.max_path_length_ft), float(u.mission_time_s) * cruise)
                            for u in uavs),
        dr_indices=tuple(index[r.id] for r in scenario.regions.desired),
        coords=coords,
        turn_weight=float(alpha),
        point_ids=table.ids,
        uav_ids=tuple(u.id for u in uavs),
        waypoints=table.waypoints,
    )
