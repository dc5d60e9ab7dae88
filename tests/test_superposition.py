"""W+T in three definitions (bridgesim.analysis.superposition): the peak-factor estimate
against Monte Carlo records of known spectra, the definitions on arrays, and the folder
reader against the history envelopes of bridgesim.analysis.envelopes."""

import numpy as np
import pytest

from bridgesim.analysis import superposition as S
from bridgesim.analysis.envelopes import history_envelopes


def _records(rng, n_records, n_samples, dt, f0_hz, zeta):
    """Gaussian records of a lightly damped oscillator's response spectrum (spectral
    representation, random phases), and that spectrum's sigma and rate sigma."""
    f = np.fft.rfftfreq(n_samples, dt)
    r = f / f0_hz
    S_one = 1.0 / ((1 - r**2) ** 2 + (2 * zeta * r) ** 2)  # shape only; unit white force
    S_one[0] = 0.0
    df = f[1] - f[0]
    amp = np.sqrt(S_one * df)
    phase = rng.uniform(0.0, 2 * np.pi, (n_records, f.size))
    coeff = amp * np.exp(1j * phase) * n_samples / 2.0
    x = np.fft.irfft(coeff, n=n_samples, axis=1)
    sigma = np.sqrt(np.sum(S_one * df) / 2.0)
    sigma_rate = np.sqrt(np.sum((2 * np.pi * f) ** 2 * S_one * df) / 2.0)
    return x, sigma, sigma_rate


def test_expected_extreme_matches_monte_carlo_records():
    """Davenport's expected maximum against the mean maximum of 400 Gaussian records of a
    known spectrum (an oscillator at 10 % damping, nu_0 T about 120): within 2 %. The Monte
    Carlo mean's SE is about 0.55 % (SD of a maximum ~ 0.36 sigma over a mean of ~3.3
    sigma, / sqrt(400)); the formula was 0.4 % off here when the test was written."""
    rng = np.random.default_rng(7)
    dt, n = 0.1, 6000
    x, sigma, sigma_rate = _records(rng, 400, n, dt, 0.2, 0.10)
    assert np.std(x) == pytest.approx(sigma, rel=0.03)  # the records have the spectrum's variance
    simulated = x.max(axis=1).mean()
    expected = S.expected_extreme(0.0, sigma, sigma_rate, n * dt, "max")
    assert simulated == pytest.approx(float(expected), rel=0.02)
    assert -x.min(axis=1).mean() == pytest.approx(float(expected), rel=0.02)


def test_expected_extreme_overestimates_narrow_band_records():
    """The limit the docstring states: at 2 % damping the peaks come in clumps (the
    envelope is slow), fewer independent peaks than up-crossings, and Davenport's value is
    high, 7 % here (Vanmarcke 1975 corrects the rate for the bandwidth; not applied)."""
    rng = np.random.default_rng(7)
    x, sigma, sigma_rate = _records(rng, 400, 6000, 0.1, 0.2, 0.02)
    ratio = x.max(axis=1).mean() / float(S.expected_extreme(0.0, sigma, sigma_rate, 600.0))
    assert 0.88 < ratio < 0.97


def test_peak_coincidence_ratio_matches_monte_carlo_sum():
    """Two independent processes of different frequencies and sizes: the simulated mean
    maximum of their sum over the sum of their mean maxima against the estimate, within
    2 % (the errors of both terms of the estimate largely cancel in the ratio)."""
    rng = np.random.default_rng(11)
    dt, n = 0.1, 6000
    a, sa, ra = _records(rng, 400, n, dt, 0.15, 0.10)
    b, sb, rb = _records(rng, 400, n, dt, 0.9, 0.2)
    b = 0.6 * b
    sb, rb = 0.6 * sb, 0.6 * rb
    simulated = (a + b).max(axis=1).mean() / (a.max(axis=1).mean() + b.max(axis=1).mean())
    estimate = S.peak_coincidence_ratio(
        {"mean": 0.0, "sigma": sa, "sigma_rate": ra}, {"mean": 0.0, "sigma": sb, "sigma_rate": rb}, n * dt
    )
    assert 0.6 < simulated < 0.9  # the peaks do not coincide: the test can tell
    assert estimate == pytest.approx(simulated, rel=0.02)


def test_peak_coincidence_ratio_limits():
    """One constant process: ratio 1 (nothing to miss); a mean shift counts on its side."""
    steady = {"mean": 2.0, "sigma": 0.0, "sigma_rate": 0.0}
    gust = {"mean": 0.0, "sigma": 1.0, "sigma_rate": 1.0}
    assert S.peak_coincidence_ratio(gust, steady, 600.0) == pytest.approx(1.0, rel=1e-12)
    assert S.peak_coincidence_ratio(gust, steady, 600.0, "min") == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="up-crossings"):
        S.peak_factor(0.001, 600.0)


def test_definitions_order_and_jackknife():
    """On random extremes: the synchronous sum never exceeds the sum of envelopes
    (max(a + b) <= max a + max b), the across-realisation sum bounds both, and the
    jackknife SE of a mean is SD / sqrt(n) exactly."""
    rng = np.random.default_rng(3)
    hist_w = rng.normal(size=(6, 500, 4))
    hist_t = rng.normal(size=(6, 500, 4)) - 1.0
    w, t, sy = hist_w.max(axis=1), hist_t.max(axis=1), (hist_w + hist_t).max(axis=1)
    d = S.definitions(sy, w, t, sy, "max")
    assert np.all(d["synchronous"] <= d["envelopes"])
    assert d["envelopes_across"] >= d["envelopes"].max()
    # independent pairs: realisation r's W with r + 1's T
    assert d["independent"][0] == pytest.approx((w[0] + t[1]).max())
    values = rng.normal(size=7)
    mean, se = S.jackknife(lambda ix: values[ix].mean(), 7)
    assert se == pytest.approx(values.std(ddof=1) / np.sqrt(7), rel=1e-12)
    table = S.definition_table(sy, w, t, sy, "max")
    row = table.set_index("definition").loc["synchronous"]
    assert row["ratio"] == pytest.approx(1.0) and row["ratio_se"] == pytest.approx(0.0, abs=1e-12)
    lo = S.definition_table(-sy, -w, -t, -sy, "min").set_index("definition")
    assert lo.loc["envelopes", "value"] == pytest.approx(-table.set_index("definition").loc["envelopes", "value"])


def test_folder_table_agrees_with_history_envelopes(smoke_study):
    """On the smoke study: the synchronous W+T and the WT extremes at midspan equal those
    of bridgesim.analysis.envelopes.history_envelopes (another path through the same
    histories), and the sum of envelopes is W's extreme plus T's."""
    out, _ = smoke_study
    table = S.superposition_table(out)
    mid = table[(table["location"] == "midspan")].set_index(["component", "definition"])
    env = history_envelopes(out, 3, 0)
    xm = env["x"].iloc[(env["x"] - S.P.MIDSPAN_X_M).abs().argmin()]
    at = env[env["x"] == xm].set_index("scenario")
    for comp in ("h", "p", "alpha"):
        side = mid.loc[(comp, "synchronous"), "side"]
        assert mid.loc[(comp, "synchronous"), "value"] == pytest.approx(at.loc["W+T", f"{comp}_{side}"], rel=1e-9)
        assert mid.loc[(comp, "synchronous"), "WT"] == pytest.approx(at.loc["WT", f"{comp}_{side}"], rel=1e-9)
        assert mid.loc[(comp, "envelopes"), "value"] == pytest.approx(
            at.loc["W", f"{comp}_{side}"] + at.loc["T", f"{comp}_{side}"], rel=1e-9
        )
    assert "independent" not in table["definition"].values  # one realisation has no partner
    # the sum's extreme never exceeds the sum of the extremes
    assert (mid["simulated_coincidence"] <= 1.0 + 1e-12).all()
    # 30 s records are too short for the slow components' peak statistics (NaN, no error);
    # where there is an estimate, the traffic's lateral response (no wind on the vehicles
    # here) is too small to miss the wind's peaks: the estimate is 1
    p_estimate = mid.loc[("p", "synchronous"), "peak_estimate"]
    assert np.isnan(p_estimate) or p_estimate == pytest.approx(1.0, abs=0.02)
