"""Operator benchmark; same as ``uavplan bench operators``."""

from orchestrator.bench.operators import main

if __name__ == "__main__":
    raise SystemExit(main())
