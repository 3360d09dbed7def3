"""Compile every kernel a planning run uses, once, before the evaluators start.

numba compiles a kernel on its first call and keeps the machine code in its on-disk cache
(one folder per content fingerprint of ``planning/``, :mod:`planning._jitcache`). Left to
themselves, the evaluator processes would all compile the same kernels at the same time on
a cold cache — minutes on two cores. :func:`warm_kernels` calls each kernel once on a tiny
synthetic problem with the argument types of a real run (read-only scenario arrays, a
C-contiguous trajectory buffer, ...), so the cache holds them and every later process only
loads them. :func:`start_warm_up` does it in a child process, so a driver can compile the
flight and objective kernels while it solves the mTSP (which compiles its own kernels in
the driver).

Run ``python -m planning.warmup`` to warm a machine's cache by hand.
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

__all__ = ["start_warm_up", "warm_kernels"]


def _tiny_arrays():
    from planning.world.arrays import ScenarioArrays

    n = 40
    heights = np.linspace(0.0, 200.0, n * n).reshape(n, n)
    dr = np.full((n, n), -1, dtype=np.int32)
    dr[5:15, 5:15] = 0
    fr = np.full((n, n), -1, dtype=np.int32)
    fr[25:35, 25:35] = 0
    return ScenarioArrays.from_grids(heights_ft=heights, cell_ft=20.0, dr_labels=dr,
                                     fr_labels=fr, name="warm-up")


def warm_kernels(wind: bool = False) -> dict[str, float]:
    """Compile (or load) the flight, objective, terrain and final-stage kernels; seconds per group.

    The final stage's operators use the kinematic model's pursuit
    (:mod:`planning.paths.final.kinematics`) and the footprint rule
    (:func:`~planning.objective.information.collect_information`) in the island processes.

    Parameters
    ----------
    wind : bool
        Also the flight kernel in wind and gusts (SPEC §13; compiled only for scenarios that
        need it: still air has a kernel of its own).

    Returns
    -------
    dict
        ``{"flight_objective_s": ..., "terrain_s": ..., "final_operators_s": ...,
        "total_s": ...}`` (and ``"wind_s"`` with ``wind``).
    """
    from planning.objective.evaluator import Evaluator, default_model, evaluate
    from planning.objective.task import Commands, UavTask
    from planning.objective.weights import Weights
    from planning.world.terrain import Terrain

    t0 = time.perf_counter()
    arrays = _tiny_arrays()
    model = default_model(arrays)
    task = UavTask(uav_id="warm", start=(100.0, 100.0, 900.0), start_heading_rad=0.8,
                   start_airspeed_fps=70.0, final=(700.0, 700.0, 900.0), mission_time_s=12,
                   dr_order=(0,))
    commands = Commands(np.full(12, 0.8), np.full(3, 70.0), np.full(3, 900.0))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    ev = Evaluator(arrays, model)
    ev.evaluate(task, commands, weights)
    ev.evaluate(task, commands, weights, keep_trajectory=True, keep_coverage=True)
    evaluate(arrays, task, commands, weights, model=model)
    t_wind = time.perf_counter()
    if wind:
        from planning.flight.wind import Wind

        gusty = Wind(5.0, -3.0, "light")
        noise = gusty.noise(np.random.default_rng(0), 12, 20)
        ev.evaluate_flight(task, commands, weights, wind=gusty, gust_noise=noise)
        ev.evaluate_flight(task, commands, weights, keep_trajectory=True, keep_coverage=True,
                           wind=gusty.mean())
    t1 = time.perf_counter()
    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    terrain.height_at(np.array([10.0, 500.0]), np.array([30.0, 200.0]))
    terrain.height_at(10.0, 30.0)
    t2 = time.perf_counter()
    _warm_final_operators(arrays)
    t3 = time.perf_counter()
    _warm_route_follower(model, arrays, wind)
    t4 = time.perf_counter()
    out = {"flight_objective_s": t1 - t0, "terrain_s": t2 - t1, "final_operators_s": t3 - t2,
           "route_follower_s": t4 - t3, "total_s": t4 - t0}
    if wind:
        out["wind_s"] = t1 - t_wind
    return out


def _warm_route_follower(model, arrays, wind: bool) -> None:
    """The 6-DOF route follower and the state it continues from (:func:`state_after`).

    The survey grid flies routes from the start; the information operators of the final
    stage (:mod:`planning.paths.final.operators.replan`) continue a parent's flight from its
    state at a second (``state_after``) in every island process, so both kernels — still air,
    and in a mean wind for scenarios with one — must be in the cache before the islands start.
    """
    from planning.flight.guidance import Route, fly_route
    from planning.flight.simulator import state_after
    from planning.flight.wind import Wind

    route = Route(np.array([[100.0, 100.0], [600.0, 600.0]]), np.array([np.nan]),
                  np.array([900.0]), np.array([np.nan]), arrive_s=10.0)
    for mean in (None, Wind(5.0, -3.0, "none")) if wind else (None,):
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


def _warm_final_operators(arrays) -> None:
    from planning.objective.information import collect_information
    from planning.paths.final.kinematics import KinState, TurnModel, fly, steer

    turn = TurnModel(np.array([60.0, 80.0]), np.array([0.8, 0.7]), np.array([0.2, 0.18]),
                     np.array([0.5, 0.6]), speed_gain=0.5, accel_fps2=3.0, climb_fps=10.0)
    start = KinState(0.0, 0.0, 0.0, 0.0, 70.0)
    st = steer(turn, start, [[0.0, 0.0], [500.0, 500.0]], 70.0, 5)
    fly(turn, start, st.headings, np.full(st.seconds, 70.0))
    track = np.linspace(100.0, 300.0, 5, dtype=np.float32)
    collect_information(arrays, track, track, np.full(5, 400.0), np.zeros(5))


def start_warm_up(wind: bool = False) -> Future:
    """Run :func:`warm_kernels` (``wind`` as there) in a fresh child process; its future.

    The child is a ``spawn``-ed process (no state shared with a driver that may start Ray
    later); its executor shuts down when the work is done.
    """
    pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
    future = pool.submit(warm_kernels, wind)
    future.add_done_callback(lambda _f: pool.shutdown(wait=False))
    return future


if __name__ == "__main__":
    import json

    print(json.dumps(warm_kernels()))
