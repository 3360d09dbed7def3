"""Four ``ray job submit`` jobs at once on one loopback cluster of 2 CPUs (load).

Two small runs (``scenarios.small_tiny``, seeds 1 and 2) are first submitted alone, one after
the other: their tables are the reference. Then each is submitted twice more, the four
submissions at once, each with its own ``--out``, and after them each alone once more. A
run's solo time is the mean of its two runs alone (the machine's load drifts), a wall time
Ray's own start and end of the job. Every job must succeed, hold exactly its seed's solo
tables (``wall_s`` aside) and take at most :data:`RATIO` times its seed's solo time.

Every job asks for one evaluator per CPU of the cluster, so four jobs ask for four times the
CPUs there are: a job goes on as soon as one of its evaluators starts and takes in the others
when CPUs come free (:meth:`orchestrator.recovery.EvaluatorSet.start`), so none waits on
another half-started. The figures are printed as one JSON line (``-s``).
"""

import json
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest
from loopback_cluster import Cluster, working_dir
from run_compare import assert_same_run

import results

pytestmark = pytest.mark.slow  # its own cluster: not the shared local Ray

#: Two different runs, each submitted twice at once: four jobs.
SEEDS = (1, 2)
#: Most a job may take, in units of its run's solo time.
RATIO = 4.5
SCENARIO = {"load.yaml": {"seed_generations": 4, "final_generations": 6}}


def _entrypoint(seed: int, out) -> list[str]:
    return [sys.executable, "-m", "orchestrator", "run", "scenarios/load.yaml", "--seed",
            str(seed), "--out", str(out), "--quiet"]


def _wall_s(info: dict) -> float:
    return (info["end_time"] - info["start_time"]) / 1000.0


def test_four_jobs_at_once_on_two_cpus(tmp_path):
    wd = working_dir(tmp_path, SCENARIO)
    figures = {"cpus": 2, "ratio_limit": RATIO, "solo_s": {}, "jobs": []}
    with Cluster(tmp_path, cpus=2) as cluster:
        def alone(seed: int, out) -> float:
            job = cluster.submit(wd, _entrypoint(seed, out))
            info = cluster.wait([job], timeout_s=900)[job]
            assert info["status"] == "SUCCEEDED", cluster.logs(job)[-4000:]
            return _wall_s(info)

        solo = {seed: tmp_path / f"solo-{seed}" for seed in SEEDS}
        before = {seed: alone(seed, solo[seed]) for seed in SEEDS}

        runs = [(seed, tmp_path / f"load-{k}") for k, seed in enumerate(SEEDS * 2)]
        with ThreadPoolExecutor(len(runs)) as pool:  # the four submissions at once
            jobs = list(pool.map(lambda r: cluster.submit(wd, _entrypoint(*r)), runs))
        done = cluster.wait(jobs, timeout_s=1800)
        for job in jobs:
            assert done[job]["status"] == "SUCCEEDED", cluster.logs(job)[-4000:]
        # alone again: the solo time is the mean of before and after (the load drifts)
        after = {seed: alone(seed, tmp_path / f"solo-after-{seed}") for seed in SEEDS}
        for seed in SEEDS:
            figures["solo_s"][seed] = {"before": before[seed], "after": after[seed],
                                       "mean": (before[seed] + after[seed]) / 2}
        for (seed, out), job in zip(runs, jobs, strict=True):
            wall = _wall_s(done[job])
            figures["jobs"].append({
                "seed": seed, "wall_s": wall, "ratio": wall / figures["solo_s"][seed]["mean"],
                "evaluators_at_start":
                    results.read_run_json(out)["runtime"]["evaluators_at_start"]})
    print(json.dumps({"load": figures}))
    for seed, out in [*runs, *((seed, tmp_path / f"solo-after-{seed}") for seed in SEEDS)]:
        assert_same_run(solo[seed], out)  # bit for bit: the run alone's tables
        assert results.read_run_json(out)["runtime"]["evaluators"] == 2
    worst = max(f["ratio"] for f in figures["jobs"])
    assert worst <= RATIO, figures
