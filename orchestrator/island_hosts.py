"""The islands' processes: a few island hosts, one handle per island (SPEC §8, §16).

Each island used to be its own Ray actor process: at 16 UAVs with two islands each, 32
processes of some 90 MB, nearly all of it the Python, NumPy and Ray a worker imports, took
2.9 GB of a two-core machine before the GA started. A run now starts :func:`host_count`
:class:`~workers.island.IslandHost` actors (threaded, ``num_cpus=0``) and places its islands
on them round robin; an :class:`IslandHandle` is the driver's handle on one island, with the
calls of an island actor (``handle.run_epoch.remote(n)``, ``handle.ping.remote()``...), so the
epoch loop, the team turns, the checkpoints and the recovery still address islands one by
one. Calls of one island run in the order the driver made them (sequence numbers, checked by
the host), as an actor's calls did.

How many hosts: one per CPU the run has evaluators for, never more than the islands. Islands
breed in Python (one GIL per host), so a cluster spreads the breeding as it spreads the
evaluators, and a node that dies takes only the hosts on it; on two cores two hosts hold every
island. The number of hosts changes where islands run, never what they compute: each island
keeps its own state and random stream, so results stay a function of the seed alone.

A host that dies loses all its islands. The first of its islands found lost
(:func:`orchestrator.islands.restore_epoch` and the loads' retries) has the host killed for
good and one fresh host started in its place (``island_host_replaced`` in the fault log, with
the islands it held); that island and each other of the dead host's islands, when its UAV
finds it lost, get a fresh island on the replacement and are restored from their epoch-start
states (the controller-restores pattern of :mod:`orchestrator.recovery`).

This module and what it needs are imported with :mod:`orchestrator.session`, before Ray
starts: under ``ray job submit`` the node's runtime-env agent unpacks the job's working
directory again (it removes the copy the driver runs from first) once the driver has
connected, and a module first imported in that window is not found.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

from workers.evaluator import actor_id
from workers.island import ISLAND_CALLS, island_host_class

if TYPE_CHECKING:
    from ray import ObjectRef
    from ray.actor import ActorHandle

    from orchestrator.recovery import FaultLog
    from workers.island import IslandHost

__all__ = ["CALLS_PER_ISLAND", "IslandHandle", "IslandHosts", "host_count"]

#: Calls one island can have waiting on its host at once: the next epoch and the states read
#: before it, a new evaluator pool and a ping or load of the recovery (threads per island).
CALLS_PER_ISLAND = 4


def host_count(n_islands: int, cpus: int) -> int:
    """Island hosts of a run: one per CPU, at most one per island, at least one."""
    return max(1, min(n_islands, cpus))


class _Call:
    """``handle.<method>``: its :meth:`remote` sends the call to the island's host."""

    def __init__(self, handle: IslandHandle, method: str):
        self._handle, self._method = handle, method

    def remote(self, *args) -> ObjectRef:
        """Call the island's method with ``args``; the ref of its result."""
        return self._handle.submit(self._method, args)


class IslandHandle:
    """The driver's handle on one island of a host (an island actor's handle, as it was).

    ``handle.<method>.remote(*args)`` calls :class:`~workers.island.IslandRunner`'s method
    on the island and returns the ref of its result; the island runs its calls in the order
    they were made. Handles live in the driver only (the sequence numbers are its own).

    Parameters
    ----------
    host : ray.actor.ActorHandle
        The :class:`~workers.island.IslandHost` holding the island.
    key : int
        The island's key on its host (unique in the run).
    name : str
        What the fault log calls the island (``UAV1/0``: UAV and island index).
    """

    def __init__(self, host: ActorHandle[IslandHost], key: int, name: str = ""):
        self.host, self.key, self.name = host, key, name
        self._seq = itertools.count()

    @property
    def host_id(self) -> str:
        """The host's actor id (hex)."""
        return actor_id(self.host)

    def submit(self, method: str, args: tuple) -> ObjectRef:
        """Send ``method(*args)`` to the island as its next call; the ref of its result."""
        if method not in ISLAND_CALLS:
            raise AttributeError(f"an island has no call {method!r}")
        return self.host.call.remote(self.key, next(self._seq), method, *args)

    def __getattr__(self, method: str) -> _Call:
        if method.startswith("_"):
            raise AttributeError(method)
        return _Call(self, method)

    def kill(self) -> None:
        """Kill the island's host (every island on it is lost: fault injection)."""
        import ray

        ray.kill(self.host, no_restart=True)


class IslandHosts:
    """The run's island hosts and the islands placed on them (the driver's side).

    Stands where the island actor class stood: :meth:`remote` starts an island (on the next
    host, round robin), :meth:`replace` one in place of a lost island.

    Parameters
    ----------
    n_hosts : int
        Hosts to start (:func:`host_count`).
    n_islands : int
        Islands the run places on them (sets each host's threads).
    """

    def __init__(self, n_hosts: int, n_islands: int):
        per_host = math.ceil(max(n_islands, 1) / n_hosts)
        self._cls = island_host_class(CALLS_PER_ISLAND * per_host + CALLS_PER_ISLAND)
        self.hosts = [self._cls.remote() for _ in range(n_hosts)]
        self._keys = itertools.count()
        self._placed = 0
        self._names: dict[str, list[str]] = {}  # host id -> names of the islands placed on it
        self._replacement: dict[str, ActorHandle[IslandHost]] = {}  # dead host id -> new host
        self._started = list(self.hosts)  # every host ever started (:meth:`kill`)

    def remote(self, *load_args, name: str = "") -> IslandHandle:
        """A new island on the next host, round robin; loaded with ``load_args`` if given."""
        host = self.hosts[self._placed % len(self.hosts)]
        self._placed += 1
        h = self._place(host, name)
        if load_args:
            h.load.remote(*load_args)
        return h

    def _place(self, host, name: str) -> IslandHandle:
        self._names.setdefault(actor_id(host), []).append(name)
        return IslandHandle(host, next(self._keys), name)

    def replace(self, lost: IslandHandle, faults: FaultLog | None = None) -> IslandHandle:
        """A fresh, empty island in place of ``lost``, on the replacement of its host.

        The first island found lost of a host has the host killed (it may only be hung) and a
        fresh host started in its place; the host's other islands, found lost later, come to
        the same replacement.
        """
        import ray

        dead = lost.host_id
        host = self._replacement.get(dead)
        if host is None:
            ray.kill(lost.host, no_restart=True)
            host = self._cls.remote()
            self._replacement[dead] = host
            self._started.append(host)
            self.hosts = [host if actor_id(h) == dead else h for h in self.hosts]
            if faults is not None:
                faults.add("island_host_replaced", host=dead, replacement=actor_id(host),
                           islands=list(self._names.get(dead, [])))
        return self._place(host, lost.name)

    def kill(self) -> None:
        """End every host (the run's end)."""
        import ray

        for h in self._started:
            ray.kill(h)
        self.hosts, self._started = [], []
