"""The 6-DOF in wind (SPEC §13): mean wind, the course loop, Dryden gusts, the reference."""

import math

import numpy as np
import pytest

from planning.flight import dryden
from planning.flight import simulator as sim
from planning.flight.autopilot import closed_loop_model
from planning.flight.dynamics import (
    N_HOLD,
    X_PE,
    X_PSI,
    _eom_held,
    _eom_held_wind,
    _step_expansion,
    python_twin,
)
from planning.flight.wind import N_NOISE, W_ON, Wind, _heading_for_course

FT = 0.3048


@pytest.fixture(scope="module")
def model():
    return closed_loop_model("aerosonde")


def fly(model, n, chi, v, h, *, v0=70.0, alt0=2000.0, psi0=0.0, **kw):
    n5 = -(-n // 5)
    return sim.simulate(
        model, east_ft=0.0, north_ft=0.0, alt_ft=alt0, heading_rad=psi0, airspeed_fps=v0,
        heading_cmd_rad=np.broadcast_to(np.asarray(chi, float), (n,)).copy(),
        airspeed_cmd_fps=np.broadcast_to(np.asarray(v, float), (n5,)).copy(),
        alt_cmd_ft=np.broadcast_to(np.asarray(h, float), (n5,)).copy(), **kw)


def test_wind_validates():
    assert Wind().still and not Wind(1.0).still and not Wind(gusts="light").still
    assert Wind(3.0, 4.0).speed_fps == 5.0 and Wind(3.0, 4.0, "moderate").mean() == Wind(3, 4)
    for bad in (dict(east_fps=math.nan), dict(north_fps=math.inf), dict(gusts="severe")):
        with pytest.raises(ValueError, match="wind"):
            Wind(**bad)
    assert Wind().noise(np.random.default_rng(0), 10, 20).shape == (0, N_NOISE)
    assert Wind(gusts="light").noise(np.random.default_rng(0), 10, 20).shape == (201, N_NOISE)


def test_still_air_is_the_flight_without_wind(model):
    """Wind() (and a zero wind written out) flies every operation of the flight without it."""
    chi, v, a = sim.manoeuvre_commands(120, seed=4)
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=float(chi[0]),
              airspeed_fps=float(v[0]), heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a)
    base = sim.simulate(model, **kw)
    for w in (Wind(), Wind(0.0, -0.0, "none")):
        np.testing.assert_array_equal(sim.simulate(model, **kw, wind=w).data, base.data)
    np.testing.assert_array_equal(base["air_course_rad"], base["heading_rad"])
    assert not base["wind_east_fps"].any() and not base["wind_north_fps"].any()
    # and the wind-aware derivative is the still-air one, bit for bit
    rng = np.random.default_rng(1)
    x = sim.initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=1500.0, heading_rad=0.7,
                          airspeed_fps=80.0)
    x[3:12] += rng.normal(0.0, 0.05, 9)
    hold = np.empty(N_HOLD)
    python_twin(_step_expansion)(x, model.p, hold)
    d = np.array([0.6, -0.05, 0.02, 0.01])
    a_, b_, fm = np.empty(12), np.empty(12), np.empty(6)
    assert python_twin(_eom_held)(x, d, model.p, hold, fm, a_) == python_twin(_eom_held_wind)(
        x, d, model.p, hold, Wind().state(), fm, b_)
    np.testing.assert_array_equal(a_, b_)


def test_heading_for_course_is_the_wind_triangle():
    crab = python_twin(_heading_for_course)
    assert crab(1.234, 20.0, Wind().state()) == 1.234  # exactly the course in still air
    w = Wind(east_fps=20.0).state()  # air moving toward the east
    va = 70.0 * FT
    assert crab(0.0, va, w) == pytest.approx(-math.asin(20.0 / 70.0))  # north: nose west
    assert crab(math.pi / 2, va, w) == pytest.approx(math.pi / 2)  # tail wind: no crab
    assert crab(0.0, 10.0 * FT, w) == pytest.approx(-math.pi / 2)  # too slow: into the wind


def test_constant_wind_moves_an_uncommanded_glide_by_wind_times_t(model):
    """The body moves with the air mass: same air-relative start, displaced by w t (< 1 ft)."""
    from benchmarks.wind import glide_drift

    out = glide_drift(model, Wind(east_fps=20.0, north_fps=-8.0))
    assert out["max_error_ft"] < 1.0
    assert out["max_error_ft"] < 0.01  # measured 2e-4 ft: the integration error of the wind
    assert out["max_down_error_ft"] < 0.01
    assert out["moved_ft"] == pytest.approx(60.0 * math.hypot(20.0, 8.0), abs=0.01)
    assert out["sink_ft"] > 100.0  # it really glides (the windmilling propeller drags)


def test_course_loop_makes_good_the_course_in_a_cross_wind(model):
    w = Wind(east_fps=20.0, north_fps=5.0)
    for chi in (0.0, 1.0, 2.5):
        tr = fly(model, 90, chi, 70.0, 2000.0, psi0=chi, wind=w)
        still = fly(model, 90, chi, 70.0, 2000.0, psi0=chi)
        assert not tr.diverged
        late = slice(len(tr) // 2, None)
        course = np.unwrap(tr["heading_rad"][late])
        # the course is held as in still air (where course = yaw + the trimmed sideslip)
        assert np.max(np.abs(course - np.unwrap(still["heading_rad"][late]))) < math.radians(0.3)
        w_perp = -w.north_fps * math.sin(chi) + w.east_fps * math.cos(chi)
        crab = math.asin(w_perp / 70.0)
        yaw = np.unwrap(tr["yaw_rad"][late])
        assert np.median(yaw) == pytest.approx(chi - crab + 2 * math.pi * round(
            (np.median(yaw) - chi + crab) / (2 * math.pi)), abs=math.radians(0.3))
        along = w.north_fps * math.cos(chi) + w.east_fps * math.sin(chi)
        gs = along + math.sqrt(70.0**2 - w_perp**2)
        assert np.median(tr["ground_speed_fps"][late]) == pytest.approx(gs, abs=0.2)
        assert np.median(tr["airspeed_fps"][late]) == pytest.approx(70.0, abs=0.05)
        np.testing.assert_allclose(tr["wind_east_fps"], 20.0)
        np.testing.assert_allclose(tr["wind_north_fps"], 5.0)
        # the air course is the yaw plus the sideslip
        np.testing.assert_allclose(np.unwrap(tr["air_course_rad"][late]),
                                   yaw + tr["beta_rad"][late], atol=math.radians(0.2))


def test_gusts_need_noise_and_are_reproducible(model):
    w = Wind(10.0, 0.0, "moderate")
    with pytest.raises(ValueError, match="gust_noise"):
        fly(model, 20, 0.0, 70.0, 2000.0, wind=w)
    with pytest.raises(ValueError, match=r"gust_noise: need \(401, 5\)"):
        fly(model, 20, 0.0, 70.0, 2000.0, wind=w, gust_noise=np.zeros((10, 5)))
    noise = w.noise(np.random.default_rng(3), 20, 20)
    a = fly(model, 20, 0.0, 70.0, 2000.0, wind=w, gust_noise=noise)
    b = fly(model, 20, 0.0, 70.0, 2000.0, wind=w, gust_noise=noise.copy())
    c = fly(model, 20, 0.0, 70.0, 2000.0, wind=w,
            gust_noise=w.noise(np.random.default_rng(4), 20, 20))
    np.testing.assert_array_equal(a.data, b.data)
    assert np.abs(a["east_ft"] - c["east_ft"]).max() > 0.1
    assert np.std(a["wind_east_fps"]) > 0.5 and np.std(a["airspeed_fps"]) > 0.1
    # zero noise from the stationary start: a gust-free flight in the mean wind
    z = fly(model, 20, 0.0, 70.0, 2000.0, wind=w, gust_noise=np.zeros_like(noise))
    m = fly(model, 20, 0.0, 70.0, 2000.0, wind=w.mean())
    np.testing.assert_allclose(z.data, m.data, rtol=0, atol=1e-9)


def test_kernel_and_python_twin_agree_in_gusts(model):
    w = Wind(12.0, -6.0, "light")
    chi = np.array([0.3, 0.8, 0.8])
    v = np.array([27.0])
    h = np.array([620.0])
    sps = sim.DEFAULT_STEPS_PER_SECOND
    x0 = sim.initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.3,
                           airspeed_fps=80.0, wind=w)
    noise = w.noise(np.random.default_rng(8), 3, sps)
    heights = np.full((4, 4), 300.0)
    heights.setflags(write=False)
    n = 3 * sps + 1
    out_nb, out_py = np.zeros((n, sim.N_COL)), np.zeros((n, sim.N_COL))
    args = (model.p, model.ap, model.schedule_flat, w.state(), noise, heights, 500.0, sps, 1,
            2)
    assert sim._run_wind(x0, chi, v, h, *args, out_nb) == (n, 0)
    assert python_twin(sim._run_wind)(x0, chi, v, h, *args, out_py) == (n, 0)
    np.testing.assert_allclose(out_nb, out_py, rtol=1e-11, atol=1e-11)


@pytest.mark.slow
def test_fixed_step_within_1ft_of_tight_solve_ivp_in_wind_and_gusts_over_600s(model):
    """SPEC §4 in wind: the kernel vs solve_ivp (DOP853, rtol 1e-9), same wind and noise."""
    chi, v, a = sim.manoeuvre_commands(600, seed=3, airspeed_fps=(55.0, 100.0))
    w = Wind(18.0, -9.0, "moderate")
    noise = w.noise(np.random.default_rng(11), 600, sim.DEFAULT_STEPS_PER_SECOND)
    terrain = type("T", (), {"heights_ft": np.linspace(0, 900, 400).reshape(20, 20),
                             "cell_ft": 1000.0})()
    kw = dict(east_ft=1000.0, north_ft=1000.0, alt_ft=2000.0, heading_rad=float(chi[0]),
              airspeed_fps=float(v[0]), heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a,
              wind=w, gust_noise=noise, terrain=terrain)
    ref = sim.simulate_reference(model, **kw, sample_dt_s=1.0, rtol=1e-9, python=False)
    mine = sim.simulate(model, **kw, sample_dt_s=1.0)
    assert len(ref) == len(mine) == 601 and not mine.diverged
    err = np.sqrt(sum((mine[c] - ref[c]) ** 2 for c in ("east_ft", "north_ft", "alt_ft")))
    assert err.max() < 1.0
    # the gusts really act
    assert np.std(mine["wind_east_fps"]) > 1.0 and np.ptp(mine["airspeed_fps"]) > 20


def test_python_reference_equals_compiled_reference_in_gusts(model):
    w = Wind(15.0, 0.0, "light")
    chi = np.r_[np.full(5, 0.5), np.full(5, -0.3)]
    noise = w.noise(np.random.default_rng(2), 10, sim.DEFAULT_STEPS_PER_SECOND)
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0, airspeed_fps=80.0,
              heading_cmd_rad=chi, airspeed_cmd_fps=np.array([80.0, 90.0]),
              alt_cmd_ft=np.array([2000.0, 2100.0]), rtol=1e-9, wind=w, gust_noise=noise)
    a = sim.simulate_reference(model, **kw, python=True)
    b = sim.simulate_reference(model, **kw, python=False)
    np.testing.assert_allclose(a.data, b.data, rtol=1e-8, atol=1e-6)
    mine = sim.simulate(model, **{k: v for k, v in kw.items() if k != "rtol"}, sample_dt_s=1.0)
    err = np.hypot(mine["east_ft"] - a["east_ft"], mine["north_ft"] - a["north_ft"])
    assert err.max() < 0.05


def test_route_follower_flies_in_wind(model):
    from planning.flight.guidance import Route, fly_route

    route = Route(np.array([[0.0, 0.0], [0.0, 6000.0], [4000.0, 6000.0]]), 75.0, 2000.0, np.nan)
    heights = np.zeros((50, 50))
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0, airspeed_fps=75.0,
              duration_s=200, heights_ft=heights, cell_ft=200.0, loiter_radius_ft=600.0)
    still = fly_route(model, route, **kw)
    windy = fly_route(model, route, **kw, wind=Wind(east_fps=-20.0, north_fps=10.0))
    assert still.arrived and windy.arrived
    # on the first leg the track stays on the line (east = 0) despite the cross wind
    tr = windy.trajectory
    first = (tr["north_ft"] > 1000.0) & (tr["north_ft"] < 5000.0)
    assert np.abs(tr["east_ft"][first]).max() < 60.0
    # the same commands replayed by the simulator give the same flight
    again = sim.simulate(model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0,
                         airspeed_fps=75.0, heading_cmd_rad=windy.heading_cmd_rad,
                         airspeed_cmd_fps=windy.airspeed_cmd_fps, alt_cmd_ft=windy.alt_cmd_ft,
                         wind=Wind(east_fps=-20.0, north_fps=10.0))
    np.testing.assert_array_equal(again.data, tr.data)


# --------------------------------------------------------------------------- Dryden


def test_turbulence_parameters_follow_mil_f_8785c():
    low = dryden.turbulence_parameters(1000.0, "light")
    # at 1000 ft the low-altitude model has L = 1000 ft on every axis, sigma = 0.1 W20
    w20 = 15.0 * 1852.0 / 3600.0 / FT
    for ax in "uvw":
        assert low[f"L_{ax}_ft"] == pytest.approx(1000.0)
        assert low[f"sigma_{ax}_fps"] == pytest.approx(0.1 * w20)
    p = dryden.turbulence_parameters(200.0, "moderate")
    d = 0.177 + 0.000823 * 200.0
    assert p["L_w_ft"] == 200.0 and p["L_u_ft"] == pytest.approx(200.0 / d**1.2)
    assert p["sigma_w_fps"] == pytest.approx(0.1 * 2 * w20)
    assert p["sigma_u_fps"] == pytest.approx(p["sigma_w_fps"] / d**0.4)
    high = dryden.turbulence_parameters(3750.0, "light")
    assert high["L_u_ft"] == high["L_w_ft"] == 1750.0 and high["sigma_v_fps"] == 7.4
    assert dryden.turbulence_parameters(3750.0, "moderate")["sigma_w_fps"] == 10.6
    mid = dryden.turbulence_parameters(1500.0, "light")
    hi2000 = dryden.turbulence_parameters(2000.0, "light")
    assert mid["L_w_ft"] == pytest.approx(0.5 * (1000.0 + 1750.0))
    assert mid["sigma_u_fps"] == pytest.approx(0.5 * (low["sigma_u_fps"] + hi2000["sigma_u_fps"]))
    assert dryden.turbulence_parameters(0.0, "light")["L_w_ft"] == 10.0  # held at 10 ft


@pytest.mark.parametrize(("agl", "gusts"), [(300.0, "light"), (2500.0, "moderate")])
def test_dryden_series_has_the_model_variance_and_psd(agl, gusts):
    """Sample variance and PSD of the exact discretisation against the model (loose bounds)."""
    from scipy.signal import welch

    dt, v = 0.05, 70.0
    g = dryden.dryden_series(2**19, airspeed_fps=v, agl_ft=agl, gusts=gusts, dt_s=dt,
                             rng=np.random.default_rng(5))
    p = dryden.turbulence_parameters(agl, gusts)
    for i, ax in enumerate("uvw"):
        assert np.std(g[:, i]) == pytest.approx(p[f"sigma_{ax}_fps"], rel=0.1)
    f, pxx = welch(g.T, fs=1.0 / dt, nperseg=4096)
    omega = 2 * np.pi * f
    model_psd = dryden.dryden_psd(omega, v, agl, gusts)
    for i, ax in enumerate("uvw"):
        corner = v / p[f"L_{ax}_ft"]
        band = (omega >= corner) & (omega <= 10 * corner)
        ratio = pxx[i, band] / (2 * np.pi) / model_psd[i, band]
        assert np.abs(np.mean(ratio) - 1.0) < 0.1, ax
        assert np.abs(ratio - 1.0).max() < 0.35, ax


def test_dryden_first_order_step_is_exact():
    """The longitudinal filter's lag-one correlation is exp(-V dt / L) at any step."""
    for dt in (0.05, 0.5):
        g = dryden.dryden_series(200_000, airspeed_fps=80.0, agl_ft=3000.0, gusts="light",
                                 dt_s=dt, rng=np.random.default_rng(1))
        r = np.corrcoef(g[:-1, 0], g[1:, 0])[0, 1]
        assert r == pytest.approx(math.exp(-80.0 * dt / 1750.0), abs=0.01)


def test_wind_flag_marks_any_wind():
    assert Wind().state()[W_ON] == 0.0
    assert Wind(0.0, 1e-9).state()[W_ON] == 1.0 and Wind(gusts="light").state()[W_ON] == 1.0


def test_start_in_wind_heads_into_it(model):
    x = sim.initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0,
                          airspeed_fps=70.0, wind=Wind(east_fps=20.0))
    assert x[X_PSI] == pytest.approx(-math.asin(20.0 / 70.0))
    s = sim.initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0,
                          airspeed_fps=70.0)
    np.testing.assert_allclose(x[12:], s[12:], atol=1e-9)  # bumpless through the air
    assert x[X_PE] == s[X_PE] == 0.0
