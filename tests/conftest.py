"""Shared fixtures: one session-scoped local Ray instance for the tests marked ``ray``, and one
planner run on it that the tests which only read a run share."""

import pytest


def pytest_sessionstart(session):
    """Byte-compile the project's packages once, before any process imports them.

    Where the environment forbids writing bytecode on import (``PYTHONDONTWRITEBYTECODE``, as
    on this project's CI machines) every process the suite starts — Ray's actor processes,
    the CLI subprocesses, the jobs — would compile the project's 44k lines again (some 0.35 s
    of CPU each, hundreds of processes); an editable install compiles nothing. Explicit
    compilation writes the ``__pycache__`` files such imports read; up-to-date ones are kept.
    """
    import compileall

    from benchmarks.machine import PACKAGES, ROOT

    for name in (*PACKAGES, "benchmarks"):
        compileall.compile_dir(ROOT / name, quiet=1, workers=0)


@pytest.fixture(scope="session")
def ray_session():
    """A 2-CPU Ray bound to loopback, no dashboard; shut down at the end of the session."""
    ray = pytest.importorskip("ray")
    from orchestrator.local_ray import start_local_ray

    started = False
    if not ray.is_initialized():
        start_local_ray(2, log_to_driver=False)
        started = True
    yield ray
    if started:
        ray.shutdown()


#: :func:`scenarios.small_tiny`'s arguments of :func:`small_scenario`.
SMALL = {"final_generations": 6}


@pytest.fixture(scope="session")
def small_scenario(tmp_path_factory):
    """A shrunken tiny.yaml (:func:`scenarios.small_tiny`, final stage of 6 generations):
    seed and final stages of two and three epochs, weights adapting once, team turns."""
    from scenarios import small_tiny

    return small_tiny(tmp_path_factory.mktemp("small-scn") / "small.yaml", **SMALL)


@pytest.fixture(scope="session")
def small_run(ray_session, small_scenario, tmp_path_factory):
    """One ``uavplan run`` of :func:`small_scenario` on the shared 2-CPU Ray, planned once per
    session for every test that only reads it (the end-to-end tables, the faults' and the
    cluster's uninterrupted reference, the report). A test that writes into a run copies it
    first (``shutil.copytree``)."""
    from orchestrator.run import EXIT_OK, run_command

    out = tmp_path_factory.mktemp("small-run") / "run"
    assert run_command([str(small_scenario), "--out", str(out), "--cpus", "2",
                        "--quiet"]) == EXIT_OK
    return out
