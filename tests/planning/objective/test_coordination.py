"""Conflict classes and the team's standing under one map (SPEC §15)."""

import numpy as np
import pytest

from planning.objective.coordination import conflict_classes, reach_mask, team_standing
from planning.objective.information import dr_cell_centres
from planning.objective.rows import ROW, ROW_COLUMNS
from planning.world.arrays import ScenarioArrays


def _arrays(rows=4, cols=10, cell=100.0):
    """A strip of DR cells 10 wide: DR0 the west half, DR1 the east half."""
    heights = np.zeros((rows, cols))
    dr = np.full((rows, cols), -1, dtype=np.int32)
    dr[:, :5] = 0
    dr[:, 5:] = 1
    return ScenarioArrays.from_grids(heights_ft=heights, dr_labels=dr, cell_ft=cell)


class _Model:
    """A reference rule: fitness = 2 CI - energy; feasible when energy < 100."""

    def reference(self, rows):
        rows = np.atleast_2d(rows)
        return (rows[:, ROW["energy_ft_lbf"]] < 100,
                2.0 * rows[:, ROW["info"]] - rows[:, ROW["energy_ft_lbf"]])


def _row(info, energy):
    r = np.zeros(len(ROW_COLUMNS))
    r[ROW["info"]], r[ROW["energy_ft_lbf"]] = info, energy
    return r


def test_cell_centres_follow_the_compact_map():
    a = _arrays()
    c = dr_cell_centres(a)
    assert c.shape == (a.dr_cell_region.size, 2)
    for k in range(len(c)):
        i, j = int(c[k, 1] // a.cell_ft), int(c[k, 0] // a.cell_ft)
        assert a.dr_cell_index[i, j] == k


def test_reach_is_the_grown_ellipse_of_start_and_final():
    a = _arrays()
    # start and final at the west edge, 10 s at 20 ft/s: 200 ft of path, out and back 100 ft
    m = reach_mask(a, (0.0, 200.0), (0.0, 200.0), 10.0, 20.0, footprint_ft=0.0)
    c = dr_cell_centres(a)
    d = 2 * np.hypot(c[:, 0], c[:, 1] - 200.0)
    assert np.array_equal(m, d <= 200.0) and 0 < m.sum() < len(m)
    grown = reach_mask(a, (0.0, 200.0), (0.0, 200.0), 10.0, 20.0, footprint_ft=300.0)
    assert grown.sum() > m.sum() and np.all(grown[m])


def test_classes_keep_conflicting_uavs_apart_and_pack_the_rest():
    west = np.array([1, 1, 0, 0], dtype=bool)
    east = np.array([0, 0, 1, 1], dtype=bool)
    middle = np.array([0, 1, 1, 0], dtype=bool)
    assert conflict_classes([west, east]) == [[0, 1]]
    assert conflict_classes([west, east, middle]) == [[0, 1], [2]]
    assert conflict_classes([west, middle, east]) == [[0, 2], [1]]
    assert conflict_classes([west, west, west]) == [[0], [1], [2]]


def test_standing_counts_each_cell_once_and_credits_the_first_best():
    a = _arrays()
    m = a.dr_cell_region.size
    area = a.cell_area_ft2
    c1 = np.zeros(m)
    c2 = np.zeros(m)
    c1[:10] = 1.0
    c2[5:15] = 1.0  # cells 5..9 imaged by both, equally: credited to UAV 0
    c2[15:20] = 0.5
    s = team_standing(a, [_Model(), _Model()], [_row(999.0, 10.0), _row(-1.0, 20.0)],
                      [c1, c2])
    assert s.info == pytest.approx((15 + 2.5) * area)
    assert s.shares.tolist() == pytest.approx([10 * area, 7.5 * area])
    assert s.own_info == pytest.approx((10 + 12.5) * area)
    # the rows' own CI is replaced by the shares: 2 * team CI less the energies
    assert s.fitness_ref == pytest.approx(2 * s.info - 30.0)
    assert s.feasible
    infeasible = team_standing(a, [_Model(), _Model()], [_row(0, 10.0), _row(0, 200.0)],
                               [c1, c2])
    assert not infeasible.feasible and infeasible.key() < s.key()


def test_a_uavs_marginal_gain_is_the_teams_gain():
    """Gauss–Seidel's premise: with the others fixed, the team's fitness moves one for one
    with the UAV's fitness on the others' map."""
    a = _arrays()
    rng = np.random.default_rng(3)
    m = a.dr_cell_region.size
    others = rng.random(m) * (rng.random(m) < 0.5)
    before, after = rng.random(m) * 0.8, rng.random(m)
    area = a.cell_area_ft2

    def marginal(c):
        return float(np.maximum(c - others, 0.0).sum() * area)

    team = [team_standing(a, [_Model(), _Model()], [_row(0, 5.0), _row(0, 7.0)], [others, c])
            for c in (before, after)]
    own = [2 * marginal(c) - 7.0 for c in (before, after)]
    assert team[1].fitness_ref - team[0].fitness_ref == pytest.approx(own[1] - own[0])


@pytest.mark.parametrize("n", [1, 2, 3, 5, 16])
def test_leave_one_out_team_maps_equal_the_team_of_the_others(n):
    from planning.objective.coordination import team_maps_without_each
    from planning.objective.information import team_coverage

    rng = np.random.default_rng(n)
    maps = [rng.random(200) * (rng.random(200) < 0.4) for _ in range(n)]
    before = [m.copy() for m in maps]
    got = team_maps_without_each(maps)
    assert len(got) == n
    for j in range(n):
        others = [maps[i] for i in range(n) if i != j]
        if not others:
            assert got[j] is None
        else:
            assert np.array_equal(got[j], team_coverage(others))  # bit for bit
    assert all(np.array_equal(a, b) for a, b in zip(maps, before, strict=True))  # untouched
