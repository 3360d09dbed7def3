"""Reading an untrusted YAML file: its size bounded, its event stream guarded, then loaded safely.

Shared by the scenario loader (:mod:`scenarios.loader`) and the events files
(:mod:`scenarios.events`). A file is read only up to :data:`MAX_FILE_BYTES`; its YAML event
stream is then walked once (:class:`_StreamGuard`) before anything is built, refusing tags
that would construct Python objects (only plain scalars, lists and mappings pass), recursive
aliases, deep nesting, and lists longer than the scenario limits of
:mod:`planning.world.scenario` (vertices per polygon and in all, regions, UAVs), with aliases
counted as expanded. Only then is it loaded, with the safe loader (libyaml's when present).
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from planning.world.scenario import (
    MAX_POLYGON_VERTICES,
    MAX_REGIONS,
    MAX_TOTAL_VERTICES,
    MAX_UAVS,
    ScenarioError,
)

__all__ = ["MAX_FILE_BYTES", "key_path", "read_bounded", "safe_load"]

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


def read_bounded(path: Path) -> bytes:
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


def safe_load(text: str):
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
        return top.path if role == "key" else key_path(top.path, str(top.key))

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


def key_path(path: str, key: str) -> str:
    """The dotted path of ``key`` under ``path`` (``uavs[1]`` + ``final``)."""
    return f"{path}.{key}" if path else key
