"""The aircraft and its autopilot (paper §4, §5.1, §5.2; SPEC §4).

- :mod:`~planning.flight.aircraft` — aircraft parameter sets as data (Aerosonde default);
- :mod:`~planning.flight.atmosphere` — ISA troposphere density;
- :mod:`~planning.flight.dynamics` — the twelve-state rigid-body equations of motion;
- :mod:`~planning.flight.trim` — level trim and the trimmed envelope;
- :mod:`~planning.flight.autopilot` — LQR designs with integral action, gain-scheduled by
  airspeed, on the model's Jacobians (:mod:`~planning.flight.linearize`);
- :mod:`~planning.flight.simulator` — the numba closed-loop simulator (20 Hz digital
  autopilot) flying a command schedule, built from :mod:`~planning.flight.inputs` (checks,
  trimmed start, wind), :mod:`~planning.flight.integrators` (the Runge-Kutta steps),
  :mod:`~planning.flight.closed_loop` (one second of flight with the autopilot) and
  :mod:`~planning.flight.trajectory` (samples and columns); its ``solve_ivp`` reference is
  :mod:`~planning.flight.reference`;
- :mod:`~planning.flight.guidance`, :mod:`~planning.flight.l1` — the route followers
  (pursuit and L1) flying waypoint routes on the simulator;
- :mod:`~planning.flight.wind` — mean wind (the aircraft moves with the air mass) and the
  course loop's crab angle (SPEC §13);
- :mod:`~planning.flight.dryden` — Dryden turbulence of MIL-F-8785C, sampled exactly at the
  simulator's step.
"""

from planning.flight.aircraft import AircraftParams, available_aircraft, load_aircraft
from planning.flight.autopilot import ClosedLoopModel, closed_loop_model
from planning.flight.simulator import (
    COLUMNS,
    DEFAULT_STEPS_PER_SECOND,
    Trajectory,
    initial_state,
    manoeuvre_commands,
    simulate,
    simulate_into,
    simulate_reference,
)
from planning.flight.trim import TrimPoint, trim_envelope, trim_grid, trim_level
from planning.flight.wind import Wind

__all__ = [
    "COLUMNS",
    "DEFAULT_STEPS_PER_SECOND",
    "AircraftParams",
    "ClosedLoopModel",
    "Trajectory",
    "TrimPoint",
    "Wind",
    "available_aircraft",
    "closed_loop_model",
    "initial_state",
    "load_aircraft",
    "manoeuvre_commands",
    "simulate",
    "simulate_into",
    "simulate_reference",
    "trim_envelope",
    "trim_grid",
    "trim_level",
]
