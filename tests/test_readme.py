"""The README's snippets that read a run, run exactly as written against a finished run.

A newcomer copies them after command 1, whose run ``runs/latest`` points at; here
``runs/latest`` points at the session's shared small run.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"

pytestmark = pytest.mark.ray  # the shared run is planned on the session's Ray


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


@pytest.fixture
def newcomer(small_run, tmp_path):
    """A working directory whose ``runs/latest`` is a finished run, as after command 1."""
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "latest").symlink_to(small_run, target_is_directory=True)
    return tmp_path


def test_every_python_snippet_reading_a_run_runs_as_written(newcomer):
    snippets = [b for b in _blocks("python") if "runs/latest" in b]
    assert snippets, "the README shows how to read a run"
    env = {**os.environ, "MPLBACKEND": "Agg"}  # plt.show() draws into a file-less backend
    for code in snippets:
        done = subprocess.run([sys.executable, "-c", code], cwd=newcomer, env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "team" in done.stdout  # print(summary) shows the team rows


def test_the_pandas_one_liner_reads_the_same_table(newcomer):
    line = re.search(r"`(pandas\.read_parquet\(\"runs/latest/[^`]+\))`", README.read_text())
    assert line, "the README names the pandas one-liner"
    code = f"import pandas\nt = {line.group(1)}\nassert len(t) > 0, 'empty'\nprint(len(t))"
    done = subprocess.run([sys.executable, "-c", code], cwd=newcomer, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    assert int(done.stdout.split()[-1]) > 0


def test_report_on_runs_latest_runs_as_written(newcomer, tmp_path_factory):
    import shutil

    lines = [ln.split("#")[0].strip() for b in _blocks("bash") for ln in b.splitlines()]
    cmd = next(ln for ln in lines if ln == "uavplan report runs/latest")
    run = tmp_path_factory.mktemp("readme-report") / "run"
    shutil.copytree((newcomer / "runs" / "latest").resolve(), run)  # report writes into it
    (newcomer / "runs" / "latest").unlink()
    (newcomer / "runs" / "latest").symlink_to(run, target_is_directory=True)
    exe = Path(sys.executable).with_name("uavplan")
    done = subprocess.run([str(exe), *cmd.split()[1:]], cwd=newcomer, capture_output=True,
                          text=True, timeout=600, env={**os.environ, "MPLBACKEND": "Agg"})
    assert done.returncode == 0, done.stderr[-3000:]
    assert (run / "report").is_dir() and any((run / "report").glob("*.png"))
