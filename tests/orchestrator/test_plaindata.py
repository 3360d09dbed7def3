"""The plain-data codec: exact round trips, and every kind of foreign content refused."""

import io
import json
import math
import os
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from orchestrator.plaindata import (
    PlainDataError,
    TypeRegistry,
    decode,
    encode,
    pool_dtypes,
    read_pools,
    write_pools,
)


@dataclass(frozen=True)
class Inner:
    values: np.ndarray
    label: str = "x"

    def __post_init__(self):
        if self.values.ndim != 1:
            raise ValueError("values must be 1-D")


@dataclass
class Outer:
    inner: Inner
    pair: tuple
    extra: dict = field(default_factory=dict)
    count: int = field(default=0, init=False)


REGISTRY = TypeRegistry([Inner, Outer])


class _Payload:
    """Unpickling this runs ``touch marker``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _round_trip(value, registry=REGISTRY):
    tree, pools = encode(value, registry)
    text = json.dumps(tree, allow_nan=False)  # strict JSON: non-finite floats are tagged
    return decode(json.loads(text), read_pools(write_pools(pools), pool_dtypes(pools)),
                  registry)


def test_values_come_back_exactly_with_types_and_sharing():
    shared = np.arange(6, dtype=np.int16).reshape(2, 3)
    rng = np.random.default_rng(7)
    rng.random(3)
    outer = Outer(Inner(np.array([0.1, -0.0, np.nan], dtype=np.float32)), (1, 2.5),
                  {"state": rng.bit_generator.state, 3: "int key", (1, 2): None})
    outer.count = 41
    value = {
        "outer": outer, "floats": [math.inf, -math.inf, math.nan, -0.0, 1e-310, 0.1],
        "ints": [2**128 + 1, -5, True, False], "text": "å∂ \"quoted\"",
        "arrays": [shared, shared, np.zeros((0, 4)), np.array(3.5), np.array([True, False]),
                   np.array(["DR1", "DR22"]), np.asfortranarray(np.eye(3))],
        "scalars": [np.float32(1.25), np.int64(-3), np.bool_(True)],
        "tuple": (), "list": [[], {}],
    }
    back = _round_trip(value)
    assert list(back) == list(value)
    o = back["outer"]
    assert type(o) is Outer and type(o.inner) is Inner and o.count == 41
    assert o.inner.values.dtype == np.float32
    assert o.inner.values.tobytes() == outer.inner.values.tobytes()
    assert o.pair == (1, 2.5) and type(o.pair[0]) is int
    assert o.extra[(1, 2)] is None and o.extra[3] == "int key"
    # the RNG state is plain JSON and continues the same stream
    bg = np.random.PCG64()
    bg.state = o.extra["state"]
    assert np.random.Generator(bg).random() == rng.random()
    f = back["floats"]
    assert f[0] == math.inf and f[1] == -math.inf and math.isnan(f[2])
    assert math.copysign(1, f[3]) == -1 and f[4:] == [1e-310, 0.1]
    assert back["ints"] == [2**128 + 1, -5, True, False] and type(back["ints"][2]) is bool
    a = back["arrays"]
    assert a[0] is a[1] and a[0].dtype == np.int16 and a[0].tolist() == shared.tolist()
    assert a[2].shape == (0, 4) and a[3].shape == () and a[3] == 3.5
    assert a[5].tolist() == ["DR1", "DR22"] and a[6].tolist() == np.eye(3).tolist()
    s = back["scalars"]
    assert [type(x) for x in s] == [np.float32, np.int64, np.bool_] and s[0] == 1.25
    assert back["tuple"] == () and back["list"] == [[], {}]


def test_thousands_of_arrays_go_to_one_pool_per_dtype():
    value = [np.full(5, i, dtype=np.float32) for i in range(2000)] + [np.arange(3)]
    _, pools = encode(value, REGISTRY)
    assert [p.dtype for p in pools] == [np.float32, np.arange(3).dtype]
    assert len(pools[0]) == 10_000
    assert zipfile.ZipFile(io.BytesIO(write_pools(pools))).namelist() == ["p0.npy", "p1.npy"]


@pytest.mark.parametrize("bad, where", [
    (Path("/tmp"), "value[1]: a pathlib.PosixPath"),
    (np.array([object()], dtype=object), "value[1]: an array of dtype object"),
    (pytest, "value[1]: a builtins.module"),
    (np.zeros(2, dtype=[("a", "f4")]), "value[1]: an array of dtype"),
])
def test_encoding_refuses_what_is_not_plain(bad, where):
    with pytest.raises(PlainDataError, match=where.replace("[", r"\[").replace("]", r"\]")):
        encode([1, bad], REGISTRY)


def test_an_unlisted_dataclass_is_refused_when_written():
    @dataclass
    class Stranger:
        x: int = 1

    with pytest.raises(PlainDataError, match="Stranger is not an allowed type"):
        encode({"s": Stranger()}, REGISTRY)


def _refused(tree, pools=(), match=""):
    pools = list(pools)
    with pytest.raises(PlainDataError, match=match):
        decode(tree, pools, REGISTRY)


def test_decoding_never_builds_what_the_allow_list_lacks():
    _refused({"object": "posix.system", "fields": {"command": "touch x"}},
             match="type 'posix.system' is not allowed")
    _refused({"object": "builtins.eval", "fields": {}}, match="not allowed")
    _refused({"object": f"{__name__}.Inner", "fields": {"values": {"array": [0, 0, [1]]},
                                                        "__class__": 1}},
             [np.zeros(1)], match="has no field __class__")
    _refused({"object": f"{__name__}.Inner", "fields": {"values": {"array": [0, 0, [1, 1]]}}},
             [np.zeros(1)], match="not a valid .*Inner .*1-D")  # its own validation
    _refused({"object": f"{__name__}.Inner", "fields": {}}, match="not a valid")
    _refused({"pickle": "gASV"}, match="unknown node")
    _refused({"list": [1], "tuple": [2]}, match="unknown node")
    _refused({"ref": 0}, match="a reference to nothing")
    _refused({"array": [0, 5, [10]]}, [np.zeros(12)], match="outside pool 0")
    _refused({"array": [1, 0, [1]]}, [np.zeros(1)], match="pool 1 does not exist")
    _refused({"array": [0, 0, [-1]]}, [np.zeros(1)], match="malformed shape")
    _refused({"float": "1e400"}, match="not nan, inf or -inf")
    _refused(1e400, match="must be tagged")
    _refused({"items": [[{"list": []}, 1]]}, match="a key of type list")
    deep = {"list": [1]}
    for _ in range(100_000):
        deep = {"list": [deep]}
    _refused(deep, match="nested too deeply")


def test_pools_with_objects_are_refused_and_never_unpickled(tmp_path):
    marker = tmp_path / "ran"
    payload = np.empty(1, dtype=object)
    payload[0] = _Payload(marker)
    buf = io.BytesIO()
    np.savez(buf, p0=payload)
    with pytest.raises(PlainDataError, match="refused"):
        read_pools(buf.getvalue(), ["|O"])
    with pytest.raises(PlainDataError, match="refused"):  # whatever the manifest declares
        read_pools(buf.getvalue(), ["<f8"])
    assert not marker.exists()
    assert pickle.loads(pickle.dumps(payload)) is not None and marker.exists()  # it was armed


def test_pools_must_be_declared_stored_and_one_dimensional():
    good = write_pools([np.zeros(3)])
    assert read_pools(good, ["<f8"])[0].tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(PlainDataError, match="expected a 1-D one of dtype <f4"):
        read_pools(good, ["<f4"])
    with pytest.raises(PlainDataError, match="expected"):
        read_pools(good, ["<f8", "<f8"])
    buf = io.BytesIO()
    np.savez_compressed(buf, p0=np.zeros(3))
    with pytest.raises(PlainDataError, match="compressed"):
        read_pools(buf.getvalue(), ["<f8"])
    buf = io.BytesIO()
    np.savez(buf, p0=np.zeros((2, 2)))
    with pytest.raises(PlainDataError, match="2-D"):
        read_pools(buf.getvalue(), ["<f8"])
    with pytest.raises(PlainDataError, match=r"not an \.npz"):
        read_pools(b"garbage", ["<f8"])


def test_a_moved_class_is_read_under_its_former_name_and_written_under_its_own():
    types = TypeRegistry([Inner])
    types.alias("old.place.Inner", Inner)
    tree, pools = encode(Inner(np.arange(3.0), "y"), types)
    assert tree["object"] == f"{__name__}.Inner"  # written under its own name
    old = {**tree, "object": "old.place.Inner"}
    back = decode(old, pools, types)
    assert isinstance(back, Inner) and back.label == "y"
    np.testing.assert_array_equal(back.values, np.arange(3.0))
    with pytest.raises(TypeError, match="not allowed"):
        types.alias("old.place.Outer", Outer)  # Outer is not in this allow-list
    both = TypeRegistry([Inner, Outer])
    both.alias("old.place.Inner", Inner)
    with pytest.raises(TypeError, match="names another class"):
        both.alias("old.place.Inner", Outer)


def test_checkpoints_of_the_engine_before_it_moved_still_load():
    from orchestrator.checkpoint import checkpoint_types
    from planning.ga.engine import IslandState

    assert checkpoint_types().lookup("planning.paths.ga.IslandState") is IslandState
