"""Scenario checks that need the terrain or the flight model (SPEC §3).

:func:`scenarios.loader.load_scenario` runs these after the scenario itself is valid, so they
can assume a consistent :class:`~planning.world.scenario.Scenario`.
"""

from __future__ import annotations

from planning.world.files import aircraft_source
from planning.world.scenario import Scenario, ScenarioError
from planning.world.terrain import Terrain, make_terrain

__all__ = ["check_environment", "flight_envelope_fps"]


def _operator_problems(scenario: Scenario) -> list[str]:
    """Unknown names in ``planner.final.operators``, each with the known ones."""
    from planning.ga.registry import FINAL_KNOWN, OPERATORS

    known = ", ".join(FINAL_KNOWN)
    return [f"planner.final.operators[{i}]: unknown operator {name!r} (known: {known})"
            for i, name in enumerate(scenario.planner.final.operators)
            if name not in OPERATORS or OPERATORS.label(name) not in FINAL_KNOWN]


def flight_envelope_fps(model: str) -> tuple[float, float] | None:
    """Trimmed level-flight airspeed range of an aircraft model, or ``None`` if unknown here.

    Raises
    ------
    ScenarioError
        If the model cannot be loaded.
    """
    try:
        from planning.flight.aircraft import load_aircraft
        from planning.flight.autopilot import closed_loop_model
    except ImportError:  # flight model not built in this checkout
        return None
    try:
        params = load_aircraft(model)
    except (FileNotFoundError, KeyError, ValueError) as exc:
        raise ScenarioError([f"aircraft.model: {exc}"]) from None
    return tuple(closed_loop_model(params).envelope_fps)


def check_environment(scenario: Scenario, terrain: Terrain | None = None) -> list[str]:
    """Terrain-file, clearance and flight-envelope problems of a valid scenario.

    Parameters
    ----------
    scenario : Scenario
        A scenario that passed its own validation.
    terrain : Terrain, optional
        Already-built terrain, to avoid making it twice.

    Returns
    -------
    list of str
        Every problem, ``"path: message"``; empty if none.
    """
    problems: list[str] = []
    try:
        envelope = flight_envelope_fps(aircraft_source(scenario.aircraft.model,
                                                       scenario.base_dir))
    except ScenarioError as exc:
        problems.extend(exc.problems)
        envelope = None
    if envelope is not None:
        lo, hi = scenario.aircraft.airspeed_fps
        if lo < envelope[0] or hi > envelope[1]:
            problems.append(
                f"aircraft.airspeed_fps: [{lo:g}, {hi:g}] ft/s is outside the trimmed envelope of "
                f"{scenario.aircraft.model} [{envelope[0]:.1f}, {envelope[1]:.1f}] ft/s"
            )
    problems += _operator_problems(scenario)
    if terrain is None:
        try:
            terrain = make_terrain(scenario)
        except ScenarioError as exc:
            return problems + exc.problems
    floor = scenario.aircraft.min_agl_ft
    for i, uav in enumerate(scenario.uavs):
        for name in ("start", "final"):
            east, north, alt = getattr(uav, name)
            ground = terrain.height_at(east, north)
            if alt < ground + floor:
                problems.append(
                    f"uavs[{i}].{name}: altitude {alt:g} ft is below terrain ({ground:.0f} ft) + "
                    f"min_agl_ft ({floor:g} ft)"
                )
    return problems
