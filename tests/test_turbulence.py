"""Simulated turbulence against its targets: variance, von Karman spectra, Davenport coherence."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from bridgesim.bridge import turbulence as T

U = 20.0
PARAMS = T.TurbulenceParameters()
DT = 0.1
DURATION = 3600.0
NPERSEG = 2048
X = np.array([0.0, 20.0, 60.0, 140.0, 1000.0, 1400.0])


#: segments of the segmented field: 600 s with 120 s fades (the scenario defaults when on)
SEGMENT, FADE = 6000, 1200


@pytest.fixture(scope="module", params=["whole", "segmented"])
def field(request):
    """One hour at X, generated whole or joined from segments (turbulence.SegmentedWind):
    both must meet the same targets; ``n_represented`` is the record length whose
    frequencies the field carries (a segment's, when segmented)."""
    if request.param == "whole":
        wf = T.generate(X, U, DURATION, DT, np.random.default_rng(2024))
        wf.n_represented = int(DURATION / DT)
    else:
        n = int(DURATION / DT)
        segmented = T.SegmentedWind(X, U, n, DT, lambda: np.random.default_rng(2024), SEGMENT, FADE, margin=3)
        wf = segmented.record()
        wf.n_represented = segmented.segment_length
    return wf


def _bands(f, lo=0.025, hi=2.0, n=8):
    edges = np.geomspace(lo, hi, n + 1)
    return [(a, b, (f >= a) & (f < b)) for a, b in zip(edges[:-1], edges[1:])]


def _welch_error(n_bins):
    """Relative standard error of a band-averaged Welch estimate (Hann, 50 % overlap).

    Welch 1967: about 1/sqrt(K') with K' = 1.9 (K_segments) for Hann at 50 % overlap, reduced
    by averaging n_bins adjacent bins (adjacent Hann bins are correlated; count half)."""
    k = (DURATION / DT - NPERSEG) // (NPERSEG // 2) + 1
    return 1.0 / np.sqrt(1.9 * k * max(n_bins / 2, 1))


def test_single_point_variance_is_exact():
    """Random-phase synthesis at one point: Parseval makes the variance equal the discrete
    target sum S(f_k) df to round-off."""
    wf = T.generate(np.array([0.0]), U, 600.0, DT, np.random.default_rng(1))
    for comp in T.COMPONENTS:
        target = T.target_variance(PARAMS, comp, U, 6000, DT)
        assert np.var(wf.component(comp)[0]) == pytest.approx(target, rel=1e-10)


def test_spectra_integrate_to_the_variance():
    """The von Karman forms are normalised: integral_0^inf S df = sigma^2 (quadrature), to
    1e-3 because the published constants 70.8, 755.2, 283.2 are rounded (v, w: -1.4e-4)."""
    from scipy.integrate import quad

    for comp in T.COMPONENTS:
        total = quad(lambda ln_f: PARAMS.spectrum(comp, np.exp(ln_f), U) * np.exp(ln_f), -30, 40, limit=1000)[0]  # noqa: B023
        assert total == pytest.approx(PARAMS.sigma(comp, U) ** 2, rel=1e-3)


def test_discrete_band_holds_the_band_variance():
    """The discrete sum S(f_k) df equals the integral of S over the represented band
    [df/2, f_Nyquist) to 0.5 % (midpoint rule on a smooth spectrum); the band misses the
    energy above 5 Hz, which for w (xL_w = 16.7 m) is about 6 %."""
    from scipy.integrate import quad

    n = int(DURATION / DT)
    df = 1 / DURATION
    for comp in T.COMPONENTS:
        discrete = T.target_variance(PARAMS, comp, U, n, DT)
        band = quad(
            lambda ln_f: PARAMS.spectrum(comp, np.exp(ln_f), U) * np.exp(ln_f),  # noqa: B023 (integrated at once)
            np.log(df / 2),
            np.log((n // 2 - 0.5) * df),
            limit=400,
        )[0]
        assert discrete == pytest.approx(band, rel=0.005)
        assert discrete > 0.93 * PARAMS.sigma(comp, U) ** 2


def test_multi_point_variance(field):
    """Each point's variance has a random part from the cross terms; its mean over points
    matches the target within 4 standard errors of a 1 h estimate (about 10 % for u with
    xL_u = 200 m at 20 m/s: T/(2 xL_u/U) = 180 independent samples)."""
    for comp, rel in (("u", 0.15), ("v", 0.08), ("w", 0.05)):
        target = T.target_variance(PARAMS, comp, U, field.n_represented, DT)
        var = field.component(comp).var(axis=1)
        assert np.mean(var) == pytest.approx(target, rel=rel), comp


@pytest.mark.parametrize("comp", T.COMPONENTS)
def test_welch_spectrum_matches_von_karman(field, comp):
    f, pxx = signal.welch(field.component(comp), fs=1 / DT, nperseg=NPERSEG, axis=1)
    # the points far apart are almost independent at these frequencies: average them
    est = pxx.mean(axis=0)
    target = PARAMS.spectrum(comp, f, U)
    for a, b, sel in _bands(f):
        n = int(sel.sum())
        ratio = est[sel].mean() / target[sel].mean()
        tol = 4 * _welch_error(n) / np.sqrt(2) + 0.03  # two nearly independent point groups; 3 % leakage bias
        assert abs(ratio - 1) < tol, (comp, a, b, ratio, tol)


def _co_coherence(a, b):
    f, pab = signal.csd(a, b, fs=1 / DT, nperseg=NPERSEG)
    _, paa = signal.welch(a, fs=1 / DT, nperseg=NPERSEG)
    _, pbb = signal.welch(b, fs=1 / DT, nperseg=NPERSEG)
    return f, np.real(pab) / np.sqrt(paa * pbb)


@pytest.mark.parametrize("comp", ["u", "w"])
@pytest.mark.parametrize("j", [1, 2, 3])
def test_coherence_matches_davenport_at_three_separations(field, comp, j):
    """Co-coherence estimate against exp(-C f dx / U), band-averaged. Standard error of a
    coherence estimate ~ (1 - gamma^2) / sqrt(2 K') (Bendat & Piersol, ch. 9), over the band's
    bins; tolerance 4 standard errors plus 0.02 for the window's frequency smearing.
    The same data must reject a decay coefficient twice as large (the test has power)
    wherever a band's expected gap between the two is over twice the tolerance (140 m
    apart the gap is about one tolerance: an hour cannot tell the two apart reliably)."""
    rec = field.component(comp)
    f, coh = _co_coherence(rec[0], rec[j])
    dx = X[j] - X[0]
    decay = PARAMS.decay(comp)
    checked = 0
    wrong_rejected = 0
    has_power = False
    # from the second Welch bin to where the target coherence falls to exp(-3) = 0.05
    for a, b, sel in _bands(f, lo=0.006, hi=3 * U / (decay * dx), n=4):
        n = int(sel.sum())
        if n == 0:
            continue
        target = np.exp(-decay * f[sel] * dx / U).mean()
        wrong = np.exp(-2 * decay * f[sel] * dx / U).mean()
        est = coh[sel].mean()
        tol = 4 * (1 - target**2) * _welch_error(n) / np.sqrt(2) + 0.02
        assert abs(est - target) < tol, (comp, dx, a, b, est, target, tol)
        checked += 1
        wrong_rejected += abs(est - wrong) > tol
        has_power |= target - wrong > 2 * tol
    assert checked >= 3
    assert wrong_rejected >= 1 or not has_power
    assert has_power or j > 1


def test_ar1_equals_cholesky_on_the_same_phases():
    x = np.concatenate([np.linspace(0, 500, 30), [517.0, 733.0, 740.0, 1200.0]])[::-1]  # unequal, unsorted
    a = T.generate(x, U, 300.0, DT, np.random.default_rng(9), method="ar1")
    b = T.generate(x, U, 300.0, DT, np.random.default_rng(9), method="cholesky")
    for comp in T.COMPONENTS:
        scale = np.abs(a.component(comp)).max()
        assert np.max(np.abs(a.component(comp) - b.component(comp))) < 1e-12 * scale * 100


def test_user_coherence_is_used():
    """A Gaussian-decay coherence (positive definite) replaces Davenport for u."""

    def gaussian(f, xi, xj, mean_speed):
        return np.exp(-((3.0 * f * (xi - xj) / mean_speed) ** 2))

    x = np.array([0.0, 50.0])
    wf = T.generate(x, U, DURATION, DT, np.random.default_rng(5), coherence={"u": gaussian})
    f, coh = _co_coherence(wf.u[0], wf.u[1])
    sel = (f > 0.02) & (f < 0.1)
    target = np.exp(-((3.0 * f[sel] * 50 / U) ** 2)).mean()
    davenport = np.exp(-7.0 * f[sel] * 50 / U).mean()
    assert abs(coh[sel].mean() - target) < 0.05
    assert abs(coh[sel].mean() - davenport) > 0.1


def test_not_positive_definite_is_refused_with_the_frequency_named():
    def box(f, xi, xj, mean_speed):  # a box kernel is not positive definite
        return np.where(np.abs(xi - xj) * f < 10.0, 1.0, 0.0) + 0 * mean_speed

    with pytest.raises(T.TurbulenceError, match=r"at f = .* Hz is not positive definite"):
        T.generate(np.linspace(0, 100, 12), U, 60.0, DT, np.random.default_rng(0), coherence={"u": box})
    with pytest.raises(T.TurbulenceError, match="not positive definite"):
        T.generate(np.array([0.0, 10.0, 10.0]), U, 60.0, DT, np.random.default_rng(0), method="cholesky")


def test_same_seed_same_field_and_bad_inputs():
    a = T.generate(X, U, 60.0, DT, np.random.default_rng(3))
    b = T.generate(X, U, 60.0, DT, np.random.default_rng(3))
    c = T.generate(X, U, 60.0, DT, np.random.default_rng(4))
    assert np.array_equal(a.u, b.u) and not np.array_equal(a.u, c.u)
    with pytest.raises(T.TurbulenceError, match="mean wind speed must be positive"):
        T.generate(X, 0.0, 60.0, DT, np.random.default_rng(3))
    with pytest.raises(T.TurbulenceError, match="even number of samples"):
        T.generate(X, U, 60.1, DT, np.random.default_rng(3))
    with pytest.raises(T.TurbulenceError, match="length_scale_u must be positive"):
        T.TurbulenceParameters(length_scale_u=0.0)


# ---------------------------------------------------------------------------------------
# segmented records (turbulence.SegmentedWind)
# ---------------------------------------------------------------------------------------
def _segmented(n_samples, seed=7, x=X, segment=400, fade=100, margin=3, **kw):
    return T.SegmentedWind(x, U, n_samples, DT, lambda: np.random.default_rng(seed), segment, fade, margin=margin, **kw)


def test_segmented_windows_agree_are_bounded_and_do_not_depend_on_the_duration():
    """Consecutive windows give the shared samples alike (bit for bit); every window holds
    B + margin + 1 samples (of a segment's L) whatever the duration (the memory bound); a short record is the
    start of a long one on the same stream; the first segment is generate()'s record."""
    long, short = _segmented(12_001), _segmented(1_001)
    windows = list(long.windows())
    assert len(windows) == 30
    assert {w.length for w in windows[1:-1]} == {400 + 3 + 1}
    # each window's arrays are its segment's, C-contiguous (no second compiled layout)
    assert {w.u.shape for w in windows} == {(X.size, long.segment_length)}
    assert all(w.component(c).flags.c_contiguous for w in windows for c in T.COMPONENTS)
    assert max(w.u.shape[1] for w in windows) == max(w.u.shape[1] for w in short.windows())
    for a, b in zip(windows[:-1], windows[1:]):
        shared = a.first + a.length - b.first
        assert shared == 3 + 1
        for comp in T.COMPONENTS:
            assert np.array_equal(a.component(comp)[:, a.length - shared : a.length], b.component(comp)[:, :shared])
    whole, part = long.record(), short.record()
    for comp in T.COMPONENTS:
        assert np.array_equal(whole.component(comp)[:, :1_001], part.component(comp))
    first = T.generate(X, U, long.segment_length * DT, DT, np.random.default_rng(7))
    assert long.segment_length == 504
    assert np.array_equal(whole.u[:, :404], first.u[:, :404])
    assert np.array_equal(long.point_record("w", 4), whole.w[4])


def test_segmented_components_not_asked_for_are_zero():
    rec = _segmented(1_001, components=("u", "w")).record()
    assert not rec.v.any() and rec.u.any() and rec.w.any()


def _weights(n, B, O, m):
    """Each segment's weight in sample n of the joined record, from the fade's definition:
    s_(j-1) goes on over jB <= n < jB + m, then r = cos(theta) s_(j-1) + sin(theta) s_j
    with theta = pi/2 (n - jB - m)/O over jB + m <= n < jB + m + O."""
    j, i = divmod(n, B)
    if j >= 1 and i < m:
        return {j - 1: 1.0}
    if j >= 1 and i < m + O:
        theta = 0.5 * np.pi * (i - m) / O
        return {j - 1: np.cos(theta), j: np.sin(theta)}
    return {j: 1.0}


@pytest.mark.verify
def test_segmented_covariance_across_a_fade_matches_the_closed_form():
    """Ensemble covariances E[u_a(n) u_b(n')] of the joined record against the closed form
    sum_k w_k(n) w_k(n') R_ab((n' - n) dt), with R_ab(tau) = sum_f S(f) gamma_ab(f) df
    cos(2 pi f tau) of a segment's random-phase synthesis (Shinozuka & Deodatis 1991) and
    the weights of the fade's definition. Segments short against the integral time
    (xL_u / U = 10 s; 20 s segments, 8 s fades, dt = 0.5 s) so the fade matters: inside a
    fade, at equal times, across it, where a segment goes on past its block, and between
    two segments' own parts (zero). 3000
    realisations; tolerance 4 standard errors sqrt((C_aa C_bb + C_ab^2) / N) of a sample
    covariance (Gaussian fourth moments; random-phase sums of 28 frequencies are close to
    Gaussian). The same estimates reject a linear fade (variance halved mid-fade)."""
    dt, B, O, m, n_rec, dx = 0.5, 40, 16, 2, 100, 40.0
    n_real = 3000
    x = np.array([0.0, dx])
    L = B + m + O
    f = np.arange(1, L // 2) / (L * dt)
    df = 1 / (L * dt)

    def R(sep, tau):
        return np.sum(
            PARAMS.spectrum("u", f, U) * np.exp(-PARAMS.decay("u") * f * sep / U) * df * np.cos(2 * np.pi * f * tau)
        )

    def expected(a, n, b, n2):
        wn, wm = _weights(n, B, O, m), _weights(n2, B, O, m)
        sep = abs(x[a] - x[b])
        return sum(wn[k] * wm[k] for k in wn if k in wm) * R(sep, (n2 - n) * dt)

    recs = np.empty((n_real, 2, n_rec))
    for r in range(n_real):
        sw = T.SegmentedWind(x, U, n_rec, dt, lambda r=r: np.random.default_rng(r), B, O, margin=m, components=("u",))
        recs[r] = sw.record().u
    # (point a, sample n, point b, sample n'): mid-fade variance and cross-covariance, a fade
    # against its segment's own part, two samples inside one fade, two segments' own parts
    cases = [(0, 50, 0, 50), (0, 46, 1, 46), (0, 30, 0, 41), (0, 30, 0, 52), (0, 44, 1, 56), (0, 35, 0, 62)]
    cases += [(1, 84, 0, 92)]
    for a, n, b, n2 in cases:
        est = np.mean(recs[:, a, n] * recs[:, b, n2])
        exp_ = expected(a, n, b, n2)
        se = np.sqrt((R(0.0, 0.0) ** 2 + exp_**2) / n_real)
        assert abs(est - exp_) < 4 * se, (a, n, b, n2, est, exp_, se)
    assert expected(0, 35, 0, 62) == 0.0
    mid = np.mean(recs[:, 0, 50] ** 2)
    assert abs(mid - 0.5 * R(0.0, 0.0)) > 8 * np.sqrt(2 / n_real) * R(0.0, 0.0)  # not a linear fade


@pytest.mark.parametrize("name", ["W", "WT"])
def test_a_run_reads_the_windows_as_it_would_the_joined_record(monkeypatch, name):
    """A realisation with a segmented record (16 s segments, 4 s fades: the 40 s run
    crosses three windows) gives the modal history and envelopes of the same run handed
    the joined record whole, bit for bit: the window's first index is subtracted exactly.
    WT with the vehicles' aerodynamics and traffic in the deck's wind: the kernel reads
    u, v, w from the window, and each entering vehicle is settled in the wind of the
    window's column (static_start through CoupledRun.wind_column)."""
    import pickle
    from pathlib import Path

    from bridgesim.config import load_scenario
    from bridgesim.studies import inputs
    from bridgesim.studies import realisation as R

    smoke = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"
    override = {"turbulence": {"segment_s": 16.0, "segment_overlap_s": 4.0}}
    if name == "WT":
        override["mechanisms"] = {"vehicle_aerodynamics": True, "traffic_deck_aerodynamics": True}
    sc = load_scenario(smoke, override)
    windowed = R.run_realisation(sc, name, 0)
    original = R.wind_record
    record = original(R.plan(sc, name, 0))
    assert isinstance(record, T.SegmentedWind)
    # picklable, with its stream (prepared inputs may go to another process): same numbers
    assert np.array_equal(pickle.loads(pickle.dumps(record)).record().w, record.record().w)
    monkeypatch.setattr(inputs, "wind_record", lambda pl: original(pl).record())  # build_inputs reads it there
    joined = R.run_realisation(sc, name, 0)
    for a, b in zip(windowed.history.arrays(), joined.history.arrays()):
        assert np.array_equal(a, b)
    assert np.array_equal(windowed.env_max, joined.env_max)
    assert np.abs(windowed.history.arrays()[1]).max() > 0
    if name == "WT":
        assert windowed.n_vehicles > 50
