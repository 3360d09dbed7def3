"""Plain data to a JSON manifest and numpy arrays, and back, without ever running the file's code.

A value is *plain* when it is built from ``None``, ``bool``, ``int``, ``float``, ``str``,
lists, tuples and dicts of plain values, numpy arrays and scalars of a numeric, boolean or
string dtype, and dataclass instances of an explicit allow-list (:class:`TypeRegistry`) whose
fields are plain. :func:`encode` turns one into

- a *manifest*: a JSON-ready tree; a scalar stays itself, every other node is a one-key
  mapping saying what it is (``{"list": [...]}``, ``{"tuple": [...]}``, ``{"dict": {...}}``,
  ``{"items": [[k, v], ...]}`` for a dict with keys other than strings, ``{"float": "nan"}``
  for a non-finite float, ``{"array": [pool, offset, shape]}``, ``{"scalar": [pool,
  offset]}``, ``{"object": name, "fields": {...}}``); an array or object met a second time is
  ``{"ref": k}``, the first time carrying ``"id": k``, so sharing survives (as with pickle);
- *pools*: one flat array per dtype holding every array of that dtype end to end, so a
  checkpoint of thousands of small arrays is a handful of ``.npz`` members.

:func:`decode` rebuilds the value. It looks a class up by its name in the registry, never
imports anything, builds it through its constructor (so it validates itself) and refuses —
with :class:`PlainDataError` naming the place in the tree — any node it does not know, a type
outside the allow-list, a field the class does not have, a pool of a dtype it does not allow
(object arrays above all: they are pickles), an array outside its pool, a reference to
nothing. The pools are read with ``numpy.load(..., allow_pickle=False)`` from an ``.npz``
whose members must be stored uncompressed (:func:`read_pools`).
"""

from __future__ import annotations

import dataclasses
import io
import math
import zipfile
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from results.runinfo import JsonValue

__all__ = ["PlainDataError", "TypeRegistry", "decode", "encode", "pool_dtypes", "read_pools",
           "write_pools"]

#: numpy dtype kinds a pool may have: booleans, integers, floats, complex, strings.
ALLOWED_KINDS = frozenset("biufcUS")
_NODES = ("list", "tuple", "dict", "items", "float", "array", "scalar", "object", "ref")
_FLOATS = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


class PlainDataError(ValueError):
    """A value is not plain data of the allow-list, or a manifest or pool file is refused."""


class TypeRegistry:
    """The allow-list: the dataclasses a manifest may name, each under a fixed name.

    Parameters
    ----------
    classes : iterable of type
        Dataclasses; each is named ``module.QualName``.

    Raises
    ------
    TypeError
        If a class is not a dataclass or two classes have the same name.
    """

    def __init__(self, classes: Iterable[type]):
        self._by_name: dict[str, type] = {}
        self._by_class: dict[type, str] = {}
        for cls in classes:
            self.add(cls)

    def add(self, cls: type) -> None:
        """Allow ``cls`` (see the class docstring for the errors)."""
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            raise TypeError(f"{cls!r} is not a dataclass")
        name = f"{cls.__module__}.{cls.__qualname__}"
        if self._by_name.get(name, cls) is not cls:
            raise TypeError(f"two classes named {name}")
        self._by_name[name] = cls
        self._by_class[cls] = name

    def name_of(self, cls: type) -> str | None:
        """The name of an allowed class, or ``None``."""
        return self._by_class.get(cls)

    def lookup(self, name) -> type | None:
        """The allowed class of that name (or of a former name), or ``None``."""
        return self._by_name.get(name) if isinstance(name, str) else None

    def alias(self, old_name: str, cls: type) -> None:
        """Read ``old_name`` as the allowed class ``cls`` (a class that moved).

        Writing keeps ``cls``'s own name.

        Raises
        ------
        TypeError
            If ``cls`` is not allowed or ``old_name`` names another class.
        """
        if cls not in self._by_class:
            raise TypeError(f"{cls!r} is not allowed")
        if self._by_name.get(old_name, cls) is not cls:
            raise TypeError(f"{old_name} names another class")
        self._by_name[old_name] = cls

    def __contains__(self, cls) -> bool:
        return cls in self._by_class

    def names(self) -> list[str]:
        """Every allowed name, sorted."""
        return sorted(self._by_name)


# --------------------------------------------------------------------------- encoding


class _Encoder:
    def __init__(self, registry: TypeRegistry):
        self.registry = registry
        self.pools: dict[str, list[np.ndarray]] = {}  # dtype.str -> arrays, in order
        self.sizes: dict[str, int] = {}
        self.memo: dict[int, tuple[object, dict]] = {}  # id -> (the object: kept alive, node)
        self.ids = 0

    def node(self, v, where: str):
        t = type(v)
        if v is None or t is bool or t is int or t is str:
            return v
        if t is float:
            return v if math.isfinite(v) else {"float": repr(v)}
        seen = self.memo.get(id(v))
        if seen is not None:
            node = seen[1]
            if "id" not in node:
                node["id"], self.ids = self.ids, self.ids + 1
            return {"ref": node["id"]}
        if t is list or t is tuple:
            items = [self.node(x, f"{where}[{i}]") for i, x in enumerate(v)]
            return {t.__name__: items}
        if t is dict:
            if all(type(k) is str for k in v):
                return {"dict": {k: self.node(x, f"{where}[{k!r}]") for k, x in v.items()}}
            return {"items": [[self.node(k, f"{where}.key"), self.node(x, f"{where}[{k!r}]")]
                              for k, x in v.items()]}
        if t is np.ndarray or isinstance(v, np.generic):
            return self._remember(v, self._array(v, where))
        name = self.registry.name_of(t)
        if name is not None:
            node = {"object": name}
            self._remember(v, node)
            node["fields"] = {f.name: self.node(getattr(v, f.name), f"{where}.{f.name}")
                              for f in dataclasses.fields(v)}
            return node
        what = (f"{t.__module__}.{t.__qualname__} is not an allowed type"
                if dataclasses.is_dataclass(v) else f"a {t.__module__}.{t.__qualname__}")
        raise PlainDataError(f"{where}: {what}: not plain data (allowed classes: "
                             f"{', '.join(self.registry.names())})")

    def _remember(self, v, node: dict) -> dict:
        self.memo[id(v)] = (v, node)
        return node

    def _array(self, v, where: str) -> dict:
        scalar = isinstance(v, np.generic)
        a = np.asarray(v)
        if a.dtype.kind not in ALLOWED_KINDS:
            raise PlainDataError(f"{where}: an array of dtype {a.dtype} is not plain data "
                                 f"(dtype kinds {''.join(sorted(ALLOWED_KINDS))} only)")
        key = a.dtype.str
        offset = self.sizes.get(key, 0)
        self.pools.setdefault(key, []).append(a.reshape(-1))
        self.sizes[key] = offset + a.size
        pool = list(self.pools).index(key)
        if scalar:
            return {"scalar": [pool, offset]}
        return {"array": [pool, offset, list(a.shape)]}

    def finished_pools(self) -> list[np.ndarray]:
        return [np.concatenate(parts) if len(parts) > 1 else np.ascontiguousarray(parts[0])
                for parts in self.pools.values()]


def encode(value, registry: TypeRegistry) -> tuple[JsonValue, list[np.ndarray]]:
    """``(manifest tree, pools)`` of a plain value (module docstring).

    Raises
    ------
    PlainDataError
        Naming the first part of ``value`` that is not plain data of ``registry``.
    """
    enc = _Encoder(registry)
    tree = enc.node(value, "value")
    return tree, enc.finished_pools()


# --------------------------------------------------------------------------- decoding


class _Decoder:
    def __init__(self, registry: TypeRegistry, pools: list[np.ndarray]):
        self.registry = registry
        self.pools = pools
        self.built: dict[int, object] = {}

    def value(self, node, where: str):
        t = type(node)
        if node is None or t is bool or t is int or t is str:
            return node
        if t is float:
            if not math.isfinite(node):
                raise PlainDataError(f"{where}: a non-finite number must be tagged")
            return node
        if t is not dict or len(node) not in (1, 2, 3):
            raise PlainDataError(f"{where}: not a node of a checkpoint manifest")
        kinds = [k for k in node if k in _NODES]
        if len(kinds) != 1:
            raise PlainDataError(f"{where}: unknown node {sorted(node)}")
        kind = kinds[0]
        extra = set(node) - {kind, "id", "fields"}
        if extra or ("fields" in node) != (kind == "object") or (
                "id" in node and kind not in ("array", "scalar", "object")):
            raise PlainDataError(f"{where}: malformed {kind} node")
        body = node[kind]
        if kind == "ref":
            if type(body) is not int or body not in self.built:
                raise PlainDataError(f"{where}: a reference to nothing ({body!r})")
            return self.built[body]
        if kind == "float":
            if body not in _FLOATS:
                raise PlainDataError(f"{where}: {body!r} is not nan, inf or -inf")
            return _FLOATS[body]
        if kind in ("list", "tuple"):
            if type(body) is not list:
                raise PlainDataError(f"{where}: a {kind} node holds no list")
            items = [self.value(x, f"{where}[{i}]") for i, x in enumerate(body)]
            return items if kind == "list" else tuple(items)
        if kind == "dict":
            if type(body) is not dict:
                raise PlainDataError(f"{where}: a dict node holds no mapping")
            return {k: self.value(x, f"{where}[{k!r}]") for k, x in body.items()}
        if kind == "items":
            if type(body) is not list or any(type(p) is not list or len(p) != 2 for p in body):
                raise PlainDataError(f"{where}: an items node holds no [key, value] pairs")
            out = {}
            for k, x in body:
                key = self.value(k, f"{where}.key")
                try:
                    out[key] = self.value(x, f"{where}[{key!r}]")
                except TypeError:  # an unhashable key
                    raise PlainDataError(f"{where}: a key of type {type(key).__name__}") from None
            return out
        if kind in ("array", "scalar"):
            out = self._array(kind, body, where)
        else:
            out = self._object(body, node["fields"], where)
        if "id" in node:
            if type(node["id"]) is not int or node["id"] in self.built:
                raise PlainDataError(f"{where}: a bad or repeated id {node['id']!r}")
            self.built[node["id"]] = out
        return out

    def _array(self, kind: str, body, where: str):
        n_parts = 3 if kind == "array" else 2
        if type(body) is not list or len(body) != n_parts or any(
                type(x) is not int or x < 0 for x in body[:2]):
            raise PlainDataError(f"{where}: malformed {kind} node")
        pool, offset = body[0], body[1]
        shape = body[2] if kind == "array" else []
        if type(shape) is not list or any(type(d) is not int or d < 0 for d in shape):
            raise PlainDataError(f"{where}: malformed shape {shape!r}")
        if pool >= len(self.pools):
            raise PlainDataError(f"{where}: pool {pool} does not exist")
        data = self.pools[pool]
        size = math.prod(shape)
        if offset + size > len(data):
            raise PlainDataError(f"{where}: elements {offset}..{offset + size} are outside "
                                 f"pool {pool} ({len(data)} elements)")
        a = data[offset:offset + size].reshape(shape).copy()
        return a[()] if kind == "scalar" else a

    def _object(self, name, fields, where: str):
        cls = self.registry.lookup(name)
        if cls is None:
            raise PlainDataError(f"{where}: type {name!r} is not allowed in a checkpoint "
                                 f"(allowed: {', '.join(self.registry.names())})")
        if type(fields) is not dict:
            raise PlainDataError(f"{where}: the fields of {name} are not a mapping")
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(fields) - set(known))
        if unknown:
            raise PlainDataError(f"{where}: {name} has no field {', '.join(unknown)}")
        values = {k: self.value(v, f"{where}.{k}") for k, v in fields.items()}
        init = {k: v for k, v in values.items() if known[k].init}
        try:
            obj = cls(**init)
        except Exception as exc:  # a missing field, a value its validation refuses
            raise PlainDataError(f"{where}: not a valid {name} ({exc})") from None
        for k, v in values.items():
            if not known[k].init:
                object.__setattr__(obj, k, v)
        return obj


def decode(tree, pools: list[np.ndarray], registry: TypeRegistry):
    """The value :func:`encode` made ``(tree, pools)`` of.

    Raises
    ------
    PlainDataError
        Naming the node that is refused (module docstring).
    """
    try:
        return _Decoder(registry, pools).value(tree, "value")
    except RecursionError:
        raise PlainDataError("value: nested too deeply") from None


# --------------------------------------------------------------------------- pool files


def write_pools(pools: list[np.ndarray]) -> bytes:
    """The pools as ``.npz`` bytes (uncompressed members ``p0``, ``p1``, ...)."""
    buf = io.BytesIO()
    np.savez(buf, **{f"p{i}": p for i, p in enumerate(pools)})
    return buf.getvalue()


def read_pools(data: bytes, dtypes: list) -> list[np.ndarray]:
    """The pools of ``.npz`` bytes, each of the declared dtype (``dtype.str``).

    Loaded with ``allow_pickle=False``; every member must be a stored (uncompressed)
    ``p<i>.npy`` of a 1-D array of an allowed, declared dtype.

    Raises
    ------
    PlainDataError
        If the file is not such an ``.npz``.
    """
    if type(dtypes) is not list or any(type(d) is not str for d in dtypes):
        raise PlainDataError("the manifest's pool dtypes are not a list of strings")
    expected = {f"p{i}.npy" for i in range(len(dtypes))}
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            infos = z.infolist()
    except zipfile.BadZipFile as exc:
        raise PlainDataError(f"the arrays are not an .npz file ({exc})") from None
    names = {i.filename for i in infos}
    if names != expected or len(infos) != len(expected):
        raise PlainDataError(f"the .npz holds {sorted(names)}, expected {sorted(expected)}")
    if any(i.compress_type != zipfile.ZIP_STORED for i in infos):
        raise PlainDataError("the .npz has compressed members (a checkpoint's are stored)")
    out = []
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            for i, want in enumerate(dtypes):
                a = npz[f"p{i}"]
                if a.dtype.str != want or a.dtype.kind not in ALLOWED_KINDS or a.ndim != 1:
                    raise PlainDataError(f"pool p{i}: a {a.ndim}-D array of dtype {a.dtype}, "
                                         f"expected a 1-D one of dtype {want}")
                out.append(a)
    except PlainDataError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:  # e.g. object arrays
        raise PlainDataError(f"the .npz is refused ({exc})") from None
    return out


def pool_dtypes(pools: list[np.ndarray]) -> list[str]:
    """``dtype.str`` of each pool (what :func:`read_pools` is told to expect)."""
    return [p.dtype.str for p in pools]
