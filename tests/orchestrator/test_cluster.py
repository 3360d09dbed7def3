"""``ray job submit`` on a two-node loopback cluster that loses a node mid-GA (SPEC §8).

The test owns every process: a head started with ``ray start --head --block`` and a second
node (``benchmarks/loopback_node.py``), each in its own process group, every process bound to
127.0.0.1 (Ray's single-machine mode; token authentication with a token of the test's own, passed to
every process, so ``~/.ray/auth_token`` plays no part). The job plans a small tiny.yaml; once the
seed stage has checkpointed its first epoch, the second node is killed (its ``ray start``
process group, raylet included). The job must still succeed, with the tables and best paths
of an uninterrupted run of the same seed.
"""

import signal
import sys

import pytest
from run_compare import assert_same_run

import results
from benchmarks.cluster import Cluster, wait_for, working_dir

pytestmark = [pytest.mark.ray, pytest.mark.slow]

#: The GCS checks every node once a second and marks it dead after three failed checks (Ray's
#: defaults, 3 s and 5, took some 15 s to notice the killed node); a live node answers a check
#: within its 10 s timeout, so a busy one is not taken for dead.
FAST_HEALTH_CHECK = {"RAY_health_check_period_ms": "1000",
                     "RAY_health_check_failure_threshold": "3"}


def test_job_survives_the_loss_of_a_node(small_scenario, small_run, tmp_path):
    # the job plans the session's shrunken tiny.yaml (tests/conftest.py: two seed epochs,
    # three final ones); its uninterrupted reference is the session's shared run of it
    wd = working_dir(tmp_path, {"cluster.yaml": {"final_generations": 6}})
    assert (wd / "scenarios" / "cluster.yaml").read_text() == small_scenario.read_text()
    reference = small_run

    worker = None
    with Cluster(tmp_path, cpus=1, env=FAST_HEALTH_CHECK) as cluster:
        try:
            worker = cluster.add_node(1, tmp_path / "node2.log")
            out = tmp_path / "job-run"
            job = cluster.submit(wd, [sys.executable, "-m", "orchestrator", "run",
                                      "scenarios/cluster.yaml", "--out", str(out), "--quiet"])
            try:
                wait_for(lambda: (out / "checkpoint" / "seed" / "UAV1").is_dir()
                         and any((out / "checkpoint" / "seed" / "UAV1").iterdir()),
                         300, "the seed stage's first checkpoint", cluster.head.proc)
            except AssertionError as exc:
                raise AssertionError(f"{exc}\n{cluster.logs(job)[-4000:]}") from None
            worker.stop(signal.SIGKILL)  # the second node dies: raylet, workers, evaluator
            status = cluster.status(job, timeout_s=900)
            assert status == "SUCCEEDED", cluster.logs(job)[-4000:]
            assert_same_run(reference, out)
            info = results.read_run_json(out)
            assert info["runtime"]["nodes"] == ["127.0.0.1"]  # loopback only, two nodes
            assert info["runtime"]["evaluators"] == 2
            # the second node's evaluator died either serving (lost, replaced) or, on a cold
            # numba cache, still warming up (its start failed): the run went on without it
            lost = {"evaluator_lost", "evaluator_start_failed"}
            assert any(e["event"] in lost for e in info["faults"]), info["faults"]
            _fly_as_a_job(cluster, wd, out)
        finally:
            if worker is not None:
                worker.stop()


def _fly_as_a_job(cluster, wd, run):
    """``uavplan fly`` of the job's run, submitted as a job of its own (SPEC §14: like run)."""
    import numpy as np
    import yaml

    from orchestrator.run_plan import load_plan
    from scenarios.drawn_events import paths_from_table, random_events

    schedule = random_events(load_plan(run).scenario,
                             paths_from_table(results.load(run, "paths")),
                             np.random.default_rng(5), 1, 1)
    (wd / "scenarios" / "events.yaml").write_text(yaml.safe_dump(schedule.to_dict(),
                                                                 sort_keys=False))
    job = cluster.submit(wd, [sys.executable, "-m", "orchestrator", "fly", str(run),
                              "--events", "scenarios/events.yaml", "--gusts", "light",
                              "--draws", "1", "--latency-s", "5", "--replan-s", "0",
                              "--quiet"])
    assert cluster.status(job, timeout_s=600) == "SUCCEEDED", cluster.logs(job)[-4000:]
    replans = results.load(run, "replans")
    assert len(replans) > 0 and set(replans["uav_id"]) == {"UAV1", "UAV2"}
    assert len(results.load(run, "executed")) > 0
