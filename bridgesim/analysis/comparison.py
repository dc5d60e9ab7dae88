"""Two results folders of the same cases and seeds, statistic by statistic: is a change of
numerical scheme (or of model) within the scatter of the realisations?

:func:`run_statistics` reduces each run to the deck's RMS and extremes of h, p and alpha at
midspan and over the span; :func:`statistics_comparison` sets two folders' side by side,
with each statistic's standard error across realisations and the shift measured in it.
The question it answers is the one a change of numerics must pass before it becomes the
default (docs/multirate.md): does the study's answer move by more than a quarter of its
own standard error?
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import parameters as P
from ..results.tables import read_table

#: the deck's fields whose statistics are compared
FIELDS = ("h", "p", "alpha")


def run_statistics(folder, scenarios=("W", "WT"), x: float = P.MIDSPAN_X_M) -> pd.DataFrame:
    """The deck's RMS and extremes in every run of a results folder.

    Parameters
    ----------
    folder : str or path
        A results folder (``bridgesim run --out``).
    scenarios : sequence of str
        Which of W, T, WT.
    x : float
        The station of the "mid" statistics [m] (an output station; default midspan).

    Returns
    -------
    pandas.DataFrame
        One row per (case, scenario, realisation); for each field f of h [m], p [m] and
        alpha [rad]: ``f_rms_mid`` (standard deviation of the record at ``x``),
        ``f_min_mid`` and ``f_max_mid`` (its envelope there), ``f_rms_span`` (the largest
        RMS of any output station), ``f_min_span`` and ``f_max_span`` (the envelope's
        extremes over the span).

    Raises
    ------
    ValueError
        No output station or envelope point at ``x``.
    """
    keys = ["case", "scenario", "realisation"]
    stations = pd.concat(
        [read_table(folder, "stations", scenario=s)[["x", *FIELDS, *keys]] for s in scenarios], ignore_index=True
    )
    env = read_table(folder, "envelopes")
    env = env[env["scenario"].isin(scenarios)]
    rms = stations.groupby([*keys, "x"], observed=True)[list(FIELDS)].std(ddof=0).reset_index()
    mid_rms = rms[np.isclose(rms["x"], x)]
    mid_env = env[np.isclose(env["x"], x)]
    if mid_rms.empty or mid_env.empty:
        raise ValueError(f"{folder}: no output station or envelope point at x = {x} m")
    out = mid_rms[keys].copy().set_index(keys)
    span_rms = rms.groupby(keys, observed=True)[list(FIELDS)].max()
    span_min = env.groupby(keys, observed=True)[[f"{f}_min" for f in FIELDS]].min()
    span_max = env.groupby(keys, observed=True)[[f"{f}_max" for f in FIELDS]].max()
    mid_rms, mid_env = mid_rms.set_index(keys), mid_env.set_index(keys)
    for f in FIELDS:
        out[f"{f}_rms_mid"] = mid_rms[f]
        out[f"{f}_min_mid"] = mid_env[f"{f}_min"]
        out[f"{f}_max_mid"] = mid_env[f"{f}_max"]
        out[f"{f}_rms_span"] = span_rms[f]
        out[f"{f}_min_span"] = span_min[f"{f}_min"]
        out[f"{f}_max_span"] = span_max[f"{f}_max"]
    return out.reset_index()


def statistics_comparison(base_dir, other_dir, scenarios=("W", "WT"), x: float = P.MIDSPAN_X_M) -> pd.DataFrame:
    """Each run statistic of :func:`run_statistics` in two folders, averaged over the
    realisations they share, with the base's standard error across realisations.

    Parameters
    ----------
    base_dir, other_dir : str or path
        Results folders of the same cases and seeds (the present scheme's and the other's).
    scenarios : sequence of str
    x : float
        The "mid" station [m].

    Returns
    -------
    pandas.DataFrame
        ``case``, ``scenario``, ``statistic``, ``n`` (realisations in both), ``base_mean``,
        ``other_mean``, ``base_se`` (standard deviation across realisations / sqrt(n)),
        ``shift_se`` ((other - base) / base_se: the criterion), ``paired_se`` (the
        standard error of the realisations' paired differences) and ``ratio``.

    Raises
    ------
    ValueError
        The folders share no run.
    """
    keys = ["case", "scenario", "realisation"]
    a = run_statistics(base_dir, scenarios, x).set_index(keys)
    b = run_statistics(other_dir, scenarios, x).set_index(keys)
    common = a.index.intersection(b.index)
    if common.empty:
        raise ValueError(f"{base_dir} and {other_dir} share no run of {', '.join(scenarios)}")
    a, b = a.loc[common], b.loc[common]
    rows = []
    for (case, scenario), part in a.groupby(level=["case", "scenario"]):
        other = b.loc[part.index]
        n = len(part)
        for stat in part.columns:
            base_mean, other_mean = float(part[stat].mean()), float(other[stat].mean())
            se = float(part[stat].std(ddof=1) / np.sqrt(n)) if n > 1 else np.nan
            diff = other[stat].to_numpy() - part[stat].to_numpy()
            paired = float(np.std(diff, ddof=1) / np.sqrt(n)) if n > 1 else np.nan
            rows.append(
                {
                    "case": int(case),
                    "scenario": scenario,
                    "statistic": stat,
                    "n": n,
                    "base_mean": base_mean,
                    "other_mean": other_mean,
                    "base_se": se,
                    "shift_se": (other_mean - base_mean) / se if se and np.isfinite(se) and se > 0 else np.nan,
                    "paired_se": paired,
                    "ratio": other_mean / base_mean if base_mean else np.nan,
                }
            )
    return pd.DataFrame(rows)
