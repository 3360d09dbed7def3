"""The epoch loop of one GA stage: epochs, migration, table parts, team turns (SPEC §8, §9).

:func:`run_stage` runs the islands :func:`orchestrator.islands.start_stage` started, epoch by
epoch: as soon as all islands of a UAV have finished epoch ``e``, their ``generations``,
``elites`` and ``operators`` rows are written (part ``e<e>``), the islands exchange migrants
(each island's best ``migrants`` replace its neighbours' worst, ring or fully connected) and
start epoch ``e + 1`` while other UAVs' islands keep the evaluators busy. Within a UAV
migration is epoch-synchronous, so the result does not depend on timing. A UAV stops when all
its islands met the SameResult rule or ``max_generations``. A UAV epoch that fails because an
actor was lost is run again from its start (:func:`orchestrator.islands.restore_epoch`).

The driver's own seconds in the loop are timed by part (``perf_counter``; the stage's
``serial_s`` in ``run.json``, SPEC §16): ``reports`` (a finished epoch's island reports
fetched), ``team_map`` (a turn's maps handed out and its epoch launched, the turn's end: team
rows and standings), ``migration`` (migrants exchanged, the next epoch launched),
``checkpoint`` (the islands' states fetched and handed over; at the stage's end, the wait for
the last writes), ``tables`` (the rows handed over); ``total`` their sum. ``waited`` (not in
``total``) is the time blocked in ``ray.wait`` for islands, so ``wall_s - waited - total`` is
the loop's untimed rest. In a team-aware stage a class's migrations and its islands' states
(:func:`_settle`) wait until the next class's turn has started: nothing of them is needed
before the class's next turn, so they run beside it (``overlapped``, not in ``total``; at the
stage's last turn, with nothing beside them, in ``migration``).

Table parts and checkpoints are written behind the loop, in the order it hands them over
(:class:`orchestrator.write_behind.WriteBehind`; the stage's ``written_behind_s`` is that
thread's busy seconds): encoding island states and ``fsync``-ing their files no longer holds
up the next epoch or the next class's turn.
"""

from __future__ import annotations

import time

import numpy as np

from orchestrator.islands import UavStage, restore_epoch
from orchestrator.recovery import MAX_RETRIES, get_owned, is_fault
from orchestrator.streams import migration_sources
from orchestrator.tables import elite_rows as elites_of
from orchestrator.tables import generation_rows, operator_rows
from orchestrator.write_behind import WriteBehind
from planning.objective.rows import ROW, ROW_COLUMNS

__all__ = ["SERIAL_PARTS", "run_stage"]

#: The parts of the driver's serial seconds of a stage (module docstring).
SERIAL_PARTS = ("reports", "team_map", "migration", "checkpoint", "tables")


def _progress_row(u: UavStage, rep) -> dict:
    """What the progress lines show of an island: its reference best (SPEC §5, §10)."""
    last = rep.records[-1] if rep.records else None
    row = {"uav_id": u.uav_id, "island": rep.island, "generation": rep.generation,
           "max_generations": u.params.max_generations, "stopped": rep.stopped,
           "best_fitness_ref": rep.best_fitness_ref, "best_feasible": rep.best_feasible}
    if last is not None:
        c = last["ref_components"]
        row.update(info=float(c[ROW["info"]]),
                   forbidden_s=float(c[ROW["forbidden_s"]] + c[ROW["outside_roi_s"]]),
                   final_error_ft=float(c[ROW["final_horizontal_ft"]]),
                   dr_visited=int(np.sum(c[len(ROW_COLUMNS):] > 0.5)),
                   dr_assigned=u.setup.n_assigned)
    row.update(u.setup.references)
    return row


def _launch(u: UavStage, generations: int) -> list:
    """Start the UAV's next epoch on its islands; the refs of their reports."""
    return [h.run_epoch.remote(generations) for h in u.islands]


def _migrate_and_continue(u: UavStage, islands_cfg, sources: list, generations: int,
                          go: bool = True):
    """After an epoch: migration, the next epoch (unless stopped, or not ``go``), the states.

    The islands' states are asked for between the migration and the next epoch (an actor runs
    a caller's calls in order), so they are the start of the next epoch: what the checkpoint
    holds. Without ``go`` the next epoch waits for the team maps (:func:`run_stage`).
    """
    import ray

    if not u.stopped and islands_cfg.migrants > 0 and len(u.islands) > 1:
        out = ray.get([h.emigrants.remote(islands_cfg.migrants) for h in u.islands])
        ray.get([h.immigrate.remote(*[out[i] for i in sources[j]])
                 for j, h in enumerate(u.islands)])
    state_refs = [h.get_state.remote() for h in u.islands]
    return (None if u.stopped or not go else _launch(u, generations)), state_refs


def _write_epoch_tables(writer, stage: str, uav_id: str, reports: list, epoch: int) -> None:
    """A UAV epoch's ``generations``, ``elites`` and ``operators`` parts (``e<epoch>``)."""
    rows, elite_rows, op_rows = [], [], []
    for rep in reports:
        rows += generation_rows(stage, uav_id, rep.records)
        elite_rows += elites_of(stage, uav_id, rep.elites)
        op_rows += operator_rows(stage, uav_id, rep.records)
    part = f"e{epoch:05d}"
    writer.write("generations", rows, part=part)
    writer.write("elites", elite_rows, part=part)
    writer.write("operators", op_rows, part=f"{uav_id}-{part}")


def _settle(u: UavStage, islands_cfg, sources: list, generations: int, recover,
            faults=None) -> tuple[list, float]:
    """A team turn's UAV after its epoch: migration, then its islands' states (fetched).

    Returns the states and the seconds their fetch took (the checkpoint's share).

    Run once the next class's turn has started (nothing of it is needed before ``u``'s next
    turn). An actor lost meanwhile is recovered by replaying the epoch: ``recover(u, exc)``
    puts ``u``'s islands back at its start under the same team map, and the epoch, a
    function of those states alone, runs again to the same reports (its rows and the team's
    are written already). The replay is the fault log's ``epoch_replayed``, after the
    ``epoch_retried`` of the restore.
    """
    import ray

    while True:
        try:
            _, state_refs = _migrate_and_continue(u, islands_cfg, sources, generations, go=False)
            t0 = time.perf_counter()
            return [get_owned(r) for r in state_refs], time.perf_counter() - t0
        except Exception as exc:
            if not is_fault(exc) or u.retries >= MAX_RETRIES:
                raise
            recover(u, exc)
            if faults is not None:
                faults.add("epoch_replayed", stage=u.states[0].stage, uav=u.uav_id,
                           epoch=u.epoch)
            ray.get(_launch(u, generations))


def _share_pool(uavs: list[UavStage], evaluators) -> None:
    """Every island (and every future replacement) uses the evaluator set's live pool."""
    pool = evaluators.client()
    for v in uavs:
        v.load_args = (*v.load_args[:3], pool, *v.load_args[4:])
        for h in v.islands:
            h.set_pool.remote(pool)


def _recover(u: UavStage, uavs: list[UavStage], evaluators, island_cls, exc, faults) -> None:
    """After a lost actor: the evaluators checked (and replaced), ``u``'s epoch restored."""
    evaluators.check(faults)
    _share_pool(uavs, evaluators)
    restore_epoch(u, island_cls, exc, faults)


def _share_team(active: list[UavStage], maps: list, recover) -> None:
    """Hand each UAV of ``active`` its team map (the other UAVs' best plans, SPEC §11).

    A UAV whose island was lost meanwhile (its node's death noticed only now) is restored by
    ``recover(u, exc)``, which loads its epoch's start and this team map again.
    """
    import ray

    from workers.evaluator import TaskHandle

    calls = []
    for u, m in zip(active, maps, strict=True):
        ref = ray.put(m)
        u.team = (TaskHandle(ref), ref)
        calls.append((u, [h.set_team.remote(*u.team) for h in u.islands]))
    for u, refs in calls:
        try:
            ray.get(refs)
        except Exception as exc:
            if not is_fault(exc) or u.retries >= MAX_RETRIES:
                raise
            recover(u, exc)


def _start_turn(turns, uavs: list[UavStage], gens: int, stage: str, evaluators,
                injector, recover) -> dict:
    """Maps for the next class with a UAV still running, and its epoch launched."""
    active = turns.next_class(uavs)
    if not active:
        return {}
    _share_team(active, turns.maps(uavs, active), recover)
    pending = {}
    for u in active:
        pending[u.uav_id] = _launch(u, gens)
        if injector is not None:
            injector(stage, u, evaluators)
    return pending


def run_stage(stage: str, uavs: list[UavStage], islands_cfg, writer, progress,
              evaluators, *, checkpoint=None, faults=None, island_cls=None,
              injector=None, turns=None) -> dict[str, float]:
    """Epoch loop of one GA stage over every UAV (module docstring); runtime figures.

    ``turns`` (:class:`orchestrator.teamwork.TeamTurns`), if given, makes the stage
    team-aware (SPEC §11, §15): within an epoch the conflict classes run in turn, each UAV of
    a class under the team map of every other UAV's freshest best plan, so no UAV's gain is
    undone by a team-mate's move in the same epoch and the result stays a function of the
    seed alone. A turn's team rows are written (``generations``, ``uav_id = "team"``) before
    its UAVs' checkpoints, so a resumed run finds no team row without its UAVs' epoch.

    ``evaluators`` is the run's :class:`~orchestrator.recovery.EvaluatorSet`. With
    ``checkpoint`` (:class:`~orchestrator.checkpoint.Checkpoint`) every UAV epoch is
    checkpointed after its table parts; a UAV epoch that fails because an actor, a worker or
    a node was lost is run again from its start (:mod:`orchestrator.recovery`), events going
    to ``faults``. ``injector(stage, uav_stage, evaluators)``, if given, is called after every
    epoch launch (fault-injection tests).
    """
    import ray


    t0 = time.perf_counter()
    ck0 = checkpoint.seconds if checkpoint is not None else 0.0
    n_evaluators = len(evaluators.handles)
    busy = cpu = 0.0
    evals = 0
    sources = {u.uav_id: migration_sources(islands_cfg.topology, len(u.islands)) for u in uavs}
    gens_per_epoch = islands_cfg.migration_interval
    latest: dict[tuple[str, int], dict] = {}
    by_id = {u.uav_id: u for u in uavs}
    lockstep = turns is not None
    turn_reports: dict = {}  # a turn's reports of the class's UAVs
    serial = dict.fromkeys(SERIAL_PARTS, 0.0)  # the driver's own seconds by part
    overlapped = 0.0  # a team turn's migrations and states while the next class runs
    waited = 0.0  # blocked in ray.wait

    def recover(u, exc):
        _recover(u, uavs, evaluators, island_cls, exc, faults)

    if lockstep:
        t_s = time.perf_counter()
        pending = _start_turn(turns, uavs, gens_per_epoch, stage, evaluators, injector,
                              recover)
        serial["team_map"] += time.perf_counter() - t_s
    else:
        pending = {u.uav_id: _launch(u, gens_per_epoch) for u in uavs if not u.stopped}
        for u in uavs:
            if injector is not None and u.uav_id in pending:
                injector(stage, u, evaluators)
    ready: set = set()
    with WriteBehind() as behind:
        while pending:
            waiting = [r for refs in pending.values() for r in refs if r not in ready]
            if waiting:  # block (no polling) until at least one more island finishes its epoch
                t_s = time.perf_counter()
                done, _ = ray.wait(waiting, num_returns=1)
                waited += time.perf_counter() - t_s
                ready.update(done)
                done, _ = ray.wait(waiting, num_returns=len(waiting), timeout=0)
                ready.update(done)
            if evaluators.ready(faults):  # replacements warmed up: every island gets them
                _share_pool(uavs, evaluators)
            for uav_id in [k for k, refs in pending.items() if all(r in ready for r in refs)]:
                refs = pending.pop(uav_id)
                ready.difference_update(refs)
                u = by_id[uav_id]
                try:
                    t_s = time.perf_counter()
                    reports = ray.get(refs)
                    serial["reports"] += time.perf_counter() - t_s
                    u.generation = min(rep.generation for rep in reports)
                    u.stopped = all(rep.stopped for rep in reports)
                    if not lockstep:
                        t_s = time.perf_counter()
                        following, state_refs = _migrate_and_continue(
                            u, islands_cfg, sources[uav_id], gens_per_epoch)
                        serial["migration"] += time.perf_counter() - t_s
                except Exception as exc:
                    if not is_fault(exc) or u.retries >= MAX_RETRIES:
                        raise
                    _recover(u, uavs, evaluators, island_cls, exc, faults)
                    pending[uav_id] = _launch(u, gens_per_epoch)
                    continue
                t_s = time.perf_counter()
                behind.submit(_write_epoch_tables, writer, stage, uav_id, reports, u.epoch)
                shown = []
                for rep in reports:
                    busy += rep.eval_s
                    cpu += rep.eval_cpu_s
                    evals += rep.evaluations
                    evaluators.replace(rep.dead_evaluators, faults)
                    row = _progress_row(u, rep)
                    latest[(uav_id, rep.island)] = row
                    shown.append(row)
                serial["tables"] += time.perf_counter() - t_s
                if lockstep:
                    turn_reports[uav_id] = reports
                else:
                    t_ck = time.perf_counter()
                    try:
                        states = [get_owned(r) for r in state_refs]
                    except Exception as exc:
                        if not is_fault(exc) or u.retries >= MAX_RETRIES:
                            raise
                        _recover(u, uavs, evaluators, island_cls, exc, faults)  # parts again
                        pending[uav_id] = _launch(u, gens_per_epoch)
                        continue
                    if checkpoint is not None:  # fetching the states; written behind
                        checkpoint.add_seconds(time.perf_counter() - t_ck)
                        behind.submit(checkpoint.save_epoch, stage, uav_id, u.epoch, states,
                                      u.stopped)
                    serial["checkpoint"] += time.perf_counter() - t_ck
                    u.states, u.epoch, u.retries = states, u.epoch + 1, 0
                    if following is not None:
                        pending[uav_id] = following
                        if injector is not None:
                            injector(stage, u, evaluators)
                if lockstep and not pending:  # the class's turn is over: team rows, next class
                    turn, epoch = turns.turn, u.epoch
                    t_s = time.perf_counter()
                    team_rows = turns.close_turn(uavs, turn_reports)
                    t_w = time.perf_counter()
                    behind.submit(writer.write, "generations", team_rows,
                                  part=f"c{turn}-e{epoch:05d}")
                    if checkpoint is not None:  # the team kept, then the class's epochs
                        behind.submit(checkpoint.save_team, stage, epoch, turns.saved())
                    t_n = time.perf_counter()
                    serial["team_map"] += t_w - t_s
                    serial["tables"] += t_n - t_w
                    pending = _start_turn(turns, uavs, gens_per_epoch, stage, evaluators,
                                          injector, recover)
                    t_s = time.perf_counter()
                    serial["team_map"] += t_s - t_n
                    for v in [by_id[k] for k in turn_reports]:  # while the next class runs
                        states, fetch_s = _settle(v, islands_cfg, sources[v.uav_id],
                                                  gens_per_epoch, recover, faults)
                        if checkpoint is not None:
                            checkpoint.add_seconds(fetch_s)
                            behind.submit(checkpoint.save_epoch, stage, v.uav_id, v.epoch,
                                          states, v.stopped)
                        v.states, v.epoch, v.retries = states, v.epoch + 1, 0
                    settle_s = time.perf_counter() - t_s
                    if pending:
                        overlapped += settle_s
                    else:  # the stage's last turn: nothing runs beside it
                        serial["migration"] += settle_s
                    turn_reports = {}
                if progress:
                    wall = time.perf_counter() - t0
                    left = sum(v.params.max_generations - max(v.generation, 0)
                               for v in uavs if not v.stopped)
                    done = sum(max(v.generation, 0) for v in uavs)
                    eta = wall / max(done, 1) * left
                    progress.epoch(stage, list(latest.values()) if progress.tty else shown,
                                   evals / max(wall, 1e-9), eta)
        t_s = time.perf_counter()
        behind.drain()  # the stage's last parts and checkpoints are on disk at its end
        serial["checkpoint"] += time.perf_counter() - t_s
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "eval_busy_s": busy, "eval_cpu_s": cpu,
            "contention_s": max(0.0, busy - cpu), "evaluations": evals,
            "epochs": max(u.epoch for u in uavs) if uavs else 0,
            "evals_per_s": evals / max(wall, 1e-9),
            "utilization": busy / max(wall * n_evaluators, 1e-9),
            "cpu_utilization": cpu / max(wall * n_evaluators, 1e-9),
            "checkpoint_s": checkpoint.seconds - ck0 if checkpoint is not None else 0.0,
            "written_behind_s": behind.busy_s,
            "team_serial_s": turns.serial_s if lockstep else 0.0,
            "team_turns": turns.turns_run if lockstep else 0,
            "team_turns_rejected": turns.rejected if lockstep else 0,
            "team_info_mismatch": turns.mismatch if lockstep else 0.0,
            "serial_s": {**serial, "total": sum(serial.values()), "waited": waited,
                         "overlapped": overlapped}}
