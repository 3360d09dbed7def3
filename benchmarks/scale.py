"""``uavplan bench scale``: how the planner grows with the fleet (SPEC §16).

Per fleet size ``N`` of ``--sizes`` (default 2, 4, 8, 16) a scenario is generated,
``uavplan scenario generate --uavs N --drs 2N --frs max(1, N/2) --roi-ft L --seed G``
(:func:`fleet_args`: DRs in proportion to the UAVs, the ROI's area too, ``L`` = 7,500 ft times
``sqrt(N)`` rounded to 1,000 ft, so every UAV has about the same ground and DR area to its
share; ``G`` is ``--scenario-seed``), written as ``fleet<N>.yaml`` under ``--out``, and planned
with ``python -m orchestrator run fleet<N>.yaml --budget quick --seed S --cpus C --out DIR
--quiet`` in a subprocess (``DIR`` = ``fleet<N>-c<C>``; ``C`` = ``--cpus``, default 2; Ray
local on 127.0.0.1). The size ``--cpus-compare`` (default 4) is planned a second time with
``--cpus 1``: same scenario, same seed. Every run uses one snapshot of the code
(:func:`benchmarks.machine.snapshot`), so edits made meanwhile do not leak in. Runs go one
after another. ``--reuse`` keeps a run directory whose ``run.json`` exists (``done`` or not).

While a run goes, its process tree (the driver and every descendant: the Ray raylet, GCS and
workers the driver started) is sampled every :data:`SAMPLE_S` seconds from ``/proc`` (Linux;
no figures elsewhere): the tree's summed RSS and summed PSS (shared pages, such as the object
store's, counted once), the driver's own RSS and its peak (``VmHWM``), and the 1-minute load.
The maxima, the load's mean and range and the run's end-to-end wall time go to the run
directory's ``bench.json`` (its keys also those :func:`benchmarks.plan.read_run` reads).
``--collect-only`` reads the run directories already under ``--out`` and runs nothing.

The printed JSON object (:func:`assemble`, from the run directories alone):

``runs``
    Per run: ``name``, ``uavs``, ``cpus``, ``status``, ``wall_s`` (end to end), ``walls``
    (``run.json`` ``timings``: seconds per step, the kernels' ``waited_s`` added),
    ``stages`` (per GA stage ``seed``, ``final``: ``wall_s``, ``evaluations``,
    ``evals_per_s``, ``epochs``, ``serial_s`` (the driver's measured seconds by part:
    ``team_map``, ``migration``, ``checkpoint``, ``tables``, ``total``; ``waited`` and
    ``overlapped``, not in the total; from
    :mod:`orchestrator.epoch_loop`), ``serial_s_per_epoch``, ``serial_fraction`` = serial
    total / stage wall), ``serial_s_per_epoch`` and ``serial_fraction`` of the two stages
    together, ``memory`` (``tree_rss_peak_gb``, ``tree_pss_peak_gb``, ``driver_rss_peak_gb``,
    per UAV ``tree_rss_per_uav_gb`` / ``tree_pss_per_uav_gb``, ``samples``,
    ``within_limit_rss`` / ``within_limit_pss``: the peak <= :data:`MEMORY_LIMIT_GB`; the
    summed RSS counts every page shared between processes (the libraries each Ray worker
    maps) once per process, the PSS shares them out, so the tree's memory is its PSS and
    its summed RSS an upper bound), ``tolerances``
    (:func:`benchmarks.plan.read_run`: ``met``, ``failures``), ``load`` (1-minute load
    average: ``before``, ``after``, ``mean``, ``max`` over the samples) and
    ``projected_efficiency_64`` (Amdahl on :data:`PROJECT_CPUS` CPUs from the run's
    ``serial_fraction``: ``1 / (P s + 1 - s)``); for the whole run, ``driver_steps_s`` (the
    :data:`DRIVER_STEPS` of ``timings``, which the driver runs alone), ``run_serial_s`` (those
    and the GA stages' serial seconds), ``run_serial_fraction`` (over the end-to-end wall: a
    lower bound, the survey's and the route search's driver seconds not being timed) and
    ``run_projected_efficiency_64``.
``speedup``
    The ``--cpus-compare`` pair: per step (end to end, ``survey``, ``route_search``, ``seed``,
    ``final``, the two GA stages) the 1-CPU wall over the 2-CPU wall; ``karp_flatt`` = ``2 /
    speedup - 1`` of the GA stages (the serial fraction that speedup implies) and
    ``amdahl_2`` = ``2 / (1 + s)``, the speedup the 2-CPU run's serial fraction predicts.
``targets``
    At the largest size: ``completes``, ``tolerances_met``, ``memory_within_limit_rss`` /
    ``_pss``,
    ``serial_fraction`` (target <= 0.01) and ``projected_efficiency_64`` (target >= 0.6).
``machine``
    ``cpu_count``, ``out``, ``load_before`` / ``load_after`` (around the whole benchmark),
    ``total_wall_s``. The machine may be shared: each run's ``load`` says how much.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from benchmarks.machine import ROOT, load_average, snapshot
from benchmarks.plan import BENCH_JSON, read_run

__all__ = [
    "MEMORY_LIMIT_GB",
    "PROJECT_CPUS",
    "amdahl_efficiency",
    "assemble",
    "fleet_args",
    "main",
    "read_scale_run",
    "run_name",
    "sample_tree",
    "speedup",
]

DEFAULT_SIZES = (2, 4, 8, 16)
BUDGET = "quick"
#: DRs per UAV, FRs per UAV, and the ROI side per square root of the fleet (ft).
DRS_PER_UAV, FRS_PER_UAV, ROI_FT_PER_ROOT_UAV = 2, 0.5, 7500.0
#: Seconds between two memory samples of a run's process tree.
SAMPLE_S = 1.0
#: The issue's ceiling on a run's peak memory (of the process tree: summed RSS and PSS).
MEMORY_LIMIT_GB = 4.0
#: The cluster the serial fraction is projected to.
PROJECT_CPUS = 64
SERIAL_TARGET, EFFICIENCY_TARGET = 0.01, 0.6
GA_STAGES = ("seed", "final")
SERIAL_PARTS = ("reports", "team_map", "migration", "checkpoint", "tables", "total", "waited",
                "overlapped")
#: ``run.json`` ``timings`` of the steps the driver runs alone (no evaluator works meanwhile).
DRIVER_STEPS = ("load_s", "distances_s", "mtsp_s", "arrays_s", "final_setup_s", "tables_s")
_GB = 1024.0 ** 3


# --------------------------------------------------------------------------- pure pieces


def fleet_args(uavs: int, seed: int) -> dict:
    """The ``scenario generate`` arguments of a fleet of ``uavs`` (module docstring)."""
    return {"uavs": uavs, "drs": DRS_PER_UAV * uavs,
            "frs": max(1, round(FRS_PER_UAV * uavs)),
            "roi_ft": int(round(ROI_FT_PER_ROOT_UAV * math.sqrt(uavs) / 1000.0) * 1000),
            "seed": seed}


def run_name(uavs: int, cpus: int) -> str:
    """``fleet<N>-c<C>``: the run directory of a fleet size and CPU count."""
    return f"fleet{uavs}-c{cpus}"


def amdahl_efficiency(serial_fraction: float | None, cpus: int = PROJECT_CPUS) -> float | None:
    """Amdahl's efficiency on ``cpus``: ``1 / (cpus * s + 1 - s)`` (``None`` if unknown)."""
    if serial_fraction is None:
        return None
    return 1.0 / (cpus * serial_fraction + 1.0 - serial_fraction)


def _ratio(a, b) -> float | None:
    """``a / b``, ``None`` if either is unknown or ``b`` is not positive."""
    return a / b if a is not None and b is not None and b > 0 else None


def _stage(rt: Mapping) -> dict:
    """One GA stage's figures from its ``run.json`` ``runtime`` entry."""
    serial = rt.get("serial_s")
    serial = ({k: serial.get(k) for k in SERIAL_PARTS}
              if isinstance(serial, Mapping) else None)
    total = serial and serial.get("total")
    epochs = rt.get("epochs")
    return {"wall_s": rt.get("wall_s"), "evaluations": rt.get("evaluations"),
            "evals_per_s": rt.get("evals_per_s"), "epochs": epochs,
            "team_serial_s": rt.get("team_serial_s"), "checkpoint_s": rt.get("checkpoint_s"),
            "serial_s": serial, "serial_s_per_epoch": _ratio(total, epochs),
            "serial_fraction": _ratio(total, rt.get("wall_s"))}


def _memory(bench: Mapping, uavs: int) -> dict:
    """A run's memory peaks (``bench.json``) in GB, per UAV, and the limit's verdict."""
    def gb(key):
        v = bench.get(key)
        return None if v is None else v / _GB

    rss, pss = gb("tree_rss_peak_bytes"), gb("tree_pss_peak_bytes")
    return {"tree_rss_peak_gb": rss, "tree_pss_peak_gb": pss,
            "driver_rss_peak_gb": gb("driver_rss_peak_bytes"),
            "tree_rss_per_uav_gb": _ratio(rss, uavs), "tree_pss_per_uav_gb": _ratio(pss, uavs),
            "samples": bench.get("samples"),
            "within_limit_rss": None if rss is None else rss <= MEMORY_LIMIT_GB,
            "within_limit_pss": None if pss is None else pss <= MEMORY_LIMIT_GB}


def read_scale_run(run_dir) -> dict:
    """One ``runs`` entry (module docstring) from a run directory and its ``bench.json``."""
    run_dir = Path(run_dir)
    try:
        info = json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError):
        info = {}
    try:
        bench = json.loads((run_dir / BENCH_JSON).read_text())
    except (OSError, ValueError):
        bench = {}
    name = re.fullmatch(r"fleet(\d+)-c(\d+)", run_dir.name)  # a run still going has no bench.json
    uavs = int(bench.get("uavs", name[1] if name else 0))
    cpus = int(bench.get("cpus", name[2] if name else 0))
    runtime = info.get("runtime") or {}
    walls = dict(info.get("timings") or {})
    if (info.get("kernels") or {}).get("waited_s") is not None:
        walls["kernels_waited_s"] = info["kernels"]["waited_s"]
    stages = {st: _stage(runtime[st]) for st in GA_STAGES
              if isinstance(runtime.get(st), Mapping)}
    serial = [s["serial_s"]["total"] for s in stages.values() if s["serial_s"]]
    serial_total = sum(serial) if len(serial) == len(stages) and stages else None
    ga_wall = sum(s["wall_s"] or 0.0 for s in stages.values()) if stages else None
    epochs = sum(s["epochs"] or 0 for s in stages.values()) if stages else None
    fraction = _ratio(serial_total, ga_wall)
    steps = sum(walls.get(k) or 0.0 for k in DRIVER_STEPS)
    run_serial = None if serial_total is None else serial_total + steps
    quality = read_run(run_dir)
    return {
        "name": run_dir.name, "run_dir": str(run_dir), "uavs": uavs, "cpus": cpus,
        "scenario": bench.get("scenario_args"), "status": info.get("status", "missing"),
        "returncode": bench.get("returncode"), "error": info.get("error") or (
            bench.get("stderr_tail") if bench.get("returncode") else None),
        "wall_s": bench.get("wall_s"), "walls": walls, "stages": stages,
        "ga_wall_s": ga_wall, "serial_s": serial_total,
        "serial_s_per_epoch": _ratio(serial_total, epochs), "serial_fraction": fraction,
        "projected_efficiency_64": amdahl_efficiency(fraction),
        "driver_steps_s": steps, "run_serial_s": run_serial,
        "run_serial_fraction": _ratio(run_serial, bench.get("wall_s")),
        "run_projected_efficiency_64": amdahl_efficiency(_ratio(run_serial, bench.get("wall_s"))),
        "memory": _memory(bench, uavs),
        "tolerances": {"met": bool(quality["meets_tolerances"]),
                       "failures": quality["failures"]},
        "load": {k: bench.get(f"load_{k}") for k in ("before", "after", "mean", "max")},
    }


def speedup(one: Mapping | None, two: Mapping | None) -> dict | None:
    """The 1-CPU run over the 2-CPU run of one scenario and seed (module docstring)."""
    if not one or not two:
        return None

    def step(key):
        return _ratio(one["walls"].get(key), two["walls"].get(key))

    ga = _ratio(one["ga_wall_s"], two["ga_wall_s"])
    s = two["serial_fraction"]
    return {"uavs": two["uavs"], "runs": [one["name"], two["name"]],
            "end_to_end": _ratio(one["wall_s"], two["wall_s"]),
            **{k: step(f"{k}_s") for k in ("survey", "route_search", "seed", "final")},
            "ga_stages": ga, "karp_flatt": None if not ga else 2.0 / ga - 1.0,
            "amdahl_2": None if s is None else 2.0 / (1.0 + s),
            "load_mean": [one["load"]["mean"], two["load"]["mean"]]}


def _targets(largest: Mapping | None) -> dict | None:
    """The issue's targets at the largest fleet (module docstring)."""
    if largest is None:
        return None
    s, eff = largest["serial_fraction"], largest["projected_efficiency_64"]
    return {"uavs": largest["uavs"], "run": largest["name"],
            "completes": largest["status"] == "done",
            "tolerances_met": largest["tolerances"]["met"],
            "memory_within_limit_rss": largest["memory"]["within_limit_rss"],
            "memory_within_limit_pss": largest["memory"]["within_limit_pss"],
            "memory_limit_gb": MEMORY_LIMIT_GB,
            "serial_fraction": s, "serial_fraction_target": SERIAL_TARGET,
            "serial_fraction_ok": None if s is None else s <= SERIAL_TARGET,
            "projected_efficiency_64": eff, "efficiency_target": EFFICIENCY_TARGET,
            "efficiency_ok": None if eff is None else eff >= EFFICIENCY_TARGET}


def assemble(run_dirs: Sequence, cpus: int = 2, cpus_compare: int | None = 4) -> dict:
    """The benchmark's JSON object (without ``machine``) from its run directories.

    Parameters
    ----------
    run_dirs : sequence of path-like
        Run directories, each with ``bench.json`` (its ``uavs`` and ``cpus``).
    cpus : int
        The CPUs of the study's runs (the 2-CPU side of the pair).
    cpus_compare : int, optional
        The fleet size of the 1-vs-``cpus`` pair.

    Returns
    -------
    dict
        ``runs`` (by size, then CPUs), ``speedup`` and ``targets``.
    """
    runs = sorted((read_scale_run(d) for d in run_dirs), key=lambda e: (e["uavs"], e["cpus"]))
    by = {(e["uavs"], e["cpus"]): e for e in runs}
    study = [e for e in runs if e["cpus"] == cpus]
    pair = (speedup(by.get((cpus_compare, 1)), by.get((cpus_compare, cpus)))
            if cpus_compare else None)
    return {"runs": runs, "speedup": pair,
            "targets": _targets(max(study, key=lambda e: e["uavs"]) if study else None)}


def _plain(obj):
    """``obj`` with non-finite floats as ``None`` (strict JSON)."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# --------------------------------------------------------------------------- sampling


def _children() -> dict[int, list[int]]:
    """``{ppid: [pid, ...]}`` of every process ``/proc`` shows."""
    out: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat[stat.rfind(")") + 2:].split()[1])
        out.setdefault(ppid, []).append(int(d))
    return out


def _kb(path: str, keys: tuple[str, ...]) -> dict[str, int]:
    """Bytes of ``key:  N kB`` lines of a ``/proc`` file (missing: 0)."""
    out = dict.fromkeys(keys, 0)
    try:
        for line in Path(path).read_text().splitlines():
            k, _, v = line.partition(":")
            if k in out:
                out[k] = int(v.split()[0]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return out


def sample_tree(pid: int) -> dict | None:
    """One sample of ``pid``'s process tree: summed RSS and PSS, the driver's RSS and peak.

    Returns ``None`` where ``/proc`` is not there (not Linux).
    """
    if not os.path.isdir("/proc"):
        return None
    kids, tree, todo = _children(), [], [pid]
    while todo:
        p = todo.pop()
        tree.append(p)
        todo += kids.get(p, [])
    rss = pss = 0
    for p in tree:
        rss += _kb(f"/proc/{p}/status", ("VmRSS",))["VmRSS"]
        pss += _kb(f"/proc/{p}/smaps_rollup", ("Pss",))["Pss"]
    driver = _kb(f"/proc/{pid}/status", ("VmRSS", "VmHWM"))
    return {"processes": len(tree), "rss": rss, "pss": pss, "driver_rss": driver["VmRSS"],
            "driver_hwm": driver["VmHWM"]}


class _Sampler(threading.Thread):
    """Samples a process tree every :data:`SAMPLE_S` s until stopped; keeps the maxima."""

    def __init__(self, pid: int):
        super().__init__(daemon=True)
        self.pid = pid
        self.stopped = threading.Event()
        self.peak = {"rss": 0, "pss": 0, "driver_rss": 0, "driver_hwm": 0, "processes": 0}
        self.loads: list[float] = []
        self.samples = 0

    def run(self) -> None:
        while not self.stopped.wait(SAMPLE_S):
            s = sample_tree(self.pid)
            if s is None or not s["driver_rss"]:
                continue
            self.samples += 1
            self.peak = {k: max(v, s[k]) for k, v in self.peak.items()}
            load = load_average()
            if load is not None:
                self.loads.append(load)

    def figures(self) -> dict:
        p = self.peak
        return {"samples": self.samples, "sample_s": SAMPLE_S,
                "tree_rss_peak_bytes": p["rss"] or None, "tree_pss_peak_bytes": p["pss"] or None,
                "driver_rss_peak_bytes": max(p["driver_rss"], p["driver_hwm"]) or None,
                "processes_peak": p["processes"] or None,
                "load_mean": sum(self.loads) / len(self.loads) if self.loads else None,
                "load_max": max(self.loads) if self.loads else None}


# --------------------------------------------------------------------------- running


def _stderr_log(msg: str) -> None:
    """One progress line on stderr (stdout holds only the JSON)."""
    print(f"bench scale: {msg}", file=sys.stderr, flush=True)


def _generate(uavs: int, seed: int, out: Path, code: Path, reuse: bool) -> tuple[Path, dict]:
    """``fleet<N>.yaml`` under ``out`` (kept with ``reuse``); the path and its arguments."""
    args = fleet_args(uavs, seed)
    dest = out / f"fleet{uavs}.yaml"
    if not (reuse and dest.exists()):
        cmd = [sys.executable, "-m", "orchestrator", "scenario", "generate",
               *[x for k, v in args.items() for x in (f"--{k.replace('_', '-')}", str(v))],
               "--out", str(dest)]
        subprocess.run(cmd, cwd=code, env=dict(os.environ, PYTHONPATH=str(code)), check=True,
                       stdout=subprocess.DEVNULL)
    return dest, args


def _run_one(scenario: Path, args: dict, cpus: int, seed: int, out: Path, code: Path,
             reuse: bool, log) -> Path:
    """Plan one fleet into ``out/fleet<N>-c<C>`` with its tree sampled; write ``bench.json``."""
    from results.writer import atomic_write_bytes

    run_dir = out / run_name(args["uavs"], cpus)
    if reuse and (run_dir / "run.json").exists():
        log(f"{run_dir.name}: run.json exists, kept")
        return run_dir
    if run_dir.exists():
        shutil.rmtree(run_dir)
    cmd = [sys.executable, "-m", "orchestrator", "run", str(scenario), "--budget", BUDGET,
           "--seed", str(seed), "--cpus", str(cpus), "--out", str(run_dir), "--quiet"]
    log(f"{run_dir.name}: running")
    load, t0 = load_average(), time.perf_counter()
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, cwd=code, env=dict(os.environ, PYTHONPATH=str(code)),
                                stdout=subprocess.DEVNULL, stderr=err)
        sampler = _Sampler(proc.pid)
        sampler.start()
        rc = proc.wait()
        wall = time.perf_counter() - t0
        sampler.stopped.set()
        sampler.join()
        err.seek(0)
        stderr = err.read().decode(errors="replace")
    run_dir.mkdir(parents=True, exist_ok=True)
    bench = {"scenario": scenario.stem, "budget": BUDGET, "seed": seed, "variant": "proposed",
             "uavs": args["uavs"], "cpus": cpus, "scenario_args": args, "wall_s": wall,
             "returncode": rc, "load_before": load, "load_after": load_average(),
             **sampler.figures(), "command": cmd}
    if rc != 0:
        bench["stderr_tail"] = stderr[-3000:]
    atomic_write_bytes(run_dir / BENCH_JSON, (json.dumps(_plain(bench), indent=2) + "\n").encode())
    log(f"{run_dir.name}: exit {rc} in {wall:.1f} s")
    return run_dir


def run(sizes: Sequence[int] = DEFAULT_SIZES, *, cpus: int = 2, cpus_compare: int | None = 4,
        seed: int = 3, scenario_seed: int = 7, out=None, reuse: bool = False,
        log=_stderr_log) -> dict:
    """Generate, plan and read every fleet (module docstring); the JSON object."""
    out = Path(out or ROOT / "runs" / "bench-scale").resolve()
    out.mkdir(parents=True, exist_ok=True)
    plan = [(n, cpus) for n in sizes]
    if cpus_compare:
        plan += [(cpus_compare, c) for c in (cpus, 1) if (cpus_compare, c) not in plan]
    load_before, t0 = load_average(), time.perf_counter()
    dirs = []
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        code = snapshot(Path(tmp) / "code")
        for n, c in plan:
            scenario, args = _generate(n, scenario_seed, out, code, reuse)
            dirs.append(_run_one(scenario, args, c, seed, out, code, reuse, log))
    report = assemble(dirs, cpus, cpus_compare)
    report["machine"] = {"cpu_count": os.cpu_count(), "out": str(out),
                         "load_before": load_before, "load_after": load_average(),
                         "total_wall_s": time.perf_counter() - t0}
    return _plain(report)


def collect(out, cpus: int = 2, cpus_compare: int | None = 4) -> dict:
    """The JSON object of the run directories already under ``out`` (nothing is run).

    A run still going (``run.json`` ``running``, no ``bench.json`` yet) is reported with its
    status and what its ``run.json`` holds so far.
    """
    out = Path(out).resolve()
    dirs = [d for d in sorted(out.iterdir()) if d.is_dir() and d.name.startswith("fleet")
            and ((d / "run.json").exists() or (d / BENCH_JSON).exists())]
    report = assemble(dirs, cpus, cpus_compare)
    report["machine"] = {"cpu_count": os.cpu_count(), "out": str(out),
                         "load_now": load_average()}
    return _plain(report)


def _sizes(text: str) -> list[int]:
    sizes = [int(x) for x in text.split(",") if x.strip()]
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: fleet sizes, e.g. 2,4,8,16")
    return sizes


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uavplan bench scale", description=__doc__.split("\n")[0])
    p.add_argument("--sizes", type=_sizes, default=list(DEFAULT_SIZES), metavar="N,N,...",
                   help="fleet sizes, in run order (default 2,4,8,16)")
    p.add_argument("--cpus", type=int, default=2, metavar="C", help="--cpus of the runs")
    p.add_argument("--cpus-compare", type=int, default=4, metavar="N",
                   help="fleet size also planned with --cpus 1 (0: none; default 4)")
    p.add_argument("--seed", type=int, default=3, help="planner seed of every run")
    p.add_argument("--scenario-seed", type=int, default=7, help="generator seed")
    p.add_argument("--out", metavar="DIR", help="default runs/bench-scale")
    p.add_argument("--reuse", action="store_true", help="keep runs whose run.json exists")
    p.add_argument("--collect-only", action="store_true",
                   help="only read the run directories under --out")
    return p


def main(argv=None) -> int:
    """Command-line entry: print the benchmark's JSON object (also ``OUT/scale.json``)."""
    args = _parser().parse_args(argv)
    if args.collect_only:
        report = collect(args.out or ROOT / "runs" / "bench-scale", args.cpus,
                         args.cpus_compare or None)
    else:
        report = run(args.sizes, cpus=args.cpus, cpus_compare=args.cpus_compare or None,
                     seed=args.seed, scenario_seed=args.scenario_seed, out=args.out,
                     reuse=args.reuse)
    text = json.dumps(report, indent=2)
    (Path(report["machine"]["out"]) / "scale.json").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
