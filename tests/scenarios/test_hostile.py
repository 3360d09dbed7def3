"""The corpus of hostile inputs (issue 11): each refused with exit 2 and a clear message.

Every hostile input goes through the CLI entry in-process (``uavplan validate`` and, for the
corpus files, ``uavplan run``) and must be refused with exit status 2, a message naming the
problem and the field, no traceback, within 2 s of wall time and, for the big ones, with a
bounded memory peak. The files of ``hostile/`` carry their expected messages as
``# expect:`` lines (as ``broken/`` does); the big or binary inputs are generated here.
"""

import contextlib
import io
import math
import os
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator.cli import main
from planning.world import geometry
from scenarios import shipped

HOSTILE = Path(__file__).parent / "hostile"
CASES = sorted(HOSTILE.glob("*.yaml"))
TINY = shipped("tiny")
BASE = yaml.safe_load(TINY.read_text())
WALL_S = 2.0  # the bound; these refusals take well under 0.5 s here
PEAK_BYTES = 200 * 2**20  # memory bound for the big inputs (a 10^6-vertex file is 14 MB)


def _expected(path: Path) -> list[str]:
    return [
        line.split(":", 1)[1].strip()
        for line in path.read_text().splitlines()
        if line.startswith("# expect:")
    ]


@pytest.fixture(scope="module", autouse=True)
def _warm():
    """Import the CLI's machinery once, so that the timed calls measure the refusal only."""
    import orchestrator.driver  # noqa: F401  (what `uavplan run` imports first)

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["validate", str(TINY)]) == 0


def _refused(argv: list[str], capsys, *, memory: bool = False) -> str:
    """Run the CLI in-process, assert a clean, quick exit 2, and return its stderr.

    With ``memory``, a first run is traced (tracemalloc slows Python several times over, so
    it is not the timed one) and its peak must stay below ``PEAK_BYTES``.
    """
    if memory:
        tracemalloc.start()
        try:
            assert main(argv) == 2
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        capsys.readouterr()
        assert peak < PEAK_BYTES, f"peak {peak / 2**20:.0f} MiB"
    t0 = time.perf_counter()
    code = main(argv)
    wall = time.perf_counter() - t0
    out = capsys.readouterr()
    assert code == 2, (out.out, out.err)
    assert "Traceback" not in out.err + out.out
    assert wall < WALL_S, f"took {wall:.2f} s"
    return out.err


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _tiny(**changes) -> dict:
    data = yaml.safe_load(TINY.read_text())
    data.update(changes)
    return data


# --------------------------------------------------------------------------- the corpus files


def test_corpus_is_there():
    assert len(CASES) >= 15


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_validate_refuses(path, capsys):
    err = _refused(["validate", str(path)], capsys, memory=True)
    for expected in _expected(path):
        assert expected in err, (expected, err)


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_run_refuses_before_anything_is_written(path, capsys, tmp_path):
    out = tmp_path / "run"
    err = _refused(["run", str(path), "--out", str(out), "--quiet"], capsys)
    for expected in _expected(path):
        assert expected in err, (expected, err)
    assert not out.exists()


def test_tag_payloads_are_never_executed(tmp_path, capsys):
    marker = tmp_path / "executed"
    for i, tag in enumerate(
        [
            f'!!python/object/apply:os.system ["touch {marker}"]',
            f'!!python/object/apply:subprocess.call [["touch", "{marker}"]]',
            f'!!python/object/new:subprocess.Popen [["touch", "{marker}"]]',
        ]
    ):
        text = TINY.read_text().replace("name: tiny", f"name: {tag}")
        scenario = tmp_path / f"s{i}.yaml"
        scenario.write_text(text)
        assert "name: YAML tag !!python/" in _refused(["validate", str(scenario)], capsys)
    assert not marker.exists()


# --------------------------------------------------------------------------- terrain files


class _Payload:
    """Unpickling this runs ``touch marker`` (what a loader with allow_pickle=True would do)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _terrain_scenario(folder: Path, file: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return _write(folder / "scenario.yaml", _tiny(terrain={"file": file}))


def _heights() -> np.ndarray:
    return np.full((300, 300), 100.0)  # tiny's cell grid


def test_pickled_npy_is_refused_unread(tmp_path, capsys):
    marker = tmp_path / "unpickled"
    folder = tmp_path / "scn"
    scenario = _terrain_scenario(folder, "t.npy")
    payload = np.empty((300, 300), dtype=object)
    payload[0, 0] = _Payload(marker)
    np.save(folder / "t.npy", payload, allow_pickle=True)
    err = _refused(["validate", str(scenario)], capsys)
    assert "terrain.file: t.npy holds Python objects" in err
    assert not marker.exists()


def _npz(path: Path) -> None:
    with path.open("wb") as f:  # a file object: savez would add ".npz" to a name
        np.savez(f, heights=_heights())


def _text(path: Path) -> None:
    path.write_text("100 100 100\n")


def _pickle(path: Path) -> None:
    import pickle

    path.write_bytes(pickle.dumps(_heights()))


def _complex(path: Path) -> None:
    np.save(path, _heights().astype(np.complex128))


def _strings(path: Path) -> None:
    np.save(path, _heights().astype("U3"))


def _nan(path: Path) -> None:
    h = _heights()
    h[7, 9] = np.nan
    np.save(path, h)


def _inf(path: Path) -> None:
    h = _heights()
    h[299, 0] = np.inf
    np.save(path, h)


def _truncated(path: Path) -> None:
    np.save(path, _heights())
    path.write_bytes(path.read_bytes()[:5000])


def _huge_claim(path: Path) -> None:
    """A header claiming 10^12 float64 cells (8 TB) in front of a few bytes."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
    with path.open("wb") as f:
        np.lib.format.write_array_header_1_0(f, header)
        f.write(b"\0" * 64)


BAD_TERRAIN = {
    "npz": (_npz, "is not a readable .npy array"),
    "text": (_text, "is not a readable .npy array"),
    "plain_pickle": (_pickle, "is not a readable .npy array"),
    "complex": (_complex, "heights must be plain real numbers"),
    "strings": (_strings, "heights must be plain real numbers"),
    "nan": (_nan, "1 heights that are NaN or infinite (first at row 7, col 9)"),
    "inf": (_inf, "NaN or infinite (first at row 299, col 0)"),
    "truncated": (_truncated, "is not a readable .npy array"),
    "huge_claim": (_huge_claim, "does not match the ROI cell grid (300, 300)"),
}


@pytest.mark.parametrize("kind", BAD_TERRAIN)
def test_bad_terrain_file(kind, tmp_path, capsys):
    make, expected = BAD_TERRAIN[kind]
    folder = tmp_path / "scn"
    scenario = _terrain_scenario(folder, "t.npy")
    make(folder / "t.npy")
    err = _refused(["validate", str(scenario)], capsys, memory=kind == "huge_claim")
    assert "terrain.file:" in err and expected in err, err


def test_terrain_symlink_out_of_the_folder(tmp_path, capsys):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    np.save(outside / "t.npy", _heights())
    folder = tmp_path / "scn"
    scenario = _terrain_scenario(folder, "link.npy")
    (folder / "link.npy").symlink_to(outside / "t.npy")
    err = _refused(["validate", str(scenario)], capsys)
    assert "terrain.file: 'link.npy' leads outside the scenario file's folder" in err
    (folder / "sub").symlink_to(outside, target_is_directory=True)
    scenario = _terrain_scenario(folder, "sub/t.npy")
    assert "leads outside" in _refused(["validate", str(scenario)], capsys)


def test_terrain_absolute_path_outside(tmp_path, capsys):
    np.save(tmp_path / "t.npy", _heights())
    scenario = _terrain_scenario(tmp_path / "scn", str(tmp_path / "t.npy"))
    assert "leads outside the scenario file's folder" in _refused(
        ["validate", str(scenario)], capsys
    )


@pytest.mark.parametrize("where", ["sub/t.npy", "absolute", "./t.npy"])
def test_terrain_inside_the_folder_is_accepted(where, tmp_path, capsys):
    folder = tmp_path / "scn"
    rel = "t.npy" if where != "sub/t.npy" else where
    (folder / rel).parent.mkdir(parents=True, exist_ok=True)
    np.save(folder / rel, _heights())
    name = str((folder / rel).resolve()) if where == "absolute" else where
    scenario = _terrain_scenario(folder, name)
    assert main(["validate", str(scenario)]) == 0, capsys.readouterr().err


# --------------------------------------------------------------------------- sizes


def _polygon_text(n: int, cx: float = 1700.0, cy: float = 3000.0, r: float = 350.0) -> str:
    """An n-vertex simple outline: a circle with 50 ripples of 10 % (as a traced map edge)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    rr = r * (1.0 + 0.1 * np.sin(50.0 * t))
    pts = np.c_[cx + rr * np.cos(t), cy + rr * np.sin(t)]
    return "[" + ", ".join(f"[{e:.3f}, {n_:.3f}]" for e, n_ in pts) + "]"


def _with_dr1(tmp_path: Path, polygon: str, name: str = "big.yaml") -> Path:
    text = TINY.read_text()
    old = "polygon: [[1200, 2600], [2000, 2500], [2200, 3200], [1500, 3500]]"
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, f"polygon: {polygon}"))
    return path


@pytest.fixture(scope="module")
def million_vertex_file(tmp_path_factory) -> Path:
    """DR1 with 10^6 vertices (14 MB of YAML)."""
    polygon = "[" + "[1000, 2000], " * (1_000_000 - 1) + "[1001, 2001]]"  # never built
    return _with_dr1(tmp_path_factory.mktemp("million"), polygon)


@pytest.mark.parametrize("command", ["validate", "run"])
def test_million_vertex_polygon(command, million_vertex_file, capsys, tmp_path):
    argv = [command, str(million_vertex_file)]
    if command == "run":
        argv += ["--out", str(tmp_path / "run"), "--quiet"]
    err = _refused(argv, capsys, memory=True)
    assert "regions.desired[0].polygon: more than the limit of 10,000 vertices per polygon" in err


def test_vertices_in_all(tmp_path, capsys):
    data = _tiny()
    square = [[1000 + 10 * (k % 100), 2000 + 10 * (k // 100)] for k in range(9_000)]
    data["regions"]["forbidden"] = [{"id": f"FR{i}", "polygon": square} for i in range(12)]
    err = _refused(["validate", str(_write(tmp_path / "s.yaml", data))], capsys)
    assert "brings the regions to more than the limit of 100,000 vertices in all" in err
    assert "regions.forbidden[11].polygon:" in err  # 16 + 12 x 9,000 vertices


def test_too_many_regions(tmp_path, capsys):
    data = _tiny()
    tri = [[10, 10], [20, 10], [10, 20]]
    data["regions"]["forbidden"] = [{"id": f"FR{i}", "polygon": tri} for i in range(500)]
    err = _refused(["validate", str(_write(tmp_path / "s.yaml", data))], capsys)
    assert "regions.forbidden: more than the limit of 500 regions" in err


def test_too_many_uavs(tmp_path, capsys):
    data = _tiny()
    data["uavs"] = [dict(data["uavs"][0], id=f"U{i}") for i in range(101)]
    err = _refused(["validate", str(_write(tmp_path / "s.yaml", data))], capsys)
    assert "uavs: more than the limit of 100 UAVs" in err


def test_oversized_file_is_refused_unread(tmp_path, capsys):
    path = tmp_path / "huge.yaml"
    with path.open("wb") as f:
        f.truncate(2**30)  # sparse: 1 GiB that takes no disk
    err = _refused(["validate", str(path)], capsys, memory=True)
    assert "more than the limit of 32 MiB for a scenario file" in err


def test_billion_cell_roi_memory(capsys):
    err = _refused(["validate", str(HOSTILE / "roi_1e9_cells.yaml")], capsys, memory=True)
    assert "roi.cell_ft: 632460 x 632460 ft in 20 ft cells is 1e+09 cells" in err


def test_contrived_polygon_is_refused_quickly(tmp_path, capsys):
    """3,000 long parallel edges: every pair of boxes meets; the check would be quadratic."""
    m = 1_500
    pts = [p for t in range(m) for p in ((1000 + t, 1000), (1000 + t + 0.5 + 3000, 4000))]
    pts += [(1000 + m + 3000, 990), (999, 990)]
    data = _tiny()
    data["regions"]["desired"] = [{"id": "DR1", "polygon": [list(p) for p in pts]}]
    data["regions"]["forbidden"] = []
    data["uavs"] = [dict(u, min_drs=0) for u in data["uavs"]]
    err = _refused(["validate", str(_write(tmp_path / "s.yaml", data))], capsys)
    assert "regions.desired[0].polygon: too intricate to check for crossings" in err


def _one_big_dr(tmp_path: Path) -> Path:
    """A single 5,000-vertex DR over most of the ROI (60,000 cells to rasterize)."""
    data = _tiny()
    data["regions"] = {"desired": [{"id": "DR1", "polygon": yaml.safe_load(
        _polygon_text(5_000, 3000.0, 3000.0, 2500.0))}]}
    data["uavs"][1]["min_drs"] = 0
    return _write(tmp_path / "big.yaml", data)


@pytest.mark.parametrize("shape", ["among_others", "one_big"])
def test_legit_5000_vertex_polygon_validates_quickly(shape, tmp_path, capsys):
    if shape == "among_others":
        path = _with_dr1(tmp_path, _polygon_text(5_000))
    else:
        path = _one_big_dr(tmp_path)
    t0 = time.perf_counter()
    code = main(["validate", str(path)])
    wall = time.perf_counter() - t0
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "scenario tiny (version 1) is valid" in out.out
    assert wall < WALL_S, f"took {wall:.2f} s"


# --------------------------------------------------------------------------- NaN and infinity


def _numeric_paths(node, prefix=()):
    """Paths of the numeric values of tiny.yaml; one region, vertex and UAV of each kind."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _numeric_paths(value, (*prefix, key))
    elif isinstance(node, list):
        collapse = prefix[-1:] in (("desired",), ("forbidden",), ("uavs",), ("polygon",))
        for i, value in enumerate(node[:1] if collapse else node):
            yield from _numeric_paths(value, (*prefix, i))
    elif isinstance(node, int | float) and not isinstance(node, bool):
        yield prefix


NUMERIC = [*_numeric_paths(BASE), ("planner", "weights", "final_point")]


def _dotted(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _set(data, path, value):
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


def test_every_numeric_field_is_covered():
    names = {_dotted(p) for p in NUMERIC}
    assert len(NUMERIC) >= 50
    assert {"roi.cell_ft", "uavs[0].start[2]", "sensor.view_angles_deg[1]",
            "regions.forbidden[0].polygon[0][1]", "planner.weights.adapt_factor"} <= names


@pytest.mark.parametrize("value", [math.nan, math.inf], ids=["nan", "inf"])
@pytest.mark.parametrize("path", NUMERIC, ids=[_dotted(p) for p in NUMERIC])
def test_nan_and_inf_refused(path, value, tmp_path, capsys):
    if path[-1] == "max_path_length_ft" and value == math.inf:
        pytest.skip("+inf is this field's 'no limit' (its default); see test below")
    scenario = _write(tmp_path / "s.yaml", _set(_tiny(), path, value))
    err = _refused(["validate", str(scenario)], capsys)
    field = _dotted(path[:-1] if "polygon" in path else path)  # a vertex is reported whole
    assert f"{field}: " in err, err
    line = err.split(f"{field}: ", 1)[1].splitlines()[0]  # e.g. "must be a finite number, got nan"
    assert ("nan" if math.isnan(value) else "inf") in line, err


@pytest.mark.parametrize("path", [("roi", "width_ft"), ("planner", "seed"),
                                  ("regions", "desired", 0, "polygon", 0, 0)])
def test_nan_refused_by_run(path, tmp_path, capsys):
    scenario = _write(tmp_path / "s.yaml", _set(_tiny(), path, math.nan))
    err = _refused(["run", str(scenario), "--out", str(tmp_path / "run"), "--quiet"], capsys)
    assert _dotted(path[:-1] if "polygon" in path else path) in err


def test_infinite_path_length_means_no_limit(tmp_path):
    from scenarios.loader import load_scenario

    data = _set(_tiny(), ("uavs", 0, "max_path_length_ft"), math.inf)
    scenario = load_scenario(_write(tmp_path / "s.yaml", data))
    assert scenario.uavs[0].max_path_length_ft == math.inf


def test_negative_infinity_refused(tmp_path, capsys):
    data = _set(_tiny(), ("uavs", 1, "max_path_length_ft"), -math.inf)
    err = _refused(["validate", str(_write(tmp_path / "s.yaml", data))], capsys)
    assert "uavs[1].max_path_length_ft: must be a number (or .inf: no limit), got -inf" in err


# --------------------------------------------------------------------------- fast geometry


def _brute_self(poly):
    """The definition: every non-adjacent edge pair through segments_intersect."""
    k = len(poly)
    hits = []
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        if np.allclose(a, b):
            hits.append((i, (i + 1) % k))
            continue
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue
            if geometry.segments_intersect(a, b, poly[j], poly[(j + 1) % k]):
                hits.append((i, j))
    return hits


def _brute_overlap(p, q):
    for i in range(len(p)):
        for j in range(len(q)):
            if geometry.segments_intersect(p[i], p[(i + 1) % len(p)], q[j], q[(j + 1) % len(q)]):
                return True
    return bool(geometry.points_in_polygon(np.float64(p[0][0]), np.float64(p[0][1]), q)) or bool(
        geometry.points_in_polygon(np.float64(q[0][0]), np.float64(q[0][1]), p)
    )


def test_sweep_agrees_with_the_definition():
    rng = np.random.default_rng(11)
    for trial in range(600):
        k = int(rng.integers(3, 12))
        if trial % 3 == 0:
            poly = rng.uniform(0, 10, (k, 2))
        else:  # small integer grids: shared vertices, collinear and touching edges
            poly = rng.integers(0, 4, (k, 2)).astype(float) * (0.5 if trial % 3 == 2 else 1.0)
        q = rng.integers(0, 5, (int(rng.integers(3, 7)), 2)).astype(float)
        assert geometry.self_intersections(poly) == _brute_self(poly), poly
        assert geometry.polygons_overlap(poly, q) == _brute_overlap(poly, q), (poly, q)
        for pt in rng.integers(0, 4, (4, 2)).astype(float):
            expected = bool(geometry.points_in_polygon(pt[0], pt[1], poly))
            assert geometry.point_in_polygon(pt, poly) == expected


# --------------------------------------------------------------------------- origin and DEMs

ORIGIN = {"lat_deg": 36.538, "lon_deg": -84.1446, "alt_amsl_ft": 950}


@pytest.mark.parametrize(("origin", "expect"), [
    ({"lat_deg": 90, "lon_deg": 0}, "origin.lat_deg: must be in [-85, 85] deg, got 90"),
    ({"lat_deg": 10, "lon_deg": 540}, "origin.lon_deg: must be in [-180, 180] deg, got 540"),
    ({"lat_deg": ".nan", "lon_deg": 0}, "origin.lat_deg: expected a number"),
    ({"lat_deg": 10, "lon_deg": 0, "alt_amsl_ft": float("inf")},
     "origin.alt_amsl_ft: must be a finite number, got inf"),
    ({"lat_deg": 10}, "origin.lon_deg: required"),
    ([36.5, -84.1], "origin: expected a mapping"),
])
def test_bad_origin_is_refused(tmp_path, capsys, origin, expect):
    scenario = _write(tmp_path / "s.yaml", _tiny(origin=origin))
    assert expect in _refused(["validate", str(scenario)], capsys)


def _tif(path: Path, rows: int, cols: int, step: float, *, write: bool = True) -> Path:
    """A GeoTIFF of constant heights; ``write=False`` leaves every tile out (a sparse file)."""
    import rasterio
    from rasterio.transform import from_origin

    with rasterio.open(path, "w", driver="GTiff", width=cols, height=rows, count=1,
                       dtype="int16", crs="EPSG:4326", tiled=True, sparse_ok=True,
                       transform=from_origin(-84.2, 36.6, step, step)) as dst:
        if write:
            dst.write(np.full((rows, cols), 300, dtype=np.int16), 1)
    return path


def test_hostile_dems_are_refused(tmp_path, capsys):
    folder = tmp_path / "scn"
    folder.mkdir()
    # a DEM without an origin to place the ROI on it
    _tif(folder / "dem.tif", 100, 100, 0.001)
    scenario = _write(folder / "a.yaml", _tiny(terrain={"file": "dem.tif"}))
    assert "terrain.file: dem.tif is a GeoTIFF DEM" in _refused(["validate", str(scenario)],
                                                                 capsys)
    # a TIFF header with garbage behind it
    (folder / "junk.tif").write_bytes(b"II*\x00" + os.urandom(4000))
    scenario = _write(folder / "b.yaml", _tiny(terrain={"file": "junk.tif"}, origin=ORIGIN))
    assert "terrain.file: junk.tif is not a readable GeoTIFF" in _refused(
        ["validate", str(scenario)], capsys)
    # a DEM so fine that the window under the ROI would be 336 million pixels: refused unread
    _tif(folder / "fine.tif", 40000, 40000, 1e-6, write=False)
    assert (folder / "fine.tif").stat().st_size < 2**20
    scenario = _write(folder / "c.yaml", _tiny(terrain={"file": "fine.tif"},
                                              origin={**ORIGIN, "lat_deg": 36.57,
                                                      "lon_deg": -84.19}))
    err = _refused(["validate", str(scenario)], capsys, memory=True)
    assert "pixels under the ROI, more than the limit of 64,000,000" in err
