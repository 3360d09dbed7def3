"""``uavplan bench runtime``: throughput and overhead of the island-model runtime (SPEC §8).

Runs the same planning job twice — ``uavplan run SCENARIO --budget BUDGET`` with one and with
two evaluator CPUs, each on its own local Ray — and reads the runtime figures the driver
records in ``run.json`` for the seed-path stage:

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

Also each run's end-to-end wall time, the mean evaluator time per evaluation and the load
average: on a shared machine other processes take CPU from the evaluators and lower every
figure (``eval_ms_2cpu`` well above ``eval_ms_1cpu`` means the two evaluators did not get two
free cores). Both runs use a snapshot of the code, so edits made meanwhile do not leak in.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["main", "run"]

_ROOT = Path(__file__).resolve().parents[2]


_PACKAGES = ("orchestrator", "workers", "planning", "scenarios", "results")


def _snapshot(dest: Path) -> Path:
    """Copy the packages to ``dest`` so both runs use the same code even if files change."""
    ignore = shutil.ignore_patterns("*.pyc")  # keep numba caches (copy2 keeps mtimes)
    for name in _PACKAGES:
        shutil.copytree(_ROOT / name, dest / name, ignore=ignore)
    return dest


def _load() -> float | None:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else None


def _one(code: Path, scenario: str, budget: str, cpus: int, out: Path,
         seed: int | None) -> dict:
    cmd = [sys.executable, "-m", "orchestrator", "run", str(_ROOT / scenario), "--budget",
           budget, "--cpus", str(cpus), "--out", str(out), "--quiet"]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    env = dict(os.environ, PYTHONPATH=str(code))
    load = _load()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=code, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    info = json.loads((out / "run.json").read_text())
    seed_stats = info["runtime"]["seed"]
    return {"end_to_end_s": wall, "load_before": load, "load_after": _load(),
            "timings": info["timings"], **seed_stats}


def run(scenario: str, budget: str = "quick", seed: int | None = None) -> dict:
    """Run the benchmark and return its JSON object (see module docstring)."""
    import pandas as pd

    import results

    with tempfile.TemporaryDirectory(prefix="bench-runtime-") as tmp:
        code = _snapshot(Path(tmp) / "code")
        r1 = _one(code, scenario, budget, 1, Path(tmp) / "cpus1", seed)
        r2 = _one(code, scenario, budget, 2, Path(tmp) / "cpus2", seed)
        e1 = results.load(Path(tmp) / "cpus1", "elites")
        e2 = results.load(Path(tmp) / "cpus2", "elites")
        try:
            pd.testing.assert_frame_equal(e1, e2)
            identical = True
        except AssertionError:
            identical = False
    return {
        "scenario": scenario,
        "budget": budget,
        "evaluations": r2["evaluations"],
        "evals_per_s_1cpu": r1["evals_per_s"],
        "evals_per_s_2cpu": r2["evals_per_s"],
        "speedup_2cpu": r2["evals_per_s"] / r1["evals_per_s"],
        "overhead_fraction": 1.0 - r2["utilization"],
        "utilization_1cpu": r1["utilization"],
        "utilization_2cpu": r2["utilization"],
        "ga_wall_s_1cpu": r1["wall_s"],
        "ga_wall_s_2cpu": r2["wall_s"],
        "end_to_end_s_1cpu": r1["end_to_end_s"],
        "end_to_end_s_2cpu": r2["end_to_end_s"],
        "load_before_1cpu": r1["load_before"],
        "load_before_2cpu": r2["load_before"],
        "load_after_2cpu": r2["load_after"],
        "eval_ms_1cpu": 1000.0 * r1["eval_busy_s"] / max(r1["evaluations"], 1),
        "eval_ms_2cpu": 1000.0 * r2["eval_busy_s"] / max(r2["evaluations"], 1),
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
