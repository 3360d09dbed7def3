"""The evaluator set hands per-UAV work to every evaluator, late ones and replacements too."""

import os
import time

import pytest

from orchestrator.recovery import EvaluatorSet, FaultLog

pytestmark = pytest.mark.ray


@pytest.fixture(scope="module")
def worker_cls(ray_session):
    ray = ray_session

    @ray.remote(num_cpus=0)
    class Worker:
        """An evaluator stand-in: warms up for ``delay`` s, works 0.3 s per key."""

        def __init__(self, delay, die_file=None):
            self.delay, self.die_file = delay, die_file

        def warm_up(self):
            time.sleep(self.delay)
            return self.delay

        def work(self, key):
            if self.die_file and key == "die" and not os.path.exists(self.die_file):
                open(self.die_file, "w").close()
                os._exit(1)  # the actor's process is lost with the call
            time.sleep(0.3)
            return key, ray.get_runtime_context().get_actor_id()

        def ping(self):
            return True

    return Worker


def _set(worker_cls, delays, die_file=None):
    todo = list(delays)

    def make():
        h = worker_cls.remote(todo.pop(0) if todo else 0.0, die_file)
        return h, h.warm_up.remote()

    s = EvaluatorSet.start(len(delays), make, pool_client=lambda handles: None)
    s.wait_for_one()
    return s


def test_spread_takes_in_late_evaluators_and_reruns_a_lost_call(worker_cls, tmp_path):
    s = _set(worker_cls, [0.0, 0.8], die_file=str(tmp_path / "died"))
    assert len(s.handles) == 1  # the run goes on with the first
    log = FaultLog()
    keys = [0, 1, "die", 2, 3, 4, 5]
    got = s.spread(keys, lambda h, k: h.work.remote(k), log)
    assert sorted(got, key=str) == sorted(keys, key=str)
    assert all(got[k][0] == k for k in got)
    # the evaluator that warmed up late took its share; "die" ran again after its
    # evaluator's process was lost, on a live one, and the lost one was replaced
    assert len({actor for _, actor in got.values()}) >= 2
    assert (tmp_path / "died").exists() and log.count("evaluator_lost") == 1
    s.kill()
