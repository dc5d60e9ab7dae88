"""Traffic in the deck's wind (bridgesim.traffic.traffic_aero): occupancy, increments, and the
coupled solver's deck under a uniform occupancy against a static solve with the changed
coefficients."""

from __future__ import annotations

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.bridge.aero import DeckAerodynamics, trapezoid_weights
from bridgesim.bridge.turbulence import WindField
from bridgesim.solver import coupling as Cp
from bridgesim.solver import static_start
from bridgesim.traffic.traffic_aero import TrafficDeckAero, occupancy, tributary_bounds
from bridgesim.vehicles.roughness import RoadSurface

LENGTH = np.array([4.5, 6.0, 12.0, 16.5, 16.5])
HEIGHT = np.array([1.3, 2.0, 2.75, 2.9, 2.9])


def _occupancy(front, dsign, y, vclass, x, h_ref=2.0):
    out = np.zeros((2, x.size))
    occupancy(
        np.asarray(front, float),
        np.asarray(dsign, float),
        np.asarray(y, float),
        np.asarray(vclass, np.int64),
        np.ones(len(front), dtype=np.bool_),
        LENGTH,
        HEIGHT,
        h_ref,
        tributary_bounds(x),
        out,
    )
    return out


def test_occupancy_by_hand():
    """An eastbound car (front at 23 m, body back to 18.5 m) on the windward side and a
    westbound bus (front at 31 m, body forward to 43 m) on the leeward side, wind points
    every 10 m: tributary lengths [15, 25] and [25, 35], [35, 45] (10 m each)."""
    x = np.arange(0.0, 101.0, 10.0)
    phi = _occupancy([23.0, 31.0], [1.0, -1.0], [-5.0, 5.0], [0, 2], x)
    expected = np.zeros((2, x.size))
    expected[0, 2] = 4.5 * 1.3 / (10.0 * 2.0)  # the car lies wholly within [15, 25]
    expected[1, 3] = 4.0 * 2.75 / (10.0 * 2.0)  # the bus: 31..35 in [25, 35]
    expected[1, 4] = 8.0 * 2.75 / (10.0 * 2.0)  # and 35..43 in [35, 45]
    np.testing.assert_allclose(phi, expected, rtol=1e-14, atol=1e-15)


def test_occupancy_conserves_the_side_area_and_clips_at_the_deck_ends():
    """sum_k phi_k w_k = sum of (length x height / h_ref) of each side's vehicles wholly on
    the deck (to round-off); a vehicle half beyond an end counts with the half on the deck."""
    rng = np.random.default_rng(4)
    x = np.linspace(0.0, P.DECK_LENGTH_M, 537)
    w = trapezoid_weights(x)
    n = 200
    vclass = rng.integers(0, 5, n)
    dsign = rng.choice([-1.0, 1.0], n)
    front = rng.uniform(20.0, P.DECK_LENGTH_M - 20.0, n)
    y = rng.choice([-7.0, -3.5, 3.5, 7.0], n)
    phi = _occupancy(front, dsign, y, vclass, x)
    for side, on_side in enumerate((y < 0, y > 0)):
        expected = np.sum(LENGTH[vclass[on_side]] * HEIGHT[vclass[on_side]]) / 2.0
        np.testing.assert_allclose(phi[side] @ w, expected, rtol=1e-12)
    half = _occupancy([P.DECK_LENGTH_M + 8.25], [1.0], [-3.5], [3], x)  # a truck half off the east end
    np.testing.assert_allclose(half[0] @ w, 8.25 * 2.9 / 2.0, rtol=1e-12)


def test_forces_are_the_bare_deck_plus_occupancy_times_the_increment_decks():
    """Full and linearised quasi-steady forces are linear in the coefficients: the deck with
    a uniform occupancy's table (effective_table) gives the bare deck's forces plus phi times
    each side's increment deck's, for any relative wind (to 1e-9: the linearised deck takes
    its slopes from the table by differences, which round at ~1e-10)."""
    rng = np.random.default_rng(5)
    inc = np.array([[0.01, -0.02, 0.004, 0.1, -0.3, 0.05], [0.005, 0.01, -0.002, 0.0, 0.2, 0.0]])
    ta = TrafficDeckAero(inc, 2.0, LENGTH, HEIGHT, scale=1.7)
    phi = (0.6, 0.25)
    n = 50
    args = (
        rng.normal(0, 3, n),
        rng.normal(0, 2, n),
        rng.normal(0, 0.5, n),
        rng.normal(0, 0.5, n),
        rng.normal(0, 0.02, n),
        rng.normal(0, 0.02, n),
    )
    for linearised in (False, True):
        bare = DeckAerodynamics(linearised=linearised)
        changed = DeckAerodynamics(
            ta.effective_table(bare.table, bare.params.static_angle_rad, *phi), bare.params, linearised=linearised
        )
        expected = [np.array(f) for f in bare.forces(20.0, *args)]
        for p_, side in zip(phi, ta.side_aerodynamics(bare)):
            for e, f in zip(expected, side.forces(20.0, *args)):
                e += p_ * f
        for e, f in zip(expected, changed.forces(20.0, *args)):
            np.testing.assert_allclose(f, e, rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module")
def greatbelt():
    from bridgesim.bridge.structure import build

    return build(n_modes=12)


def _steady_run(model, aero, deck_traffic, phi=None):
    x = np.linspace(0.0, P.DECK_LENGTH_M, 135)
    zeros = np.zeros((x.size, 64))
    wind = WindField(x=x, dt=0.5, mean_speed=25.0, u=zeros, v=zeros, w=zeros)
    run = Cp.CoupledRun(
        model,
        Cp.SolverSettings(aero_mode=Cp.AeroMode.FULL),
        0.1,
        [],
        RoadSurface.flat(-200, 3000),
        wind=wind,
        aero=aero,
        wind_t0=0.0,
        deck_traffic=deck_traffic,
    )
    if phi is not None:  # the occupancy held uniform (no vehicles needed for the deck's side of it)

        def uniform(front, y):
            run.occupancy[:] = np.asarray(phi)[:, None]

        run.update_occupancy = uniform
        uniform(None, None)
    return run


def test_uniform_occupancy_static_response_is_the_static_solve_with_changed_coefficients(greatbelt):
    """Steady 25 m/s wind, a uniform occupancy (windward 0.8, leeward 0.4) and increments on
    all three coefficients: (1) the static start with the traffic increments equals the
    static solve of a bare deck whose table is the changed one (a separate path: the table
    changed, not forces superposed; to 1e-10); (2) the compiled solver then holds that state
    for 30 s (its increment forces are the Python ones: drift < 1e-9 of the deflection);
    (3) drag-only increments scale the mean lateral deflection at midspan by the drag ratio
    (C_D + phi dC_D) / C_D (to 1e-9: the first 12 modes hold no torsional mode, so the
    deck does not twist and the lateral modes carry the drag alone)."""
    phi = (0.8, 0.4)
    inc = np.array([[0.02, -0.03, 0.006, 0.0, 0.0, 0.0], [0.01, 0.01, -0.002, 0.0, 0.0, 0.0]])
    ta = TrafficDeckAero(inc, 2.0, LENGTH, HEIGHT)
    bare = DeckAerodynamics()
    changed = DeckAerodynamics(ta.effective_table(bare.table, 0.0, *phi), bare.params)
    with_traffic = _steady_run(greatbelt, bare, ta, phi)
    q_traffic = static_start.initialise(with_traffic).copy()
    q_changed = static_start.initialise(_steady_run(greatbelt, changed, None)).copy()
    np.testing.assert_allclose(q_traffic, q_changed, rtol=1e-10, atol=1e-10 * np.abs(q_changed).max())
    empty = Cp.Frame(0.0, *(np.zeros(0, dtype=int) for _ in range(5)), np.zeros(0), np.zeros(0))
    for _ in range(300):
        with_traffic.sync(empty, empty)
        with_traffic.advance()
    assert np.max(np.abs(with_traffic.q - q_traffic)) < 1e-9 * np.max(np.abs(q_traffic))

    drag_only = TrafficDeckAero(np.array([[0.02, 0, 0, 0, 0, 0], [0.01, 0, 0, 0, 0, 0]]), 2.0, LENGTH, HEIGHT)
    _, p0, _ = greatbelt.shapes([P.MIDSPAN_X_M])
    q_bare = static_start.initialise(_steady_run(greatbelt, bare, None)).copy()
    q_drag = static_start.initialise(_steady_run(greatbelt, bare, drag_only, phi)).copy()
    c_d = bare.table.at(0.0)[0]
    predicted = (c_d + phi[0] * 0.02 + phi[1] * 0.01) / c_d
    assert (p0[0] @ q_drag) / (p0[0] @ q_bare) == pytest.approx(predicted, rel=1e-9)


def test_increment_tables_and_scale():
    inc = np.array([[0.01, 0.02, 0.003, 0.1, 0.2, 0.3], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    ta = TrafficDeckAero(inc, 2.0, LENGTH, HEIGHT, scale=2.0)
    grid = np.linspace(-0.1, 0.1, 5)
    cd, cl, cm, c0, c1 = ta.tables(grid, 0.02)
    np.testing.assert_allclose(c0[0], [0.02, 0.04, 0.006])
    np.testing.assert_allclose(c1[0], [0.2, 0.4, 0.6])
    np.testing.assert_allclose(cd[0], 0.02 + 0.2 * (grid - 0.02))
    assert not np.any(cd[1]) and not np.any(cm[1])


def test_the_default_increments_are_the_parameters():
    from bridgesim.config import Scenario

    ta = TrafficDeckAero.from_scenario(Scenario())
    np.testing.assert_array_equal(ta.increments[0], P.TRAFFIC_DECK_AERO["windward"])
    np.testing.assert_array_equal(ta.increments[1], P.TRAFFIC_DECK_AERO["leeward"])
    assert ta.class_height_m[P.VEHICLE_CLASSES.index("car")] == pytest.approx(
        P.VEHICLE_AERO["car"]["side_area_m2"] / ta.class_length_m[0]
    )
