"""Shipped scenario files and their loader and validator.

>>> from scenarios import load_scenario, shipped
>>> scenario = load_scenario(shipped("tiny"))
"""

from __future__ import annotations

from pathlib import Path

from scenarios.loader import ScenarioError, load_scenario

__all__ = ["ScenarioError", "load_scenario", "shipped", "shipped_names"]

_HERE = Path(__file__).resolve().parent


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
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in _HERE.glob("*.yaml"))
