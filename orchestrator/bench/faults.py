"""``uavplan bench faults``: faults injected, survived, rows lost; the cost of checkpointing.

Every run is ``python -m orchestrator run`` in a subprocess on a snapshot of the code, with
its own local Ray. On a small variant of ``scenarios/tiny.yaml`` (two short GA stages, many
epochs):

``reference``
    An uninterrupted run.
``actors``
    ``UAVPLAN_FAULTS`` kills an island and an evaluator in the seed stage and again in the
    final stage (:mod:`orchestrator.faults`).
``driver``
    The driver is SIGKILLed in the seed stage and, after ``uavplan resume``, again in the final
    stage; a second resume finishes the run.

A fault is *survived* when its run finishes and every table equals the reference's
(``wall_s`` aside): no generation, elite or operator row is missing, doubled or different.
``rows_lost`` counts the reference rows a faulty run lacks plus the rows it holds twice.

The cost of checkpointing is measured on a run of ``--scenario`` at ``--budget`` (default
paper-s1, quick): per stage, the driver's seconds spent fetching island states and writing
checkpoints over the stage's wall time (target <= 0.03).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from orchestrator.bench.machine import ROOT, load_average, snapshot
from scenarios import small_tiny

__all__ = ["main", "run"]

_TABLES = ("generations", "elites", "operators", "summary")


def _small_tiny(dest: Path) -> Path:
    return small_tiny(dest, seed_generations=8, final_generations=8, same_result_limit=20)


def _orchestrator(code: Path, args: list[str], faults: str = "") -> int:
    env = dict(os.environ, PYTHONPATH=str(code), UAVPLAN_FAULTS=faults)
    proc = subprocess.run([sys.executable, "-m", "orchestrator", *args, "--quiet"], cwd=code,
                          env=env, capture_output=True, text=True)
    return proc.returncode


def _compare(reference: Path, run: Path) -> dict:
    """Rows the run lacks, holds twice or holds differently, per table."""
    import pandas as pd

    import results
    from results.schemas import table_spec

    out = {}
    for table in _TABLES:
        keys = list(table_spec(table).key)
        a = results.load(reference, table).drop(columns=["wall_s"], errors="ignore")
        b = results.load(run, table).drop(columns=["wall_s"], errors="ignore")
        doubled = int(b.duplicated(subset=keys).sum())
        merged = a.merge(b.drop_duplicates(subset=keys), on=keys, how="left",
                         suffixes=("", "_b"), indicator=True)
        missing = int((merged["_merge"] == "left_only").sum())
        try:
            pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True))
            same = True
        except AssertionError:
            same = False
        out[table] = {"missing": missing, "doubled": doubled, "equal": same}
    return out


def run(scenario: str = "scenarios/paper-s1.yaml", budget: str = "quick") -> dict:
    """Run the benchmark; its JSON object (module docstring)."""
    t0 = time.perf_counter()
    load0 = load_average()
    with tempfile.TemporaryDirectory(prefix="bench-faults-") as tmp:
        tmp = Path(tmp)
        code = snapshot(tmp / "code")
        small = _small_tiny(tmp / "faults.yaml")
        runs = {}

        ref = tmp / "reference"
        assert _orchestrator(code, ["run", str(small), "--out", str(ref)]) == 0

        actors = tmp / "actors"
        spec = "island@seed:1,evaluator@seed:2,island@final:1,evaluator@final:2"
        rc = _orchestrator(code, ["run", str(small), "--out", str(actors)], spec)
        runs["actors"] = {"faults": spec.split(","), "exit": rc}

        driver = tmp / "driver"
        codes = [_orchestrator(code, ["run", str(small), "--out", str(driver)],
                               "driver@seed:2"),
                 _orchestrator(code, ["resume", str(driver)], "driver@final:2"),
                 _orchestrator(code, ["resume", str(driver)])]
        runs["driver"] = {"faults": ["driver@seed:2", "driver@final:2"], "exit": codes}

        injected = survived = lost = 0
        for name, path in (("actors", actors), ("driver", driver)):
            info = json.loads((path / "run.json").read_text())
            tables = _compare(ref, path) if info["status"] == "done" else None
            ok = tables is not None and all(t["equal"] for t in tables.values())
            n = len(runs[name]["faults"])
            injected += n
            survived += n if ok else 0
            if tables is not None:
                lost += sum(t["missing"] + t["doubled"] for t in tables.values())
            runs[name].update(status=info["status"], tables=tables, survived=ok,
                              events=[e["event"] for e in info.get("faults", [])])

        cost_dir = tmp / "cost"
        assert _orchestrator(code, ["run", str(ROOT / scenario), "--budget", budget,
                                    "--out", str(cost_dir)]) == 0
        info = json.loads((cost_dir / "run.json").read_text())
        cost = {stage: {"checkpoint_s": st["checkpoint_s"], "wall_s": st["wall_s"],
                        "fraction": st["checkpoint_s"] / st["wall_s"]}
                for stage, st in info["runtime"].items()
                if isinstance(st, dict) and "checkpoint_s" in st}
    worst = max(c["fraction"] for c in cost.values())
    return {
        "benchmark": "faults",
        "faults_injected": injected,
        "faults_survived": survived,
        "rows_lost": lost,
        "runs": runs,
        "checkpoint_cost": {"scenario": scenario, "budget": budget, "stages": cost,
                            "worst_fraction": worst, "target": 0.03, "ok": worst <= 0.03},
        "wall_s": time.perf_counter() - t0,
        "load_before": load0,
        "load_after": load_average(),
        "cpu_count": os.cpu_count(),
    }


def main(argv=None) -> int:
    """Print :func:`run`'s JSON object."""
    ap = argparse.ArgumentParser(prog="uavplan bench faults", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="scenarios/paper-s1.yaml",
                    help="scenario of the checkpoint-cost run")
    ap.add_argument("--budget", default="quick", choices=("quick", "standard", "paper"))
    args = ap.parse_args(argv)
    json.dump(run(args.scenario, args.budget), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    raise SystemExit(main())
