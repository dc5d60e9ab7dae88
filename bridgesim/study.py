"""Runs: one realisation of one scenario (W, T or WT), and studies of many on a process pool.

A realisation's seed tree (numpy SeedSequence of ``[scenario.seed, realisation]``) fixes
the mean wind drawn from the case's range, the turbulence, the traffic (demand and SUMO's
seed), the road and the vehicle parameters. W, T and WT of one realisation share it, so
W and T are the two halves of WT and ``W+T`` can be formed in post-processing.

* W: wind only: the deck's aerodynamics with turbulence, no vehicles (SUMO not started).
* T: traffic only: vehicles on the rough road, no wind (still air: no aerodynamic forces).
* WT: both at once.

The speed limit of T and WT follows from the realisation's mean wind by the rule table,
so T carries exactly the traffic of WT.
"""
from __future__ import annotations

import functools
import json
import os
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import parameters as P
from .config import Scenario, ScenarioError, realisation_seeds
from .results import PART_NAME, TableWriter, partition_dir, run_complete, save_model

SCENARIOS = ("W", "T", "WT")
#: turbulence components the deck forces use: the 2-D quasi-steady section sees the
#: along-wind u and vertical w only (the v phases are still drawn, so u and w are the
#: same records whether v is generated or not)
AERO_COMPONENTS = ("u", "w")


@functools.lru_cache(maxsize=4)
def _default_bridge(n_modes: int):
    from .greatbelt import build_cached

    return build_cached(n_modes=n_modes)


def bridge_model(scenario: Scenario):
    """The scenario's modal model (default Great Belt, or a modal file), damping applied."""
    from dataclasses import replace

    from . import modal

    b = scenario.bridge
    if b.modal_file:
        try:
            model = modal.load(b.modal_file, renormalise=b.renormalise)
        except modal.ModalModelError as err:
            raise ScenarioError(f"bridge.modal_file: {err}") from None
        model = model.subset(min(b.n_modes, model.n_modes))
    else:
        model = _default_bridge(b.n_modes)
    if b.damping_ratio is not None:
        model = replace(model, zeta=np.full(model.n_modes, b.damping_ratio))
    return model


def vehicle_models(scenario: Scenario):
    from .vehicles import VehicleError, build

    try:
        return [build(name, scenario.vehicles.parameters(name)) for name in P.VEHICLE_CLASSES]
    except VehicleError as err:
        raise ScenarioError(f"vehicles: {err}") from None


def aerodynamics(scenario: Scenario):
    from .aero import AeroCoefficients, AeroError, AeroParameters, DeckAerodynamics, greatbelt_linear

    a = scenario.aero
    try:
        table = (AeroCoefficients.from_file(a.coefficients_file, a.width_m, a.drag_reference_m, a.lift_reference_m,
                                            a.moment_reference_m)
                 if a.coefficients_file else greatbelt_linear(width_m=a.width_m))
    except AeroError as err:
        raise ScenarioError(f"aero.coefficients_file: {err}") from None
    params = AeroParameters(air_density=a.air_density, width_m=a.width_m, reference_offsets=tuple(a.reference_offsets),
                            static_angle_rad=np.radians(a.static_angle_deg))
    return DeckAerodynamics(table, params, linearised=a.linearised)


def git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


@dataclass
class Plan:
    """Everything checked before work starts for one (scenario, realisation)."""

    scenario: Scenario
    name: str
    realisation: int
    mean_speed: float
    speed_limit_kmh: float | None
    has_wind: bool
    has_traffic: bool


def plan(scenario: Scenario, name: str, realisation: int) -> Plan:
    """Validate a run before any work: scenario name, closure, time step, inputs."""
    from .coupling import check_time_step

    if name not in SCENARIOS:
        raise ScenarioError(f"unknown scenario {name!r}; use one of {', '.join(SCENARIOS)}")
    seeds = realisation_seeds(scenario.seed, realisation).spawn(5)
    U = scenario.wind.resolve_mean_speed(np.random.default_rng(seeds[0]))
    has_wind = "W" in name and scenario.wind.enabled
    has_traffic = "T" in name and scenario.traffic.enabled and scenario.traffic.daily_volume > 0
    limit = None
    if "T" in name:
        limit = scenario.wind.speed_limit_kmh(U)  # raises BridgeClosedError above closure
    if has_traffic and scenario.solver.vehicle_model == "dynamic":
        check_time_step(scenario.solver.dt_s, scenario.traffic.dt_s, vehicle_models(scenario),
                        scenario.solver.min_steps_per_period)
    else:
        check_time_step(scenario.solver.dt_s, scenario.traffic.dt_s, [])
    bridge_model(scenario)
    if has_wind:
        aerodynamics(scenario)
    return Plan(scenario, name, realisation, U, limit, has_wind, has_traffic)


def _empty_frame(t: float):
    """A traffic frame without vehicles (scenario W)."""
    from .traffic import TrafficFrame

    z, e = np.zeros(0, dtype=np.int64), np.zeros(0)
    return TrafficFrame(t=t, vehicle_id=z, vclass=z, direction=z, lane=z, y=e, x=e, speed=e)


def traffic_thread_wanted(setting: str, concurrent_runs: int = 1) -> bool:
    """Whether SUMO gets a thread of its own (``solver.traffic_thread``).

    ``auto``: yes when the process may use at least two cores per concurrent run; a study
    with a worker per core gains nothing from it (the cores are already busy).
    """
    if setting != "auto":
        return setting == "on"
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return cores >= 2 * max(int(concurrent_runs), 1)


def run_realisation(scenario: Scenario, name: str, realisation: int, out_dir, progress: bool = False,
                    concurrent_runs: int = 1) -> dict:
    """Run one realisation of scenario ``name`` and write its partitions under ``out_dir``.

    BLAS runs single-threaded meanwhile, so results do not depend on the machine's cores.
    ``concurrent_runs``: how many runs share the machine (for ``solver.traffic_thread = auto``).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run_realisation(scenario, name, realisation, out_dir, progress,
                                traffic_thread_wanted(scenario.solver.traffic_thread, concurrent_runs))


def _run_realisation(scenario: Scenario, name: str, realisation: int, out_dir, progress: bool,
                     threaded: bool) -> dict:
    from .coupling import CoupledRun, SolverSettings, AERO_FULL, AERO_OFF
    from .roughness import RoadSurface, default_track_lines, generate as generate_road
    from .traffic import SteppedAhead, TrafficSession
    from .turbulence import generate as generate_wind

    wall0 = time.perf_counter()
    pl = plan(scenario, name, realisation)
    sc = scenario
    seeds = realisation_seeds(sc.seed, realisation).spawn(5)
    _, wind_seq, traffic_seq, road_seq, vehicle_seq = seeds
    run_up, duration = sc.solver.run_up_s, sc.duration_s
    total = run_up + duration
    # seconds per part; with the traffic thread, ``traffic`` is SUMO's own time (it overlaps
    # the set-up and the solve) and ``traffic_wait`` the time the solver waited for a frame
    timing = dict(setup=0.0, wind=0.0, road=0.0, traffic=0.0, traffic_wait=0.0, sync=0.0, solve=0.0, output=0.0)
    session = traffic = writers = None
    n_ids = 1
    try:
        t0 = time.perf_counter()
        wind = aero = None
        if pl.has_wind:
            x_wind = np.linspace(0.0, P.DECK_LENGTH_M, sc.turbulence.n_points)
            n_wind = int(np.ceil(total / sc.turbulence.dt_s)) + 2
            n_wind += n_wind % 2
            wind = generate_wind(x_wind, pl.mean_speed, n_wind * sc.turbulence.dt_s, sc.turbulence.dt_s,
                                 np.random.default_rng(wind_seq), sc.turbulence.parameters(),
                                 method=sc.turbulence.method, components=AERO_COMPONENTS)
            aero = aerodynamics(sc)
        timing["wind"] = time.perf_counter() - t0
        if pl.has_traffic:
            session = TrafficSession.from_scenario(sc.model_copy(update={"duration_s": total}), pl.speed_limit_kmh,
                                                   traffic_seq, read_accel=False)
            n_ids = max(len(session.demand), 1)
            traffic = SteppedAhead(session, threaded)
            # with the thread, SUMO's warm-up runs while the rest is set up; the wind comes
            # first because its many small numpy calls would wait on libsumo's lock (1.3 s
            # beside the warm-up against 0.15 s alone)
            traffic.start()
        model = bridge_model(sc)

        t0 = time.perf_counter()
        margin = sc.traffic.entry_margin_m + 30.0
        if pl.has_traffic and sc.road.enabled:
            road = generate_road(-margin, P.DECK_LENGTH_M + margin, np.random.default_rng(road_seq), sc.road.road_class,
                                 default_track_lines(), sc.road.dx_m, tuple(sc.road.band_cycles_per_m),
                                 contact_length_m=sc.road.contact_length_m)
        else:
            road = RoadSurface.flat(-margin, P.DECK_LENGTH_M + margin)
        timing["road"] = time.perf_counter() - t0

        settings = SolverSettings(dt=sc.solver.dt_s, tolerance=sc.solver.tolerance,
                                  max_iterations=sc.solver.max_iterations,
                                  aero_mode=AERO_FULL if pl.has_wind else AERO_OFF,
                                  linearised_aero=sc.aero.linearised,
                                  moving_force=sc.solver.vehicle_model == "moving_force",
                                  min_steps_per_period=sc.solver.min_steps_per_period)
        run = CoupledRun(model, settings, sc.traffic.dt_s, vehicle_models(sc) if pl.has_traffic else [], road,
                         wind=wind, aero=aero, n_ids=n_ids, rng=np.random.default_rng(vehicle_seq),
                         unsprung_rel_sd=sc.vehicles.unsprung_mass_rel_sd,
                         suspension_rel_sd=sc.vehicles.suspension_rel_sd, t0=-run_up,
                         envelope_x=_grid(sc.output.envelope_spacing_m), station_x=_grid(sc.output.station_spacing_m),
                         capacity=sc.solver.vehicle_capacity)
        run.wind_t0 = -run_up

        writers = _open_writers(out_dir, sc, name, realisation, model)
        modal_rows = _ModalRows(writers["modal"], model.n_modes)
        station_rows = _StationRows(writers["stations"], run)
        n_steps = int(round(total / sc.traffic.dt_s))
        out_every = int(round(sc.output.dt_s / sc.traffic.dt_s))
        veh_every = int(round(sc.output.vehicle_dt_s / sc.traffic.dt_s))
        n_run_up = int(round(run_up / sc.traffic.dt_s))
        if traffic is not None:
            t1 = time.perf_counter()
            prev = traffic.frame()
            timing["traffic_wait"] += time.perf_counter() - t1
            traffic.request_step()
        else:
            prev = _empty_frame(0.0)
        run.static_initialise(prev)
        if n_run_up == 0:
            run.reset_records()
            _write_step(writers, modal_rows, station_rows, run, 0.0, write_vehicles=sc.output.vehicles)
        timing["setup"] = time.perf_counter() - wall0  # wall time before the first step
        vehicle_steps = 0
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, desc=f"case {sc.case} {name} r{realisation}", unit="step", mininterval=1.0,
                       disable=None)
        for k in range(1, n_steps + 1):
            # With the traffic thread, SUMO computes frame k + 1 while the kernel integrates
            # step k. The progress bar is drawn while that thread is idle: SUMO's step
            # briefly points stderr at the run's console log, which would swallow it.
            t1 = time.perf_counter()
            nxt = traffic.next_frame() if traffic is not None else _empty_frame(k * sc.traffic.dt_s)
            t2 = time.perf_counter()
            if bar is not None:
                bar.update(1)
            run.sync(prev, nxt)
            t3 = time.perf_counter()
            if traffic is not None and k < n_steps:
                traffic.request_step()
            run.advance()
            t4 = time.perf_counter()
            vehicle_steps += run.fleet.n_active()
            timing["traffic_wait"] += t2 - t1
            timing["sync"] += t3 - t2
            timing["solve"] += t4 - t3
            if k == n_run_up:
                run.reset_records()
            rec = k - n_run_up
            if rec >= 0 and rec % out_every == 0:
                _write_step(writers, modal_rows, station_rows, run, rec * sc.traffic.dt_s,
                            write_vehicles=sc.output.vehicles and rec % veh_every == 0)
            timing["output"] += time.perf_counter() - t4
            prev = nxt
        if bar is not None:
            bar.close()
        run.retire_all()
        stats = session.stats if session is not None else None
        if traffic is not None:
            traffic.close()
            timing["traffic"] = traffic.busy_s
            traffic = None
        modal_rows.flush()
        station_rows.flush()
        _write_summary(writers, run)
        wall = time.perf_counter() - wall0
        n_vehicles = int(sum(np.count_nonzero(~np.isnan(r["t_enter"])) for r in run.retired))
        record = dict(
            seed=sc.seed, U=pl.mean_speed, speed_limit_kmh=np.nan if pl.speed_limit_kmh is None else pl.speed_limit_kmh,
            duration_s=duration, run_up_s=run_up, dt_s=sc.solver.dt_s, dt_traffic_s=sc.traffic.dt_s,
            n_modes=model.n_modes, n_vehicles=n_vehicles, wall_s=wall,
            collisions=stats.collisions if stats else 0, teleports=stats.teleports if stats else 0,
            emergency_brakings=stats.emergency_brakings if stats else 0,
            iterations_max=run.iterations_max, version=_version(), git_revision=git_revision(),
            modal_model=save_model(out_dir, model),
            scenario_json=sc.model_dump_json(), timing_json=json.dumps(timing),
        )
        writers["runs"].append(**record)
        for key in ("modal", "stations", "envelopes", "vehicles", "vehicle_summary", "runs"):
            writers[key].close()  # runs last: its presence marks the run complete
        return {**record, "timing": timing, "traffic_thread": threaded and session is not None,
                "mean_vehicles_in_model": vehicle_steps / max(n_steps, 1), "case": sc.case,
                "scenario": name, "realisation": realisation, "midspan": _midspan_extremes(run)}
    except BaseException:
        for w in (writers or {}).values():
            w.abort()
        if traffic is not None:
            traffic.close()
        raise


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bridgesim")
    except PackageNotFoundError:
        return "unknown"


def _grid(spacing: float) -> np.ndarray:
    n = int(round(P.DECK_LENGTH_M / spacing))
    return np.linspace(0.0, P.DECK_LENGTH_M, n + 1)


def _open_writers(out_dir, sc: Scenario, name: str, realisation: int, model) -> dict:
    def path(table):
        return partition_dir(out_dir, table, sc.case, name, realisation) / PART_NAME

    nm = model.n_modes
    modal_cols = {"t": "float64"}
    for prefix in ("q", "qd", "qdd"):  # the column order _ModalRows writes in
        modal_cols.update({f"{prefix}_{j + 1:02d}": "float64" for j in range(nm)})
    meta = {"bridgesim.modes": model.table(), "bridgesim.units": "SI: m, rad, s, N"}
    veh_cols = {"t": "float64", "vehicle_id": "int64", "class": "string", "lane": "int8", "x": "float32",
                "speed": "float32", "acc_bounce": "float32", "acc_pitch": "float32", "acc_roll": "float32"}
    veh_cols.update({f"f_{w + 1:02d}": "float32" for w in range(10)})
    return {
        "modal": TableWriter(path("modal"), modal_cols, metadata=meta),
        "stations": TableWriter(path("stations"), {"t": "float64", "x": "float64", "h": "float64", "p": "float64",
                                                   "alpha": "float64", "h_acc": "float64", "p_acc": "float64",
                                                   "alpha_acc": "float64"}),
        "envelopes": TableWriter(path("envelopes"), {"x": "float64", "h_min": "float64", "h_max": "float64",
                                                     "p_min": "float64", "p_max": "float64", "alpha_min": "float64",
                                                     "alpha_max": "float64"}),
        "vehicles": TableWriter(path("vehicles"), veh_cols),
        "vehicle_summary": TableWriter(path("vehicle_summary"), {
            "vehicle_id": "int64", "class": "string", "lane": "int8", "t_enter": "float64", "t_exit": "float64",
            "peak_acc_bounce": "float64", "peak_acc_pitch": "float64", "peak_acc_roll": "float64",
            "min_contact_force_ratio": "float64", "lift_off_s": "float64"}),
        "runs": TableWriter(path("runs"), {
            "seed": "int64", "U": "float64", "speed_limit_kmh": "float64", "duration_s": "float64",
            "run_up_s": "float64", "dt_s": "float64", "dt_traffic_s": "float64", "n_modes": "int64",
            "n_vehicles": "int64", "wall_s": "float64", "collisions": "int64", "teleports": "int64",
            "emergency_brakings": "int64",
            "iterations_max": "int64", "version": "string", "git_revision": "string", "modal_model": "string",
            "scenario_json": "string",
            "timing_json": "string"}),
    }


class _ModalRows:
    """Buffers modal rows as one block and hands them to the writer a thousand at a time
    (one append per row of ~90 columns would cost more than the solver's output step)."""

    def __init__(self, writer, n_modes, block=1000):
        self.writer, self.n, self.block = writer, n_modes, block
        self.names = list(writer.columns)
        self.rows = []

    def add(self, t, q, qd, qdd):
        self.rows.append(np.concatenate(([t], q, qd, qdd)))
        if len(self.rows) >= self.block:
            self.flush()

    def flush(self):
        if self.rows:
            m = np.array(self.rows)
            self.writer.append(**{name: m[:, k] for k, name in enumerate(self.names)})
            self.rows = []


class _StationRows:
    """Buffers the station response (h, p, alpha and their accelerations at every output
    station) as blocks of steps, written a thousand steps at a time: one table append per
    step cost more than computing the rows."""

    def __init__(self, writer, run, block=1000):
        self.writer, self.block = writer, block
        self.x = run.station_x
        self.shapes = np.vstack(run.station_shapes)  # (3 stations, modes): h, p, alpha rows
        self.t = np.empty(block)
        self.values = np.empty((block, 2, self.shapes.shape[0]))  # displacement, acceleration
        self.n = 0

    def add(self, t, q, qdd):
        self.t[self.n] = t
        self.values[self.n] = (self.shapes @ np.stack((q, qdd), axis=1)).T
        self.n += 1
        if self.n == self.block:
            self.flush()

    def flush(self):
        if self.n == 0:
            return
        ns, n = self.x.size, self.n
        v = self.values[:n].reshape(n, 2, 3, ns)
        cols = {name: v[:, kind, comp].ravel() for kind, suffix in ((0, ""), (1, "_acc"))
                for comp, name in ((0, "h" + suffix), (1, "p" + suffix), (2, "alpha" + suffix))}
        self.writer.append(t=np.repeat(self.t[:n], ns), x=np.tile(self.x, n), **cols)
        self.n = 0


def _write_step(writers, modal_rows, station_rows, run, t, write_vehicles):
    q, qd, qdd = run.q, run.qd, run.qdd
    modal_rows.add(t, q, qd, qdd)
    station_rows.add(t, q, qdd)
    if write_vehicles:
        f = run.fleet
        slots = np.flatnonzero(f.active & f.on_deck)
        if slots.size:
            forces = np.where(np.arange(10)[None, :] < f.nw[slots, None], f.fc_last[slots], np.nan)
            cols = {f"f_{w + 1:02d}": forces[:, w] for w in range(10)}
            names = np.array(P.VEHICLE_CLASSES, dtype=object)[f.vclass[slots]]
            writers["vehicles"].append(t=t, vehicle_id=f.id[slots], **{"class": names}, lane=f.lane[slots],
                                       x=f.x1[slots], speed=np.abs(f.v1[slots]), acc_bounce=f.ua[slots, 0],
                                       acc_pitch=f.ua[slots, 1], acc_roll=f.ua[slots, 2], **cols)


def _write_summary(writers, run):
    for r in run.retired:
        seen = ~np.isnan(r["t_enter"])
        if not seen.any():
            continue
        names = np.array(P.VEHICLE_CLASSES, dtype=object)[r["vclass"][seen]]
        writers["vehicle_summary"].append(
            vehicle_id=r["vehicle_id"][seen], **{"class": names}, lane=r["lane"][seen], t_enter=r["t_enter"][seen],
            t_exit=r["t_exit"][seen], peak_acc_bounce=r["acc_peak"][seen, 0], peak_acc_pitch=r["acc_peak"][seen, 1],
            peak_acc_roll=r["acc_peak"][seen, 2], min_contact_force_ratio=r["fc_min_ratio"][seen],
            lift_off_s=r["lift_off_s"][seen])
    writers["envelopes"].append(x=run.envelope_x, h_min=run.env_min[0], h_max=run.env_max[0], p_min=run.env_min[1],
                                p_max=run.env_max[1], alpha_min=run.env_min[2], alpha_max=run.env_max[2])


def _midspan_extremes(run) -> dict:
    k = int(np.argmin(np.abs(run.envelope_x - P.MIDSPAN_X_M)))
    return {key: float(arr[i, k]) for i, c in enumerate(("h", "p", "alpha"))
            for key, arr in ((f"{c}_min", run.env_min), (f"{c}_max", run.env_max))}


# ---------------------------------------------------------------------------------------
def parse_realisations(text: str | None, default_count: int) -> list[int]:
    """'0-5', '0,2,4' or '3' -> list of realisation indices."""
    if not text:
        return list(range(default_count))
    out = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    if not out or min(out) < 0:
        raise ScenarioError(f"realisations {text!r}: give indices like 0-5 or 0,2,4")
    return sorted(set(out))


def _task(args):
    scenario_json, name, realisation, out_dir, workers = args
    sc = Scenario.model_validate_json(scenario_json)
    return run_realisation(sc, name, realisation, out_dir, progress=False, concurrent_runs=workers)


def run_study(scenarios: list[Scenario], names, realisations, out_dir, workers: int = 1, resume: bool = True,
              progress: bool = True):
    """Every (scenario file, W/T/WT, realisation) run; complete runs are skipped (resume).

    Each run is a separate task; with ``workers > 1`` they go to a process pool (one libsumo
    per process; spawn so that no simulation state is inherited). Everything is planned
    (validated) before the first run starts.
    """
    tasks = []
    for sc in scenarios:
        for name in names:
            for r in realisations:
                plan(sc, name, r)
                if resume and run_complete(out_dir, sc.case, name, r):
                    continue
                tasks.append((sc.model_dump_json(), name, r, str(out_dir), workers))
    results = []
    if workers <= 1 or len(tasks) <= 1:
        for t in tasks:
            sc = Scenario.model_validate_json(t[0])
            results.append(run_realisation(sc, t[1], t[2], t[3], progress=progress))
    else:
        import multiprocessing as mp

        from tqdm import tqdm

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            for res in tqdm(pool.map(_task, tasks), total=len(tasks), desc="runs", disable=not progress or None):
                results.append(res)
    return results
