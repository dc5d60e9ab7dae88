"""Quasi-steady deck forces: signs, limits, linearisation order, projection, and buffeting
of one mode in the time domain against frequency-domain buffeting theory."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.bridge import aero as A
from bridgesim.bridge import turbulence as T

U = 20.0


def _forces(model, **kw):
    args = {k: np.zeros(1) for k in ("u", "w", "h_dot", "p_dot", "alpha", "alpha_dot")}
    args.update({k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in kw.items()})
    return [f[0] for f in model.forces(U, **args)]


@pytest.fixture(params=[False, True], ids=["nonlinear", "linearised"])
def deck(request):
    return A.DeckAerodynamics(linearised=request.param)


def test_default_table_is_the_benchmark_per_width():
    t = A.greatbelt_linear()
    cd, cl, cm = t.at(0.0)
    assert cd == pytest.approx(0.5968 * 4 / 31) and cd == pytest.approx(0.0770, abs=1e-4)
    assert t.slopes(0.0)[0] == pytest.approx(2.0925 * 4 / 31, rel=1e-6)
    assert (cl, cm) == (pytest.approx(0.067), pytest.approx(0.028))
    assert "linear fit" in t.source


def test_drag_pushes_downwind_and_lift_grows_with_nose_up(deck):
    D, L0, M0 = _forces(deck)
    assert D > 0
    _, L1, M1 = _forces(deck, alpha=0.01)
    assert L1 > L0 and M1 > M0  # C_L' > 0 and C_M' > 0
    assert D == pytest.approx(0.5 * P.AIR_DENSITY * U**2 * P.DECK_WIDTH_M * 0.5968 * 4 / 31)
    # gusts along the wind raise every force with the dynamic pressure
    D2, L2, _ = _forces(deck, u=1.0)
    assert D2 > D and L2 > L0


def test_heave_damping_is_positive_and_equals_the_closed_form(deck):
    """-dL/dh_dot at rest = 1/2 rho U B (C_L' + C_D), by central difference (1e-6 rel)."""
    eps = 1e-4
    _, Lp, _ = _forces(deck, h_dot=eps)
    _, Lm, _ = _forces(deck, h_dot=-eps)
    c_num = -(Lp - Lm) / (2 * eps)
    c_closed = 0.5 * P.AIR_DENSITY * U * P.DECK_WIDTH_M * (4.37 + 0.5968 * 4 / 31)
    assert c_num > 0
    assert c_num == pytest.approx(c_closed, rel=1e-6)
    assert deck.heave_damping(U) == pytest.approx(c_closed, rel=1e-9)


def test_upward_gust_acts_like_nose_up():
    nl = A.DeckAerodynamics()
    _, L_w, _ = _forces(nl, w=0.2)
    _, L_a, _ = _forces(nl, alpha=0.2 / U)
    _, L_0, _ = _forces(nl)
    assert L_w > L_0 and L_a > L_0
    assert (L_w - L_0) == pytest.approx(L_a - L_0, rel=0.05)  # differ by the drag projection only


def test_linearised_forces_are_first_order_exact():
    """|nonlinear - linearised| = O(eps^2) for a perturbation of size eps in every input:
    fitted order 2 within 0.1."""
    nl, lin = A.DeckAerodynamics(), A.DeckAerodynamics(linearised=True)
    direction = dict(u=1.0, w=0.7, h_dot=-0.3, p_dot=0.2, alpha=0.01, alpha_dot=0.002)
    epss = np.array([0.4, 0.2, 0.1, 0.05, 0.025])
    errs = []
    for eps in epss:
        kw = {k: eps * v for k, v in direction.items()}
        a, b = np.array(_forces(nl, **kw)), np.array(_forces(lin, **kw))
        errs.append(np.abs(a - b) / np.abs(np.array(_forces(nl))))
    errs = np.array(errs)
    for i in range(3):
        order = np.polyfit(np.log(epss), np.log(errs[:, i]), 1)[0]
        assert order == pytest.approx(2.0, abs=0.1), (i, order)


def test_table_from_file_converts_reference_lengths(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("alpha_deg,C_D,C_L,C_M\n-5,0.7,-0.3,-0.08\n0,0.6,0.07,0.03\n5,0.65,0.45,0.13\n")
    t = A.AeroCoefficients.from_file(path, width_m=31.0, drag_reference_m=4.0)
    assert t.at(0.0)[0] == pytest.approx(0.6 * 4 / 31)
    assert t.at(0.0)[1] == pytest.approx(0.07)
    assert t.at(np.radians(2.5))[1] == pytest.approx(0.26)
    bad = tmp_path / "bad.csv"
    bad.write_text("alpha_deg,C_D,C_L\n0,1,2\n1,1,2\n")
    with pytest.raises(A.AeroError, match="missing columns"):
        A.AeroCoefficients.from_file(bad, width_m=31.0)
    bad.write_text("alpha_deg,C_D,C_L,C_M\n0,1,2,3\n0,1,2,3\n")
    with pytest.raises(A.AeroError, match="strictly increasing"):
        A.AeroCoefficients.from_file(bad, width_m=31.0)
    with pytest.raises(A.AeroError, match="not found"):
        A.AeroCoefficients.from_file(tmp_path / "none.csv", width_m=31.0)


def test_projection_onto_analytic_modes():
    """Uniform lift L0 on a simply supported span with phi = sin(pi x / l): Q = 2 l L0 / pi
    (trapezoid rule error (pi dx / l)^2 / 12 ~ 1e-5 at 401 points)."""
    span = 1000.0
    x = np.linspace(0, span, 401)
    w = A.trapezoid_weights(x)
    phi = np.sin(np.pi * x / span)[:, None]
    zero = np.zeros_like(phi)
    Q = A.modal_forces(np.zeros(x.size), np.full(x.size, 3.0), np.zeros(x.size), w, phi, zero, zero)
    assert Q[0] == pytest.approx(2 * span * 3.0 / np.pi, rel=2e-5)
    QD = A.modal_forces(np.full(x.size, 3.0), np.zeros(x.size), np.zeros(x.size), w, zero, phi, zero)
    assert QD[0] == pytest.approx(Q[0])


# --- buffeting: time domain against frequency domain ----------------------------------
SPAN, MASS, F_N, ZETA = 1624.0, P.MASS_PER_LENGTH, 0.10, 0.005
N_POINTS, DT, DURATION, N_SEEDS, RUN_IN = 41, 0.25, 14_400.0, 4, 400.0


@numba.njit(cache=True)
def _newmark_buffeting(u, w, phi, weights, omega, zeta, dt, U, rho, B, c0, c1, n_run_in):
    """Average-acceleration Newmark on one mode; the velocity-dependent aerodynamic force is
    evaluated with the end-of-step velocity by fixed-point iteration (to 1e-13)."""
    n_pts, n_t = u.shape
    n_total = n_t + n_run_in
    q = np.zeros(n_total)
    qd, qdd = 0.0, 0.0
    zeros = np.zeros(n_pts)
    D, L, M = np.empty(n_pts), np.empty(n_pts), np.empty(n_pts)
    mean_lift = 0.5 * rho * U * U * B * c0[1]
    a0 = 4.0 / dt**2
    k_eff = omega**2 + 2 * zeta * omega * 2.0 / dt + a0
    for n in range(1, n_total):
        col = n % n_t  # the record is periodic: the run-in wraps round
        qd_new = qd
        q_new = q[n - 1]
        for _ in range(50):
            h_dot = phi * qd_new
            A_lin(U, u[:, col], w[:, col], h_dot, zeros, zeros, zeros, rho, B, 0.0, 0.0, 0.0, c0, c1, D, L, M)
            force = np.sum(weights * phi * (L - mean_lift))
            rhs = force + a0 * q[n - 1] + 4.0 / dt * qd + qdd + 2 * zeta * omega * (2.0 / dt * q[n - 1] + qd)
            q_try = rhs / k_eff
            qd_try = 2.0 / dt * (q_try - q[n - 1]) - qd
            if abs(qd_try - qd_new) < 1e-13 * (abs(qd_try) + 1e-30):
                qd_new, q_new = qd_try, q_try
                break
            qd_new, q_new = qd_try, q_try
        qdd = a0 * (q_new - q[n - 1]) - 4.0 / dt * qd - qdd
        qd = qd_new
        q[n] = q_new
    return q[n_run_in:]


A_lin = A.linearised_forces


def test_one_mode_buffeting_matches_frequency_domain():
    """RMS of a 0.1 Hz vertical mode (1624 m span, 41 wind points, U = 20 m/s, u and w
    turbulence with Davenport coherence) from the time domain against

        sigma_q^2 = integral |H(f)|^2 S_Q(f) df,
        S_Q = (q B)^2 sum_jk w_j w_k phi_j phi_k [(2 C_L/U)^2 S_u coh_u + ((C_L' + C_D)/U)^2 S_w coh_w],

    with H of the mode including aerodynamic damping 1/2 rho U B (C_L' + C_D) sum w phi^2.
    Tolerance from the record length: the periodic steady-state variance of a random-phase
    record is a sum of independent frequency components; its relative standard deviation
    sqrt(sum a_k^2)/sum a_k (a_k the response-variance contributions) is computed from the
    same spectra, divided by sqrt(seeds) and halved for the RMS; the test allows 3 of them
    plus 0.5 % for Newmark's period elongation ((omega dt)^2/12 = 0.2 %)."""
    x = np.linspace(0, SPAN, N_POINTS)
    weights = A.trapezoid_weights(x)
    phi = np.sqrt(2 / (MASS * SPAN)) * np.sin(np.pi * x / SPAN)
    omega = 2 * np.pi * F_N
    deck = A.DeckAerodynamics(linearised=True)
    params = T.TurbulenceParameters()
    rho, B = P.AIR_DENSITY, P.DECK_WIDTH_M
    var_td = []
    for seed in range(N_SEEDS):
        wf = T.generate(x, U, DURATION, DT, np.random.default_rng(100 + seed), params=params, components=("u", "w"))
        q = _newmark_buffeting(wf.u, wf.w, phi, weights, omega, ZETA, DT, U, rho, B, deck.c0, deck.c1, int(RUN_IN / DT))
        var_td.append(q.var())
    # frequency domain, on a fine grid independent of the simulation's
    cd, cl = deck.c0[0], deck.c0[1]
    dcl = deck.c1[1]
    qB = 0.5 * rho * U**2 * B
    f = np.linspace(1e-4, 0.5 / DT, 200_001)
    dx = np.abs(x[:, None] - x[None, :])
    wphi = weights * phi
    coh_sum = {c: np.array([wphi @ np.exp(-params.decay(c) * fi * dx / U) @ wphi for fi in f[::100]]) for c in "uw"}
    f_coarse = f[::100]
    s_q = qB**2 * (
        (2 * cl / U) ** 2 * params.spectrum("u", f_coarse, U) * coh_sum["u"]
        + ((dcl + cd) / U) ** 2 * params.spectrum("w", f_coarse, U) * coh_sum["w"]
    )
    s_q = np.interp(f, f_coarse, s_q)
    c_aero = deck.heave_damping(U) * np.sum(weights * phi**2)
    zeta_total = ZETA + c_aero / (2 * omega)
    w_f = 2 * np.pi * f
    h2 = 1.0 / ((omega**2 - w_f**2) ** 2 + (2 * zeta_total * omega * w_f) ** 2)
    var_fd = np.trapezoid(h2 * s_q, f)
    # the statistical spread of one record's variance
    df = 1 / DURATION
    fk = np.arange(1, int(DURATION / DT) // 2) * df
    a_k = np.interp(fk, f, h2 * s_q) * df
    rel_sd_var = np.sqrt(np.sum(a_k**2)) / np.sum(a_k)
    rel_sd_rms = rel_sd_var / 2 / np.sqrt(N_SEEDS)
    ratio = np.sqrt(np.mean(var_td) / var_fd)
    print(
        f"buffeting: zeta_total {zeta_total:.4f}, sigma_FD {np.sqrt(var_fd):.5f}, "
        f"sigma_TD {np.sqrt(np.mean(var_td)):.5f}, ratio {ratio:.4f}, tolerance {3 * rel_sd_rms + 0.005:.4f}"
    )
    assert zeta_total > 5 * ZETA  # aerodynamic damping dominates: the test exercises it
    assert abs(ratio - 1) < 3 * rel_sd_rms + 0.005


def test_inflow_state_gives_the_forces_of_quasi_steady_forces_bit_for_bit():
    """The kernel's shared relative flow (one evaluation for the bare deck's and the traffic
    increments' tables) must give exactly the numbers of a quasi_steady_forces call per
    table: the optimisation promises bit-identical results, so the tolerance is zero. The
    angles span the table's ends (held values) and exact grid nodes, and the search hints
    are wrong, right and out of range."""
    rng = np.random.default_rng(7)
    n = 400
    U = 21.7
    u, w = rng.normal(0.0, 3.0, n), rng.normal(0.0, 3.0, n)
    h_dot, p_dot = rng.normal(0.0, 0.2, n), rng.normal(0.0, 0.2, n)
    alpha, alpha_dot = rng.normal(0.0, 0.1, n), rng.normal(0.0, 0.05, n)  # some beyond the table
    grid = np.deg2rad(np.linspace(-10.0, 10.0, 41))
    alpha[:5] = grid[[0, 3, 20, 39, 40]] - np.arctan2(w[:5] - h_dot[:5], U + u[:5] - p_dot[:5])  # near nodes
    tables = [rng.normal(0.0, 1.0, (3, grid.size)) for _ in range(3)]
    rho, B, m, alpha_s = 1.22, 31.0, 0.1, np.deg2rad(0.5)
    lo = rng.integers(-3, grid.size + 3, n)  # wrong, right and impossible guesses
    t, qB, c, s = (np.empty(n) for _ in range(4))
    for _ in range(2):  # the second call starts from the first call's intervals
        A.inflow_state(U, u, w, h_dot, p_dot, alpha, alpha_dot, rho, B, m, alpha_s, grid, lo, t, qB, c, s)
        for cd, cl, cm in tables:
            got = [np.empty(n) for _ in range(3)]
            A.forces_from_inflow(lo, t, qB, c, s, B, cd, cl, cm, *got)
            want = [np.empty(n) for _ in range(3)]
            A.quasi_steady_forces(
                U, u, w, h_dot, p_dot, alpha, alpha_dot, rho, B, m, m, m, alpha_s, grid, cd, cl, cm, *want
            )
            for g, e in zip(got, want):
                assert np.array_equal(g, e)
        alpha += rng.normal(0.0, 0.002, n)


def test_motion_jacobian_is_the_derivative_of_the_non_linear_forces():
    """:func:`motion_jacobian` against central differences of :func:`quasi_steady_forces`
    itself, in a turbulent flow (inflow angles up to ~0.3 rad), with three different
    reference points and a curved random table. The difference's truncation error is
    O(step^2 C''') and its rounding 1e-16 F / step: with a step of 1e-6 in each motion both
    are below 1e-7 of the largest derivative, so that is the tolerance. Points whose angle
    lies within the step of a table node (a kink: the one-sided slopes differ) are left
    out; points beyond the table (held: slope zero) are kept."""
    rng = np.random.default_rng(11)
    n = 300
    U = 21.7
    u, w = rng.normal(0.0, 3.0, n), rng.normal(0.0, 3.0, n)
    alpha = rng.normal(0.0, 0.08, n)  # some beyond the table's +-10 degrees
    grid = np.deg2rad(np.linspace(-10.0, 10.0, 41))
    cd, cl, cm = (rng.normal(0.0, 1.0, grid.size) for _ in range(3))
    rho, B, alpha_s = 1.22, 31.0, np.deg2rad(0.5)
    m = (0.05, -0.1, 0.2)
    J = np.zeros((n, 3, 4))
    A.motion_jacobian(U, u, w, alpha, rho, B, *m, alpha_s, grid, cd, cl, cm, J)

    def forces(**motion):
        args = {k: np.zeros(n) for k in ("h_dot", "p_dot", "alpha_dot")}
        args.update(motion)
        a = args.pop("alpha", alpha)
        out = [np.empty(n) for _ in range(3)]
        A.quasi_steady_forces(
            U, u, w, args["h_dot"], args["p_dot"], a, args["alpha_dot"], rho, B, *m, alpha_s, grid, cd, cl, cm, *out
        )
        return np.stack(out, axis=1)

    step = 1e-6
    numeric = np.zeros_like(J)
    for col, key in ((A.J_ALPHA, "alpha"), (A.J_P_DOT, "p_dot"), (A.J_H_DOT, "h_dot"), (A.J_ALPHA_DOT, "alpha_dot")):
        base = alpha if key == "alpha" else np.zeros(n)
        numeric[:, :, col] = (forces(**{key: base + step}) - forces(**{key: base - step})) / (2 * step)
    # points away from the table's nodes (the perturbed angles move by at most step)
    vy = U + u
    angle = alpha_s + alpha + np.arctan2(w, vy)
    keep = np.min(np.abs(angle[:, None] - grid[None, :]), axis=1) >= 10 * step
    assert keep.sum() > 0.8 * n and np.any(np.abs(angle) > grid[-1])
    scale = np.abs(numeric[keep]).max(axis=0, keepdims=True)
    assert np.all(np.abs(J[keep] - numeric[keep]) <= 1e-7 * scale + 1e-12), np.abs(J[keep] - numeric[keep]).max()


def test_motion_jacobian_in_the_mean_wind_is_the_linearised_sections():
    """Without turbulence the derivatives are the linearised forces' damping and stiffness
    (bridgesim.bridge.buffeting.section_matrices, derived separately from
    :func:`linearised_forces`' expansion), at each point's own twist: equal to round-off."""
    from bridgesim.bridge.buffeting import section_matrices

    deck = A.DeckAerodynamics()
    pr, t = deck.params, deck.table
    m = (0.05, -0.1, 0.2)
    alpha = np.linspace(-0.05, 0.05, 11)
    J = np.zeros((alpha.size, 3, 4))
    zero = np.zeros(alpha.size)
    A.motion_jacobian(U, zero, zero, alpha, pr.air_density, pr.width_m, *m, 0.0, t.alpha_rad, t.C_D, t.C_L, t.C_M, J)
    c0 = np.stack(t.at(alpha), axis=-1)
    c1 = np.stack(t.slopes(alpha), axis=-1)
    _, _, damp, stiff = section_matrices(U, pr.air_density, pr.width_m, m, c0, c1)
    np.testing.assert_allclose(J[:, :, A.J_ALPHA], stiff[:, :, 2], rtol=1e-9, atol=1e-9 * np.abs(stiff).max())
    for col, k in ((A.J_P_DOT, 0), (A.J_H_DOT, 1), (A.J_ALPHA_DOT, 2)):
        np.testing.assert_allclose(J[:, :, col], damp[:, :, k], rtol=1e-9, atol=1e-9 * np.abs(damp).max())
