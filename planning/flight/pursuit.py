"""Pursuit geometry on a polyline, shared by the kinematic model and the 6-DOF follower.

Both the final stage's kinematic prediction (:func:`planning.paths.final.kinematics.steer`)
and the route follower that flies the 6-DOF along waypoints
(:mod:`planning.flight.guidance`) project the aircraft on a polyline *forward only* (so a
lawn-mower's next lane, close in space but far along the polyline, is not taken for the
current one) and aim at a carrot some distance ahead of the projection. These are the
numba kernels of that geometry; they are private and called from other kernels.

``_min`` and ``_max`` are Python's two-argument ``min`` and ``max`` (the first argument
unless the second is strictly smaller / larger), so NaNs go through clips as in Python.
"""

from __future__ import annotations

import math

import numba

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def _min(a, b):
    """Python's ``min(a, b)``."""
    return b if b < a else a


@numba.njit(cache=True, nogil=True)
def _max(a, b):
    """Python's ``max(a, b)``."""
    return b if b > a else a


@numba.njit(cache=True, nogil=True)
def _wrap(x):
    """``math.remainder(x, 2π)``, exactly (CPython's algorithm; in [-π, π], ties to even).

    numba has neither ``math.remainder`` nor ``math.fmod``; on non-negative operands ``%`` is
    ``fmod``, exact, and so is every step here.
    """
    absx = abs(x)
    if absx <= math.pi:  # the usual case; exact (±π, half-way, go to the even multiple 0)
        return x
    if math.isnan(x):
        return x
    if math.isinf(x):
        return math.nan  # math.remainder raises ValueError
    m = absx % _TWO_PI
    c = _TWO_PI - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:  # half-way between two multiples: the even one
        r = m - 2.0 * ((0.5 * (absx - m)) % _TWO_PI)
    return math.copysign(1.0, x) * r


@numba.njit(cache=True, nogil=True)
def _project(x, y, cum, seg, px, py, s_min, reach):
    """Forward-only projection: ``(arc length, segment)`` of the nearest point ahead.

    Searches from segment ``seg`` while ``cum[k] <= s_min + reach``, over the points at least
    ``s_min - 1`` along; the arc length is at least ``s_min`` (``s_min`` and ``seg`` unchanged
    when no point qualifies).
    """
    best_d = math.inf
    best_s = s_min
    best_k = seg
    k = seg
    last = x.shape[0] - 1
    while k < last and cum[k] <= s_min + reach:
        ax = x[k]
        ay = y[k]
        dx = x[k + 1] - ax
        dy = y[k + 1] - ay
        seg2 = dx * dx + dy * dy
        if seg2 <= 1e-12:
            u = 0.0
        else:
            u = _min(1.0, _max(0.0, ((px - ax) * dx + (py - ay) * dy) / seg2))
        s = cum[k] + u * math.sqrt(seg2)
        if s >= s_min - 1.0:
            d = math.hypot(ax + u * dx - px, ay + u * dy - py)
            if d < best_d:
                best_d = d
                best_s = _max(s, s_min)
                best_k = k
        k += 1
    return best_s, best_k


@numba.njit(cache=True, nogil=True)
def _point_at(x, y, cum, seg, s):
    """The point at arc length ``s`` (clamped), searching from segment ``seg``."""
    n = x.shape[0]
    s = _min(_max(s, 0.0), cum[n - 1])
    k = seg
    while k < n - 2 and cum[k + 1] < s:
        k += 1
    length = cum[k + 1] - cum[k]
    u = 0.0 if length <= 0 else (s - cum[k]) / length
    return x[k] + u * (x[k + 1] - x[k]), y[k] + u * (y[k + 1] - y[k])
