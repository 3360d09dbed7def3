"""``uavplan report``: figures, the self-contained page, its numbers, partial runs, the CLI.

Two kinds of run directories: a real one, planned once per session on a shrunken tiny.yaml on
the shared Ray (the tests using it are marked ``ray`` and ``slow``), and small hand-made ones
written with :class:`results.writer.ResultsWriter` (no Ray, fast).
"""

import math
import shutil
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import results
from results.schemas import COMPONENTS, PATH_COLUMNS, WEIGHTS
from results.writer import ResultsWriter

pytest.importorskip("matplotlib")

from results.report import ReportError, build_report, load_run
from results.report.build import PARTS
from results.report.coverage import coverage_grid, once_per_second

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "scenarios" / "tiny.yaml"
#: Figures of every run (not those needing a later command's tables, like `fly`'s).
FIGURE_KEYS = [p.key for p in PARTS if p.kind == "figure" and not p.needs]


# ------------------------------------------------------------------ fixtures


@pytest.fixture(scope="session")
def real_run(small_run):
    """A real run of a shrunken tiny.yaml: the session's shared run (``tests/conftest.py``),
    read only here (the report goes to a folder of its own)."""
    return small_run


@pytest.fixture(scope="session")
def real_report(real_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("report-out")
    return build_report(real_run, out)


def _path_columns(stage, uav_id, east, north, alt, heading, region=None):
    n = len(east)
    cols = {c: np.zeros(n) for c in PATH_COLUMNS}
    cols.update(t_s=np.round(np.arange(n) * 0.1, 1), east_ft=east, north_ft=north, alt_ft=alt,
                terrain_ft=np.full(n, 100.0), airspeed_fps=np.full(n, 70.0),
                heading_rad=np.full(n, heading), heading_cmd_rad=np.full(n, heading),
                air_course_rad=np.full(n, heading),
                airspeed_cmd_fps=np.full(n, 70.0), alt_cmd_ft=alt)
    cols.update(stage=[stage] * n, uav_id=[uav_id] * n,
                region_id=list(region) if region is not None else [None] * n)
    return cols


def _summary_row(stage, uav_id, **over):
    row = {"stage": stage, "uav_id": uav_id, "info": 100.0, "dr_visited": 1, "dr_assigned": 1,
           "forbidden_s": 0.0, "outside_roi_s": 0.0, "final_error_ft": 50.0,
           "final_alt_error_ft": 10.0, "min_agl_ft": 900.0, "energy_ft_lbf": 1e4,
           "path_length_ft": 4800.0, "mission_time_s": 300.0, "fitness_ref": -10.0,
           "ledger_new_dr_s": 90.0, "ledger_reimaged_dr_s": 60.0, "ledger_turn_s": 45.0,
           "ledger_transit_s": 60.0, "ledger_other_s": 45.0}
    row.update(over)
    return row


def _generation_rows(stage, uav_id, island, n):
    rows = []
    for g in range(n):
        row = {"stage": stage, "uav_id": uav_id, "island": island, "generation": g,
               "best_fitness": -100.0 + 10 * g, "mean_fitness": -300.0 + 5 * g,
               "std_fitness": 5.0, "worst_fitness": -900.0, "best_fitness_ref": -100.0 + 9 * g,
               "best_feasible": g > 2, "evaluations": 8 * g, "immigrants": 0,
               "wall_s": 0.1 * g}
        row.update({c: 1.0 for c in COMPONENTS})
        row.update({"w_" + w: 1.0 for w in WEIGHTS})
        rows.append(row)
    return rows


#: The hand-made UAV1 path: 48 s straight east at north 600 ft from (600, 600), 1,000 ft up.
START = (600.0, 600.0)
N_SAMPLES = 481


def _make_run(folder: Path, tables=("distances", "assignment", "paths", "summary",
                                    "generations", "operators"), stages=("seed", "final")):
    """A hand-made run directory: tiny.yaml as its scenario, a few tables, no Ray."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(TINY, folder / "scenario.yaml")
    results.write_run_json(folder, {
        "scenario": {"name": "tiny", "sha256": "0" * 64, "source": str(TINY)},
        "seed": 1, "budget": "quick", "status": "done",
        "settings": {"islands": {"per_uav": 2, "migration_interval": 5, "migrants": 2,
                                 "topology": "ring"}},
    })
    w = ResultsWriter(folder)
    if "distances" in tables:
        w.write("distances", [
            {"from_id": "UAV1.start", "to_id": "DR1", "distance_ft": 3409.7,
             "method": "visibility", "waypoints": [[0.0, 0.0], [1707.7, 2951.3]]},
            {"from_id": "DR1", "to_id": "UAV1.final", "distance_ft": 3409.7,
             "method": "visibility", "waypoints": [[1707.7, 2951.3], [0.0, 0.0]]},
        ], part="0")
    if "assignment" in tables:
        w.write("assignment", [
            {"uav_id": "UAV1", "dr_order": ["DR1"], "path_length_ft": 6819.5,
             "turn_cost": 681.9, "mtsp_generations": 61},
            {"uav_id": "UAV2", "dr_order": ["DR2", "DR4", "DR3"], "path_length_ft": 14542.7,
             "turn_cost": 1748.2, "mtsp_generations": 61},
        ], part="0")
    east = START[0] + np.linspace(0.0, 4800.0, N_SAMPLES)
    if "paths" in tables:
        for stage in stages:
            north = np.full(N_SAMPLES, START[1] - (300.0 if stage == "seed" else 0.0))
            w.write("paths", _path_columns(stage, "UAV1", east, north,
                                           np.full(N_SAMPLES, 1000.0), math.pi / 2), part="0")
    if "summary" in tables:
        w.write("summary", [_summary_row(s, u, info=100.0 + 50 * (s == "final"))
                            for s in stages for u in ("UAV1", "team")], part="0")
    if "generations" in tables:
        w.write("generations", [r for s in stages for i in (0, 1)
                                for r in _generation_rows(s, "UAV1", i, 8)], part="e00000")
    if "operators" in tables:
        ops = [("seed", "seed_crossover", 40, 6), ("seed", "seed_mutation", 40, 4),
               ("final", "PFFR", 12, 5), ("final", "PTDR", 9, 1), ("final", "crossover", 20, 2)]
        w.write("operators", [
            {"stage": s, "uav_id": "UAV1", "island": 0, "generation": 1, "operator": op,
             "applications": a, "improved": b} for s, op, a, b in ops if s in stages
        ], part="UAV1-e00000")
    return folder


@pytest.fixture
def hand_run(tmp_path):
    return _make_run(tmp_path / "run")


# ------------------------------------------------------------------ reading the page back


class _Page(HTMLParser):
    """Rows of the page's tables: ``{(table class, stage, uav/operator): {col: (value, text)}}``."""

    def __init__(self):
        super().__init__()
        self.rows, self.srcs, self._table, self._row, self._cell = {}, [], None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.srcs.append(a.get("src", ""))
        elif tag == "table":
            self._table = a.get("class")
        elif tag == "tr" and self._table:
            key = (self._table, a.get("data-stage") or a.get("data-study"),
                   a.get("data-uav") or a.get("data-operator") or a.get("data-event"))
            self._row = self.rows.setdefault(key, {})
        elif tag == "td" and self._row is not None and "data-col" in a:
            self._cell = [a["data-col"], a["data-value"], ""]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[2] += data

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            col, value, text = self._cell
            self._row[col] = (value, text)
            self._cell = None
        elif tag == "tr":
            self._row = None
        elif tag == "table":
            self._table = None


def _page(html_path: Path) -> _Page:
    p = _Page()
    p.feed(html_path.read_text())
    return p


def _assert_self_contained(text: str, page: _Page):
    low = text.lower()
    assert "http://" not in low and "https://" not in low
    assert "<link" not in low and "<script" not in low and "url(" not in low
    assert "@import" not in low
    for chunk in low.split('src="')[1:]:
        assert chunk.startswith("data:image/png;base64,")
    assert page.srcs and all(s.startswith("data:image/png;base64,") for s in page.srcs)


def _assert_real_image(png: Path, min_w=400, min_h=200):
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    h, w = img.shape[:2]
    assert w >= min_w and h >= min_h, (png.name, img.shape)
    grey = img[..., :3].mean(axis=2)
    assert grey.std() > 0.03, (png.name, grey.std())  # not a blank canvas
    # a real drawing: many distinct colours, not one background with a few marks
    colours = np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 50, (png.name, len(colours))
    dominant = np.mean(np.all(np.abs(img[..., :3] - np.median(img[..., :3], axis=(0, 1)))
                              < 0.02, axis=2))
    assert dominant < 0.97, (png.name, dominant)


# ------------------------------------------------------------------ real run


@pytest.mark.parametrize("key", FIGURE_KEYS)
@pytest.mark.ray
@pytest.mark.slow
def test_real_run_has_every_figure(real_report, key):
    png = real_report.parent / f"{key}.png"
    assert png.is_file(), key
    _assert_real_image(png)


@pytest.mark.ray
@pytest.mark.slow
def test_real_report_is_self_contained(real_report):
    text = real_report.read_text()
    page = _page(real_report)
    _assert_self_contained(text, page)
    # every figure embedded once
    assert len(page.srcs) == len(FIGURE_KEYS)


def _recompute(paths, scenario):
    """Summary figures of one UAV path from its ``paths`` samples (0.1 s apart)."""
    fr_ids = {r.id for r in scenario.regions.forbidden}
    e, n = paths["east_ft"].to_numpy(), paths["north_ft"].to_numpy()
    w, h = scenario.roi.width_ft, scenario.roi.height_ft
    m = scenario.roi.edge_margin_ft  # the edge strip counts as outside, but near start / final
    uav = scenario.uavs[[u.id for u in scenario.uavs].index(paths["uav_id"].iloc[0])]
    final = uav.final
    out = (e < m) | (e > w - m) | (n < m) | (n > h - m)
    for p in (uav.start, uav.final):
        out &= np.hypot(e - p[0], n - p[1]) > 3.0 * m
    return {
        "forbidden_s": 0.1 * sum(r in fr_ids for r in paths["region_id"]),
        "outside_roi_s": 0.1 * int(np.count_nonzero(out)),
        "final_error_ft": math.hypot(e[-1] - final[0], n[-1] - final[1]),
        "final_alt_error_ft": abs(paths["alt_ft"].iloc[-1] - final[2]),
        "min_agl_ft": float((paths["alt_ft"] - paths["terrain_ft"]).min()),
        "path_length_ft": float(np.hypot(np.diff(e), np.diff(n)).sum()),
    }


@pytest.mark.ray
@pytest.mark.slow
def test_summary_numbers_equal_those_recomputed_from_paths(real_run, real_report):
    page = _page(real_report)
    data = load_run(real_run)
    summary = {k: v for k, v in page.rows.items() if k[0] == "summary"}
    assert summary, "no summary rows on the page"
    checked = 0
    for stage in data.path_stages:
        team = {"forbidden_s": 0.0, "outside_roi_s": 0.0, "path_length_ft": 0.0}
        for uav_id in data.uav_ids:
            p = data.path(stage, uav_id)
            row = summary[("summary", stage, uav_id)]
            got = {c: float(v) for c, (v, _) in row.items()}
            want = _recompute(p, data.scenario)
            for col in ("forbidden_s", "outside_roi_s"):
                assert abs(got[col] - want[col]) <= 0.1 + 1e-9, (stage, uav_id, col)
            for col in ("final_error_ft", "final_alt_error_ft", "min_agl_ft", "path_length_ft"):
                assert got[col] == pytest.approx(want[col], rel=1e-6, abs=1e-6), (
                    stage, uav_id, col, got[col], want[col])
            for col in team:
                team[col] += got[col]
            # the shown text is the exact value rounded
            for col, (value, text) in row.items():
                if col in ("forbidden_s", "outside_roi_s", "final_error_ft", "path_length_ft"):
                    assert float(text.replace(",", "")) == pytest.approx(float(value), abs=0.051)
            checked += 1
        row = summary[("summary", stage, "team")]
        for col, total in team.items():
            assert float(row[col][0]) == pytest.approx(total, rel=1e-9, abs=1e-9), col
    assert checked >= 2


@pytest.mark.ray
@pytest.mark.slow
def test_coverage_map_equals_the_objective_on_the_same_footprints(real_run):
    from planning.objective.information import collect_information
    from planning.world.arrays import build_scenario_arrays
    from results.report.coverage import plan_coverage

    data = load_run(real_run)
    arrays = build_scenario_arrays(data.scenario)
    _, own = plan_coverage(data)
    ii, jj = np.nonzero(arrays.dr_cell_index >= 0)
    for uav_id, p in data.plan_paths().items():
        k = once_per_second(p["t_s"])
        agl = p["alt_ft"].to_numpy()[k] - p["terrain_ft"].to_numpy()[k]
        cov, _ = collect_information(arrays, p["east_ft"].to_numpy()[k],
                                     p["north_ft"].to_numpy()[k], agl,
                                     p["heading_rad"].to_numpy()[k])
        mine = own[uav_id][ii, jj]
        theirs = cov[arrays.dr_cell_index[ii, jj]]
        assert np.count_nonzero(theirs) > 100, uav_id
        np.testing.assert_array_equal(mine, theirs)


# ------------------------------------------------------------------ hand-made runs (no Ray)


def test_coverage_grid_equals_objective_on_random_footprints():
    from planning.objective.information import collect_information
    from planning.world.arrays import build_scenario_arrays
    from scenarios.loader import load_scenario

    sc = load_scenario(TINY, check_environment=False)
    arrays = build_scenario_arrays(sc)
    rng = np.random.default_rng(5)
    m = 400
    e, n = rng.uniform(-200, 6200, m), rng.uniform(-200, 6200, m)
    agl = rng.uniform(-50, 2500, m)  # some below min AGL, some below ground (skipped)
    h = rng.choice([0.0, math.pi / 2, math.pi, rng.uniform(-7, 7)], m)
    h = np.where(rng.random(m) < 0.5, rng.uniform(-7, 7, m), h)
    grid = coverage_grid(e, n, agl, h, arrays.dr_cell_index >= 0, sc.roi.cell_ft,
                         sc.sensor.view_angles_rad, sc.sensor.ring_weights,
                         sc.aircraft.min_agl_ft)
    cov, _ = collect_information(arrays, e, n, agl, h)
    ii, jj = np.nonzero(arrays.dr_cell_index >= 0)
    np.testing.assert_array_equal(grid[ii, jj], cov[arrays.dr_cell_index[ii, jj]])
    assert np.count_nonzero(grid[arrays.dr_cell_index < 0]) == 0


def test_coverage_grid_is_fast_on_a_1000_by_1000_grid():
    import time

    mask = np.zeros((1000, 1000), dtype=bool)
    mask[100:900:40, :] = True  # DR rows everywhere
    mask[:, 100:900] |= np.arange(1000)[:, None] % 3 == 0
    t = np.arange(3 * 1800)
    e = 10000 + 8000 * np.sin(t / 300.0)
    n = 10000 + 8000 * np.cos(t / 370.0)
    t0 = time.perf_counter()
    grid = coverage_grid(e, n, np.full(t.size, 2000.0), t / 50.0, mask, 20.0,
                         np.radians([10, 20, 30]), (1.0, 0.6, 0.3), 300.0)
    assert time.perf_counter() - t0 < 5.0
    assert grid.max() == pytest.approx(1.0 / 2000.0)


def test_once_per_second_picks_whole_seconds():
    t = np.round(np.arange(0, 3.01, 0.1), 1)
    assert t[once_per_second(t)].tolist() == [0.0, 1.0, 2.0, 3.0]


def test_hand_made_run_gives_every_figure_and_a_self_contained_page(hand_run):
    page_path = build_report(hand_run)
    assert page_path == hand_run / "report" / "report.html"
    for key in FIGURE_KEYS:
        assert (page_path.parent / f"{key}.png").is_file(), key
    text = page_path.read_text()
    page = _page(page_path)
    _assert_self_contained(text, page)
    assert "no final stage yet" not in text.lower()
    # seed -> final changes and operator use are on the page
    changes = page.rows[("changes", None, "UAV1")]
    assert float(changes["info"][0]) == pytest.approx(50.0)
    pffr = page.rows[("operators", "final", "PFFR")]
    assert (pffr["applications"][0], pffr["improved"][0]) == ("12", "5")
    assert float(pffr["improved_fraction"][0]) == pytest.approx(5 / 12)


def test_the_ledger_figure_stacks_the_five_classes_per_uav_and_stage(hand_run, tmp_path):
    from results.report.data import Unavailable
    from results.report.ledger import ledger_figure

    fig, note = ledger_figure(load_run(hand_run))
    axes = fig.get_axes()
    assert [ax.get_title(loc="left") for ax in axes] == ["seed", "final"]
    # 5 classes x (UAV1, team) per stage; widths are the seconds, labels the shares
    widths = [p.get_width() for p in axes[0].patches]
    assert sorted(widths) == sorted([90.0, 60.0, 45.0, 60.0, 45.0] * 2)
    assert {t.get_text() for t in axes[0].texts} == {"30%", "20%", "15%"}
    assert note == ""  # no dr_ledger table
    old = _make_run(tmp_path / "old")  # a run from before the ledger: NaN columns
    summary = results.load(old, "summary")
    for c in summary.columns:
        if c.startswith("ledger_"):
            summary[c] = np.nan
    shutil.rmtree(old / "tables" / "summary")
    ResultsWriter(old).write("summary", summary.to_dict("records"), part="0")
    with pytest.raises(Unavailable, match="no seconds ledger"):
        ledger_figure(load_run(old))


def test_plan_map_puts_the_path_start_where_it_belongs(hand_run):
    import matplotlib.image as mpimg
    from matplotlib.colors import to_rgb

    from results.report.maps import plan_map

    page = build_report(hand_run)
    png = mpimg.imread(page.parent / "map2d.png")[..., :3]
    data = load_run(hand_run)
    fig, _ = plan_map(data)  # the same figure, for its transform
    fig.canvas.draw()
    width, height = fig.canvas.get_width_height()
    assert png.shape[:2] == (height, width)
    ax = fig.axes[0]
    colour = np.array(to_rgb(data.colors["UAV1"]))

    def pixel(east, north):
        x, y = ax.transData.transform((east, north))
        return png[int(np.rint(height - y)), int(np.rint(x))]

    def near(east, north, tol=0.06):
        x, y = ax.transData.transform((east, north))
        r, c = int(np.rint(height - y)), int(np.rint(x))
        patch = png[r - 1:r + 2, c - 1:c + 2].reshape(-1, 3)
        return np.abs(patch - colour).max(axis=1).min() < tol

    assert np.abs(pixel(*START) - colour).max() < 0.06  # the start ▲, in the UAV's colour
    assert near(START[0] + 2400.0, START[1])  # half-way along the final path
    assert near(START[0] + 1200.0, START[1])
    assert not near(START[0] + 2400.0, START[1] + 1500.0)  # off the path: terrain
    # the seed path is drawn faintly 300 ft south: a blend, not the full colour
    seed = pixel(START[0] + 2400.0, START[1] - 300.0)
    assert np.abs(seed - colour).max() > 0.06


def test_seed_only_run_says_no_final_stage_yet(tmp_path):
    run = _make_run(tmp_path / "seed-only", stages=("seed",))
    text = build_report(run).read_text()
    assert "No final stage yet" in text
    assert 'id="changes"' in text and "Not shown: no final stage yet" in text
    assert (run / "report" / "map2d.png").is_file()


def test_partial_run_with_only_distances_and_assignment(tmp_path):
    run = _make_run(tmp_path / "partial", tables=("distances", "assignment"))
    page_path = build_report(run)
    text = page_path.read_text()
    page = _page(page_path)
    _assert_self_contained(text, page)
    assert len(page.srcs) == 1  # the assignment map only
    assert (page_path.parent / "assignment.png").is_file()
    assert not (page_path.parent / "map2d.png").exists()
    for missing in ("paths", "summary", "generations", "operators"):
        assert f"Table <code>{missing}</code>: not written yet" in text, missing
    assert "No final stage yet, and no paths of any stage" in text
    assert "Not shown: no <code>paths</code> table" in text


def test_rebuilding_removes_figures_that_can_no_longer_be_drawn(tmp_path):
    run = _make_run(tmp_path / "run")
    out = tmp_path / "out"
    build_report(run, out)
    assert (out / "operators.png").is_file()
    shutil.rmtree(run / "tables" / "operators")
    build_report(run, out)
    assert not (out / "operators.png").exists()


def test_a_folder_without_run_json_is_an_error(tmp_path):
    with pytest.raises(ReportError, match=r"no run\.json"):
        build_report(tmp_path)


def test_cli_report(tmp_path, capsys):
    from orchestrator.cli import main

    run = _make_run(tmp_path / "run")
    out = tmp_path / "elsewhere"
    assert main(["report", str(run), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out / "report.html")
    assert (out / "report.html").is_file()


@pytest.mark.parametrize("folder", ["empty", "absent"])
def test_cli_report_without_run_json_exits_2(tmp_path, capsys, folder):
    from orchestrator.cli import main

    target = tmp_path / folder
    if folder == "empty":
        target.mkdir()
    assert main(["report", str(target)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert str(target) in err


def test_cli_report_without_matplotlib_exits_1(tmp_path, capsys, monkeypatch):
    from orchestrator.cli import main

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    assert main(["report", str(tmp_path)]) == 1
    assert "uavplan report needs matplotlib: pip install 'uavplan[plot]'" in (
        capsys.readouterr().err)


# ------------------------------------------------------------------ the mission as flown


FLOWN = "none-2-L5-s1-aaaaaaaaaa"  # a hand-made study with its events document
OLDER = "light-1-Lauto-s2-bbbbbbbbbb"  # an older one without it, and without tracks
POPUP = [[2000.0, 800.0], [2600.0, 800.0], [2600.0, 1400.0], [2000.0, 1400.0]]


def _replan_row(study, draw, event, uav_id, **over):
    row = {"study": study, "gusts": study.split("-")[0], "draws": int(study.split("-")[1]),
           "seed": 1, "draw": draw, "event": event, "uav_id": uav_id,
           "events": "add forbidden PFR1" if event == 1 else "remove FR2",
           "at_s": 20.0 if event == 1 else 30.0, "latency_s": 5.0,
           "t0_s": 25.0 if event == 1 else 35.0, "wall_s": 1.0, "replanned": False,
           "escaping": False, "drs": "DR1", "info_old": 50.0, "info_new": 60.0,
           "old_forbidden_s": 0.0, "team_info_old": 100.0, "team_info_new": 120.0,
           "escape_s": 0.0, "forbidden_s": 0.0, "outside_roi_s": 0.0,
           "fr_clearance_ft": 300.0, "dr_ok": True, "final_error_ft": 50.0,
           "final_alt_error_ft": 10.0, "final_ok": True, "min_agl_ft": 800.0, "agl_ok": True,
           "ok": True, "info": 55.0, "team_info": 110.0}
    row.update(over)
    return row


def _flown_run(folder: Path, events_doc=True) -> Path:
    """The hand-made run and two `fly` studies: FLOWN (2 draws, tracks, events document),
    OLDER (1 draw, no tracks, no document), FLOWN written last."""
    import os

    import yaml

    run = _make_run(folder)
    w = ResultsWriter(run)
    rows = []
    for draw in (0, 1):
        for uav in ("UAV1", "UAV2"):
            e1 = {"wall_s": 1.0 + 2 * draw, "team_info_old": 100.0 + 10 * draw,
                  "team_info_new": 120.0 + 10 * draw, "replanned": uav == "UAV1" or draw == 1}
            if (draw, uav) == (1, "UAV1"):
                e1["escape_s"] = 4.5
            if (draw, uav) == (1, "UAV2"):
                e1.update(final_ok=False, ok=False)
            rows.append(_replan_row(FLOWN, draw, 1, uav, **e1))
            rows.append(_replan_row(FLOWN, draw, 2, uav, latency_s=5.0 + 5 * draw,
                                    t0_s=35.0 + 5 * draw, team_info_old=120.0 + 10 * draw,
                                    team_info_new=121.0 + 10 * draw))
    w.write("replans", [_replan_row(OLDER, 0, 1, u) for u in ("UAV1", "UAV2")], part=OLDER)
    w.write("replans", rows, part=FLOWN)
    old = run / "tables" / "replans" / f"part-{OLDER}.parquet"
    os.utime(old, (old.stat().st_mtime - 60,) * 2)
    east = START[0] + np.linspace(0.0, 4800.0, N_SAMPLES)
    for draw in (0, 1):
        cols = _path_columns("x", "UAV1", east, np.full(N_SAMPLES, START[1] + 40.0 * draw),
                             np.full(N_SAMPLES, 1000.0), math.pi / 2)
        del cols["stage"]
        t = cols["t_s"]
        cols.update(study=[FLOWN] * N_SAMPLES, draw=np.full(N_SAMPLES, draw, dtype=np.int32),
                    plan_id=np.where(t >= 35.0, 2, np.where(t >= 25.0, 1, 0)).astype(np.int32))
        w.write("executed", cols, part=f"{FLOWN}-d{draw:05d}")
    if events_doc:
        (run / "fly").mkdir()
        (run / "fly" / f"{FLOWN}.events.yaml").write_text(yaml.safe_dump({"events": [
            {"at_s": 20, "add": {"forbidden": {"id": "PFR1", "polygon": POPUP}}},
            {"at_s": 30, "remove": "FR2"}]}))
    return run


def _polygons(ax):
    from matplotlib.patches import Polygon

    return [p for p in ax.patches if isinstance(p, Polygon)]


def test_the_mission_as_flown_is_absent_without_the_fly_tables(hand_run):
    page_path = build_report(hand_run)
    text = page_path.read_text()
    assert 'id="flown' not in text and "Mission as flown" not in text
    assert not (page_path.parent / "flown.png").exists()


def test_the_mission_as_flown_per_event_from_the_replans_rows(tmp_path):
    from results.report.flown import event_rows, flown_studies

    run = _flown_run(tmp_path / "run")
    page_path = build_report(run)
    text = page_path.read_text()
    assert 'id="flown"' in text and 'id="flown_events"' in text
    _assert_real_image(page_path.parent / "flown.png")
    page = _page(page_path)
    # latest study first, each with its heading row
    assert text.index(f'data-study="{FLOWN}"') < text.index(f'data-study="{OLDER}"')
    e1 = page.rows[("flown", FLOWN, "1")]
    assert e1["events"][0] == "add forbidden PFR1"
    assert float(e1["at_s"][0]) == 20.0 and float(e1["t0_s"][0]) == 25.0
    assert float(e1["wall_p50_s"][0]) == pytest.approx(2.0)
    assert float(e1["wall_max_s"][0]) == pytest.approx(3.0)
    assert e1["replanned"][1] == "UAV1 2/2, UAV2 1/2"
    assert e1["escape_max_s"][1] == "4.5 (UAV1)"
    assert float(e1["share_ok"][0]) == 0.5 and float(e1["share_final_ok"][0]) == 0.5
    assert float(e1["share_fr_free"][0]) == 1.0 and float(e1["share_agl_ok"][0]) == 1.0
    assert float(e1["team_info_old"][0]) == 105.0 and float(e1["team_info_new"][0]) == 125.0
    assert float(e1["team_info_change"][0]) == pytest.approx(20.0 / 105.0)
    e2 = page.rows[("flown", FLOWN, "2")]
    assert e2["latency_s"][1] == "5–10" and e2["t0_s"][1] == "35–40"
    assert e2["replanned"][1] == "none" and float(e2["share_ok"][0]) == 1.0
    assert set(page.rows) >= {("flown", OLDER, "1")}
    (study, older) = flown_studies(load_run(run))
    assert (study.name, study.kept_draws, older.kept_draws) == (FLOWN, [0, 1], [])
    assert [r["event"] for r in event_rows(study)] == [1, 2]


def test_the_flown_map_draws_the_popups_removals_and_switches(tmp_path):
    from results.report.flown import flown_map

    fig, note = flown_map(load_run(_flown_run(tmp_path / "run")))
    assert note == ""  # the older study has no tracks: in the table only
    (ax,) = fig.axes
    polys = _polygons(ax)
    popup = [p for p in polys if np.allclose(p.get_xy()[:4], POPUP)]
    assert len(popup) == 1 and popup[0].get_fill()
    fr2 = [p for p in polys if np.allclose(p.get_xy()[0], [1000.0, 4000.0])]
    assert len(fr2) == 1 and not fr2[0].get_fill() and fr2[0].get_linestyle() not in ("-", "solid")
    labels = {t.get_text() for t in ax.texts}
    assert {"PFR1 +20 s", "FR2 removed 30 s", "1", "2"} <= labels
    # a switch marker per kept draw and event on UAV1's track (UAV2 has none), at t0
    dots = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert len(dots) == 4
    at = sorted((float(d.get_xdata()[0]), float(d.get_ydata()[0])) for d in dots)
    assert at[0] == pytest.approx((START[0] + 4800.0 * 250 / 480, START[1]))
    filled = [d for d in dots if d.get_markerfacecolor() != "white"]
    assert len(filled) == 2  # UAV1 re-planned at event 1 in both draws, kept its plan at 2


def test_a_study_without_its_events_document_is_drawn_without_the_popups(tmp_path):
    from results.report.flown import flown_map

    fig, note = flown_map(load_run(_flown_run(tmp_path / "run", events_doc=False)))
    assert "pop-up outlines not drawn" in note and FLOWN in note
    polys = _polygons(fig.axes[0])
    assert not [p for p in polys if np.allclose(p.get_xy()[:4], POPUP)]
    fr2 = [p for p in polys if np.allclose(p.get_xy()[0], [1000.0, 4000.0])]
    assert len(fr2) == 1 and not fr2[0].get_fill()  # the removal, from the events column


@pytest.fixture(scope="module")
def flown_real(small_run, tmp_path_factory):
    """The session's small run copied and flown once: one pop-up FR across its paths and
    one pop-up DR, no gusts, one draw; its report."""
    import yaml

    from orchestrator.fly import fly_command
    from orchestrator.run import EXIT_OK
    from orchestrator.run_plan import load_plan
    from scenarios.drawn_events import paths_from_table, random_events

    run = tmp_path_factory.mktemp("flown") / "run"
    shutil.copytree(small_run, run)
    shutil.rmtree(run / "report", ignore_errors=True)
    plan = load_plan(run)
    schedule = random_events(plan.scenario, paths_from_table(results.load(run, "paths")),
                             np.random.default_rng(5), 1, 1)
    events = run.parent / "events.yaml"
    events.write_text(yaml.safe_dump(schedule.to_dict(), sort_keys=False))
    assert fly_command([str(run), "--events", str(events), "--gusts", "none", "--draws", "1",
                        "--latency-s", "5", "--cpus", "1", "--quiet"]) == EXIT_OK
    return run, schedule, build_report(run)


@pytest.mark.ray
@pytest.mark.slow
def test_the_mission_as_flown_on_a_real_fly_study(flown_real):
    from results.runinfo import fly_events_path
    from scenarios.events import load_events

    run, schedule, page_path = flown_real
    replans = results.load(run, "replans")
    (study,) = replans["study"].unique()
    # fly kept the validated events beside the tables
    kept = fly_events_path(run, study)
    assert kept == run / "fly" / f"{study}.events.yaml"
    assert load_events(kept, load_run(run).scenario) == schedule
    text = page_path.read_text()
    assert 'id="flown"' in text and 'id="flown_events"' in text
    _assert_self_contained(text, _page(page_path))
    _assert_real_image(page_path.parent / "flown.png")
    page = _page(page_path)
    events = sorted(replans["event"].unique())
    assert {k for (t, s, k) in page.rows if t == "flown" and s == study and k} == {
        str(k) for k in events}  # one row per event time, besides the study's heading
    for k in events:
        ev = replans[replans.event == k]
        row = page.rows[("flown", study, str(k))]
        assert row["events"][0] == ev.events.iloc[0]
        assert float(row["at_s"][0]) == ev.at_s.iloc[0]
        assert float(row["t0_s"][0]) == ev.t0_s.iloc[0]
        assert float(row["wall_p50_s"][0]) == pytest.approx(ev.wall_s.iloc[0])
        assert float(row["share_ok"][0]) == float(ev.ok.all())
        assert float(row["team_info_old"][0]) == pytest.approx(ev.team_info_old.iloc[0])
        assert float(row["team_info_new"][0]) == pytest.approx(ev.team_info_new.iloc[0])
        again = sorted(ev[ev.replanned].uav_id)
        assert row["replanned"][1] == (", ".join(f"{u} 1/1" for u in again) or "none")
    # every pop-up outlined on the map with its at_s
    from results.report.flown import flown_map

    fig, note = flown_map(load_run(run))
    labels = {t.get_text() for t in fig.axes[0].texts}
    for e in schedule:
        if e.kind == "add":
            assert f"{e.id} +{e.at_s:g} s" in labels
    assert note == ""
