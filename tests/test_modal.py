"""ModalModel: interpolation, normalisation, deck motion, and the modal file format."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bridgesim.bridge import modal
from bridgesim.bridge.modal import ModalModel, ModalModelError

L, M, I = 100.0, 5_000.0, 4.0e5


def sine_model(n_stations=201, n_modes=3, slopes=True):
    """Analytic mass-normalised modes of a simply supported beam: vertical sin(j pi x/L),
    a lateral copy, and one torsion mode."""
    x = np.linspace(0, L, n_stations)
    j = np.arange(1, n_modes + 1)
    amp = np.sqrt(2 / (M * L))
    h = amp * np.sin(np.pi * np.outer(x, j) / L)
    dh = amp * (np.pi * j / L) * np.cos(np.pi * np.outer(x, j) / L)
    z = np.zeros_like(h)
    hh = np.concatenate([h, z, z[:, :1]], axis=1)
    dhh = np.concatenate([dh, z, z[:, :1]], axis=1)
    pp = np.concatenate([z, h, z[:, :1]], axis=1)
    dpp = np.concatenate([z, dh, z[:, :1]], axis=1)
    aa = np.concatenate([z, z, np.sqrt(2 / (I * L)) * np.sin(np.pi * x / L)[:, None]], axis=1)
    f = np.concatenate([j**2 * 0.5, j**2 * 0.4, [0.9]])
    return ModalModel(
        x=x, f_hz=f, zeta=0.005, h=hh, p=pp, alpha=aa, m=M, I=I, dh=dhh if slopes else None, dp=dpp if slopes else None
    )


def test_normalisation_and_classification_of_analytic_modes():
    m = sine_model()
    # Hermite interpolation of a sine with exact slopes: error O(dx^4) ~ 1e-9 in the integral;
    # linear interpolation of alpha: O(dx^2) ~ 4e-5 relative at 201 stations
    assert np.max(np.abs(m.modal_mass_matrix() - np.eye(m.n_modes))) < 1e-4
    assert m.kind == ("vertical",) * 3 + ("lateral",) * 3 + ("torsional",)
    assert m.symmetry[:3] == ("symmetric", "antisymmetric", "symmetric")


def test_hermite_interpolation_is_exact_for_cubics():
    """Cubic Hermite shape functions reproduce any cubic from nodal values and slopes."""
    x = np.array([0.0, 3.0, 7.5, 10.0])
    poly = np.array([0.3, -0.2, 0.05, -0.004])  # c0 + c1 x + c2 x^2 + c3 x^3
    val = np.polyval(poly[::-1], x)
    der = np.polyval(np.polyder(poly[::-1]), x)
    mdl = ModalModel(
        x=x,
        f_hz=[1.0],
        zeta=0.0,
        h=val[:, None],
        dh=der[:, None],
        p=np.zeros((4, 1)),
        dp=np.zeros((4, 1)),
        alpha=np.zeros((4, 1)),
        m=1.0,
        I=1.0,
    )
    xs = np.linspace(0, 10, 57)
    h, _, _ = mdl.shapes(xs)
    dh, _, _ = mdl.slopes(xs)
    np.testing.assert_allclose(h[:, 0], np.polyval(poly[::-1], xs), rtol=0, atol=1e-13)
    np.testing.assert_allclose(dh[:, 0], np.polyval(np.polyder(poly[::-1]), xs), rtol=0, atol=1e-13)


def test_interpolation_converges_at_fourth_order_without_given_slopes():
    """Imported shapes without slopes: spline slopes, error O(dx^4) (fitted order > 3.5)."""
    errs, dxs = [], []
    xs = np.linspace(0, L, 1001)
    for n in (21, 41, 81):
        m = sine_model(n, 2, slopes=False)
        h, _, _ = m.shapes(xs)
        exact = np.sqrt(2 / (M * L)) * np.sin(2 * np.pi * xs / L)
        errs.append(np.max(np.abs(h[:, 1] - exact)))
        dxs.append(L / (n - 1))
    order = np.polyfit(np.log(dxs), np.log(errs), 1)[0]
    assert order > 3.5


def test_deck_vertical_is_h_minus_y_alpha():
    m = sine_model()
    q = np.array([0.01, 0, 0, 0, 0, 0, 0.002])
    x, y = np.array([50.0, 25.0]), np.array([-6.625, 2.875])
    h, _, a = m.shapes(x)
    np.testing.assert_allclose(m.deck_vertical(x, y, q), h @ q - y * (a @ q))
    # windward edge (y < 0) rises for a nose-up rotation
    only_a = np.zeros(7)
    only_a[6] = 1.0
    assert m.deck_vertical([50.0], [-10.0], only_a)[0] > 0
    qt = np.stack([q, 2 * q], axis=1)
    np.testing.assert_allclose(m.deck_vertical(x, y, qt)[:, 1], 2 * m.deck_vertical(x, y, q))


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_round_trip_is_exact(tmp_path, suffix):
    from bridgesim.bridge import structure

    m = structure.build(n_modes=12)
    path = modal.save(m, tmp_path / f"modes{suffix}")
    back = modal.load(path)
    for name in ("x", "f_hz", "zeta", "h", "p", "alpha", "dh", "dp", "m", "I"):
        assert np.array_equal(getattr(back, name), getattr(m, name)), name
    assert back.kind == m.kind and back.symmetry == m.symmetry


def _frame(m):
    return pd.DataFrame(modal._columns(m))


def _write_csv(tmp_path, frame, modes):
    frame.to_csv(tmp_path / "m.csv", index=False)
    pd.DataFrame(modes).to_csv(tmp_path / "m.modes.csv", index=False)
    return tmp_path / "m.csv"


def test_malformed_files_are_rejected_with_the_problem_named(tmp_path):
    m = sine_model()
    modes = [dict(mode=j + 1, f_hz=f, zeta=0.005) for j, f in enumerate(m.f_hz)]
    good = _frame(m)

    def expect(frame, needle, mlist=modes):
        with pytest.raises(ModalModelError, match=needle):
            modal.load(_write_csv(tmp_path, frame, mlist))

    bad = good.copy()
    bad.loc[5, "x"] = bad.loc[4, "x"]
    expect(bad, "strictly increasing")
    bad = good.copy()
    bad.loc[3, "h_02"] = np.nan
    expect(bad, "mode 2: column h_02 has a non-finite value nan at station 3")
    expect(good.drop(columns=["a_03"]), "missing mode columns")
    expect(good.drop(columns=["m"]), "missing column 'm'")
    expect(
        good, "mode 1: f_hz = -1 Hz; natural frequencies must be > 0", [dict(mode=1, f_hz=-1.0, zeta=0.0)] + modes[1:]
    )
    expect(good, "lacks 'zeta'", [dict(mode=j + 1, f_hz=f) for j, f in enumerate(m.f_hz)])
    expect(good, "beyond the 6 listed", modes[:6])
    scaled = good.copy()
    scaled[[c for c in good if c.split("_")[0] in ("h", "dh")]] *= 1.5
    expect(scaled, "not mass-normalised")
    # ... and the same file is accepted when renormalisation is asked for
    back = modal.load(_write_csv(tmp_path, scaled, modes), renormalise=True)
    assert np.max(np.abs(back.modal_mass_matrix() - np.eye(back.n_modes))) < 1e-12
    (tmp_path / "m.modes.csv").unlink()
    with pytest.raises(ModalModelError, match="sidecar"):
        modal.load(tmp_path / "m.csv")
    with pytest.raises(ModalModelError, match="unknown modal file type"):
        modal.load(_write_csv(tmp_path, good, modes).rename(tmp_path / "m.txt"))
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(ModalModelError, match="not a readable Parquet"):
        modal.load(tmp_path / "junk.parquet")
    with pytest.raises(ModalModelError, match="outside the stations"):
        m.shapes([L + 1.0])
