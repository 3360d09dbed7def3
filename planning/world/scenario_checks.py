"""What every scenario component's checks share: the error, the size limits, the collector.

:class:`ScenarioError` carries *all* the problems of a component, each ``"path: message"``
with its path relative to the component (``width_ft: must be > 0``); the ``MAX_*`` limits
bound the sizes (checked before any expensive work, and by the loader on the YAML event
stream); ``_Problems`` collects a component's problems in its ``__post_init__`` (refusing NaN
and infinite numbers first) and raises them together; ``_yaml`` is the field metadata naming a
field's YAML key. The components themselves are in :mod:`planning.world.scenario_world`,
:mod:`planning.world.scenario_planner` and :mod:`planning.world.scenario`, which re-exports
the public names here.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = [
    "EDGE_PAIRS_PER_VERTEX",
    "MAX_MISSION_TIME_S",
    "MAX_POLYGON_VERTICES",
    "MAX_REGIONS",
    "MAX_ROI_CELLS",
    "MAX_TOTAL_VERTICES",
    "MAX_UAVS",
    "ScenarioError",
]


# --------------------------------------------------------------------------- size limits
# Far above any real scenario, low enough that validation stays fast and a run fits in memory.
# The loader also enforces the counts on the YAML event stream, before anything is built.

#: Vertices of one region polygon. The paper's have 5-10; an outline traced from a map at
#: survey resolution has hundreds to a few thousand.
MAX_POLYGON_VERTICES = 10_000
#: Vertices of all regions together: bounds parsing (about 1 s for 100,000 here) and the
#: overlap checks, and keeps the FR edges the distances and operators scan manageable.
MAX_TOTAL_VERTICES = 100_000
#: Desired plus forbidden regions. The overlap check visits every pair whose bounding boxes
#: meet and the mTSP assigns every DR; the paper has 27.
MAX_REGIONS = 500
#: UAVs: each gets ``planner.islands.per_uav`` Ray actors; the paper flies 3.
MAX_UAVS = 100
#: ROI cells. The planner keeps 28 bytes a cell (:mod:`planning.world.arrays`: heights and FR
#: penalty float64, DR and FR labels and the DR-cell index int32) plus about as much again
#: while building them, and diamond-square works on the next ``(2**n + 1)``-square grid: at
#: 16e6 cells (4000 x 4000) that is about 1.2 GB at peak. The paper's ROIs have 1e6.
MAX_ROI_CELLS = 16_000_000
#: Mission time: one heading gene per second (§5.1) and every evaluation simulates all of it;
#: 24 h is 48 times the paper's 1800 s.
MAX_MISSION_TIME_S = 86_400.0
#: Candidate edge pairs per vertex the crossing checks may compare (a
#: :class:`~planning.world.geometry.EdgePairBudget`): a real outline needs a few, so this only
#: refuses contrived ones (thousands of long parallel edges), whose check would take minutes.
#: A polygon of up to 1,001 vertices fits whatever its shape.
EDGE_PAIRS_PER_VERTEX = 500


class ScenarioError(ValueError):
    """A scenario (or one of its components) is invalid.

    Parameters
    ----------
    problems : list of str
        Every problem found, each ``"path: message"``.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))

    def prefixed(self, prefix: str) -> list[str]:
        """The problems with ``prefix`` joined in front of each path."""
        return [_join(prefix, p) for p in self.problems]


def _join(prefix: str, problem: str) -> str:
    if not prefix:
        return problem
    return f"{prefix}{problem}" if problem.startswith("[") else f"{prefix}.{problem}"


class _Problems(list):
    """Collects problems during ``__post_init__`` and raises them together."""

    @classmethod
    def finite(cls, obj) -> _Problems:
        """Start collecting for component ``obj``, first refusing NaN and infinite numbers.

        Raises
        ------
        ScenarioError
            At once, naming every non-finite number in ``obj``'s own fields (later checks
            would only repeat them in other words).
        """
        problems = cls(_non_finite(obj))
        problems.raise_if_any()
        return problems

    def check(self, ok: bool, path: str, message: str) -> None:
        if not ok:
            self.append(f"{path}: {message}")

    def positive(self, obj, *names: str) -> None:
        for name in names:
            value = getattr(obj, name)
            self.check(math.isfinite(value) and value > 0, name, f"must be > 0, got {value}")

    def raise_if_any(self) -> None:
        if self:
            raise ScenarioError(list(self))


def _non_finite(obj) -> list[str]:
    """``"key: must be a finite number, got nan"`` for each NaN or infinity in ``obj``'s fields.

    Looks at float fields and tuples of floats (with the element index); ints are always
    finite, nested components check themselves. A field with metadata ``inf=True`` may be
    ``+inf`` (no limit).
    """
    problems = []
    for f in dataclasses.fields(obj):
        key = f.metadata.get("yaml", f.name)
        allow_inf = f.metadata.get("inf", False)
        for suffix, value in _floats(getattr(obj, f.name)):
            if math.isnan(value) or (math.isinf(value) and not (allow_inf and value > 0)):
                what = "a number (or .inf: no limit)" if allow_inf else "a finite number"
                problems.append(f"{key}{suffix}: must be {what}, got {value}")
    return problems


def _floats(value) -> list[tuple[str, float]]:
    if isinstance(value, float):
        return [("", value)]
    if isinstance(value, tuple):
        return [(f"[{i}]", v) for i, v in enumerate(value) if isinstance(v, float)]
    return []


def _yaml(name: str, **extra) -> dict:
    """Field metadata naming the YAML key when it differs from the attribute."""
    return {"yaml": name, **extra}
