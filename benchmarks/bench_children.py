"""Thin wrapper: ``python benchmarks/bench_children.py`` == ``uavplan bench children``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.bench.children import main

if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
