"""Waypoints from a flown path: tolerance both ways, FR cells and the ROI kept out."""

import itertools

import numpy as np
import pytest

from planning.paths.simplify import Keepout, segment_distances, simplify


def _polyline_distance(points, poly):
    """Distance of each point to the polyline ``poly`` (exact, segment by segment)."""
    return np.min([segment_distances(points, poly[k], poly[k + 1])
                   for k in range(len(poly) - 1)], axis=0)


def _dense(poly, step=2.0):
    """Points every ``step`` ft along a polyline."""
    out = [poly[0]]
    for a, b in itertools.pairwise(poly):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.extend(a + (b - a) * s for s in np.linspace(0, 1, k + 1)[1:])
    return np.array(out)


def _flown(seed=4, n=3000):
    """A smooth wandering 3-D path sampled every 7 ft or so (a 0.1 s path)."""
    rng = np.random.default_rng(seed)
    turn = np.cumsum(rng.normal(0, 0.02, n))
    heading = 0.6 + np.convolve(turn, np.ones(50) / 50, mode="same")
    step = 7.0
    e = 500 + np.cumsum(step * np.sin(heading))
    nn = 500 + np.cumsum(step * np.cos(heading))
    alt = 1200 + 150 * np.sin(np.arange(n) / 300)
    return np.column_stack([e, nn, alt])


@pytest.mark.parametrize("tol", [5.0, 30.0, 100.0])
def test_tolerance_holds_both_ways(tol):
    p = _flown()
    keep = simplify(p, tol)
    assert keep[0] == 0 and keep[-1] == len(p) - 1 and np.all(np.diff(keep) > 0)
    poly = p[keep]
    assert _polyline_distance(p, poly).max() <= tol + 1e-9
    # and every point of the polyline is near the flown path (densely sampled)
    assert _polyline_distance(_dense(poly), p).max() <= tol + 1e-6
    assert len(keep) < len(p) / 10


def test_fewer_waypoints_for_a_looser_tolerance_and_a_line_is_two():
    p = _flown()
    assert len(simplify(p, 100.0)) < len(simplify(p, 30.0)) < len(simplify(p, 5.0))
    line = np.column_stack([np.linspace(0, 1000, 501), np.linspace(0, 2000, 501),
                            np.full(501, 800.0)])
    assert simplify(line, 1.0).tolist() == [0, 500]


def test_segments_never_cut_into_a_forbidden_cell_or_leave_the_roi():
    cell = 20.0
    labels = np.full((100, 100), -1, dtype=np.int32)
    labels[40:60, 40:60] = 0  # an FR from 800 to 1200 ft both ways
    keepout = Keepout(labels, cell)
    # three quarters of a circle round the FR (its corners are 283 ft from its centre)
    theta = np.linspace(-np.pi / 2, np.pi, 2000)
    e = 1000 + 300 * np.cos(theta)
    n = 1000 + 300 * np.sin(theta)
    p = np.column_stack([e, n, np.full_like(e, 1000.0)])
    assert not keepout.blocked(p[:, 0], p[:, 1]).any()
    loose = simplify(p, 400.0)  # without the keepout, chords would cut the FR's corner
    assert any(keepout.crosses(p[a], p[b]) for a, b in itertools.pairwise(loose))
    keep = simplify(p, 400.0, keepout)
    for a, b in itertools.pairwise(keep):
        assert not keepout.crosses(p[a], p[b])
    assert keepout.blocked([-1.0, 2001.0, 900.0, 500.0], [500.0, 500.0, 900.0, 500.0]).tolist() == \
        [True, True, True, False]


def test_bad_input():
    with pytest.raises(ValueError, match="points must be"):
        simplify(np.zeros((1, 3)), 10.0)
    with pytest.raises(ValueError, match="tolerance_ft"):
        simplify(np.zeros((5, 3)), 0.0)
