"""FR-aware distances between the mission's points (paper §5.3.1, SPEC §6).

The distance between two points (a UAV's start or final point, a DR center) is the length of
the shortest polyline joining them that does not cross a forbidden region (FR). Two methods:

``visibility`` (default, exact)
    Shortest paths in the visibility graph whose nodes are the points and the convex vertices
    of the FR polygons, each polygon inflated by ``inflate_ft`` so paths keep a small margin
    instead of grazing its edges; Dijkstra by :func:`scipy.sparse.csgraph.shortest_path`.
    Exact for the inflated obstacles: a shortest obstacle-avoiding polyline bends only at
    convex obstacle vertices.
``pattern-search`` (the paper's, for reproduction)
    The two points are joined by at most ``#FR + 1`` segments; the joints are placed by a
    generalized pattern search (Audet & Dennis, 2003) on the polyline length with an exact
    penalty on the length run inside an FR. The number of joints grows from 1 until a feasible
    polyline is found, as the paper describes.

Both methods avoid the same inflated polygons, so ``visibility <= pattern-search`` holds up
to rounding, and both give the straight distance when no FR is in the way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from planning.world.geometry import as_polygon, points_in_polygon

__all__ = [
    "DEFAULT_INFLATE_FT",
    "METHODS",
    "DistanceTable",
    "distance_matrix",
    "inflate_polygon",
    "inside_length",
]

Method = Literal["visibility", "pattern-search"]
METHODS: tuple[str, ...] = ("visibility", "pattern-search")
DEFAULT_INFLATE_FT = 10.0
_MAX_MITRE = 4.0  # cap of the mitre length, in units of inflate_ft (sharp vertices)
_PENALTY = 100.0  # pattern search: cost per foot flown inside an FR (exact penalty)
_CHUNK = 2048  # segments per vectorized crossing test


@dataclass(frozen=True, eq=False)
class DistanceTable:
    """Distances and polylines between all points of a mission.

    Attributes
    ----------
    ids : tuple of str
        Point ids, in matrix order (e.g. ``UAV1.start``, ``DR3``, ``UAV1.final``).
    distance_ft : numpy.ndarray
        ``(P, P)`` symmetric matrix of polyline lengths, read-only.
    waypoints : tuple of tuple of numpy.ndarray
        ``waypoints[i][j]`` is the ``(k, 2)`` polyline from point ``i`` to point ``j``, end
        points included; ``waypoints[j][i]`` is the same polyline reversed.
    method : str
        ``"visibility"`` or ``"pattern-search"``.
    """

    ids: tuple[str, ...]
    distance_ft: np.ndarray
    waypoints: tuple[tuple[np.ndarray, ...], ...]
    method: str

    def __post_init__(self):
        d = np.asarray(self.distance_ft, dtype=np.float64)
        p = len(self.ids)
        if d.shape != (p, p):
            raise ValueError(f"distance_ft has shape {d.shape}, expected ({p}, {p})")
        if len(self.waypoints) != p or any(len(row) != p for row in self.waypoints):
            raise ValueError("waypoints must be a P x P nested tuple")
        d = d.copy()
        d.flags.writeable = False
        object.__setattr__(self, "distance_ft", d)

    def index(self, point_id: str) -> int:
        """Matrix index of ``point_id``."""
        return self.ids.index(point_id)

    def rows(self) -> list[dict]:
        """One row per ordered pair, for the ``distances`` table of SPEC §9."""
        return [
            {
                "from_id": self.ids[i],
                "to_id": self.ids[j],
                "distance_ft": float(self.distance_ft[i, j]),
                "method": self.method,
                "waypoints": self.waypoints[i][j].tolist(),
            }
            for i in range(len(self.ids))
            for j in range(len(self.ids))
            if i != j
        ]


def distance_matrix(
    points: np.ndarray,
    ids: Sequence[str],
    forbidden: Sequence[np.ndarray],
    method: Method = "visibility",
    inflate_ft: float = DEFAULT_INFLATE_FT,
) -> DistanceTable:
    """FR-avoiding shortest-polyline distances between all pairs of ``points`` (§5.3.1).

    Parameters
    ----------
    points : numpy.ndarray
        ``(P, 2)`` (east_ft, north_ft) of the points.
    ids : sequence of str
        ``P`` unique point ids.
    forbidden : sequence of numpy.ndarray
        FR polygons, each ``(k, 2)``.
    method : {"visibility", "pattern-search"}
        Exact visibility graph (default) or the paper's pattern search.
    inflate_ft : float
        Margin by which every FR is grown before planning around it (>= 0).

    Returns
    -------
    DistanceTable

    Raises
    ------
    ValueError
        On bad shapes, duplicate ids, an unknown method, or a point inside an (inflated) FR.
    """
    pts = np.asarray(points, dtype=np.float64)
    ids = tuple(ids)
    _check_inputs(pts, ids, method, inflate_ft)
    polys = [inflate_polygon(as_polygon(fr), inflate_ft) for fr in forbidden]
    _check_points_outside(pts, ids, polys)
    if method == "visibility":
        dist, paths = _visibility(pts, polys)
    else:
        dist, paths = _pattern_search_all(pts, polys)
    waypoints = tuple(tuple(paths[i][j] for j in range(len(pts))) for i in range(len(pts)))
    return DistanceTable(ids=ids, distance_ft=dist, waypoints=waypoints, method=method)


def _check_inputs(pts: np.ndarray, ids: tuple[str, ...], method: str, inflate_ft: float):
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must be (P, 2), got shape {pts.shape}")
    if len(ids) != len(pts):
        raise ValueError(f"{len(ids)} ids for {len(pts)} points")
    if len(set(ids)) != len(ids):
        raise ValueError("point ids must be unique")
    if method not in METHODS:
        raise ValueError(f"unknown distance method {method!r}; expected one of {METHODS}")
    if not np.isfinite(inflate_ft) or inflate_ft < 0:
        raise ValueError(f"inflate_ft must be >= 0, got {inflate_ft}")


def _check_points_outside(pts: np.ndarray, ids: tuple[str, ...], polys: list[np.ndarray]):
    for k, poly in enumerate(polys):
        inside = points_in_polygon(pts[:, 0], pts[:, 1], poly)
        if inside.any():
            i = int(np.flatnonzero(inside)[0])
            raise ValueError(f"point {ids[i]} lies inside forbidden region #{k} (inflated)")


# --------------------------------------------------------------------------- geometry


def _ccw(poly: np.ndarray) -> np.ndarray:
    e, n = poly[:, 0], poly[:, 1]
    signed = float(np.dot(e, np.roll(n, -1)) - np.dot(n, np.roll(e, -1)))
    return poly if signed >= 0 else poly[::-1].copy()


def inflate_polygon(poly: np.ndarray, margin: float) -> np.ndarray:
    """Grow a simple polygon by moving each vertex outward along its angle bisector.

    The mitre offset: every edge moves out by ``margin``; at very sharp vertices the mitre is
    capped at ``4 * margin`` (the vertex then moves less, still strictly outward).

    Parameters
    ----------
    poly : numpy.ndarray
        ``(k, 2)`` simple polygon, either orientation.
    margin : float
        Offset distance in ft (0 returns the polygon unchanged, counter-clockwise).

    Returns
    -------
    numpy.ndarray
        ``(k, 2)`` counter-clockwise polygon.
    """
    poly = _ccw(np.asarray(poly, dtype=np.float64))
    if margin == 0:
        return poly
    e_in = poly - np.roll(poly, 1, axis=0)
    e_out = np.roll(poly, -1, axis=0) - poly
    e_in /= np.linalg.norm(e_in, axis=1, keepdims=True)
    e_out /= np.linalg.norm(e_out, axis=1, keepdims=True)
    # Outward normals of a counter-clockwise polygon point to the right of each edge.
    n_in = np.column_stack([e_in[:, 1], -e_in[:, 0]])
    n_out = np.column_stack([e_out[:, 1], -e_out[:, 0]])
    bis = n_in + n_out
    norm = np.linalg.norm(bis, axis=1, keepdims=True)
    bis = np.where(norm > 1e-12, bis / np.maximum(norm, 1e-12), n_in)
    cos_half = np.maximum(np.sum(bis * n_in, axis=1), 1.0 / _MAX_MITRE)
    return poly + bis * (margin / cos_half)[:, None]


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _boundary_distance(x: np.ndarray, p: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Distance from points ``x (..., 2)`` to the polygon edges ``p + s e``, ``s`` in [0, 1]."""
    rel = x[..., None, :] - p  # (..., K, 2)
    s = np.clip(np.sum(rel * e, axis=-1) / np.sum(e * e, axis=-1), 0.0, 1.0)
    gap = rel - s[..., None] * e
    return np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=-1))


def inside_length(a: np.ndarray, b: np.ndarray, poly: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Length of each segment ``a[s] -> b[s]`` that runs through the interior of ``poly``.

    Each segment is cut at every parameter where it meets an edge or passes a vertex; every
    piece then lies wholly inside or outside, decided by its midpoint (a midpoint within
    ``tol`` of the boundary counts as outside, so running along an edge is allowed).

    Parameters
    ----------
    a, b : numpy.ndarray
        ``(S, 2)`` segment end points.
    poly : numpy.ndarray
        ``(K, 2)`` simple polygon.
    tol : float
        Boundary tolerance in ft.

    Returns
    -------
    numpy.ndarray
        ``(S,)`` lengths in ft.
    """
    d = b - a
    p = poly
    e = np.roll(poly, -1, axis=0) - p
    ap = p[None, :, :] - a[:, None, :]  # (S, K, 2)
    dd = np.maximum(np.sum(d * d, axis=1), 1e-300)
    length = np.sqrt(dd)
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = _cross(d[:, None, :], e[None, :, :])
        t = _cross(ap, e[None, :, :]) / denom
        u = _cross(ap, d[:, None, :]) / denom
    crossing = (np.abs(denom) > 1e-12 * length[:, None]) & (u >= 0) & (u <= 1)
    crossing &= (t > 0) & (t < 1)
    tv = np.sum(ap * d[:, None, :], axis=2) / dd[:, None]  # vertex projections
    on_seg = np.abs(_cross(d[:, None, :], ap)) <= tol * length[:, None]
    on_seg &= (tv > 0) & (tv < 1)
    cuts = np.concatenate(
        [
            np.zeros((len(a), 1)),
            np.where(crossing, t, 2.0),
            np.where(on_seg, tv, 2.0),
            np.ones((len(a), 1)),
        ],
        axis=1,
    )
    cuts.sort(axis=1)
    lo, hi = cuts[:, :-1], cuts[:, 1:]
    valid = (hi <= 1.0) & (hi > lo)
    mid = a[:, None, :] + (0.5 * (lo + hi))[..., None] * d[:, None, :]
    inside = points_in_polygon(mid[..., 0], mid[..., 1], poly)
    inside &= _boundary_distance(mid, p, e) > tol
    return np.sum(np.where(valid & inside, hi - lo, 0.0), axis=1) * length


def _blocked_length(a: np.ndarray, b: np.ndarray, polys: list[np.ndarray]) -> np.ndarray:
    """Total length of each segment inside any polygon; polygons far away are skipped."""
    total = np.zeros(len(a))
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    for poly in polys:
        pmin, pmax = poly.min(axis=0), poly.max(axis=0)
        near = np.flatnonzero(np.all((lo <= pmax) & (hi >= pmin), axis=1))
        for start in range(0, len(near), _CHUNK):  # bounded memory on large graphs
            rows = near[start : start + _CHUNK]
            total[rows] += inside_length(a[rows], b[rows], poly)
    return total


# --------------------------------------------------------------------------- visibility


def _convex_vertices(polys: list[np.ndarray]) -> np.ndarray:
    """Convex vertices of the (counter-clockwise) polygons, not inside another polygon."""
    nodes, owner = [], []
    for k, poly in enumerate(polys):
        e_in = poly - np.roll(poly, 1, axis=0)
        e_out = np.roll(poly, -1, axis=0) - poly
        convex = poly[_cross(e_in, e_out) > 0]
        nodes.append(convex)
        owner.append(np.full(len(convex), k))
    if not nodes:
        return np.zeros((0, 2))
    cand, owner = np.concatenate(nodes), np.concatenate(owner)
    keep = np.ones(len(cand), dtype=bool)
    for k, poly in enumerate(polys):  # a vertex is on its own polygon's boundary: skip that one
        other = owner != k
        keep[other] &= ~points_in_polygon(cand[other, 0], cand[other, 1], poly)
    return cand[keep]


def _visibility(pts: np.ndarray, polys: list[np.ndarray]):
    from scipy.sparse import csr_matrix  # scipy's import is 0.2-0.6 s: only where used
    from scipy.sparse.csgraph import shortest_path

    nodes = np.concatenate([pts, _convex_vertices(polys)])
    n = len(nodes)
    i, j = np.triu_indices(n, k=1)
    seg = np.linalg.norm(nodes[j] - nodes[i], axis=1)
    free = _blocked_length(nodes[i], nodes[j], polys) <= 1e-6
    # Coincident points (e.g. a shared start and final point) get a tiny positive weight so
    # the sparse graph keeps the edge; lengths are recomputed from the polylines below.
    w = np.maximum(seg[free], 1e-9)
    graph = csr_matrix((w, (i[free], j[free])), shape=(n, n))
    p = len(pts)
    _, pred = shortest_path(graph, directed=False, indices=np.arange(p), return_predecessors=True)
    paths = [[None] * p for _ in range(p)]
    dist = np.zeros((p, p))
    for a in range(p):
        paths[a][a] = pts[[a]].copy()
        for b in range(a + 1, p):
            poly = _walk(pred[a], a, b, nodes)
            paths[a][b], paths[b][a] = poly, poly[::-1].copy()
            dist[a, b] = dist[b, a] = _polyline_length(poly)
    return dist, paths


def _walk(pred: np.ndarray, src: int, dst: int, nodes: np.ndarray) -> np.ndarray:
    if pred[dst] < 0:
        raise ValueError("a point is enclosed by forbidden regions and cannot be reached")
    order = [dst]
    while order[-1] != src:
        order.append(int(pred[order[-1]]))
    return nodes[order[::-1]].copy()


def _polyline_length(poly: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))


# --------------------------------------------------------------------------- pattern search


def _pattern_search_all(pts: np.ndarray, polys: list[np.ndarray]):
    p = len(pts)
    paths = [[None] * p for _ in range(p)]
    dist = np.zeros((p, p))
    cache: dict[bytes, np.ndarray] = {}
    for a in range(p):
        paths[a][a] = pts[[a]].copy()
        for b in range(a + 1, p):
            key = np.concatenate([pts[a], pts[b]]).tobytes()
            if key not in cache:
                cache[key] = _pattern_search_pair(pts[a], pts[b], polys)
            poly = cache[key]
            paths[a][b], paths[b][a] = poly, poly[::-1].copy()
            dist[a, b] = dist[b, a] = _polyline_length(poly)
    return dist, paths


def _pattern_search_pair(a: np.ndarray, b: np.ndarray, polys: list[np.ndarray]) -> np.ndarray:
    """Fewest-joint feasible polyline ``a -> b`` found by pattern search (§5.3.1)."""
    straight = np.array([a, b])
    if _blocked_length(straight[:1], straight[1:], polys)[0] <= 1e-6:
        return straight
    span = max(float(np.linalg.norm(b - a)), 1.0)
    for joints in range(1, len(polys) + 1):
        best = None
        for x0 in _start_points(a, b, joints, polys):
            x = generalized_pattern_search(
                lambda xs, j=joints: _penalized_length(xs, a, b, j, polys),
                x0,
                delta0=span / 8.0,
                delta_min=1e-4 * span,
            )
            poly = _as_polyline(x[None, :], a, b, joints)[0]
            if _polyline_blocked(poly, polys) <= 1e-6:
                length = _polyline_length(poly)
                if best is None or length < best[0]:
                    best = (length, poly)
        if best is not None:
            return best[1]
    raise ValueError(f"pattern search found no FR-free polyline from {a} to {b}")


def _start_points(a: np.ndarray, b: np.ndarray, joints: int, polys: list[np.ndarray]):
    """Deterministic starts: joints on the chord, pushed sideways by fractions of its span.

    The push of ``0.5`` chord lengths and more clears the FRs that block the chord in most
    layouts; both sides are tried because either may be the shorter detour.
    """
    d = b - a
    span = float(np.linalg.norm(d))
    normal = np.array([-d[1], d[0]]) / max(span, 1e-12)
    s = np.arange(1, joints + 1) / (joints + 1)
    bump = np.sin(np.pi * s)  # one bulge: the joints form an arc around the obstacles
    for side in (0.25, -0.25, 0.6, -0.6):
        yield (a + s[:, None] * d + side * span * bump[:, None] * normal).ravel()


def _as_polyline(xs: np.ndarray, a: np.ndarray, b: np.ndarray, joints: int) -> np.ndarray:
    """``(B, 2*joints)`` joint vectors -> ``(B, joints + 2, 2)`` polylines."""
    mid = xs.reshape(len(xs), joints, 2)
    ends_a = np.broadcast_to(a, (len(xs), 1, 2))
    ends_b = np.broadcast_to(b, (len(xs), 1, 2))
    return np.concatenate([ends_a, mid, ends_b], axis=1)


def _polyline_blocked(poly: np.ndarray, polys: list[np.ndarray]) -> float:
    return float(_blocked_length(poly[:-1], poly[1:], polys).sum())


def _penalized_length(xs: np.ndarray, a, b, joints: int, polys: list[np.ndarray]) -> np.ndarray:
    """Polyline length plus ``_PENALTY`` times its length inside FRs, for a batch ``xs``."""
    lines = _as_polyline(xs, a, b, joints)
    starts = lines[:, :-1].reshape(-1, 2)
    ends = lines[:, 1:].reshape(-1, 2)
    seg = np.linalg.norm(ends - starts, axis=1)
    bad = _blocked_length(starts, ends, polys)
    return (seg + _PENALTY * bad).reshape(len(xs), joints + 1).sum(axis=1)


def generalized_pattern_search(f, x0: np.ndarray, delta0: float, delta_min: float,
                               max_iter: int = 2000) -> np.ndarray:
    """Minimize ``f`` by a generalized pattern search (Audet & Dennis, 2003).

    Poll set: the positive spanning set ``{+e_i, -e_i}`` scaled by the mesh size; the whole
    poll is evaluated as one batch and its best point accepted if it improves. A successful
    poll doubles the mesh size, an unsuccessful one halves it; stop below ``delta_min``.

    Parameters
    ----------
    f : callable
        ``f(X) -> values`` for a batch ``X`` of shape ``(B, n)``.
    x0 : numpy.ndarray
        ``(n,)`` start.
    delta0, delta_min : float
        Initial and final mesh size.
    max_iter : int
        Iteration cap.

    Returns
    -------
    numpy.ndarray
        The best point found.
    """
    x = np.asarray(x0, dtype=np.float64).copy()
    fx = float(f(x[None, :])[0])
    n = len(x)
    dirs = np.concatenate([np.eye(n), -np.eye(n)])
    delta = delta0
    for _ in range(max_iter):
        if delta < delta_min:
            break
        trial = x + delta * dirs
        values = f(trial)
        k = int(np.argmin(values))
        if values[k] < fx - 1e-12:
            x, fx = trial[k], float(values[k])
            delta = min(2.0 * delta, delta0)
        else:
            delta *= 0.5
    return x
