"""Four ``ray job submit`` jobs at once on one loopback cluster of 2 CPUs (load).

Two small runs (the session's small scenario, seeds 1 and 2) are the reference, each planned
alone on the session's shared local Ray: seed 1's is the session's shared run, seed 2's is
planned beside it (a run's tables do not depend on where it runs: the cluster and faults
tests check that against the same shared run). Then each is submitted twice,
the four submissions at once, each with its own ``--out``. Every job must succeed and hold
exactly its seed's solo tables (``wall_s`` aside): four jobs asking for four times the CPUs
there are neither deadlock nor change a result. How long they take against their solo runs
(target 4.5x) is ``uavplan bench load``'s figure (``benchmarks.load``), not this test's.

The jobs plan ``uavplan bench load``'s scenario file (``scenarios/load.yaml``, the same
entrypoint) as the session's small scenario (``tests/conftest.py``): the GA stages run
several epochs each (migration, weight adaptation and team turns all happen); the survey is
:func:`scenarios.small_tiny`'s few candidate grids.
"""

from concurrent.futures import ThreadPoolExecutor

import pytest
from conftest import SMALL
from run_compare import assert_same_run

import results
from benchmarks.cluster import Cluster, working_dir
from benchmarks.load import SEEDS, entrypoint
from orchestrator.run import EXIT_OK, run_command

pytestmark = pytest.mark.slow  # the jobs on a cluster of their own, beside the shared local Ray

#: ``scenarios/load.yaml`` of this test: the session's small scenario (``tests/conftest.py``).
SCENARIO = {"load.yaml": SMALL}


def test_four_jobs_at_once_on_two_cpus(ray_session, small_scenario, small_run, tmp_path):
    wd = working_dir(tmp_path, SCENARIO)
    assert (wd / "scenarios" / "load.yaml").read_text() == small_scenario.read_text()
    # seed 1's run alone is the session's shared run (the scenario's own seed); seed 2's is
    # planned alone on the same local Ray
    assert SEEDS[0] == results.read_run_json(small_run)["seed"]
    solo = {SEEDS[0]: small_run, **{seed: tmp_path / f"solo-{seed}" for seed in SEEDS[1:]}}
    for seed in SEEDS[1:]:
        assert run_command([str(small_scenario), "--seed", str(seed), "--out", str(solo[seed]),
                            "--cpus", "2", "--quiet"]) == EXIT_OK
    with Cluster(tmp_path, cpus=2) as cluster:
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
