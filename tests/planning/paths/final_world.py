"""A hand-built world for the final stage's tests: flat ground, a square FR, a DR, one UAV.

16,000 ft square ROI in 20 ft cells; FR1 is the square [6000, 8000] x [6000, 8000]; DR1 the
square [6400, 7400] x [8800, 9800] (its centre 2,300 ft north of the FR's). By default the UAV
starts at (1000, 7000, 1000 ft) flying east at 75 ft/s for 187 s; its final point is
(15000, 7000, 1000 ft).
"""

import math
from dataclasses import dataclass

import numpy as np

from planning.flight.autopilot import closed_loop_model
from planning.ga.registry import PROPOSED_ORDER
from planning.objective import Tolerances, UavTask, Weights
from planning.paths.final import FinalLayout, build_problem
from planning.paths.tasks import FinalPathTask, build_resources
from planning.world.arrays import ScenarioArrays

CELL = 20.0
SIDE = 16_000.0
FR = np.array([[6000.0, 6000.0], [8000.0, 6000.0], [8000.0, 8000.0], [6000.0, 8000.0]])
DR = np.array([[6400.0, 8800.0], [7400.0, 8800.0], [7400.0, 9800.0], [6400.0, 9800.0]])


def _labels(square: np.ndarray, n: int) -> np.ndarray:
    lab = np.full((n, n), -1, dtype=np.int32)
    (e0, n0), (e1, n1) = square.min(axis=0), square.max(axis=0)
    lab[int(n0 / CELL):int(n1 / CELL), int(e0 / CELL):int(e1 / CELL)] = 0
    return lab


@dataclass
class World:
    arrays: ScenarioArrays
    resources: object
    layout: FinalLayout
    uav_task: UavTask
    task: FinalPathTask
    weights: Weights
    flight_model: object

    def genome(self, heading, speed=75.0, alt=1000.0) -> np.ndarray:
        """A genome of constant (or per-second) headings, speed and altitude."""
        g = np.zeros(self.layout.n_genes)
        self.layout.heading(g)[:] = heading
        self.layout.airspeed(g)[:] = speed
        self.layout.altitude(g)[:] = alt
        return g.astype(np.float32)

    def fly(self, genome):
        """``(row, summary)`` of one genome."""
        ev = self.task.evaluate(self.resources, np.asarray(genome)[None])
        return ev.components[0], ev.summaries[0]

    def problem(self, summary, proposed=PROPOSED_ORDER, repeats=3):
        return build_problem(layout=self.layout, task=self.uav_task, arrays=self.arrays,
                             forbidden=[FR], flight_model=self.flight_model,
                             seed_summary=summary, base_weights=self.weights,
                             proposed=proposed, operator_repeats=repeats)


def make_world(mission_s: int = 187, start=(1000.0, 7000.0, 1000.0),
               final=(15000.0, 7000.0, 1000.0), dr_order=(0,), heights=None) -> World:
    n = int(SIDE / CELL)
    arrays = ScenarioArrays.from_grids(heights_ft=np.zeros((n, n)) if heights is None else heights,
                                       cell_ft=CELL,
                                       dr_labels=_labels(DR, n), fr_labels=_labels(FR, n),
                                       name="final-world")
    task = UavTask("U1", tuple(start), math.pi / 2, 75.0, final, mission_s,
                   dr_order, min_agl_ft=300.0, tolerances=Tolerances())
    layout = FinalLayout(uav_id="U1", n_steps=mission_s, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    resources = build_resources(arrays)
    return World(arrays, resources, layout, task, FinalPathTask(layout, task, weights), weights,
                 closed_loop_model("aerosonde"))
