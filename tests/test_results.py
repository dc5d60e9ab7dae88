"""Partition writing: row groups bounded in bytes, values unchanged."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq

from bridgesim.results import tables as R


def test_a_wide_table_writes_row_groups_within_the_byte_budget(tmp_path):
    """The modal table of 60 modes (181 columns, ~1.4 kB a row) flushes a row group every
    ROW_GROUP_BYTES, so its buffer stops growing with the duration; a narrow table keeps
    the largest group (50,000 rows). 10,000 rows written in steps of 7 come back equal."""
    cols = R.columns("modal", 60)
    dtypes = {n: c.dtype for n, c in cols.items()}
    rows = R.group_rows(dtypes)
    row_bytes = sum(np.dtype(d).itemsize for d in dtypes.values() if d != "string")
    assert rows * row_bytes <= R.ROW_GROUP_BYTES < (rows + 1) * row_bytes + 16 * len(dtypes)
    assert R.group_rows({n: c.dtype for n, c in R.columns("stations").items()}) == R.ROW_GROUP_ROWS[1]
    writer = R.TableWriter(tmp_path / "part-0.parquet", cols)
    assert writer.rows_per_group == rows
    rng = np.random.default_rng(0)
    data = {
        n: rng.normal(size=10_000).astype(d) if d != "string" else np.array(["x"] * 10_000, dtype=object)
        for n, d in dtypes.items()
    }
    for lo in range(0, 10_000, 7):
        writer.append(**{n: v[lo : lo + 7] for n, v in data.items()})
        assert writer._n < rows
    writer.close()
    f = pq.ParquetFile(tmp_path / "part-0.parquet")
    groups = [f.metadata.row_group(k).num_rows for k in range(f.metadata.num_row_groups)]
    assert len(groups) >= 2 and sum(groups) == 10_000
    assert all(rows <= g < rows + 7 for g in groups[:-1]) and groups[-1] < rows + 7
    table = f.read()
    for n, v in data.items():
        if dtypes[n] != "string":
            assert np.array_equal(table.column(n).to_numpy(), v)
