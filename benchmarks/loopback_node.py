"""A second Ray node on 127.0.0.1: ``python loopback_node.py GCS_ADDRESS CPUS TEMP_DIR PORT...``.

What ``ray start --address GCS_ADDRESS --node-ip-address 127.0.0.1 --block`` does, without its
refusal to join a cluster in Ray's single-machine mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``).
That mode is what keeps every process of the node on loopback: outside it, Ray replaces
127.0.0.1 by the machine's network address. Started by
:meth:`benchmarks.cluster.Cluster.add_node` (tests and benchmarks); the process group is the
node.
"""

import signal
import sys

from ray._private.node import Node
from ray._private.parameter import RayParams


def main(gcs_address: str, cpus: int, temp_dir: str, agent_port: int, metrics_port: int,
         agent_grpc_port: int, runtime_env_port: int) -> None:
    """Start the node (the ports: two nodes on one machine cannot share Ray's defaults)."""
    params = RayParams(node_ip_address="127.0.0.1", node_name="loopback-2",
                       gcs_address=gcs_address, num_cpus=cpus, temp_dir=temp_dir,
                       include_log_monitor=False, dashboard_agent_listen_port=agent_port,
                       metrics_export_port=metrics_port, metrics_agent_port=agent_grpc_port,
                       runtime_env_agent_port=runtime_env_port)
    Node(params, head=False, shutdown_at_exit=True, spawn_reaper=True, connect_only=False)
    print("node started", flush=True)
    signal.pause()


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], *map(int, sys.argv[4:8]))
