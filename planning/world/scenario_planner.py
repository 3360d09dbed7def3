"""The scenario's planner settings (SPEC §3): the GA stages, islands, weights and survey.

One frozen dataclass per section of ``planner:``, each checking its own invariants in
``__post_init__`` (:mod:`planning.world.scenario_checks`); :class:`PlannerSettings` holds them
all and checks the counts that one section sets against another. Re-exported by
:mod:`planning.world.scenario`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from planning.world.scenario_checks import _Problems

__all__ = [
    "FinalSettings",
    "IslandSettings",
    "MtspSettings",
    "PlannerSettings",
    "SeedPathSettings",
    "SurveySettings",
    "WeightSettings",
]


def _check_fraction(p: _Problems, obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        p.check(0.0 <= v <= 1.0, name, f"must be in [0, 1], got {v}")


def _check_ge(p: _Problems, obj, minimum: int, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        p.check(v >= minimum, name, f"must be >= {minimum}, got {v}")


@dataclass(frozen=True)
class MtspSettings:
    """mTSP GA settings (§5.3.2–5.3.7); ``turn_weight`` is alpha of eq. 7.

    Raises
    ------
    ScenarioError
        If a count is too small or ``turn_weight`` is negative.
    """

    population: int = 100
    max_generations: int = 2000
    same_result_limit: int = 200
    turn_weight: float = 0.1

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 4, "population")
        _check_ge(p, self, 1, "max_generations", "same_result_limit")
        p.check(self.turn_weight >= 0, "turn_weight", f"must be >= 0, got {self.turn_weight}")
        p.raise_if_any()


@dataclass(frozen=True)
class SeedPathSettings:
    """Seed-path GA settings (§5.4).

    Raises
    ------
    ScenarioError
        If counts are too small, ``elites >= population`` or the rate is not a fraction.
    """

    population: int = 50
    elites: int = 3
    mutation_rate: float = 0.05
    max_generations: int = 100
    same_result_limit: int = 15

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 2, "population")
        _check_ge(p, self, 0, "elites")
        _check_ge(p, self, 1, "max_generations", "same_result_limit")
        p.check(
            self.elites < self.population,
            "elites",
            f"must be < population ({self.population}), got {self.elites}",
        )
        _check_fraction(p, self, "mutation_rate")
        p.raise_if_any()


@dataclass(frozen=True)
class FinalSettings:
    """Final GA settings (§5.5, SPEC §7).

    ``operators`` names the proposed operators the "proposed" operation applies (PFFR, CALT,
    ATES, SRDR, PTDR, PTDR2, RIDR, PTFP; any order, applied in the pseudo-code's) and the
    information operators of the "information" operation (cut_loops, sweep_new_area,
    fly_fast, descend_imaged; beyond the paper, SPEC §11). Classical crossover and mutation
    are always in the operation list (§5.5.7 line 10); their names may be listed too. An
    empty list means classical operators only. Names are checked against the operator table
    when the scenario is loaded (:mod:`scenarios.validate`). ``team_aware`` (beyond the
    paper, SPEC §11): each UAV's information counts only what it adds to the team map of the
    other UAVs' best plans, refreshed every epoch (the UAVs' epochs then run in step).
    ``route_evaluations`` (beyond the paper, SPEC §15): candidates each UAV's route search
    flies before the GA (:mod:`planning.paths.route_search`; 0: none).

    Raises
    ------
    ScenarioError
        If counts are too small, ``elites >= population`` or an operator is named twice.
    """

    population: int = 50
    elites: int = 3
    mutation_rate: float = 0.05
    max_generations: int = 200
    same_result_limit: int = 20
    operator_repeats: int = 3
    team_aware: bool = True
    route_evaluations: int = 300
    operators: tuple[str, ...] = (
        "PFFR",
        "CALT",
        "ATES",
        "SRDR",
        "PTDR",
        "PTDR2",
        "RIDR",
        "PTFP",
        "cut_loops",
        "sweep_new_area",
        "fly_fast",
        "descend_imaged",
        "crossover",
        "mutation",
    )

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 2, "population")
        _check_ge(p, self, 0, "elites")
        _check_ge(p, self, 1, "max_generations", "same_result_limit", "operator_repeats")
        _check_ge(p, self, 0, "route_evaluations")
        p.check(
            self.elites < self.population,
            "elites",
            f"must be < population ({self.population}), got {self.elites}",
        )
        _check_fraction(p, self, "mutation_rate")
        p.check(len(set(self.operators)) == len(self.operators), "operators",
                "names an operator twice")
        p.raise_if_any()


@dataclass(frozen=True)
class IslandSettings:
    """Island model (SPEC §8): islands per UAV, migration every epoch, topology.

    Raises
    ------
    ScenarioError
        If counts are too small or the topology is unknown.
    """

    per_uav: int = 2
    migration_interval: int = 5
    migrants: int = 2
    topology: Literal["ring", "full"] = "ring"

    def __post_init__(self):
        p = _Problems.finite(self)
        _check_ge(p, self, 1, "per_uav", "migration_interval")
        _check_ge(p, self, 0, "migrants")
        p.check(
            self.topology in ("ring", "full"),
            "topology",
            f"unknown topology {self.topology!r} (ring or full)",
        )
        p.raise_if_any()

    @property
    def senders(self) -> int:
        """Islands whose migrants one island receives: 1 on a ring, all others when full."""
        if self.per_uav < 2:
            return 0
        return 1 if self.topology == "ring" else self.per_uav - 1

    @property
    def immigrants(self) -> int:
        """Individuals one island receives per migration (``migrants`` from each sender)."""
        return self.migrants * self.senders


@dataclass(frozen=True)
class WeightSettings:
    """Initial objective weights and their adaptation (§3, SPEC §5).

    ``final_point=None`` is the paper's "auto": the mean DR area (§3.3). ``final_slack_ft``
    (beyond the paper): the final-point distance that costs nothing, so that within the
    tolerance of a good plan the GA does not trade information for an end closer still.

    Raises
    ------
    ScenarioError
        If a weight is negative, ``adapt_every < 1`` or ``adapt_factor < 1``.
    """

    info: float = 1.0
    force: float = 0.1
    forbidden: float = 1.0
    final_point: float | None = field(default=None, metadata={"none": "auto"})
    energy: float = 0.01
    adapt_every: int = 10
    adapt_factor: float = 1.5
    final_slack_ft: float = 150.0

    def __post_init__(self):
        p = _Problems.finite(self)
        for name in ("info", "force", "forbidden", "energy"):
            v = getattr(self, name)
            p.check(v >= 0, name, f"must be >= 0, got {v}")
        p.check(
            self.final_point is None or self.final_point >= 0,
            "final_point",
            "must be >= 0 or 'auto'",
        )
        _check_ge(p, self, 1, "adapt_every")
        p.check(self.adapt_factor >= 1, "adapt_factor", f"must be >= 1, got {self.adapt_factor}")
        p.check(self.final_slack_ft >= 0, "final_slack_ft",
                f"must be >= 0, got {self.final_slack_ft}")
        p.raise_if_any()


@dataclass(frozen=True)
class SurveySettings:
    """How the survey grid is made (SPEC §11, :mod:`planning.paths.survey`).

    Parameters
    ----------
    overlap : float
        Lanes overlap by this share of the swath (tracking errors leave no gaps), in [0, 0.5).
    speed_fractions : tuple of float
        Candidate survey airspeeds as fractions of the commandable range (1 = its top).
    agl_factors : tuple of float
        Candidate AGLs as multiples (>= 1) of the AGL at which a full grid just fits (never
        below the lowest legal one).
    lead_turns : tuple of float
        Candidate turnaround distances (lanes begin and end this far outside the DR, so the
        aircraft is straight on them), in turn radii at the survey airspeed, >= 0.
    reserve_s : float
        Seconds kept free at the end of the mission (the capture of the final point).
    spacing_factors : tuple of float
        Candidate lane spacings at the lowest AGL, as shares (in (0, 1]) of the outer
        footprint's spacing; 1 is a first pass with denser-pass lanes where time is left, a
        smaller share one finer grid (:attr:`planning.paths.routes.RouteSpec.spacing_factor`).
    refine : int
        The best this many feasible candidates are flown again with each of
        ``climb_shares`` (where their final leg circles to climb) and with lanes dropped by
        area per second (where lanes were dropped); 0: none.
    climb_shares : tuple of float
        Shares in [0, 1] of the climb to the final altitude flown over the last lanes
        (:attr:`planning.paths.routes.RouteSpec.climb_share`) in those variants.
    route_entries : bool
        Every DR's entry corner chosen for the whole route's transits and turns
        (:attr:`planning.paths.routes.RouteSpec.route_entries`); False: DR by DR.

    Raises
    ------
    ScenarioError
        On an overlap outside [0, 0.5), no candidates, a fraction outside [0, 1], a factor
        below 1, a negative turnaround distance or a negative reserve.
    """

    overlap: float = 0.05
    speed_fractions: tuple[float, ...] = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1,
                                          0.0)
    agl_factors: tuple[float, ...] = (1.0,)
    lead_turns: tuple[float, ...] = (0.0,)
    reserve_s: float = 10.0
    spacing_factors: tuple[float, ...] = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5)
    refine: int = 4
    climb_shares: tuple[float, ...] = (0.25, 0.5)
    route_entries: bool = True

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(0.0 <= self.overlap < 0.5, "overlap", f"must be in [0, 0.5), got {self.overlap}")
        p.check(bool(self.speed_fractions) and all(0.0 <= f <= 1.0 for f in self.speed_fractions),
                "speed_fractions", "must be one or more fractions in [0, 1]")
        p.check(bool(self.agl_factors) and all(f >= 1.0 for f in self.agl_factors),
                "agl_factors", "must be one or more factors >= 1")
        p.check(bool(self.lead_turns) and all(f >= 0.0 for f in self.lead_turns), "lead_turns",
                "must be one or more distances >= 0")
        p.check(self.reserve_s >= 0, "reserve_s", f"must be >= 0, got {self.reserve_s}")
        p.check(bool(self.spacing_factors) and all(0.0 < f <= 1.0 for f in self.spacing_factors),
                "spacing_factors", "must be one or more factors in (0, 1]")
        p.check(self.refine >= 0, "refine", f"must be >= 0, got {self.refine}")
        p.check(all(0.0 <= f <= 1.0 for f in self.climb_shares), "climb_shares",
                "must be shares in [0, 1]")
        p.raise_if_any()


@dataclass(frozen=True)
class PlannerSettings:
    """Every planner setting, with defaults, beside the scenario (SPEC §3).

    Raises
    ------
    ScenarioError
        If the seed is negative or the distance method is unknown.
    """

    seed: int = 1
    distance_method: Literal["visibility", "pattern-search"] = "visibility"
    mtsp: MtspSettings = MtspSettings()
    seed_path: SeedPathSettings = SeedPathSettings()
    final: FinalSettings = FinalSettings()
    islands: IslandSettings = IslandSettings()
    weights: WeightSettings = WeightSettings()
    survey: SurveySettings = SurveySettings()

    def __post_init__(self):
        p = _Problems.finite(self)
        p.check(self.seed >= 0, "seed", f"must be >= 0, got {self.seed}")
        p.check(
            self.distance_method in ("visibility", "pattern-search"),
            "distance_method",
            f"unknown method {self.distance_method!r} (visibility or pattern-search)",
        )
        _check_counts(p, self)
        p.raise_if_any()


def _check_counts(p: _Problems, planner: PlannerSettings) -> None:
    """The counts that only make sense against a count of another section.

    Immigrants replace an island's worst individuals and must leave its elites alone:
    ``islands.immigrants <= population - elites`` in each GA stage (``elites < population``
    is the stage's own check). Weight adaptation and migration must happen at least once in
    the longer GA stage: ``weights.adapt_every <= max_generations`` and, when islands exchange
    migrants, ``islands.migration_interval < max_generations`` (a UAV's islands migrate after
    an epoch only if it goes on).
    """
    isl = planner.islands
    stages = (("seed_path", planner.seed_path), ("final", planner.final))
    for name, st in stages:
        room = st.population - st.elites
        if isl.immigrants <= room or st.elites >= st.population:
            continue
        who = (f"{isl.migrants} from each of {isl.senders} islands (topology full): "
               f"{isl.immigrants} immigrants" if isl.senders > 1
               else f"{isl.migrants} immigrants")
        p.append(f"islands.migrants: {who} would replace more individuals of an island than "
                 f"{name}.population - {name}.elites = {st.population} - {st.elites} = {room} "
                 "(immigrants replace the worst, never the elites)")
    longest, gens = max(((st.max_generations, n) for n, st in stages), key=lambda x: x[0])
    p.check(planner.weights.adapt_every <= longest, "weights.adapt_every",
            f"must be <= the longer stage's max_generations ({gens}.max_generations = "
            f"{longest}), got {planner.weights.adapt_every}: the weights would never adapt "
            "(adapt_factor: 1 keeps them fixed)")
    if isl.immigrants > 0:
        p.check(isl.migration_interval < longest, "islands.migration_interval",
                f"must be < the longer stage's max_generations ({gens}.max_generations = "
                f"{longest}), got {isl.migration_interval}: islands would never exchange "
                "migrants (migrants: 0 keeps them apart)")
