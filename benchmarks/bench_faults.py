"""Fault benchmark; same as ``uavplan bench faults``."""

from orchestrator.bench.faults import main

if __name__ == "__main__":
    raise SystemExit(main())
