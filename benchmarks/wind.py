"""``uavplan bench wind {zero,psd,cost,drift,robustness,reference}``: wind's figures (SPEC §13).

Each prints one JSON object.

``zero``
    Zero wind gives today's tables bit for bit: a whole ``uavplan run`` (default
    ``scenarios/tiny.yaml --budget quick``) with the code of ``--baseline`` (a git revision,
    extracted with ``git archive`` and run from there, or ``--baseline-run DIR``, a run it
    made) and with this code (or ``--run DIR``), every table compared column by column:
    ``equal`` for the columns both have (``wall_s`` aside: wall-clock time), and the columns
    wind added checked for what still air means (no wind, the air course is the course, the
    ground speed finite). ``bit_for_bit`` is the verdict.
``psd``
    The Dryden gusts' sample PSDs against the model's: long gust series from the kernels the
    simulator runs (:func:`planning.flight.dryden.dryden_series`) at several heights and both
    levels; Welch PSDs averaged over independent series, compared in ten log-spaced bands
    over the decade ``[V/L, 10 V/L]`` of each axis: ``max_band_error`` is the largest
    ``|sample / model - 1|`` of a band's mean (target 0.10).
``cost``
    The cost of one evaluation (fly 1800 s + objective, the path of ``uavplan bench eval``)
    in still air, in a mean wind, and in that wind with gusts (the white noise drawn per
    evaluation, as ``uavplan robustness`` does), timed interleaved in this run;
    ``gust_over_still`` is the headline ratio (target <= 1.3).
``drift``
    A constant wind moves an uncommanded glide by wind × t: the same air-relative start and
    fixed inputs (throttle cut, surfaces at trim) flown for 60 s in still air and in a mean
    wind; ``max_error_ft`` is the largest distance between the windy track and the still
    one moved by wind × t (target 1 ft).
``robustness``
    On paper-s1 with 20 ft/s from the west: the plan made for the wind
    (``scenarios/paper-s1-wind.yaml``) and the plan made for still air
    (``scenarios/paper-s1.yaml``) flown in that wind, each re-flown under ``--draws`` light
    gust realisations (``uavplan robustness``); both plans made with ``--budget quick``
    unless ``--wind-run``/``--still-run`` give finished runs. Per UAV and team: the share of
    draws keeping every tolerance (and each on its own), the 5th-percentile information and
    the worst FR clearance; ``team_share_gap`` is the wind plan's team share less the
    still-air plan's (target: the wind plan >= 0.95, the still-air plan below).
``reference``
    The kernel against ``solve_ivp`` (DOP853, rtol 1e-9) on the same sampled-data loop over
    a 600 s manoeuvring flight in a mean wind with moderate gusts (the same noise): the
    largest 3-D position difference (SPEC §4 bound: 1 ft).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import load_average

__all__ = ["compare_runs", "glide_drift", "main"]

_ROOT = Path(__file__).resolve().parents[1]
#: Columns wind added to the tables, and what each must hold in still air.
NEW_COLUMNS = {"paths": ("wind_east_fps", "wind_north_fps", "ground_speed_fps",
                         "air_course_rad")}
_VOLATILE = ("wall_s",)


def _tables(run_dir: Path) -> list[str]:
    folder = Path(run_dir) / "tables"
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def compare_runs(baseline: Path, run: Path) -> dict:
    """Table by table, column by column: ``run`` against ``baseline`` (module docstring)."""
    import pandas as pd

    import results

    out: dict = {"tables": {}, "new_columns": {}}
    same = True
    names = _tables(baseline)
    if names != _tables(run):
        same = False
        out["table_sets"] = {"baseline": names, "run": _tables(run)}
    for name in names:
        a = results.load(baseline, name).reset_index(drop=True)
        b = results.load(run, name).reset_index(drop=True)
        new = [c for c in NEW_COLUMNS.get(name, ()) if c in b.columns]
        common = [c for c in a.columns if c not in _VOLATILE and c not in new
                  and not (a[c].isna().all() and c in b.columns and not b[c].isna().all())]
        entry = {"rows": [len(a), len(b)], "columns": len(common), "mismatched": []}
        if len(a) != len(b):
            entry["mismatched"].append("row count")
        else:
            for c in common:
                try:
                    pd.testing.assert_series_equal(a[c], b[c], check_exact=True,
                                                   check_dtype=False, check_categorical=False)
                except AssertionError:
                    entry["mismatched"].append(c)
        entry["equal"] = not entry["mismatched"]
        same &= entry["equal"]
        out["tables"][name] = entry
        if new and len(b):
            checks = {
                "wind_zero": bool((b["wind_east_fps"] == 0).all()
                                  and (b["wind_north_fps"] == 0).all()),
                "air_course_is_course": bool((b["air_course_rad"] == b["heading_rad"]).all()),
                "ground_speed_finite": bool(np.isfinite(b["ground_speed_fps"]).all()
                                            and (b["ground_speed_fps"] > 0).all()),
            }
            out["new_columns"][name] = checks
            same &= all(checks.values())
    info_a, info_b = results.read_run_json(baseline), results.read_run_json(run)
    ra, rb = info_a.get("result", {}), info_b.get("result", {})
    out["result_equal"] = (ra.get("best") == rb.get("best")
                           and ra.get("team_info") == rb.get("team_info"))
    same &= out["result_equal"]
    out["bit_for_bit"] = bool(same)
    return out


def _run_planner(src: Path, scenario: str, budget: str, out: Path, cpus: int, cache: Path,
                 pythonpath: bool) -> float:
    env = dict(os.environ, UAVPLAN_CACHE=str(cache))
    if pythonpath:
        env["PYTHONPATH"] = str(src)
    cmd = [sys.executable, "-m", "orchestrator", "run", scenario, "--budget", budget,
           "--cpus", str(cpus), "--quiet", "--out", str(out)]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=src, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def bench_zero(args) -> dict:
    """``zero``: make (or take) the two runs and compare them."""
    work = Path(args.work or tempfile.mkdtemp(prefix="uavplan-wind-zero-"))
    work.mkdir(parents=True, exist_ok=True)
    figures: dict = {"benchmark": "wind-zero", "scenario": args.scenario, "budget": args.budget}
    cache = Path(os.environ.get("UAVPLAN_CACHE", Path.home() / ".cache" / "uavplan"))
    baseline = Path(args.baseline_run) if args.baseline_run else None
    if baseline is None:
        rev = subprocess.run(["git", "rev-parse", args.baseline], cwd=_ROOT, check=True,
                             capture_output=True, text=True).stdout.strip()
        src = work / f"src-{rev[:12]}"
        if not src.is_dir():
            src.mkdir()
            archive = subprocess.run(["git", "archive", rev], cwd=_ROOT, check=True,
                                     capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
        baseline = work / "baseline"
        figures["baseline_commit"] = rev
        figures["baseline_s"] = round(_run_planner(src, args.scenario, args.budget, baseline,
                                                   args.cpus, cache / "baseline", True), 1)
    run = Path(args.run) if args.run else None
    if run is None:
        run = work / "current"
        figures["run_s"] = round(_run_planner(_ROOT, args.scenario, args.budget, run,
                                              args.cpus, cache, False), 1)
    figures.update(baseline_run=str(baseline), run=str(run), **compare_runs(baseline, run))
    figures["load_average_1min"] = load_average()
    return figures


def bench_psd(args) -> dict:
    """``psd``: sample PSDs of the gust kernels against the Dryden model."""
    from scipy.signal import welch

    from planning.flight.dryden import dryden_psd, dryden_series, turbulence_parameters

    dt, v = 0.05, float(args.airspeed_fps)
    rng = np.random.default_rng(args.seed)
    cases = []
    worst = 0.0
    for agl, gusts in ((300.0, "light"), (300.0, "moderate"), (1500.0, "light"),
                       (3000.0, "moderate")):
        p = turbulence_parameters(agl, gusts)
        acc = None
        for _ in range(args.series):
            g = dryden_series(args.steps, airspeed_fps=v, agl_ft=agl, gusts=gusts, dt_s=dt,
                              rng=rng)
            f, pxx = welch(g.T, fs=1.0 / dt, nperseg=args.nperseg)
            acc = pxx if acc is None else acc + pxx
        pxx = acc / args.series / (2.0 * math.pi)  # per rad/s
        omega = 2.0 * math.pi * f
        model = dryden_psd(omega, v, agl, gusts)
        axes = {}
        for i, ax in enumerate("uvw"):
            corner = v / p[f"L_{ax}_ft"]
            edges = corner * np.logspace(0.0, 1.0, 11)
            errs = []
            for lo, hi in itertools.pairwise(edges):
                band = (omega >= lo) & (omega < hi)
                if band.any():
                    errs.append(float(pxx[i, band].mean() / model[i, band].mean() - 1.0))
            err = max(abs(e) for e in errs)
            worst = max(worst, err)
            axes[ax] = {"corner_rad_s": round(corner, 5), "bins": int(sum(
                (omega >= edges[0]) & (omega < edges[-1]))), "band_errors": [
                round(e, 4) for e in errs], "max_band_error": round(err, 4),
                "sigma_fps": round(p[f"sigma_{ax}_fps"], 4), "L_ft": round(p[f"L_{ax}_ft"], 1)}
        cases.append({"agl_ft": agl, "gusts": gusts, "axes": axes})
    return {"benchmark": "wind-psd", "airspeed_fps": v, "dt_s": dt, "series": args.series,
            "steps_per_series": args.steps, "nperseg": args.nperseg, "cases": cases,
            "max_band_error": round(worst, 4), "target": 0.10, "meets": worst <= 0.10,
            "load_average_1min": load_average()}


def bench_cost(args) -> dict:
    """``cost``: one evaluation in still air, in a mean wind, and in gusts; ratios."""
    from dataclasses import replace

    from benchmarks.eval import _pin_one_core, bench_commands
    from planning.flight.simulator import DEFAULT_STEPS_PER_SECOND
    from planning.flight.wind import Wind
    from planning.objective import Evaluator, task_from_scenario
    from planning.objective.weights import Weights
    from planning.world.arrays import build_scenario_arrays
    from scenarios.loader import load_scenario

    cpu = _pin_one_core() if not args.no_pin else None
    scenario = load_scenario(args.scenario)
    still = replace(build_scenario_arrays(scenario), wind_east_fps=0.0, wind_north_fps=0.0)
    probe = task_from_scenario(scenario, 0, [], arrays=still)
    heading, airspeed, alt, order = bench_commands(still, probe)
    task = task_from_scenario(scenario, 0, order, arrays=still)
    weights = Weights.from_settings(scenario.planner.weights, still)
    commands = (heading, airspeed, alt)
    mean = Wind(args.wind[0], args.wind[1])
    gusty = Wind(args.wind[0], args.wind[1], args.gusts)
    evaluator = Evaluator(still)
    rng = np.random.default_rng(1)
    n = heading.size

    def in_still():
        evaluator.evaluate_flight(task, commands, weights)

    def in_mean():
        evaluator.evaluate_flight(task, commands, weights, wind=mean)

    def in_gusts():
        noise = gusty.noise(rng, n, DEFAULT_STEPS_PER_SECOND)
        evaluator.evaluate_flight(task, commands, weights, wind=gusty, gust_noise=noise)

    t0 = time.perf_counter()
    for f in (in_still, in_mean, in_gusts):  # compile or load every kernel
        f()
    warm_s = time.perf_counter() - t0
    cases = {"still": in_still, "mean_wind": in_mean, "gusts": in_gusts}
    wall = {k: [] for k in cases}
    cpu_t = {k: [] for k in cases}
    for _ in range(args.repeats):  # interleaved: the machine's drift hits all three alike
        for k, f in cases.items():
            w0, c0 = time.perf_counter(), time.thread_time()
            f()
            wall[k].append((time.perf_counter() - w0) * 1e3)
            cpu_t[k].append((time.thread_time() - c0) * 1e3)
    med = {k: statistics.median(v) for k, v in wall.items()}
    cmed = {k: statistics.median(v) for k, v in cpu_t.items()}
    t0 = time.perf_counter()
    for _ in range(args.repeats):
        gusty.noise(rng, n, DEFAULT_STEPS_PER_SECOND)
    noise_ms = (time.perf_counter() - t0) * 1e3 / args.repeats
    return {
        "benchmark": "wind-cost", "scenario": scenario.name, "mission_time_s": n,
        "wind_fps": list(args.wind), "gusts": args.gusts, "repeats": args.repeats,
        "still_ms": round(med["still"], 3), "mean_wind_ms": round(med["mean_wind"], 3),
        "gusts_ms": round(med["gusts"], 3), "noise_ms": round(noise_ms, 3),
        "still_cpu_ms": round(cmed["still"], 3), "gusts_cpu_ms": round(cmed["gusts"], 3),
        "gust_over_still": round(med["gusts"] / med["still"], 3),
        "gust_over_still_cpu": round(cmed["gusts"] / cmed["still"], 3),
        "mean_wind_over_still": round(med["mean_wind"] / med["still"], 3),
        "target": 1.3, "meets": med["gusts"] / med["still"] <= 1.3,
        "warm_up_s": round(warm_s, 2), "cpu": cpu, "load_average_1min": load_average(),
    }


def glide_drift(model, wind, *, seconds: int = 60, steps_per_second: int = 20) -> dict:
    """An uncommanded glide in still air and in ``wind`` from the same air-relative start.

    Open loop (fixed inputs: throttle cut, surfaces at their trim; held-input Runge-Kutta
    steps of the simulator's own kernels, run as Python twins). Returns the tracks' largest
    distance from "the still-air track moved by wind × t" (``max_error_ft``) and the glide's
    sink (it must really glide).
    """
    from planning.flight import simulator as sim
    from planning.flight.autopilot import _held_rhs, _held_rhs_wind
    from planning.flight.dynamics import N_HOLD, X_PD, X_PE, X_PN, _step_expansion, python_twin
    from planning.flight.trim import trim_level
    from planning.flight.wind import W_ON, Wind, _body_wind

    ft = 0.3048
    x0 = sim.initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=2500.0, heading_rad=0.4,
                           airspeed_fps=75.0)
    delta = trim_level(model.params, 75.0 * ft, 2500.0 * ft).delta.copy()
    delta[0] = 0.0

    def glide(x_start, w):
        rk = python_twin(sim._rk_stages)
        windy = bool(w[W_ON] != 0.0)
        held = python_twin(_held_rhs_wind if windy else _held_rhs)
        expand = python_twin(_step_expansion)
        x = x_start.copy()
        xt, kk, acc, dy = (np.empty(x.size) for _ in range(4))
        zdot, hold, fm = np.zeros(5), np.empty(N_HOLD), np.empty(6)
        track = [x[[X_PN, X_PE, X_PD]].copy()]
        for _ in range(seconds * steps_per_second):
            expand(x, model.p, hold)
            if windy:
                held(x, delta, zdot, hold, model.p, w, fm, kk)
            else:
                held(x, delta, zdot, hold, model.p, fm, kk)
            rk(x, xt, kk, dy, acc, 1.0 / steps_per_second, 2, model.p, delta, zdot, hold, w,
               windy, fm)
            track.append(x[[X_PN, X_PE, X_PD]].copy())
        return np.array(track)

    still = glide(x0, Wind().state())
    ws = wind.state()
    xw = x0.copy()  # the same velocity through the air: over the ground, plus the wind
    phi, th, psi = x0[6], x0[7], x0[8]
    uw, vw, ww = python_twin(_body_wind)(ws, math.sin(phi), math.cos(phi), math.sin(th),
                                         math.cos(th), math.sin(psi), math.cos(psi))
    xw[3:6] += (uw, vw, ww)
    windy = glide(xw, ws)
    t = np.arange(len(still)) / steps_per_second
    shift = (windy - still) / ft
    err = np.hypot(shift[:, 0] - wind.north_fps * t, shift[:, 1] - wind.east_fps * t)
    return {"seconds": seconds, "wind_fps": [wind.east_fps, wind.north_fps],
            "moved_ft": float(np.hypot(*shift[-1, :2])),
            "max_error_ft": float(err.max()), "max_down_error_ft": float(np.abs(shift[:, 2]).max()),
            "sink_ft": float((still[-1, 2] - still[0, 2]) / ft)}


def bench_drift(args) -> dict:
    """``drift``: a constant wind moves an uncommanded glide by wind × t."""
    from planning.flight.autopilot import closed_loop_model
    from planning.flight.wind import Wind

    t0 = time.perf_counter()
    out = glide_drift(closed_loop_model("aerosonde"), Wind(args.wind[0], args.wind[1]),
                      seconds=args.seconds)
    return {"benchmark": "wind-drift", **out, "bound_ft": 1.0,
            "meets": out["max_error_ft"] < 1.0, "wall_s": round(time.perf_counter() - t0, 1),
            "load_average_1min": load_average()}


def _robustness_study(src: Path, run: Path, draws: int, wind, cpus: int, cache: Path) -> dict:
    """``uavplan robustness RUN --draws N --gusts light --wind E N``; its rows by UAV."""
    import results

    env = dict(os.environ, UAVPLAN_CACHE=str(cache))
    cmd = [sys.executable, "-m", "orchestrator", "robustness", str(run), "--draws", str(draws),
           "--gusts", "light", "--wind", str(wind[0]), str(wind[1]), "--cpus", str(cpus),
           "--quiet"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=src, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    df = results.load(run, "robustness")
    df = df[(df["gusts"] == "light") & (df["draws"] == draws)
            & (df["wind_east_fps"] == wind[0]) & (df["wind_north_fps"] == wind[1])]
    keep = ("share_ok", "share_fr_free", "share_final_ok", "share_dr_visited", "share_agl_ok",
            "info_p05", "fr_clearance_min_ft", "final_error_p95_ft")
    rows = {r["uav_id"]: {k: float(r[k]) for k in keep if k in r}
            for r in df.to_dict("records")}
    return {"run": str(run), "study_s": round(wall, 1),
            "plan_wind_fps": [float(df["plan_wind_east_fps"].iloc[0]),
                              float(df["plan_wind_north_fps"].iloc[0])], "uavs": rows}


def bench_robustness(args) -> dict:
    """``robustness``: the plan made for the wind against a still-air plan, in gusts."""
    work = Path(args.work or tempfile.mkdtemp(prefix="uavplan-wind-robustness-"))
    work.mkdir(parents=True, exist_ok=True)
    cache = Path(os.environ.get("UAVPLAN_CACHE", Path.home() / ".cache" / "uavplan"))
    figures: dict = {"benchmark": "wind-robustness", "draws": args.draws, "gusts": "light",
                     "wind_fps": list(args.wind), "budget": args.budget}
    runs = {}
    for name, scenario, given in (("wind_plan", args.wind_scenario, args.wind_run),
                                  ("still_plan", args.still_scenario, args.still_run)):
        if given:
            runs[name] = Path(given)
        else:
            runs[name] = work / name
            figures[f"{name}_s"] = round(_run_planner(_ROOT, scenario, args.budget, runs[name],
                                                      args.cpus, cache, False), 1)
    for name, run in runs.items():
        figures[name] = _robustness_study(_ROOT, run, args.draws, args.wind, args.cpus, cache)
    wind_ok = figures["wind_plan"]["uavs"]["team"]["share_ok"]
    still_ok = figures["still_plan"]["uavs"]["team"]["share_ok"]
    figures.update(team_share_wind_plan=wind_ok, team_share_still_plan=still_ok,
                   team_share_gap=round(wind_ok - still_ok, 4), target=0.95,
                   meets=bool(wind_ok >= 0.95 and still_ok < 0.95),
                   load_average_1min=load_average())
    return figures


def bench_reference(args) -> dict:
    """``reference``: the kernel vs solve_ivp in wind and moderate gusts over 600 s."""
    from planning.flight import simulator as sim
    from planning.flight.autopilot import closed_loop_model
    from planning.flight.wind import Wind

    model = closed_loop_model("aerosonde")
    chi, v, a = sim.manoeuvre_commands(args.seconds, seed=3, airspeed_fps=(55.0, 100.0))
    w = Wind(args.wind[0], args.wind[1], "moderate")
    noise = w.noise(np.random.default_rng(11), args.seconds, sim.DEFAULT_STEPS_PER_SECOND)
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=float(chi[0]),
              airspeed_fps=float(v[0]), heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a,
              wind=w, gust_noise=noise)
    t0 = time.perf_counter()
    ref = sim.simulate_reference(model, **kw, sample_dt_s=1.0, rtol=1e-9, python=False)
    ref_s = time.perf_counter() - t0
    mine = sim.simulate(model, **kw, sample_dt_s=1.0)
    err = np.sqrt(sum((mine[c] - ref[c]) ** 2 for c in ("east_ft", "north_ft", "alt_ft")))
    return {"benchmark": "wind-reference", "seconds": args.seconds, "wind_fps": list(args.wind),
            "gusts": "moderate", "max_error_ft": float(err.max()), "bound_ft": 1.0,
            "meets": bool(err.max() < 1.0), "gust_std_fps": float(np.std(mine["wind_east_fps"])),
            "airspeed_range_fps": float(np.ptp(mine["airspeed_fps"])),
            "reference_s": round(ref_s, 1), "load_average_1min": load_average()}


def main(argv=None) -> int:
    """Print the chosen measurement as one JSON object on stdout."""
    parser = argparse.ArgumentParser(prog="uavplan bench wind", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("zero", help="zero wind gives the baseline's tables bit for bit")
    p.add_argument("--baseline", default="main", help="git revision of the baseline code")
    p.add_argument("--baseline-run", help="a run the baseline made (skip making it)")
    p.add_argument("--run", help="a run this code made (skip making it)")
    p.add_argument("--scenario", default="scenarios/tiny.yaml")
    p.add_argument("--budget", default="quick")
    p.add_argument("--cpus", type=int, default=2)
    p.add_argument("--work", help="folder for the runs and the baseline's source")
    p.set_defaults(fn=bench_zero)
    p = sub.add_parser("psd", help="Dryden sample PSDs against the model")
    p.add_argument("--airspeed-fps", type=float, default=70.0)
    p.add_argument("--series", type=int, default=16)
    p.add_argument("--steps", type=int, default=2**19)
    p.add_argument("--nperseg", type=int, default=2**16)
    p.add_argument("--seed", type=int, default=1)
    p.set_defaults(fn=bench_psd)
    p = sub.add_parser("cost", help="evaluation cost in gusts against still air")
    p.add_argument("--scenario", default=str(_ROOT / "scenarios" / "paper-s1.yaml"))
    p.add_argument("--wind", type=float, nargs=2, default=(20.0, 0.0))
    p.add_argument("--gusts", default="light", choices=("light", "moderate"))
    p.add_argument("--repeats", type=int, default=30)
    p.add_argument("--no-pin", action="store_true")
    p.set_defaults(fn=bench_cost)
    p = sub.add_parser("drift", help="a constant wind moves an uncommanded glide by w t")
    p.add_argument("--seconds", type=int, default=60)
    p.add_argument("--wind", type=float, nargs=2, default=(20.0, -8.0))
    p.set_defaults(fn=bench_drift)
    p = sub.add_parser("robustness",
                       help="the plan made for the wind vs a still-air plan, in light gusts")
    p.add_argument("--wind-scenario", default="scenarios/paper-s1-wind.yaml")
    p.add_argument("--still-scenario", default="scenarios/paper-s1.yaml")
    p.add_argument("--wind-run", help="a finished run of the wind scenario (skip making it)")
    p.add_argument("--still-run", help="a finished run of the still-air scenario")
    p.add_argument("--wind", type=float, nargs=2, default=(20.0, 0.0),
                   help="mean wind both plans are re-flown in")
    p.add_argument("--draws", type=int, default=200)
    p.add_argument("--budget", default="quick")
    p.add_argument("--cpus", type=int, default=2)
    p.add_argument("--work", help="folder for the runs it makes")
    p.set_defaults(fn=bench_robustness)
    p = sub.add_parser("reference", help="the kernel against solve_ivp in wind and gusts")
    p.add_argument("--seconds", type=int, default=600)
    p.add_argument("--wind", type=float, nargs=2, default=(18.0, -9.0))
    p.set_defaults(fn=bench_reference)
    args = parser.parse_args(argv)
    json.dump(args.fn(args), sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
