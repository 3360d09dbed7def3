"""Four ``ray job submit`` jobs at once on one loopback cluster of 2 CPUs (load).

Two small runs (``scenarios.small_tiny``, seeds 1 and 2) are first submitted alone, one after
the other: their tables are the reference. Then each is submitted twice more, the four
submissions at once, each with its own ``--out``. Every job must succeed and hold exactly its
seed's solo tables (``wall_s`` aside): four jobs asking for four times the CPUs there are
neither deadlock nor change a result. How long they take against their solo runs (target
4.5x) is ``uavplan bench load``'s figure (``benchmarks.load``), not this test's.

The jobs plan ``uavplan bench load``'s scenario file (``scenarios/load.yaml``, the same
entrypoint) with settings of this test's own, smaller than the benchmark's: the GA stages
still run two epochs each (migration, weight adaptation and team turns all happen); the survey
is :func:`scenarios.small_tiny`'s few candidate grids. What is checked, four jobs at once
versus each alone, does not depend on how many candidates are flown.
"""

from concurrent.futures import ThreadPoolExecutor

import pytest
from run_compare import assert_same_run

import results
from benchmarks.cluster import Cluster, working_dir
from benchmarks.load import SEEDS, entrypoint

pytestmark = pytest.mark.slow  # its own cluster: not the shared local Ray

#: ``scenarios/load.yaml`` of this test: :func:`scenarios.small_tiny`'s arguments.
SCENARIO = {"load.yaml": {"seed_generations": 4, "final_generations": 4}}


def test_four_jobs_at_once_on_two_cpus(tmp_path):
    wd = working_dir(tmp_path, SCENARIO)
    with Cluster(tmp_path, cpus=2) as cluster:
        solo = {seed: tmp_path / f"solo-{seed}" for seed in SEEDS}
        for seed in SEEDS:
            job = cluster.submit(wd, entrypoint(seed, solo[seed]))
            status = cluster.status(job, timeout_s=900)
            assert status == "SUCCEEDED", cluster.logs(job)[-4000:]
        runs = [(seed, tmp_path / f"load-{k}") for k, seed in enumerate(SEEDS * 2)]
        with ThreadPoolExecutor(len(runs)) as pool:  # the four submissions at once
            jobs = list(pool.map(lambda r: cluster.submit(wd, entrypoint(*r)), runs))
        done = cluster.wait(jobs, timeout_s=1800)
        for job in jobs:
            assert done[job]["status"] == "SUCCEEDED", cluster.logs(job)[-4000:]
    for seed, out in runs:
        assert_same_run(solo[seed], out)  # bit for bit: the run alone's tables
        info = results.read_run_json(out)["runtime"]
        assert info["evaluators"] == 2 and 1 <= info["evaluators_at_start"] <= 2
