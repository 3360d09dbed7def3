"""Objective weights (§3, SPEC §5): resolution of "auto" and the pure adaptation rules."""

import math
import pickle

import numpy as np
import pytest

from planning.objective import Components, Evaluation, Tolerances, UavTask
from planning.objective.weights import WEIGHT_NAMES, Weights, adapt_weights, adaptation_due
from planning.world.arrays import ScenarioArrays
from planning.world.scenario import WeightSettings


@pytest.fixture(scope="module")
def arrays():
    labels = np.full((50, 50), -1, dtype=np.int32)
    labels[0:10, 0:10] = 0  # 100 cells
    labels[20:40, 20:30] = 1  # 200 cells
    return ScenarioArrays.from_grids(heights_ft=np.zeros((50, 50)), cell_ft=20.0, dr_labels=labels)


def task(order=(0, 1), budget=1e5):
    return UavTask("U", (0, 0, 1000), 0.0, 70.0, (0, 0, 1000), 600.0, order,
                   tolerances=Tolerances(200.0, 100.0), energy_budget_ft_lbf=budget)


def evaluation(*, forbidden_s=0.0, outside_s=0.0, horizontal=10.0, alt=5.0, energy=10.0,
               visited=(True, True)):
    comps = Components(info=100.0, forces=1.0, forbidden=5.0 * forbidden_s,
                       final_dist_ft=math.hypot(horizontal, alt), energy_ft_lbf=energy,
                       clearance=0.0)
    return Evaluation(fitness=0.0, components=comps, forbidden_s=forbidden_s,
                      outside_roi_s=outside_s, final_horizontal_ft=horizontal,
                      final_alt_error_ft=alt, dr_collected_ft2=np.zeros(2), dr_info=np.zeros(2),
                      dr_visited=np.array(visited), dr_inside_s=np.zeros(2), crashed=False,
                      crash_t_s=math.nan, min_agl_ft=500.0, n_footprints=1, path_length_ft=1.0)


def test_auto_final_point_weight_is_mean_dr_area(arrays):
    w = Weights.from_settings(WeightSettings(), arrays)
    assert w.final_point == pytest.approx(150 * 400.0)  # mean of 100 and 200 cells of 400 ft2
    assert w.final_unit == arrays.final_unit
    assert w.final_per_ft == pytest.approx(10 * arrays.ci_per_ft)
    assert (w.info, w.force, w.forbidden, w.energy) == (1.0, 0.1, 1.0, 0.01)
    from planning.objective import default_weights

    assert default_weights(arrays) == w
    explicit = Weights.from_settings(WeightSettings(final_point=7.0, energy=0.5), arrays)
    assert explicit.final_point == 7.0 and explicit.energy == 0.5


def test_no_rule_fires_for_a_good_path(arrays):
    w = Weights.from_settings(WeightSettings(), arrays)
    assert adapt_weights(w, evaluation(), WeightSettings(), task()) is w


@pytest.mark.parametrize(
    ("kwargs", "grown"),
    [
        ({"forbidden_s": 0.5}, "forbidden"),
        ({"outside_s": 0.1}, "forbidden"),
        ({"horizontal": 201.0}, "final_point"),
        ({"alt": 101.0}, "final_point"),
        ({"energy": 2e5}, "energy"),
        ({"visited": (True, False)}, "info"),
    ],
)
def test_each_rule_grows_its_weight_only(arrays, kwargs, grown):
    settings = WeightSettings(adapt_factor=1.5)
    w = Weights.from_settings(settings, arrays)
    before = w.as_dict()
    new = adapt_weights(w, evaluation(**kwargs), settings, task())
    assert w.as_dict() == before  # pure: the input is untouched
    for name in WEIGHT_NAMES:
        factor = 1.5 if name == grown else 1.0
        assert getattr(new, name) == pytest.approx(getattr(w, name) * factor)
    assert new.final_unit == w.final_unit


def test_all_rules_together_and_unassigned_drs_do_not_count(arrays):
    settings = WeightSettings(adapt_factor=2.0)
    w = Weights.from_settings(settings, arrays)
    bad = evaluation(forbidden_s=3.0, horizontal=1e4, energy=1e9, visited=(False, False))
    new = adapt_weights(w, bad, settings, task())
    assert all(getattr(new, n) == pytest.approx(2 * getattr(w, n)) for n in
               ("info", "forbidden", "final_point", "energy"))
    assert new.force == w.force
    # Missing a DR that is not assigned to this UAV does not raise w_info.
    only_first = adapt_weights(w, evaluation(visited=(True, False)), settings, task(order=(0,)))
    assert only_first.info == w.info


def test_within_tolerance_does_not_grow_the_final_weight(arrays):
    w = Weights.from_settings(WeightSettings(), arrays)
    edge = evaluation(horizontal=200.0, alt=100.0)  # SPEC §7: <= 200 ft and <= 100 ft
    assert adapt_weights(w, edge, WeightSettings(), task()) is w


def test_adaptation_schedule():
    s = WeightSettings(adapt_every=10)
    assert [g for g in range(0, 35) if adaptation_due(g, s)] == [10, 20, 30]


def test_weights_validate_and_pickle():
    with pytest.raises(ValueError):
        Weights(info=-1.0)
    with pytest.raises(ValueError):
        Weights(final_unit=0.0)
    with pytest.raises(ValueError):
        Weights(energy=math.nan)
    w = Weights(info=2.0, final_point=3.0, final_unit=0.5)
    assert pickle.loads(pickle.dumps(w)) == w
    assert w.as_dict()["final_unit"] == 0.5
