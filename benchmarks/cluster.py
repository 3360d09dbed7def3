"""A loopback Ray cluster owned by a test or a benchmark, and ``ray job submit`` on it.

Used by the cluster and load tests and by ``uavplan bench load``. Every process is the
caller's own, in its own process group, bound to 127.0.0.1 (Ray's
single-machine mode) with ports of its own (other Ray instances on the machine hold Ray's
defaults) and token authentication with a token of its own, passed to every process,
so ``~/.ray/auth_token`` plays no part.
"""

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from benchmarks.machine import PACKAGES, ROOT
from scenarios import small_tiny

RAY = str(Path(sys.executable).with_name("ray"))

__all__ = ["Cluster", "Node", "free_port", "ray_cli", "wait_for", "working_dir"]


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def working_dir(tmp: Path, scenarios: dict[str, dict]) -> Path:
    """A copy of the project (what ``--working-dir .`` uploads) with small scenarios.

    ``scenarios`` maps a file name under ``scenarios/`` to :func:`scenarios.small_tiny`'s
    keyword arguments.
    """
    wd = tmp / "wd"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in PACKAGES:
        shutil.copytree(ROOT / name, wd / name, ignore=ignore)
    shutil.copy(ROOT / "pyproject.toml", wd)
    for name, kwargs in scenarios.items():
        small_tiny(wd / "scenarios" / name, **kwargs)
    return wd


class Node:
    """One Ray node's process group (``cmd`` blocks while the node runs)."""

    def __init__(self, cmd, env, log: Path):
        self.log = open(log, "w")  # closed in stop
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def stop(self, sig=signal.SIGTERM):
        """End the node's process group (SIGKILL after 30 s)."""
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


def wait_for(predicate, timeout_s: float, what: str, proc):
    """Poll ``predicate`` until it holds; fail if ``proc`` ends first or time runs out."""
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


def ray_cli(env, *args, timeout=120) -> subprocess.CompletedProcess:
    """``ray ARGS...`` with ``env``."""
    return subprocess.run([RAY, *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


class Cluster:
    """A head node on 127.0.0.1 with ``cpus`` CPUs, token authentication and a dashboard.

    Use as a context manager; :attr:`env` is the environment of every process that talks to
    it (its token included, and ``env``'s entries: Ray's ``RAY_<setting>`` overrides),
    :attr:`dash` the dashboard's port, :attr:`spare_ports` four more free ports (for a second
    node).
    """

    def __init__(self, tmp_path: Path, cpus: int, env: dict[str, str] | None = None):
        self.tmp_path, self.cpus = tmp_path, cpus
        self.token = secrets.token_hex(16)
        self.env = dict(os.environ, RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=self.token,
                        RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0", RAY_USAGE_STATS_ENABLED="0",
                        # Ray gives its dashboard 60 s to start: not enough on a loaded
                        # 2-core machine
                        RAY_DASHBOARD_STARTUP_TIMEOUT_S="300",
                        # Ray drains a node for 30 s on SIGTERM (for Serve's proxies); nothing
                        # here serves, so a node stops at once
                        RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S="0", **(env or {}))
        self.env.pop("RAY_ADDRESS", None)
        self.head = None
        self.temp = None

    def __enter__(self):
        self.temp = Path(tempfile.mkdtemp(prefix="uavray-", dir="/tmp"))  # short: AF_UNIX
        self.head, self.gcs, self.dash, self.spare_ports = self._start_head()
        return self

    def __exit__(self, *exc):
        if self.head is not None:
            self.head.stop()
        shutil.rmtree(self.temp, ignore_errors=True)
        return False

    def _start_head(self, attempts: int = 3):
        """Start the head; ``(node, gcs port, dashboard port, 4 spare ports)``.

        Ray gives a starting raylet a fixed 30 s to register with its GCS; on a loaded
        machine it can miss that and ``ray start`` exits. Such a start is tried again, with
        fresh ports.
        """
        for attempt in range(attempts):
            gcs, dash = free_port(), free_port()
            ports = [free_port() for _ in range(8)]
            log = self.tmp_path / f"head-{attempt}.log"
            head = Node([RAY, "start", "--block", "--head", "--node-ip-address", "127.0.0.1",
                         "--port", str(gcs), "--dashboard-host", "127.0.0.1",
                         "--dashboard-port", str(dash), "--temp-dir", str(self.temp),
                         "--include-dashboard", "true", "--num-cpus", str(self.cpus),
                         "--dashboard-agent-listen-port", str(ports[0]),
                         "--metrics-export-port", str(ports[1]),
                         "--dashboard-agent-grpc-port", str(ports[2]),
                         "--runtime-env-agent-port", str(ports[3])], self.env, log)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 360 and head.proc.poll() is None:
                if "Ray runtime started" in log.read_text() and _listening(dash):
                    return head, gcs, dash, ports[4:]
                time.sleep(0.5)
            head.stop()
        raise AssertionError(f"the head did not start in {attempts} attempts:\n"
                             + log.read_text()[-3000:])

    def add_node(self, cpus: int, log: Path, timeout_s: float = 360) -> Node:
        """Start a second node of ``cpus`` CPUs (``loopback_node.py``, the spare ports).

        Returns once it has joined (``node started`` in ``log``); the caller stops it. Only one
        extra node per cluster: it takes the four spare ports.
        """
        node = Node([sys.executable, str(Path(__file__).with_name("loopback_node.py")),
                     f"127.0.0.1:{self.gcs}", str(cpus), str(self.temp),
                     *map(str, self.spare_ports)], self.env, log)
        try:  # generous: on a loaded 2-core machine the node waits minutes for the head's GCS
            wait_for(lambda: "node started" in log.read_text(), timeout_s, "the second node",
                     node.proc)
        except BaseException:
            node.stop()
            raise
        return node

    @property
    def address(self) -> str:
        """The dashboard's address (what ``ray job`` talks to)."""
        return f"http://127.0.0.1:{self.dash}"

    def submit(self, wd: Path, entrypoint: list[str]) -> str:
        """Submit a job (retried while the head's job agent starts); its submission id."""
        t0 = time.monotonic()
        while True:
            job = f"uavplan-test-{secrets.token_hex(4)}"
            got = ray_cli(self.env, "job", "submit", "--address", self.address, "--no-wait",
                          "--submission-id", job, "--working-dir", str(wd), "--", *entrypoint)
            if got.returncode == 0:
                return job
            if time.monotonic() - t0 > 300 or "try again later" not in got.stdout + got.stderr:
                raise AssertionError(f"ray job submit failed:\n{got.stdout}\n{got.stderr}")
            time.sleep(2)

    def info(self, job: str) -> dict:
        """The job's details from the jobs REST API (status, start_time, end_time in ms)."""
        req = urllib.request.Request(f"{self.address}/api/jobs/{job}",
                                     headers={"Authorization": f"Bearer {self.token}"})
        with urllib.request.urlopen(req, timeout=60) as r:
            return json.loads(r.read())

    def wait(self, jobs: list[str], timeout_s: float) -> dict[str, dict]:
        """Wait for every job to end; each one's final details."""
        t0, done = time.monotonic(), {}
        while time.monotonic() - t0 < timeout_s:
            for job in jobs:
                if job not in done:
                    info = self.info(job)
                    if info["status"] in ("SUCCEEDED", "FAILED", "STOPPED"):
                        done[job] = info
            if len(done) == len(jobs):
                return done
            time.sleep(1.0)
        raise AssertionError(f"jobs {sorted(set(jobs) - set(done))} still running after "
                             f"{timeout_s} s")

    def status(self, job: str, timeout_s: float) -> str:
        """Wait for the job to end; its final status (``SUCCEEDED``, ``FAILED``, ``STOPPED``).

        Polled on the jobs REST API, as :meth:`wait`: a ``ray job status`` process every few
        seconds would cost the 2-CPU machine a Python start each, beside the job it waits on.
        """
        return self.wait([job], timeout_s)[job]["status"]

    def logs(self, job: str) -> str:
        """The job's output."""
        return ray_cli(self.env, "job", "logs", "--address", self.address, job).stdout
