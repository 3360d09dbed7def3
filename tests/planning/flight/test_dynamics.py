import math

import numpy as np
import pytest

from planning.flight import dynamics as dyn
from planning.flight.aircraft import P_RHO, load_aircraft
from planning.flight.atmosphere import density_ratio
from planning.flight.linearize import _eom_nb


@pytest.fixture(scope="module")
def p():
    return load_aircraft("aerosonde").to_array()


def _state(rng):
    x = np.zeros(12)
    x[0:3] = rng.uniform(-500, 500, 3)
    x[2] = -600.0
    x[3:6] = [24.0, rng.uniform(-1, 1), rng.uniform(-1, 2)]
    x[6:9] = rng.uniform(-0.5, 0.5, 3)
    x[9:12] = rng.uniform(-0.3, 0.3, 3)
    return x


def test_numba_and_python_twins_agree(p):
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = _state(rng)
        d = np.array([rng.uniform(0, 1), *rng.uniform(-0.4, 0.4, 3)])
        py = dyn.derivatives(x, d, p, saturate=False)  # plain Python (register_jitable)
        nb = _eom_nb(x, d, p)
        np.testing.assert_allclose(nb, py, rtol=1e-13, atol=1e-13)


def test_python_path_really_is_python(p):
    # the twin is a plain function whose callees are plain functions too
    import types

    twin = dyn.python_twin(dyn._eom)
    assert isinstance(twin, types.FunctionType)
    # follow the actual call chain _eom -> _eom_rho -> _eom_trig -> _fm_core_rho -> _fm_air
    # -> _propeller
    f = twin
    for name in ("_eom_rho", "_eom_trig", "_fm_core_rho", "_fm_air", "_propeller"):
        f = f.__globals__[name]
        assert isinstance(f, types.FunctionType), name
    # and the held-input variant the simulator's stages use
    held = dyn.python_twin(dyn._eom_held)
    for name in ("_density_at", "_eom_rho"):
        assert isinstance(held.__globals__[name], types.FunctionType), name
    out = [0.0] * 12
    twin(list(_state(np.random.default_rng(0))), [0.5, 0, 0, 0], list(p), [0.0] * 6, out)
    assert all(isinstance(v, float) for v in out)


def test_step_expansion_is_exact_over_a_step(p):
    """The density series about the step-start altitude is the exact density."""
    rng = np.random.default_rng(5)
    fm = np.empty(6)
    for _ in range(20):
        x = _state(rng)
        hold = np.empty(dyn.N_HOLD)
        dyn.python_twin(dyn._step_expansion)(x, p, hold)
        y = x.copy()
        y[2] += rng.uniform(-2.0, 2.0)  # a step climbs or sinks less than 2 m
        y[3:12] = _state(rng)[3:12]
        d = np.array([rng.uniform(0, 1), *rng.uniform(-0.4, 0.4, 3)])
        exact = dyn.derivatives(y, d, p, saturate=False)
        out = np.empty(12)
        dyn.python_twin(dyn._eom_held)(y, d, p, hold, fm, out)
        np.testing.assert_allclose(out, exact, rtol=1e-13, atol=1e-13)
    rho = dyn.python_twin(dyn._density_at)
    for h0 in (-300.0, 0.0, 600.0, 5000.0):
        hold = np.empty(dyn.N_HOLD)
        dyn.python_twin(dyn._step_expansion)(np.r_[0.0, 0.0, -h0, np.zeros(14)], p, hold)
        for dh in (-3.0, -0.4, 0.0, 0.7, 3.0):
            assert rho(h0 + dh, hold) == pytest.approx(
                p[P_RHO] * density_ratio(h0 + dh), rel=2e-15)


def test_kinematics_and_gravity(p):
    # Straight along the body x axis, heading east, level: position rate is (0, Va, 0).
    x = np.zeros(12)
    x[2] = -100.0
    x[3] = 20.0
    x[8] = math.pi / 2
    f = dyn.derivatives(x, np.array([0.0, 0.0, 0.0, 0.0]), p)
    np.testing.assert_allclose(f[0:3], [0.0, 20.0, 0.0], atol=1e-12)
    # No lift at alpha = -C_L0/C_La... gravity acts along body z when level.
    assert f[5] > 0  # w-dot: lift at alpha = 0 is C_L0 > 0 but too small at 20 m/s -> sinks


def test_symmetric_state_has_only_propeller_roll_moment(p):
    x = np.zeros(12)
    x[2] = -100.0
    x[3] = 25.0
    fm0 = dyn.forces_moments(x, np.array([0.0, -0.1, 0, 0]), p)
    assert abs(fm0[1]) < 1e-12 and abs(fm0[5]) < 1e-12
    t, q, om = dyn.propeller(25.0, 0.8, p, altitude_m=100.0)
    assert t > 0 and q > 0 and om > 0
    fm = dyn.forces_moments(x, np.array([0.8, -0.1, 0, 0]), p)
    q0 = dyn.propeller(25.0, 0.0, p, altitude_m=100.0)[1]
    assert fm[3] == pytest.approx(fm0[3] - q + q0, rel=1e-9)


def test_propeller_monotone_in_throttle(p):
    thrusts = [dyn.propeller(25.0, d, p)[0] for d in np.linspace(0.2, 1.0, 9)]
    assert np.all(np.diff(thrusts) > 0)


def test_saturation(p):
    s = dyn.saturate_inputs(np.array([1.5, -1.0, 0.9, -0.1]), p)
    np.testing.assert_allclose(s, [1.0, -math.radians(30), math.radians(30), -0.1])
