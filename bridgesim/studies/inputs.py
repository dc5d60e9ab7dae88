"""What a realisation is given: its plan, and the inputs built from it.

:class:`Plan` is what :func:`bridgesim.studies.realisation.plan` checked and drew (the mean wind,
the speed limit, what acts, the seed streams, the bridge model); :class:`RealisationInputs`
is everything the run needs besides the traffic frames. The builders between them each make
one input from the scenario or the plan (the bridge model, the vehicle models, the deck's
aerodynamics, the solver settings, the wind record, the stationary start, the road, the
wind-responsive operation's schedule), and each maps its module's own errors to a
ScenarioError naming the key. :func:`build_inputs` composes them: no SUMO, no disk.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np

from .. import parameters as P
from ..config import Scenario, ScenarioError
from ..results.tables import deck_grid
from ..seeds import SeedStreams

#: turbulence components the deck forces use: the 2-D quasi-steady section sees the
#: along-wind u and vertical w only (the v phases are still drawn, so u and w are the
#: same records whether v is generated or not)
AERO_COMPONENTS = ("u", "w")


# ---------------------------------------------------------------------------------------
# the records: a plan, and the inputs built from it
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plan:
    """What one (scenario, W/T/WT, realisation) will run, checked before any work.

    Attributes
    ----------
    scenario : Scenario
    name : str
        W, T or WT.
    realisation : int
    mean_speed : float
        The realisation's mean wind speed U [m/s] (drawn even for T: it sets the limit).
    speed_limit_kmh : float or None
        The deck's speed limit from the wind rule [km/h] (None for W).
    has_wind, has_traffic : bool
        Whether the deck's aerodynamics and SUMO's traffic act.
    streams : SeedStreams
    model : ModalModel
        The bridge model, damping applied (loaded once, for the check and the run).
    """

    scenario: Scenario
    name: str
    realisation: int
    mean_speed: float
    speed_limit_kmh: float | None
    has_wind: bool
    has_traffic: bool
    streams: SeedStreams
    model: object


@dataclass
class RealisationInputs:
    """Everything a realisation needs except the traffic frames: no SUMO, no disk.

    Attributes
    ----------
    plan : Plan
    model : ModalModel
        The bridge, damping applied.
    wind : WindField or None
        Turbulence at the wind points, covering run-up and duration (W and WT).
    wind_t0 : float
        Structural time [s] of the wind record's first sample (the start of the run-up).
    aero : DeckAerodynamics or None
    road : RoadSurface
        The road under the wheels (flat when roughness is off or there is no traffic).
    vehicle_models : list of VehicleModel
        Indexed by class (empty without traffic).
    settings : SolverSettings
    envelope_x, station_x : ndarray
        Envelope grid and output stations [m].
    timing : dict
        Seconds spent building the wind and the road.
    vehicle_aero : VehicleAeroSetup or None
        The vehicles' aerodynamic coefficients (``mechanisms.vehicle_aerodynamics``).
    start_state : (ndarray, ndarray) or None
        The modal state (dq, dq') the bridge starts with beyond its static equilibrium
        (``solver.start = "stationary"`` with wind), else None.
    deck_traffic : TrafficDeckAero or None
        The deck's coefficient increments with traffic on it
        (``mechanisms.traffic_deck_aerodynamics``, with wind and traffic), else None.
    operation : (list of Decision, set of int) or None
        The wind-responsive operation's decisions and the classes banned from the start
        (``operation.wind_responsive`` with traffic), else None.
    unsteady : UnsteadySetup or None
        The unsteady deck model (``aero.model = "unsteady"`` with wind), else None.
    """

    plan: Plan
    model: object
    wind: object | None
    wind_t0: float
    aero: object | None
    road: object
    vehicle_models: list
    settings: object
    envelope_x: np.ndarray
    station_x: np.ndarray
    timing: dict = field(default_factory=dict)
    vehicle_aero: object | None = None
    start_state: tuple | None = None
    deck_traffic: object | None = None
    operation: tuple | None = None
    unsteady: object | None = None

    @property
    def scenario(self) -> Scenario:
        return self.plan.scenario

    @property
    def streams(self) -> SeedStreams:
        return self.plan.streams

    @property
    def output_every(self) -> int:
        """Traffic steps between rows of the modal and stations tables."""
        sc = self.scenario
        return int(round(sc.output.dt_s / sc.traffic.dt_s))

    @property
    def vehicle_output_every(self) -> int:
        """Traffic steps between rows of the vehicles table."""
        sc = self.scenario
        return int(round(sc.output.vehicle_dt_s / sc.traffic.dt_s))

    @property
    def n_steps(self) -> int:
        """Traffic steps of run-up plus recorded duration."""
        return traffic_steps(self.scenario)

    @property
    def n_run_up_steps(self) -> int:
        sc = self.scenario
        return int(round(sc.solver.run_up_s / sc.traffic.dt_s))


# ---------------------------------------------------------------------------------------
# input builders (each maps its module's own errors to a ScenarioError naming the key)
# ---------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def _default_bridge(n_modes: int, structure: str = P.BRIDGE_STRUCTURE, **support):
    from ..bridge.structure import build_cached

    if structure == "deflection_theory":
        return build_cached(n_modes=n_modes, structure=structure)  # the support keys are the cable model's
    return build_cached(n_modes=n_modes, structure=structure, **support)


def bridge_model(scenario: Scenario):
    """The scenario's modal model (default Great Belt, or a modal file), damping applied.

    The damping is the model's own (the built-in model is built with
    ``parameters.STRUCTURAL_DAMPING``; a modal file gives each mode's ``zeta``) unless the
    scenario sets ``bridge.damping_ratio``, which then applies to every mode.

    Returns
    -------
    ModalModel
    """
    from dataclasses import replace

    from ..bridge import modal

    b = scenario.bridge
    if b.modal_file:
        try:
            model = modal.load(b.modal_file, renormalise=b.renormalise)
        except modal.ModalModelError as err:
            raise ScenarioError(f"bridge.modal_file: {err}") from None
        model = model.subset(min(b.n_modes, model.n_modes))
    else:
        model = _default_bridge(
            b.n_modes,
            b.structure,
            pylon_vertical_bearing=b.pylon_vertical_bearing,
            pylon_longitudinal_stiffness_n_per_m=b.pylon_longitudinal_stiffness_n_per_m,
            longitudinal_buffers=b.longitudinal_buffers,
        )
    if b.damping_ratio is not None:  # set in the scenario: over the model's own
        model = replace(model, zeta=np.full(model.n_modes, b.damping_ratio))
    return model


def vehicle_models(scenario: Scenario) -> list:
    """The five classes' vehicle models with the scenario's overrides, in class-index order."""
    from ..vehicles.models import VehicleError, build

    try:
        return [build(name, scenario.vehicles.parameters(name)) for name in P.VEHICLE_CLASSES]
    except VehicleError as err:
        raise ScenarioError(f"vehicles: {err}") from None


def aerodynamics(scenario: Scenario):
    """The deck's aerodynamics: the default Great Belt coefficients or a coefficient file."""
    from ..bridge.aero import AeroCoefficients, AeroError, AeroParameters, DeckAerodynamics, greatbelt_linear

    a = scenario.aero
    try:
        table = (
            AeroCoefficients.from_file(
                a.coefficients_file, a.width_m, a.drag_reference_m, a.lift_reference_m, a.moment_reference_m
            )
            if a.coefficients_file
            else greatbelt_linear(width_m=a.width_m)
        )
    except AeroError as err:
        raise ScenarioError(f"aero.coefficients_file: {err}") from None
    params = AeroParameters(
        air_density=a.air_density,
        width_m=a.width_m,
        reference_offsets=tuple(a.reference_offsets),
        static_angle_rad=np.radians(a.static_angle_deg),
    )
    # the first-order forces when the non-linear ones are switched off (bridgesim.mechanisms)
    return DeckAerodynamics(table, params, linearised=not scenario.mechanisms.nonlinear_deck_forces)


def solver_settings(scenario: Scenario, has_wind: bool, has_traffic: bool = True):
    """The SolverSettings of a scenario's run (aerodynamics on when the wind acts; the
    mechanisms' flags from their table, bridgesim.mechanisms.solver_flags)."""
    from ..mechanisms import solver_flags
    from ..solver.coupling import AeroMode, SolverSettings

    s = scenario.solver
    return SolverSettings(
        dt=s.dt_s,
        tolerance=s.tolerance,
        max_iterations=s.max_iterations,
        aero_mode=AeroMode.FULL if has_wind else AeroMode.OFF,
        min_steps_per_period=s.min_steps_per_period,
        deck_aero_step=s.deck_aero_step,
        coupling=s.coupling,
        staggered_max_contraction=s.staggered_max_contraction,
        **solver_flags(scenario.mechanisms, has_traffic),
    )


def deck_traffic_setup(scenario: Scenario):
    """The deck's coefficient increments with traffic on it, or None when the mechanism is off."""
    if not scenario.mechanisms.traffic_deck_aerodynamics:
        return None
    from ..traffic.traffic_aero import TrafficDeckAero

    return TrafficDeckAero.from_scenario(scenario)


def vehicle_aero_setup(scenario: Scenario):
    """The vehicles' aerodynamic coefficients and constants of a scenario, or None when off."""
    if not scenario.mechanisms.vehicle_aerodynamics:
        return None
    from ..vehicles.vehicle_aero import VehicleAeroSetup, scenario_tables

    v = scenario.vehicles
    return VehicleAeroSetup.default(
        tables=scenario_tables(v),
        rho=scenario.aero.air_density,
        mu=P.FRICTION_COEFFICIENTS[v.road_surface],
        road_height=scenario.bridge.road_above_shear_centre_m,
        lane_factors={"windward": v.aero_lane_factor_windward, "leeward": v.aero_lane_factor_leeward},
    )


def wind_record(pl: Plan):
    """The turbulence record of a realisation: u and w (and v with the vehicles'
    aerodynamics) at the wind points over run-up and duration.

    Returns
    -------
    WindField or SegmentedWind
        The whole record, or with ``turbulence.segment_s > 0`` the record generated segment
        by segment as the run asks for it (bridgesim.bridge.turbulence.SegmentedWind).
    """
    from ..bridge.turbulence import SegmentedWind, generate, window_margin

    sc = pl.scenario
    tb = sc.turbulence
    total = sc.solver.run_up_s + sc.duration_s
    x_wind = np.linspace(0.0, P.DECK_LENGTH_M, tb.n_points)
    n_wind = int(np.ceil(total / tb.dt_s)) + 2
    n_wind += n_wind % 2
    components = AERO_COMPONENTS + (("v",) if sc.mechanisms.vehicle_aerodynamics else ())
    if tb.segment_s > 0:
        return SegmentedWind(
            x_wind,
            pl.mean_speed,
            n_wind,
            tb.dt_s,
            functools.partial(pl.streams.rng, "turbulence"),  # a fresh stream each pass; picklable
            tb.segment_samples,
            tb.overlap_samples,
            margin=window_margin(sc.traffic.dt_s, tb.dt_s),
            params=tb.parameters(),
            method=tb.method,
            components=components,
        )
    return generate(
        x_wind,
        pl.mean_speed,
        n_wind * tb.dt_s,
        tb.dt_s,
        pl.streams.rng("turbulence"),
        tb.parameters(),
        method=tb.method,
        components=components,
    )


def unsteady_setup(scenario: Scenario, aero):
    """The unsteady deck model's derivatives and admittance (``aero.model = "unsteady"``),
    or None for the quasi-steady forces or without wind (``aero`` None)."""
    a = scenario.aero
    if a.model != "unsteady" or aero is None:
        return None
    from ..bridge.flutter_derivatives import named_set
    from ..bridge.unsteady import UnsteadySetup

    derivatives = named_set(a.flutter_derivatives, aero.c0, aero.c1, aero.params.reference_offsets)
    return UnsteadySetup(derivatives, a.admittance, a.rational_lags, a.admittance_states)


def stationary_start(pl: Plan, aero, unsteady=None):
    """The bridge's starting motion: a modal state drawn from the stationary buffeting
    response (linearised forces, the realisation's mean wind and turbulence; frequency
    domain, bridgesim.bridge.buffeting) with the realisation's ``start`` stream. Its covariance
    is integrated on a coarser frequency grid than the user-facing solver's and on at most
    ``buffeting.START_MAX_WIND_POINTS`` wind points, which keeps it near a second a
    realisation (both choices argued there). With the unsteady deck model, the frequency
    domain's response with the same derivatives and admittance (the time domain's lag
    states start at rest and its filter in its stationary state on a whole record: what
    that leaves decays within the run-up)."""
    from ..bridge.buffeting import (
        START_MAX_WIND_POINTS,
        BuffetingError,
        UnsteadyForces,
        modal_covariance,
        stationary_state,
    )

    sc = pl.scenario
    n = min(sc.turbulence.n_points, START_MAX_WIND_POINTS)
    forces = None if unsteady is None else UnsteadyForces(unsteady.derivatives, unsteady.admittance)
    try:
        result = modal_covariance(pl.model, pl.mean_speed, sc.turbulence.parameters(), aero, n, unsteady=forces)
    except BuffetingError as err:
        raise ScenarioError(f'solver.start = "stationary": {err}') from None
    return stationary_state(result, pl.streams.rng("start"))


def road_key(pl: Plan) -> tuple:
    """What :func:`road_surface` reads: runs with equal keys have the same road (the T and
    WT of a realisation, an attribution step that changes no road input)."""
    sc = pl.scenario
    return (
        pl.has_traffic,
        sc.road.model_dump_json(),
        sc.traffic.entry_margin_m,
        pl.streams.seed,
        pl.streams.realisation,
    )


def road_surface(pl: Plan):
    """The road under the wheels: ISO 8608 profiles with traffic and roughness, else flat."""
    from ..vehicles.roughness import RoadSurface, default_track_lines, generate

    sc = pl.scenario
    margin = sc.traffic.entry_margin_m + 30.0
    if pl.has_traffic and sc.road.enabled:
        return generate(
            -margin,
            P.DECK_LENGTH_M + margin,
            pl.streams.rng("road"),
            sc.road.road_class,
            default_track_lines(),
            sc.road.dx_m,
            tuple(sc.road.band_cycles_per_m),
            contact_length_m=sc.road.contact_length_m,
            level=sc.road.roughness_level_m3,
        )
    return RoadSurface.flat(-margin, P.DECK_LENGTH_M + margin)


def traffic_steps(scenario: Scenario) -> int:
    """Traffic steps of a run: run-up plus recorded duration."""
    return int(round((scenario.solver.run_up_s + scenario.duration_s) / scenario.traffic.dt_s))


def operation_schedule(pl: Plan, wind=None):
    """The wind-responsive operation's decisions for a realisation with traffic, and the
    classes banned from the start, or None when the operation is off.

    The anemometer reads U + u at the wind point nearest ``operation.anemometer_x_m`` of the
    realisation's own turbulence record (``wind``, or drawn here for a T run: the same
    record as its WT run's, so both carry out the same decisions).
    """
    sc = pl.scenario
    op = sc.operation
    if not (op.wind_responsive and pl.has_traffic):
        return None
    from ..traffic.operation import initial_bans, schedule

    record = wind if wind is not None else wind_record(pl)
    k = int(np.argmin(np.abs(record.x - op.anemometer_x_m)))
    # a segmented record is read once more here, point k only (the run draws it again)
    speed = pl.mean_speed + record.point_record("u", k)
    t_record = np.arange(speed.size) * record.dt  # the record starts with the run-up: session time 0
    step_times = np.arange(traffic_steps(sc)) * sc.traffic.dt_s
    rules = [(r.lower_ms, r.upper_ms, r.limit_kmh) for r in sc.wind.speed_rules]
    bans = [(P.VEHICLE_CLASSES.index(b.vclass), b.above_ms) for b in op.bans]
    decisions = schedule(
        t_record,
        speed,
        step_times,
        rules,
        sc.wind.closure_speed_ms,
        bans,
        op.mean_window_s,
        op.gust_window_s,
        prefill=pl.mean_speed,
        hold_s=op.hold_s,
    )
    return decisions, initial_bans(bans, pl.mean_speed)


def build_inputs(pl: Plan, shared: dict | None = None) -> RealisationInputs:
    """The inputs of a planned realisation (step 1 of bridgesim.studies.realisation, after ``plan``).

    Parameters
    ----------
    pl : Plan
        From :func:`bridgesim.studies.realisation.plan`.
    shared : dict, optional
        Inputs already built for other runs of one group, filled here: a run whose road
        inputs equal an earlier run's (:func:`road_key`) takes that run's road, the same
        arrays, which no run writes. Its seconds are in the timing of the run that built it.

    Returns
    -------
    RealisationInputs
    """
    sc = pl.scenario
    t0 = time.perf_counter()
    wind = wind_record(pl) if pl.has_wind else None
    aero = aerodynamics(sc) if pl.has_wind else None
    t1 = time.perf_counter()
    shared = {} if shared is None else shared
    key = ("road", road_key(pl))
    if key not in shared:
        shared[key] = road_surface(pl)
    road = shared[key]
    t2 = time.perf_counter()
    unsteady = unsteady_setup(sc, aero)
    start = stationary_start(pl, aero, unsteady) if pl.has_wind and sc.solver.start == "stationary" else None
    t3 = time.perf_counter()
    return RealisationInputs(
        plan=pl,
        model=pl.model,
        wind=wind,
        wind_t0=-sc.solver.run_up_s,
        aero=aero,
        road=road,
        vehicle_models=vehicle_models(sc) if pl.has_traffic else [],
        settings=solver_settings(sc, pl.has_wind, pl.has_traffic),
        envelope_x=deck_grid(sc.output.envelope_spacing_m),
        station_x=deck_grid(sc.output.station_spacing_m),
        timing={"wind": t1 - t0, "road": t2 - t1, **({"start": t3 - t2} if start is not None else {})},
        vehicle_aero=vehicle_aero_setup(sc) if pl.has_traffic else None,
        start_state=start,
        deck_traffic=deck_traffic_setup(sc) if pl.has_traffic and pl.has_wind else None,
        operation=operation_schedule(pl, wind),
        unsteady=unsteady,
    )
