"""Closed-loop simulator benchmark; same as ``uavplan bench sim``."""

from orchestrator.bench.sim import main

if __name__ == "__main__":
    raise SystemExit(main())
