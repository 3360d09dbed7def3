"""Read a scenario YAML file (SPEC §3) into :class:`planning.world.scenario.Scenario`.

The loader walks the dataclass tree of :mod:`planning.world.scenario` and builds each component from
its YAML mapping, driven by the fields' type hints: unknown keys, missing keys and wrong types
are reported with their path in the file (``uavs[1].final: expected 3 numbers``). Each
component then validates itself; all problems from all components are gathered and raised once
as :class:`ScenarioError`. Checks that need the terrain or the flight model follow in
:func:`scenarios.validate.check_environment`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import types
import typing
from pathlib import Path

import numpy as np
import yaml

from planning.world.scenario import Scenario, ScenarioError

__all__ = ["ScenarioError", "load_scenario", "parse_scenario"]

_MISSING = object()


def load_scenario(path: str | Path, *, check_environment: bool = True) -> Scenario:
    """Load and validate a scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        The YAML file.
    check_environment : bool
        Also run the checks that need the terrain and the flight model
        (:func:`scenarios.validate.check_environment`).

    Returns
    -------
    Scenario
        The validated scenario, with ``source_path`` and ``sha256`` of the file set.

    Raises
    ------
    ScenarioError
        With every problem found, each naming its path in the file.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError([f"{path}: cannot read ({exc.strerror or exc})"]) from None
    scenario = parse_scenario(raw.decode("utf-8", errors="replace"), source_path=path.resolve())
    scenario = dataclasses.replace(scenario, sha256=hashlib.sha256(raw).hexdigest())
    if check_environment:
        from scenarios.validate import check_environment as _check

        problems = _check(scenario)
        if problems:
            raise ScenarioError(problems)
    return scenario


def parse_scenario(text: str, *, source_path: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from YAML text (no terrain or flight-model checks).

    Raises
    ------
    ScenarioError
        With every schema and component problem found.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "file"
        reason = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError([f"{where}: not valid YAML ({reason})"]) from None
    problems: list[str] = []
    if not isinstance(data, dict):
        raise ScenarioError(["(top level): expected a mapping of scenario keys"])
    version = data.get("version", _MISSING)
    if version is _MISSING:
        problems.append("version: required (this is version 1)")
    elif version != 1:
        raise ScenarioError([f"version: unsupported version {version!r} (only 1)"])
    data = {k: v for k, v in data.items() if k != "version"}
    scenario = _build(Scenario, data, "", problems, extra={"source_path": source_path})
    if problems or scenario is None:
        raise ScenarioError(problems)
    return scenario


# --------------------------------------------------------------------------- building


def _build(cls, data, path: str, problems: list[str], extra: dict | None = None):
    """Build dataclass ``cls`` from mapping ``data``; append problems; ``None`` on failure."""
    if not isinstance(data, dict):
        problems.append(f"{path or '(top level)'}: expected a mapping, got {_kind(data)}")
        return None
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if not f.metadata.get("internal")]
    by_key = {f.metadata.get("yaml", f.name): f for f in fields}
    for key in data:
        if key not in by_key:
            problems.append(
                f"{_at(path, str(key))}: unknown key (expected one of {', '.join(sorted(by_key))})"
            )
    kwargs = dict(extra or {})
    ok = True
    for key, f in by_key.items():
        value = data.get(key, _MISSING)
        has_default = (
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        )
        if value is _MISSING or (value is None and has_default and "none" not in f.metadata):
            if not has_default:
                problems.append(f"{_at(path, key)}: required")
                ok = False
            continue
        converted = _convert(hints[f.name], value, _at(path, key), problems, f.metadata)
        if converted is _MISSING:
            ok = False
            continue
        kwargs[f.name] = converted
    if not ok:
        return None
    try:
        return cls(**kwargs)
    except ScenarioError as exc:
        problems.extend(exc.prefixed(path))
        return None


def _convert(hint, value, path: str, problems: list[str], meta) -> object:
    """Convert one YAML value to ``hint``; ``_MISSING`` (with a problem appended) on failure."""
    origin = typing.get_origin(hint)
    if meta.get("kind") == "polygon":
        return _polygon(value, path, problems)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None or ("none" in meta and value == meta["none"]):
            return None
        return _convert(options[0], value, path, problems, meta)
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            problems.append(f"{path}: must be one of {', '.join(map(str, choices))}, got {value!r}")
            return _MISSING
        return value
    if origin is tuple:
        return _tuple(hint, value, path, problems, meta)
    if dataclasses.is_dataclass(hint):
        built = _build(hint, value, path, problems)
        return _MISSING if built is None else built
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            if isinstance(value, str) and value.strip().lower() in ("inf", ".inf"):
                return math.inf
            problems.append(f"{path}: expected a number, got {_kind(value)}")
            return _MISSING
        if not math.isfinite(value) and not math.isinf(value):
            problems.append(f"{path}: must be a finite number")
            return _MISSING
        return float(value) * meta.get("scale", 1.0)
    if hint is int:
        if isinstance(value, bool) or not (
            isinstance(value, int) or (isinstance(value, float) and value.is_integer())
        ):
            problems.append(f"{path}: expected a whole number, got {_kind(value)}")
            return _MISSING
        return int(value)
    if hint is str:
        if not isinstance(value, str | int) or isinstance(value, bool):
            problems.append(f"{path}: expected a string, got {_kind(value)}")
            return _MISSING
        return str(value)
    if hint is bool:
        if not isinstance(value, bool):
            problems.append(f"{path}: expected true or false, got {_kind(value)}")
            return _MISSING
        return value
    raise TypeError(f"no YAML conversion for {hint!r} at {path}")  # a bug in the model, not input


def _tuple(hint, value, path, problems, meta):
    args = typing.get_args(hint)
    if not isinstance(value, list | tuple):
        problems.append(f"{path}: expected a list, got {_kind(value)}")
        return _MISSING
    variadic = len(args) == 2 and args[1] is Ellipsis
    if not variadic and len(value) != len(args):
        what = "numbers" if all(a is float for a in args) else "items"
        problems.append(f"{path}: expected {len(args)} {what}, got {len(value)}")
        return _MISSING
    out = []
    failed = False
    for i, item in enumerate(value):
        item_hint = args[0] if variadic else args[i]
        item_meta = meta if not dataclasses.is_dataclass(item_hint) else {}
        got = _convert(item_hint, item, f"{path}[{i}]", problems, item_meta)
        failed |= got is _MISSING
        out.append(got)
    return _MISSING if failed else tuple(out)


def _polygon(value, path, problems):
    if not isinstance(value, list) or not all(
        isinstance(v, list | tuple) and len(v) == 2 and all(_is_number(x) for x in v) for v in value
    ):
        problems.append(f"{path}: expected a list of [east, north] number pairs")
        return _MISSING
    return np.asarray(value, dtype=np.float64).reshape(-1, 2)


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _kind(value) -> str:
    if value is None:
        return "nothing (null)"
    return {dict: "a mapping", list: "a list", str: f"the string {value!r}", bool: f"{value}"}.get(
        type(value), f"{value!r}"
    )


def _at(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key
