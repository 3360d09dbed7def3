"""Run results: Arrow schemas, atomic Parquet writer, ``run.json``, :func:`load` (SPEC §9)."""

from results.loader import load, load_arrow
from results.runinfo import read_run_json, write_run_json
from results.schemas import COMPONENTS, TABLES, WEIGHTS
from results.writer import ResultsWriter

__all__ = [
    "COMPONENTS",
    "TABLES",
    "WEIGHTS",
    "ResultsWriter",
    "load",
    "load_arrow",
    "read_run_json",
    "write_run_json",
]
