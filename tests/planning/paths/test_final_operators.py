"""The final stage's operators on hand-built situations (§5.5, SPEC §7), re-simulated."""

import math

import numpy as np
import pytest
from final_world import make_world

from planning.ga.registry import (
    FINAL_KNOWN,
    INFORMATION,
    KIND_INFORMATION,
    KIND_PROPOSED,
    OPERATORS,
    PROPOSED_ORDER,
)
from planning.objective.rows import ROW
from planning.paths.final.chromosome import continuous, repair
from planning.paths.final.operators import ates, calt, pffr, ptdr, ptdr2, ptfp, ridr
from planning.paths.final.operators.pull import srdr, wandering
from planning.paths.final.operators.push import push_steps
from planning.paths.final.summary import KIND_DR, KIND_FR, KIND_OUT


@pytest.fixture(scope="module")
def world():
    return make_world()


def test_registry_holds_the_eight_proposed_and_the_information_operators():
    assert set(PROPOSED_ORDER) == {"PFFR", "CALT", "ATES", "SRDR", "PTDR", "PTDR2", "RIDR",
                                   "PTFP"}
    assert set(INFORMATION) == {"cut_loops", "sweep_new_area", "fly_fast", "descend_imaged"}
    assert [s.label for s in OPERATORS.of_kind(KIND_PROPOSED, KIND_INFORMATION)] == [
        *PROPOSED_ORDER, *INFORMATION]
    assert set(FINAL_KNOWN) == set(PROPOSED_ORDER) | set(INFORMATION) | {"crossover", "mutation"}


def test_descriptive_names_and_acronyms_resolve_to_one_operator():
    assert OPERATORS.get("push_from_fr") is OPERATORS.get("PFFR")
    assert OPERATORS.get("push_from_fr").func is pffr
    assert OPERATORS.label("roam_in_dr") == "RIDR" and OPERATORS.label("cut_loops") == "cut_loops"
    assert OPERATORS.get("final_crossover").label == "crossover"
    assert {s.name for s in OPERATORS.of_kind(KIND_PROPOSED)} == {
        "push_from_fr", "change_altitude", "ascend_to_escape", "steer_to_next_dr", "pull_to_dr",
        "turn_to_next_dr", "roam_in_dr", "pull_to_final_point"}
    assert OPERATORS.get("cut_loops", KIND_INFORMATION).func.__name__ == "cut_loops"
    with pytest.raises(KeyError, match="unknown operator 'PFFR'"):
        OPERATORS.get("PFFR", KIND_INFORMATION)


def test_summary_segments_of_a_path_straight_through_the_fr(world):
    row, summ = world.fly(world.genome(math.pi / 2))
    fr = summ.segments_of(KIND_FR)
    assert len(fr) == 1
    _, region, i_in, i_out = fr[0]
    # east from 1000 ft at 75 ft/s: the FR spans east 6000..8000 ft, 67..93 s
    assert region == 0 and abs(i_in - 67) <= 1 and abs(i_out - 93) <= 1
    assert row[ROW["forbidden_s"]] == pytest.approx(2000.0 / 75.0, abs=0.3)
    assert not len(summ.segments_of(KIND_DR)) and not len(summ.segments_of(KIND_OUT))


def test_pffr_on_a_path_straight_through_a_square_fr_resimulates_outside_it(world):
    genome = world.genome(math.pi / 2)
    _row, summ = world.fly(genome)
    problem = world.problem(summ)
    child = pffr(genome, summ, problem, np.random.default_rng(0))
    assert not np.array_equal(child, genome)
    row2, summ2 = world.fly(child)
    assert row2[ROW["forbidden_s"]] == 0.0 and row2[ROW["outside_roi_s"]] == 0.0
    # the rest of the path stays as it was: it rejoins the parent's track before the end
    d = np.hypot(*(summ2.track() - summ.track()).T)
    assert d[-30:].max() < 250.0 and d[:50].max() < 1.0
    assert push_steps(2000.0, float(np.hypot(2000.0, 2000.0))) == 6
    assert push_steps(10.0, 2828.0) == 1 and push_steps(1e5, 2828.0) == 8


def test_ptfp_on_a_path_ending_1000_ft_off_resimulates_within_tolerance(world):
    # 4 degrees north of east: after 14,000 ft of flight the end is about 1,000 ft off
    w = make_world(start=(1000.0, 2000.0, 1000.0), final=(15000.0, 2000.0, 1000.0),
                   dr_order=())
    genome = w.genome(math.pi / 2 - math.radians(4.0), alt=1200.0)
    row, summ = w.fly(genome)
    assert 900.0 < row[ROW["final_horizontal_ft"]] < 1200.0
    child = ptfp(genome, summ, w.problem(summ), np.random.default_rng(1))
    child = calt(child, summ, w.problem(summ), np.random.default_rng(1), focus="final")
    row2, _ = w.fly(child)
    assert row2[ROW["final_horizontal_ft"]] <= 200.0
    assert row2[ROW["final_alt_error_ft"]] <= 100.0


def test_ptdr_turns_a_near_miss_into_a_visit():
    # east-bound at north 8200, north of the FR: DR1 (north 8800..9800) is missed by 600 ft
    w = make_world(start=(1000.0, 8200.0, 1000.0), final=(15000.0, 8200.0, 1000.0))
    genome = w.genome(math.pi / 2)
    row, summ = w.fly(genome)
    assert not summ.dr_visited[0] and row[ROW["forbidden_s"]] == 0.0
    child = ptdr(genome, summ, w.problem(summ), np.random.default_rng(2))
    row2, summ2 = w.fly(child)
    assert summ2.dr_visited[0]
    assert row2[ROW["forbidden_s"]] == 0.0 and row2[ROW["outside_roi_s"]] == 0.0


def test_ptdr2_turns_at_most_four_headings_toward_the_next_dr(world):
    w = make_world(dr_order=(0,))
    genome = w.genome(math.pi / 2)
    _row, summ = w.fly(genome)
    child = ptdr2(genome, summ, w.problem(summ), np.random.default_rng(3))
    moved = np.flatnonzero(w.layout.heading(child) != w.layout.heading(genome))
    assert 1 <= len(moved) <= 4 and moved[0] == 0  # the next DR is the first: from the start
    bearing = math.atan2(*(w.arrays.dr_centers[0] - np.array([1000.0, 7000.0])))
    toward = math.remainder(bearing - math.pi / 2, 2 * math.pi)  # DR1 is left of the course
    turned = math.remainder(float(w.layout.heading(child)[0]) - math.pi / 2, 2 * math.pi)
    # toward the DR, or harder the same way (at most 1.6 rad past the bearing)
    assert math.copysign(1, turned) == math.copysign(1, toward)
    assert abs(turned) >= abs(toward) - 1e-6 and abs(turned - toward) <= 1.6 + 1e-6
    _row2, summ2 = w.fly(child)
    centre = w.arrays.dr_centers[0]
    assert (np.hypot(*(summ2.track() - centre).T).min()
            < np.hypot(*(summ.track() - centre).T).min())


def test_ptdr2_brings_a_path_that_points_at_the_dr_but_bends_past_it_nearer():
    # 50 s at DR1's centre (a little left of it), then east: the path passes some 900 ft
    # south of the centre. Turning toward the DR's bearing from the start (to the right)
    # would move it farther south; PTDR2 turns toward the DR as seen from where the path
    # passes it (north).
    w = make_world(dr_order=(0,))
    centre = w.arrays.dr_centers[0]
    aim = math.atan2(*(centre - np.array([1000.0, 7000.0]))) - 0.03
    heading = np.where(np.arange(w.layout.n_steps) < 50, aim, math.pi / 2)
    genome = w.genome(heading)
    _row, summ = w.fly(genome)
    near = np.hypot(*(summ.track() - centre).T).min()
    assert not summ.dr_visited[0] and 700.0 < near < 1100.0
    child = ptdr2(genome, summ, w.problem(summ), np.random.default_rng(4))
    moved = np.flatnonzero(w.layout.heading(child) != w.layout.heading(genome))
    assert 2 <= len(moved) <= 4 and moved[0] == 0
    _row2, summ2 = w.fly(child)
    assert np.hypot(*(summ2.track() - centre).T).min() < near - 40.0  # four seconds: ~70 ft


def test_ates_climbs_ahead_of_a_ridge():
    heights = np.zeros((800, 800))
    heights[:, 550:600] = 900.0  # a ridge 11,000..12,000 ft east
    w = make_world(start=(1000.0, 2000.0, 1000.0), final=(15000.0, 2000.0, 1300.0),
                   dr_order=(), heights=heights)
    genome = w.genome(math.pi / 2, alt=1000.0)
    _row, summ = w.fly(genome)
    # the decoder raises the altitude only shortly before the ridge: the aircraft skims it
    problem = w.problem(summ)
    assert summ.agl.min() < problem.critical_agl_ft
    child = ates(genome, summ, problem, np.random.default_rng(4))
    _row2, summ2 = w.fly(child)
    assert summ2.agl.min() > summ.agl.min() + 100.0


def test_calt_over_a_dr_descends_for_resolution_only_when_the_energy_allows():
    from dataclasses import replace

    w = make_world(start=(1000.0, 9300.0, 2500.0), final=(15000.0, 9300.0, 2500.0))
    genome = w.genome(math.pi / 2, alt=2500.0)
    row, summ = w.fly(genome)
    assert summ.dr_visited[0]
    # 2,500 ft AGL: the outer footprint (1,340 ft) is wider than DR1 (1,000 ft), so a lower
    # pass sees the same cells at a better resolution, but climbing back costs energy: under
    # the default weights (w_energy 0.01) a 400 ft dive gains ~21 CI and costs ~160
    problem = w.problem(summ)
    assert np.array_equal(calt(genome, summ, problem, np.random.default_rng(5), focus="dr",
                               dr=0), genome)
    free = replace(problem, base_weights=replace(w.weights, energy=0.0))
    child = calt(genome, summ, free, np.random.default_rng(5), focus="dr", dr=0)
    assert w.layout.altitude(child).min() < 2500.0 - 300.0
    row2, summ2 = w.fly(child)
    assert row2[ROW["info"]] > row[ROW["info"]] + 10.0 and summ2.dr_visited[0]


def test_srdr_and_ridr_do_nothing_where_they_do_not_apply(world):
    genome = world.genome(math.pi / 2)
    _row, summ = world.fly(genome)
    problem = world.problem(summ)
    rng = np.random.default_rng(6)
    assert np.array_equal(ridr(genome, summ, problem, rng), genome)  # no DR entered
    assert np.array_equal(ptdr2(genome, summ, problem, rng), genome) is False  # DR1 missed
    # a path that visits its DR does not wander: SRDR leaves it as it is
    w = make_world(start=(1000.0, 9300.0, 1000.0), final=(15000.0, 9300.0, 1000.0))
    through = w.genome(math.pi / 2)
    _row, summ_t = w.fly(through)
    assert summ_t.dr_visited[0] and wandering(summ_t, w.problem(summ_t)) is None
    assert np.array_equal(srdr(through, summ_t, w.problem(summ_t), rng), through)


def test_srdr_steers_a_wandering_path_back_to_its_dr():
    # the seed path flies east through DR1 (due at ~75 s); this one turns south-east after
    # 20 s, away from DR1, and would never reach it in time: SRDR re-aims it at DR1
    w = make_world(start=(1000.0, 9300.0, 1000.0), final=(15000.0, 9300.0, 1000.0))
    seed = w.genome(math.pi / 2)
    _row, seed_summ = w.fly(seed)
    problem = w.problem(seed_summ)
    h = np.full(w.layout.n_steps, math.pi / 2)
    h[20:] = 2.4
    away = w.genome(h)
    _row, summ = w.fly(away)
    assert not summ.dr_visited[0] and wandering(summ, problem) is not None
    child = srdr(away, summ, problem, np.random.default_rng(4))
    assert not np.array_equal(child, away)
    _row2, summ2 = w.fly(child)
    centre = w.arrays.dr_centers[0]
    miss = [float(np.hypot(*(s.track() - centre).T).min()) for s in (summ, summ2)]
    assert miss[1] < 0.5 * miss[0]
    assert summ2.dr_visited[0]


def test_ridr_sweeps_the_dr_the_path_loiters_over():
    # low (450 ft: a narrow footprint), east through DR1, a U-turn back west through it, and
    # east again: two passes leave most of its cells unseen
    w = make_world(start=(1000.0, 9300.0, 450.0), final=(15000.0, 9300.0, 450.0))
    h = np.full(w.layout.n_steps, math.pi / 2)
    h[80:92] = np.linspace(math.pi / 2, -math.pi / 2, 12)
    h[92:106] = -math.pi / 2
    h[106:118] = np.linspace(-math.pi / 2, -1.5 * math.pi, 12)
    h[118:] = -1.5 * math.pi
    genome = w.genome(h, alt=450.0)
    _row, summ = w.fly(genome)
    assert summ.dr_collected[0] < 0.35 and len(summ.segments_of(KIND_DR)) == 2
    problem = w.problem(summ)
    rng = np.random.default_rng(8)
    assert np.array_equal(ridr(genome, summ, problem, rng, target=1), genome)  # no such DR
    child = ridr(genome, summ, problem, rng, target=0)
    row2, summ2 = w.fly(child)
    assert summ2.dr_collected[0] > summ.dr_collected[0] + 0.1
    assert row2[ROW["forbidden_s"]] == 0.0 and row2[ROW["outside_roi_s"]] == 0.0


@pytest.mark.parametrize("skip_repair", [False, True])
def test_operators_repair_what_they_change_into_the_envelope(world, monkeypatch, skip_repair):
    # parents outside the envelope (airspeed beyond 55..95 ft/s, altitude below the 300 ft
    # floor in places): every child an operator changed must be brought back inside by
    # `repair`; with `repair` skipped the same children are not (so this test can fail)
    import planning.paths.final.operators as ops

    if skip_repair:
        for name in ("altitude", "finish", "pull", "push", "sweep", "classical"):
            module = getattr(ops, name)
            monkeypatch.setattr(module, "repair", lambda g, layout, *a, **k: np.asarray(
                g, dtype=np.float32), raising=True)
    rng = np.random.default_rng(7)
    lo, hi = world.layout.airspeed_fps
    floor = world.arrays.heights_ft.max() + world.layout.min_agl_ft
    checked = bad = 0
    for trial in range(6):
        heading = math.pi / 2 + 0.3 * np.sin(np.arange(world.layout.n_steps) / (7.0 + trial))
        genome = world.genome(heading, speed=float(rng.uniform(55, 95)),
                              alt=float(rng.uniform(350, 2000)))
        _row, summ = world.fly(genome)
        problem = world.problem(summ)
        parent = genome.copy()  # the flown path, its commands then pushed out of the envelope
        world.layout.airspeed(parent)[::2] = 110.0 if trial % 2 else 40.0
        world.layout.altitude(parent)[1::3] = 150.0
        for name in PROPOSED_ORDER:
            child = OPERATORS[name].func(parent, summ, problem, rng)
            assert child.dtype == np.float32 and child.shape == genome.shape
            if np.array_equal(child, parent):
                continue  # the operator did not apply
            v = world.layout.airspeed(child)
            a = world.layout.altitude(child)
            checked += 1
            ok = (v.min() >= lo - 1e-3 and v.max() <= hi + 1e-3
                  and a.min() >= floor - 1e-3)
            bad += not ok
            if not skip_repair:
                assert ok, name
    assert checked >= 6
    assert (bad > 0) == skip_repair


def test_repair_and_continuity():
    w = make_world()
    g = w.genome(0.0)
    w.layout.heading(g)[50:] += 4 * math.pi  # a jump of two full turns is no turn at all
    w.layout.airspeed(g)[3] = 500.0
    w.layout.altitude(g)[4] = -50.0
    r = repair(g, w.layout)
    assert np.abs(np.diff(w.layout.heading(r))).max() < 1e-6
    assert w.layout.airspeed(r)[3] == 95.0 and w.layout.altitude(r)[4] == 300.0
    h = np.array([0.0, 3.0, -3.0, 0.1])
    continuous(h)
    assert np.abs(np.diff(h)).max() < math.pi
