"""Extremes across realisations: the Gumbel fit, a fractile's confidence band, how many runs.

Each realisation gives one extreme of a response at each x (the ``envelopes`` table: the
largest h over the record, say). Over realisations these are samples of the
distribution of the record's extreme, which for a stationary Gaussian-like response over a
record much longer than its correlation time is close to Gumbel (type I) [1]_:

    F(x) = exp(-exp(-(x - mu) / beta))

with location mu and scale beta. What a designer needs from them:

- :func:`gumbel_fit`: the maximum-likelihood mu and beta at every x at once (vectorised
  Newton on the profile equation for beta [2]_), with their asymptotic standard errors from
  the inverse Fisher information (Var mu = beta^2/n (1 + 6 (1 - gamma)^2 / pi^2),
  Var beta = 6 beta^2 / (pi^2 n)) [2]_;
- the expected extreme mu + gamma beta and the ``p`` fractile mu + beta y_p,
  y_p = -ln(-ln p);
- :func:`fractile_band`: a confidence band of the fractile from a parametric bootstrap of the
  pivot (q_hat - q) / beta_hat. For a location-scale family and equivariant estimators
  (the MLE is) the pivot's distribution does not depend on mu or beta, so the band drawn
  from the standard Gumbel covers the true fractile at the stated rate for any n, up to
  Monte Carlo error [3]_; n = 6 included;
- :func:`realisations_needed`: the number of realisations at which the band's half-width
  reaches a chosen precision: from the exact band's width up to 1000 realisations, and
  beyond from the asymptotic variance of the fractile,
  Var q_p = beta^2/n (1.1087 + 0.5140 y_p + 0.6079 y_p^2) [2]_.

References
----------
.. [1] Davenport, A. G. (1964). Note on the distribution of the largest value of a random
   function with application to gust loading. Proc. ICE 28(2), 187-196.
.. [2] Johnson, N. L., Kotz, S., Balakrishnan, N. (1995). Continuous Univariate
   Distributions, vol. 2, 2nd ed., Wiley, ch. 22 (extreme value distributions: maximum
   likelihood, the information matrix, variance of quantile estimates).
.. [3] Lawless, J. F. (2003). Statistical Models and Methods for Lifetime Data, 2nd ed.,
   Wiley, sec. 5.1-5.2 (exact inference through pivotal quantities in location-scale
   models; the extreme value distribution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = [
    "EULER_GAMMA",
    "QUANTITIES",
    "FractileBand",
    "GumbelFit",
    "extreme_statistics",
    "fractile_band",
    "gumbel_fit",
    "parse_precision",
    "realisation_extremes",
    "realisations_needed",
    "reduced_variate",
]

#: Euler-Mascheroni constant: the standard Gumbel's mean
EULER_GAMMA = 0.5772156649015329

#: fewest realisations a fit is made from (two parameters; with 2 the band is unbounded)
MIN_REALISATIONS = 3


def reduced_variate(p) -> np.ndarray:
    """y_p = -ln(-ln p): the standard Gumbel's ``p`` quantile [-]."""
    p = np.asarray(p, dtype=float)
    return -np.log(-np.log(p))


@dataclass
class GumbelFit:
    """Maximum-likelihood Gumbel parameters of per-realisation extremes, at each x.

    Attributes
    ----------
    loc, scale : ndarray
        mu and beta, in the extremes' unit.
    n : int
        Realisations the fit used.
    """

    loc: np.ndarray
    scale: np.ndarray
    n: int

    @property
    def loc_se(self) -> np.ndarray:
        """Asymptotic standard error of mu: beta sqrt((1 + 6 (1 - gamma)^2 / pi^2) / n)."""
        return self.scale * math.sqrt((1.0 + 6.0 * (1.0 - EULER_GAMMA) ** 2 / math.pi**2) / self.n)

    @property
    def scale_se(self) -> np.ndarray:
        """Asymptotic standard error of beta: beta sqrt(6 / (pi^2 n))."""
        return self.scale * math.sqrt(6.0 / (math.pi**2 * self.n))

    @property
    def expected_extreme(self) -> np.ndarray:
        """The mean of the fitted distribution, mu + gamma beta."""
        return self.loc + EULER_GAMMA * self.scale

    def quantile(self, p: float) -> np.ndarray:
        """The ``p`` fractile mu + beta y_p."""
        return self.loc + self.scale * reduced_variate(p)

    def quantile_se(self, p: float) -> np.ndarray:
        """Asymptotic standard error of the ``p`` fractile (the inverse Fisher information)."""
        return self.scale * np.sqrt(_quantile_variance_factor(p) / self.n)


def _quantile_variance_factor(p: float) -> float:
    """n Var(q_p) / beta^2 of the maximum-likelihood fractile: from the inverse Fisher
    information, Var mu, Cov(mu, beta), Var beta = beta^2/n (1 + 6 (1-g)^2/pi^2,
    6 (1-g)/pi^2, 6/pi^2), so 1.1087 + 0.5140 y + 0.6079 y^2."""
    y = float(reduced_variate(p))
    g = 1.0 - EULER_GAMMA
    c = 6.0 / math.pi**2
    return 1.0 + c * g * g + 2.0 * c * g * y + c * y * y


def gumbel_fit(samples, tol: float = 1e-12, max_iter: int = 100) -> GumbelFit:
    """Maximum-likelihood Gumbel fit of per-realisation extremes (axis 0), at every column.

    The likelihood equations give mu in closed form for a given beta, and beta from
    g(beta) = beta - mean(x) + sum(x w) / sum(w) = 0 with w = exp(-x / beta) [2]_;
    g'(beta) = 1 + Var_w(x) / beta^2 > 0, so Newton's method from the moment estimate
    beta_0 = s sqrt(6) / pi converges. The data are centred and scaled first (the fit is
    location-scale equivariant), which keeps exp() in range.

    Parameters
    ----------
    samples : array_like
        (n,) or (n, m): n realisations' extremes at m points. Minima: pass their negatives.
    tol : float
        Relative step of beta at which the iteration stops.
    max_iter : int
        Newton steps at most.

    Returns
    -------
    GumbelFit
        ``loc`` and ``scale`` of shape (m,) (or scalars' arrays for 1-D input).

    Raises
    ------
    ValueError
        Fewer than :data:`MIN_REALISATIONS` samples, or non-finite values.
    """
    x = np.asarray(samples, dtype=float)
    one_d = x.ndim == 1
    x = x[:, None] if one_d else x
    n = x.shape[0]
    if n < MIN_REALISATIONS:
        raise ValueError(f"a Gumbel fit needs at least {MIN_REALISATIONS} realisations, got {n}")
    if not np.all(np.isfinite(x)):
        raise ValueError("the extremes hold NaN or infinite values")
    centre = x.mean(axis=0)
    spread = x.std(axis=0, ddof=1)
    constant = spread <= 1e-300 * np.maximum(np.abs(centre), 1.0)
    unit = np.where(constant, 1.0, spread)
    z = (x - centre) / unit  # mean 0, sample std 1 (where not constant)
    beta = np.full(z.shape[1], math.sqrt(6.0) / math.pi)
    for _ in range(max_iter):
        w = np.exp(-(z - z.min(axis=0)) / beta)  # shifted: the ratio below is unchanged
        sw = w.sum(axis=0)
        mean_w = (z * w).sum(axis=0) / sw
        var_w = (z * z * w).sum(axis=0) / sw - mean_w**2
        g = beta + mean_w  # mean(z) = 0
        step = g / (1.0 + var_w / beta**2)
        beta_new = np.maximum(beta - step, 0.1 * beta)
        done = np.abs(beta_new - beta) <= tol * beta
        beta = beta_new
        if np.all(done):
            break
    zmin = z.min(axis=0)
    mu = zmin - beta * np.log(np.mean(np.exp(-(z - zmin) / beta), axis=0))
    loc = np.where(constant, centre, centre + unit * mu)
    scale = np.where(constant, 0.0, unit * beta)
    if one_d:
        loc, scale = loc.reshape(()), scale.reshape(())
    return GumbelFit(loc=loc, scale=scale, n=n)


@lru_cache(maxsize=64)
def _pivot_quantiles(n: int, p: float, confidence: float, n_boot: int, seed: int) -> tuple[float, float]:
    """Lower and upper (1 -+ confidence)/2 quantiles of (q_hat - y_p) / beta_hat over
    ``n_boot`` samples of size ``n`` from the standard Gumbel."""
    rng = np.random.default_rng(seed)
    chunk = max(1, min(n_boot, 4_000_000 // n))  # bounds memory for large n (a few 10 MB)
    pivot = np.empty(n_boot)
    for lo in range(0, n_boot, chunk):
        fit = gumbel_fit(rng.gumbel(0.0, 1.0, size=(n, min(chunk, n_boot - lo))))
        pivot[lo : lo + fit.loc.size] = (fit.quantile(p) - reduced_variate(p)) / fit.scale
    lo, hi = np.quantile(pivot, [(1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0])
    return float(lo), float(hi)


@dataclass
class FractileBand:
    """A fractile of the extremes with its confidence band, at each x.

    Attributes
    ----------
    fractile, lower, upper : ndarray
        The estimate and the band, in the extremes' unit.
    p, confidence : float
    fit : GumbelFit
    """

    fractile: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    p: float
    confidence: float
    fit: GumbelFit

    @property
    def half_width(self) -> np.ndarray:
        return 0.5 * (self.upper - self.lower)

    @property
    def relative_half_width(self) -> np.ndarray:
        """Half-width over |fractile| [-] (inf where the fractile is 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.fractile != 0, self.half_width / np.abs(self.fractile), np.inf)


def fractile_band(
    samples, p: float = 0.95, confidence: float = 0.90, n_boot: int = 4000, seed: int = 0
) -> FractileBand:
    """The ``p`` fractile of per-realisation extremes and its two-sided confidence band.

    The band is q_hat - beta_hat [t_hi, t_lo], with t_lo, t_hi the (1 -+ c)/2 quantiles of
    the pivot (q_hat - q) / beta_hat, found by fitting ``n_boot`` samples of the same size
    drawn from the standard Gumbel (a parametric bootstrap; exact for Gumbel extremes up to
    the Monte Carlo error of the quantiles, about sqrt(c (1 - c) / n_boot) in coverage) [3]_.

    Parameters
    ----------
    samples : array_like
        (n,) or (n, m) extremes, as :func:`gumbel_fit`.
    p : float
        Non-exceedance probability of the fractile, in (0, 1).
    confidence : float
        Two-sided confidence of the band, in (0, 1).
    n_boot : int
        Bootstrap samples (the same for every x: the pivot does not depend on it).
    seed : int
        Seed of the bootstrap draws: the band is reproducible.

    Returns
    -------
    FractileBand
    """
    if not 0.0 < p < 1.0:
        raise ValueError(f"fractile p = {p}: allowed 0 < p < 1")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence = {confidence}: allowed 0 < confidence < 1")
    fit = gumbel_fit(samples)
    lo, hi = _pivot_quantiles(fit.n, float(p), float(confidence), int(n_boot), int(seed))
    q = fit.quantile(p)
    return FractileBand(
        fractile=q, lower=q - hi * fit.scale, upper=q - lo * fit.scale, p=p, confidence=confidence, fit=fit
    )


#: up to this many realisations the count is found from the exact band (beyond it, the
#: asymptotic band is within about 2 % of it)
EXACT_UP_TO = 1000


@lru_cache(maxsize=8)
def _half_width_curve(p: float, confidence: float, n_boot: int = 1000, seed: int = 1):
    """The exact band's half-width over beta_hat, (t_hi - t_lo) / 2, on a grid of n from 3 to
    :data:`EXACT_UP_TO`, made non-increasing (it is, up to Monte Carlo error)."""
    grid = np.unique(np.round(np.geomspace(MIN_REALISATIONS, EXACT_UP_TO, 40)).astype(int))
    widths = np.array([np.subtract(*_pivot_quantiles(int(n), p, confidence, n_boot, seed)[::-1]) / 2 for n in grid])
    return grid, np.minimum.accumulate(widths)


def realisations_needed(fit: GumbelFit, p: float, precision, confidence: float = 0.90, relative: bool = True):
    """Realisations at which the ``p`` fractile's band half-width reaches ``precision``.

    The half-width is beta w(n), with w(n) the pivot's half-width (:func:`fractile_band`):
    exact, from the bootstrap, up to :data:`EXACT_UP_TO` realisations (interpolated
    between 40 counts, log-log); beyond, the asymptotic z sqrt(V(p) / n), V from
    :func:`GumbelFit.quantile_se`. The target is precision |q| (relative) or precision
    (absolute, in the extremes' unit), and beta and q are the current estimates, so the
    count is a projection: the study that uses it (:func:`bridgesim.studies.study.run_study_until`)
    checks the band again once the runs are there.

    Returns
    -------
    ndarray of int
        At least :data:`MIN_REALISATIONS`; a very large number where the fractile is 0.
    """
    from scipy.stats import norm

    z = norm.ppf(0.5 + confidence / 2.0)
    q = fit.quantile(p)
    h = precision * np.abs(q) if relative else np.broadcast_to(float(precision), np.shape(q))
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.asarray(h / fit.scale, dtype=float)  # the pivot half-width asked for
        n_asymptotic = _quantile_variance_factor(p) * (z / w) ** 2
    grid, widths = _half_width_curve(float(p), float(confidence))
    # the first grid count whose width is small enough, and log-log interpolation before it
    k = np.searchsorted(-widths, -w, side="left")  # widths decrease: first index with widths <= w
    inside = (k > 0) & (k < len(grid))
    kk = np.clip(k, 1, len(grid) - 1)
    lw0, lw1 = np.log(widths[kk - 1]), np.log(widths[kk])
    ln0, ln1 = np.log(grid[kk - 1]), np.log(grid[kk])
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(lw1 < lw0, (np.log(np.maximum(w, 1e-300)) - lw0) / (lw1 - lw0), 1.0)
    n_exact = np.exp(ln0 + np.clip(frac, 0.0, 1.0) * (ln1 - ln0))
    n = np.where(k == 0, MIN_REALISATIONS, np.where(inside, n_exact, n_asymptotic))
    n = np.where(np.asarray(fit.scale) == 0.0, MIN_REALISATIONS, n)  # no scatter: already known
    n = np.where(np.isfinite(n), np.ceil(n - 1e-9), np.iinfo(np.int64).max // 2)
    return np.maximum(n, MIN_REALISATIONS).astype(np.int64)


# ---------------------------------------------------------------------------------------
# a results folder's extremes
# ---------------------------------------------------------------------------------------
#: the envelopes table's extremes: (component, "min" or "max")
QUANTITIES = tuple(f"{c}_{e}" for c in ("h", "p", "alpha") for e in ("min", "max"))


def parse_precision(text) -> tuple[float, bool]:
    """'5%' -> (0.05, relative); '0.02' -> (0.02, absolute, in the quantity's unit)."""
    s = str(text).strip()
    relative = s.endswith("%")
    try:
        value = float(s[:-1]) / 100.0 if relative else float(s)
    except ValueError:
        raise ValueError(
            f"precision {text!r}: give a percentage such as 5% or a number in the quantity's unit"
        ) from None
    if not (value > 0.0 and math.isfinite(value)) or (relative and value >= 1.0):
        raise ValueError(f"precision {text!r}: allowed above 0 (a percentage below 100 %)")
    return value, relative


def realisation_extremes(out_dir, quantity: str = "h_max", scenario: str = "WT", case: int | None = None):
    """The per-realisation extremes of ``quantity`` of every complete run, by case.

    Parameters
    ----------
    out_dir : path-like
        A results folder.
    quantity : str
        One of :data:`QUANTITIES` (an ``envelopes`` column), e.g. ``h_max`` [m].
    scenario : {"W", "T", "WT"}
    case : int, optional
        Only this case.

    Returns
    -------
    dict
        case -> (x (m,), realisations (n,), extremes (n, m)) with realisations sorted.
    """
    from ..results.tables import complete_runs, read_table

    if quantity not in QUANTITIES:
        raise ValueError(f"quantity {quantity!r}: allowed {', '.join(QUANTITIES)}")
    try:
        env = read_table(out_dir, "envelopes", scenario=scenario)
    except FileNotFoundError:
        return {}
    out = {}
    for c, part in env.groupby("case", observed=True):
        c = int(c)
        if case is not None and c != case:
            continue
        done = {r for name, r in complete_runs(out_dir, c) if name == scenario}
        part = part[part["realisation"].astype(int).isin(done)]
        if part.empty:
            continue
        wide = part.pivot_table(index="realisation", columns="x", values=quantity, aggfunc="first", observed=True)
        wide = wide.sort_index()
        out[c] = (wide.columns.to_numpy(float), wide.index.to_numpy(int), wide.to_numpy(float))
    return out


def extreme_statistics(
    out_dir,
    quantity: str = "h_max",
    scenario: str = "WT",
    p: float = 0.95,
    confidence: float = 0.90,
    precision="5%",
    at=None,
    case: int | None = None,
):
    """Gumbel statistics of the per-realisation extremes at chosen x, by case.

    Minima (``*_min``) are fitted as maxima of their negatives and reported with their
    sign: the fractile is the value the minimum stays above with probability ``p``.

    Parameters
    ----------
    out_dir : path-like
    quantity, scenario, case
        As :func:`realisation_extremes`.
    p, confidence : float
        Fractile and band confidence (:func:`fractile_band`).
    precision : str or float
        Target half-width of the band: '5%' of the fractile, or a number in the
        quantity's unit; gives ``n_needed``.
    at : sequence of float or None
        Envelope points [m] (the nearest is taken); None: every point.

    Returns
    -------
    pandas.DataFrame
        case, x, n, loc, scale, loc_se, scale_se, expected_extreme, fractile, lower, upper,
        half_width, rel_half_width, n_needed, precise (the band reaches the precision); the
        unit is the quantity's (m or rad). Cases with fewer than 3 complete runs are left out.
    """
    import pandas as pd

    value, relative = parse_precision(precision)
    sign = -1.0 if quantity.endswith("_min") else 1.0
    rows = []
    for c, (x, reals, e) in realisation_extremes(out_dir, quantity, scenario, case).items():
        if len(reals) < MIN_REALISATIONS:
            continue
        cols = np.arange(len(x)) if at is None else np.unique([int(np.argmin(np.abs(x - a))) for a in at])
        band = fractile_band(sign * e[:, cols], p, confidence)
        fit = band.fit
        need = realisations_needed(fit, p, value, confidence, relative)
        target = value * np.abs(band.fractile) if relative else value
        lower, upper = (band.lower, band.upper) if sign > 0 else (-band.upper, -band.lower)
        rows.append(
            pd.DataFrame(
                {
                    "case": c,
                    "x": x[cols],
                    "n": fit.n,
                    "loc": sign * fit.loc,
                    "scale": fit.scale,
                    "loc_se": fit.loc_se,
                    "scale_se": fit.scale_se,
                    "expected_extreme": sign * fit.expected_extreme,
                    "fractile": sign * band.fractile,
                    "lower": lower,
                    "upper": upper,
                    "half_width": band.half_width,
                    "rel_half_width": band.relative_half_width,
                    "n_needed": need,
                    "precise": band.half_width <= target,
                }
            )
        )
    if not rows:
        return pd.DataFrame(columns=["case", "x", "n", "fractile", "lower", "upper", "n_needed", "precise"])
    return pd.concat(rows, ignore_index=True)
