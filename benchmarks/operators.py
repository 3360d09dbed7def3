"""``uavplan bench operators``: one application of each proposed operator, re-simulated.

For every proposed operator of the final stage (§5.5, SPEC §7), situations it is meant for are
built from the shipped scenarios: each UAV's re-aimed seed plan (as the driver builds it,
:mod:`orchestrator.replay`) is perturbed — heading kinks, a rotated stretch, a lowered
altitude profile, changed airspeeds, each drawn from a seeded Generator — and flown; a flown
perturbation is a situation of an operator when that operator's trigger holds (the pseudo-code's
conditions, §5.5.7). The operator is applied once and the child re-simulated; the operator
*improved its target* when, after re-simulation:

``PFFR``   the seconds in FRs and outside the ROI went down;
``PTDR``, ``PTDR2``, ``SRDR``
           the DR aimed at was visited, or its closest approach came nearer;
``ATES``   the minimum AGL went up;
``CALT``   the objective term it was called for improved: with PFFR (an FR it flies through)
           the FR penalty went down, with PTDR (a DR) the information net of the energy under
           the base weights went up, with PTFP (a final altitude out of tolerance) the
           altitude error went down — situations of the three kinds in equal shares;
``PTFP``   the horizontal final error went down;
``RIDR``   the collected area of the DR it swept went up.

Two operators also get a second, stricter count (``also_improved``, ``also_means``): PFFR's
seconds inside FRs alone (down, or still none where only the ROI was left), and RIDR's
collected area over *all* the UAV's assigned DRs (a sweep rejoins the parent where the
kinematic model predicts; the re-simulated path after it is shifted by the model's error,
which can cost coverage of the DRs that follow).

Every operator is also judged by the rule that picks the plan (SPEC §5): the re-simulated
child is *better by the reference rule* (``reference_improved``, ``reference_fraction``) when
it ranks above its parent — feasible first (no crash, 0 s in FRs or outside the ROI, the end
within tolerance, no clearance violation), then higher fitness under the scenario's base
weights. Each child is made by its operator alone (one application, no other operator in
between), so a gain or loss is that operator's: the table says what each one does to the
plan, not only to its own target.

An application that leaves the genome unchanged (the operator found nothing it could do)
counts as not improving, by either measure. The JSON gives per operator the situations, the
applications that changed the genome, the improved fraction (target >= 0.70), the mean target
change and the reference-rule count;
``situations_per_operator`` is the minimum asked for (default 50).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from benchmarks.machine import load_average

__all__ = ["main", "run"]

_SCENARIOS = ("scenarios/paper-s1.yaml", "scenarios/paper-s2.yaml", "scenarios/paper-s3.yaml")
_TARGET = 0.70


@dataclass
class _Situation:
    uav: int
    genome: np.ndarray
    row: np.ndarray
    summary: object


def _perturb(g0: np.ndarray, layout, rng: np.random.Generator) -> np.ndarray:
    """A random perturbation of the seed genome (module docstring)."""
    from planning.paths.final.chromosome import kink, repair

    g = np.array(g0, dtype=np.float64)
    kind = int(rng.integers(4))
    n = layout.n_steps
    if kind == 0:  # heading kinks
        for _ in range(int(rng.integers(2, 8))):
            kink(g, layout, int(rng.integers(layout.n_blocks)), rng)
    elif kind == 1:  # a rotated stretch: the path wanders off
        a = int(rng.integers(0, n - 30))
        b = min(n, a + int(rng.integers(20, 200)))
        layout.heading(g)[a:b] += rng.uniform(0.2, 0.8) * rng.choice((-1.0, 1.0))
    elif kind == 2:  # low flight: altitude commands down to the floor
        layout.altitude(g)[:] = layout.min_alt_ft
        layout.heading(g)[:] += 0.0
    else:  # airspeed changes: the path drifts in time
        for _ in range(int(rng.integers(3, 10))):
            b = int(rng.integers(layout.n_blocks))
            layout.airspeed(g)[b:b + int(rng.integers(2, 30))] += rng.uniform(-20, 20)
    return repair(g, layout)


def _triggers(s: _Situation, problem) -> dict[str, object]:
    """Which operators a flown situation is a case for, with what they aim at."""
    from planning.objective.rows import ROW
    from planning.paths.final.operators.altitude import critical_stretch
    from planning.paths.final.operators.common import incursions
    from planning.paths.final.operators.pull import wandering
    from planning.paths.final.summary import KIND_DR, KIND_FR

    summ, row, order = s.summary, s.row, problem.task.dr_order
    tol = problem.task.tolerances
    out: dict[str, object] = {}
    if summ.crashed:
        return out
    inc = incursions(summ)
    if len(inc):
        out["PFFR"] = None
        if (inc[:, 0] == KIND_FR).any():
            out["CALT:fr"] = None
    missed = [j for j, k in enumerate(order) if not summ.dr_visited[k]]
    if missed:
        out["PTDR"] = missed[0]
        track = summ.track()
        nexts = []
        if not summ.dr_visited[order[0]]:
            nexts.append((0, 0))
        for j in range(1, len(order)):
            seg = summ.segments_of(KIND_DR, order[j - 1])
            if not summ.dr_visited[order[j]] and len(seg):
                nexts.append((j, int(seg[-1, 3]) + 1))
        centres = problem.arrays.dr_centers
        nexts = [j for j, t in nexts  # PTDR2's situation: the next DR is still ahead
                 if int(np.argmin(np.hypot(*(track - centres[order[j]]).T))) >= t]
        if nexts:
            out["PTDR2"] = nexts[0]
    found = wandering(summ, problem)
    if found is not None:
        out["SRDR"] = found[1]
    if critical_stretch(summ, problem) is not None:
        out["ATES"] = None
    over = [int(k) for k in order if len(summ.segments_of(KIND_DR, k))]
    if over:
        out["CALT:dr"] = over[0]
        thin = [j for j, k in enumerate(order) if len(summ.segments_of(KIND_DR, k))
                and summ.dr_collected[k] < 0.97]
        if thin:
            out["RIDR"] = thin[0]
    if row[ROW["final_horizontal_ft"]] > tol.final_horizontal_ft:
        out["PTFP"] = None
    if row[ROW["final_alt_error_ft"]] > tol.final_alt_ft:
        out["CALT:final"] = None
    return out


def _closest(summary, centre) -> float:
    return float(np.hypot(*(summary.track() - centre).T).min())


def _measure(name: str, aim, before: _Situation, row, summary, problem) -> tuple[bool, float]:
    """``(improved, change of the target)`` of one application (module docstring)."""
    from planning.objective.rows import ROW

    b_row, b_sum = before.row, before.summary
    w = problem.base_weights
    order = problem.task.dr_order
    if summary.crashed and not b_sum.crashed:
        return False, math.nan
    if name == "PFFR":
        key = ROW["forbidden_s"], ROW["outside_roi_s"]
        d = (row[key[0]] + row[key[1]]) - (b_row[key[0]] + b_row[key[1]])
        return d < -1e-9, d
    if name in ("PTDR", "PTDR2", "SRDR"):
        k = order[aim]
        centre = problem.arrays.dr_centers[k]
        d = _closest(summary, centre) - _closest(b_sum, centre)
        return bool(summary.dr_visited[k]) or d < -1e-6, d
    if name == "ATES":
        d = float(summary.agl.min() - b_sum.agl.min())
        return d > 1e-6, d
    if name == "CALT:fr":
        d = row[ROW["forbidden"]] - b_row[ROW["forbidden"]]
        return d < -1e-9, d
    if name == "CALT:dr":
        def net(r):
            return w.info * r[ROW["info"]] - w.energy * r[ROW["energy_ft_lbf"]]
        d = net(row) - net(b_row)
        return d > 1e-9, d
    if name == "CALT:final":
        d = row[ROW["final_alt_error_ft"]] - b_row[ROW["final_alt_error_ft"]]
        return d < -1e-9, d
    if name == "PTFP":
        d = row[ROW["final_horizontal_ft"]] - b_row[ROW["final_horizontal_ft"]]
        return d < -1e-9, d
    if name == "RIDR":
        d = _collected_change(summary, b_sum, problem, [order[aim]])
        return d > 0.5, d
    raise KeyError(name)


def _collected_change(summary, before, problem, drs) -> float:
    """Change of the number of collected cells over DRs ``drs``."""
    k = np.asarray(drs, dtype=np.int64)
    cells = problem.arrays.dr_cell_counts[k].astype(np.float64)
    return float(np.sum((summary.dr_collected[k] - before.dr_collected[k]) * cells))


_ALSO = {"PFFR": "seconds inside FRs went down (or stayed at none)",
         "RIDR": "collected area of all the UAV's assigned DRs went up"}


def _also(name: str, before: _Situation, row, summary, problem) -> bool | None:
    """The stricter second count of PFFR and RIDR (module docstring), else ``None``."""
    from planning.objective.rows import ROW

    if name == "PFFR":
        was, now = before.row[ROW["forbidden_s"]], row[ROW["forbidden_s"]]
        return bool(now < was - 1e-9 or now == was == 0.0)
    if name == "RIDR":
        return _collected_change(summary, before.summary, problem, problem.task.dr_order) > 0.5
    return None


def _reference_better(child_row, parent_row, problem) -> bool:
    """Whether the child ranks above its parent under the reference rule (SPEC §5)."""
    from planning.ga.engine import better
    from planning.objective.reference import reference_scores

    ok, ref = reference_scores(np.stack([parent_row, child_row]), problem.base_weights,
                               problem.task.tolerances, problem.task.min_agl_ft)
    return better(float(ref[1]), bool(ok[1]), float(ref[0]), bool(ok[0]), True)


def _apply(name: str, aim, s: _Situation, problem, rng):
    from planning.paths.final.operators import ates, calt, pffr, ptdr, ptdr2, ptfp, ridr, srdr

    g, summ = s.genome, s.summary
    if name == "PFFR":
        return pffr(g, summ, problem, rng)
    if name == "PTDR":
        return ptdr(g, summ, problem, rng, target=aim)
    if name == "PTDR2":
        return ptdr2(g, summ, problem, rng, target=aim)
    if name == "SRDR":
        return srdr(g, summ, problem, rng)
    if name == "ATES":
        return ates(g, summ, problem, rng)
    if name == "PTFP":
        return ptfp(g, summ, problem, rng)
    if name == "RIDR":
        return ridr(g, summ, problem, rng, target=aim)
    focus = name.split(":")[1]
    return calt(g, summ, problem, rng, focus=focus, dr=aim if focus == "dr" else None)


_CASES = ("PFFR", "PTDR", "PTDR2", "SRDR", "ATES", "CALT:fr", "CALT:dr", "CALT:final", "PTFP",
          "RIDR")


def run(scenarios=_SCENARIOS, per_operator: int = 50, seed: int = 0,
        max_flights: int = 4000) -> dict:
    """Run the benchmark; its JSON object (see the module docstring)."""
    from orchestrator.replay import replay

    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    worlds = [replay(s, budget="quick") for s in scenarios]
    cases: dict[str, list] = {c: [] for c in _CASES}
    calt_quota = math.ceil(per_operator / 3)
    flights = 0

    def full(c):
        quota = calt_quota if c.startswith("CALT") else per_operator
        return len(cases[c]) >= quota

    while not all(full(c) for c in _CASES) and flights < max_flights:
        rp = worlds[int(rng.integers(len(worlds)))]
        u = int(rng.integers(len(rp.final)))
        setup, problem = rp.final[u], rp.problems[u]
        g0 = setup.population(np.random.default_rng(0))[0]
        g = _perturb(g0, problem.layout, rng)
        ev = setup.task.evaluate(rp.resources, g[None])
        flights += 1
        s = _Situation(u, g, ev.components[0], ev.summaries[0])
        for name, aim in _triggers(s, problem).items():
            if not full(name):
                cases[name].append((rp, setup, problem, s, aim))
    out_cases = {}
    for name, items in cases.items():
        improved, also, changed, deltas, op_ms, ref_better = 0, 0, 0, [], [], 0
        for k, (rp, setup, problem, s, aim) in enumerate(items):
            r = np.random.default_rng([seed, k, len(name)])
            t = time.perf_counter()
            child = _apply(name, aim, s, problem, r)
            op_ms.append(1e3 * (time.perf_counter() - t))
            if np.array_equal(child, s.genome):
                continue
            changed += 1
            ev = setup.task.evaluate(rp.resources, child[None])
            ok, d = _measure(name, aim, s, ev.components[0], ev.summaries[0], problem)
            improved += int(ok)
            also += int(bool(_also(name, s, ev.components[0], ev.summaries[0], problem)))
            ref_better += int(_reference_better(ev.components[0], s.row, problem))
            deltas.append(d)
        n = len(items)
        out_cases[name] = {
            "situations": n, "changed": changed, "improved": improved,
            "improved_fraction": improved / n if n else None,
            "meets_target": bool(n and improved / n >= _TARGET),
            "mean_change": float(np.nanmean(deltas)) if deltas else None,
            "reference_improved": ref_better,
            "reference_fraction": ref_better / n if n else None,
            "operator_ms_median": float(np.median(op_ms)) if op_ms else None,
        }
        if name in _ALSO:
            out_cases[name].update(also_improved=also, also_means=_ALSO[name],
                                   also_fraction=also / n if n else None)
    calt = [out_cases[c] for c in _CASES if c.startswith("CALT")]
    n_calt = sum(c["situations"] for c in calt)
    out_cases["CALT"] = {"situations": n_calt, "improved": sum(c["improved"] for c in calt),
                         "changed": sum(c["changed"] for c in calt),
                         "reference_improved": sum(c["reference_improved"] for c in calt)}
    out_cases["CALT"]["reference_fraction"] = (out_cases["CALT"]["reference_improved"] / n_calt
                                               if n_calt else None)
    out_cases["CALT"]["improved_fraction"] = (out_cases["CALT"]["improved"] / n_calt
                                              if n_calt else None)
    out_cases["CALT"]["meets_target"] = bool(
        n_calt and out_cases["CALT"]["improved_fraction"] >= _TARGET)
    return {
        "benchmark": "operators",
        "scenarios": list(scenarios),
        "situations_per_operator": per_operator,
        "seed": seed,
        "flights": flights,
        "target_improved_fraction": _TARGET,
        "operators": out_cases,
        "all_meet_target": all(out_cases[c]["meets_target"] for c in
                               ("PFFR", "PTDR", "PTDR2", "SRDR", "ATES", "CALT", "PTFP",
                                "RIDR")),
        "wall_s": time.perf_counter() - t0,
        "cpu_count": os.cpu_count(),
        "load_avg_1min": load_average(),
    }


def main(argv=None) -> int:
    """Print :func:`run`'s JSON object."""
    ap = argparse.ArgumentParser(prog="uavplan bench operators",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", nargs="+", default=list(_SCENARIOS))
    ap.add_argument("--per-operator", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-flights", type=int, default=4000,
                    help="stop looking for situations after this many perturbed flights")
    args = ap.parse_args(argv)
    json.dump(run(args.scenarios, args.per_operator, args.seed, args.max_flights), sys.stdout,
              indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
