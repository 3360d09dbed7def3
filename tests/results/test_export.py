"""``uavplan export``: WPL, QGroundControl .plan, KML, GeoJSON, the simplification, --check.

Most tests use a hand-made run directory: one UAV of ``tiny-dem.yaml`` (real terrain, with an
``origin``) whose "plan" is a real 6-DOF flight of a route through DR1 (flown with the route
follower and scored by the objective, written with the driver's own table functions), so no
Ray is needed. One slow test exports a real planner run.
"""

import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import results
from orchestrator.cli import main
from planning.paths.simplify import segment_distances
from planning.world.geo import FT_PER_M, M_PER_FT, LocalFrame
from results.export import export_run, read_plan
from results.runinfo import write_run_json
from results.writer import ResultsWriter
from scenarios import shipped

ROOT = Path(__file__).resolve().parents[2]
MISSION_S = 130
ROUTE = [(0, 0), (1400, 2700), (1900, 3200), (600, 900), (0, 0)]


def _one_uav(text: str) -> str:
    """The scenario text with UAV1 only, on a mission of MISSION_S seconds."""
    lines, out, skip = text.splitlines(), [], False
    for line in lines:
        if line.strip().startswith("- {id: UAV2"):
            skip = True
            continue
        if skip and line.startswith("     "):
            continue
        skip = False
        out.append(line.replace("mission_time_s: 300", f"mission_time_s: {MISSION_S}"))
    return "\n".join(out) + "\n"


def make_hand_run(folder: Path, source: str = "tiny-dem", stage: str = "final") -> Path:
    """A run directory whose final path is a flown route (module docstring)."""
    from orchestrator.tables import path_columns, summary_rows
    from planning.flight.guidance import Route, fly_route
    from planning.objective import Weights
    from planning.objective.evaluator import default_model
    from planning.objective.kernel import objective_from_trajectory
    from planning.objective.task import task_from_scenario
    from planning.world.arrays import build_scenario_arrays
    from planning.world.terrain import Terrain
    from scenarios.loader import load_scenario

    folder.mkdir(parents=True)
    (folder / "scenario.yaml").write_text(_one_uav(shipped(source).read_text()))
    if source == "tiny-dem":
        shutil.copy(ROOT / "scenarios" / "tiny-dem.tif", folder / "tiny-dem.tif")
    scenario = load_scenario(folder / "scenario.yaml")
    arrays = build_scenario_arrays(scenario)
    uav = scenario.uavs[0]
    dr = scenario.regions.desired[0].id  # DR1, or field.yaml's F1
    task = task_from_scenario(scenario, 0, [dr], arrays=arrays)
    model = default_model(arrays)
    flight = fly_route(model, Route(np.array(ROUTE, float), np.nan, 1300.0, np.nan,
                                    arrive_s=MISSION_S + 1.0),
                       east_ft=uav.start[0], north_ft=uav.start[1], alt_ft=uav.start[2],
                       heading_rad=uav.start_heading_rad, airspeed_fps=uav.start_airspeed_fps,
                       duration_s=MISSION_S, heights_ft=arrays.heights_ft,
                       cell_ft=arrays.cell_ft, loiter_radius_ft=300.0)
    weights = Weights.from_settings(scenario.planner.weights, arrays)
    ev = objective_from_trajectory(arrays, task, weights, flight.trajectory,
                                   keep_trajectory=True, keep_coverage=True)
    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    writer = ResultsWriter(folder)
    writer.write("paths", path_columns(stage, uav.id, ev, arrays, terrain), part="0")
    # the information bound (SPEC §11) plays no part in the export
    writer.write("summary", summary_rows(stage, [task], [ev], arrays, weights,
                                         ([math.nan], math.nan)), part="0")
    writer.write("assignment", [{"uav_id": uav.id, "dr_order": [dr], "path_length_ft": 0.0,
                                 "turn_cost": 0.0, "mtsp_generations": 1}], part="0")
    write_run_json(folder, {"scenario": {"name": scenario.name}, "seed": 1, "budget": None,
                            "status": "done", "created_utc": "2026-12-18T12:00:00+00:00"})
    return folder


@pytest.fixture(scope="module")
def hand_run(tmp_path_factory):
    return make_hand_run(tmp_path_factory.mktemp("export") / "run")


@pytest.fixture(scope="module")
def plan(hand_run):
    return read_plan(hand_run)


@pytest.fixture(scope="module")
def frame(plan):
    return LocalFrame(plan.scenario.origin)


def _export(run, fmt, tmp_path, **kw):
    return export_run(run, fmt, out=tmp_path / fmt, **kw)


def test_hand_run_is_a_plan_within_tolerances(plan):
    row = plan.summary["UAV1"]
    assert row["forbidden_s"] == 0 and row["outside_roi_s"] == 0 and row["dr_visited"] == 1
    assert row["final_error_ft"] < 200 and row["info"] > 100


def test_simplified_polyline_stays_within_the_tolerance(plan, tmp_path):
    for tol in (10.0, 30.0):
        (m,) = _export(plan.run_dir, "wpl", tmp_path / str(tol), tolerance_ft=tol).missions
        path = plan.paths["UAV1"][["east_ft", "north_ft", "alt_ft"]].to_numpy()
        wp = m.points_ft
        final = np.array(plan.scenario.uavs[0].final)
        assert np.allclose(wp[-1], final)  # the mission ends on the final point
        assert m.n_samples == len(path) and m.n_waypoints < len(path) / 20
        # every flown sample near the polyline, every polyline point near the flown path
        flown = np.vstack([path, final])
        to_poly = np.min([segment_distances(flown, wp[k], wp[k + 1])
                          for k in range(len(wp) - 1)], axis=0)
        assert to_poly.max() <= tol + 1e-9
        dense = np.vstack([wp[k] + (wp[k + 1] - wp[k]) * s for k in range(len(wp) - 1)
                           for s in np.linspace(0, 1, 50)])
        to_path = np.min([segment_distances(dense, flown[k], flown[k + 1])
                          for k in range(len(flown) - 1)], axis=0)
        assert to_path.max() <= tol + 1e-6
        assert not plan.arrays.fr_labels[
            np.clip((dense[:, 1] // 20).astype(int), 0, 299),
            np.clip((dense[:, 0] // 20).astype(int), 0, 299)].max() >= 0


def test_wpl_round_trip_through_pymavlink(plan, frame, tmp_path):
    from results.export.wpl import load_wpl

    result = _export(plan.run_dir, "wpl", tmp_path)
    (m,) = result.missions
    (path,) = result.files
    assert path.name == "UAV1.waypoints" and path.read_text().startswith("QGC WPL 110\n")
    loader = load_wpl(path)
    items = [loader.wp(k) for k in range(loader.count())]
    home, rest = items[0], items[1:]
    assert (home.seq, home.current, home.command, home.frame) == (0, 1, 16, 0)
    nav = [w for w in rest if w.command == 16]
    speed = [w for w in rest if w.command == 178]
    assert len(nav) == m.n_waypoints and {w.frame for w in nav} == {0}
    east, north = frame.local([w.y for w in nav], [w.x for w in nav])
    alt = np.array([w.z for w in nav]) * FT_PER_M - plan.scenario.origin.alt_amsl_ft
    back = np.column_stack([east, north, alt])
    assert np.abs(back - m.points_ft).max() <= 0.5  # ft, after projection
    # one DO_CHANGE_SPEED per speed change, in m/s, airspeed, throttle unchanged
    assert [(w.param1, w.param3) for w in speed] == [(0, -1)] * len(m.speed_changes)
    np.testing.assert_allclose([w.param2 for w in speed],
                               [v * M_PER_FT for _, v in m.speed_changes], atol=0.006)
    assert all(w.autocontinue == 1 for w in items)


def test_qgc_plan_has_what_qgroundcontrol_requires(plan, frame, tmp_path):
    result = _export(plan.run_dir, "qgc", tmp_path, altitude="relative", firmware="px4")
    (m,) = result.missions
    doc = json.loads(result.files[0].read_text())
    assert (doc["fileType"], doc["version"]) == ("Plan", 1)
    mission = doc["mission"]
    assert mission["version"] == 2 and mission["firmwareType"] == 12
    assert mission["vehicleType"] == 1 and mission["globalPlanAltitudeMode"] == 1
    home = mission["plannedHomePosition"]
    assert len(home) == 3 and all(isinstance(v, float) for v in home)
    items = mission["items"]
    for k, item in enumerate(items):
        assert item["type"] == "SimpleItem" and item["autoContinue"] is True
        assert isinstance(item["frame"], int) and item["command"] in (16, 178)
        assert len(item["params"]) == 7 and item["doJumpId"] == k + 1
    nav = [i for i in items if i["command"] == 16]
    assert len(nav) == m.n_waypoints and {i["frame"] for i in nav} == {3}
    assert all(i["AltitudeMode"] == 1 and i["Altitude"] == i["params"][6] for i in nav)
    lat = [i["params"][4] for i in nav]
    lon = [i["params"][5] for i in nav]
    east, north = frame.local(lon, lat)
    rel_ft = np.array([i["params"][6] for i in nav]) * FT_PER_M
    home_ground = home[2] * FT_PER_M - plan.scenario.origin.alt_amsl_ft
    back = np.column_stack([east, north, rel_ft + home_ground])
    assert np.abs(back - m.points_ft).max() <= 0.01
    assert items[0]["command"] == 178 and items[0]["frame"] == 2
    fence = doc["geoFence"]
    assert fence["version"] == 2 and len(fence["polygons"]) == 2
    for poly, fr in zip(fence["polygons"], plan.scenario.regions.forbidden, strict=True):
        assert poly["inclusion"] is False and poly["version"] == 1
        pts = np.array(poly["polygon"])
        e, n = frame.local(pts[:, 1], pts[:, 0])
        np.testing.assert_allclose(np.column_stack([e, n]), fr.polygon, atol=1e-6)
    # relative to home: the start waypoint is the start altitude above the ground there
    assert nav[0]["params"][6] == pytest.approx(
        (plan.scenario.uavs[0].start[2] - home_ground) * M_PER_FT, abs=0.01)


def test_kml_parses_with_fastkml_one_track_per_uav(plan, tmp_path):
    from fastkml import kml as fkml

    result = _export(plan.run_dir, "kml", tmp_path)
    text = result.files[0].read_text()
    doc = fkml.KML.from_string(text.encode())
    tracks, polygons, lines = [], [], []

    def walk(feature):
        for f in getattr(feature, "features", []) or []:
            geom = getattr(f, "kml_geometry", None)
            if geom is not None:
                kind = type(geom).__name__
                {"Track": tracks, "Polygon": polygons, "LineString": lines}.get(
                    kind, []).append((f, geom))
            walk(f)

    walk(doc)
    assert len(tracks) == 1 and len(lines) == 1 and len(polygons) == 6
    _, track = tracks[0]
    assert track.altitude_mode.value == "absolute"
    whens = [item.when.dt for item in track.track_items]
    assert len(whens) == MISSION_S + 1
    assert all(b > a for a, b in itertools.pairwise(whens))
    coords = [item.coord for item in track.track_items]
    amsl_ft = np.array([c.z for c in coords]) * FT_PER_M
    path = plan.paths["UAV1"]
    np.testing.assert_allclose(amsl_ft, path["alt_ft"].to_numpy()[::10]
                               + plan.scenario.origin.alt_amsl_ft, atol=0.01)
    assert "gx:Track" in text and "<when>2026-12-18T12:00:00" in text


def test_geojson_parses_one_line_per_uav(plan, frame, tmp_path):
    import geojson

    result = _export(plan.run_dir, "geojson", tmp_path)
    fc = geojson.loads(result.files[0].read_text())
    assert fc.is_valid and fc["type"] == "FeatureCollection"
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    polys = [f for f in fc["features"] if f["geometry"]["type"] == "Polygon"]
    assert [f["properties"]["uav_id"] for f in lines] == ["UAV1"]
    assert {f["properties"]["kind"] for f in polys} == {"desired", "forbidden"}
    assert len(polys) == 6
    (m,) = result.missions
    # geojson.loads rounds coordinates to 6 decimals; the file holds 9
    raw = json.loads(result.files[0].read_text())
    coords = np.array(next(f for f in raw["features"] if f["geometry"]["type"] == "LineString")
                      ["geometry"]["coordinates"])
    assert coords.shape == (m.n_waypoints, 3)
    e, n = frame.local(coords[:, 0], coords[:, 1])
    np.testing.assert_allclose(np.column_stack([e, n]), m.points_ft[:, :2], atol=0.01)
    amsl_ft = coords[:, 2] * FT_PER_M
    np.testing.assert_allclose(amsl_ft - plan.scenario.origin.alt_amsl_ft, m.points_ft[:, 2],
                               atol=0.01)


def test_check_reports_the_figures(plan, tmp_path, capsys):
    out = tmp_path / "checked"
    status = main(["export", str(plan.run_dir), "--format", "wpl", "--check", "--out",
                   str(out)])
    printed = capsys.readouterr().out
    report = json.loads((out / "check.json").read_text())
    (row,) = report["uavs"]
    for key in ("forbidden_s", "outside_roi_s", "final_error_ft", "final_alt_error_ft",
                "dr_visited", "dr_assigned", "info", "plan_info", "info_ratio", "min_agl_ft",
                "waypoints", "samples", "passed"):
        assert key in row
    assert row["plan_info"] == pytest.approx(plan.summary["UAV1"]["info"])
    assert row["dr_assigned"] == 1 and row["samples"] == 10 * MISSION_S + 1
    assert all(math.isfinite(row[k]) for k in ("info", "final_error_ft", "min_agl_ft"))
    assert row["forbidden_s"] == 0.0 and row["dr_visited"] == 1
    assert row["info_ratio"] > 0.8
    assert "check (re-flown mission vs plan):" in printed and "UAV1" in printed
    assert status == (0 if row["passed"] else 1)
    o = plan.scenario.origin
    assert report["origin"] == {"lat_deg": o.lat_deg, "lon_deg": o.lon_deg,
                                "alt_amsl_ft": o.alt_amsl_ft, "source": "scenario"}


def test_check_scores_the_plan_as_the_planner_did(plan):
    """The check's scorer gives the plan's own path its summary figures back."""
    from planning.objective import Weights
    from planning.objective.kernel import objective_from_trajectory
    from planning.objective.task import task_from_scenario

    task = task_from_scenario(plan.scenario, 0, plan.dr_orders["UAV1"], arrays=plan.arrays)
    weights = Weights.from_settings(plan.scenario.planner.weights, plan.arrays)
    ev = objective_from_trajectory(plan.arrays, task, weights, plan.paths["UAV1"])
    row = plan.summary["UAV1"]
    assert ev.components.info == pytest.approx(row["info"], rel=1e-9)
    assert ev.final_horizontal_ft == pytest.approx(row["final_error_ft"], abs=1e-6)


def test_without_origin_qgc_exits_2_with_the_reason(tmp_path, capsys):
    run = make_hand_run(tmp_path / "local", source="tiny")
    for fmt in ("qgc", "kml", "geojson"):
        assert main(["export", str(run), "--format", fmt]) == 2
        err = capsys.readouterr().err
        assert f"uavplan export: {fmt}: the run's scenario (tiny) has no `origin`" in err
        assert "Traceback" not in err
    assert not (run / "export").exists() or not any((run / "export").iterdir())
    # the local frame is allowed in WPL: MAV_FRAME_LOCAL_ENU, metres
    assert main(["export", str(run), "--format", "wpl"]) == 0
    from results.export.wpl import load_wpl

    loader = load_wpl(run / "export" / "UAV1.waypoints")
    nav = [loader.wp(k) for k in range(1, loader.count()) if loader.wp(k).command == 16]
    assert {w.frame for w in nav} == {4}
    assert (nav[0].x, nav[0].y) == pytest.approx((0.0, 0.0), abs=1e-6)


def test_a_survey_only_run_exports_its_survey_plan(tmp_path):
    run = make_hand_run(tmp_path / "survey", stage="survey")
    result = export_run(run, "wpl", out=tmp_path / "out", check=True)
    assert read_plan(run).stage == "survey"
    assert json.loads((tmp_path / "out" / "check.json").read_text())["stage"] == "survey"
    (c,) = result.checks
    assert c.plan_info == pytest.approx(read_plan(run).summary["UAV1"]["info"])


def test_bad_input_exits_2(tmp_path, hand_run, capsys):
    assert main(["export", str(tmp_path), "--format", "wpl"]) == 2
    assert "not a run directory" in capsys.readouterr().err
    assert main(["export", str(hand_run), "--format", "wpl", "--tolerance-ft", "-3"]) == 2
    assert "--tolerance-ft: must be a number > 0" in capsys.readouterr().err
    assert main(["export", str(hand_run), "--format", "wpl", "--tolerance-ft", "nan"]) == 2


def test_missing_extra_exits_2(hand_run, monkeypatch, capsys):
    import planning.world.geo as geo

    real = geo.require

    def no_simplekml(package, what):
        if package == "simplekml":
            raise geo.GeoUnavailable(what, package)
        return real(package, what)

    monkeypatch.setattr(geo, "require", no_simplekml)
    assert main(["export", str(hand_run), "--format", "kml"]) == 2
    assert "needs simplekml, which comes with the geo extra: pip install 'uavplan[geo]'" in \
        capsys.readouterr().err


def test_hostile_uav_ids_make_safe_file_names():
    from results.export import _file_names

    names = _file_names(["../../etc/passwd", "UAV 1", "uav_1", ".hidden", ""])
    assert all("/" not in n and not n.startswith(".") and n for n in names.values())
    assert len(set(n.lower() for n in names.values())) == 5


@pytest.mark.slow
@pytest.mark.ray
def test_real_run_on_real_terrain_exports_and_checks(ray_session, tmp_path):
    """A planner run of tiny-dem (small GA), exported in every format and re-flown."""
    from orchestrator.run import EXIT_OK, run_command
    from scenarios import small_tiny

    folder = tmp_path / "scn"
    folder.mkdir()
    small = small_tiny(folder / "small.yaml", final_generations=4)
    data = yaml.safe_load(small.read_text())
    dem = yaml.safe_load(shipped("tiny-dem").read_text())
    data.update(origin=dem["origin"], terrain=dem["terrain"])
    small.write_text(yaml.safe_dump(data, sort_keys=False))
    shutil.copy(ROOT / "scenarios" / "tiny-dem.tif", folder / "tiny-dem.tif")
    run = tmp_path / "run"
    assert run_command([str(small), "--out", str(run), "--cpus", "2", "--quiet"]) == EXIT_OK
    assert (run / "tiny-dem.tif").is_file()
    for fmt in ("qgc", "wpl", "kml", "geojson"):
        assert main(["export", str(run), "--format", fmt, "--out", str(tmp_path / fmt)]) == 0
    status = main(["export", str(run), "--format", "qgc", "--check", "--out",
                   str(tmp_path / "check")])
    report = json.loads((tmp_path / "check" / "check.json").read_text())
    summary = results.load(run, "summary").set_index(["stage", "uav_id"])
    assert [r["uav_id"] for r in report["uavs"]] == ["UAV1", "UAV2"]
    for row in report["uavs"]:
        assert row["plan_info"] == pytest.approx(summary.loc[("final", row["uav_id"]), "info"])
        assert row["info_ratio"] > 0.5 and row["forbidden_s"] == 0.0
    assert status in (0, 1)


def test_report_map_is_labelled_in_latitude_and_longitude(hand_run, tmp_path):
    pytest.importorskip("matplotlib")
    from results.report import load_run
    from results.report.maps import plan_map

    fig, _ = plan_map(load_run(hand_run))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "longitude (WGS84)" and ax.get_ylabel() == "latitude (WGS84)"
    xs = [t.get_text() for t in ax.get_xticklabels()]
    ys = [t.get_text() for t in ax.get_yticklabels()]
    assert len(xs) >= 3 and all(t.endswith("°W") for t in xs)
    assert len(ys) >= 3 and all(t.endswith("°N") for t in ys)
    # a tick sits where its longitude is, along the ROI's middle latitude
    frame = LocalFrame(read_plan(hand_run).scenario.origin)
    tick = ax.get_xticks()[1]
    lon, _ = frame.lonlat(tick, 3000.0)
    assert f"{abs(float(lon)):.4f}°W" == xs[1]
    # without an origin the map stays in feet
    local = make_hand_run(tmp_path / "local", source="tiny")
    fig, _ = plan_map(load_run(local))
    assert fig.axes[0].get_xlabel() == "east (ft)"


# ------------------------------------------------------------------ --origin, shipped origins

PAPER_SCENARIOS = ("paper-s1", "paper-s2", "paper-s3", "paper-s1-wind", "field")
NOMINAL = (39.8, 32.7, 3000.0)  # scenarios/generate_paper.py NOMINAL_ORIGIN


def _qgc_nav(path: Path) -> list[dict]:
    """The NAV_WAYPOINT items of a .plan."""
    doc = json.loads(path.read_text())
    return [i for i in doc["mission"]["items"] if i["command"] == 16]


def test_origin_places_a_local_run_on_the_earth(tmp_path, capsys):
    from planning.world.scenario import Origin

    run = make_hand_run(tmp_path / "local", source="tiny")
    out = tmp_path / "qgc"
    assert main(["export", str(run), "--format", "qgc", "--origin", "36.5, -84.1, 950",
                 "--out", str(out)]) == 0
    assert ("frame WGS84 (ROI (0, 0) at 36.500000, -84.100000, datum 950 ft AMSL, from "
            "--origin), altitudes amsl") in capsys.readouterr().out
    (m,) = export_run(run, "wpl", out=tmp_path / "local-wpl").missions  # the local plan
    nav = _qgc_nav(out / "UAV1.plan")
    frame = LocalFrame(Origin(36.5, -84.1, 950.0))
    east, north = frame.local([i["params"][5] for i in nav], [i["params"][4] for i in nav])
    amsl_ft = np.array([i["params"][6] for i in nav]) * FT_PER_M
    back = np.column_stack([east, north, amsl_ft - 950.0])
    assert len(nav) == m.n_waypoints and np.abs(back - m.points_ft).max() <= 0.01
    # the ROI's (0, 0) corner is the origin: the first waypoint (the start at (0, 0))
    assert (nav[0]["params"][4], nav[0]["params"][5]) == pytest.approx((36.5, -84.1), abs=1e-9)


def test_origin_moves_the_waypoints_not_the_plan(tmp_path):
    run = make_hand_run(tmp_path / "local", source="tiny")
    a = export_run(run, "geojson", out=tmp_path / "a", origin="10,20")
    b = export_run(run, "geojson", out=tmp_path / "b", origin=(-33.9, 151.2, 120.0))
    assert (a.origin.lat_deg, a.origin.lon_deg, a.origin.alt_amsl_ft) == (10.0, 20.0, 0.0)
    assert (b.origin_source, b.origin.alt_amsl_ft) == ("--origin", 120.0)
    (ma,), (mb,) = a.missions, b.missions
    np.testing.assert_array_equal(ma.points_ft, mb.points_ft)
    line_a, line_b = (next(f for f in json.loads(r.files[0].read_text())["features"]
                           if f["geometry"]["type"] == "LineString") for r in (a, b))
    lon_a, lat_a, alt_a = np.array(line_a["geometry"]["coordinates"]).T
    lon_b, lat_b, alt_b = np.array(line_b["geometry"]["coordinates"]).T
    assert lat_a.min() > 9.99 and lat_b.max() < -33.89
    assert lon_a.min() > 19.99 and lon_b.min() > 151.19
    # the same ENU plan on two tangent planes: heights differ by the datum only
    np.testing.assert_allclose(alt_b - alt_a, 120.0 * M_PER_FT, atol=1e-9)


def test_origin_equal_to_the_scenarios_gives_the_same_files(plan, tmp_path):
    base = _export(plan.run_dir, "geojson", tmp_path)
    assert base.origin_source == "scenario" and base.origin == plan.scenario.origin
    o = plan.scenario.origin
    same = export_run(plan.run_dir, "geojson", out=tmp_path / "same",
                      origin=(o.lat_deg, o.lon_deg, o.alt_amsl_ft))
    assert same.origin == o and same.origin_source == "--origin"
    assert same.files[0].read_text() == base.files[0].read_text()


def test_origin_other_than_a_geotiffs_is_refused(hand_run, tmp_path, capsys):
    # tiny-dem's terrain is a GeoTIFF sampled around its origin: the plan flew over that ground
    out = tmp_path / "moved"
    assert main(["export", str(hand_run), "--format", "qgc", "--origin", "36.6,-84.1446,950",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavplan export: --origin: the run's terrain is a GeoTIFF DEM")
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize(("value", "message"), [
    ("abc", "--origin: expected LAT,LON or LAT,LON,ALT"),
    ("1,2,3,4", "--origin: expected LAT,LON or LAT,LON,ALT"),
    ("39.8", "--origin: expected LAT,LON or LAT,LON,ALT"),
    ("", "--origin: expected LAT,LON or LAT,LON,ALT"),
    ("91,0", "--origin: lat_deg: must be in [-85, 85] deg, got 91"),
    ("0,200,0", "--origin: lon_deg: must be in [-180, 180] deg, got 200"),
    ("nan,0", "--origin: lat_deg: must be a finite number, got nan"),
    ("0,0,inf", "--origin: alt_amsl_ft: must be a finite number, got inf"),
])
def test_bad_origin_exits_2_naming_it_and_writes_nothing(tmp_path, value, message, capsys):
    run = make_hand_run(tmp_path / "local", source="tiny")
    assert main(["export", str(run), "--format", "qgc", f"--origin={value}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"uavplan export: {message}") and "Traceback" not in err
    assert not (run / "export").exists()


def test_a_southern_origin_is_given_with_equals(tmp_path, capsys):
    run = make_hand_run(tmp_path / "local", source="tiny")
    assert main(["export", str(run), "--format", "kml", "--origin=-33.9,151.2",
                 "--out", str(tmp_path / "kml")]) == 0
    assert "at -33.900000, 151.200000, datum 0 ft AMSL" in capsys.readouterr().out


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_every_shipped_paper_scenario_exports_at_its_nominal_origin(name, tmp_path, capsys):
    """qgc, kml and geojson of a run of each shipped paper scenario (a hand-made one)."""
    run = make_hand_run(tmp_path / name, source=name)
    origin = read_plan(run).scenario.origin
    assert (origin.lat_deg, origin.lon_deg, origin.alt_amsl_ft) == NOMINAL
    for fmt in ("qgc", "kml", "geojson"):
        assert main(["export", str(run), "--format", fmt, "--out", str(tmp_path / fmt)]) == 0
        assert "from the scenario" in capsys.readouterr().out
    start = _qgc_nav(tmp_path / "qgc" / "UAV1.plan")[0]["params"]
    east, north = LocalFrame(origin).local(start[5], start[4])
    uav = read_plan(run).scenario.uavs[0]
    assert (float(east), float(north)) == pytest.approx(uav.start[:2], abs=0.01)
    assert start[6] * FT_PER_M == pytest.approx(uav.start[2] + NOMINAL[2], abs=0.01)


def test_export_reads_runs_latest(hand_run, tmp_path, monkeypatch, capsys):
    from orchestrator.rundir import point_latest

    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copytree(hand_run, runs / "tiny-dem-20261223-120000-0a1b2c3d")
    point_latest(runs / "tiny-dem-20261223-120000-0a1b2c3d")
    monkeypatch.chdir(tmp_path)
    assert main(["export", "runs/latest", "--format", "geojson"]) == 0
    written = runs / "tiny-dem-20261223-120000-0a1b2c3d" / "export" / "tiny-dem.geojson"
    assert f"wrote {written.resolve()}" in capsys.readouterr().out and written.is_file()


def test_a_plan_that_passed_its_final_point_and_turned_back_ends_at_its_nearest_pass():
    # The plan flies north over its final point (0, 0), 100 ft past it, and turns back for the
    # last second: the mission keeps the samples up to the pass nearest the point, then the
    # point itself at the plan's end time — no hook for an autopilot to cut and arrive early.
    from results.export.mission import build_mission

    t = np.arange(0.0, 30.05, 0.1)
    north = np.where(t <= 29.0, -2900.0 + 100.0 * t, -100.0 * (t - 29.0))
    path = {"t_s": t, "east_ft": np.full_like(t, 30.0), "north_ft": north,
            "alt_ft": np.full_like(t, 1000.0)}
    m = build_mission("UAV1", path, 10.0, None, (55.0, 95.0), final_ft=(0.0, 0.0, 1000.0))
    np.testing.assert_allclose(m.points_ft[-1], (0.0, 0.0, 1000.0))
    assert m.points_ft[-2, 1] == pytest.approx(0.0, abs=1e-6)  # the pass at t = 29 s
    assert m.points_ft[-2, 0] == 30.0 and (np.diff(m.points_ft[:, 1]) >= 0).all()
