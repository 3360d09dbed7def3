"""Faults survived (SPEC §8): dead island hosts and evaluators, a killed driver, damaged files.

Every faulty run must end with the tables and plan of an uninterrupted run of the same seed:
the same generations (every one exactly once), elites, operator counts, paths and summary.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from planted import PLANTS
from run_compare import assert_same_run

import results
from orchestrator.faults import ENV, parse_faults
from orchestrator.resume import resume_command
from orchestrator.run import EXIT_BAD_INPUT, EXIT_OK, run_command

pytestmark = [pytest.mark.ray, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scenario(small_scenario):
    """The faulty runs' scenario: the session's shrunken tiny.yaml (``tests/conftest.py``)."""
    return small_scenario


@pytest.fixture(scope="module")
def reference(small_run):
    """The uninterrupted run of :func:`scenario`: the session's shared run (read only here)."""
    return small_run


def test_fault_specs():
    got = parse_faults("island@seed:1, evaluator@final:0,driver@seed:2")
    assert [(f.kind, f.stage, f.epoch) for f in got] == [
        ("island", "seed", 1), ("evaluator", "final", 0), ("driver", "seed", 2)]
    with pytest.raises(ValueError, match="kind@stage:epoch"):
        parse_faults("node@seed:1")


def test_dead_islands_and_evaluators_change_nothing(ray_session, scenario, reference,
                                                    tmp_path, monkeypatch):
    monkeypatch.setenv(ENV, "island@seed:1,evaluator@seed:1,evaluator@final:1,island@final:2")
    out = tmp_path / "run"
    assert run_command([str(scenario), "--out", str(out), "--cpus", "2", "--quiet"]) == EXIT_OK
    assert_same_run(reference, out)
    faults = results.read_run_json(out)["faults"]
    events = [e["event"] for e in faults]
    # an island fault kills the host of UAV1's island 0 (two hosts on two CPUs, each holding
    # one island of each UAV): at least two epochs re-run; an evaluator lost before its
    # replacement is ready can cost one more (the pool waits for the replacement)
    assert events.count("island_host_replaced") == 2 and events.count("epoch_retried") >= 2
    # the final-stage kill comes right after a class's launch, before the class before it is
    # settled (its migration and states): that class's epoch is replayed to the same reports
    assert any(e["event"] == "epoch_replayed" and e["stage"] == "final" for e in faults)
    assert events.count("evaluator_lost") == 2 and events.count("evaluator_replaced") >= 1
    _assert_hosts_islands_replaced(faults)


def _assert_hosts_islands_replaced(faults):
    """Every island of the host killed in the seed stage came back (UAV1's 0 from both kills).

    The seed stage's UAVs all run every epoch, so each island of the killed host is found
    lost, replaced and restored (in the seed stage or when the final stage loads it); in
    the final stage an island of a UAV that stopped before its turn is not needed again.
    """
    lost = [e for e in faults if e["event"] == "island_host_replaced"]
    replaced = {}
    for e in faults:
        if e["event"] == "island_replaced":
            replaced.setdefault(e["actor"], set()).add(f"{e['uav']}/{e['island']}")
    assert all(len(e["islands"]) == 2 for e in lost)  # 4 islands on 2 hosts
    assert replaced[lost[0]["host"]] == set(lost[0]["islands"])
    assert "UAV1/0" in replaced[lost[1]["host"]] <= set(lost[1]["islands"])


@pytest.fixture(scope="module")
def killed(scenario, tmp_path_factory):
    """A run whose driver was SIGKILLed in the final stage (its own local Ray)."""
    out = tmp_path_factory.mktemp("killed") / "run"
    env = dict(os.environ, **{ENV: "driver@final:2"})
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(scenario),
                           "--out", str(out), "--cpus", "2", "--quiet"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    assert results.read_run_json(out)["status"] == "running"
    return out


def _copy(run, tmp_path):
    dest = tmp_path / "run"
    shutil.copytree(run, dest)
    return dest


def test_a_killed_driver_resumes_to_the_same_result(ray_session, reference, killed, tmp_path):
    run = _copy(killed, tmp_path)
    assert resume_command([str(run), "--quiet"]) == EXIT_OK
    assert_same_run(reference, run)
    info = results.read_run_json(run)
    assert info["status"] == "done" and len(info["resumed_utc"]) == 1
    assert info["runtime"]["seed"]["resumed"] == "stage already done"


@pytest.mark.parametrize("damage", ["newest_part", "newest_checkpoint"])
def test_resume_recovers_from_a_damaged_file(ray_session, reference, killed, tmp_path, damage):
    run = _copy(killed, tmp_path)
    if damage == "newest_part":
        parts = sorted((run / "tables" / "generations" / "stage=final").rglob("part-*.parquet"))
        victim = max(parts, key=lambda p: (p.name, str(p)))
    else:
        victim = max((run / "checkpoint" / "final").rglob("e*.npz"), key=lambda p: p.name)
    victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])
    assert resume_command([str(run), "--quiet"]) == EXIT_OK
    assert_same_run(reference, run)
    resumed = [e for e in results.read_run_json(run)["faults"] if e["event"] == "resumed"
               and e["stage"] == "final"]
    assert any(e["skipped"] for e in resumed)  # the damaged epoch was not trusted


@pytest.mark.parametrize("plant", ["pickle_checkpoint", "object_array"])
def test_resume_refuses_a_planted_checkpoint_and_runs_nothing(killed, tmp_path, plant, capsys):
    """A killed run's directory, one epoch checkpoint replaced by one that runs a command."""
    run = _copy(killed, tmp_path)
    marker = tmp_path / "ran"
    folder = run / "checkpoint" / "final" / "UAV1"
    for old in folder.iterdir():
        old.unlink()
    PLANTS[plant](folder, marker)
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert resume_command([str(run), "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "nothing was resumed" in err and "Traceback" not in err
    assert not marker.exists()
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before  # untouched


def test_resume_refuses_what_it_cannot_continue(reference, killed, tmp_path, capsys):
    assert resume_command([str(reference)]) == EXIT_BAD_INPUT
    assert "the run is complete" in capsys.readouterr().err
    assert resume_command([str(tmp_path / "nothing")]) == EXIT_BAD_INPUT
    assert "no run.json" in capsys.readouterr().err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "run.json").write_text(json.dumps({"hello": "world"}))
    assert resume_command([str(foreign)]) == EXIT_BAD_INPUT
    assert "not a uavplan run" in capsys.readouterr().err
    changed = _copy(killed, tmp_path / "changed")
    edited = tmp_path / "edited.yaml"
    edited.write_text((changed / "scenario.yaml").read_text() + "\n# edited\n")
    info = results.read_run_json(changed)
    info["scenario"]["source"] = str(edited)
    (changed / "run.json").write_text(json.dumps(info))
    assert resume_command([str(changed)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "scenario file changed" in err and "Traceback" not in err
