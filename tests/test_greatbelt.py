"""The deflection-theory Great Belt model (``structure = "deflection_theory"``, the default
before the cable model of bridgesim.bridge.suspension) against targets, closed forms and itself
refined; the disk cache, thread-count and sign rules on the default model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.bridge import greatbelt as G
from bridgesim.bridge import modal
from bridgesim.bridge import structure as S


@pytest.fixture(scope="module")
def par():
    return S.calibrate(G.DeckCableParameters(structure="deflection_theory"))


@pytest.fixture(scope="module")
def model(par):
    return S.build(par)


def test_calibration_targets_within_one_percent(model):
    for kind, target in P.TARGET_FREQUENCIES_HZ.items():
        f = [fj for fj, k, s in zip(model.f_hz, model.kind, model.symmetry) if k == kind and s == "symmetric"][0]
        assert f == pytest.approx(target, rel=0.01), kind


def test_calibrated_stiffnesses_are_those_of_a_steel_box_girder(par):
    """Order-of-magnitude plausibility for a 31 m x 4.3 m steel box (E = 210 GPa): vertical
    I of a few m^4, lateral I of about 100 m^4, torsion constant of a few m^4 (G = 81 GPa).
    A calibration that needed stiffness 10x outside these would flag a wrong cable model."""
    assert 2e11 < par.EI_vertical < 5e12
    assert 5e12 < par.EI_lateral < 1e14
    assert 1e11 < par.GJ < 5e12


def test_first_antisymmetric_vertical_near_cable_theory(model):
    """Cable theory (two half-waves, no cable stretch): f = sqrt(g pi^2 / (2 sag)) / (2 pi).
    Deck bending and side-span coupling add a few percent; 10 % is the issue's bound."""
    f_cable = np.sqrt(P.GRAVITY * np.pi**2 / (2 * P.CABLE_SAG_M)) / (2 * np.pi)
    assert f_cable == pytest.approx(0.082, abs=0.001)
    f = [fj for fj, k, s in zip(model.f_hz, model.kind, model.symmetry) if k == "vertical" and s == "antisymmetric"][0]
    assert f == pytest.approx(f_cable, rel=0.10)
    assert f > f_cable  # bending can only stiffen


def test_cable_alone_symmetric_vertical_below_target(par):
    """With negligible deck stiffness the continuous cable gives about 0.09 Hz (the
    reference's independent 3D model: 0.094); deck bending supplies the rest to 0.100."""
    f0 = G.first_symmetric_frequency("vertical", par, 1e6)
    assert 0.085 < f0 < 0.1


def _field_frequencies(par, n, count=10):
    p = replace(par, elements_per_span=(n, 3 * n, n))
    stiff = {"vertical": p.EI_vertical, "lateral": p.EI_lateral, "torsional": p.GJ}
    return {f: G.solve_field(G.assemble_field(f, p, k), count)[0] for f, k in stiff.items()}


def test_mesh_refinement_converges_at_the_element_rate(par):
    """Eigenvalue error of cubic Hermite beams is O(h^4), of linear torsion elements O(h^2)
    (Strang & Fix). The observed order from three meshes h, h/2, h/4 is
    log2(|f_h - f_h/2| / |f_h/2 - f_h/4|); asserted within 0.5 of theory for the first ten
    modes of each field."""
    F = {n: _field_frequencies(par, n) for n in (4, 8, 16)}
    expected = {"vertical": 4.0, "lateral": 4.0, "torsional": 2.0}
    for field, p_theory in expected.items():
        d1 = np.abs(F[4][field] - F[8][field])
        d2 = np.abs(F[8][field] - F[16][field])
        order = np.log2(d1 / d2)
        assert np.all(np.abs(order - p_theory) < 0.5), (field, np.round(order, 2))


def test_default_mesh_is_converged(par, model):
    fine = _field_frequencies(par, 2 * P.ELEMENTS_PER_SPAN[0])
    for j in range(10):
        ref = fine[model.kind[j]]
        assert np.min(np.abs(ref / model.f_hz[j] - 1)) < 1e-5


@pytest.mark.parametrize("field", ["vertical", "lateral"])
def test_simply_supported_beam_special_case(field):
    """No cables, one span: f_n = n^2 pi / (2 L^2) sqrt(EI/m) to 1e-4 relative."""
    L, EI, m = 100.0, 2.0e9, 5_000.0
    par = G.DeckCableParameters(
        spans_m=(L,),
        elements_per_span=(40,),
        include_cables=False,
        mass_per_length=m,
        EI_vertical=EI,
        EI_lateral=EI,
        GJ=1e9,
    )
    f = G.solve_field(G.assemble_field(field, par, EI), 5)[0]
    n = np.arange(1, 6)
    exact = n**2 * np.pi / (2 * L**2) * np.sqrt(EI / m)
    np.testing.assert_allclose(f, exact, rtol=1e-4)


def test_torsion_special_case_is_a_shaft():
    """No cables: a fixed-fixed shaft, f_n = n / (2 L) sqrt(GJ / I); linear elements give
    O(h^2) error, so 400 elements for 1e-4 on the first five."""
    L, GJ, inertia = 100.0, 3.0e9, 2.0e5
    par = G.DeckCableParameters(
        spans_m=(L,),
        elements_per_span=(400,),
        include_cables=False,
        inertia_per_length=inertia,
        EI_vertical=1.0,
        EI_lateral=1.0,
        GJ=GJ,
    )
    f = G.solve_field(G.assemble_field("torsional", par, GJ), 5)[0]
    exact = np.arange(1, 6) / (2 * L) * np.sqrt(GJ / inertia)
    np.testing.assert_allclose(f, exact, rtol=1e-4)


def test_orthogonality_and_unit_modal_mass(model):
    assert np.max(np.abs(model.modal_mass_matrix() - np.eye(model.n_modes))) < 1e-8


def test_stiffness_orthogonality(par, model):
    """phi_i^T K phi_j = omega_i^2 delta_ij, per field (the FE stiffness, reduced DOFs)."""
    stiff = {"vertical": par.EI_vertical, "lateral": par.EI_lateral, "torsional": par.GJ}
    for field in G.FIELDS:
        sys_ = G.assemble_field(field, par, stiff[field])
        cols = [j for j in range(model.n_modes) if model.kind[j] == field]
        if field == "torsional":
            vec = model.alpha[:, cols]
        else:
            vals, slopes = (model.h, model.dh) if field == "vertical" else (model.p, model.dp)
            vec = np.empty((2 * model.x.size, len(cols)))
            vec[0::2], vec[1::2] = vals[:, cols], slopes[:, cols]
        k_modal = vec[sys_.free].T @ sys_.K @ vec[sys_.free]
        scale = np.max(model.omega[cols]) ** 2
        np.testing.assert_allclose(k_modal / scale, np.diag(model.omega[cols] ** 2) / scale, atol=1e-8)


def test_kind_and_symmetry_classification_for_all_thirty(model):
    """Classification from the shapes (energy shares, mirror test) against the field each
    mode was solved in, and a direct mirror check on the dominant component (to 1e-6 of its peak: the dense
    eigensolver leaves asymmetry of a few 1e-9)."""
    assert model.n_modes == 30
    field_of_mode = [
        "vertical" if np.any(model.h[:, j]) else "lateral" if np.any(model.p[:, j]) else "torsional" for j in range(30)
    ]
    assert list(model.kind) == field_of_mode
    assert list(model.classify_kind()) == field_of_mode
    for j in range(30):
        comp = {"vertical": model.h, "lateral": model.p, "torsional": model.alpha}[model.kind[j]][:, j]
        sym = np.allclose(comp, comp[::-1], atol=1e-6 * np.abs(comp).max())
        anti = np.allclose(comp, -comp[::-1], atol=1e-6 * np.abs(comp).max())
        assert sym != anti
        assert model.symmetry[j] == ("symmetric" if sym else "antisymmetric")
    assert set(model.kind) == {"vertical", "lateral", "torsional"}


def test_static_deflection_under_main_span_load_modal_truncation(par, model):
    """Uniform 10 kN/m over the main span: 30 modes against the direct FE static solution.

    Bound: in a cable-dominated span the static contribution of the k-th symmetric
    half-wave at midspan decays like 1/k^3 (load participation 1/k, stiffness H k^2); the
    30-mode set holds the main-span half-waves up to about k = 9, so the tail
    sum_{k>=11, odd} k^-3 / sum_{k odd} k^-3 is about 0.3 %; bending stiffness makes the
    decay faster still. Asserted: below 1 %. With every vertical mode of the FE model the
    modal sum must equal the direct solution to round-off."""
    q = -1.0e4

    def load(x):
        return np.where((x >= P.SPANS_M[0]) & (x <= P.SPANS_M[0] + P.SPANS_M[1]), q, 0.0)

    u_direct, _ = S.static_vertical(par, load)
    mid = np.argmin(np.abs(model.x - P.MIDSPAN_X_M))
    xq, wq = model._quadrature()
    h, _, _ = model.shapes(xq)
    Q = (load(xq) * wq) @ h
    u30 = model.h @ (Q / model.omega**2)
    err = abs(u30[mid] / u_direct[mid] - 1)
    print(
        f"midspan static deflection: direct {u_direct[mid]:.4f} m, 30 modes {u30[mid]:.4f} m, "
        f"truncation error {100 * err:.2f} %"
    )
    assert err < 0.01
    # completeness: with every vertical mode of the FE model the modal sum is exact
    sys_ = G.assemble_field("vertical", par, par.EI_vertical)
    f_all, vals, slopes = G.solve_field(sys_, sys_.K.shape[0])
    phi = np.empty((sys_.n_full, f_all.size))
    phi[0::2], phi[1::2] = vals, slopes
    _, F = S.static_vertical(par, load)
    u_all = vals @ ((phi.T @ F) / (2 * np.pi * f_all) ** 2)
    np.testing.assert_allclose(u_all, u_direct, rtol=1e-8, atol=1e-8 * np.abs(u_direct).max())


def test_disk_cached_model_is_the_built_model(tmp_path):
    """The on-disk copy gives back exactly the model that build() computes (Parquet keeps
    float64 exactly), and a damaged cache file is rebuilt rather than trusted."""
    built = S.build_cached(n_modes=12, cache_dir=tmp_path)
    (path,) = tmp_path.glob("greatbelt-12-*.parquet")
    again = S.build_cached(n_modes=12, cache_dir=tmp_path)
    for name in ("x", "f_hz", "zeta", "h", "p", "alpha", "m", "I", "dh", "dp", "hidden_mass"):
        np.testing.assert_array_equal(getattr(again, name), getattr(built, name), err_msg=name)
    assert again.kind == built.kind
    path.write_bytes(b"not parquet")
    rebuilt = S.build_cached(n_modes=12, cache_dir=tmp_path)
    np.testing.assert_array_equal(rebuilt.h, built.h)
    assert modal.load(path).n_modes == 12
    # owned, writable, C-ordered arrays: the kernels see one type whatever the source
    assert all(
        getattr(again, n).flags.writeable and getattr(again, n).flags.c_contiguous
        for n in ("x", "h", "p", "alpha", "dh", "dp")
    )


def test_the_model_does_not_depend_on_the_blas_thread_count():
    """The eigensolvers' round-off depends on the BLAS thread count; the model is built
    with one thread whatever the caller allowed, so it is the same bit for bit."""
    from threadpoolctl import threadpool_limits

    from bridgesim.bridge.structure import build

    with threadpool_limits(limits=2, user_api="blas"):
        two = build(n_modes=8)
    with threadpool_limits(limits=1, user_api="blas"):
        one = build(n_modes=8)
    for name in ("f_hz", "h", "dh", "p", "dp", "alpha"):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name))


def test_mode_signs_are_fixed_by_the_shapes_not_by_rounding():
    """Every mode's sign follows from its shape's projection on a reference shape that is
    neither symmetric nor antisymmetric; no projection of the default model comes near zero
    (the smallest is 0.005 of the product of the norms, against eigenvector rounding of
    ~1e-9 between LAPACK builds: margin 1e-3), so no rounding can flip a sign. A flipped
    shape gets the opposite sign (the rule is a property of the shape)."""
    from bridgesim.bridge.fe import mode_signs
    from bridgesim.bridge.structure import build

    m = build()
    shapes = m.h + m.p + m.alpha
    reference = (1.0 + (m.x - m.x[0]) / (m.x[-1] - m.x[0])) ** 3
    projection = reference @ shapes / (np.linalg.norm(reference) * np.linalg.norm(shapes, axis=0))
    assert np.all(projection > 1e-3), projection.min()
    assert np.array_equal(mode_signs(m.x, -shapes), -np.ones(m.n_modes))
    assert np.array_equal(mode_signs(m.x, shapes), np.ones(m.n_modes))
