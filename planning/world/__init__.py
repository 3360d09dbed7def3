"""The world the UAVs fly in (SPEC §2, §3): scenario model, terrain, regions, geometry.

- :mod:`~planning.world.scenario` — the scenario model, one frozen validated dataclass per
  component (its parts: :mod:`~planning.world.scenario_world`, the world components;
  :mod:`~planning.world.scenario_planner`, the planner settings;
  :mod:`~planning.world.scenario_checks`, the error, size limits and problem collector);
- :mod:`~planning.world.geometry` — polygons: area, centroid, containment, intersections;
- :mod:`~planning.world.terrain` — terrain heights on the cell grid (diamond-square, §6);
- :mod:`~planning.world.regions` — DR/FR rasters and the FR penalty base map (§3.1, Fig. 3);
- :mod:`~planning.world.arrays` — everything the objective kernels read, as plain arrays.
"""

from planning.world.arrays import ScenarioArrays, build_scenario_arrays
from planning.world.regions import RegionRasters, label_grid, rasterize, taxicab_depth
from planning.world.scenario import (
    AircraftSpec,
    FinalSettings,
    IslandSettings,
    MtspSettings,
    PlannerSettings,
    Region,
    Regions,
    Roi,
    Scenario,
    ScenarioError,
    SeedPathSettings,
    SensorSpec,
    SurveySettings,
    TerrainSpec,
    Uav,
    WeightSettings,
)
from planning.world.terrain import Terrain, bilinear_height, diamond_square, make_terrain

__all__ = [
    "AircraftSpec",
    "FinalSettings",
    "IslandSettings",
    "MtspSettings",
    "PlannerSettings",
    "Region",
    "RegionRasters",
    "Regions",
    "Roi",
    "Scenario",
    "ScenarioArrays",
    "ScenarioError",
    "SeedPathSettings",
    "SensorSpec",
    "SurveySettings",
    "Terrain",
    "TerrainSpec",
    "Uav",
    "WeightSettings",
    "bilinear_height",
    "build_scenario_arrays",
    "diamond_square",
    "label_grid",
    "make_terrain",
    "rasterize",
    "taxicab_depth",
]
