"""``uavplan bench load``: four ``ray job submit`` jobs at once on one 2-CPU loopback cluster.

Two small runs (:func:`scenarios.small_tiny`, seeds 1 and 2) are first submitted alone, one
after the other. Then each is submitted twice more, the four submissions at once, each with
its own ``--out``, and after them each alone once more. A run's solo time is the mean of its
two runs alone (the machine's load drifts), a wall time Ray's own start and end of the job.

Every job asks for one evaluator per CPU of the cluster, so four jobs ask for four times the
CPUs there are: a job goes on as soon as one of its evaluators starts and takes in the others
when CPUs come free (:meth:`orchestrator.recovery.EvaluatorSet.start`), so none waits on
another half-started. Figures: each concurrent job's wall time over its seed's solo time
(target: at most :data:`RATIO`), and whether its tables equal its seed's solo run's
(:func:`benchmarks.wind.compare_runs`). ``tests/orchestrator/test_load.py`` checks the
same jobs for correctness only.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from benchmarks.cluster import Cluster, working_dir
from benchmarks.machine import load_average

__all__ = ["RATIO", "SCENARIO", "SEEDS", "entrypoint", "job_wall_s", "main", "run"]

#: Two different runs, each submitted twice at once: four jobs.
SEEDS = (1, 2)
#: Target: most a job may take, in units of its run's solo time.
RATIO = 4.5
#: The jobs' scenario: :func:`scenarios.small_tiny`'s arguments.
SCENARIO = {"load.yaml": {"seed_generations": 4, "final_generations": 6}}


def entrypoint(seed: int, out: Path) -> list[str]:
    """The job's command: ``uavplan run`` of the load scenario with ``seed`` into ``out``."""
    return [sys.executable, "-m", "orchestrator", "run", "scenarios/load.yaml", "--seed",
            str(seed), "--out", str(out), "--quiet"]


def job_wall_s(info: dict) -> float:
    """A job's wall time from Ray's job details (start and end in ms)."""
    return (info["end_time"] - info["start_time"]) / 1000.0


def run(work: Path) -> dict:
    """Solo, four at once, solo again; the figures (module docstring)."""
    import results
    from benchmarks.wind import compare_runs

    wd = working_dir(work, SCENARIO)
    out = {"benchmark": "load", "cpus": 2, "target_ratio": RATIO, "solo_s": {}, "jobs": [],
           "load_average_1min": [load_average()]}
    with Cluster(work, cpus=2) as cluster:
        def alone(seed: int, dest: Path) -> float:
            job = cluster.submit(wd, entrypoint(seed, dest))
            info = cluster.wait([job], timeout_s=900)[job]
            if info["status"] != "SUCCEEDED":
                raise RuntimeError(f"solo job of seed {seed}: {info['status']}\n"
                                   + cluster.logs(job)[-4000:])
            return job_wall_s(info)

        solo = {seed: work / f"solo-{seed}" for seed in SEEDS}
        before = {seed: alone(seed, solo[seed]) for seed in SEEDS}
        runs = [(seed, work / f"load-{k}") for k, seed in enumerate(SEEDS * 2)]
        with ThreadPoolExecutor(len(runs)) as pool:  # the four submissions at once
            jobs = list(pool.map(lambda r: cluster.submit(wd, entrypoint(*r)), runs))
        done = cluster.wait(jobs, timeout_s=1800)
        out["load_average_1min"].append(load_average())
        after = {seed: alone(seed, work / f"solo-after-{seed}") for seed in SEEDS}
    for seed in SEEDS:
        out["solo_s"][seed] = {"before": before[seed], "after": after[seed],
                               "mean": (before[seed] + after[seed]) / 2}
    for (seed, dest), job in zip(runs, jobs, strict=True):
        ok = done[job]["status"] == "SUCCEEDED"
        wall = job_wall_s(done[job])
        out["jobs"].append({
            "seed": seed, "status": done[job]["status"], "wall_s": wall,
            "ratio": wall / out["solo_s"][seed]["mean"],
            "tables_equal": ok and compare_runs(solo[seed], dest)["bit_for_bit"],
            "evaluators_at_start":
                results.read_run_json(dest)["runtime"]["evaluators_at_start"] if ok else None})
    out["worst_ratio"] = max(j["ratio"] for j in out["jobs"])
    out["meets_target"] = (out["worst_ratio"] <= RATIO
                           and all(j["tables_equal"] for j in out["jobs"]))
    return out


def main(argv=None) -> int:
    """``uavplan bench load [--work DIR]``: print the figures as one JSON object."""
    p = argparse.ArgumentParser(prog="uavplan bench load", description=__doc__.splitlines()[0])
    p.add_argument("--work", type=Path, help="folder for the cluster's runs (default: a "
                                            "temporary folder, removed)")
    args = p.parse_args(argv)
    if args.work is not None:
        args.work.mkdir(parents=True, exist_ok=True)
        print(json.dumps(run(args.work)))
        return 0
    with tempfile.TemporaryDirectory(prefix="uavplan-load-") as tmp:
        print(json.dumps(run(Path(tmp))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
