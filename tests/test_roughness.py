"""ISO 8608 road profiles: spectrum, variance, transverse coherence, class levels, reading."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from bridgesim import parameters as P
from bridgesim.vehicles import roughness as R

X0, X1 = 0.0, 6000.0
NPERSEG = 8192  # 409.6 m segments: frequency resolution 0.0024 cycles/m


@pytest.fixture(scope="module")
def road():
    return R.generate(X0, X1, np.random.default_rng(11), y_lines=np.array([0.0, 1.8, 40.0]))


def _welch_error(n_samples, n_bins):
    k = (n_samples - NPERSEG) // (NPERSEG // 2) + 1
    return 1.0 / np.sqrt(1.9 * k * max(n_bins / 2, 1))


def test_psd_matches_iso8608_class_b(road):
    """Welch PSD of two nearly independent tracks (40 m apart) in log bands over
    0.02-2.5 cycles/m, within 4 standard errors of the band-averaged estimate + 3 % bias."""
    n_s = road.height.shape[1]
    f, pxx = signal.welch(road.height[[0, 2]], fs=1 / road.dx, nperseg=NPERSEG, axis=1)
    est = pxx.mean(axis=0)
    target = R.iso8608_psd(f, "B")
    edges = np.geomspace(0.02, 2.5, 9)
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (f >= a) & (f < b)
        ratio = est[sel].mean() / target[sel].mean()
        tol = 4 * _welch_error(n_s, sel.sum()) / np.sqrt(2) + 0.03
        assert abs(ratio - 1) < tol, (a, b, ratio, tol)


def test_variance_matches_the_closed_form(road):
    """Closed form G_d(n0) n0^2 (1/n_min - 1/n_max) against (i) the discrete sum the
    synthesis represents (to G_d(n_min) dn, the most a band edge falling between two
    frequency lines can shift the midpoint sum of an n^-2 spectrum) and (ii)
    the sample variance of the tracks (random part from the cross terms: 4 standard errors,
    about 2 % for 6 km with the n^-2 spectrum's long waves)."""
    level = P.ROAD_CLASS_LEVELS["B"]
    closed = R.band_variance(level)
    assert closed == pytest.approx(64e-6 * 0.01 * (1 / 0.011 - 1 / 2.83))
    n_s = road.height.shape[1]
    dn = 1 / (n_s * road.dx)
    n = dn * np.arange(1, n_s // 2)
    sel = (n >= P.ROAD_BAND[0]) & (n <= P.ROAD_BAND[1])
    edge = R.iso8608_psd(P.ROAD_BAND[0], "B") * dn
    assert abs(np.sum(R.iso8608_psd(n[sel], "B")) * dn - closed) < edge
    assert np.var(road.height[2]) == pytest.approx(closed, rel=0.1)
    # a single track of the random-phase synthesis carries the band variance exactly
    single = R.generate(X0, X1, np.random.default_rng(2), y_lines=np.array([0.0]))
    assert np.var(single.height[0]) == pytest.approx(np.sum(R.iso8608_psd(n[sel], "B")) * dn, rel=1e-9)


def test_track_coherence_matches_the_isotropic_model(road):
    """Co-coherence of tracks 1.8 m apart against 2 pi n b K1(2 pi n b) in bands where it
    is informative; tolerance 4 (1 - gamma^2) standard errors + 0.02. The reference value
    0.798 at 0.05 cycles/m also pins the formula."""
    assert R.isotropic_coherence(0.05, 1.8) == pytest.approx(0.798, abs=0.001)
    a, b = road.height[0], road.height[1]
    f, pab = signal.csd(a, b, fs=1 / road.dx, nperseg=NPERSEG)
    _, paa = signal.welch(a, fs=1 / road.dx, nperseg=NPERSEG)
    _, pbb = signal.welch(b, fs=1 / road.dx, nperseg=NPERSEG)
    coh = np.real(pab) / np.sqrt(paa * pbb)
    n_s = a.size
    for lo, hi in ((0.02, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.4)):
        sel = (f >= lo) & (f < hi)
        target = R.isotropic_coherence(f[sel], 1.8).mean()
        tol = 4 * (1 - target**2) * _welch_error(n_s, sel.sum()) / np.sqrt(2) + 0.02
        assert abs(coh[sel].mean() - target) < tol, (lo, hi, coh[sel].mean(), target)


def test_class_levels_scale_by_four():
    assert [P.ROAD_CLASS_LEVELS[c] / P.ROAD_CLASS_LEVELS["B"] for c in "ABCD"] == [0.25, 1, 4, 16]
    b = R.generate(0, 500, np.random.default_rng(3), road_class="B", y_lines=np.array([0.0, 1.7]))
    c = R.generate(0, 500, np.random.default_rng(3), road_class="C", y_lines=np.array([0.0, 1.7]))
    np.testing.assert_allclose(c.height, 2 * b.height, rtol=1e-12, atol=0)
    np.testing.assert_allclose(R.iso8608_psd(0.3, "C") / R.iso8608_psd(0.3, "B"), 4.0)


def test_default_lines_serve_every_class_in_every_lane():
    lines = R.default_track_lines()
    for centre in np.ravel(P.LANE_CENTRE_Y_M):
        for track in (1.55, 1.70, 2.0):
            for side in (-1, 1):
                assert np.min(np.abs(lines - (centre + side * track / 2))) < 1e-9


def test_reading_heights_and_slopes_at_wheels(road):
    """On a line and a grid point the read is the stored value; the slope agrees with the
    central difference of the heights to O(dx^2) of the band's top wavenumber."""
    x = road.x[1000:1010]
    r, s = road.at(x, np.zeros(x.size))
    np.testing.assert_allclose(r, road.height[0, 1000:1010], rtol=1e-9, atol=1e-15)
    fd = (road.height[0, 1001:1011] - road.height[0, 999:1009]) / (2 * road.dx)
    k = 2 * np.pi * P.ROAD_BAND[1]
    assert np.max(np.abs(s - fd)) < (k * road.dx) ** 2 / 6 * np.max(np.abs(road.slope[0])) * 2
    # between lines: linear in y
    mid, _ = road.at(x, np.full(x.size, 0.9))
    np.testing.assert_allclose(mid, 0.5 * (road.height[0, 1000:1010] + road.height[1, 1000:1010]))


def test_flat_road_and_bad_inputs():
    flat = R.RoadSurface.flat(-10, 10)
    assert np.all(flat.at(np.array([0.0, 5.0]), np.array([1.0, -3.0]))[0] == 0)
    with pytest.raises(R.RoadError, match="unknown ISO 8608 class"):
        R.generate(0, 100, np.random.default_rng(0), road_class="J")
    with pytest.raises(R.RoadError, match="cannot resolve"):
        R.generate(0, 100, np.random.default_rng(0), dx=0.5)
    with pytest.raises(R.RoadError, match="not positive definite"):
        R.generate(
            0,
            100,
            np.random.default_rng(0),
            y_lines=np.array([0.0, 1.0, 2.0]),
            coherence=lambda n, b: np.ones_like(n * b),
        )


def test_contact_smoothing_lowers_short_waves_only():
    a = R.generate(0, 2000, np.random.default_rng(4), y_lines=np.array([0.0]))
    b = R.generate(0, 2000, np.random.default_rng(4), y_lines=np.array([0.0]), contact_length_m=0.25)
    f, pa = signal.welch(a.height[0], fs=1 / a.dx, nperseg=4096)
    _, pb = signal.welch(b.height[0], fs=1 / a.dx, nperseg=4096)
    low, high = (f > 0.02) & (f < 0.1), (f > 1.5) & (f < 2.5)
    assert np.mean(pb[low] / pa[low]) == pytest.approx(1.0, abs=0.01)
    assert np.mean(pb[high] / pa[high]) < 0.9
