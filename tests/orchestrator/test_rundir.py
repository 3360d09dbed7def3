"""``runs/latest``: kept by runs without ``--out``, replaced atomically, read by every command.

No planner run: run directories are claimed with :func:`orchestrator.rundir.open_run` on a
stand-in of the prepared run, or written by hand (a ``run.json``).
"""

import os
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest

from orchestrator.cli import main
from orchestrator.rundir import LATEST, LATEST_FILE, open_run, point_latest, resolve_run_dir
from results.runinfo import read_run_json, write_run_json
from scenarios import load_scenario, shipped


def _prep(out=None):
    """What :func:`open_run` reads of a prepared run: tiny.yaml, no ``--out`` by default."""
    return SimpleNamespace(scenario=load_scenario(shipped("tiny")),
                           options=SimpleNamespace(out=out, budget="quick", planner="ga"),
                           workload="imaging", shares={}, timings={"load_s": 0.1})


def _runs(tmp_path, *names) -> list[Path]:
    runs = []
    for name in names:
        (tmp_path / "runs" / name).mkdir(parents=True)
        runs.append(tmp_path / "runs" / name)
    return runs


def _leftovers(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


# ------------------------------------------------------------------ the link


def test_a_run_without_out_becomes_runs_latest(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first, info = open_run(_prep())
    assert info["default_dir"] is True and read_run_json(first)["default_dir"] is True
    link = Path("runs") / LATEST
    assert link.is_symlink() and os.readlink(link) == first.name  # relative: runs/ can move
    second, _ = open_run(_prep())
    assert os.readlink(link) == second.name and second != first
    assert resolve_run_dir("runs/latest") == (tmp_path / second).resolve()
    assert _leftovers(tmp_path / "runs") == []


def test_a_run_with_out_leaves_runs_latest_alone(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    newest, _ = open_run(_prep())
    chosen, info = open_run(_prep(out="runs/mine"))
    assert info["default_dir"] is False and chosen == Path("runs/mine")
    assert os.readlink(Path("runs") / LATEST) == newest.name


def test_resuming_a_default_directory_run_points_latest_back_at_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    older, _ = open_run(_prep())
    open_run(_prep())
    again, info = open_run(_prep(), resolve_run_dir(older), resume=True)
    assert again.resolve() == (tmp_path / older).resolve() and len(info["resumed_utc"]) == 1
    assert os.readlink(Path("runs") / LATEST) == older.name


def test_the_link_is_replaced_by_a_rename_never_missing(tmp_path, monkeypatch):
    old, new = _runs(tmp_path, "old", "new")
    link = point_latest(old)
    seen = []
    real_replace = os.replace

    def spy(src, dst):  # the moment of the swap: the old link is whole, the new one ready
        seen.append((os.readlink(dst), os.readlink(src), Path(src).parent == Path(dst).parent))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    assert point_latest(new) == link == tmp_path / "runs" / LATEST
    assert seen == [("old", "new", True)]
    assert os.readlink(link) == "new" and _leftovers(tmp_path / "runs") == []


def test_a_reader_always_finds_the_link_while_runs_repoint_it(tmp_path):
    a, b = _runs(tmp_path, "a", "b")
    link = point_latest(a)
    stop, seen, failures = threading.Event(), set(), []

    def read():
        while not stop.is_set():
            try:
                seen.add(os.readlink(link))
                assert (link / ".").is_dir()
            except OSError as exc:  # the link missing, even for an instant
                failures.append(exc)

    reader = threading.Thread(target=read)
    reader.start()
    try:
        for k in range(300):
            point_latest(b if k % 2 == 0 else a)
    finally:
        stop.set()
        reader.join()
    assert failures == [] and seen <= {"a", "b"} and seen
    assert os.readlink(link) == "a" and _leftovers(tmp_path / "runs") == []


@pytest.mark.parametrize("kind", ["folder", "file"])
def test_a_latest_that_is_not_a_link_is_left_alone(tmp_path, kind, capsys):
    (run,) = _runs(tmp_path, "run")
    mine = tmp_path / "runs" / LATEST
    if kind == "folder":
        mine.mkdir()
        (mine / "notes.txt").write_text("my own folder\n")
    else:
        mine.write_text("my own file\n")
    assert point_latest(run) is None
    err = capsys.readouterr().err
    assert f"note: {mine} not updated" in err and "is not a symbolic link" in err
    assert not mine.is_symlink()
    if kind == "folder":
        assert [p.name for p in mine.iterdir()] == ["notes.txt"]
        assert (mine / "notes.txt").read_text() == "my own folder\n"
    else:
        assert mine.read_text() == "my own file\n"
    assert _leftovers(tmp_path / "runs") == []


def test_without_symbolic_links_latest_is_a_file_naming_the_run(tmp_path, monkeypatch):
    old, new = _runs(tmp_path, "old", "new")

    def no_symlinks(*args, **kwargs):
        raise OSError(1, "symbolic links need a privilege")

    monkeypatch.setattr(os, "symlink", no_symlinks)
    assert point_latest(old) == tmp_path / "runs" / LATEST_FILE
    assert point_latest(new) == tmp_path / "runs" / LATEST_FILE
    assert (tmp_path / "runs" / LATEST_FILE).read_text() == "new\n"
    assert not (tmp_path / "runs" / LATEST).exists()
    # runs/latest (missing here, the LATEST file on a case-insensitive disk) and runs/LATEST
    assert resolve_run_dir(tmp_path / "runs" / "latest") == new
    assert resolve_run_dir(tmp_path / "runs" / "LATEST") == new


# ------------------------------------------------------------------ resolving


def test_resolve_pins_the_run_the_link_names_now(tmp_path):
    a, b = _runs(tmp_path, "a", "b")
    point_latest(a)
    pinned = resolve_run_dir(tmp_path / "runs" / "latest")
    point_latest(b)  # a new run started meanwhile
    assert pinned == a.resolve() and pinned.is_absolute()
    assert resolve_run_dir(tmp_path / "runs" / "latest") == b.resolve()


def test_resolve_returns_other_paths_as_given(tmp_path):
    (run,) = _runs(tmp_path, "run")
    assert resolve_run_dir(run) == run
    assert resolve_run_dir("runs/nowhere") == Path("runs/nowhere")
    stand_in = tmp_path / "runs" / LATEST_FILE
    for text in ("../run", "/etc", "", "missing"):  # only a folder's bare name beside it
        stand_in.write_text(text + "\n")
        assert resolve_run_dir(stand_in) == stand_in


# ------------------------------------------------------------------ every command reads it


def _latest_run(tmp_path, status: str) -> Path:
    """A hand-made run directory (``run.json`` only) that ``runs/latest`` points at."""
    (run,) = _runs(tmp_path, "tiny-20261223-120000-0a1b2c3d")
    write_run_json(run, {"scenario": {"name": "tiny", "sha256": "0" * 64, "source": None},
                         "settings": {}, "status": status, "seed": 1, "budget": "quick",
                         "created_utc": "2026-12-23T12:00:00+00:00", "default_dir": True})
    point_latest(run)
    return run


def test_resume_reads_runs_latest(tmp_path, monkeypatch, capsys):
    run = _latest_run(tmp_path, "done")
    monkeypatch.chdir(tmp_path)
    assert main(["resume", "runs/latest"]) == 2
    err = capsys.readouterr().err
    assert f"{run.resolve()}: the run is complete; nothing to resume" in err
    assert "Traceback" not in err


def test_robustness_reads_runs_latest(tmp_path, monkeypatch, capsys):
    run = _latest_run(tmp_path, "running")
    monkeypatch.chdir(tmp_path)
    assert main(["robustness", "runs/latest", "--draws", "3"]) == 2
    err = capsys.readouterr().err
    assert f"{run.resolve()}: the run is not finished" in err and "Traceback" not in err


def test_report_reads_runs_latest(tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    run = _latest_run(tmp_path, "running")
    monkeypatch.chdir(tmp_path)
    assert main(["report", "runs/latest"]) == 0
    page = Path(capsys.readouterr().out.strip())
    assert page == run.resolve() / "report" / "report.html" and page.is_file()
