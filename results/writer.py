"""Append-only, atomic Parquet writer for the result tables (SPEC §9).

Every call writes new part files; nothing is ever rewritten in place except a part with the
same name (an epoch written again after a resume replaces itself, so a resumed run leaves the
same tables as an uninterrupted one). Each file goes to a hidden temporary name in its final
directory and is moved into place with :func:`os.replace`, so a reader (or a crash) never sees
half a file: pyarrow's dataset discovery skips names starting with ``.``.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from urllib.parse import quote

import pyarrow as pa
import pyarrow.parquet as pq

from results.schemas import file_schema, table_spec

__all__ = ["ResultsWriter", "atomic_write_bytes", "to_arrow"]


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def to_arrow(table: str, rows) -> pa.Table:
    """Rows of ``table`` as an Arrow table with the table's full schema.

    Parameters
    ----------
    table : str
        Table name (see :data:`results.schemas.TABLES`).
    rows : pyarrow.Table, mapping of column -> sequence, or sequence of row mappings
        Every column of the schema must be present; extra columns are an error.

    Raises
    ------
    KeyError, pyarrow.ArrowInvalid, pyarrow.ArrowTypeError
        On a missing column or a value of the wrong type.
    """
    schema = table_spec(table).schema
    if isinstance(rows, pa.Table):
        return rows.select(schema.names).cast(schema)
    if isinstance(rows, Mapping):
        extra = set(rows) - set(schema.names)
        if extra:
            raise KeyError(f"{table}: unknown columns {sorted(extra)}")
        return pa.Table.from_pydict({n: rows[n] for n in schema.names}, schema=schema)
    rows = list(rows)
    if rows:
        extra = set().union(*(r.keys() for r in rows)) - set(schema.names)
        if extra:
            raise KeyError(f"{table}: unknown columns {sorted(extra)}")
    return pa.Table.from_pylist(rows, schema=schema)


class ResultsWriter:
    """Writes part files under ``run_dir/tables/<table>/``.

    Parameters
    ----------
    run_dir : path-like
        The run directory (created if needed).
    """

    def __init__(self, run_dir):
        self.run_dir = Path(run_dir)

    @property
    def tables_dir(self) -> Path:
        """``run_dir/tables``."""
        return self.run_dir / "tables"

    def write(self, table: str, rows, *, part: str) -> list[Path]:
        """Append ``rows`` to ``table`` as part file(s) named ``part-<part>.parquet``.

        Rows are split by the table's partition columns; each group becomes one file in its
        hive directory (``stage=seed/uav_id=UAV1/part-e00003.parquet``).

        Parameters
        ----------
        table : str
            Table name.
        rows : pyarrow.Table, mapping of columns, or sequence of row mappings
            See :func:`to_arrow`. May be empty (nothing is written).
        part : str
            Part name, unique within a partition directory (an epoch number, say). Writing the
            same part again replaces it.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        spec = table_spec(table)
        data = to_arrow(table, rows)
        if data.num_rows == 0:
            return []
        schema = file_schema(table)
        groups: dict[tuple, list[int]] = {}
        if spec.partition_by:
            keys = list(zip(*(data.column(c).to_pylist() for c in spec.partition_by), strict=True))
            for i, k in enumerate(keys):
                if any(v is None or v == "" for v in k):
                    raise ValueError(f"{table}: empty partition value in row {i}: {k}")
                groups.setdefault(k, []).append(i)
        else:
            groups[()] = list(range(data.num_rows))
        written = []
        for key, idx in groups.items():
            folder = self.tables_dir / table
            for col, val in zip(spec.partition_by, key, strict=True):
                folder = folder / f"{col}={quote(str(val), safe='')}"
            sub = data.take(pa.array(idx, type=pa.int64())).select(schema.names).cast(schema)
            path = folder / f"part-{part}.parquet"
            self._write_parquet(sub, path)
            written.append(path)
        return written

    def ensure(self, table: str) -> Path:
        """Make ``table``'s folder if it has none: the table exists, with no rows yet.

        A run that has nothing to put in a table (a survey-only run's ``operators``) still has
        it, so that :func:`results.load` gives an empty frame with the table's columns.
        """
        table_spec(table)
        folder = self.tables_dir / table
        folder.mkdir(parents=True, exist_ok=True)
        return folder

    @staticmethod
    def _write_parquet(data: pa.Table, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
        try:
            pq.write_table(data, tmp, compression="zstd")
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()

    def existing_parts(self, table: str) -> Sequence[Path]:
        """Every part file of ``table`` now on disk (sorted)."""
        folder = self.tables_dir / table
        return sorted(folder.rglob("part-*.parquet")) if folder.exists() else []
