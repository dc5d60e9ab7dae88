"""Crosswind on the vehicles: hand calculation, static balance, the critical wind in the solver.

* relative wind and loads against the formulas, both directions, windward and leeward;
* parked vehicles in a steady crosswind: the deck's lateral load is the sum of the side
  forces, its torque the lever arm times it (plus the tyre-load changes' torque), the tyre
  loads balance weight, lift and rolling moment, and the dynamic solver keeps that state;
* a slowly increasing crosswind in the coupled solver: the whole vehicle's load-transfer
  ratio reaches 1 at the closed-form critical wind (car, bus, unloaded truck).
"""

from __future__ import annotations

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.bridge.aero import DeckAerodynamics
from bridgesim.bridge.modal import ModalModel
from bridgesim.bridge.turbulence import WindField
from bridgesim.solver import coupling as Cp
from bridgesim.solver import kernel as K
from bridgesim.solver import static_start
from bridgesim.vehicles import vehicle_aero as VA
from bridgesim.vehicles.models import build
from bridgesim.vehicles.roughness import RoadSurface

from conftest import beam_model

RHO = P.AIR_DENSITY


@pytest.mark.parametrize("psi_deg", [0.0, 30.0, 60.0, 90.0])
@pytest.mark.parametrize("direction", [+1.0, -1.0])
def test_relative_wind_and_loads_against_hand_calculation(psi_deg, direction):
    """A vehicle at V = 20 m/s (or parked, at 90 deg) in a crosswind U = V tan(psi) from the
    south: |psi| as set, positive eastbound and negative westbound; the side force pushes
    both downwind (+y) with q A C_S90 sin(psi); lift q A (C_L0 + (C_L90 - C_L0) sin^2);
    rolling moment side force x centre-of-pressure height, towards the vehicle's left
    eastbound and its right westbound. Tolerance 1e-12 (angles on the table's grid)."""
    V = 0.0 if psi_deg == 90.0 else 20.0
    U = 25.0 if psi_deg == 90.0 else V * np.tan(np.radians(psi_deg))
    vr, psi = VA.relative_wind(U, 0.0, 0.0, direction, V)
    assert vr == pytest.approx(np.hypot(U, V), rel=1e-14)
    assert psi == pytest.approx(direction * np.radians(psi_deg), abs=1e-14)
    name = "truck_unloaded"
    p = P.VEHICLE_AERO[name]
    loads = VA.vehicle_loads(VA.assumed_coefficients(name), p, vr, psi)
    q = 0.5 * RHO * vr**2 * p["side_area_m2"]
    s = np.sin(np.radians(psi_deg))
    side_left = q * p["C_S90"] * s * direction  # to the vehicle's left
    assert loads["side_force"][0] == pytest.approx(side_left, rel=1e-12, abs=1e-9)
    assert direction * loads["side_force"][0] >= 0.0  # along +y in bridge axes, both directions
    assert loads["lift"][0] == pytest.approx(q * (p["C_L0"] + (p["C_L90"] - p["C_L0"]) * s**2), rel=1e-12)
    assert loads["rolling_moment"][0] == pytest.approx(side_left * p["cp_height_m"], rel=1e-12, abs=1e-9)


def test_relative_wind_with_along_span_turbulence_and_deck_motion():
    """The head component is V - d v and the cross component d (U + u - p'): a westbound
    vehicle at 25 m/s with v = +3 m/s (blowing east, against it) meets 28 m/s from ahead;
    a deck swaying downwind at 0.5 m/s lowers the crosswind it feels by as much."""
    vr, psi = VA.relative_wind(20.0, 3.0, 0.5, -1.0, 25.0)
    assert vr == pytest.approx(np.hypot(28.0, 19.5), rel=1e-14)
    assert psi == pytest.approx(np.arctan2(-19.5, 28.0), rel=1e-14)
    vr, psi = VA.relative_wind(20.0, 3.0, 0.5, +1.0, 25.0)  # eastbound: v from behind
    assert vr == pytest.approx(np.hypot(22.0, 19.5), rel=1e-14) and psi > 0


def _deck_with_lateral_and_torsional_modes(L=1200.0, n=241):
    """Two vertical, two lateral and two torsional sine modes, mass-normalised, on L."""
    mu, inertia = 2.0e4, 2.0e6
    x = np.linspace(0.0, L, n)
    f = np.array([0.2, 0.5, 0.08, 0.3, 0.4, 0.9])
    kinds = ("vertical", "vertical", "lateral", "lateral", "torsional", "torsional")
    h, dh, p, dp, a = (np.zeros((n, 6)) for _ in range(5))
    for j, (kind, order) in enumerate(zip(kinds, (1, 2, 1, 2, 1, 2))):
        s = np.sin(order * np.pi * x / L)
        c = order * np.pi / L * np.cos(order * np.pi * x / L)
        if kind == "vertical":
            h[:, j], dh[:, j] = np.sqrt(2 / (mu * L)) * s, np.sqrt(2 / (mu * L)) * c
        elif kind == "lateral":
            p[:, j], dp[:, j] = np.sqrt(2 / (mu * L)) * s, np.sqrt(2 / (mu * L)) * c
        else:
            a[:, j] = np.sqrt(2 / (inertia * L)) * s
    return ModalModel(
        x=x,
        f_hz=f,
        zeta=0.02,
        h=h,
        dh=dh,
        p=p,
        dp=dp,
        alpha=a,
        m=mu,
        I=inertia,
        kind=kinds,
        symmetry=("symmetric", "antisymmetric") * 3,
    )


def _steady_wind(x, U, t_end, dt=0.1):
    n = int(round(t_end / dt)) + 2
    zero = np.zeros((x.size, n))
    return WindField(x=x, dt=dt, mean_speed=U, u=zero, v=zero.copy(), w=zero.copy())


def test_parked_vehicles_in_a_steady_crosswind_balance_and_stay_at_rest():
    """Three vehicles parked on a flexible deck (lateral and torsional modes) in a steady
    20 m/s crosswind, two in windward lanes and one in a leeward lane with lane factors
    1.1 and 0.7, with vehicle aerodynamics on and off from the same start. The
    difference of the two static states: per lateral mode, omega^2 dq = sum F_y Phi_p
    (x_c); per torsional mode, omega^2 dq = e sum F_y Phi_alpha(x_c) + sum dF_w y_w
    Phi_alpha(x_w) (the side forces' lever arm e, and the torque of the tyre-load
    changes), with the deck's own aerodynamic forces' change from its twist on the left
    side; the tyre loads change by minus the lift in sum and by the rolling moment in
    moment. Tolerance 2e-3: the side force reaches the deck through the two nearest wind
    points (5 m apart), against the exact shapes at x_c. Then the solver keeps the state
    (kernel loads = static loads) to 1e-9."""
    model = _deck_with_lateral_and_torsional_modes()
    x_wind = np.linspace(0.0, model.x[-1], 241)
    wind = _steady_wind(x_wind, 20.0, 5.0)
    names = ["car", "truck_unloaded", "bus"]
    fleet = [build(n) for n in names]
    xs = np.array([300.0, 640.0, 905.0])
    dirs = np.array([0, 1, 0])
    ys = np.array([P.LANE_CENTRE_Y_M[0][0], P.LANE_CENTRE_Y_M[1][0], P.LANE_CENTRE_Y_M[0][1]])
    frame = Cp.Frame(0.0, np.arange(3), np.arange(3), dirs, np.zeros(3, dtype=int), ys, xs, np.zeros(3))
    lanes = {"windward": 1.1, "leeward": 0.7}
    setup = VA.VehicleAeroSetup.default(lane_factors=lanes)
    states = {}
    for on in (False, True):
        settings = Cp.SolverSettings(vehicle_aero=on)
        run = Cp.CoupledRun(
            model,
            settings,
            0.1,
            fleet,
            RoadSurface.flat(-200.0, 1400.0),
            wind=wind,
            aero=DeckAerodynamics(),
            wind_t0=0.0,
            n_ids=3,
            deck_length=model.x[-1],
            vehicle_aero=setup if on else None,
        )
        q = static_start.initialise(run, frame).copy()
        states[on] = (run, q, run.fleet.fc_last.copy())
    run, q_on, fc_on = states[True]
    _, q_off, fc_off = states[False]
    dq = q_on - q_off
    omega2 = model.omega**2
    e = P.ROAD_ABOVE_SHEAR_CENTRE_M
    lateral = np.zeros(model.n_modes)
    torsion = np.zeros(model.n_modes)
    f = run.fleet
    for i, name in enumerate(names):
        slot = f.slot_of_id[i]
        m = fleet[i]
        sign = 1.0 if dirs[i] == 0 else -1.0
        gen, side, _ = static_start.vehicle_aero_loads(run, slot, xs[i], ys[i], 0.0)
        p_ = P.VEHICLE_AERO[name]
        xc = xs[i] - sign * p_["cp_behind_front_m"]
        _, ps, a_c = model.shapes([xc])
        lateral += side * ps[0]
        torsion += e * side * a_c[0]
        nw = m.n_wheels
        dF = fc_on[slot, :nw] - fc_off[slot, :nw]
        xw = xs[i] - sign * m.wheel_behind_front
        yw = ys[i] + sign * m.wheel_left_offset
        _, _, a_w = model.shapes(xw)
        torsion += (dF * yw) @ a_w
        # tyre loads balance the lift and the rolling moment (vehicle frame: left of travel)
        table = VA.assumed_coefficients(name)
        vr, psi = VA.relative_wind(20.0, 0.0, 0.0, sign, 0.0)
        loads = VA.vehicle_loads(table, p_, vr, psi, factor=lanes["windward" if ys[i] < 0 else "leeward"])
        assert dF.sum() == pytest.approx(-loads["lift"][0], rel=1e-9)
        assert (dF * m.wheel_left_offset).sum() == pytest.approx(loads["rolling_moment"][0], rel=1e-9)
        assert side == pytest.approx(sign * loads["side_force"][0], rel=1e-12) and side > 0
    # the deck's own mean-wind forces change with its twist (aerodynamic stiffness)
    zero = np.zeros(model.n_modes)
    aero_change = static_start.deck_aero_modal_forces(run, q_on, zero, False) - static_start.deck_aero_modal_forces(
        run, q_off, zero, False
    )
    lat_modes, tor_modes = [2, 3], [4, 5]
    balance = omega2 * dq - aero_change
    np.testing.assert_allclose(balance[lat_modes], lateral[lat_modes], rtol=2e-3)
    np.testing.assert_allclose(balance[tor_modes], torsion[tor_modes], rtol=2e-3)
    for _ in range(20):
        run.sync(frame, frame)
        run.advance()
    assert np.max(np.abs(run.q - q_on)) < 1e-9 * np.max(np.abs(q_on))


def _crosswind_ramp(model, speed, u0, rate, t_end, vehicle_aero=None, **settings):
    """One vehicle at ``speed`` [m/s] on a stiff deck while a uniform crosswind grows from
    ``u0`` at ``rate`` [m/s per s] for ``t_end`` [s]; returns its kernel records
    (``vehicle_aero``: a VehicleAeroSetup, default the assumed one)."""
    L = speed * t_end + 200.0
    deck = beam_model(L, None, 1e4, 3, n_stations=201, f_hz=[40.0, 80.0, 120.0])
    wind = _steady_wind(np.linspace(0.0, L, 101), u0, t_end + 1.0)
    wind.u[:] = rate * (np.arange(wind.u.shape[1]) * wind.dt)[None, :]
    run = Cp.CoupledRun(
        deck,
        Cp.SolverSettings(vehicle_aero=True, **settings),
        0.1,
        [model],
        RoadSurface.flat(-100.0, L + 50.0),
        wind=wind,
        aero=DeckAerodynamics(),
        wind_t0=0.0,
        n_ids=1,
        deck_length=L,
        vehicle_aero=VA.VehicleAeroSetup.default() if vehicle_aero is None else vehicle_aero,
    )
    one = np.zeros(1, dtype=int)
    lane = np.array([P.LANE_CENTRE_Y_M[0][0]])
    frames = [
        Cp.Frame(k * 0.1, one, one, one, one, lane, np.array([50.0 + speed * k * 0.1]), np.array([speed]))
        for k in range(int(round(t_end / 0.1)) + 1)
    ]
    static_start.initialise(run, frames[0])
    for a, b in zip(frames[:-1], frames[1:]):
        run.sync(a, b)
        run.advance()
    return run.fleet.records[run.fleet.slot_of_id[0]].copy()


@pytest.mark.parametrize("name", ["car", "bus", "truck_unloaded"])
def test_whole_vehicle_ltr_reaches_one_at_the_closed_form_critical_wind(name):
    """A vehicle at 15 m/s on a stiff deck while the crosswind grows at 0.5 m/s per second
    from 0.85 of the critical value: the first step at which the whole vehicle's LTR
    reaches 1 (the kernel's overturning record) is at the closed-form critical wind of
    vehicle_aero.critical_wind_speeds within 2 % (the lag of a 1-2 Hz roll mode behind so
    slow a ramp is 0.01 m/s)."""
    m = build(name)
    table = VA.assumed_coefficients(name)
    speed = 15.0
    u_over, u_slide = VA.critical_wind_speeds(m, table, P.VEHICLE_AERO[name], speed, P.FRICTION_COEFFICIENTS["dry"])
    rate, u0 = 0.5, 0.85 * u_over
    t_end = (1.15 * u_over - u0) / rate
    rec = _crosswind_ramp(m, speed, u0, rate, t_end)
    t_over = rec[K.R_T_OVERTURN]
    assert np.isfinite(t_over), "the vehicle did not overturn"
    u_at = u0 + rate * t_over
    print(
        f"{name}: whole-vehicle LTR = 1 at U = {u_at:.2f} m/s; closed form {u_over:.2f} m/s (slides at {u_slide:.2f})"
    )
    assert u_at == pytest.approx(u_over, rel=0.02)


def test_plateau_curve_reaches_its_90_degree_values_at_the_plateau_yaw():
    """The "plateau" form: sin of the mapped angle 90 deg psi / psi_p, so at psi_p / 2 the
    side force is C_S90 sin 45 deg, from psi_p on it is C_S90 (the "sine" form's 90-degree
    value), and the lift the same mapping of the sine-squared curve; C_R follows C_S."""
    p = P.VEHICLE_AERO["truck_unloaded"]
    t = VA.assumed_coefficients("truck_unloaded", curve="plateau", plateau_yaw_deg=30.0, yaw_deg=[0, 15, 30, 60, 90])
    c_s, c_l, c_r, _ = t.values
    assert c_s == pytest.approx(p["C_S90"] * np.array([0.0, np.sin(np.pi / 4), 1.0, 1.0, 1.0]), abs=1e-15)
    assert c_l[2:] == pytest.approx(np.full(3, p["C_L90"]), rel=1e-15)
    assert c_r == pytest.approx(c_s * p["cp_height_m"] / p["height_m"], rel=1e-15)
    sine = VA.assumed_coefficients("truck_unloaded")
    assert np.array_equal(sine.values, VA.assumed_coefficients("truck_unloaded", curve="sine").values)
    with pytest.raises(VA.VehicleAeroError, match="allowed 'sine' or 'plateau'"):
        VA.assumed_coefficients("car", curve="cosine")


def test_coefficient_scales_move_each_curve_alone():
    """Each factor multiplies its own coefficient in every class (assumed or measured), and
    factors of 1 leave the tables as they are, bit for bit."""
    base = VA.coefficient_tables()
    same = VA.coefficient_tables(scales={"C_S": 1.0, "C_L": 1.0, "C_R": 1.0})
    scaled = VA.coefficient_tables(scales={"C_S": 1.3, "C_L": 0.0, "C_R": 0.5})
    for name in P.VEHICLE_CLASSES:
        assert np.array_equal(same[name].values, base[name].values)
        assert np.array_equal(scaled[name].values[0], 1.3 * base[name].values[0])
        assert np.array_equal(scaled[name].values[1], 0.0 * base[name].values[1])
        assert np.array_equal(scaled[name].values[2], 0.5 * base[name].values[2])
        assert np.array_equal(scaled[name].values[3], base[name].values[3])


def test_scenario_keys_reach_the_solver_setup(monkeypatch):
    """``[vehicles]`` aerodynamic keys reach the solver's setup (tables, lane factors), and
    ``bridge.pylon_longitudinal_stiffness_n_per_m`` the structural model's builder; a value
    outside its range is refused naming the key."""
    from bridgesim.config import ScenarioError, scenario_from_dict
    from bridgesim.studies import inputs

    sc = scenario_from_dict(
        {
            "mechanisms": {"vehicle_aerodynamics": True},
            "vehicles": {
                "aero_yaw_curve": "plateau",
                "aero_side_force_scale": 1.3,
                "aero_lane_factor_leeward": 0.5,
            },
            "bridge": {"pylon_longitudinal_stiffness_n_per_m": 1.5e8},
        }
    )
    setup = inputs.vehicle_aero_setup(sc)
    want = 1.3 * VA.assumed_coefficients("van", curve="plateau").values[0]
    assert np.array_equal(setup.tables["van"].values[0], want)
    assert setup.lane_factors == {"windward": 1.0, "leeward": 0.5}
    seen = {}

    def builder(n_modes, structure, **support):
        seen.update(support)
        raise _Stop()

    monkeypatch.setattr(inputs, "_default_bridge", builder)
    with pytest.raises(_Stop):
        inputs.bridge_model(sc)
    assert seen["pylon_longitudinal_stiffness_n_per_m"] == 1.5e8
    with pytest.raises(ScenarioError, match="aero_side_force_scale"):
        scenario_from_dict({"vehicles": {"aero_side_force_scale": 5.0}})


class _Stop(Exception):
    """Raised in place of building a model: the test only needs the builder's arguments."""

    def __init__(self):
        super().__init__("stop")


def test_the_scenario_path_at_defaults_is_the_default_setup():
    """With every new key at its default, the setup a study builds (the bounds' base path)
    holds the same tables, number for number, and lane factors as the default setup."""
    from bridgesim.config import scenario_from_dict
    from bridgesim.studies import inputs

    sc = scenario_from_dict({"mechanisms": {"vehicle_aerodynamics": True}})
    setup = inputs.vehicle_aero_setup(sc)
    default = VA.VehicleAeroSetup.default()
    assert setup.lane_factors == default.lane_factors
    for name in P.VEHICLE_CLASSES:
        assert np.array_equal(setup.tables[name].values, default.tables[name].values)
        assert np.array_equal(setup.tables[name].yaw_rad, default.tables[name].yaw_rad)


def test_semitrailer_overturns_at_its_own_closed_form_roll_balance():
    """A parked empty truck (yaw 90 deg, loads in U^2): the semitrailer unit, free in roll
    at the fifth wheel, tips where its own axles' restoring moment equals its share of the
    rolling moment less the kingpin's side force at the coupling's height,
    N_t b / 2 = q A [s_1 h C_R + s_1 C_L lever b / 2 - s_1 C_S (x_t - x_p) / (x_t - x_k) h_5]
    with q = rho U^2 / 2, solved here by hand from the parameters: the root-finder's
    speed within 1e-8."""
    model = build("truck_unloaded")
    name = "truck_unloaded"
    p = P.VEHICLE_AERO[name]
    table = VA.assumed_coefficients(name)
    c_s, c_l, c_r, _ = table.at(np.pi / 2)[:, 0]
    s1 = p["body_shares"][1]
    axles = model.params["axles"]
    trailer = [a for a in axles if a.get("body", 0) == 1]
    x_t = np.mean([a["x"] for a in trailer])
    x_k, x_p, h5 = model.params["kingpin"], P.ARTICULATED_BODY_CP_BEHIND_FRONT_M[1], P.FIFTH_WHEEL_HEIGHT_M
    b = trailer[0]["track"]
    n_t = P.GRAVITY * model.static_axle_loads()[[a.get("body", 0) == 1 for a in axles]].sum()
    lever = (x_p - x_k) / (x_t - x_k)
    per_q = p["side_area_m2"] * s1 * (p["height_m"] * c_r + c_l * lever * b / 2 - c_s * (x_t - x_p) / (x_t - x_k) * h5)
    u_hand = np.sqrt(n_t * b / 2 / per_q / (0.5 * P.AIR_DENSITY))
    u = VA.unit_critical_wind_speeds(model, table, p, 0.0)
    assert u["semitrailer"] == pytest.approx(u_hand, rel=1e-8)
    # the empty semitrailer goes first, before the whole vehicle (the fifth wheel rigid in roll)
    whole, _ = VA.critical_wind_speeds(model, table, p, 0.0, mu=P.FRICTION_COEFFICIENTS["dry"])
    assert u["semitrailer"] < whole < u["tractor"]


@pytest.mark.parametrize("name", ["truck_unloaded", "truck_loaded"])
def test_unit_margins_add_up_to_the_whole_vehicle_balance(name):
    """With equal tracks the units' roll margins add up to the whole vehicle's,
    (W - F_L) b / 2 - M_R, at any wind and speed: the kingpin's forces are internal (to
    1e-9 of the restoring moment)."""
    model = build(name)
    p = P.VEHICLE_AERO[name]
    table = VA.assumed_coefficients(name)
    weight = model.mass_kg * P.GRAVITY
    b = 2.0 * float(np.max(model.wheel_left_offset))
    for speed, wind in ((0.0, 20.0), (22.0, 25.0), (30.0, 40.0)):
        f = VA.vehicle_loads(table, p, np.hypot(speed, wind), np.arctan2(wind, speed))
        units = VA.unit_overturning_margins(model, p, f)
        whole = (weight - f["lift"][0]) * b / 2 - f["rolling_moment"][0]
        assert units["tractor"] + units["semitrailer"] == pytest.approx(whole, abs=1e-9 * weight * b)
    with pytest.raises(VA.VehicleAeroError, match="needs two bodies"):
        VA.unit_overturning_margins(build("bus"), P.VEHICLE_AERO["bus"], f)


@pytest.mark.parametrize("coupling_height", [None, 0.0])
def test_semitrailer_free_in_roll_lifts_its_wheels_at_its_unit_balance(coupling_height):
    """The empty truck with the fifth wheel free in roll (``fifth_wheel_roll_stiffness``
    0) at 15 m/s on a stiff deck while the crosswind grows at 0.5 m/s per second: the first
    step at which an axle's windward wheel leaves the road (the kernel's largest axle LTR
    reaching 1, unilateral contact) is the semitrailer's, and so is the unit's record of
    all its windward wheels off, both at the closed-form unit balance of
    vehicle_aero.unit_critical_wind_speeds within 1 %: with the kingpin's side force at
    the coupling's height (h_5 = 1.2 m, parameters.FIFTH_WHEEL_HEIGHT_M) and at road level
    (``fifth_wheel_height`` 0, 3.6 m/s lower). With the fifth wheel rigid the same truck
    stands up to the whole-vehicle wind, 9 m/s more. Tolerance: the lag of the 1.6 Hz roll
    mode behind the ramp is about 0.01 m/s; the lift's split between kingpin and tridem
    follows the suspension here and the levers there."""
    import copy

    name = "truck_unloaded"
    params = copy.deepcopy(P.VEHICLE_MODELS[name])
    params["fifth_wheel_roll_stiffness"] = 0.0
    if coupling_height is not None:
        params["fifth_wheel_height"] = coupling_height
    m = build(name, params)
    assert m.n_dof == build(name).n_dof + 1
    table = VA.assumed_coefficients(name)
    speed = 15.0
    unit = VA.unit_critical_wind_speeds(m, table, P.VEHICLE_AERO[name], speed)
    h5 = P.FIFTH_WHEEL_HEIGHT_M if coupling_height is None else coupling_height
    assert unit == VA.unit_critical_wind_speeds(m, table, P.VEHICLE_AERO[name], speed, fifth_wheel_height_m=h5)
    whole, _ = VA.critical_wind_speeds(m, table, P.VEHICLE_AERO[name], speed, P.FRICTION_COEFFICIENTS["dry"])
    assert whole - unit["semitrailer"] > 9.0
    rate, u0 = 0.5, 0.85 * unit["semitrailer"]
    t_end = (1.1 * unit["semitrailer"] - u0) / rate
    rec = _crosswind_ramp(m, speed, u0, rate, t_end, unilateral_contact=True)
    assert rec[K.R_LTR_MAX] == pytest.approx(1.0, abs=1e-12), "no wheel left the road"
    assert np.isnan(rec[K.R_T_OVERTURN])  # the whole vehicle still stands
    u_at = u0 + rate * rec[K.R_T_LTR_MAX]
    # the unit's record: every windward wheel of the semitrailer off, the tractor's on
    u_unit = u0 + rate * rec[K.R_T_UNIT2_OVER]
    print(
        f"h_5 = {h5} m: semitrailer's first wheel lifts at U = {u_at:.2f} m/s, all its windward wheels at "
        f"{u_unit:.2f}; unit closed form {unit['semitrailer']:.2f} m/s"
    )
    assert u_at == pytest.approx(unit["semitrailer"], rel=0.01)
    assert u_unit == pytest.approx(unit["semitrailer"], rel=0.01)
    assert rec[K.R_LTR_UNIT2_MAX] == pytest.approx(1.0, abs=1e-9)
    assert np.isnan(rec[K.R_T_UNIT1_OVER]) and rec[K.R_LTR_UNIT1_MAX] < 1.0
    # past its balance nothing restores it: the windward wheels rise to the tip lift, slowly
    # at first on so slow a ramp (the excess moment grows with the wind, 0.5 m/s a second)
    u_tip = u0 + rate * rec[K.R_T_UNIT2_TIP]
    print(f"  tipped (windward wheels {P.UNIT_TIP_LIFT_M * 1e3:.0f} mm up) at U = {u_tip:.2f} m/s")
    assert 0.0 < rec[K.R_T_UNIT2_TIP] - rec[K.R_T_UNIT2_OVER] < 2.0
    # unit_tip_lift 0: the static balance's limit, the first instant the wheels are all off
    params["unit_tip_lift"] = 0.0
    at_limit = _crosswind_ramp(build(name, params), speed, u0, rate, t_end, unilateral_contact=True)
    assert at_limit[K.R_T_UNIT2_TIP] == at_limit[K.R_T_UNIT2_OVER] == rec[K.R_T_UNIT2_OVER]


def test_the_kingpin_moment_reaches_only_a_semitrailer_free_to_roll():
    """The side force's fourth load shape: none with the fifth wheel rigid (the moments on
    the shared roll DOF cancel, so the solver's loads are those of before), equal and
    opposite on the two roll DOFs with it free, H_k h_5 per unit side force, and zero with
    the coupling at road level."""
    import copy

    name = "truck_unloaded"
    p = P.VEHICLE_AERO[name]
    assert VA.load_shapes(build(name), p).shape[1] == 3
    params = copy.deepcopy(P.VEHICLE_MODELS[name])
    params["fifth_wheel_roll_stiffness"] = 0.0
    m = build(name, params)
    col = VA.load_shapes(m, p)[:, 3]
    axles = m.params["axles"]
    x_t = np.mean([a["x"] for a in axles if a.get("body", 0) == 1])
    x_k, x_p = m.params["kingpin"], P.ARTICULATED_BODY_CP_BEHIND_FRONT_M[1]
    moment = p["body_shares"][1] * (x_t - x_p) / (x_t - x_k) * P.FIFTH_WHEEL_HEIGHT_M
    # the reduced roll DOFs of the tractor (full coordinate 2) and the semitrailer (5)
    tractor_roll, trailer_roll = (int(np.flatnonzero(m.transform[k])[0]) for k in (2, 5))
    assert col[np.abs(col) > 0].size == 2
    # against the semitrailer's overturning: the loads' roll moment is -h F_S, this +H_k h_5
    assert col[trailer_roll] == pytest.approx(moment, rel=1e-12)
    assert col[tractor_roll] == pytest.approx(-moment, rel=1e-12)
    params["fifth_wheel_height"] = 0.0
    assert not np.any(VA.load_shapes(build(name, params), p)[:, 3])


def test_tractor_free_in_roll_tips_at_its_unit_balance():
    """The tractor's unit balance, the other half of the fifth wheel free in roll: with
    every aerodynamic load on the tractor (body shares 1 and 0, so the semitrailer sees
    none and the kingpin no side force) the tractor's windward wheels all leave the road
    (``t_unit1_over``) at the closed-form balance of vehicle_aero.unit_critical_wind_speeds
    within 1 %, the semitrailer's stay on, and the whole vehicle's LTR stays below 1 (the
    unit decided). Tolerance as for the semitrailer."""
    import copy

    name = "truck_unloaded"
    params = copy.deepcopy(P.VEHICLE_MODELS[name])
    params["fifth_wheel_roll_stiffness"] = 0.0
    m = build(name, params)
    setup = VA.VehicleAeroSetup.default()
    setup.params[name]["body_shares"] = (1.0, 0.0)
    speed = 15.0
    unit = VA.unit_critical_wind_speeds(m, setup.tables[name], setup.params[name], speed)
    assert np.isinf(unit["semitrailer"])
    rate, u0 = 0.5, 0.85 * unit["tractor"]
    t_end = (1.1 * unit["tractor"] - u0) / rate
    rec = _crosswind_ramp(m, speed, u0, rate, t_end, vehicle_aero=setup, unilateral_contact=True)
    u_unit = u0 + rate * rec[K.R_T_UNIT1_OVER]
    print(f"tractor: windward wheels all off at U = {u_unit:.2f} m/s; unit closed form {unit['tractor']:.2f} m/s")
    assert u_unit == pytest.approx(unit["tractor"], rel=0.01)
    assert np.isnan(rec[K.R_T_UNIT2_OVER]) and rec[K.R_LTR_UNIT2_MAX] < 1.0
    assert np.isnan(rec[K.R_T_OVERTURN])  # the whole vehicle's LTR never reached 1: the unit decided
    assert rec[K.R_LTR_VEHICLE_MAX] < 1.0


def test_fifth_wheel_roll_stiffness_is_checked_when_the_scenario_is_read():
    """The override names the key, the value and what is allowed; a one-body class has no
    fifth wheel. A very stiff spring gives the rigid coupling's roll mode (within 0.1 %)."""
    import copy

    from bridgesim.config import ScenarioError, scenario_from_dict

    for cls, value in (("truck_unloaded", -1.0), ("car", 1e6)):
        with pytest.raises(ScenarioError, match=r"fifth_wheel_roll_stiffness = .*allowed a number >= 0"):
            scenario_from_dict({"vehicles": {"overrides": {cls: {"fifth_wheel_roll_stiffness": value}}}})
    params = copy.deepcopy(P.VEHICLE_MODELS["truck_unloaded"])
    params["fifth_wheel_roll_stiffness"] = 1e10
    stiff = [r for r in build("truck_unloaded", params).mode_table() if r["kind"] == "roll"][0]["f_hz"]
    rigid = [r for r in build("truck_unloaded").mode_table() if r["kind"] == "roll"][0]["f_hz"]
    assert stiff == pytest.approx(rigid, rel=1e-3)
