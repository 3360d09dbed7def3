"""Shared fixtures: one session-scoped local Ray instance for the tests marked ``ray``."""

import pytest


@pytest.fixture(scope="session")
def ray_session():
    """A 2-CPU Ray bound to loopback, no dashboard; shut down at the end of the session."""
    ray = pytest.importorskip("ray")
    started = False
    if not ray.is_initialized():
        ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1",
                 log_to_driver=False)
        started = True
    yield ray
    if started:
        ray.shutdown()
