"""Compile every kernel a planning run uses, before the evaluators start: in parallel groups.

numba compiles a kernel on its first call and keeps the machine code in its on-disk cache
(one folder per content fingerprint of ``planning/``, :mod:`planning._jitcache`). Left to
themselves, the evaluator processes would all compile the same kernels at the same time on
a cold cache — minutes on two cores. Each *kernel group* (:data:`GROUPS`) calls its kernels
once on a tiny synthetic problem with the argument types of a real run (read-only scenario
arrays, a C-contiguous trajectory buffer, ...), so the cache holds them and every later
process only loads them:

``flight_second``
    The one-second unit of the still-air flight (``closed_loop._second_body``, the costliest
    kernel of all), compiled alone from the argument types the flight kernel passes it.
``flight_finish``
    The start's trim (``inputs._initial_state``) and the flight's last-sample unit
    (``closed_loop._finish_body``), on another core meanwhile.
``terrain``
    :class:`planning.world.terrain.Terrain` lookups.
``final_operators``
    The final stage's kinematic model (:mod:`planning.paths.final.kinematics`: pursuit,
    open-loop flight, the calibration's responses), the footprint rule
    (:func:`~planning.objective.information.collect_information`) and the detours' sight
    lines (:class:`~planning.paths.final.detours.DetourGraph`).
``flight_objective``
    The still-air 6-DOF flight (:func:`planning.flight.simulator.simulate`) and the objective
    (the seed and final stages' evaluations, the turn model's calibration flights).
``route_follower``
    The survey grid's route follower (:func:`planning.flight.guidance.fly_route`) and the
    state a replanned flight continues from (:func:`~planning.flight.simulator.state_after`).
``wind_second``, ``wind_finish``, ``wind``
    The same in wind and gusts (SPEC §13; only for scenarios and commands with wind): the
    two units' wind specialisations, then the flight, objective and route-follower kernels.

A group that calls another's kernels *needs* it (:attr:`Group.needs`: ``flight_objective``
and ``route_follower`` need both units) and starts once they are in the cache, so it loads
them instead of compiling them again. :func:`start_warm_up` compiles the groups a run needs
in child processes side by side, one per core (:func:`plan_lanes` schedules them; a lane
waits for what another lane compiles), while the driver solves the mTSP (which compiles
its own kernels in the driver); :func:`warm_kernels` compiles them one after the other in
the calling process. ``uavplan warmup [--wind]`` (or ``python -m planning.warmup``)
warms a machine's cache by hand.
"""

from __future__ import annotations

import os
import platform
import sys
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from multiprocessing import get_context
from pathlib import Path

import numpy as np

__all__ = ["GROUPS", "Group", "groups_for", "plan_lanes", "start_warm_up", "warm_kernels",
           "warm_lane", "warmed"]


@dataclass(frozen=True)
class Group:
    """One kernel group: what it compiles and how it is scheduled.

    Attributes
    ----------
    name : str
        The group's name; its timing key is ``f"{name}_s"``.
    warm : str
        Name of the module-level function of this module that compiles the group's kernels.
    cost_s : float
        Rough compile seconds on one free core with an empty cache (what :func:`plan_lanes`
        schedules by).
    needs : tuple of str
        Groups whose kernels this one calls: it starts after they are in the cache (in its
        own process after them, or waiting for another process's, :func:`warm_lane`), so
        it loads them instead of compiling them a second time.
    wind : bool
        Only for scenarios with wind.
    """

    name: str
    warm: str
    cost_s: float
    needs: tuple[str, ...] = ()
    wind: bool = False


#: Every kernel group, in an order that puts every group after the groups it needs (the
#: order :func:`warm_kernels` compiles them in one process). The one-second unit of flight
#: (``closed_loop._second_body``) and the last-sample unit with the start's trim
#: (``_finish_body``, ``inputs._initial_state``) compile first, side by side; what flies
#: (the objective's flights, the route follower) follows once both are in the cache.
GROUPS: tuple[Group, ...] = (
    Group("flight_second", "_warm_flight_second", 28.0),
    Group("flight_finish", "_warm_flight_finish", 33.0),
    Group("terrain", "_warm_terrain", 1.0),
    Group("final_operators", "_warm_final_operators", 12.0),
    Group("flight_objective", "_warm_flight_objective", 6.0,
          needs=("flight_second", "flight_finish")),
    Group("route_follower", "_warm_route_follower", 6.0,
          needs=("flight_second", "flight_finish")),
    Group("wind_second", "_warm_wind_second", 28.0, wind=True),
    Group("wind_finish", "_warm_wind_finish", 15.0, wind=True),
    Group("wind", "_warm_wind", 15.0, wind=True,
          needs=("flight_objective", "wind_second", "wind_finish")),
)


def groups_for(wind: bool = False) -> tuple[str, ...]:
    """Names of the groups a run compiles: every group, the wind group only with ``wind``."""
    return tuple(g.name for g in GROUPS if wind or not g.wind)


# --------------------------------------------------------------------------- the problem


@lru_cache(maxsize=1)
def _tiny_arrays():
    """The warm-up's 40 x 40-cell scenario arrays (one DR, one FR)."""
    from planning.world.arrays import ScenarioArrays

    n = 40
    heights = np.linspace(0.0, 200.0, n * n).reshape(n, n)
    dr = np.full((n, n), -1, dtype=np.int32)
    dr[5:15, 5:15] = 0
    fr = np.full((n, n), -1, dtype=np.int32)
    fr[25:35, 25:35] = 0
    return ScenarioArrays.from_grids(heights_ft=heights, cell_ft=20.0, dr_labels=dr,
                                     fr_labels=fr, name="warm-up")


@lru_cache(maxsize=1)
def _tiny():
    """``(arrays, model, task, commands, weights, evaluator)`` of a 12 s warm-up flight."""
    from planning.objective.evaluator import Evaluator, default_model
    from planning.objective.task import Commands, UavTask
    from planning.objective.weights import Weights

    arrays = _tiny_arrays()
    model = default_model(arrays)
    task = UavTask(uav_id="warm", start=(100.0, 100.0, 900.0), start_heading_rad=0.8,
                   start_airspeed_fps=70.0, final=(700.0, 700.0, 900.0), mission_time_s=12,
                   dr_order=(0,))
    commands = Commands(np.full(12, 0.8), np.full(3, 70.0), np.full(3, 900.0))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    return arrays, model, task, commands, weights, Evaluator(arrays, model)


# --------------------------------------------------------------------------- the groups


def _warm_flight_second() -> None:
    _compile_unit("second", False)


def _warm_wind_second() -> None:
    _compile_unit("second", True)


def _warm_flight_objective() -> None:
    from planning.objective.evaluator import evaluate

    arrays, model, task, commands, weights, ev = _tiny()
    ev.evaluate(task, commands, weights)
    ev.evaluate(task, commands, weights, keep_trajectory=True, keep_coverage=True)
    evaluate(arrays, task, commands, weights, model=model)


class _Captured(Exception):
    """Stops a warm-up flight at the flight kernel's call (:func:`_flight_kernel_args`)."""


def _flight_kernel_args(trim: bool = True) -> tuple:
    """The arguments the still-air flight kernel (``simulator._run``) gets in a warm-up flight.

    The evaluator's own path (:meth:`~planning.objective.evaluator.Evaluator.fly`) up to the
    kernel's call, the kernel swapped for one that records its arguments: nothing of the
    6-DOF flight compiles but the start's trim (``inputs._initial_state``), and not that
    either without ``trim`` (the trim then swapped for one that leaves the state at zero:
    the arguments' types are those of a real flight, their values are not).
    """
    from planning.flight import inputs, simulator

    _arrays, _model, task, commands, _weights, ev = _tiny()
    captured = []

    def record(*args):
        captured.append(args)
        raise _Captured

    real, real_trim = simulator._kernel, inputs._initial_state
    simulator._kernel = lambda _wind: record
    if not trim:
        inputs._initial_state = lambda *args: 0.0
    try:
        ev.fly(task, commands, copy=False)
    except _Captured:
        pass
    finally:
        simulator._kernel, inputs._initial_state = real, real_trim
    return captured[0]


def _compile_unit(unit: str, windy: bool) -> None:
    """Compile one of ``closed_loop``'s units for the types ``_run`` passes it.

    ``unit`` is ``"second"`` (``_second_body``, through ``_fly_second``) or ``"finish"``
    (``_finish_body``, through ``_finish``). ``x`` and ``wind`` are copies of the kernel's
    arguments, ``chi_c`` a float64 and ``v_c``, ``h_c`` elements of the command arrays,
    ``windy`` the literal of the still-air or the wind kernel, ``sample_every`` an int64, the
    clock and the eight work arrays fresh float64 vectors (``closed_loop._workspace``).
    Should these types drift from the kernel's, the flight compiles its own unit: slower,
    never wrong.
    """
    from numba import typeof, types
    from numba.np.numpy_support import from_dtype

    from planning.flight import closed_loop

    (x0, _chi, v_cmd, h_cmd, p, ap, schedule, wind0, noise, heights, cell_ft, n_sub, _every,
     method, out) = _flight_kernel_args(trim=unit == "finish" and not windy)
    vec = types.Array(types.float64, 1, "C")
    head = (typeof(x0.copy()), types.float64, from_dtype(v_cmd.dtype),
            from_dtype(h_cmd.dtype), typeof(p), typeof(ap), typeof(schedule),
            typeof(wind0.copy()), types.literal(windy), typeof(noise))
    every = types.int64
    buffers = (typeof(out), vec, types.UniTuple(vec, 8))  # out, clock, work
    if unit == "second":
        closed_loop._second_body.compile((*head, typeof(heights), typeof(cell_ft),
                                          typeof(n_sub), every, typeof(method), *buffers))
    else:
        closed_loop._finish_body.compile((*head, typeof(n_sub), every, *buffers))


def _warm_flight_finish() -> None:
    _compile_unit("finish", False)


def _warm_wind_finish() -> None:
    _compile_unit("finish", True)


def _warm_terrain() -> None:
    from planning.world.terrain import Terrain

    arrays = _tiny_arrays()
    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    terrain.height_at(np.array([10.0, 500.0]), np.array([30.0, 200.0]))
    terrain.height_at(10.0, 30.0)


def _warm_final_operators() -> None:
    from planning.objective.information import collect_information
    from planning.paths.final.detours import _sight_lines
    from planning.paths.final.kinematics import KinState, TurnModel, _response, fly, steer

    arrays = _tiny_arrays()
    turn = TurnModel(np.array([60.0, 80.0]), np.array([0.8, 0.7]), np.array([0.2, 0.18]),
                     np.array([0.5, 0.6]), speed_gain=0.5, accel_fps2=3.0, climb_fps=10.0)
    start = KinState(0.0, 0.0, 0.0, 0.0, 70.0)
    st = steer(turn, start, [[0.0, 0.0], [500.0, 500.0]], 70.0, 5)
    fly(turn, start, st.headings, np.full(st.seconds, 70.0))
    # the turn model's calibration (calibrate_turn_model: the driver, once per run)
    _response((0.8, 0.2, 0.5), np.full(8, 0.3), 70.0, 8)
    track = np.linspace(100.0, 300.0, 5, dtype=np.float32)
    collect_information(arrays, track, track, np.full(5, 400.0), np.zeros(5))
    # the detours' sight lines, over a mask of the process's own and one shared read-only
    mask = np.zeros((4, 4), dtype=np.bool_)
    shared = mask.copy()
    shared.flags.writeable = False
    for m in (mask, shared):
        _sight_lines(0.0, 0.0, np.ones((1, 2)), np.array([2]), m, 20.0)


def _fly_routes(mean) -> None:
    """The route follower from the start and from :func:`state_after`, in ``mean`` wind.

    The survey grid flies routes from the start; the information operators of the final
    stage (:mod:`planning.paths.final.operators.replan`) continue a parent's flight from its
    state at a second (``state_after``) in every island process.
    """
    from planning.flight.guidance import Route, fly_route
    from planning.flight.simulator import state_after

    arrays, model = _tiny()[:2]
    route = Route(np.array([[100.0, 100.0], [600.0, 600.0]]), np.array([np.nan]),
                  np.array([900.0]), np.array([np.nan]), arrive_s=10.0)
    state = state_after(model, east_ft=100.0, north_ft=100.0, alt_ft=900.0,
                        heading_rad=0.8, airspeed_fps=70.0, heading_cmd_rad=np.full(12, 0.8),
                        airspeed_cmd_fps=np.full(3, 70.0), alt_cmd_ft=np.full(3, 900.0),
                        t_s=5, wind=mean)
    for start in (None, state):
        fly_route(model, route, east_ft=100.0, north_ft=100.0, alt_ft=900.0,
                  heading_rad=0.8, airspeed_fps=70.0, duration_s=12,
                  heights_ft=arrays.heights_ft, cell_ft=arrays.cell_ft,
                  loiter_radius_ft=500.0, alt_floor_ft=np.full(3, 850.0), state=start,
                  t0_s=0 if start is None else 5, wind=mean)


def _warm_route_follower() -> None:
    _fly_routes(None)


def _warm_wind() -> None:
    from planning.flight.wind import Wind

    _arrays, _model, task, commands, weights, ev = _tiny()
    gusty = Wind(5.0, -3.0, "light")
    noise = gusty.noise(np.random.default_rng(0), 12, 20)
    ev.evaluate_flight(task, commands, weights, wind=gusty, gust_noise=noise)
    ev.evaluate_flight(task, commands, weights, keep_trajectory=True, keep_coverage=True,
                       wind=gusty.mean())
    _fly_routes(Wind(5.0, -3.0, "none"))


# --------------------------------------------------------------------------- scheduling


def _group(name: str) -> Group:
    for g in GROUPS:
        if g.name == name:
            return g
    raise ValueError(f"unknown kernel group {name!r} (one of {', '.join(groups_for(True))})")


def warm_lane(names, elsewhere=(), wait_s: float = 300.0) -> dict[str, float]:
    """Compile (or load) the groups ``names`` one after the other here; seconds per group.

    A group whose needs (:attr:`Group.needs`) are among ``elsewhere`` (groups another
    process of the same warm-up compiles) first waits until their markers are in the cache
    (:func:`warmed`), at most ``wait_s`` seconds in all; after that, or if that process
    failed, it compiles what it calls itself (slower, never wrong). The wait counts in the
    group's seconds.

    Parameters
    ----------
    names : sequence of str
        Group names (:data:`GROUPS`).
    elsewhere : sequence of str
        Groups other processes compile in this warm-up.
    wait_s : float
        The longest wait for them.

    Returns
    -------
    dict
        ``{f"{name}_s": seconds}`` in the order run.
    """
    out = {}
    deadline = time.monotonic() + wait_s
    for name in names:
        t0 = time.perf_counter()
        waits = [d for d in _group(name).needs if d in elsewhere]
        while waits and len(warmed(waits)) < len(waits) and time.monotonic() < deadline:
            time.sleep(0.2)
        globals()[_group(name).warm]()
        out[f"{name}_s"] = time.perf_counter() - t0
        _mark_warmed(name)
    return out


def _marker(name: str) -> Path:
    """The file that says group ``name`` is in this cache folder, for this numba and machine.

    Under the fingerprint's folder (:func:`planning._jitcache.fingerprint`: the kernels'
    sources), named with numba's version, the Python version and the machine type, none of
    which the fingerprint covers.
    """
    import numba

    from planning._jitcache import cache_root, fingerprint

    tag = (f"{name}-numba{numba.__version__}-py{sys.version_info[0]}{sys.version_info[1]}-"
           f"{platform.machine()}")
    return cache_root() / "numba" / fingerprint() / "warmed" / tag


def _mark_warmed(name: str) -> None:
    try:
        path = _marker(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.touch()
    except OSError:  # a read-only cache: the next run warms up again (slower, never wrong)
        pass


def warmed(names) -> tuple[str, ...]:
    """Those of the groups ``names`` a warm-up already compiled into this cache folder.

    A group's kernels are in numba's cache once one warm-up of it finished here
    (:func:`warm_lane` marks it); a run skips those groups, so a second run starts no
    warm-up process at all. If the cache was emptied by hand, numba compiles a kernel on
    its first call instead (slower, never wrong).
    """
    return tuple(n for n in names if _marker(n).is_file())


def plan_lanes(names, workers: int) -> list[list[str]]:
    """Split the groups ``names`` into at most ``workers`` lanes, one child process each.

    List scheduling on the estimated costs (:attr:`Group.cost_s`): while groups are left,
    of those whose needs (:attr:`Group.needs`, among ``names``) are placed, the one heading
    the costliest chain of groups that need it goes to the lane where it starts first — when
    that lane is free and, for needs on other lanes, when they are estimated done (the lane
    waits for them, :func:`warm_lane`).

    Parameters
    ----------
    names : sequence of str
        Group names (:data:`GROUPS`); a need not among them is taken as done.
    workers : int
        Processes available (at least 1).

    Returns
    -------
    list of list of str
        Non-empty lanes, each in the order it runs; every name in exactly one.
    """
    asked = set(names)
    for n in asked:
        _group(n)
    names = [n for n in groups_for(True) if n in asked]
    needs = {n: [d for d in _group(n).needs if d in asked] for n in names}
    chain: dict[str, float] = {}  # the group's cost and the costliest chain needing it
    for n in reversed(names):
        chain[n] = _group(n).cost_s + max(
            (chain[m] for m in names if n in needs[m]), default=0.0)
    lanes: list[list[str]] = [[] for _ in range(max(1, min(workers, len(names))))]
    free = [0.0] * len(lanes)
    done_at: dict[str, float] = {}
    left = list(names)
    while left:
        ready = [n for n in left if all(d in done_at for d in needs[n])]
        n = max(ready, key=lambda m: chain[m])  # the first of equals, in GROUPS order
        after = max((done_at[d] for d in needs[n]), default=0.0)
        starts = [max(f, after) for f in free]
        i = starts.index(min(starts))
        lanes[i].append(n)
        free[i] = done_at[n] = starts[i] + _group(n).cost_s
        left.remove(n)
    return [lane for lane in lanes if lane]


def _summary(groups: dict[str, float], total_s: float) -> dict[str, float]:
    return {**groups, "total_s": total_s, "compile_cpu_s": float(sum(groups.values()))}


def warm_kernels(wind: bool = False, groups=None) -> dict[str, float]:
    """Compile (or load) the kernel groups a run needs in this process; seconds per group.

    Parameters
    ----------
    wind : bool
        Also the ``wind`` group (scenarios with wind).
    groups : sequence of str, optional
        These groups instead (:data:`GROUPS`).

    Returns
    -------
    dict
        ``{"flight_objective_s": ..., "terrain_s": ..., "final_operators_s": ...,
        "route_follower_s": ..., "total_s": ..., "compile_cpu_s": ...}`` (and ``"wind_s"``
        with ``wind``); here ``compile_cpu_s`` equals ``total_s`` up to the bookkeeping.
    """
    t0 = time.perf_counter()
    timings = warm_lane(groups_for(wind) if groups is None else groups)
    return _summary(timings, time.perf_counter() - t0)


def warm_up_workers(workers: int | None = None) -> int:
    """Processes for the warm-up: ``workers`` (e.g. the run's ``--cpus``), at most the cores."""
    cores = os.cpu_count() or 1
    return max(1, min(workers or cores, cores))


def start_warm_up(wind: bool = False, workers: int | None = None, groups=None, *,
                  skip_warmed: bool = False) -> Future:
    """Compile the groups a run needs in child processes side by side; one future for all.

    The groups (:func:`groups_for`, or ``groups``) are split into lanes (:func:`plan_lanes`),
    one ``spawn``-ed process each (no state shared with a driver that may start Ray later);
    each lane's executor shuts down when its work is done. With ``skip_warmed`` the groups
    already in the cache (:func:`warmed`) are left out: with all of them there, no process
    starts and the future is resolved already (``warmed`` lists them).

    Parameters
    ----------
    wind : bool
        Also the ``wind`` group.
    workers : int, optional
        Processes (default and at most :func:`os.cpu_count`).
    groups : sequence of str, optional
        These groups instead.

    Returns
    -------
    concurrent.futures.Future
        Resolves to :func:`warm_kernels`' dict: each group's seconds (in its process),
        ``total_s`` (wall seconds from the start until the last lane finished) and
        ``compile_cpu_s`` (the groups' seconds summed); it raises what a lane raised. With
        ``skip_warmed``, also ``warmed``: the groups skipped.
    """
    t0 = time.perf_counter()
    names = groups_for(wind) if groups is None else tuple(groups)
    skipped = warmed(names) if skip_warmed else ()
    extra = {"warmed": list(skipped)} if skip_warmed else {}
    names = tuple(n for n in names if n not in skipped)
    done: Future = Future()
    done.set_running_or_notify_cancel()
    if not names:
        done.set_result({**_summary({}, time.perf_counter() - t0), **extra})
        return done
    lanes = plan_lanes(names, warm_up_workers(workers))
    results: list[dict | None] = [None] * len(lanes)
    lock = threading.Lock()
    pending = [len(lanes)]

    def finished(i: int, f: Future) -> None:
        with lock:
            if done.done():
                return
            if f.exception() is not None:
                done.set_exception(f.exception())
                return
            results[i] = f.result()
            pending[0] -= 1
            if pending[0]:
                return
        merged = {}
        for lane in results:
            merged.update(lane)
        order = groups_for(True)
        merged = dict(sorted(merged.items(), key=lambda kv: order.index(kv[0][:-2])))
        done.set_result({**_summary(merged, time.perf_counter() - t0), **extra})

    for i, lane in enumerate(lanes):
        pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
        elsewhere = [n for other in lanes if other is not lane for n in other]
        future = pool.submit(warm_lane, lane, elsewhere)
        future.add_done_callback(lambda _f, p=pool: p.shutdown(wait=False))
        future.add_done_callback(lambda f, i=i: finished(i, f))
    return done


def format_timings(timings: dict[str, float]) -> str:
    """One line per group (``name  seconds``), then the wall and the summed compile seconds."""
    groups = [(k[:-2], v) for k, v in timings.items() if k not in ("total_s", "compile_cpu_s")]
    width = max(len(n) for n, _ in groups) if groups else 0
    lines = [f"{n:<{width}}  {v:7.1f} s" for n, v in groups]
    lines.append(f"{'wall':<{width}}  {timings['total_s']:7.1f} s")
    lines.append(f"{'compile':<{width}}  {timings['compile_cpu_s']:7.1f} s (groups summed)")
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    print(format_timings(start_warm_up(wind="--wind" in sys.argv[1:]).result()))
