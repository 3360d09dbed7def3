"""``uavplan bench nodes``: the Amdahl projection checked on a two-node loopback cluster (SPEC §16).

``uavplan bench scale`` projects a 64-CPU cluster's efficiency from the driver's serial
fraction (Amdahl). This benchmark checks that projection where it can be checked on one
machine: a loopback Ray cluster of two nodes of one CPU each (the head, and a second node,
:meth:`benchmarks.cluster.Cluster.add_node`), the scenario planned as a ``ray job submit``
job twice, first with ``--cpus 1`` (one evaluator and one island host: one CPU's work), then
with ``--cpus 2`` (an evaluator on each node, placed SPREAD, so the islands' batches, the team
maps and the states cross nodes through Ray's object manager). Default: the main job,
``scenarios/paper-s1.yaml --budget quick --seed 3``; the machine's numba cache is shared by
both nodes (warm kernels after the first run of a session).

Printed JSON: ``runs`` (each :func:`benchmarks.scale.read_scale_run` of the job's run
directory, whose ``bench.json`` holds the job's wall from Ray's job start to end),
``speedup`` (:func:`benchmarks.scale.speedup`: per step the one-CPU wall over the two-node
wall, ``karp_flatt`` the serial fraction the GA stages' speedup implies, ``amdahl_2`` the
speedup the two-node run's measured serial fraction predicts), ``check`` — the GA stages'
measured speedup over ``amdahl_2`` (1.0: the projection holds at two CPUs), the 64-CPU
efficiency projected from the driver's serial fraction and the one the Karp–Flatt fraction
gives — and ``tables_equal`` (the two runs bit for bit, :func:`benchmarks.wind.compare_runs`).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from benchmarks.cluster import Cluster, working_dir
from benchmarks.load import job_wall_s
from benchmarks.machine import load_average
from benchmarks.plan import BENCH_JSON
from benchmarks.scale import amdahl_efficiency, read_scale_run, speedup

__all__ = ["main", "run"]

#: The nodes of the cluster and the CPUs of each.
NODES, CPUS_PER_NODE = 2, 1


def _plan(cluster: Cluster, wd: Path, scenario: str, budget: str, seed: int, cpus: int,
          dest: Path, uavs: int) -> Path:
    """One job; its run directory, with a ``bench.json`` of the job's wall."""
    job = cluster.submit(wd, [sys.executable, "-m", "orchestrator", "run", scenario,
                              "--budget", budget, "--seed", str(seed), "--cpus", str(cpus),
                              "--out", str(dest), "--quiet"])
    load0 = load_average()
    info = cluster.wait([job], timeout_s=7200)[job]
    if info["status"] != "SUCCEEDED":
        raise RuntimeError(f"the --cpus {cpus} job: {info['status']}\n"
                           + cluster.logs(job)[-4000:])
    (dest / BENCH_JSON).write_text(json.dumps({
        "uavs": uavs, "cpus": cpus, "wall_s": job_wall_s(info), "returncode": 0,
        "load_before": load0, "load_after": load_average()}))
    return dest


def run(work: Path, scenario: str, budget: str, seed: int) -> dict:
    """Both jobs on one two-node cluster; the figures (module docstring)."""
    import results
    from benchmarks.wind import compare_runs
    from scenarios.loader import load_scenario

    wd = working_dir(work, {})
    uavs = len(load_scenario(wd / scenario).uavs)
    with Cluster(work, cpus=CPUS_PER_NODE) as cluster:
        node = cluster.add_node(CPUS_PER_NODE, work / "node2.log")
        try:
            one = _plan(cluster, wd, scenario, budget, seed, 1, work / "nodes-c1", uavs)
            two = _plan(cluster, wd, scenario, budget, seed, NODES * CPUS_PER_NODE,
                        work / f"nodes-c{NODES * CPUS_PER_NODE}", uavs)
        finally:
            node.stop()
    runs = [read_scale_run(one), read_scale_run(two)]
    sp = speedup(*runs)
    kf = sp["karp_flatt"]
    runtime = results.read_run_json(two)["runtime"]
    return {
        "benchmark": "nodes", "scenario": scenario, "budget": budget, "seed": seed,
        "nodes": NODES, "cpus_per_node": CPUS_PER_NODE,
        "node_ips": runtime.get("nodes"), "evaluators": runtime.get("evaluators"),
        "runs": runs, "speedup": sp,
        "check": {"ga_speedup_over_amdahl_2": (sp["ga_stages"] / sp["amdahl_2"]
                                               if sp["ga_stages"] and sp["amdahl_2"] else None),
                  "projected_efficiency_64_driver": runs[1]["projected_efficiency_64"],
                  "projected_efficiency_64_karp_flatt": amdahl_efficiency(kf)},
        "tables_equal": compare_runs(one, two)["bit_for_bit"],
    }


def main(argv=None) -> int:
    """``uavplan bench nodes [--scenario F] [--budget B] [--seed S] [--work DIR]``."""
    p = argparse.ArgumentParser(prog="uavplan bench nodes", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="scenarios/paper-s1.yaml",
                   help="a scenario of the project, relative to its root")
    p.add_argument("--budget", default="quick")
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--work", type=Path, help="folder for the cluster's runs (default: a "
                                            "temporary folder, removed)")
    args = p.parse_args(argv)
    if args.work is not None:
        args.work.mkdir(parents=True, exist_ok=True)
        print(json.dumps(run(args.work.resolve(), args.scenario, args.budget, args.seed)))
        return 0
    with tempfile.TemporaryDirectory(prefix="uavplan-nodes-") as tmp:
        print(json.dumps(run(Path(tmp), args.scenario, args.budget, args.seed)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
