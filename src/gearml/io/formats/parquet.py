"""Apache Parquet: numeric columns are channels, a rate in the schema metadata.

Format: Apache Parquet (row groups of column chunks; the key-value metadata of the
schema), read with pyarrow. Integer, float and decimal columns are channels (nulls become
NaN, so they fail the ``non_finite`` check), a ``time_s`` column is the time axis, a key
named like a rate (``fs_hz``, ...) in the schema metadata gives the rate; a pandas index
written as a column (``__index_level_*``) is ignored.

Whole read: ``pq.read_table``. Streamed: only the row groups a slice intersects, only
that column (the last row group read is kept, so consecutive windows cost one read). Row
groups above :data:`PARQUET_MAX_GROUP_ROWS` rows would each be a large read, so those
files are spooled instead, in one pass of small batches.

pyarrow is imported inside the functions: an optional dependency only Parquet files need.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from gearml.io.pipeline import TIME_NAME, Options, Parsed, fs_variables, select_channels, unique_names
from gearml.io.errors import RecordingReadError, fail
from gearml.io.sources import ChannelSource, OpenContext

__all__ = ["PARQUET_MAX_GROUP_ROWS", "open_parquet", "read_parquet"]

#: Parquet row groups up to this many rows are read directly (32 MB per column at most).
PARQUET_MAX_GROUP_ROWS = 1 << 22


def _parquet_fs(path: Path, schema: Any, parsed: Parsed) -> None:
    """A rate stored in the Parquet schema metadata (``fs_hz`` etc.) into ``parsed``."""
    meta = {k.decode(errors="replace"): v for k, v in (schema.metadata or {}).items()}
    for actual in fs_variables(meta).values():
        raw = meta[actual].decode(errors="replace").strip()
        try:
            fs = float(raw)
        except ValueError:
            fs = float("nan")
        if not (math.isfinite(fs) and fs > 0):
            raise fail(path, "invalid_fs", f"schema metadata {actual!r} = {raw!r} is not a "
                       "finite rate > 0", field=actual, value=raw)
        parsed.fs_file_hz, parsed.fs_origin = fs, f"parquet schema metadata {actual!r}"
        break


def _to_float64(path: Path, name: str, col: Any) -> np.ndarray:
    import pyarrow as pa

    try:
        return col.cast(pa.float64()).to_numpy()  # nulls -> NaN -> non_finite check
    except Exception as e:
        raise fail(path, "non_numeric", f"column {name!r} ({col.type}) not convertible to "
                   f"float64: {e}", field=name, value=str(col.type)) from e


def _columns(path: Path, schema: Any, parsed: Parsed, make: Callable[[int, str, Any], Any]) -> None:
    """The schema's numeric fields into ``parsed`` (``make(i, name, field)`` builds one):
    a ``time_s`` field as the time axis, the others as channels, the rest skipped."""
    import pyarrow as pa

    for i, (name, fld) in enumerate(zip(unique_names(schema.names), schema)):
        if name.startswith("__index_level_"):  # pandas index written as a column
            continue
        t = fld.type
        if not (pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_decimal(t)):
            parsed.skipped[name] = f"type {t}"
            continue
        x = make(i, name, fld)
        if name.lower() == TIME_NAME:
            parsed.time_s, parsed.time_field = x, name
            continue
        parsed.columns[name] = x
        parsed.sources[name] = f"column {name!r}"


def read_parquet(path: Path, data: bytes, opts: Options) -> Parsed:
    """The whole file's bytes -> numeric columns, time axis and schema rate."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(pa.BufferReader(data))
    except Exception as e:
        raise fail(path, "corrupt", f"not a readable Parquet file ({type(e).__name__}: {e})",
                   value=data[-4:]) from e
    parsed = Parsed(columns={})
    _parquet_fs(path, table.schema, parsed)
    _columns(path, table.schema, parsed, lambda i, name, fld: _to_float64(path, name, table.column(i)))
    parsed.details = {"parquet_columns": table.column_names, "parquet_rows": table.num_rows}
    return parsed


# ----------------------------------------------------------------------------------------
# Streaming: row group by row group, or spooled
# ----------------------------------------------------------------------------------------

class _ParquetSource(ChannelSource):
    """One Parquet column read row group by row group (the last one read is kept)."""

    def __init__(self, path: Path, pf: Any, column: str, group_rows: Sequence[int]):
        self.path, self.pf, self.column = path, pf, column
        self.bounds = np.concatenate(([0], np.cumsum(group_rows))).astype(np.int64)
        self.n = int(self.bounds[-1])
        self._cached: tuple[int, np.ndarray] | None = None

    def _group(self, i: int) -> np.ndarray:
        if self._cached is None or self._cached[0] != i:
            try:
                col = self.pf.read_row_group(i, columns=[self.column]).column(0)
            except Exception as e:   # a damaged page shows only when its row group is read
                raise fail(self.path, "corrupt", f"Parquet row group {i} of column {self.column!r} "
                           f"unreadable ({type(e).__name__}: {e})", field=self.column, value=i) from e
            self._cached = (i, _to_float64(self.path, self.column, col))
        return self._cached[1]

    def _read(self, a: int, b: int) -> np.ndarray:
        out = np.empty(b - a, dtype=np.float64)
        i = int(np.searchsorted(self.bounds, a, side="right")) - 1
        pos = a
        while pos < b:
            g0, g1 = int(self.bounds[i]), int(self.bounds[i + 1])
            hi = min(b, g1)
            out[pos - a:hi - a] = self._group(i)[pos - g0:hi - g0]
            pos, i = hi, i + 1
        return out


def open_parquet(ctx: OpenContext) -> tuple[Parsed, list[str]]:
    """The file in place: each column read by row groups, or spooled (huge row groups)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = ctx.path
    try:  # buffered page reads: a row group's column is not fetched in one piece
        pf = pq.ParquetFile(str(path), buffer_size=1 << 20, pre_buffer=False)
        schema = pf.schema_arrow
        rows = [pf.metadata.row_group(i).num_rows for i in range(pf.num_row_groups)]
    except Exception as e:
        raise fail(path, "corrupt", f"not a readable Parquet file ({type(e).__name__}: {e})",
                   value=ctx.raw.pread(max(0, ctx.size - 4), min(4, ctx.size))) from e
    ctx.resources.append(pf)
    parsed = Parsed(columns={})
    _parquet_fs(path, schema, parsed)
    spool = max(rows, default=0) > PARQUET_MAX_GROUP_ROWS
    file_names: dict[str, str] = {}   # unique name -> the file's column name

    def make(i: int, name: str, fld: Any) -> ChannelSource | None:
        file_names[name] = fld.name
        return None if spool else _ParquetSource(path, pf, fld.name, rows)

    _columns(path, schema, parsed, make)
    has_time = any(k.lower() == TIME_NAME for k in file_names)
    time_name = parsed.time_field if has_time else None
    parsed.details = {"parquet_columns": schema.names, "parquet_rows": sum(rows),
                      "parquet_row_groups": len(rows)}
    names = select_channels(path, parsed, ctx.opts.channels)
    if spool:   # row groups too big to read one at a time: one pass of small batches
        want = names + ([time_name] if time_name is not None else [])
        sp = ctx.spool()
        try:
            for batch in pf.iter_batches(batch_size=1 << 16, columns=[file_names[k] for k in want],
                                         use_threads=False):
                for k, col in zip(want, batch.columns):
                    sp.write(k, col.cast(pa.float64()).to_numpy(zero_copy_only=False))
        except RecordingReadError:
            raise
        except Exception as e:
            raise fail(path, "corrupt", f"Parquet data unreadable ({type(e).__name__}: {e})",
                       value=None) from e
        for k in want:
            if k in parsed.columns:
                parsed.columns[k] = sp.source(k)
            else:
                parsed.time_s = sp.source(k)
    return parsed, names


