"""Load benchmark; same as ``uavplan bench load``."""

from orchestrator.bench.load import main

if __name__ == "__main__":
    raise SystemExit(main())
