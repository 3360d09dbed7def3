"""``uavplan export RUN_DIR --format qgc|wpl|kml|geojson``: a run's plan for ground stations.

Thin command over :func:`results.export.export_run` (SPEC §12): prints the files written and,
with ``--check``, each UAV's re-flown mission against its plan. Exit status 0 done (and, with
``--check``, every mission within the SPEC §7 tolerances with at least 90 % of the plan's
information; 1 otherwise), 2 bad input (not a run, a format that needs an ``origin`` neither
the scenario nor ``--origin`` gives, a bad ``--origin``, the ``geo`` extra missing: nothing is
written), 1 failure.

``--origin LAT,LON[,ALT]`` places the ROI's ``(0, 0)`` corner for this export only, where the
scenario has no ``origin`` or instead of its one (not for a GeoTIFF terrain, which the run
flew over around the scenario's origin): it moves the waypoints on the Earth, it does not
change the plan.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_export_arguments", "export_command", "format_checks"]


def add_export_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``uavplan export``."""
    from results.export import DEFAULT_TOLERANCE_FT, FORMATS

    p.add_argument("run_dir", help="run directory (the one `uavplan run` printed, or "
                                   "runs/latest: the newest run started without --out)")
    p.add_argument("--format", required=True, choices=FORMATS, dest="fmt",
                   help="qgc: QGroundControl .plan per UAV; wpl: MAVLink QGC WPL 110 per UAV; "
                        "kml: one KML (tracks, missions, regions); geojson: one FeatureCollection")
    p.add_argument("--tolerance-ft", type=float, default=DEFAULT_TOLERANCE_FT,
                   help="largest distance of the waypoint polyline from the flown path "
                        f"(default {DEFAULT_TOLERANCE_FT:g} ft)")
    p.add_argument("--out", default=None, help="output folder (default RUN_DIR/export)")
    p.add_argument("--altitude", choices=("amsl", "relative"), default="amsl",
                   help="waypoint altitudes above mean sea level (default) or above home")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"), default="ardupilot",
                   help="firmwareType of a .plan (default ardupilot)")
    p.add_argument("--origin", default=None, metavar="LAT,LON[,ALT]",
                   help="the ROI's (0, 0) corner for this export: latitude and longitude in "
                        "degrees (WGS84), the terrain datum in ft above mean sea level "
                        "(default 0); replaces the scenario's origin, if any. A southern or "
                        "western first number needs '=': --origin=-33.9,151.2")
    p.add_argument("--check", action="store_true",
                   help="re-fly every mission through the 6-DOF and compare it with the plan")


def export_command(args: argparse.Namespace) -> int:
    """Run ``uavplan export``; the exit status."""
    from planning.world.geo import GeoUnavailable
    from results.export import ExportError, export_run

    try:
        result = export_run(args.run_dir, args.fmt, tolerance_ft=args.tolerance_ft,
                            out=args.out, altitude=args.altitude, firmware=args.firmware,
                            check=args.check, origin=args.origin)
    except (ExportError, GeoUnavailable) as exc:
        print(f"uavplan export: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"uavplan export: {exc}", file=sys.stderr)
        return 1
    print(f"frame {result.frame}{_origin_note(result)}, altitudes {result.altitude}")
    for m in result.missions:
        print(f"  {m.uav_id}: {m.n_samples} path samples -> {m.n_waypoints} waypoints "
              f"({m.tolerance_ft:g} ft), {len(m.speed_changes)} speed items")
    for path in result.files:
        print(f"wrote {path}")
    if result.checks:
        print(format_checks(result.checks))
        return 0 if all(c.passed for c in result.checks) else 1
    return 0


def _origin_note(result) -> str:
    """Where the export placed the ROI and why, for the ``frame`` line; ``""`` if local."""
    o = result.origin
    if o is None or result.origin_source is None:
        return ""
    source = "the scenario" if result.origin_source == "scenario" else result.origin_source
    return (f" (ROI (0, 0) at {o.lat_deg:.6f}, {o.lon_deg:.6f}, datum {o.alt_amsl_ft:g} ft "
            f"AMSL, from {source})")


def format_checks(checks) -> str:
    """One line per UAV: the re-flown mission's figures against the plan's."""
    lines = ["check (re-flown mission vs plan):",
             f"  {'uav':8s} {'wps':>4s} {'FR s':>5s} {'ROI s':>5s} {'final ft':>9s} "
             f"{'alt ft':>7s} {'DRs':>5s} {'min AGL':>8s} {'info':>9s} {'plan':>9s} "
             f"{'ratio':>6s} {'FR clr':>7s} {'edge clr':>8s}  result"]
    for c in checks:
        verdict = "pass" if c.passed else ("tolerances missed" if not c.tolerances_met
                                           else "info below 90 %")
        lines.append(
            f"  {c.uav_id:8s} {c.waypoints:4d} {c.forbidden_s:5.1f} {c.outside_roi_s:5.1f} "
            f"{c.final_error_ft:9.0f} {c.final_alt_error_ft:7.0f} "
            f"{c.dr_visited:2d}/{c.dr_assigned:<2d} {c.min_agl_ft:8.0f} {c.info:9.1f} "
            f"{c.plan_info:9.1f} {c.info_ratio:6.3f} {c.fr_clearance_ft:7.0f} "
            f"{c.edge_clearance_ft:8.0f}  {verdict}")
    return "\n".join(lines)
