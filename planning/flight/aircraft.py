"""Aircraft parameter sets as data.

An aircraft is a YAML or JSON file (see ``planning/flight/data/aircraft/aerosonde.yaml``) with the
mass properties, geometry, stability and control derivatives, stall blending, propeller/motor
fit, actuator limits and autopilot settings, all in SI units (angles in the file are radians
unless the key ends in ``_deg``). :func:`load_aircraft` reads such a file into a validated,
frozen :class:`AircraftParams`; :meth:`AircraftParams.to_array` packs the physical parameters
into the flat float64 vector the numba kernels index with the ``P_*`` constants below.

Adding an aircraft needs no code: drop ``<name>.yaml`` into ``planning/flight/data/aircraft/``
(it then travels with the package, to every node of a cluster) or name a parameter file in the
scenario's ``aircraft.model``, relative to the scenario's folder
(:func:`planning.world.files.aircraft_source`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

__all__ = [
    "AIRCRAFT_DIR",
    "AircraftParams",
    "AutopilotSettings",
    "available_aircraft",
    "load_aircraft",
]

AIRCRAFT_DIR = Path(__file__).resolve().parent / "data" / "aircraft"

# ---------------------------------------------------------------------------------------------
# Flat parameter vector layout (indices are compile-time constants for numba).
# ---------------------------------------------------------------------------------------------
P_MASS = 0
P_JX = 1
P_JY = 2
P_JZ = 3
P_JXZ = 4
P_S = 5
P_B = 6
P_C = 7
P_RHO = 8
P_E = 9
P_CL0 = 10
P_CLA = 11
P_CLQ = 12
P_CLDE = 13
P_CDQ = 14
P_CDDE = 15
P_CDP = 16
P_CM0 = 17
P_CMA = 18
P_CMQ = 19
P_CMDE = 20
P_M = 21
P_ALPHA0 = 22
P_CY0 = 23
P_CYB = 24
P_CYP = 25
P_CYR = 26
P_CYDA = 27
P_CYDR = 28
P_CL_0 = 29  # roll moment C_ell
P_CL_B = 30
P_CL_P = 31
P_CL_R = 32
P_CL_DA = 33
P_CL_DR = 34
P_CN0 = 35
P_CNB = 36
P_CNP = 37
P_CNR = 38
P_CNDA = 39
P_CNDR = 40
P_DPROP = 41
P_KV = 42
P_KQ = 43
P_RMOTOR = 44
P_I0 = 45
P_VMAX = 46
P_CQ2 = 47
P_CQ1 = 48
P_CQ0 = 49
P_CT2 = 50
P_CT1 = 51
P_CT0 = 52
P_THR_MIN = 53
P_THR_MAX = 54
P_DE_MAX = 55
P_DA_MAX = 56
P_DR_MAX = 57
P_G = 58
P_ETA = 59  # propulsive efficiency (SPEC 3.4)
# Derived inertia constants (Beard & McLain's Gamma_1..Gamma_8).
P_GAM1 = 60
P_GAM2 = 61
P_GAM3 = 62
P_GAM4 = 63
P_GAM5 = 64
P_GAM6 = 65
P_GAM7 = 66
P_GAM8 = 67
P_AR = 68  # aspect ratio b^2 / S
# Derived constants hoisted out of the inner loop.
P_KSTALL = 69  # exp(M alpha0)
P_CD_IND = 70  # 1 / (pi e AR)
P_PA = 71  # D^5 C_Q0 / (4 pi^2): Omega^2 coefficient of the propeller torque (times rho)
P_PB1 = 72  # D^4 C_Q1 / (2 pi): Va*Omega coefficient (times rho)
P_PB0 = 73  # KQ KV / R
P_PC2 = 74  # D^3 C_Q2: Va^2 coefficient (times rho)
P_PC1 = 75  # KQ V_max / R
P_PC0 = 76  # KQ i0
P_PT2 = 77  # D^2 C_T2
P_PT1 = 78  # D^3 C_T1 / (2 pi)
P_PT0 = 79  # D^4 C_T0 / (4 pi^2)
N_PARAMS = 80

G0 = 9.80665  # m/s^2

# (file section, file key, dataclass field, flat index)
_FIELD_MAP: tuple[tuple[str, str, str, int], ...] = (
    ("mass", "m", "mass", P_MASS),
    ("mass", "Jx", "Jx", P_JX),
    ("mass", "Jy", "Jy", P_JY),
    ("mass", "Jz", "Jz", P_JZ),
    ("mass", "Jxz", "Jxz", P_JXZ),
    ("geometry", "S_wing", "S_wing", P_S),
    ("geometry", "b", "b", P_B),
    ("geometry", "c", "c", P_C),
    ("air", "rho", "rho", P_RHO),
    ("air", "e", "e", P_E),
    ("longitudinal", "C_L_0", "C_L_0", P_CL0),
    ("longitudinal", "C_L_alpha", "C_L_alpha", P_CLA),
    ("longitudinal", "C_L_q", "C_L_q", P_CLQ),
    ("longitudinal", "C_L_delta_e", "C_L_delta_e", P_CLDE),
    ("longitudinal", "C_D_q", "C_D_q", P_CDQ),
    ("longitudinal", "C_D_delta_e", "C_D_delta_e", P_CDDE),
    ("longitudinal", "C_D_p", "C_D_p", P_CDP),
    ("longitudinal", "C_m_0", "C_m_0", P_CM0),
    ("longitudinal", "C_m_alpha", "C_m_alpha", P_CMA),
    ("longitudinal", "C_m_q", "C_m_q", P_CMQ),
    ("longitudinal", "C_m_delta_e", "C_m_delta_e", P_CMDE),
    ("stall", "M", "M", P_M),
    ("stall", "alpha0", "alpha0", P_ALPHA0),
    ("lateral", "C_Y_0", "C_Y_0", P_CY0),
    ("lateral", "C_Y_beta", "C_Y_beta", P_CYB),
    ("lateral", "C_Y_p", "C_Y_p", P_CYP),
    ("lateral", "C_Y_r", "C_Y_r", P_CYR),
    ("lateral", "C_Y_delta_a", "C_Y_delta_a", P_CYDA),
    ("lateral", "C_Y_delta_r", "C_Y_delta_r", P_CYDR),
    ("lateral", "C_ell_0", "C_ell_0", P_CL_0),
    ("lateral", "C_ell_beta", "C_ell_beta", P_CL_B),
    ("lateral", "C_ell_p", "C_ell_p", P_CL_P),
    ("lateral", "C_ell_r", "C_ell_r", P_CL_R),
    ("lateral", "C_ell_delta_a", "C_ell_delta_a", P_CL_DA),
    ("lateral", "C_ell_delta_r", "C_ell_delta_r", P_CL_DR),
    ("lateral", "C_n_0", "C_n_0", P_CN0),
    ("lateral", "C_n_beta", "C_n_beta", P_CNB),
    ("lateral", "C_n_p", "C_n_p", P_CNP),
    ("lateral", "C_n_r", "C_n_r", P_CNR),
    ("lateral", "C_n_delta_a", "C_n_delta_a", P_CNDA),
    ("lateral", "C_n_delta_r", "C_n_delta_r", P_CNDR),
    ("propulsion", "D_prop", "D_prop", P_DPROP),
    ("propulsion", "KV", "KV", P_KV),
    ("propulsion", "KQ", "KQ", P_KQ),
    ("propulsion", "R_motor", "R_motor", P_RMOTOR),
    ("propulsion", "i0", "i0", P_I0),
    ("propulsion", "V_max", "V_max", P_VMAX),
    ("propulsion", "C_Q2", "C_Q2", P_CQ2),
    ("propulsion", "C_Q1", "C_Q1", P_CQ1),
    ("propulsion", "C_Q0", "C_Q0", P_CQ0),
    ("propulsion", "C_T2", "C_T2", P_CT2),
    ("propulsion", "C_T1", "C_T1", P_CT1),
    ("propulsion", "C_T0", "C_T0", P_CT0),
    ("propulsion", "propulsive_efficiency", "propulsive_efficiency", P_ETA),
)

# Optional, informational entries of the file (kept for completeness, unused by the model).
_OPTIONAL = (
    ("geometry", "S_prop", "S_prop"),
    ("longitudinal", "C_D_0", "C_D_0"),
    ("longitudinal", "C_D_alpha", "C_D_alpha"),
    ("stall", "epsilon", "epsilon"),
)

_POSITIVE = (
    "mass", "Jx", "Jy", "Jz", "S_wing", "b", "c", "rho", "e", "M", "alpha0",
    "D_prop", "KV", "KQ", "R_motor", "V_max", "C_Q0",
)


@dataclass(frozen=True)
class AutopilotSettings:
    """Autopilot design and reference-shaping settings of one aircraft (uavplan's choices).

    Parameters
    ----------
    design_altitude_m : float
        Altitude of the trim grid and of the linearizations (ISA density there).
    grid_step_mps : float
        Airspeed spacing of the scheduled designs.
    max_climb_rate_mps : float
        Rate limit of the altitude reference that the altitude command drives.
    altitude_ref_gain : float
        First-order gain (1/s) of the altitude reference toward the command.
    max_accel_mps2 : float
        Rate limit of the airspeed reference.
    airspeed_ref_gain : float
        First-order gain (1/s) of the airspeed reference toward the command.
    heading_error_clamp_rad : float
        Heading error seen by the lateral LQR is clamped to +- this (bounds the bank angle).
    altitude_error_clamp_m : float
        Altitude error seen by the longitudinal LQR is clamped to +- this.
    airspeed_error_clamp_mps : float
        Airspeed error fed to its integrator is clamped to +- this.
    lon_state_max, lon_input_max, lat_state_max, lat_input_max : tuple of float
        Bryson's-rule maxima: Q = diag(1/max^2), R = diag(1/max^2). Longitudinal states
        (du, dw, q, dtheta, dh, int dh, int dVa), inputs (elevator, throttle); lateral states
        (v, p, r, phi, dpsi, int dpsi), inputs (aileron, rudder).

    Raises
    ------
    ValueError
        If a value is non-positive or a weight vector has the wrong length.
    """

    design_altitude_m: float = 0.0
    grid_step_mps: float = 1.524
    max_climb_rate_mps: float = 2.5
    altitude_ref_gain: float = 0.5
    max_accel_mps2: float = 0.6
    airspeed_ref_gain: float = 0.5
    heading_error_clamp_rad: float = 0.35
    altitude_error_clamp_m: float = 10.0
    airspeed_error_clamp_mps: float = 3.0
    lon_state_max: tuple[float, ...] = (2.0, 2.0, 0.5, 0.15, 3.0, 20.0, 10.0)
    lon_input_max: tuple[float, ...] = (0.2, 0.5)
    lat_state_max: tuple[float, ...] = (2.0, 3.0, 1.0, 0.5, 0.3, 5.0)
    lat_input_max: tuple[float, ...] = (0.12, 0.12)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple | list):
                object.__setattr__(self, f.name, tuple(float(x) for x in v))
                if any(not (math.isfinite(x) and x > 0) for x in getattr(self, f.name)):
                    raise ValueError(f"autopilot.{f.name}: all entries must be finite and > 0")
            elif f.name == "design_altitude_m":
                if not (math.isfinite(v) and -500.0 <= v <= 11000.0):
                    raise ValueError(f"autopilot.design_altitude_m: {v} outside [-500, 11000]")
            elif not (math.isfinite(v) and v > 0):
                raise ValueError(f"autopilot.{f.name}: must be finite and > 0, got {v}")
        for name, n in (("lon_state_max", 7), ("lon_input_max", 2), ("lat_state_max", 6),
                        ("lat_input_max", 2)):
            if len(getattr(self, name)) != n:
                raise ValueError(f"autopilot.{name}: expected {n} entries")


@dataclass(frozen=True)
class AircraftParams:
    """One aircraft: mass properties, aerodynamics, propulsion, limits (SI, radians).

    Field names follow Beard & McLain's symbols (``C_ell_p`` is the roll-damping derivative
    C_l_p). Build from a file with :func:`load_aircraft` or from a mapping with
    :meth:`from_dict`.

    Raises
    ------
    ValueError
        If a value is missing, non-finite, or physically impossible (non-positive mass,
        inertia matrix not positive definite, empty throttle range, ...).
    """

    name: str
    citation: str
    mass: float
    Jx: float
    Jy: float
    Jz: float
    Jxz: float
    S_wing: float
    b: float
    c: float
    rho: float
    e: float
    C_L_0: float
    C_L_alpha: float
    C_L_q: float
    C_L_delta_e: float
    C_D_q: float
    C_D_delta_e: float
    C_D_p: float
    C_m_0: float
    C_m_alpha: float
    C_m_q: float
    C_m_delta_e: float
    M: float
    alpha0: float
    C_Y_0: float
    C_Y_beta: float
    C_Y_p: float
    C_Y_r: float
    C_Y_delta_a: float
    C_Y_delta_r: float
    C_ell_0: float
    C_ell_beta: float
    C_ell_p: float
    C_ell_r: float
    C_ell_delta_a: float
    C_ell_delta_r: float
    C_n_0: float
    C_n_beta: float
    C_n_p: float
    C_n_r: float
    C_n_delta_a: float
    C_n_delta_r: float
    D_prop: float
    KV: float
    KQ: float
    R_motor: float
    i0: float
    V_max: float
    C_Q2: float
    C_Q1: float
    C_Q0: float
    C_T2: float
    C_T1: float
    C_T0: float
    propulsive_efficiency: float
    throttle_min: float = 0.0
    throttle_max: float = 1.0
    elevator_max: float = math.radians(30.0)
    aileron_max: float = math.radians(30.0)
    rudder_max: float = math.radians(30.0)
    autopilot: AutopilotSettings = field(default_factory=AutopilotSettings)
    S_prop: float = float("nan")
    C_D_0: float = float("nan")
    C_D_alpha: float = float("nan")
    epsilon: float = float("nan")

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("name: must be a non-empty string")
        for _sec, key, fname, _idx in _FIELD_MAP:
            v = getattr(self, fname)
            if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"{fname} ({key}): must be a finite number, got {v!r}")
            object.__setattr__(self, fname, float(v))
        for fname in _POSITIVE:
            if getattr(self, fname) <= 0.0:
                raise ValueError(f"{fname}: must be > 0, got {getattr(self, fname)}")
        if self.Jx * self.Jz - self.Jxz**2 <= 0.0:
            raise ValueError("Jx*Jz - Jxz^2 must be > 0 (inertia matrix not positive definite)")
        if not 0.0 < self.propulsive_efficiency <= 1.0:
            raise ValueError(
                f"propulsive_efficiency: must be in (0, 1], got {self.propulsive_efficiency}"
            )
        if not 0.0 <= self.throttle_min < self.throttle_max <= 1.0:
            raise ValueError(
                f"limits.throttle: need 0 <= min < max <= 1, got "
                f"[{self.throttle_min}, {self.throttle_max}]"
            )
        for fname in ("elevator_max", "aileron_max", "rudder_max"):
            v = getattr(self, fname)
            if not (math.isfinite(v) and 0.0 < v <= math.pi / 2):
                raise ValueError(f"{fname}: must be in (0, 90 deg], got {v} rad")
        if self.C_L_alpha <= 0.0 or self.C_m_alpha >= 0.0:
            raise ValueError("C_L_alpha must be > 0 and C_m_alpha < 0 (statically stable)")

    # -----------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, object]) -> AircraftParams:
        """Build from the nested mapping of an aircraft file.

        Parameters
        ----------
        data : dict
            Mapping with sections ``mass``, ``geometry``, ``air``, ``longitudinal``, ``stall``,
            ``lateral``, ``propulsion`` and optional ``limits``, ``autopilot``.

        Returns
        -------
        AircraftParams

        Raises
        ------
        ValueError
            On a missing section or key, or an invalid value; the message names the key.
        """
        if not isinstance(data, dict):
            raise ValueError("aircraft file: top level must be a mapping")
        kw: dict[str, object] = {
            "name": str(data.get("name", "")),
            "citation": str(data.get("citation", "")),
        }
        for sec, key, fname, _idx in _FIELD_MAP:
            section = data.get(sec)
            if not isinstance(section, dict):
                raise ValueError(f"{sec}: missing section")
            if key not in section:
                raise ValueError(f"{sec}.{key}: missing")
            kw[fname] = section[key]
        for sec, key, fname in _OPTIONAL:
            section = data.get(sec) or {}
            if key in section:
                kw[fname] = float(section[key])
        limits = data.get("limits") or {}
        if "throttle" in limits:
            lo, hi = limits["throttle"]
            kw["throttle_min"], kw["throttle_max"] = float(lo), float(hi)
        for surf in ("elevator", "aileron", "rudder"):
            if f"{surf}_deg" in limits:
                kw[f"{surf}_max"] = math.radians(float(limits[f"{surf}_deg"]))
            elif f"{surf}_rad" in limits:
                kw[f"{surf}_max"] = float(limits[f"{surf}_rad"])
        ap = data.get("autopilot") or {}
        known = {f.name for f in fields(AutopilotSettings)}
        unknown = set(ap) - known
        if unknown:
            raise ValueError(f"autopilot: unknown keys {sorted(unknown)}")
        kw["autopilot"] = AutopilotSettings(**ap)
        return cls(**kw)

    # -----------------------------------------------------------------------------------------
    def to_array(self) -> np.ndarray:
        """Flat float64 parameter vector for the numba kernels (layout ``P_*``).

        Returns
        -------
        ndarray of shape (N_PARAMS,)
            Physical parameters, actuator limits, g, efficiency, and the derived inertia
            constants Gamma_1..Gamma_8 of Beard & McLain (eq. 3.13), the aspect ratio, and
            constant products of the stall-blend, drag-polar and propeller formulas.
        """
        p = np.zeros(N_PARAMS, dtype=np.float64)
        for _sec, _key, fname, idx in _FIELD_MAP:
            p[idx] = getattr(self, fname)
        p[P_THR_MIN] = self.throttle_min
        p[P_THR_MAX] = self.throttle_max
        p[P_DE_MAX] = self.elevator_max
        p[P_DA_MAX] = self.aileron_max
        p[P_DR_MAX] = self.rudder_max
        p[P_G] = G0
        jx, jy, jz, jxz = self.Jx, self.Jy, self.Jz, self.Jxz
        gam = jx * jz - jxz**2
        p[P_GAM1] = jxz * (jx - jy + jz) / gam
        p[P_GAM2] = (jz * (jz - jy) + jxz**2) / gam
        p[P_GAM3] = jz / gam
        p[P_GAM4] = jxz / gam
        p[P_GAM5] = (jz - jx) / jy
        p[P_GAM6] = jxz / jy
        p[P_GAM7] = ((jx - jy) * jx + jxz**2) / gam
        p[P_GAM8] = jx / gam
        p[P_AR] = self.b**2 / self.S_wing
        p[P_KSTALL] = math.exp(self.M * self.alpha0)
        p[P_CD_IND] = 1.0 / (math.pi * self.e * p[P_AR])
        d = self.D_prop
        two_pi, four_pi2 = 2.0 * math.pi, 4.0 * math.pi**2
        p[P_PA] = d**5 * self.C_Q0 / four_pi2
        p[P_PB1] = d**4 * self.C_Q1 / two_pi
        p[P_PB0] = self.KQ * self.KV / self.R_motor
        p[P_PC2] = d**3 * self.C_Q2
        p[P_PC1] = self.KQ * self.V_max / self.R_motor
        p[P_PC0] = self.KQ * self.i0
        p[P_PT2] = d**2 * self.C_T2
        p[P_PT1] = d**3 * self.C_T1 / two_pi
        p[P_PT0] = d**4 * self.C_T0 / four_pi2
        return p

    def to_dict(self) -> dict[str, object]:
        """Flat dict of every field (the autopilot settings nested), JSON-serialisable."""
        d = asdict(self)
        return d

    def digest(self) -> str:
        """SHA-256 hex digest of the parameter set (keys the autopilot gain cache)."""
        d = self.to_dict()
        d.pop("citation", None)
        blob = json.dumps(d, sort_keys=True, default=float, allow_nan=True)
        return hashlib.sha256(blob.encode()).hexdigest()


def available_aircraft() -> list[str]:
    """Names of the aircraft sets shipped in ``planning/flight/data/aircraft``."""
    return sorted(p.stem for p in AIRCRAFT_DIR.glob("*.y*ml")) + sorted(
        p.stem for p in AIRCRAFT_DIR.glob("*.json")
    )


def _read_file(path: Path) -> dict[str, object]:
    text = path.read_text()
    if path.suffix.lower() == ".json":
        return json.loads(text)
    import yaml

    return yaml.safe_load(text)


def load_aircraft(name_or_path: str | Path) -> AircraftParams:
    """Load an aircraft parameter set by name or from a YAML/JSON file.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped set's name (``"aerosonde"``) or the path of a ``.yaml``/``.yml``/``.json``
        aircraft file.

    Returns
    -------
    AircraftParams

    Raises
    ------
    ValueError
        If the name is unknown, the file cannot be parsed, or a value is invalid.
    """
    p = Path(name_or_path)
    if p.suffix.lower() not in (".yaml", ".yml", ".json"):
        for ext in (".yaml", ".yml", ".json"):
            cand = AIRCRAFT_DIR / f"{name_or_path}{ext}"
            if cand.is_file():
                p = cand
                break
        else:
            raise ValueError(
                f"unknown aircraft {str(name_or_path)!r}; available: {available_aircraft()}"
            )
    if not p.is_file():
        raise ValueError(f"aircraft file not found: {p}")
    try:
        data = _read_file(p)
    except Exception as exc:  # parse errors of either format
        raise ValueError(f"{p}: cannot parse aircraft file: {exc}") from exc
    try:
        return AircraftParams.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{p}: {exc}") from exc
