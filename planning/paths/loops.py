"""Loiter loops on a route's final leg: time to spare flown as circles clear of the keep-out area.

The route engine (:mod:`planning.paths.routes`) adds whole loops where a route would reach its
final point early even at the bottom of the airspeed range; the loops are a polygon of
:data:`LOOP_VERTICES` vertices per turn, tangent to the leg.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

__all__ = ["LOOP_VERTICES", "loops_at"]

LOOP_VERTICES = 24  # a loiter loop's polygon


def loops_at(free: Callable[[BaseGeometry], bool], leg: np.ndarray, radius: float,
             loops: int) -> np.ndarray | None:
    """``leg`` with loiter loops inserted before its end, or None if none fits.

    The loops start and end at a point ``Q`` of one of the leg's last segments (walking back
    from the end) and lie to one side of it; sides and distances along the segment are
    tried until ``free`` (the survey area's test of a geometry against its keep-out area)
    passes the circle.
    """
    if loops <= 0 or len(leg) < 2:
        return None
    t = np.arange(1, LOOP_VERTICES + 1) / LOOP_VERTICES * 2 * math.pi
    for i in range(len(leg) - 1, 0, -1):
        a, b = leg[i - 1], leg[i]
        d = b - a
        length = float(np.hypot(*d))
        if length < 1e-6:
            continue
        u = d / length
        n = np.array([-u[1], u[0]])
        for back in (2.0 * radius, 3.5 * radius, 1.2 * radius, 5.0 * radius):
            if back > length:
                continue
            q = b - back * u
            for side in (1.0, -1.0):
                c = q + side * radius * n
                if not free(Point(c).buffer(radius, quad_segs=8)):
                    continue
                # the circle from q, counter-clockwise for side=+1 (left), clockwise else
                a0 = math.atan2(q[1] - c[1], q[0] - c[0])
                ang = a0 + side * t
                circle = c + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
                return np.vstack([leg[:i], q[None], np.tile(circle, (loops, 1)), leg[i:]])
    return None
