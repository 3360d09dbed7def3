"""What one evaluation of a path produced: components, the figures around them, the team.

:class:`Components` are the six terms of the fitness (SPEC §5), reported separately wherever
fitness is. :class:`Evaluation` adds what the planner and its tables need to judge a path
beyond its fitness: seconds in FRs and outside the ROI, the final error split into
horizontal and altitude parts, the lowest AGL, which assigned DRs were *visited* (at least
:data:`planning.objective.task.VISIT_S` seconds of ground track inside, SPEC §5), and on
request the flown trajectory and the coverage map. :class:`TeamEvaluation` is all UAVs on
one shared coverage map.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

__all__ = ["COMPONENT_NAMES", "Components", "Evaluation", "TeamEvaluation"]

#: The fitness components in the order of the fitness formula (SPEC §5).
COMPONENT_NAMES = ("info", "forces", "forbidden", "final_dist_ft", "energy_ft_lbf", "clearance")


@dataclass(frozen=True)
class Components:
    """The objective's components, reported separately wherever fitness is (SPEC §5, §9).

    Attributes
    ----------
    info : float
        Collected information CI (§3.1), ft.
    forces : float
        Attractive minus repellent forces (§3.2), in CI units.
    forbidden : float
        FR penalty (§3.1, Fig. 3), flight outside the ROI included (SPEC §5), ft·s.
    final_dist_ft : float
        3-D distance from the path's end to the final point (§3.3).
    energy_ft_lbf : float
        Dissipated energy (§3.4).
    clearance : float
        Terrain-clearance penalty, and the crash penalty of an infeasible path.
    """

    info: float
    forces: float
    forbidden: float
    final_dist_ft: float
    energy_ft_lbf: float
    clearance: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict keyed by :data:`COMPONENT_NAMES`."""
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Everything one evaluation of one UAV path produced. Pickles (it crosses Ray processes).

    Attributes
    ----------
    fitness : float
        Fitness under the weights it was evaluated with.
    components : Components
    forbidden_s : float
        Seconds flown inside FRs.
    outside_roi_s : float
        Seconds flown outside the region of interest (penalised like an FR, SPEC §5).
    final_horizontal_ft, final_alt_error_ft : float
        Horizontal distance and absolute altitude difference between the path's end (or
        crash point) and the final point.
    dr_collected_ft2 : numpy.ndarray
        ``(K,)`` area of each DR imaged at least once.
    dr_info : numpy.ndarray
        ``(K,)`` CI per DR (sums to ``components.info``).
    dr_visited : numpy.ndarray
        ``(K,)`` bool: the ground track stayed inside the DR for at least
        :data:`~planning.objective.task.VISIT_S` seconds in a row (a corner clip is not a
        visit, SPEC §5).
    dr_inside_s : numpy.ndarray
        ``(K,)`` seconds of ground track inside each DR, all passes together.
    crashed : bool
        AGL went below 0 or the simulation diverged: the path is infeasible.
    diverged : bool
        The crash was the simulation's: the closed loop left the flight envelope or a state
        went non-finite (``Trajectory.diverged``), not the terrain.
    crash_t_s : float
        Time of the crash, NaN if none.
    min_agl_ft : float
        Lowest AGL flown (negative at a crash: the AGL of the crash sample).
    n_footprints : int
        Footprints taken.
    path_length_ft : float
        Horizontal length flown (up to the crash).
    over_dr_s : float
        Seconds with the ground track inside a DR (SPEC §11).
    over_new_dr_s : float
        Of those, seconds over a DR cell holding less than the best value the UAV could give
        it there (the inner ring's, at its AGL): seconds that can still add information.
    trajectory : object or None
        The flown trajectory (kept on request).
    coverage : numpy.ndarray or None
        ``(M,)`` best value per DR cell (kept on request; needed by team evaluation).
    sample_dr, sample_fr : numpy.ndarray or None
        ``(n,)`` int32 DR / FR index under each trajectory sample, -1 outside (with the
        trajectory).
    """

    fitness: float
    components: Components
    forbidden_s: float
    outside_roi_s: float
    final_horizontal_ft: float
    final_alt_error_ft: float
    dr_collected_ft2: np.ndarray
    dr_info: np.ndarray
    dr_visited: np.ndarray
    dr_inside_s: np.ndarray
    crashed: bool
    crash_t_s: float
    min_agl_ft: float
    n_footprints: int
    path_length_ft: float
    over_dr_s: float = 0.0
    over_new_dr_s: float = 0.0
    trajectory: object | None = None
    coverage: np.ndarray | None = None
    sample_dr: np.ndarray | None = None
    sample_fr: np.ndarray | None = None
    diverged: bool = False

    def lean(self) -> Evaluation:
        """The same evaluation without trajectory, coverage and per-sample regions."""
        return replace(self, trajectory=None, coverage=None, sample_dr=None, sample_fr=None)

    def reweighted(self, weights) -> Evaluation:
        """The same components under other :class:`~planning.objective.weights.Weights`.

        After a weight adaptation; no re-simulation.
        """
        return replace(self, fitness=weights.fitness(self.components))


@dataclass(frozen=True, eq=False)
class TeamEvaluation:
    """All UAVs' paths on one shared coverage map (SPEC §1 step 4, §5 multi-UAV).

    Attributes
    ----------
    fitness : float
        Sum over UAVs of their fitness with each UAV's CI replaced by its share of the team
        CI (the cells where it holds the team's best value; ties go to the first UAV).
    info : float
        Team CI: overlap counted once, at its best resolution.
    dr_info, dr_collected_ft2 : numpy.ndarray
        ``(K,)`` per DR on the team map.
    dr_visited : numpy.ndarray
        ``(K,)`` bool, visited by any UAV.
    info_share : numpy.ndarray
        ``(U,)`` each UAV's share of the team CI.
    members : tuple of Evaluation
        Per-UAV evaluations (their own, unshared CI).
    coverage : numpy.ndarray
        ``(M,)`` team map.
    """

    fitness: float
    info: float
    dr_info: np.ndarray
    dr_collected_ft2: np.ndarray
    dr_visited: np.ndarray
    info_share: np.ndarray
    members: tuple[Evaluation, ...]
    coverage: np.ndarray = field(repr=False)
