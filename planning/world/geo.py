"""The ROI on the Earth: its local East-North-Up frame and WGS84 (SPEC §12).

A scenario with ``origin`` places the ROI's ``(0, 0)`` corner at ``(lat_deg, lon_deg)`` on the
WGS84 ellipsoid. The ROI's ``(east, north)`` plane is the local tangent plane at that corner:
a ground point's ``(east, north)`` are the East and North topocentric coordinates (EPSG method
9837, "Geocentric/topocentric") of its foot on the ellipsoid, which is exactly the ellipsoidal
orthographic projection centred on the corner (EPSG method 9840; PROJ's ``ortho``). Heights
are not bent with the Earth's curvature: an altitude above the terrain datum is a height above
mean sea level less ``alt_amsl_ft`` *at that point*, as the terrain itself is (a DEM is
sampled at the same geodetic positions, :mod:`planning.world.dem`). Over a 20,000 ft ROI the
tangent plane's East/North differ from geodesic distances by less than 0.1 ft.

The transformations are pyproj's (PROJ), never hand-written formulas; pyproj comes with the
``geo`` extra, and :class:`GeoUnavailable` says how to install it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planning.world.scenario import Origin, Roi

__all__ = ["FT_PER_M", "M_PER_FT", "GeoUnavailable", "LocalFrame", "require"]

#: International foot (SPEC §2: feet everywhere; geodesy in metres).
M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT


class GeoUnavailable(ImportError):
    """A geodesy library of the ``geo`` extra is not installed.

    Parameters
    ----------
    what : str
        What needed it (``"the export"``, ``"a GeoTIFF terrain"``).
    package : str
        The missing package.
    """

    def __init__(self, what: str, package: str):
        self.what, self.package = what, package
        super().__init__(f"{what} needs {package}, which comes with the geo extra: "
                         "pip install 'uavplan[geo]'")


def require(package: str, what: str):
    """Import ``package`` (a module of the ``geo`` extra) or raise :class:`GeoUnavailable`."""
    import importlib

    try:
        return importlib.import_module(package)
    except ImportError:
        raise GeoUnavailable(what, package.split(".")[0]) from None


@dataclass(frozen=True)
class LocalFrame:
    """The ROI's ENU tangent plane at ``origin`` and its transformation to WGS84.

    Parameters
    ----------
    origin : Origin
        Latitude and longitude of the ROI's ``(0, 0)`` corner, and the height of the terrain
        datum above mean sea level.

    Raises
    ------
    GeoUnavailable
        On first use of a transformation, if pyproj is not installed.
    """

    origin: Origin

    @cached_property
    def crs(self):
        """The tangent plane as a projected :class:`pyproj.CRS` (metres, East and North)."""
        pyproj = require("pyproj", "the ROI's geographic frame")
        o = self.origin
        return pyproj.CRS.from_proj4(f"+proj=ortho +lat_0={o.lat_deg!r} +lon_0={o.lon_deg!r} "
                                     "+x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs +type=crs")

    @cached_property
    def _to_geo(self):
        pyproj = require("pyproj", "the ROI's geographic frame")
        return pyproj.Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)

    @cached_property
    def _from_geo(self):
        pyproj = require("pyproj", "the ROI's geographic frame")
        return pyproj.Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)

    def lonlat(self, east_ft, north_ft) -> tuple[np.ndarray, np.ndarray]:
        """Longitude and latitude (deg, WGS84) of ROI points ``(east, north)`` in ft."""
        e = np.asarray(east_ft, dtype=np.float64) * M_PER_FT
        n = np.asarray(north_ft, dtype=np.float64) * M_PER_FT
        lon, lat = self._to_geo.transform(e, n, errcheck=True)
        return np.asarray(lon), np.asarray(lat)

    def local(self, lon_deg, lat_deg) -> tuple[np.ndarray, np.ndarray]:
        """ROI ``(east, north)`` in ft of WGS84 longitudes and latitudes (deg)."""
        x, y = self._from_geo.transform(np.asarray(lon_deg, dtype=np.float64),
                                        np.asarray(lat_deg, dtype=np.float64), errcheck=True)
        return np.asarray(x) * FT_PER_M, np.asarray(y) * FT_PER_M

    def amsl_ft(self, alt_ft):
        """Height above mean sea level of an altitude above the terrain datum, in ft."""
        return np.asarray(alt_ft, dtype=np.float64) + self.origin.alt_amsl_ft

    def corners(self, roi: Roi) -> list[tuple[str, float, float]]:
        """``(name, lat, lon)`` of the ROI's corners: SW (the origin), SE, NE, NW."""
        e = np.array([0.0, roi.width_ft, roi.width_ft, 0.0])
        n = np.array([0.0, 0.0, roi.height_ft, roi.height_ft])
        lon, lat = self.lonlat(e, n)
        return [(name, float(a), float(o))
                for name, a, o in zip(("SW", "SE", "NE", "NW"), lat, lon, strict=True)]
