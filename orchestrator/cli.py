"""The ``uavplan`` command line (SPEC §10).

Exit status: 0 done, 2 bad input (every problem printed, no traceback), 1 failure.
Sub-commands import their machinery lazily so ``uavplan validate`` starts fast and never
touches Ray.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["main"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


def _load(path: str):
    """Load a scenario for a command; ``None`` after printing its problems."""
    from orchestrator.run import problems_to_stderr
    from scenarios.loader import ScenarioError, load_scenario

    try:
        return load_scenario(path)
    except ScenarioError as exc:
        problems_to_stderr(path, exc.problems)
        return None


def cmd_validate(args: argparse.Namespace) -> int:
    """``uavplan validate SCENARIO [--events FILE]``: check the files, print a summary.

    The events (of ``--events FILE``, else of the scenario's own ``events:`` key) are checked
    against the scenario and listed one line each (SPEC §14).
    """
    from orchestrator.run import problems_to_stderr
    from orchestrator.summary import scenario_summary
    from scenarios.events import event_lines
    from scenarios.loader import ScenarioError

    scenario = _load(args.scenario)
    if scenario is None:
        return EXIT_BAD_INPUT
    try:
        events = event_lines(scenario, args.events)
    except ScenarioError as exc:
        problems_to_stderr(args.events or args.scenario, exc.problems)
        return EXIT_BAD_INPUT
    print("\n".join([scenario_summary(scenario), *events]))
    return EXIT_OK


def cmd_show(args: argparse.Namespace) -> int:
    """``uavplan show SCENARIO --png FILE``: draw terrain, regions, start and final points."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("uavplan show needs matplotlib: pip install 'uavplan[plot]'", file=sys.stderr)
        return EXIT_FAILURE
    from orchestrator.mapplot import save_scenario_map

    scenario = _load(args.scenario)
    if scenario is None:
        return EXIT_BAD_INPUT
    save_scenario_map(scenario, args.png)
    print(f"wrote {args.png}")
    return EXIT_OK


def cmd_assign(args: argparse.Namespace) -> int:
    """``uavplan assign SCENARIO [--json]``: distances and the mTSP assignment."""
    from orchestrator.assign import assign_command

    return assign_command(args.scenario, as_json=args.json)


def cmd_run(args: argparse.Namespace) -> int:
    """``uavplan run SCENARIO ...``: the whole planner on Ray."""
    from orchestrator.run import run_command

    return run_command(args)


def cmd_resume(args: argparse.Namespace) -> int:
    """``uavplan resume RUN_DIR ...``: continue a killed run from its checkpoint."""
    from orchestrator.resume import resume_command

    return resume_command(args)


def cmd_report(args: argparse.Namespace) -> int:
    """``uavplan report RUN_DIR [--out DIR]``: PNG figures and one HTML page of a run."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("uavplan report needs matplotlib: pip install 'uavplan[plot]'", file=sys.stderr)
        return EXIT_FAILURE
    from results.report import ReportError, build_report

    try:
        page = build_report(args.run_dir, args.out)
    except ReportError as exc:
        print(f"uavplan report: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # e.g. an output folder that cannot be written
        print(f"uavplan report: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    print(page)
    return EXIT_OK


def cmd_robustness(args: argparse.Namespace) -> int:
    """``uavplan robustness RUN_DIR --draws N [--gusts ...]``: the final plan in gusts."""
    from orchestrator.robustness import robustness_command

    return robustness_command(args)


def cmd_fly(args: argparse.Namespace) -> int:
    """``uavplan fly RUN_DIR [--events FILE] ...``: the mission flown, re-planned online."""
    from orchestrator.fly import fly_command

    return fly_command(args)


def cmd_export(args: argparse.Namespace) -> int:
    """``uavplan export RUN_DIR --format ...``: the plan for ground stations (SPEC §12)."""
    from orchestrator.export import export_command

    return export_command(args)


def cmd_scenario_generate(args: argparse.Namespace) -> int:
    """``uavplan scenario generate ...``: a fleet scenario, feasible by construction (SPEC §16)."""
    from scenarios.generate import GeneratorError, GeneratorParams, generate, write_scenario

    try:
        made = generate(GeneratorParams(uavs=args.uavs, drs=args.drs, frs=args.frs,
                                        roi_ft=args.roi_ft, seed=args.seed, name=args.name))
    except GeneratorError as exc:
        for line in exc.option_lines():
            print(f"uavplan scenario generate: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.out is None:
        sys.stdout.write(made.text)
        return EXIT_OK
    try:
        write_scenario(made.text, args.out)
    except OSError as exc:
        print(f"uavplan scenario generate: --out {args.out}: {exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_FAILURE
    print(f"wrote {args.out} ({args.uavs} UAVs, {args.drs} DRs, {args.frs} FRs, "
          f"{made.cell_ft:g} ft cells, missions of {made.mission_time_s:g} s)")
    return EXIT_OK


#: ``uavplan bench NAME`` -> the bench module (package ``benchmarks``, beside the product) whose
#: ``main(argv)`` runs it; imported by name only when asked, so the product never imports the bench.
_BENCHES = {
    "sim": "benchmarks.sim",
    "eval": "benchmarks.eval",
    "children": "benchmarks.children",
    "faults": "benchmarks.faults",
    "fly": "benchmarks.fly",
    "architecture": "benchmarks.architecture",
    "load": "benchmarks.load",
    "mtsp": "benchmarks.mtsp",
    "nodes": "benchmarks.nodes",
    "operators": "benchmarks.operators",
    "plan": "benchmarks.plan",
    "runtime": "benchmarks.runtime",
    "scale": "benchmarks.scale",
    "wind": "benchmarks.wind",
}


def cmd_bench(args: argparse.Namespace) -> int:
    """``uavplan bench NAME [ARGS...]``: run one benchmark, print its JSON."""
    import importlib

    module = importlib.import_module(_BENCHES[args.name])
    return module.main(args.bench_args) or EXIT_OK


def cmd_warmup(args: argparse.Namespace) -> int:
    """``uavplan warmup [--wind] [--group NAME ...]``: compile the kernels into numba's cache.

    Every kernel group of a run (:data:`planning.warmup.GROUPS`; the wind group with
    ``--wind``), side by side in one process per core; prints each group's seconds, the wall
    time and the groups' seconds summed. For images and CI: a run never needs it (it warms
    what it uses while it solves the mTSP).
    """
    from planning.warmup import format_timings, groups_for, start_warm_up

    groups = args.group or groups_for(args.wind)
    try:
        timings = start_warm_up(wind=args.wind, groups=groups).result()
    except ValueError as exc:
        print(f"uavplan warmup: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(format_timings(timings))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="uavplan",
        description="3D path planning for multiple UAVs for maximum information collection.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("validate", help="check a scenario file and summarize it")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--events", default=None, metavar="FILE",
                   help="also check an events file (pop-up and removed regions, SPEC §14)")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("show", help="draw a scenario map as PNG (needs the plot extra)")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--png", required=True, help="output PNG file")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("assign", help="solve the DR assignment (distances + mTSP GA)")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_assign)

    p = sub.add_parser("run", help="plan every UAV's path on Ray")
    try:
        from orchestrator.run import add_run_arguments
    except ImportError:  # pragma: no cover - the runtime ships with the package
        add_run_arguments = None
    if add_run_arguments is not None:
        add_run_arguments(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("resume", help="continue a killed run from its checkpoint")
    from orchestrator.resume import add_resume_arguments

    add_resume_arguments(p)
    p.set_defaults(func=cmd_resume)

    p = sub.add_parser("report", help="PNG figures and one HTML page of a run (plot extra)")
    p.add_argument("run_dir", help="run directory (the one `uavplan run` printed)")
    p.add_argument("--out", default=None, help="output folder (default RUN_DIR/report)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("robustness",
                       help="re-fly a run's final plan under gust realisations (SPEC §13)")
    from orchestrator.robustness import add_robustness_arguments

    add_robustness_arguments(p)
    p.set_defaults(func=cmd_robustness)

    p = sub.add_parser("fly", help="fly a run's missions in gusts, re-planned online at "
                                   "pop-up events (SPEC §14)")
    from orchestrator.fly import add_fly_arguments

    add_fly_arguments(p)
    p.set_defaults(func=cmd_fly)

    p = sub.add_parser("export", help="write a run's plan for ground stations (geo extra)")
    from orchestrator.export import add_export_arguments

    add_export_arguments(p)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("scenario", help="make scenario files (generate: a fleet scenario)")
    scenario_sub = p.add_subparsers(dest="scenario_command", required=True, metavar="ACTION")
    g = scenario_sub.add_parser(
        "generate", help="write a valid fleet scenario, feasible by construction (SPEC §16)",
        description="Write a version-1 scenario: N UAVs based on the ROI's border, M DRs and "
                    "K FRs with clearances, diamond-square terrain, mission times long enough "
                    "for each UAV's share (docs/scenario.md). Same arguments, same bytes.")
    g.add_argument("--uavs", type=int, required=True, metavar="N", help="UAVs (1 to 100)")
    g.add_argument("--drs", type=int, required=True, metavar="M", help="desired regions (>= 1)")
    g.add_argument("--frs", type=int, required=True, metavar="K",
                   help="forbidden regions (>= 0)")
    g.add_argument("--roi-ft", type=float, required=True, metavar="L",
                   help="side of the square region of interest, ft")
    g.add_argument("--seed", type=int, required=True, metavar="S",
                   help="generator seed (>= 0)")
    g.add_argument("--out", default=None, metavar="FILE",
                   help="write the YAML here (default: print it)")
    g.add_argument("--name", default=None, help="the scenario's name (default from the arguments)")
    g.set_defaults(func=cmd_scenario_generate)

    p = sub.add_parser("warmup", help="compile every kernel into numba's cache (images, CI)")
    p.add_argument("--wind", action="store_true",
                   help="also the kernels of scenarios with wind (SPEC §13)")
    p.add_argument("--group", action="append", default=None, metavar="NAME",
                   help="only this kernel group (repeatable; planning.warmup.GROUPS)")
    p.set_defaults(func=cmd_warmup)

    p = sub.add_parser("bench", help="run a benchmark and print JSON")
    p.add_argument("name", choices=sorted(_BENCHES))
    p.add_argument("bench_args", nargs=argparse.REMAINDER, help="arguments for the benchmark")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavplan`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
