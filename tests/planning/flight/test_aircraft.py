import json
import math

import numpy as np
import pytest
import yaml

from planning.flight import aircraft as ac
from planning.flight.aircraft import AircraftParams, load_aircraft
from planning.flight.atmosphere import density, density_ratio


@pytest.fixture(scope="module")
def aero():
    return load_aircraft("aerosonde")


def test_aerosonde_values_from_the_table(aero):
    assert aero.mass == 11.0
    assert (aero.Jx, aero.Jy, aero.Jz, aero.Jxz) == (0.8244, 1.135, 1.759, 0.1204)
    assert (aero.S_wing, aero.b, aero.c) == (0.55, 2.8956, 0.18994)
    assert aero.C_L_alpha == 5.61 and aero.C_m_q == -38.21 and aero.C_m_alpha == -2.74
    assert aero.M == 50.0 and aero.alpha0 == 0.47
    assert aero.C_n_delta_r == -0.069 and aero.C_ell_p == -0.51
    assert aero.KV == pytest.approx(60 / (2 * math.pi * 145), rel=1e-6)
    assert aero.V_max == 44.4 and aero.C_T0 == 0.09357
    assert "Beard" in aero.citation and "McLain" in aero.citation
    assert math.isclose(aero.elevator_max, math.radians(30))


def test_flat_vector_layout(aero):
    p = aero.to_array()
    assert p.shape == (ac.N_PARAMS,) and p.dtype == np.float64
    assert p[ac.P_MASS] == 11.0 and p[ac.P_CMQ] == -38.21 and p[ac.P_G] == 9.80665
    gam = aero.Jx * aero.Jz - aero.Jxz**2
    assert p[ac.P_GAM3] == pytest.approx(aero.Jz / gam)
    assert p[ac.P_GAM8] == pytest.approx(aero.Jx / gam)
    assert p[ac.P_AR] == pytest.approx(aero.b**2 / aero.S_wing)
    assert p[ac.P_KSTALL] == pytest.approx(math.exp(50 * 0.47))


def _raw():
    return yaml.safe_load((ac.AIRCRAFT_DIR / "aerosonde.yaml").read_text())


def test_load_from_a_file_needs_no_code(tmp_path):
    d = _raw()
    d["name"] = "heavy-sonde"
    d["mass"]["m"] = 13.0
    path = tmp_path / "heavy.json"
    path.write_text(json.dumps(d))
    heavy = load_aircraft(str(path))
    assert heavy.name == "heavy-sonde" and heavy.mass == 13.0
    assert heavy.digest() != load_aircraft("aerosonde").digest()


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d["mass"].pop("Jxz"), r"mass\.Jxz: missing"),
        (lambda d: d.pop("lateral"), "lateral: missing section"),
        (lambda d: d["mass"].__setitem__("m", -1.0), "mass: must be > 0"),
        (lambda d: d["longitudinal"].__setitem__("C_m_alpha", 0.5), "statically stable"),
        (lambda d: d["limits"].__setitem__("throttle", [0.5, 0.2]), "throttle"),
        (lambda d: d["autopilot"].__setitem__("bogus", 1), "unknown keys"),
        (lambda d: d["mass"].__setitem__("Jxz", 2.0), "positive definite"),
    ],
)
def test_invalid_sets_are_rejected(tmp_path, mutate, match):
    d = _raw()
    mutate(d)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=match):
        load_aircraft(path)


def test_unknown_name():
    with pytest.raises(ValueError, match="unknown aircraft"):
        load_aircraft("no-such-plane")


def test_params_are_frozen_and_picklable(aero):
    import pickle

    with pytest.raises(AttributeError):
        aero.mass = 3.0  # type: ignore[misc]
    assert pickle.loads(pickle.dumps(aero)) == aero
    assert isinstance(AircraftParams.from_dict(_raw()), AircraftParams)


def test_isa_density():
    assert density_ratio(0.0) == 1.0
    assert density(0.0) == pytest.approx(1.225)
    # ISA tables: 1000 m -> 1.1117 kg/m^3, 5000 m -> 0.7361, 11000 m -> 0.3639
    assert density(1000.0) == pytest.approx(1.1117, rel=2e-4)
    assert density(5000.0) == pytest.approx(0.7361, rel=2e-4)
    assert density(11000.0) == pytest.approx(0.3639, rel=5e-4)
    h = np.linspace(0, 10000, 11)
    assert np.all(np.diff(density_ratio(h)) < 0)
