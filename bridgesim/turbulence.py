"""Multi-point turbulence u, v, w along the deck by spectral representation.

Spectra: von Karman (e.g. ESDU 85020; EN 1991-1-4 Annex B form)::

    f S_u / sigma_u^2 = 4 n / (1 + 70.8 n^2)^(5/6)
    f S_v,w / sigma^2 = 4 n (1 + 755.2 n^2) / (1 + 283.2 n^2)^(11/6),   n = f xL / U

Coherence: Davenport's root-coherence ``exp(-C f |dx| / U)`` (Davenport 1961), or any
user-supplied function of (f, x_i, x_j, U).

Generation (Shinozuka & Deodatis 1991, with real coherence): at each frequency
``f_k = k / T`` the cross-spectral matrix ``S_ij = sqrt(S_i S_j) gamma_ij`` is factored as
``H H^T``; a point's Fourier coefficient is ``sqrt(2 df) sum_m H_im exp(i phi_mk)`` with
independent uniform phases, and the record follows from one inverse real FFT per point.
Records are periodic with period T and reproduce the target variance exactly in the mean.

For exponential coherence along a line, ``gamma_ij = exp(-a |x_i - x_j|)`` is the
correlation of a first-order Markov (AR(1)) process over the sorted points, so the
Cholesky factor is known in closed form: ``z_0 = xi_0``,
``z_i = rho_i z_(i-1) + sqrt(1 - rho_i^2) xi_i`` with ``rho_i = exp(-a (x_i - x_(i-1)))``
— O(N) per frequency, equal or unequal spacing. The general path builds and factors the
full matrix (chunked over frequencies to bound memory) and refuses a matrix that is not
positive definite with the frequency named.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import parameters as P

COMPONENTS = ("u", "v", "w")


class TurbulenceError(ValueError):
    """Turbulence inputs that cannot give a valid field; the message names the problem."""


def von_karman(component: str, f, sigma: float, length_scale: float, mean_speed: float):
    """One-sided von Karman auto-spectrum of turbulence component u, v or w.

    ``f S_u / sigma^2 = 4 n / (1 + 70.8 n^2)^(5/6)`` and
    ``f S_v,w / sigma^2 = 4 n (1 + 755.2 n^2) / (1 + 283.2 n^2)^(11/6)``, ``n = f L / U``
    (von Karman 1948; in this form e.g. ESDU 85020).

    Parameters
    ----------
    component : {"u", "v", "w"}
        Along-wind, along-span or vertical.
    f : float or array_like
        Frequency [Hz]; the spectrum is 0 at f <= 0.
    sigma : float
        Standard deviation of the component [m/s].
    length_scale : float
        Integral length scale along the wind xL [m].
    mean_speed : float
        Mean wind speed U [m/s].

    Returns
    -------
    ndarray
        S(f) [m^2/s^2/Hz].

    Examples
    --------
    >>> round(float(von_karman("u", 0.1, sigma=2.0, length_scale=200.0, mean_speed=20.0)), 3)
    4.543
    >>> von_karman("w", [0.0, 0.1], 1.0, 16.7, 20.0).round(3).tolist()
    [0.0, 2.836]
    """
    f = np.asarray(f, dtype=float)
    n = f * length_scale / mean_speed
    with np.errstate(divide="ignore", invalid="ignore"):
        if component == "u":
            reduced = 4 * n / (1 + 70.8 * n**2) ** (5 / 6)
        elif component in ("v", "w"):
            reduced = 4 * n * (1 + 755.2 * n**2) / (1 + 283.2 * n**2) ** (11 / 6)
        else:
            raise TurbulenceError(f"unknown component {component!r}")
        out = sigma**2 * reduced / f
    return np.where(f > 0, out, 0.0)


def davenport(decay: float) -> Callable:
    """Davenport root-coherence exp(-decay f |x_i - x_j| / U) (Davenport 1961).

    Parameters
    ----------
    decay : float
        Decay coefficient C [-].

    Returns
    -------
    callable
        ``coherence(f [Hz], x_i [m], x_j [m], U [m/s])`` -> coherence [-], broadcasting;
        its ``decay`` attribute holds C.

    Examples
    --------
    >>> round(float(davenport(7.0)(0.1, 0.0, 20.0, 20.0)), 4)
    0.4966
    """

    def coherence(f, xi, xj, mean_speed):
        return np.exp(-decay * f * np.abs(xi - xj) / mean_speed)

    coherence.decay = decay
    return coherence


@dataclass(frozen=True)
class TurbulenceParameters:
    """Turbulence description; defaults from :mod:`bridgesim.parameters` (graded there).

    Parameters
    ----------
    intensity_u : float
        Along-wind turbulence intensity I_u = sigma_u / U [-].
    intensity_ratio_v, intensity_ratio_w : float
        I_v / I_u and I_w / I_u [-].
    length_scale_u, length_scale_v, length_scale_w : float
        Integral length scales xL [m], positive.
    decay_u, decay_v, decay_w : float
        Davenport decay coefficients along the span [-].

    Raises
    ------
    TurbulenceError
        A negative or non-finite value, or a length scale that is not positive.
    """

    intensity_u: float = P.TURBULENCE_INTENSITY_U
    intensity_ratio_v: float = P.INTENSITY_RATIO_V
    intensity_ratio_w: float = P.INTENSITY_RATIO_W
    length_scale_u: float = P.LENGTH_SCALE_U_M
    length_scale_v: float = P.LENGTH_SCALE_V_M
    length_scale_w: float = P.LENGTH_SCALE_W_M
    decay_u: float = P.DAVENPORT_DECAY["u"]
    decay_v: float = P.DAVENPORT_DECAY["v"]
    decay_w: float = P.DAVENPORT_DECAY["w"]

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if not np.isfinite(value) or value < 0:
                raise TurbulenceError(f"{name} must be finite and non-negative, got {value}")
        for name in ("length_scale_u", "length_scale_v", "length_scale_w"):
            if getattr(self, name) <= 0:
                raise TurbulenceError(f"{name} must be positive")

    def sigma(self, component: str, mean_speed: float) -> float:
        """Standard deviation of ``component`` at mean speed ``mean_speed`` [m/s]."""
        ratio = {"u": 1.0, "v": self.intensity_ratio_v, "w": self.intensity_ratio_w}[component]
        return self.intensity_u * ratio * mean_speed

    def length_scale(self, component: str) -> float:
        """Integral length scale of ``component`` [m]."""
        return getattr(self, f"length_scale_{component}")

    def decay(self, component: str) -> float:
        """Davenport decay coefficient of ``component`` [-]."""
        return getattr(self, f"decay_{component}")

    def spectrum(self, component: str, f, mean_speed: float):
        """von Karman spectrum of ``component`` at frequencies ``f`` [Hz]: S [m^2/s^2/Hz]."""
        return von_karman(component, f, self.sigma(component, mean_speed), self.length_scale(component), mean_speed)


@dataclass
class WindField:
    """Turbulence records at points along the deck.

    Attributes
    ----------
    x : ndarray
        Positions of the points along the deck [m].
    dt : float
        Time step of the records [s].
    mean_speed : float
        Mean wind speed U [m/s].
    u, v, w : ndarray
        Along-wind, along-span, vertical turbulence, (points, samples) each [m/s];
        periodic with the record length. A component not generated is zeros.
    """

    x: np.ndarray
    dt: float
    mean_speed: float
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """Sample times [s], starting at 0."""
        return self.dt * np.arange(self.u.shape[1])

    def component(self, name: str) -> np.ndarray:
        """The records of component ``name`` ("u", "v" or "w") [m/s]."""
        return getattr(self, name)


def _frequencies(n_samples: int, dt: float):
    if n_samples < 4 or n_samples % 2:
        raise TurbulenceError(f"the record needs an even number of samples >= 4, got {n_samples}")
    df = 1.0 / (n_samples * dt)
    return df * np.arange(1, n_samples // 2), df  # 0 and Nyquist carry no energy


def _ar1_coefficients(f, x_sorted, decay, mean_speed):
    """Fourier coefficients' mixing weights: rho_i(f) for i >= 1, (Np-1, Nf)."""
    gaps = np.diff(x_sorted)
    return np.exp(-decay * f[None, :] * gaps[:, None] / mean_speed)


def _records_ar1(x_sorted, f, df, spectrum, phases, decay, mean_speed, n_samples):
    amplitude = np.sqrt(2 * spectrum * df)  # (Nf,), equal at every point (uniform U)
    rho = _ar1_coefficients(f, x_sorted, decay, mean_speed)
    # the coefficients are built in place in the spectrum the inverse FFT reads (columns
    # 1 .. N/2-1; 0 and Nyquist stay zero), so a record costs one complex array, not three
    spec = _spectrum_array(x_sorted.size, n_samples)
    coef = spec[:, 1 : n_samples // 2]
    # a block of rows at a time: the temporaries are a block's, not the record's (two
    # complex and two real arrays of the record's size were the synthesis' peak); each
    # block is computed contiguous, as the ufunc's fast path sees it
    for lo in range(0, x_sorted.size, _ROWS_PER_BLOCK):
        hi = lo + _ROWS_PER_BLOCK
        coef[lo:hi] = np.exp(1j * phases[lo:hi])
        if hi > 1:
            r = rho[max(lo, 1) - 1 : hi - 1]
            coef[max(lo, 1) : hi] *= np.sqrt(1 - r * r)
    for i in range(1, x_sorted.size):  # the recursion runs along the points
        coef[i] += rho[i - 1] * coef[i - 1]
    coef *= amplitude
    return _to_time(spec, n_samples)


#: rows (points) of the synthesis' element-wise steps taken at once [-]
_ROWS_PER_BLOCK = 32


def _spectrum_array(n_rows: int, n_samples: int) -> np.ndarray:
    """Zeroed complex one-sided spectra of ``n_rows`` records of ``n_samples``."""
    return np.zeros((n_rows, n_samples // 2 + 1), dtype=complex)


def _to_time(spec, n_samples):
    """u(t_n) = Re sum_k c_k exp(2 pi i k n / N), k = 1..N/2-1, by one inverse real FFT per
    row of the one-sided spectra ``spec`` (all rows in one call: few interpreter round trips
    while SUMO may hold the lock), scaled in place."""
    out = np.fft.irfft(spec, n=n_samples, axis=1)
    out *= n_samples / 2
    return out


def _records_cholesky(x_sorted, f, df, spectra_fn, phases, coherence, mean_speed, n_samples, chunk=256):
    n_pts = x_sorted.size
    spec = _spectrum_array(n_pts, n_samples)
    coef = spec[:, 1 : n_samples // 2]
    xi = np.exp(1j * phases)
    for start in range(0, f.size, chunk):
        fs = f[start : start + chunk]
        gamma = coherence(fs[:, None, None], x_sorted[None, :, None], x_sorted[None, None, :], mean_speed)
        gamma = np.broadcast_to(gamma, (fs.size, n_pts, n_pts))
        s_point = np.broadcast_to(spectra_fn(fs), (fs.size,))
        cross = gamma * s_point[:, None, None]
        try:
            factor = np.linalg.cholesky(cross)
        except np.linalg.LinAlgError:
            for k in range(fs.size):
                try:
                    np.linalg.cholesky(cross[k])
                except np.linalg.LinAlgError:
                    eig = np.linalg.eigvalsh(gamma[k]).min()
                    raise TurbulenceError(
                        f"the coherence matrix at f = {fs[k]:.5g} Hz is not positive definite (smallest "
                        f"eigenvalue {eig:.3g}): the coherence function is not a valid correlation for these "
                        "points (coincident points, or a function that is not positive definite)"
                    ) from None
            raise
        coef[:, start : start + chunk] = np.sqrt(2 * df) * np.einsum("kij,jk->ik", factor, xi[:, start : start + chunk])
    return _to_time(spec, n_samples)


def generate(
    x,
    mean_speed: float,
    duration_s: float,
    dt: float,
    rng: np.random.Generator,
    params: TurbulenceParameters | None = None,
    method: str = "ar1",
    coherence: dict | None = None,
    components=COMPONENTS,
) -> WindField:
    """u, v, w records at deck points ``x`` for a mean wind ``mean_speed``.

    Spectral representation (Shinozuka & Deodatis 1991); see the module docstring.

    Parameters
    ----------
    x : array_like
        Points along the deck [m], any order, unequal spacing allowed.
    mean_speed : float
        Mean wind speed U [m/s], positive.
    duration_s, dt : float
        Record length and time step [s]; ``duration_s / dt`` samples (even, >= 4).
    rng : numpy.random.Generator
        Source of the random phases (one (points, frequencies) array per component,
        drawn in the order u, v, w over the points sorted by x, whether or not the
        component is generated).
    params : TurbulenceParameters, optional
        Intensities, length scales, decay coefficients; default the study's.
    method : {"ar1", "cholesky"}
        Closed-form AR(1) factor (Davenport coherence only) or a general Cholesky factor.
    coherence : dict, optional
        {component: f(f, x_i, x_j, U)} overriding Davenport (forces the Cholesky path for
        those components).
    components : iterable of str
        Components to generate; the others are returned as zeros.

    Returns
    -------
    WindField
        Records [m/s] at ``x`` in the order given.

    Raises
    ------
    TurbulenceError
        Bad inputs, or a coherence matrix that is not positive definite (frequency named).
    """
    params = params or TurbulenceParameters()
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 1 or not np.all(np.isfinite(x)):
        raise TurbulenceError("x must be a non-empty 1-D array of finite positions")
    if not (mean_speed > 0 and np.isfinite(mean_speed)):
        raise TurbulenceError(f"mean wind speed must be positive, got {mean_speed}")
    if method not in ("ar1", "cholesky"):
        raise TurbulenceError(f"unknown method {method!r} (ar1 or cholesky)")
    n_samples = int(round(duration_s / dt))
    f, df = _frequencies(n_samples, dt)
    order = np.argsort(x, kind="stable")
    x_sorted = x[order]
    coherence = coherence or {}
    out = {}
    identity = bool(np.array_equal(order, np.arange(x.size)))
    for comp in COMPONENTS:
        if comp not in components:
            for _ in range(x.size):  # its phases still drawn (the stream), a row at a time: no array of them
                rng.uniform(0.0, 2 * np.pi, size=f.size)
            out[comp] = np.zeros((x.size, n_samples))
            continue
        phases = rng.uniform(0.0, 2 * np.pi, size=(x.size, f.size))
        spectrum = params.spectrum(comp, f, mean_speed)
        if comp in coherence or method == "cholesky":
            coh = coherence.get(comp, davenport(params.decay(comp)))
            rec = _records_cholesky(
                x_sorted,
                f,
                df,
                lambda fs: params.spectrum(comp, fs, mean_speed),  # noqa: B023 (used in this call only)
                phases,
                coh,
                mean_speed,
                n_samples,
            )
        else:
            rec = _records_ar1(x_sorted, f, df, spectrum, phases, params.decay(comp), mean_speed, n_samples)
        del phases
        if identity:  # points given in order (the deck's wind points): no reordered copy
            out[comp] = rec
        else:
            unsorted = np.empty_like(rec)
            unsorted[order] = rec
            out[comp] = unsorted
    return WindField(x=x, dt=dt, mean_speed=float(mean_speed), **out)


def target_variance(
    params: TurbulenceParameters, component: str, mean_speed: float, n_samples: int, dt: float
) -> float:
    """Variance the discrete representation carries: sum of S(f_k) df over its frequencies.

    Parameters
    ----------
    params : TurbulenceParameters
    component : {"u", "v", "w"}
    mean_speed : float
        Mean wind speed [m/s].
    n_samples : int
        Samples of the record (even).
    dt : float
        Time step [s].

    Returns
    -------
    float
        Variance [m^2/s^2].
    """
    f, df = _frequencies(n_samples, dt)
    return float(np.sum(params.spectrum(component, f, mean_speed)) * df)
