"""The frequency-domain buffeting solver against closed forms, an independent path and the
time-domain solver; the stationary start.

Tolerances are stated at each test: round-off where both sides compute the same
quantity by different algebra, the statistical scatter of a finite record (derived from
the frequency-domain spectra themselves, Bendat & Piersol sec. 8.2) where the time
domain is compared.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import trapezoid

from bridgesim import parameters as P
from bridgesim.bridge.aero import DeckAerodynamics
from bridgesim.bridge.buffeting import (
    _coherent_projection,
    aerodynamic_matrices,
    buffeting_response,
    frequency_grid,
)
from bridgesim.bridge.turbulence import TurbulenceParameters

from midspan_records import midspan_records, rms_misses

ROOT = Path(__file__).resolve().parent.parent

#: wind points of the solver-against-solver comparisons: both sides use the same grid (its
#: convergence is a separate question: docs/buffeting.md), and 135 keep the time-domain
#: runs cheap
COMPARISON_POINTS = 135


def w_scenario(U: float, duration_s: float, run_up_s: float, start: str, **turbulence):
    """Case 3's W runs at a fixed mean wind with linearised forces on COMPARISON_POINTS."""
    from bridgesim.config import load_scenario

    return load_scenario(
        ROOT / "scenarios" / "case3.toml",
        {
            "duration_s": duration_s,
            "scenarios": ["W"],
            "wind": {"mean_speed_ms": U, "speed_range_ms": None},
            "aero": {"linearised": True},
            "solver": {"run_up_s": run_up_s, "start": start},
            "turbulence": {"n_points": COMPARISON_POINTS, **turbulence},
        },
    )


def test_markov_factor_equals_the_full_coherence_matrix(beam):
    """(G L)(G L)^T = G R G^T with R_kl = exp(-C f |x_k - x_l| / U) built in full, on unequal
    spacing, to round-off (1e-12 relative)."""
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0.0, 1000.0, 40))
    G = rng.standard_normal((5, 40))
    f = np.array([0.01, 0.1, 0.7])
    GL = _coherent_projection(G, f, x, decay=7.0, U=20.0)
    for i, fi in enumerate(f):
        R = np.exp(-7.0 * fi * np.abs(x[:, None] - x[None, :]) / 20.0)
        full = G @ R @ G.T
        assert np.allclose(GL[i] @ GL[i].T, full, rtol=1e-12, atol=1e-12 * np.abs(full).max())


def test_heave_damping_and_mean_lift_match_the_closed_forms(beam):
    """A vertical-only beam: the modal aerodynamic damping is -1/2 rho U B (C_L' + C_D) int h_j h_k
    (aero.DeckAerodynamics.heave_damping) and the mean modal force int L0 h_j; both to 1e-12
    with the same trapezoid rule."""
    model = beam(1000.0, 1e11, 2e4, 3, n_stations=201)
    aero = DeckAerodynamics()
    x = np.linspace(0.0, 1000.0, 101)
    m = aerodynamic_matrices(model, 20.0, aero, x)
    h = model.shapes(x)[0]
    w = m["weights"]
    expected = -aero.heave_damping(20.0) * (h.T * w) @ h
    assert np.allclose(m["C_q"], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    L0 = 0.5 * aero.params.air_density * 400.0 * aero.params.width_m * aero.c0[1]
    assert np.allclose(m["Q_mean"], L0 * (w @ h), rtol=1e-12)


def test_single_mode_response_matches_the_closed_form(beam):
    """One vertical mode of a beam, vertical turbulence fully coherent (decay 0), a lift
    slope only: the variance is int |H|^2 S_Q df with S_Q = (sum_k G_k)^2 S_w and H the
    single-degree transfer with structural plus aerodynamic damping, evaluated on a fine
    uniform grid (0.5 %: two quadratures of one peak)."""
    from dataclasses import replace

    from bridgesim.bridge.aero import AeroCoefficients

    model = replace(beam(1000.0, 1e11, 2e4, 1, n_stations=201), zeta=np.array([0.02]))
    # lift slope 4 /rad only (C_D = C_L = C_M = 0): heave buffeting and heave damping
    table = AeroCoefficients(np.radians([-10.0, 10.0]), np.zeros(2), np.radians([-10.0, 10.0]) * 4.0, np.zeros(2))
    aero = DeckAerodynamics(table)
    turb = TurbulenceParameters(decay_w=0.0, intensity_u=0.1)
    U = 20.0
    res = buffeting_response(model, U, turb, aero, x_out=[500.0], n_wind_points=101)
    x = np.linspace(0.0, 1000.0, 101)
    mats = aerodynamic_matrices(model, U, aero, x)
    b = mats["G_w"][0].sum()  # fully coherent: Q = (sum_k G_k) w
    f = np.linspace(1e-4, 3.0, 400_001)
    w = 2 * np.pi * f
    omega = model.omega[0]
    c = 2 * model.zeta[0] * omega - mats["C_q"][0, 0]
    k = omega**2 - mats["K_q"][0, 0]
    H2 = 1.0 / ((k - w**2) ** 2 + (w * c) ** 2)
    var_q = trapezoid(H2 * b * b * turb.spectrum("w", f, U), f)
    h_mid = model.shapes([500.0])[0][0, 0]
    assert res.rms["h"][0] == pytest.approx(np.sqrt(var_q) * abs(h_mid), rel=5e-3)


@pytest.mark.verify
def test_frequency_grid_is_converged():
    """The default grid against one four times denser: RMS of h, p, alpha at midspan
    within 0.1 % (the grid's quadrature error, stated in buffeting.frequency_grid)."""
    from bridgesim.config import load_scenario
    from bridgesim.studies.realisation import aerodynamics, bridge_model

    sc = load_scenario(ROOT / "scenarios" / "case3.toml")
    model, aero, turb = bridge_model(sc), aerodynamics(sc), sc.turbulence.parameters()
    kw = {"x_out": [P.MIDSPAN_X_M], "n_wind_points": COMPARISON_POINTS}
    coarse = buffeting_response(model, 22.5, turb, aero, **kw)
    fine = buffeting_response(model, 22.5, turb, aero, f=frequency_grid(model, n_log=12000, per_mode=1600), **kw)
    for c in ("h", "p", "alpha"):
        assert coarse.rms[c][0] == pytest.approx(fine.rms[c][0], rel=1e-3), c


@pytest.fixture(scope="module")
def time_domain_runs():
    """W runs with linearised forces at three mean winds, 4 realisations x 3000 s each after
    a 600 s run-up (long against the slowest mode's decay, about 325 s, so the start does
    not bias them): the deck's midspan histories and the matching frequency-domain result
    (from 1/(2 T_record): the time domain holds nothing below its record's first harmonic)."""
    from bridgesim.studies.realisation import aerodynamics, bridge_model

    out = {}
    for U in (15.0, 20.0, 25.0):
        sc = w_scenario(U, 3000.0, 600.0, "static")
        model = bridge_model(sc)
        fd = buffeting_response(
            model,
            U,
            sc.turbulence.parameters(),
            aerodynamics(sc),
            x_out=[P.MIDSPAN_X_M],
            n_wind_points=COMPARISON_POINTS,
            f_lo=0.5 / 3600.0,
        )
        out[U] = (fd, midspan_records(sc, 4))
    return out


@pytest.mark.parametrize("U", [15.0, 20.0, 25.0])
@pytest.mark.verify
def test_time_domain_rms_matches_the_frequency_domain(time_domain_runs, U):
    """Pooled RMS of 4 records of 3000 s at midspan within 3 standard errors of the
    frequency-domain RMS, the standard error derived from the frequency-domain spectrum
    for that record length (BuffetingResult.rms_relative_error / sqrt(4)). The standard
    errors are printed: about 2 % for h, 7 % for p and 6 % for alpha at 20 m/s."""
    fd, records = time_domain_runs[U]
    assert rms_misses(fd, records, 3000.0, f"U {U}") == []


@pytest.mark.parametrize("U", [15.0, 20.0, 25.0])
@pytest.mark.verify
def test_time_domain_mean_matches_the_frequency_domain(time_domain_runs, U):
    """The mean: the records' time mean lies within 3 standard errors of the frequency
    domain's static solve (K - K_q) q = Q_mean, Var(mean) = S(0) / (2 T) with the one-sided
    spectrum's low-frequency value, plus 1 % (the static start itself is the same solve:
    test_time_domain_free_decay_is_the_frequency_domain_system starts from it)."""
    fd, records = time_domain_runs[U]
    for c in ("h", "p", "alpha"):
        s0 = float(fd.psd[c][0, 0])
        se = np.sqrt(s0 / (2.0 * 3000.0 * len(records)))
        td_mean = np.mean([rec[c].mean() for rec in records])
        assert abs(td_mean - fd.mean[c][0]) <= 3.0 * se + 0.01 * abs(fd.mean[c][0]), (c, td_mean, fd.mean[c][0], se)


@pytest.mark.verify
def test_stationary_draws_have_the_response_covariance():
    """20,000 draws of stationary_state: their sample covariance of (q, q') equals the
    frequency-domain covariance within 4 sampling standard errors (sqrt(2 / n) of each
    variance, 0.01 relative, and the same absolute scale off the diagonal)."""
    from bridgesim.bridge.buffeting import stationary_state
    from bridgesim.config import load_scenario
    from bridgesim.studies.realisation import aerodynamics, bridge_model

    sc = load_scenario(ROOT / "scenarios" / "case3.toml")
    model = bridge_model(sc)
    res = buffeting_response(
        model,
        22.5,
        sc.turbulence.parameters(),
        aerodynamics(sc),
        x_out=[P.MIDSPAN_X_M],
        n_wind_points=COMPARISON_POINTS,
    )
    rng = np.random.default_rng(5)
    n = 20_000
    draws = np.array([np.concatenate(stationary_state(res, rng)) for _ in range(n)])
    nm = model.n_modes
    cov = np.block([[res.cov_q, res.cov_q_qd], [res.cov_q_qd.T, res.cov_qd]])
    sample = np.cov(draws.T)
    scale = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    assert sample.shape == (2 * nm, 2 * nm)
    assert np.all(np.abs(sample - cov) <= 4.0 * np.sqrt(2.0 / n) * scale + 1e-30)


def test_covariances_solve_the_lyapunov_equation():
    """Two coupled modes under white forcing of one-sided spectrum S0 [1/Hz]: the
    covariances the solver integrates from S_qq = H S0 H^* (cov q, cov q', and the sign of
    E[q q'^T]) equal the solution of A P + P A^T + B (S0 / 2) B^T = 0 (the state-space
    form, scipy's Lyapunov solver), to 2e-3 (the quadrature of the two peaks)."""
    from scipy.linalg import solve_continuous_lyapunov

    from bridgesim.bridge.buffeting import _result

    K = np.array([[1.0, 0.3], [0.3, 2.5]])
    C = np.array([[0.08, 0.05], [-0.02, 0.12]])
    S0 = np.array([[1.0, 0.4], [0.4, 0.7]])
    f = np.unique(np.concatenate([np.linspace(1e-5, 3.0, 300_001), np.geomspace(3.0, 300.0, 20_000)]))
    w = 2 * np.pi * f
    Z = K[None] - (w**2)[:, None, None] * np.eye(2)[None] + 1j * w[:, None, None] * C[None]
    H = np.linalg.inv(Z)
    S_qq = H @ S0 @ np.conj(np.swapaxes(H, 1, 2))
    mats = {"C_q": np.zeros((2, 2)), "K_q": np.zeros((2, 2))}
    res = _result(1.0, f, np.empty(0), {}, {}, {}, mats, S_qq, np.zeros(2), keep_modal_psd=False)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -C]])
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    P_exact = solve_continuous_lyapunov(A, -B @ (S0 / 2.0) @ B.T)
    got = np.block([[res.cov_q, res.cov_q_qd], [res.cov_q_qd.T, res.cov_qd]])
    assert np.allclose(got, P_exact, rtol=2e-3, atol=2e-3 * np.abs(P_exact).max())
    assert abs(res.cov_q_qd[0, 1]) > 0.05 * np.sqrt(res.cov_q[0, 0] * res.cov_qd[1, 1])  # a cross term to get right


def test_unstable_wind_has_no_stationary_response():
    """Above the linearised deck's aeroelastic limit (about 31 m/s on the default bridge,
    a torsion-led mode) the solver refuses, naming the speed and the growth rate."""
    from bridgesim.bridge.buffeting import BuffetingError
    from bridgesim.config import load_scenario
    from bridgesim.studies.realisation import aerodynamics, bridge_model

    sc = load_scenario(ROOT / "scenarios" / "case3.toml")
    with pytest.raises(BuffetingError, match="mean wind 40 m/s: the linearised deck is unstable"):
        buffeting_response(bridge_model(sc), 40.0, sc.turbulence.parameters(), aerodynamics(sc), n_wind_points=135)


def test_the_run_starts_from_the_drawn_state_and_w_and_wt_draw_the_same():
    """The plumbing: with no run-up, a W run's first recorded state is its static state
    plus the drawn dq (to round-off); W and WT of a realisation draw the same state, T none."""
    from bridgesim.studies.realisation import prepare_inputs, run_realisation

    sc = w_scenario(20.0, 1.0, 0.0, "stationary").model_copy(update={"scenarios": ("W", "T", "WT")})
    w_in, wt_in, t_in = (prepare_inputs(sc, name, 3) for name in ("W", "WT", "T"))
    assert t_in.start_state is None
    for a, b in zip(w_in.start_state, wt_in.start_state):
        np.testing.assert_array_equal(a, b)
    static = run_realisation(w_scenario(20.0, 1.0, 0.0, "static"), "W", 3).history.arrays()[1][0]
    moved = run_realisation(sc, "W", 3).history.arrays()[1][0]
    dq = w_in.start_state[0]
    assert np.allclose(moved - static, dq, rtol=1e-10, atol=1e-12 * np.abs(dq).max())


@pytest.mark.verify
def test_the_stationary_start_gives_stationary_records_from_the_start():
    """24 W realisations (linearised forces, 20 m/s) started from the stationary state with
    no run-up: the RMS over their first 600 s at midspan equals the long-run (frequency-
    domain) RMS within 3 standard errors of a 24-record mean (derived as in
    test_time_domain_rms_matches_the_frequency_domain; about 2 % for h, 7 % for p and 5 %
    for alpha). The static start's figures over 8 records are printed beside them; its
    expected shortfall in p (about 10 % in the first lateral mode's part, which decays over
    ~325 s) is within the scatter of so few 600 s records, so this test shows that the
    stationary start is right, not that the static one is wrong (docs/buffeting.md)."""
    from bridgesim.studies.realisation import aerodynamics, bridge_model, run_realisation

    def scenario(start, run_up):
        return w_scenario(20.0, 600.0, run_up, start)

    sc = scenario("stationary", 0.0)
    fd = buffeting_response(
        bridge_model(sc),
        20.0,
        sc.turbulence.parameters(),
        aerodynamics(sc),
        x_out=[P.MIDSPAN_X_M],
        n_wind_points=COMPARISON_POINTS,
        f_lo=0.5 / 600.0,
    )
    n = 24
    ratios = {}
    for label, s in (("stationary, no run-up", sc), ("static, 60 s run-up", scenario("static", 60.0))):
        ms = {c: [] for c in ("h", "p", "alpha")}
        for r in range(n if label.startswith("stationary") else 8):
            res = run_realisation(s, "W", r)
            for c in ms:
                v = res.response_at(P.MIDSPAN_X_M, c)[1]
                ms[c].append(np.mean((v - fd.mean[c][0]) ** 2))
        ratios[label] = {c: np.sqrt(np.mean(v)) / fd.rms[c][0] for c, v in ms.items()}
        print(label, {c: round(float(v), 3) for c, v in ratios[label].items()})
    for c in ("h", "p", "alpha"):
        se = float(fd.rms_relative_error(c, 600.0)[0]) / np.sqrt(n)
        assert abs(ratios["stationary, no run-up"][c] - 1.0) <= 3.0 * se, (c, ratios, se)


def test_time_domain_free_decay_is_the_frequency_domain_system():
    """Turbulence off, linearised forces, the bridge started from a modal displacement: the
    time-domain record equals the free response exp(A t) x0 of the frequency domain's
    system (K_s - K_q, C_s - C_q) to 1e-4 of the start amplitude over 60 s with the
    iterated coupling. Both sides' aerodynamic damping and stiffness (every coupling term)
    are then the same; the remaining difference is Newmark's period error at the step
    (measured 1.0e-5), and the same with the staggered coupling (the default), which solves
    the deck with these terms directly (measured 1.0e-5; 4.4e-4 when they were taken at
    Newmark's predicted state instead)."""
    import dataclasses

    from scipy.linalg import expm

    from bridgesim.studies.realisation import (
        ModalHistory,
        NoTraffic,
        aerodynamics,
        build_run,
        integrate,
        prepare_inputs,
    )

    U = 20.0
    sc = w_scenario(U, 60.0, 0.0, "static", intensity_u=0.0)
    inputs = prepare_inputs(sc, "W", 0)
    model = inputs.model
    nm = model.n_modes
    dq = np.zeros(nm)
    dq[[0, 1, 2, 4]] = [0.5, 0.3, 0.2, 0.1]
    inputs = dataclasses.replace(inputs, start_state=(dq, np.zeros(nm)))
    records = {}
    for coupling in ("iterated", "staggered"):
        settings = dataclasses.replace(inputs.settings, coupling=coupling)
        run, history = build_run(dataclasses.replace(inputs, settings=settings), 1), ModalHistory(1)
        integrate(run, NoTraffic(sc.traffic.dt_s), inputs, [history])
        records[coupling] = history.arrays()
    t, q, _ = records["iterated"]
    m = aerodynamic_matrices(model, U, aerodynamics(sc), np.linspace(0.0, model.x[-1], sc.turbulence.n_points))
    C = np.diag(2 * model.zeta * model.omega) - m["C_q"]
    K = np.diag(model.omega**2) - m["K_q"]
    A = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-K, -C]])
    q_static = np.linalg.solve(K, m["Q_mean"])
    x0 = np.concatenate([q[0] - q_static, np.zeros(nm)])
    exact = np.array([(expm(A * (t[k] - t[0])) @ x0)[:nm] for k in range(0, t.size, 50)])
    assert np.allclose(q[::50] - q_static, exact, rtol=0.0, atol=1e-4 * np.abs(dq).max())
    t_s, q_s, _ = records["staggered"]
    assert np.array_equal(t_s, t)
    assert np.allclose(q_s[::50] - q_static, exact, rtol=0.0, atol=1e-4 * np.abs(dq).max())
