"""The corpus of broken scenarios: each fails with its expected messages and exit status 2."""

import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.cli import main
from scenarios.loader import ScenarioError, load_scenario

BROKEN = Path(__file__).parent / "broken"
CASES = sorted(BROKEN.glob("*.yaml"))


def _expected(path: Path) -> list[str]:
    return [
        line.split(":", 1)[1].strip()
        for line in path.read_text().splitlines()
        if line.startswith("# expect:")
    ]


def _needs_flight_model(path: Path) -> bool:
    return path.stem == "envelope"


def test_corpus_is_large_enough():
    assert len(CASES) >= 15


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_broken_scenario_reports_expected_problems(path):
    if _needs_flight_model(path):
        pytest.importorskip("planning.flight.autopilot")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    problems = info.value.problems
    for expected in _expected(path):
        assert any(expected in p for p in problems), (expected, problems)


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_cli_exit_status_2(path, capsys):
    if _needs_flight_model(path):
        pytest.importorskip("planning.flight.autopilot")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert all(e in err for e in _expected(path))


def test_several_problems_reported_at_once():
    with pytest.raises(ScenarioError) as info:
        load_scenario(BROKEN / "several_problems.yaml")
    assert len(info.value.problems) == 3


def test_cli_subprocess_has_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "validate", str(BROKEN / "final_in_fr.yaml")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "uavs[1].final: inside forbidden region FR2" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_missing_file(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_validate_prints_summary(capsys):
    from scenarios import shipped

    assert main(["validate", str(shipped("paper-s1"))]) == 0
    out = capsys.readouterr().out
    assert "desired   14 regions" in out and "forbidden 13 regions" in out
    assert "UAV3" in out and "terrain" in out
