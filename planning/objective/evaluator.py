"""Fly a path's commands and evaluate the objective on the flown trajectory (§3, SPEC §5).

:func:`evaluate` is the simple path (a fresh trajectory per call); :class:`Evaluator` is the
hot loop the evaluator actors hold (one reused trajectory buffer). Both fly the commands with
the [2/8] closed-loop simulator (:mod:`planning.flight.simulator`) and score the trajectory with
the one-pass kernel of :mod:`planning.objective.kernel`; a diverged simulation counts as a
crash at its last sample. Every flight is flown in the scenario's mean wind
(``arrays.wind_east_fps``/``wind_north_fps``, SPEC §13), so the planner plans for it; a flight
in gusts (``uavplan robustness``) passes its :class:`~planning.flight.wind.Wind` and white
noise.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planning.objective.evaluation import Evaluation
from planning.objective.kernel import objective_from_trajectory
from planning.objective.task import Commands, UavTask
from planning.objective.weights import Weights
from planning.world.arrays import ScenarioArrays

__all__ = ["Evaluator", "default_model", "default_weights", "evaluate", "fly", "mean_wind"]


def default_weights(arrays: ScenarioArrays) -> Weights:
    """The spec's initial weights (SPEC §3 defaults, final point "auto") for ``arrays``."""
    from planning.world.scenario import WeightSettings

    return Weights.from_settings(WeightSettings(), arrays)


def default_model(arrays: ScenarioArrays):
    """The cached closed-loop model of the scenario's aircraft ([2/8])."""
    from planning.flight.aircraft import load_aircraft
    from planning.flight.autopilot import closed_loop_model

    return closed_loop_model(load_aircraft(arrays.aircraft_model))


def mean_wind(arrays: ScenarioArrays):
    """The scenario's mean wind as a :class:`~planning.flight.wind.Wind` (no gusts)."""
    from planning.flight.wind import Wind

    return Wind(arrays.wind_east_fps, arrays.wind_north_fps)


def fly(model, task: UavTask, commands, *, sample_dt_s: float = 0.1, wind=None,
        gust_noise=None, terrain=None):
    """Fly ``commands`` from the task's start state with the [2/8] simulator.

    ``wind``, ``gust_noise`` and ``terrain`` as :func:`planning.flight.simulator.simulate`
    (default still air).
    """
    from planning.flight.simulator import simulate

    c = Commands.of(commands)
    e, n, a = task.start
    return simulate(model, east_ft=e, north_ft=n, alt_ft=a, heading_rad=task.start_heading_rad,
                    airspeed_fps=task.start_airspeed_fps, heading_cmd_rad=c.heading_cmd_rad,
                    airspeed_cmd_fps=c.airspeed_cmd_fps, alt_cmd_ft=c.alt_cmd_ft,
                    sample_dt_s=sample_dt_s, wind=wind, gust_noise=gust_noise,
                    terrain=terrain)


def evaluate(arrays: ScenarioArrays, uav: UavTask, commands, weights: Weights | None = None,
             *, model=None, info_dt_s: float = 1.0, keep_trajectory: bool = False,
             keep_coverage: bool = False) -> Evaluation:
    """Fly the commands with the simulator and evaluate the objective on the trajectory.

    Parameters
    ----------
    arrays : ScenarioArrays
    uav : UavTask
    commands : Commands or compatible
        See :meth:`Commands.of`.
    weights : Weights, optional
        Default: :func:`default_weights` (the spec's initial weights).
    model : ClosedLoopModel, optional
        Default: the cached model of ``arrays.aircraft_model``.
    info_dt_s, keep_trajectory, keep_coverage
        As in :func:`objective_from_trajectory`.

    Returns
    -------
    Evaluation
        Of the flight in the scenario's mean wind. A diverged simulation is evaluated up to
        its last sample and flagged ``crashed``.

    Raises
    ------
    ValueError
        If the commands are malformed or outside the aircraft's trimmed envelope (from the
        simulator).
    """
    model = default_model(arrays) if model is None else model
    weights = default_weights(arrays) if weights is None else weights
    traj = fly(model, uav, commands, wind=mean_wind(arrays), terrain=arrays)
    ev = objective_from_trajectory(arrays, uav, weights, traj, info_dt_s=info_dt_s,
                                   keep_trajectory=keep_trajectory, keep_coverage=keep_coverage)
    return _flag_divergence(ev, traj, arrays, weights, uav)


class Evaluator:
    """Hot-loop evaluation with a reused trajectory buffer (what evaluator actors hold).

    Same results as :func:`evaluate`; the simulator writes into one preallocated buffer
    (``planning.flight.simulator.simulate(..., out=)``) instead of a fresh array per call. One
    evaluator per thread (the buffer is shared between calls); pickles without its buffer.

    Parameters
    ----------
    arrays : ScenarioArrays
    model : ClosedLoopModel, optional
        Default: the cached model of ``arrays.aircraft_model``.
    sample_dt_s : float
        Trajectory sampling (0.1 s, the ``paths`` table's rate).
    """

    def __init__(self, arrays: ScenarioArrays, model=None, *, sample_dt_s: float = 0.1):
        self.arrays = arrays
        self.model = model
        self.sample_dt_s = sample_dt_s
        self._buffer: np.ndarray | None = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_buffer"] = None
        return state

    def fly(self, task: UavTask, commands, *, copy: bool = True, wind=None, gust_noise=None):
        """Fly the commands; ``copy=False`` returns a view of the reused buffer.

        ``wind`` defaults to the scenario's mean wind (:func:`mean_wind`); a gusty
        :class:`~planning.flight.wind.Wind` needs ``gust_noise``. The gusts' height above
        ground is taken over the scenario's terrain.
        """
        from planning.flight.simulator import (
            COLUMNS,
            DEFAULT_STEPS_PER_SECOND,
            Trajectory,
            simulate,
        )

        if self.model is None:
            self.model = default_model(self.arrays)
        c = Commands.of(commands)
        sps = DEFAULT_STEPS_PER_SECOND
        n_rows = c.heading_cmd_rad.size * sps // round(self.sample_dt_s * sps) + 1
        if self._buffer is None or self._buffer.shape[0] < n_rows:
            self._buffer = np.empty((n_rows, len(COLUMNS)))
        e, n, a = task.start
        traj = simulate(self.model, east_ft=e, north_ft=n, alt_ft=a,
                        heading_rad=task.start_heading_rad,
                        airspeed_fps=task.start_airspeed_fps,
                        heading_cmd_rad=c.heading_cmd_rad, airspeed_cmd_fps=c.airspeed_cmd_fps,
                        alt_cmd_ft=c.alt_cmd_ft, sample_dt_s=self.sample_dt_s,
                        steps_per_second=sps, out=self._buffer,
                        wind=mean_wind(self.arrays) if wind is None else wind,
                        gust_noise=gust_noise, terrain=self.arrays)
        if not copy:
            return traj
        return Trajectory(traj.data.copy(), COLUMNS, traj.status, traj.dt_s)

    def evaluate(self, task: UavTask, commands, weights: Weights, *, info_dt_s: float = 1.0,
                 keep_trajectory: bool = False, keep_coverage: bool = False) -> Evaluation:
        """Fly and evaluate, as :func:`evaluate`."""
        return self.evaluate_flight(task, commands, weights, info_dt_s=info_dt_s,
                                    keep_trajectory=keep_trajectory,
                                    keep_coverage=keep_coverage)[0]

    def evaluate_flight(self, task: UavTask, commands, weights: Weights, *,
                        info_dt_s: float = 1.0, keep_trajectory: bool = False,
                        keep_coverage: bool = False, base_coverage=None, wind=None,
                        gust_noise=None):
        """Fly and evaluate; ``(evaluation, trajectory)``.

        Without ``keep_trajectory`` the trajectory is a view of the reused buffer, valid until
        the next call (what the final stage summarizes per second). ``base_coverage``: the
        team map the information adds to (team-aware, :func:`objective_from_trajectory`).
        ``wind`` and ``gust_noise`` as :meth:`fly`.
        """
        traj = self.fly(task, commands, copy=keep_trajectory, wind=wind, gust_noise=gust_noise)
        ev = objective_from_trajectory(self.arrays, task, weights, traj, info_dt_s=info_dt_s,
                                       keep_trajectory=keep_trajectory,
                                       keep_coverage=keep_coverage, base_coverage=base_coverage)
        return _flag_divergence(ev, traj, self.arrays, weights, task), traj


def _flag_divergence(ev: Evaluation, traj, arrays: ScenarioArrays, weights: Weights,
                     task: UavTask) -> Evaluation:
    """A diverged simulation counts as a crash at its last sample."""
    if getattr(traj, "diverged", False) and not ev.crashed:
        t_end = float(traj["t_s"][-1]) if len(traj) else 0.0
        penalty = arrays.crash_penalty + arrays.crash_rate * max(0.0, task.mission_time_s - t_end)
        comps = replace(ev.components, clearance=ev.components.clearance + penalty)
        ev = replace(ev, components=comps, crashed=True, diverged=True, crash_t_s=t_end,
                     fitness=weights.fitness(comps))
    return ev
