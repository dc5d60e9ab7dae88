"""The coupled integrator against closed forms, an independent solver and invariants.

These tests drive the solver with synthetic traffic frames (constant-speed vehicles), so
that each checks the integrator itself; tests/test_study.py runs it with SUMO.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bridgesim import parameters as P
from bridgesim.bridge.aero import DeckAerodynamics
from bridgesim.bridge.turbulence import generate as generate_wind
from bridgesim.solver import coupling as Cp
from bridgesim.solver import kernel as K
from bridgesim.solver import static_start
from bridgesim.vehicles.models import VehicleModel, build, newmark, newmark_operators
from bridgesim.vehicles.roughness import RoadSurface

from conftest import beam_model


def point_vehicle(mass, k, c=0.0, name="sprung mass"):
    """One mass on one spring-damper that touches the road directly (Biggs' sprung mass)."""
    one = np.ones((1, 1))
    return VehicleModel(
        name=name,
        length=0.1,
        M=mass * one,
        C=c * one,
        K=k * one,
        gravity_load=np.array([-mass * P.GRAVITY]),
        wheel_dof=np.array([0]),
        wheel_behind_front=np.array([0.0]),
        wheel_left_offset=np.array([0.0]),
        k_t=np.array([k]),
        c_t=np.array([c]),
        axle_of_wheel=np.array([0]),
        axle_group=("axle",),
        transform=np.eye(1),
        dof_kind=("wheel",),
        full_mass=np.array([mass]),
        params={"axles": [dict(m_u=mass)]},
    )


def constant_speed_frames(x_start, speed, t_end, dt_traffic, y=0.0, direction=0, n=1, spacing=0.0, vclass=0):
    """Frames of ``n`` vehicles at constant speed (signed by direction)."""
    sign = 1.0 if direction == 0 else -1.0
    frames = []
    for k in range(int(round(t_end / dt_traffic)) + 1):
        t = k * dt_traffic
        x = x_start + sign * (speed * t - spacing * np.arange(n))
        frames.append(
            Cp.Frame(
                t=t,
                vehicle_id=np.arange(n),
                vclass=np.full(n, vclass),
                direction=np.full(n, direction),
                lane=np.zeros(n, dtype=int),
                y=np.full(n, y),
                x=x,
                speed=np.full(n, speed),
            )
        )
    return frames


def run_frames(run, frames, probe_x):
    """Advance through frames; return times and the deck's vertical motion at probe_x."""
    h_probe = run.model.shapes(np.atleast_1d(probe_x))[0]
    out_t, out_h = [run.t], [float((h_probe @ run.q)[0])]
    for a, b in zip(frames[:-1], frames[1:]):
        run.sync(a, b)
        run.advance()
        out_t.append(run.t)
        out_h.append(float((h_probe @ run.q)[0]))
    return np.array(out_t), np.array(out_h)


# --- Fryba: constant moving force -------------------------------------------------------
L_F, MU_F, F1 = 100.0, 10_000.0, 1.0
EI_F = MU_F * (2 * L_F**2 * F1 / np.pi) ** 2


def fryba_midspan_ratio(alpha, n_modes=60, n_t=20_001):
    """Max midspan deflection / (P L^3 / 48 EI) while the force is on the span (Fryba 1972)."""
    j = np.arange(1, n_modes + 1)
    c = 2 * alpha * F1 * L_F
    w = np.pi * c / L_F
    wj = j**2 * np.pi**2 / L_F**2 * np.sqrt(EI_F / MU_F)
    t = np.linspace(0, L_F / c, n_t)
    denom = j**2 * (j**2 - alpha**2)
    terms = (np.sin(np.outer(t, j * w)) - (alpha / j) * np.sin(np.outer(t, wj))) / denom * np.sin(j * np.pi / 2)
    v0 = 2 * L_F**3 / (np.pi**4 * EI_F)  # per unit force
    return np.max(v0 * terms.sum(axis=1)) / (L_F**3 / (48 * EI_F))


@pytest.mark.parametrize("alpha,table", [(0.1, 1.097), (0.3, 1.411), (0.5, 1.705)])
def test_fryba_moving_force_dynamic_amplification(alpha, table):
    """The closed-form series reproduces the reference table (to 1e-3); the coupled solver
    with a constant moving force on a 20-mode beam reproduces the series within 1 %."""
    assert fryba_midspan_ratio(alpha) == pytest.approx(table, abs=1.5e-3)
    force = 1.0e5
    model = beam_model(L_F, EI_F, MU_F, 20)
    vehicle = point_vehicle(force / P.GRAVITY, 1e9)
    settings = Cp.SolverSettings(dt=0.002, moving_force=True, aero_mode=Cp.AeroMode.OFF)
    road = RoadSurface.flat(-10, L_F + 10, y_lines=np.array([0.0]))
    speed = 2 * alpha * F1 * L_F
    run = Cp.CoupledRun(model, settings, 0.1, [vehicle], road, n_ids=1, deck_length=L_F)
    frames = constant_speed_frames(-0.5, speed, (L_F + 1.0) / speed, 0.1)
    t, h = run_frames(run, frames, L_F / 2)
    on_span = (t * speed - 0.5 >= 0) & (t * speed - 0.5 <= L_F)
    ratio = np.max(-h[on_span]) / (force * L_F**3 / (48 * EI_F))
    assert ratio == pytest.approx(fryba_midspan_ratio(alpha, n_modes=20), rel=0.01)


# --- Biggs: sprung mass crossing a beam ------------------------------------------------
BIGGS = dict(L=25.0, E=2.87e9, I=2.90, mu=2303.0, M=5750.0, k=1.595e6, v=100 / 3.6)


def biggs_reference(n_modes, t_end):
    """Independent solution with scipy's DOP853: modal beam + sprung mass, same equations."""
    L, mu, M, k, v = (BIGGS[n] for n in ("L", "mu", "M", "k", "v"))
    EI = BIGGS["E"] * BIGGS["I"]
    j = np.arange(1, n_modes + 1)
    wj = (j * np.pi / L) ** 2 * np.sqrt(EI / mu)
    amp = np.sqrt(2 / (mu * L))

    def phi(x):
        return amp * np.sin(j * np.pi * x / L) if 0 <= x <= L else np.zeros(n_modes)

    def rhs(t, s):
        q, qd, u, ud = s[:n_modes], s[n_modes : 2 * n_modes], s[-2], s[-1]
        ph = phi(v * t)
        fc = k * (ph @ q - u)
        return np.concatenate([qd, -(wj**2) * q - ph * fc, [ud, (-M * P.GRAVITY + fc) / M]])

    s0 = np.zeros(2 * n_modes + 2)
    s0[-2] = -M * P.GRAVITY / k
    t_eval = np.linspace(0, t_end, 4001)
    sol = solve_ivp(rhs, (0, t_end), s0, method="DOP853", rtol=1e-11, atol=1e-14, t_eval=t_eval, max_step=1e-3)
    mid = amp * np.sin(j * np.pi / 2)
    return sol.t, sol.y[:n_modes].T @ mid


def test_sprung_mass_crossing_matches_an_independent_solver_and_the_reference():
    n_modes = 5
    L, v = BIGGS["L"], BIGGS["v"]
    model = beam_model(L, BIGGS["E"] * BIGGS["I"], BIGGS["mu"], n_modes)
    vehicle = point_vehicle(BIGGS["M"], BIGGS["k"])
    settings = Cp.SolverSettings(dt=2.5e-4, aero_mode=Cp.AeroMode.OFF, min_steps_per_period=8)
    road = RoadSurface.flat(-10, L + 10, y_lines=np.array([0.0]))
    run = Cp.CoupledRun(model, settings, 0.01, [vehicle], road, n_ids=1, deck_length=L)
    t_end = L / v
    frames = constant_speed_frames(0.0, v, t_end, 0.01)
    t, h = run_frames(run, frames, L / 2)
    t_ref, h_ref = biggs_reference(n_modes, t_end)
    peak, peak_ref = np.max(-h), np.max(-h_ref)
    print(f"Biggs sprung mass: peak midspan {1e3 * peak:.4f} mm (scipy {1e3 * peak_ref:.4f} mm)")
    assert peak == pytest.approx(peak_ref, rel=0.005)
    np.testing.assert_allclose(np.interp(t_ref, t, h), h_ref, atol=0.005 * peak_ref)
    # reference figures: static deflection under M g 2.206 mm; maximum 2.41 mm
    static = BIGGS["M"] * P.GRAVITY * L**3 / (48 * BIGGS["E"] * BIGGS["I"])
    assert 1e3 * static == pytest.approx(2.206, abs=0.002)
    assert 1e3 * peak == pytest.approx(2.41, abs=0.03)


# --- invariants -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def greatbelt():
    from bridgesim.bridge.structure import build as build_bridge

    return build_bridge(n_modes=12)


def _fleet():
    return [build(name) for name in P.VEHICLE_CLASSES]


def test_no_wind_no_traffic_the_bridge_stays_exactly_at_rest(greatbelt):
    run = Cp.CoupledRun(
        greatbelt, Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF), 0.1, _fleet(), RoadSurface.flat(-200, 3000), n_ids=1
    )
    empty = Cp.Frame(0.0, *(np.zeros(0, dtype=int) for _ in range(5)), np.zeros(0), np.zeros(0))
    for _ in range(50):
        run.sync(empty, empty)
        run.advance()
    assert np.all(run.q == 0) and np.all(run.qd == 0) and np.all(run.qdd == 0)


def test_parked_vehicles_static_solution_and_rest(greatbelt):
    """Vehicles parked on the deck (no roughness): the static start equals the direct
    solution of the coupled static equations; the weights are carried; then the dynamic
    solver keeps everything at rest (to 1e-9 of the static deflection)."""
    fleet = _fleet()
    xs = np.array([700.0, 1347.0, 1900.0, 400.0])
    classes = np.array([0, 4, 2, 3])
    dirs = np.array([0, 1, 0, 1])
    ys = np.array([P.LANE_CENTRE_Y_M[0][0], P.LANE_CENTRE_Y_M[1][0], P.LANE_CENTRE_Y_M[0][1], P.LANE_CENTRE_Y_M[1][1]])
    frame = Cp.Frame(0.0, np.arange(4), classes, dirs, np.zeros(4, dtype=int), ys, xs, np.zeros(4))
    settings = Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF)
    run = Cp.CoupledRun(greatbelt, settings, 0.1, fleet, RoadSurface.flat(-200, 3000), n_ids=4)
    q = static_start.initialise(run, frame).copy()
    # direct: assemble bridge + vehicles statically and solve at once
    nm = greatbelt.n_modes
    offs = [nm]
    for i in range(4):
        offs.append(offs[-1] + fleet[classes[i]].n_dof)
    n_tot = offs[-1]
    K = np.zeros((n_tot, n_tot))
    F = np.zeros(n_tot)
    K[:nm, :nm] = np.diag(greatbelt.omega**2)
    for i in range(4):
        m = fleet[classes[i]]
        sl = slice(offs[i], offs[i + 1])
        K[sl, sl] = m.K
        F[sl] = m.gravity_load
        sign = 1.0 if dirs[i] == 0 else -1.0
        for w in range(m.n_wheels):
            xw = xs[i] - sign * m.wheel_behind_front[w]
            yw = ys[i] + sign * m.wheel_left_offset[w]
            h, _, a = greatbelt.shapes([xw])
            phi = h[0] - yw * a[0]
            d = offs[i] + m.wheel_dof[w]
            # tyre k_t (phi q - w): on the wheel row -k_t phi q, on the bridge rows k_t phi (phi q - w)
            K[d, :nm] -= m.k_t[w] * phi
            K[:nm, :nm] += m.k_t[w] * np.outer(phi, phi)
            K[:nm, d] -= m.k_t[w] * phi
    direct = np.linalg.solve(K, F)
    np.testing.assert_allclose(q, direct[:nm], rtol=1e-9, atol=1e-12 * np.abs(direct[:nm]).max())
    f = run.fleet
    slots = f.slot_of_id[np.arange(4)]
    weights = np.array([fleet[c].mass_kg for c in classes]) * P.GRAVITY
    loads = np.array([f.fc_last[s, : f.nw[s]].sum() for s in slots])
    np.testing.assert_allclose(loads, weights, rtol=1e-9)
    for _ in range(20):
        run.sync(frame, frame)
        run.advance()
    assert np.max(np.abs(run.q - q)) < 1e-9 * np.max(np.abs(q))


def _wt_run(model, frames, wind, settings, road, fleet):
    run = Cp.CoupledRun(
        model,
        settings,
        0.1,
        fleet,
        road,
        wind=wind,
        aero=DeckAerodynamics(linearised=True),
        wind_t0=0.0,
        n_ids=len(frames[0].vehicle_id),
        rng=np.random.default_rng(3),
        unsprung_rel_sd=0.05,
    )
    static_start.initialise(run, frames[0])
    hist = [run.q.copy()]
    for a, b in zip(frames[:-1], frames[1:]):
        run.sync(a, b)
        run.advance()
        hist.append(run.q.copy())
    return np.array(hist)


def test_linearity_invariant_with_linearised_aerodynamics(greatbelt):
    """docs/architecture.md, "Verification": with linearised aerodynamics, WT = T + W' to round-off, where T is
    traffic (gravity, roughness) with only the motion-induced aerodynamic forces, and W'
    the wind loads with the same vehicles on the deck, without gravity and roughness.
    Bilateral contact: the invariant is one of the linear system (a tyre that lets go is
    not linear, and W' without gravity has no preload to lose)."""
    from bridgesim.vehicles.roughness import generate as generate_road

    fleet = _fleet()
    x = np.linspace(0, P.DECK_LENGTH_M, 60)
    wind = generate_wind(x, 20.0, 40.0, 0.1, np.random.default_rng(1))
    road = generate_road(-300, 3000, np.random.default_rng(2))
    east = constant_speed_frames(-60.0, 25.0, 20.0, 0.1, y=P.LANE_CENTRE_Y_M[0][0], n=6, spacing=45.0)
    west = constant_speed_frames(2750.0, 22.0, 20.0, 0.1, y=P.LANE_CENTRE_Y_M[1][1], direction=1, n=4, spacing=60.0)
    frames = []
    for a, b in zip(east, west):
        cls = np.concatenate([np.array([0, 4, 1, 3, 2, 0]), np.array([4, 0, 0, 3])])
        frames.append(
            Cp.Frame(
                a.t,
                np.arange(10),
                cls,
                np.concatenate([a.direction, b.direction]),
                np.zeros(10, dtype=int),
                np.concatenate([a.y, b.y]),
                np.concatenate([a.x, b.x]),
                np.concatenate([a.speed, b.speed]),
            )
        )
    base = dict(linearised_aero=True, tolerance=1e-14, unilateral_contact=False)
    wt = _wt_run(greatbelt, frames, wind, Cp.SolverSettings(aero_mode=Cp.AeroMode.FULL, **base), road, fleet)
    t_only = _wt_run(greatbelt, frames, wind, Cp.SolverSettings(aero_mode=Cp.AeroMode.MOTION_ONLY, **base), road, fleet)
    w_only = _wt_run(
        greatbelt,
        frames,
        wind,
        Cp.SolverSettings(aero_mode=Cp.AeroMode.FULL, vehicle_gravity=False, **base),
        RoadSurface.flat(-300, 3000),
        fleet,
    )
    scale = np.abs(wt).max()
    assert np.abs(t_only).max() > 0.01 * scale and np.abs(w_only).max() > 0.01 * scale
    assert np.max(np.abs(wt - (t_only + w_only))) < 1e-8 * scale


def test_time_step_refinement_converges_at_second_order(greatbelt):
    """Short WT case (non-linear aerodynamics, vehicles, smooth road so the forcing is
    smooth): the end state against a dt/2 reference at dt = 0.02 ... 0.0025 s; Newmark
    average acceleration is second order, fitted order within 0.3 of 2. The iterated
    coupling, whose every step is the fixed point: the staggered one adds its first-order
    splitting error (test_staggered_coupling_approaches_the_fixed_point_as_the_step_shrinks)."""
    fleet = _fleet()
    x = np.linspace(0, P.DECK_LENGTH_M, 40)
    wind = generate_wind(x, 22.0, 20.0, 0.1, np.random.default_rng(5))
    frames = constant_speed_frames(-20.0, 25.0, 10.0, 0.1, y=P.LANE_CENTRE_Y_M[0][0], n=3, spacing=40.0, vclass=4)
    results = {}
    for dt in (0.02, 0.01, 0.005, 0.0025, 0.00125):
        s = Cp.SolverSettings(dt=dt, tolerance=1e-13, min_steps_per_period=2, coupling="iterated")
        run = Cp.CoupledRun(
            greatbelt,
            s,
            0.1,
            fleet,
            RoadSurface.flat(-300, 3000),
            wind=wind,
            aero=DeckAerodynamics(),
            wind_t0=0.0,
            n_ids=3,
        )
        static_start.initialise(run, frames[0])
        for a, b in zip(frames[:-1], frames[1:]):
            run.sync(a, b)
            run.advance()
        slot = run.fleet.slot_of_id[0]
        results[dt] = np.concatenate([run.q, run.fleet.u[slot, :14] * 1e-3])
    ref = results[0.00125]
    dts = np.array([0.02, 0.01, 0.005, 0.0025])
    errs = np.array([np.max(np.abs(results[d] - ref)) for d in dts])
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    print(f"dt refinement errors {errs}, fitted order {order:.2f}")
    assert order == pytest.approx(2.0, abs=0.3)


def _staggered_against_iterated(model, deck_aero_step: str):
    """The short WT case of the second-order test (three trucks, turbulent wind, smooth
    road, 10 s) with the staggered coupling against the fixed point to a tight tolerance
    (1e-13) at the same step, dt = 0.01, 0.005, 0.0025 s: (differences relative to the
    response, fitted order, a function giving a run's end state)."""
    fleet = _fleet()
    x = np.linspace(0, P.DECK_LENGTH_M, 40)
    wind = generate_wind(x, 22.0, 20.0, 0.1, np.random.default_rng(5))
    frames = constant_speed_frames(-20.0, 25.0, 10.0, 0.1, y=P.LANE_CENTRE_Y_M[0][0], n=3, spacing=40.0, vclass=4)

    def end_state(dt, coupling, limit=P.STAGGERED_MAX_CONTRACTION):
        s = Cp.SolverSettings(
            dt=dt,
            tolerance=1e-13,
            min_steps_per_period=2,
            coupling=coupling,
            staggered_max_contraction=limit,
            deck_aero_step=deck_aero_step,
        )
        road = RoadSurface.flat(-300, 3000)
        run = Cp.CoupledRun(model, s, 0.1, fleet, road, wind=wind, aero=DeckAerodynamics(), wind_t0=0.0, n_ids=3)
        static_start.initialise(run, frames[0])
        for a, b in zip(frames[:-1], frames[1:]):
            run.sync(a, b)
            run.advance()
        slot = run.fleet.slot_of_id[0]
        return np.concatenate([run.q, run.fleet.u[slot, :14] * 1e-3])

    dts = np.array([0.01, 0.005, 0.0025])
    errs, scale = [], None
    for dt in dts:
        iterated = end_state(dt, "iterated")
        staggered = end_state(dt, "staggered")
        scale = np.abs(iterated).max() if scale is None else scale
        errs.append(np.max(np.abs(staggered - iterated)))
    errs = np.array(errs) / scale
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    print(f"{deck_aero_step}: staggered - iterated at dt {dts}: {errs} of the response, fitted order {order:.2f}")
    return errs, order, end_state


def test_staggered_coupling_approaches_the_fixed_point_as_the_step_shrinks(greatbelt):
    """The staggered coupling (one pass a step, the deck solved directly with the
    multi-rate step's linear aeroelastic terms) against the fixed point. Its error per step
    is the second pass's correction of the vehicles' part of the coupling (the contraction
    times the first pass's change, itself the Newmark predictor's O(dt^2) miss), so over a
    fixed time it falls at first order at least: the fitted order must be at least 0.8
    (0.2 below that bound, the fit's scatter over three halvings; measured 1.52). At
    dt = 0.01 s the difference must lie between 1e-9 and 1e-6 of the response (measured
    3.7e-8): above 1e-9, because a second pass on every substep would leave the
    contraction times that, below 3.7e-10 as the guard holds the contraction below 0.01,
    so a staggered run that still took two passes fails; below 1e-6, because the deck
    motion's aerodynamic forces taken at Newmark's predicted state instead of solved with
    the modes left 1.7e-4 on this case (the scheme before the direct solve; the substep
    deck step's test below measures 1.6e-4), so a staggered run that lost the direct solve fails. And a contraction
    limit below the case's own stops the run, naming the key and the contraction it read (above that limit and
    below the default's)."""
    errs, order, end_state = _staggered_against_iterated(greatbelt, "multirate")
    assert 1e-9 < errs[0] < 1e-6
    assert order >= 0.8
    with pytest.raises(Cp.DivergenceError, match=r"was (\S+), above solver.staggered_max_contraction = 1e-06") as stop:
        end_state(0.01, "staggered", limit=1e-6)
    read = float(str(stop.value).split(" was ")[1].split(",")[0])
    assert 1e-6 < read < P.STAGGERED_MAX_CONTRACTION


def test_staggered_coupling_with_the_substep_deck_step_approaches_the_fixed_point(greatbelt):
    """With the substep deck step (the non-linear forces at every pass: no linear form to
    solve with the modes) the staggered coupling's one pass takes the deck motion's
    aerodynamic forces at Newmark's predicted state as well as the tyres': its error is
    that splitting's, first order at least (fitted order at least 0.8, as above; measured
    0.94) and between 1e-6 and 1e-3 of the response at 0.01 s (measured 1.6e-4: above
    1e-6, the vehicles' part alone being 3.7e-8, so it sees the deck's forces taken
    explicitly; below 1e-3, a tenth of a per cent, far inside the few per cent a study's
    statistics know across realisations)."""
    errs, order, _ = _staggered_against_iterated(greatbelt, "substep")
    assert 1e-6 < errs[0] < 1e-3
    assert order >= 0.8


def test_coupling_scheme_must_be_one_of_the_two():
    with pytest.raises(ValueError, match="coupling = 'loose': allowed 'iterated', 'staggered'"):
        Cp.SolverSettings(coupling="loose")
    with pytest.raises(ValueError, match="staggered_max_contraction = 1.5: allowed 0 < x < 1"):
        Cp.SolverSettings(coupling="staggered", staggered_max_contraction=1.5)
    with pytest.raises(ValueError, match="max_iterations = 1: the staggered coupling"):
        Cp.SolverSettings(coupling="staggered", max_iterations=1)


def test_too_coarse_time_step_is_refused():
    with pytest.raises(Cp.TimeStepError, match="too coarse for the vehicles"):
        Cp.check_time_step(0.02, 0.1, _fleet())
    with pytest.raises(Cp.TimeStepError, match="whole substeps"):
        Cp.check_time_step(0.03, 0.1, _fleet())
    assert Cp.check_time_step(0.01, 0.1, _fleet()) == 10


def test_vehicle_pool_grows_without_changing_the_result(greatbelt):
    """A pool of 2 slots that must grow to hold 6 vehicles gives the same response as a
    pool large enough from the start."""
    fleet = _fleet()
    frames = constant_speed_frames(100.0, 20.0, 3.0, 0.1, y=P.LANE_CENTRE_Y_M[0][0], n=6, spacing=30.0)

    def run(capacity):
        r = Cp.CoupledRun(
            greatbelt,
            Cp.SolverSettings(aero_mode=Cp.AeroMode.OFF),
            0.1,
            fleet,
            RoadSurface.flat(-200, 3000),
            n_ids=6,
            capacity=capacity,
        )
        static_start.initialise(r, frames[0])
        for a, b in zip(frames[:-1], frames[1:]):
            r.sync(a, b)
            r.advance()
        return r

    small, large = run(2), run(64)
    assert small.fleet.capacity == 8 and small.fleet.n_active() == 6
    np.testing.assert_array_equal(small.q, large.q)


def test_station_field_path_reads_and_loads_the_deck_like_the_mode_shapes():
    """The kernel reads the deck under a wheel from the station fields (h, h', alpha) and
    lumps tyre forces onto the same station values; the Python side (statics) uses each
    mode's shape at the wheel. Both must give the same deck height and slope under the
    wheel, and a unit tyre force must load the modes by exactly -Phi (the transpose), for
    any trial state: checked at random points of the default bridge with torsion."""
    from bridgesim.studies.realisation import _default_bridge

    model = _default_bridge(30)
    rng = np.random.default_rng(5)
    q = rng.normal(size=model.n_modes)
    fields = [sh @ q for sh in (model.h, model.dh, model.alpha)]
    vm = np.flatnonzero(np.any(model.h != 0, axis=0) | np.any(model.alpha != 0, axis=0))
    sh, sdh, sa = (np.ascontiguousarray(a[:, vm]) for a in (model.h, model.dh, model.alpha))
    phi, dphi, basis, wb = np.zeros(model.n_modes), np.zeros(model.n_modes), np.empty(11), np.empty(11)
    h_modes = np.flatnonzero(np.any(model.h != 0, axis=0))
    a_modes = np.flatnonzero(np.any(model.alpha != 0, axis=0))
    for x, y in zip(rng.uniform(-50.0, model.x[-1] + 50.0, 200), rng.uniform(-7.6, 7.6, 200)):
        on = K.wheel_shapes(x, y, model.x, sh, sdh, sa, vm.astype(np.int64), phi, dphi)
        k, on_k = K.element_basis(x, model.x, basis)
        K._wheel_weights(basis, y, wb)
        assert on == on_k
        assert K._deck_height(k, wb, *fields) == pytest.approx(phi @ q, rel=1e-12, abs=1e-12)
        assert K._deck_slope(k, wb, *fields) == pytest.approx(dphi @ q, rel=1e-12, abs=1e-14)
        # a unit force at the wheel, lumped onto stations and projected by the station shapes
        FH, FG, FA = np.zeros(model.x.size), np.zeros(model.x.size), np.zeros(model.x.size)
        for field, idx, w in ((FH, k, 0), (FG, k, 1), (FH, k + 1, 2), (FG, k + 1, 3), (FA, k, 4), (FA, k + 1, 5)):
            field[idx] -= wb[w]
        Q = np.zeros(model.n_modes)
        Q[h_modes] += model.h[:, h_modes].T @ FH + model.dh[:, h_modes].T @ FG
        Q[a_modes] += model.alpha[:, a_modes].T @ FA
        np.testing.assert_allclose(Q, -phi, rtol=0, atol=1e-12 * max(np.abs(phi).max(), 1e-30))


def test_newmark_operators_step_a_vehicle_like_the_vehicle_integrator():
    """The packed operators the kernel uses (u_new = cg + PT^T va + RT^T vc + AwT^T g_w)
    advance a truck over a prescribed wheel-input history exactly as the vehicle module's
    own average-acceleration Newmark integrator does with the same loads (to round-off)."""
    m = build("truck_loaded")
    dt, n = 0.005, 400
    ops = newmark_operators(m.M, m.C, m.K, m.gravity_load, m.wheel_dof, dt)
    t = np.arange(n) * dt
    rng = np.random.default_rng(7)
    g_w = m.k_t[None, :] * 0.01 * np.sin(2 * np.pi * 3.0 * t[:, None] + rng.uniform(0, 6, m.n_wheels))
    force = np.tile(m.gravity_load, (n, 1))
    np.add.at(force.T, m.wheel_dof, g_w.T)
    u0 = np.linalg.solve(m.K, m.gravity_load)
    v0 = np.zeros(m.n_dof)
    u_ref, v_ref = newmark(m.M, m.C, m.K, force, u0, v0, dt)
    u, ud = u0.copy(), v0.copy()
    ua = np.linalg.solve(m.M, force[0] - m.C @ ud - m.K @ u)
    for k in range(1, n):
        u, ud, ua = ops.step(u, ud, ua, g_w[k])
        np.testing.assert_allclose(u, u_ref[k], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(ud, v_ref[k], rtol=1e-9, atol=1e-10)


def test_wind_record_start_time_cannot_be_forgotten_nor_overrun(greatbelt):
    """A run with wind needs the record's start time; asking for wind beyond the record
    stops the run naming the time (the kernel used to wrap round the record silently)."""
    x = np.linspace(0, P.DECK_LENGTH_M, 20)
    wind = generate_wind(x, 15.0, 2.0, 0.1, np.random.default_rng(1))
    settings = Cp.SolverSettings()
    with pytest.raises(TypeError, match="wind_t0"):
        Cp.CoupledRun(greatbelt, settings, 0.1, [], RoadSurface.flat(-200, 3000), wind=wind, aero=DeckAerodynamics())
    run = Cp.CoupledRun(
        greatbelt, settings, 0.1, [], RoadSurface.flat(-200, 3000), wind=wind, aero=DeckAerodynamics(), wind_t0=0.0
    )
    empty = Cp.Frame(0.0, *(np.zeros(0, dtype=int) for _ in range(5)), np.zeros(0), np.zeros(0))
    static_start.initialise(run, empty)
    with pytest.raises(Cp.DivergenceError, match="outside the wind record"):
        for _ in range(wind.u.shape[1] + 1):
            run.sync(empty, empty)
            run.advance()
    assert run.t == pytest.approx((wind.u.shape[1] - 1) * wind.dt)
