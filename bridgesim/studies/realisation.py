"""One realisation as named steps: inputs, run, integration with recorders, result.

A realisation is one draw of everything random in a scenario (mean wind in the case's
range, turbulence, traffic, road, vehicle parameters), fixed by the scenario's seed and
the realisation index through :func:`bridgesim.seeds.seed_streams`. Its scenario name
says what acts:

* ``W``: wind only: the deck's aerodynamics with turbulence, no vehicles (no SUMO);
* ``T``: traffic only: vehicles on the rough road, still air;
* ``WT``: both at once.

W, T and WT of one realisation share the seed streams, so W and T are the two halves of
WT and ``W+T`` can be formed in post-processing. The speed limit of T and WT follows from
the realisation's mean wind by the rule table, so T carries exactly the traffic of WT.

The steps, each usable on its own (pvlib's ModelChain is the model)::

    inputs = prepare_inputs(scenario, "WT", 0)  # 1. no SUMO, no disk
    run = build_run(inputs, n_vehicle_ids)  # 2. the coupled run
    integrate(run, frames, inputs, recorders)  # 3. traffic frames in, recorders out
    result = run_realisation(scenario, "WT", 0)  # 1-4 composed; 4. a RealisationResult

Recorders (:class:`Recorder`) see the run at every traffic step: the Parquet tables
(modal, stations, vehicles, vehicle summary, envelopes), the in-memory modal history, the
progress bar and the timing are each one; a user can pass their own.

This module is the pipeline; what its steps use has a module of its own, and every name
of those is importable from here too (``__all__``): the plan's record, the inputs and
their builders (bridgesim.studies.inputs), the traffic frame sources (bridgesim.studies.traffic_sources),
the recorders (bridgesim.studies.recorders), the code's version (bridgesim.provenance).

Example (a short wind-only realisation, in memory)::

    >>> from bridgesim.config import scenario_from_dict
    >>> sc = scenario_from_dict({"duration_s": 2.0, "scenarios": ["W"], "wind": {"mean_speed_ms": 15.0},
    ...                          "solver": {"run_up_s": 0.0}})
    >>> res = run_realisation(sc, "W", 0)
    >>> t, h = res.response_at(1347.0, "h")
    >>> len(t), bool(abs(h).max() < 1.0)
    (21, True)
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

import numpy as np

from .. import parameters as P
from ..cache import check_locations
from ..config import Scenario, ScenarioError
from ..provenance import code_version, git_revision
from ..seeds import seed_streams
from ..solver import static_start
from .inputs import (
    AERO_COMPONENTS,
    Plan,
    RealisationInputs,
    _default_bridge,  # noqa: F401  (importable here, as before the inputs had a module)
    aerodynamics,
    bridge_model,
    build_inputs,
    deck_traffic_setup,
    operation_schedule,
    road_surface,
    solver_settings,
    stationary_start,
    traffic_steps,
    vehicle_aero_setup,
    vehicle_models,
    wind_record,
)
from .recorders import (
    EnvelopeTable,
    IntegrationTotals,
    ModalHistory,
    ModalRows,
    ProgressBar,
    Recorder,
    StationRows,
    StepInfo,
    TableRecorder,
    Timing,
    TrafficEvents,
    VehicleRows,
    VehicleSummary,
    parquet_recorders,
)
from .traffic_sources import NoTraffic, SumoTraffic, sumo_traffic, traffic_thread_wanted

__all__ = [
    # the pipeline
    "SCENARIOS",
    "plan",
    "prepare_inputs",
    "build_run",
    "integrate",
    "run_realisation",
    "run_realisations_together",
    "integrate_together",
    "RealisationResult",
    "midspan_extremes",
    # bridgesim.studies.inputs
    "AERO_COMPONENTS",
    "Plan",
    "RealisationInputs",
    "aerodynamics",
    "bridge_model",
    "build_inputs",
    "deck_traffic_setup",
    "operation_schedule",
    "road_surface",
    "solver_settings",
    "stationary_start",
    "traffic_steps",
    "vehicle_aero_setup",
    "vehicle_models",
    "wind_record",
    # bridgesim.studies.recorders
    "Recorder",
    "StepInfo",
    "IntegrationTotals",
    "ModalHistory",
    "ProgressBar",
    "Timing",
    "TableRecorder",
    "ModalRows",
    "StationRows",
    "VehicleRows",
    "VehicleSummary",
    "TrafficEvents",
    "EnvelopeTable",
    "parquet_recorders",
    # bridgesim.studies.traffic_sources
    "NoTraffic",
    "SumoTraffic",
    "sumo_traffic",
    "traffic_thread_wanted",
    # bridgesim.provenance
    "code_version",
    "git_revision",
]

SCENARIOS = ("W", "T", "WT")


# ---------------------------------------------------------------------------------------
# 0. plan: everything checked before work starts
# ---------------------------------------------------------------------------------------
def plan(scenario: Scenario, name: str, realisation: int) -> Plan:
    """Validate a run before any work: scenario name, closure, time step, inputs, caches,
    and the memory it needs (bridgesim.studies.memory).

    Raises
    ------
    ScenarioError
        Naming the key and value at fault (BridgeClosedError above the closure speed).
    bridgesim.cache.CacheLocationError
        A cache folder that cannot be used, naming the variable that sets it.
    """

    if name not in SCENARIOS:
        raise ScenarioError(f"unknown scenario {name!r}; use one of {', '.join(SCENARIOS)}")
    check_locations()  # the caches the run reads and writes (CacheLocationError)
    streams = seed_streams(scenario.seed, realisation)
    U = scenario.wind.resolve_mean_speed(streams.rng("mean_wind"))
    has_wind = "W" in name and scenario.wind.enabled
    has_traffic = "T" in name and scenario.traffic.enabled and scenario.traffic.hourly_volume() > 0
    limit = None
    if "T" in name:
        scenario.check_open_for_traffic()  # the whole wind range, not only this draw
        limit = scenario.wind.speed_limit_kmh(U)  # raises BridgeClosedError above closure
    dynamic = has_traffic and scenario.mechanisms.vehicle_bridge_interaction
    _check_time_step(scenario, dynamic)
    model = bridge_model(scenario)
    if model.x[0] > 1e-6 or model.x[-1] < P.DECK_LENGTH_M - 1e-6:
        raise ScenarioError(
            f"bridge.modal_file: the stations span x = {model.x[0]:g} .. {model.x[-1]:g} m, which does not "
            f"cover the deck 0 .. {P.DECK_LENGTH_M:g} m (wind, traffic and outputs are placed along all of it)"
        )
    if has_wind:
        aero = aerodynamics(scenario)
        if scenario.aero.model == "unsteady":
            _check_unsteady(scenario, model, aero)
    pl = Plan(scenario, name, realisation, U, limit, has_wind, has_traffic, streams, model)
    from .memory import check

    check(pl)  # a run that cannot fit in this machine's memory, refused before any allocation
    return pl


#: time-step checks already passed, by the content they depend on
_TIME_STEPS_CHECKED: set = set()
#: unsteady deck models already checked, by the content they depend on
_UNSTEADY_CHECKED: set = set()


def _check_unsteady(scenario: Scenario, model, aero) -> None:
    """The unsteady deck model's fits at both ends of the scenario's wind range, before any
    run (a run draws its own mean wind from the range): the rational fit of the flutter
    derivatives within parameters.UNSTEADY_FIT_TOLERANCE, the admittance's fit, a positive
    mean wind. Once per (aero, wind, model) content."""
    from ..bridge.admittance import AdmittanceError
    from ..bridge.aero import trapezoid_weights
    from ..bridge.unsteady import UnsteadyError, time_domain_aero
    from .inputs import unsteady_setup

    a, wind = scenario.aero, scenario.wind
    key = (scenario.model_dump_json(include={"aero", "wind"}), tuple(np.round(model.omega, 12)))
    if key in _UNSTEADY_CHECKED:
        return
    speeds = (wind.mean_speed_ms,) if wind.mean_speed_ms is not None else tuple(wind.speed_range_ms)
    if min(speeds) <= 0:
        raise ScenarioError(
            f'wind: a mean wind of {min(speeds):g} m/s with aero.model = "unsteady": the unsteady forces scale '
            'with the mean wind\'s reduced frequency; give mean winds above 0 m/s (or aero.model = "quasi-steady")'
        )
    setup = unsteady_setup(scenario, aero)
    x = np.linspace(0.0, P.DECK_LENGTH_M, 16 * model.n_modes + 1)  # the fits depend on the modes, not on the points
    pr = aero.params
    for U in speeds:
        try:
            tda = time_domain_aero(
                model.shapes(x), trapezoid_weights(x), model.omega, float(U), setup.derivatives, aero.c0, aero.c1,
                rho=pr.air_density, B=pr.width_m, offsets=pr.reference_offsets, admittance=setup.admittance,
                n_lags=setup.n_lags, n_admittance_states=setup.n_admittance_states,
            )  # fmt: skip
        except (UnsteadyError, AdmittanceError) as err:
            raise ScenarioError(f'aero.model = "unsteady": {err}') from None
        if tda.rational_error > P.UNSTEADY_FIT_TOLERANCE:
            raise ScenarioError(
                f"aero.rational_lags = {a.rational_lags}: the rational fit of aero.flutter_derivatives = "
                f"{a.flutter_derivatives!r} at {U:g} m/s is off by {tda.rational_error:.3g} of the forces (allowed "
                f"up to {P.UNSTEADY_FIT_TOLERANCE:g}); give more lags (up to 6)"
            )
    _UNSTEADY_CHECKED.add(key)


def _check_time_step(scenario: Scenario, dynamic: bool) -> None:
    """The time-step check of ``plan``, once per (vehicles, solver, traffic) content: it
    builds the five vehicle models, which would otherwise cost ~10 ms per planned run."""
    from ..solver.coupling import TimeStepError, check_time_step

    key = (scenario.model_dump_json(include={"vehicles", "solver", "traffic"}), dynamic)
    if key in _TIME_STEPS_CHECKED:
        return
    models = vehicle_models(scenario) if dynamic else []
    try:
        check_time_step(scenario.solver.dt_s, scenario.traffic.dt_s, models, scenario.solver.min_steps_per_period)
    except TimeStepError as err:
        raise ScenarioError(str(err)) from None
    _TIME_STEPS_CHECKED.add(key)


# ---------------------------------------------------------------------------------------
# 1. inputs
# ---------------------------------------------------------------------------------------
def prepare_inputs(scenario: Scenario, name: str, realisation: int) -> RealisationInputs:
    """Plan a realisation and build its inputs (step 1): :func:`plan`, then
    :func:`bridgesim.studies.inputs.build_inputs`.

    Parameters
    ----------
    scenario : Scenario
    name : {"W", "T", "WT"}
    realisation : int
        Realisation index (with the scenario's seed, it fixes every random input).

    Returns
    -------
    RealisationInputs
    """
    return build_inputs(plan(scenario, name, realisation))


# ---------------------------------------------------------------------------------------
# 2. the run
# ---------------------------------------------------------------------------------------
def build_run(inputs: RealisationInputs, n_vehicle_ids: int = 1):
    """The coupled run of a realisation at the start of its run-up (step 2).

    Parameters
    ----------
    inputs : RealisationInputs
    n_vehicle_ids : int
        How many distinct vehicle ids the traffic may show (the demand's size).

    Returns
    -------
    CoupledRun
    """
    from ..solver.coupling import CoupledRun

    sc = inputs.scenario
    return CoupledRun(
        inputs.model,
        inputs.settings,
        sc.traffic.dt_s,
        inputs.vehicle_models,
        inputs.road,
        wind=inputs.wind,
        aero=inputs.aero,
        wind_t0=inputs.wind_t0,
        vehicle_aero=inputs.vehicle_aero,
        road_height=sc.bridge.road_above_shear_centre_m,
        deck_traffic=inputs.deck_traffic,
        unsteady=inputs.unsteady,
        envelope_x=inputs.envelope_x,
        station_x=inputs.station_x,
        n_ids=max(int(n_vehicle_ids), 1),
        rng=inputs.streams.rng("vehicles"),
        unsprung_rel_sd=sc.vehicles.unsprung_mass_rel_sd,
        suspension_rel_sd=sc.vehicles.suspension_rel_sd,
        t0=-sc.solver.run_up_s,
        capacity=sc.solver.vehicle_capacity,
    )


# ---------------------------------------------------------------------------------------
# 3. integration with recorders
# ---------------------------------------------------------------------------------------
def integrate(run, frames, inputs: RealisationInputs, recorders=()) -> IntegrationTotals:
    """Static start on the first frame, then every traffic step with the recorders (step 3).

    Parameters
    ----------
    run : CoupledRun
        At the start of the run-up (from :func:`build_run`).
    frames : NoTraffic or SumoTraffic
        The traffic frames, one per traffic step.
    inputs : RealisationInputs
    recorders : sequence of Recorder

    Returns
    -------
    IntegrationTotals
    """
    return integrate_together([run], frames, [inputs], [recorders])[0]


def integrate_together(runs, frames, inputs, recorders) -> list[IntegrationTotals]:
    """Several runs fed the same traffic frames, step by step: one SUMO session for all.

    Each run is integrated exactly as :func:`integrate` would integrate it alone (the runs
    share nothing but the frames, which they only read), so each gives the numbers it gives
    with a session of its own. What the runs share must make the same frames
    (:func:`bridgesim.studies.traffic_sources.traffic_key`); they must also have the same
    steps.

    Parameters
    ----------
    runs : sequence of CoupledRun
    frames : NoTraffic or SumoTraffic
    inputs : sequence of RealisationInputs
        One per run.
    recorders : sequence of sequences of Recorder
        One sequence per run.

    Returns
    -------
    list of IntegrationTotals
        One per run; each carries the wait for the shared frames in full.
    """
    first = inputs[0]
    n_steps, n_run_up = first.n_steps, first.n_run_up_steps
    dt_traffic = first.scenario.traffic.dt_s
    for other in inputs[1:]:
        steps = (other.n_steps, other.n_run_up_steps, other.scenario.traffic.dt_s)
        if steps != (n_steps, n_run_up, dt_traffic):
            raise ValueError(
                f"runs fed the same frames need the same steps: {steps} against {(n_steps, n_run_up, dt_traffic)}"
            )
    totals = [IntegrationTotals() for _ in runs]
    prev = _start(runs, frames, inputs, recorders, totals)
    for k in range(1, n_steps + 1):
        nxt, wait_s, synced = _next_frame(runs, frames, recorders, prev, k, last=k == n_steps)
        for run, recs, total, sync_s in zip(runs, recorders, totals, synced):
            t3 = time.perf_counter()
            run.advance()
            solved = time.perf_counter()
            total.vehicle_steps += run.fleet.n_active()
            if k == n_run_up:
                run.reset_records()
                for rec in recs:
                    rec.window(run)
            k_rec = k - n_run_up
            info = StepInfo(
                k=k,
                t=k_rec * dt_traffic if k_rec >= 0 else None,
                k_rec=k_rec if k_rec >= 0 else None,
                wait_s=wait_s,
                sync_s=sync_s,
                solve_s=solved - t3,
            )
            _record(run, recs, total, info, solved)
        prev = nxt
    for run, recs, total in zip(runs, recorders, totals):
        total.steps = n_steps
        run.retire_all()
        for rec in recs:
            rec.finish(run, total)
    return totals


def _start(runs, frames, inputs, recorders, totals):
    """The static start of every run on the first frame (SUMO steps on to the next
    meanwhile), the recorders' start and, without a run-up, the recorded window opened on
    the start state.

    Returns
    -------
    TrafficFrame
        The first frame.
    """
    t1 = time.perf_counter()
    prev = frames.first()
    waited = time.perf_counter() - t1
    frames.prefetch()
    for run, one, recs, total in zip(runs, inputs, recorders, totals):
        total.wait_s += waited
        static_start.initialise(run, prev)
        if one.start_state is not None:  # solver.start = "stationary"
            static_start.add_stationary_motion(run, *one.start_state)
        for rec in recs:
            rec.start(run, one.n_steps)
        if one.n_run_up_steps == 0:
            run.reset_records()
            for rec in recs:
                rec.window(run)
                rec.step(run, StepInfo(k=0, t=0.0, k_rec=0))
    return prev


def _next_frame(runs, frames, recorders, prev, k: int, last: bool):
    """Traffic step k's frame in, every run's vehicles synchronised to it, SUMO started on
    the next.

    Returns
    -------
    nxt : TrafficFrame
        Frame k.
    wait_s : float
        Seconds waited for it.
    sync_s : list of float
        Seconds each run's synchronisation took.
    """
    # With the traffic thread, SUMO computes frame k + 1 while the kernel integrates
    # step k; the recorders' frame hook runs while that thread is idle (SUMO's step
    # briefly points stderr at the run's console log, which would swallow output).
    t1 = time.perf_counter()
    nxt = frames.next(k)
    wait_s = time.perf_counter() - t1
    sync_s = []
    for run, recs in zip(runs, recorders):
        t2 = time.perf_counter()
        for rec in recs:
            rec.frame(run, k)
        run.sync(prev, nxt)
        sync_s.append(time.perf_counter() - t2)
    if not last:
        frames.prefetch()
    return nxt, wait_s, sync_s


def _record(run, recorders, totals: IntegrationTotals, info: StepInfo, solved: float) -> None:
    """The recorders' step hook, and the step's seconds added to the totals (the recorders'
    counted from ``solved``, the end of the kernel's step)."""
    for rec in recorders:
        rec.step(run, info)
    totals.wait_s += info.wait_s
    totals.sync_s += info.sync_s
    totals.solve_s += info.solve_s
    totals.record_s += time.perf_counter() - solved


# ---------------------------------------------------------------------------------------
# 4. the result
# ---------------------------------------------------------------------------------------
def _unit(unit: str, description: str):
    return field(metadata={"unit": unit, "description": description})


@dataclass
class RealisationResult:
    """What one realisation gave; the fields with a unit are those of the ``runs`` table.

    The unit and description of each field are in its metadata
    (``dataclasses.fields(RealisationResult)``). Dictionary-style access
    (``result["U"]``) reads the same fields.
    """

    case: int = _unit("1", "study case")
    scenario: str = _unit("1", "W, T or WT")
    realisation: int = _unit("1", "realisation index")
    seed: int = _unit("1", "the scenario's seed")
    U: float = _unit("m/s", "mean wind speed of the realisation")
    speed_limit_kmh: float = _unit("km/h", "deck speed limit from the wind rule (NaN for W)")
    duration_s: float = _unit("s", "recorded duration")
    run_up_s: float = _unit("s", "run-up before the record")
    dt_s: float = _unit("s", "structural step")
    dt_traffic_s: float = _unit("s", "traffic step")
    n_modes: int = _unit("1", "modes of the bridge model")
    n_vehicles: int = _unit("1", "vehicles on the deck in the recorded window")
    wall_s: float = _unit("s", "wall time of the realisation")
    collisions: int = _unit("1", "SUMO collisions in the window")
    teleports: int = _unit("1", "SUMO teleports in the window")
    emergency_brakings: int = _unit("1", "SUMO emergency brakings (warm-up included)")
    iterations_max: int = _unit("1", "most fixed-point passes of any structural step")
    version: str = _unit("1", "bridgesim version")
    git_revision: str = _unit("1", "git revision of the code, when run from a checkout")
    modal_model: str | None = _unit("1", "path of the stored modal model, relative to the results folder")
    damping_source: str = _unit("1", "'model' (the modal model's own zeta) or 'scenario' (bridge.damping_ratio)")
    scenario_json: str = _unit("1", "the resolved scenario")
    fingerprint: str = _unit("1", "digest of what determines the result (results.fingerprint)")
    fingerprint_parts: dict = _unit("1", "its parts: scenario and model digests, code version")
    files: dict | None = _unit(
        "B", "what the run wrote besides its runs row: relative path -> bytes, sha256 (None: nothing written)"
    )
    timing: dict = _unit("s", "seconds per part (setup, wind, road, traffic, traffic_wait, sync, solve, output)")
    traffic_thread: bool = _unit("1", "SUMO stepped in a thread of its own")
    mean_vehicles_in_model: float = _unit("1", "mean vehicles in the dynamic model per step")
    midspan: dict = _unit("m, rad", "run-envelope extremes at midspan: h_min, h_max, p_min, ..., alpha_max")
    envelope_x: np.ndarray = _unit("m", "envelope grid")
    env_min: np.ndarray = _unit("m, m, rad", "(3, grid) run-envelope minima of h, p, alpha")
    env_max: np.ndarray = _unit("m, m, rad", "(3, grid) run-envelope maxima of h, p, alpha")
    model: object = _unit("1", "the ModalModel the run used")
    history: ModalHistory | None = _unit("1", "the modal state at the output interval, when recorded in memory")
    traffic_events: list = _unit(
        "s, m", "what happened to the traffic, in order (the traffic_events table's rows as dicts)"
    )

    def __getitem__(self, key):
        return getattr(self, key)

    def runs_row(self) -> dict:
        """The row of the ``runs`` table."""
        from ..results.tables import TABLES

        derived = ("scenario_json", "timing_json", "fingerprint_json", "files_json")
        row = {name: getattr(self, name) for name in TABLES["runs"] if name not in derived}
        row["speed_limit_kmh"] = np.nan if self.speed_limit_kmh is None else self.speed_limit_kmh
        row.update(
            scenario_json=self.scenario_json,
            timing_json=json.dumps(self.timing),
            fingerprint_json=json.dumps(self.fingerprint_parts, sort_keys=True),
            files_json=json.dumps(self.files, sort_keys=True) if self.files is not None else "",
        )
        return row

    def response_at(self, x: float, component: str = "h"):
        """Time history of the deck's response at ``x`` [m] from the in-memory history.

        ``component``: ``h`` (vertical, up) [m], ``p`` (lateral, downwind) [m], ``alpha``
        (twist, nose up) [rad]; a suffix ``_acc`` gives the acceleration [m/s^2, rad/s^2].

        Returns
        -------
        (t, values) : ndarray, ndarray
            Times in the recorded window [s] and the response there.
        """
        if self.history is None:
            raise ValueError(
                "no history recorded in memory: run with out_dir=None (with a results folder, a "
                "ModalHistory recorder passed in keeps the modal state; set result.history to it)"
            )
        base = component.removesuffix("_acc")
        if base not in ("h", "p", "alpha"):
            raise ValueError(f"component {component!r}: use h, p or alpha, optionally with _acc")
        t, q, qdd = self.history.arrays()
        shapes = dict(zip(("h", "p", "alpha"), self.model.shapes(np.atleast_1d(float(x)))))[base][0]
        return t, (qdd if component.endswith("_acc") else q) @ shapes

    def summary(self) -> dict:
        """The scalar fields as a plain dict (for printing or JSON)."""
        skip = {"envelope_x", "env_min", "env_max", "model", "history"}
        return {f: getattr(self, f) for f in self.__dataclass_fields__ if f not in skip}


def midspan_extremes(run) -> dict:
    """Run-envelope extremes at the envelope point nearest midspan [m, m, rad]."""
    k = int(np.argmin(np.abs(run.envelope_x - P.MIDSPAN_X_M)))
    return {
        key: float(arr[i, k])
        for i, c in enumerate(("h", "p", "alpha"))
        for key, arr in ((f"{c}_min", run.env_min), (f"{c}_max", run.env_max))
    }


def run_realisation(
    scenario: Scenario,
    name: str,
    realisation: int,
    out_dir=None,
    recorders=(),
    progress: bool = False,
    concurrent_runs: int = 1,
) -> RealisationResult:
    """Run one realisation: inputs, SUMO, the coupled run, recorders, result (steps 1-4).

    Parameters
    ----------
    scenario : Scenario
        From :func:`bridgesim.config.load_scenario` or :func:`~bridgesim.config.scenario_from_dict`.
    name : {"W", "T", "WT"}
    realisation : int
    out_dir : path-like or None
        Results folder: the realisation's partitions of every table are written there
        (the ``runs`` row last, marking it complete). None: nothing is written and the
        modal history is kept in memory (``result.history``, ``result.response_at``).
    recorders : sequence of Recorder
        Extra recorders of the user's, called after the built-in ones.
    progress : bool
        Show a progress bar.
    concurrent_runs : int
        How many runs share the machine (for ``solver.traffic_thread = auto``).

    Returns
    -------
    RealisationResult

    Notes
    -----
    BLAS runs single-threaded meanwhile, so results do not depend on the machine's cores.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run(
            scenario,
            name,
            realisation,
            out_dir,
            list(recorders),
            progress,
            traffic_thread_wanted(scenario.solver.traffic_thread, concurrent_runs),
        )


def run_realisations_together(
    runs,
    out_dir=None,
    progress: bool = False,
    concurrent_runs: int = 1,
    frames_dir=None,
    memory_limit: float | None = None,
) -> list[RealisationResult]:
    """Runs of one traffic fed from one SUMO session, in lockstep (steps 1-4 for each).

    The T and WT runs of a realisation, and runs of scenarios that differ in nothing SUMO
    reads (an attribution step, a mechanism switched), see the same traffic frames:
    :func:`bridgesim.studies.traffic_sources.traffic_key` tells. Here SUMO steps once for
    them all and every run is integrated from its frames, each with its own tables and
    ``runs`` row; the numbers are those each run gives with a session of its own
    (:func:`run_realisation`). Runs whose traffic differs are run one after another.

    Parameters
    ----------
    runs : sequence of (Scenario, str, int)
        (scenario, name, realisation) of each run, in the order of the results.
    out_dir, progress, concurrent_runs
        As for :func:`run_realisation` (``concurrent_runs`` counts the groups sharing the
        machine).
    frames_dir : path-like, optional
        A folder of recorded traffic frames: a group whose traffic was recorded there (by
        an earlier call with the same folder) is fed from the recording and starts no
        SUMO; one whose traffic was not is recorded there when its runs are done
        (:func:`bridgesim.studies.traffic_sources.recording_path`). How the attribution's
        steps share one SUMO run per realisation.
    memory_limit : float, optional
        Bytes the process may use when that is less than the machine has available (a
        Dask worker's limit): runs held at once must fit in it together.

    Returns
    -------
    list of RealisationResult
        In the order of ``runs``. A shared session's seconds are in each run's timing
        (``traffic``), with ``traffic_shared_by`` the number of runs it fed; each run's
        ``wall_s`` is the group's.

    Notes
    -----
    A run that fails in a group takes no other with it: the group's runs are then run
    again one after another, each on its own session, so those that do not fail are
    committed, and the first failure is raised. Each run is complete or absent, as for one
    run.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        wall0 = time.perf_counter()
        plans = [plan(sc, name, r) for sc, name, r in runs]
        results = [None] * len(runs)
        for group in _traffic_groups(plans, memory_limit):
            members = [plans[i] for i in group]
            threaded = traffic_thread_wanted(members[0].scenario.solver.traffic_thread, concurrent_runs)
            try:
                done = _run_group(members, out_dir, [], progress, threaded, wall0, frames_dir)
            except Exception:
                if len(members) == 1:
                    raise
                done = _run_apart(members, out_dir, progress, threaded, frames_dir)
            for i, result in zip(group, done):
                results[i] = result
            wall0 = time.perf_counter()
        return results


def _run_apart(plans, out_dir, progress, threaded, frames_dir) -> list[RealisationResult]:
    """The runs of a group that failed, one after another on sessions of their own: the
    ones that do not fail alone are committed; then the first failure is raised."""
    done, failure = [], None
    for pl in plans:
        try:
            done += _run_group([pl], out_dir, [], progress, threaded, time.perf_counter(), frames_dir)
        except Exception as err:
            failure = failure or err
    if failure is not None:
        raise failure
    return done  # the group's failure did not come back run by run (a transient fault)


def _traffic_groups(plans, memory_limit: float | None = None) -> list[list[int]]:
    """Indices of ``plans`` grouped by the traffic SUMO would make for them (first seen
    first); a run without traffic is a group of its own, and so is each run of a group
    whose runs together would not fit in the memory available or in ``memory_limit`` [B]
    (:func:`bridgesim.studies.memory.estimate`, as each run alone is checked)."""
    from .memory import available_bytes, estimate
    from .traffic_sources import traffic_key

    groups: dict = {}
    for i, pl in enumerate(plans):
        key = traffic_key(pl) if pl.has_traffic else ("no traffic", i)
        groups.setdefault(key, []).append(i)
    budget = available_bytes()
    if memory_limit:
        budget = memory_limit if budget is None else min(budget, memory_limit)
    found = []
    for group in groups.values():
        # the runs of a group are held at once: a group that would not fit runs apart
        if len(group) > 1 and budget is not None and sum(estimate(plans[i]).total for i in group) > budget:
            found.extend([i] for i in group)
        else:
            found.append(group)
    return found


def _run(scenario, name, realisation, out_dir, extra, progress, threaded) -> RealisationResult:
    """Steps 1-4 of ``run_realisation``."""
    wall0 = time.perf_counter()
    return _run_group([plan(scenario, name, realisation)], out_dir, extra, progress, threaded, wall0)[0]


def _run_group(plans, out_dir, extra, progress, threaded, wall0: float, frames_dir=None) -> list[RealisationResult]:
    """Steps 1-4 for the planned runs of one traffic (one run, or several fed by one SUMO
    session): with ``out_dir`` each run's tables are committed, its ``runs`` row last; on
    failure nothing of a run not yet committed is left (:func:`_abort`)."""
    shared: dict = {}  # the road of runs with equal road inputs, built once
    inputs = [build_inputs(pl, shared) for pl in plans]
    opened = [_Opened(extra=extra) for _ in plans]
    source = _Source()
    try:
        if out_dir is not None:
            from ..results.tables import remove_run

            # a run redone is not complete until it is written again, and none of its old
            # tables may be left beside a failed redo
            for one in inputs:
                remove_run(out_dir, one.scenario.case, one.plan.name, one.plan.realisation)
        if len(inputs) > 1:
            from .traffic_sources import session_inputs

            if len({session_inputs(one) for one in inputs}) != 1:
                raise RuntimeError("runs grouped on one traffic session would make different sessions")
        n_ids = _open_traffic(source, inputs, threaded, frames_dir)
        threaded = threaded and not _replayed(source)  # a replay has no thread
        runs = [build_run(one, n_ids) for one in inputs]
        timings = [Timing(wall0, one.timing) for one in inputs]
        histories, recorders = _recorders(inputs, runs, timings, opened, out_dir, extra, progress)
        totals = integrate_together(runs, source.frames, inputs, recorders)
        stats = _close_traffic(source, timings)
        results = [
            _result(one, run, stats, total, timing, history, out_dir, threaded)
            for one, run, total, timing, history in zip(inputs, runs, totals, timings, histories)
        ]
        wall_s = time.perf_counter() - wall0
        for result, held in zip(results, opened):
            result.wall_s = wall_s
            if out_dir is not None:
                _commit(out_dir, result, held)
        for rec in extra:
            rec.close()
        return results
    except BaseException:
        for held in opened:
            _abort(held)
        if source.frames is not None:
            source.frames.close()
        raise


def _replayed(source) -> bool:
    from .traffic_sources import ReplayedTraffic

    return isinstance(source.frames, ReplayedTraffic)


def _recorders(inputs, runs, timings, opened, out_dir, extra, progress):
    """Each run's recorders (its tables into ``opened``, or its modal history in memory),
    its timing, the user's and the progress bar; (histories, recorders), one each a run."""
    histories, recorders = [], []
    for one, run, timing, held in zip(inputs, runs, timings, opened):
        held.tables = parquet_recorders(out_dir, one, run) if out_dir is not None else {}
        history = ModalHistory(every=one.output_every) if out_dir is None else None
        recs = list(held.tables.values()) + ([history] if history else []) + [timing] + extra
        if progress:
            pl = one.plan
            recs.append(ProgressBar(f"case {one.scenario.case} {pl.name} r{pl.realisation}"))
        histories.append(history)
        recorders.append(recs)
    return histories, recorders


@dataclass
class _Opened:
    """What a run holds open, for its commit or its abort: the Parquet tables' recorders,
    the ``runs`` table once opened, the user's recorders. A part set back to None is done
    with (committed)."""

    extra: list
    tables: dict | None = None
    runs: object = None


@dataclass
class _Source:
    """The traffic source of a group of runs, until it is closed (then None), and where
    its frames are to be recorded (None: nowhere)."""

    frames: object = None
    recording: object = None


def _open_traffic(source: _Source, inputs, threaded: bool, frames_dir=None) -> int:
    """Open the runs' traffic source (into ``source``): SUMO, a recording of it in
    ``frames_dir``, or none; how many vehicle ids it may show."""
    first = inputs[0]
    if first.plan.has_traffic and frames_dir is not None:
        from .traffic_sources import recorded_traffic

        source.frames, source.recording = recorded_traffic(frames_dir, first, threaded)
        return source.frames.session.n_vehicle_ids
    if first.plan.has_traffic:
        # with the thread, SUMO's warm-up runs while the run is set up; the wind came
        # first because its many small numpy calls would wait on libsumo's lock
        source.frames = sumo_traffic(first, threaded)
        return source.frames.session.n_vehicle_ids
    source.frames = NoTraffic(first.scenario.traffic.dt_s)
    return 1


def _close_traffic(source: _Source, timings):
    """Close the traffic source after the last step (its frames saved when they were to be
    recorded), its busy seconds into each run's timing (with how many runs it fed, when more
    than one, and whether it was a recording).

    Returns
    -------
    TrafficStats or None
        SUMO's counts and events (None without traffic).
    """
    from .traffic_sources import ReplayedTraffic, save_recording

    frames = source.frames
    stats = frames.stats
    frames.close()
    source.frames = None  # closed: an abort from here on does not close it again
    if source.recording is not None:  # after the close: SUMO's last counts come with it
        save_recording(source.recording, frames)
    for timing in timings:
        timing.seconds["traffic"] = frames.busy_s
        if len(timings) > 1:
            timing.seconds["traffic_shared_by"] = len(timings)
        if isinstance(frames, ReplayedTraffic):
            timing.seconds["traffic_replayed"] = 1.0
    return stats


def _result(inputs: RealisationInputs, run, stats, totals, timing, history, out_dir, threaded) -> RealisationResult:
    """The realisation's result (its ``wall_s`` set by the caller, its ``files`` by the commit)."""
    pl, sc = inputs.plan, inputs.scenario
    n_vehicles = int(sum(np.count_nonzero(~np.isnan(r["t_enter"])) for r in run.retired))
    return RealisationResult(
        case=sc.case,
        scenario=pl.name,
        realisation=pl.realisation,
        seed=sc.seed,
        U=pl.mean_speed,
        speed_limit_kmh=np.nan if pl.speed_limit_kmh is None else pl.speed_limit_kmh,
        duration_s=sc.duration_s,
        run_up_s=sc.solver.run_up_s,
        dt_s=sc.solver.dt_s,
        dt_traffic_s=sc.traffic.dt_s,
        n_modes=inputs.model.n_modes,
        n_vehicles=n_vehicles,
        wall_s=0.0,
        **_provenance(sc, inputs.model, out_dir),
        **_traffic_counts(stats, sc.solver.run_up_s),
        iterations_max=run.iterations_max,
        files=None,
        timing=timing.seconds,
        traffic_thread=bool(threaded and pl.has_traffic),
        mean_vehicles_in_model=totals.vehicle_steps / max(totals.steps, 1),
        midspan=midspan_extremes(run),
        envelope_x=run.envelope_x.copy(),
        env_min=run.env_min.copy(),
        env_max=run.env_max.copy(),
        model=inputs.model,
        history=history,
    )


def _provenance(sc: Scenario, model, out_dir) -> dict:
    """The result's fields that say what produced it: the code's version and revision, the
    modal model (stored beside the results when they are written), where the damping came
    from, the resolved scenario and the fingerprint."""
    from ..results.tables import fingerprint, fingerprint_parts

    version = code_version()
    parts = fingerprint_parts(sc, model, version)
    modal_model = None
    if out_dir is not None:
        from ..results.tables import save_model

        modal_model = save_model(out_dir, model)
    return dict(
        version=version,
        git_revision=git_revision(),
        modal_model=modal_model,
        damping_source="model" if sc.bridge.damping_ratio is None else "scenario",
        scenario_json=sc.model_dump_json(),
        fingerprint=fingerprint(parts),
        fingerprint_parts=parts,
    )


def _traffic_counts(stats, run_up_s: float) -> dict:
    """SUMO's counts and its event log for the result (none without traffic), the events'
    times moved into the recorded window."""
    if not stats:
        return dict(collisions=0, teleports=0, emergency_brakings=0, traffic_events=[])
    return dict(
        collisions=stats.collisions,
        teleports=stats.teleports,
        emergency_brakings=stats.emergency_brakings,
        traffic_events=[{**e, "t": round(e["t"] - run_up_s, 9)} for e in stats.events],
    )


def _commit(out_dir, result: RealisationResult, opened: _Opened) -> None:
    """Commit the run's tables, then its ``runs`` row with the manifest of what they wrote."""
    from ..results.integrity import run_manifest
    from ..results.tables import open_table

    r = result
    opened.tables["traffic_events"].record(r.traffic_events)
    for rec in opened.tables.values():
        rec.close()
    # the manifest of what the run wrote goes into its runs row, written last
    r.files = run_manifest(out_dir, r.case, r.scenario, r.realisation, r.modal_model)
    opened.runs = open_table(out_dir, "runs", r.case, r.scenario, r.realisation)
    opened.runs.append(**r.runs_row())
    opened.runs.close()  # last: its presence marks the run complete
    opened.runs = opened.tables = None  # committed: nothing of it is taken back


def _abort(opened: _Opened) -> None:
    """The run leaves nothing: every table's partition (temporary or already renamed) is
    removed (the caller closes SUMO, its run folder with it)."""
    for rec in [opened.runs, *(opened.tables or {}).values(), *opened.extra]:
        if rec is None:
            continue
        try:
            rec.abort()
        except Exception:
            pass
