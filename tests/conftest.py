"""Shared fixtures: one session-scoped local Ray instance for the tests marked ``ray``."""

import pytest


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
