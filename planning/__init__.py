"""Pure numerics of the planner: scenario model, terrain, flight model, objective, mTSP, GA.

Nothing here imports Ray.
"""

from pathlib import Path as _Path

from planning._jitcache import invalidate_stale_cache as _invalidate_stale_cache

_invalidate_stale_cache(_Path(__file__).resolve().parent)
