"""``uavplan bench children``: what one child of the final stage costs, per scenario.

A child of the final GA (§5.5, SPEC §11) is made by the proposed operators (``propose``) or by
one information operator (``inform``) and then flown and scored (one evaluation). This
benchmark times the three on the paths the final stage starts from — each UAV's initial
final-stage population, as :mod:`orchestrator.replay` rebuilds it — for a scenario with
small DRs (paper-s1) and one with a large field (``scenarios/field.yaml``: one 42 Mft² DR
split among four UAVs), so the headline says whether DR area slows the search:
``field_over_s1`` is the field's CPU per child over paper-s1's, measured in the same process.

Times are thread CPU (less sensitive to other processes on a shared machine than wall time)
after a warm-up that compiles or loads every kernel; ``load_average_1min`` says how shared
the machine was.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import load_average

__all__ = ["main", "run"]

_ROOT = Path(__file__).resolve().parents[1] / "scenarios"
_SCENARIOS = ("paper-s1", "field")


def _cpu_ms(fn, *args) -> tuple[float, object]:
    t = time.thread_time()
    out = fn(*args)
    return 1e3 * (time.thread_time() - t), out


def _scenario(name: str, parents: int, seed: int) -> dict:
    from orchestrator.replay import replay
    from planning.paths.final.breeder import inform, propose

    rp = replay(_ROOT / f"{name}.yaml", budget="quick")
    rng = np.random.default_rng(seed)
    eval_ms, propose_ms, inform_ms = [], [], []
    for setup, problem in zip(rp.final, rp.problems, strict=True):
        population = setup.population(np.random.default_rng(seed))[:parents]
        setup.task.evaluate(rp.resources, population[:1])  # this UAV's arrays, once
        for genome in population:
            ms, ev = _cpu_ms(setup.task.evaluate, rp.resources, genome[None])
            eval_ms.append(ms)
            summary = ev.summaries[0]
            propose_ms.append(_cpu_ms(propose, genome, summary, problem, rng)[0])
            inform_ms.append(_cpu_ms(inform, genome, summary, problem, rng)[0])
    ev_, pr, inf = (statistics.median(x) for x in (eval_ms, propose_ms, inform_ms))
    return {"scenario": name, "uavs": len(rp.final), "children": len(eval_ms),
            "dr_area_ft2": float(rp.arrays.dr_areas_ft2.sum()),
            "eval_cpu_ms": round(ev_, 2), "propose_cpu_ms": round(pr, 2),
            "inform_cpu_ms": round(inf, 2),
            # the final breeder makes children by each of its operations in turn; a child
            # by operators costs one of the two operator calls plus its evaluation
            "child_cpu_ms": round(ev_ + 0.5 * (pr + inf), 2)}


def run(parents: int = 6, seed: int = 0) -> dict:
    """The benchmark's JSON object (module docstring)."""
    from planning.warmup import warm_kernels

    t = time.perf_counter()
    warm = warm_kernels()
    compile_s = time.perf_counter() - t
    rows = [_scenario(name, parents, seed) for name in _SCENARIOS]
    by = {r["scenario"]: r for r in rows}
    return {"benchmark": "children", "scenarios": rows,
            "field_over_s1": round(by["field"]["child_cpu_ms"]
                                   / by["paper-s1"]["child_cpu_ms"], 3),
            "target_field_over_s1": 1.5, "warm_up_s": round(compile_s, 1),
            "warm_up_groups_s": {k: round(v, 2) for k, v in warm.items()},
            "load_average_1min": load_average()}


def main(argv=None) -> int:
    """``uavplan bench children [--parents N] [--seed S]``: print the JSON."""
    p = argparse.ArgumentParser(prog="uavplan bench children", description=__doc__.split(
        "\n")[0])
    p.add_argument("--parents", type=int, default=6,
                   help="parents per UAV from its initial final-stage population (default 6)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    json.dump(run(args.parents, args.seed), sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
