"""``uavplan bench sim``: speed and accuracy of the closed-loop flight simulator.

Flies one mission (default 1800 s) with a realistic command schedule — turns, climbs and
speed changes from :func:`planning.simulate.manoeuvre_commands` — and reports, as one JSON
object:

- ``mission_ms``: median wall time of the whole :func:`planning.simulate.simulate` call on one
  core after warm-up (validation, trim, integration and sampling included); ``mission_cpu_ms``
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
  not Python against numba).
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
        Also run the accuracy check and the solve_ivp race (tens of seconds).
    python_race : bool, optional
        Time solve_ivp with the plain-Python derivative (``speedup_vs_solve_ivp``).

    Returns
    -------
    dict
        JSON-serialisable results (keys described in the module docstring).
    """
    from planning import simulate as sim
    from planning.autopilot import closed_loop_model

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
        "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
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
    # Race: loosest RK45 tolerance that meets the bound (searched with the compiled
    # derivative, whose arithmetic is the plain-Python one's), then timed both ways.
    sim.simulate_reference(model, **{**ic, "heading_cmd_rad": chi[:5],
                                     "airspeed_cmd_fps": v[:1], "alt_cmd_ft": a[:1]},
                           method="RK45", rtol=1e-3, python=False)  # warm-up
    chosen = None
    tried = []
    for rtol in _RTOLS:
        t0 = time.perf_counter()
        tr = sim.simulate_reference(model, **ic, sample_dt_s=1.0, method="RK45", rtol=rtol,
                                    atol=rtol * _ATOL_FACTOR, python=False)
        el = time.perf_counter() - t0
        err = _max_err(tr, ref) if not tr.diverged else float("inf")
        tried.append({"rtol": rtol, "max_error_ft": err, "wall_s": el})
        if err <= ACCURACY_BOUND_FT:
            chosen = (rtol, el, err)
            break
    out["solve_ivp_tried"] = tried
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
        sim.simulate_reference(model, **ic, sample_dt_s=1.0, method="RK45", rtol=rtol,
                               atol=rtol * _ATOL_FACTOR, python=True)
        el_py = time.perf_counter() - t0
        out["solve_ivp_s"] = el_py
        out["speedup_vs_solve_ivp"] = el_py / mission_s
    else:
        out["speedup_vs_solve_ivp"] = None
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
