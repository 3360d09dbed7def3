"""Read a scenario YAML file (SPEC §3) into :class:`planning.world.scenario.Scenario`.

The loader walks the dataclass tree of :mod:`planning.world.scenario` and builds each component from
its YAML mapping, driven by the fields' type hints: unknown keys, missing keys and wrong types
are reported with their path in the file (``uavs[1].final: expected 3 numbers``). Each
component then validates itself; all problems from all components are gathered and raised once
as :class:`ScenarioError`. Checks that need the terrain or the flight model follow in
:func:`scenarios.validate.check_environment`.

The file is untrusted input: it is read, guarded and loaded by :mod:`scenarios.yaml_guard`
(its size bounded by :data:`MAX_FILE_BYTES`, its event stream walked once before anything is
built, then the safe loader).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import types
import typing
from pathlib import Path

import numpy as np

from planning.world.scenario import Scenario, ScenarioError
from scenarios.yaml_guard import MAX_FILE_BYTES, key_path, read_bounded, safe_load

__all__ = ["MAX_FILE_BYTES", "ScenarioError", "load_scenario", "parse_scenario"]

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
    raw = read_bounded(path)
    scenario, problems = _parse(
        raw.decode("utf-8", errors="replace"),
        source_path=path.resolve(),
        sha256=hashlib.sha256(raw).hexdigest(),
    )
    if check_environment:
        from scenarios.validate import check_environment as _check

        problems = problems + _check(scenario)
    if problems:
        raise ScenarioError(problems)
    return scenario


def parse_scenario(
    text: str, *, source_path: Path | None = None, sha256: str | None = None
) -> Scenario:
    """Build a :class:`Scenario` from YAML text (no terrain or flight-model checks).

    The event stream is checked first, then the text is loaded with the safe loader
    (:func:`scenarios.yaml_guard.safe_load`).

    Parameters
    ----------
    text : str
        The YAML document.
    source_path : pathlib.Path, optional
        The file it came from (relative paths in it are resolved against its folder).
    sha256 : str, optional
        Hash of the file's bytes, kept on the scenario.

    Raises
    ------
    ScenarioError
        With every schema and component problem found (and, once the scenario itself is
        valid, every problem of its optional ``events:`` key), or the first size, tag or
        alias problem of the stream.
    """
    scenario, problems = _parse(text, source_path=source_path, sha256=sha256)
    if problems:
        raise ScenarioError(problems)
    return scenario


def _parse(text: str, *, source_path: Path | None, sha256: str | None
           ) -> tuple[Scenario, list[str]]:
    """The valid scenario of ``text`` and the problems of its ``events:`` key (SPEC §14).

    ``events:`` is the one top-level key that is not a :class:`Scenario` field: it is set
    aside before the scenario is built, then checked against it
    (:mod:`scenarios.events`); the scenario does not keep it
    (:func:`scenarios.events.scenario_events` reads it again from the file).

    Raises
    ------
    ScenarioError
        With the scenario's own problems.
    """
    data = safe_load(text)
    problems: list[str] = []
    if not isinstance(data, dict):
        raise ScenarioError(["(top level): expected a mapping of scenario keys"])
    version = data.get("version", _MISSING)
    if version is _MISSING:
        problems.append("version: required (this is version 1)")
    elif type(version) is not int or version != 1:  # not True, not 1.0
        raise ScenarioError([f"version: unsupported version {version!r} (only 1)"])
    events = data.get("events")
    data = {k: v for k, v in data.items() if k not in ("version", "events")}
    extra = {"source_path": source_path, "sha256": sha256}
    scenario = _build(Scenario, data, "", problems, extra=extra)
    if problems or scenario is None:
        raise ScenarioError(problems)
    from scenarios.events import scenario_event_problems

    return scenario, scenario_event_problems(events, scenario)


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
            expected = ", ".join(sorted(by_key))
            problems.append(f"{key_path(path, str(key))}: unknown key (expected one of {expected})")
    kwargs = dict(extra or {})
    ok = True
    for key, f in by_key.items():
        value = data.get(key, _MISSING)
        has_default = (
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        )
        if value is _MISSING or (value is None and has_default and "none" not in f.metadata):
            if not has_default:
                problems.append(f"{key_path(path, key)}: required")
                ok = False
            continue
        converted = _convert(hints[f.name], value, key_path(path, key), problems, f.metadata)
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
        # NaN and infinities pass: the component refuses them unless the field allows +inf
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


