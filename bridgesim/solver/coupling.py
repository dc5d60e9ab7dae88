"""The coupled vehicle-bridge-wind run: state of one realisation, advanced a traffic step at a time.

Unknowns: the bridge's modal coordinates ``q`` (modal mass 1) and every active vehicle's
DOFs ``u_v``. Per structural step ``dt``:

* bridge: ``q'' + 2 zeta omega q' + omega^2 q = Q_aero(q, q', t) - sum_w Phi_w^T F_w``
* vehicle: ``M_v u'' + C_v u' + K_v u = g_v + B_t (k_t r + c_t r')``
* contact at each wheel w at deck point (x_w, y_w): road height
  ``r = r_rough(x_w, y_w) + Phi_w(x_w) q`` with ``Phi_w = phi_h - y_w phi_alpha``, and its
  rate ``r' = v r_rough' + Phi_w q' + v Phi_w'(x_w) q`` (the convective term), tyre force
  ``F_w = k_t (r - w) + c_t (r' - w')`` (compressive +), pushing the deck down.

All equations are integrated with average-acceleration Newmark (Newmark 1959). Within a
step the coupled implicit equations are solved by a partitioned fixed point: for a trial
``q_{n+1}`` every vehicle is solved exactly (its Newmark operators are precomputed at
entry, :func:`bridgesim.vehicles.models.newmark_operators`), the tyre forces and the
quasi-steady aerodynamic forces (non-linear, with the trial deck motion) are projected
onto the modes, and the diagonal modal equations give the next trial; the step is
accepted when the estimated remaining error is below ``tolerance`` relative to the
largest modal coordinate. Because the vehicles' mass is small next to the bridge's modal
mass at the structural step, each pass contracts the error by about 5e-4 (measured on
Case 3), so two passes reach 1e-10. That is the iterated coupling (``coupling =
"iterated"``). The staggered coupling, the default (``coupling = "staggered"``), solves
the deck with the multi-rate step's linear aeroelastic terms directly (one dense modal
system for the step's increment, its matrix inverted once a run: ``_direct_deck_fields``)
and accepts a step after its first pass of the vehicles' coupling (the tyre forces of the
predicted deck motion, the deck's response to them), but for the first substep of every
traffic step, which iterates and measures the contraction (docs/staggered.md). With the
substep deck step its one pass takes the deck's aerodynamic forces at the predicted
state too. The compiled step is :func:`bridgesim.solver.kernel.advance`.

Vehicle kinematics: SUMO gives front-bumper position and speed every traffic step; the
solver runs one traffic step behind and interpolates both with cubic Hermite polynomials
at the substeps (within 1 mm of a 0.01 s SUMO run, measured). The lateral position is
interpolated linearly. A wheel is ``behind`` the front bumper along the direction of
travel, and ``left`` of the vehicle's centreline: ``x_w = x - s behind``,
``y_w = y + s left`` with ``s = +1`` eastbound, ``-1`` westbound.

:class:`CoupledRun` only steps: the static start is :mod:`bridgesim.solver.static_start`, the
realisation around it :mod:`bridgesim.studies.realisation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import parameters as P
from ..bridge.turbulence import SegmentedWind
from ..traffic.frames import TrafficFrame as Frame
from ..vehicles.comfort import N_SECTIONS, weighting_sos
from . import kernel as K
from . import static_start
from .kernel import (
    NDOF_MAX,
    NWHEEL_MAX,
    VEHICLE_RECORDS,
    WHEEL_RECORDS,
    AeroMode,
    DivergenceError,
    Status,
    wheel_shapes,
)

__all__ = [
    "AeroMode",
    "CoupledRun",
    "DivergenceError",
    "Fleet",
    "Frame",
    "SolverSettings",
    "TimeStepError",
    "VEHICLE_RECORDS",
    "WHEEL_RECORDS",
    "check_time_step",
    "wheel_shapes",
]

#: the records' values before a vehicle is first on the deck, in the order of VEHICLE_RECORDS
RECORD_INITIAL = np.array([r.initial for r in VEHICLE_RECORDS])
#: the per-wheel records' initial values, in the order of WHEEL_RECORDS
WHEEL_RECORD_INITIAL = np.array([r.initial for r in WHEEL_RECORDS])


#: the kernel's bundles of the pool, by role: parameters, inputs, state
ROLES = (K.Vehicles, K.VehicleInputs, K.VehicleState)


class TimeStepError(ValueError):
    """The structural step does not fit the traffic step or the vehicles' fastest mode."""


class Fleet:
    """Fixed-capacity struct-of-arrays pool of the vehicles in the dynamic model (the
    kernel's Vehicles, VehicleInputs and VehicleState, and the Python side's own arrays)."""

    def __init__(self, capacity: int, n_ids: int):
        self.capacity = capacity
        c = capacity
        self.slot_of_id = np.full(max(n_ids, 1), -1, dtype=np.int64)
        self.id = np.full(c, -1, dtype=np.int64)
        self.vclass = np.zeros(c, dtype=np.int64)
        self.lane = np.zeros(c, dtype=np.int64)
        self.active = np.zeros(c, dtype=np.bool_)
        self.force_only = np.zeros(c, dtype=np.bool_)
        self.ndof = np.zeros(c, dtype=np.int64)
        self.nw = np.zeros(c, dtype=np.int64)
        # Newmark operators packed per vehicle at its own size (vehicles.NewmarkOperators)
        self.Zw = np.zeros((c, NWHEEL_MAX * NWHEEL_MAX))
        self.PT = np.zeros((c, NDOF_MAX * NDOF_MAX))
        self.RT = np.zeros((c, NDOF_MAX * NDOF_MAX))
        self.cg = np.zeros((c, NDOF_MAX))
        self.AwT = np.zeros((c, NWHEEL_MAX * NDOF_MAX))
        self.M = np.zeros((c, NDOF_MAX, NDOF_MAX))  # for the consistent start acceleration
        self.g = np.zeros((c, NDOF_MAX))
        self.wdof = np.zeros((c, NWHEEL_MAX), dtype=np.int64)
        self.behind = np.zeros((c, NWHEEL_MAX))
        self.left = np.zeros((c, NWHEEL_MAX))
        self.kt = np.zeros((c, NWHEEL_MAX))
        self.ct = np.zeros((c, NWHEEL_MAX))
        self.fstat = np.ones((c, NWHEEL_MAX))
        self.wunit = np.zeros((c, NWHEEL_MAX), dtype=np.int64)
        self.units_free = np.zeros(c, dtype=np.bool_)
        self.unit_tip_lift = np.zeros(c)
        self.dsign = np.ones(c)
        self.x0, self.v0, self.x1, self.v1 = (np.zeros(c) for _ in range(4))
        self.y0, self.y1 = np.zeros(c), np.zeros(c)
        self.u = np.zeros((c, NDOF_MAX))
        self.ud = np.zeros((c, NDOF_MAX))
        self.ua = np.zeros((c, NDOF_MAX))
        self.fc_last = np.zeros((c, NWHEEL_MAX))
        self.on_deck = np.zeros(c, dtype=np.bool_)
        self.records = np.tile(RECORD_INITIAL, (c, 1))
        self.lifted = np.zeros((c, NWHEEL_MAX), dtype=np.bool_)
        self.wheel_records = np.tile(WHEEL_RECORD_INITIAL, (c, NWHEEL_MAX, 1))
        self.aero_class = np.zeros(c, dtype=np.int64)
        self.aero_area = np.zeros(c)
        self.aero_height = np.zeros(c)
        self.aero_cp = np.zeros(c)
        self.aero_AG = np.zeros((c, 4 * NDOF_MAX))
        self.aero_kingpin = np.zeros(c, dtype=np.bool_)
        self.seat = np.zeros((c, 3))
        self.seat_filter = np.zeros((c, 4 * N_SECTIONS))
        self.free = list(range(c - 1, -1, -1))

    def n_active(self) -> int:
        """Vehicles in the model now."""
        return int(self.active.sum())

    def grown(self) -> Fleet:
        """A pool of twice the capacity holding the same vehicles in the same slots."""
        bigger = Fleet(2 * self.capacity, 1)
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray) and name != "slot_of_id":
                getattr(bigger, name)[: self.capacity] = value
        bigger.slot_of_id = self.slot_of_id
        bigger.free = list(range(2 * self.capacity - 1, self.capacity - 1, -1)) + self.free
        return bigger

    def bundles(self) -> tuple[K.Vehicles, K.VehicleInputs, K.VehicleState]:
        """The pool's arrays as the kernel reads them, by role (views: updated in place)."""
        return tuple(kind(*(getattr(self, name) for name in kind._fields)) for kind in ROLES)


@dataclass
class SolverSettings:
    """Numerical and modelling switches of one run (defaults in bridgesim.parameters).

    Attributes
    ----------
    dt : float
        Structural step [s].
    tolerance : float
        Relative error estimate of the fixed point at which a step is accepted [-].
    max_iterations : int
        Fixed-point passes before a step counts as not converged.
    aero_mode : AeroMode
        What the deck's aerodynamic forces contain.
    linearised_aero : bool
        First-order quasi-steady forces instead of the non-linear ones.
    vehicle_gravity : bool
        Vehicles' weight acts (False: the wind-only half W' of the linearity invariant).
    moving_force : bool
        Vehicles as constant moving forces (their static tyre loads) instead of dynamic models.
    min_steps_per_period : float
        Structural steps per period of the fastest vehicle mode, at least.
    divergence_displacement_m : float
        Deck motion [m] beyond which the response counts as diverged.
    unilateral_contact : bool
        Tyres push but cannot pull: a wheel whose tyre would be in tension leaves the road
        (False: bilateral contact, the tyre may pull, as in the linear model).
    vehicle_aero : bool
        Aerodynamic loads on the vehicles from the relative wind (bridgesim.vehicles.vehicle_aero).
    deck_aero_step : str
        "substep": the deck's non-linear forces at every substep and pass; "multirate": the
        still deck's forces at the wind's samples and the motion's part linearised at every
        pass (bridgesim.parameters.DECK_AERO_STEP).
    coupling : str
        "iterated": fixed-point passes until ``tolerance``; "staggered": every step accepted
        after one pass but the first of each traffic step, which iterates and measures the
        contraction (bridgesim.parameters.COUPLING_SCHEME).
    staggered_max_contraction : float
        The largest contraction the staggered coupling accepts.
    """

    dt: float = P.DT_STRUCTURE_S
    tolerance: float = P.COUPLING_TOLERANCE
    max_iterations: int = P.COUPLING_MAX_ITERATIONS
    aero_mode: AeroMode = AeroMode.FULL
    linearised_aero: bool = False
    vehicle_gravity: bool = True
    moving_force: bool = False
    min_steps_per_period: float = P.MIN_STEPS_PER_PERIOD
    divergence_displacement_m: float = P.DIVERGENCE_DISPLACEMENT_M
    unilateral_contact: bool = P.UNILATERAL_TYRE_CONTACT
    vehicle_aero: bool = P.VEHICLE_AERODYNAMICS
    deck_aero_step: str = P.DECK_AERO_STEP
    coupling: str = P.COUPLING_SCHEME
    staggered_max_contraction: float = P.STAGGERED_MAX_CONTRACTION

    def __post_init__(self):
        for key, value, allowed in (
            ("deck_aero_step", self.deck_aero_step, P.DECK_AERO_STEPS),
            ("coupling", self.coupling, P.COUPLING_SCHEMES),
        ):
            if value not in allowed:
                raise ValueError(f"SolverSettings.{key} = {value!r}: allowed {', '.join(map(repr, allowed))}")
        if not 0.0 < self.staggered_max_contraction < 1.0:
            raise ValueError(
                f"SolverSettings.staggered_max_contraction = {self.staggered_max_contraction!r}: allowed 0 < x < 1"
            )
        if self.coupling == "staggered" and self.max_iterations < 2:
            raise ValueError(
                f"SolverSettings.max_iterations = {self.max_iterations}: the staggered coupling's first substep "
                "of every traffic step iterates and measures the contraction, so at least 2 are needed"
            )


def check_time_step(dt: float, dt_traffic: float, vehicle_models, min_steps: float = P.MIN_STEPS_PER_PERIOD) -> int:
    """Refuse a structural step too coarse for the fastest vehicle mode; return substeps.

    Parameters
    ----------
    dt, dt_traffic : float
        Structural and traffic steps [s].
    vehicle_models : iterable of VehicleModel
        The models whose fastest mode (the wheel hop) the step must resolve.
    min_steps : float
        Steps per period of that mode, at least.

    Returns
    -------
    int
        Structural steps per traffic step.

    Raises
    ------
    TimeStepError
        Naming the step, the mode, its frequency and the largest allowed step.
    """
    n_sub = dt_traffic / dt
    if abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
        raise TimeStepError(f"solver.dt_s {dt} s must divide the traffic step {dt_traffic} s into whole substeps")
    f_max, who = 0.0, ""
    for model in vehicle_models:
        f = model.modes()[0].max()
        if f > f_max:
            f_max, who = f, model.name
    if f_max > 0 and dt > 1.0 / (min_steps * f_max) * (1 + 1e-9):
        raise TimeStepError(
            f"solver.dt_s = {dt} s is too coarse for the vehicles: the fastest mode ({who}, wheel hop "
            f"{f_max:.2f} Hz) needs at least {min_steps:g} steps per period, i.e. dt <= "
            f"{1.0 / (min_steps * f_max):.4f} s"
        )
    return int(round(n_sub))


class CoupledRun:
    """State and data of one coupled realisation; advanced one traffic step at a time.

    Parameters
    ----------
    model : ModalModel
        The bridge.
    settings : SolverSettings
    dt_traffic : float
        Traffic step [s]; the structural step divides it.
    vehicle_models : list of VehicleModel
        Indexed by class index (may be empty: no traffic).
    road : RoadSurface
        Under the wheels (flat if roughness is off).
    wind : WindField, SegmentedWind or None
        Turbulence at the wind points; its ``mean_speed`` is U [m/s]. A segmented record
        is read window by window as the run advances (bridgesim.bridge.turbulence.SegmentedWind).
    aero : DeckAerodynamics or None
    wind_t0 : float or None
        Structural time [s] of the wind record's first sample; required with ``wind``.
    envelope_x, station_x : array_like
        Deck positions [m] of the envelope grid and the output stations.
    n_ids : int
        Number of distinct vehicle ids (the demand's size).
    rng : numpy.random.Generator
        Stream for the per-vehicle parameter sampling.
    unsprung_rel_sd, suspension_rel_sd : float
        Relative standard deviation of sampled unsprung masses, and of suspension and tyre
        stiffness and damping (0: off) [-].
    t0 : float
        Structural time of the first state [s] (negative during run-up).
    capacity : int
        Initial size of the vehicle pool (it doubles when full).
    deck_length : float
        [m]; wheels beyond it are off the deck.
    vehicle_aero : VehicleAeroSetup, optional
        Coefficient tables and constants of the vehicles' aerodynamic loads; required when
        ``settings.vehicle_aero`` (bridgesim.vehicles.vehicle_aero.VehicleAeroSetup).
    road_height : float
        Road surface above the deck's reference point [m] (the seats' lateral acceleration
        as the deck twists).
    deck_traffic : TrafficDeckAero, optional
        The deck's coefficient increments with traffic on it (traffic in the deck's wind).
    unsteady : UnsteadySetup, optional
        The unsteady deck model's derivatives and admittance (bridgesim.bridge.unsteady;
        the multi-rate step and the full forces only); None keeps the quasi-steady forces.
    """

    def __init__(
        self,
        model,
        settings: SolverSettings,
        dt_traffic: float,
        vehicle_models,
        road,
        wind=None,
        aero=None,
        wind_t0: float | None = None,
        envelope_x=None,
        station_x=None,
        n_ids: int = 0,
        rng: np.random.Generator | None = None,
        unsprung_rel_sd: float = 0.0,
        t0: float = 0.0,
        suspension_rel_sd: float = 0.0,
        capacity: int = 1024,
        deck_length: float = P.DECK_LENGTH_M,
        vehicle_aero=None,
        road_height: float = P.ROAD_ABOVE_SHEAR_CENTRE_M,
        deck_traffic=None,
        unsteady=None,
    ):
        if aero is not None and aero.linearised != settings.linearised_aero:
            raise ValueError("the aerodynamic model and settings.linearised_aero disagree")
        if wind is not None and wind_t0 is None:
            raise TypeError("CoupledRun: give wind_t0, the structural time of the wind record's first sample")
        if settings.vehicle_aero and vehicle_aero is None:
            raise TypeError("CoupledRun: settings.vehicle_aero needs vehicle_aero, the coefficient tables")
        self.vehicle_aero = vehicle_aero if settings.vehicle_aero else None
        if deck_traffic is not None and wind is not None and settings.aero_mode == AeroMode.MOTION_ONLY:
            raise ValueError("traffic in the deck's wind needs the full aerodynamic forces (not motion only)")
        #: TrafficDeckAero or None: the deck's coefficients change with the vehicles on it
        self.deck_traffic = deck_traffic
        if unsteady is not None and wind is not None and aero is not None and settings.aero_mode != AeroMode.OFF:
            if settings.deck_aero_step != "multirate":
                raise ValueError(
                    'the unsteady deck model is stepped by the multi-rate step (deck_aero_step = "multirate")'
                )
            if settings.aero_mode != AeroMode.FULL:
                raise ValueError("the unsteady deck model needs the full aerodynamic forces (not motion only)")
            if deck_traffic is not None:
                raise ValueError("the unsteady deck model has no traffic increments of the deck's coefficients")
        else:
            unsteady = None
        #: UnsteadySetup or None: the unsteady deck model (its modal form: self.unsteady_aero)
        self.unsteady = unsteady
        self.unsteady_aero = None
        self.road_height = float(road_height)
        self.model = model
        self.settings = settings
        self.dt_traffic = float(dt_traffic)
        dynamic = list(vehicle_models) if not settings.moving_force else []
        self.n_sub = check_time_step(settings.dt, dt_traffic, dynamic, settings.min_steps_per_period)
        self.vehicle_models = list(vehicle_models)
        self.road = road
        self.wind = wind
        self._windows = None  # the windows of a segmented record, taken in turn
        self.aero = aero
        self.wind_t0 = float(wind_t0) if wind_t0 is not None else 0.0
        self.rng = rng or np.random.default_rng(0)
        self.unsprung_rel_sd = unsprung_rel_sd
        self.suspension_rel_sd = suspension_rel_sd
        self.t = float(t0)
        self.deck_length = float(deck_length)
        nm = model.n_modes
        self.q, self.qd, self.qdd = np.zeros(nm), np.zeros(nm), np.zeros(nm)
        self.xs = model.x
        # station shapes of the modes with vertical or torsional content, contiguous, for
        # the Python-side wheel shapes (static start, entries)
        self.vmodes = np.flatnonzero(np.any(model.h != 0, axis=0) | np.any(model.alpha != 0, axis=0)).astype(np.int64)
        self.sh_v, self.sdh_v, self.sa_v = (
            np.ascontiguousarray(arr[:, self.vmodes]) for arr in (model.h, model.dh, model.alpha)
        )
        self.fleet = Fleet(capacity, n_ids)
        self.iterations_max = 0
        self._setup_aero()
        self.envelope_x = np.asarray(envelope_x if envelope_x is not None else model.x[[0, -1]], dtype=float)
        self.station_x = np.asarray(station_x if station_x is not None else model.x[[0, -1]], dtype=float)
        self.station_shapes = model.shapes(self.station_x)
        self.retired = []  # per-vehicle summaries (dicts of arrays), collected by the caller
        self._slot_model = {}
        peak = max(np.abs(model.h).max(), np.abs(model.p).max(), 20.0 * np.abs(model.alpha).max(), 1e-300)
        self.q_limit = settings.divergence_displacement_m / peak
        self._build_bundles()

    # -- set-up ------------------------------------------------------------------------
    def _setup_aero(self):
        """The wind-point data of the aerodynamic forces, or placeholders when there are none."""
        s = self.settings
        nm = self.model.n_modes
        if self.wind is None or self.aero is None or s.aero_mode == AeroMode.OFF:
            self.aero_mode = AeroMode.OFF
            self.wind_x = np.array([self.model.x[0], self.model.x[-1]])
            self.wind_shapes = (np.zeros((2, nm)),) * 3
            self.wweights = np.zeros(2)
            self.wind_u = self.wind_v = self.wind_w = np.zeros((2, 2))
            self.wind_first, self.wind_length = 0, 2
            self.dt_wind, self.U = 1.0, 1.0
            self.D0 = self.L0 = self.M0 = np.zeros(2)
            return
        from ..bridge.aero import trapezoid_weights

        self.aero_mode = AeroMode(s.aero_mode)
        self.wind_x = self.wind.x
        self.wind_shapes = tuple(np.ascontiguousarray(a) for a in self.model.shapes(self.wind.x))
        self.wweights = trapezoid_weights(self.wind.x)
        self.dt_wind, self.U = self.wind.dt, float(self.wind.mean_speed)
        if isinstance(self.wind, SegmentedWind):  # the record comes window by window
            self._windows = self.wind.windows()
            self._take_window(next(self._windows))
        else:
            self._take_window(self.wind)
        zero = np.zeros(self.wind.x.size)
        self.D0, self.L0, self.M0 = (
            np.ascontiguousarray(f) for f in self.aero.forces(self.U, zero, zero, zero, zero, zero, zero)
        )

    def _take_window(self, window):
        """Hold the wind arrays of ``window`` (a WindField: the whole record; a WindWindow:
        one window of a segmented record)."""
        self.wind_first = int(getattr(window, "first", 0))
        self.wind_length = int(getattr(window, "length", window.u.shape[1]))
        self.wind_u, self.wind_w = window.u, window.w
        # the along-span component only reaches the vehicles
        self.wind_v = window.v if self.settings.vehicle_aero else np.zeros((2, 2))

    def wind_column(self) -> int:
        """Column of the held wind arrays nearest the time ``self.t`` (the Python-side
        static start and vehicle entries read the wind there)."""
        n = int(round((self.t - self.wind_t0) / self.dt_wind))
        if self._windows is None:
            return n % self.wind_u.shape[1]
        return n - self.wind_first

    def _slide_wind(self):
        """Move to the next window of a segmented record when this traffic step would read
        past the present one, keeping a sample to spare for the round-off of the substeps'
        times (windows share ``margin`` samples, a step's and two more). The present window
        is let go first, so one segment is held at a time."""
        end = (self.t + self.dt_traffic - self.wind_t0) / self.dt_wind + 1.0
        if end <= self.wind_first + self.wind_length - 1:
            return
        held = np.zeros((self.wind_x.size, 1))
        self._wind_in = self._wind_in._replace(u=held, v=held, w=held)
        self.wind_u = self.wind_v = self.wind_w = held
        self.wind_length = 1
        for window in self._windows:
            self._take_window(window)
            if end <= self.wind_first + self.wind_length - 1:
                break
        # past the record's end the kernel reports the time outside it
        self._deck_scratch.qs_index[:] = -1  # the multi-rate step's kept samples, from the new window
        self._wind_in = self._wind_in._replace(
            u=self.wind_u, v=self.wind_v, w=self.wind_w, first_sample=self.wind_first
        )

    def _wind_bundle(self) -> K.Wind:
        if self.aero_mode == AeroMode.OFF:
            none = np.zeros(3)
            return K.Wind(
                mode=0,
                linearised=False,
                U=1.0,
                dt=1.0,
                t0=0.0,
                points=K.projection(self.wind_shapes),
                weights=self.wweights,
                rho=0.0,
                B=1.0,
                offsets=none,
                static_angle=0.0,
                grid=np.array([-1.0, 1.0]),
                cd=np.zeros(2),
                cl=np.zeros(2),
                cm=np.zeros(2),
                c0=none,
                c1=none,
                D0=self.D0,
                L0=self.L0,
                M0=self.M0,
                **self._no_traffic_fields(),
                **self._no_multirate_fields(),
            )
        a, pr = self.aero, self.aero.params
        return K.Wind(
            mode=int(self.aero_mode),
            linearised=bool(self.settings.linearised_aero),
            U=self.U,
            dt=float(self.dt_wind),
            t0=self.wind_t0,
            points=K.projection(self.wind_shapes),
            weights=self.wweights,
            rho=float(pr.air_density),
            B=float(pr.width_m),
            offsets=np.array(pr.reference_offsets, dtype=float),
            static_angle=float(pr.static_angle_rad),
            grid=a.table.alpha_rad,
            cd=a.table.C_D,
            cl=a.table.C_L,
            cm=a.table.C_M,
            c0=a.c0,
            c1=a.c1,
            D0=self.D0,
            L0=self.L0,
            M0=self.M0,
            **self._traffic_fields(a.table.alpha_rad, float(pr.static_angle_rad)),
            **self._multirate_fields(),
        )

    def _no_multirate_fields(self) -> dict:
        nm, nw = self.model.n_modes, self.wind_x.size
        return dict(
            multirate=False,
            q_ref=np.zeros(nm),
            alpha_ref=np.zeros(nw),
            C_q=np.zeros((nm, nm)),
            K_q=np.zeros((nm, nm)),
            J_mean=np.zeros((3, 4, nw)),
            J_traffic=np.zeros((2, 3, 4, nw)),
            turbulent_jacobian=False,
            second_order=False,
            c_ref=np.zeros((2, 3, nw)),
            **self._no_unsteady_fields(),
        )

    def _no_unsteady_fields(self) -> dict:
        nm, nw = self.model.n_modes, self.wind_x.size
        return dict(
            unsteady=False,
            Q_mean=np.zeros(nm),
            M_se=np.zeros((nm, nm)),
            R_lag=np.zeros((0, nm, nm)),
            lag_rate=np.zeros(0),
            G_direct=np.zeros((2, nm, nw)),
            G_filtered=np.zeros((2, nm, nw)),
            adm_direct=1.0,
            adm_gain=np.zeros(0),
            adm_rate=np.zeros(0),
            S_inv=np.zeros((nm, nm)),
        )

    def _direct_deck_fields(self, fields: dict) -> dict:
        """The staggered coupling's direct solve of the deck with the multi-rate step's
        linear aeroelastic terms (kernel._direct_deck_rhs, kernel._modal_solve): the
        inverse of the step's modal matrix for the increment q_new - q,
        S = diag(omega^2 + (1 - M_jj) a0 + 2 zeta omega a1) - a1 C_q - K_q - a0 M_off
        - sum_l R_l / (1 + beta_l dt / 2) (M_off: M_se without its diagonal): Newmark's
        effective modal stiffness with those terms, as tests/test_unsteady.py's discrete
        replica solves it. Its diagonal, a0 = 4 / dt^2 = 4e4 1/s^2 at 0.01 s, dominates
        the aerodynamic terms (a1 C_q and K_q of order 1-100, a0 M_off about 1.6e3 for a
        flat plate's 4 % added mass), so S is far from singular. Zeros with the iterated
        coupling, which does not use it."""
        nm = self.model.n_modes
        if self.settings.coupling != "staggered":
            return dict(S_inv=np.zeros((nm, nm)))
        dt, omega, zeta = self.settings.dt, self.model.omega, self.model.zeta
        a0, a1 = 4.0 / dt**2, 2.0 / dt
        M_se, R_lag, lag_rate = fields["M_se"], fields["R_lag"], fields["lag_rate"]
        S = np.diag(omega**2 + (1.0 - np.diag(M_se)) * a0 + 2.0 * zeta * omega * a1)
        S -= a1 * fields["C_q"] + fields["K_q"] + a0 * (M_se - np.diag(np.diag(M_se)))
        for R, beta in zip(R_lag, lag_rate):
            S -= R / (1.0 + 0.5 * beta * dt)
        return dict(S_inv=np.ascontiguousarray(np.linalg.inv(S)))

    def _unsteady_fields(self, alpha_ref) -> dict:
        """The Wind bundle's part of the unsteady deck model at the mean state (its modal
        form: bridgesim.bridge.unsteady.time_domain_aero), kept as ``self.unsteady_aero``;
        C_q and K_q become the self-excited C_se and K_se."""
        from ..bridge.unsteady import time_domain_aero

        a, pr = self.aero, self.aero.params
        if a.linearised:  # the first-order forces' coefficients are those at the static angle
            c0, c1 = a.c0, a.c1
        else:
            angle = pr.static_angle_rad + alpha_ref
            c0, c1 = np.stack(a.table.at(angle), axis=-1), np.stack(a.table.slopes(angle), axis=-1)
        u = self.unsteady
        tda = time_domain_aero(
            self.wind_shapes, self.wweights, self.model.omega, self.U, u.derivatives, c0, c1,
            rho=pr.air_density, B=pr.width_m, offsets=pr.reference_offsets, admittance=u.admittance,
            n_lags=u.n_lags, n_admittance_states=u.n_admittance_states,
        )  # fmt: skip
        self.unsteady_aero = tda
        return dict(
            C_q=np.ascontiguousarray(tda.C_se),
            K_q=np.ascontiguousarray(tda.K_se),
            turbulent_jacobian=False,
            second_order=False,
            unsteady=True,
            Q_mean=np.ascontiguousarray(self.model.omega**2 * self.q_ref),
            M_se=np.ascontiguousarray(tda.M_se),
            R_lag=np.ascontiguousarray(tda.R_lag),
            lag_rate=np.ascontiguousarray(tda.lag_rate),
            G_direct=tda.G_direct,
            G_filtered=tda.G_filtered,
            adm_direct=float(tda.admittance_direct),
            adm_gain=np.ascontiguousarray(tda.admittance_gain),
            adm_rate=np.ascontiguousarray(tda.admittance_rate),
        )

    def _multirate_fields(self) -> dict:
        """The Wind bundle's multi-rate part: the mean state q_ref (the bare deck's static
        equilibrium under the mean wind), its twist at the wind points, the forces' motion
        derivatives there and their projection onto the modes
        (bridgesim.bridge.buffeting.section_jacobian, aeroelastic_matrices), with each
        side's traffic increments' derivatives per unit occupancy."""
        if self.settings.deck_aero_step != "multirate":
            return self._no_multirate_fields()
        from ..bridge.buffeting import aeroelastic_matrices, section_jacobian

        self.q_ref = static_start.mean_wind_equilibrium(self)
        alpha_ref = np.ascontiguousarray(self.wind_shapes[2] @ self.q_ref)
        J_mean = section_jacobian(self.U, self.aero, alpha_ref)
        C_q, K_q = aeroelastic_matrices(self.wind_shapes, self.wweights, J_mean)
        J_traffic = np.zeros((2, 3, 4, alpha_ref.size))
        if self.deck_traffic is not None:
            for s_, side in enumerate(self.traffic_side_aero):
                J_traffic[s_] = np.moveaxis(section_jacobian(self.U, side, alpha_ref), 0, -1)
        table, angle = self.aero.table, self.aero.params.static_angle_rad + alpha_ref
        fields = dict(
            # the kernel reads them point by point in a row: points last
            c_ref=np.ascontiguousarray([table.at(angle), table.slopes(angle)]),
            multirate=True,
            q_ref=self.q_ref,
            alpha_ref=alpha_ref,
            C_q=np.ascontiguousarray(C_q),
            K_q=np.ascontiguousarray(K_q),
            J_mean=np.ascontiguousarray(np.moveaxis(J_mean, 0, -1)),
            J_traffic=np.ascontiguousarray(J_traffic),
            # linearised forces have the same derivatives in any flow and no second-order
            # terms; motion only has no turbulence
            turbulent_jacobian=bool(not self.settings.linearised_aero and self.aero_mode == AeroMode.FULL),
            second_order=not self.settings.linearised_aero,
            **self._no_unsteady_fields(),
        )
        if self.unsteady is not None:
            fields.update(self._unsteady_fields(alpha_ref))
        fields.update(self._direct_deck_fields(fields))
        return fields

    @staticmethod
    def _no_traffic_fields() -> dict:
        two = np.zeros((2, 2))
        return dict(traffic=False, dcd=two, dcl=two, dcm=two, dc0=np.zeros((2, 3)), dc1=np.zeros((2, 3)))

    def _traffic_fields(self, grid, static_angle: float) -> dict:
        """The Wind bundle's traffic part: the increment tables (the occupancy they are
        weighted with is the WindInputs bundle's)."""
        if self.deck_traffic is None:
            return self._no_traffic_fields()
        from ..traffic.traffic_aero import tributary_bounds

        self.tributary_bounds = tributary_bounds(self.wind_x)
        #: each side's increment deck, for the Python-side static start
        self.traffic_side_aero = self.deck_traffic.side_aerodynamics(self.aero)
        cd, cl, cm, c0, c1 = self.deck_traffic.tables(grid, static_angle)
        return dict(traffic=True, dcd=cd, dcl=cl, dcm=cm, dc0=c0, dc1=c1)

    def update_occupancy(self, front, y) -> None:
        """Occupancy of the deck's sides by the vehicles in the pool, with their front
        bumpers at ``front`` and lateral positions ``y`` (per slot) [m]; nothing without
        traffic in the deck's wind."""
        if self.deck_traffic is None or self.aero_mode == AeroMode.OFF:
            return
        from ..traffic.traffic_aero import occupancy

        f, d = self.fleet, self.deck_traffic
        occupancy(
            front,
            f.dsign,
            y,
            f.vclass,
            f.active,
            d.class_length_m,
            d.class_height_m,
            d.reference_height_m,
            self.tributary_bounds,
            self.occupancy,
        )

    def _build_bundles(self):
        """The kernel's bundles (parameters, inputs, state, scratch: bridgesim.solver.kernel's
        table of roles), built once; the vehicle pool's again when it grows."""
        m, s = self.model, self.settings
        self._num = K.Numerics(
            n_sub=self.n_sub,
            dt=float(s.dt),
            dt_traffic=self.dt_traffic,
            tolerance=float(s.tolerance),
            max_iterations=int(s.max_iterations),
            q_limit=float(self.q_limit),
            unilateral=bool(s.unilateral_contact),
            vehicle_aero=bool(s.vehicle_aero),
            staggered=s.coupling == "staggered",
            staggered_max_contraction=float(s.staggered_max_contraction),
        )
        self._bridge = K.Bridge(
            omega=np.ascontiguousarray(m.omega),
            zeta=np.ascontiguousarray(m.zeta),
            xs=self.xs,
            stations=K.projection((m.h, m.dh, m.alpha)),
            envelope=K.projection(m.shapes(self.envelope_x)),
        )
        #: the deck's occupancy by traffic per side, rewritten every traffic step by :meth:`sync`
        self.occupancy = np.zeros((2, self.wind_x.size))
        self._wind = self._wind_bundle()
        self._deck_paths = K.deck_paths(self._wind)
        n_lags, n_filter = self._wind.lag_rate.size, self._wind.adm_gain.size
        self._bridge_st = K.BridgeState(
            q=self.q,
            qd=self.qd,
            qdd=self.qdd,
            lag=np.zeros((n_lags, m.n_modes)),
            adm=np.zeros((n_filter, m.n_modes)),
            adm_input=np.zeros(m.n_modes),
            adm_started=np.zeros(1, dtype=np.int64),
        )
        self._wind_in = K.WindInputs(
            u=self.wind_u, v=self.wind_v, w=self.wind_w, first_sample=self.wind_first, occupancy=self.occupancy
        )
        r = self.road
        self._road = K.Road(
            x0=float(r.x0),
            dx=float(r.dx),
            y_lines=r.y_lines,
            height=r.height,
            slope=r.slope,
            deck_length=self.deck_length,
        )
        self.envelopes = K.Envelopes(
            lo=np.full((3, self.envelope_x.size), np.inf),
            hi=np.full((3, self.envelope_x.size), -np.inf),
        )
        self._scratch = K.scratch(m.n_modes, self.wind_x.size, m.x.size, self.envelope_x.size)
        self._deck_scratch = K.deck_step_scratch(self._scratch, self._wind.multirate, n_lags, n_filter)
        if self._wind.unsteady and n_filter and self._windows is None:
            self._stationary_filter()
        self._wheels = K.wheel_scratch(self.fleet.capacity, self.n_sub)
        self._veh, self._veh_in, self._veh_st = self.fleet.bundles()
        self._vaero = self._vehicle_aero_bundle()
        self._comfort = K.Comfort(
            sos_k=weighting_sos("Wk", s.dt),
            sos_d=weighting_sos("Wd", s.dt),
            gravity=float(P.GRAVITY),
            road_height=self.road_height,
        )

    def _stationary_filter(self):
        """Start the unsteady model's admittance filter in its stationary state on the whole
        (periodic) wind record: each state's response over one period from rest, y_N,
        gives the periodic state y_0 = y_N / (1 - c^N), c the state's decay a sample
        (the trapezoidal rule at the record's step). Without it the filter starts at rest on
        its input, and its slowest state (76 s at 20 m/s) would carry that start into the
        record; a segmented record still starts so (it is not held whole)."""
        from scipy.signal import lfilter

        w = self._wind
        col = self.wind_column()
        x = w.G_filtered[0] @ self.wind_u + w.G_filtered[1] @ self.wind_w  # (modes, samples)
        x = np.roll(x, -col, axis=1)
        x = np.concatenate([x, x[:, :1]], axis=1)  # one period, back to the start sample
        n = x.shape[1] - 1
        st = self._bridge_st
        for p_, (gain, rate) in enumerate(zip(w.adm_gain, w.adm_rate)):
            h = 0.5 * rate * self.dt_wind
            c = (1.0 - h) / (1.0 + h)
            b = gain * h / (1.0 + h)
            y = lfilter([b, b], [1.0, -c], x, axis=1)  # y_0 = b x_0 (zero state before it) ...
            y_end = y[:, -1] - b * x[:, 0] * c**n  # ... so take the start's part off: y_N from y_0 = 0
            st.adm[p_] = y_end / (1.0 - c**n)
        st.adm_input[:] = x[:, 0]
        st.adm_started[0] = 1

    def _vehicle_aero_bundle(self) -> K.VehicleAero:
        """The coefficient tables in class order, or placeholders without vehicle aerodynamics."""
        va = self.vehicle_aero
        # the wind points' geometry: the vehicles' loads and the seats' lateral deck
        # acceleration (comfort, whatever the mechanism) are read between them
        wx = self.wind_x
        spacing = np.diff(wx)
        regular = wx.size <= 2 or np.allclose(spacing, spacing[0], rtol=1e-9)
        if va is None:
            return K.VehicleAero(
                yaw=np.array([0.0, 0.5 * np.pi]),
                tables=np.zeros((1, 4, 2)),
                rho=0.0,
                lane_windward=1.0,
                lane_leeward=1.0,
                road_height=0.0,
                mu=P.FRICTION_COEFFICIENTS["dry"],
                wx0=float(wx[0]),
                wdx=float(spacing[0] if regular else (wx[-1] - wx[0]) / (wx.size - 1)),
            )
        yaw, tables = va.stacked([m.name for m in self.vehicle_models])
        if not regular:
            raise ValueError("vehicle aerodynamics needs regularly spaced wind points")
        return K.VehicleAero(
            yaw=yaw,
            tables=tables,
            rho=float(va.rho),
            lane_windward=float(va.lane_factors["windward"]),
            lane_leeward=float(va.lane_factors["leeward"]),
            road_height=float(va.road_height),
            mu=float(va.mu),
            wx0=float(wx[0]),
            wdx=float(spacing[0]) if spacing.size else 1.0,
        )

    def _grow_pool(self):
        """Double the vehicle pool and the per-wheel scratch (rare)."""
        old = self._wheels
        self.fleet = self.fleet.grown()
        self._wheels = K.wheel_scratch(self.fleet.capacity, self.n_sub)
        for new, kept in zip(self._wheels, old):
            new[: kept.shape[0]] = kept
        self._veh, self._veh_in, self._veh_st = self.fleet.bundles()

    @property
    def deck_paths(self) -> tuple:
        """The deck paths this run's coupled step takes, ``(unsteady_deck, substep_deck)``
        (:func:`bridgesim.solver.kernel.deck_paths`): which specialisation it compiles or loads."""
        return self._deck_paths

    @property
    def env_min(self) -> np.ndarray:
        """Running minima of (h, p, alpha) at the envelope grid [m, m, rad], (3, grid)."""
        return self.envelopes.lo

    @property
    def env_max(self) -> np.ndarray:
        """Running maxima of (h, p, alpha) at the envelope grid [m, m, rad], (3, grid)."""
        return self.envelopes.hi

    def vehicle_wind(self):
        """Per slot, at the last substep: side force along +y [N], relative wind speed [m/s]
        and its yaw angle [rad] (zeros without vehicle aerodynamics); and the friction
        coefficient of the side-slip index [-]."""
        w = self._wheels
        return w.fy, w.vrel, w.psi, self._vaero.mu

    def reset_records(self):
        """Start the recorded window: envelopes and per-vehicle records begin afresh."""
        self.envelopes.lo[:] = np.inf
        self.envelopes.hi[:] = -np.inf
        self.fleet.records[:] = RECORD_INITIAL
        self.fleet.wheel_records[:] = WHEEL_RECORD_INITIAL
        self.fleet.lifted[:] = False  # a flight under way at the window's start counts as a lift-off
        self.retired = []

    # -- vehicles ----------------------------------------------------------------------
    def _enter(self, vid, vclass, direction, lane, x, y, t, speed=0.0):
        from ..vehicles.models import (
            build,
            newmark_operators,
            newmark_step_matrix,
            sample_parameters,
            sample_unsprung_masses,
        )

        if not self.fleet.free:
            self._grow_pool()
        f = self.fleet
        slot = f.free.pop()
        m = self.vehicle_models[vclass]
        if self.suspension_rel_sd > 0:
            m = build(
                m.name,
                sample_parameters(m.params, self.rng, self.suspension_rel_sd, keys=("k_s", "c_s", "k_t")),
                place_cg=False,
            )
        self._slot_model[slot] = m  # entry and static start only; the kernel reads the pool
        n, nw = m.n_dof, m.n_wheels
        M = m.M.copy()
        g = m.gravity_load.copy()
        if self.unsprung_rel_sd > 0:
            masses = sample_unsprung_masses(m, 1, self.rng, self.unsprung_rel_sd)[0]
            base = np.array([a["m_u"] for a in m.params["axles"]])
            delta = (masses - base)[m.axle_of_wheel]
            M[m.wheel_dof, m.wheel_dof] += delta
            g[m.wheel_dof] -= P.GRAVITY * delta
        # static contact forces on a flat road: the reference for the contact-force ratio
        u_flat = np.linalg.solve(m.K, g)
        fstat = -m.k_t * u_flat[m.wheel_dof]
        if not self.settings.vehicle_gravity:
            g = np.zeros_like(g)
        ops = newmark_operators(M, m.C, m.K, g, m.wheel_dof, self.settings.dt)
        if self.vehicle_aero is not None:
            params = self.vehicle_aero.params[m.name]
            AG = np.linalg.solve(newmark_step_matrix(M, m.C, m.K, self.settings.dt), self.vehicle_aero.load_shapes(m))
            f_aero = self.fleet
            f_aero.aero_class[slot] = vclass
            f_aero.aero_area[slot] = params["side_area_m2"]
            f_aero.aero_height[slot] = params["height_m"]
            f_aero.aero_cp[slot] = params["cp_behind_front_m"]
            f_aero.aero_AG[slot] = 0.0
            f_aero.aero_AG[slot, : AG.size] = AG.T.ravel()
            f_aero.aero_kingpin[slot] = AG.shape[1] == 4  # the kingpin's side force at the coupling's height
        f.id[slot], f.vclass[slot], f.lane[slot] = vid, vclass, lane
        f.active[slot] = True
        f.force_only[slot] = self.settings.moving_force
        f.ndof[slot], f.nw[slot] = n, nw
        f.M[slot] = 0.0
        f.M[slot, :n, :n] = M
        f.g[slot] = 0.0
        f.g[slot, :n] = g
        # packed at the vehicle's own size (a car's 7 x 7 in 49 contiguous values, not
        # spread over a 14 x 14 block), so the kernel reads contiguous memory
        for name in ("PT", "RT", "cg", "AwT", "Zw"):
            packed = getattr(ops, name)
            pool = getattr(f, name)
            pool[slot] = 0.0
            pool[slot, : packed.size] = packed
        f.wdof[slot, :nw] = m.wheel_dof
        f.behind[slot, :nw] = m.wheel_behind_front
        f.left[slot, :nw] = m.wheel_left_offset
        f.kt[slot, :nw], f.ct[slot, :nw] = m.k_t, m.c_t
        f.fstat[slot] = 1.0
        f.fstat[slot, :nw] = fstat
        f.wunit[slot] = 0
        f.wunit[slot, :nw] = m.unit_of_wheel
        f.units_free[slot] = m.units_free_in_roll
        f.unit_tip_lift[slot] = m.unit_tip_lift
        f.dsign[slot] = 1.0 if direction == 0 else -1.0
        f.slot_of_id[vid] = slot
        f.records[slot] = RECORD_INITIAL
        f.wheel_records[slot] = WHEEL_RECORD_INITIAL
        behind, left, height = P.DRIVER_SEAT_M.get(m.name, (0.0, 0.0, 0.0))
        f.seat[slot] = (m.params["bodies"][0]["cg"] - behind, left, height) if "bodies" in m.params else 0.0
        f.seat_filter[slot] = 0.0
        f.lifted[slot] = False
        f.u[slot] = 0.0
        f.ud[slot] = 0.0
        f.ua[slot] = 0.0
        f.fc_last[slot] = 0.0
        static_start.settle_vehicle(self, slot, x, y, speed, self.q, self.qd)
        return slot

    def _retire(self, slots):
        f = self.fleet
        if slots.size == 0:
            return
        summary = {"vehicle_id": f.id[slots].copy(), "vclass": f.vclass[slots].copy(), "lane": f.lane[slots].copy()}
        for k, rec in enumerate(VEHICLE_RECORDS):  # raw records, by name (counts stay counts)
            summary[rec.name] = f.records[slots, k].copy()
        summary["n_wheels"] = f.nw[slots].copy()
        summary["wheel_unit"] = f.wunit[slots].copy()
        summary["static_force"] = f.fstat[slots].copy()
        summary["wheel_records"] = f.wheel_records[slots].copy()
        self.retired.append(summary)
        f.active[slots] = False
        f.slot_of_id[f.id[slots]] = -1
        f.id[slots] = -1
        f.free.extend(int(s) for s in slots)

    def retire_all(self):
        """Retire every vehicle still in the model (the end of a run)."""
        self._retire(np.flatnonzero(self.fleet.active))

    def sync(self, a: Frame, b: Frame):
        """Vehicles in both frames are integrated over [a.t, b.t]; others enter or leave."""
        f = self.fleet
        common, ia, ib = np.intersect1d(a.vehicle_id, b.vehicle_id, assume_unique=True, return_indices=True)
        active_slots = np.flatnonzero(f.active)
        keep = np.zeros(f.capacity, dtype=bool)
        slots = f.slot_of_id[common] if common.size else np.zeros(0, dtype=np.int64)
        keep[slots[slots >= 0]] = True
        self._retire(active_slots[~keep[active_slots]])
        for k in np.flatnonzero(slots < 0):
            i = ia[k]
            sign = 1.0 if a.direction[i] == 0 else -1.0
            slots[k] = self._enter(
                int(common[k]),
                int(a.vclass[i]),
                int(a.direction[i]),
                int(a.lane[i]),
                float(a.x[i]),
                float(a.y[i]),
                a.t,
                sign * float(a.speed[i]),
            )
        f = self.fleet  # entering may have grown the pool
        if common.size:
            f.x0[slots], f.v0[slots], f.y0[slots] = a.x[ia], a.speed[ia], a.y[ia]
            f.x1[slots], f.v1[slots], f.y1[slots] = b.x[ib], b.speed[ib], b.y[ib]
            f.lane[slots] = b.lane[ib]
            # signed speed along x for the kinematics
            sign = f.dsign[slots]
            f.v0[slots] *= sign
            f.v1[slots] *= sign
        if self.deck_traffic is not None:  # at the middle of the traffic step
            self.update_occupancy(0.5 * (f.x0 + f.x1), 0.5 * (f.y0 + f.y1))

    # -- stepping ----------------------------------------------------------------------
    def advance(self):
        """Integrate one traffic step from ``self.t``; raises DivergenceError naming the time."""
        s = self.settings
        if self._windows is not None:
            self._slide_wind()
        status, sub, its = K.advance(
            self.t,
            self._num,
            self._bridge,
            self._bridge_st,
            self._wind,
            self._wind_in,
            self._veh,
            self._veh_in,
            self._veh_st,
            self._road,
            self.envelopes,
            self._scratch,
            self._wheels,
            self._vaero,
            self._comfort,
            self._deck_scratch,
            *self._deck_paths,
        )
        self.iterations_max = max(self.iterations_max, its)
        t_fail = self.t + (sub + 1) * s.dt
        if status == Status.NOT_CONVERGED:
            raise DivergenceError(
                f"step at t = {t_fail:.3f} s did not converge in "
                f"{s.max_iterations} iterations (tolerance {s.tolerance:g})"
            )
        if status == Status.DIVERGED:
            raise DivergenceError(
                f"the response diverged at t = {t_fail:.3f} s: non-finite or "
                f"modal displacement beyond the limit (deck motion > {s.divergence_displacement_m} m)"
            )
        if status == Status.COUPLING_TOO_STIFF:
            raise DivergenceError(
                f"step at t = {t_fail:.3f} s: the fixed point's contraction (the second pass's change over "
                f"the first's) was {self._scratch.guard_contraction[0]:.2e}, above "
                f"solver.staggered_max_contraction = {s.staggered_max_contraction:g}: "
                "the deck and the vehicles are coupled too strongly for the staggered coupling (solver.coupling = "
                '"staggered"); use solver.coupling = "iterated"'
            )
        if status == Status.CONTACT_NOT_SOLVED:
            raise DivergenceError(
                f"step at t = {t_fail:.3f} s: the unilateral tyre contact of a vehicle found no "
                "consistent set of wheels on the road"
            )
        if status == Status.WIND_OUT_OF_RECORD:
            n = self.wind.n_samples if self._windows is not None else self.wind_u.shape[1]
            end = self.wind_t0 + (n - 1) * self.dt_wind
            raise DivergenceError(f"t = {t_fail:.3f} s is outside the wind record ({self.wind_t0:.3f} to {end:.3f} s)")
        self.t = round(self.t + self.dt_traffic, 9)
        f = self.fleet
        rec = f.records
        now_on = f.active & f.on_deck
        first = now_on & np.isnan(rec[:, K.R_T_ENTER])
        rec[first, K.R_T_ENTER] = self.t
        rec[now_on, K.R_T_EXIT] = self.t
