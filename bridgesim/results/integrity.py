"""Results that check themselves: every complete run lists what it wrote, and is checked.

A run is complete when its ``runs`` partition exists (it is written last;
:mod:`bridgesim.results.tables`). That says the run *finished*; it cannot say that its files are
still what it wrote a month later: a copy cut short, a disk that failed, a partition
deleted by hand. So the ``runs`` row also carries the run's **manifest** (column
``files_json``): for each of the run's other partitions and for the modal model file it
refers to, the file's size in bytes and the SHA-256 of its content. Every Parquet page of
every table is written with a CRC-32 as well (``write_page_checksum``), so a damaged page
of the ``runs`` file itself, which cannot list its own digest, is caught when it is read.

Three places use it:

- a **resume** (:func:`bridgesim.studies.study.run_study`) checks each complete run against its
  manifest before it skips it, and runs the damaged ones again, saying so;
- ``bridgesim check OUT`` checks a whole folder (:func:`check_folder`), lists the damaged
  runs with the command that repairs them, and exits non-zero on damage; with
  ``--repair`` it runs them again from the scenario the folder records;
- every reader (:func:`bridgesim.results.tables.read_table`, so ``envelopes``, ``extremes``,
  ``wheels``, ``safety``, ``compare``, ``attribute``, ``worst`` and the Python API) first
  checks that each complete run's files exist with the sizes its manifest gives (a
  ``stat`` a file: cheap), and turns a file that cannot be read into a
  :class:`DamagedResultsError` naming the case, scenario, realisation, table and repair.

Runs written before manifests were recorded have none: they are reported as *unverified*,
never as damaged.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

from .layout import MANIFEST_COLUMN, PART_NAME, TABLE_NAMES, ResultsFolderError, partition_dir
from .storage import location, recorded_run

__all__ = [
    "MANIFEST_COLUMN",
    "DamagedResultsError",
    "FolderCheck",
    "RunCheck",
    "check_folder",
    "check_run",
    "damaged_message",
    "file_record",
    "run_manifest",
]

#: bytes read at a time while a file is hashed [B]
HASH_CHUNK_BYTES = 4 * 2**20


class DamagedResultsError(ResultsFolderError):
    """A results folder holds a complete run whose files are missing, cut short or
    unreadable; the message names the run, the table and the repair."""


def _digest(stream) -> str:
    h = hashlib.sha256()
    while chunk := stream.read(HASH_CHUNK_BYTES):
        h.update(chunk)
    return h.hexdigest()


def file_record(loc, rel: str) -> dict:
    """``{"bytes": size, "sha256": hex digest}`` of one file of a results location."""
    with loc.open(rel) as stream:
        return {"bytes": loc.size(rel), "sha256": _digest(stream)}


def run_tables(case: int, scenario: str, realisation: int) -> list[str]:
    """The run's partitions other than ``runs``, relative to the results folder."""
    return [str(partition_dir("", t, case, scenario, realisation) / PART_NAME) for t in TABLE_NAMES if t != "runs"]


def run_manifest(out_dir, case: int, scenario: str, realisation: int, modal_model: str | None) -> dict:
    """The manifest of a run whose partitions (``runs`` aside) are closed in ``out_dir``.

    Parameters
    ----------
    out_dir : path-like or Location
        The folder the run was written into (its results folder, or a staging folder that
        is published as a whole: the relative paths are the same).
    case, scenario, realisation
        The run.
    modal_model : str or None
        The modal model file the run refers to, relative to ``out_dir``.

    Returns
    -------
    dict
        Relative path -> ``{"bytes": int, "sha256": str}``, sorted by path.
    """
    loc = location(out_dir)
    rels = run_tables(case, scenario, realisation) + ([modal_model] if modal_model else [])
    return {rel: file_record(loc, rel) for rel in sorted(rels)}


def _run_label(case: int, scenario: str, realisation: int) -> str:
    return f"case {case} {scenario} realisation {realisation}"


@dataclass
class RunCheck:
    """What the check of one complete run found.

    Attributes
    ----------
    case, scenario, realisation
        The run.
    problems : list of str
        What is damaged, one line a file (``table=modal/.../part-0.parquet: missing``);
        empty when intact.
    verified : bool
        Whether the run carried a manifest to check against (runs written before
        manifests were recorded did not).
    recorded : dict or None
        The ``runs`` row's record (:func:`bridgesim.results.tables.recorded_run`), None when the
        ``runs`` file itself cannot be read.
    """

    case: int
    scenario: str
    realisation: int
    problems: list = field(default_factory=list)
    verified: bool = True
    recorded: dict | None = None

    @property
    def label(self) -> str:
        return _run_label(self.case, self.scenario, self.realisation)

    @property
    def damaged(self) -> bool:
        return bool(self.problems)

    @property
    def damaged_files(self) -> list[str]:
        """The damaged files' paths (relative to the folder); ``runs`` when unreadable."""
        return [p.split(": ", 1)[0] for p in self.problems]


def check_run(out_dir, case: int, scenario: str, realisation: int, checksums: bool = True) -> RunCheck:
    """Check one complete run's files against its manifest.

    Parameters
    ----------
    out_dir : path-like or Location
        The results folder or URL.
    case, scenario, realisation
        A run whose ``runs`` partition exists.
    checksums : bool
        Hash every file (a full check); False compares the sizes only (what readers do).

    Returns
    -------
    RunCheck
    """
    loc = location(out_dir)
    check = RunCheck(case, scenario, realisation)
    runs_rel = str(partition_dir("", "runs", case, scenario, realisation) / PART_NAME)
    try:
        check.recorded = recorded_run(loc, case, scenario, realisation)
    except Exception as err:  # pyarrow's errors of a damaged file, or the disk's
        check.problems.append(f"{runs_rel}: cannot be read ({short_error(err)})")
        return check
    manifest = check.recorded.get("files") if check.recorded else None
    if manifest is None:
        check.verified = False
        return check
    for rel, want in manifest.items():
        if not loc.exists(rel):
            check.problems.append(f"{rel}: missing")
            continue
        try:
            size = loc.size(rel)
            if size != want["bytes"]:
                check.problems.append(f"{rel}: {size} bytes, the run wrote {want['bytes']}")
            elif checksums and file_record(loc, rel)["sha256"] != want["sha256"]:
                check.problems.append(f"{rel}: its content is not what the run wrote (SHA-256)")
        except OSError as err:  # removed while checked, unreadable (permissions, a failing disk)
            check.problems.append(f"{rel}: cannot be read ({short_error(err)})")
    return check


def short_error(err: BaseException) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return text if len(text) <= 160 else text[:157] + "..."


@dataclass
class FolderCheck:
    """What :func:`check_folder` found in a results folder.

    Attributes
    ----------
    runs : list of RunCheck
        Every complete run (its ``runs`` partition exists), in order.
    incomplete : list of (case, scenario, realisation)
        Runs with partitions but no ``runs`` partition: interrupted or failed, so no reader
        counts them; a study of the same inputs writes them again.
    """

    out_dir: str
    runs: list = field(default_factory=list)
    incomplete: list = field(default_factory=list)

    @property
    def damaged(self) -> list:
        return [r for r in self.runs if r.damaged]

    @property
    def unverified(self) -> list:
        return [r for r in self.runs if not r.verified and not r.damaged]


def _keys(rel: str) -> tuple[int, str, int]:
    parts = dict(p.split("=", 1) for p in rel.split("/")[:4] if "=" in p)
    return int(parts["case"]), parts["scenario"], int(parts["realisation"])


def check_folder(out_dir, checksums: bool = True) -> FolderCheck:
    """Check every complete run of a results folder (:func:`check_run`).

    Parameters
    ----------
    out_dir : path-like or Location
    checksums : bool
        Hash every file (False: sizes only).

    Returns
    -------
    FolderCheck
    """
    loc = location(out_dir)
    complete = sorted({_keys(rel) for rel in loc.glob(f"table=runs/case=*/scenario=*/realisation=*/{PART_NAME}")})
    found = FolderCheck(str(out_dir))
    found.runs = [check_run(loc, c, s, r, checksums) for c, s, r in complete]
    partial = {_keys(rel) for rel in loc.glob(f"table=*/case=*/scenario=*/realisation=*/{PART_NAME}")}
    found.incomplete = sorted(partial - set(complete))
    return found


def damaged_message(out_dir, checks) -> str:
    """One message for damaged runs: each run with its first problem, and the repair."""
    checks = list(checks)
    first = checks[0]
    more = f" (and {len(checks) - 1} more damaged run(s))" if len(checks) > 1 else ""
    return (
        f"{out_dir}: {first.label} is damaged: {first.problems[0]}{more}. "
        f"Repair: bridgesim check {out_dir} --repair (runs the damaged runs again from the scenario the folder "
        "records), or run the study's command again: a resume reruns damaged runs"
    )


def verify_sizes(out_dir) -> None:
    """Refuse a folder with a complete run whose files are missing or of another size.

    The readers' check before they read: a ``stat`` a file, no hashing.

    Raises
    ------
    DamagedResultsError
    """
    damaged = check_folder(out_dir, checksums=False).damaged
    if damaged:
        raise DamagedResultsError(damaged_message(out_dir, damaged))
