"""The reference rule (SPEC §5): feasible first, then fitness under the base weights."""

import dataclasses

import numpy as np
import pytest

from planning.objective import (
    ROW,
    ROW_COLUMNS,
    ObjectiveFitness,
    Tolerances,
    UavTask,
    Weights,
    feasible_rows,
    reference_best,
    reference_order,
    reference_scores,
    score_rows,
)
from planning.world.scenario import WeightSettings

BASE = Weights(final_point=1000.0, final_unit=0.01)  # 10 fitness units per ft of final error


def row(info=1000.0, forbidden=0.0, final=50.0, fr_s=0.0, roi_s=0.0, crashed=False,
        horizontal=None, alt=0.0, visited=(1.0,)):
    r = np.zeros(len(ROW_COLUMNS) + len(visited))
    r[ROW["info"]] = info
    r[ROW["forbidden"]] = forbidden
    r[ROW["final_dist_ft"]] = final
    r[ROW["forbidden_s"]] = fr_s
    r[ROW["outside_roi_s"]] = roi_s
    r[ROW["crashed"]] = float(crashed)
    r[ROW["final_horizontal_ft"]] = final if horizontal is None else horizontal
    r[ROW["final_alt_error_ft"]] = alt
    r[ROW["min_agl_ft"]] = 500.0
    r[len(ROW_COLUMNS):] = visited
    return r


def test_feasible_means_no_crash_no_fr_no_roi_exit_and_end_within_tolerance():
    rows = np.stack([
        row(),  # feasible
        row(fr_s=0.1),
        row(roi_s=0.1),
        row(crashed=True),
        row(horizontal=201.0),
        row(alt=101.0),
        row(horizontal=200.0, alt=100.0),  # on the tolerance: feasible
    ])
    assert feasible_rows(rows, Tolerances()).tolist() == [True, False, False, False, False,
                                                          False, True]
    missed = row(visited=(1.0, 0.0))  # an assigned DR missed (SPEC §7)
    assert not feasible_rows(missed, Tolerances())[0]
    assert feasible_rows(row(visited=()), Tolerances())[0]  # no DR assigned
    low = row()
    low[ROW["min_agl_ft"]] = 299.0  # a clearance violation under a 300 ft floor
    assert feasible_rows(low, Tolerances(), 250.0)[0]
    assert not feasible_rows(low, Tolerances(), 300.0)[0]


def test_a_higher_raw_fitness_under_weaker_adapted_weights_loses_to_the_feasible_path():
    # Island A adapted nothing; island B's weights grew w_info 8x, so its path that crosses an
    # FR and ends 600 ft off scores higher there than island A's feasible path does on A.
    feasible = row(info=1000.0, final=80.0)
    cheat = row(info=1500.0, forbidden=300.0, fr_s=12.0, final=600.0)
    weaker = dataclasses.replace(BASE, info=8.0)
    raw_a = score_rows(feasible[None], BASE)[0]
    raw_b = score_rows(cheat[None], weaker)[0]
    assert raw_b > raw_a  # picking by raw fitness would take the infeasible path
    ok, ref = reference_scores(np.stack([cheat, feasible]), BASE, Tolerances())
    assert ok.tolist() == [False, True]
    assert reference_best(ok, ref) == 1
    # under the base weights the cheat is also worse, but feasibility alone decides:
    better_cheat = row(info=5000.0, fr_s=1.0, final=50.0)
    ok, ref = reference_scores(np.stack([better_cheat, feasible]), BASE, Tolerances())
    assert ref[0] > ref[1] and reference_best(ok, ref) == 1


def test_order_ties_keep_the_lower_index_and_nan_ranks_last():
    ok = np.array([False, True, True, True, False])
    ref = np.array([9.0, 1.0, 3.0, 3.0, np.nan])
    assert reference_order(ok, ref).tolist() == [2, 3, 1, 0, 4]


def test_objective_fitness_reference_uses_the_base_weights_not_the_islands():
    task = UavTask("U", (0, 0, 1000), 0.0, 70.0, (0, 0, 1000), 600.0, (0,))
    model = ObjectiveFitness(task, WeightSettings(), 1, BASE)
    rows = np.stack([row(info=100.0), row(info=200.0)])
    grown = dataclasses.replace(BASE, info=10.0)
    ok, ref = model.reference(rows)
    assert ok.all() and ref.tolist() == pytest.approx(score_rows(rows, BASE).tolist())
    assert model.score(rows, grown).tolist() != ref.tolist()
