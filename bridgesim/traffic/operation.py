"""Wind-responsive operation: an anemometer on the deck, the operator's rule table, and the
decisions it takes during a run (speed limits, class bans, closure).

Without it (the default), a run's speed limit is fixed from the realisation's mean wind.
With ``[operation] wind_responsive = true`` an anemometer at ``anemometer_x_m`` reads the
simulated wind (U + u at the nearest wind point), its moving mean over ``mean_window_s``
drives the rule table (``wind.speed_rules``, the closure above ``wind.closure_speed_ms``, and
the class bans of ``operation.bans``), and its gust (the largest ``gust_window_s`` mean
within the mean window) is reported beside it. The moving mean starts filled with the
realisation's mean wind, the reading the fixed rule uses, so a run begins where the fixed
rule would put it and departs from it only as the record's own slow fluctuation carries the
mean across a threshold.

The turbulence is drawn before the run, so the decisions are known before SUMO starts:
:func:`schedule` computes them from the record, the T and WT runs of a realisation apply
the same ones (the same traffic), and a test can check them without SUMO.
:class:`bridgesim.traffic.sumo.TrafficSession` carries them out through libsumo at their time:
``edge.setMaxSpeed`` on every edge for a limit, and every step it removes vehicles of a
banned class (or, while closed, every vehicle) still on the approach, so none of them
enters the bridge edge (which begins 200 m before the deck) while vehicles already on it drive on.
Bans in force from the start (the realisation's mean at or above a ban's threshold) act
from the traffic's warm-up on, so no banned vehicle is on the bridge when the run starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import parameters as P


@dataclass(frozen=True)
class Decision:
    """One change of the operation, on the traffic session's clock.

    Attributes
    ----------
    t : float
        Session time [s] at which it takes effect (the traffic step that starts then).
    action : str
        ``speed_limit`` (value: km/h), ``ban`` / ``lift_ban`` (value: class index),
        ``close``, ``reopen``.
    value : float
    mean_ms, gust_ms : float
        The anemometer's moving mean and gust at that time [m/s].
    """

    t: float
    action: str
    value: float
    mean_ms: float
    gust_ms: float


def moving_mean(series: np.ndarray, n: int, prefill: float) -> np.ndarray:
    """Mean of the last ``n`` samples at every sample, samples before the first taken as
    ``prefill``.

    Examples
    --------
    >>> moving_mean(np.array([2.0, 2.0, 4.0]), 2, 0.0).tolist()
    [1.0, 2.0, 3.0]
    """
    padded = np.concatenate([np.full(n, prefill, dtype=float), np.asarray(series, dtype=float)])
    c = np.concatenate([[0.0], np.cumsum(padded)])
    return (c[n + 1 :] - c[1:-n]) / n


def moving_max(series: np.ndarray, n: int, prefill: float) -> np.ndarray:
    """Largest of the last ``n`` samples at every sample (``prefill`` before the first)."""
    from numpy.lib.stride_tricks import sliding_window_view

    padded = np.concatenate([np.full(n - 1, prefill, dtype=float), np.asarray(series, dtype=float)])
    return sliding_window_view(padded, n).max(axis=1)


def readings(speed: np.ndarray, dt: float, mean_window_s: float, gust_window_s: float, prefill: float):
    """The anemometer's moving mean and gust at every record sample [m/s].

    Parameters
    ----------
    speed : ndarray
        Wind speed at the anemometer, U + u [m/s], at the record's samples.
    dt : float
        Record sample interval [s].
    mean_window_s, gust_window_s : float
        Averaging times of the mean and of the gust [s].
    prefill : float
        The reading before the record starts [m/s] (the realisation's mean wind).
    """
    n_mean = max(int(round(mean_window_s / dt)), 1)
    n_gust = max(int(round(gust_window_s / dt)), 1)
    mean = moving_mean(speed, n_mean, prefill)
    gust = moving_max(moving_mean(speed, n_gust, prefill), n_mean, prefill)
    return mean, gust


def _level(mean: float, rules, closure_ms: float) -> float:
    """The speed limit [km/h] of the rule row holding ``mean``; NaN above closure. The same
    reading as the fixed rule (``WindConfig.speed_limit_kmh``): rows hold lower <= mean <
    upper, the top row also its upper bound when that is the closure speed."""
    if mean > closure_ms:
        return float("nan")
    for lo, hi, limit in rules:
        if lo <= mean < hi or (mean == hi == closure_ms):
            return float(limit)
    raise ValueError(f"the rule table has no row for a mean wind of {mean:g} m/s")


def schedule(
    t_record: np.ndarray,
    speed: np.ndarray,
    step_times: np.ndarray,
    rules,
    closure_ms: float,
    bans=(),
    mean_window_s: float = P.ANEMOMETER_MEAN_WINDOW_S,
    gust_window_s: float = P.ANEMOMETER_GUST_WINDOW_S,
    prefill: float | None = None,
    hold_s: float = 0.0,
) -> list[Decision]:
    """The decisions the rule table takes over a run, from the anemometer's record.

    Parameters
    ----------
    t_record, speed : ndarray
        Record times on the session clock [s] (regular) and the wind speed there [m/s].
    step_times : ndarray
        Start times of the traffic steps [s]: a reading is acted on at the first step that
        begins at or after it.
    rules : sequence of (lower_ms, upper_ms, limit_kmh)
        The speed-limit rule table.
    closure_ms : float
        Mean wind above which the bridge closes [m/s].
    bans : sequence of (class index, above_ms)
        Classes banned from entering while the mean is at or above ``above_ms``.
    mean_window_s, gust_window_s : float
        Averaging times [s].
    prefill : float, optional
        The reading before the record (default: the record's mean).
    hold_s : float
        A relaxation (a higher limit, reopening, lifting a ban) waits until the last change
        of the same sign is this old [s]; a tightening acts at once.

    Returns
    -------
    list of Decision
        In time order; the state at the first step is the prefill's (not listed).
    """
    t_record = np.asarray(t_record, dtype=float)
    dt = float(t_record[1] - t_record[0])
    rules = sorted(rules)
    prefill = float(np.mean(speed)) if prefill is None else float(prefill)
    mean, gust = readings(speed, dt, mean_window_s, gust_window_s, prefill)
    # the reading a step acts on: the last record sample at or before the step's start
    idx = np.clip(np.searchsorted(t_record, np.asarray(step_times, dtype=float) + 1e-9, side="right") - 1, 0, None)
    state_limit = _level(prefill, rules, closure_ms)
    state_banned = initial_bans(bans, prefill)
    # tighten at once, relax only when the last change is hold_s old: a mean that hovers at
    # a threshold does not switch the signs back and forth
    changed_at = {"limit": -np.inf, **{c: -np.inf for c, _ in bans}}
    out = []
    for t, i in zip(step_times, idx):
        t = float(t)
        m, g = float(mean[i]), float(gust[i])
        limit = _level(m, rules, closure_ms)
        settled = t - changed_at["limit"] >= hold_s - 1e-9
        if np.isnan(limit) and not np.isnan(state_limit):
            out.append(Decision(t, "close", float("nan"), m, g))
        elif not np.isnan(limit) and np.isnan(state_limit) and settled:
            out.append(Decision(t, "reopen", float("nan"), m, g))
            out.append(Decision(t, "speed_limit", limit, m, g))
        elif (
            not np.isnan(limit)
            and not np.isnan(state_limit)
            and (limit < state_limit or (limit > state_limit and settled))
        ):
            out.append(Decision(t, "speed_limit", limit, m, g))
        else:
            limit = state_limit  # unchanged (or a relaxation that waits)
        if not _same(limit, state_limit):
            changed_at["limit"] = t
        state_limit = limit
        for c, above in bans:
            if m >= above and c not in state_banned:
                out.append(Decision(t, "ban", float(c), m, g))
                state_banned.add(c)
                changed_at[c] = t
            elif m < above and c in state_banned and t - changed_at[c] >= hold_s - 1e-9:
                out.append(Decision(t, "lift_ban", float(c), m, g))
                state_banned.discard(c)
                changed_at[c] = t
    return out


def _same(a: float, b: float) -> bool:
    return a == b or (np.isnan(a) and np.isnan(b))


def initial_bans(bans, prefill: float) -> set:
    """Classes banned at the start (the prefilled mean at or above their threshold)."""
    return {c for c, above in bans if prefill >= above}
