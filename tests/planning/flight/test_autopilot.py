import dataclasses
import pickle
import time

import numpy as np
import pytest

from planning.flight import autopilot as ap
from planning.flight.aircraft import load_aircraft
from planning.flight.simulator import (
    _LSRK_A,
    _LSRK_B,
    DEFAULT_METHOD,
    DEFAULT_STEPS_PER_SECOND,
    METHODS,
    _rhs_nb,
    _step_nb,
    initial_state,
)
from planning.flight.wind import Wind


@pytest.fixture(scope="module")
def model():
    return ap.closed_loop_model("aerosonde")


def test_every_scheduled_design_is_stable(model):
    eigs = model.closed_loop_eigenvalues()
    assert len(eigs) == model.schedule.shape[0] >= 10
    for lon, lat in eigs:
        assert lon.size == 7 and lat.size == 6
        assert np.max(lon.real) < -0.05
        assert np.max(lat.real) < -0.05


def _closed_loop_jacobian(model, va):
    x0 = initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=0.0, heading_rad=0.0,
                       airspeed_fps=va / 0.3048)
    args = (0.0, va, 0.0, model.p, model.ap, model.schedule_flat)
    return x0, ap.central_jacobian(lambda x: _rhs_nb(x, *args), x0)


def _lsrk_amplification(z):
    y, dy = 1.0 + 0j, 0j
    for a, b in zip(_LSRK_A, _LSRK_B, strict=True):
        dy = a * dy + z * y
        y = y + b * dy
    return y


def test_full_coupled_closed_loop_is_stable_and_integrable(model):
    """Linearize the complete 17-state closed loop (aircraft + autopilot) at each grid trim."""
    dt = 1.0 / DEFAULT_STEPS_PER_SECOND
    for va in model.grid_mps:
        _x0, jac = _closed_loop_jacobian(model, va)
        lam = np.linalg.eigvals(jac)
        # north/east do not feed back: two zero eigenvalues; the rest must be stable
        lam = lam[np.argsort(np.abs(lam))][2:]
        assert np.max(lam.real) < -0.02, va
        # and the low-storage scheme is stable on every continuous mode at the default step
        assert np.max(np.abs([_lsrk_amplification(z * dt) for z in lam])) < 1.0


def _step_jacobian(model, va, sps, method):
    x0 = initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=0.0, heading_rad=0.0,
                       airspeed_fps=va / 0.3048)
    args = (0.0, va, 0.0, model.p, model.ap, model.schedule_flat, Wind().state(), 1.0 / sps,
            method)
    return ap.central_jacobian(lambda x: _step_nb(x, *args), x0)


def test_sampled_data_closed_loop_is_stable_at_the_default_rate(model):
    """The digital autopilot (outputs held per step) with the integrator: one-step map."""
    method = METHODS.index(DEFAULT_METHOD)
    for va in model.grid_mps:
        mu = np.linalg.eigvals(_step_jacobian(model, va, DEFAULT_STEPS_PER_SECOND, method))
        # north/east: two eigenvalues 1; every other mode decays (|mu| < 1), as fast as in
        # continuous time (slowest ~ -0.06 1/s)
        mu = mu[np.argsort(np.abs(mu - 1.0))][2:]
        assert np.max(np.abs(mu)) < 1.0 - 0.02 / DEFAULT_STEPS_PER_SECOND, va


def test_ten_hertz_autopilot_is_unstable_at_the_top_of_the_envelope(model):
    """Why the autopilot runs at 20 Hz: held for 0.1 s, the roll loop goes unstable."""
    mu = np.linalg.eigvals(_step_jacobian(model, model.grid_mps[-1], 10, 0))
    assert np.max(np.abs(mu)) > 1.1


def test_control_law_reproduces_trim_at_grid_points(model):
    for i in range(0, model.schedule.shape[0], 3):
        row = model.schedule[i]
        x = np.zeros(ap.N_CL)
        x[3], x[4], x[5], x[7] = row[ap.S_U], row[ap.S_V], row[ap.S_W], row[ap.S_THETA]
        x[ap.R_V] = row[ap.S_VA]
        d = np.empty(4)
        z = np.empty(3)
        ap._control_call(x, 0.0, model.p, model.ap, model.schedule_flat, d, z)
        np.testing.assert_allclose(d, row[ap.S_DT:ap.S_DR + 1], atol=1e-12)
        np.testing.assert_allclose(z, 0.0, atol=1e-12)


def test_gains_interpolate_linearly_between_grid_points(model):
    i = 4
    va = 0.5 * (model.grid_mps[i] + model.grid_mps[i + 1])
    x = np.zeros(ap.N_CL)
    mid = 0.5 * (model.schedule[i] + model.schedule[i + 1])
    x[3], x[4], x[5], x[7] = mid[ap.S_U], mid[ap.S_V], mid[ap.S_W], mid[ap.S_THETA]
    x[ap.R_V] = va
    x[ap.Z_H] = 1.0  # probe the altitude-integral gains
    d = np.empty(4)
    z = np.empty(3)
    ap._control_call(x, 0.0, model.p, model.ap, model.schedule_flat, d, z)
    x[ap.Z_H] = 0.0
    d0 = np.empty(4)
    ap._control_call(x, 0.0, model.p, model.ap, model.schedule_flat, d0, z)
    k_mid = 0.5 * (model.k_lon[i] + model.k_lon[i + 1])
    assert d[1] - d0[1] == pytest.approx(-k_mid[0, 5], rel=1e-9)  # elevator
    assert d[0] - d0[0] == pytest.approx(-k_mid[1, 5], rel=1e-9)  # throttle coupling


def test_altitude_hold_uses_elevator_and_throttle(model):
    k = model.k_lon
    # altitude error drives the elevator and, coupled, the throttle; airspeed drives throttle
    assert np.all(np.abs(k[:, 0, 4]) > 1e-3) and np.all(np.abs(k[:, 1, 4]) > 1e-3)
    assert np.all(k[:, 1, 6] > 0)


def test_anti_windup_gates():
    from planning.flight.dynamics import python_twin

    push, fade, soft, wrap = (python_twin(f) for f in (ap._push_gate, ap._fade, ap._soft_clip,
                                                        ap._wrap_pi))
    assert push(0.5, 0.0, 1.0, 1.0) == 1.0
    assert push(1.2, 0.0, 1.0, 1.0) == 0.0  # saturated high, pushing further
    assert push(1.2, 0.0, 1.0, -1.0) == 1.0  # saturated high, unwinding
    assert push(1.025, 0.0, 1.0, 1.0) == pytest.approx(0.5)
    assert fade(0.0, 1.0) == 1.0 and fade(1.0, 1.0) == 0.0
    assert soft(1e6, 2.0) == pytest.approx(2.0)
    for a in np.linspace(-10, 10, 41):
        w = wrap(a)
        assert -np.pi < w <= np.pi and np.isclose(np.cos(w), np.cos(a))
    assert wrap(np.pi) == pytest.approx(np.pi)
    assert wrap(-np.pi) == pytest.approx(np.pi)


def test_cached_model_loads_fast(model):
    ap._MEMO.clear()
    t0 = time.perf_counter()
    m2 = ap.closed_loop_model("aerosonde")
    assert time.perf_counter() - t0 < 0.5
    np.testing.assert_array_equal(m2.schedule, model.schedule)
    assert m2.envelope_fps == model.envelope_fps
    assert ap.closed_loop_model("aerosonde") is m2  # memo


def test_package_table_ships(model):
    name = ap._file_name(model.params, model.digest)
    assert (ap._PACKAGE_DIR / name).is_file(), "run planning.flight.autopilot.write_package_table()"


def test_other_aircraft_designed_once_into_user_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("UAVPLAN_CACHE", str(tmp_path))
    base = load_aircraft("aerosonde")
    heavy = dataclasses.replace(base, name="heavy", mass=12.0)
    m = ap.closed_loop_model(heavy)
    files = list(tmp_path.glob("autopilot-heavy-*.json"))
    assert len(files) == 1
    assert m.envelope_fps[0] > ap.closed_loop_model(base).envelope_fps[0]  # heavier: faster
    ap._MEMO.clear()
    t0 = time.perf_counter()
    m2 = ap.closed_loop_model(heavy)
    assert time.perf_counter() - t0 < 0.5
    np.testing.assert_array_equal(m2.schedule, m.schedule)


def test_model_pickles(model):
    m2 = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(m2.schedule_flat, model.schedule_flat)
    np.testing.assert_array_equal(m2.p, model.p)
    assert m2.envelope_fps == model.envelope_fps and m2.digest == model.digest
