"""The final stage's main loop (§5.5.7, SPEC §7): proposed operators, re-simulated between uses.

One generation's breeding in the paper's pseudo-code (lines 24-49), as a
:data:`planning.ga.engine.Breeder` that the final stage's strategy
(:class:`planning.ga.island.IslandGA`) hands the one loop of :mod:`planning.ga.engine`; the
loop keeps the survivors, ranks and counts SameResult. Until the new generation is full, a path
is drawn from the present population at random (line 25) and an operation at random among
{proposed operators, crossover, mutation} (line 26; without proposed operators in use, the two
classical ones). "Proposed" applies the proposed operators in the pseudo-code's order (lines
28-43, :func:`propose`): PFFR and CALT if the path flies through an FR (or leaves the ROI),
ATES if its AGL is at the critical level, SRDR if it wanders from the next DR, PTDR and CALT
for a DR it misses (and PTDR2 on leaving the DR before it), RIDR if it enters a DR, PTFP and
CALT if it ends out of tolerance. The result is re-simulated, and while it still has a defect
those operators apply again, at most ``operator_repeats`` times in a row (line 28: "the
proposed operators may cause unintentional effects"); the child is the best of its versions.
Every re-simulation of a round is one batch for the evaluator pool.

Two operators of one round never rewrite overlapping stretches of headings (each reads the
parent's flown path, which the first one already changed there): the later one is skipped
until the next round. The re-routing operators rejoin the parent in place and in time, so
their stretches are local; PTDR2 does not (its turned headings shift all that follows), so
within a round it is applied only where nothing else is changed after it, and nothing is
changed after it. Operator use is counted per name: an *application* is a child an
operator changed, *improved* a child that beat what the operator started from (its parent,
or its previous version) after re-simulation, under the island's ranking (its weights, and
feasible first when the model ranks so, :func:`planning.ga.engine.better` and
:func:`~planning.ga.engine.feasible_rows`), tallied as the classical breeder tallies
(:func:`~planning.ga.engine.tally`); "the best of its versions" is by the same ranking.
"""

from __future__ import annotations

import math

import numpy as np

from planning.ga.engine import (
    GENOME_DTYPE,
    Brood,
    Evaluations,
    IslandState,
    better,
    feasible_rows,
    tally,
)
from planning.ga.registry import KIND_INFORMATION, OPERATORS
from planning.objective.rows import ROW
from planning.paths.final.operators.altitude import ates, calt, critical_stretch
from planning.paths.final.operators.classical import crossover, mutation
from planning.paths.final.operators.common import incursions
from planning.paths.final.operators.finish import ptfp
from planning.paths.final.operators.pull import ptdr, ptdr2, srdr, wandering
from planning.paths.final.operators.push import pffr
from planning.paths.final.operators.sweep import ridr
from planning.paths.final.problem import FinalProblem
from planning.paths.final.summary import KIND_DR, FlightSummary

__all__ = ["defects", "final_breeder", "inform", "propose"]

_GAP_S = 5  # heading stretches of one round keep this far apart


def defects(summary: FlightSummary, row: np.ndarray, problem: FinalProblem) -> bool:
    """Whether a flown path still has something the proposed operators fix.

    A crash, time in an FR or outside the ROI, AGL at the critical level, an assigned DR not
    visited, or an end out of tolerance.
    """
    if summary.crashed or len(incursions(summary)):
        return True
    if critical_stretch(summary, problem) is not None:
        return True
    if any(not summary.dr_visited[k] for k in problem.task.dr_order):
        return True
    return not problem.task.tolerances.final_ok(row[ROW["final_horizontal_ft"]],
                                                row[ROW["final_alt_error_ft"]])


def propose(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
            rng: np.random.Generator,
            failed: list[str] | None = None) -> tuple[np.ndarray, list[str]]:
    """One application of the proposed operators (lines 28-43); ``(child, operators used)``.

    An operator that raises on a geometry it cannot handle is skipped (the path keeps what
    the others did) and its name appended to ``failed``: a long run does not end on one odd
    situation, and the ``operators`` table counts it (operator ``"<name>:error"``).
    """
    failed = [] if failed is None else failed
    layout = problem.layout
    use = set(problem.proposed)
    child = np.array(genome, dtype=GENOME_DTYPE)
    applied: list[str] = []
    stretches: list[tuple[int, int]] = []
    shifted = [math.inf]  # first second from which a change shifted the rest (none yet)

    def apply(name, op, local=True, **kw) -> bool:
        nonlocal child
        if name not in use:
            return False
        try:
            new = op(child, summary, problem, rng, **kw)
        except (ArithmeticError, IndexError, ValueError):  # a geometry it cannot handle
            failed.append(name)
            return False
        if np.array_equal(new, child):
            return False
        moved = np.flatnonzero(layout.heading(new) != layout.heading(child))
        if len(moved):
            a, b = int(moved[0]), int(moved[-1])
            if any(a <= d + _GAP_S and c <= b + _GAP_S for c, d in stretches):
                return False
            if b + _GAP_S >= shifted[0]:  # planned on a part of the parent that moved
                return False
            if not local:  # it shifts all that follows: nothing may be planned after it
                if any(d + _GAP_S >= a for _, d in stretches):
                    return False
                shifted[0] = a
            stretches.append((a, b))
        child = new
        applied.append(name)
        return True

    if len(incursions(summary)) and not apply("PFFR", pffr):
        apply("CALT", calt, focus="fr")  # an FR that cannot be avoided: climb over it
    if critical_stretch(summary, problem) is not None:
        apply("ATES", ates)
    if wandering(summary, problem) is not None:
        apply("SRDR", srdr)
    order = problem.task.dr_order
    missed = [j for j, k in enumerate(order) if not summary.dr_visited[k]]
    if missed:
        j = missed[int(rng.integers(len(missed)))]
        apply("PTDR", ptdr, target=j)
        apply("CALT", calt, focus="dr", dr=order[j])
        if rng.random() < 0.5:
            apply("PTDR2", ptdr2, local=False)  # it does not rejoin the parent: all after moves
    else:
        apply("CALT", calt, focus="dr")
    if any(len(summary.segments_of(KIND_DR, k)) for k in order):
        apply("RIDR", ridr)
    row_end = np.array([summary.east[-1], summary.north[-1]], dtype=np.float64)
    final = np.asarray(layout.final[:2])
    tol = problem.task.tolerances
    if len(summary) < layout.n_steps + 1 or float(np.hypot(*(row_end - final))) > (
            tol.final_horizontal_ft):
        apply("PTFP", ptfp)
    if abs(float(summary.alt[-1]) - layout.final[2]) > tol.final_alt_ft:
        apply("CALT", calt, focus="final")
    return child, applied


def inform(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
           rng: np.random.Generator,
           failed: list[str] | None = None) -> tuple[np.ndarray, list[str]]:
    """One information operator (beyond the paper): ``(child, [its name])``.

    The information operators in use are tried in a random order; the first that changes
    the path makes the child. An operator that raises on a geometry it cannot handle is
    skipped and counted in ``failed``, as in :func:`propose`.
    """
    failed = [] if failed is None else failed
    for k in rng.permutation(len(problem.information)):
        name = problem.information[int(k)]
        try:
            child = OPERATORS.get(name, KIND_INFORMATION).func(genome, summary, problem, rng)
        except (ArithmeticError, IndexError, ValueError):
            failed.append(name)
            continue
        if not np.array_equal(child, genome):
            return np.asarray(child, dtype=GENOME_DTYPE), [name]
    return np.array(genome, dtype=GENOME_DTYPE), []


def final_breeder(state: IslandState, params, problem: FinalProblem, model, n_children: int,
                  evaluate) -> Brood:
    """Breed and evaluate one generation of the final stage (module docstring)."""
    rng = state.rng()
    pop = len(state.genomes)
    layout = problem.layout
    operations = ("proposed", "crossover", "mutation") if problem.proposed else (
        "crossover", "mutation")
    if problem.information:
        operations += ("information",)
    kids: list[np.ndarray] = []
    failed: list[str] = []
    lineage: list[tuple[tuple[str, ...], int]] = []  # operators and the parent they beat
    proposed: list[int] = []  # kids made by the proposed operators
    feasible = feasible_rows(model, state.components)

    def ranks_above(f, ok, g, g_ok) -> bool:
        return better(f, ok, g, g_ok, model.feasible_first)

    while len(kids) < n_children:
        op = operations[int(rng.integers(len(operations)))]
        i = int(rng.integers(pop))
        if op == "crossover":
            j = int(rng.integers(pop))
            first = j if ranks_above(state.fitness[j], feasible[j], state.fitness[i],
                                     feasible[i]) else i
            for c in crossover(state.genomes[i], state.genomes[j], layout, rng):
                kids.append(c)
                lineage.append((("crossover",), first))
        elif op == "mutation":
            kids.append(mutation(state.genomes[i], layout, rng))
            lineage.append((("mutation",), i))
        elif op == "information":
            child, used = inform(state.genomes[i], state.summaries[i], problem, rng, failed)
            proposed.append(len(kids))
            kids.append(child)
            lineage.append((tuple(used), i))
        else:
            child, used = propose(state.genomes[i], state.summaries[i], problem, rng, failed)
            proposed.append(len(kids))
            kids.append(child)
            lineage.append((tuple(used), i))
    kids, lineage = kids[:n_children], lineage[:n_children]
    proposed = [p for p in proposed if p < n_children]
    genomes = np.stack(kids).astype(GENOME_DTYPE)
    ev = evaluate(genomes)
    rows = np.array(ev.components, dtype=np.float64)
    summaries = list(ev.summaries)
    fitness = np.asarray(model.score(rows, state.weights), dtype=np.float64)
    ok = feasible_rows(model, rows)
    stats: dict[str, list[int]] = {}
    for k, (names, parent) in enumerate(lineage):
        tally(stats, names, ranks_above(fitness[k], ok[k], state.fitness[parent],
                                         feasible[parent]))
    busy, cpu = ev.busy_s, ev.cpu_s
    latest = {k: (genomes[k], summaries[k], rows[k], fitness[k], ok[k]) for k in proposed}
    for _ in range(problem.operator_repeats - 1):
        again = [k for k in proposed if defects(latest[k][1], latest[k][2], problem)]
        batch, used = [], []
        for k in again:
            child, names = propose(latest[k][0], latest[k][1], problem, rng, failed)
            if names:
                batch.append((k, child))
                used.append(names)
        if not batch:
            break
        ev2 = evaluate(np.stack([c for _, c in batch]))
        state.evaluations += len(batch)
        busy += ev2.busy_s
        cpu += ev2.cpu_s
        rows2 = np.asarray(ev2.components, dtype=np.float64)
        f2 = np.asarray(model.score(rows2, state.weights), dtype=np.float64)
        ok2 = feasible_rows(model, rows2)
        for (k, child), names, row, summ, f, f_ok in zip(batch, used, rows2, ev2.summaries, f2,
                                                         ok2, strict=True):
            tally(stats, names, ranks_above(f, f_ok, latest[k][3], latest[k][4]))
            latest[k] = (child, summ, row, f, f_ok)
            if ranks_above(f, f_ok, fitness[k], ok[k]):  # the child is the best of its versions
                genomes[k], summaries[k], rows[k], fitness[k], ok[k] = child, summ, row, f, f_ok
    for name in failed:
        stats.setdefault(f"{name}:error", [0, 0])[0] += 1
    state.keep(rng)
    return Brood(genomes, Evaluations(rows, summaries, busy, cpu), stats)
