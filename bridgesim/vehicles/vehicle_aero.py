"""Crosswind on the vehicles: relative wind, aerodynamic loads, critical wind speeds.

Relative wind (axes of docs/architecture.md: x along the span, y downwind, z up). The air
at a vehicle moves with (v, U + u, w); the vehicle with (d V, p', h') (d = +1 eastbound,
-1 westbound; p', h' the deck's motion under it). In the vehicle's frame the flow comes
from ahead with ``H = V - d v`` and across, towards the vehicle's left, with
``C = d (U + u - p')``; the relative speed is ``V_r = sqrt(H^2 + C^2)`` (the vertical
component is left out) and the yaw angle ``psi = atan2(C, H)``: 0 for a head wind, 90 deg
for a pure crosswind on a parked vehicle, positive when the wind pushes the vehicle to its
left. With the wind from the south (U > 0) an eastbound vehicle has psi > 0, a westbound
one psi < 0: the two directions see the crosswind from opposite sides.

Loads (quasi-steady, ``q = rho V_r^2 / 2``, reference area A and height h of the class)::

    side force (to the vehicle's left)   F_S = q A C_S(psi)
    lift (up)                            F_L = q A C_L(psi)
    rolling moment (overturning, about the road-level centreline, towards the leeward side)
                                         M_R = q A h C_R(psi)
    pitching moment (nose up)            M_P = q A h C_P(psi)

C_S and C_R are odd in psi, C_L and C_P even; the tables cover 0-90 deg and a wind from
behind (|psi| > 90 deg) is mirrored. Drag and yawing moment have no degree of freedom in
the vehicle models (speeds come from SUMO; lateral equilibrium is quasi-static) and are
not applied.

Path into the structure: lift, rolling and pitching moment act on the vehicle bodies
(the roll moment raises the windward wheels, so the vertical tyre loads carry it); the
side force reaches the deck through the tyres, laterally at road level, with the torque
``e F_y`` about the deck's reference point (e the road's height above it).

Critical wind (:func:`critical_wind_speeds`): with a mean crosswind U perpendicular to a
vehicle at speed V, ``V_r^2 = V^2 + U^2`` and ``psi = atan(U / V)``. The vehicle overturns
when the rolling moment reaches the restoring moment of its weight less its lift,
``M_R = (W - F_L) b / 2`` (b the track), and slides when ``|F_S| = mu (W - F_L)``; both
are static balances of the same coefficients (Baker 1986, 1987). In the linear vehicle
models the balance of the whole vehicle holds whatever the suspension, so the vehicle's
load-transfer ratio ``LTR = (F_left - F_right) / (F_left + F_right) = 2 M_R / (b (W - F_L))``
reaches 1 exactly there.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import parameters as P
from ..compiled import plain_njit

#: this module's compiled functions (never force-inlined: bridgesim.compiled)
_compiled = plain_njit()

#: the coefficient rows of a table, in order
COEFFICIENTS = ("C_S", "C_L", "C_R", "C_P")


class VehicleAeroError(ValueError):
    """A coefficient table or aerodynamic parameter set that cannot be used."""


@dataclass(frozen=True)
class CoefficientTable:
    """Coefficient curves of one vehicle class over the yaw angle.

    Attributes
    ----------
    yaw_rad : ndarray
        Yaw angles, increasing from 0 to pi/2 [rad].
    values : ndarray
        (4, angles): C_S, C_L, C_R, C_P [-] (per side area; moments per area and height).
    source : str
        Where the curves come from.
    """

    yaw_rad: np.ndarray
    values: np.ndarray
    source: str

    def at(self, psi) -> np.ndarray:
        """C_S, C_L, C_R, C_P at yaw angles ``psi`` [rad] (odd and even parts, mirrored
        beyond 90 deg); shape (4, len(psi))."""
        psi = np.atleast_1d(np.asarray(psi, dtype=float))
        out = np.empty((4, psi.size))
        for k, a in enumerate(psi):
            out[:, k] = coefficients_at(self.yaw_rad, self.values, a)
        return out


def assumed_coefficients(
    name: str,
    params: dict | None = None,
    yaw_deg=P.VEHICLE_AERO_YAW_GRID_DEG,
    curve: str = P.VEHICLE_AERO_YAW_CURVE,
    plateau_yaw_deg: float = P.VEHICLE_AERO_PLATEAU_YAW_DEG,
):
    """The assumed curves of class ``name`` (parameters.VEHICLE_AERO; grade [A]).

    ``C_S = C_S90 sin(phi)``, ``C_L = C_L0 + (C_L90 - C_L0) sin^2(phi)``,
    ``C_R = C_S cp_height / height``, ``C_P = 0``, with ``phi = psi`` for ``curve``
    "sine" and ``phi = 90 deg min(psi / psi_p, 1)`` for "plateau": the curves reach their
    90-degree values at ``plateau_yaw_deg`` (psi_p) [deg] and stay there, the form that
    rises steeply at small yaw and flattens (parameters.VEHICLE_AERO_YAW_CURVE).

    Returns
    -------
    CoefficientTable

    Examples
    --------
    >>> t = assumed_coefficients("truck_unloaded")
    >>> [round(float(c), 3) for c in t.at(np.radians(90.0))[:, 0]]  # C_S, C_L, C_R, C_P
    [1.0, 0.4, 0.575, 0.0]
    """
    p = P.VEHICLE_AERO[name] if params is None else params
    psi = np.radians(np.asarray(yaw_deg, dtype=float))
    if curve == "sine":
        s = np.sin(psi)
    elif curve == "plateau":
        s = np.sin(0.5 * np.pi * np.minimum(psi / np.radians(plateau_yaw_deg), 1.0))
    else:
        raise VehicleAeroError(f"yaw curve {curve!r}: allowed 'sine' or 'plateau'")
    cs = p["C_S90"] * s
    cl = p["C_L0"] + (p["C_L90"] - p["C_L0"]) * s**2
    cr = cs * p["cp_height_m"] / p["height_m"]
    return CoefficientTable(psi, np.vstack([cs, cl, cr, np.zeros_like(psi)]), "assumed [A] (parameters.VEHICLE_AERO)")


def read_coefficients(path) -> dict:
    """Measured coefficient curves from a CSV file: one table per class.

    Columns ``class``, ``yaw_deg`` (0 to 90, increasing within a class), ``C_S``, ``C_L``,
    ``C_R``, ``C_P`` (per side area; moments per area and height, about the road-level
    point under the centre of pressure). A class missing from the file keeps its assumed
    curves.

    Raises
    ------
    VehicleAeroError
        Naming the file, the column or the class and the value at fault.
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise VehicleAeroError(f"{path}: coefficient file not found")
    try:
        frame = pd.read_csv(path)
    except (ValueError, pd.errors.ParserError) as err:
        raise VehicleAeroError(f"{path}: not a readable CSV file ({err})") from None
    need = ("class", "yaw_deg", *COEFFICIENTS)
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise VehicleAeroError(f"{path}: missing column(s) {', '.join(missing)} (need {', '.join(need)})")
    tables = {}
    for name, part in frame.groupby("class"):
        if name not in P.VEHICLE_CLASSES:
            raise VehicleAeroError(f"{path}: unknown class {name!r} (known: {', '.join(P.VEHICLE_CLASSES)})")
        try:
            yaw = part["yaw_deg"].to_numpy(dtype=float)
            values = part[list(COEFFICIENTS)].to_numpy(dtype=float).T
        except ValueError as err:
            raise VehicleAeroError(f"{path}: class {name!r} holds a value that is not a number ({err})") from None
        if not np.all(np.isfinite(values)) or not np.all(np.isfinite(yaw)):
            raise VehicleAeroError(f"{path}: class {name!r} has a non-finite coefficient or angle")
        if yaw.size < 2 or yaw[0] != 0.0 or yaw[-1] != 90.0 or np.any(np.diff(yaw) <= 0):
            raise VehicleAeroError(
                f"{path}: class {name!r}: yaw_deg must increase from 0 to 90 (got {yaw.min():g} to {yaw.max():g})"
            )
        if values[0, 0] != 0.0 or values[2, 0] != 0.0:
            raise VehicleAeroError(
                f"{path}: class {name!r}: C_S and C_R must be 0 at yaw 0 (a head wind has no side; got "
                f"C_S {values[0, 0]:g}, C_R {values[2, 0]:g})"
            )
        tables[name] = CoefficientTable(np.radians(yaw), values, f"{path.name}")
    return tables


def coefficient_tables(
    coefficients_file=None,
    curve: str = P.VEHICLE_AERO_YAW_CURVE,
    plateau_yaw_deg: float = P.VEHICLE_AERO_PLATEAU_YAW_DEG,
    scales: dict | None = None,
) -> dict:
    """Every class's table: measured ones from the file where given, else assumed (of the
    yaw ``curve``, :func:`assumed_coefficients`); then each coefficient times its factor
    in ``scales`` ({"C_S": .., "C_L": .., "C_R": ..}, default 1: the tables as they are).

    The factors are the uncertainty bands' handles (parameters.ASSUMPTION_BANDS): each
    scales its own curve, assumed or measured, so C_R's factor moves the rolling moment
    alone, not the side force it was formed from.
    """
    tables = {
        name: assumed_coefficients(name, curve=curve, plateau_yaw_deg=plateau_yaw_deg) for name in P.VEHICLE_CLASSES
    }
    if coefficients_file:
        tables.update(read_coefficients(coefficients_file))
    factors = np.ones(len(COEFFICIENTS))
    for key, factor in (scales or {}).items():
        factors[COEFFICIENTS.index(key)] = float(factor)
    if np.any(factors != 1.0):  # the tables untouched otherwise: the same numbers, bit for bit
        tables = {
            name: CoefficientTable(t.yaw_rad, t.values * factors[:, None], f"{t.source}, scaled {factors[:3].tolist()}")
            for name, t in tables.items()
        }
    return tables


def scenario_tables(vehicles) -> dict:
    """:func:`coefficient_tables` of a scenario's ``[vehicles]`` section."""
    return coefficient_tables(
        vehicles.aero_coefficients_file,
        vehicles.aero_yaw_curve,
        vehicles.aero_plateau_yaw_deg,
        {
            "C_S": vehicles.aero_side_force_scale,
            "C_L": vehicles.aero_lift_scale,
            "C_R": vehicles.aero_rolling_moment_scale,
        },
    )


@_compiled
def coefficients_at(yaw_grid, values, psi):
    """(C_S, C_L, C_R, C_P) at yaw angle psi [rad], linear in the table; odd rows (S, R)
    carry the sign of psi, and |psi| > pi/2 (a wind from behind) reads the mirror angle."""
    a = abs(psi)
    if a > 0.5 * np.pi:
        a = np.pi - a
    n = yaw_grid.size
    if a >= yaw_grid[n - 1]:
        k, fr = n - 2, 1.0
    else:
        k = np.searchsorted(yaw_grid, a, side="right") - 1
        if k < 0:
            k = 0
        fr = (a - yaw_grid[k]) / (yaw_grid[k + 1] - yaw_grid[k])
    sign = 1.0 if psi >= 0.0 else -1.0
    cs = sign * (values[0, k] * (1 - fr) + values[0, k + 1] * fr)
    cl = values[1, k] * (1 - fr) + values[1, k + 1] * fr
    cr = sign * (values[2, k] * (1 - fr) + values[2, k + 1] * fr)
    cp = values[3, k] * (1 - fr) + values[3, k + 1] * fr
    return cs, cl, cr, cp


@_compiled
def relative_wind(crosswind, along_span, deck_lateral_rate, direction, speed):
    """(V_r [m/s], psi [rad]) of the relative wind at a vehicle.

    Parameters
    ----------
    crosswind : float
        U + u at the vehicle [m/s] (+ downwind).
    along_span : float
        v at the vehicle [m/s] (+ along x).
    deck_lateral_rate : float
        p' of the deck under the vehicle [m/s].
    direction : float
        +1 eastbound, -1 westbound.
    speed : float
        The vehicle's speed along its direction of travel [m/s].
    """
    head = speed - direction * along_span
    cross = direction * (crosswind - deck_lateral_rate)
    return np.sqrt(head * head + cross * cross), np.arctan2(cross, head)


def vehicle_loads(table: CoefficientTable, params: dict, v_rel, psi, rho: float = P.AIR_DENSITY, factor: float = 1.0):
    """Aerodynamic loads on a vehicle (the formulas of the module docstring).

    Returns
    -------
    dict
        ``side_force`` (to its left) [N], ``lift`` [N], ``rolling_moment`` (overturning,
        towards the leeward side) [N m], ``pitching_moment`` [N m].
    """
    c = table.at(psi)
    q = 0.5 * rho * np.asarray(v_rel, dtype=float) ** 2 * params["side_area_m2"] * factor
    h = params["height_m"]
    return {"side_force": q * c[0], "lift": q * c[1], "rolling_moment": q * h * c[2], "pitching_moment": q * h * c[3]}


# ---------------------------------------------------------------------------------------
# the vehicle models' side of it
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VehicleAeroSetup:
    """What the coupled solver needs for the vehicles' aerodynamic loads.

    Attributes
    ----------
    tables : dict
        {class name: CoefficientTable}.
    params : dict
        {class name: parameter set of parameters.VEHICLE_AERO}.
    rho : float
        Air density [kg/m^3].
    mu : float
        Tyre-road friction coefficient of the side-slip index [-].
    road_height : float
        Road surface above the deck's reference point [m].
    lane_factors : dict
        {"windward": factor, "leeward": factor} [-].
    """

    tables: dict
    params: dict
    rho: float = P.AIR_DENSITY
    mu: float = P.FRICTION_COEFFICIENTS["dry"]
    road_height: float = P.ROAD_ABOVE_SHEAR_CENTRE_M
    lane_factors: dict = None

    def __post_init__(self):
        if self.lane_factors is None:
            object.__setattr__(self, "lane_factors", dict(P.VEHICLE_AERO_LANE_FACTORS))

    @classmethod
    def default(cls, coefficients_file=None, tables=None, **kw) -> VehicleAeroSetup:
        """``tables`` (default: from ``coefficients_file`` where it has them, else assumed)
        with the parameters of parameters.VEHICLE_AERO."""
        tables = coefficient_tables(coefficients_file) if tables is None else tables
        return cls(tables, {k: dict(v) for k, v in P.VEHICLE_AERO.items()}, **kw)

    def stacked(self, names):
        """(yaw [rad], tables (len(names), 4, angles)) on the union of the classes' angles."""
        yaw = np.unique(np.concatenate([self.tables[n].yaw_rad for n in names]))
        out = np.empty((len(names), 4, yaw.size))
        for c, n in enumerate(names):
            t = self.tables[n]
            for r in range(4):
                out[c, r] = np.interp(yaw, t.yaw_rad, t.values[r])
        return yaw, out

    def load_shapes(self, model) -> np.ndarray:
        """:func:`load_shapes` of a model with its class's parameters."""
        return load_shapes(model, self.params[model.name])


def load_shapes(model, params: dict) -> np.ndarray:
    """Generalised forces of unit lift, unit roll moment and unit pitch moment on a model,
    and of a unit side force where it reaches the roll DOFs.

    Lift acts at each body's centre of pressure (with its share), so on the body's bounce
    and, through its arm to the centre of mass, on its pitch; the moments act on each
    body's roll and pitch with the same shares. Returns (n_dof, 3) in the model's DOFs
    (columns: lift [N], roll moment [N m], pitch moment [N m]).

    The side force goes to the deck at the tyres (lateral equilibrium is quasi-static), so
    about the road-level roll axes it acts through the rolling moment alone, except at a
    fifth wheel that lets the semitrailer roll on its own (``fifth_wheel_roll_stiffness``
    given): there the kingpin takes the part of the semitrailer's side force its yaw
    balance gives it, H_k = s_1 F_S (x_t - x_p) / (x_t - x_k), at the coupling's height
    h_5 above the road (``fifth_wheel_height`` [m], default parameters.FIFTH_WHEEL_HEIGHT_M),
    a roll moment H_k h_5 against the semitrailer's overturning and the same onto the
    tractor (:func:`unit_overturning_margins`, whose balance the solver then meets). For
    such a model a fourth column, per unit side force [N] in the vehicle's frame, is
    returned: (n_dof, 4). With the fifth wheel rigid in roll the two moments cancel on the
    shared roll DOF and there is no fourth column.
    """
    bodies = model.params["bodies"]
    shares = params["body_shares"]
    if len(shares) != len(bodies):
        raise VehicleAeroError(
            f"vehicle {model.name!r}: body_shares {tuple(shares)} must give one share per body ({len(bodies)})"
        )
    cps = (params["cp_behind_front_m"],) if len(bodies) == 1 else P.ARTICULATED_BODY_CP_BEHIND_FRONT_M
    n_full = model.transform.shape[0]
    G = np.zeros((n_full, 3))
    for b, (body, share, cp) in enumerate(zip(bodies, shares, cps)):
        arm = body["cg"] - cp  # the centre of pressure forward of the centre of mass [m]
        G[3 * b + 0, 0] = share
        G[3 * b + 1, 0] = share * arm
        G[3 * b + 2, 1] = share
        G[3 * b + 1, 2] = share
    shapes = model.transform.T @ G
    own_roll = model.params.get("fifth_wheel_roll_stiffness", P.FIFTH_WHEEL_ROLL_STIFFNESS_NM_PER_RAD) is not None
    if len(bodies) == 2 and own_roll:  # the semitrailer's roll a DOF of its own (vehicles.models)
        axles = model.params["axles"]
        x_t = float(np.mean([a["x"] for a in axles if a.get("body", 0) == 1]))
        x_k, x_p = model.params["kingpin"], cps[1]
        moment = shares[1] * (x_t - x_p) / (x_t - x_k) * fifth_wheel_height(model)
        kingpin = np.zeros(n_full)
        kingpin[3 * 1 + 2] = moment  # against the semitrailer's overturning (roll = -h F_y)
        kingpin[3 * 0 + 2] = -moment  # onto the tractor's
        shapes = np.column_stack([shapes, model.transform.T @ kingpin])
    return shapes


def fifth_wheel_height(model) -> float:
    """Height of an articulated vehicle's coupling above the road [m]: its parameter set's
    ``fifth_wheel_height``, else parameters.FIFTH_WHEEL_HEIGHT_M."""
    return float(model.params.get("fifth_wheel_height", P.FIFTH_WHEEL_HEIGHT_M))


def critical_wind_speeds(
    model,
    table: CoefficientTable,
    params: dict,
    speed_ms: float,
    mu: float,
    rho: float = P.AIR_DENSITY,
    factor: float = 1.0,
):
    """Mean crosswind [m/s] at which a vehicle at ``speed_ms`` overturns and slides.

    Static balance of the whole vehicle (module docstring): overturning when
    ``M_R(U) = (W - F_L(U)) b / 2``, sliding when ``F_S(U) = mu (W - F_L(U))``, with
    ``V_r^2 = V^2 + U^2`` and ``psi = atan(U / V)``. Roots by Brent's method over 0-150
    m/s; inf where the balance is not reached there.

    Returns
    -------
    (U_overturn, U_slide) : float, float
    """
    from scipy.optimize import brentq

    weight = model.mass_kg * P.GRAVITY
    track = 2.0 * float(np.max(model.wheel_left_offset))

    def loads(U):
        return vehicle_loads(table, params, np.hypot(speed_ms, U), np.arctan2(U, speed_ms), rho, factor)

    def overturn(U):
        f = loads(U)
        return float(f["rolling_moment"][0] - (weight - f["lift"][0]) * track / 2)

    def slide(U):
        f = loads(U)
        return float(abs(f["side_force"][0]) - mu * (weight - f["lift"][0]))

    out = []
    for g in (overturn, slide):
        out.append(brentq(g, 0.0, 150.0, xtol=1e-10) if g(150.0) > 0 else np.inf)
    return tuple(out)


def unit_overturning_margins(model, params: dict, loads: dict, fifth_wheel_height_m: float | None = None):
    """Each unit's static roll margin of an articulated vehicle with the fifth wheel free
    in roll [N m]: positive while the unit stands, zero when its windward wheels unload.

    The semitrailer (body 1) stands on its own axles and the kingpin; a fifth wheel free in
    roll passes no rolling moment, so the semitrailer's share of the loads must be carried
    by its own axles. The kingpin takes the part of the semitrailer's side force that the
    yaw balance gives it, ``H_k = s_1 F_S (x_t - x_p) / (x_t - x_k)`` (x_p the
    semitrailer's centre of pressure, x_k the kingpin, x_t the mean of its axles, all
    behind the front), at the fifth wheel's height h_5, and its lift by the same levers.
    About the road-level centreline (Baker's static balance, unit by unit)::

        semitrailer:  s_1 M_R - H_k h_5 = (N_t - L_t) b_t / 2
        tractor:      s_0 M_R + H_k h_5 = (N_0 - L_0) b_0 / 2

    with s_b the bodies' load shares (``params["body_shares"]``), N the units' static axle
    loads (the kingpin's static load is on the tractor's axles), L the lift on each unit's
    axles and b its mean track. With equal tracks the two add up to the whole vehicle's
    ``M_R = (W - F_L) b / 2``, so the whole-vehicle criterion is the fifth wheel rigid in
    roll and this one the fifth wheel free: the two bounds of a real coupling.

    Parameters
    ----------
    model : VehicleModel
        A two-body (articulated) model.
    params : dict
        Its aerodynamic parameter set (parameters.VEHICLE_AERO).
    loads : dict
        :func:`vehicle_loads` of the whole vehicle (``side_force``, ``lift``,
        ``rolling_moment``, first entry used) [N, N m].
    fifth_wheel_height_m : float
        Height of the coupling above the road [m] (default: the model's,
        :func:`fifth_wheel_height`).

    Returns
    -------
    dict
        {"tractor": margin, "semitrailer": margin} [N m].
    """
    bodies, axles = model.params["bodies"], model.params["axles"]
    if len(bodies) != 2:
        raise VehicleAeroError(f"vehicle {model.name!r}: unit by unit needs two bodies, it has {len(bodies)}")
    s0, s1 = params["body_shares"]
    if fifth_wheel_height_m is None:
        fifth_wheel_height_m = fifth_wheel_height(model)
    x_p = P.ARTICULATED_BODY_CP_BEHIND_FRONT_M[1]
    x_k = model.params["kingpin"]
    body_of = np.array([a.get("body", 0) for a in axles])
    x_t = float(np.mean([a["x"] for a in axles if a.get("body", 0) == 1]))
    static = model.static_axle_loads() * P.GRAVITY  # [N] per axle
    track = np.array([a["track"] for a in axles])
    side, lift, roll = (float(loads[k][0]) for k in ("side_force", "lift", "rolling_moment"))
    lever = (x_p - x_k) / (x_t - x_k)  # the semitrailer's share on its own axles
    h_k = s1 * side * (x_t - x_p) / (x_t - x_k)
    lift_t = s1 * lift * lever
    lift_0 = s0 * lift + s1 * lift * (1.0 - lever)
    b_0, b_t = float(np.mean(track[body_of == 0])), float(np.mean(track[body_of == 1]))
    n_0, n_t = float(static[body_of == 0].sum()), float(static[body_of == 1].sum())
    sign = 1.0 if roll >= 0.0 else -1.0  # the margins of the leeward side, whichever it is
    return {
        "tractor": (n_0 - lift_0) * b_0 / 2 - sign * (s0 * roll + h_k * fifth_wheel_height_m),
        "semitrailer": (n_t - lift_t) * b_t / 2 - sign * (s1 * roll - h_k * fifth_wheel_height_m),
    }


def unit_critical_wind_speeds(
    model,
    table: CoefficientTable,
    params: dict,
    speed_ms: float,
    rho: float = P.AIR_DENSITY,
    factor: float = 1.0,
    fifth_wheel_height_m: float | None = None,
) -> dict:
    """Mean crosswind [m/s] at which each unit of an articulated vehicle at ``speed_ms``
    overturns with the fifth wheel free in roll (:func:`unit_overturning_margins`), as
    :func:`critical_wind_speeds` does for the whole vehicle; inf where not reached below
    150 m/s.

    Returns
    -------
    dict
        {"tractor": U, "semitrailer": U} [m/s].
    """
    from scipy.optimize import brentq

    def margin(U, unit):
        f = vehicle_loads(table, params, np.hypot(speed_ms, U), np.arctan2(U, speed_ms), rho, factor)
        return unit_overturning_margins(model, params, f, fifth_wheel_height_m)[unit]

    return {
        unit: (brentq(lambda U, u=unit: margin(U, u), 0.0, 150.0, xtol=1e-10) if margin(150.0, unit) < 0 else np.inf)
        for unit in ("tractor", "semitrailer")
    }


def critical_wind_table(
    models=None, speeds_kmh=tuple(range(0, 111, 10)), mu: float = P.FRICTION_COEFFICIENTS["dry"], tables=None
):
    """Critical mean crosswinds of every class over vehicle speeds.

    Returns
    -------
    pandas.DataFrame
        ``class``, ``speed_kmh``, ``U_overturn``, ``U_slide``, ``U_critical`` (the smaller)
        [m/s], ``mode`` ("overturn" or "slide"), and for an articulated vehicle
        ``U_overturn_tractor``, ``U_overturn_semitrailer``: each unit's with the fifth wheel
        free in roll (:func:`unit_critical_wind_speeds`; NaN for one-body classes).
        ``U_critical`` stays the whole vehicle's, the fifth wheel rigid in roll, as the
        solver models it.
    """
    import pandas as pd

    from .models import default_fleet

    models = default_fleet() if models is None else models
    tables = coefficient_tables() if tables is None else tables
    rows = []
    for name, model in models.items():
        for v in speeds_kmh:
            uo, us = critical_wind_speeds(model, tables[name], P.VEHICLE_AERO[name], P.kmh_to_ms(v), mu)
            units = {"tractor": np.nan, "semitrailer": np.nan}
            if len(model.params.get("bodies", ())) == 2:
                units = unit_critical_wind_speeds(model, tables[name], P.VEHICLE_AERO[name], P.kmh_to_ms(v))
            rows.append(
                {
                    "class": name,
                    "speed_kmh": float(v),
                    "U_overturn": uo,
                    "U_slide": us,
                    "U_critical": min(uo, us),
                    "mode": "overturn" if uo <= us else "slide",
                    "U_overturn_tractor": units["tractor"],
                    "U_overturn_semitrailer": units["semitrailer"],
                }
            )
    return pd.DataFrame(rows)


def units_governing(table):
    """:func:`critical_wind_table` with each articulated vehicle's ``U_critical`` the
    smallest of the whole vehicle's and its units' (the fifth wheel free in roll) and
    ``mode`` naming the unit that goes; one-body classes as they are.

    Examples
    --------
    >>> t = units_governing(critical_wind_table(speeds_kmh=[80.0]))
    >>> t.set_index("class").loc["truck_unloaded", "mode"]
    'overturn (semitrailer)'
    """
    out = table.copy()
    for unit in ("tractor", "semitrailer"):
        column = out[f"U_overturn_{unit}"]
        lower = column.notna() & (column < out["U_critical"])
        out.loc[lower, "U_critical"] = column[lower]
        out.loc[lower, "mode"] = f"overturn ({unit})"
    return out


def rule_protection(table, rules=P.WIND_SPEED_RULES, gust_factor: float | None = None, caps_kmh=None):
    """Which classes the speed-limit rules protect: for each band of mean wind and class,
    the class's critical mean wind at the speed it may drive there, against the band's
    upper mean wind raised by the gust factor.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`critical_wind_table` (it must hold the speeds the rules allow).
    rules : sequence of (U_low, U_high, limit_kmh)
        The speed-limit rule.
    gust_factor : float, optional
        Peak gust over mean wind [-]; default ``1 + GUST_PEAK_FACTOR I_u``.
    caps_kmh : dict, optional
        Each class's own speed cap [km/h] (default the SUMO types').

    Returns
    -------
    pandas.DataFrame
        ``U_low``, ``U_high``, ``limit_kmh``, ``class``, ``speed_kmh`` (the smaller of the
        limit and the cap), ``U_critical`` [m/s], ``gust_at_U_high`` [m/s], ``protected``,
        ``margin`` (U_critical over the gust, -).
    """
    import pandas as pd

    g = 1.0 + P.GUST_PEAK_FACTOR * P.TURBULENCE_INTENSITY_U if gust_factor is None else gust_factor
    caps = {c: P.VEHICLE_TYPES[c]["max_speed_kmh"] for c in P.VEHICLE_CLASSES} if caps_kmh is None else caps_kmh
    rows = []
    for lo, hi, limit in rules:
        for name, part in table.groupby("class", sort=False):
            speed = min(limit, caps[name])
            crit = float(np.interp(speed, part["speed_kmh"], part["U_critical"]))
            gust = g * hi
            rows.append(
                {
                    "U_low": lo,
                    "U_high": hi,
                    "limit_kmh": limit,
                    "class": name,
                    "speed_kmh": speed,
                    "U_critical": crit,
                    "gust_at_U_high": gust,
                    "protected": crit > gust,
                    "margin": crit / gust,
                }
            )
    return pd.DataFrame(rows)


def plot_critical_winds(table, rules, path=None):
    """A figure of the critical-wind curves of every class (mean crosswind at which it
    overturns or slides, against its speed; an articulated vehicle's semitrailer alone,
    the fifth wheel free in roll, dotted) with the rule's bands: at each limit, the gust
    of the band's upper mean wind. Written to ``path`` (PNG) and closed, or returned."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10.5, 4.5))
    for name, part in table.groupby("class", sort=False):
        (line,) = ax.plot(part["speed_kmh"], part["U_critical"], marker="o", ms=3, label=name)
        if "U_overturn_semitrailer" in part and part["U_overturn_semitrailer"].notna().any():
            ax.plot(
                part["speed_kmh"], part["U_overturn_semitrailer"], color=line.get_color(), ls=":",
                label=f"{name}, semitrailer alone (fifth wheel free in roll)",
            )  # fmt: skip
    bands = rules.drop_duplicates(["U_low", "U_high", "limit_kmh"])
    for b in bands.itertuples():
        ax.plot([0, b.limit_kmh], [b.gust_at_U_high] * 2, color="k", lw=1, ls="--")
        ax.annotate(f"{b.limit_kmh:.0f} km/h to U = {b.U_high:g} m/s", (2, b.gust_at_U_high + 0.4), fontsize=7)
    ax.set_xlabel("vehicle speed [km/h]")
    ax.set_ylabel("critical mean crosswind [m/s]")
    ax.set_title("Critical crosswind (static balance) and the speed-limit rule's gusts")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    if path is None:
        return fig
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return None
