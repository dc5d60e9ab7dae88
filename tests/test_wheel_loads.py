"""Wheel loads and tyre contact: closed forms, an independent integrator, published bands.

* the quarter vehicle's tyre receptance (closed form) against the matrix model's;
* lift-off on a harmonic road begins at the amplitude the closed form gives, in the
  coupled solver;
* a wheel's flight and landing in the coupled solver against scipy with event detection,
  converging at second order in the step;
* the dynamic load coefficient of the solver (per wheel, on a rough road) against the
  frequency-domain one, and of every class against published measured ranges;
* unilateral contact changes nothing while no tyre pulls (bit for bit).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bridgesim import parameters as P
from bridgesim.solver import coupling as Cp
from bridgesim.solver import kernel as K
from bridgesim.solver import static_start
from bridgesim.vehicles import wheel_loads as WL
from bridgesim.vehicles.models import build
from bridgesim.vehicles.roughness import RoadSurface
from bridgesim.vehicles.roughness import generate as generate_road

from conftest import beam_model

#: a wheel station of the empty semitrailer's tridem (masses and springs of
#: parameters.VEHICLE_MODELS) with a quarter of its damper, so that the wheel hop is
#: lightly damped and the flights are clear
QV = dict(sprung_kg=508.0, unsprung_kg=350.0, k_s=124e3, c_s=4e3, k_t=900e3, c_t=500.0)
SPEED, WAVELENGTH = 20.0, 2.4  # 8.3 Hz, near the wheel hop
DECK = 200.0  # [m] a stiff beam: the deck moves < 1e-7 m under the wheel


def stiff_deck():
    return beam_model(DECK, None, 1e4, 3, n_stations=201, f_hz=[60.0, 120.0, 180.0])


def harmonic_road(amplitude, x0=-200.0, x1=DECK + 50.0, dx=0.002):
    x = np.arange(x0, x1 + dx, dx)
    k = 2 * np.pi / WAVELENGTH
    height = amplitude * np.sin(k * x)[None, :]
    slope = amplitude * k * np.cos(k * x)[None, :]
    return RoadSurface(x0, dx, np.array([0.0]), height, slope, road_class="harmonic")


def frames_at_speed(x_start, t_end, dt_traffic):
    n = int(round(t_end / dt_traffic)) + 1
    one = np.zeros(1, dtype=int)
    return [
        Cp.Frame(
            k * dt_traffic,
            one,
            one,
            one,
            one,
            np.zeros(1),
            np.array([x_start + SPEED * k * dt_traffic]),
            np.array([SPEED]),
        )
        for k in range(n)
    ]


def quarter_run(amplitude, dt, unilateral=True, x_start=-150.0, t_end=None, history=False):
    """One quarter vehicle from x_start across the stiff deck; returns the run and, with
    ``history``, (t, u, u', lifted) of every step (traffic step = structural step)."""
    qv = WL.quarter_vehicle(**QV)
    settings = Cp.SolverSettings(dt=dt, aero_mode=Cp.AeroMode.OFF, unilateral_contact=unilateral)
    road = harmonic_road(amplitude)
    run = Cp.CoupledRun(stiff_deck(), settings, dt, [qv], road, n_ids=1, deck_length=DECK)
    t_end = (DECK - x_start) / SPEED - 0.05 if t_end is None else t_end
    frames = frames_at_speed(x_start, t_end, dt)
    static_start.initialise(run, frames[0])
    f = run.fleet
    ts, us, uds, lifted = [run.t], [f.u[0, :2].copy()], [f.ud[0, :2].copy()], [False]
    for a, b in zip(frames[:-1], frames[1:]):
        run.sync(a, b)
        run.advance()
        if history:
            ts.append(run.t)
            us.append(f.u[0, :2].copy())
            uds.append(f.ud[0, :2].copy())
            lifted.append(bool(f.lifted[0, 0]))
    return run, (np.array(ts), np.array(us), np.array(uds), np.array(lifted))


def test_quarter_vehicle_receptance_matches_the_matrix_model():
    qv = WL.quarter_vehicle(**QV)
    f = np.linspace(0.1, 30.0, 300)
    closed = WL.quarter_vehicle_tyre_receptance(**QV, f_hz=f)
    matrix = WL.wheel_force_receptance(qv, f)[:, 0, 0]
    np.testing.assert_allclose(matrix, closed, rtol=1e-10)


@pytest.mark.parametrize("factor,lifts", [(0.98, False), (1.02, True)])
def test_lift_off_begins_at_the_closed_form_amplitude(factor, lifts):
    """In steady state on r = a sin(2 pi x / lambda) the tyre force is W (1 - a/a* sin(..)),
    a* = W / |H_F|: the smallest load ratio on the deck is 1 - factor (to 0.002: the
    step's amplitude and peak-sampling errors at 120 steps a cycle), and a wheel lifts
    only above a*."""
    a_star = WL.lift_off_amplitude(**QV, wavelength_m=WAVELENGTH, speed_ms=SPEED)
    run, _ = quarter_run(factor * a_star, dt=1e-3)
    rec = run.fleet.wheel_records[0, 0]
    if lifts:
        assert rec[K.W_LIFT_OFFS] >= 1 and rec[K.W_LIFT_STEPS] > 0
        assert rec[K.W_RATIO_MIN] == 0.0
    else:
        assert rec[K.W_LIFT_OFFS] == 0 and rec[K.W_LIFT_STEPS] == 0
        assert rec[K.W_RATIO_MIN] == pytest.approx(1 - factor, abs=0.002)


def _scipy_flight(u0, ud0, t0, x0, amplitude, t_end):
    """The quarter vehicle on the rigid harmonic road with unilateral Kelvin-Voigt contact,
    integrated by DOP853 with the contact switches located as events."""
    m_s, m_u, k_s, c_s, k_t, c_t = (QV[k] for k in ("sprung_kg", "unsprung_kg", "k_s", "c_s", "k_t", "c_t"))
    k = 2 * np.pi / WAVELENGTH

    def road(t):
        x = x0 + SPEED * (t - t0)
        return amplitude * np.sin(k * x), amplitude * k * SPEED * np.cos(k * x)

    def tyre(t, s):
        r, rd = road(t)
        return k_t * (r - s[2]) + c_t * (rd - s[3])

    def rhs(t, s, contact):
        z, zd, w, wd = s
        fs = k_s * (z - w) + c_s * (zd - wd)
        f = tyre(t, s) if contact else 0.0
        return [zd, (-fs - m_s * P.GRAVITY) / m_s, wd, (fs + f - m_u * P.GRAVITY) / m_u]

    def switch(t, s, contact):
        return tyre(t, s)

    s = np.array([u0[0], ud0[0], u0[1], ud0[1]])
    t, contact = t0, tyre(t0, s) >= 0
    solutions, events = [], []
    while t < t_end - 1e-12:
        ev = lambda tt, yy, c=contact: switch(tt, yy, c)  # noqa: E731
        ev.terminal = True
        ev.direction = -1 if contact else 1
        sol = solve_ivp(
            rhs, (t, t_end), s, args=(contact,), method="DOP853", rtol=1e-11, atol=1e-13, events=ev, dense_output=True
        )
        solutions.append(sol)
        if sol.status == 1:
            t, s = sol.t_events[0][0], sol.y_events[0][0]
            events.append((t, "lift-off" if contact else "landing"))
            contact = not contact
            t += 1e-12
        else:
            t = t_end
    return solutions, events


def _scipy_at(solutions, times):
    out = np.empty((times.size, 4))
    for sol in solutions:
        sel = (times >= sol.t[0] - 1e-12) & (times <= sol.t[-1] + 1e-12)
        out[sel] = sol.sol(times[sel]).T
    return out


def test_flight_and_landing_match_an_event_locating_integrator_at_second_order():
    """At 1.5 a* the wheel leaves the road once a cycle. From one state on the deck, the
    coupled solver (unilateral contact as a complementarity problem each step) and DOP853
    with the switches located as events (tolerance 1e-11) integrate 0.6 s: about five
    flights and landings. The wheel's path agrees to 2 % of the road amplitude at
    dt = 1 ms, the errors fall at second order (fitted rate >= 1.8: the tyre force is
    continuous at lift-off and landing, so no impact and no energy jump), and every
    lift-off and landing shows in the step that holds the event's time (to 10 % of a step:
    the discrete state at the step's end, not the exact one, decides the contact)."""
    a_star = WL.lift_off_amplitude(**QV, wavelength_m=WAVELENGTH, speed_ms=SPEED)
    amplitude = 1.5 * a_star
    x_start, t_settle, span = -40.0, 3.0, 0.6
    errors, steps = [], (2e-3, 1e-3, 5e-4)
    for dt in steps:
        _, (t, u, ud, lifted) = quarter_run(amplitude, dt, x_start=x_start, t_end=t_settle + span, history=True)
        k0 = int(round(t_settle / dt))
        # scipy starts from the solver's state at t_settle (on the deck, in steady flight cycles)
        sols, events = _scipy_flight(u[k0], ud[k0], t[k0], x_start + SPEED * t[k0], amplitude, t_settle + span)
        ref = _scipy_at(sols, t[k0:])
        err = np.max(np.abs(u[k0:, 1] - ref[:, 2]))
        errors.append(err)
        # switches: where the solver's flag changes, against the located events
        flips = t[k0:][1:][np.diff(lifted[k0:].astype(int)) != 0]
        ev_t = np.array([e[0] for e in events])
        assert len(events) >= 8 and abs(len(flips) - len(ev_t)) <= 1
        for tf in flips:  # the first step showing the new state ends within about a step of the event
            assert np.min(np.abs(ev_t - tf)) <= 1.1 * dt
        if dt == 1e-3:
            assert err < 0.02 * amplitude, (err, amplitude)
    rate = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    print(f"flight vs DOP853: errors {[f'{e:.2e}' for e in errors]} m, rate {rate:.2f}")
    assert rate >= 1.8


@pytest.mark.verify
def test_unilateral_contact_changes_nothing_while_no_tyre_pulls():
    """Below a* no wheel lifts, and the unilateral step is the bilateral one bit for bit."""
    a_star = WL.lift_off_amplitude(**QV, wavelength_m=WAVELENGTH, speed_ms=SPEED)
    runs = [quarter_run(0.9 * a_star, 1e-3, unilateral=u, history=True)[1] for u in (True, False)]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    np.testing.assert_array_equal(runs[0][2], runs[1][2])
    assert not runs[0][3].any()


def test_solver_dlc_matches_the_frequency_domain_on_a_rough_road():
    """Each wheel of a car, bus and the empty articulated truck at 80 km/h on a class B
    road over the stiff deck (bilateral contact: the linear model): the DLC from the
    solver's per-wheel sums against wheel_loads.dynamic_load_coefficient on the same
    road statistics. Tolerance 10 %: one 2.3 km realisation, whose standard deviation
    scatters by about 1 / sqrt(2 N) with N ~ 200 independent wheel-hop cycles (5 %), twice
    that for a margin (measured: within 3 %)."""
    speed = P.kmh_to_ms(80.0)
    length = 2300.0
    for name in ("car", "bus", "truck_unloaded"):
        m = build(name)
        lines = np.array([-m.wheel_left_offset.max(), m.wheel_left_offset.max()])
        road = generate_road(-150.0, length + 50.0, np.random.default_rng(7), "B", y_lines=lines, dx=0.05)
        deck = beam_model(length, None, 1e4, 3, n_stations=401, f_hz=[60.0, 120.0, 180.0])
        settings = Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF, unilateral_contact=False)
        run = Cp.CoupledRun(deck, settings, 0.1, [m], road, n_ids=1, deck_length=length)
        x_start = -60.0
        t_end = (length - x_start) / speed - 1.0
        n = int(round(t_end / 0.1)) + 1
        one = np.zeros(1, dtype=int)
        frames = [
            Cp.Frame(k * 0.1, one, one, one, one, np.zeros(1), np.array([x_start + speed * k * 0.1]), np.array([speed]))
            for k in range(n)
        ]
        static_start.initialise(run, frames[0])
        for a, b in zip(frames[:-1], frames[1:]):
            run.sync(a, b)
            run.advance()
        f = run.fleet
        wr = f.wheel_records[0, : m.n_wheels]
        solver, _ = WL.dlc_from_sums(
            wr[:, K.W_STEPS], wr[:, K.W_DEV_SUM], wr[:, K.W_DEV_SQ_SUM], f.fstat[0, : m.n_wheels]
        )
        spectral = WL.dynamic_load_coefficient(m, speed, "B")
        print(name, "solver", solver.round(3), "spectral", spectral.round(3))
        np.testing.assert_allclose(solver, spectral, rtol=0.10)


@pytest.mark.verify
def test_dlc_of_every_class_inside_the_published_bands():
    """Every axle of every class on a class B road, heavy vehicles at 50-90 km/h (their
    legal range on a motorway) and light ones at 50-110 km/h, inside the measured bands of
    parameters.DLC_BANDS (sources there); on classes A and C the DLC is half and twice
    that on B (the linear model scales with the square root of G_d(n0)), which puts the
    empty articulated truck's tridem on a class C road at 0.4-0.5, the harshest case."""
    table = WL.dlc_table(speeds_kmh=(50.0, 80.0, 90.0, 110.0), road_classes="ABC")
    heavy = table["class"].isin(["bus", "truck_loaded", "truck_unloaded"])
    legal = ~heavy | (table["speed_kmh"] <= 90.0)
    b = table[(table["road_class"] == "B") & legal]
    for is_heavy, (lo, hi) in ((True, P.DLC_BANDS["heavy"]), (False, P.DLC_BANDS["light"])):
        part = b[heavy[b.index] == is_heavy]
        assert part["dlc"].between(lo, hi).all(), part[~part["dlc"].between(lo, hi)]
    key = ["class", "speed_kmh", "axle"]
    by = {c: table[table["road_class"] == c].set_index(key)["dlc"] for c in "ABC"}
    np.testing.assert_allclose(by["A"] / by["B"], 0.5, rtol=1e-9)
    np.testing.assert_allclose(by["C"] / by["B"], 2.0, rtol=1e-9)
    print(table.pivot_table(index=["class", "axle"], columns=["road_class", "speed_kmh"], values="dlc").round(2))


def test_the_previous_unloaded_truck_is_one_override_away():
    """parameters.TRUCK_UNLOADED_BEFORE_AIR_SPRINGS given as a scenario override builds the
    model of revision d3a96d0: its static group loads and natural frequencies (printed
    there) to 1e-6; tests/test_reference.py checks that bilateral contact with it
    reproduces that revision's numbers bit for bit."""
    from bridgesim.config import scenario_from_dict

    sc = scenario_from_dict(
        {
            "mechanisms": {"unilateral_tyre_contact": False},
            "vehicles": {"overrides": {"truck_unloaded": P.TRUCK_UNLOADED_BEFORE_AIR_SPRINGS}},
        }
    )
    before = build("truck_unloaded", sc.vehicles.parameters("truck_unloaded"))
    # the static group loads that revision d3a96d0's reference set gave (printed there)
    loads = before.group_loads()
    np.testing.assert_allclose(
        [loads[g] for g in ("steer", "drive", "tridem")], [6118.421053, 5381.578947, 3700.0], atol=1e-6
    )
    d3a96d0_hz = [1.145744, 2.338198, 2.463414, 4.884674, 9.419873, 9.427806, 9.699688, 9.699688, 9.699688]
    d3a96d0_hz += [9.702515, 9.791938, 10.526454, 10.821048, 10.867579]
    np.testing.assert_allclose(before.modes()[0], d3a96d0_hz, atol=1e-6)


def test_every_class_on_a_smooth_road_is_unchanged_by_unilateral_contact():
    """All five classes cross a flexible beam (first mode 2 Hz, so the deck moves under
    them) on a smooth road in both directions: no tyre pulls, and unilateral contact gives
    the bilateral run's deck and vehicle states bit for bit."""
    deck = beam_model(400.0, None, 5e3, 6, n_stations=201, zeta=0.01, f_hz=2.0 * np.arange(1, 7) ** 2)
    fleet = [build(name) for name in P.VEHICLE_CLASSES]
    n = len(fleet)
    speed = P.kmh_to_ms(80.0)
    states = []
    for unilateral in (True, False):
        settings = Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF, unilateral_contact=unilateral)
        run = Cp.CoupledRun(deck, settings, 0.1, fleet, RoadSurface.flat(-100.0, 500.0), n_ids=n, deck_length=400.0)
        frames = []
        for k in range(int(round(18.0 / 0.1)) + 1):
            t = k * 0.1
            direction = np.arange(n) % 2
            sign = np.where(direction == 0, 1.0, -1.0)
            x0 = np.where(direction == 0, -30.0 - 25.0 * np.arange(n), 430.0 + 25.0 * np.arange(n))
            frames.append(
                Cp.Frame(
                    t,
                    np.arange(n),
                    np.arange(n),
                    direction,
                    np.zeros(n, dtype=int),
                    np.where(direction == 0, -2.0, 2.0),
                    x0 + sign * speed * t,
                    np.full(n, speed),
                )
            )
        static_start.initialise(run, frames[0])
        for a, b in zip(frames[:-1], frames[1:]):
            run.sync(a, b)
            run.advance()
        assert not run.fleet.lifted.any() and run.fleet.wheel_records[..., K.W_LIFT_OFFS].sum() == 0
        states.append((run.q.copy(), run.qd.copy(), run.fleet.u.copy(), run.fleet.fc_last.copy(), run.env_min.copy()))
    for a, b in zip(*states):
        np.testing.assert_array_equal(a, b)
