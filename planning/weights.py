"""Objective weights and their adaptation (§3, after eq. 6; SPEC §5 "Adaptive weights").

:class:`Weights` holds resolved numbers only (the paper's "auto" final-point weight is
resolved to the mean DR area, §3.3). :func:`adapt_weights` is pure: the GA calls it every
``adapt_every`` generations (:func:`adaptation_due`) with its best evaluation and keeps the
returned weights (they are part of each island's checkpointed state).

Adaptation rules (each multiplies one weight by ``adapt_factor``):

- ``forbidden`` (w2) if the best path still spends any time inside an FR;
- ``final_point`` (w3) if it ends farther than ``task.final_tolerance_ft`` from the final
  point (3-D distance);
- ``energy`` (w4) if its dissipated energy exceeds ``task.energy_budget_ft_lbf``;
- ``info`` (w1) if it does not enter every DR assigned to the UAV.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from planning.objective import Evaluation, UavTask
    from planning.scenario_arrays import ScenarioArrays

__all__ = ["WEIGHT_NAMES", "Weights", "adapt_weights", "adaptation_due"]

WEIGHT_NAMES = ("info", "force", "forbidden", "final_point", "energy")


@dataclass(frozen=True)
class Weights:
    """Resolved objective weights.

    ``fitness = info*CI + force*forces - forbidden*FR - final_point*final_unit*dist
    - energy*E - clearance`` (SPEC §5; :func:`planning.objective.fitness_of`).

    Parameters
    ----------
    info, force, forbidden, final_point, energy : float
        The weights w1 (CI), force, w2 (FR penalty), w3 (final point, in the paper's unit:
        the mean DR area, ft²), w4 (energy). Non-negative.
    final_unit : float
        Fixed scenario constant (1/ft²·CI-ft, see
        :class:`~planning.scenario_arrays.ScenarioArrays`) that turns ``final_point`` times a
        distance in ft into fitness units; not adapted.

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

    def __post_init__(self):
        for name in WEIGHT_NAMES:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"weights.{name}: must be finite and >= 0, got {v}")
            object.__setattr__(self, name, float(v))
        if not (math.isfinite(self.final_unit) and self.final_unit > 0):
            raise ValueError(f"weights.final_unit: must be > 0, got {self.final_unit}")
        object.__setattr__(self, "final_unit", float(self.final_unit))

    @classmethod
    def from_settings(cls, settings, arrays: ScenarioArrays) -> Weights:
        """Initial weights from the scenario's ``planner.weights``.

        Parameters
        ----------
        settings : planning.scenario.WeightSettings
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
                   final_point=final, energy=settings.energy, final_unit=arrays.final_unit)

    @property
    def final_per_ft(self) -> float:
        """Fitness lost per foot of final-point error, ``final_point * final_unit``."""
        return self.final_point * self.final_unit

    def as_dict(self) -> dict[str, float]:
        """All fields as a plain dict (for the ``generations`` table and checkpoints)."""
        return asdict(self)


def adaptation_due(generation: int, settings) -> bool:
    """Whether weights adapt after ``generation`` (every ``adapt_every``, never at 0)."""
    return generation > 0 and generation % settings.adapt_every == 0


def adapt_weights(weights: Weights, best: Evaluation, settings, task: UavTask) -> Weights:
    """New weights after ``adapt_every`` generations, from the best evaluation (pure).

    Parameters
    ----------
    weights : Weights
        Current weights.
    best : planning.objective.Evaluation
        The best individual's evaluation under ``weights``; only ``components``,
        ``forbidden_s`` and ``dr_entered`` are read (any object with them will do).
    settings : planning.scenario.WeightSettings
        Supplies ``adapt_factor`` (>= 1).
    task : planning.objective.UavTask
        Supplies the assigned DRs, ``final_tolerance_ft`` and ``energy_budget_ft_lbf``.

    Returns
    -------
    Weights
        ``weights`` with the rules of the module docstring applied; the same object if no
        rule fires.
    """
    f = float(settings.adapt_factor)
    changes: dict[str, float] = {}
    if best.forbidden_s > 0.0:
        changes["forbidden"] = weights.forbidden * f
    if best.components.final_dist_ft > task.final_tolerance_ft:
        changes["final_point"] = weights.final_point * f
    if best.components.energy_ft_lbf > task.energy_budget_ft_lbf:
        changes["energy"] = weights.energy * f
    if any(not bool(best.dr_entered[k]) for k in task.dr_order):
        changes["info"] = weights.info * f
    return replace(weights, **changes) if changes else weights
