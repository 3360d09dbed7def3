import dataclasses
import math

import numpy as np
import pytest

from planning.flight import simulator as sim
from planning.flight.autopilot import S_KLAT, S_KLON, closed_loop_model
from planning.flight.dynamics import python_twin

G_LBF = 11.0 * 9.80665 / 4.4482216152605  # Aerosonde weight in lbf
CONTRACT_COLUMNS = (
    "t_s", "east_ft", "north_ft", "alt_ft", "airspeed_fps", "heading_rad", "roll_rad",
    "pitch_rad", "yaw_rad", "u_fps", "v_fps", "w_fps", "p_rad_s", "q_rad_s", "r_rad_s",
    "alpha_rad", "beta_rad", "throttle", "elevator", "aileron", "rudder", "heading_cmd_rad",
    "airspeed_cmd_fps", "alt_cmd_ft", "energy_ft_lbf",
)


@pytest.fixture(scope="module")
def model():
    return closed_loop_model("aerosonde")


def fly(model, n, chi, v, h, *, v0=80.0, alt0=2000.0, psi0=0.0, **kw):
    n5 = -(-n // 5)
    chi = np.broadcast_to(np.asarray(chi, float), (n,)).copy()
    v = np.broadcast_to(np.asarray(v, float), (n5,)).copy()
    h = np.broadcast_to(np.asarray(h, float), (n5,)).copy()
    return sim.simulate(model, east_ft=0.0, north_ft=0.0, alt_ft=alt0, heading_rad=psi0,
                        airspeed_fps=v0, heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=h,
                        **kw)


def settle_time(t, y, target, tol):
    bad = np.flatnonzero(np.abs(y - target) > tol)
    return 0.0 if bad.size == 0 else float(t[bad[-1]])


def assert_within_limits(model, tr):
    p = model.params
    eps = 1e-12
    thr = tr["throttle"]
    assert np.all((thr >= p.throttle_min - eps) & (thr <= p.throttle_max + eps))
    assert np.all(np.abs(tr["elevator"]) <= p.elevator_max + eps)
    assert np.all(np.abs(tr["aileron"]) <= p.aileron_max + eps)
    assert np.all(np.abs(tr["rudder"]) <= p.rudder_max + eps)
    assert not tr.diverged and np.all(np.isfinite(tr.data))


def test_trajectory_layout(model):
    tr = fly(model, 12, 0.3, 80.0, 2000.0, psi0=0.3)
    assert set(CONTRACT_COLUMNS) <= set(tr.columns)
    assert tr.data.shape == (121, len(tr.columns)) and tr.data.dtype == np.float64
    assert tr["t_s"][0] == 0.0 and tr["t_s"][-1] == pytest.approx(12.0)
    np.testing.assert_allclose(np.diff(tr["t_s"]), 0.1, atol=1e-12)
    assert tr.status == sim.STATUS_OK and not tr.diverged
    assert tr["east_ft"][0] == 0.0 and tr["alt_ft"][0] == pytest.approx(2000.0)
    assert tr["airspeed_cmd_fps"][0] == pytest.approx(80.0, rel=1e-14)
    assert tr["alt_cmd_ft"][0] == pytest.approx(2000.0, rel=1e-14)
    # heading 0.3 rad from North: mostly north, some east
    assert tr["north_ft"][-1] == pytest.approx(12 * 80 * math.cos(0.3), rel=2e-3)
    assert tr["east_ft"][-1] == pytest.approx(12 * 80 * math.sin(0.3), rel=2e-3)
    assert tr["yaw_rad"][5] == pytest.approx(0.3, abs=1e-4)
    # course over ground = yaw plus the small trimmed sideslip (propeller-torque balance)
    assert tr["heading_rad"][5] == pytest.approx(0.3 + tr["beta_rad"][5], abs=1e-4)
    coarse = fly(model, 12, 0.3, 80.0, 2000.0, psi0=0.3, sample_dt_s=1.0)
    np.testing.assert_allclose(coarse.data, tr.data[::10], rtol=0, atol=1e-9)


def test_steady_level_flight_stays_trimmed(model):
    for v0, alt in ((55.0, 500.0), (80.0, 2000.0), (104.0, 6000.0)):
        tr = fly(model, 120, 1.0, v0, alt, v0=v0, alt0=alt, psi0=1.0)
        assert np.ptp(tr["alt_ft"]) < 0.05
        assert np.ptp(tr["airspeed_fps"]) < 0.05
        assert np.max(np.abs(tr["heading_rad"] - 1.0)) < 1e-3
        assert np.max(np.abs(tr["roll_rad"])) < 1e-3


# Stated bounds of the step responses (from trimmed level flight, 2000 ft):
#  heading +90 deg: within 2 deg after 15 s, overshoot <= 4 deg, |roll| <= 40 deg,
#                   |sideslip| <= 6 deg, altitude within 10 ft, airspeed within 3 ft/s
#  climb +200 ft:   within 5 ft after 45 s, overshoot <= 12 ft, alpha <= 12 deg,
#                   airspeed within 3 ft/s
#  airspeed +-20 ft/s: within 1 ft/s after 20 s, overshoot <= 1 ft/s, altitude within 3 ft
# and in every case no input beyond its saturation limit and no divergence.
@pytest.mark.parametrize("v0", [60.0, 80.0, 100.0])
def test_heading_step_response(model, v0):
    tr = fly(model, 60, math.pi / 2, v0, 2000.0, v0=v0)
    hd = np.unwrap(tr["heading_rad"])
    assert settle_time(tr["t_s"], hd, math.pi / 2, math.radians(2)) <= 15.0
    assert hd.max() - math.pi / 2 <= math.radians(4)
    assert np.max(np.abs(tr["roll_rad"])) <= math.radians(40)
    assert np.max(np.abs(tr["beta_rad"])) <= math.radians(6)
    assert np.max(np.abs(tr["alt_ft"] - 2000)) <= 10
    assert np.max(np.abs(tr["airspeed_fps"] - v0)) <= 3
    assert abs(hd[-1] - math.pi / 2) < math.radians(0.5)
    assert_within_limits(model, tr)


@pytest.mark.parametrize("v0", [60.0, 80.0, 100.0])
def test_climb_step_response(model, v0):
    tr = fly(model, 90, 0.0, v0, 2200.0, v0=v0)
    assert settle_time(tr["t_s"], tr["alt_ft"], 2200.0, 5.0) <= 45.0
    assert tr["alt_ft"].max() - 2200.0 <= 12.0
    assert np.max(tr["alpha_rad"]) <= math.radians(12)
    assert np.max(np.abs(tr["airspeed_fps"] - v0)) <= 3
    assert abs(tr["alt_ft"][-1] - 2200.0) < 1.0
    assert_within_limits(model, tr)


@pytest.mark.parametrize(("v0", "v1"), [(60.0, 80.0), (80.0, 100.0), (100.0, 80.0)])
def test_airspeed_step_response(model, v0, v1):
    tr = fly(model, 60, 0.0, v1, 2000.0, v0=v0)
    va = tr["airspeed_fps"]
    assert settle_time(tr["t_s"], va, v1, 1.0) <= 20.0
    assert (va.max() - v1 if v1 > v0 else v1 - va.min()) <= 1.0
    assert np.max(np.abs(tr["alt_ft"] - 2000)) <= 3
    assert_within_limits(model, tr)


def test_full_circle_returns_near_its_start(model):
    rate = math.radians(10.0)
    chi = np.r_[rate * np.arange(1, 37), np.zeros(40)] % (2 * math.pi)
    tr = fly(model, chi.size, chi, 80.0, 2000.0)
    hd = np.unwrap(tr["heading_rad"])
    assert hd.max() == pytest.approx(2 * math.pi, abs=math.radians(3))  # one full turn
    diameter = np.ptp(tr["east_ft"])
    assert 500 < diameter < 1500
    back = tr.data[len(tr) // 3:]
    dist = np.hypot(back[:, tr.columns.index("east_ft")], back[:, tr.columns.index("north_ft")])
    assert dist.min() < 0.1 * diameter  # passes close by its start point
    assert abs(hd[-1] - 2 * math.pi) < math.radians(1)  # and leaves on the initial course
    assert np.max(np.abs(tr["alt_ft"] - 2000)) < 5
    assert_within_limits(model, tr)


def test_numba_and_python_kernels_agree(model):
    chi = np.array([0.4, 0.9])
    v = np.array([27.0])
    h = np.array([640.0])
    x0 = sim.initial_state(model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0,
                           airspeed_fps=80.0)
    sps = sim.DEFAULT_STEPS_PER_SECOND
    n = 2 * sps + 1
    out_nb = np.zeros((n, sim.N_COL))
    out_py = np.zeros((n, sim.N_COL))
    still = sim.flight_wind(None, None, None, 2, sps)  # the arguments (and types) of a run
    args = (model.p, model.ap, model.schedule_flat, *still, sps, 1)
    for method in range(len(sim.METHODS)):
        r_nb = sim._run(x0, chi, v, h, *args, method, out_nb)
        r_py = python_twin(sim._run)(x0, chi, v, h, *args, method, out_py)  # plain Python
        assert r_nb == r_py == (n, 0)
        np.testing.assert_allclose(out_nb, out_py, rtol=1e-12, atol=1e-12)
        # one step alone, to machine precision
        np.testing.assert_allclose(out_nb[1], out_py[1], rtol=1e-14, atol=1e-14)


def test_python_reference_equals_compiled_reference(model):
    chi = np.r_[np.full(10, 0.5), np.full(10, -0.3)]
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0, airspeed_fps=80.0,
              heading_cmd_rad=chi, airspeed_cmd_fps=np.array([80.0, 90.0, 90.0, 70.0]),
              alt_cmd_ft=np.array([2000.0, 2100.0, 2100.0, 2000.0]), rtol=1e-9)
    a = sim.simulate_reference(model, **kw, python=True)
    b = sim.simulate_reference(model, **kw, python=False)
    np.testing.assert_allclose(a.data, b.data, rtol=1e-8, atol=1e-6)


def test_fixed_step_within_1ft_of_tight_solve_ivp_over_600s(model):
    """SPEC §4: the kernel at its default step vs solve_ivp (DOP853, rtol 1e-9)."""
    chi, v, a = sim.manoeuvre_commands(600, seed=3, airspeed_fps=(52.0, 106.0))
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=float(chi[0]),
              airspeed_fps=float(v[0]), heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a)
    ref = sim.simulate_reference(model, **kw, sample_dt_s=1.0, rtol=1e-9, python=False)
    mine = sim.simulate(model, **kw, sample_dt_s=1.0)
    assert len(ref) == len(mine) == 601 and not mine.diverged
    # the flight really manoeuvres
    assert np.ptp(mine["alt_ft"]) > 300 and np.ptp(mine["airspeed_fps"]) > 20
    assert np.max(np.abs(mine["roll_rad"])) > math.radians(20)
    err = np.sqrt(sum((mine[c] - ref[c]) ** 2 for c in ("east_ft", "north_ft", "alt_ft")))
    assert err.max() < 1.0
    assert err.max() < 0.2  # measured 0.011 ft (rk3, dt = 0.05 s)


def manoeuvre_kw(duration_s):
    chi, v, a = sim.manoeuvre_commands(duration_s)
    return dict(east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=float(chi[0]),
                airspeed_fps=float(v[0]), heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a)


def test_continuous_reference_python_equals_compiled_and_samples_on_time(model):
    kw = manoeuvre_kw(30)
    a = sim.simulate_reference_continuous(model, **kw, sample_dt_s=0.5, python=True)
    b = sim.simulate_reference_continuous(model, **kw, sample_dt_s=0.5, python=False)
    assert a.status == b.status == sim.STATUS_OK and len(a) == len(b) == 61
    np.testing.assert_allclose(a.data, b.data, rtol=1e-9, atol=1e-6)
    np.testing.assert_array_equal(a["t_s"], np.arange(61) * 0.5)
    k = np.minimum(np.floor(a["t_s"]).astype(int), 29)  # commands held by floor(t)
    np.testing.assert_array_equal(a["heading_cmd_rad"], kw["heading_cmd_rad"][k])
    assert a["alt_ft"][0] == pytest.approx(2000.0) and a.energy_ft_lbf > 0.0
    with pytest.raises(ValueError, match="must divide 1 s"):
        sim.simulate_reference_continuous(model, **kw, sample_dt_s=0.3)


def test_continuous_reference_stays_near_the_sampled_data_kernel(model):
    """Continuous loop vs the 20 Hz sampled-data kernel: the sampled-data effect only."""
    kw = manoeuvre_kw(120)
    cont = sim.simulate_reference_continuous(model, **kw, rtol=1e-9, python=False)
    mine = sim.simulate(model, **kw, sample_dt_s=1.0)
    assert len(cont) == len(mine) == 121 and not cont.diverged
    np.testing.assert_array_equal(cont["t_s"], mine["t_s"])
    err = np.sqrt(sum((mine[c] - cont[c]) ** 2 for c in ("east_ft", "north_ft", "alt_ft")))
    assert err.max() < 20.0  # measured 3.85 ft (seed 0; 4.0 ft seed 1, 5.2 ft over 1800 s)


def test_energy_of_a_pure_climb(model):
    # 1000 ft climb at constant airspeed, commanded as a 40 ft per 5 s staircase
    n5 = 55
    h = 2000.0 + np.minimum(np.arange(1, n5 + 1) * 40.0, 1000.0)
    tr = fly(model, 5 * n5, 0.0, 80.0, h)
    dh = tr["alt_ft"][-1] - 2000.0
    assert dh == pytest.approx(1000.0, abs=0.5)
    expected = G_LBF * dh / model.params.propulsive_efficiency
    assert tr.energy_ft_lbf == pytest.approx(expected, rel=0.01)
    assert np.all(np.diff(tr["energy_ft_lbf"]) >= 0)


def test_level_flight_dissipates_no_energy(model):
    tr = fly(model, 60, 0.0, 80.0, 2000.0)
    assert tr.energy_ft_lbf < 1.0


def test_divergence_is_flagged_not_raised(model):
    bad_sched = model.schedule.copy()
    bad_sched[:, S_KLON:S_KLON + 14] *= -3.0
    bad_sched[:, S_KLAT:S_KLAT + 12] *= -3.0
    bad = dataclasses.replace(model, schedule=bad_sched)
    tr = fly(bad, 120, 1.0, 80.0, 2200.0)
    assert tr.diverged and tr.status == sim.STATUS_DIVERGED
    assert 1 < len(tr) < 1201 and np.all(np.isfinite(tr.data))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(v=[80.0, 80.0, 120.0, 80.0]), r"airspeed_cmd_fps\[2\] = 120 ft/s is outside"),
        (dict(v=[80.0, 30.0, 80.0, 80.0]), r"airspeed_cmd_fps\[1\] = 30 ft/s is outside"),
        (dict(v0=40.0), r"airspeed_fps = 40.0 ft/s \(initial\) is outside"),
        (dict(v=[80.0, 80.0, 80.0]), r"airspeed_cmd_fps: need one value per 5 s, i\.e\. 4"),
        (dict(h=[2000.0, np.nan, 2000.0, 2000.0]), r"alt_cmd_ft\[1\] = nan is not finite"),
        (dict(h=[2000.0, 2000.0, 2000.0, 1e6]), r"alt_cmd_ft\[3\]"),
        (dict(chi=[0.0] * 16 + [np.inf] + [0.0] * 3), r"heading_cmd_rad\[16\]"),
    ],
)
def test_commands_outside_the_envelope_are_rejected(model, kw, match):
    chi = np.asarray(kw.get("chi", np.zeros(20)), float)
    v = np.asarray(kw.get("v", [80.0] * 4), float)
    h = np.asarray(kw.get("h", [2000.0] * 4), float)
    with pytest.raises(ValueError, match=match):
        sim.simulate(model, east_ft=0.0, north_ft=0.0, alt_ft=2000.0, heading_rad=0.0,
                     airspeed_fps=kw.get("v0", 80.0), heading_cmd_rad=chi,
                     airspeed_cmd_fps=v, alt_cmd_ft=h)


def test_simulate_into_matches_simulate(model):
    chi, v, a = sim.manoeuvre_commands(120, seed=5)
    tr = sim.simulate(model, east_ft=10.0, north_ft=20.0, alt_ft=1500.0, heading_rad=chi[0],
                      airspeed_fps=v[0], heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a)
    x0 = sim.initial_state(model, east_ft=10.0, north_ft=20.0, alt_ft=1500.0,
                           heading_rad=chi[0], airspeed_fps=v[0])
    out = np.full((2000, sim.N_COL), np.nan)
    every = round(0.1 * sim.DEFAULT_STEPS_PER_SECOND)
    rows, status = sim.simulate_into(model, x0, chi, v * 0.3048, a * 0.3048, out,
                                     sample_every=every)
    assert (rows, status) == (1201, 0)
    np.testing.assert_array_equal(out[:rows], tr.data)


def test_simulate_reuses_a_preallocated_buffer(model):
    chi, v, a = sim.manoeuvre_commands(60, seed=2)
    kw = dict(east_ft=0.0, north_ft=0.0, alt_ft=1500.0, heading_rad=chi[0], airspeed_fps=v[0],
              heading_cmd_rad=chi, airspeed_cmd_fps=v, alt_cmd_ft=a)
    fresh = sim.simulate(model, **kw)
    buf = np.full((1000, sim.N_COL), np.nan)
    tr = sim.simulate(model, **kw, out=buf)
    assert np.shares_memory(tr.data, buf) and len(tr) == 601
    np.testing.assert_array_equal(tr.data, fresh.data)
    small = np.empty((10, sim.N_COL))
    tr2 = sim.simulate(model, **kw, out=small)  # too small: a fresh array
    assert not np.shares_memory(tr2.data, small)
    np.testing.assert_array_equal(tr2.data, fresh.data)


def test_rk4_option_and_bad_steps(model):
    a = fly(model, 20, 0.5, 80.0, 2000.0, method="rk4", steps_per_second=20)
    b = fly(model, 20, 0.5, 80.0, 2000.0)
    c = fly(model, 20, 0.5, 80.0, 2000.0, method="lsrk45", steps_per_second=20)
    assert len(a) == len(b) == len(c) == 201
    assert np.max(np.abs(a["east_ft"] - b["east_ft"])) < 0.05
    assert np.max(np.abs(c["east_ft"] - b["east_ft"])) < 0.05
    with pytest.raises(ValueError, match="multiple of the step"):
        fly(model, 20, 0.5, 80.0, 2000.0, sample_dt_s=0.025)
    with pytest.raises(ValueError, match="method"):
        fly(model, 20, 0.5, 80.0, 2000.0, method="euler")
