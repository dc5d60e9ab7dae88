"""The results folder's contract: where each partition lies, what its file is called, the
tables' names and the folder's errors.

Layout (docs/architecture.md, "Results contract")::

    OUT/table=<name>/case=<N>/scenario=<W|T|WT>/realisation=<R>/part-0.parquet

The bottom of the results layer: :mod:`bridgesim.results.storage` (where results go),
:mod:`bridgesim.results.integrity` (what a run wrote, checked) and :mod:`bridgesim.results.tables` (the
tables' columns, the writer and the reader) build on it; it imports none of them.
"""

from __future__ import annotations

import errno
import json
from pathlib import Path

__all__ = [
    "MANIFEST_COLUMN",
    "PART_NAME",
    "TABLE_NAMES",
    "TMP_NAME",
    "WRITE_ERRNOS",
    "ResultsFolderError",
    "ResultsWriteError",
    "manifest_of",
    "partition_dir",
]

PART_NAME = "part-0.parquet"
#: the temporary name a partition is streamed to (a dot name: dataset readers skip it)
TMP_NAME = f".{PART_NAME}.tmp"

#: every table of a run, ``runs`` first (written last: its presence marks the run complete)
TABLE_NAMES = (
    "runs",
    "modal",
    "stations",
    "envelopes",
    "vehicles",
    "traffic_events",
    "vehicle_summary",
    "wheel_summary",
)
#: the ``runs`` column that holds a run's manifest (JSON: relative path -> bytes, sha256;
#: bridgesim.results.integrity)
MANIFEST_COLUMN = "files_json"


class ResultsFolderError(Exception):
    """The results folder refuses a study: not a folder, not writable, held by another
    study, or holding runs made from other inputs."""


class ResultsWriteError(ResultsFolderError):
    """Writing a run's results failed (disk full, folder removed or made read-only)."""


#: errors of the folder or the disk, not of the inputs
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO, errno.EACCES, errno.EPERM})


def partition_dir(out_dir, table: str, case: int, scenario: str, realisation: int) -> Path:
    return Path(out_dir) / f"table={table}" / f"case={case}" / f"scenario={scenario}" / f"realisation={realisation}"


def manifest_of(row: dict) -> dict | None:
    """The manifest of a ``runs`` row (None for runs written before manifests)."""
    text = row.get(MANIFEST_COLUMN)
    return json.loads(text) if text else None
