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
the others need the ROI on the Earth and raise :class:`ExportError` without it. With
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
           "RunPlan", "export_run", "read_plan"]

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
    """

    files: list = field(default_factory=list)
    missions: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    frame: str = "WGS84"
    altitude: str = "amsl"


def export_run(run_dir, fmt: str, *, tolerance_ft: float = DEFAULT_TOLERANCE_FT, out=None,
               altitude: str = "amsl", firmware: str = "ardupilot",
               check: bool = False) -> ExportResult:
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

    Returns
    -------
    ExportResult

    Raises
    ------
    ExportError
        On bad arguments, a folder that is not a finished run, or a format that needs an
        ``origin`` the scenario lacks.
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
    for module in _NEEDS[fmt]:
        require(module, f"the {fmt} export")
    plan = read_plan(run_dir)
    origin = plan.scenario.origin
    if origin is None and fmt not in LOCAL_FORMATS:
        raise ExportError(
            f"{fmt}: the run's scenario ({plan.scenario.name}) has no `origin`, so its plan is "
            f"in a local frame only and {fmt} needs latitudes and longitudes; add `origin: "
            "{lat_deg, lon_deg, alt_amsl_ft}` (the ROI's (0, 0) corner) to the scenario and "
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
                          altitude=altitude if frame else "up from the terrain datum")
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
