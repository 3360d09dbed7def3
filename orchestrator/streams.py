"""Random streams and migration topology of a run (SPEC §8).

Every random stream is spawned from ``numpy.random.SeedSequence(planner.seed)`` in a fixed
order: child :data:`STREAM_MTSP` feeds the mTSP, :data:`STREAM_SEED` the seed-path stage,
:data:`STREAM_FINAL` the final stage, :data:`STREAM_WIND` the gusts of ``uavplan robustness``
(its child ``wind.seed``, then one per draw, then one per UAV: :func:`gust_spawn_key`),
:data:`STREAM_ROUTE` the route search (one child per UAV: :func:`route_streams`),
:data:`STREAM_REPLAN` the GA after ``uavplan fly``'s re-plans (one child per draw, event time
and UAV: :func:`replan_spawn_key`). A
stage's sequence is spawned into one child per UAV (scenario order) and each of those into one
per island (island order). Migration is epoch-synchronous and evaluation results do not
depend on the evaluator, so a run's result depends only on its seed and settings — not on the
number of CPUs or on scheduling.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "STREAMS_NOTE",
    "STREAM_FINAL",
    "STREAM_MTSP",
    "STREAM_REPLAN",
    "STREAM_ROUTE",
    "STREAM_SEED",
    "STREAM_WIND",
    "gust_spawn_key",
    "migration_sources",
    "mtsp_stream",
    "replan_spawn_key",
    "route_streams",
    "stage_streams",
]

STREAM_MTSP, STREAM_SEED, STREAM_FINAL, STREAM_WIND, STREAM_ROUTE = 0, 1, 2, 3, 4
#: ``uavplan fly``'s GA: a child of its own, after the run's five (which ``run.json``'s
#: ``streams`` note describes; they are spawned as before).
STREAM_REPLAN = 5
_N_STREAMS = 5
STREAMS_NOTE = ("SeedSequence(seed).spawn(5): 0 mtsp, 1 seed stage, 2 final stage, 3 gusts, "
                "4 route search; stage -> spawn(#uav) -> spawn(islands.per_uav); "
                "gusts -> child wind.seed -> child draw -> child uav; route -> spawn(#uav)")


def stage_streams(seed: int, stage: int, n_uavs: int,
                  per_uav: int) -> list[list[np.random.Generator]]:
    """Per-island Generators ``[uav][island]`` of stage stream ``stage``."""
    stage_seq = np.random.SeedSequence(seed).spawn(_N_STREAMS)[stage]
    return [[np.random.Generator(np.random.PCG64(s)) for s in uav_seq.spawn(per_uav)]
            for uav_seq in stage_seq.spawn(n_uavs)]


def route_streams(seed: int, n_uavs: int) -> list[np.random.Generator]:
    """Per-UAV Generators of the route search (scenario order)."""
    seq = np.random.SeedSequence(seed).spawn(_N_STREAMS)[STREAM_ROUTE]
    return [np.random.Generator(np.random.PCG64(s)) for s in seq.spawn(n_uavs)]


def mtsp_stream(seed: int) -> np.random.Generator:
    """The mTSP's Generator."""
    seq = np.random.SeedSequence(seed).spawn(_N_STREAMS)[STREAM_MTSP]
    return np.random.Generator(np.random.PCG64(seq))


def gust_spawn_key(seed: int, wind_seed: int) -> tuple[int, tuple[int, ...]]:
    """``(entropy, spawn_key)`` of the gust streams for ``wind.seed`` under run seed ``seed``.

    Draw ``d`` of UAV ``j`` uses ``SeedSequence(entropy, spawn_key=(*spawn_key, d, j))``: the
    child ``j`` of the child ``d`` of the child ``wind_seed`` of :data:`STREAM_WIND` (what
    ``spawn`` would give, without spawning every sibling before it).
    """
    root = np.random.SeedSequence(seed)
    return root.entropy, (*root.spawn_key, STREAM_WIND, int(wind_seed))


def replan_spawn_key(seed: int) -> tuple[int, tuple[int, ...]]:
    """``(entropy, spawn_key)`` of the re-plan GA's streams under seed ``seed``.

    UAV ``j`` at event time ``k`` of draw ``d`` uses ``SeedSequence(entropy, spawn_key=(
    *spawn_key, d, k, j))`` (:meth:`planning.objective.replan_ga.ReplanGa.generator`): child
    :data:`STREAM_REPLAN` of the seed's sequence, then one child per draw, event time and UAV.
    """
    root = np.random.SeedSequence(seed)
    return root.entropy, (*root.spawn_key, STREAM_REPLAN)


def migration_sources(topology: str, n: int) -> list[list[int]]:
    """``sources[j]``: the islands whose migrants island ``j`` receives, in order.

    Ring: island ``i`` sends to ``(i + 1) % n``. Fully connected: every island sends to every
    other. One island: no migration.
    """
    if n < 2:
        return [[] for _ in range(n)]
    if topology == "ring":
        return [[(j - 1) % n] for j in range(n)]
    if topology == "full":
        return [[i for i in range(n) if i != j] for j in range(n)]
    raise ValueError(f"unknown topology {topology!r} (ring or full)")
