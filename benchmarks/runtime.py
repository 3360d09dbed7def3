"""``uavplan bench runtime``: throughput and overhead of the island-model runtime (SPEC §8).

Runs the same planning job twice — ``uavplan run SCENARIO --budget BUDGET`` with one and with
two evaluator CPUs, each on its own local Ray — and reads the runtime figures the driver
records in ``run.json``. The headline figures are the seed-path stage's (its islands are
light, so it measures the runtime itself):

``evals_per_s_1cpu``, ``evals_per_s_2cpu``
    Evaluations per second of GA wall time (first epoch submitted to last report).
``speedup_2cpu``
    Their ratio (target >= 1.7 on a 2-core machine).
``overhead_fraction``
    With two CPUs: ``1 - evaluator busy seconds / (evaluators * GA wall seconds)``, the share
    of evaluator capacity spent on anything but evaluation — island work, Ray calls,
    migration, waiting at epoch barriers (target <= 0.10).
``utilization_1cpu``, ``utilization_2cpu``
    ``1 - overhead`` of each run.
``identical_results``
    Whether both runs wrote the same elites (determinism across CPU counts).

``stages`` gives, for the seed and the final stage and for each run, the same figures and
the ones that tell where the time went: ``eval_ms`` (evaluator wall time per evaluation),
``eval_cpu_ms`` (evaluator CPU time per evaluation), ``contention_s`` (evaluator busy time
in which its thread did not run: other processes — the final stage's islands, whose
operators read and rewrite every path, or anything else on the machine — had the core) and
``cpu_utilization`` (evaluator CPU seconds over evaluators x wall). ``eval_ms`` well above
``eval_cpu_ms`` means the evaluators did not get their cores to themselves.

Also each run's end-to-end wall time and the load average. Both runs use a snapshot of the
code, so edits made meanwhile do not leak in.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.machine import ROOT, load_average, snapshot

__all__ = ["main", "run"]

def _one(code: Path, scenario: str, budget: str, cpus: int, out: Path,
         seed: int | None) -> dict:
    cmd = [sys.executable, "-m", "orchestrator", "run", str(ROOT / scenario), "--budget",
           budget, "--cpus", str(cpus), "--out", str(out), "--quiet"]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    env = dict(os.environ, PYTHONPATH=str(code))
    load = load_average()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=code, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    info = json.loads((out / "run.json").read_text())
    return {"end_to_end_s": wall, "load_before": load, "load_after": load_average(),
            "timings": info["timings"], "stages": info["runtime"]}


_STAGE_FIGURES = ("wall_s", "evaluations", "evals_per_s", "utilization", "cpu_utilization",
                  "contention_s")


def _stage(run: dict, stage: str) -> dict:
    """The figures of one stage of one run (module docstring)."""
    st = run["stages"].get(stage)
    if not st:
        return {}
    out = {k: st.get(k) for k in _STAGE_FIGURES}
    n = max(st.get("evaluations") or 0, 1)
    out["eval_ms"] = 1000.0 * st["eval_busy_s"] / n
    out["eval_cpu_ms"] = 1000.0 * st["eval_cpu_s"] / n if "eval_cpu_s" in st else None
    return out


def run(scenario: str, budget: str = "quick", seed: int | None = None) -> dict:
    """Run the benchmark and return its JSON object (see module docstring)."""
    import pandas as pd

    import results

    with tempfile.TemporaryDirectory(prefix="bench-runtime-") as tmp:
        code = snapshot(Path(tmp) / "code")
        r1 = _one(code, scenario, budget, 1, Path(tmp) / "cpus1", seed)
        r2 = _one(code, scenario, budget, 2, Path(tmp) / "cpus2", seed)
        e1 = results.load(Path(tmp) / "cpus1", "elites")
        e2 = results.load(Path(tmp) / "cpus2", "elites")
        try:
            pd.testing.assert_frame_equal(e1, e2)
            identical = True
        except AssertionError:
            identical = False
    s1, s2 = _stage(r1, "seed"), _stage(r2, "seed")
    stages = {}
    for stage in ("seed", "final"):
        a, b = _stage(r1, stage), _stage(r2, stage)
        if a and b:
            stages[stage] = {"1cpu": a, "2cpu": b,
                             "speedup_2cpu": b["evals_per_s"] / a["evals_per_s"]}
    return {
        "scenario": scenario,
        "budget": budget,
        "evaluations": s2["evaluations"],
        "evals_per_s_1cpu": s1["evals_per_s"],
        "evals_per_s_2cpu": s2["evals_per_s"],
        "speedup_2cpu": s2["evals_per_s"] / s1["evals_per_s"],
        "overhead_fraction": 1.0 - s2["utilization"],
        "utilization_1cpu": s1["utilization"],
        "utilization_2cpu": s2["utilization"],
        "ga_wall_s_1cpu": s1["wall_s"],
        "ga_wall_s_2cpu": s2["wall_s"],
        "stages": stages,
        "end_to_end_s_1cpu": r1["end_to_end_s"],
        "end_to_end_s_2cpu": r2["end_to_end_s"],
        "load_before_1cpu": r1["load_before"],
        "load_before_2cpu": r2["load_before"],
        "load_after_2cpu": r2["load_after"],
        "eval_ms_1cpu": s1["eval_ms"],
        "eval_ms_2cpu": s2["eval_ms"],
        "identical_results": identical,
        "cpu_count": os.cpu_count(),
    }


def main(argv=None) -> int:
    """Command-line entry: print the benchmark's JSON object."""
    p = argparse.ArgumentParser(prog="uavplan bench runtime", description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="scenarios/paper-s1.yaml")
    p.add_argument("--budget", default="quick", choices=("quick", "standard", "paper"))
    p.add_argument("--seed", type=int)
    args = p.parse_args(argv)
    print(json.dumps(run(args.scenario, args.budget, args.seed), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
