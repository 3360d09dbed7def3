"""Objective weights and their adaptation (§3, after eq. 6; SPEC §5 "Adaptive weights").

:class:`Weights` holds resolved numbers only (the paper's "auto" final-point weight is
resolved to the mean DR area, §3.3). :func:`adapt_weights` is pure: the GA calls it every
``adapt_every`` generations (:func:`adaptation_due`) with its best evaluation and keeps the
returned weights (they are part of each island's checkpointed state).

Adaptation rules (each multiplies one weight by ``adapt_factor``):

- ``forbidden`` (w2) if the best path still spends any time inside an FR or outside the
  region of interest (which counts like an FR, SPEC §5);
- ``final_point`` (w3) if its end is outside the task's tolerances (SPEC §7: 200 ft
  horizontally, 100 ft in altitude);
- ``energy`` (w4) if its dissipated energy exceeds ``task.energy_budget_ft_lbf``;
- ``info`` (w1) if it does not *visit* every DR assigned to the UAV (at least 2 s of ground
  track inside, SPEC §5).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from planning.objective.evaluation import Components, Evaluation
from planning.objective.task import UavTask
from planning.world.arrays import ScenarioArrays

__all__ = ["WEIGHT_NAMES", "Weights", "adapt_weights", "adaptation_due", "fitness_of"]

WEIGHT_NAMES = ("info", "force", "forbidden", "final_point", "energy")


@dataclass(frozen=True)
class Weights:
    """Resolved objective weights.

    ``fitness = info*CI + force*forces - forbidden*FR - final_point*final_unit*(dist - slack)+
    - energy*E - clearance`` (SPEC §5; :meth:`fitness`).

    Parameters
    ----------
    info, force, forbidden, final_point, energy : float
        The weights w1 (CI), force, w2 (FR penalty), w3 (final point, in the paper's unit:
        the mean DR area, ft²), w4 (energy). Non-negative.
    final_unit : float
        Fixed scenario constant (1/ft²·CI-ft, see
        :class:`~planning.world.arrays.ScenarioArrays`) that turns ``final_point`` times a
        distance in ft into fitness units; not adapted.
    final_slack_ft : float
        The final-point distance that costs nothing (beyond the paper, docs/decisions.md):
        within the tolerance of a good plan an end closer still is not worth information.
        Fixed, not adapted; 0 is the paper's §3.3.

    Raises
    ------
    ValueError
        If a weight is negative or not finite, or ``final_unit`` is not positive.
    """

    info: float = 1.0
    force: float = 0.1
    forbidden: float = 1.0
    final_point: float = 1.0
    energy: float = 0.01
    final_unit: float = 1.0
    final_slack_ft: float = 0.0

    def __post_init__(self):
        for name in WEIGHT_NAMES:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"weights.{name}: must be finite and >= 0, got {v}")
            object.__setattr__(self, name, float(v))
        if not (math.isfinite(self.final_unit) and self.final_unit > 0):
            raise ValueError(f"weights.final_unit: must be > 0, got {self.final_unit}")
        object.__setattr__(self, "final_unit", float(self.final_unit))
        if not (math.isfinite(self.final_slack_ft) and self.final_slack_ft >= 0):
            raise ValueError(f"weights.final_slack_ft: must be >= 0, got {self.final_slack_ft}")
        object.__setattr__(self, "final_slack_ft", float(self.final_slack_ft))

    @classmethod
    def from_settings(cls, settings, arrays: ScenarioArrays) -> Weights:
        """Initial weights from the scenario's ``planner.weights``.

        Parameters
        ----------
        settings : planning.world.scenario.WeightSettings
            ``info, force, forbidden, final_point (None = auto), energy``.
        arrays : ScenarioArrays
            Supplies the mean DR area (the "auto" final-point weight, §3.3) and
            ``final_unit``.

        Returns
        -------
        Weights
        """
        final = settings.final_point
        if final is None or final == "auto":
            final = arrays.mean_dr_area_ft2
        return cls(info=settings.info, force=settings.force, forbidden=settings.forbidden,
                   final_point=final, energy=settings.energy, final_unit=arrays.final_unit,
                   final_slack_ft=getattr(settings, "final_slack_ft", 0.0))

    @property
    def final_per_ft(self) -> float:
        """Fitness lost per foot of final-point error, ``final_point * final_unit``."""
        return self.final_point * self.final_unit

    def combine(self, info, forces, forbidden, final_dist_ft, energy_ft_lbf, clearance):
        """The fitness formula of SPEC §5 on the six components (floats or arrays).

        ``w_info*CI + w_force*forces - w_forbidden*FR - w_final*(dist - slack)+ - w_energy*E
        - clearance``, with ``w_final`` per foot being :attr:`final_per_ft` and ``slack``
        :attr:`final_slack_ft`. The one place the formula is written: :meth:`fitness` and the
        vectorized scoring of component rows (:func:`planning.objective.rows.score_rows`)
        both call it, so they agree bit for bit.
        """
        beyond = np.maximum(np.asarray(final_dist_ft, dtype=np.float64) - self.final_slack_ft,
                            0.0) if self.final_slack_ft > 0 else final_dist_ft
        return (self.info * info + self.force * forces - self.forbidden * forbidden
                - self.final_per_ft * beyond - self.energy * energy_ft_lbf - clearance)

    def fitness(self, components: Components) -> float:
        """Fitness of SPEC §5 from ``components`` under these weights (:meth:`combine`)."""
        c = components
        return float(self.combine(c.info, c.forces, c.forbidden, c.final_dist_ft,
                                  c.energy_ft_lbf, c.clearance))

    def as_dict(self) -> dict[str, float]:
        """All fields as a plain dict (for the ``generations`` table and checkpoints)."""
        return asdict(self)


def fitness_of(components: Components, weights: Weights) -> float:
    """Fitness of SPEC §5: ``weights.fitness(components)``."""
    return weights.fitness(components)


def adaptation_due(generation: int, settings) -> bool:
    """Whether weights adapt after ``generation`` (every ``adapt_every``, never at 0)."""
    return generation > 0 and generation % settings.adapt_every == 0


def adapt_weights(weights: Weights, best: Evaluation, settings, task: UavTask) -> Weights:
    """New weights after ``adapt_every`` generations, from the best evaluation (pure).

    Parameters
    ----------
    weights : Weights
        Current weights.
    best : Evaluation
        The best individual's evaluation under ``weights``; only ``components``,
        ``forbidden_s``, ``outside_roi_s``, ``final_horizontal_ft``, ``final_alt_error_ft``
        and ``dr_visited`` are read (any object with them will do).
    settings : planning.world.scenario.WeightSettings
        Supplies ``adapt_factor`` (>= 1).
    task : UavTask
        Supplies the assigned DRs, the tolerances and ``energy_budget_ft_lbf``.

    Returns
    -------
    Weights
        ``weights`` with the rules of the module docstring applied; the same object if no
        rule fires.
    """
    f = float(settings.adapt_factor)
    changes: dict[str, float] = {}
    if best.forbidden_s > 0.0 or best.outside_roi_s > 0.0:
        changes["forbidden"] = weights.forbidden * f
    if not task.tolerances.final_ok(best.final_horizontal_ft, best.final_alt_error_ft):
        changes["final_point"] = weights.final_point * f
    if best.components.energy_ft_lbf > task.energy_budget_ft_lbf:
        changes["energy"] = weights.energy * f
    if any(not bool(best.dr_visited[k]) for k in task.dr_order):
        changes["info"] = weights.info * f
    return replace(weights, **changes) if changes else weights
