"""The seconds ledger (SPEC §15): every second of a mission in one of five classes."""

import math

import numpy as np
import pytest

from planning.objective import UavTask, objective_from_trajectory
from planning.objective.ledger import (
    LEDGER_CLASSES,
    LEDGER_COLUMNS,
    dr_caps,
    seconds_ledger,
    turn_rate_limits,
)
from planning.objective.team import combine_team
from planning.objective.weights import Weights
from planning.paths.final.kinematics import TurnModel
from planning.world.arrays import ScenarioArrays

CELL = 20.0
ROWS = COLS = 200  # 4000 ft square; the DR: north 1000-2000 ft, east 1000-3000 ft
DT = 0.1
SPEED = 75.0
RATE_MAX = 0.3  # rad/s: turns above 0.15 rad/s count as turns
NEW, REIMAGED, TURN, TRANSIT, OTHER = range(5)


def make_arrays(drs=((50, 100, 50, 150),)) -> ScenarioArrays:
    dr = np.full((ROWS, COLS), -1, dtype=np.int32)
    for k, (r0, r1, c0, c1) in enumerate(drs):
        dr[r0:r1, c0:c1] = k
    return ScenarioArrays.from_grids(heights_ft=np.zeros((ROWS, COLS)), cell_ft=CELL,
                                     dr_labels=dr)


def task(uav="U1", order=(0,), final=(200.0, 200.0, 1000.0), mission=60.0):
    return UavTask(uav, (0.0, 0.0, 1000.0), 0.0, SPEED, final, mission, order)


def traj(t, e, n, alt, heading):
    t = np.asarray(t, dtype=float)
    full = lambda x: np.broadcast_to(np.asarray(x, dtype=float), t.shape).copy()  # noqa: E731
    return {"t_s": t, "east_ft": full(e), "north_ft": full(n), "alt_ft": full(alt),
            "heading_rad": full(heading), "airspeed_fps": full(SPEED)}


def leg(e0, n0, heading, duration, t0=0.0, alt=1000.0):
    """Straight flight at SPEED from ``(e0, n0)``, samples every DT."""
    t = np.arange(0.0, duration + 1e-9, DT)
    return traj(t0 + t, e0 + SPEED * t * math.sin(heading), n0 + SPEED * t * math.cos(heading),
                alt, heading)


def joined(*parts):
    """Legs one after the other (each leg's first sample dropped after the first leg)."""
    keys = parts[0].keys()
    return {k: np.concatenate([parts[0][k], *[p[k][1:] for p in parts[1:]]]) for k in keys}


def circle(ce, cn, radius, duration, t0=0.0):
    """Clockwise circle at SPEED (turn rate SPEED / radius)."""
    t = np.arange(0.0, duration + 1e-9, DT)
    course = (SPEED / radius * t) % (2 * math.pi)
    # clockwise, course = angle + pi/2: position = centre + radius (sin(angle), cos(angle))
    angle = course - math.pi / 2
    return traj(t0 + t, ce + radius * np.sin(angle), cn + radius * np.cos(angle), 1000.0,
                course)


def weights(arrays):
    return Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)


def evaluate(arrays, tk, tr):
    return objective_from_trajectory(arrays, tk, weights(arrays), tr, keep_coverage=True)


def lead(arrays, agl=1000.0):
    """How far ahead the ledger judges a cell: the inner ring's half-side and one cell."""
    return agl * float(arrays.tan_half[0]) + CELL


def secs(ledger, uav=0):
    return dict(zip(LEDGER_CLASSES, ledger.uavs[uav].seconds, strict=True))


def test_one_pass_new_seconds_equal_the_objectives_and_classes_add_up():
    arrays = make_arrays()
    tk, tr = task(mission=60.0), leg(200.0, 1500.0, math.pi / 2, 40.0)  # east, 40 s
    ledger = seconds_ledger(arrays, [tk], [tr], [RATE_MAX])
    ev = evaluate(arrays, tk, tr)
    s = secs(ledger)
    assert s["new_dr"] == ev.over_new_dr_s  # exactly: the same test on the same map
    # 26.7 s in the DR; the last r1 + one cell of it image nothing new on the track
    assert s["new_dr"] == pytest.approx((2000.0 - lead(arrays)) / SPEED, abs=DT + 1e-9)
    assert s["reimaged_dr"] == pytest.approx(lead(arrays) / SPEED, abs=DT + 1e-9)
    assert s["new_dr"] + s["reimaged_dr"] == pytest.approx(ev.over_dr_s, abs=1e-9)
    assert s["turn"] == 0.0
    # 800 ft toward the DR's centre before it: transit; beyond it, flying away: other
    assert s["transit"] == pytest.approx(800.0 / SPEED, abs=DT + 1e-9)
    assert ledger.uavs[0].mission_s == 60.0
    assert sum(s.values()) == pytest.approx(60.0, abs=1e-9)  # 20 s after the end: other
    assert s["other"] == pytest.approx(60.0 - 40.0 + 40.0 - 2800.0 / SPEED, abs=DT + 1e-9)
    assert ledger.uavs[0].row() == dict(zip(LEDGER_COLUMNS, ledger.uavs[0].seconds,
                                            strict=True))
    assert sum(ledger.uavs[0].shares().values()) == pytest.approx(1.0)


def test_the_second_pass_over_the_same_line_is_reimaging():
    arrays = make_arrays()
    there = leg(200.0, 1500.0, math.pi / 2, 50.0)  # east to 3950 ft
    back = leg(float(there["east_ft"][-1]), 1500.0, -math.pi / 2, 50.0, t0=50.0)  # west
    tk, tr = task(mission=100.0), joined(there, back)
    ledger = seconds_ledger(arrays, [tk], [tr], [RATE_MAX])
    ev = evaluate(arrays, tk, tr)
    s = secs(ledger)
    assert s["new_dr"] == ev.over_new_dr_s
    assert s["new_dr"] == pytest.approx((2000.0 - lead(arrays)) / SPEED, abs=DT + 1e-9)
    assert s["reimaged_dr"] == pytest.approx((2000.0 + lead(arrays)) / SPEED, abs=DT + 1e-9)
    assert s["new_dr"] + s["reimaged_dr"] == pytest.approx(ev.over_dr_s, abs=1e-9)
    # the about-turn is one 0.1 s interval at pi / 0.1 s, outside the DR
    assert s["turn"] == pytest.approx(DT)
    classes = ledger.uavs[0].classes
    in_dr = (tr["east_ft"] >= 1000.0) & (tr["east_ft"] < 3000.0)
    first = in_dr & (tr["t_s"] < 50.0)
    assert set(classes[first & (tr["east_ft"] < 3000.0 - lead(arrays))]) == {NEW}
    assert set(classes[in_dr & (tr["t_s"] > 50.0)]) == {REIMAGED}
    assert sum(s.values()) == pytest.approx(100.0, abs=1e-9)


def test_a_teammate_on_the_same_line_two_seconds_behind_reimages():
    arrays = make_arrays()
    tr1 = leg(200.0, 1500.0, math.pi / 2, 40.0)
    # U2 two seconds (150 ft) behind U1: U1's inner ring has imaged the cells ahead of U2
    tr2 = leg(200.0, 1500.0, math.pi / 2, 40.0, t0=2.0)
    tasks = [task("U1", mission=42.0), task("U2", mission=42.0)]
    ledger = seconds_ledger(arrays, tasks, [tr1, tr2], [RATE_MAX, RATE_MAX])
    alone = evaluate(arrays, tasks[0], tr1)
    assert secs(ledger, 0)["new_dr"] == alone.over_new_dr_s
    assert secs(ledger, 1)["new_dr"] == 0.0
    assert secs(ledger, 1)["reimaged_dr"] == pytest.approx(alone.over_dr_s, abs=1e-9)
    team = ledger.team_row()
    assert team["ledger_new_dr_s"] == alone.over_new_dr_s  # each cell counted once
    assert team["ledger_reimaged_dr_s"] == pytest.approx(
        2 * alone.over_dr_s - alone.over_new_dr_s, abs=1e-9)  # U2's pass and U1's last r1
    assert sum(team.values()) == pytest.approx(84.0, abs=1e-9)
    assert ledger.drs.over_s[0] == pytest.approx(2 * alone.over_dr_s, abs=1e-9)
    assert ledger.drs.new_s[0] == alone.over_new_dr_s


def test_a_circle_is_turning_and_a_gentle_curve_is_not():
    arrays = make_arrays()
    tight = circle(2000.0, 3200.0, 300.0, 30.0)  # 0.25 rad/s, north of the DR
    gentle = circle(2000.0, 3200.0, 750.0, 30.0)  # 0.1 rad/s: below half the maximum
    tk = task(mission=30.0)
    s = secs(seconds_ledger(arrays, [tk], [tight], [RATE_MAX]))
    assert s["turn"] == pytest.approx(30.0, abs=1e-9)
    assert sum(s.values()) == pytest.approx(30.0, abs=1e-9)
    g = secs(seconds_ledger(arrays, [tk], [gentle], [RATE_MAX]))
    assert g["turn"] == 0.0
    assert g["transit"] > 0.0 and g["other"] > 0.0  # toward the DR, then away from it
    # a per-sample maximum of 0.6 rad/s: 0.25 rad/s is below its half, not a turn
    per_sample = np.full(len(tight["t_s"]), 0.6)
    assert secs(seconds_ledger(arrays, [tk], [tight], [per_sample]))["turn"] == 0.0


def test_transit_toward_the_next_dr_then_the_final_point():
    arrays = make_arrays()
    final = (1000.0, 2800.0, 1000.0)
    # west of the DR, east toward its centre (2000, 1500): transit for 700 ft
    approach = leg(300.0, 1500.0, math.pi / 2, 700.0 / SPEED)
    inside = leg(1000.0, 1500.0, math.pi / 2, 400.0 / SPEED)  # 5.3 s: a visit (2 s)
    e, n = 1400.0, 1500.0
    # then north-west to the final point, leaving the DR at north 2000 ft
    heading = math.atan2(final[0] - e, final[1] - n)
    dist = math.hypot(final[0] - e, final[1] - n)
    out = leg(e, n, heading, dist / SPEED)
    parts = [approach, inside, out]
    t0 = 0.0
    for p in parts:
        p["t_s"] = p["t_s"] - p["t_s"][0] + t0
        t0 = float(p["t_s"][-1])
    tr = joined(*parts)
    tk = task(order=(0,), final=final, mission=float(tr["t_s"][-1]))
    ledger = seconds_ledger(arrays, [tk], [tr], [RATE_MAX])
    s = secs(ledger)
    classes = ledger.uavs[0].classes
    assert set(classes[tr["east_ft"] < 1000.0 - 1e-6]) == {TRANSIT}
    leave = 500.0 / abs(math.cos(heading))  # to the DR's edge (north 2000 ft) on the last leg
    near = 200.0  # final tolerance: the last 200 ft are other
    want = 700.0 / SPEED + (dist - leave - near) / SPEED
    assert s["transit"] == pytest.approx(want, abs=3 * DT)
    assert s["other"] == pytest.approx(near / SPEED, abs=2 * DT)
    assert s["turn"] <= DT + 1e-9  # the corner toward the final point
    # flying away from the DR is not transit
    away = leg(900.0, 1500.0, -math.pi / 2, 8.0)
    a = secs(seconds_ledger(arrays, [task(mission=8.0)], [away], [RATE_MAX]))
    assert a["transit"] == 0.0 and a["other"] == pytest.approx(8.0, abs=1e-9)


def test_seconds_after_a_crash_are_other_as_the_objective_stops_there():
    arrays = make_arrays()
    tr = leg(200.0, 1500.0, math.pi / 2, 40.0)
    tr["alt_ft"][tr["t_s"] >= 20.0] = -10.0  # into the ground at 20 s, inside the DR
    tk = task(mission=40.0)
    ledger = seconds_ledger(arrays, [tk], [tr], [RATE_MAX])
    ev = evaluate(arrays, tk, tr)
    s = secs(ledger)
    assert s["new_dr"] == ev.over_new_dr_s
    assert s["new_dr"] == pytest.approx(20.0 - 800.0 / SPEED, abs=DT + 1e-9)  # to the crash
    assert s["other"] == pytest.approx(20.0, abs=DT + 1e-9)
    assert set(ledger.uavs[0].classes[tr["t_s"] >= 20.0]) == {OTHER}


def test_per_dr_info_sums_to_the_team_ci_and_stays_under_the_cap():
    arrays = make_arrays(drs=((50, 100, 50, 100), (50, 100, 110, 150)))  # DR1, DR2
    # low passes (200 ft, below min AGL 300: valued at 300 ft) hit the cap on their track
    tr1 = joined(leg(200.0, 1100.0, math.pi / 2, 45.0, alt=200.0),
                 leg(200.0 + 45.0 * SPEED, 1100.0, 0.0, 5.0, t0=45.0, alt=200.0))
    tr2 = leg(3900.0, 1300.0, -math.pi / 2, 45.0, alt=200.0)
    tr3 = leg(200.0, 1900.0, math.pi / 2, 45.0, alt=1500.0)
    tasks = [task("U1", order=(0, 1)), task("U2", order=(1, 0)), task("U3", order=(0,))]
    ledger = seconds_ledger(arrays, tasks, [tr1, tr2, tr3], [RATE_MAX] * 3)
    evals = [evaluate(arrays, t, tr) for t, tr in zip(tasks, [tr1, tr2, tr3], strict=True)]
    team = combine_team(arrays, evals, weights(arrays))
    drs = ledger.drs
    assert drs.dr_ids == ("DR1", "DR2")
    assert drs.info.sum() == pytest.approx(team.info, rel=1e-12)
    np.testing.assert_allclose(drs.info, team.dr_info, rtol=1e-12)
    np.testing.assert_array_equal(ledger.coverage, team.coverage)  # the same team map
    np.testing.assert_allclose(drs.cap, arrays.dr_areas_ft2 * 1.0 / 300.0)
    assert drs.cap.sum() == pytest.approx(arrays.max_info)
    assert (drs.info > 0).all() and (drs.info <= drs.cap).all()
    rows = drs.rows("final")
    assert [r["dr_id"] for r in rows] == ["DR1", "DR2"]
    assert rows[0]["share"] == pytest.approx(drs.info[0] / drs.cap[0])
    assert 0.0 < rows[0]["share"] < 1.0
    team_new = ledger.team_row()["ledger_new_dr_s"]
    assert drs.new_s.sum() == pytest.approx(team_new, abs=1e-9)
    assert team_new <= sum(ev.over_new_dr_s for ev in evals) + 1e-9


def test_turn_rate_limits_interpolate_the_calibrated_model():
    model = TurnModel(np.array([55.0, 75.0, 95.0]), np.ones(3), np.array([0.24, 0.22, 0.19]),
                      np.full(3, 0.5), 1.0, 5.0, 10.0)
    np.testing.assert_allclose(turn_rate_limits(model, [40.0, 65.0, 75.0, 120.0]),
                               [0.24, 0.23, 0.22, 0.19])
    caps = dr_caps(make_arrays())
    assert caps.tolist() == [pytest.approx(50 * 100 * CELL * CELL / 300.0)]


def test_bad_input_is_refused():
    arrays = make_arrays()
    with pytest.raises(ValueError, match="one task"):
        seconds_ledger(arrays, [task()], [], [RATE_MAX])
    with pytest.raises(ValueError, match="no samples"):
        seconds_ledger(arrays, [task()], [leg(0.0, 0.0, 0.0, -1.0)], [RATE_MAX])


def test_the_summary_schema_has_the_ledger_columns():
    from results.schemas import LEDGER_COLUMNS as SCHEMA_COLUMNS
    from results.schemas import table_spec

    assert SCHEMA_COLUMNS == LEDGER_COLUMNS
    assert set(LEDGER_COLUMNS) <= set(table_spec("summary").schema.names)
    assert {"info", "cap", "share", "over_s", "new_s"} <= set(table_spec("dr_ledger").schema.names)
