"""Kernel warm-up in groups (planning.warmup) and ``uavplan warmup``.

Fast: the scheduling and the timings are checked with stand-in groups; one child process
compiles (or loads) the terrain group for real.
"""

from __future__ import annotations

import subprocess
import sys
import time
from concurrent.futures import Future

import pytest

from orchestrator.cli import main
from planning import warmup

#: What the single-process warm-up compiled before the groups (its timing keys).
OLD_GROUPS = {"flight_objective", "terrain", "final_operators", "route_follower", "wind"}


def test_groups_cover_the_single_process_warm_up():
    assert OLD_GROUPS <= set(warmup.groups_for(wind=True))
    assert "wind" not in warmup.groups_for(wind=False)
    assert set(warmup.groups_for(wind=True)) - set(warmup.groups_for(wind=False)) == {
        "wind", "wind_second", "wind_finish"}
    order = [g.name for g in warmup.GROUPS]
    for i, g in enumerate(warmup.GROUPS):
        assert callable(getattr(warmup, g.warm)), g.name
        assert all(d in order[:i] for d in g.needs), g.name  # one process: GROUPS order
        assert g.wind or not any(warmup._group(d).wind for d in g.needs), g.name


@pytest.mark.parametrize("wind", [False, True])
@pytest.mark.parametrize("workers", [1, 2, 3, 8])
def test_lanes_hold_every_group_once_after_what_it_needs(wind, workers):
    names = warmup.groups_for(wind)
    lanes = warmup.plan_lanes(names, workers)
    assert 1 <= len(lanes) <= workers
    flat = [n for lane in lanes for n in lane]
    assert sorted(flat) == sorted(names)
    assert all(lanes)  # no empty lanes
    # Each group's estimated start, lanes waiting for the needs other lanes compile.
    start, end = {}, {}
    while len(end) < len(names):
        for lane in lanes:
            t = 0.0
            for n in lane:
                needs = warmup._group(n).needs
                if not all(d in end for d in needs):
                    break
                t = max([t, *(end[d] for d in needs)])
                start[n], end[n] = t, t + warmup._group(n).cost_s
                t = end[n]
    for n in names:  # never before what it calls is in the cache
        assert all(end[d] <= start[n] for d in warmup._group(n).needs), n
    if workers >= 2:  # the flight's two costly units first, side by side (in wind too)
        where = {n: (i, lane.index(n)) for i, lane in enumerate(lanes) for n in lane}
        assert where["flight_finish"][0] != where["flight_second"][0]
        assert where["flight_finish"][1] == where["flight_second"][1] == 0
        assert max(end.values()) < sum(warmup._group(n).cost_s for n in names)


def test_two_cores_compile_the_two_units_first_and_what_flies_after_them():
    lanes = warmup.plan_lanes(warmup.groups_for(False), 2)
    assert lanes == [["flight_finish", "flight_objective", "route_follower"],
                     ["flight_second", "final_operators", "terrain"]]


def test_a_lane_waits_for_what_another_lane_compiles(monkeypatch, tmp_path):
    monkeypatch.setenv("UAVPLAN_CACHE", str(tmp_path))
    ran = []
    monkeypatch.setattr(warmup, "_warm_flight_objective", lambda: ran.append("objective"))
    t0 = time.monotonic()
    out = warmup.warm_lane(["flight_objective"], elsewhere=["flight_second"], wait_s=0.5)
    assert ran == ["objective"] and out["flight_objective_s"] >= 0.5  # waited, then compiled
    assert time.monotonic() - t0 < 5.0
    warmup._mark_warmed("flight_second")
    warmup._mark_warmed("flight_finish")
    out = warmup.warm_lane(["flight_objective"], elsewhere=["flight_second"], wait_s=60.0)
    assert out["flight_objective_s"] < 0.5  # its needs in the cache: no wait


def test_plan_lanes_rejects_unknown_groups():
    with pytest.raises(ValueError, match="unknown kernel group"):
        warmup.plan_lanes(["flight_objective", "nope"], 2)


def test_warm_kernels_runs_every_group_and_sums_them(monkeypatch):
    ran = []
    for g in warmup.GROUPS:
        monkeypatch.setattr(warmup, g.warm, lambda name=g.name: ran.append(name))
    out = warmup.warm_kernels(wind=True)
    assert ran == list(warmup.groups_for(wind=True))
    assert set(out) == {f"{n}_s" for n in ran} | {"total_s", "compile_cpu_s"}
    assert out["compile_cpu_s"] == pytest.approx(sum(out[f"{n}_s"] for n in ran))
    assert all(isinstance(v, float) for v in out.values())  # bench.children rounds them
    ran.clear()
    assert "wind_s" not in warmup.warm_kernels(wind=False) and "wind" not in ran
    assert "wind_finish" not in ran


def test_start_warm_up_compiles_in_a_child_process():
    timings = warmup.start_warm_up(groups=("terrain",), workers=2).result(timeout=300)
    assert set(timings) == {"terrain_s", "total_s", "compile_cpu_s"}
    assert timings["compile_cpu_s"] == pytest.approx(timings["terrain_s"])
    assert timings["total_s"] >= timings["terrain_s"]


def _done(timings):
    f = Future()
    f.set_result(timings)
    return f


@pytest.mark.parametrize("wind", [False, True])
def test_cli_warmup_prints_every_group(monkeypatch, capsys, wind):
    seen = {}

    def fake(wind=False, workers=None, groups=None):
        seen["groups"] = tuple(groups)
        return _done({**{f"{n}_s": 1.5 for n in groups}, "total_s": 2.0,
                      "compile_cpu_s": 1.5 * len(groups)})

    monkeypatch.setattr(warmup, "start_warm_up", fake)
    assert main(["warmup", *(["--wind"] if wind else [])]) == 0
    assert seen["groups"] == warmup.groups_for(wind)
    printed = capsys.readouterr().out
    for name in warmup.groups_for(wind):
        assert name in printed
    assert ("wind" in printed.split()) == wind
    assert "wall" in printed and "compile" in printed


def test_cli_warmup_unknown_group_is_bad_input(capsys):
    assert main(["warmup", "--group", "nope"]) == 2
    assert "unknown kernel group" in capsys.readouterr().err


def test_uavplan_warmup_command_exits_0():
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "warmup", "--group",
                           "terrain"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "terrain" in done.stdout and "wall" in done.stdout


def test_a_second_run_starts_no_warm_up_for_groups_already_in_the_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("UAVPLAN_CACHE", str(tmp_path))
    assert warmup.warmed(("terrain", "wind")) == ()
    warmup._mark_warmed("terrain")
    assert warmup.warmed(("terrain", "wind")) == ("terrain",)

    def no_process(*args, **kwargs):
        raise AssertionError("a warm-up process started for a group in the cache")

    monkeypatch.setattr(warmup, "ProcessPoolExecutor", no_process)
    future = warmup.start_warm_up(groups=("terrain",), skip_warmed=True)
    assert future.done()
    assert future.result() == {"total_s": pytest.approx(0.0, abs=0.1), "compile_cpu_s": 0.0,
                               "warmed": ["terrain"]}
    with pytest.raises(AssertionError, match="warm-up process started"):
        warmup.start_warm_up(groups=("terrain", "wind"), skip_warmed=True)
    # the marker names numba's version: another numba compiles again
    monkeypatch.setattr("numba.__version__", "0.0.0")
    assert warmup.warmed(("terrain",)) == ()
