"""Where a study's results go: a local folder, a shared file system, or an fsspec URL.

A run on a process pool writes its partitions straight into a local results folder
(:mod:`bridgesim.results.tables`: each partition streamed to a dot name and renamed, the ``runs``
partition last). A run on a Dask worker (:mod:`bridgesim.studies.distributed`) may sit on another
machine, may be killed at any moment and may even run twice (a worker the scheduler
thought lost can finish its task while the retry runs elsewhere). So it writes the whole
run into a **staging folder** of its own first, and only a complete run is **published**:

1. the run's old ``runs`` partition is removed (a run redone is not complete until it is
   written again);
2. every other partition, and the modal model file if the location lacks it, is moved
   into place;
3. the ``runs`` partition is moved into place last: its presence marks the run complete.

Every partition has one fixed name (``part-0.parquet``) per run, and a run's numbers
depend only on its inputs, so a retry or a twin overwrites a partition with the same
bytes: nothing is duplicated, and a reader never sees a half-written file.

How a file is moved into place depends on the location:

- **a local or shared (POSIX) folder**: the staging folder lies inside the results folder
  (``OUT/.staging/<attempt>``, a dot name that dataset readers skip), so publishing is
  ``os.replace``, atomic on one file system;
- **an object store** (``s3://``, ``gs://``, ``az://``, ...): objects have no atomic rename
  (fsspec's ``mv`` is a copy and a delete), but one PUT of a whole object is atomic: the
  object appears complete or not at all. The staging folder is a local temporary folder
  of the worker, and each file is uploaded straight to its final key, ``runs`` last;
- **other fsspec file systems** (sftp, hdfs, ...): uploaded to a dot name beside the final
  one and renamed (``fs.mv``), so readers skip it until it is whole.

Readers of an object store must therefore take a run as present only when its ``runs``
partition is (the rule every bridgesim reader follows); partitions of a run whose
publishing was cut short may be visible beside it until the run is redone.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import uuid
from pathlib import Path

from .layout import PART_NAME, TABLE_NAMES, manifest_of, partition_dir

__all__ = [
    "ATOMIC_PUT_PROTOCOLS",
    "STAGING_NAME",
    "Location",
    "LocationError",
    "is_url",
    "location",
    "complete_runs",
    "publish",
    "recorded_run",
    "run_complete",
    "staging_folder",
]

#: the folder of a local results folder that holds runs being written by Dask workers
STAGING_NAME = ".staging"

#: fsspec protocols whose single PUT is atomic and whose rename is a copy: object stores
ATOMIC_PUT_PROTOCOLS = frozenset({"s3", "s3a", "gs", "gcs", "az", "abfs", "abfss", "adl", "oss", "memory"})


class LocationError(ValueError):
    """A results location that cannot be used: an unknown URL scheme, a missing driver."""


def is_url(out) -> bool:
    """Whether ``out`` names a non-local fsspec location (``file://`` URLs count as local)."""
    text = str(out)
    return "://" in text and not text.startswith("file://")


class Location:
    """A results location: a local folder (``.local`` is its Path) or an fsspec URL.

    Parameters
    ----------
    out : str or path-like
        A folder path, a ``file://`` URL, or any URL fsspec knows (``s3://bucket/study``).
        Options of the file system (credentials, endpoint) come from fsspec's own
        configuration (``~/.config/fsspec/*.json`` or ``FSSPEC_*`` environment variables)
        and the store's usual environment, so that they are never written into results.
    """

    def __init__(self, out):
        self.url = str(out)
        if not is_url(out):
            text = self.url[len("file://") :] if self.url.startswith("file://") else self.url
            self.local = Path(text)
            self.fs, self.root, self.protocol = None, str(self.local), "file"
            return
        import fsspec

        self.local = None
        try:
            self.fs, self.root = fsspec.core.url_to_fs(self.url)
        except ImportError as err:  # a known protocol whose driver is not installed
            raise LocationError(
                f"--out {self.url}: this storage needs a driver that is not installed ({err}); install it on the "
                "client and every worker (for example pip install s3fs, gcsfs or adlfs)"
            ) from None
        except ValueError as err:  # an unknown protocol
            raise LocationError(
                f"--out {self.url}: not a storage fsspec knows ({err}); give a folder or a URL"
            ) from None
        protocol = self.fs.protocol
        self.protocol = protocol if isinstance(protocol, str) else protocol[0]

    @property
    def atomic_put(self) -> bool:
        return self.protocol in ATOMIC_PUT_PROTOCOLS

    def path(self, rel: str) -> str:
        return f"{self.root.rstrip('/')}/{rel}"

    def exists(self, rel: str) -> bool:
        if self.local is not None:
            return (self.local / rel).is_file()
        return self.fs.exists(self.path(rel))

    def glob(self, pattern: str) -> list[str]:
        """Paths relative to the location that match ``pattern``."""
        if self.local is not None:
            return sorted(str(p.relative_to(self.local)) for p in self.local.glob(pattern))
        root = self.root.rstrip("/") + "/"
        return sorted(p[len(root) :] if p.startswith(root) else p for p in self.fs.glob(self.path(pattern)))

    def read_parquet(self, rel: str):
        import pyarrow.parquet as pq

        if self.local is not None:
            return pq.read_table(self.local / rel, page_checksum_verification=True)
        with self.fs.open(self.path(rel), "rb") as f:
            return pq.read_table(f, page_checksum_verification=True)

    def size(self, rel: str) -> int:
        """The file's size [B]."""
        if self.local is not None:
            return (self.local / rel).stat().st_size
        return int(self.fs.size(self.path(rel)))

    def open(self, rel: str):
        """The file, open for reading bytes."""
        if self.local is not None:
            return open(self.local / rel, "rb")
        return self.fs.open(self.path(rel), "rb")

    def remove(self, rel: str) -> None:
        if self.local is not None:
            (self.local / rel).unlink(missing_ok=True)
        elif self.fs.exists(self.path(rel)):
            self.fs.rm(self.path(rel))

    def makedirs(self) -> None:
        if self.local is not None:
            self.local.mkdir(parents=True, exist_ok=True)
        else:
            self.fs.makedirs(self.root, exist_ok=True)

    def __repr__(self) -> str:
        return f"Location({self.url!r})"


def location(out) -> Location:
    """``out`` as a :class:`Location` (a Location is returned as it is)."""
    return out if isinstance(out, Location) else Location(out)


def staging_folder(out) -> Path:
    """A new, empty staging folder for one attempt at one run.

    Inside a local results folder (``OUT/.staging/<random>``: publishing is a rename on the
    same file system); in the worker's temporary folder for a URL.
    """
    loc = location(out)
    if loc.local is not None:
        parent = loc.local / STAGING_NAME
        parent.mkdir(parents=True, exist_ok=True)
        folder = parent / uuid.uuid4().hex
        folder.mkdir()
        return folder
    return Path(tempfile.mkdtemp(prefix="bridgesim-staging-"))


def remove_staging(out) -> None:
    """Remove a local results folder's staging folders (only while holding its lock)."""
    loc = location(out)
    if loc.local is not None:
        shutil.rmtree(loc.local / STAGING_NAME, ignore_errors=True)


def _run_files(staging: Path, case: int, scenario: str, realisation: int) -> tuple[list[str], str]:
    """The staged run's files relative to the staging folder: (partitions and models, runs)."""
    runs = str(partition_dir("", "runs", case, scenario, realisation) / PART_NAME)
    others = [str(partition_dir("", t, case, scenario, realisation) / PART_NAME) for t in TABLE_NAMES if t != "runs"]
    # every table of a run is written, and runs last: a staged run lacking one is not
    # complete (its folder was removed under it, say), and is never published
    missing = [rel for rel in [*others, runs] if not (staging / rel).is_file()]
    if missing:
        raise FileNotFoundError(
            f"{staging}: the staged run is not complete ({missing[0]} is missing); nothing published"
        )
    others += sorted(str(p.relative_to(staging)) for p in (staging / "models").glob("*.parquet"))
    return others, runs


def _fingerprint_of(table) -> str:
    rows = table.column("fingerprint").to_pylist() if "fingerprint" in table.column_names else []
    return rows[0] if rows else ""


def publish(staging, out, case: int, scenario: str, realisation: int) -> list[str]:
    """Move one complete staged run into the results location, its ``runs`` partition last.

    Parameters
    ----------
    staging : path-like
        The folder the run was written into (``run_realisation(..., out_dir=staging)``).
    out : str, path-like or Location
        The results location.
    case, scenario, realisation
        The run.

    Returns
    -------
    list of str
        The published files, relative to the location, in the order they were placed.
    """
    import pyarrow.parquet as pq

    staging, loc = Path(staging), location(out)
    others, runs = _run_files(staging, case, scenario, realisation)
    if loc.exists(runs):
        staged = _fingerprint_of(pq.read_table(staging / runs))
        if staged and staged == _fingerprint_of(loc.read_parquet(runs)):
            # complete already, from the same inputs: a twin attempt (a worker thought lost
            # that finished after all) must not make it incomplete while it rewrites it
            return []
    loc.remove(runs)  # the old run (if any) stops being complete before any part changes
    placed = []
    for rel in [*others, runs]:
        is_model = rel.startswith("models/")
        if is_model and loc.exists(rel):  # content-addressed: the same name is the same model
            continue
        _place(staging / rel, loc, rel)
        placed.append(rel)
    return placed


def _place(src: Path, loc: Location, rel: str) -> None:
    if loc.local is not None:
        dst = loc.local / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dst)
        return
    dst = loc.path(rel)
    parent = dst.rsplit("/", 1)[0]
    loc.fs.makedirs(parent, exist_ok=True)
    if loc.atomic_put:
        loc.fs.put_file(str(src), dst)
    else:
        tmp = f"{parent}/.{dst.rsplit('/', 1)[1]}.{uuid.uuid4().hex[:8]}.tmp"
        loc.fs.put_file(str(src), tmp)
        loc.fs.mv(tmp, dst)


# ---------------------------------------------------------------------------------------
# the runs a location holds (a run is complete when its runs partition exists)
# ---------------------------------------------------------------------------------------
def run_complete(out_dir, case: int, scenario: str, realisation: int) -> bool:
    """Whether the run's ``runs`` partition exists (it is written last).

    ``out_dir``: a folder, or a URL (:class:`bridgesim.results.storage.Location`)."""
    return location(out_dir).exists(f"{partition_dir('', 'runs', case, scenario, realisation)}/{PART_NAME}")


def complete_runs(out_dir, case: int) -> list[tuple[str, int]]:
    """The (scenario, realisation) of every complete run of ``case`` in ``out_dir``."""
    found = []
    for rel in location(out_dir).glob(f"table=runs/case={case}/scenario=*/realisation=*/{PART_NAME}"):
        scenario, realisation = rel.split("/")[2:4]
        found.append((scenario.split("=", 1)[1], int(realisation.split("=", 1)[1])))
    return sorted(found)


def recorded_run(out_dir, case: int, scenario: str, realisation: int) -> dict | None:
    """The ``runs`` row of a complete run (fingerprint, its parts and the scenario), or None.

    Runs written before fingerprints were recorded give an empty ``fingerprint``; before
    manifests, ``files`` None (:mod:`bridgesim.results.integrity`). A ``runs`` file that cannot be
    read raises pyarrow's error (or the disk's).
    """
    loc = location(out_dir)
    rel = f"{partition_dir('', 'runs', case, scenario, realisation)}/{PART_NAME}"
    if not loc.exists(rel):
        return None
    table = loc.read_parquet(rel)
    row = table.slice(0, 1).to_pylist()[0] if table.num_rows else {}
    return {
        "fingerprint": row.get("fingerprint") or "",
        "parts": json.loads(row.get("fingerprint_json") or "{}"),
        "scenario_json": row.get("scenario_json") or "{}",
        "version": row.get("version") or "unknown",
        "files": manifest_of(row),
    }
