"""The unsteady deck model in the time domain (``aero.model = "unsteady"``) against
independent references: the quasi-steady model it must reduce to, the state-space system of
its own rational approximation (exponential of the matrix), the p-k eigenvalue analysis
of the flutter derivatives themselves, Liepmann's admittance, and the frequency-domain
solver with the same derivatives and admittance.

Tolerances are stated at each test: round-off where both sides compute the same model by
different algebra; Newmark's period error where a step is compared with the exact flow;
the fits' own reported errors where a fitted form meets the function it approximates;
the statistical scatter of a finite record (derived from the frequency-domain spectra,
Bendat & Piersol sec. 8.2) where random records are compared.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.bridge.admittance import AdmittanceError, fit_liepmann, liepmann_modulus_squared

from midspan_records import midspan_records, rms_misses

ROOT = Path(__file__).resolve().parent.parent

#: wind points of the comparisons (as tests/test_buffeting.py: both sides on the same grid)
POINTS = 135


def scenario(U: float, duration_s: float, run_up_s: float, model: str, derivatives: str = "flat-plate",
             admittance: str = "none", start: str = "static", **turbulence):  # fmt: skip
    """Case 3's W runs at a fixed mean wind with linearised forces (the frequency domain's)."""
    from bridgesim.config import load_scenario

    return load_scenario(
        ROOT / "scenarios" / "case3.toml",
        {
            "duration_s": duration_s,
            "scenarios": ["W"],
            "wind": {"mean_speed_ms": U, "speed_range_ms": None},
            "aero": {"linearised": True, "model": model, "flutter_derivatives": derivatives, "admittance": admittance},
            "solver": {"run_up_s": run_up_s, "start": start},
            "turbulence": {"n_points": POINTS, **turbulence},
        },
    )


def free_run(U: float, duration_s: float, dq, derivatives: str = "flat-plate", dqd=None, coupling=None):
    """Turbulence off, the bridge started from its mean state moved by the modal
    displacement ``dq`` and rate ``dqd`` (default none), with ``coupling`` (default the
    scenario's): the run (its unsteady model's matrices) and the modal record."""
    from bridgesim.studies.realisation import ModalHistory, NoTraffic, build_run, integrate, prepare_inputs

    sc = scenario(U, duration_s, 0.0, "unsteady", derivatives, intensity_u=0.0)
    if coupling is not None:
        sc = sc.model_copy(update={"solver": sc.solver.model_copy(update={"coupling": coupling})})
    inputs = prepare_inputs(sc, "W", 0)
    nm = inputs.model.n_modes
    rate = np.zeros(nm) if dqd is None else np.asarray(dqd, dtype=float)
    inputs = dataclasses.replace(inputs, start_state=(np.asarray(dq, dtype=float), rate))
    run, history = build_run(inputs, 1), ModalHistory(1)
    integrate(run, NoTraffic(sc.traffic.dt_s), inputs, [history])
    t, q, _ = history.arrays()
    return run, t, q


def test_admittance_fit_is_within_its_stated_error_of_liepmann():
    """The filter's |chi|^2 against Liepmann's 1 / (1 + pi K) over the fitted band: within
    the 1.2 % parameters.UNSTEADY_ADMITTANCE_STATES states (and the fit reports what it
    measured); chi(0) = 1 exactly (a steady gust acts quasi-steadily); the filter is
    stable (poles positive) and its error grows with fewer states."""
    fit = fit_liepmann(P.UNSTEADY_ADMITTANCE_STATES)
    K = np.geomspace(*fit.band, 1000)
    error = np.max(np.abs(np.abs(fit.response(K)) ** 2 / liepmann_modulus_squared(K) - 1.0))
    assert error <= 0.012
    assert error == pytest.approx(fit.error, abs=2e-3)
    assert fit.response([0.0])[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(fit.poles > 0)
    assert fit_liepmann(4).error > fit.error
    with pytest.raises(AdmittanceError, match="off by"):
        fit_liepmann(2)


def test_quasi_steady_derivatives_reproduce_the_quasi_steady_model():
    """The unsteady model given the quasi-steady forces as flutter derivatives, without
    admittance, is the linearised quasi-steady model: its rational fit is exact (constant
    stiffness, damping linear in iK), so the W records agree to round-off (1e-9 of their
    largest value) with those of the multi-rate step's own linearisation."""
    from bridgesim.studies.realisation import run_realisation

    records = {}
    for model in ("quasi-steady", "unsteady"):
        res = run_realisation(scenario(20.0, 60.0, 10.0, model, "quasi-steady"), "W", 0)
        records[model] = {c: res.response_at(P.MIDSPAN_X_M, c)[1] for c in ("h", "p", "alpha")}
    for c in ("h", "p", "alpha"):
        a, b = records["quasi-steady"][c], records["unsteady"][c]
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a)), c


def test_free_response_is_the_rational_state_space_system():
    """Turbulence off, flat-plate derivatives at 30 m/s, the bridge started from a modal
    displacement: the record equals exp(A t) x0 of the rational approximation's own state
    space, x = (q - q_ref, q', r_1 .. r_L) with
    (I - M_se) q'' = -(K_s - K_se) q - (C_s - C_se) q' + sum_l R_l r_l, r_l' = q' - beta_l r_l,
    to 1e-4 of the start amplitude over 60 s (Newmark's period error at dt = 0.01 s, as the
    quasi-steady free decay of tests/test_buffeting.py) with the iterated coupling: the
    kernel's lag states, mass term and their coupling are that system. Against a plain
    replica of the same discrete scheme (Newmark's average acceleration and the
    trapezoidal lag update, solved directly), to 2e-5 absolute (measured 9e-6): each
    step's fixed point stops within 1e-8 of the whole q, 2.7e-5 here with the static sag of
    2.7e3 included. The staggered coupling (the default) solves that discrete scheme
    directly (kernel._direct_deck_rhs, kernel._modal_solve; there is no vehicle to leave
    out of its one pass): the same system to 1e-4 (measured 1.1e-5), and the replica to
    1e-7 absolute (measured 1.3e-8, 5e-12 of the static sag the state carries: round-off
    over 6000 steps)."""
    from scipy.linalg import expm

    dq = np.zeros(30)
    dq[[0, 1, 2, 4]] = [0.5, 0.3, 0.2, 0.1]
    run, t, q = free_run(30.0, 60.0, dq, coupling="iterated")
    tda, model = run.unsteady_aero, run.model
    nm, nl = model.n_modes, tda.lag_rate.size
    Minv = np.linalg.inv(np.eye(nm) - tda.M_se)
    Kt = np.diag(model.omega**2) - tda.K_se
    Ct = np.diag(2 * model.zeta * model.omega) - tda.C_se
    n = (2 + nl) * nm
    A = np.zeros((n, n))
    A[:nm, nm : 2 * nm] = np.eye(nm)
    A[nm : 2 * nm, :nm] = -Minv @ Kt
    A[nm : 2 * nm, nm : 2 * nm] = -Minv @ Ct
    for ell in range(nl):
        rows = slice((2 + ell) * nm, (3 + ell) * nm)
        A[nm : 2 * nm, rows] = Minv @ tda.R_lag[ell]
        A[rows, nm : 2 * nm] = np.eye(nm)
        A[rows, rows] = -tda.lag_rate[ell] * np.eye(nm)
    x0 = np.zeros(n)
    x0[:nm] = q[0] - run.q_ref
    exact = np.array([(expm(A * (t[k] - t[0])) @ x0)[:nm] for k in range(0, t.size, 50)])
    assert np.allclose(q[::50] - run.q_ref, exact, rtol=0.0, atol=1e-4 * np.abs(dq).max())
    replica = _discrete_replica(tda, model, q[0] - run.q_ref, run.settings.dt, t.size, run.n_sub)
    assert np.allclose(q - run.q_ref, replica, rtol=0.0, atol=2e-5)
    _, t_s, q_s = free_run(30.0, 60.0, dq, coupling="staggered")
    assert np.array_equal(t_s, t)
    assert np.allclose(q_s[::50] - run.q_ref, exact, rtol=0.0, atol=1e-4 * np.abs(dq).max())
    assert np.allclose(q_s - run.q_ref, replica, rtol=0.0, atol=1e-7)


def _discrete_replica(tda, model, q0, dt, n_out, every):
    """The kernel's scheme for the free, linear unsteady deck, written out: each step solves
    (a0 M_t + a1 C_t + K_t - sum_l R_l / (1 + h_l)) dq = rhs for the increment (Newmark's
    average acceleration, lag states by the trapezoidal rule), M_t = I - M_se,
    C_t = C_s - C_se, K_t = K_s - K_se; the state every ``every`` steps, ``n_out`` of them."""
    nm, nl = q0.size, tda.lag_rate.size
    Mt = np.eye(nm) - tda.M_se
    Ct = np.diag(2 * model.zeta * model.omega) - tda.C_se
    Kt = np.diag(model.omega**2) - tda.K_se
    h = 0.5 * tda.lag_rate * dt
    a0, a1 = 4.0 / dt**2, 2.0 / dt
    S = a0 * Mt + a1 * Ct + Kt - sum(tda.R_lag[ell] / (1 + h[ell]) for ell in range(nl))
    q, qd, lag = q0.copy(), np.zeros(nm), np.zeros((nl, nm))
    qdd = np.linalg.solve(Mt, -Kt @ q - Ct @ qd)
    out = [q.copy()]
    while len(out) < n_out:
        for _ in range(every):
            held = sum(tda.R_lag[ell] @ ((1 - h[ell]) * lag[ell] / (1 + h[ell])) for ell in range(nl))
            d = np.linalg.solve(S, Mt @ (2 * a1 * qd + qdd) + Ct @ qd - Kt @ q + held)
            q, qd, qdd = q + d, a1 * d - qd, a0 * d - 2 * a1 * qd - qdd
            lag = ((1 - h)[:, None] * lag + d[None]) / (1 + h)[:, None]
        out.append(q.copy())
    return np.array(out)


def test_modal_rational_form_is_the_frequency_domain_self_excited_matrix():
    """K_se + i w C_se - w^2 M_se + sum_l R_l i w / (i w + beta_l), the time domain's modal
    forces at circular frequency w, against the frequency domain's K_ae + i w C_ae
    (bridgesim.bridge.flutter.aeroelastic_matrices, the flat plate's derivatives exact) at
    the modes' own frequencies and at 10 m/s, where B / U = 3.1 s separates the powers of
    the reduced frequency: within what the fit's own error there allows, q_bar sum_pairs
    |F_fit - F| |S_pair| entry by entry (the triangle inequality), plus round-off. A wrong
    power of B / U on any term would exceed it many times."""
    from bridgesim.bridge.aero import trapezoid_weights
    from bridgesim.bridge.flutter import _SHAPE, aeroelastic_matrices, point_integrals
    from bridgesim.bridge.flutter_derivatives import PAIRS, flat_plate
    from bridgesim.bridge.unsteady import time_domain_aero
    from bridgesim.studies.realisation import bridge_model

    U = 10.0
    model = bridge_model(scenario(U, 10.0, 0.0, "unsteady"))
    x = np.linspace(0.0, P.DECK_LENGTH_M, POINTS)
    shapes, weights = model.shapes(x), trapezoid_weights(x)
    zero = np.zeros(3)
    tda = time_domain_aero(shapes, weights, model.omega, U, flat_plate(), zero, zero)
    integrals = point_integrals(shapes, weights)
    for w in model.omega[::5]:
        s = 1j * w
        lags = sum(tda.R_lag[ell] * s / (s + tda.lag_rate[ell]) for ell in range(tda.lag_rate.size))
        td = tda.K_se + s * tda.C_se + s * s * tda.M_se + lags
        C_ae, K_ae = aeroelastic_matrices(integrals, U, w, flat_plate(), P.AIR_DENSITY, P.DECK_WIDTH_M)
        fd = K_ae + s * C_ae
        K = P.DECK_WIDTH_M * w / U
        d = flat_plate().at(K)
        bound = np.zeros_like(fd.real)
        for (force, motion), (stiff, damp) in PAIRS.items():
            miss = abs(tda.rational.evaluate((force, motion), K)[0] - K * K * (d[stiff] + 1j * d[damp]))
            S = P.DECK_WIDTH_M ** ((force == "M") + (motion == "alpha")) * integrals[_SHAPE[force] + _SHAPE[motion]]
            bound += 0.5 * P.AIR_DENSITY * U**2 * miss * np.abs(S)
        assert np.all(np.abs(td - fd) <= bound + 1e-12 * np.abs(fd).max()), w


class _StillLoads:
    """Records the kernel's still-deck loads of the unsteady model after every traffic step
    (the last substep's: the mean, the buffeting passed directly and through the filter)."""

    def __init__(self):
        self.t, self.Q = [], []

    def start(self, run, n_steps): ...
    def frame(self, run, k): ...
    def window(self, run): ...
    def finish(self, run, totals): ...
    def close(self): ...
    def abort(self): ...

    def step(self, run, info):
        if info.k > 0:
            self.t.append(run.t)
            self.Q.append(run._deck_scratch.Q_still.copy())


def test_kernel_filters_a_sinusoidal_gust_by_the_fitted_admittance():
    """A vertical gust W sin(w t), the same at every wind point, through the kernel's
    admittance filter: the still-deck loads less the mean are the drag's part as it is plus
    chi(i K) times the lift's and moment's, in amplitude and phase, with chi the fitted
    filter's response at K = B w / U (bridgesim.bridge.admittance), to 1e-3 of the
    filtered part's amplitude: the trapezoidal rule's error at dt = 0.01 s and the
    stationary start's at the record's 0.1 s ((beta dt)^2 / 12 for the fastest state).
    The gust's frequency is a whole number of periods in the record, which is periodic."""
    from bridgesim.studies.realisation import NoTraffic, build_run, integrate, prepare_inputs

    U = 20.0
    sc = scenario(U, 60.0, 0.0, "unsteady", "flat-plate", "liepmann")
    inputs = prepare_inputs(sc, "W", 0)
    wind = inputs.wind
    period = wind.w.shape[1] * wind.dt
    f = round(0.2 * period) / period  # about 0.2 Hz, whole periods in the record
    gust = 1.0 * np.sin(2 * np.pi * f * (wind.t + inputs.wind_t0))  # at structural time
    wind.u[:] = 0.0
    wind.w[:] = gust[None, :]
    run, rec = build_run(inputs, 1), _StillLoads()
    integrate(run, NoTraffic(sc.traffic.dt_s), inputs, [rec])
    t, Q = np.array(rec.t), np.array(rec.Q)
    tda = run.unsteady_aero
    direct = tda.G_direct[1].sum(axis=1)  # (modes,) per unit w
    filtered = tda.G_filtered[1].sum(axis=1)
    chi = tda.admittance.response([P.DECK_WIDTH_M * 2 * np.pi * f / U])[0]
    phase = 2 * np.pi * f * t
    expected = run.model.omega**2 * run.q_ref + np.outer(np.sin(phase), direct)
    expected += np.outer(np.abs(chi) * np.sin(phase + np.angle(chi)), filtered)
    assert abs(chi) < 0.6  # the filter acts here (Liepmann's 0.46 at this K)
    assert np.abs(Q - expected).max() <= 1e-3 * np.abs(filtered).max()


def _damping_of_record(t, y, f_guess, zeta_guess):
    """(zeta, f_hz) of the oscillating part of y, fitted by least squares
    (scipy.optimize.curve_fit) as a exp(-sigma t) cos(w_d t + phi) + b exp(-kappa t) + c:
    the aerodynamic lag states, started at rest, leave a slow non-oscillating part beside
    the mode. zeta = sigma / |lambda| and f = w_d / (2 pi), as the p-k analysis reports."""
    from scipy.optimize import curve_fit

    def form(tt, a, sigma, w_d, phi, b, kappa, c):
        return a * np.exp(-sigma * tt) * np.cos(w_d * tt + phi) + b * np.exp(-kappa * tt) + c

    tt = t - t[0]
    w0 = 2 * np.pi * f_guess
    p0 = (y[0] - y[-1], zeta_guess * w0, w0, 0.0, 0.0, 0.1, y[-1])
    popt, _ = curve_fit(form, tt, y, p0=p0, maxfev=50000)
    sigma, w_d = abs(popt[1]), abs(popt[2])
    return sigma / np.hypot(sigma, w_d), w_d / (2 * np.pi)


@pytest.mark.parametrize("U", [20.0, 40.0])
def test_free_decay_damping_matches_the_eigenvalue_analysis(U):
    """The first vertical and first torsional modes' damping (structural and aerodynamic)
    identified from time-domain free decay with flat-plate derivatives, against the p-k
    eigenvalue analysis of the derivatives themselves (bridgesim.bridge.flutter) at the
    same wind: within 5 % (the issue's tolerance); the frequency within 1 %.

    The decay starts from the aeroelastic mode's own shape and rate (the p-k eigenvector
    at its frequency: the two vertical modes 5 % apart at 0.095 and 0.100 Hz couple through
    the wind, and a start in one structural mode would excite both); a damped sinusoid is
    fitted to the mode's own coordinate over 6 periods (:func:`_damping_of_record`). The
    printed ratios are what was measured."""
    from bridgesim.bridge.flutter import aeroelastic_matrices, flutter_analysis, point_integrals
    from bridgesim.bridge.flutter_derivatives import flat_plate
    from bridgesim.studies.realisation import bridge_model

    model = bridge_model(scenario(U, 10.0, 0.0, "unsteady"))
    nm = model.n_modes
    kinds = np.array(model.kind)
    picks = {k: int(np.flatnonzero(kinds == k)[0]) for k in ("vertical", "torsional")}
    x = np.linspace(0.0, P.DECK_LENGTH_M, POINTS)
    from bridgesim.bridge.aero import trapezoid_weights

    integrals = point_integrals(model.shapes(x), trapezoid_weights(x))
    pk = flutter_analysis(model.omega, model.zeta, integrals, np.linspace(1.0, U, 40), flat_plate())
    for kind, j in picks.items():
        zeta_pk, f_pk = pk.zeta[-1, j], pk.f_hz[-1, j]
        w_d = 2 * np.pi * f_pk
        Cae, Kae = aeroelastic_matrices(integrals, U, w_d, flat_plate(), P.AIR_DENSITY, P.DECK_WIDTH_M)
        stiffness, damping = np.diag(model.omega**2) - Kae, np.diag(2 * model.zeta * model.omega) - Cae
        A = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-stiffness, -damping]])
        lam, vec = np.linalg.eig(A)
        k = int(np.argmin(np.abs(lam - complex(-zeta_pk * w_d / np.sqrt(1 - zeta_pk**2), w_d))))
        v = vec[:nm, k] / vec[j, k]  # the mode's own coordinate real, of unit amplitude
        scale = 0.5 if kind == "vertical" else 0.05
        duration = P.DT_TRAFFIC_S * np.ceil(6 / f_pk / P.DT_TRAFFIC_S)
        run, t, q = free_run(U, duration, scale * v.real, dqd=scale * (lam[k] * v).real)
        zeta_td, f_td = _damping_of_record(t, q[:, j], f_pk, zeta_pk)
        print(f"U {U} {kind} mode {j + 1}: damping time / eigen {zeta_td / zeta_pk:.4f} ({zeta_td:.4f}, "
              f"{zeta_pk:.4f}), frequency {f_td / f_pk:.5f}")  # fmt: skip
        assert zeta_td == pytest.approx(zeta_pk, rel=0.05), kind
        assert f_td == pytest.approx(f_pk, rel=0.01), kind


@pytest.fixture(scope="module")
def unsteady_runs():
    """W runs with the unsteady model (flat-plate derivatives, Liepmann's admittance) at two
    mean winds, 4 realisations x 3000 s each after a 600 s run-up (as the quasi-steady
    comparison of tests/test_buffeting.py), with the frequency domain's result for the
    same derivatives and admittance (from 1 / (2 T_record))."""
    from bridgesim.bridge.buffeting import UnsteadyForces, buffeting_response
    from bridgesim.bridge.flutter_derivatives import flat_plate
    from bridgesim.studies.realisation import aerodynamics, bridge_model

    out = {}
    for U in (15.0, 25.0):
        sc = scenario(U, 3000.0, 600.0, "unsteady", "flat-plate", "liepmann")
        fd = buffeting_response(
            bridge_model(sc),
            U,
            sc.turbulence.parameters(),
            aerodynamics(sc),
            x_out=[P.MIDSPAN_X_M],
            n_wind_points=POINTS,
            f_lo=0.5 / 3600.0,
            unsteady=UnsteadyForces(flat_plate(), "liepmann"),
        )
        out[U] = (fd, midspan_records(sc, 4))
    return out


@pytest.mark.parametrize("U", [15.0, 25.0])
@pytest.mark.verify
def test_unsteady_time_domain_rms_matches_the_frequency_domain(unsteady_runs, U):
    """Pooled RMS of h, p and alpha at midspan of 4 records of 3000 s within 3 standard
    errors plus 1 % of the frequency domain's RMS with the same flutter derivatives
    (there exact at every frequency) and admittance (there Liepmann's own modulus).
    The standard error is derived from the frequency-domain spectrum for that record
    length (BuffetingResult.rms_relative_error / sqrt(4)); the 1 % covers the time
    domain's two fits: the admittance filter's |chi|^2 is within 1.2 % of Liepmann's
    (0.6 % on an RMS) and the rational approximation within 0.05 % of the forces. The
    ratios and standard errors are printed."""
    fd, records = unsteady_runs[U]
    assert rms_misses(fd, records, 3000.0, f"unsteady, U {U}", allowance=0.01) == []


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"aero": {"model": "unsteady"}, "solver": {"deck_aero_step": "substep"}}, "deck_aero_step"),
        ({"aero": {"model": "unsteady"}, "mechanisms": {"traffic_deck_aerodynamics": True}}, "traffic_deck_aero"),
        ({"aero": {"model": "unsteady", "flutter_derivatives": "no-such-set.csv"}}, "flutter_derivatives"),
        ({"aero": {"model": "unsteady", "admittance": "sears"}}, "admittance"),
        ({"aero": {"model": "unsteady", "rational_lags": 9}}, "rational_lags"),
    ],
)
def test_scenario_refuses_what_the_unsteady_model_cannot_run(overrides, message):
    """Each refusal names the key and what is allowed, before any run."""
    from bridgesim.config import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match=message):
        load_scenario(ROOT / "scenarios" / "case3.toml", overrides)


def test_deck_aero_flag_sets_the_model_of_every_file():
    """``--deck-aero`` (run, attribute, bounds, worst) is aero.model over each file."""
    from bridgesim.cli import _run_overrides, build_parser

    args = build_parser().parse_args(["attribute", "scenarios/case3.toml", "--deck-aero", "unsteady"])
    assert _run_overrides(args) == {"aero": {"model": "unsteady"}}
    args = build_parser().parse_args(["run", "scenarios/case3.toml", "--duration", "30"])
    assert _run_overrides(args) == {"duration_s": 30.0}


def test_an_attribution_on_the_unsteady_model_leaves_out_what_it_does_not_carry():
    """Every step runs on the scenario's deck model; the unsteady one stops before the
    quasi-steady-only mechanisms' step (bridgesim.mechanisms.QUASI_STEADY_ONLY)."""
    from bridgesim.config import load_scenario
    from bridgesim.studies.attribution import carried, steps

    quasi = load_scenario(ROOT / "scenarios" / "case3.toml")
    unsteady = load_scenario(ROOT / "scenarios" / "case3.toml", {"aero": {"model": "unsteady"}})
    run = [s.mechanism for s in steps() if carried(unsteady, s.on)]
    assert run == ["none", "vehicle_bridge_interaction", "nonlinear_deck_forces", "vehicle_aerodynamics"]
    assert all(carried(quasi, s.on) for s in steps())


def test_plan_refuses_an_unsteady_model_its_fits_cannot_carry(monkeypatch):
    """Before any run, at both ends of the wind range: a rational fit beyond
    parameters.UNSTEADY_FIT_TOLERANCE is refused naming aero.rational_lags (here with the
    tolerance made tighter than any fit), and a still mean wind naming the wind."""
    import bridgesim.studies.realisation as R
    from bridgesim.config import ScenarioError, load_scenario

    monkeypatch.setattr(P, "UNSTEADY_FIT_TOLERANCE", 1e-9)
    monkeypatch.setattr(R, "_UNSTEADY_CHECKED", set())
    sc = load_scenario(ROOT / "scenarios" / "case3.toml", {"aero": {"model": "unsteady"}})
    with pytest.raises(ScenarioError, match="aero.rational_lags = 3"):
        R.plan(sc, "W", 0)
    still = load_scenario(
        ROOT / "scenarios" / "case3.toml",
        {"aero": {"model": "unsteady"}, "wind": {"mean_speed_ms": 0.0, "speed_range_ms": None}},
    )
    with pytest.raises(ScenarioError, match="above 0 m/s"):
        R.plan(still, "W", 0)
