"""Remake the shipped paper scenarios (``paper-s1/s2/s3.yaml``, ``paper-s1-wind.yaml``).

The paper (§6) gives each scenario's counts — UAVs, DRs, FRs, minimum DRs per UAV, start and
final points — and shows its layout only in figures. These files reproduce the counts exactly
and the look of the figures: irregular, non-overlapping polygons of varied size spread over the
20,000 ft square, clear of the start/final corner. ``paper-s1-wind`` is scenario 1 with a
20 ft/s wind from the west (the air moving toward the east) and light Dryden gusts (SPEC §13),
which the paper's planner ignores.

Every file has the same nominal ``origin`` (:data:`NOMINAL_ORIGIN`): the terrain is synthetic,
so the place is not the paper's (it gives none) and the ROI only needs one for
``uavplan export --format qgc|kml|geojson``. Only a GeoTIFF terrain and the exports read the
origin, so it does not change the plan.

Run ``python -m scenarios.generate_paper`` to rewrite the four files beside this module; the
output is byte-identical for the seeds below.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planning.world import geometry

SIDE_FT = 20_000.0
CORNER_CLEARANCE_FT = 2_500.0  # start/final at (0, 0): keep regions away from it
EDGE_MARGIN_FT = 250.0
GAP_FT = 350.0
#: The ROI's (0, 0) corner in every paper scenario: nominal, on the Anatolian plateau
#: south-west of Ankara (the authors' university, METU), its terrain datum at 3,000 ft AMSL.
NOMINAL_ORIGIN = "{lat_deg: 39.8, lon_deg: 32.7, alt_amsl_ft: 3000}"
#: The ``planner:`` block of every generated scenario: the paper's settings (§6), full budget.
PLANNER_LINES: list[str] = [
    "planner:",
    "  seed: 1",
    "  distance_method: visibility",
    "  mtsp:      {population: 100, max_generations: 2000, same_result_limit: 200, "
    "turn_weight: 0.1}",
    "  seed_path: {population: 50, elites: 3, mutation_rate: 0.05, max_generations: 100, "
    "same_result_limit: 15}",
    "  final:     {population: 50, elites: 3, max_generations: 200, same_result_limit: 20, "
    "operator_repeats: 3}",
    "  islands:   {per_uav: 2, migration_interval: 5, migrants: 2, topology: ring}",
    "  weights:   {info: 1.0, force: 0.1, forbidden: 1.0, final_point: auto, energy: 0.01, "
    "adapt_every: 10, adapt_factor: 1.5}",
]


@dataclass(frozen=True)
class Layout:
    """What the paper states about one scenario, plus our sizes and seed."""

    name: str
    description: str
    seed: int
    n_dr: int
    n_fr: int
    dr_radius_ft: tuple[float, float]
    fr_radius_ft: tuple[float, float]
    final_alts_ft: tuple[float, ...]
    min_drs: int
    max_drs: int
    mission_time_s: float
    max_path_length_ft: float
    terrain_seed: int
    name_as: str | None = None  # the file's name when it is a variant of ``name``'s layout
    wind: str | None = None  # the scenario's ``wind`` mapping, YAML flow style


_PAPER_S1 = dict(
    seed=101, n_dr=14, n_fr=13, dr_radius_ft=(900, 1700), fr_radius_ft=(500, 1200),
    final_alts_ft=(2500, 2300, 2400), min_drs=3, max_drs=6, mission_time_s=1800,
    max_path_length_ft=130_000, terrain_seed=11,
)

LAYOUTS = (
    Layout(
        "paper-s1",
        "Scenario 1 of Ergezer & Leblebicioglu (2013), §6: 3 UAVs, 14 DRs, 13 FRs, "
        "at least 3 DRs per UAV; finals at 2500 and 2300 ft as stated, the third ours.",
        **_PAPER_S1,
    ),
    Layout(
        "paper-s2",
        "Scenario 2 of Ergezer & Leblebicioglu (2013), §6: 2 UAVs, 11 DRs, 10 FRs, "
        "at least 3 DRs per UAV; start (0, 0, 2000), final (0, 0, 2400) for both.",
        seed=202,
        n_dr=11,
        n_fr=10,
        dr_radius_ft=(900, 1800),
        fr_radius_ft=(500, 1300),
        final_alts_ft=(2400, 2400),
        min_drs=3,
        max_drs=8,
        mission_time_s=2400,
        max_path_length_ft=170_000,
        terrain_seed=12,
    ),
    Layout(
        "paper-s3",
        "Scenario 3 of Ergezer & Leblebicioglu (2013), §6: 4 UAVs, 24 DRs, 4 FRs, "
        "at least 5 DRs per UAV; start and finals as in scenario 2 (the paper gives none).",
        seed=303,
        n_dr=24,
        n_fr=4,
        dr_radius_ft=(550, 1150),
        fr_radius_ft=(1100, 1800),
        final_alts_ft=(2400, 2400, 2400, 2400),
        min_drs=5,
        max_drs=7,
        mission_time_s=1800,
        max_path_length_ft=130_000,
        terrain_seed=13,
    ),
    Layout(
        "paper-s1",
        "Scenario 1 of Ergezer & Leblebicioglu (2013), §6, in wind (SPEC §13): 20 ft/s from "
        "the west (the air moves toward the east) with light Dryden gusts.",
        **_PAPER_S1,
        name_as="paper-s1-wind",
        wind="{east_fps: 20, north_fps: 0, gusts: light, seed: 1}",
    ),
)


def random_polygon(center, radius: float, rng: np.random.Generator) -> np.ndarray:
    """An irregular star-shaped (hence simple) polygon of 5–10 vertices around ``center``."""
    k = int(rng.integers(5, 11))
    # One vertex per jittered sector: angular gaps stay below pi, so the polygon is simple,
    # contains its centre and is no sliver.
    angles = (np.arange(k) + rng.uniform(0.1, 0.9, k)) * (2 * math.pi / k)
    radii = radius * rng.uniform(0.55, 1.0, k)
    pts = np.column_stack([center[0] + radii * np.sin(angles), center[1] + radii * np.cos(angles)])
    return np.round(pts)


def place_regions(layout: Layout, rng: np.random.Generator) -> tuple[list, list]:
    """Rejection-sample non-overlapping discs, then draw one polygon inside each."""
    discs: list[tuple[float, float, float]] = []
    wanted = [("DR", layout.dr_radius_ft)] * layout.n_dr + [
        ("FR", layout.fr_radius_ft)
    ] * layout.n_fr
    kinds = []
    for kind, (r_lo, r_hi) in wanted:
        for _ in range(20_000):
            r = rng.uniform(r_lo, r_hi)
            lo, hi = r + EDGE_MARGIN_FT, SIDE_FT - r - EDGE_MARGIN_FT
            c = rng.uniform(lo, hi, 2)
            if math.hypot(*c) < CORNER_CLEARANCE_FT + r:
                continue
            if all(math.hypot(c[0] - e, c[1] - n) > r + s + GAP_FT for e, n, s in discs):
                discs.append((c[0], c[1], r))
                kinds.append(kind)
                break
        else:
            raise RuntimeError(f"{layout.name}: could not place all regions; shrink the radii")
    desired, forbidden = [], []
    for (e, n, r), kind in zip(discs, kinds, strict=True):
        poly = random_polygon((e, n), r, rng)
        assert not geometry.self_intersections(poly)
        (desired if kind == "DR" else forbidden).append(poly)
    return desired, forbidden


def _pairs(poly: np.ndarray) -> str:
    return "[" + ", ".join(f"[{int(e)}, {int(n)}]" for e, n in poly) + "]"


def render(layout: Layout) -> str:
    """The YAML text of one scenario."""
    rng = np.random.default_rng(layout.seed)
    desired, forbidden = place_regions(layout, rng)
    lines = [
        f"# {layout.description}",
        "# Generated by `python -m scenarios.generate_paper`; edit the generator, not this file.",
        "version: 1",
        f"name: {layout.name_as or layout.name}",
        "roi: {width_ft: 20000, height_ft: 20000, cell_ft: 20}",
        f"terrain: {{method: diamond-square, seed: {layout.terrain_seed}, roughness: 0.55, "
        "min_ft: 0, max_ft: 1200}",
        "aircraft: {model: aerosonde, airspeed_fps: [55, 95], min_agl_ft: 300}",
        "sensor: {view_angles_deg: [10, 20, 30], ring_weights: [1.0, 0.6, 0.3]}",
        *([f"wind: {layout.wind}"] if layout.wind else []),
        "# origin is nominal (the terrain is synthetic): it places the ROI south-west of "
        "Ankara only",
        "# so that `uavplan export` can write latitudes and longitudes; it does not change "
        "the plan.",
        f"origin: {NOMINAL_ORIGIN}",
        "regions:",
        "  desired:",
        *[f"    - {{id: DR{i + 1}, polygon: {_pairs(p)}}}" for i, p in enumerate(desired)],
        "  forbidden:",
        *[f"    - {{id: FR{i + 1}, polygon: {_pairs(p)}}}" for i, p in enumerate(forbidden)],
        "uavs:",
    ]
    for i, alt in enumerate(layout.final_alts_ft):
        lines.append(
            f"  - {{id: UAV{i + 1}, start: [0, 0, 2000], start_heading_deg: 45, "
            f"start_airspeed_fps: 70, final: [0, 0, {alt:g}], "
            f"mission_time_s: {layout.mission_time_s:g}, min_drs: {layout.min_drs}, "
            f"max_drs: {layout.max_drs}, max_path_length_ft: {layout.max_path_length_ft:g}}}"
        )
    lines += PLANNER_LINES
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    """Write the paper scenarios (default: beside this module)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    args = parser.parse_args(argv)
    for layout in LAYOUTS:
        path = args.out / f"{layout.name_as or layout.name}.yaml"
        path.write_text(render(layout))
        print(path)


if __name__ == "__main__":
    main()
