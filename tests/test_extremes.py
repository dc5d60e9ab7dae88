"""Extremes across realisations: the Gumbel fit, the fractile band, the runs needed, the
study that runs until its band is narrow enough.

The statistics are checked against an independent solver (scipy's Gumbel fit) and against
synthetic samples of known distribution: the tolerances are the Monte Carlo scatter of
the number of trials, stated at each test.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bridgesim.analysis.extremes import (
    extreme_statistics,
    fractile_band,
    gumbel_fit,
    parse_precision,
    realisation_extremes,
    realisations_needed,
    reduced_variate,
)

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "scenarios" / "smoke.toml"
MU, BETA = 0.8, 0.12  # a midspan h_max-like distribution [m]


def test_fit_matches_scipy():
    """Maximum likelihood by our vectorised Newton = scipy.stats.gumbel_r.fit (its own
    optimiser) to 1e-8: both solve the same likelihood equations."""
    from scipy.stats import gumbel_r

    rng = np.random.default_rng(3)
    for n in (3, 6, 25, 400):
        x = rng.gumbel(MU, BETA, size=n)
        fit = gumbel_fit(x)
        loc, scale = gumbel_r.fit(x)
        assert fit.loc == pytest.approx(loc, rel=1e-8) and fit.scale == pytest.approx(scale, rel=1e-8)
    # columns are fitted independently
    X = rng.gumbel(MU, BETA, size=(10, 4))
    many = gumbel_fit(X)
    for j in range(4):
        assert many.loc[j] == pytest.approx(gumbel_fit(X[:, j]).loc, rel=1e-12)


def test_parameters_are_recovered_within_their_standard_errors():
    """4000 samples of n = 100: each estimate lies within one asymptotic standard error of
    the truth in 68.3 % of them (tolerance 0.03: 3 binomial sigma 0.022 plus the
    asymptotic formula's small-n error, ~2 % in the SE at n = 100), and the estimates'
    scatter equals the standard error within 5 %."""
    rng = np.random.default_rng(11)
    fit = gumbel_fit(rng.gumbel(MU, BETA, size=(100, 4000)))
    for est, se, truth in ((fit.loc, fit.loc_se, MU), (fit.scale, fit.scale_se, BETA)):
        inside = np.mean(np.abs(est - truth) <= se)
        assert inside == pytest.approx(math.erf(1 / math.sqrt(2)), abs=0.03)
        assert np.std(est) == pytest.approx(np.mean(se), rel=0.05)
    assert np.mean(fit.expected_extreme) == pytest.approx(MU + 0.5772156649 * BETA, rel=2e-3)


@pytest.mark.parametrize("n", [6, 20])
def test_band_covers_the_true_fractile_at_the_stated_rate(n):
    """The 90 % band of the 95 % fractile covers the truth in 90 % of 4000 trials, at n = 6
    as at n = 20 (the pivot is exact for a location-scale family). Tolerance 0.02: 3
    binomial sigma of 4000 trials (0.014) plus the Monte Carlo error of the bootstrap's
    pivot quantiles (4000 draws, ~0.005)."""
    rng = np.random.default_rng(100 + n)
    band = fractile_band(rng.gumbel(MU, BETA, size=(n, 4000)), p=0.95, confidence=0.90)
    truth = MU + BETA * reduced_variate(0.95)
    coverage = np.mean((band.lower <= truth) & (truth <= band.upper))
    assert coverage == pytest.approx(0.90, abs=0.02)
    # each side misses about equally often (5 % each): the band is not lopsided
    assert np.mean(truth < band.lower) == pytest.approx(0.05, abs=0.015)


def test_realisations_needed_reach_the_precision():
    """The projected count for a 5 % half-width: at it, the median band half-width of 1000
    trials is within 10 % of 5 % (the asymptotic projection against the exact band), and at
    half of it the band is wider than asked."""
    rng = np.random.default_rng(7)
    truth = gumbel_fit(rng.gumbel(MU, BETA, size=100_000))  # the parameters, closely
    n = int(realisations_needed(truth, 0.95, 0.05, 0.90))
    assert 3 < n < 200
    at_n = fractile_band(rng.gumbel(MU, BETA, size=(n, 1000)), 0.95, 0.90)
    assert np.median(at_n.relative_half_width) == pytest.approx(0.05, rel=0.10)
    at_half = fractile_band(rng.gumbel(MU, BETA, size=(max(n // 2, 3), 1000)), 0.95, 0.90)
    assert np.median(at_half.relative_half_width) > 0.05
    # absolute precision in the unit: the same count for the same half-width
    h = 0.05 * float(truth.quantile(0.95))
    assert int(realisations_needed(truth, 0.95, h, 0.90, relative=False)) == n


def test_bad_values_are_named():
    with pytest.raises(ValueError, match="at least 3"):
        gumbel_fit([1.0, 2.0])
    with pytest.raises(ValueError, match="NaN"):
        gumbel_fit([1.0, 2.0, np.nan])
    with pytest.raises(ValueError, match="0 < p < 1"):
        fractile_band([1.0, 2.0, 3.0], p=1.0)
    for bad in ("0%", "abc", "-1", "150%"):
        with pytest.raises(ValueError, match="precision"):
            parse_precision(bad)
    assert parse_precision("5%") == (0.05, True) and parse_precision("0.01") == (0.01, False)


# ---------------------------------------------------------------------------------------
# a results folder, and the study that runs until precise
# ---------------------------------------------------------------------------------------
def _w_smoke():
    from bridgesim.config import load_scenario

    return load_scenario(SMOKE, {"duration_s": 10.0, "scenarios": ["W"]})


@pytest.fixture(scope="module")
def until_capped(tmp_path_factory):
    """A W study asked for a 0.1 % band: it stops at the cap of 6 (waves of 3)."""
    from bridgesim.studies.study import PrecisionTarget, run_study_until

    out = tmp_path_factory.mktemp("until")
    waves = []
    table = run_study_until(
        [_w_smoke()],
        PrecisionTarget("h_max", "0.1%", scenario="W"),
        out_dir=out,
        max_realisations=6,
        batch=3,
        on_wave=waves.append,
        progress=False,
    )
    return out, table, waves


def test_the_study_stops_at_the_cap_and_its_statistics_are_the_folders(until_capped):
    out, table, waves = until_capped
    assert [int(w["n"].iloc[0]) for w in waves] == [3, 6]
    assert table["reason"].tolist() == ["cap"] and int(table["n"].iloc[0]) == 6
    # the statistics are the Gumbel fit of the envelopes' midspan values
    x, reals, e = realisation_extremes(out, "h_max", "W")[3]
    assert reals.tolist() == list(range(6))
    j = int(np.argmin(np.abs(x - 1347.0)))
    stats = extreme_statistics(out, "h_max", "W", at=[1347.0])
    assert stats["loc"].iloc[0] == pytest.approx(float(gumbel_fit(e[:, j]).loc), rel=1e-12)
    # minima: fitted as maxima of the negatives, reported with their sign (below 0 here)
    low = extreme_statistics(out, "h_min", "W", at=[1347.0]).iloc[0]
    assert low["lower"] <= low["fractile"] <= low["upper"] < 0
    minima = realisation_extremes(out, "h_min", "W")[3][2][:, j]
    assert low["fractile"] < np.median(minima)  # the 95 % fractile of a minimum lies below its median


def test_a_loose_target_stops_after_the_first_wave_and_runs_no_more(until_capped, tmp_path):
    from bridgesim.studies.study import PrecisionTarget, run_study_until

    out, _, _ = until_capped
    table = run_study_until(
        [_w_smoke()], PrecisionTarget("h_max", "80%", scenario="W"), out_dir=out, batch=3, progress=False
    )
    assert table["reason"].tolist() == ["precise"] and int(table["n"].iloc[0]) == 6  # the 6 already there
    assert len(list(Path(out).glob("table=runs/case=3/scenario=W/realisation=*"))) == 6


@pytest.mark.verify
def test_the_waves_stop_where_the_band_is_narrow_enough_on_any_scheduler(tmp_path):
    """A 45 % band of the W smoke study's midspan h_max: not reached at 3 realisations,
    reached before the cap of 12 (waves of 3; at 6 with the present defaults). Serial and
    on a Dask cluster of two workers, the same waves, the same count, the same fractile:
    the decisions depend on the results only."""
    from bridgesim.studies.study import PrecisionTarget, run_study_until

    target = PrecisionTarget("h_max", "45%", scenario="W")
    tables, waves = [], []
    for kw in ({}, {"scheduler": "local", "workers": 2}):
        seen = []
        tables.append(
            run_study_until(
                [_w_smoke()],
                target,
                out_dir=tmp_path / str(len(tables)),
                max_realisations=12,
                batch=3,
                on_wave=seen.append,
                progress=False,
                **kw,
            )
        )
        waves.append([int(w["n"].iloc[0]) for w in seen])
    # a decision beyond the first wave, and a stop before the cap
    assert waves[0] == waves[1] and len(waves[0]) >= 2 and waves[0][-1] < 12, waves
    for table in tables:
        assert table["reason"].tolist() == ["precise"] and float(table["rel_half_width"].iloc[0]) <= 0.45
    assert tables[0]["fractile"].tolist() == tables[1]["fractile"].tolist()
