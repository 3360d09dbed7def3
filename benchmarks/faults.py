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

``--soak`` runs the soak instead: one uninterrupted run of ``--scenario`` at ``--budget``
(default paper-s1, standard), then the same run with its driver SIGKILLed from outside at
``--kills`` random moments and resumed each time (``uavplan resume``) until it finishes. The
moments come from a Generator of ``--seed``: the ``k``-th lies in the ``k``-th of ``--kills``
equal parts of the uninterrupted run's wall time (uniformly within its middle 70 %), counted
in the killed run's own driver time, restarts included (a kill before the run directory
was written leaves nothing to resume: the run starts again). The soak is survived when
every kill hit a running driver and the final tables equal the uninterrupted run's
(``wall_s`` aside).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.machine import ROOT, load_average, snapshot
from scenarios import small_tiny

__all__ = ["main", "run", "soak"]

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
        cost = _checkpoint_cost(json.loads((cost_dir / "run.json").read_text()))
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


def _checkpoint_cost(info: dict) -> dict:
    """Per stage: seconds spent checkpointing, the stage's wall time, their ratio."""
    return {stage: {"checkpoint_s": st["checkpoint_s"], "wall_s": st["wall_s"],
                    "fraction": st["checkpoint_s"] / st["wall_s"]}
            for stage, st in info["runtime"].items()
            if isinstance(st, dict) and "checkpoint_s" in st}


def _where(run_dir: Path) -> dict:
    """The newest epoch checkpoint of every stage and UAV (what a resume continues from)."""
    out = {}
    root = run_dir / "checkpoint"
    for stage in ("seed", "final"):
        if (root / stage / "done.json").is_file():
            out[stage] = "done"
            continue
        uavs = [u for u in sorted((root / stage).glob("*")) if any(u.glob("e*.json"))]
        epochs = {u.name: max(int(p.stem[1:]) for p in u.glob("e*.json")) for u in uavs}
        if epochs:
            out[stage] = epochs
    return out


class _Driver:
    """``python -m orchestrator ARGS --quiet`` in its own process group (its local Ray too)."""

    def __init__(self, code: Path, args: list[str], log: Path):
        env = dict(os.environ, PYTHONPATH=str(code), UAVPLAN_FAULTS="")
        self.log = open(log, "ab")  # closed in run_for
        self.t0 = time.perf_counter()
        self.proc = subprocess.Popen([sys.executable, "-m", "orchestrator", *args, "--quiet"],
                                     cwd=code, env=env, stdout=self.log, stderr=self.log,
                                     start_new_session=True)

    def run_for(self, seconds: float | None) -> tuple[int, float, bool]:
        """Let it run ``seconds`` (``None``: to its end), then SIGKILL the driver.

        Returns ``(exit status, seconds it ran, whether the kill hit it running)``; what is
        left of its process group (its local Ray) is ended afterwards.
        """
        killed = False
        try:
            self.proc.wait(timeout=seconds)
        except subprocess.TimeoutExpired:
            os.kill(self.proc.pid, signal.SIGKILL)  # the driver alone, as a crash would
            self.proc.wait()
            killed = True
        ran = time.perf_counter() - self.t0
        time.sleep(5.0)  # Ray's own reaper ends the instance; then whatever is left of it
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.log.close()
        return self.proc.returncode, ran, killed


def soak(scenario: str = "scenarios/paper-s1.yaml", budget: str = "standard", kills: int = 3,
         seed: int = 2024) -> dict:
    """Run the soak (module docstring); its JSON object."""
    import numpy as np

    t0 = time.perf_counter()
    load0 = load_average()
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory(prefix="bench-soak-") as tmp:
        tmp = Path(tmp)
        code = snapshot(tmp / "code")
        path = str(ROOT / scenario)
        ref = tmp / "reference"
        rc, ref_s, _ = _Driver(code, ["run", path, "--budget", budget, "--out", str(ref)],
                               tmp / "reference.log").run_for(None)
        assert rc == 0, (tmp / "reference.log").read_text()[-3000:]
        parts = (np.arange(kills) + rng.uniform(0.15, 0.85, kills)) / kills
        moments = (parts * ref_s).tolist()  # in the killed run's driver time
        run_dir, log = tmp / "killed", tmp / "killed.log"
        events, spent = [], 0.0
        args = ["run", path, "--budget", budget, "--out", str(run_dir)]
        for k in range(kills + 1):
            due = None if k == kills else max(0.0, moments[k] - spent)
            rc, ran, killed = _Driver(code, args, log).run_for(due)
            spent += ran
            events.append({"process": args[0], "ran_s": ran, "exit": rc, "killed": killed,
                           "at_s": spent, "continues_from": _where(run_dir)})
            if not killed:
                break
            if (run_dir / "run.json").is_file():
                args = ["resume", str(run_dir)]
            else:  # killed before the run directory was written: nothing to resume
                shutil.rmtree(run_dir, ignore_errors=True)
        info = json.loads((run_dir / "run.json").read_text())
        tables = _compare(ref, run_dir) if info["status"] == "done" else None
        ref_info = json.loads((ref / "run.json").read_text())
    kills_done = sum(e["killed"] for e in events)
    same = tables is not None and all(t["equal"] for t in tables.values())
    return {
        "benchmark": "faults-soak",
        "scenario": scenario, "budget": budget, "seed": seed,
        "kill_moments_s": moments,
        "kills": kills_done,
        "survived": same and kills_done == kills and events[-1]["exit"] == 0,
        "rows_lost": None if tables is None else sum(t["missing"] + t["doubled"]
                                                     for t in tables.values()),
        "tables": tables,
        "processes": events,
        "resumes": len(info.get("resumed_utc", [])),
        "reference_wall_s": ref_s,
        "killed_run_wall_s": spent,
        "checkpoint_cost": _checkpoint_cost(ref_info),
        "wall_s": time.perf_counter() - t0,
        "load_before": load0,
        "load_after": load_average(),
        "cpu_count": os.cpu_count(),
    }


def main(argv=None) -> int:
    """Print :func:`run`'s (or, with ``--soak``, :func:`soak`'s) JSON object."""
    ap = argparse.ArgumentParser(prog="uavplan bench faults", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="scenarios/paper-s1.yaml",
                    help="scenario of the checkpoint-cost run (and of the soak)")
    ap.add_argument("--budget", choices=("quick", "standard", "paper"),
                    help="budget of that run (default quick; the soak's: standard)")
    ap.add_argument("--soak", action="store_true",
                    help="the soak: a run killed at random moments and resumed each time")
    ap.add_argument("--kills", type=int, default=3, help="the soak's kills (default 3)")
    ap.add_argument("--seed", type=int, default=2024, help="seed of the soak's kill moments")
    args = ap.parse_args(argv)
    if args.soak:
        if args.kills < 1:
            ap.error("--kills must be >= 1")
        out = soak(args.scenario, args.budget or "standard", args.kills, args.seed)
    else:
        out = run(args.scenario, args.budget or "quick")
    json.dump(out, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    raise SystemExit(main())
