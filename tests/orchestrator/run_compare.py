"""Comparing two runs' tables: what "the result equals an uninterrupted run's" means."""

import pandas as pd

import results
from results.schemas import table_spec

TABLES = ("generations", "elites", "operators", "summary", "paths")


def assert_same_run(a, b):
    """The tables of two runs agree (``wall_s`` aside) and no row is doubled or missing."""
    for table in TABLES:
        x, y = results.load(a, table), results.load(b, table)
        assert not y.duplicated(subset=list(table_spec(table).key)).any(), table
        x = x.drop(columns=["wall_s"], errors="ignore").reset_index(drop=True)
        y = y.drop(columns=["wall_s"], errors="ignore").reset_index(drop=True)
        pd.testing.assert_frame_equal(x, y, obj=table)
    ba, bb = results.read_run_json(a)["result"], results.read_run_json(b)["result"]
    assert ba["best"] == bb["best"] and ba["team_info"] == bb["team_info"]
