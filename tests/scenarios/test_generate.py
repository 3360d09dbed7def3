"""``uavplan scenario generate`` (SPEC §16): valid, feasible by construction, deterministic."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon, box

from orchestrator.cli import main
from planning.assignment.shares import service_lengths
from planning.world.scenario import PlannerSettings
from scenarios.generate import (
    DR_BASE_CLEARANCE_FT,
    FR_BASE_CLEARANCE_FT,
    MAX_SIDE_CELLS,
    SAFETY,
    GeneratorError,
    GeneratorParams,
    cell_size_ft,
    generate,
    mission_time_s,
    reference_shares,
)
from scenarios.loader import load_scenario, parse_scenario

# (UAVs, DRs, FRs, ROI side): the fleet sizes of `bench scale`, DRs twice the fleet
FLEETS = [(2, 4, 2, 12_000), (4, 8, 4, 20_000), (8, 16, 8, 30_000), (16, 32, 16, 40_000)]


def _args(n, m, k, side, seed=1, *extra):
    return ["scenario", "generate", "--uavs", str(n), "--drs", str(m), "--frs", str(k),
            "--roi-ft", str(side), "--seed", str(seed), *extra]


def _write(tmp_path, n, m, k, side, seed=1, name="gen.yaml"):
    out = tmp_path / name
    assert main(_args(n, m, k, side, seed, "--out", str(out))) == 0
    return out


@pytest.mark.parametrize(("n", "m", "k", "side"), FLEETS)
def test_generated_scenario_validates(tmp_path, capsys, n, m, k, side):
    path = _write(tmp_path, n, m, k, side)
    assert "wrote" in capsys.readouterr().out
    s = load_scenario(path)  # the loader and the environment checks
    assert (len(s.uavs), len(s.regions.desired), len(s.regions.forbidden)) == (n, m, k)
    assert s.roi.width_ft == s.roi.height_ft == side
    assert max(s.roi.shape) <= MAX_SIDE_CELLS and s.roi.cell_ft >= 20
    assert s.terrain.method == "diamond-square"
    # DRs per UAV consistent with the counts
    assert sum(u.min_drs for u in s.uavs) <= m <= sum(u.max_drs for u in s.uavs)
    assert all(u.min_drs >= 1 for u in s.uavs)
    cruise = s.aircraft.cruise_fps
    for u in s.uavs:
        assert u.max_path_length_ft == pytest.approx(u.mission_time_s * cruise)
        assert u.mission_time_s % 60 == 0


@pytest.mark.parametrize(("n", "m", "k", "side"), FLEETS)
def test_clearances_by_construction(n, m, k, side):
    made = generate(GeneratorParams(n, m, k, side, seed=5))
    s = parse_scenario(made.text)
    margin = s.roi.edge_margin_ft
    half_diag = s.roi.cell_ft * math.sqrt(0.5)
    gap = 2 * (s.regions.fr_margin_ft + half_diag)
    edge = margin + s.regions.fr_margin_ft + half_diag
    inner = box(0, 0, side, side).buffer(-edge)
    polys = [(kind, Polygon(r.polygon)) for kind, _, r in s.regions.all()]
    for i, (_, a) in enumerate(polys):
        assert inner.contains(a)  # clear of the edge strip with a corridor to spare
        for _, b in polys[i + 1:]:
            assert a.distance(b) > gap  # two grown FRs still leave a corridor
    for u in s.uavs:
        assert u.start[:2] == u.final[:2]  # back to its base
        base = Point(u.start[:2])
        # on the border area: within the edge strip's exemption of the ROI's edge
        assert min(*u.start[:2], side - u.start[0], side - u.start[1]) <= 3 * margin + 1
        for kind, poly in polys:
            keep = FR_BASE_CLEARANCE_FT if kind == "forbidden" else DR_BASE_CLEARANCE_FT
            assert poly.distance(base) >= keep
        assert u.final[2] > u.start[2]


def test_mission_time_covers_every_reference_share():
    made = generate(GeneratorParams(4, 8, 4, 20_000, seed=2))
    assert sorted(i for share in made.shares for i in share) == list(range(8))
    for tour, area, t in zip(made.tours_ft, made.areas_ft2, made.times_s, strict=True):
        assert t == pytest.approx(mission_time_s(tour, area))
        assert made.mission_time_s >= t
    assert made.mission_time_s - max(made.times_s) < 60
    # the formula: more area or a longer tour, more time
    assert mission_time_s(20_000, 2e6) > mission_time_s(10_000, 2e6) > mission_time_s(10_000, 1e6)


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path, capsys):
    a = _write(tmp_path, 4, 8, 4, 20_000, seed=7, name="a.yaml").read_bytes()
    b = _write(tmp_path, 4, 8, 4, 20_000, seed=7, name="b.yaml").read_bytes()
    c = _write(tmp_path, 4, 8, 4, 20_000, seed=8, name="c.yaml").read_bytes()
    assert a == b
    assert a != c
    capsys.readouterr()
    assert main(_args(4, 8, 4, 20_000, 7)) == 0  # without --out: the same YAML on stdout
    assert capsys.readouterr().out.encode() == a


def test_name_option(tmp_path, capsys):
    out = tmp_path / "named.yaml"
    assert main(_args(1, 1, 0, 8000, 0, "--name", "my fleet: #1", "--out", str(out))) == 0
    s = load_scenario(out)
    assert s.name == "my fleet: #1" and len(s.regions.forbidden) == 0


@pytest.mark.parametrize(("option", "value"), [
    ("--uavs", "0"), ("--uavs", "101"), ("--drs", "0"), ("--frs", "-1"), ("--seed", "-1"),
    ("--roi-ft", "-5"), ("--roi-ft", "nan"), ("--roi-ft", "1000"), ("--name", ""),
])
def test_bad_arguments_exit_2_naming_the_option(tmp_path, capsys, option, value):
    args = dict(zip(["--uavs", "--drs", "--frs", "--roi-ft", "--seed"],
                    ["2", "4", "2", "12000", "1"], strict=True))
    args[option] = value
    out = tmp_path / "never.yaml"
    argv = ["scenario", "generate", *[x for kv in args.items() for x in kv], "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert option in err and "Traceback" not in err
    assert not out.exists()


def test_unwritable_out_is_reported_and_leaves_nothing(tmp_path, capsys):
    out = tmp_path / "missing-folder" / "gen.yaml"
    assert main(_args(2, 4, 2, 12_000, 1, "--out", str(out))) == 1
    err = capsys.readouterr().err
    assert f"--out {out}" in err and "Traceback" not in err
    assert not out.parent.exists()


def test_bad_arguments_leave_an_existing_file_alone(tmp_path, capsys):
    out = tmp_path / "keep.yaml"
    out.write_text("old\n")
    assert main(_args(0, 4, 2, 12_000, 1, "--out", str(out))) == 2
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.yaml"]


def test_roi_too_small_suggests_a_side(capsys):
    assert main(_args(8, 30, 30, 6000)) == 2
    err = capsys.readouterr().err
    assert "--roi-ft: 6000 ft is too small" in err and "try --roi-ft" in err
    side = float(err.split("try --roi-ft ")[1].split()[0])
    assert generate(GeneratorParams(8, 30, 30, side, seed=1)).text  # the hint holds


def test_not_a_number_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(_args("x", 4, 2, 12000))
    assert exc.value.code == 2
    assert "--uavs" in capsys.readouterr().err


def test_params_are_frozen_and_report_every_problem():
    p = GeneratorParams(2, 4, 2, 12000, 1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.uavs = 3
    with pytest.raises(GeneratorError) as exc:
        GeneratorParams(0, 0, -1, math.inf, -1)
    assert {f for f, _ in exc.value.problems} == {"uavs", "drs", "frs", "roi_ft", "seed"}
    with pytest.raises(GeneratorError):
        GeneratorParams(True, 4, 2, 12000, 1)  # a bool is not a count
    with pytest.raises(GeneratorError) as exc:
        GeneratorParams(2, 300, 300, 12000, 1)
    assert exc.value.problems[0][0] == "frs"


def test_fewer_drs_than_uavs_is_valid():
    made = generate(GeneratorParams(4, 2, 1, 12000, seed=3))
    s = parse_scenario(made.text)
    assert all(u.min_drs == 0 for u in s.uavs) and all(u.max_drs == 2 for u in s.uavs)


def test_cell_size_keeps_the_grid_moderate():
    assert cell_size_ft(4000) == 20 and cell_size_ft(20_000) == 20
    assert cell_size_ft(40_000) == 40 and cell_size_ft(30_000) == 30
    assert cell_size_ft(52_000) == 52 and cell_size_ft(150_000) == 150
    for side in (3010.0, 12345.0, 99_999.0, 7777.5, 20_011.0):
        cell = cell_size_ft(side)
        cells = side / cell
        assert abs(cells - round(cells)) < 1e-9 and 2 <= round(cells) <= MAX_SIDE_CELLS
        assert cell >= 20 or round(cells) == 2


@pytest.mark.parametrize(("n", "m", "k", "side"), FLEETS)
def test_reference_assignment_fits_the_mtsp_limit(n, m, k, side):
    """The mTSP has a feasible assignment: the reference shares, imaging included."""
    made = generate(GeneratorParams(n, m, k, side, seed=3))
    s = parse_scenario(made.text)
    assert sorted(i for share in made.shares for i in share) == list(range(m))
    service = service_lengths(s)  # the assignment's own imaging workload, ft per DR
    centres = [Polygon(r.polygon).centroid for r in s.regions.desired]
    for u, share, tour in zip(s.uavs, made.shares, made.tours_ft, strict=True):
        assert u.min_drs <= len(share) <= u.max_drs
        assert len(share) == 2  # two DRs a UAV: either order is the same tour
        stops = [Point(u.start[:2]), *(centres[i] for i in share), Point(u.final[:2])]
        assert tour == pytest.approx(sum(a.distance(b) for a, b in itertools.pairwise(stops)))
        need = tour + float(service[list(share)].sum())
        assert SAFETY * need <= u.max_path_length_ft  # room for FR detours and turns
        assert u.mission_time_s * s.aircraft.cruise_fps == pytest.approx(u.max_path_length_ft)


def test_reference_shares_give_every_uav_its_minimum():
    bases = np.array([[0.0, 0.0], [10_000.0, 0.0]])
    centres = np.array([[1000.0, 0.0], [2000.0, 0.0], [3000.0, 0.0]])  # all nearer base 0
    assert reference_shares(bases, centres, min_drs=0, cap=3) == [[0, 1, 2], []]
    assert reference_shares(bases, centres, min_drs=1, cap=2) == [[0, 1], [2]]
    assert reference_shares(bases, centres, min_drs=0, cap=2) == [[0, 1], [2]]


def test_planner_settings_are_the_defaults():
    s = parse_scenario(generate(GeneratorParams(2, 4, 2, 12_000, seed=1)).text)
    assert s.planner == PlannerSettings()
