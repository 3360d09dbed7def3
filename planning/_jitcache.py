"""Keep numba's on-disk cache (``cache=True``) consistent with the sources of this package.

numba keys a cached kernel on the source file of the function it compiles. Kernels here call
or inline ``njit`` helpers from other modules (the flight model's scalar functions,
:func:`planning.terrain.bilinear_height`, the footprint kernel), so editing a helper would leave
stale machine code in its callers' cache files. Before any kernel is loaded, the package's
sources are fingerprinted; when the fingerprint changes, every cache file of the package is
dropped and numba recompiles on first use. Installed, unchanged code keeps its cache.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["invalidate_stale_cache"]

_STAMP = "uavplan-planning.sha256"


def invalidate_stale_cache(package_dir: Path) -> bool:
    """Drop the package's numba cache files if any of its sources changed.

    Parameters
    ----------
    package_dir : pathlib.Path
        Folder of the package (its ``__pycache__`` holds numba's ``.nbi``/``.nbc`` files).

    Returns
    -------
    bool
        Whether cache files were dropped.
    """
    sources = sorted(package_dir.glob("*.py"))
    digest = hashlib.sha256()
    for path in sources:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    cache = package_dir / "__pycache__"
    stamp = cache / _STAMP
    try:
        if stamp.is_file() and stamp.read_text().strip() == digest.hexdigest():
            return False
        for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:  # read-only install: numba falls back to its own cache directory
        return False
    return True
