"""``uavplan bench sim``: speed and accuracy of the closed-loop flight simulator.

Flies one mission (default 1800 s) with a realistic command schedule — turns, climbs and
speed changes from :func:`planning.flight.simulator.manoeuvre_commands` — and reports, as one JSON
object:

- ``mission_ms``: median wall time of the whole :func:`planning.flight.simulator.simulate` call
  on one core after warm-up (validation, trim, integration and sampling included);
  ``mission_cpu_ms``
  the same in process CPU time (less sensitive to other load on the machine);
- ``sim_seconds_per_second``: simulated seconds per wall second;
- ``compile_s``: wall time of the first call (numba compilation, or loading numba's on-disk
  cache when it is warm — ``numba_cache`` says which was likely);
- ``dt_s``, ``method``, ``autopilot_hz``: the fixed step, the integrator and the rate of the
  sampled-data (digital) autopilot, which is the step rate;
- ``max_error_ft``: the kernel's maximum 3-D position deviation from a ``solve_ivp`` reference
  (DOP853, rtol 1e-9) of the same sampled-data closed loop (one ``solve_ivp`` call per control
  step, the autopilot's outputs held), sampled every 1 s;
- ``speedup_vs_solve_ivp``: the race against ``solve_ivp`` RK45 on the identical model and
  commands, per control step, at the loosest tolerance (rtol from 1e-1 down by
  factors of ~3, ``atol = rtol * 1e-2`` in SI units) that still meets the same 1 ft bound,
  timed in this run. As for the reference of the issue, the derivative and control law run as
  plain Python; ``speedup_vs_solve_ivp_numba_rhs`` repeats the race with solve_ivp calling the
  numba-compiled derivative instead (the strongest competitor: it measures the integrators,
  not Python against numba). ``solve_ivp_tried`` lists every tolerance tried (rtol, error,
  wall time with the numba derivative);
- the one-call race, without the per-call overhead of the race above (36,000 ``solve_ivp``
  calls for 1800 s): the same mission flown as a *continuous-time* closed loop, the control
  law inside the right-hand side, in one ``solve_ivp`` call over the whole mission
  (:func:`planning.flight.simulator.simulate_reference_continuous`). This is not the kernel's
  20 Hz sampled-data loop, so it is a speed reference only, with its own accuracy reference:
  ``continuous_reference_s`` is the wall time of that loop under DOP853 (rtol 1e-9, numba
  derivative) and ``continuous_vs_kernel_ft`` its maximum 3-D position difference from the
  kernel at 1 s samples (the sampled-data effect; informational, no bound).
  ``solve_ivp_one_call_rtol`` is the loosest rtol (same list, ``atol = rtol * 1e-2``) at which
  RK45 in one call stays within the 1 ft bound of that DOP853 run
  (``solve_ivp_one_call_error_ft``; every try in ``solve_ivp_one_call_tried``);
  ``solve_ivp_one_call_s`` and ``speedup_vs_solve_ivp_one_call`` time it with the plain-Python
  derivative, ``solve_ivp_one_call_numba_rhs_s`` and
  ``speedup_vs_solve_ivp_one_call_numba_rhs`` with the numba one (wall time over
  ``mission_ms``).

Without the race (``--no-race``) only the kernel's own keys are reported; with
``--no-python-race`` the plain-Python timings of both races are skipped and
``speedup_vs_solve_ivp`` and ``speedup_vs_solve_ivp_one_call`` are null.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Sequence

import numpy as np

from benchmarks.machine import load_average

__all__ = ["main", "run"]

ACCURACY_BOUND_FT = 1.0
_RTOLS = (1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6)
_ATOL_FACTOR = 1e-2  # atol = rtol * this, in SI units (m, m/s, rad, rad/s)


def _max_err(a, b) -> float:
    n = min(len(a), len(b))
    d = np.sqrt(
        (a["east_ft"][:n] - b["east_ft"][:n]) ** 2
        + (a["north_ft"][:n] - b["north_ft"][:n]) ** 2
        + (a["alt_ft"][:n] - b["alt_ft"][:n]) ** 2
    )
    return float(d.max()) if len(a) == len(b) else float("inf")


def _first_seconds(ic: dict, n: int) -> dict:
    """The mission keywords ``ic`` cut to its first ``n`` seconds (``n`` a multiple of 5)."""
    return {**ic, "heading_cmd_rad": ic["heading_cmd_rad"][:n],
            "airspeed_cmd_fps": ic["airspeed_cmd_fps"][:n // 5],
            "alt_cmd_ft": ic["alt_cmd_ft"][:n // 5]}


def _loosest_rtol(fly, ref) -> tuple[tuple[float, float, float] | None, list[dict]]:
    """Search :data:`_RTOLS` for the loosest tolerance whose flight meets the 1 ft bound.

    Parameters
    ----------
    fly : callable
        ``fly(rtol) -> Trajectory`` (1 s samples, ``atol = rtol * _ATOL_FACTOR``).
    ref : Trajectory
        Accuracy reference at the same samples.

    Returns
    -------
    chosen : tuple of float or None
        ``(rtol, wall_s, max_error_ft)`` of the first tolerance within
        :data:`ACCURACY_BOUND_FT`, or None if none is.
    tried : list of dict
        One ``{"rtol", "max_error_ft", "wall_s"}`` per tolerance tried.
    """
    tried = []
    for rtol in _RTOLS:
        t0 = time.perf_counter()
        tr = fly(rtol)
        el = time.perf_counter() - t0
        err = _max_err(tr, ref) if not tr.diverged else float("inf")
        tried.append({"rtol": rtol, "max_error_ft": err, "wall_s": el})
        if err <= ACCURACY_BOUND_FT:
            return (rtol, el, err), tried
    return None, tried


def _race_per_step(sim, model, ic: dict, ref, mission_s: float, python_race: bool) -> dict:
    """RK45 on the sampled-data loop, one ``solve_ivp`` call per control step.

    The loosest tolerance meeting the bound against ``ref`` is searched with the compiled
    derivative (whose arithmetic is the plain-Python one's), then timed both ways. Returns the
    ``solve_ivp_*`` and ``speedup_vs_solve_ivp*`` keys.
    """
    sim.simulate_reference(model, **_first_seconds(ic, 5), method="RK45", rtol=1e-3,
                           python=False)  # warm-up

    def fly(rtol, python=False):
        return sim.simulate_reference(model, **ic, sample_dt_s=1.0, method="RK45", rtol=rtol,
                                      atol=rtol * _ATOL_FACTOR, python=python)

    chosen, tried = _loosest_rtol(fly, ref)
    out: dict = {"solve_ivp_tried": tried}
    if chosen is None:
        out["speedup_vs_solve_ivp"] = None
        return out
    rtol, el, err = chosen
    out["solve_ivp_method"] = "RK45"
    out["solve_ivp_rtol"] = rtol
    out["solve_ivp_atol"] = rtol * _ATOL_FACTOR
    out["solve_ivp_error_ft"] = err
    out["solve_ivp_numba_rhs_s"] = el
    out["speedup_vs_solve_ivp_numba_rhs"] = el / mission_s
    if python_race:
        t0 = time.perf_counter()
        fly(rtol, python=True)
        el_py = time.perf_counter() - t0
        out["solve_ivp_s"] = el_py
        out["speedup_vs_solve_ivp"] = el_py / mission_s
    else:
        out["speedup_vs_solve_ivp"] = None
    return out


def _race_one_call(sim, model, ic: dict, kernel, mission_s: float, python_race: bool) -> dict:
    """RK45 on the continuous closed loop, one ``solve_ivp`` call for the whole mission.

    Its accuracy reference is the same continuous loop under DOP853 (rtol 1e-9, compiled
    derivative), compared with the ``kernel`` trajectory (1 s samples) for information. The
    loosest RK45 tolerance within the bound is searched with the compiled derivative, then
    timed with the plain-Python one. Returns the ``continuous_*``, ``solve_ivp_one_call_*``
    and ``speedup_vs_solve_ivp_one_call*`` keys.
    """
    sim.simulate_reference_continuous(model, **_first_seconds(ic, 5), method="RK45", rtol=1e-3,
                                      python=False)  # warm-up (numba compiles the derivative)
    t0 = time.perf_counter()
    ref = sim.simulate_reference_continuous(model, **ic, sample_dt_s=1.0, method="DOP853",
                                            rtol=1e-9, python=False)
    out: dict = {"continuous_reference_s": time.perf_counter() - t0,
                 "continuous_vs_kernel_ft": _max_err(kernel, ref)}

    def fly(rtol, python=False):
        return sim.simulate_reference_continuous(model, **ic, sample_dt_s=1.0, method="RK45",
                                                 rtol=rtol, atol=rtol * _ATOL_FACTOR,
                                                 python=python)

    chosen, tried = _loosest_rtol(fly, ref)
    out["solve_ivp_one_call_tried"] = tried
    out["speedup_vs_solve_ivp_one_call"] = None
    out["speedup_vs_solve_ivp_one_call_numba_rhs"] = None
    if chosen is None:
        return out
    rtol, el, err = chosen
    out["solve_ivp_one_call_rtol"] = rtol
    out["solve_ivp_one_call_error_ft"] = err
    out["solve_ivp_one_call_numba_rhs_s"] = el
    out["speedup_vs_solve_ivp_one_call_numba_rhs"] = el / mission_s
    if python_race:
        t0 = time.perf_counter()
        fly(rtol, python=True)
        el_py = time.perf_counter() - t0
        out["solve_ivp_one_call_s"] = el_py
        out["speedup_vs_solve_ivp_one_call"] = el_py / mission_s
    return out


def run(
    duration_s: int = 1800, *, seed: int = 1, repeats: int = 9, sample_dt_s: float = 0.1,
    aircraft: str = "aerosonde", race: bool = True, python_race: bool = True,
) -> dict:
    """Run the simulator benchmark.

    Parameters
    ----------
    duration_s : int, optional
        Mission length in seconds.
    seed : int, optional
        Seed of the command schedule.
    repeats : int, optional
        Timed repetitions after warm-up (median reported).
    sample_dt_s : float, optional
        Output sampling of the timed runs.
    aircraft : str, optional
        Aircraft name or file.
    race : bool, optional
        Also run the accuracy check and the two solve_ivp races (tens of seconds).
    python_race : bool, optional
        Time solve_ivp with the plain-Python derivative in both races
        (``speedup_vs_solve_ivp``, ``speedup_vs_solve_ivp_one_call``).

    Returns
    -------
    dict
        JSON-serialisable results (keys described in the module docstring).
    """
    from planning.flight import simulator as sim
    from planning.flight.autopilot import closed_loop_model

    t0 = time.perf_counter()
    model = closed_loop_model(aircraft)
    model_s = time.perf_counter() - t0
    chi, v, a = sim.manoeuvre_commands(duration_s, seed=seed)
    ic = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=float(chi[0]),
              airspeed_fps=float(v[0]), heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a)
    t0 = time.perf_counter()
    traj = sim.simulate(model, **ic, sample_dt_s=sample_dt_s)
    compile_s = time.perf_counter() - t0
    walls, cpus = [], []
    for _ in range(max(1, repeats)):
        w0, c0 = time.perf_counter(), time.process_time()
        traj = sim.simulate(model, **ic, sample_dt_s=sample_dt_s)
        cpus.append(time.process_time() - c0)
        walls.append(time.perf_counter() - w0)
    mission_s = statistics.median(walls)
    out: dict = {
        "benchmark": "sim",
        "aircraft": model.params.name,
        "duration_s": duration_s,
        "seed": seed,
        "method": sim.DEFAULT_METHOD,
        "dt_s": 1.0 / sim.DEFAULT_STEPS_PER_SECOND,
        "autopilot_hz": sim.DEFAULT_STEPS_PER_SECOND,
        "sample_dt_s": sample_dt_s,
        "n_samples": len(traj),
        "status": traj.status,
        "mission_ms": mission_s * 1e3,
        "mission_ms_min": min(walls) * 1e3,
        "mission_cpu_ms": statistics.median(cpus) * 1e3,
        "sim_seconds_per_second": duration_s / mission_s,
        "compile_s": compile_s,
        "numba_cache": "warm" if compile_s < 2.0 else "cold",
        "model_load_s": model_s,
        "envelope_fps": list(model.envelope_fps),
        "energy_ft_lbf": traj.energy_ft_lbf,
        "accuracy_bound_ft": ACCURACY_BOUND_FT,
        "cpu_count": os.cpu_count(),
        "load_avg_1min": load_average(),
    }
    if not race:
        return out
    # Accuracy of the kernel against the tight reference (1 s samples).
    t0 = time.perf_counter()
    ref = sim.simulate_reference(model, **ic, sample_dt_s=1.0, method="DOP853", rtol=1e-9,
                                 python=False)
    out["reference_s"] = time.perf_counter() - t0
    mine = sim.simulate(model, **ic, sample_dt_s=1.0)
    out["max_error_ft"] = _max_err(mine, ref)
    out.update(_race_per_step(sim, model, ic, ref, mission_s, python_race))
    out.update(_race_one_call(sim, model, ic, mine, mission_s, python_race))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry: print the benchmark result as one JSON object.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status (0).
    """
    ap = argparse.ArgumentParser(prog="uavplan bench sim", description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=int, default=1800, help="mission seconds (1800)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--sample-dt", type=float, default=0.1)
    ap.add_argument("--aircraft", default="aerosonde")
    ap.add_argument("--no-race", action="store_true", help="skip accuracy check and race")
    ap.add_argument("--no-python-race", action="store_true",
                    help="skip the (slower) race with the plain-Python derivative")
    args = ap.parse_args(argv)
    res = run(args.duration, seed=args.seed, repeats=args.repeats, sample_dt_s=args.sample_dt,
              aircraft=args.aircraft, race=not args.no_race,
              python_race=not args.no_python_race)
    json.dump(res, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
