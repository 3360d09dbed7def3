"""Where numba keeps the compiled kernels of ``planning/``: once per machine, keyed by content.

numba's own cache (``cache=True``) lives beside each source file and is keyed on that file's
path and content only. Two things go wrong with that for this package:

- kernels inline ``njit`` helpers from other modules (the flight model's scalar functions,
  :func:`planning.world.terrain.bilinear_height`, the footprint kernel), so editing a helper
  would leave stale machine code in its callers' cache files;
- a copy of the same code at another path — a ``ray job submit`` working directory, a fresh
  clone, a non-editable install — starts with no cache and compiles every kernel again
  (a minute or more per process on two cores).

:class:`PlanningCacheLocator` fixes both: every kernel of ``planning/`` is cached under
``<cache root>/numba/<fingerprint>/<module path>/``, where the fingerprint is the SHA-256 of
the sources the compiled code can depend on: every module that defines a kernel, and every
``planning`` module those import, transitively (constants and inlined helpers come from
there). Every copy of the same code shares one cache; an edit to any of those files moves every
kernel to a new, empty folder, while an edit to pure-Python modules that no kernel module
imports (the GA stages, say) keeps the cache. The cache root is ``$UAVPLAN_CACHE`` or
``~/.cache/uavplan`` (the autopilot's gain tables live there too); when it is not writable,
numba's default locators take over. Only the newest :data:`KEEP` fingerprints are kept.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path

from numba.core.caching import CacheImpl, InTreeCacheLocator

__all__ = ["KEEP", "PlanningCacheLocator", "cache_root", "fingerprint", "install", "kernel_sources"]

#: Fingerprint folders kept under ``<cache root>/numba`` (the newest by modification time).
KEEP = 8

_PACKAGE = Path(__file__).resolve().parent
#: A module defines a kernel: ``@njit``, ``@numba.njit`` or ``njit(...)`` assigned.
_KERNEL = re.compile(r"@(?:numba\.)?njit\b|=\s*(?:numba\.)?njit\(")
_FINGERPRINT: str | None = None


def cache_root() -> Path:
    """``$UAVPLAN_CACHE`` or ``~/.cache/uavplan``."""
    env = os.environ.get("UAVPLAN_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "uavplan"


def fingerprint(package_dir: Path = _PACKAGE) -> str:
    """SHA-256 (16 hex digits) of the sources the package's kernels depend on (see above)."""
    global _FINGERPRINT
    if package_dir == _PACKAGE and _FINGERPRINT is not None:
        return _FINGERPRINT
    digest = hashlib.sha256()
    for path in _known_sources(package_dir):
        digest.update(path.relative_to(package_dir).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    value = digest.hexdigest()[:16]
    if package_dir == _PACKAGE:
        _FINGERPRINT = value
    return value


def kernel_sources(package_dir: Path = _PACKAGE) -> list[Path]:
    """Modules that define a numba kernel and every package module they import, sorted."""
    files = {p: p.read_text() for p in package_dir.rglob("*.py")}
    name = package_dir.name
    by_module = {}
    for p in files:
        parts = list(p.relative_to(package_dir).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        by_module[".".join([name, *parts])] = p
    todo = [p for p, text in files.items() if _KERNEL.search(text)]
    seen = set(todo)
    while todo:
        for target in _imported(files[todo.pop()], name, by_module):
            if target not in seen:
                seen.add(target)
                todo.append(target)
    return sorted(seen)


def _known_sources(package_dir: Path) -> list[Path]:
    """:func:`kernel_sources`, remembered across processes while no source file changes.

    Finding the sources parses every module of the package (about 0.4 s, in every process
    that imports :mod:`planning`: each evaluator and island of each run); the list is kept in
    ``<cache root>/numba/sources.json`` under the package's folder, with a key made of every
    module's path, size and modification time. Any edit changes the key, and the list is
    found again; the fingerprint itself is always hashed from the files' bytes.
    """
    index = cache_root() / "numba" / "sources.json"
    h = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        st = path.stat()
        h.update(f"{path.relative_to(package_dir).as_posix()}\0{st.st_size}\0"
                 f"{st.st_mtime_ns}\n".encode())
    key, folder = h.hexdigest(), str(package_dir)
    try:
        known = json.loads(index.read_text())
    except (OSError, ValueError):
        known = {}
    entry = known.get(folder) if isinstance(known, dict) else None
    if isinstance(entry, dict) and entry.get("key") == key:
        return [package_dir / rel for rel in entry["sources"]]
    sources = kernel_sources(package_dir)
    known = known if isinstance(known, dict) else {}
    known[folder] = {"key": key,
                     "sources": [p.relative_to(package_dir).as_posix() for p in sources]}
    try:  # whole or not at all: processes that start together may all write it
        index.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=index.parent, prefix=".sources-")
        with os.fdopen(fd, "w") as f:
            json.dump(known, f)
        os.replace(tmp, index)
    except OSError:
        pass
    return sources


def _imported(text: str, package: str, by_module: dict[str, Path]) -> set[Path]:
    """Package modules a source imports (``from pkg import sub`` counts ``pkg.sub`` only)."""
    out = set()
    for node in ast.walk(ast.parse(text)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = [f"{node.module}.{a.name}" for a in node.names]
            names = [s for s in subs if s in by_module] or [node.module]
        out.update(by_module[n] for n in names if n.split(".")[0] == package and n in by_module)
    return out


class PlanningCacheLocator(InTreeCacheLocator):
    """numba cache locator for the kernels of ``planning/`` (see the module docstring)."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        relative = Path(py_file).resolve().relative_to(_PACKAGE).with_suffix("")
        self._cache_path = str(cache_root() / "numba" / fingerprint() / relative)

    @classmethod
    def from_function(cls, py_func, py_file):
        """A locator for functions defined in ``planning/``, else ``None``."""
        try:
            Path(py_file).resolve().relative_to(_PACKAGE)
        except (ValueError, OSError):
            return None
        return super().from_function(py_func, py_file)


def _prune(root: Path, keep: int) -> None:
    try:
        folders = sorted((p for p in root.iterdir() if p.is_dir()),
                         key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    current = fingerprint()
    for old in [p for p in folders if p.name != current][max(0, keep - 1):]:
        shutil.rmtree(old, ignore_errors=True)


def install() -> None:
    """Put :class:`PlanningCacheLocator` first among numba's locators (idempotent).

    Called when :mod:`planning` is imported, before any module with a kernel is, since numba
    picks a kernel's locator when the kernel is defined.
    """
    if PlanningCacheLocator not in CacheImpl._locator_classes:
        CacheImpl._locator_classes.insert(0, PlanningCacheLocator)
        root = cache_root() / "numba"
        current = root / fingerprint()
        try:
            current.mkdir(parents=True, exist_ok=True)
            os.utime(current)
        except OSError:
            return
        _prune(root, KEEP)

