"""The table of the final stage's proposed operators, by name (SPEC §7).

Every proposed operator is a plain function with one signature::

    operator(genome, summary, problem, rng) -> genome

``genome`` is the parent's final genome, ``summary`` its flown path
(:class:`~planning.paths.final.summary.FlightSummary`), ``problem`` the UAV's
:class:`~planning.paths.final.problem.FinalProblem` (scenario arrays, task, detour graph,
kinematic model), ``rng`` the island's Generator; it returns a new ``float32`` genome —
the parent's own values when it does not apply. :func:`register` adds one to
:data:`PROPOSED` under its name; :data:`PROPOSED_ORDER` is the order of the paper's
pseudo-code (§5.5.7, lines 28-43), in which the "proposed" operation applies them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["CLASSICAL", "INFORMATION", "KNOWN", "PROPOSED", "PROPOSED_ORDER", "FinalOperator",
           "register"]

FinalOperator = Callable[..., np.ndarray]

#: Proposed operators in the paper's order: push from FR (+ climb over it), ascend to
#: escape, steer to the next DR, pull to DR (+ altitude), pull to DR 2, roam in DR, pull to
#: the final point (+ final altitude).
PROPOSED_ORDER: tuple[str, ...] = ("PFFR", "CALT", "ATES", "SRDR", "PTDR", "PTDR2", "RIDR",
                                   "PTFP")
#: Information operators (beyond the paper, SPEC §11): each re-plans the rest of a path from a
#: moment that images nothing new (:mod:`planning.paths.final.operators.replan`).
INFORMATION: tuple[str, ...] = ("cut_loops", "sweep_new_area", "fly_fast", "descend_imaged")
#: The classical operators of the final stage, always in the operation list (§5.5.7 l. 10).
CLASSICAL: tuple[str, ...] = ("crossover", "mutation")
#: Every name ``planner.final.operators`` may hold.
KNOWN: tuple[str, ...] = PROPOSED_ORDER + INFORMATION + CLASSICAL

#: name -> proposed operator.
PROPOSED: dict[str, FinalOperator] = {}


def register(name: str) -> Callable[[FinalOperator], FinalOperator]:
    """Register the decorated function in :data:`PROPOSED` under ``name``.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`PROPOSED_ORDER` or is taken by another function.
    """
    if name not in PROPOSED_ORDER + INFORMATION:
        raise ValueError(f"{name!r} is not a proposed operator of the final stage")

    def decorate(func: FinalOperator) -> FinalOperator:
        old = PROPOSED.get(name)
        if old is not None and old.__qualname__ != func.__qualname__:
            raise ValueError(f"operator name {name!r} already registered by {old!r}")
        PROPOSED[name] = func
        return func

    return decorate
