"""The one operator table of every GA of the planner (SPEC §7: "registered in one table").

Every operator of the three GAs — the mTSP's (§5.3.4-5.3.7), the seed-path stage's (§5.4.3)
and the final stage's (§5.5) — is one :class:`OperatorSpec` row of :data:`OPERATORS`, listed
explicitly below: nothing registers itself as a side effect of being imported. A row names
its function by ``"module:attribute"`` and loads it on first use, so this module sits below
every stage (they all look operators up here) without importing any of them.

Operators have descriptive names; the paper's acronym is the alias (``push_from_fr`` /
``PFFR``), and :meth:`OperatorRegistry.get` resolves both. :attr:`OperatorSpec.label` is what
the ``operators`` table and ``planner.final.operators`` write (the acronym where the paper
has one), so the tables read as they always have.

Kinds and their signatures (one per kind):

``engine``
    ``op(parents: Sequence[Parent], problem, rng) -> list[numpy.ndarray]`` with ``arity``
    parents: the pipelines of :class:`planning.ga.engine.Operation` (seed stage, and the final
    stage's classical crossover and mutation);
``mtsp``
    ``op(chromosome, problem: MtspProblem, rng) -> chromosome`` (:mod:`planning.assignment`);
``proposed``
    ``op(genome, summary: FlightSummary, problem: FinalProblem, rng, **kw) -> genome``: the
    paper's proposed operators of the final stage, applied in :data:`PROPOSED_ORDER`;
``information``
    the same signature: the information operators (beyond the paper, SPEC §11).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

__all__ = [
    "CLASSICAL",
    "FINAL_KNOWN",
    "INFORMATION",
    "KINDS",
    "KIND_ENGINE",
    "KIND_INFORMATION",
    "KIND_MTSP",
    "KIND_PROPOSED",
    "OPERATORS",
    "PROPOSED_ORDER",
    "OperatorRegistry",
    "OperatorSpec",
]

KIND_ENGINE, KIND_MTSP = "engine", "mtsp"
KIND_PROPOSED, KIND_INFORMATION = "proposed", "information"
#: The kinds of operator (module docstring).
KINDS = (KIND_ENGINE, KIND_MTSP, KIND_PROPOSED, KIND_INFORMATION)


@dataclass(frozen=True)
class OperatorSpec:
    """One operator: its names, what it is, and where its function lives.

    Parameters
    ----------
    name : str
        Descriptive name (``push_from_fr``).
    kind : {"engine", "mtsp", "proposed", "information"}
        Which GA calls it, hence its signature (module docstring).
    target : str or callable
        The function, or ``"package.module:attribute"`` loaded on first use.
    arity : int
        Parents an ``engine`` operator takes (1 for the other kinds).
    alias : str, optional
        The paper's acronym (``PFFR``), or the short name the tables write.

    Raises
    ------
    ValueError
        If a name is empty, the kind unknown, ``arity < 1``, or a non-engine operator has
        ``arity != 1``.
    """

    name: str
    kind: str
    target: str | Callable = field(repr=False)
    arity: int = 1
    alias: str | None = None

    def __post_init__(self):
        if not self.name or (self.alias is not None and not self.alias):
            raise ValueError(f"operator {self.name!r}: names must not be empty")
        if self.kind not in KINDS:
            raise ValueError(f"operator {self.name!r}: kind must be one of {KINDS}, "
                             f"got {self.kind!r}")
        if self.arity < 1 or (self.kind != KIND_ENGINE and self.arity != 1):
            raise ValueError(f"operator {self.name!r}: arity must be >= 1 (1 unless it is an "
                             f"engine operator), got {self.arity}")

    @property
    def label(self) -> str:
        """What the tables write: the alias (the paper's acronym) if any, else the name."""
        return self.alias or self.name

    @property
    def func(self) -> Callable:
        """The operator function (imported on first use)."""
        if callable(self.target):
            return self.target
        module, _, attr = self.target.partition(":")
        func = getattr(importlib.import_module(module), attr)
        object.__setattr__(self, "target", func)
        return func


class OperatorRegistry:
    """Operators by name and alias (module docstring).

    Parameters
    ----------
    specs : iterable of OperatorSpec

    Raises
    ------
    ValueError
        If two operators share a name or an alias, or an alias is another's name.
    """

    def __init__(self, specs: Iterable[OperatorSpec] = ()):
        self._specs: dict[str, OperatorSpec] = {}
        self._keys: dict[str, OperatorSpec] = {}
        for spec in specs:
            self.register(spec)

    def register(self, spec: OperatorSpec) -> OperatorSpec:
        """Add ``spec`` explicitly; registering the same row again is a no-op.

        Raises
        ------
        ValueError
            If its name or alias is taken by another operator.
        """
        for key in {spec.name, spec.label}:
            old = self._keys.get(key)
            if old is not None and old != spec:
                raise ValueError(f"operator name {key!r} already registered by {old!r}")
        self._specs[spec.name] = spec
        self._keys[spec.name] = self._keys[spec.label] = spec
        return spec

    def get(self, key: str, kind: str | None = None) -> OperatorSpec:
        """The operator named or aliased ``key`` (of ``kind``, if given).

        Raises
        ------
        KeyError
            If there is none (the message lists the known ones).
        """
        spec = self._keys.get(key)
        if spec is None or (kind is not None and spec.kind != kind):
            raise KeyError(f"unknown operator {key!r}; known: "
                           f"{', '.join(self.keys(kind))}") from None
        return spec

    __getitem__ = get

    def __contains__(self, key: object) -> bool:
        return key in self._keys

    def __iter__(self) -> Iterator[OperatorSpec]:
        return iter(self._specs.values())

    def of_kind(self, *kinds: str) -> tuple[OperatorSpec, ...]:
        """The operators of ``kinds``, in the order they were registered."""
        return tuple(s for s in self._specs.values() if s.kind in kinds)

    def keys(self, kind: str | None = None) -> list[str]:
        """Every name and alias (of ``kind``), sorted."""
        return sorted(k for k, s in self._keys.items() if kind is None or s.kind == kind)

    def label(self, key: str) -> str:
        """The table name of the operator named or aliased ``key`` (:attr:`OperatorSpec.label`)."""
        return self.get(key).label


_FINAL = "planning.paths.final.operators"

#: The table: every operator of every GA of the planner, registered here and only here.
OPERATORS = OperatorRegistry((
    # mTSP (§5.3.4-5.3.7); the order is the default operator list of planner.mtsp
    OperatorSpec("change_dr_count", KIND_MTSP, "planning.assignment.operators:change_dr_count"),
    OperatorSpec("change_sequence", KIND_MTSP, "planning.assignment.operators:change_sequence"),
    OperatorSpec("swap_drs", KIND_MTSP, "planning.assignment.operators:swap_drs"),
    OperatorSpec("tsp_subpaths", KIND_MTSP, "planning.assignment.operators:tsp_subpaths"),
    # seed-path stage (§5.4.3)
    OperatorSpec("seed_crossover", KIND_ENGINE, "planning.paths.seed_path:seed_crossover", arity=2),
    OperatorSpec("seed_mutation", KIND_ENGINE, "planning.paths.seed_path:seed_mutation"),
    # final stage, classical (§5.5.7 l. 10)
    OperatorSpec("final_crossover", KIND_ENGINE, f"{_FINAL}.classical:final_crossover", arity=2,
                 alias="crossover"),
    OperatorSpec("final_mutation", KIND_ENGINE, f"{_FINAL}.classical:final_mutation",
                 alias="mutation"),
    # final stage, proposed (§5.5.2-5.5.6), in the order of the paper's pseudo-code
    OperatorSpec("push_from_fr", KIND_PROPOSED, f"{_FINAL}.push:pffr", alias="PFFR"),
    OperatorSpec("change_altitude", KIND_PROPOSED, f"{_FINAL}.altitude:calt", alias="CALT"),
    OperatorSpec("ascend_to_escape", KIND_PROPOSED, f"{_FINAL}.altitude:ates", alias="ATES"),
    OperatorSpec("steer_to_next_dr", KIND_PROPOSED, f"{_FINAL}.pull:srdr", alias="SRDR"),
    OperatorSpec("pull_to_dr", KIND_PROPOSED, f"{_FINAL}.pull:ptdr", alias="PTDR"),
    OperatorSpec("turn_to_next_dr", KIND_PROPOSED, f"{_FINAL}.pull:ptdr2", alias="PTDR2"),
    OperatorSpec("roam_in_dr", KIND_PROPOSED, f"{_FINAL}.sweep:ridr", alias="RIDR"),
    OperatorSpec("pull_to_final_point", KIND_PROPOSED, f"{_FINAL}.finish:ptfp", alias="PTFP"),
    # final stage, information (beyond the paper, SPEC §11)
    OperatorSpec("cut_loops", KIND_INFORMATION, f"{_FINAL}.replan:cut_loops"),
    OperatorSpec("sweep_new_area", KIND_INFORMATION, f"{_FINAL}.replan:sweep_new_area"),
    OperatorSpec("fly_fast", KIND_INFORMATION, f"{_FINAL}.replan:fly_fast"),
    OperatorSpec("descend_imaged", KIND_INFORMATION, f"{_FINAL}.replan:descend_imaged"),
))

#: Labels of the proposed operators in the paper's order (§5.5.7, lines 28-43).
PROPOSED_ORDER: tuple[str, ...] = tuple(s.label for s in OPERATORS.of_kind(KIND_PROPOSED))
#: Labels of the information operators (beyond the paper, SPEC §11).
INFORMATION: tuple[str, ...] = tuple(s.label for s in OPERATORS.of_kind(KIND_INFORMATION))
#: Labels of the final stage's classical operators, always in its operation list.
CLASSICAL: tuple[str, ...] = ("crossover", "mutation")
#: Every label ``planner.final.operators`` may hold (names and aliases resolve alike).
FINAL_KNOWN: tuple[str, ...] = PROPOSED_ORDER + INFORMATION + CLASSICAL
