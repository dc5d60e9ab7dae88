"""What watches a run step by step: the Recorder hooks and the recorders built in.

:func:`bridgesim.studies.realisation.integrate` calls every recorder's hooks (:class:`Recorder`)
with the run at each traffic step (:class:`StepInfo`) and once at the end
(:class:`IntegrationTotals`). Built in: the Parquet tables of a realisation
(:func:`parquet_recorders`: modal, stations, envelopes, vehicles, vehicle and wheel
summaries, traffic events; each a :class:`TableRecorder`, committed by ``close`` and
removed by ``abort``), the in-memory modal history (:class:`ModalHistory`), the progress
bar (:class:`ProgressBar`) and the seconds per part (:class:`Timing`). A user can pass
their own.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import parameters as P
from ..vehicles.wheel_loads import dlc_from_sums
from .inputs import RealisationInputs


@dataclass
class StepInfo:
    """What one traffic step was: its index, recorded time and the seconds it took."""

    k: int  # traffic step, 1..n_steps (0: the start state)
    t: float | None  # time in the recorded window [s] (None during run-up)
    k_rec: int | None  # step index in the recorded window (None during run-up)
    wait_s: float = 0.0  # waiting for the traffic frame
    sync_s: float = 0.0  # vehicles entering and leaving
    solve_s: float = 0.0  # the compiled step


@dataclass
class IntegrationTotals:
    """What a whole integration took: its steps, vehicle-steps and seconds per part."""

    steps: int = 0
    vehicle_steps: int = 0  # sum over steps of the vehicles in the model
    wait_s: float = 0.0
    sync_s: float = 0.0
    solve_s: float = 0.0
    record_s: float = 0.0  # in the recorders


class Recorder:
    """Something that watches a run step by step. Every hook is optional.

    ``start(run, n_steps)`` once after the static start; ``frame(run, k)`` when traffic
    frame k has arrived, while SUMO is idle (draw on the terminal here); ``step(run,
    info)`` after every traffic step, and once with ``k = 0`` for the start state when
    there is no run-up; ``window(run)`` when the recorded window begins (after the
    run-up; the run's records were just reset); ``finish(run, totals)`` after the last
    step (vehicles retired); ``close()`` to commit what was recorded; ``abort()`` on
    failure (nothing half-written may remain).
    """

    def start(self, run, n_steps: int) -> None: ...
    def frame(self, run, k: int) -> None: ...
    def window(self, run) -> None: ...
    def step(self, run, info: StepInfo) -> None: ...
    def finish(self, run, totals: IntegrationTotals) -> None: ...
    def close(self) -> None: ...
    def abort(self) -> None: ...


class ProgressBar(Recorder):
    """A bar over the traffic steps (drawn while SUMO is idle), :func:`bridgesim.studies.progress.step_bar`:
    no rate or ETA until the first step (which compiles the kernels on a new machine) is
    done; in a study's pool worker it reports to the study's bars in the main process."""

    def __init__(self, description: str):
        self.description = description
        self.bar = None

    def start(self, run, n_steps):
        from .progress import step_bar

        self.bar = step_bar(n_steps, self.description, run.deck_paths)

    def frame(self, run, k):
        self.bar.update(1)

    def finish(self, run, totals):
        self.close()

    def close(self, done: bool = True):
        if self.bar is not None:
            self.bar.close(done)
            self.bar = None

    def abort(self):
        self.close(done=False)


class Timing(Recorder):
    """Seconds per part of the realisation (the ``timing_json`` of the runs table)."""

    def __init__(self, wall0: float, prepared: dict):
        self.wall0 = wall0
        # with the traffic thread, ``traffic`` is SUMO's own time (it overlaps the set-up
        # and the solve) and ``traffic_wait`` the time the solver waited for a frame
        self.seconds = dict(
            setup=0.0,
            wind=prepared.get("wind", 0.0),
            road=prepared.get("road", 0.0),
            start=prepared.get("start", 0.0),
            traffic=0.0,
            traffic_wait=0.0,
            sync=0.0,
            solve=0.0,
            output=0.0,
        )

    def start(self, run, n_steps):
        self.seconds["setup"] = time.perf_counter() - self.wall0  # wall time before the first step

    def finish(self, run, totals):
        s = self.seconds
        s["traffic_wait"], s["sync"], s["solve"], s["output"] = (
            totals.wait_s,
            totals.sync_s,
            totals.solve_s,
            totals.record_s,
        )


class ModalHistory(Recorder):
    """The modal state at every output step, in memory (``t`` [s], ``q`` per mode)."""

    def __init__(self, every: int = 1):
        self.every = int(every)
        self.t, self.q, self.qdd = [], [], []

    def step(self, run, info):
        if info.k_rec is not None and info.k_rec % self.every == 0:
            self.t.append(info.t)
            self.q.append(run.q.copy())
            self.qdd.append(run.qdd.copy())

    def arrays(self):
        return np.array(self.t), np.array(self.q), np.array(self.qdd)


# ---------------------------------------------------------------------------------------
# Parquet recorders
# ---------------------------------------------------------------------------------------
class TableRecorder(Recorder):
    """A recorder that writes one Parquet partition: committed by close, removed by abort."""

    def __init__(self, writer):
        self.writer = writer

    def close(self):
        self.writer.close()

    def abort(self):
        self.writer.abort()


class ModalRows(TableRecorder):
    """The ``modal`` table: t, q, qd, qdd of every mode at the output interval. Rows are
    buffered as one block and handed to the writer a thousand at a time (one append per
    row of ~90 columns would cost more than the solver's output step)."""

    def __init__(self, writer, every: int, block: int = 1000):
        self.writer, self.every, self.block = writer, every, block
        self.names = list(writer.columns)
        self.rows = []

    def step(self, run, info):
        if info.k_rec is not None and info.k_rec % self.every == 0:
            self.rows.append(np.concatenate(([info.t], run.q, run.qd, run.qdd)))
            if len(self.rows) >= self.block:
                self._flush()

    def _flush(self):
        if self.rows:
            m = np.array(self.rows)
            self.writer.append(**{name: m[:, k] for k, name in enumerate(self.names)})
            self.rows = []

    def finish(self, run, totals):
        self._flush()


class StationRows(TableRecorder):
    """The ``stations`` table: h, p, alpha and their accelerations at every output station,
    buffered as blocks of steps (one table append per step cost more than the rows)."""

    def __init__(self, writer, run, every: int, block: int = 1000):
        self.writer, self.every, self.block = writer, every, block
        self.x = run.station_x
        self.shapes = np.vstack(run.station_shapes)  # (3 stations, modes): h, p, alpha rows
        self.t = np.empty(block)
        self.values = np.empty((block, 2, self.shapes.shape[0]))  # displacement, acceleration
        self.n = 0

    def step(self, run, info):
        if info.k_rec is None or info.k_rec % self.every:
            return
        self.t[self.n] = info.t
        self.values[self.n] = (self.shapes @ np.stack((run.q, run.qdd), axis=1)).T
        self.n += 1
        if self.n == self.block:
            self._flush()

    def _flush(self):
        if self.n == 0:
            return
        ns, n = self.x.size, self.n
        v = self.values[:n].reshape(n, 2, 3, ns)
        cols = {
            name: v[:, kind, comp].ravel()
            for kind, suffix in ((0, ""), (1, "_acc"))
            for comp, name in ((0, "h" + suffix), (1, "p" + suffix), (2, "alpha" + suffix))
        }
        self.writer.append(t=np.repeat(self.t[:n], ns), x=np.tile(self.x, n), **cols)
        self.n = 0

    def finish(self, run, totals):
        self._flush()


class VehicleRows(TableRecorder):
    """The ``vehicles`` table: every vehicle on the deck at the vehicle output interval
    (``enabled`` False, ``output.vehicles = false``: the table is written empty)."""

    def __init__(self, writer, every: int, enabled: bool = True):
        self.writer, self.every, self.enabled = writer, every, enabled

    def step(self, run, info):
        if not self.enabled or info.k_rec is None or info.k_rec % self.every:
            return
        from ..solver.kernel import NWHEEL_MAX

        f = run.fleet
        slots = np.flatnonzero(f.active & f.on_deck)
        if slots.size:
            forces = np.where(np.arange(NWHEEL_MAX)[None, :] < f.nw[slots, None], f.fc_last[slots], np.nan)
            cols = {f"f_{w + 1:02d}": forces[:, w] for w in range(NWHEEL_MAX)}
            left, right = forces[:, 0::2], forces[:, 1::2]
            with np.errstate(invalid="ignore", divide="ignore"):
                ltr = np.nanmax(np.abs(left - right) / (left + right), axis=1)
            side, v_rel, yaw, mu = run.vehicle_wind()
            total = np.nansum(forces, axis=1)
            names = np.array(P.VEHICLE_CLASSES, dtype=object)[f.vclass[slots]]
            self.writer.append(
                t=info.t,
                vehicle_id=f.id[slots],
                **{"class": names},
                lane=f.lane[slots],
                x=f.x1[slots],
                speed=np.abs(f.v1[slots]),
                acc_bounce=f.ua[slots, 0],
                acc_pitch=f.ua[slots, 1],
                acc_roll=f.ua[slots, 2],
                ltr=ltr,
                side_slip_index=np.abs(side[slots]) / (mu * total),
                relative_wind=v_rel[slots],
                yaw_deg=np.degrees(yaw[slots]),
                **cols,
            )


class VehicleSummary(TableRecorder):
    """The ``vehicle_summary`` and ``wheel_summary`` tables: one row per vehicle that was
    on the deck in the window, with every per-vehicle record
    (bridgesim.solver.kernel.VEHICLE_RECORDS) and its wheels' dynamic load coefficients and
    lift-offs; one row per wheel station of those vehicles
    (:func:`crossing_tables`)."""

    def __init__(self, writer, wheel_writer=None):
        self.writer, self.wheel_writer = writer, wheel_writer

    def finish(self, run, totals):
        vehicles, wheels = crossing_tables(run.retired, run.settings.dt)
        if vehicles:
            self.writer.append(**vehicles)
            if self.wheel_writer is not None:
                self.wheel_writer.append(**wheels)

    def close(self):
        try:
            self.writer.close()
        finally:  # the wheel table is committed with the vehicle table, or removed with the run
            if self.wheel_writer is not None:
                self.wheel_writer.close()

    def abort(self):
        try:
            self.writer.abort()
        finally:
            if self.wheel_writer is not None:
                self.wheel_writer.abort()


class TrafficEvents(TableRecorder):
    """The ``traffic_events`` table: incidents, lane closures and the operation's decisions,
    one row each, with the time and the anemometer's reading (written when the run's
    result is known: the events are the traffic session's log)."""

    def record(self, events: list) -> None:
        if not events:
            return
        # an event without a value in a column: NaN, -1 or "" by the column's type
        missing = {"float64": np.nan, "string": ""}
        self.writer.append(
            **{
                name: [missing.get(dtype, -1) if e.get(name) is None else e[name] for e in events]
                for name, dtype in self.writer.columns.items()
            }
        )


class EnvelopeTable(TableRecorder):
    """The ``envelopes`` table: the run envelopes (every structural step) of h, p, alpha."""

    def __init__(self, writer):
        self.writer = writer

    def finish(self, run, totals):
        self.writer.append(
            x=run.envelope_x,
            h_min=run.env_min[0],
            h_max=run.env_max[0],
            p_min=run.env_min[1],
            p_max=run.env_max[1],
            alpha_min=run.env_min[2],
            alpha_max=run.env_max[2],
        )


def parquet_recorders(out_dir, inputs: RealisationInputs, run) -> dict:
    """The Parquet tables of a realisation as recorders, keyed by table name (``runs`` aside)."""
    from ..results.tables import open_table

    pl, sc = inputs.plan, inputs.scenario

    def table(name, **kw):
        return open_table(out_dir, name, sc.case, pl.name, pl.realisation, **kw)

    return {
        "modal": ModalRows(
            table("modal", n_modes=inputs.model.n_modes, metadata={"bridgesim.modes": inputs.model.table()}),
            every=inputs.output_every,
        ),
        "stations": StationRows(table("stations"), run, every=inputs.output_every),
        "envelopes": EnvelopeTable(table("envelopes")),
        "vehicles": VehicleRows(table("vehicles"), every=inputs.vehicle_output_every, enabled=sc.output.vehicles),
        "vehicle_summary": VehicleSummary(table("vehicle_summary"), table("wheel_summary")),
        "traffic_events": TrafficEvents(table("traffic_events")),
    }


def crossing_tables(retired, dt: float) -> tuple[dict, dict]:
    """The ``vehicle_summary`` and ``wheel_summary`` columns of retired vehicles.

    Parameters
    ----------
    retired : list of dict
        :attr:`bridgesim.solver.coupling.CoupledRun.retired` (raw per-vehicle records by name, wheel
        records, static forces).
    dt : float
        Structural step [s].

    Returns
    -------
    (vehicles, wheels) : dict, dict
        Column arrays of the vehicles that were on the deck, and of their wheels.
    """
    from ..solver.kernel import (
        VEHICLE_RECORDS,
        W_DEV_SQ_SUM,
        W_DEV_SUM,
        W_GAP_MAX,
        W_LIFT_OFFS,
        W_LIFT_STEPS,
        W_RATIO_MIN,
        W_STEPS,
    )

    veh_cols: dict = {}
    wheel_cols: dict = {}
    classes = np.array(P.VEHICLE_CLASSES, dtype=object)
    for r in retired:
        seen = ~np.isnan(r["t_enter"])
        if not seen.any():
            continue
        nw = r["n_wheels"][seen]
        wrec = r["wheel_records"][seen]
        fstat = r["static_force"][seen]
        present = np.arange(wrec.shape[1])[None, :] < nw[:, None]
        dlc, mean = dlc_from_sums(wrec[..., W_STEPS], wrec[..., W_DEV_SUM], wrec[..., W_DEV_SQ_SUM], fstat)
        dlc = np.where(present, dlc, np.nan)
        steps_on = r["steps_on_deck"][seen]
        with np.errstate(invalid="ignore", divide="ignore"):
            speed_mean = np.where(steps_on > 0, r["speed_sum"][seen] / steps_on, np.nan)
            comfort = {
                "aw_z": np.sqrt(r["awz_sq_sum"][seen] / steps_on),
                "aw_y": np.sqrt(r["awy_sq_sum"][seen] / steps_on),
                "vdv_z": (r["awz_4_sum"][seen] * dt) ** 0.25,
                "vdv_y": (r["awy_4_sum"][seen] * dt) ** 0.25,
            }
            dlc_max = np.nanmax(np.where(present, dlc, -np.inf), axis=1)
        unit = r["wheel_unit"][seen] if "wheel_unit" in r else np.zeros(wrec.shape[:2], dtype=np.int64)
        one_unit = ~np.any(present & (unit == 1), axis=1)
        block = {
            "vehicle_id": r["vehicle_id"][seen],
            "class": classes[r["vclass"][seen]],
            "lane": r["lane"][seen],
            **{rec.column: r[rec.name][seen] * (dt if rec.times_dt else 1.0) for rec in VEHICLE_RECORDS if rec.column},
            "ltr_unit2_max": np.where(one_unit, np.nan, r["ltr_unit2_max"][seen]),  # a one-body vehicle has none
            "speed_mean": speed_mean,
            "dlc_max": np.where(np.isfinite(dlc_max), dlc_max, np.nan),  # NaN: fewer than two steps on the deck
            "lift_off_count": np.where(present, wrec[..., W_LIFT_OFFS], 0.0).sum(axis=1).astype(np.int64),
            "lift_off_gap_max": np.where(present, wrec[..., W_GAP_MAX], 0.0).max(axis=1),
            **comfort,
        }
        for k, v in block.items():
            veh_cols.setdefault(k, []).append(v)
        vi, wi = np.nonzero(present)
        wheel_block = {
            "vehicle_id": r["vehicle_id"][seen][vi],
            "class": classes[r["vclass"][seen]][vi],
            "wheel": (wi + 1).astype(np.int8),
            "unit": (unit[vi, wi] + 1).astype(np.int8),
            "static_load": fstat[vi, wi],
            "load_mean": mean[vi, wi],
            "dlc": dlc[vi, wi],
            "load_ratio_min": wrec[vi, wi, W_RATIO_MIN],
            "lift_off_count": wrec[vi, wi, W_LIFT_OFFS].astype(np.int64),
            "lift_off_s": wrec[vi, wi, W_LIFT_STEPS] * dt,
            "lift_off_gap_max": wrec[vi, wi, W_GAP_MAX],
        }
        for k, v in wheel_block.items():
            wheel_cols.setdefault(k, []).append(v)
    return (
        {k: np.concatenate(v) for k, v in veh_cols.items()},
        {k: np.concatenate(v) for k, v in wheel_cols.items()},
    )
