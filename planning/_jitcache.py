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
all of the package's sources. Any copy of the same code shares one cache; any edit anywhere in
the package moves every kernel to a new, empty folder. The cache root is ``$UAVPLAN_CACHE`` or
``~/.cache/uavplan`` (the autopilot's gain tables live there too); when it is not writable,
numba's default locators take over. Only the newest :data:`KEEP` fingerprints are kept.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

from numba.core.caching import CacheImpl, InTreeCacheLocator

__all__ = ["KEEP", "PlanningCacheLocator", "cache_root", "fingerprint", "install"]

#: Fingerprint folders kept under ``<cache root>/numba`` (the newest by modification time).
KEEP = 8

_PACKAGE = Path(__file__).resolve().parent
_FINGERPRINT: str | None = None


def cache_root() -> Path:
    """``$UAVPLAN_CACHE`` or ``~/.cache/uavplan``."""
    env = os.environ.get("UAVPLAN_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "uavplan"


def fingerprint(package_dir: Path = _PACKAGE) -> str:
    """SHA-256 (16 hex digits) of the names and contents of every ``.py`` file of the package."""
    global _FINGERPRINT
    if package_dir == _PACKAGE and _FINGERPRINT is not None:
        return _FINGERPRINT
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        digest.update(path.relative_to(package_dir).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    value = digest.hexdigest()[:16]
    if package_dir == _PACKAGE:
        _FINGERPRINT = value
    return value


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

