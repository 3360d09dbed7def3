"""Files a scenario names: resolved against its folder, never outside it, copied along with it.

A scenario may name two files: ``terrain.file`` (heights, ``.npy``) and ``aircraft.model`` when
that is a parameter file (``.yaml``, ``.yml`` or ``.json``) rather than the name of a shipped
set. Both are written relative to the scenario file's folder (or absolute inside it); a path
that leads out of the folder (``../``, an absolute path elsewhere, a symlink pointing out) is
refused. A copy of the scenario (a run directory, a benchmark's variant) takes the files along
at the same relative paths, so the copy reads exactly what the original did.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path

from planning.world.scenario import ScenarioError

__all__ = [
    "AIRCRAFT_FILE_SUFFIXES",
    "aircraft_source",
    "copy_named_files",
    "is_aircraft_file",
    "named_files",
    "scenario_file",
]

#: Suffixes that make ``aircraft.model`` a parameter file instead of a shipped set's name.
AIRCRAFT_FILE_SUFFIXES: tuple[str, ...] = (".yaml", ".yml", ".json")


def is_aircraft_file(model: str) -> bool:
    """Whether ``aircraft.model`` names a parameter file (by its suffix) rather than a set."""
    return Path(str(model)).suffix.lower() in AIRCRAFT_FILE_SUFFIXES


def aircraft_source(model: str, base_dir: Path) -> str:
    """What :func:`planning.flight.aircraft.load_aircraft` is given for ``aircraft.model``.

    A shipped set's name as it is; a parameter file resolved against the scenario's folder
    (:func:`scenario_file`), as an absolute path.

    Raises
    ------
    ScenarioError
        If the file leaves the scenario's folder.
    """
    if not is_aircraft_file(model):
        return str(model)
    return str(scenario_file(base_dir, str(model), "aircraft.model"))


def scenario_file(base_dir: Path, name: str, where: str) -> Path:
    """Resolve a file named in a scenario against its folder, refusing paths that leave it.

    Parameters
    ----------
    base_dir : pathlib.Path
        Folder of the scenario file.
    name : str
        The path as written: relative to ``base_dir``, or absolute inside it.
    where : str
        The key that names it (``"terrain.file"``, ``"aircraft.model"``), for messages.

    Returns
    -------
    pathlib.Path
        The resolved path (symlinks followed), inside ``base_dir``.

    Raises
    ------
    ScenarioError
        If the path cannot be resolved or ends outside ``base_dir``.
    """
    base = Path(base_dir).resolve()
    try:
        path = (base / name).resolve()
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop, a NUL byte...
        raise ScenarioError([f"{where}: {name!r} cannot be resolved ({exc})"]) from None
    if not path.is_relative_to(base):
        raise ScenarioError([f"{where}: {name!r} leads outside the scenario file's folder "
                             f"{base} (to {path}); a file a scenario names must be in that "
                             "folder or below it"])
    return path


def named_files(doc: Mapping) -> list[tuple[str, str]]:
    """``(key, path as written)`` of every file a scenario document names.

    ``doc`` is the scenario as plain data (the YAML document, or ``Scenario.to_dict()``).
    """
    out = []
    terrain = doc.get("terrain") or {}
    # a `file` makes the terrain a file whatever `method` says (TerrainSpec)
    if isinstance(terrain, Mapping) and terrain.get("file"):
        out.append(("terrain.file", str(terrain["file"])))
    aircraft = doc.get("aircraft") or {}
    model = aircraft.get("model") if isinstance(aircraft, Mapping) else None
    if model and is_aircraft_file(str(model)):
        out.append(("aircraft.model", str(model)))
    return out


def copy_named_files(base_dir: Path, doc: Mapping, dest_dir: Path) -> list[Path]:
    """Copy every file ``doc`` names to the same relative place under ``dest_dir``.

    So a copy of the scenario file written in ``dest_dir`` finds its files with the same keys.
    Returns the copies' paths.

    Raises
    ------
    ScenarioError
        If a named file leaves ``base_dir`` (:func:`scenario_file`).
    """
    base = Path(base_dir).resolve()
    copies = []
    for where, name in named_files(doc):
        src = scenario_file(base, name, where)
        dest = Path(dest_dir) / src.relative_to(base)
        dest.parent.mkdir(parents=True, exist_ok=True)
        if src != dest.resolve():
            shutil.copyfile(src, dest)
        copies.append(dest)
    return copies
