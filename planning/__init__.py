"""Pure numerics of the planner, one subpackage per part of the paper. Nothing here imports Ray.

- :mod:`planning.world` — scenario model, terrain, regions, geometry, the kernels' arrays
  (SPEC §2, §3);
- :mod:`planning.flight` — aircraft, atmosphere, dynamics, trim, autopilot, simulator (§4,
  §5.1, §5.2);
- :mod:`planning.objective` — collected information, objective terms, weights, the reference
  rule (§3);
- :mod:`planning.assignment` — FR-aware distances and the mTSP with its operators (§5.3);
- :mod:`planning.ga` — the GA engine of both path stages and the one operator table of all
  three GAs (§5.3.7, §5.4, §5.5.7);
- :mod:`planning.paths` — the seed-path and final stages, their operators, the survey grid
  (§5.4, §5.5, SPEC §11).

Importing the package first points numba's on-disk cache of every kernel here at one folder
per content fingerprint (:mod:`planning._jitcache`), so kernels compile once per machine.
"""

from planning._jitcache import install as _install_jit_cache

_install_jit_cache()
