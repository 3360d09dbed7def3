"""``ray job submit`` on a two-node loopback cluster that loses a node mid-GA (SPEC §8).

The test owns every process: a head started with ``ray start --head --block`` and a second
node (``loopback_node.py``), each in its own process group, every process bound to 127.0.0.1
(Ray's single-machine mode; token authentication with a token of the test's own, passed to
every process, so ``~/.ray/auth_token`` plays no part). The job plans a small tiny.yaml; once the
seed stage has checkpointed its first epoch, the second node is killed (its ``ray start``
process group, raylet included). The job must still succeed, with the tables and best paths
of an uninterrupted run of the same seed.
"""

import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from run_compare import assert_same_run

import results
from orchestrator.run import EXIT_OK, run_command
from scenarios import small_tiny

pytestmark = [pytest.mark.ray, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
RAY = str(Path(sys.executable).with_name("ray"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _working_dir(tmp: Path) -> Path:
    """A copy of the project (what ``--working-dir .`` uploads) with a small scenario."""
    wd = tmp / "wd"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("orchestrator", "workers", "planning", "scenarios", "results"):
        shutil.copytree(ROOT / name, wd / name, ignore=ignore)
    shutil.copy(ROOT / "pyproject.toml", wd)
    small_tiny(wd / "scenarios" / "cluster.yaml", seed_generations=6, final_generations=4)
    return wd


class _Node:
    """One Ray node's process group (``cmd`` blocks while the node runs)."""

    def __init__(self, cmd, env, log: Path):
        self.log = open(log, "w")  # closed in stop
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def stop(self, sig=signal.SIGTERM):
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=30)
        self.log.close()


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def _wait_for(predicate, timeout_s: float, what: str, proc):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if predicate():
            return
        if proc.poll() is not None:
            out = proc.stdout.read()[-4000:] if proc.stdout else ""
            raise AssertionError(f"{what}: the process ended first (exit {proc.returncode})"
                                 f"\n{out}")
        time.sleep(0.5)
    raise AssertionError(f"timed out waiting for {what}")


def _ray(env, *args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([RAY, *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def _submit(env, dash: int, wd: Path, entrypoint: list[str]) -> str:
    """Submit a job (retried while the head's job agent starts); its submission id."""
    t0 = time.monotonic()
    while True:
        job = f"uavplan-test-{secrets.token_hex(4)}"
        got = _ray(env, "job", "submit", "--address", f"http://127.0.0.1:{dash}", "--no-wait",
                   "--submission-id", job, "--working-dir", str(wd), "--", *entrypoint)
        if got.returncode == 0:
            return job
        if time.monotonic() - t0 > 300 or "try again later" not in got.stdout + got.stderr:
            raise AssertionError(f"ray job submit failed:\n{got.stdout}\n{got.stderr}")
        time.sleep(2)


def _job_status(env, dash: int, job: str, timeout_s: float) -> str:
    """Wait for the job to end; its final status."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        got = _ray(env, "job", "status", "--address", f"http://127.0.0.1:{dash}", job)
        ended = re.search(rf"Job '{job}' (succeeded|failed|stopped)", got.stdout + got.stderr,
                          re.IGNORECASE)
        if ended:
            return ended.group(1).upper()
        time.sleep(2)
    raise AssertionError(f"job {job} still running after {timeout_s} s")


def _start_head(env, temp: Path, tmp_path: Path, attempts: int = 3):
    """Start the head node; ``(node, gcs port, dashboard port, 4 spare ports)``.

    Ray gives a starting raylet a fixed 30 s to register with its GCS; on a loaded machine it
    can miss that and ``ray start`` exits. Such a start is tried again, with fresh ports.
    """
    for attempt in range(attempts):
        gcs, dash = _free_port(), _free_port()
        # every port of its own: other Ray instances on this machine hold Ray's defaults
        ports = [_free_port() for _ in range(8)]
        log = tmp_path / f"head-{attempt}.log"
        head = _Node([RAY, "start", "--block", "--head", "--node-ip-address", "127.0.0.1",
                      "--port", str(gcs), "--dashboard-host", "127.0.0.1", "--dashboard-port",
                      str(dash), "--temp-dir", str(temp), "--include-dashboard", "true",
                      "--num-cpus", "1", "--dashboard-agent-listen-port", str(ports[0]),
                      "--metrics-export-port", str(ports[1]), "--dashboard-agent-grpc-port",
                      str(ports[2]), "--runtime-env-agent-port", str(ports[3])], env, log)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 360 and head.proc.poll() is None:
            if "Ray runtime started" in log.read_text() and _listening(dash):
                return head, gcs, dash, ports[4:]
            time.sleep(0.5)
        head.stop()
    raise AssertionError(f"the head did not start in {attempts} attempts:\n"
                         + log.read_text()[-3000:])


def test_job_survives_the_loss_of_a_node(ray_session, tmp_path):
    wd = _working_dir(tmp_path)
    reference = tmp_path / "reference"
    assert run_command([str(wd / "scenarios" / "cluster.yaml"), "--out", str(reference),
                        "--cpus", "2", "--quiet"]) == EXIT_OK

    env = dict(os.environ, RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=secrets.token_hex(16),
               RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0", RAY_USAGE_STATS_ENABLED="0",
               # Ray gives its dashboard 60 s to start: not enough on a loaded 2-core machine
               RAY_DASHBOARD_STARTUP_TIMEOUT_S="300")
    env.pop("RAY_ADDRESS", None)
    temp = Path(tempfile.mkdtemp(prefix="uavray-", dir="/tmp"))  # short: AF_UNIX paths
    head = worker = None
    try:
        head, gcs, dash, ports = _start_head(env, temp, tmp_path)
        worker = _Node([sys.executable, str(Path(__file__).with_name("loopback_node.py")),
                        f"127.0.0.1:{gcs}", "1", str(temp), *map(str, ports)], env,
                       tmp_path / "node2.log")
        # generous: on a loaded 2-core machine the node waits minutes for the head's GCS
        _wait_for(lambda: "node started" in (tmp_path / "node2.log").read_text(), 360,
                  "the second node", worker.proc)
        out = tmp_path / "job-run"
        job = _submit(env, dash, wd, [sys.executable, "-m", "orchestrator", "run",
                                      "scenarios/cluster.yaml", "--out", str(out), "--quiet"])
        try:
            _wait_for(lambda: (out / "checkpoint" / "seed" / "UAV1").is_dir()
                      and any((out / "checkpoint" / "seed" / "UAV1").iterdir()),
                      300, "the seed stage's first checkpoint", head.proc)
        except AssertionError as exc:
            logs = _ray(env, "job", "logs", "--address", f"http://127.0.0.1:{dash}", job)
            raise AssertionError(f"{exc}\n{logs.stdout[-4000:]}") from None
        worker.stop(signal.SIGKILL)  # the second node dies: raylet, workers, evaluator
        status = _job_status(env, dash, job, timeout_s=900)
        log = _ray(env, "job", "logs", "--address", f"http://127.0.0.1:{dash}", job).stdout
        assert status == "SUCCEEDED", log[-4000:]
        assert_same_run(reference, out)
        info = results.read_run_json(out)
        assert info["runtime"]["nodes"] == ["127.0.0.1"]  # loopback only, two nodes
        assert info["runtime"]["evaluators"] == 2
        assert any(e["event"] == "evaluator_lost" for e in info["faults"])
    finally:
        if worker is not None:
            worker.stop()
        if head is not None:
            head.stop()
        shutil.rmtree(temp, ignore_errors=True)
