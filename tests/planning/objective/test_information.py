"""Collected information (§3.1, SPEC §5): hand-computable swaths and the kernel/reference twin."""

import math
import pickle

import numpy as np
import pytest

from planning.objective.information import (
    collect_information,
    coverage_info,
    footprint_samples,
    reference_coverage,
    team_coverage,
)
from planning.world.arrays import ScenarioArrays

CELL = 20.0
ROWS = COLS = 200  # 4000 ft x 4000 ft


def make_arrays(dr_boxes=((50, 100, 50, 150),), heights=None, **kw) -> ScenarioArrays:
    """Flat (or given) terrain with rectangular DRs given as (row0, row1, col0, col1)."""
    labels = np.full((ROWS, COLS), -1, dtype=np.int32)
    for k, (r0, r1, c0, c1) in enumerate(dr_boxes):
        labels[r0:r1, c0:c1] = k
    h = np.zeros((ROWS, COLS)) if heights is None else heights
    return ScenarioArrays.from_grids(heights_ft=h, cell_ft=CELL, dr_labels=labels, **kw)


def straight_line(e0, n0, heading, speed=75.0, duration=60.0, dt=0.1):
    t = np.arange(0.0, duration + 1e-9, dt)
    return (t, e0 + speed * t * math.sin(heading), n0 + speed * t * math.cos(heading))


def selected(arrays, t, e, n, agl, heading):
    idx = footprint_samples(arrays, t, e, n, agl)
    return e[idx], n[idx], agl[idx], heading[idx]


def swath_value(arrays, offset, agl):
    """Best value of a cell at lateral ``offset`` from a long straight pass (per-cell rule)."""
    off = abs(offset)
    for k in range(3):
        if off <= agl * arrays.tan_half[k]:
            return arrays.ring_weights[k] / max(agl, arrays.min_agl_ft)
    return 0.0


def analytic_pass_ci(arrays, north_line, agl, rows=(50, 100), cols=(50, 150)):
    """Exact CI of an eastward pass over the rectangle (cell-centre rule)."""
    length_cells = cols[1] - cols[0]
    total = 0.0
    for i in range(*rows):
        total += swath_value(arrays, (i + 0.5) * CELL - north_line, agl)
    return total * length_cells * CELL * CELL


def fly_pass(arrays, north_line, agl, heading=math.pi / 2, e0=0.0, coverage=None):
    t, e, n = straight_line(e0, north_line, heading, duration=4000.0 / 75.0)
    a = np.full_like(t, agl)
    h = np.full_like(t, heading)
    cov, _ = collect_information(arrays, *selected(arrays, t, e, n, a, h), coverage=coverage)
    return cov


def test_straight_level_pass_collects_the_analytic_swath():
    arrays = make_arrays()
    agl = 1000.0
    cov = fly_pass(arrays, 1500.0, agl)
    ci, dr_info, seen = coverage_info(arrays, cov)
    # Continuous swath: length * sum_k alpha_k * band width_k / agl (tan footprint, SPEC §5).
    th, w = arrays.tan_half, arrays.ring_weights
    length = 100 * CELL
    widths = 2 * agl * np.diff(np.concatenate(([0.0], th)))
    continuous = length * float(np.sum(w * widths)) / agl
    # Within one cell per band edge (six edges, each worth at most its weight step).
    tol = 2 * length * CELL * w[0] / agl
    assert abs(ci - continuous) <= tol
    # And exactly the cell-centre rule.
    assert ci == pytest.approx(analytic_pass_ci(arrays, 1500.0, agl), rel=1e-12)
    assert dr_info[0] == pytest.approx(ci)
    rings = int(np.count_nonzero(np.abs((np.arange(50, 100) + 0.5) * CELL - 1500) <= agl * th[2]))
    assert seen[0] == pytest.approx(rings * 100 * CELL * CELL)


@pytest.mark.parametrize("heading", [0.0, math.pi, 3 * math.pi / 2])
def test_swath_does_not_depend_on_flight_direction(heading):
    # A square DR, crossed north, south or west through its middle, collects the same CI.
    arrays = make_arrays(((50, 150, 50, 150),))
    agl = 900.0
    start = {0.0: (2000.0, 0.0), math.pi: (2000.0, 4000.0), 3 * math.pi / 2: (4000.0, 2000.0)}
    e0, n0 = start[heading]
    t, e, n = straight_line(e0, n0, heading, duration=4000.0 / 75.0)
    a, h = np.full_like(t, agl), np.full_like(t, heading)
    cov, _ = collect_information(arrays, *selected(arrays, t, e, n, a, h))
    ci, _, _ = coverage_info(arrays, cov)
    t, e, n = straight_line(0.0, 2000.0, math.pi / 2, duration=4000.0 / 75.0)
    east = np.full_like(t, math.pi / 2)
    cov_e, _ = collect_information(arrays, *selected(arrays, t, e, n, a, east))
    assert ci == pytest.approx(coverage_info(arrays, cov_e)[0], rel=1e-12)


def test_same_line_twice_adds_nothing():
    arrays = make_arrays()
    cov = fly_pass(arrays, 1500.0, 1000.0)
    once = coverage_info(arrays, cov)[0]
    cov = fly_pass(arrays, 1500.0, 1000.0, coverage=cov)
    assert coverage_info(arrays, cov)[0] == once
    # Back along the same line (reversed heading): still nothing new.
    t, e, n = straight_line(4000.0, 1500.0, 3 * math.pi / 2, duration=4000.0 / 75.0)
    a, h = np.full_like(t, 1000.0), np.full_like(t, 3 * math.pi / 2)
    cov, _ = collect_information(arrays, *selected(arrays, t, e, n, a, h), coverage=cov)
    assert coverage_info(arrays, cov)[0] == pytest.approx(once, rel=1e-12)


def test_lower_pass_adds_exactly_the_resolution_gain():
    arrays = make_arrays()
    high, low = 1000.0, 500.0
    cov = fly_pass(arrays, 1500.0, high)
    before = coverage_info(arrays, cov)[0]
    cov = fly_pass(arrays, 1500.0, low, coverage=cov)
    after = coverage_info(arrays, cov)[0]
    gain = 0.0
    for i in range(50, 100):
        off = (i + 0.5) * CELL - 1500.0
        v_high, v_low = swath_value(arrays, off, high), swath_value(arrays, off, low)
        gain += (max(v_high, v_low) - v_high) * 100 * CELL * CELL
    assert gain > 0
    assert after - before == pytest.approx(gain, rel=1e-12)


def test_path_that_never_touches_a_dr_collects_zero():
    arrays = make_arrays()
    # 1000 ft AGL: outer half edge 268 ft; the line runs 400 ft north of the DR's top edge.
    cov = fly_pass(arrays, 2000.0 + 400.0, 1000.0)
    ci, dr_info, seen = coverage_info(arrays, cov)
    assert ci == 0.0 and not dr_info.any() and not seen.any()


def test_below_min_agl_images_are_valued_at_min_agl():
    arrays = make_arrays(min_agl_ft=300.0)
    cov = fly_pass(arrays, 1500.0, 150.0)
    assert cov.max() == pytest.approx(arrays.ring_weights[0] / 300.0)


def test_counts_agree_with_the_map():
    rng = np.random.default_rng(3)
    arrays = make_arrays(((20, 60, 20, 90), (120, 180, 100, 190)))
    n = 400
    e, nn = rng.uniform(0, 4000, n), rng.uniform(0, 4000, n)
    agl, h = rng.uniform(100, 2500, n), rng.uniform(0, 2 * math.pi, n)
    cov, counts = collect_information(arrays, e, nn, agl, h)
    np.testing.assert_array_equal(counts, np.bincount(arrays.dr_cell_region[cov > 0], minlength=2))


def random_path(rng, n_s=240, dt=0.1):
    """A smooth random flight: turning, climbing and descending, at 0.1 s samples."""
    t = np.arange(0.0, n_s, dt)
    turn = np.repeat(rng.uniform(-0.15, 0.15, n_s // 20 + 1), int(20 / dt))[: t.size]
    heading = rng.uniform(0, 2 * math.pi) + np.cumsum(turn) * dt
    speed = rng.uniform(55, 95)
    e = rng.uniform(500, 3500) + np.cumsum(speed * np.sin(heading)) * dt
    n = rng.uniform(500, 3500) + np.cumsum(speed * np.cos(heading)) * dt
    agl = rng.uniform(400, 1500) + 300 * np.sin(t / rng.uniform(20, 60))
    return t, e, n, agl, np.mod(heading, 2 * math.pi)


@pytest.mark.parametrize("seed", range(6))
def test_kernel_agrees_with_pure_python_reference(seed):
    rng = np.random.default_rng(seed)
    heights = rng.uniform(0, 50, (ROWS, COLS))
    arrays = make_arrays(((10, 80, 10, 70), (90, 190, 60, 120), (30, 60, 150, 199)), heights)
    t, e, n, agl, h = random_path(rng)
    idx = footprint_samples(arrays, t, e, n, agl)
    assert idx[0] == 0 and np.all(np.diff(t[idx]) <= 1.0 + 1e-9)
    cov, _ = collect_information(arrays, e[idx], n[idx], agl[idx], h[idx])
    ref = reference_coverage(arrays, e[idx], n[idx], agl[idx], h[idx])
    assert ref.max() > 0
    np.testing.assert_array_equal(cov, ref)
    # Random single footprints, any heading, anywhere (also half outside the ROI).
    m = 300
    pe, pn = rng.uniform(-300, 4300, m), rng.uniform(-300, 4300, m)
    pa, ph = rng.uniform(50, 3000, m), rng.uniform(-7, 7, m)
    cov, _ = collect_information(arrays, pe, pn, pa, ph)
    np.testing.assert_array_equal(cov, reference_coverage(arrays, pe, pn, pa, ph))


def test_kernel_agrees_with_reference_on_degenerate_footprints():
    # Axis-aligned and nearly axis-aligned headings, centres on cell centres and cell edges,
    # ring edges exactly on cell centres: the ill-conditioned cases of the row spans.
    arrays = make_arrays(((70, 130, 70, 130),))
    eps = (0.0, 1e-15, 1e-13, 1e-11, 1e-9, 1e-6, -1e-12)
    headings = [base + d for base in (0.0, math.pi / 4, math.pi / 2, math.pi, 1.5 * math.pi)
                for d in eps]
    agl_exact = [k * CELL / arrays.tan_half[ring] for ring in range(3) for k in (1, 2, 3.5)]
    pts = [(2000.0, 2000.0), (2010.0, 2010.0), (2010.0, 2000.0), (1990.0, 2030.0)]
    for h in headings:
        for agl in [*agl_exact, 300.0, 1000.0]:
            for e, n in pts:
                args = ([e], [n], [agl], [h])
                cov, _ = collect_information(arrays, *args)
                np.testing.assert_array_equal(cov, reference_coverage(arrays, *args))
    # Random near-axis headings, ring edges on cell centres, centres on a 10 ft lattice.
    rng = np.random.default_rng(11)
    m = 600
    tiny = rng.choice([0, 1e-16, 1e-14, 1e-12, 1e-10, 1e-8, 1e-6, 1e-4], m) * rng.choice([-1, 1], m)
    h = rng.integers(0, 8, m) * math.pi / 4 + tiny
    ring = rng.integers(0, 3, m)
    agl = rng.integers(1, 30, m) / 2 * CELL / arrays.tan_half[ring]
    e, n = rng.integers(150, 250, m) * 10.0, rng.integers(150, 250, m) * 10.0
    for q in range(m):
        args = ([e[q]], [n[q]], [agl[q]], [h[q]])
        cov, _ = collect_information(arrays, *args)
        np.testing.assert_array_equal(cov, reference_coverage(arrays, *args))


def test_one_hertz_sampling_is_close_to_dense_sampling():
    # CI accuracy vs footprint rate, on curvy (up to 8.6 deg/s), climbing paths: footprints at
    # 1 Hz (plus the r1 distance rule) lose 1.5-2.5 % of the CI of a footprint at every 0.1 s
    # sample (the outer corners sweeping during turns), 0.2 s loses < 0.5 %.
    arrays = make_arrays(((0, 200, 0, 200),))
    for seed in range(4):
        rng = np.random.default_rng(100 + seed)
        t, e, n, agl, h = random_path(rng)
        agl = np.clip(agl, 250, None)
        ci = {}
        for dt in (1.0, 0.2):
            idx = footprint_samples(arrays, t, e, n, agl, info_dt_s=dt)
            ci[dt] = coverage_info(arrays, collect_information(
                arrays, e[idx], n[idx], agl[idx], h[idx])[0])[0]
        dense = coverage_info(arrays, collect_information(arrays, e, n, agl, h)[0])[0]
        assert ci[1.0] <= ci[0.2] <= dense + 1e-9
        assert ci[1.0] >= 0.97 * dense
        assert ci[0.2] >= 0.99 * dense


def test_low_flight_takes_footprints_by_distance():
    arrays = make_arrays()
    t, e, n = straight_line(0.0, 1500.0, math.pi / 2, speed=90.0, duration=20.0)
    agl = np.full_like(t, 300.0)  # r1 = 26 ft < 90 ft flown per second
    idx = footprint_samples(arrays, t, e, n, agl)
    assert np.diff(e[idx]).max() <= 300.0 * arrays.tan_half[0] + 90.0 * 0.1 + 1e-9
    t2, e2, n2 = straight_line(0.0, 1500.0, math.pi / 2, speed=60.0, duration=20.0)
    idx2 = footprint_samples(arrays, t2, e2, n2, np.full_like(t2, 2000.0))
    np.testing.assert_allclose(np.diff(t2[idx2]), 1.0, atol=1e-6)


def test_team_map_is_the_cellwise_best():
    a = np.array([0.0, 0.2, 0.5, 0.0])
    b = np.array([0.1, 0.1, 0.6, 0.0])
    np.testing.assert_array_equal(team_coverage([a, b]), [0.1, 0.2, 0.6, 0.0])
    assert team_coverage([a]) is not a


def test_scenario_arrays_pickle_and_compact_index():
    arrays = make_arrays(((0, 3, 0, 2), (5, 6, 7, 9)))
    back = pickle.loads(pickle.dumps(arrays))
    assert not back.heights_ft.flags.writeable and not back.dr_cell_index.flags.writeable
    np.testing.assert_array_equal(back.dr_cell_index, arrays.dr_cell_index)
    assert back.dr_ids == ("DR1", "DR2") and back.n_dr_cells == 8
    idx = arrays.dr_cell_index
    assert sorted(idx[idx >= 0].tolist()) == list(range(8))
    np.testing.assert_array_equal(arrays.dr_cell_region[idx[arrays.dr_labels >= 0]],
                                  arrays.dr_labels[arrays.dr_labels >= 0])
    assert arrays.dr_row_lo[0] == 0 and arrays.dr_row_hi[0] == 1
    assert arrays.dr_row_lo[5] == 7 and arrays.dr_row_hi[5] == 8
    assert arrays.dr_row_lo[4] > arrays.dr_row_hi[4]
    with pytest.raises(ValueError):
        arrays.heights_ft[0, 0] = 1.0  # read-only
