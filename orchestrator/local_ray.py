"""Start a local Ray instance that binds to loopback only.

``ray.init(_node_ip_address="127.0.0.1")`` alone is not enough with Ray 2.60: Ray replaces a
loopback address by the machine's "remotely reachable" one (``resolve_ip_for_localhost``), so
its processes would talk over the network interface. Ray's own switch for single-machine use,
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, makes it keep 127.0.0.1; it is set in the environment
(inherited by the raylet and every worker) before the instance starts, and checked after.
"""

from __future__ import annotations

import os

__all__ = ["LOOPBACK", "start_local_ray"]

LOOPBACK = "127.0.0.1"
_SINGLE_MACHINE_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


def start_local_ray(num_cpus: int, *, log_to_driver: bool = True) -> None:
    """Start a new local Ray on 127.0.0.1 with ``num_cpus`` CPUs and no dashboard.

    Raises
    ------
    RuntimeError
        If Ray registered its node on any other address (the instance is shut down first).
    """
    os.environ[_SINGLE_MACHINE_ENV] = "0"
    import ray
    from ray._private import ray_constants

    # The constant is read when Ray is first imported; this process may have imported it
    # before the variable was set.
    ray_constants.ENABLE_RAY_CLUSTER = False
    ray.init(address="local", num_cpus=num_cpus, include_dashboard=False,
             _node_ip_address=LOOPBACK, log_to_driver=log_to_driver)
    addresses = {node["NodeManagerAddress"] for node in ray.nodes()}
    if addresses != {LOOPBACK}:
        ray.shutdown()
        raise RuntimeError(f"local Ray bound to {sorted(addresses)}, not {LOOPBACK}")
