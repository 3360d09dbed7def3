"""Wind measurements (zero wind bit for bit, Dryden PSDs, cost in gusts, reference); same as
``uavplan bench wind``."""

from orchestrator.bench.wind import main

if __name__ == "__main__":
    raise SystemExit(main())
