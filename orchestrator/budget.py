"""``--budget quick|standard|paper``: presets applied to a scenario's planner settings.

Without ``--budget`` a run uses the settings written in the scenario file (a run is
reproducible from the file and its seed). A preset replaces settings through
:func:`dataclasses.replace` on the frozen scenario tree, so the resolved values are what
``run.json`` records:

``quick``
    Minutes on a laptop: small populations, few generations. What tests and demos use.
``standard``
    A fair run: moderate populations and generations.
``paper``
    The paper's values (§5.4, §5.5.7: population 50, three elites, 5 % mutation, and the
    SPEC §3 defaults for generation limits), whatever the file says.

``quick`` and ``standard`` only *cap* the file's values (a smaller setting in the file stays),
``paper`` sets them. Counts that depend on the changed ones are capped to stay valid:
``elites`` below the population, ``islands.migrants``, ``islands.migration_interval`` and
``weights.adapt_every`` as the scenario's count checks require.
"""

from __future__ import annotations

import dataclasses

from planning.world.scenario import (
    FinalSettings,
    IslandSettings,
    MtspSettings,
    SeedPathSettings,
)

__all__ = ["BUDGETS", "apply_budget"]

# caps per preset: {section: {field: value}}
_CAPS: dict[str, dict[str, dict[str, int]]] = {
    "quick": {
        "mtsp": {"population": 40, "max_generations": 300, "same_result_limit": 60},
        "seed_path": {"population": 20, "max_generations": 20, "same_result_limit": 8},
        "final": {"population": 20, "max_generations": 20, "same_result_limit": 8,
                  "route_evaluations": 60},
        "islands": {"migration_interval": 5},
    },
    "standard": {
        "mtsp": {"population": 100, "max_generations": 1000, "same_result_limit": 150},
        "seed_path": {"population": 30, "max_generations": 40, "same_result_limit": 10},
        "final": {"population": 30, "max_generations": 80, "same_result_limit": 15,
                  "route_evaluations": 150},
        "islands": {"migration_interval": 5},
    },
}

BUDGETS: tuple[str, ...] = ("quick", "standard", "paper")


def _paper():
    m, s, f, i = MtspSettings(), SeedPathSettings(), FinalSettings(), IslandSettings()
    return {
        "mtsp": {k: getattr(m, k) for k in ("population", "max_generations", "same_result_limit")},
        "seed_path": {k: getattr(s, k) for k in ("population", "elites", "mutation_rate",
                                                  "max_generations", "same_result_limit")},
        "final": {k: getattr(f, k) for k in ("population", "elites", "mutation_rate",
                                              "max_generations", "same_result_limit",
                                              "operator_repeats", "route_evaluations")},
        "islands": {"migration_interval": i.migration_interval},
    }


def _keep_counts_consistent(planner, changes: dict) -> dict:
    """``changes`` plus what keeps the file's dependent counts valid under the new sizes.

    A preset shrinks populations and generation caps; counts checked against them
    (:func:`planning.world.scenario_planner._check_counts`) are capped in turn, as ``elites`` is:
    ``islands.migrants`` so the immigrants leave each stage's elites alone,
    ``weights.adapt_every`` and ``islands.migration_interval`` so adaptation and migration
    still happen in the longer stage.
    """
    stages = [changes.get(k, getattr(planner, k)) for k in ("seed_path", "final")]
    islands = changes.get("islands", planner.islands)
    weights = planner.weights
    longest = max(st.max_generations for st in stages)
    room = min(st.population - st.elites for st in stages)
    fixed = {}
    if islands.senders and islands.immigrants > room:
        fixed["migrants"] = room // islands.senders
    if islands.immigrants and islands.migration_interval >= longest:
        fixed["migration_interval"] = max(1, longest - 1)
    out = dict(changes)
    if fixed:
        out["islands"] = dataclasses.replace(islands, **fixed)
    if weights.adapt_every > longest:
        out["weights"] = dataclasses.replace(weights, adapt_every=longest)
    return out


def apply_budget(scenario, budget: str | None, seed: int | None = None):
    """Return ``scenario`` with the ``budget`` preset (and ``seed``) applied to its planner.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
        A validated scenario.
    budget : {"quick", "standard", "paper"} or None
        ``None`` keeps the file's settings.
    seed : int, optional
        Replaces ``planner.seed``.

    Returns
    -------
    planning.world.scenario.Scenario

    Raises
    ------
    ValueError
        If ``budget`` is unknown or ``seed`` is negative.
    """
    planner = scenario.planner
    if budget is not None:
        if budget not in BUDGETS:
            raise ValueError(f"unknown budget {budget!r} (one of {', '.join(BUDGETS)})")
        changes = {}
        table = _paper() if budget == "paper" else _CAPS[budget]
        for section, values in table.items():
            current = getattr(planner, section)
            if budget == "paper":
                new = dict(values)
            else:
                new = {k: min(getattr(current, k), v) for k, v in values.items()}
            if section in ("seed_path", "final"):  # keep elites < population
                pop = new.get("population", current.population)
                new["elites"] = min(new.get("elites", current.elites), pop - 1)
            changes[section] = dataclasses.replace(current, **new)
        planner = dataclasses.replace(planner, **_keep_counts_consistent(planner, changes))
    if seed is not None:
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        planner = dataclasses.replace(planner, seed=int(seed))
    return dataclasses.replace(scenario, planner=planner)
