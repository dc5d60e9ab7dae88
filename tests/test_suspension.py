"""The cable model (bridgesim.bridge.suspension) against its calibration targets, its
deflection-theory limit, an independent string solver, itself refined, and the modal-file
contract."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import eigh_tridiagonal

from bridgesim import parameters as P
from bridgesim.bridge import greatbelt as G
from bridgesim.bridge import modal
from bridgesim.bridge import structure as ST
from bridgesim.bridge import suspension as S


@pytest.fixture(scope="module")
def par():
    return ST.calibrate(G.DeckCableParameters())


@pytest.fixture(scope="module")
def model(par):
    return ST.build(par, n_modes=30)


def test_calibration_hits_the_three_targets(par):
    """The first symmetric deck-dominated vertical, torsional and lateral modes at the
    targets to 1e-6 (the Newton iteration stops at 1e-7 in omega^2)."""
    for field, stiffness, target in (
        ("vertical", par.EI_vertical, P.TARGET_FREQUENCIES_HZ["vertical"]),
        ("torsional", par.GJ, P.TARGET_FREQUENCIES_HZ["torsional"]),
        ("lateral", par.EI_lateral, P.TARGET_FREQUENCIES_HZ["lateral"]),
    ):
        assert S.first_symmetric_frequency(field, par, stiffness) == pytest.approx(target, rel=1e-6)


def test_modes_are_normalised_over_every_degree_of_freedom(model):
    """The deck's modal mass plus the hidden (cable, longitudinal) mass is the identity to
    1e-9 (check_normalisation raises otherwise); the hidden part is not small: in the
    first vertical mode the cables, moving with the deck, hold about a quarter."""
    model.check_normalisation(1e-9)
    first_vertical = model.kind.index("vertical")
    assert 0.15 < model.hidden_mass[first_vertical, first_vertical] < 0.35


def _limit_par(par, field, monkeypatch):
    """Deflection theory's assumptions: inextensible hangers (E A x 1600), free saddles, no
    hanger tilt, the deck held at the pylons, and cables without longitudinal inertia
    (x 1e-3; their vertical mass moves with the deck there too) or, laterally, massless
    (density x 4e-4: the deflection theory lumps the lateral cable mass into the deck)."""
    real = S._coefficients

    def deflection_theory(p, xq):
        c = real(p, xq)
        c["k_pendulum_longitudinal"] = 0.0 * c["k_pendulum"]
        c["m_cable_longitudinal"] = 1e-3 * c["m_cable"]
        return c

    monkeypatch.setattr(S, "_coefficients", deflection_theory)
    S._assembled.cache_clear()
    return replace(
        par,
        hanger_axial_stiffness_n=1e12,
        pylon_longitudinal_stiffness_n_per_m=0.0,
        cable_steel_density=par.cable_steel_density * (4e-4 if field == "lateral" else 1.0),
        pylon_vertical_bearing=True,
        structure="cable_dofs",
    )


@pytest.mark.parametrize("field", ["vertical", "torsional", "lateral"])
def test_the_deflection_theory_limit(par, field, monkeypatch):
    """Under deflection theory's assumptions the cable model gives deflection theory's
    frequencies (its closed-form rank-one cable extension and statically condensed lateral
    cable) at the same deck stiffness: the first eight within 2e-4 (measured: at most 5e-5,
    the residual inertia and stretch of the limit and the cable fields' elements against
    the deflection theory's). Without the constant-tension cable element the vertical
    field missed by 0.4-0.9 % (locking), which this test would catch."""
    limit = _limit_par(par, field, monkeypatch)
    try:
        stiffness = {"vertical": par.EI_vertical, "torsional": par.GJ, "lateral": par.EI_lateral}[field]
        new = S.solve_field(S.assemble_field(field, limit, stiffness), 8)[0]
        old_par = replace(limit, structure="deflection_theory")
        old = G.solve_field(G.assemble_field(field, old_par, stiffness), 8)[0]
        np.testing.assert_allclose(new, old, rtol=2e-4)
    finally:
        S._assembled.cache_clear()


def _string_frequencies(par, a, b, n_points=8001, n_modes=7):
    """Finite differences (an independent discretisation) of -H p'' + k(x) p = w^2 m_c p on
    a span with p = 0 at its ends: the cable alone, its deck held."""
    x = np.linspace(a, b, n_points)[1:-1]
    dx = (b - a) / (n_points - 1)
    H = G.cable_state(par).H
    m_c = S.cable_mass_per_length(par)
    k = (par.mass_per_length - m_c) * par.gravity / np.maximum(G.cable_height(par, x), par.min_hanger_length_m)
    diag = (2 * H / dx**2 + k) / m_c
    off = np.full(x.size - 1, -H / dx**2 / m_c)
    lam = eigh_tridiagonal(diag, off, select="i", select_range=(0, n_modes - 1))[0]
    return np.sqrt(lam) / (2 * np.pi)


def test_cable_local_lateral_modes_against_an_independent_string_solver(par):
    """With the deck held, the lateral cable field is a string on the hangers' pendulum
    foundation in each span. The FE cable block's lowest modes against finite differences
    on 8,001 points a span: within 2e-3 (linear elements of 12.2 m: the third main-span
    mode's error (k h)^2 / 12 is 4e-4; the foundation's kinks at the hanger-length clamp add
    a little)."""
    system = S.assemble_field("lateral", par, par.EI_lateral)
    cable = np.flatnonzero(np.isin(system.free, system.blocks["cable_lateral"]))
    from scipy.linalg import eigh

    lam = eigh(system.K[np.ix_(cable, cable)], system.M[np.ix_(cable, cable)], eigvals_only=True)
    fe = np.sqrt(lam[:7]) / (2 * np.pi)
    ends = np.cumsum((0.0,) + par.spans_m)
    fd = np.sort(np.concatenate([_string_frequencies(par, a, b) for a, b in zip(ends[:-1], ends[1:])]))[:7]
    np.testing.assert_allclose(fe, fd, rtol=2e-3)


@pytest.mark.verify
def test_mesh_refinement_rate_and_mac(par):
    """The calibrated bridge (its stiffnesses fixed) on three meshes, elements halved twice:
    the first twenty kept frequencies converge at the linear cable elements' rate h^2
    (fitted rate above 1.7 where the change is above round-off), and the first twenty deck
    shapes of the default and the finer mesh agree, MAC above 0.99 (modes matched by their
    best MAC)."""
    meshes = [(22, 66, 22), (44, 132, 44), (88, 264, 88)]
    models = [ST.build(replace(par, elements_per_span=m), n_modes=24) for m in meshes]
    f = np.array([mo.f_hz[:20] for mo in models])
    d1, d2 = np.abs(f[0] - f[1]), np.abs(f[1] - f[2])
    big = d2 > 1e-7 * f[2]
    rate = np.log2(d1[big] / d2[big])
    print("rates", np.round(rate, 2), "change to the fine mesh", np.max(d2 / f[2]))
    assert big.sum() >= 15 and np.all(rate > 1.7), rate
    mid, fine = models[1], models[2]
    common = np.isin(fine.x, mid.x)
    a = np.concatenate([mid.h, mid.p, mid.alpha * 15.0])[:, :20]
    b = np.concatenate([fine.h[common], fine.p[common], fine.alpha[common] * 15.0])
    mac = (a.T @ b) ** 2 / np.outer(np.sum(a * a, 0), np.sum(b * b, 0))
    print("least MAC", mac.max(axis=1).min())
    assert np.all(mac.max(axis=1) > 0.99), mac.max(axis=1)


def test_free_buffers_give_the_deck_a_longitudinal_mode(par):
    """Buffers free: a mode in which the whole deck swings longitudinally on its hangers
    appears (over a third of its kinetic energy in the deck's longitudinal motion), and
    the first antisymmetric vertical mode, in which the main cable swings along the bridge,
    falls (the deck no longer holds the cable through the short midspan hangers)."""
    free = ST.build(replace(par, longitudinal_buffers="free"), n_modes=30)
    assert max(s["deck_longitudinal"] for s in free.meta["energy_shares"]) > 0.3
    locked = ST.build(par, n_modes=30)

    def antisymmetric_vertical(m):
        return next(f for f, k, s in zip(m.f_hz, m.kind, m.symmetry) if k == "vertical" and s == "antisymmetric")

    assert antisymmetric_vertical(free) < 0.9 * antisymmetric_vertical(locked)


def test_hangers_couple_cable_and_deck_as_two_strings_on_springs():
    """One span, a cable high above the deck (hangers of about 1000 m, so their stiffness
    is uniform to 0.1 %), almost no sag and a soft cable (its stretch negligible): deck
    (EI, m_d) and cable (H, m_c) joined by the hangers' k_v. Per half-wave number n,
    k = n pi / L, the closed form det [[H k^2 + k_v - w^2 m_c, -k_v], [-k_v, EI k^4 + k_v -
    w^2 m_d]] = 0 gives an in-phase and an out-of-phase root; the FE vertical field's
    modes with little cable-longitudinal energy match the lowest roots within 2e-3 (the
    hanger stiffness's 0.1 % variation, Hermite and linear elements on 100 elements)."""
    L, EI = 100.0, 5e9
    p = G.DeckCableParameters(
        spans_m=(L,),
        elements_per_span=(100,),
        cable_sag_m=0.5,
        cable_midspan_clearance_m=1000.0,
        cable_anchor_clearance_m=1000.5,
        cable_modulus_pa=1e3,
        hanger_axial_stiffness_n=2e9,
        EI_vertical=EI,
        EI_lateral=EI,
        GJ=1e9,
    )
    system = S.assemble_field("vertical", p, EI)
    f_fe, full = S.solve_field(system, system.K.shape[0])
    shares = S.energy_shares(system, full)
    f_fe = np.sort(f_fe[shares["cable_longitudinal"] < 0.5])[:6]
    H = G.cable_state(p).H
    m_c = S.cable_mass_per_length(p)
    m_d = p.mass_per_length - m_c
    k_v = (
        2
        * p.hanger_axial_stiffness_n
        / (float(np.mean(G.cable_height(p, np.linspace(0, L, 1001)))) * p.hanger_spacing_m)
    )
    roots = []
    for n in range(1, 8):
        k = n * np.pi / L
        a, b = H * k**2 + k_v, EI * k**4 + k_v
        # m_c m_d w^4 - (a m_d + b m_c) w^2 + (a b - k_v^2) = 0
        w2 = np.roots([m_c * m_d, -(a * m_d + b * m_c), a * b - k_v**2])
        roots += list(np.sqrt(w2.real) / (2 * np.pi))
    np.testing.assert_allclose(f_fe, np.sort(roots)[:6], rtol=2e-3)


def test_hidden_mass_survives_save_load_subset_and_renormalise(model, tmp_path):
    for suffix in (".parquet", ".csv"):
        path = modal.save(model, tmp_path / f"m{suffix}")
        back = modal.load(path)
        np.testing.assert_array_equal(back.hidden_mass, model.hidden_mass)
        np.testing.assert_array_equal(back.h, model.h)
    sub = model.subset(7)
    assert sub.hidden_mass.shape == (7, 7) and len(sub.meta["energy_shares"]) == 7
    assert sub.check_normalisation(1e-9) < 1e-9
    doubled = replace(model, h=2 * model.h, dh=2 * model.dh, p=2 * model.p, dp=2 * model.dp, alpha=2 * model.alpha)
    doubled = replace(doubled, hidden_mass=4 * model.hidden_mass)
    np.testing.assert_allclose(doubled.renormalised().h, model.h, rtol=1e-12)
    np.testing.assert_allclose(doubled.renormalised().hidden_mass, model.hidden_mass, rtol=1e-12, atol=1e-15)


@pytest.mark.verify
def test_one_cache_file_per_model(tmp_path):
    """The disk cache is keyed by the resolved parameters: the default given or spelled
    out is one file, another buffer setting or the other structure another."""
    ST.build_cached(n_modes=6, cache_dir=tmp_path)
    ST.build_cached(n_modes=6, cache_dir=tmp_path, structure="cable_dofs", longitudinal_buffers="locked")
    assert len(list(tmp_path.glob("*.parquet"))) == 1
    free = ST.build_cached(n_modes=6, cache_dir=tmp_path, longitudinal_buffers="free")
    old = ST.build_cached(n_modes=6, cache_dir=tmp_path, structure="deflection_theory")
    assert len(list(tmp_path.glob("*.parquet"))) == 3
    assert free.hidden_mass is not None and old.hidden_mass is None
    # a model without hidden mass is read as before: its contract is unchanged
    plain = modal.load(
        modal.save(ST.build(G.DeckCableParameters(structure="deflection_theory"), 4), tmp_path / "d.csv")
    )
    assert plain.hidden_mass is None


@pytest.mark.verify
def test_the_calibration_does_not_depend_on_the_blas_thread_count():
    """calibrate() is cached, and a direct call once ran with the caller's BLAS threads:
    a later build of the same parameters then inherited stiffnesses 1e-9 off a build in a
    fresh process (the smoke reference caught it). It now runs with one thread."""
    from threadpoolctl import threadpool_limits

    par = G.DeckCableParameters()
    with threadpool_limits(limits=2, user_api="blas"):
        two = ST.calibrate.__wrapped__(par)
    with threadpool_limits(limits=1, user_api="blas"):
        one = ST.calibrate.__wrapped__(par)
    assert (two.EI_vertical, two.GJ, two.EI_lateral) == (one.EI_vertical, one.GJ, one.EI_lateral)
