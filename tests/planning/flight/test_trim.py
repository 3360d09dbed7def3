import math

import numpy as np
import pytest

from planning.flight import dynamics as dyn
from planning.flight.autopilot import closed_loop_model
from planning.flight.simulator import initial_state
from planning.flight.trim import trim_level

FT = 0.3048


@pytest.fixture(scope="module")
def model():
    return closed_loop_model("aerosonde")


def test_envelope_matches_the_published_numbers(model):
    lo, hi = model.envelope_fps
    # Aerosonde: level trim from about 52 ft/s (elevator limit) to about 105 ft/s (throttle 1)
    assert 50.0 < lo < 54.0
    assert 103.0 < hi < 109.0
    lo_tp = trim_level(model.params, model.envelope_mps[0])
    hi_tp = trim_level(model.params, model.envelope_mps[1])
    assert lo_tp.delta[1] == pytest.approx(-model.params.elevator_max, abs=1e-3)
    assert hi_tp.delta[0] == pytest.approx(1.0, abs=1e-3)


def test_no_trim_outside_the_envelope(model):
    lo, hi = model.envelope_mps
    assert not trim_level(model.params, lo - 0.3).feasible
    assert not trim_level(model.params, hi + 0.3).feasible


def test_trim_residuals_zero_and_level_at_every_grid_point(model):
    p = model.p
    for row in model.schedule:
        va = row[0]
        tp = trim_level(model.params, va)
        assert tp.feasible and tp.residual < 1e-9
        f = dyn.derivatives(tp.x, tp.delta, p)
        # steady: all accelerations and angular rates of change vanish
        np.testing.assert_allclose(f[3:], 0.0, atol=1e-9)
        # level: no vertical speed; straight: no turn; wings level
        assert abs(f[2]) < 1e-9 and tp.x[6] == 0.0
        assert np.all(tp.x[9:12] == 0.0)
        assert dyn.air_data(tp.x)[0] == pytest.approx(va, rel=1e-12)
        # inputs inside their limits
        assert 0.0 <= tp.delta[0] <= 1.0
        assert np.all(np.abs(tp.delta[1:]) <= model.params.elevator_max + 1e-12)
        # the tabulated trim is this trim
        np.testing.assert_allclose(row[6:10], tp.delta, atol=1e-7)


def test_mid_envelope_trim_values(model):
    tp = trim_level(model.params, 25.0)
    # Beard & McLain's Aerosonde at 25 m/s: alpha ~ 2.9 deg, elevator ~ -7 deg
    assert math.degrees(tp.alpha) == pytest.approx(2.85, abs=0.1)
    assert math.degrees(tp.delta[1]) == pytest.approx(-7.1, abs=0.2)


@pytest.mark.parametrize("alt_ft", [0.0, 2000.0, 6000.0])
def test_initial_state_is_trimmed_at_its_own_altitude(model, alt_ft):
    x = initial_state(model, east_ft=100.0, north_ft=-50.0, alt_ft=alt_ft, heading_rad=1.0,
                      airspeed_fps=80.0)
    assert x[0] == pytest.approx(-50 * FT) and x[1] == pytest.approx(100 * FT)
    assert -x[2] == pytest.approx(alt_ft * FT)
    assert x[8] == 1.0
    assert dyn.air_data(x)[0] == pytest.approx(80 * FT, rel=1e-12)
    # the state is the exact level trim at this altitude (ISA density there)
    tp = trim_level(model.params, 80 * FT, alt_ft * FT)
    assert tp.feasible
    np.testing.assert_allclose(x[3:8], tp.x[3:8], atol=1e-8)
    np.testing.assert_allclose(x[9:12], 0.0, atol=0.0)
    f = dyn.derivatives(np.r_[x[:8], 0.0, x[9:12]], tp.delta, model.p)
    np.testing.assert_allclose(f[3:], 0.0, atol=1e-8)
    assert abs(f[2]) < 1e-8
    # bumpless start: the autopilot's first output is that trim (exact for the longitudinal
    # pair through its two integrators, least squares for the single lateral integrator)
    from planning.flight.autopilot import _control_call

    d = np.empty(4)
    z = np.empty(3)
    _control_call(x, 1.0, model.p, model.ap, model.schedule_flat, d, z)
    np.testing.assert_allclose(d[:2], tp.delta[:2], atol=1e-9)
    np.testing.assert_allclose(d[2:], tp.delta[2:], atol=2e-3)
    np.testing.assert_allclose(z, 0.0, atol=1e-9)
