"""Shipped scenario files and their loader and validator.

>>> from scenarios import load_scenario, shipped
>>> scenario = load_scenario(shipped("tiny"))
"""

from __future__ import annotations

from pathlib import Path

from scenarios.loader import ScenarioError, load_scenario

__all__ = ["SHIPPED_EVENTS", "SMALL_SURVEY", "ScenarioError", "load_scenario", "shipped",
           "shipped_names", "small_tiny"]

_HERE = Path(__file__).resolve().parent
#: Shipped events files (SPEC §14, :mod:`scenarios.events`), not scenarios: ``shipped`` finds
#: them, ``shipped_names`` leaves them out.
SHIPPED_EVENTS = frozenset({"paper-s1-popup"})


def shipped(name: str) -> Path:
    """Path of a shipped scenario file, by name (``"paper-s1"``) or file name.

    Raises
    ------
    FileNotFoundError
        If no shipped scenario has that name.
    """
    path = _HERE / (name if name.endswith(".yaml") else f"{name}.yaml")
    if not path.is_file():
        raise FileNotFoundError(
            f"no shipped scenario {name!r} (have: {', '.join(shipped_names())})"
        )
    return path


def shipped_names() -> list[str]:
    """Names of the shipped scenarios (not the events files of :data:`SHIPPED_EVENTS`)."""
    return sorted(p.stem for p in _HERE.glob("*.yaml") if p.stem not in SHIPPED_EVENTS)


#: :func:`small_tiny`'s survey: two airspeeds x (the full grid, one finer grid) per UAV, with
#: and without denser passes, where tiny.yaml's flies some fifty candidates (most of a small
#: run's planning time). What the end-to-end tests check does not depend on how many
#: candidates the survey flies. No refinement and DR-by-DR entry corners: the survey of
#: before the faster survey floor, no slower (docs/decisions.md).
SMALL_SURVEY = {"speed_fractions": [1.0, 0.6], "spacing_factors": [1.0, 0.8], "refine": 0,
                "route_entries": False}


def small_tiny(dest: Path, *, seed_generations: int = 4, final_generations: int | None = None,
               same_result_limit: int = 10) -> Path:
    """Write ``tiny.yaml`` with a small GA to ``dest``: a whole run in seconds, many epochs.

    For the tests and benchmarks that run the planner end to end again and again: mTSP of
    20 x 40 generations, populations of 8, two islands per UAV migrating every 2 generations,
    weights adapting every 5 generations (or at the last one of the longer stage), the survey
    of :data:`SMALL_SURVEY`, a route search of 12 candidates per UAV.
    ``final_generations`` ``None`` keeps tiny.yaml's final stage as it is.
    """
    import yaml

    data = yaml.safe_load(shipped("tiny").read_text())
    planner = data["planner"]
    planner["mtsp"].update(population=20, max_generations=40, same_result_limit=20)
    planner["seed_path"].update(population=8, max_generations=seed_generations,
                                same_result_limit=same_result_limit)
    if final_generations is not None:
        planner["final"].update(population=8, max_generations=final_generations,
                                same_result_limit=same_result_limit)
    planner["islands"].update(per_uav=2, migration_interval=2, migrants=2)
    planner["final"]["route_evaluations"] = 12  # the route search runs, briefly
    planner["survey"] = {**planner.get("survey", {}), **SMALL_SURVEY}
    # weights adapt at least once (the scenario's count checks)
    longest = max(planner["seed_path"]["max_generations"], planner["final"]["max_generations"])
    planner["weights"]["adapt_every"] = min(planner["weights"]["adapt_every"], longest)
    dest = Path(dest)
    dest.write_text(yaml.safe_dump(data, sort_keys=False))
    return dest
