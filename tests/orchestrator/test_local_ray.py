"""The local Ray instance binds to loopback only (DEVELOPERS.md: never another address)."""

import pytest


@pytest.mark.ray
def test_local_ray_registers_its_node_on_loopback(ray_session):
    ray = ray_session
    addresses = {node["NodeManagerAddress"] for node in ray.nodes() if node["Alive"]}
    assert addresses == {"127.0.0.1"}

    @ray.remote(num_cpus=0)
    def where():
        return ray.util.get_node_ip_address()

    assert ray.get(where.remote()) == "127.0.0.1"
