"""Road surface roughness: ISO 8608 profiles on parallel tracks with transverse coherence.

Displacement PSD (ISO 8608:2016), one-sided in spatial frequency n [cycles/m]::

    G_d(n) = G_d(n0) (n / n0)^(-w),   n0 = 0.1 cycles/m, w = 2

with the geometric-mean levels G_d(n0) of classes A-H (16e-6 * 4^k m^3). Over a band
[n_min, n_max] the variance is ``G_d(n0) n0^2 (1/n_min - 1/n_max)`` (w = 2).

Tracks: profiles are synthesised on a set of parallel lines y_j across the carriageways
(default: the wheel lines of every class in every lane, ``lane centre +- track / 2``), by
spectral representation like the wind (:mod:`bridgesim.bridge.turbulence`): at every spatial
frequency the cross-spectral matrix ``G_d(n) gamma(n, |y_i - y_j|)`` is factored
(Cholesky) and applied to independent random phases. Between lines the height is
interpolated linearly in y (exact on the wheel lines; used while a vehicle changes lane).

Transverse coherence is a pluggable function ``gamma(n, b)``; the default is the isotropic
surface with w = 2: ``gamma = 2 pi n b K1(2 pi n b)`` (Dodds & Robson 1973; Kamash &
Robson 1978).

Height and slope along x are given on a regular grid (slope by spectral differentiation of
the same Fourier series, exact for the band-limited profile) and read at any wheel (x, y)
by :func:`road_at` (numba). Optional tyre-contact smoothing averages the profile over a
contact length (moving average).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
from scipy.special import k1

from .. import parameters as P


class RoadError(ValueError):
    """Road inputs that cannot give a valid surface."""


def iso8608_psd(
    n,
    road_class: str = P.ROAD_CLASS,
    level: float | None = None,
    n0: float = P.ROAD_N0,
    waviness: float = P.ROAD_WAVINESS,
):
    """ISO 8608 displacement PSD G_d(n) = G_d(n0) (n / n0)^(-w) (ISO 8608:2016).

    Parameters
    ----------
    n : float or array_like
        Spatial frequency [cycles/m]; the PSD is 0 at n <= 0.
    road_class : str
        ISO 8608 class "A" to "H" (geometric-mean level), unless ``level`` is given.
    level : float, optional
        G_d(n0) [m^3].
    n0 : float
        Reference spatial frequency [cycles/m].
    waviness : float
        Exponent w [-].

    Returns
    -------
    ndarray
        G_d(n) [m^3].

    Examples
    --------
    >>> iso8608_psd([0.1, 0.2], "B").round(8).tolist()
    [6.4e-05, 1.6e-05]
    """
    if level is None:
        if road_class not in P.ROAD_CLASS_LEVELS:
            raise RoadError(f"unknown ISO 8608 class {road_class!r}; use one of A-H")
        level = P.ROAD_CLASS_LEVELS[road_class]
    n = np.asarray(n, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(n > 0, level * (n / n0) ** (-waviness), 0.0)


def band_variance(level: float, band=P.ROAD_BAND, n0: float = P.ROAD_N0) -> float:
    """Closed-form variance G_d(n0) n0^2 (1/n_min - 1/n_max) of a w = 2 profile.

    Parameters
    ----------
    level : float
        G_d(n0) [m^3].
    band : tuple of float
        (n_min, n_max) [cycles/m].
    n0 : float
        Reference spatial frequency [cycles/m].

    Returns
    -------
    float
        Variance [m^2].

    Examples
    --------
    >>> round(band_variance(64e-6) ** 0.5 * 1000, 1)  # class B: standard deviation [mm]
    7.6
    """
    return level * n0**2 * (1.0 / band[0] - 1.0 / band[1])


def isotropic_coherence(n, b):
    """Coherence of two tracks on an isotropic w = 2 surface: z K1(z), z = 2 pi n b.

    Derived from isotropy (Dodds & Robson 1973; Kamash & Robson 1978); K1 is the modified
    Bessel function of the second kind.

    Parameters
    ----------
    n : float or array_like
        Spatial frequency [cycles/m].
    b : float or array_like
        Distance between the tracks [m]; coherence 1 at b = 0.

    Returns
    -------
    ndarray
        Coherence [-].

    Examples
    --------
    >>> round(float(isotropic_coherence(0.05, 1.8)), 3)
    0.798
    """
    z = 2 * np.pi * np.asarray(n, dtype=float) * np.asarray(b, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        out = np.where(z > 0, z * k1(np.maximum(z, 1e-300)), 1.0)
    return np.nan_to_num(out, nan=0.0)


def default_track_lines(lane_centres=None, tracks=None) -> np.ndarray:
    """Wheel lines ``lane centre +- track/2`` for every lane and track width.

    Parameters
    ----------
    lane_centres : array_like, optional
        Lateral positions of the lane centres [m]; default every lane of the deck.
    tracks : array_like, optional
        Track widths [m]; default those of every vehicle class.

    Returns
    -------
    ndarray
        Sorted, distinct lateral positions y [m].
    """
    lane_centres = np.ravel(P.LANE_CENTRE_Y_M) if lane_centres is None else np.asarray(lane_centres)
    if tracks is None:
        tracks = sorted({a["track"] for m in P.VEHICLE_MODELS.values() for a in m["axles"]})
    lines = {round(c + s * t / 2, 9) for c in lane_centres for t in tracks for s in (-1, 1)}
    return np.array(sorted(lines))


@dataclass
class RoadSurface:
    """Road heights and slopes on a regular x grid for each track line.

    Attributes
    ----------
    x0 : float
        Position of the first sample along the deck [m].
    dx : float
        Sampling interval [m].
    y_lines : ndarray
        Lateral positions of the track lines [m], increasing.
    height : ndarray
        Road height (up +) [m], (lines, samples).
    slope : ndarray
        Its x-derivative [-], (lines, samples).
    road_class : str
        ISO 8608 class, or "flat".
    """

    x0: float
    dx: float
    y_lines: np.ndarray
    height: np.ndarray
    slope: np.ndarray
    road_class: str = P.ROAD_CLASS

    @property
    def x(self) -> np.ndarray:
        """Sample positions along the deck [m]."""
        return self.x0 + self.dx * np.arange(self.height.shape[1])

    def at(self, x, y):
        """Height and slope at points (x, y).

        Parameters
        ----------
        x, y : array_like
            Positions along and across the deck [m] (broadcast together).

        Returns
        -------
        tuple of ndarray
            (height [m], slope [-]), flattened.
        """
        x = np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), np.broadcast(x, y).shape)).ravel()
        y = np.ascontiguousarray(np.broadcast_to(np.asarray(y, dtype=float), x.shape)).ravel()
        r, s = np.empty(x.size), np.empty(x.size)
        road_at(x, y, self.x0, self.dx, self.y_lines, self.height, self.slope, r, s)
        return r, s

    @classmethod
    def flat(cls, x0: float, x1: float, y_lines=None, dx: float = 1.0) -> RoadSurface:
        """A perfectly smooth road (heights and slopes zero) over [x0, x1] [m].

        Parameters
        ----------
        x0, x1 : float
            Extent along the deck [m].
        y_lines : array_like, optional
            Track lines [m]; default :func:`default_track_lines`.
        dx : float
            Sampling interval [m].

        Returns
        -------
        RoadSurface
        """
        y_lines = default_track_lines() if y_lines is None else np.asarray(y_lines, dtype=float)
        n = int(np.ceil((x1 - x0) / dx)) + 1
        z = np.zeros((y_lines.size, n))
        return cls(x0, dx, y_lines, z, z.copy(), road_class="flat")


@numba.njit(cache=True, inline="always")
def _line_below(y, y_lines, hint):
    """j with y_lines[j] < y <= y_lines[j + 1] (-1 or n - 1 beyond the outer lines).

    ``hint`` is tried first: a wheel stays between the same two lines for thousands of
    steps, so the search is almost never needed."""
    if 0 <= hint < y_lines.size - 1 and y_lines[hint] < y <= y_lines[hint + 1]:
        return hint
    return np.searchsorted(y_lines, y) - 1


@numba.njit(cache=True, inline="always")
def road_bracket(x, x0, dx, n_x):
    """(i, tx): x [m] lies at fraction tx [-] between grid samples i and i + 1.

    Held at the ends of the grid (first sample x0 [m], interval dx [m], n_x samples).
    Both wheels of an axle share it."""
    fx = (x - x0) / dx
    i = int(np.floor(fx))
    if i < 0:
        return 0, 0.0
    if i >= n_x - 1:
        return n_x - 2, 1.0
    return i, fx - i


@numba.njit(cache=True, inline="always")
def road_point_bracketed(i, tx, y, line_hint, y_lines, height, slope):
    """(height [m], slope [-], line) at grid bracket (i, tx) and lateral position y [m].

    Linear in y between lines, held beyond the outer ones; ``line`` is the hint for the
    next call (``line_hint`` the previous one, or -1)."""
    n_lines = height.shape[0]
    line = 0
    if n_lines == 1:
        j, j1, ty = 0, 0, 0.0
    else:
        j = _line_below(y, y_lines, line_hint)
        line = j
        if j < 0:
            j, ty = 0, 0.0
        elif j >= n_lines - 1:
            j, ty = n_lines - 2, 1.0
        else:
            ty = (y - y_lines[j]) / (y_lines[j + 1] - y_lines[j])
        j1 = j + 1
    r0 = height[j, i] * (1 - tx) + height[j, i + 1] * tx
    r1 = height[j1, i] * (1 - tx) + height[j1, i + 1] * tx
    s0 = slope[j, i] * (1 - tx) + slope[j, i + 1] * tx
    s1 = slope[j1, i] * (1 - tx) + slope[j1, i + 1] * tx
    return r0 * (1 - ty) + r1 * ty, s0 * (1 - ty) + s1 * ty, line


@numba.njit(cache=True)
def road_point(x, y, x0, dx, y_lines, height, slope):
    """(height [m], slope [-]) at one point (x, y) [m].

    Linear in x on the grid, linear in y between lines, held at the edges (the kernel
    calls the two halves itself, with a line hint)."""
    i, tx = road_bracket(x, x0, dx, height.shape[1])
    r, s, _ = road_point_bracketed(i, tx, y, -1, y_lines, height, slope)
    return r, s


@numba.njit(cache=True)
def road_at(x, y, x0, dx, y_lines, height, slope, out_r, out_s):
    """Height [m] and slope [-] at points (x, y) [m] into out_r, out_s (see :func:`road_point`)."""
    for k in range(x.size):
        out_r[k], out_s[k] = road_point(x[k], y[k], x0, dx, y_lines, height, slope)


def generate(
    x0: float,
    x1: float,
    rng: np.random.Generator,
    road_class: str = P.ROAD_CLASS,
    y_lines=None,
    dx: float = P.ROAD_DX_M,
    band=P.ROAD_BAND,
    level: float | None = None,
    coherence: Callable = isotropic_coherence,
    contact_length_m: float = 0.0,
    chunk: int = 4096,
) -> RoadSurface:
    """Synthesise an ISO 8608 surface over [x0, x1] on track lines ``y_lines``.

    Parameters
    ----------
    x0, x1 : float
        Extent along the deck [m] (the whole dynamic domain: deck plus approaches).
    rng : numpy.random.Generator
        Source of the random phases (one (lines, frequencies) array).
    road_class : str
        ISO 8608 class A-H (or give ``level`` = G_d(n0) [m^3] directly).
    y_lines : array_like, optional
        Lateral positions of the track lines [m] (default: every wheel line).
    dx : float
        Sampling interval [m]; its Nyquist frequency must exceed the band's upper end.
    band : tuple of float
        (n_min, n_max) [cycles/m]; no energy outside.
    level : float, optional
        G_d(n0) [m^3], instead of ``road_class``.
    coherence : callable
        gamma(n [cycles/m], b [m]) for tracks b apart; must give a positive definite matrix.
    contact_length_m : float
        If > 0, average the profile over this tyre-contact length [m].
    chunk : int
        Frequencies factored per batch (memory bound only).

    Returns
    -------
    RoadSurface
        Heights [m] and slopes [-] on the grid.

    Raises
    ------
    RoadError
        Bad extent, band, sampling, class or track lines; a coherence matrix that is not
        positive definite.
    """
    if x1 <= x0:
        raise RoadError("x1 must exceed x0")
    if not (0 < band[0] < band[1]):
        raise RoadError(f"band must be 0 < n_min < n_max, got {band}")
    if band[1] >= 0.5 / dx:
        raise RoadError(f"dx = {dx} m cannot resolve the band's upper end {band[1]} cycles/m (Nyquist {0.5 / dx})")
    if level is None:
        if road_class not in P.ROAD_CLASS_LEVELS:
            raise RoadError(f"unknown ISO 8608 class {road_class!r}; use one of A-H")
        level = P.ROAD_CLASS_LEVELS[road_class]
    y_lines = default_track_lines() if y_lines is None else np.sort(np.asarray(y_lines, dtype=float))
    if np.any(np.diff(y_lines) <= 0):
        raise RoadError("track lines must be distinct")
    n_samples = int(np.ceil((x1 - x0) / dx)) + 1
    n_samples += n_samples % 2
    dn = 1.0 / (n_samples * dx)
    k = np.arange(1, n_samples // 2)
    n = k * dn
    phases = rng.uniform(0.0, 2 * np.pi, size=(y_lines.size, n.size))
    in_band = (n >= band[0]) & (n <= band[1])
    amp = np.where(in_band, np.sqrt(2 * iso8608_psd(n, level=level) * dn), 0.0)
    coef = np.zeros((y_lines.size, n.size), dtype=complex)
    b = np.abs(y_lines[:, None] - y_lines[None, :])
    xi = np.exp(1j * phases)
    idx = np.flatnonzero(in_band)
    for start in range(0, idx.size, chunk):
        sel = idx[start : start + chunk]
        gamma = coherence(n[sel, None, None], b[None, :, :])
        try:
            factor = np.linalg.cholesky(gamma)
        except np.linalg.LinAlgError:
            raise RoadError("the transverse coherence matrix is not positive definite for these track lines") from None
        coef[:, sel] = amp[sel] * np.einsum("kij,jk->ik", factor, xi[:, sel])
    if contact_length_m > 0:
        # moving average over the contact length: multiply by sinc(n L)
        coef *= np.sinc(n * contact_length_m)[None, :]
    # every line in one inverse FFT call (few interpreter round trips: this runs while SUMO's
    # thread may hold the lock)
    spec = np.zeros((y_lines.size, n_samples // 2 + 1), dtype=complex)
    spec[:, 1 : n_samples // 2] = coef
    height = np.fft.irfft(spec, n=n_samples, axis=1) * (n_samples / 2)
    spec[:, 1 : n_samples // 2] = coef * (2j * np.pi * n)
    slope = np.fft.irfft(spec, n=n_samples, axis=1) * (n_samples / 2)
    return RoadSurface(x0=float(x0), dx=float(dx), y_lines=y_lines, height=height, slope=slope, road_class=road_class)
