"""Reading result tables back as pandas DataFrames (SPEC §9)."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.dataset as ds

from results.runinfo import resolve_run_dir
from results.schemas import table_spec

__all__ = ["load", "load_arrow"]


def load_arrow(run_dir, table: str) -> pa.Table:
    """Table ``table`` of the run in ``run_dir`` as an Arrow table, sorted by its key.

    Partition columns come back as plain strings (``pandas.read_parquet`` on the same folder
    gives them as categoricals).

    Raises
    ------
    KeyError
        If ``table`` is not a known table.
    FileNotFoundError
        If the run has no such table (yet).
    """
    spec = table_spec(table)
    folder = resolve_run_dir(run_dir) / "tables" / table
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no table {table!r} in this run")
    partitioning = None
    if spec.partition_by:
        part_schema = pa.schema([spec.schema.field(c) for c in spec.partition_by])
        partitioning = ds.partitioning(part_schema, flavor="hive")
    dataset = ds.dataset(folder, schema=spec.schema, format="parquet", partitioning=partitioning)
    data = dataset.to_table()
    if spec.key and data.num_rows:
        data = data.sort_by([(k, "ascending") for k in spec.key])
    return data


def load(run_dir, table: str):
    """Table ``table`` of the run in ``run_dir`` as a :class:`pandas.DataFrame`.

    Parameters
    ----------
    run_dir : path-like
        A run directory (the one ``uavplan run`` printed, or ``runs/latest``).
    table : str
        One of ``distances``, ``assignment``, ``mtsp_generations``, ``generations``,
        ``elites``, ``paths``, ``summary``.

    Returns
    -------
    pandas.DataFrame
        Every column of the table's schema, rows sorted by the table's key.

    Raises
    ------
    KeyError
        If ``table`` is not a known table.
    FileNotFoundError
        If the run has no such table (yet).

    Examples
    --------
    >>> gens = results.load("runs/paper-s1", "generations")  # doctest: +SKIP
    >>> gens.groupby(["uav_id", "generation"]).best_fitness.max()  # doctest: +SKIP
    """
    return load_arrow(run_dir, table).to_pandas()
