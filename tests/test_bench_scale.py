"""``uavplan bench scale``: the JSON assembled from hand-made run directories (no planning)."""

import json
import os
from pathlib import Path

import pytest

from benchmarks import scale
from results.runinfo import write_run_json
from results.writer import ResultsWriter

GOOD = {"forbidden_s": 0.0, "outside_roi_s": 0.0, "final_error_ft": 50.0,
        "final_alt_error_ft": 20.0, "dr_visited": 2, "dr_assigned": 2, "min_agl_ft": 400.0,
        "info": 1000.0, "fitness_ref": 900.0, "info_bound": 4000.0, "over_dr_s": 120.0,
        "over_new_dr_s": 80.0, "fr_clearance_ft": 500.0, "edge_clearance_ft": 400.0,
        "energy_ft_lbf": 1e4, "path_length_ft": 2e4, "mission_time_s": 300.0}
GB = 1024 ** 3


def _serial(team_map, migration, checkpoint, tables):
    parts = {"team_map": team_map, "migration": migration, "checkpoint": checkpoint,
             "tables": tables}
    return {**parts, "total": sum(parts.values())}


def make_run(out, uavs, cpus, *, walls=(100.0, 200.0), serial=(1.0, 4.0), status="done",
             final_error_ft=50.0, rss_gb=2.0, pss_gb=1.0, with_serial=True, returncode=0):
    """A run directory like the bench's: ``run.json``, ``bench.json``, ``summary``."""
    run_dir = Path(out) / scale.run_name(uavs, cpus)
    runtime = {}
    for st, wall, ser in zip(("seed", "final"), walls, serial, strict=True):
        runtime[st] = {"wall_s": wall, "evaluations": 10 * wall, "evals_per_s": 10.0,
                       "epochs": 4, "checkpoint_s": ser / 4, "team_serial_s": ser / 2}
        if with_serial:
            runtime[st]["serial_s"] = _serial(ser / 2, ser / 8, ser / 4, ser / 8)
    info = {"status": status, "runtime": runtime,
            "timings": {"survey_s": 50.0 * 2 / cpus, "route_search_s": 40.0, "seed_s": walls[0],
                        "final_s": walls[1], "mtsp_s": 2.0, "tables_s": 3.0},
            "kernels": {"waited_s": 0.5}}
    if status != "done":
        info["error"] = "RuntimeError: boom"
    write_run_json(run_dir, info)
    if status == "done":
        ids = [f"UAV{i + 1}" for i in range(uavs)]
        rows = [{"stage": st, "uav_id": u, **GOOD} for st in ("seed", "survey") for u in ids]
        rows += [{"stage": "final", "uav_id": u, **GOOD, "final_error_ft": final_error_ft}
                 for u in ids]
        rows += [{"stage": st, "uav_id": "team", **GOOD} for st in ("seed", "survey", "final")]
        ResultsWriter(run_dir).write("summary", rows, part="0")
    wall = sum(walls) + 100.0
    bench = {"scenario": f"fleet{uavs}", "budget": "quick", "seed": 3, "variant": "proposed",
             "uavs": uavs, "cpus": cpus, "scenario_args": scale.fleet_args(uavs, 7),
             "wall_s": wall, "returncode": returncode, "load_before": 1.0, "load_after": 2.0,
             "load_mean": 1.5, "load_max": 2.5, "samples": int(wall),
             "tree_rss_peak_bytes": rss_gb * GB, "tree_pss_peak_bytes": pss_gb * GB,
             "driver_rss_peak_bytes": 0.5 * GB}
    if returncode:
        bench["stderr_tail"] = "Traceback ... RuntimeError: boom"
    (run_dir / "bench.json").write_text(json.dumps(bench))
    return run_dir


def test_amdahl_efficiency_at_the_issue_s_fractions():
    assert scale.amdahl_efficiency(0.01) == pytest.approx(1 / (0.64 + 0.99))
    assert scale.amdahl_efficiency(0.01) >= 0.6
    assert scale.amdahl_efficiency(0.03) == pytest.approx(0.346, abs=1e-3)
    assert scale.amdahl_efficiency(0.0) == 1.0
    assert scale.amdahl_efficiency(None) is None


def test_fleets_grow_their_drs_and_roi_with_the_uavs():
    args = [scale.fleet_args(n, 7) for n in (2, 4, 8, 16)]
    assert [a["drs"] for a in args] == [4, 8, 16, 32]
    assert [a["frs"] for a in args] == [1, 2, 4, 8]
    assert [a["roi_ft"] for a in args] == [11000, 15000, 21000, 30000]
    assert all(a["seed"] == 7 for a in args)


def test_assemble_reports_walls_serial_memory_speedup_and_targets(tmp_path):
    dirs = [make_run(tmp_path, 2, 2),
            make_run(tmp_path, 4, 2, walls=(200.0, 400.0), serial=(2.0, 4.0)),
            make_run(tmp_path, 4, 1, walls=(360.0, 720.0), serial=(2.0, 4.0)),
            make_run(tmp_path, 16, 2, walls=(400.0, 800.0), serial=(4.0, 8.0), rss_gb=6.0,
                     pss_gb=3.0)]
    report = json.loads(json.dumps(scale.assemble(dirs, cpus=2, cpus_compare=4)))
    runs = {r["name"]: r for r in report["runs"]}
    assert [r["name"] for r in report["runs"]] == ["fleet2-c2", "fleet4-c1", "fleet4-c2",
                                                   "fleet16-c2"]
    r = runs["fleet4-c2"]
    assert r["status"] == "done" and r["tolerances"] == {"met": True, "failures": []}
    assert r["walls"]["survey_s"] == 50.0 and r["walls"]["kernels_waited_s"] == 0.5
    final = r["stages"]["final"]
    assert final["serial_s"]["total"] == pytest.approx(4.0)
    assert final["serial_s"]["team_map"] == pytest.approx(2.0)
    assert final["serial_s_per_epoch"] == pytest.approx(1.0)
    assert final["serial_fraction"] == pytest.approx(0.01)
    assert r["serial_s"] == pytest.approx(6.0) and r["ga_wall_s"] == pytest.approx(600.0)
    assert r["serial_s_per_epoch"] == pytest.approx(6.0 / 8)
    assert r["serial_fraction"] == pytest.approx(0.01)
    assert r["projected_efficiency_64"] == pytest.approx(scale.amdahl_efficiency(0.01))
    assert r["driver_steps_s"] == pytest.approx(5.0) and r["run_serial_s"] == pytest.approx(11.0)
    assert r["run_serial_fraction"] == pytest.approx(11.0 / 700.0)
    m = r["memory"]
    assert m["tree_rss_peak_gb"] == pytest.approx(2.0) and m["tree_pss_per_uav_gb"] == 0.25
    assert m["driver_rss_peak_gb"] == pytest.approx(0.5)
    assert m["within_limit_rss"] and m["within_limit_pss"]
    assert r["load"] == {"before": 1.0, "after": 2.0, "mean": 1.5, "max": 2.5}

    sp = report["speedup"]
    assert sp["uavs"] == 4 and sp["runs"] == ["fleet4-c1", "fleet4-c2"]
    assert sp["ga_stages"] == pytest.approx(1.8) and sp["survey"] == pytest.approx(2.0)
    assert sp["karp_flatt"] == pytest.approx(2 / 1.8 - 1)
    assert sp["amdahl_2"] == pytest.approx(2 / 1.01)
    assert sp["end_to_end"] == pytest.approx(1180.0 / 700.0)

    t = report["targets"]
    assert t["uavs"] == 16 and t["completes"] and t["tolerances_met"]
    assert t["memory_within_limit_rss"] is False and t["memory_within_limit_pss"] is True
    assert t["serial_fraction"] == pytest.approx(0.01) and t["serial_fraction_ok"]
    assert t["efficiency_ok"]


def test_a_missed_tolerance_and_a_failed_run_are_reported(tmp_path):
    miss = make_run(tmp_path, 2, 2, final_error_ft=500.0)
    failed = make_run(tmp_path, 8, 2, status="failed", returncode=1)
    report = scale.assemble([miss, failed], cpus=2, cpus_compare=4)
    runs = {r["uavs"]: r for r in report["runs"]}
    assert not runs[2]["tolerances"]["met"]
    assert {f["tolerance"] for f in runs[2]["tolerances"]["failures"]} == {"final_error_ft"}
    assert runs[8]["status"] == "failed" and runs[8]["error"] == "RuntimeError: boom"
    assert not runs[8]["tolerances"]["met"]
    assert report["speedup"] is None  # no 4-UAV pair
    assert report["targets"]["uavs"] == 8 and not report["targets"]["completes"]


def test_a_run_json_without_serial_seconds_has_none(tmp_path):
    r = scale.read_scale_run(make_run(tmp_path, 2, 2, with_serial=False))
    assert r["stages"]["seed"]["serial_s"] is None
    assert r["serial_s"] is None and r["serial_fraction"] is None
    assert r["projected_efficiency_64"] is None


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="samples /proc")
def test_the_sampler_reads_this_process():
    s = scale.sample_tree(os.getpid())
    assert s["processes"] >= 1 and s["rss"] > 0 and s["driver_hwm"] >= s["driver_rss"] > 0


def test_the_bench_is_registered():
    from orchestrator.cli import _BENCHES

    assert _BENCHES["scale"] == "benchmarks.scale"


def test_collect_reads_a_run_still_going(tmp_path):
    make_run(tmp_path, 2, 2)
    going = tmp_path / scale.run_name(16, 2)
    write_run_json(going, {"status": "running", "runtime": {}, "timings": {"survey_s": 9.0}})
    report = scale.collect(tmp_path)
    runs = {r["name"]: r for r in report["runs"]}
    assert runs["fleet16-c2"]["uavs"] == 16 and runs["fleet16-c2"]["status"] == "running"
    assert runs["fleet16-c2"]["walls"] == {"survey_s": 9.0}
    assert not runs["fleet16-c2"]["tolerances"]["met"]
    assert report["targets"]["uavs"] == 16 and not report["targets"]["completes"]
