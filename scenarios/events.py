"""Pop-up and removal events of a mission (SPEC §14): reading and validating.

An events document is YAML (or the same data as a mapping)::

    events:
      - {at_s: 600, add: {forbidden: {id: PFR1, polygon: [[e, n], ...]}}}
      - {at_s: 900, add: {desired: {id: PDR1, polygon: [[e, n], ...]}}}
      - {at_s: 1200, remove: FR9}

either a file of its own (keys ``events`` and, optionally, ``version: 1``) or the optional
top-level ``events:`` key of a scenario file (:mod:`scenarios.loader` checks it with the
rest of the scenario). :func:`load_events` reads both; the planner learns of an event only
at its ``at_s``.

Validation, like the scenario's, reports every problem at once, each naming its entry in
the file (``events[2].add.forbidden.polygon: self-intersecting (edges 0-2)``), as a
:class:`~planning.world.scenario.ScenarioError` (``uavplan`` exits 2, no traceback). The
rules:

- each entry: a mapping of ``at_s`` and exactly one of ``add`` / ``remove``; ``add`` holds
  exactly one of ``desired`` / ``forbidden``, a region ``{id, polygon}``; no other keys;
- ``at_s``: a finite number >= 0, before the end of the longest mission;
- a pop-up region obeys the scenario's region rules (3 to 10,000 finite vertices, simple,
  non-zero area, every vertex inside the ROI), does not overlap a region present at its
  ``at_s`` (a DR's centre not inside an FR either way), and holds no UAV start or final
  point; a pop-up FR also keeps ``regions.fr_margin_ft`` from every start and final point
  (the mission could not begin or end legally);
- ids: a pop-up's id is new (not a region of the scenario, not an earlier pop-up, even a
  removed one, not a UAV point's name); ``remove`` names a region present at its ``at_s``
  (not unknown, not one popping up later, not one already removed);
- at most :data:`MAX_EVENTS` events; the scenario's and the pop-ups' regions together within
  the scenario's limits (:data:`~planning.world.scenario.MAX_REGIONS` regions,
  :data:`~planning.world.scenario.MAX_TOTAL_VERTICES` vertices).

Events at the same ``at_s`` apply in file order (the schedule's sort is stable).
:func:`scenarios.drawn_events.random_events` draws schedules that keep every rule, for studies.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from planning.world.geometry import (
    EdgePairBudget,
    TooIntricateError,
    distance_to_polygon,
    point_in_polygon,
    polygons_overlap,
)
from planning.world.scenario import (
    EDGE_PAIRS_PER_VERTEX,
    MAX_REGIONS,
    MAX_TOTAL_VERTICES,
    Region,
    Scenario,
    ScenarioError,
)

__all__ = [
    "MAX_EVENTS",
    "Event",
    "EventChecker",
    "EventSchedule",
    "event_lines",
    "load_events",
    "scenario_events",
    "schedule_problems",
]

#: Events in one document: far above a study's handful, low enough that the checks (each
#: pop-up against the regions present at its time) stay well under a second.
MAX_EVENTS = 1_000

_KINDS = ("desired", "forbidden")
_ENTRY_KEYS = ("add", "at_s", "remove")
_REGION_KEYS = ("id", "polygon")
# Keys every scenario document has (and no events document): a mapping with one of them is
# a scenario whose ``events:`` key is read; any other mapping is an events document.
_SCENARIO_KEYS = frozenset({"roi", "regions", "uavs"})
_MISSING = object()
_ENTRY = re.compile(r"events\[(\d+)\]")


# --------------------------------------------------------------------------- the records


@dataclass(frozen=True, eq=False)
class Event:
    """One event: a region pops up (``add``) or goes away (``remove``) at ``at_s``.

    Parameters
    ----------
    at_s : float
        Mission time the planner learns of the event, s (>= 0, finite).
    kind : {"add", "remove"}
        What happens.
    id : str
        The region's id: the new region's, or the one removed.
    region_kind : {"desired", "forbidden"}, optional
        The new region's kind (``add`` only).
    polygon : numpy.ndarray, optional
        The new region's ``(k, 2)`` outline in (east, north) ft (``add`` only), kept
        read-only as :class:`~planning.world.scenario.Region` keeps it.
    index : int, optional
        The entry's place in its ``events:`` list (error messages and summaries name it).

    Raises
    ------
    ScenarioError
        With every problem of the event on its own (paths relative to the entry:
        ``at_s: ...``, ``add.forbidden.polygon: ...``); the rules against the scenario are
        :func:`schedule_problems`'.
    """

    at_s: float
    kind: Literal["add", "remove"]
    id: str
    region_kind: Literal["desired", "forbidden"] | None = None
    polygon: np.ndarray | None = None
    index: int | None = field(default=None, compare=False)

    def __post_init__(self):
        problems: list[str] = []
        at = self.at_s
        if isinstance(at, bool) or not isinstance(at, int | float):
            problems.append(f"at_s: expected a number of seconds, got {at!r}")
        elif not (math.isfinite(at) and at >= 0):
            problems.append(f"at_s: must be a finite number of seconds >= 0, got {at:g}")
        else:
            object.__setattr__(self, "at_s", float(at))
        if self.kind == "add":
            self._check_add(problems)
        elif self.kind == "remove":
            if self.region_kind is not None or self.polygon is not None:
                problems.append("remove: takes only the id of the region to remove")
            if not isinstance(self.id, str) or not self.id:
                problems.append(f"remove: expected the id of a region, got {self.id!r}")
            object.__setattr__(self, "_region", None)
        else:
            problems.append(f"kind: must be add or remove, got {self.kind!r}")
        if problems:
            raise ScenarioError(problems)

    def _check_add(self, problems: list[str]) -> None:
        kind = self.region_kind
        if kind not in _KINDS:
            problems.append(f"add: the region's kind must be desired or forbidden, got {kind!r}")
            return
        if not isinstance(self.id, str):
            problems.append(f"add.{kind}.id: expected a string, got {self.id!r}")
            return
        if self.polygon is None:
            problems.append(f"add.{kind}.polygon: required")
            return
        try:
            region = Region(self.id, np.asarray(self.polygon, dtype=np.float64).reshape(-1, 2))
        except ScenarioError as exc:
            problems.extend(exc.prefixed(f"add.{kind}"))
            return
        except ValueError:  # not a list of pairs
            problems.append(f"add.{kind}.polygon: expected a list of [east, north] number pairs")
            return
        object.__setattr__(self, "polygon", region.polygon)
        object.__setattr__(self, "_region", region)

    @property
    def region(self) -> Region | None:
        """The region an ``add`` brings (``None`` for a ``remove``)."""
        return self._region

    @property
    def where(self) -> str:
        """``events[i]`` (the entry's place in its list), or ``event`` if it has none."""
        return "event" if self.index is None else f"events[{self.index}]"

    def __eq__(self, other):
        if not isinstance(other, Event):
            return NotImplemented
        same_polygon = (self.polygon is None and other.polygon is None) or (
            self.polygon is not None and other.polygon is not None
            and np.array_equal(self.polygon, other.polygon))
        return (self.at_s, self.kind, self.id, self.region_kind) == (
            other.at_s, other.kind, other.id, other.region_kind) and same_polygon

    __hash__ = None

    def to_dict(self) -> dict:
        """The entry as an events document writes it."""
        if self.kind == "remove":
            return {"at_s": _plain_number(self.at_s), "remove": self.id}
        return {"at_s": _plain_number(self.at_s), "add": {self.region_kind: {
            "id": self.id, "polygon": [[_plain_number(v) for v in p] for p in self.polygon]}}}

    def summary(self, scenario: Scenario | None = None) -> str:
        """One line: when, what, which region (its size and centre for a pop-up)."""
        head = f"{self.where:11s} at {self.at_s:7.1f} s  "
        if self.kind == "add":
            r = self.region
            return (f"{head}add {self.region_kind} {self.id}: {len(r.polygon)} vertices, "
                    f"{r.area_ft2 / 1e6:.2f} million ft², centre ({r.center[0]:.0f}, "
                    f"{r.center[1]:.0f})")
        origin = ""
        if scenario is not None:
            for kind, i, r in scenario.regions.all():
                if r.id == self.id:
                    origin = f" ({kind}, regions.{kind}[{i}])"
                    break
            else:
                origin = " (a pop-up)"
        return f"{head}remove {self.id}{origin}"


@dataclass(frozen=True)
class EventSchedule:
    """The events of a mission in the order they happen: by ``at_s``, file order on ties.

    Built by :func:`load_events` or :func:`random_events` (validated against a scenario);
    constructing one directly only sorts the events.
    """

    events: tuple[Event, ...] = ()

    def __post_init__(self):
        events = tuple(self.events)
        for e in events:
            if not isinstance(e, Event):
                raise TypeError(f"an EventSchedule holds Event records, got {type(e).__name__}")
        object.__setattr__(self, "events", tuple(sorted(events, key=lambda e: e.at_s)))

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events)

    def __getitem__(self, i: int) -> Event:
        return self.events[i]

    @property
    def times_s(self) -> tuple[float, ...]:
        """The distinct event times, ascending: when the planner re-plans."""
        return tuple(sorted({e.at_s for e in self.events}))

    def until(self, at_s: float) -> EventSchedule:
        """The events known at ``at_s`` (``e.at_s <= at_s``)."""
        return EventSchedule(tuple(e for e in self.events if e.at_s <= at_s))

    def regions_at(self, scenario: Scenario, at_s: float
                   ) -> tuple[tuple[Region, ...], tuple[Region, ...]]:
        """``(desired, forbidden)`` present at ``at_s``: after every event with ``e.at_s <= at_s``.

        The scenario's regions in file order, less the removed ones, then the pop-ups in the
        order they appeared. Assumes a schedule valid for ``scenario``.
        """
        present = {kind: {r.id: r for r in getattr(scenario.regions, kind)} for kind in _KINDS}
        for e in self.until(at_s):
            if e.kind == "add":
                present[e.region_kind][e.id] = e.region
            else:
                for regions in present.values():
                    regions.pop(e.id, None)
        return tuple(present["desired"].values()), tuple(present["forbidden"].values())

    def to_dict(self) -> dict:
        """The schedule as an events document (``yaml.safe_dump`` writes it as a file)."""
        return {"events": [e.to_dict() for e in self.events]}

    def summary_lines(self, scenario: Scenario | None = None) -> list[str]:
        """One line per event, in the order they happen."""
        return [e.summary(scenario) for e in self.events]


# --------------------------------------------------------------------------- reading


def load_events(source, scenario: Scenario) -> EventSchedule:
    """Read and validate the events of ``scenario``'s mission.

    Parameters
    ----------
    source : str, pathlib.Path, mapping or list
        An events YAML file; a scenario YAML file (its optional ``events:`` key is read,
        absent: no events); the same data as a mapping (an events document or a scenario
        document); or the ``events:`` list itself.
    scenario : Scenario
        The valid scenario the events happen in.

    Returns
    -------
    EventSchedule
        The events by ``at_s`` (file order on ties), each knowing its entry (``index``).

    Raises
    ------
    ScenarioError
        With every problem found, each naming its entry (``events[2].remove: ...``); a file
        that cannot be read, is too large or is not plain YAML is refused at once.
    """
    if isinstance(source, str | Path):
        from scenarios.yaml_guard import read_bounded

        return _from_text(read_bounded(Path(source)), scenario)
    return _from_document(source, scenario)


def scenario_events(scenario: Scenario) -> EventSchedule:
    """The events of a scenario file's own ``events:`` key (empty without one).

    The loaded :class:`~planning.world.scenario.Scenario` does not keep them (its dataclass
    is unchanged); they are read again from ``scenario.source_path``, which must still hold
    the bytes the scenario was loaded from (``scenario.sha256``).

    Raises
    ------
    ScenarioError
        If the file changed since, or its events are invalid.
    """
    if scenario.source_path is None:
        return EventSchedule()
    from scenarios.yaml_guard import read_bounded

    path = Path(scenario.source_path)
    raw = read_bounded(path)
    if scenario.sha256 is not None and hashlib.sha256(raw).hexdigest() != scenario.sha256:
        raise ScenarioError([f"{path}: changed since the scenario was loaded; load it again"])
    return _from_text(raw, scenario)


def event_lines(scenario: Scenario, events_path: str | Path | None = None) -> list[str]:
    """``uavplan validate``'s lines on the events: a count, then one line per event.

    The events of ``events_path``, else those of the scenario's own ``events:`` key; no
    lines for a scenario without events and no file.

    Raises
    ------
    ScenarioError
        With every problem of the events.
    """
    own = scenario_events(scenario)
    if events_path is None:
        schedule, source = own, "the scenario's events: key"
    else:
        schedule, source = load_events(events_path, scenario), str(events_path)
        if len(own):
            source += f" (the scenario's own {len(own)} are not used with --events)"
    if events_path is None and not len(schedule):
        return []
    n = len(schedule)
    lines = [f"events    {n} event{'s' if n != 1 else ''} from {source}"]
    return lines + ["  " + line for line in schedule.summary_lines(scenario)]


def schedule_problems(events: Sequence[Event], scenario: Scenario) -> list[str]:
    """Every problem of valid-on-their-own ``events`` against ``scenario`` (empty if none).

    The rules of the module docstring that need the scenario and the other events: times
    against the missions, ids, regions present at each time, start and final points, limits.
    Each problem names its entry (``events[i]``, ``i`` the event's ``index`` or else its place
    in ``events``).
    """
    listed = [e if e.index is not None else dataclasses.replace(e, index=i)
              for i, e in enumerate(events)]
    checker = EventChecker(scenario)
    return _by_entry(checker.run(EventSchedule(tuple(listed)).events, uncertain=set()))


def _from_text(raw: bytes, scenario: Scenario) -> EventSchedule:
    from scenarios.yaml_guard import safe_load

    return _from_document(safe_load(raw.decode("utf-8", errors="replace")), scenario)


def _from_document(doc, scenario: Scenario) -> EventSchedule:
    problems: list[str] = []
    entries = _events_value(doc, problems)
    if problems:
        raise ScenarioError(problems)
    schedule, problems = _parse_events(entries, scenario)
    if problems:
        raise ScenarioError(problems)
    return schedule


def _events_value(doc, problems: list[str]):
    """The ``events`` list of an events or scenario document (``[]`` if a scenario has none)."""
    if isinstance(doc, list | tuple):
        return list(doc)
    if not isinstance(doc, Mapping):
        problems.append(f"(top level): expected a mapping with an events list, got {_kind(doc)}")
        return None
    if _SCENARIO_KEYS & set(doc):  # a scenario: only its events key is ours
        return doc.get("events") or []
    for key in doc:
        if key not in ("events", "version"):
            problems.append(f"{key}: unknown key (expected events, and optionally version)")
    version = doc.get("version", 1)
    if type(version) is not int or version != 1:
        problems.append(f"version: unsupported version {version!r} (only 1)")
    if "events" not in doc:
        problems.append("events: required (a list of {at_s, add: ...} or {at_s, remove: ID})")
    return doc.get("events")


def scenario_event_problems(entries, scenario: Scenario) -> list[str]:
    """The problems of a scenario document's ``events:`` value (for :mod:`scenarios.loader`)."""
    if entries is None:
        return []
    return _parse_events(entries, scenario)[1]


def _parse_events(entries, scenario: Scenario) -> tuple[EventSchedule, list[str]]:
    """Build every entry, then check them together against the scenario."""
    problems: list[str] = []
    if not isinstance(entries, list | tuple):
        return EventSchedule(), [f"events: expected a list of events, got {_kind(entries)}"]
    if len(entries) > MAX_EVENTS:
        return EventSchedule(), [f"events: {len(entries):,} events, more than the limit of "
                                 f"{MAX_EVENTS:,}"]
    built: list[Event] = []
    uncertain: set[str] = set()  # ids of entries that failed: no cascade of "unknown id"
    for i, raw in enumerate(entries):
        event, ident = _parse_entry(raw, i, problems)
        if event is not None:
            built.append(event)
        elif ident is not None:
            uncertain.add(ident)
    schedule = EventSchedule(tuple(built))
    problems += EventChecker(scenario).run(schedule.events, uncertain)
    return schedule, _by_entry(problems)


def _by_entry(problems: list[str]) -> list[str]:
    """The problems in the order of their entries (``events[i]``), the others last."""
    def entry(problem: str) -> int:
        m = _ENTRY.match(problem)
        return int(m.group(1)) if m else MAX_EVENTS + 1

    return sorted(problems, key=entry)  # stable: an entry's problems keep their order


def _parse_entry(raw, i: int, problems: list[str]) -> tuple[Event | None, str | None]:
    """``(event, None)``, or ``(None, its id if readable)`` with its problems appended."""
    path = f"events[{i}]"
    if not isinstance(raw, Mapping):
        problems.append(f"{path}: expected a mapping {{at_s, add: ...}} or {{at_s, remove: ID}}, "
                        f"got {_kind(raw)}")
        return None, None
    local: list[str] = []
    for key in raw:
        if key not in _ENTRY_KEYS:
            local.append(f"{path}.{key}: unknown key (expected one of {', '.join(_ENTRY_KEYS)})")
    at = raw.get("at_s", _MISSING)
    if at is _MISSING or at is None:
        local.append(f"{path}.at_s: required (the mission time of the event, s)")
    elif isinstance(at, bool) or not isinstance(at, int | float):
        local.append(f"{path}.at_s: expected a number of seconds, got {_kind(at)}")
    has_add, has_remove = "add" in raw, "remove" in raw
    fields: dict = {}
    ident = None
    if has_add and has_remove:
        local.append(f"{path}: both add and remove (one event adds or removes one region)")
    elif not (has_add or has_remove):
        local.append(f"{path}: needs add (a region) or remove (an id)")
    elif has_remove:
        ident = _ident(raw["remove"])
        if ident is None:
            local.append(f"{path}.remove: expected the id of a region, got {_kind(raw['remove'])}")
        fields = {"kind": "remove", "id": ident}
    else:
        fields = _parse_add(raw["add"], f"{path}.add", local)
        ident = fields.get("id")
    if local:
        problems.extend(local)
        return None, ident
    try:
        return Event(at_s=at, index=i, **fields), None
    except ScenarioError as exc:
        problems.extend(exc.prefixed(path))
        return None, ident


def _parse_add(value, path: str, local: list[str]) -> dict:
    if not isinstance(value, Mapping):
        local.append(f"{path}: expected a mapping {{desired: {{id, polygon}}}} or "
                     f"{{forbidden: {{id, polygon}}}}, got {_kind(value)}")
        return {}
    for key in value:
        if key not in _KINDS:
            local.append(f"{path}.{key}: unknown key (expected desired or forbidden)")
    kinds = [k for k in _KINDS if k in value]
    if len(kinds) == 2:
        local.append(f"{path}: both desired and forbidden (one region per event)")
        return {}
    if not kinds:
        local.append(f"{path}: needs desired or forbidden (the kind of the new region)")
        return {}
    kind = kinds[0]
    path = f"{path}.{kind}"
    region = value[kind]
    if not isinstance(region, Mapping):
        local.append(f"{path}: expected a mapping {{id, polygon}}, got {_kind(region)}")
        return {}
    for key in region:
        if key not in _REGION_KEYS:
            local.append(f"{path}.{key}: unknown key (expected one of {', '.join(_REGION_KEYS)})")
    out: dict = {"kind": "add", "region_kind": kind}
    if "id" not in region:
        local.append(f"{path}.id: required")
    else:
        out["id"] = _ident(region["id"])
        if out["id"] is None:
            local.append(f"{path}.id: expected a string, got {_kind(region['id'])}")
    if "polygon" not in region:
        local.append(f"{path}.polygon: required")
    else:
        polygon = _polygon(region["polygon"])
        if polygon is None:
            local.append(f"{path}.polygon: expected a list of [east, north] number pairs")
        out["polygon"] = polygon
    return out


def _ident(value) -> str | None:
    """A region id as the scenario loader reads one (a string, or an integer made one)."""
    if isinstance(value, bool) or not isinstance(value, str | int):
        return None
    return str(value)


def _polygon(value) -> np.ndarray | None:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or not all(
        isinstance(v, list | tuple) and len(v) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        for v in value
    ):
        return None
    return np.asarray(value, dtype=np.float64).reshape(-1, 2)


# --------------------------------------------------------------------------- the rules


class EventChecker:
    """The rules that need the scenario and the other events, walked in time order."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.points = [(f"uavs[{i}].{end}", getattr(u, end)[:2])
                       for i, u in enumerate(scenario.uavs) for end in ("start", "final")]
        self.point_names = {f"{u.id}.{end}": f"uavs[{i}].{end}"
                            for i, u in enumerate(scenario.uavs) for end in ("start", "final")}

    def run(self, events: Sequence[Event], uncertain: set[str]) -> list[str]:
        """Every problem of ``events`` (time-ordered) against the scenario.

        ``uncertain`` are ids whose own entry was invalid (not reported again as unknown).
        """
        sc = self.scenario
        problems: list[str] = []
        longest = max(sc.uavs, key=lambda u: u.mission_time_s)
        # id -> where it was defined; id -> (kind, region) present now; id -> (at_s, where)
        defined = {r.id: f"regions.{kind}[{i}]" for kind, i, r in sc.regions.all()}
        present = {r.id: (kind, r, _box(r)) for kind, _, r in sc.regions.all()}
        removed: dict[str, tuple[float, str]] = {}
        first_add = {}
        for e in events:
            if e.kind == "add":
                first_add.setdefault(e.id, e)
        n_regions = len(present)
        vertices = sum(len(r.polygon) for _, r, _ in present.values())
        budget = EdgePairBudget(EDGE_PAIRS_PER_VERTEX * (vertices + sum(
            len(e.polygon) for e in events if e.kind == "add")))
        for e in events:
            path = e.where
            if e.at_s >= longest.mission_time_s:
                problems.append(
                    f"{path}.at_s: {e.at_s:g} s is at or after the end of every UAV's mission "
                    f"(the longest, {longest.id}'s, ends at {longest.mission_time_s:g} s)")
            if e.kind == "remove":
                self._remove(e, present, removed, first_add, uncertain, problems)
                continue
            where = f"{path}.add.{e.region_kind}"
            if e.id in defined:
                problems.append(f"{where}.id: duplicate id {e.id!r} (also {defined[e.id]})")
            elif e.id in self.point_names:
                problems.append(f"{where}.id: id {e.id!r} is also the name of "
                                f"{self.point_names[e.id]}")
            n_regions += 1
            vertices += len(e.polygon)
            problems += self._geometry(e, where, present, budget)
            if e.id not in defined:
                defined[e.id] = f"{path}, at {e.at_s:g} s"
                present[e.id] = (e.region_kind, e.region, _box(e.region))
        added = n_regions - len(sc.regions.all())
        if n_regions > MAX_REGIONS:
            problems.append(f"events: {added:,} pop-up regions bring the regions to "
                            f"{n_regions:,}, more than the limit of {MAX_REGIONS:,}")
        if vertices > MAX_TOTAL_VERTICES:
            problems.append(f"events: the pop-up regions bring the regions to {vertices:,} "
                            f"vertices, more than the limit of {MAX_TOTAL_VERTICES:,}")
        return problems

    @staticmethod
    def _remove(e: Event, present, removed, first_add, uncertain, problems) -> None:
        path = f"{e.where}.remove"
        if e.id in present:
            del present[e.id]
            removed[e.id] = (e.at_s, e.where)
        elif e.id in removed:
            t, where = removed[e.id]
            problems.append(f"{path}: {e.id!r} is already removed at {e.at_s:g} s "
                            f"({where}, at {t:g} s)")
        elif e.id in uncertain:
            pass  # its entry is invalid and already reported
        elif e.id in first_add and first_add[e.id].at_s >= e.at_s:  # later in the file on a tie
            later = first_add[e.id]
            problems.append(f"{path}: {e.id!r} does not exist yet at {e.at_s:g} s (it pops up "
                            f"at {later.at_s:g} s, {later.where})")
        else:
            problems.append(f"{path}: unknown id {e.id!r} (no region of the scenario or of an "
                            f"earlier event has it)")

    def _geometry(self, e: Event, where: str, present, budget: EdgePairBudget) -> list[str]:
        sc = self.scenario
        out: list[str] = []
        poly, region = e.polygon, e.region
        width, height = sc.roi.width_ft, sc.roi.height_ft
        outside = np.flatnonzero((poly[:, 0] < 0) | (poly[:, 0] > width)
                                 | (poly[:, 1] < 0) | (poly[:, 1] > height))
        if outside.size:
            out.append(f"{where}.polygon: vertex {outside[0]} ({poly[outside[0], 0]:g}, "
                       f"{poly[outside[0], 1]:g}) outside the ROI [0, {width:g}] x "
                       f"[0, {height:g}]")
        box = _box(region)
        for other_id, (kind, other, obox) in present.items():
            if box[0] > obox[2] or box[1] > obox[3] or obox[0] > box[2] or obox[1] > box[3]:
                continue
            try:
                overlap = polygons_overlap(poly, other.polygon, budget=budget)
            except TooIntricateError as exc:
                out.append(f"{where}.polygon: too intricate to check for overlaps ({exc}); "
                           "simplify it")
                break
            if overlap:
                out.append(f"{where}.polygon: overlaps {kind} region {other_id}, present at "
                           f"{e.at_s:g} s")
                continue
            if e.region_kind == "desired" and kind == "forbidden" \
                    and point_in_polygon(region.center, other.polygon):
                out.append(f"{where}.polygon: centre ({region.center[0]:.0f}, "
                           f"{region.center[1]:.0f}) lies inside forbidden region {other_id}")
            if e.region_kind == "forbidden" and kind == "desired" \
                    and point_in_polygon(other.center, poly):
                out.append(f"{where}.polygon: holds the centre of desired region {other_id}")
        held = [name for name, pt in self.points if point_in_polygon(pt, poly)]
        if held:
            why = ("the mission could not begin or end legally" if e.region_kind == "forbidden"
                   else "start and final points lie outside every region")
            out.append(f"{where}.polygon: covers {_names(held, self.points)} ({why})")
        margin = sc.regions.fr_margin_ft
        if e.region_kind == "forbidden" and margin > 0:
            near = [(name, distance_to_polygon(pt, poly)) for name, pt in self.points
                    if name not in held]
            near = [(name, d) for name, d in near if d < margin]
            if near:
                d = min(d for _, d in near)
                out.append(f"{where}.polygon: {d:.0f} ft from "
                           f"{_names([n for n, _ in near], self.points)}, inside the FR margin "
                           f"(regions.fr_margin_ft = {margin:g} ft)")
        return out


def _box(region: Region) -> tuple[float, float, float, float]:
    """``(east_lo, north_lo, east_hi, north_hi)`` of a region."""
    lo, hi = region.polygon.min(axis=0), region.polygon.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _names(names: list[str], points: list[tuple[str, tuple]]) -> str:
    """``uavs[0].start, uavs[1].start (0, 0)``: the points, grouped by where they are."""
    at = dict(points)
    groups: dict[tuple[float, float], list[str]] = {}
    for name in names:
        groups.setdefault(tuple(at[name]), []).append(name)
    return "; ".join(f"{', '.join(g)} ({p[0]:g}, {p[1]:g})" for p, g in groups.items())


def _kind(value) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, str):
        return f"the string {value!r}"
    return repr(value)


def _plain_number(x: float):
    return int(x) if float(x).is_integer() else float(x)
