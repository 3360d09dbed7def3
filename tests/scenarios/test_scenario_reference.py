"""docs/scenario.md lists every scenario key, with the code's defaults and limits.

The doc has one table per section under a heading ``### Section `path` ``; each row starts
with the backticked key, and its fourth column is the default: ``required`` or a backticked
YAML value. The scenario dataclasses are walked with :func:`dataclasses.fields` to build the
same ``section -> key`` map (``planner.final`` -> ``operator_repeats``, ``uavs[]`` ->
``mission_time_s``, YAML names such as ``view_angles_deg``).
"""

import dataclasses
import math
import re
import types
import typing
from pathlib import Path

import pytest
import yaml

from planning.world import scenario as model
from scenarios import yaml_guard

DOC = Path(__file__).resolve().parents[2] / "docs" / "scenario.md"
TOP = "(top level)"
# The dataclass has a default, but the loader insists on the key.
REQUIRED_BY_LOADER = {("", "version")}
REQUIRED = object()


def _cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def _parse_doc() -> tuple[dict[str, dict[str, list[str]]], dict[str, list[str]]]:
    """``({section: {key: cells}}, {constant: cells})`` from the doc's tables."""
    sections: dict[str, dict[str, list[str]]] = {}
    limits: dict[str, list[str]] = {}
    current: list[str] | None = None
    in_limits = False
    for line in DOC.read_text().splitlines():
        if line.startswith("#"):
            m = re.match(r"#+ Section (.+)$", line)
            current = None
            if m:
                names = re.findall(r"`([^`]+)`", m.group(1))
                current = ["" if n == TOP else n for n in names]
            in_limits = line.startswith("## Input limits")
            continue
        if not line.startswith("|"):
            continue
        cells = _cells(line)
        key = re.fullmatch(r"`([^`]+)`", cells[0])
        if key is None:  # header or separator row
            continue
        if current is not None:
            for section in current:
                assert key.group(1) not in sections.setdefault(section, {}), (section, key)
                sections[section][key.group(1)] = cells
        elif in_limits:
            limits[key.group(1)] = cells
    return sections, limits


SECTIONS, LIMITS = _parse_doc()


def _optional_dataclass(hint):
    """The dataclass of an optional section (``Origin | None``), else ``None``."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) in (typing.Union, types.UnionType) and len(args) == 1 \
            and dataclasses.is_dataclass(args[0]):
        return args[0]
    return None


def _walk(cls, path: str = "") -> list[tuple[str, str, dataclasses.Field, object]]:
    """``(section, yaml_key, field, hint)`` for every YAML field under ``cls``, depth first."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        key = f.metadata.get("yaml", f.name)
        hint = hints[f.name]
        out.append((path, key, f, hint))
        child = f"{path}.{key}" if path else key
        args = typing.get_args(hint)
        if dataclasses.is_dataclass(hint):
            out += _walk(hint, child)
        elif _optional_dataclass(hint) is not None:  # an optional section (origin)
            out += _walk(_optional_dataclass(hint), child)
        elif typing.get_origin(hint) is tuple and len(args) == 2 and args[1] is Ellipsis:
            if dataclasses.is_dataclass(args[0]):
                out += _walk(args[0], child + "[]")
    return out


FIELDS = _walk(model.Scenario)
FIELD_IDS = [f"{s}.{k}" if s else k for s, k, _, _ in FIELDS]


def _doc_default(cells: list[str]):
    cell = cells[3]
    if "required" in cell:
        return REQUIRED
    m = re.search(r"`([^`]+)`", cell)
    return yaml.safe_load(m.group(1)) if m else cell


def _yaml_default(f: dataclasses.Field):
    """The field's default as the YAML file would spell it."""
    value = f.default
    if "scale" in f.metadata:
        scale = f.metadata["scale"]
        value = [v / scale for v in value] if isinstance(value, tuple) else value / scale
    if value is None and "none" in f.metadata:
        value = f.metadata["none"]
    return list(value) if isinstance(value, tuple) else value


def _same(a, b) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool | str):
        return a == b or math.isclose(a, b, rel_tol=1e-12)
    return a == b


def test_doc_parsed():
    assert "" in SECTIONS and "planner.final" in SECTIONS and "uavs[]" in SECTIONS


def test_every_section_has_a_table():
    sections = {""} | {
        f"{s}.{k}" if s else k
        for s, k, _, hint in FIELDS
        if dataclasses.is_dataclass(hint) or _optional_dataclass(hint) is not None
    } | {s for s, _, _, _ in FIELDS}
    assert sections <= set(SECTIONS), sorted(sections - set(SECTIONS))


@pytest.mark.parametrize(("section", "key", "f", "hint"), FIELDS, ids=FIELD_IDS)
def test_field_documented_with_its_default(section, key, f, hint):
    assert key in SECTIONS.get(section, {}), f"{section or TOP}: `{key}` missing from the doc"
    doc = _doc_default(SECTIONS[section][key])
    has_default = f.default is not dataclasses.MISSING
    if not has_default or (section, key) in REQUIRED_BY_LOADER:
        assert doc is REQUIRED, (section, key, doc)
    elif dataclasses.is_dataclass(hint):
        assert isinstance(doc, str), (section, key, doc)  # prose: "all defaults"
    elif f.default is None and "none" not in f.metadata:
        assert isinstance(doc, str) and "none" in doc.lower(), (section, key, doc)
    else:
        assert _same(doc, _yaml_default(f)), (section, key, doc, _yaml_default(f))


def test_doc_lists_no_unknown_keys():
    known = {(s, k) for s, k, _, _ in FIELDS}
    stale = [(s, k) for s, rows in SECTIONS.items() for k in rows if (s, k) not in known]
    assert not stale, stale


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [
        ("roi", "cell_ft", model.Roi.__dataclass_fields__["cell_ft"].default),
        ("terrain", "roughness", model.TerrainSpec().roughness),
        ("planner.final", "population", model.FinalSettings().population),
        ("planner.islands", "migration_interval", model.IslandSettings().migration_interval),
        ("uavs[]", "max_drs", model.Uav.__dataclass_fields__["max_drs"].default),
    ],
)
def test_some_numeric_defaults(section, key, value):
    doc = _doc_default(SECTIONS[section][key])
    assert isinstance(doc, int | float) and doc == value


def test_input_limits_match_the_code():
    public = {n for n in model.__all__ if n.startswith(("MAX_", "EDGE_"))} | {"MAX_FILE_BYTES"}
    assert public <= set(LIMITS), sorted(public - set(LIMITS))
    for name, cells in LIMITS.items():
        owner = model if hasattr(model, name) else yaml_guard
        value = yaml.safe_load(cells[1].strip("`"))
        assert value == getattr(owner, name), (name, value)
