"""The compiled step of the coupled solver: one traffic step of bridge, vehicles and wind.

:func:`advance` is the one numba call per traffic step. It releases the GIL (SUMO may
step in another thread meanwhile) and keeps Python out of the loop. Its arguments come in
named bundles, parameters, inputs, state and scratch apart (:class:`typing.NamedTuple` of
arrays, built once by :class:`bridgesim.solver.coupling.CoupledRun` and rebuilt only when the
vehicle pool grows or the wind record's window slides on; table below), its scratch is
preallocated, and its body is a sequence of inlined steps named after what they do.
Once per traffic step, ``_road_sweep``: the road roughness under every wheel at each of
the step's substeps (one sweep along each vehicle's path: the profiles are beyond
a core's cache, and reads in a row overlap). Then per substep:

1. ``_wind_at_points``: turbulence at the wind points at time t (linear in time);
2. ``_expand``: deck fields from the modal state (wind points: h, p, alpha; stations:
   h, h', alpha);
3. ``predict_vehicles``: ``_vehicle_kinematics`` and ``_vehicle_predictor``, each
   vehicle's position and speed at the substep (cubic Hermite between traffic frames),
   its wheels' road and deck geometry, and its Newmark state without this step's tyre
   forces; with vehicle
   aerodynamics ``_vehicle_aero_loads`` adds the relative wind's loads to that state and
   the side forces to the wind points;
4. fixed-point passes: ``substep_deck_forces`` (quasi-steady forces with the trial deck
   motion, projected onto the modes: ``_bare_deck_forces``; with traffic in the deck's
   wind ``_traffic_increment_forces`` adds the occupancy-weighted coefficient increments,
   from the same relative flow per point when drag, lift and moment share a reference
   point),
   ``tyre_pass`` (``_tyre_forces_and_lumping``: every wheel's road
   input and tyre force, with unilateral contact ``_release_lifted_wheels`` for a vehicle
   whose tyre would pull, lumped onto the station fields and projected),
   ``_modal_update`` (the diagonal modal equations) with the a-posteriori error estimate;
   with the staggered coupling and the multi-rate step the deck's linear aeroelastic
   terms are on the modal equations' left-hand side instead (``_direct_deck_rhs`` once a
   substep, ``_modal_solve`` each pass: S (q_new - q) = rhs + Q_tyres), and every substep
   but the first of a traffic step is accepted after one pass (docs/staggered.md);
5. step acceptance: ``_accept_bridge``, ``accept_vehicles`` (with the per-vehicle and
   per-wheel records: ``_safety_records``, ``_seat_comfort``, ``_wheel_records``),
   ``_envelopes``.

``predict_vehicles``, ``tyre_pass``, ``accept_vehicles`` and ``substep_deck_forces`` are
compiled apart from ``advance`` and inlined back by LLVM (``_kernel_step``: a shorter first
compile); the multi-rate and unsteady deck steps below and the staggered coupling's
``_direct_deck_rhs`` are compiled apart and called (``_deck_step``); the steps named with
a leading underscore are inlined at numba's level, except the contact solve
(``_release_lifted_wheels``, ``_solve_dense``), the still deck's loads at a record sample
(``_still_deck_at_sample``, called once a sample) and ``_direct_deck_rhs``.
``advance``, the steps compiled apart and the contact solve compile through
``bridgesim.compiled.KernelCompiler``, which forwards the copies of bundles that numba's
inlining makes before LLVM sees them.

The multi-rate deck step (``Wind.multirate``, ``solver.deck_aero_step = "multirate"``)
replaces the deck's part of 1, 2 and 4: ``multirate_still_loads`` interpolates the modal
loads of the still deck (at the mean state's twist, no motion) between the record's
samples, each sample's computed once by ``_still_deck_at_sample`` (the non-linear forces,
and the turbulence's change of their motion derivatives, ``motion_jacobian``);
``multirate_explicit_loads`` adds, once a substep at the state extrapolated to its end, that
change of the derivatives times the motion, the mean-wind second-order terms
(``_second_order_forces``) and the traffic increments' derivatives; each fixed-point
pass of the iterated coupling then costs two modal matrix products
(``_multirate_deck_forces``: C_q q' + K_q (q - q_ref), the derivatives in the mean wind
projected once for the run); the staggered coupling moves those terms to the modal
equations' left-hand side instead (``_direct_deck_rhs`` once a substep, ``_modal_solve``
each pass: one product with S^-1). No table search or arctangent is left in a substep or
pass.

The unsteady deck model (``Wind.unsteady``, ``aero.model = "unsteady"``;
bridgesim.bridge.unsteady) rides on the multi-rate step: ``unsteady_still_loads`` forms
the mean loads and the linear buffeting loads at the wind's samples, interpolates them to
the substep and steps the admittance filter on the lift's and moment's part;
``unsteady_pass_loads`` adds, each pass, the self-excited mass term (off its diagonal,
which joins the modes' own mass in kb and rhs_b) and the lag states' loads to
``_multirate_deck_forces``' C_q q' + K_q (q - q_ref), which then hold C_se and K_se
(with the staggered coupling all of them are in S and ``_direct_deck_rhs`` instead);
``unsteady_accept`` takes the lag and filter states with the step.

The unsteady model and the substep deck step are compiled only into the runs that take
them: ``advance``'s last two arguments (:func:`deck_paths`) are None for a path a run
does not take, numba prunes the branches that test them before typing, and each
combination of paths is a specialisation of its own (the default run's first compile
0.64x of holding every path).

Bundles by role (each quantity declared once, in the bundle of its role, in the spirit of
OpenFAST's registry)::

    parameters  read-only for a run (a vehicle slot's row: while its vehicle is in the
                model): Numerics, Bridge, Wind, Vehicles, Road, VehicleAero, Comfort
    inputs      set by the caller between calls, read-only here: WindInputs (the
                turbulence record's window, the deck's occupancy), VehicleInputs (the
                slots in the model, their traffic frames)
    state       carried from step to step, updated in place: BridgeState, VehicleState
                (DOFs, filters, contact, records), Envelopes (running extremes)
    scratch     work arrays overwritten within a call: Scratch, WheelScratch, DeckStepScratch (the caller
                reads the last substep's Scratch.D, L, M (the substep scheme's forces at
                the wind points; the multi-rate step leaves its explicit part there) and
                WheelScratch.fy, vrel, psi;
                the search hints Scratch.lo_w and WheelScratch.wline are kept between
                calls as first guesses and change no result)

Legend (one structural step ``dt``; modal mass 1)::

    q, qd, qdd      modal displacement, velocity, acceleration       [m sqrt(kg) / sqrt(kg)^2 = per modal mass]
    omega, zeta     modal circular frequency [rad/s], damping ratio [-]
    a0, a1          Newmark constants 4/dt^2 [1/s^2], 2/dt [1/s]
    kb              effective modal stiffness omega^2 + a0 + 2 zeta omega a1 [1/s^2]
    rhs_b           modal Newmark right-hand side without the step's loads
    Q               generalised load of the trial state (aerodynamic + tyres) [N/sqrt(kg)]
    u, ud, ua       vehicle DOFs, rates, accelerations (m, rad)
    PT, RT, cg      packed (A^-1 M)^T, (A^-1 C)^T and A^-1 g of each vehicle (A = K + a0 M + a1 C)
    AwT, Zw         wheel columns of A^-1 (as rows), wheel rows and columns of A^-1
    r, r'           road height under a wheel (roughness + deck) [m] and its rate [m/s]
    gw              tyre input k_t r + c_t r' [N]
    fc              tyre contact force, compressive positive [N]
    c               releasing force of a lifted wheel, added to its tyre input [N]
    S               k_t + a1 c_t per wheel, the tyre's stiffness in the step [N/m]
    H, G, A         station fields: deck height h [m], its x-slope h' [-], twist alpha [rad]
    FH, FG, FA      tyre loads lumped onto those station fields [N, N m, N m]
    D, L, M         drag, lift, moment per unit length at the wind points [N/m, N/m, N m/m]
    phi             occupancy of a side's tributary length by vehicles (bridgesim.traffic.traffic_aero) [-]
    q_ref           the mean state: the bare deck's static equilibrium under the mean wind (multi-rate)
    C_q, K_q        modal aerodynamic damping and stiffness of the mean wind [1/s, 1/s^2] (multi-rate)
    J               the forces' derivatives with respect to (alpha, p', h', alpha') at a wind point
    M_se, R_l       the unsteady model's aerodynamic mass [-] and lag loads [1/s^2] (C_se, K_se in C_q, K_q)
    r_l, beta_l     its lag states [sqrt(kg) m] and their rates [1/s]: r_l' = q' - beta_l r_l
    y_p, a_p        the admittance filter's states [N/sqrt(kg)] and gains [-]: y_p' = rate_p (a_p x - y_p)
    S               the modal matrix of a step with the deck's linear aeroelastic terms: diag(kb) -
                    a1 C_q - K_q - a0 M_off - sum_l R_l / (1 + beta_l dt / 2) [1/s^2] (staggered coupling)

Equations (see docs/architecture.md, "Numerical scheme"): bridge
``q'' + 2 zeta omega q' + omega^2 q = Q_aero(q, q', t) - sum_w Phi_w^T F_w``; vehicle
``M u'' + C u' + K u = g + B_t (k_t r + c_t r')``; average-acceleration Newmark for
both (Newmark 1959), coupled within a step by a partitioned fixed point.
"""

from __future__ import annotations

import enum
from typing import NamedTuple

import numba
import numpy as np

from ..bridge.aero import forces_from_inflow, inflow_state, linearised_forces, motion_jacobian, quasi_steady_forces
from ..compiled import KernelCompiler, called_only, plain_njit
from ..vehicles.roughness import road_bracket, road_point_bracketed
from ..vehicles.vehicle_aero import coefficients_at, relative_wind

#: the decorator of the vehicles' steps and the substep scheme's deck forces (of 3, 4 and
#: 5 in the module's docstring). Each is compiled apart from advance, so numba's passes see
#: it once instead of within advance's whole body, as with numba's own inlining
#: (``inline="always"``). LLVM inlines it back (``forceinline``: LLVM's ``alwaysinline``),
#: so it costs no call: a call passes every bundle by value, array field by array field,
#: about 2 us a call (measured: the W step took 1.3 times as long with these steps
#: called). The flags are advance's (a step inlined at numba's level takes its caller's).
#: There is no CPython or C wrapper to generate, optimise and emit, so these functions
#: cannot be called from Python (a call would crash the interpreter, not raise). The
#: functions they call are ``bridgesim.compiled.plain_njit``'s, so that they do not take
#: the flag on (numba passes it to a callee that does not set it). The deck steps compiled apart
#: before (``multirate_*``, ``unsteady_*``) are called (``_deck_step``): with ``forceinline``
#: the unsteady model's W step took 1.3 times as long (best of two).
_kernel_step = numba.njit(
    cache=True,
    error_model="numpy",
    _nrt=False,
    forceinline=True,
    no_cpython_wrapper=True,
    no_cfunc_wrapper=True,
    pipeline_class=KernelCompiler,
)

#: the decorator of the deck steps compiled apart from advance and called (once a substep
#: or less): advance's flags, no wrappers (only compiled code calls them), and no
#: ``forceinline`` taken on from a caller (``bridgesim.compiled.called_only``)
_deck_step = called_only(error_model="numpy", nogil=True, _nrt=False)

#: padding of the vehicle pool: the largest vehicle's DOFs and wheels (15: an articulated
#: truck whose fifth wheel is not rigid in roll; each vehicle's arrays are packed at its
#: own size, so the padding changes no number)
NDOF_MAX = 15
NWHEEL_MAX = 10


class AeroMode(enum.IntEnum):
    """What the deck's aerodynamic forces contain."""

    #: no aerodynamic forces (still air, or no wind model)
    OFF = 0
    #: quasi-steady forces of mean wind, turbulence and deck motion
    FULL = 1
    #: only the part due to deck motion in still turbulence (the still-deck forces
    #: removed): the aeroelastic half of the linearity invariant (verification)
    MOTION_ONLY = 2


class DivergenceError(RuntimeError):
    """The integration produced non-finite or runaway values, or a step did not converge."""


#: the smallest first change, times the staggered coupling's largest contraction and
#: relative to the largest modal coordinate, whose second change the guard reads: a
#: thousand times the double's round-off, so that round-off in the second change reads as
#: at most a thousandth of the limit
_CONTRACTION_NOISE_FLOOR = 1e3 * 2.220446049250313e-16


class Status(enum.IntEnum):
    """Outcome of :func:`advance`."""

    OK = 0
    NOT_CONVERGED = 1
    DIVERGED = 2
    #: the step asked for wind outside the record (the record is too short or starts late)
    WIND_OUT_OF_RECORD = 3
    #: the unilateral contact problem of a vehicle found no consistent set of lifted wheels
    CONTACT_NOT_SOLVED = 4
    #: the staggered coupling measured a fixed point contracting too weakly for one pass a step
    COUPLING_TOO_STIFF = 5


# ---------------------------------------------------------------------------------------
# Per-vehicle records: one row each. A new record is a row here plus the kernel lines (in
# accept_vehicles) or Python lines (CoupledRun.advance) that compute it.
# ---------------------------------------------------------------------------------------
class VehicleRecord(NamedTuple):
    """One per-vehicle record, reduced over the vehicle's time on the deck."""

    name: str
    #: value before the vehicle is first on the deck
    initial: float
    #: column in the ``vehicle_summary`` table ("": kept for a derived column, not written)
    column: str
    unit: str
    description: str
    #: the output is the record times the structural step (a count of steps -> seconds)
    times_dt: bool = False


VEHICLE_RECORDS = (
    VehicleRecord("t_enter", np.nan, "t_enter", "s", "first time the vehicle's model was on the deck"),
    VehicleRecord("t_exit", np.nan, "t_exit", "s", "last time the vehicle's model was on the deck"),
    VehicleRecord("acc_peak_bounce", 0.0, "peak_acc_bounce", "m/s^2", "largest |bounce acceleration| of the body"),
    VehicleRecord("acc_peak_pitch", 0.0, "peak_acc_pitch", "rad/s^2", "largest |pitch acceleration| of the body"),
    VehicleRecord("acc_peak_roll", 0.0, "peak_acc_roll", "rad/s^2", "largest |roll acceleration| of the body"),
    VehicleRecord(
        "contact_ratio_min",
        np.inf,
        "min_contact_force_ratio",
        "1",
        "smallest tyre force over its static value, any wheel",
    ),
    VehicleRecord(
        "lift_off_steps",
        0.0,
        "lift_off_s",
        "s",
        "time with at least one wheel off the road (unilateral contact) or its tyre in tension (bilateral)",
        times_dt=True,
    ),
    VehicleRecord("steps_on_deck", 0.0, "time_on_deck_s", "s", "time with the model on the deck", times_dt=True),
    VehicleRecord("speed_sum", 0.0, "", "m/s", "sum of the speed over the steps on the deck (for the mean speed)"),
    VehicleRecord(
        "t_contact_min", np.nan, "t_min_contact_force_ratio", "s", "when the smallest tyre force ratio occurred"
    ),
    VehicleRecord("x_contact_min", np.nan, "x_min_contact_force_ratio", "m", "front bumper x then"),
    VehicleRecord(
        "ltr_max", 0.0, "ltr_max", "1", "largest |load-transfer ratio| of any axle (1: its windward wheel off)"
    ),
    VehicleRecord("t_ltr_max", np.nan, "t_ltr_max", "s", "when it occurred"),
    VehicleRecord("x_ltr_max", np.nan, "x_ltr_max", "m", "front bumper x then"),
    VehicleRecord("ltr_vehicle_max", 0.0, "ltr_vehicle_max", "1", "largest |load-transfer ratio| of the whole vehicle"),
    VehicleRecord(
        "t_overturn", np.nan, "t_overturn", "s", "first time the whole vehicle's |LTR| reached 1 (overturning)"
    ),
    VehicleRecord(
        "ltr_unit1_max",
        0.0,
        "ltr_unit1_max",
        "1",
        "largest |load-transfer ratio| of the first unit's axles together (the tractor; a one-body vehicle's all)",
    ),
    VehicleRecord(
        "ltr_unit2_max",
        0.0,
        "ltr_unit2_max",
        "1",
        "largest |load-transfer ratio| of the semitrailer's axles together (NaN for a one-body vehicle)",
    ),
    VehicleRecord(
        "t_unit1_over",
        np.nan,
        "t_unit1_over",
        "s",
        "first time the first unit's |LTR| reached 1: its windward wheels all off",
    ),
    VehicleRecord(
        "t_unit2_over",
        np.nan,
        "t_unit2_over",
        "s",
        "first time the semitrailer's |LTR| reached 1: its windward wheels all off",
    ),
    VehicleRecord(
        "t_unit1_tip",
        np.nan,
        "t_unit1_tip",
        "s",
        "first time the first unit, free in roll, tipped: windward wheels all off and lifted by unit_tip_lift",
    ),
    VehicleRecord(
        "t_unit2_tip",
        np.nan,
        "t_unit2_tip",
        "s",
        "first time the semitrailer, free in roll, tipped: windward wheels all off and lifted by unit_tip_lift",
    ),
    VehicleRecord("ssi_max", 0.0, "side_slip_index_max", "1", "largest side force over the available friction force"),
    VehicleRecord("t_ssi_max", np.nan, "t_side_slip_index_max", "s", "when it occurred"),
    VehicleRecord("x_ssi_max", np.nan, "x_side_slip_index_max", "m", "front bumper x then"),
    VehicleRecord(
        "v_rel_max", 0.0, "relative_wind_max", "m/s", "largest relative wind speed (vehicle aerodynamics on)"
    ),
    VehicleRecord("awz_sq_sum", 0.0, "", "m^2/s^4", "sum of the Wk-weighted vertical seat acceleration squared"),
    VehicleRecord("awz_4_sum", 0.0, "", "m^4/s^8", "sum of its fourth power"),
    VehicleRecord("awy_sq_sum", 0.0, "", "m^2/s^4", "sum of the Wd-weighted lateral seat acceleration squared"),
    VehicleRecord("awy_4_sum", 0.0, "", "m^4/s^8", "sum of its fourth power"),
)
#: column index of each record in the pool's ``records`` array (compile-time constants)
(
    R_T_ENTER,
    R_T_EXIT,
    R_ACC_BOUNCE,
    R_ACC_PITCH,
    R_ACC_ROLL,
    R_CONTACT_MIN,
    R_LIFT_STEPS,
    R_STEPS_ON_DECK,
    R_SPEED_SUM,
    R_T_CONTACT_MIN,
    R_X_CONTACT_MIN,
    R_LTR_MAX,
    R_T_LTR_MAX,
    R_X_LTR_MAX,
    R_LTR_VEHICLE_MAX,
    R_T_OVERTURN,
    R_LTR_UNIT1_MAX,
    R_LTR_UNIT2_MAX,
    R_T_UNIT1_OVER,
    R_T_UNIT2_OVER,
    R_T_UNIT1_TIP,
    R_T_UNIT2_TIP,
    R_SSI_MAX,
    R_T_SSI_MAX,
    R_X_SSI_MAX,
    R_V_REL_MAX,
    R_AWZ_SQ,
    R_AWZ_4,
    R_AWY_SQ,
    R_AWY_4,
) = range(len(VEHICLE_RECORDS))


class WheelRecord(NamedTuple):
    """One per-wheel record, reduced over the steps its vehicle's model is on the deck."""

    name: str
    initial: float
    unit: str
    description: str


WHEEL_RECORDS = (
    WheelRecord("steps", 0.0, "1", "structural steps on the deck"),
    WheelRecord("load_dev_sum", 0.0, "N", "sum of (tyre force - static force) over those steps"),
    WheelRecord("load_dev_sq_sum", 0.0, "N^2", "sum of (tyre force - static force)^2 over those steps"),
    WheelRecord("load_ratio_min", np.inf, "1", "smallest tyre force over its static value"),
    WheelRecord("lift_offs", 0.0, "1", "lift-offs (unilateral) or entries into tension (bilateral) on the deck"),
    WheelRecord("lift_off_steps", 0.0, "1", "steps off the road (unilateral) or in tension (bilateral)"),
    WheelRecord("gap_max", 0.0, "m", "largest height of the wheel above its unstretched-tyre contact with the road"),
)
#: index of each record in the pool's ``wheel_records`` array (compile-time constants)
(
    W_STEPS,
    W_DEV_SUM,
    W_DEV_SQ_SUM,
    W_RATIO_MIN,
    W_LIFT_OFFS,
    W_LIFT_STEPS,
    W_GAP_MAX,
) = range(len(WHEEL_RECORDS))
#: the body DOFs whose peak accelerations are recorded (bounce, pitch, roll of the first body)
ACC_DOFS = (0, 1, 2)


# ---------------------------------------------------------------------------------------
# Input bundles
# ---------------------------------------------------------------------------------------
class Projection(NamedTuple):
    """Three deck fields at a set of points, each from its own compressed shape matrix.

    Field k's shapes are stored as (points, len(modes_k)) and transposed; ``modes_k``
    lists the modes with content in that field (the others are skipped). At the wind
    points the fields are (h, p, alpha); at the stations (h, h', alpha).
    """

    a: np.ndarray
    aT: np.ndarray
    modes_a: np.ndarray
    b: np.ndarray
    bT: np.ndarray
    modes_b: np.ndarray
    c: np.ndarray
    cT: np.ndarray
    modes_c: np.ndarray


class Numerics(NamedTuple):
    """Step sizes and the fixed point's stopping rule (or the staggered coupling's one pass)."""

    n_sub: int  # structural steps per traffic step
    dt: float  # structural step [s]
    dt_traffic: float  # traffic step [s]
    tolerance: float  # relative error of the fixed point at which a step is accepted
    max_iterations: int  # fixed-point passes before a step is declared not converged
    q_limit: float  # |q| beyond which the response counts as diverged
    unilateral: bool  # tyres cannot pull (a wheel leaves the road instead)
    vehicle_aero: bool  # aerodynamic loads on the vehicles from the relative wind
    staggered: bool  # one pass a step but the first of each traffic step (solver.coupling = "staggered")
    staggered_max_contraction: float  # the largest contraction the staggered coupling accepts


class Bridge(NamedTuple):
    """The modal model (modal mass 1) and its shapes where the kernel reads the deck
    (read-only for a run)."""

    omega: np.ndarray  # [rad/s]
    zeta: np.ndarray  # [-]
    xs: np.ndarray  # station positions [m]
    stations: Projection  # (h, h', alpha) at the stations
    envelope: Projection  # (h, p, alpha) at the envelope grid (transposed parts used)


class BridgeState(NamedTuple):
    """The modal state (q in sqrt(kg) m), carried from step to step and updated in place;
    with the unsteady deck model (``Wind.unsteady``) its aerodynamic states too ((0, modes)
    arrays without it)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    lag: np.ndarray  # (lags, modes) r_l: the rational approximation's lag states [sqrt(kg) m]
    adm: np.ndarray  # (filter states, modes) y_p: the admittance filter's states [N/sqrt(kg)]
    adm_input: np.ndarray  # (modes,) the filter's input at the state's time [N/sqrt(kg)]
    adm_started: np.ndarray  # (1,) int64: the filter's states are set (0: at rest on the first substep's input;
    #   a whole record's run sets them stationary before its first step, coupling.CoupledRun._stationary_filter)


class Wind(NamedTuple):
    """Parameters of the deck's aerodynamic forces at the wind points (read-only for a run)."""

    mode: int  # AeroMode
    linearised: bool
    U: float  # mean wind speed [m/s]
    dt: float  # record sample interval [s]
    t0: float  # structural time of the record's first sample [s]
    points: Projection  # (h, p, alpha) at the wind points
    weights: np.ndarray  # trapezoid weights of the wind points [m]
    rho: float  # air density [kg/m^3]
    B: float  # deck width [m]
    offsets: np.ndarray  # reference points of drag, lift, moment [fractions of B]
    static_angle: float  # [rad]
    grid: np.ndarray  # coefficient table angles [rad]
    cd: np.ndarray
    cl: np.ndarray
    cm: np.ndarray
    c0: np.ndarray  # (C_D, C_L, C_M) at the static angle (linearised forces)
    c1: np.ndarray  # their slopes [1/rad]
    D0: np.ndarray  # still-deck forces (motion-only mode)
    L0: np.ndarray
    M0: np.ndarray
    # traffic in the deck's wind (bridgesim.traffic.traffic_aero): per side (windward, leeward)
    traffic: bool  # the deck's coefficients change with the vehicles on it
    dcd: np.ndarray  # (2, angles) increments per unit occupancy on the coefficient grid
    dcl: np.ndarray
    dcm: np.ndarray
    dc0: np.ndarray  # (2, 3) increments at the static angle (linearised forces)
    dc1: np.ndarray  # (2, 3) their slopes [1/rad]
    # the multi-rate step (solver.deck_aero_step = "multirate"): the still deck's forces at
    # the record's samples, the motion's part linearised about the mean state q_ref
    multirate: bool
    q_ref: np.ndarray  # (modes,) the deck in its static equilibrium under the mean wind
    alpha_ref: np.ndarray  # (points,) its twist at the wind points [rad]
    C_q: np.ndarray  # (modes, modes) modal aerodynamic damping [1/s]: Q += C_q q'
    K_q: np.ndarray  # (modes, modes) modal aerodynamic stiffness [1/s^2]: Q += K_q (q - q_ref)
    J_mean: np.ndarray  # (3, 4, points) the forces' motion derivatives in the mean wind
    #   (bridgesim.bridge.aero.motion_jacobian's, points last; C_q and K_q are their projection)
    J_traffic: np.ndarray  # (2, 3, 4, points) each side's increments' per unit occupancy
    turbulent_jacobian: bool  # the turbulence's change of the derivatives is kept (non-linear forces, turbulence)
    second_order: bool  # the second-order terms in the motion are kept (non-linear forces)
    c_ref: np.ndarray  # (2, 3, points) (C_D, C_L, C_M) and their slopes at the mean state's angles
    # the unsteady deck model (aero.model = "unsteady", bridgesim.bridge.unsteady; multi-rate
    # step only): C_q and K_q then hold the self-excited C_se and K_se, and the still deck's
    # loads are the mean loads plus the linear buffeting loads
    unsteady: bool
    Q_mean: np.ndarray  # (modes,) Omega^2 q_ref: the mean wind's loads at the mean state
    M_se: np.ndarray  # (modes, modes) self-excited mass [-]: Q += M_se q''
    R_lag: np.ndarray  # (lags, modes, modes) [1/s^2]: Q += R_l r_l
    lag_rate: np.ndarray  # (lags,) beta_l [1/s]: r_l' = q' - beta_l r_l
    G_direct: np.ndarray  # (2, modes, points) buffeting loads per unit u, w passed directly
    G_filtered: np.ndarray  # (2, modes, points) those through the admittance (lift, moment)
    adm_direct: float  # a_0 [-]
    adm_gain: np.ndarray  # (filter states,) a_p [-]
    adm_rate: np.ndarray  # (filter states,) d_p U / B [1/s]
    # the staggered coupling's direct solve of the deck with its linear aeroelastic terms
    # (multi-rate step; :func:`_direct_deck_rhs`, :func:`_modal_solve`)
    S_inv: np.ndarray  # (modes, modes) the inverse of the step's modal matrix S [s^2] (zeros: not used)


class WindInputs(NamedTuple):
    """What the caller sets between calls at the wind points: the window of the turbulence
    record held (replaced when a segmented record slides on) and the deck's occupancy by
    traffic (rewritten every traffic step); read-only in the kernel."""

    u: np.ndarray  # along-wind turbulence (points, samples) [m/s]
    v: np.ndarray  # along-span turbulence (points, samples) [m/s]; (2, 2) zeros without vehicle aerodynamics
    w: np.ndarray  # vertical turbulence (points, samples) [m/s]
    first_sample: int  # index in the record of these arrays' first sample (a window of a segmented record; else 0)
    occupancy: np.ndarray  # (2, points) [-] per side (windward, leeward), traffic in the deck's wind


class Vehicles(NamedTuple):
    """Parameters of the vehicle pool (struct of arrays, one row a slot): a slot's row is
    written by the caller when a vehicle enters it and read-only while it is in the model."""

    ndof: np.ndarray
    nw: np.ndarray
    PT: np.ndarray
    RT: np.ndarray
    cg: np.ndarray
    AwT: np.ndarray
    Zw: np.ndarray
    wdof: np.ndarray
    behind: np.ndarray  # wheel distance behind the front bumper [m]
    left: np.ndarray  # wheel offset left of the centreline [m]
    kt: np.ndarray  # tyre stiffness [N/m]
    ct: np.ndarray  # tyre damping [N s/m]
    fstat: np.ndarray  # static tyre forces on a flat road [N]
    wunit: np.ndarray  # unit of each wheel: 0 the first body (tractor), 1 the semitrailer
    units_free: np.ndarray  # the units are free in roll at the fifth wheel (each tips on its own axles)
    unit_tip_lift: np.ndarray  # lift of a free unit's windward wheels at which it has tipped [m]
    dsign: np.ndarray  # +1 eastbound, -1 westbound
    aero_class: np.ndarray  # row of the coefficient tables
    aero_area: np.ndarray  # reference (side) area [m^2]
    aero_height: np.ndarray  # reference height of the moments [m]
    aero_cp: np.ndarray  # centre of pressure behind the front bumper [m]
    aero_AG: np.ndarray  # A^-1 G by column: lift, roll moment, pitch moment[, side force], (slots, 4 * NDOF_MAX)
    aero_kingpin: np.ndarray  # the fourth column is there: the kingpin's side force at the fifth wheel's height
    seat: np.ndarray  # driver's seat: forward of body 0's centre of mass, left, above the road [m]


class VehicleInputs(NamedTuple):
    """What the caller sets every traffic step in the pool: which slots are in the model
    and the traffic frames at the step's start and end; read-only in the kernel."""

    active: np.ndarray
    x0: np.ndarray  # front bumper at the start / end of the traffic step [m]
    v0: np.ndarray  # signed speed along x at the start / end [m/s]
    x1: np.ndarray
    v1: np.ndarray
    y0: np.ndarray  # lateral position at the start / end [m]
    y1: np.ndarray


class VehicleState(NamedTuple):
    """The pool's state, carried from step to step and updated in place by the kernel
    (the caller initialises a slot's row when a vehicle enters and reads the records)."""

    u: np.ndarray
    ud: np.ndarray
    ua: np.ndarray
    force_only: np.ndarray  # carried as its static loads (moving forces; or overturned, unilateral contact)
    lifted: np.ndarray  # (slots, wheels) off the road (or in tension) in the last accepted step
    seat_filter: np.ndarray  # states of the Wk and Wd sections, (slots, 4 * N_SECTIONS)
    fc_last: np.ndarray  # tyre forces of the last accepted step [N]
    on_deck: np.ndarray  # any wheel on the deck in the last accepted step
    records: np.ndarray  # (slots, len(VEHICLE_RECORDS))
    wheel_records: np.ndarray  # (slots, wheels, len(WHEEL_RECORDS))


class Comfort(NamedTuple):
    """ISO 2631-1 weightings as digital second-order sections (bridgesim.vehicles.comfort)."""

    sos_k: np.ndarray  # (sections, 6): b0, b1, b2, 1, a1, a2 of Wk (vertical)
    sos_d: np.ndarray  # of Wd (lateral)
    gravity: float  # [m/s^2]
    road_height: float  # road surface above the deck's reference point [m] (its sway as the deck twists)


class VehicleAero(NamedTuple):
    """Coefficient tables and constants of the vehicles' aerodynamic loads."""

    yaw: np.ndarray  # table angles [rad], 0 to pi/2
    tables: np.ndarray  # (classes, 4, angles): C_S, C_L, C_R, C_P
    rho: float  # air density [kg/m^3]
    lane_windward: float  # load factor in the windward lanes (y < 0)
    lane_leeward: float
    road_height: float  # road surface above the deck's reference point [m]
    mu: float  # tyre-road friction coefficient [-]
    wx0: float  # first wind point [m]
    wdx: float  # wind point spacing [m] (regular)


class Road(NamedTuple):
    """The road profiles under the wheels (roughness only; the deck adds its motion)."""

    x0: float  # first sample [m]
    dx: float  # sample spacing [m]
    y_lines: np.ndarray  # lateral positions of the profile lines [m]
    height: np.ndarray  # (lines, samples) [m]
    slope: np.ndarray  # d height / dx [-]
    deck_length: float  # [m]; wheels outside [0, deck_length] are off the deck


class Envelopes(NamedTuple):
    """Running extremes of h [m], p [m] and alpha [rad] at the envelope grid (state,
    updated in place; the grid's shapes are :attr:`Bridge.envelope`)."""

    lo: np.ndarray  # (3, grid) running minima
    hi: np.ndarray  # (3, grid) running maxima


class Scratch(NamedTuple):
    """Work arrays of one call that do not depend on the vehicle pool."""

    q_new: np.ndarray
    rhs_b: np.ndarray
    kb: np.ndarray
    Q: np.ndarray
    Q_acc: np.ndarray
    env_acc: np.ndarray
    # wind points: trial state, start-of-step state and rate, turbulence, forces
    hw: np.ndarray
    pw: np.ndarray
    aw: np.ndarray
    hw0: np.ndarray
    pw0: np.ndarray
    aw0: np.ndarray
    hdw0: np.ndarray
    pdw0: np.ndarray
    adw0: np.ndarray
    hdw: np.ndarray
    pdw: np.ndarray
    adw: np.ndarray
    uw: np.ndarray
    ww: np.ndarray
    D: np.ndarray
    L: np.ndarray
    M: np.ndarray
    # stations: trial state, start-of-step state and rate, lumped tyre loads
    H: np.ndarray
    G: np.ndarray
    A: np.ndarray
    H0: np.ndarray
    G0: np.ndarray
    A0: np.ndarray
    Hd0: np.ndarray
    Gd0: np.ndarray
    Ad0: np.ndarray
    FH: np.ndarray
    FG: np.ndarray
    FA: np.ndarray
    basis: np.ndarray
    r_w: np.ndarray
    rd_w: np.ndarray
    va: np.ndarray
    vc: np.ndarray
    # the unilateral contact problem of one vehicle (bridgesim.solver.kernel._release_lifted_wheels)
    lcp_m: np.ndarray  # I - S Zw, row-major (wheels x wheels)
    lcp_a: np.ndarray  # the reduced system being solved
    lcp_f0: np.ndarray  # tyre forces with every wheel in contact
    lcp_c: np.ndarray  # releasing forces
    lcp_rhs: np.ndarray
    lcp_f: np.ndarray  # forces of the current set
    lcp_set: np.ndarray  # wheels off the road (bool)
    lcp_idx: np.ndarray  # their indices
    # vehicle aerodynamics: along-span turbulence, vehicles' lateral loads at the wind points
    vw: np.ndarray
    Dv: np.ndarray
    Mv: np.ndarray
    pddw: np.ndarray  # lateral deck acceleration at the wind points, start of step (comfort)
    addw: np.ndarray  # twist acceleration at the wind points, start of step (comfort)
    # the relative flow at the wind points of the pass (bridgesim.bridge.aero.inflow_state): table
    # interval (kept between passes as the next search's first guess), fraction in it,
    # 1/2 rho U_r^2 B, cos and sin of the inflow angle
    lo_w: np.ndarray
    t_w: np.ndarray
    qB_w: np.ndarray
    cphi_w: np.ndarray
    sphi_w: np.ndarray
    # traffic in the deck's wind: one side's increment forces at the wind points
    tD: np.ndarray
    tL: np.ndarray
    tM: np.ndarray
    # the multi-rate step's fixed-point passes: the trial state's rate and its change from q_ref
    qd_new: np.ndarray
    dq: np.ndarray
    # (1,): the contraction the staggered coupling's guard read where it stopped the run
    guard_contraction: np.ndarray


class DeckStepScratch(NamedTuple):
    """Work arrays of the multi-rate deck step (:func:`multirate_still_loads`,
    :func:`multirate_explicit_loads`): its own, and the wind points' work arrays of
    :class:`Scratch` (the same arrays: :func:`deck_step_scratch`), under the same names so
    that the deck's force steps serve both."""

    # the still deck's modal loads at two record samples (their indices in the record, -1
    # none; kept between calls: recomputing gives the same numbers), interpolated to the
    # substep; the substep's explicit loads
    Qs: np.ndarray  # (2, modes) with the call's occupancy (traffic in the deck's wind)
    Qs_bare: np.ndarray  # (2, modes) the bare deck's
    F_traffic: np.ndarray  # (2, 2, 3, points) each side's increment forces D, L, M per unit occupancy
    combined: np.ndarray  # (2,) int64: Qs[b] holds this call's occupancy
    Js: np.ndarray  # (2, 3, 4, points) the turbulence's change of the motion derivatives there
    J_point: np.ndarray  # (points, 3, 4) motion_jacobian's output, before it is laid out as Js
    F_ext: np.ndarray  # (3, points) the explicit forces D, L, M at the wind points
    qs_index: np.ndarray  # (2,) int64
    Q_still: np.ndarray
    Q_explicit: np.ndarray  # turbulence x motion, second order, traffic, vehicles' side forces
    q_ext: np.ndarray  # the state extrapolated to the substep's end (explicit terms)
    qd_ext: np.ndarray
    # the unsteady deck model: the kept samples' buffeting loads passed directly (with the
    # mean loads) and through the admittance; the substep's inputs and its trial states
    Qd_s: np.ndarray  # (2, modes)
    Qf_s: np.ndarray  # (2, modes)
    x_direct: np.ndarray  # (modes,)
    x_filtered: np.ndarray  # (modes,) the admittance's input at the substep's end
    adm_new: np.ndarray  # (filter states, modes)
    lag_new: np.ndarray  # (lags, modes)
    qdd_new: np.ndarray  # (modes,)
    # the staggered coupling's direct deck solve: the substep's right-hand side
    rhs_direct: np.ndarray  # (modes,)
    # shared with Scratch
    uw: np.ndarray
    ww: np.ndarray
    hdw: np.ndarray
    pdw: np.ndarray
    adw: np.ndarray
    aw: np.ndarray
    D: np.ndarray
    L: np.ndarray
    M: np.ndarray
    lo_w: np.ndarray
    t_w: np.ndarray
    qB_w: np.ndarray
    cphi_w: np.ndarray
    sphi_w: np.ndarray
    tD: np.ndarray
    tL: np.ndarray
    tM: np.ndarray
    Q_acc: np.ndarray
    Dv: np.ndarray
    Mv: np.ndarray


class WheelScratch(NamedTuple):
    """Work arrays sized by the vehicle pool (rebuilt when it grows)."""

    upred: np.ndarray  # vehicle state without this step's tyre forces
    fc: np.ndarray  # trial tyre forces
    gw: np.ndarray  # tyre inputs k_t r + c_t r'
    w0: np.ndarray  # predicted wheel displacements
    wz0: np.ndarray  # deck height under each wheel at the start of the step
    wzd0: np.ndarray  # and its rate
    vel: np.ndarray  # signed speed at the substep
    on_deck: np.ndarray
    wk: np.ndarray  # element of each wheel
    wb: np.ndarray  # its station-field weights (height 0:6, slope 6:11)
    wr0: np.ndarray  # roughness height under each wheel
    ws0: np.ndarray  # roughness slope
    wline: np.ndarray  # road line hint
    road: np.ndarray  # (slots, substeps, wheels, 2): roughness height and slope of this traffic step (_road_sweep)
    wr: np.ndarray  # road height under each wheel (roughness + deck) of the last pass
    lift: np.ndarray  # wheel off the road in the last pass (unilateral contact)
    xf: np.ndarray  # front bumper at the substep [m]
    yv: np.ndarray  # lateral position at the substep [m]
    fy: np.ndarray  # aerodynamic side force on the vehicle along +y [N]
    vrel: np.ndarray  # relative wind speed [m/s]
    psi: np.ndarray  # yaw angle of the relative wind [rad]


def projection(shapes) -> Projection:
    """Compress three (points, modes) shape matrices into a :class:`Projection`."""
    parts = []
    for arr in shapes:
        modes = np.flatnonzero(np.any(arr != 0, axis=0)).astype(np.int64)
        sub = arr[:, modes]
        parts += [np.ascontiguousarray(sub), np.ascontiguousarray(sub.T), modes]
    return Projection(*parts)


def scratch(n_modes: int, n_wind: int, n_stations: int, n_grid: int) -> Scratch:
    """Work arrays for ``n_modes`` modes, ``n_wind`` wind points, ``n_stations`` stations and
    ``n_grid`` envelope points."""
    e = np.empty
    return Scratch(
        q_new=e(n_modes),
        rhs_b=e(n_modes),
        kb=e(n_modes),
        Q=e(n_modes),
        Q_acc=e(max(n_modes, 1)),
        env_acc=e(n_grid),
        **{
            name: e(n_wind)
            for name in (
                "hw",
                "pw",
                "aw",
                "hw0",
                "pw0",
                "aw0",
                "hdw0",
                "pdw0",
                "adw0",
                "hdw",
                "pdw",
                "adw",
                "uw",
                "ww",
                "D",
                "L",
                "M",
            )
        },
        **{name: e(n_stations) for name in ("H", "G", "A", "H0", "G0", "A0", "Hd0", "Gd0", "Ad0", "FH", "FG", "FA")},
        basis=e(11),
        r_w=e(NWHEEL_MAX),
        rd_w=e(NWHEEL_MAX),
        va=e(NDOF_MAX),
        vc=e(NDOF_MAX),
        lcp_m=e(NWHEEL_MAX * NWHEEL_MAX),
        lcp_a=e(NWHEEL_MAX * NWHEEL_MAX),
        lcp_f0=e(NWHEEL_MAX),
        lcp_c=e(NWHEEL_MAX),
        lcp_rhs=e(NWHEEL_MAX),
        lcp_f=e(NWHEEL_MAX),
        lcp_set=np.zeros(NWHEEL_MAX, dtype=np.bool_),
        lcp_idx=np.zeros(NWHEEL_MAX, dtype=np.int64),
        vw=np.zeros(n_wind),
        Dv=np.zeros(n_wind),
        Mv=np.zeros(n_wind),
        pddw=np.zeros(n_wind),
        addw=np.zeros(n_wind),
        lo_w=np.zeros(n_wind, dtype=np.int64),
        t_w=np.zeros(n_wind),
        qB_w=np.zeros(n_wind),
        cphi_w=np.zeros(n_wind),
        sphi_w=np.zeros(n_wind),
        tD=np.zeros(n_wind),
        tL=np.zeros(n_wind),
        tM=np.zeros(n_wind),
        qd_new=np.zeros(n_modes),
        dq=np.zeros(n_modes),
        guard_contraction=np.zeros(1),
    )


def deck_step_scratch(sc: Scratch, multirate: bool, n_lags: int = 0, n_filter: int = 0) -> DeckStepScratch:
    """The multi-rate step's work arrays beside ``sc`` (sharing its wind-point arrays);
    without the multi-rate step its own arrays are placeholders; ``n_lags`` and
    ``n_filter``: the unsteady deck model's lag and admittance states (0 without it)."""
    n_modes, n_wind = sc.Q.size, sc.uw.size if multirate else 2
    shared = {name: getattr(sc, name) for name in DeckStepScratch._fields if name in Scratch._fields}
    return DeckStepScratch(
        Qs=np.zeros((2, n_modes)),
        Qs_bare=np.zeros((2, n_modes)),
        F_traffic=np.zeros((2, 2, 3, n_wind)),
        combined=np.zeros(2, dtype=np.int64),
        Js=np.zeros((2, 3, 4, n_wind)),
        J_point=np.zeros((n_wind, 3, 4)),
        F_ext=np.zeros((3, n_wind)),
        qs_index=np.full(2, -1, dtype=np.int64),
        Q_still=np.zeros(n_modes),
        Q_explicit=np.zeros(n_modes),
        q_ext=np.zeros(n_modes),
        qd_ext=np.zeros(n_modes),
        Qd_s=np.zeros((2, n_modes)),
        Qf_s=np.zeros((2, n_modes)),
        x_direct=np.zeros(n_modes),
        x_filtered=np.zeros(n_modes),
        adm_new=np.zeros((n_filter, n_modes)),
        lag_new=np.zeros((n_lags, n_modes)),
        qdd_new=np.zeros(n_modes),
        rhs_direct=np.zeros(n_modes),
        **shared,
    )


def wheel_scratch(capacity: int, n_sub: int) -> WheelScratch:
    """Per-wheel work arrays for a vehicle pool of ``capacity`` slots and traffic steps of
    ``n_sub`` structural steps (zeros)."""
    shape = (capacity, NWHEEL_MAX)
    return WheelScratch(
        upred=np.zeros((capacity, NDOF_MAX)),
        fc=np.zeros(shape),
        gw=np.zeros(shape),
        w0=np.zeros(shape),
        wz0=np.zeros(shape),
        wzd0=np.zeros(shape),
        vel=np.zeros(capacity),
        on_deck=np.zeros(capacity, dtype=np.bool_),
        wk=np.zeros(shape, dtype=np.int64),
        wb=np.zeros(shape + (11,)),
        wr0=np.zeros(shape),
        ws0=np.zeros(shape),
        wline=np.zeros(shape, dtype=np.int64),
        road=np.zeros((capacity, n_sub, NWHEEL_MAX, 2)),
        wr=np.zeros(shape),
        lift=np.zeros(shape, dtype=np.bool_),
        xf=np.zeros(capacity),
        yv=np.zeros(capacity),
        fy=np.zeros(capacity),
        vrel=np.zeros(capacity),
        psi=np.zeros(capacity),
    )


# ---------------------------------------------------------------------------------------
# Shape functions
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _hermite4(xi, length):
    """Cubic Hermite shape functions of an element and their x-derivatives."""
    xi2 = xi * xi
    xi3 = xi2 * xi
    n0 = 1.0 - 3.0 * xi2 + 2.0 * xi3
    n1 = (xi - 2.0 * xi2 + xi3) * length
    n2 = 3.0 * xi2 - 2.0 * xi3
    n3 = (xi3 - xi2) * length
    d0 = (-6.0 * xi + 6.0 * xi2) / length
    d1 = 1.0 - 4.0 * xi + 3.0 * xi2
    d2 = (6.0 * xi - 6.0 * xi2) / length
    d3 = 3.0 * xi2 - 2.0 * xi
    return n0, n1, n2, n3, d0, d1, d2, d3


@numba.njit(cache=True, inline="always")
def element_basis(x, xs, basis):
    """Element k of the stations holding x and the weights of its end values, in place.

    ``basis`` gets the cubic Hermite weights of (h_k, h'_k, h_k+1, h'_k+1) for the deck
    height (0:4) and for its x-slope (4:8), the linear weights of (alpha_k, alpha_k+1)
    (8:10) and 1/length (10). Off the stations every weight is zero: the deck does not
    move there. Returns (k, on_stations).
    """
    if x < xs[0] or x > xs[-1]:
        for c in range(basis.size):
            basis[c] = 0.0
        return 0, False
    k = np.searchsorted(xs, x, side="right") - 1
    if k > xs.size - 2:
        k = xs.size - 2
    if k < 0:
        k = 0
    length = xs[k + 1] - xs[k]
    xi = (x - xs[k]) / length
    n0, n1, n2, n3, d0, d1, d2, d3 = _hermite4(xi, length)
    basis[0], basis[1], basis[2], basis[3] = n0, n1, n2, n3
    basis[4], basis[5], basis[6], basis[7] = d0, d1, d2, d3
    basis[8], basis[9], basis[10] = 1.0 - xi, xi, 1.0 / length
    return k, True


@numba.njit(cache=True)
def axle_shapes(x, xs, h, dh, a, hv, hd, av, ad):
    """Vertical and torsional station shapes (and x-slopes) at x, for the modes whose columns
    h, dh, a hold; both wheels of an axle share them. Returns whether x is on the stations."""
    basis = np.empty(11)
    k, on = element_basis(x, xs, basis)
    n0, n1, n2, n3 = basis[0], basis[1], basis[2], basis[3]
    d0, d1, d2, d3 = basis[4], basis[5], basis[6], basis[7]
    e0, e1, inv = basis[8], basis[9], basis[10]
    h0, h1, g0, g1, a0, a1 = h[k], h[k + 1], dh[k], dh[k + 1], a[k], a[k + 1]
    for jj in range(h.shape[1]):
        hv[jj] = n0 * h0[jj] + n1 * g0[jj] + n2 * h1[jj] + n3 * g1[jj]
        hd[jj] = d0 * h0[jj] + d1 * g0[jj] + d2 * h1[jj] + d3 * g1[jj]
        av[jj] = e0 * a0[jj] + e1 * a1[jj]
        ad[jj] = (a1[jj] - a0[jj]) * inv
    return on


@numba.njit(cache=True)
def wheel_shapes(x, y, xs, h, dh, a, modes, phi, dphi):
    """Deck vertical shape Phi = phi_h - y phi_alpha and its x-slope at (x, y), in place.

    ``h, dh, a`` are the station shapes of the modes listed in ``modes`` only (those with
    vertical or torsional content); the other entries of ``phi`` stay zero. Outside the
    stations the deck does not move. Returns whether (x, y) is on the stations' extent.
    """
    nv = modes.size
    hv, hd, av, ad = np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv)
    on = axle_shapes(x, xs, h, dh, a, hv, hd, av, ad)
    for j in range(phi.size):
        phi[j] = 0.0
        dphi[j] = 0.0
    for jj in range(nv):
        phi[modes[jj]] = hv[jj] - y * av[jj]
        dphi[modes[jj]] = hd[jj] - y * ad[jj]
    return on


@numba.njit(cache=True, inline="always")
def _wheel_weights(basis, y, wb):
    """Weights of the station fields (h, h', alpha) giving the deck height under a wheel at
    lateral offset y and its x-slope: Phi = phi_h - y phi_alpha (wb[0:6] height, wb[6:11] slope)."""
    wb[0], wb[1], wb[2], wb[3] = basis[0], basis[1], basis[2], basis[3]
    wb[4], wb[5] = -y * basis[8], -y * basis[9]
    wb[6], wb[7], wb[8], wb[9] = basis[4], basis[5], basis[6], basis[7]
    wb[10] = -y * basis[10]


@numba.njit(cache=True, inline="always")
def _deck_height(k, wb, H, G, A):
    return wb[0] * H[k] + wb[1] * G[k] + wb[2] * H[k + 1] + wb[3] * G[k + 1] + wb[4] * A[k] + wb[5] * A[k + 1]


@numba.njit(cache=True, inline="always")
def _deck_slope(k, wb, H, G, A):
    return wb[6] * H[k] + wb[7] * G[k] + wb[8] * H[k + 1] + wb[9] * G[k + 1] + wb[10] * (A[k + 1] - A[k])


# The three loops below run with the point (or grid) index innermost over contiguous
# memory and without a reduction in that loop, so LLVM vectorises them while every sum is
# still formed in the same order as a plain dot product (results do not depend on the SIMD
# width of the machine).
@numba.njit(cache=True, inline="always")
def _project(WT, modes, q, out):
    """out = W q[modes] for a compressed shape matrix stored transposed, WT (len(modes), points)."""
    for k in range(out.size):
        out[k] = 0.0
    for jj in range(modes.size):
        qj = q[modes[jj]]
        row = WT[jj]
        for k in range(out.size):
            out[k] += row[k] * qj


@numba.njit(cache=True, inline="always")
def _accumulate(W, modes, f, Q, acc):
    """Q[modes] += W^T f, for W (points, len(modes)); ``acc`` is scratch of at least len(modes)."""
    nm = modes.size
    for jj in range(nm):
        acc[jj] = 0.0
    for k in range(W.shape[0]):
        fk = f[k]
        row = W[k]
        for jj in range(nm):
            acc[jj] += row[jj] * fk
    for jj in range(nm):
        Q[modes[jj]] += acc[jj]


@numba.njit(cache=True, inline="always")
def _expand(P, q, out_a, out_b, out_c):
    """The three deck fields of modal state q at the projection's points."""
    _project(P.aT, P.modes_a, q, out_a)
    _project(P.bT, P.modes_b, q, out_b)
    _project(P.cT, P.modes_c, q, out_c)


@numba.njit(cache=True, inline="always")
def _lump(P, f_a, f_b, f_c, Q, acc):
    """Q += the generalised loads of point loads on the three fields (the transpose of _expand)."""
    _accumulate(P.a, P.modes_a, f_a, Q, acc)
    _accumulate(P.b, P.modes_b, f_b, Q, acc)
    _accumulate(P.c, P.modes_c, f_c, Q, acc)


@numba.njit(cache=True)
def _envelope(ET, modes, q, lo, hi, acc):
    """Running min/max of the response ET^T q[modes] at the envelope grid (ET: modes x grid)."""
    ng = lo.size
    for g in range(ng):
        acc[g] = 0.0
    for jj in range(modes.size):
        qj = q[modes[jj]]
        row = ET[jj]
        for g in range(ng):
            acc[g] += row[g] * qj
    for g in range(ng):
        if acc[g] < lo[g]:
            lo[g] = acc[g]
        if acc[g] > hi[g]:
            hi[g] = acc[g]


# ---------------------------------------------------------------------------------------
# Steps of one structural step
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _record_bracket(wind, wind_in, t):
    """(i0, i1, fr): the columns of the held wind arrays around time t and the weight of
    i1, linear in time (i0 = -1 when t is outside the record held: subtracting the window's
    first index is exact, so a window gives the same samples and weights as the whole)."""
    ft = (t - wind.t0) / wind.dt - wind_in.first_sample
    nt = wind_in.u.shape[1]
    if ft < 0.0 or ft > nt - 1:
        return -1, -1, 0.0
    i0 = int(np.floor(ft))
    fr = ft - i0
    i1 = i0 + 1 if i0 + 1 < nt else i0
    return i0, i1, fr


@numba.njit(cache=True, inline="always")
def _wind_at_points(wind, wind_in, t, uw, ww, vw, with_v):
    """Turbulence at the wind points at time t, linear between samples (zero in
    motion-only mode); the along-span v too when ``with_v``. Returns False when t is
    outside the record (or the window of it the arrays hold: subtracting the window's
    first index is exact, so a window gives the same samples and weights as the whole)."""
    i0, i1, fr = _record_bracket(wind, wind_in, t)
    if i0 < 0:
        return False
    turbulence = 1.0 if wind.mode == 1 else 0.0
    for k in range(uw.size):
        uw[k] = turbulence * (wind_in.u[k, i0] * (1 - fr) + wind_in.u[k, i1] * fr)
        ww[k] = turbulence * (wind_in.w[k, i0] * (1 - fr) + wind_in.w[k, i1] * fr)
    if with_v:
        for k in range(vw.size):
            vw[k] = turbulence * (wind_in.v[k, i0] * (1 - fr) + wind_in.v[k, i1] * fr)
    return True


@numba.njit(cache=True, inline="always")
def _turbulence_at(wind, comp, bracket, k):
    """One component of the turbulence at wind point k, linear between the columns of
    ``bracket`` (:func:`_record_bracket`'s): :func:`_wind_at_points`'s number for that point."""
    i0, i1, fr = bracket
    turbulence = 1.0 if wind.mode == 1 else 0.0
    return turbulence * (comp[k, i0] * (1 - fr) + comp[k, i1] * fr)


@numba.njit(cache=True, inline="always")
def _point_value(WT, modes, q, k):
    """Point k of the field W q[modes] (WT stored transposed, as :func:`_project`, and summed
    in its order: the same number as that point of the whole field)."""
    acc = 0.0
    for jj in range(modes.size):
        acc += WT[jj, k] * q[modes[jj]]
    return acc


@numba.njit(cache=True, inline="always")
def _hermite_weights(tau, dt_traffic):
    """Cubic Hermite weights at the fraction ``tau`` of a traffic step of ``dt_traffic`` [s]:
    of (x0, dt v0, x1, dt v1) for the position, then of (x0, v0, x1, v1) for the speed."""
    return (
        2 * tau**3 - 3 * tau**2 + 1,
        tau**3 - 2 * tau**2 + tau,
        -2 * tau**3 + 3 * tau**2,
        tau**3 - tau**2,
        (6 * tau**2 - 6 * tau) / dt_traffic,
        3 * tau**2 - 4 * tau + 1,
        (-6 * tau**2 + 6 * tau) / dt_traffic,
        3 * tau**2 - 2 * tau,
    )


@numba.njit(cache=True, inline="always")
def _front_and_lateral(veh_in, i, hermite, dt_traffic, tau):
    """Vehicle i's front bumper x [m] (cubic Hermite between the traffic frames) and lateral
    position [m] (linear) at the substep."""
    h00, h10, h01, h11 = hermite[0], hermite[1], hermite[2], hermite[3]
    xf = h00 * veh_in.x0[i] + h10 * dt_traffic * veh_in.v0[i] + h01 * veh_in.x1[i] + h11 * dt_traffic * veh_in.v1[i]
    return xf, (1 - tau) * veh_in.y0[i] + tau * veh_in.y1[i]


@numba.njit(cache=True, inline="always")
def _wheel_position(veh, i, w, xf, yv):
    """Wheel w of vehicle i at (x, y) [m] on the deck, for the vehicle's front bumper at
    ``xf`` and its centreline at ``yv``: one expression for the road sweep and the
    substep's kinematics, so that both read the road at the same points."""
    return xf - veh.dsign[i] * veh.behind[i, w], yv + veh.dsign[i] * veh.left[i, w]


@numba.njit(cache=True, inline="always")
def _new_axle(veh, i, w):
    """Wheel w of vehicle i starts an axle (its left and right wheels share one x)."""
    return w == 0 or veh.behind[i, w] != veh.behind[i, w - 1]


@numba.njit(cache=True, inline="always")
def _road_sweep(veh, veh_in, road, ws, i, n_sub, dt_traffic):
    """Roughness height and slope under each wheel of vehicle i at every substep of this
    traffic step, into ``ws.road``: one sweep along the vehicle's path before the substeps.

    The profiles (23 MB for the default deck) do not stay in a core's cache, and read
    substep by substep each wheel's read waited for its memory among the step's other work
    (a quarter of advance's own samples in a profile); here a wheel's reads of the whole
    traffic step follow one another, independent, so they overlap. The same positions and
    interpolation as a read at the substep (same expressions), so the same numbers."""
    for s in range(n_sub):
        tau = (s + 1) / n_sub
        xf, yv = _front_and_lateral(veh_in, i, _hermite_weights(tau, dt_traffic), dt_traffic, tau)
        ir, tr = 0, 0.0
        for w in range(veh.nw[i]):
            xw, yw = _wheel_position(veh, i, w, xf, yv)
            if _new_axle(veh, i, w):  # one road bracket serves both wheels of an axle
                ir, tr = road_bracket(xw, road.x0, road.dx, road.height.shape[1])
            r0, s0, line = road_point_bracketed(ir, tr, yw, ws.wline[i, w], road.y_lines, road.height, road.slope)
            ws.wline[i, w] = line
            ws.road[i, s, w, 0] = r0
            ws.road[i, s, w, 1] = s0


@numba.njit(cache=True, inline="always")
def _vehicle_kinematics(veh, veh_in, road, xs, sc, ws, i, hermite, dt_traffic, tau, s):
    """Position and speed of vehicle i at substep s (cubic Hermite between the traffic
    frames; lateral position linear), and each wheel's element, station weights, roughness
    height and slope (from :func:`_road_sweep`), and the deck height and rate under it at
    the start of the step."""
    g00, g10, g01, g11 = hermite[4], hermite[5], hermite[6], hermite[7]
    xf, yv = _front_and_lateral(veh_in, i, hermite, dt_traffic, tau)
    ws.vel[i] = g00 * veh_in.x0[i] + g10 * veh_in.v0[i] + g01 * veh_in.x1[i] + g11 * veh_in.v1[i]
    ws.xf[i] = xf
    ws.yv[i] = yv
    deck = False
    on = False
    k = 0
    for w in range(veh.nw[i]):
        xw, yw = _wheel_position(veh, i, w, xf, yv)
        if _new_axle(veh, i, w):  # one element search serves both wheels of an axle
            k, on = element_basis(xw, xs, sc.basis)
        ws.wr0[i, w] = ws.road[i, s, w, 0]
        ws.ws0[i, w] = ws.road[i, s, w, 1]
        ws.wk[i, w] = k
        _wheel_weights(sc.basis, yw, ws.wb[i, w])
        deck = deck or (on and xw >= 0.0 and xw <= road.deck_length)
        ws.wz0[i, w] = _deck_height(k, ws.wb[i, w], sc.H0, sc.G0, sc.A0)
        ws.wzd0[i, w] = _deck_height(k, ws.wb[i, w], sc.Hd0, sc.Gd0, sc.Ad0)
    ws.on_deck[i] = deck


@numba.njit(cache=True, inline="always")
def _vehicle_predictor(veh, veh_st, sc, ws, i, a0, a1, dt):
    """Vehicle i's Newmark state without this step's tyre forces,
    u_pred = A^-1 (g + M va + C vc) = cg + PT^T va + RT^T vc, and its wheel displacements."""
    n = veh.ndof[i]
    va, vc = sc.va, sc.vc
    for c in range(n):
        va[c] = a0 * veh_st.u[i, c] + 4.0 / dt * veh_st.ud[i, c] + veh_st.ua[i, c]
        vc[c] = a1 * veh_st.u[i, c] + veh_st.ud[i, c]
    for r in range(n):
        ws.upred[i, r] = veh.cg[i, r]
    for c in range(n):
        base = c * n
        vac = va[c]
        vcc = vc[c]
        for r in range(n):
            ws.upred[i, r] += veh.PT[i, base + r] * vac + veh.RT[i, base + r] * vcc
    for w in range(veh.nw[i]):
        ws.w0[i, w] = ws.upred[i, veh.wdof[i, w]]


@numba.njit(cache=True, inline="always")
def _wind_point_bracket(x, va, n_points):
    """(k, fr): the wind points k, k + 1 around x and the weight of k + 1 (clamped to the
    points' extent; the points are regularly spaced)."""
    fx = (x - va.wx0) / va.wdx
    if fx < 0.0:
        fx = 0.0
    if fx > n_points - 1:
        fx = n_points - 1.0
    k = int(fx)
    if k > n_points - 2:
        k = n_points - 2
    return k, fx - k


@numba.njit(cache=True, inline="always")
def _vehicle_aero_loads(veh, wind, wind_in, va, sc, ws, i, deck_length, bracket, qd):
    """Aerodynamic loads on vehicle i at the substep, from the relative wind at its centre
    of pressure (bridgesim.vehicles.vehicle_aero): lift, rolling and pitching moment enter its
    Newmark predictor (u_pred += A^-1 G loads); the side force goes to the deck at road
    level, linearly onto the two nearest wind points with its torque e F_y.

    The turbulence is that of the substep's end; the deck's lateral rate under the vehicle
    is the start-of-step one (explicit: it is 1e-3 of the wind speed here)."""
    d = veh.dsign[i]
    xc = ws.xf[i] - d * veh.aero_cp[i]
    crosswind, along, p_rate = 0.0, 0.0, 0.0
    k, fr = 0, 0.0
    if wind.mode != 0:
        k, fr = _wind_point_bracket(xc, va, sc.uw.size)
        if wind.multirate:  # the two points the vehicle reads, formed as the whole fields would be
            u0, u1 = _turbulence_at(wind, wind_in.u, bracket, k), _turbulence_at(wind, wind_in.u, bracket, k + 1)
            v0, v1 = _turbulence_at(wind, wind_in.v, bracket, k), _turbulence_at(wind, wind_in.v, bracket, k + 1)
            P = wind.points
            p0, p1 = _point_value(P.bT, P.modes_b, qd, k), _point_value(P.bT, P.modes_b, qd, k + 1)
        else:
            u0, u1, v0, v1, p0, p1 = sc.uw[k], sc.uw[k + 1], sc.vw[k], sc.vw[k + 1], sc.pdw0[k], sc.pdw0[k + 1]
        crosswind = wind.U + u0 * (1 - fr) + u1 * fr
        along = v0 * (1 - fr) + v1 * fr
        p_rate = p0 * (1 - fr) + p1 * fr
    vr, psi = relative_wind(crosswind, along, p_rate, d, d * ws.vel[i])
    cs, cl, cr, cp = coefficients_at(va.yaw, va.tables[veh.aero_class[i]], psi)
    lane = va.lane_windward if ws.yv[i] < 0.0 else va.lane_leeward
    qa = 0.5 * va.rho * vr * vr * veh.aero_area[i] * lane
    side = d * qa * cs  # along +y
    lift = qa * cl
    roll = -qa * veh.aero_height[i] * cr  # the overturning moment lowers the leeward side
    pitch = qa * veh.aero_height[i] * cp
    n = veh.ndof[i]
    for r_ in range(n):
        ws.upred[i, r_] += (
            veh.aero_AG[i, r_] * lift + veh.aero_AG[i, n + r_] * roll + veh.aero_AG[i, 2 * n + r_] * pitch
        )
    if veh.aero_kingpin[i]:  # a semitrailer free to roll: its kingpin's side force at the coupling's height
        side_vehicle = qa * cs  # in the vehicle's frame (+ to its left)
        for r_ in range(n):
            ws.upred[i, r_] += veh.aero_AG[i, 3 * n + r_] * side_vehicle
    for w in range(veh.nw[i]):
        ws.w0[i, w] = ws.upred[i, veh.wdof[i, w]]
    ws.fy[i] = side
    ws.vrel[i] = vr
    ws.psi[i] = psi
    if wind.mode != 0 and xc >= 0.0 and xc <= deck_length:
        sc.Dv[k] += (1 - fr) * side
        sc.Dv[k + 1] += fr * side
        sc.Mv[k] += (1 - fr) * va.road_height * side
        sc.Mv[k + 1] += fr * va.road_height * side


@numba.njit(cache=True, inline="always")
def _section_forces(wind, sc, c0, c1, cd, cl, cm, out_D, out_L, out_M):
    """Quasi-steady forces per unit length at the wind points for the relative wind in the
    scratch, with coefficients (c0, c1) when linearised, else the tables (cd, cl, cm) on
    ``wind.grid``: the bare deck's, or one side's traffic increments."""
    offs = wind.offsets
    if wind.linearised:
        linearised_forces(
            wind.U, sc.uw, sc.ww, sc.hdw, sc.pdw, sc.aw, sc.adw, wind.rho, wind.B,
            offs[0], offs[1], offs[2], c0, c1, out_D, out_L, out_M,
        )  # fmt: skip
    else:
        quasi_steady_forces(
            wind.U, sc.uw, sc.ww, sc.hdw, sc.pdw, sc.aw, sc.adw, wind.rho, wind.B,
            offs[0], offs[1], offs[2], wind.static_angle, wind.grid, cd, cl, cm, out_D, out_L, out_M,
        )  # fmt: skip


@numba.njit(cache=True, inline="always")
def _one_reference_point(wind):
    """Drag, lift and moment share one reference point and the forces are the non-linear
    ones: one relative flow per point serves every coefficient table."""
    offs = wind.offsets
    return (not wind.linearised) and offs[0] == offs[1] and offs[1] == offs[2]


@numba.njit(cache=True, inline="always")
def _bare_deck_forces(wind, sc):
    """The bare deck's quasi-steady forces D, L, M at the wind points for the relative wind
    in the scratch. With one reference point the relative flow is kept in the scratch
    (``inflow_state``) for the traffic increments of the same pass: the same numbers as a
    second ``quasi_steady_forces`` call, without its square root, arctangent and search."""
    if _one_reference_point(wind):
        inflow_state(
            wind.U, sc.uw, sc.ww, sc.hdw, sc.pdw, sc.aw, sc.adw, wind.rho, wind.B, wind.offsets[0],
            wind.static_angle, wind.grid, sc.lo_w, sc.t_w, sc.qB_w, sc.cphi_w, sc.sphi_w,
        )  # fmt: skip
        forces_from_inflow(
            sc.lo_w, sc.t_w, sc.qB_w, sc.cphi_w, sc.sphi_w, wind.B, wind.cd, wind.cl, wind.cm, sc.D, sc.L, sc.M
        )
    else:
        _section_forces(wind, sc, wind.c0, wind.c1, wind.cd, wind.cl, wind.cm, sc.D, sc.L, sc.M)


@numba.njit(cache=True, inline="always")
def _side_increment_forces(wind, sc, s_):
    """sc.tD, tL, tM = the forces of a deck whose coefficients are side s_'s increments per
    unit occupancy, in the relative wind of the scratch (that of :func:`_bare_deck_forces`'s
    pass when one reference point serves all three forces)."""
    if _one_reference_point(wind):
        forces_from_inflow(
            sc.lo_w, sc.t_w, sc.qB_w, sc.cphi_w, sc.sphi_w, wind.B, wind.dcd[s_], wind.dcl[s_], wind.dcm[s_],
            sc.tD, sc.tL, sc.tM,
        )  # fmt: skip
    else:
        _section_forces(
            wind, sc, wind.dc0[s_], wind.dc1[s_], wind.dcd[s_], wind.dcl[s_], wind.dcm[s_], sc.tD, sc.tL, sc.tM
        )


@numba.njit(cache=True, inline="always")
def _traffic_increment_forces(wind, wind_in, sc):
    """D, L, M += phi_s x (the forces of a deck whose coefficients are side s's increments),
    with the same relative wind (the forces are linear in the coefficients;
    bridgesim.traffic.traffic_aero)."""
    for s_ in range(2):
        _side_increment_forces(wind, sc, s_)
        phi = wind_in.occupancy[s_]
        for k in range(sc.D.size):
            sc.D[k] += phi[k] * sc.tD[k]
            sc.L[k] += phi[k] * sc.tL[k]
            sc.M[k] += phi[k] * sc.tM[k]


@numba.njit(cache=True, inline="always")
def _motion_only_and_weights(wind, sc):
    """D, L, M at the wind points: in motion-only mode less the still deck's forces, then
    times the points' tributary lengths (forces per point)."""
    if wind.mode == 2:
        for k in range(sc.D.size):
            sc.D[k] -= wind.D0[k]
            sc.L[k] -= wind.L0[k]
            sc.M[k] -= wind.M0[k]
    wt = wind.weights
    for k in range(sc.D.size):
        sc.L[k] *= wt[k]
        sc.D[k] *= wt[k]
        sc.M[k] *= wt[k]


@_kernel_step
def substep_deck_forces(wind, wind_in, sc, q_new, a1, with_vehicles):
    """Quasi-steady forces at the wind points with the trial deck motion (its rate from
    Newmark's relation), weighted by the tributary lengths and projected: Q += ..."""
    _expand(wind.points, q_new, sc.hw, sc.pw, sc.aw)
    for k in range(sc.hw.size):
        sc.hdw[k] = a1 * (sc.hw[k] - sc.hw0[k]) - sc.hdw0[k]
        sc.pdw[k] = a1 * (sc.pw[k] - sc.pw0[k]) - sc.pdw0[k]
        sc.adw[k] = a1 * (sc.aw[k] - sc.aw0[k]) - sc.adw0[k]
    _bare_deck_forces(wind, sc)
    if wind.traffic:  # the coefficients' traffic increments, side by side
        _traffic_increment_forces(wind, wind_in, sc)
    _motion_only_and_weights(wind, sc)
    if with_vehicles:  # the vehicles' side forces, through their tyres at road level
        for k in range(sc.D.size):
            sc.D[k] += sc.Dv[k]
            sc.M[k] += sc.Mv[k]
    # lift on h, drag on p, moment on alpha
    _lump(wind.points, sc.L, sc.D, sc.M, sc.Q, sc.Q_acc)


@_deck_step
def _still_deck_at_sample(wind, wind_in, sc, sample, b):
    """At record sample ``sample``, for slot b of the kept pair: sc.Qs_bare[b] = the
    generalised loads of the bare still deck (at its mean twist alpha_ref, no motion) in
    that sample's turbulence (the non-linear forces, weighted and projected); with traffic
    in the deck's wind sc.F_traffic[b] = each side's increment forces per unit occupancy
    (weighted by a call's occupancy in :func:`_combine_occupancy`); and sc.Js[b] = the
    turbulence's change of the forces' motion derivatives there (when kept)."""
    col = sample - wind_in.first_sample
    turbulence = 1.0 if wind.mode == 1 else 0.0
    for k in range(sc.uw.size):
        sc.uw[k] = turbulence * wind_in.u[k, col]
        sc.ww[k] = turbulence * wind_in.w[k, col]
        sc.hdw[k] = 0.0
        sc.pdw[k] = 0.0
        sc.adw[k] = 0.0
        sc.aw[k] = wind.alpha_ref[k]
    if wind.turbulent_jacobian:
        offs = wind.offsets
        motion_jacobian(
            wind.U, sc.uw, sc.ww, sc.aw, wind.rho, wind.B, offs[0], offs[1], offs[2], wind.static_angle,
            wind.grid, wind.cd, wind.cl, wind.cm, sc.J_point,
        )  # fmt: skip
        for r_ in range(3):
            for c_ in range(4):
                row, mean = sc.Js[b, r_, c_], wind.J_mean[r_, c_]
                for k in range(sc.uw.size):
                    row[k] = sc.J_point[k, r_, c_] - mean[k]
    _bare_deck_forces(wind, sc)
    if wind.traffic:  # each side's increments per unit occupancy, kept (the occupancy changes each call)
        for s_ in range(2):
            _side_increment_forces(wind, sc, s_)
            F = sc.F_traffic[b, s_]
            for k in range(sc.D.size):
                F[0, k] = sc.tD[k]
                F[1, k] = sc.tL[k]
                F[2, k] = sc.tM[k]
    _motion_only_and_weights(wind, sc)  # (motion only: the untwisted still deck's forces)
    out = sc.Qs_bare[b]
    for j in range(out.size):
        out[j] = 0.0
    _lump(wind.points, sc.L, sc.D, sc.M, out, sc.Q_acc)
    sc.combined[b] = 0


@numba.njit(cache=True, inline="always")
def _combine_occupancy(wind, wind_in, sc, b):
    """sc.Qs[b] = kept sample b's still loads with this call's occupancy: the bare deck's
    plus each side's increments times its occupancy, weighted and projected."""
    for j in range(sc.Q_still.size):
        sc.Qs[b, j] = sc.Qs_bare[b, j]
    if wind.traffic:
        wt = wind.weights
        for k in range(sc.D.size):
            d_, l_, m_ = 0.0, 0.0, 0.0
            for s_ in range(2):
                phi = wind_in.occupancy[s_, k]
                d_ += phi * sc.F_traffic[b, s_, 0, k]
                l_ += phi * sc.F_traffic[b, s_, 1, k]
                m_ += phi * sc.F_traffic[b, s_, 2, k]
            sc.D[k] = d_ * wt[k]
            sc.L[k] = l_ * wt[k]
            sc.M[k] = m_ * wt[k]
        _lump(wind.points, sc.L, sc.D, sc.M, sc.Qs[b], sc.Q_acc)
    sc.combined[b] = 1


@_deck_step
def multirate_still_loads(wind, wind_in, ds, t):
    """ds.Q_still = the still deck's generalised loads at time t (the substep's end), linear
    between the record's samples (each sample's computed once, :func:`_still_deck_at_sample`,
    and kept while it brackets a substep). Returns the weight of the later sample, or -1
    when t is outside the record held (as :func:`_wind_at_points`). Compiled apart and
    called from advance once a substep, like the step's other deck parts below."""
    i0, i1, fr = _record_bracket(wind, wind_in, t)
    if i0 < 0:
        return -1.0
    for b in range(2):  # the pair of samples around t, kept; one call site (compile time)
        sample = i0 + wind_in.first_sample if b == 0 else i1 + wind_in.first_sample
        if ds.qs_index[b] == sample:
            continue
        if b == 0 and ds.qs_index[1] == sample:  # the step moved on by one sample
            for j in range(ds.Q_still.size):
                ds.Qs[0, j] = ds.Qs[1, j]
                ds.Qs_bare[0, j] = ds.Qs_bare[1, j]
            ds.combined[0] = ds.combined[1]
            if wind.turbulent_jacobian:
                for r_ in range(3):
                    for c_ in range(4):
                        for k in range(ds.uw.size):
                            ds.Js[0, r_, c_, k] = ds.Js[1, r_, c_, k]
            if wind.traffic:
                for s_ in range(2):
                    for r_ in range(3):
                        for k in range(ds.uw.size):
                            ds.F_traffic[0, s_, r_, k] = ds.F_traffic[1, s_, r_, k]
        else:
            _still_deck_at_sample(wind, wind_in, ds, sample, b)
        ds.qs_index[b] = sample
    for b in range(2):
        if ds.combined[b] == 0:
            _combine_occupancy(wind, wind_in, ds, b)
    for j in range(ds.Q_still.size):
        ds.Q_still[j] = ds.Qs[0, j] * (1 - fr) + ds.Qs[1, j] * fr
    return fr


@numba.njit(cache=True, inline="always")
def _second_order_forces(wind, alpha, p_dot, h_dot, alpha_dot, twist_rate, F):
    """F += the non-linear forces' terms of second order in the deck's motion, about the
    still deck in the mean wind (the multi-rate step's explicit part): rows D, L, M
    [N/m, N/m, N m/m] at the wind points, for the twist ``alpha`` from the mean state and
    the rates p', h', alpha' there (alpha' read only when ``twist_rate``).

    With dy = -p', dz_i = -h' + m_i B alpha', the coefficients C, C' at the mean state's
    angle (the table's segments are straight, so C'' = 0) and the compact forms of
    bridgesim.bridge.aero.motion_jacobian, the second-order parts of r V_y C, r V_z C and
    r^2 C are C (dy^2 + dz^2 / 2) + 2 U C' dy alpha + C' dy dz, C dy dz + U C' dz alpha +
    C' dz^2 and C (dy^2 + dz^2) + 2 U C' dy alpha + C' dy dz."""
    U, B = wind.U, wind.B
    half = 0.5 * wind.rho * B
    c, s = wind.c_ref[0], wind.c_ref[1]
    offs = wind.offsets
    for k in range(alpha.size):
        a_ = alpha[k]
        dy = -p_dot[k]
        rate = alpha_dot[k] * B if twist_rate else 0.0
        z_d = -h_dot[k] + offs[0] * rate
        z_l = -h_dot[k] + offs[1] * rate
        z_m = -h_dot[k] + offs[2] * rate
        g_d = c[0, k] * (dy * dy + 0.5 * z_d * z_d) + s[0, k] * (2.0 * U * dy * a_ + dy * z_d)
        g_l = c[1, k] * (dy * dy + 0.5 * z_l * z_l) + s[1, k] * (2.0 * U * dy * a_ + dy * z_l)
        h_d = c[0, k] * dy * z_d + s[0, k] * (U * z_d * a_ + z_d * z_d)
        h_l = c[1, k] * dy * z_l + s[1, k] * (U * z_l * a_ + z_l * z_l)
        k_m = c[2, k] * (dy * dy + z_m * z_m) + s[2, k] * (2.0 * U * dy * a_ + dy * z_m)
        F[0, k] += half * (g_d - h_l)
        F[1, k] += half * (g_l + h_d)
        F[2, k] += half * B * k_m


# The multi-rate step's once-a-substep work (multirate_still_loads above and
# multirate_explicit_loads) is compiled once and called, not inlined into advance:
# inlined, it made advance's compile 1.8 times as long (41 against 22 s; measured with
# numba's compile events on this project's machine, docs/performance-log.md).
@_deck_step
def multirate_explicit_loads(wind, wind_in, ds, q, qd, qdd, dt, fr, with_vehicles):
    """ds.Q_explicit = the substep's explicit loads and, with vehicle aerodynamics, the
    vehicles' side forces at road level (ds.Dv, ds.Mv) projected.

    The explicit loads are the multi-rate step's small deck-motion terms, explicit at the
    state extrapolated to the substep's end (q + dt q' + dt^2/2 q'', q' + dt q''; second
    order, like the step): the turbulence's change of the motion derivatives (interpolated
    between the kept samples with weight fr) and the traffic increments' derivatives
    weighted by the occupancy, times the deck's twist from q_ref and its rates at the wind
    points; with ``wind.second_order`` the mean wind's second-order terms."""
    for j in range(ds.Q_explicit.size):
        ds.Q_explicit[j] = 0.0
    if wind.turbulent_jacobian or wind.second_order or wind.traffic:
        nm = ds.Q_explicit.size
        for j in range(nm):
            ds.q_ext[j] = q[j] + dt * qd[j] + 0.5 * dt * dt * qdd[j] - wind.q_ref[j]
            ds.qd_ext[j] = qd[j] + dt * qdd[j]
        P = wind.points
        _project(P.cT, P.modes_c, ds.q_ext, ds.aw)
        _project(P.aT, P.modes_a, ds.qd_ext, ds.hdw)
        _project(P.bT, P.modes_b, ds.qd_ext, ds.pdw)
        twist_rate = wind.offsets[0] != 0.0 or wind.offsets[1] != 0.0 or wind.offsets[2] != 0.0
        if twist_rate:  # else the twist rate's derivatives are zero: nothing of it enters
            _project(P.cT, P.modes_c, ds.qd_ext, ds.adw)
        motion = (ds.aw, ds.pdw, ds.hdw, ds.adw)  # in the derivatives' column order
        n_motion = 4 if twist_rate else 3
        F = ds.F_ext
        for r_ in range(3):
            f = F[r_]
            for k in range(f.size):
                f[k] = 0.0
            if wind.turbulent_jacobian:  # (1 - fr) J_0 + fr J_1, column by column
                g = 1.0 - fr
                for c_ in range(n_motion):
                    j0, j1, m = ds.Js[0, r_, c_], ds.Js[1, r_, c_], motion[c_]
                    for k in range(f.size):
                        f[k] += (g * j0[k] + fr * j1[k]) * m[k]
            if wind.traffic:
                for s_ in range(2):
                    phi = wind_in.occupancy[s_]
                    for c_ in range(n_motion):
                        jt, m = wind.J_traffic[s_, r_, c_], motion[c_]
                        for k in range(f.size):
                            f[k] += phi[k] * jt[k] * m[k]
        if wind.second_order:  # the non-linear forces' second-order terms
            _second_order_forces(wind, ds.aw, ds.pdw, ds.hdw, ds.adw, twist_rate, F)
        wt = wind.weights
        for k in range(wt.size):
            ds.D[k] = F[0, k] * wt[k]
            ds.L[k] = F[1, k] * wt[k]
            ds.M[k] = F[2, k] * wt[k]
        _lump(P, ds.L, ds.D, ds.M, ds.Q_explicit, ds.Q_acc)
    if with_vehicles:
        _accumulate(wind.points.b, wind.points.modes_b, ds.Dv, ds.Q_explicit, ds.Q_acc)
        _accumulate(wind.points.c, wind.points.modes_c, ds.Mv, ds.Q_explicit, ds.Q_acc)


@numba.njit(cache=True, inline="always")
def _multirate_deck_forces(wind, sc, ds, q, qd, a1):
    """Q += the deck's aerodynamic loads of the multi-rate step for the trial state
    sc.q_new: the still deck's loads of the substep (ds.Q_still), the linearised motion
    part C_q q' + K_q (q - q_ref) with the trial rate from Newmark's relation, and the
    substep's explicit loads (ds.Q_explicit)."""
    nm = sc.Q.size
    for j in range(nm):
        sc.qd_new[j] = a1 * (sc.q_new[j] - q[j]) - qd[j]
        sc.dq[j] = sc.q_new[j] - wind.q_ref[j]
    for j in range(nm):
        acc = ds.Q_still[j] + ds.Q_explicit[j]
        Cj, Kj = wind.C_q[j], wind.K_q[j]
        for l_ in range(nm):
            acc += Cj[l_] * sc.qd_new[l_] + Kj[l_] * sc.dq[l_]
        sc.Q[j] += acc


# ---------------------------------------------------------------------------------------
# The unsteady deck model (Wind.unsteady; bridgesim.bridge.unsteady): the still deck's
# loads are the mean loads and the linear buffeting loads, the lift's and moment's through
# the admittance filter; the self-excited forces add their mass and lag-state terms to the
# multi-rate step's C_q q' + K_q (q - q_ref), which then hold C_se and K_se
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _unsteady_sample(wind, wind_in, ds, sample, b):
    """Kept slot b := record sample ``sample``'s loads: ds.Qd_s[b] = Q_mean + G_direct [u; w],
    ds.Qf_s[b] = G_filtered [u; w] (the admittance's input)."""
    col = sample - wind_in.first_sample
    for k in range(ds.uw.size):  # the sample's column, contiguous for the products below
        ds.uw[k] = wind_in.u[k, col]
        ds.ww[k] = wind_in.w[k, col]
    filtered = wind.adm_gain.size > 0
    for j in range(ds.Qd_s.shape[1]):
        direct, through = wind.Q_mean[j], 0.0
        gu, gw = wind.G_direct[0, j], wind.G_direct[1, j]
        for k in range(gu.size):
            direct += gu[k] * ds.uw[k] + gw[k] * ds.ww[k]
        if filtered:
            fu, fw = wind.G_filtered[0, j], wind.G_filtered[1, j]
            for k in range(fu.size):
                through += fu[k] * ds.uw[k] + fw[k] * ds.ww[k]
        ds.Qd_s[b, j] = direct
        ds.Qf_s[b, j] = through


@numba.njit(cache=True, inline="always")
def _unsteady_inputs_at(wind, wind_in, ds, t):
    """ds.x_direct, ds.x_filtered = the loads at time t, linear between the kept samples
    (each computed once, as :func:`multirate_still_loads` keeps its own); False when t is
    outside the record held."""
    i0, i1, fr = _record_bracket(wind, wind_in, t)
    if i0 < 0:
        return False
    for b in range(2):
        sample = i0 + wind_in.first_sample if b == 0 else i1 + wind_in.first_sample
        if ds.qs_index[b] == sample:
            continue
        if b == 0 and ds.qs_index[1] == sample:  # the step moved on by one sample
            for j in range(ds.Qd_s.shape[1]):
                ds.Qd_s[0, j] = ds.Qd_s[1, j]
                ds.Qf_s[0, j] = ds.Qf_s[1, j]
        else:
            _unsteady_sample(wind, wind_in, ds, sample, b)
        ds.qs_index[b] = sample
    for j in range(ds.x_direct.size):
        ds.x_direct[j] = ds.Qd_s[0, j] * (1 - fr) + ds.Qd_s[1, j] * fr
        ds.x_filtered[j] = ds.Qf_s[0, j] * (1 - fr) + ds.Qf_s[1, j] * fr
    return True


@_deck_step
def unsteady_still_loads(wind, wind_in, ds, bridge_st, t, dt):
    """ds.Q_still = the unsteady model's still-deck loads of the substep ending at t: the
    mean loads and the buffeting loads passed directly, plus a_0 x + sum_p y_p of the
    admittance's input x, each filter state y_p' = rate_p (a_p x - y_p) stepped from t - dt
    by the trapezoidal rule into ds.adm_new (taken when the step is accepted:
    :func:`unsteady_accept`). At a run's first substep the filter starts at rest on its
    input, y_p = a_p x. Returns False when t is outside the record held."""
    if bridge_st.adm_started[0] == 0:
        if not _unsteady_inputs_at(wind, wind_in, ds, t - dt):
            return False
        for j in range(ds.x_filtered.size):
            bridge_st.adm_input[j] = ds.x_filtered[j]
            for p_ in range(wind.adm_gain.size):
                bridge_st.adm[p_, j] = wind.adm_gain[p_] * ds.x_filtered[j]
        bridge_st.adm_started[0] = 1
    if not _unsteady_inputs_at(wind, wind_in, ds, t):
        return False
    for j in range(ds.Q_still.size):
        acc = ds.x_direct[j] + wind.adm_direct * ds.x_filtered[j]
        for p_ in range(wind.adm_gain.size):
            h = 0.5 * wind.adm_rate[p_] * dt
            y = (1.0 - h) * bridge_st.adm[p_, j] + h * wind.adm_gain[p_] * (bridge_st.adm_input[j] + ds.x_filtered[j])
            ds.adm_new[p_, j] = y / (1.0 + h)
            acc += ds.adm_new[p_, j]
        ds.Q_still[j] = acc
    return True


@_deck_step
def unsteady_pass_loads(wind, sc, ds, bridge_st, a0, a1, dt):
    """sc.Q += the self-excited forces' terms beyond C_q q' + K_q (q - q_ref) for the trial
    state sc.q_new: M_se q'' with Newmark's acceleration, less its diagonal (which
    :func:`advance` adds to the modes' own mass, so that the fixed point contracts with the
    small coupling terms only: 0.2 % a pass on the default bridge instead of the 4 % of
    the flat plate's added mass), and sum_l R_l r_l with each lag state stepped by the
    trapezoidal rule, r_l,new = ((1 - h) r_l + (q_new - q)) / (1 + h), h = beta_l dt / 2
    (the integral of q' over the step is q_new - q), into ds.lag_new. The iterated
    coupling's; the staggered one solves these terms with the modes
    (:func:`_direct_deck_rhs`)."""
    q, qd, qdd = bridge_st.q, bridge_st.qd, bridge_st.qdd
    nm = q.size
    for j in range(nm):
        ds.qdd_new[j] = a0 * (sc.q_new[j] - q[j]) - 2.0 * a1 * qd[j] - qdd[j]
    for l_ in range(wind.lag_rate.size):
        h = 0.5 * wind.lag_rate[l_] * dt
        for j in range(nm):
            ds.lag_new[l_, j] = ((1.0 - h) * bridge_st.lag[l_, j] + (sc.q_new[j] - q[j])) / (1.0 + h)
    for j in range(nm):
        acc = 0.0
        m_row = wind.M_se[j]
        for k in range(nm):
            if k != j:
                acc += m_row[k] * ds.qdd_new[k]
        for l_ in range(wind.lag_rate.size):
            r_row = wind.R_lag[l_, j]
            for k in range(nm):
                acc += r_row[k] * ds.lag_new[l_, k]
        sc.Q[j] += acc


@_deck_step
def unsteady_accept(wind, ds, bridge_st, q_new, dt):
    """Take the accepted step's aerodynamic states (before the modal state moves on): the
    lag states of the converged q_new, the admittance filter's states and input."""
    q = bridge_st.q
    for l_ in range(wind.lag_rate.size):
        h = 0.5 * wind.lag_rate[l_] * dt
        for j in range(q.size):
            bridge_st.lag[l_, j] = ((1.0 - h) * bridge_st.lag[l_, j] + (q_new[j] - q[j])) / (1.0 + h)
    for p_ in range(wind.adm_gain.size):
        for j in range(q.size):
            bridge_st.adm[p_, j] = ds.adm_new[p_, j]
    for j in range(q.size):
        bridge_st.adm_input[j] = ds.x_filtered[j]


@numba.njit(cache=True, inline="always")
def _tyre_forces_and_lumping(veh, veh_st, sc, ws, i, a1, unilateral):
    """Vehicle i's tyre forces with the trial deck state, lumped onto the station fields.

    Road input under each wheel r = roughness + deck, r' = v (roughness' + deck') + deck
    rate (Newmark's relation); the wheel displacement follows from the vehicle's wheel
    compliance, w = w_pred + Zw (k_t r + c_t r') (the full state after convergence).
    With ``unilateral`` contact a tyre that would pull releases its wheel
    (:func:`_release_lifted_wheels`). Returns False when that contact problem has no
    solution within its pivoting budget.
    """
    nw = veh.nw[i]
    if veh_st.force_only[i]:
        for w in range(nw):
            ws.fc[i, w] = veh.fstat[i, w]
    else:
        for w in range(nw):
            k = ws.wk[i, w]
            zd = _deck_height(k, ws.wb[i, w], sc.H, sc.G, sc.A)
            zs = _deck_slope(k, ws.wb[i, w], sc.H, sc.G, sc.A)
            zdd = a1 * (zd - ws.wz0[i, w]) - ws.wzd0[i, w]
            sc.r_w[w] = ws.wr0[i, w] + zd
            sc.rd_w[w] = ws.vel[i] * (ws.ws0[i, w] + zs) + zdd
            ws.gw[i, w] = veh.kt[i, w] * sc.r_w[w] + veh.ct[i, w] * sc.rd_w[w]
        released = False
        for w in range(nw):
            acc = ws.w0[i, w]
            for w2 in range(nw):
                acc += veh.Zw[i, w * nw + w2] * ws.gw[i, w2]
            d = veh.wdof[i, w]
            wdot = a1 * (acc - veh_st.u[i, d]) - veh_st.ud[i, d]
            ws.fc[i, w] = veh.kt[i, w] * (sc.r_w[w] - acc) + veh.ct[i, w] * (sc.rd_w[w] - wdot)
            ws.wr[i, w] = sc.r_w[w]
            ws.lift[i, w] = False
            if unilateral and ws.fc[i, w] < 0.0:
                released = True
        # with every wheel in contact and no tyre pulling, the unilateral step is the
        # bilateral one, operation for operation (so results agree to the last bit)
        if released and not _release_lifted_wheels(veh, sc, ws, i, a1):
            return False
    # the tyre forces push the deck down: lumped onto the element's end values
    for w in range(nw):
        f = ws.fc[i, w]
        k = ws.wk[i, w]
        b_ = ws.wb[i, w]
        sc.FH[k] -= b_[0] * f
        sc.FG[k] -= b_[1] * f
        sc.FH[k + 1] -= b_[2] * f
        sc.FG[k + 1] -= b_[3] * f
        sc.FA[k] -= b_[4] * f
        sc.FA[k + 1] -= b_[5] * f
    return True


@plain_njit(error_model="numpy", nogil=True, _nrt=False)
def _solve_dense(a, b, n):
    """Solve the n x n system a x = b in place (row-major a; x returned in b), Gaussian
    elimination with partial pivoting. Returns False for a singular matrix."""
    for col in range(n):
        piv = col
        big = abs(a[col * n + col])
        for r in range(col + 1, n):
            if abs(a[r * n + col]) > big:
                big = abs(a[r * n + col])
                piv = r
        if big == 0.0:
            return False
        if piv != col:
            for c in range(n):
                tmp = a[col * n + c]
                a[col * n + c] = a[piv * n + c]
                a[piv * n + c] = tmp
            tmp = b[col]
            b[col] = b[piv]
            b[piv] = tmp
        for r in range(col + 1, n):
            f = a[r * n + col] / a[col * n + col]
            if f != 0.0:
                for c in range(col, n):
                    a[r * n + c] -= f * a[col * n + c]
                b[r] -= f * b[col]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= a[r * n + c] * b[c]
        b[r] = acc / a[r * n + r]
    return True


@called_only(error_model="numpy", nogil=True, _nrt=False)
def _release_lifted_wheels(veh, sc, ws, i, a1):
    """Unilateral tyre contact of vehicle i for this pass: which wheels leave the road.

    The tyre is a Kelvin-Voigt element that can push but not pull: its force is
    ``F = max(0, k_t (r - w) + c_t (r' - w'))``. In the step's discrete equations a
    releasing force ``c >= 0`` added to a wheel's tyre input cancels the pull of its
    tyre, and with the wheel compliance ``Zw`` of the step and ``S = diag(k_t + a1 c_t)``
    the forces become ``F = F0 + (I - S Zw) c`` (``F0``: every wheel in contact). The
    contact conditions ``F >= 0, c >= 0, F c = 0`` are a linear complementarity problem
    whose matrix ``I - S Zw = S (S^-1 - (W + S)^-1)`` (W the wheels' stiffness in the step
    without tyres; the bracket is symmetric positive definite) is a P-matrix, so it has
    one solution, found by Murty's least-index principal pivoting (Murty 1974, "Note on a
    Bard-type scheme for solving the complementarity problem", Opsearch 11, 123-130;
    finite for P-matrices, at most 2^nw - 1 pivots, in practice one or two: the set
    starts as the wheels that pull). The releasing forces are added to the tyre inputs
    (so the accepted step carries them) and the released wheels get F = 0 exactly.
    Returns False if the budget of 2^nw pivots runs out (rounding near a tie could).
    """
    nw = veh.nw[i]
    m, f0, c, rhs, force = sc.lcp_m, sc.lcp_f0, sc.lcp_c, sc.lcp_rhs, sc.lcp_f
    in_set, idx = sc.lcp_set, sc.lcp_idx
    scale = 0.0
    for w in range(nw):
        s_w = veh.kt[i, w] + a1 * veh.ct[i, w]
        for w2 in range(nw):
            m[w * nw + w2] = (1.0 if w == w2 else 0.0) - s_w * veh.Zw[i, w * nw + w2]
        f0[w] = ws.fc[i, w]
        in_set[w] = f0[w] < 0.0
        if abs(f0[w]) > scale:
            scale = abs(f0[w])
    eps = 1e-12 * scale
    for _pivot in range(2**nw):
        # releasing forces of the wheels in the set: (I - S Zw)_LL c_L = -F0_L
        n_set = np.int64(0)  # not the literal 0: numba would compile _solve_dense for that type too
        for w in range(nw):
            c[w] = 0.0
            if in_set[w]:
                idx[n_set] = w
                n_set += 1
        for a_ in range(n_set):
            rhs[a_] = -f0[idx[a_]]
            for b_ in range(n_set):
                sc.lcp_a[a_ * n_set + b_] = m[idx[a_] * nw + idx[b_]]
        if n_set > 0 and not _solve_dense(sc.lcp_a, rhs, n_set):
            return False
        for a_ in range(n_set):
            c[idx[a_]] = rhs[a_]
        # the forces with these releasing forces, and the least index that breaks a
        # condition: a wheel in contact pulling, or a released wheel whose releasing force
        # would push it onto the road
        bad = -1
        for w in range(nw):
            fw = f0[w]
            for w2 in range(nw):
                fw += m[w * nw + w2] * c[w2]
            force[w] = fw
            if bad < 0 and ((in_set[w] and c[w] < -eps) or (not in_set[w] and fw < -eps)):
                bad = w
        if bad < 0:
            for w in range(nw):
                if in_set[w]:
                    ws.gw[i, w] += c[w]
                    ws.fc[i, w] = 0.0
                    ws.lift[i, w] = True
                else:
                    ws.fc[i, w] = force[w]
            return True
        in_set[bad] = not in_set[bad]
    return False


@numba.njit(cache=True, inline="always")
def _modal_update(bridge, sc):
    """The diagonal modal equations for the trial loads; returns (largest change, largest |q|)."""
    change = 0.0
    scale = 0.0
    for j in range(bridge.omega.size):
        change, scale = _take_trial(sc, j, (sc.Q[j] + sc.rhs_b[j]) / sc.kb[j], change, scale)
    return change, scale


@_deck_step
def _direct_deck_rhs(omega, zeta, wind, ds, bridge_st, a0, a1, dt):
    """ds.rhs_direct := the right-hand side of the step's modal equations for the increment
    d = q_new - q with the deck's linear aeroelastic terms on their left, S d = rhs + Q
    (the staggered coupling, multi-rate step; S in Wind.S_inv). With Newmark's
    q_new' = a1 d - q', q_new'' = a0 d - 2 a1 q' - q'' and, for the unsteady model, the
    trapezoidal lag update r_l,new = ((1 - h_l) r_l + d) / (1 + h_l), h_l = beta_l dt / 2,
    the modal equations (1 - M_jj) q_new'' + 2 zeta omega q_new' + omega^2 q_new = loads,
    the loads being the substep's still and explicit loads and those of
    :func:`_multirate_deck_forces` and :func:`unsteady_pass_loads`,
    C_q q_new' + K_q (q_new - q_ref) + M_off q_new'' + sum_l R_l r_l,new (M_off: M_se
    without its diagonal), leave on the right what the step's start fixes:

        (1 - M_jj) (2 a1 q' + q'') + 2 zeta omega q' - omega^2 q + Q_still + Q_explicit
        - C_q q' + K_q (q - q_ref) - M_off (2 a1 q' + q'') + sum_l R_l (1 - h_l) r_l / (1 + h_l)

    In the increment, not in q_new, so that the static sag (about 2.7e3 in mode 1) cancels
    in none of the terms (tests/test_unsteady.py's discrete replica takes the same form).
    Called once a substep (compiled apart from advance); the modes' ``omega`` and ``zeta``
    are passed as arrays, not the Bridge bundle, whose arrays a call passes one by one."""
    q, qd, qdd = bridge_st.q, bridge_st.qd, bridge_st.qdd
    nm = q.size
    for j in range(nm):
        m_jj = wind.M_se[j, j] if wind.unsteady else 0.0
        acc = (1.0 - m_jj) * (2.0 * a1 * qd[j] + qdd[j]) + 2.0 * zeta[j] * omega[j] * qd[j] - omega[j] ** 2 * q[j]
        acc += ds.Q_still[j] + ds.Q_explicit[j]
        Cj, Kj = wind.C_q[j], wind.K_q[j]
        for k in range(nm):
            acc += Kj[k] * (q[k] - wind.q_ref[k]) - Cj[k] * qd[k]
        if wind.unsteady:
            m_row = wind.M_se[j]
            for k in range(nm):
                if k != j:
                    acc -= m_row[k] * (2.0 * a1 * qd[k] + qdd[k])
            for l_ in range(wind.lag_rate.size):
                h = 0.5 * wind.lag_rate[l_] * dt
                r_row = wind.R_lag[l_, j]
                held = 0.0
                for k in range(nm):
                    held += r_row[k] * bridge_st.lag[l_, k]
                acc += held * (1.0 - h) / (1.0 + h)
        ds.rhs_direct[j] = acc


@numba.njit(cache=True, inline="always")
def _modal_solve(S_inv, rhs, q, sc):
    """The modal equations with the deck's linear aeroelastic terms on their left:
    q_new = q + S^-1 (rhs + Q) for the trial's tyre loads Q (rhs: :func:`_direct_deck_rhs`);
    returns (largest change, largest |q_new|), as :func:`_modal_update`."""
    change = 0.0
    scale = 0.0
    nm = sc.Q.size
    for j in range(nm):
        row = S_inv[j]
        d = 0.0
        for k in range(nm):
            d += row[k] * (rhs[k] + sc.Q[k])
        change, scale = _take_trial(sc, j, q[j] + d, change, scale)
    return change, scale


@numba.njit(cache=True, inline="always")
def _take_trial(sc, j, qn, change, scale):
    """Mode j's trial value ``qn`` into ``sc.q_new``; returns the largest change of a trial
    value and the largest |q| so far, with this mode's: (change, scale)."""
    dlt = abs(qn - sc.q_new[j])
    if dlt > change:
        change = dlt
    if abs(qn) > scale:
        scale = abs(qn)
    sc.q_new[j] = qn
    return change, scale


@numba.njit(cache=True, inline="always")
def _accept_bridge(bridge_st, sc, a0, a1, dt, q_limit):
    """Newmark update of the modal state; False when it is non-finite or beyond the limit."""
    q, qd, qdd = bridge_st.q, bridge_st.qd, bridge_st.qdd
    for j in range(q.size):
        qdd_j = a0 * (sc.q_new[j] - q[j]) - 4.0 / dt * qd[j] - qdd[j]
        qd[j] = a1 * (sc.q_new[j] - q[j]) - qd[j]
        qdd[j] = qdd_j
        q[j] = sc.q_new[j]
        if not np.isfinite(q[j]) or abs(q[j]) > q_limit:
            return False
    return True


@numba.njit(cache=True, inline="always")
def _wheel_off(ws, i, w, unilateral):
    """Wheel w of vehicle i is off the road (unilateral contact: released in the contact
    problem) or its tyre pulls (bilateral)."""
    if unilateral:
        return ws.lift[i, w]
    return ws.fc[i, w] < 0.0


@_kernel_step
def accept_vehicles(veh, veh_in, veh_st, ws, a0, a1, dt, unilateral, t, mu, aerodynamic, cf, sc, va, wind_mode):
    """Newmark update of every vehicle, u_new = u_pred + A^-1 B_t g_w, and its records;
    False when a state is non-finite."""
    for i in range(veh_in.active.size):
        if not veh_in.active[i]:
            continue
        n = veh.ndof[i]
        if not veh_st.force_only[i]:
            for w in range(veh.nw[i]):
                base = w * n
                g_ = ws.gw[i, w]
                for r_ in range(n):
                    ws.upred[i, r_] += veh.AwT[i, base + r_] * g_
            for r_ in range(n):
                un = ws.upred[i, r_]
                ua_new = a0 * (un - veh_st.u[i, r_]) - 4.0 / dt * veh_st.ud[i, r_] - veh_st.ua[i, r_]
                veh_st.ud[i, r_] = a1 * (un - veh_st.u[i, r_]) - veh_st.ud[i, r_]
                veh_st.ua[i, r_] = ua_new
                veh_st.u[i, r_] = un
                if not np.isfinite(un):
                    return False
            _seat_comfort(veh, veh_st, ws, cf, sc, va, i, wind_mode, ws.on_deck[i])
        for w in range(veh.nw[i]):
            veh_st.fc_last[i, w] = ws.fc[i, w]
        veh_st.on_deck[i] = ws.on_deck[i]
        if ws.on_deck[i]:
            rec = veh_st.records[i]
            lifted = False
            for w in range(veh.nw[i]):
                ratio = ws.fc[i, w] / veh.fstat[i, w]
                if ratio < rec[R_CONTACT_MIN]:
                    rec[R_CONTACT_MIN] = ratio
                    rec[R_T_CONTACT_MIN] = t
                    rec[R_X_CONTACT_MIN] = ws.xf[i]
                if _wheel_off(ws, i, w, unilateral):
                    lifted = True
            _safety_records(veh, veh_st, ws, i, rec, t, mu, unilateral, aerodynamic)
            if lifted:
                rec[R_LIFT_STEPS] += 1.0
            rec[R_STEPS_ON_DECK] += 1.0
            rec[R_SPEED_SUM] += abs(ws.vel[i])
            for kk in range(3):
                a_abs = abs(veh_st.ua[i, ACC_DOFS[kk]])
                if a_abs > rec[R_ACC_BOUNCE + kk]:
                    rec[R_ACC_BOUNCE + kk] = a_abs
            _wheel_records(veh, veh_st, ws, i, unilateral)
        else:
            # off the deck nothing is recorded: a flight under way when the vehicle
            # reaches the deck then counts as a lift-off there
            for w in range(veh.nw[i]):
                veh_st.lifted[i, w] = False
    return True


@numba.njit(cache=True, inline="always")
def _section_cascade(sos, x, state, offset):
    """One sample through second-order sections (transposed direct form II)."""
    y = x
    for k in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[k, 0], sos[k, 1], sos[k, 2], sos[k, 4], sos[k, 5]
        z1 = state[offset + 2 * k]
        z2 = state[offset + 2 * k + 1]
        out = b0 * y + z1
        state[offset + 2 * k] = b1 * y - a1 * out + z2
        state[offset + 2 * k + 1] = b2 * y - a2 * out
        y = out
    return y


@numba.njit(cache=True, inline="always")
def _seat_comfort(veh, veh_st, ws, cf, sc, va, i, wind_mode, on_deck):
    """Weighted accelerations at the driver's seat of vehicle i (bridgesim.vehicles.comfort): Wk of
    the vertical z'' + xi theta'' + eta phi'', Wd of the lateral
    d (p'' + e alpha'') - h_s phi'' + g phi (the road surface's lateral acceleration, e above
    the twisting deck's reference point, at the start of the step); their squares and
    fourth powers summed on the deck. The filters run off the deck too, so they have
    settled."""
    xi, eta, hs = veh.seat[i, 0], veh.seat[i, 1], veh.seat[i, 2]
    az = veh_st.ua[i, 0] + xi * veh_st.ua[i, 1] + eta * veh_st.ua[i, 2]
    p_acc = 0.0
    if wind_mode != 0:
        k, fr = _wind_point_bracket(ws.xf[i], va, sc.pddw.size)
        p_acc = sc.pddw[k] * (1 - fr) + sc.pddw[k + 1] * fr
        p_acc += cf.road_height * (sc.addw[k] * (1 - fr) + sc.addw[k + 1] * fr)
    ay = veh.dsign[i] * p_acc - hs * veh_st.ua[i, 2] + cf.gravity * veh_st.u[i, 2]
    n_sec = cf.sos_k.shape[0]
    wz = _section_cascade(cf.sos_k, az, veh_st.seat_filter[i], 0)
    wy = _section_cascade(cf.sos_d, ay, veh_st.seat_filter[i], 2 * n_sec)
    if on_deck:
        rec = veh_st.records[i]
        rec[R_AWZ_SQ] += wz * wz
        rec[R_AWZ_4] += wz * wz * wz * wz
        rec[R_AWY_SQ] += wy * wy
        rec[R_AWY_4] += wy * wy * wy * wy


@numba.njit(cache=True, inline="always")
def _safety_records(veh, veh_st, ws, i, rec, t, mu, unilateral, aerodynamic):
    """Load-transfer ratios (per axle: wheels 2a, 2a + 1 are its left and right; and of
    the whole vehicle), the side-slip index |F_y| / (mu sum F) and the relative wind, with
    the time and the front bumper's x of each maximum. A vehicle whose |LTR| reaches 1
    has overturned (only wind can do that here, so it is looked for with vehicle
    aerodynamics on): the time is recorded and, with unilateral contact (where nothing
    would hold it), it is carried on as its static loads.

    Unit by unit (an articulated vehicle's tractor, unit 1, and semitrailer, unit 2): the
    LTR of each unit's axles together, and the first time it reaches 1 (the unit's
    windward wheels all off the road). With the fifth wheel free in roll
    (``units_free``) nothing but its own weight holds such a unit: with unilateral contact
    it has tipped once its windward wheels are all off and lifted by ``unit_tip_lift``
    (a wheel hop falls back before that), the time is recorded and the vehicle is carried
    on as its static loads; with the fifth wheel rigid the coupling holds it (the whole
    vehicle's balance decides)."""
    total, left, right = 0.0, 0.0, 0.0
    left1, right1, left2, right2 = 0.0, 0.0, 0.0, 0.0
    for a in range(veh.nw[i] // 2):
        fl = ws.fc[i, 2 * a]
        fr_ = ws.fc[i, 2 * a + 1]
        left += fl
        right += fr_
        if veh.wunit[i, 2 * a] == 0:
            left1 += fl
            right1 += fr_
        else:
            left2 += fl
            right2 += fr_
        axle = fl + fr_
        if axle > 0.0:
            ltr = abs(fl - fr_) / axle
            if ltr > rec[R_LTR_MAX]:
                rec[R_LTR_MAX] = ltr
                rec[R_T_LTR_MAX] = t
                rec[R_X_LTR_MAX] = ws.xf[i]
    total = left + right
    if total > 0.0:
        # the whole vehicle tips when nothing would hold it (unilateral contact); a unit
        # only when the fifth wheel is also free in roll
        if _ltr_record(rec, t, left, right, R_LTR_VEHICLE_MAX, R_T_OVERTURN, aerodynamic) and unilateral:
            veh_st.force_only[i] = True
        unit_tips = unilateral and veh.units_free[i]
        if _ltr_record(rec, t, left1, right1, R_LTR_UNIT1_MAX, R_T_UNIT1_OVER, aerodynamic) and unit_tips:
            _unit_tip(veh, veh_st, ws, i, rec, t, 0, R_T_UNIT1_TIP)
        if _ltr_record(rec, t, left2, right2, R_LTR_UNIT2_MAX, R_T_UNIT2_OVER, aerodynamic) and unit_tips:
            _unit_tip(veh, veh_st, ws, i, rec, t, 1, R_T_UNIT2_TIP)
        ssi = abs(ws.fy[i]) / (mu * total)
        if ssi > rec[R_SSI_MAX]:
            rec[R_SSI_MAX] = ssi
            rec[R_T_SSI_MAX] = t
            rec[R_X_SSI_MAX] = ws.xf[i]
    if ws.vrel[i] > rec[R_V_REL_MAX]:
        rec[R_V_REL_MAX] = ws.vrel[i]


@numba.njit(cache=True, inline="always")
def _ltr_record(rec, t, left, right, r_ltr, r_over, aerodynamic):
    """The LTR of a set of axles (the whole vehicle's or one unit's) from their left and
    right tyre forces: its maximum in record ``r_ltr`` and the first time it reaches 1 in
    ``r_over``; True while it is at 1 (looked for with vehicle aerodynamics on; see
    :func:`_safety_records`)."""
    total = left + right
    at_one = False
    if total > 0.0:
        ltr = abs(left - right) / total
        if ltr > rec[r_ltr]:
            rec[r_ltr] = ltr
        at_one = aerodynamic and ltr >= 1.0 - 1e-9
        if at_one and np.isnan(rec[r_over]):
            rec[r_over] = t
    return at_one


@numba.njit(cache=True, inline="always")
def _wheel_gap(veh, veh_st, ws, i, w):
    """Height of wheel w of vehicle i above the point where its unstretched tyre meets the
    road [m] (positive off the road)."""
    return veh_st.u[i, veh.wdof[i, w]] - ws.wr[i, w]


@numba.njit(cache=True, inline="always")
def _unit_tip(veh, veh_st, ws, i, rec, t, unit, r_tip):
    """A unit free in roll whose windward wheels are all off: it has tipped once the lowest
    of them is ``unit_tip_lift`` above the point where its unstretched tyre meets the road;
    the time goes into ``r_tip`` and the vehicle is carried on as its static loads."""
    lowest = np.inf
    for w in range(veh.nw[i]):
        if veh.wunit[i, w] == unit and ws.lift[i, w]:
            gap = _wheel_gap(veh, veh_st, ws, i, w)
            if gap < lowest:
                lowest = gap
    if lowest >= veh.unit_tip_lift[i] and np.isnan(rec[r_tip]):
        rec[r_tip] = t
        veh_st.force_only[i] = True


@numba.njit(cache=True, inline="always")
def _wheel_records(veh, veh_st, ws, i, unilateral):
    """Vehicle i's per-wheel records of an accepted step on the deck: load sums for the
    dynamic load coefficient, smallest load ratio, lift-offs, time off the road and the
    largest gap (wheel above the point where its unstretched tyre meets the road)."""
    for w in range(veh.nw[i]):
        f = ws.fc[i, w]
        wr = veh_st.wheel_records[i, w]
        dev = f - veh.fstat[i, w]
        wr[W_STEPS] += 1.0
        wr[W_DEV_SUM] += dev
        wr[W_DEV_SQ_SUM] += dev * dev
        ratio = f / veh.fstat[i, w]
        if ratio < wr[W_RATIO_MIN]:
            wr[W_RATIO_MIN] = ratio
        off = _wheel_off(ws, i, w, unilateral)
        if off:
            if not veh_st.lifted[i, w]:
                wr[W_LIFT_OFFS] += 1.0
            wr[W_LIFT_STEPS] += 1.0
            gap = _wheel_gap(veh, veh_st, ws, i, w)
            if gap > wr[W_GAP_MAX]:
                wr[W_GAP_MAX] = gap
        veh_st.lifted[i, w] = off


@numba.njit(cache=True, inline="always")
def _envelopes(g, env, q, acc):
    """Running extremes of the deck fields of modal state q at the grid of projection g."""
    _envelope(g.aT, g.modes_a, q, env.lo[0], env.hi[0], acc)
    _envelope(g.bT, g.modes_b, q, env.lo[1], env.hi[1], acc)
    _envelope(g.cT, g.modes_c, q, env.lo[2], env.hi[2], acc)


@_kernel_step
def predict_vehicles(
    veh, veh_in, veh_st, road, xs, wind, wind_in, va, sc, ws, hermite, dt_traffic, tau, s, a0, a1, dt, aerodynamic,
    wind_bracket, qd,
):  # fmt: skip
    """Step 3 of a substep for every vehicle in the model: kinematics and wheel geometry,
    the Newmark predictor and, with vehicle aerodynamics, the relative wind's loads."""
    for i in range(veh_in.active.size):
        if not veh_in.active[i]:
            continue
        _vehicle_kinematics(veh, veh_in, road, xs, sc, ws, i, hermite, dt_traffic, tau, s)
        _vehicle_predictor(veh, veh_st, sc, ws, i, a0, a1, dt)
        if aerodynamic and not veh_st.force_only[i]:
            _vehicle_aero_loads(veh, wind, wind_in, va, sc, ws, i, road.deck_length, wind_bracket, qd)


@_kernel_step
def tyre_pass(veh, veh_in, veh_st, sc, ws, a1, unilateral):
    """Every vehicle's tyre forces of a fixed-point pass, lumped onto the station fields;
    False when a vehicle's contact problem has no solution."""
    for i in range(veh_in.active.size):
        if veh_in.active[i] and not _tyre_forces_and_lumping(veh, veh_st, sc, ws, i, a1, unilateral):
            return False
    return True


def deck_paths(wind):
    """:func:`advance`'s last two arguments for ``wind``: ``(unsteady_deck, substep_deck)``.

    Each is True where a run takes that path (the unsteady deck model; the substep deck
    step) and None where it does not. numba compiles one specialisation of ``advance`` per
    argument types and prunes a branch on an argument of type none before typing it
    (``numba.core.analysis.dead_branch_prune``), so the default run (the quasi-steady
    deck, the multi-rate step) compiles neither path's steps: a shorter first compile
    (docs/performance-log.md, "The deck's paths compiled out"). A run that takes one
    compiles its own specialisation once, the steps both share coming from numba's cache.

    Parameters
    ----------
    wind : Wind
        The run's deck aerodynamics.

    Returns
    -------
    (unsteady_deck, substep_deck) : (True or None, True or None)
    """
    with_wind = wind.mode != 0
    unsteady_deck = True if with_wind and wind.unsteady else None
    substep_deck = True if with_wind and not wind.multirate else None
    return unsteady_deck, substep_deck


# ---------------------------------------------------------------------------------------
# nogil: SUMO may step in another thread meanwhile (bridgesim.traffic.sumo.SteppedAhead).
# _nrt=False: the kernel allocates nothing (its scratch comes in preallocated), so it needs
# no reference counting; with it, numba counts a reference up and down for every array
# taken out of a bundle inside the loops, which made the step 3.5 times dearer (measured
# with benchmarks/bench_solver.py: 348 against 97 us per step with 106 vehicles).
@numba.njit(
    cache=True, error_model="numpy", nogil=True, _nrt=False, no_cfunc_wrapper=True, pipeline_class=KernelCompiler
)
def advance(
    t_start, num, bridge, bridge_st, wind, wind_in, veh, veh_in, veh_st, road, env, sc, ws, va, cf, ds,
    unsteady_deck, substep_deck,
):  # fmt: skip
    """Advance the coupled system by ``num.n_sub`` steps of ``num.dt`` (one traffic step).

    Deck motion under the wheels and tyre loads on the modes both go through the station
    fields: the trial state is expanded once into (h, h', alpha) at the stations, each
    wheel reads its element's end values with Hermite weights, and each tyre force is
    lumped back onto the same end values (the transpose), which the station shapes then
    project onto the modes. That costs O(stations x modes) + O(wheels) per pass instead
    of O(wheels x modes); it is the same interpolation, so the same discrete equations.

    Parameters
    ----------
    t_start : float
        Structural time of the current state [s].
    num, bridge, wind, veh, road : Numerics, Bridge, Wind, Vehicles, Road
        Parameters.
    wind_in, veh_in : WindInputs, VehicleInputs
        Set by the caller between calls: the turbulence record's window and the deck's
        occupancy; the slots in the model and their traffic frames.
    bridge_st, veh_st, env : BridgeState, VehicleState, Envelopes
        State, updated in place: the modal state; the vehicles' state and records; the
        running extremes at the envelope grid.
    va : VehicleAero
        The vehicles' aerodynamic coefficients (read when ``num.vehicle_aero``).
    cf : Comfort
        The ride-comfort weightings at the structural step.
    sc, ws, ds : Scratch, WheelScratch, DeckStepScratch
        Work arrays (``ds``: the multi-rate deck step's).
    unsteady_deck, substep_deck : True or None
        The deck's paths this run takes, from :func:`deck_paths`: the unsteady deck model;
        the substep deck step. None compiles the path out of this specialisation.

    Returns
    -------
    (status, substep, iterations_max) : (int, int, int)
        A :class:`Status` value, the substep it refers to, the most fixed-point passes any
        substep took.
    """
    dt, dt_traffic, n_sub = num.dt, num.dt_traffic, num.n_sub
    nv = veh_in.active.size
    a0 = 4.0 / (dt * dt)
    a1 = 2.0 / dt
    omega, zeta = bridge.omega, bridge.zeta
    q, qd, qdd = bridge_st.q, bridge_st.qd, bridge_st.qdd
    for j in range(omega.size):
        sc.kb[j] = omega[j] * omega[j] + a0 + a1 * 2.0 * zeta[j] * omega[j]
    # the paths' tests start with their argument (unsteady_deck, substep_deck): numba prunes
    # a branch on an argument of type none before typing, so a path this run does not take
    # is not compiled into its specialisation (deck_paths)
    if unsteady_deck is not None and wind.mode != 0 and wind.unsteady:  # the aerodynamic mass joins the modes' own
        for j in range(omega.size):
            sc.kb[j] = omega[j] * omega[j] + (1.0 - wind.M_se[j, j]) * a0 + a1 * 2.0 * zeta[j] * omega[j]
    n_active = 0
    for i in range(nv):
        if veh_in.active[i]:
            n_active += 1
    it_max = 0
    # the staggered coupling solves the deck with the multi-rate step's linear aeroelastic
    # terms directly (S), so its one pass leaves out only the vehicles' part of the coupling
    direct_deck = num.staggered and wind.mode != 0 and wind.multirate
    if wind.multirate and wind.traffic:  # the occupancy changed: the kept samples' loads with it
        ds.combined[0] = 0
        ds.combined[1] = 0
    # the road under every wheel for the whole traffic step, vehicle by vehicle
    for i in range(nv):
        if veh_in.active[i]:
            _road_sweep(veh, veh_in, road, ws, i, n_sub, dt_traffic)
    for s in range(n_sub):
        t = t_start + (s + 1) * dt
        tau = (s + 1) / n_sub
        # 1-2. wind at the points and the deck's start-of-step state where forces act
        with_vehicle_loads = num.vehicle_aero and wind.mode != 0 and n_active > 0
        fr_wind = 0.0
        if unsteady_deck is not None and wind.mode != 0 and wind.unsteady:  # the unsteady model's, by the admittance
            if not unsteady_still_loads(wind, wind_in, ds, bridge_st, t, dt):
                return Status.WIND_OUT_OF_RECORD, s, it_max
        elif wind.mode != 0 and wind.multirate:
            # the still deck's loads of the substep (the vehicles read the wind and the
            # deck's lateral rate at their own two points: _vehicle_aero_loads)
            fr_wind = multirate_still_loads(wind, wind_in, ds, t)
            if fr_wind < 0.0:
                return Status.WIND_OUT_OF_RECORD, s, it_max
        elif substep_deck is not None and wind.mode != 0:
            if not _wind_at_points(wind, wind_in, t, sc.uw, sc.ww, sc.vw, num.vehicle_aero):
                return Status.WIND_OUT_OF_RECORD, s, it_max
            _expand(wind.points, q, sc.hw0, sc.pw0, sc.aw0)
            _expand(wind.points, qd, sc.hdw0, sc.pdw0, sc.adw0)
        if n_active > 0:
            _expand(bridge.stations, q, sc.H0, sc.G0, sc.A0)
            _expand(bridge.stations, qd, sc.Hd0, sc.Gd0, sc.Ad0)
            if wind.mode != 0:  # the deck's lateral acceleration under the vehicles (comfort)
                _project(wind.points.bT, wind.points.modes_b, qdd, sc.pddw)
                _project(wind.points.cT, wind.points.modes_c, qdd, sc.addw)
        # the wind record's columns around t, read by the vehicles (multi-rate step)
        wind_bracket = _record_bracket(wind, wind_in, t)
        # 3. vehicles: kinematics at this substep, wheel geometry, Newmark predictor
        hermite = _hermite_weights(tau, dt_traffic)
        if with_vehicle_loads:
            for k in range(sc.Dv.size):
                sc.Dv[k] = 0.0
                sc.Mv[k] = 0.0
        predict_vehicles(
            veh, veh_in, veh_st, road, bridge.xs, wind, wind_in, va, sc, ws, hermite, dt_traffic, tau, s, a0, a1, dt,
            num.vehicle_aero, wind_bracket, qd,
        )  # fmt: skip
        if wind.mode != 0 and wind.multirate:  # the explicit loads, once a substep
            multirate_explicit_loads(wind, wind_in, ds, q, qd, qdd, dt, fr_wind, with_vehicle_loads)
        # bridge predictor
        for j in range(omega.size):
            sc.rhs_b[j] = a0 * q[j] + 4.0 / dt * qd[j] + qdd[j] + 2.0 * zeta[j] * omega[j] * (a1 * q[j] + qd[j])
            sc.q_new[j] = q[j] + dt * qd[j] + 0.25 * dt * dt * qdd[j]
        if unsteady_deck is not None and wind.mode != 0 and wind.unsteady:
            for j in range(omega.size):
                inertia = a0 * q[j] + 4.0 / dt * qd[j] + qdd[j]
                sc.rhs_b[j] = (1.0 - wind.M_se[j, j]) * inertia + 2.0 * zeta[j] * omega[j] * (a1 * q[j] + qd[j])
        if direct_deck:
            _direct_deck_rhs(omega, zeta, wind, ds, bridge_st, a0, a1, dt)
        # 4. fixed-point passes
        converged = False
        change_prev = np.inf
        one_pass = num.staggered and s > 0  # the first substep iterates: it measures the contraction
        for it in range(num.max_iterations):
            for j in range(omega.size):
                sc.Q[j] = 0.0
            if direct_deck:
                pass  # the deck's aerodynamic loads are in ds.rhs_direct and S
            elif wind.mode != 0 and wind.multirate:
                _multirate_deck_forces(wind, sc, ds, q, qd, a1)
                if unsteady_deck is not None and wind.unsteady:
                    unsteady_pass_loads(wind, sc, ds, bridge_st, a0, a1, dt)
            elif substep_deck is not None and wind.mode != 0:
                substep_deck_forces(wind, wind_in, sc, sc.q_new, a1, with_vehicle_loads)
            if n_active > 0:
                _expand(bridge.stations, sc.q_new, sc.H, sc.G, sc.A)
                for k in range(sc.FH.size):
                    sc.FH[k] = 0.0
                    sc.FG[k] = 0.0
                    sc.FA[k] = 0.0
            if not tyre_pass(veh, veh_in, veh_st, sc, ws, a1, num.unilateral):
                return Status.CONTACT_NOT_SOLVED, s, it_max
            if n_active > 0:
                _lump(bridge.stations, sc.FH, sc.FG, sc.FA, sc.Q, sc.Q_acc)
            if direct_deck:
                change, scale = _modal_solve(wind.S_inv, ds.rhs_direct, q, sc)
            else:
                change, scale = _modal_update(bridge, sc)
            if it + 1 > it_max:
                it_max = it + 1
            # a-posteriori error of a linearly contracting fixed point: with the contraction
            # c estimated from two successive changes, the distance to the solution is at
            # most change * c / (1 - c) (c ~ 5e-4 here, so this saves the pass that would
            # only confirm the previous one). Accepting after one pass with the rate of an
            # earlier step was tried and rejected: at tolerance 1e-8 it moved a 180 s Case 3
            # response by 5e-4 relative, far beyond what the tolerance promises, while this
            # rule stays within 1e-8 of a 1e-13 solution; so every step measures its own.
            # The staggered coupling (num.staggered) accepts the first pass, its error the
            # splitting error that the second pass would correct (docs/staggered.md), but
            # for the first substep, whose passes measure the contraction it relies on.
            remaining = change
            if it > 0 and change < change_prev:
                contraction = change / change_prev
                remaining = change * contraction / (1.0 - contraction)
            # the staggered coupling's guard: the first correction's contraction, the second
            # pass's change over the first's, read only where the first change is far enough
            # above round-off (a tight tolerance lets it come close: the second change is
            # then round-off, whose ratio says nothing)
            if (
                num.staggered
                and it == 1
                and change_prev > _CONTRACTION_NOISE_FLOOR * scale / num.staggered_max_contraction
                and change > num.staggered_max_contraction * change_prev
            ):
                sc.guard_contraction[0] = change / change_prev
                return Status.COUPLING_TOO_STIFF, s, it_max
            change_prev = change
            if one_pass or remaining <= num.tolerance * scale:
                converged = True
                break
        if not converged:
            return Status.NOT_CONVERGED, s, it_max
        # 5. accept the step
        if unsteady_deck is not None and wind.mode != 0 and wind.unsteady:
            unsteady_accept(wind, ds, bridge_st, sc.q_new, dt)
        if not _accept_bridge(bridge_st, sc, a0, a1, dt, num.q_limit):
            return Status.DIVERGED, s, it_max
        if not accept_vehicles(
            veh, veh_in, veh_st, ws, a0, a1, dt, num.unilateral, t, va.mu, num.vehicle_aero, cf, sc, va, wind.mode
        ):
            return Status.DIVERGED, s, it_max
        _envelopes(bridge.envelope, env, q, sc.env_acc)
    return Status.OK, n_sub, it_max
