"""Results dataset: Hive-partitioned Parquet, streamed in row groups, written atomically.

Layout (docs/architecture.md, "Results contract")::

    OUT/table=<name>/case=<N>/scenario=<W|T|WT>/realisation=<R>/part-0.parquet

Tables: ``runs`` (one row per run, with the resolved scenario and provenance), ``modal``,
``stations``, ``envelopes``, ``vehicles``, ``vehicle_summary``, ``wheel_summary``; their columns, with the
unit of each, are :data:`TABLES` and the unit is stored in the Parquet field metadata
(``field.metadata[b"unit"]``). pandas, pyarrow.dataset and DuckDB read the folder
without help, e.g.::

    import pyarrow.dataset as ds

    ds.dataset("OUT/table=envelopes", partitioning="hive").to_table().to_pandas()

Each partition is written to ``.part-0.parquet.tmp`` and renamed when complete, so an
interrupted run never leaves a file that looks finished, and dataset readers skip the
temporary name (pyarrow ignores names that start with ``.`` or ``_``). The ``runs`` row is
written last: a run is complete exactly when its ``runs`` partition exists
(:func:`run_complete`). It records the run's :func:`fingerprint` (resolved scenario,
bridge model, code version), so a study resumes only onto runs made from the same inputs.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .integrity import DamagedResultsError, RunCheck, damaged_message, short_error, verify_sizes
from .layout import (  # noqa: F401  (the folder's names and errors, re-exported where they were always read)
    PART_NAME,
    TABLE_NAMES,
    TMP_NAME,
    WRITE_ERRNOS,
    ResultsFolderError,
    ResultsWriteError,
    partition_dir,
)
from .storage import complete_runs, recorded_run, run_complete  # noqa: F401  (re-exported: the run-listing API)

#: scenario keys that do not change one run's result, left out of its fingerprint: the
#: scenario's label, how many realisations and which of W, T, WT a study runs, and whether
#: SUMO steps in a thread of its own (same frames either way), and the fatigue section
#: (read after the runs by ``bridgesim fatigue``)
FINGERPRINT_FREE_KEYS = ("name", "realisations", "scenarios", "solver.traffic_thread", "fatigue")


class Column(NamedTuple):
    """One column of a results table."""

    dtype: str  # numpy dtype name, or "string"
    unit: str  # SI unit ("1" for counts, ids, flags and text)
    description: str


def _modal_columns(n_modes: int) -> dict:
    cols = {"t": Column("float64", "s", "time in the recorded window")}
    for prefix, unit, what in (
        ("q", "m sqrt(kg)", "modal displacement"),
        ("qd", "m sqrt(kg)/s", "modal velocity"),
        ("qdd", "m sqrt(kg)/s^2", "modal acceleration"),
    ):
        cols.update(
            {
                f"{prefix}_{j + 1:02d}": Column("float64", unit, f"{what} of mode {j + 1} (modal mass 1)")
                for j in range(n_modes)
            }
        )
    return cols


def _vehicle_summary_columns() -> dict:
    from ..solver.kernel import VEHICLE_RECORDS

    cols = {
        "vehicle_id": Column("int64", "1", "vehicle id (row of the demand)"),
        "class": Column("string", "1", "vehicle class"),
        "lane": Column("int8", "1", "lane index when it left the model, 0 the slow lane"),
    }
    cols.update({r.column: Column("float64", r.unit, r.description) for r in VEHICLE_RECORDS if r.column})
    cols.update(
        {
            "speed_mean": Column("float64", "m/s", "mean speed on the deck"),
            "dlc_max": Column("float64", "1", "largest dynamic load coefficient of its wheels on the deck"),
            "lift_off_count": Column("int64", "1", "lift-offs of its wheels on the deck (see wheel_summary)"),
            "lift_off_gap_max": Column("float64", "m", "largest gap between a lifted wheel and the road"),
            "aw_z": Column("float64", "m/s^2", "ISO 2631-1 Wk-weighted RMS vertical acceleration at the driver's seat"),
            "aw_y": Column("float64", "m/s^2", "ISO 2631-1 Wd-weighted RMS lateral acceleration at the driver's seat"),
            "vdv_z": Column("float64", "m/s^1.75", "vibration dose value of the Wk-weighted vertical acceleration"),
            "vdv_y": Column("float64", "m/s^1.75", "vibration dose value of the Wd-weighted lateral acceleration"),
        }
    )
    return cols


def _wheel_summary_columns() -> dict:
    return {
        "vehicle_id": Column("int64", "1", "vehicle id (row of the demand)"),
        "class": Column("string", "1", "vehicle class"),
        "wheel": Column("int8", "1", "wheel station, 1 the front left; odd left, even right"),
        "unit": Column("int8", "1", "unit the wheel is under: 1 the first body (tractor), 2 the semitrailer"),
        "static_load": Column("float64", "N", "static tyre force on a flat road"),
        "load_mean": Column("float64", "N", "mean tyre force on the deck"),
        "dlc": Column(
            "float64", "1", "dynamic load coefficient: standard deviation / mean of the tyre force on the deck"
        ),
        "load_ratio_min": Column("float64", "1", "smallest tyre force over its static value"),
        "lift_off_count": Column(
            "int64", "1", "times the wheel left the road (unilateral contact) or its tyre went into tension (bilateral)"
        ),
        "lift_off_s": Column("float64", "s", "time off the road (or in tension)"),
        "lift_off_gap_max": Column(
            "float64", "m", "largest height of the wheel above the point where its unstretched tyre meets the road"
        ),
    }


def _vehicle_columns() -> dict:
    from ..solver.kernel import NWHEEL_MAX

    cols = {
        "t": Column("float64", "s", "time in the recorded window"),
        "vehicle_id": Column("int64", "1", "vehicle id"),
        "class": Column("string", "1", "vehicle class"),
        "lane": Column("int8", "1", "lane index, 0 the slow lane"),
        "x": Column("float32", "m", "front bumper from the west anchorage"),
        "speed": Column("float32", "m/s", "speed along the direction of travel"),
        "acc_bounce": Column("float32", "m/s^2", "bounce acceleration of the body"),
        "acc_pitch": Column("float32", "rad/s^2", "pitch acceleration of the body"),
        "acc_roll": Column("float32", "rad/s^2", "roll acceleration of the body"),
        "ltr": Column("float32", "1", "largest |load-transfer ratio| of its axles"),
        "side_slip_index": Column("float32", "1", "aerodynamic side force over the available friction force"),
        "relative_wind": Column("float32", "m/s", "relative wind speed at the vehicle (vehicle aerodynamics on)"),
        "yaw_deg": Column("float32", "deg", "yaw angle of the relative wind, + pushing the vehicle to its left"),
    }
    cols.update(
        {
            f"f_{w + 1:02d}": Column(
                "float32", "N", f"tyre force of wheel {w + 1}, compressive positive (NaN: the vehicle has fewer wheels)"
            )
            for w in range(NWHEEL_MAX)
        }
    )
    return cols


_RESPONSE = (
    ("h", "m", "vertical deck displacement, up"),
    ("p", "m", "lateral deck displacement, downwind"),
    ("alpha", "rad", "deck twist, nose up"),
)

#: every table's columns in order; ``modal`` is shown for one mode (its width follows the model)
TABLES = {
    "runs": {
        "seed": Column("int64", "1", "the scenario's seed"),
        "U": Column("float64", "m/s", "mean wind speed of the realisation"),
        "speed_limit_kmh": Column("float64", "km/h", "deck speed limit from the wind rule (NaN for W)"),
        "duration_s": Column("float64", "s", "recorded duration"),
        "run_up_s": Column("float64", "s", "run-up before the record"),
        "dt_s": Column("float64", "s", "structural step"),
        "dt_traffic_s": Column("float64", "s", "traffic step"),
        "n_modes": Column("int64", "1", "modes of the bridge model"),
        "n_vehicles": Column("int64", "1", "vehicles on the deck in the window"),
        "wall_s": Column("float64", "s", "wall time of the run (of the T and WT pair when they shared SUMO)"),
        "collisions": Column("int64", "1", "SUMO collisions in the window"),
        "teleports": Column("int64", "1", "SUMO teleports in the window"),
        "emergency_brakings": Column("int64", "1", "SUMO emergency brakings, warm-up included"),
        "iterations_max": Column("int64", "1", "most fixed-point passes of any structural step"),
        "version": Column("string", "1", "bridgesim version"),
        "git_revision": Column("string", "1", "git revision of the code"),
        "modal_model": Column("string", "1", "stored modal model, relative to the results folder"),
        "damping_source": Column(
            "string", "1", "whose damping the modes had: 'model' (their own zeta) or 'scenario' (bridge.damping_ratio)"
        ),
        "scenario_json": Column("string", "1", "the resolved scenario"),
        "timing_json": Column(
            "string",
            "s",
            "seconds per part of the run; traffic_shared_by: the runs SUMO's session fed, "
            "traffic_replayed: 1 for recorded frames",
        ),
        "fingerprint": Column("string", "1", "digest of what determines the result: scenario, bridge model, code"),
        "fingerprint_json": Column("string", "1", "the fingerprint's parts: scenario and model digests, code version"),
        "files_json": Column(
            "string", "1", "the run's manifest: every other file it wrote, with its size [B] and SHA-256 (integrity)"
        ),
    },
    "modal": _modal_columns(1),
    "stations": {
        "t": Column("float64", "s", "time in the recorded window"),
        "x": Column("float64", "m", "station from the west anchorage"),
        **{c: Column("float64", u, d) for c, u, d in _RESPONSE},
        **{
            f"{c}_acc": Column(
                "float64",
                f"{u}/s^2",
                d.replace("displacement", "acceleration").replace("twist", "angular acceleration"),
            )
            for c, u, d in _RESPONSE
        },
    },
    "envelopes": {
        "x": Column("float64", "m", "envelope point from the west anchorage"),
        **{
            f"{c}_{e}": Column("float64", u, f"{'smallest' if e == 'min' else 'largest'} {d}")
            for c, u, d in _RESPONSE
            for e in ("min", "max")
        },
    },
    "vehicles": _vehicle_columns(),
    "traffic_events": {
        "t": Column("float64", "s", "time in the recorded window (negative: in the run-up or the traffic warm-up)"),
        "event": Column(
            "string",
            "1",
            "incident_requested, incident_stopped, lane_closed, lane_opened, speed_limit, ban, lift_ban, close, reopen",
        ),
        "vehicle_id": Column("int64", "1", "the incident's vehicle (-1: none)"),
        "direction": Column("int8", "1", "0 eastbound, 1 westbound (-1: both or none)"),
        "lane": Column("int8", "1", "lane index, 0 the slow lane (-1: none)"),
        "x": Column("float64", "m", "where, from the west anchorage (a closure: its west end; NaN: nowhere)"),
        "mean_ms": Column(
            "float64", "m/s", "the anemometer's moving mean the decision was taken at (NaN: no decision)"
        ),
        "gust_ms": Column("float64", "m/s", "the anemometer's gust at the decision (NaN: no decision)"),
        "detail": Column("string", "1", "the new limit, the class, the closed stretch or the stop"),
    },
    "vehicle_summary": _vehicle_summary_columns(),
    "wheel_summary": _wheel_summary_columns(),
}


assert tuple(TABLES) == TABLE_NAMES, "bridgesim.results.layout.TABLE_NAMES names every table of TABLES, in order"


def columns(table: str, n_modes: int | None = None) -> dict:
    """The columns of ``table`` (name -> :class:`Column`); ``modal`` needs ``n_modes``."""
    if table == "modal":
        if n_modes is None:
            raise ValueError("the modal table's columns need n_modes")
        return _modal_columns(n_modes)
    return TABLES[table]


def model_key(model) -> str:
    """The digest of a modal model's arrays (64 hex digits; its stored file is named by the first 16)."""
    from ..cache import digest

    # unframed: the bare bytes of the arrays one after another, as the names were always
    # made, so that a model keeps its file name across versions
    return digest(
        *(
            np.ascontiguousarray(getattr(model, name)).tobytes()
            for name in ("x", "f_hz", "zeta", "h", "p", "alpha", "dh", "dp", "m", "I")
        ),
        framed=False,
    )


def result_scenario(scenario) -> dict:
    """The resolved scenario (a Scenario or its JSON) as a plain dict, without :data:`FINGERPRINT_FREE_KEYS`."""
    data = json.loads(scenario) if isinstance(scenario, str) else json.loads(scenario.model_dump_json())
    for key in FINGERPRINT_FREE_KEYS:
        *parents, leaf = key.split(".")
        node = data
        for p in parents:
            node = node.get(p, {})
        node.pop(leaf, None)
    return data


def fingerprint_parts(scenario, model, code: str) -> dict:
    """What determines one run's result, each part as a short digest or a version.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario; :data:`FINGERPRINT_FREE_KEYS` are left out. When it names an
        aerodynamic coefficients file or a file of flutter derivatives, the file's content
        counts too.
    model : ModalModel
        The bridge model the run uses (its arrays, damping applied).
    code : str
        The code version (:func:`bridgesim.provenance.code_version`).

    Returns
    -------
    dict
        ``scenario`` and ``model`` (16 hex digits each) and ``code`` (the version and a
        digest of the package sources).
    """
    from ..cache import digest, source_digest

    data = result_scenario(scenario)
    parts = [json.dumps(data, sort_keys=True)]
    for coefficients in (
        data.get("aero", {}).get("coefficients_file"),
        data.get("aero", {}).get("flutter_derivatives"),  # a CSV file's path (else a built-in set's name)
        data.get("vehicles", {}).get("aero_coefficients_file"),
    ):
        if coefficients and Path(coefficients).is_file():
            parts.append(source_digest([coefficients]))
    # the version names a commit; the sources' digest tells uncommitted edits (a ".dirty"
    # version) and frozen editable-install metadata apart
    return {
        "scenario": digest(*parts)[:16],
        "model": model_key(model)[:16],
        "code": f"{code} src-{package_source_digest()[:12]}",
    }


@functools.lru_cache(maxsize=1)
def package_source_digest() -> str:
    """SHA-256 (hex) of the package's Python sources: the code a result depends on."""
    from ..cache import package_sources, source_digest

    return source_digest(package_sources(Path(__file__).parent.parent))


def fingerprint(parts: dict) -> str:
    """The run's fingerprint (16 hex digits) from :func:`fingerprint_parts`."""
    from ..cache import digest

    return digest(parts["scenario"], parts["model"], parts["code"])[:16]


def remove_run(out_dir, case: int, scenario: str, realisation: int) -> None:
    """Remove every partition of one run, ``runs`` first (a run redone is not complete until
    it is written again, and none of its old tables may be read beside the new ones)."""
    for table in ("runs", *(t for t in TABLES if t != "runs")):
        (partition_dir(out_dir, table, case, scenario, realisation) / PART_NAME).unlink(missing_ok=True)


def remove_temporary_files(out_dir) -> list[Path]:
    """Remove the temporary files of partitions and models under ``out_dir``; return them.

    Only for a folder no other study writes into (the study holds its lock).
    """
    out = Path(out_dir)
    found = [*out.glob(f"table=*/*/*/*/{TMP_NAME}"), *out.glob("models/.*.tmp.parquet")]
    for path in found:
        if path.is_dir() and not path.is_symlink():  # not bridgesim's: never removed
            raise ResultsFolderError(
                f"--out {out}: {path.relative_to(out)} is a folder, where bridgesim writes a temporary file; "
                "move or remove it, then run the same command again"
            )
    for path in found:
        path.unlink(missing_ok=True)
    return found


def open_table(
    out_dir,
    table: str,
    case: int,
    scenario: str,
    realisation: int,
    n_modes: int | None = None,
    metadata: dict | None = None,
) -> TableWriter:
    """A writer of one run's partition of ``table``, with the table's columns and units.

    ``metadata``: extra key-value pairs of the file's schema (values: str or JSON-able).
    """
    meta = {"bridgesim.units": "SI: m, rad, s, N; per-column units in the field metadata", **(metadata or {})}
    return TableWriter(
        partition_dir(out_dir, table, case, scenario, realisation) / PART_NAME, columns(table, n_modes), metadata=meta
    )


#: Bytes a table buffers before it writes a row group [B]. A budget in bytes, not rows: the
#: modal table's rows are ~1 kB (q, q', q'' of every mode), so 50,000 rows (the earlier
#: fixed count) held 50 MB and an hour's run (36,000 rows at 0.1 s) never wrote one early:
#: its buffer was what still grew with duration once the wind came in segments (4 MB per
#: 600 s, measured with tracemalloc). 4 MiB groups stay large enough for column readers.
ROW_GROUP_BYTES = 4 * 2**20
#: Bounds of the rows of a group [-]: narrow tables keep the earlier 50,000.
ROW_GROUP_ROWS = (1_000, 50_000)


def group_rows(columns: dict) -> int:
    """Rows of ``columns`` (name -> numpy dtype name; strings counted as 16 bytes) that fill
    :data:`ROW_GROUP_BYTES`, within :data:`ROW_GROUP_ROWS`."""
    row = sum(16 if dtype == "string" else np.dtype(dtype).itemsize for dtype in columns.values())
    lo, hi = ROW_GROUP_ROWS
    return int(min(hi, max(lo, ROW_GROUP_BYTES // max(row, 1))))


class TableWriter:
    """Buffered, streaming writer of one partition; memory bounded by ``rows_per_group``
    (default: :func:`group_rows`, about :data:`ROW_GROUP_BYTES`)."""

    def __init__(self, path: Path, columns: dict, rows_per_group: int | None = None, metadata: dict | None = None):
        """``columns``: name -> :class:`Column` (or a bare numpy dtype name: no unit)."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.name}.tmp")
        specs = {n: c if isinstance(c, Column) else Column(c, "", "") for n, c in columns.items()}
        self.columns = {n: c.dtype for n, c in specs.items()}
        fields = [
            pa.field(
                n,
                pa.string() if c.dtype == "string" else pa.from_numpy_dtype(np.dtype(c.dtype)),
                metadata={"unit": c.unit, "description": c.description} if c.unit else None,
            )
            for n, c in specs.items()
        ]
        meta = {k.encode(): (v if isinstance(v, str) else json.dumps(v)).encode() for k, v in (metadata or {}).items()}
        self.schema = pa.schema(fields, metadata=meta or None)
        self.rows_per_group = rows_per_group or group_rows(self.columns)
        self._buf = {n: [] for n in self.columns}
        self._n = 0
        self._writer = None
        self.rows_written = 0

    def append(self, **cols) -> None:
        """Append equally long column arrays (scalars broadcast)."""
        n = max((np.size(v) for v in cols.values() if np.ndim(v) > 0), default=1)
        for name, dtype in self.columns.items():
            value = cols[name]
            arr = np.broadcast_to(np.asarray(value, dtype=object if dtype == "string" else dtype), (n,))
            self._buf[name].append(np.array(arr))
        self._n += n
        if self._n >= self.rows_per_group:
            self.flush()

    def flush(self) -> None:
        if self._n == 0:
            return
        if self._writer is None:
            self._writer = pq.ParquetWriter(self.tmp, self.schema, compression="zstd", write_page_checksum=True)
        arrays = [pa.array(np.concatenate(self._buf[n]), type=self.schema.field(n).type) for n in self.columns]
        self._writer.write_table(pa.Table.from_arrays(arrays, schema=self.schema))
        self.rows_written += self._n
        self._buf = {n: [] for n in self.columns}
        self._n = 0

    def close(self) -> None:
        self.flush()
        if self._writer is None:  # an empty table is still a complete table
            pq.write_table(self.schema.empty_table(), self.tmp, write_page_checksum=True)
        else:
            self._writer.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        """Remove the partition: its temporary file, and the file under the final name if
        there is one (closed before a later table of the run failed, or from an earlier
        run of the same partition being redone). Empty partition folders go too."""
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:  # the disk that failed the write may fail the footer too
                pass
            self._writer = None
        self.tmp.unlink(missing_ok=True)
        self.path.unlink(missing_ok=True)
        folder = self.path.parent
        for _ in range(3):  # realisation=, scenario=, case= (table= stays)
            try:
                folder.rmdir()
            except OSError:
                break
            folder = folder.parent


def read_table(out_dir, table: str, **filters):
    """Read one table of a results folder into pandas, optionally filtered by partition keys.

    The folder is checked first: every complete run's files must exist with the sizes its
    manifest gives (:func:`bridgesim.results.integrity.verify_sizes`, once per state of the
    folder's ``runs`` files), and a file that cannot be read is named with its run.

    Raises
    ------
    FileNotFoundError
        The folder has no such table.
    bridgesim.results.integrity.DamagedResultsError
        A complete run's file is missing, cut short or unreadable.
    """
    import pyarrow.dataset as ds

    path = Path(out_dir) / f"table={table}"
    _verify_once(Path(out_dir))
    if not path.is_dir():
        raise FileNotFoundError(f"{out_dir}: no table {table!r}")
    expr = None
    for key, value in filters.items():
        term = ds.field(key) == value
        expr = term if expr is None else expr & term
    try:
        dataset = ds.dataset(path, format="parquet", partitioning="hive")
        scan = ds.ParquetFragmentScanOptions(page_checksum_verification=True)
        return dataset.to_table(filter=expr, fragment_scan_options=scan).to_pandas()
    except (pa.ArrowException, OSError) as err:
        raise _damaged_file(Path(out_dir), table, err) from None


def _runs_state(out: Path) -> tuple:
    """What identifies the state of a folder's complete runs: each runs file's path, size and mtime."""
    state = []
    for p in sorted(out.glob(f"table=runs/case=*/scenario=*/realisation=*/{PART_NAME}")):
        st = p.stat()
        state.append((str(p), st.st_size, st.st_mtime_ns))
    return tuple(state)


_verified: dict = {}


def _verify_once(out: Path) -> None:
    """:func:`bridgesim.results.integrity.verify_sizes` of ``out``, skipped while its runs files are unchanged."""
    if not out.is_dir():
        return
    key = str(out.resolve())
    state = _runs_state(out)
    if _verified.get(key) == state:
        return
    verify_sizes(out)
    _verified[key] = state


def _damaged_file(out: Path, table: str, err: BaseException):
    """The error of a table that did not read: the first of its files that does not, named with its run."""
    for part in sorted((out / f"table={table}").glob(f"case=*/scenario=*/realisation=*/{PART_NAME}")):
        try:
            pq.read_table(part, page_checksum_verification=True)
        except (pa.ArrowException, OSError) as bad:
            keys = dict(p.split("=", 1) for p in part.relative_to(out).parts[1:4])
            rel = str(part.relative_to(out))
            check = RunCheck(int(keys["case"]), keys["scenario"], int(keys["realisation"]))
            check.problems.append(f"{rel}: cannot be read ({short_error(bad)})")
            return DamagedResultsError(damaged_message(out, [check]))
    return DamagedResultsError(f"{out}: table {table!r} cannot be read ({short_error(err)})")


def save_model(out_dir, model) -> str:
    """Store the run's modal model beside the results, once per distinct model.

    Returns its path relative to ``out_dir`` (``models/model-<hash>.parquet``), which the
    ``runs`` table records so that post-processing can rebuild deck motion anywhere.
    """
    from ..bridge.modal import save

    rel = f"models/model-{model_key(model)[:16]}.parquet"
    path = Path(out_dir) / rel
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.parquet")
        try:
            save(model, tmp)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    return rel


def deck_grid(spacing_m: float, x0: float = 0.0, x1: float | None = None, key_points: dict | None = None) -> np.ndarray:
    """Deck positions [m] about ``spacing_m`` apart from ``x0`` to ``x1``, with the key points.

    The regular points divide [x0, x1] evenly; every key point in that range
    (``parameters.KEY_POINTS_X_M`` by default: anchorages, pylons, side-span midpoints,
    main-span quarter points, midspan) is added exactly, and a regular point within 1 mm of
    one gives way to it.

    >>> deck_grid(1000.0).round(1).tolist()
    [0.0, 267.5, 535.0, 898.0, 941.0, 1347.0, 1753.0, 1796.0, 2159.0, 2426.5, 2694.0]
    """
    from .. import parameters as P

    x1 = P.DECK_LENGTH_M if x1 is None else float(x1)
    keys = np.array([x for x in (P.KEY_POINTS_X_M if key_points is None else key_points).values() if x0 <= x <= x1])
    regular = np.linspace(x0, x1, int(round((x1 - x0) / spacing_m)) + 1)
    if keys.size:
        regular = regular[np.min(np.abs(regular[:, None] - keys[None, :]), axis=1) > 1e-3]
    return np.union1d(regular, keys)
