import dataclasses

import numpy as np
import pytest

from planning.world.terrain import Terrain, diamond_square, make_terrain
from scenarios import load_scenario, shipped


@pytest.fixture(scope="module")
def tiny():
    return load_scenario(shipped("tiny"))


def _with_terrain(scenario, **changes):
    return dataclasses.replace(scenario, terrain=dataclasses.replace(scenario.terrain, **changes))


def test_deterministic_per_seed(tiny):
    a, b = make_terrain(tiny), make_terrain(tiny)
    np.testing.assert_array_equal(a.heights_ft, b.heights_ft)


def test_differs_between_seeds(tiny):
    a = make_terrain(tiny).heights_ft
    b = make_terrain(_with_terrain(tiny, seed=tiny.terrain.seed + 1)).heights_ft
    assert np.abs(a - b).mean() > 10.0


def test_within_bounds_and_spans_them(tiny):
    t = make_terrain(tiny)
    assert t.heights_ft.shape == tiny.roi.shape == (300, 300)
    assert t.min_ft == pytest.approx(tiny.terrain.min_ft)
    assert t.max_ft == pytest.approx(tiny.terrain.max_ft)


def test_paper_grid_is_cropped_from_1025():
    s = load_scenario(shipped("paper-s1"))
    t = make_terrain(s)
    assert t.heights_ft.shape == (1000, 1000)
    assert 0.0 <= t.min_ft and t.max_ft <= 1200.0


def test_diamond_square_keeps_corner_seeds_and_is_smooth():
    rng = np.random.default_rng(3)
    g = diamond_square(6, 0.5, rng)
    assert g.shape == (65, 65)
    corners = np.random.default_rng(3).uniform(-1, 1, (2, 2))
    np.testing.assert_array_equal(g[::64, ::64], corners)
    # Rougher terrain has larger neighbour differences.
    smooth = np.abs(np.diff(diamond_square(6, 0.3, np.random.default_rng(1)), axis=0)).mean()
    rough = np.abs(np.diff(diamond_square(6, 0.9, np.random.default_rng(1)), axis=0)).mean()
    assert rough > 2 * smooth


def test_bilinear_exact_at_centres_and_between():
    h = np.array([[0.0, 10.0], [20.0, 30.0]])
    t = Terrain(h, 20.0)
    assert t.height_at(10.0, 10.0) == 0.0  # centre of cell (0, 0)
    assert t.height_at(30.0, 10.0) == 10.0  # centre of cell (0, 1)
    assert t.height_at(20.0, 20.0) == pytest.approx(15.0)  # middle of the four
    assert t.height_at(25.0, 10.0) == pytest.approx(7.5)
    assert t.height_at(-100.0, -100.0) == 0.0  # held beyond the outer centres
    np.testing.assert_allclose(
        t.height_at(np.array([10.0, 30.0]), np.array([30.0, 30.0])), [20.0, 30.0]
    )


def test_terrain_file(tmp_path, tiny):
    heights = np.linspace(0, 500, 300 * 300).reshape(300, 300)
    np.save(tmp_path / "t.npy", heights)
    s = dataclasses.replace(
        _with_terrain(tiny, method="file", file="t.npy"), source_path=tmp_path / "s.yaml"
    )
    np.testing.assert_array_equal(make_terrain(s).heights_ft, heights)


def test_terrain_rejects_non_finite():
    with pytest.raises(ValueError, match="finite"):
        Terrain(np.array([[0.0, np.nan], [0.0, 0.0]]), 20.0)
