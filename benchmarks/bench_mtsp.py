"""mTSP GA vs OR-Tools routing on the paper scenarios and eil51 (m = 3, 5); prints JSON.

Same as ``uavplan bench mtsp``; see :mod:`orchestrator.bench.mtsp` for the instances and
the options (``--paper-s``, ``--eil51-s``, ``--seed``, ``--instances``).
"""

from orchestrator.bench.mtsp import main

if __name__ == "__main__":
    raise SystemExit(main())
