"""The final stage's classical operators: one-point crossover and mutation (§5.5.7).

Crossover cuts both parents at the same 5 s block boundary (the heading commands at the
matching second) and exchanges the tails, so each child flies one parent's commands up to
the cut and the other's after it. Mutation touches each 5 s block with the stage's mutation
rate: its headings turn by ±U(pi/10, pi/5), or its airspeed changes by U(-20, 20) ft/s, or its
altitude by U(-200, 200) ft — the seed stage's ranges (§5.4.3), one of the three at random.
"""

from __future__ import annotations

import numpy as np

from planning.flight.commands import (
    AIRSPEED_MUTATION_FPS,
    ALTITUDE_MUTATION_FT,
    COMMAND_PERIOD_S,
)
from planning.paths.final.chromosome import FinalLayout, kink, repair

__all__ = ["crossover", "final_crossover", "final_mutation", "mutation"]


def crossover(a: np.ndarray, b: np.ndarray, layout: FinalLayout,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two children of one-point crossover at a random 5 s block boundary."""
    m = layout.n_blocks
    if m < 2:
        return repair(a, layout), repair(b, layout)
    cut = int(rng.integers(1, m))
    ga = np.array(a, dtype=np.float64)
    gb = np.array(b, dtype=np.float64)
    for view, at in ((layout.heading, cut * COMMAND_PERIOD_S), (layout.airspeed, cut),
                     (layout.altitude, cut)):
        va, vb = view(ga), view(gb)
        tail = va[at:].copy()
        va[at:] = vb[at:]
        vb[at:] = tail
    return repair(ga, layout), repair(gb, layout)


def mutation(genome: np.ndarray, layout: FinalLayout, rng: np.random.Generator) -> np.ndarray:
    """Mutate each 5 s block with probability ``layout.mutation_rate`` (module docstring)."""
    g = np.array(genome, dtype=np.float64)
    m = layout.n_blocks
    hit = np.flatnonzero(rng.random(m) < layout.mutation_rate)
    kind = rng.integers(0, 3, size=len(hit))
    u = rng.random(len(hit))
    for b, what, x in zip(hit, kind, u, strict=True):
        if what == 0:
            kink(g, layout, int(b), rng)
        elif what == 1:
            layout.airspeed(g)[b] += (2.0 * x - 1.0) * AIRSPEED_MUTATION_FPS
        else:
            layout.altitude(g)[b] += (2.0 * x - 1.0) * ALTITUDE_MUTATION_FT
    return repair(g, layout)


def final_crossover(parents, problem, rng):
    """:func:`crossover` as a GA-engine operator (``problem`` a FinalProblem)."""
    return list(crossover(parents[0].genome, parents[1].genome, problem.layout, rng))


def final_mutation(parents, problem, rng):
    """:func:`mutation` as a GA-engine operator (``problem`` a FinalProblem)."""
    return [mutation(parents[0].genome, problem.layout, rng)]
