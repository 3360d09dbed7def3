"""Export a run's plan to ground stations (SPEC §12): QGroundControl, MAVLink WPL, KML, GeoJSON.

:func:`export_run` reads a finished run (:mod:`results.export.plan`), turns each UAV's final
path into a mission (:mod:`results.export.mission`: simplified waypoints, timed airspeeds,
:func:`results.export.check.timed_mission`), places it on WGS84
(:mod:`results.export.placed`) and writes one format:

==========  =========================================  ==========================================
format      files (in ``out``)                         written by
==========  =========================================  ==========================================
``qgc``     ``<uav>.plan`` per UAV                     :mod:`results.export.qgc` (JSON)
``wpl``     ``<uav>.waypoints`` per UAV                :mod:`results.export.wpl` (pymavlink)
``kml``     ``<scenario>.kml``                         :mod:`results.export.kml` (simplekml)
``geojson`` ``<scenario>.geojson``                     :mod:`results.export.features` (geojson)
==========  =========================================  ==========================================

Only ``wpl`` can be written for a scenario without ``origin`` (MAVLink's local ENU frame);
the others need the ROI on the Earth and raise :class:`ExportError` without it, unless the
export is given one (``origin=``, ``uavplan export --origin LAT,LON[,ALT]``), which supplies
or overrides the scenario's for the export only: it places the plan, it does not change it
(the plan was made on the run's terrain; only a GeoTIFF terrain depends on the origin, and
such a run refuses a different one). With
``check``, every mission is re-flown and scored (:mod:`results.export.check`). Every file is
written atomically (a temporary file moved into place), so an interrupted export leaves the
previous files whole.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from results.export.plan import ExportError, RunPlan, read_plan

__all__ = ["DEFAULT_TOLERANCE_FT", "FORMATS", "LOCAL_FORMATS", "ExportError", "ExportResult",
           "RunPlan", "export_origin", "export_run", "parse_origin", "read_plan"]

FORMATS = ("qgc", "wpl", "kml", "geojson")
#: Formats that can be written in the plan's local frame (a scenario without ``origin``).
LOCAL_FORMATS = ("wpl",)
#: Simplification tolerance of the command line.
DEFAULT_TOLERANCE_FT = 30.0
# the geo extra's modules each format needs (checked before any work)
_NEEDS = {"qgc": ("pyproj",), "wpl": ("pymavlink",), "kml": ("pyproj", "simplekml"),
          "geojson": ("pyproj", "geojson")}


@dataclass
class ExportResult:
    """What :func:`export_run` wrote and measured.

    Attributes
    ----------
    files : list of pathlib.Path
    missions : list of results.export.mission.Mission
    checks : list of results.export.check.MissionCheck
        Empty unless the export was checked.
    frame : str
        ``"WGS84"`` or ``"local ENU"``.
    altitude : str
        The altitude frame of the waypoints.
    origin : planning.world.scenario.Origin or None
        Where the ROI's ``(0, 0)`` corner was placed (``None`` in the local frame).
    origin_source : str or None
        ``"scenario"`` or ``"--origin"``.
    """

    files: list = field(default_factory=list)
    missions: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    frame: str = "WGS84"
    altitude: str = "amsl"
    origin: object = None
    origin_source: str | None = None


_ORIGIN_USAGE = ("expected LAT,LON or LAT,LON,ALT: latitude and longitude in degrees on WGS84, "
                 "the terrain datum's height in feet above mean sea level (default 0)")


def parse_origin(text: str) -> tuple[float, ...]:
    """The numbers of ``--origin LAT,LON[,ALT]`` (range-checked by :func:`export_origin`).

    Raises
    ------
    ExportError
        Naming ``--origin``, unless ``text`` is two or three comma-separated numbers.
    """
    parts = [p.strip() for p in str(text).split(",")]
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        return tuple(float(p) for p in parts)
    except ValueError:
        raise ExportError(f"--origin: {_ORIGIN_USAGE}, got {text!r}") from None


def export_origin(value):
    """``value`` (``(lat, lon[, alt])``, an ``LAT,LON[,ALT]`` string or an Origin) as an Origin.

    Checked as the scenario key ``origin`` is (:class:`planning.world.scenario.Origin`):
    finite numbers, latitude in [-85, 85] deg, longitude in [-180, 180] deg; the altitude
    defaults to 0 ft.

    Raises
    ------
    ExportError
        Naming ``--origin`` and what is wrong.
    """
    from planning.world.scenario import Origin, ScenarioError

    if isinstance(value, Origin):
        return value
    numbers = parse_origin(value) if isinstance(value, str) else value
    try:
        numbers = tuple(float(v) for v in numbers)
    except (TypeError, ValueError):
        raise ExportError(f"--origin: {_ORIGIN_USAGE}, got {value!r}") from None
    if len(numbers) not in (2, 3):
        raise ExportError(f"--origin: {_ORIGIN_USAGE}, got {len(numbers)} numbers")
    try:
        return Origin(*numbers)
    except ScenarioError as exc:
        raise ExportError("--origin: " + "; ".join(exc.problems)) from None


def _geotiff_terrain(plan: RunPlan) -> bool:
    """Whether the run's terrain is a GeoTIFF DEM (placed by the scenario's origin)."""
    from planning.world.dem import is_geotiff
    from planning.world.terrain import terrain_file_path

    terrain = plan.scenario.terrain
    if terrain.method != "file":
        return False
    try:
        return is_geotiff(terrain_file_path(plan.scenario.base_dir, terrain.file))
    except ValueError:  # a file the run's scenario cannot name: the arrays will say so
        return False


def export_run(run_dir, fmt: str, *, tolerance_ft: float = DEFAULT_TOLERANCE_FT, out=None,
               altitude: str = "amsl", firmware: str = "ardupilot",
               check: bool = False, origin=None) -> ExportResult:
    """Export the plan of ``run_dir`` in format ``fmt`` (module docstring).

    Parameters
    ----------
    run_dir : path-like
    fmt : {"qgc", "wpl", "kml", "geojson"}
    tolerance_ft : float
        Simplification tolerance (3-D), ``> 0``.
    out : path-like, optional
        Output folder (default ``RUN_DIR/export``).
    altitude : {"amsl", "relative"}
        Altitude frame of the waypoints (local-frame WPL: up from the terrain datum).
    firmware : {"ardupilot", "px4", "generic"}
        ``firmwareType`` of a ``.plan``.
    check : bool
        Re-fly and score every mission (also written as ``check.json``).
    origin : optional
        Where to place the ROI's ``(0, 0)`` corner instead of the scenario's ``origin`` (or
        where the scenario has none): ``(lat_deg, lon_deg[, alt_amsl_ft])``, the string
        ``"LAT,LON[,ALT]"`` or an :class:`~planning.world.scenario.Origin`
        (:func:`export_origin`). The plan and the check are the same with any origin; the
        waypoints' latitudes, longitudes and altitudes above mean sea level follow it.

    Returns
    -------
    ExportResult

    Raises
    ------
    ExportError
        On bad arguments (an ``origin`` out of range included), a folder that is not a
        finished run, a format that needs an ``origin`` neither the scenario nor ``origin``
        gives, or an ``origin`` other than the scenario's for a run on a GeoTIFF terrain.
    planning.world.geo.GeoUnavailable
        If the ``geo`` extra is not installed.
    """
    from planning.paths.simplify import Keepout
    from planning.world.geo import LocalFrame, require
    from results.export.check import check_plan, timed_mission
    from results.export.mission import build_mission
    from results.export.placed import ALTITUDE_MODES, place
    from results.export.qgc import FIRMWARE

    if fmt not in FORMATS:
        raise ExportError(f"--format: one of {', '.join(FORMATS)}, got {fmt!r}")
    if not (math.isfinite(tolerance_ft) and tolerance_ft > 0):
        raise ExportError(f"--tolerance-ft: must be a number > 0, got {tolerance_ft}")
    if altitude not in ALTITUDE_MODES:
        raise ExportError(f"--altitude: one of {', '.join(ALTITUDE_MODES)}, got {altitude!r}")
    if firmware not in FIRMWARE:
        raise ExportError(f"--firmware: one of {', '.join(FIRMWARE)}, got {firmware!r}")
    override = export_origin(origin) if origin is not None else None
    for module in _NEEDS[fmt]:
        require(module, f"the {fmt} export")
    plan = read_plan(run_dir)
    origin, source = plan.scenario.origin, "scenario"
    if override is not None:
        if origin is not None and override != origin and _geotiff_terrain(plan):
            raise ExportError(
                f"--origin: the run's terrain is a GeoTIFF DEM sampled around the scenario's "
                f"origin ({origin.lat_deg:g}, {origin.lon_deg:g}); the plan flies over that "
                "ground, so it is exported there only (drop --origin)")
        origin, source = override, "--origin"
    if origin is None and fmt not in LOCAL_FORMATS:
        raise ExportError(
            f"{fmt}: the run's scenario ({plan.scenario.name}) has no `origin`, so its plan is "
            f"in a local frame only and {fmt} needs latitudes and longitudes; give one with "
            "--origin LAT,LON[,ALT] (the ROI's (0, 0) corner, degrees, degrees, ft above mean "
            "sea level), or add `origin: {lat_deg, lon_deg, alt_amsl_ft}` to the scenario and "
            f"run it again, or export --format {' / '.join(LOCAL_FORMATS)} (local ENU frame)")
    out_dir = Path(out) if out is not None else plan.run_dir / "export"
    keepout = Keepout(plan.arrays.fr_labels, plan.arrays.cell_ft)
    v_range = plan.scenario.aircraft.airspeed_fps
    finals = {u.id: u.final for u in plan.scenario.uavs}
    missions = [timed_mission(plan, build_mission(u, p, tolerance_ft, keepout, v_range,
                                                  final_ft=finals[u]))
                for u, p in plan.paths.items()]
    frame = LocalFrame(origin) if origin is not None else None
    placed = [place(m, frame, plan.terrain, altitude) for m in missions] if frame else None
    result = ExportResult(missions=missions, frame="WGS84" if frame else "local ENU",
                          altitude=altitude if frame else "up from the terrain datum",
                          origin=origin, origin_source=source if frame else None)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"--out: cannot create {out_dir} ({exc.strerror or exc})") from None
    names = _file_names([m.uav_id for m in missions])
    if fmt == "qgc":
        from results.export.qgc import plan_json

        for pm in placed:
            result.files.append(_write_text(out_dir / f"{names[pm.mission.uav_id]}.plan",
                                            plan_json(pm, frame, plan.scenario.regions.forbidden,
                                                      firmware=firmware)))
    elif fmt == "wpl":
        from results.export.wpl import wpl_loader

        for k, m in enumerate(missions):
            ground = float(plan.terrain.height_at(*m.points_ft[0, :2]))
            loader = wpl_loader(m, placed[k] if placed else None, home_ground_ft=ground)
            path = out_dir / f"{names[m.uav_id]}.waypoints"
            result.files.append(_atomic(path, lambda tmp, ld=loader: ld.save(str(tmp))))
    elif fmt == "kml":
        from results.export.kml import kml_text

        result.files.append(_write_text(out_dir / f"{_safe(plan.scenario.name)}.kml",
                                        kml_text(plan, placed, frame)))
    else:
        from results.export.features import feature_collection

        text = json.dumps(feature_collection(plan, placed, frame), indent=1) + "\n"
        result.files.append(_write_text(out_dir / f"{_safe(plan.scenario.name)}.geojson", text))
    if check:
        result.checks = check_plan(plan, missions)
        report = {"run_dir": str(plan.run_dir), "stage": plan.stage, "format": fmt,
                  "tolerance_ft": tolerance_ft,
                  "origin": None if frame is None else {
                      "lat_deg": origin.lat_deg, "lon_deg": origin.lon_deg,
                      "alt_amsl_ft": origin.alt_amsl_ft, "source": source},
                  "uavs": [{**c.as_dict(), "speed_items": len(m.speed_changes)}
                           for c, m in zip(result.checks, missions, strict=True)]}
        result.files.append(_write_text(out_dir / "check.json",
                                        json.dumps(_plain(report), indent=2) + "\n"))
    return result


def _file_names(uav_ids: list[str]) -> dict[str, str]:
    """A safe, distinct file stem per UAV id (ids are free text in a scenario)."""
    names: dict[str, str] = {}
    used: set[str] = set()
    for uav_id in uav_ids:
        stem = _safe(uav_id)
        name, k = stem, 2
        while name.lower() in used:
            name, k = f"{stem}-{k}", k + 1
        used.add(name.lower())
        names[uav_id] = name
    return names


def _safe(text: str) -> str:
    """``text`` as a file stem: letters, digits, ``.``, ``_`` and ``-`` only, no leading dot."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", str(text)).lstrip(".")[:100]
    return stem or "uav"


def _write_text(path: Path, text: str) -> Path:
    return _atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _atomic(path: Path, write) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then move it into place."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~umask)  # as an ordinary file, not mkstemp's 0600
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _plain(value):
    """``value`` with NumPy scalars as Python numbers and NaN as ``None`` (valid JSON)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
