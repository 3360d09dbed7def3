"""Read a scenario YAML file (SPEC §3) into :class:`planning.world.scenario.Scenario`.

The loader walks the dataclass tree of :mod:`planning.world.scenario` and builds each component from
its YAML mapping, driven by the fields' type hints: unknown keys, missing keys and wrong types
are reported with their path in the file (``uavs[1].final: expected 3 numbers``). Each
component then validates itself; all problems from all components are gathered and raised once
as :class:`ScenarioError`. Checks that need the terrain or the flight model follow in
:func:`scenarios.validate.check_environment`.

The file is untrusted input. It is read only up to :data:`MAX_FILE_BYTES`; its YAML event
stream is then walked once (:class:`_StreamGuard`) before anything is built, refusing tags
that would construct Python objects (only plain scalars, lists and mappings pass), recursive
aliases, deep nesting, and lists longer than the scenario limits of
:mod:`planning.world.scenario` (vertices per polygon and in all, regions, UAVs), with aliases
counted as expanded. Only then is it loaded, with the safe loader (libyaml's when present).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import types
import typing
from pathlib import Path

import numpy as np
import yaml

from planning.world.scenario import (
    MAX_POLYGON_VERTICES,
    MAX_REGIONS,
    MAX_TOTAL_VERTICES,
    MAX_UAVS,
    Scenario,
    ScenarioError,
)

__all__ = ["MAX_FILE_BYTES", "ScenarioError", "load_scenario", "parse_scenario"]

_MISSING = object()

#: Bytes of a scenario file: ten times the largest allowed scenario written in block style
#: (MAX_TOTAL_VERTICES vertices at about 35 bytes each); nothing past it is read.
MAX_FILE_BYTES = 32 * 2**20
# Nesting of YAML collections: the deepest scenario value (a vertex coordinate) is 6 down.
_MAX_DEPTH = 16
# Items of any other list (the longest list in a scenario is a polygon).
_MAX_ITEMS = MAX_POLYGON_VERTICES
# Keys of one mapping: the widest component has 11.
_MAX_KEYS = 1_000
# Characters of one scalar: ids and names are short, and Python refuses to convert
# integers of more than 4,300 digits anyway.
_MAX_SCALAR_CHARS = 1_000
# Scalars in the document, aliases expanded: two per allowed vertex and room for the rest;
# this also bounds "billion laughs" alias bombs.
_MAX_SCALARS = 2 * MAX_TOTAL_VERTICES + 100_000
# Tags a scenario may spell out: YAML's plain types. Anything else (!!python/object...,
# !!binary, local !tags) is refused by the guard, whatever the loader would make of it.
_PLAIN_TAGS = frozenset(
    {"!"}
    | {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")}
)
_POLYGON_PATH = re.compile(r"regions\.(desired|forbidden)\[\d+\]\.polygon")
_REGION_LISTS = ("regions.desired", "regions.forbidden")
# libyaml's parser and the safe constructor; the pure-Python safe loader without libyaml.
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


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
    raw = _read_bounded(path)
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


def _read_bounded(path: Path) -> bytes:
    """The file's bytes, refusing it unread if it is larger than :data:`MAX_FILE_BYTES`."""
    limit = f"more than the limit of {MAX_FILE_BYTES // 2**20} MiB for a scenario file"
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ScenarioError([f"{path}: {path.stat().st_size:,} bytes, {limit}"])
        chunks, size = [], 0
        with path.open("rb") as f:  # in chunks: a pipe or device has no size to check first
            while size <= MAX_FILE_BYTES and (chunk := f.read(1 << 20)):
                chunks.append(chunk)
                size += len(chunk)
    except OSError as exc:
        raise ScenarioError([f"{path}: cannot read ({exc.strerror or exc})"]) from None
    if size > MAX_FILE_BYTES:
        raise ScenarioError([f"{path}: {limit}"])
    return b"".join(chunks)


def parse_scenario(
    text: str, *, source_path: Path | None = None, sha256: str | None = None
) -> Scenario:
    """Build a :class:`Scenario` from YAML text (no terrain or flight-model checks).

    The event stream is checked first (:class:`_StreamGuard`), then the text is loaded with
    the safe loader.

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
    data = _safe_load(text)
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


def _safe_load(text: str):
    """Guard the event stream, then load it with the safe loader.

    Raises
    ------
    ScenarioError
        If the text is not YAML, or the guard refuses it.
    """
    try:
        _StreamGuard().check(text)
        return yaml.load(text, Loader=_SafeLoader)  # the safe loader: plain data only
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "file"
        reason = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError([f"{where}: not valid YAML ({reason})"]) from None
    except ScenarioError:
        raise
    except (ValueError, OverflowError) as exc:  # a scalar the resolver takes for a bad date...
        raise ScenarioError([f"file: not valid YAML ({exc})"]) from None


# --------------------------------------------------------------------------- stream guard


# What a list is, for its length limit.
_LIST, _POLYGON, _REGIONS, _UAVS = range(4)


def _list_kind(path: str) -> int:
    if _POLYGON_PATH.fullmatch(path):
        return _POLYGON
    if path in _REGION_LISTS:
        return _REGIONS
    return _UAVS if path == "uavs" else _LIST


class _Frame:
    """An open mapping or sequence of the event stream.

    Its path is spelled out when first asked for: most collections are polygon vertices,
    whose path is only needed to report a problem inside one.
    """

    __slots__ = ("_path", "anchor", "expect_key", "index", "is_map", "items", "key", "kind",
                 "parent", "scalars_before")

    def __init__(self, parent, index: int | None, path: str | None, is_map: bool,
                 anchor: str | None, scalars_before: int):
        self.parent, self.index, self._path = parent, index, path
        self.is_map, self.anchor, self.scalars_before = is_map, anchor, scalars_before
        # the special lists (polygons, region lists, uavs) are all values of mapping keys
        self.kind = _list_kind(path) if path is not None and not is_map else _LIST
        self.items = 0
        self.expect_key = True
        self.key = "?"

    @property
    def path(self) -> str:
        if self._path is None:  # an item of a list: its place never changes
            self._path = f"{self.parent.path}[{self.index}]"
        return self._path


class _StreamGuard:
    """One pass over the YAML events, refusing what must not be built, before it is built.

    Tracks each node's path in the file (``regions.desired[0].polygon``) and refuses, with
    that path: tags other than YAML's plain ones, nesting deeper than ``_MAX_DEPTH``, a
    scalar longer than ``_MAX_SCALAR_CHARS``, a mapping with more than ``_MAX_KEYS`` keys, a
    list longer than its limit (vertices per polygon and in all, regions, UAVs, any other
    list), more than ``_MAX_SCALARS`` scalars, and recursive aliases. An alias counts as the
    node it repeats. It stops at the first problem, so a huge file costs only the events up
    to its first excess (some 40,000 for an oversized polygon, about 0.1 s); memory is the
    stack of open collections.
    """

    def __init__(self):
        self.stack: list[_Frame] = []
        self.anchors: dict[str, tuple[int, int]] = {}  # name -> (list items, scalars)
        self.open_anchors: set[str] = set()
        self.scalars = 0
        self.vertices = 0
        self.regions = 0

    def check(self, text: str) -> None:
        """Walk every event of ``text``.

        Raises
        ------
        ScenarioError
            At the first problem.
        yaml.YAMLError
            If the text is not YAML.
        """
        scalar, alias = yaml.ScalarEvent, yaml.AliasEvent
        starts = (yaml.SequenceStartEvent, yaml.MappingStartEvent)
        ends = (yaml.SequenceEndEvent, yaml.MappingEndEvent)
        stack = self.stack
        for event in yaml.parse(text, Loader=_SafeLoader):
            kind = type(event)
            if kind is scalar:
                top = stack[-1] if stack else None
                if (  # the bulk of a big file: a plain number in a vertex
                    top is not None and top.kind == _LIST and not top.is_map
                    and event.tag is None and event.anchor is None
                    and len(event.value) <= _MAX_SCALAR_CHARS
                    and top.items < _MAX_ITEMS and self.scalars < _MAX_SCALARS
                ):
                    top.items += 1
                    self.scalars += 1
                else:
                    self._scalar(event)
            elif kind in ends:
                self._close()
            elif kind in starts:
                self._open(event)
            elif kind is alias:
                self._alias(event)

    def _enter(self, event) -> tuple[_Frame | None, int | str | None]:
        """Count the node ``event`` starts in its parent: ``(parent, index, "key" or "value")``."""
        if not self.stack:
            return None, None
        top = self.stack[-1]
        if not top.is_map:
            top.items += 1
            if top.kind == _LIST:
                if top.items > _MAX_ITEMS:
                    self._refuse(top.path, f"more than {_MAX_ITEMS:,} items (no list of a "
                                           "scenario is that long)")
            else:
                self._grow(top.kind, top.path, top.items, 1)
            return top, top.items - 1
        if top.expect_key:  # a key: reported at its mapping
            top.expect_key = False
            top.items += 1
            if top.items > _MAX_KEYS:
                self._refuse(top.path, f"more than {_MAX_KEYS:,} keys")
            top.key = event.value if type(event) is yaml.ScalarEvent else "?"
            return top, "key"
        top.expect_key = True
        return top, "value"

    @staticmethod
    def _path(top: _Frame | None, role) -> str:
        if top is None:
            return ""
        if isinstance(role, int):
            return f"{top.path}[{role}]"
        return top.path if role == "key" else _at(top.path, str(top.key))

    def _scalar(self, event) -> None:
        top, role = self._enter(event)
        if event.tag is not None and event.tag not in _PLAIN_TAGS:
            self._refuse_tag(event, self._path(top, role))
        if len(event.value) > _MAX_SCALAR_CHARS:
            self._refuse(self._path(top, role),
                         f"a value of more than {_MAX_SCALAR_CHARS:,} characters")
        self.scalars += 1
        if self.scalars > _MAX_SCALARS:
            self._too_many_scalars(self._path(top, role))
        if event.anchor:
            self.anchors[event.anchor] = (0, 1)

    def _open(self, event) -> None:
        top, role = self._enter(event)
        path = None if isinstance(role, int) else self._path(top, role)
        frame = _Frame(top, role if isinstance(role, int) else None, path,
                       type(event) is yaml.MappingStartEvent, event.anchor, self.scalars)
        if event.tag is not None and event.tag not in _PLAIN_TAGS:
            self._refuse_tag(event, frame.path)
        if len(self.stack) >= _MAX_DEPTH:
            self._refuse(frame.path, f"nested more than {_MAX_DEPTH} levels deep")
        self.stack.append(frame)
        if event.anchor:
            self.open_anchors.add(event.anchor)

    def _close(self) -> None:
        frame = self.stack.pop()
        if frame.anchor:
            items = 0 if frame.is_map else frame.items
            self.anchors[frame.anchor] = (items, self.scalars - frame.scalars_before)
            self.open_anchors.discard(frame.anchor)

    def _alias(self, event) -> None:
        path = self._path(*self._enter(event))
        if event.anchor in self.open_anchors:
            self._refuse(path, f"alias *{event.anchor} repeats a node that contains it")
        items, scalars = self.anchors.get(event.anchor, (0, 0))  # unknown: the loader says
        self.scalars += scalars
        if self.scalars > _MAX_SCALARS:
            self._too_many_scalars(path)
        kind = _list_kind(path)
        if items and kind != _LIST:  # a whole polygon, region list or UAV list repeated
            self._grow(kind, path, items, items)

    def _grow(self, kind: int, path: str, length: int, added: int) -> None:
        """Check a polygon, region list or UAV list at ``path`` of ``length`` (``added`` new)."""
        if kind == _POLYGON:
            self.vertices += added
            if length > MAX_POLYGON_VERTICES:
                self._refuse(path, f"more than the limit of {MAX_POLYGON_VERTICES:,} vertices "
                                   "per polygon")
            if self.vertices > MAX_TOTAL_VERTICES:
                self._refuse(path, f"brings the regions to more than the limit of "
                                   f"{MAX_TOTAL_VERTICES:,} vertices in all")
        elif kind == _REGIONS:
            self.regions += added
            if self.regions > MAX_REGIONS:
                self._refuse(path, f"more than the limit of {MAX_REGIONS:,} regions (desired "
                                   "and forbidden together)")
        elif length > MAX_UAVS:
            self._refuse(path, f"more than the limit of {MAX_UAVS:,} UAVs")

    def _refuse_tag(self, event, path: str):
        shown = event.tag.replace("tag:yaml.org,2002:", "!!")
        self._refuse(
            path,
            f"YAML tag {shown} is not allowed (line {event.start_mark.line + 1}): a scenario "
            "holds plain numbers, strings, lists and mappings, never objects",
        )

    def _too_many_scalars(self, path: str):
        self._refuse(path, f"more than {_MAX_SCALARS:,} values in the file (aliases expanded)")

    @staticmethod
    def _refuse(path: str, message: str):
        raise ScenarioError([f"{path or '(top level)'}: {message}"])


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


def _at(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key
