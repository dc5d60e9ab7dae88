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

from .. import parameters as P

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

    def point_record(self, component: str, k: int) -> np.ndarray:
        """Component ``component`` at point ``k`` over the whole record [m/s] (as
        :meth:`SegmentedWind.point_record`)."""
        return self.component(component)[k]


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
        r = rho[max(lo, 1) - 1 : hi - 1]  # point 0 has no mixing weight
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


# ---------------------------------------------------------------------------------------
# Segmented records: memory bounded by the segment, not by the duration
# ---------------------------------------------------------------------------------------
def _release_freed_memory() -> None:
    """Hand the C heap's free pages back to the system: glibc's ``malloc_trim(0)``; a no-op
    where the C library has none.

    glibc serves a block above its mmap threshold by its own mapping, returned when freed,
    but raises the threshold to the size of each such block freed (up to 32 MB). A
    segment's arrays (537 points x 7,204 samples: 31 MB each) then come from the heap, and
    the pages freed between live blocks stay resident: measured, a W run's resident size
    rose 30 MB a segment (485 -> 515 -> 545 MB). ``malloc_trim`` (glibc >= 2.8) releases
    free pages inside the heap as well (man 3 malloc_trim; Dask's worker documentation
    gives the same remedy for memory not released to the system)."""
    global _MALLOC_TRIM
    if _MALLOC_TRIM is None:
        import ctypes
        import ctypes.util

        try:
            _MALLOC_TRIM = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _MALLOC_TRIM = False
    if _MALLOC_TRIM:
        _MALLOC_TRIM(0)


_MALLOC_TRIM = None


def window_margin(step_s: float, dt: float) -> int:
    """Samples consecutive windows of a segmented record share so that one step of
    ``step_s`` [s] (the traffic step, over which the kernel reads the wind) always lies
    inside one window: the step's samples and the one after, with a sample to spare for
    round-off [-]."""
    return int(np.ceil(step_s / dt - 1e-9)) + 2


@dataclass
class WindWindow:
    """Samples ``first .. first + length - 1`` of a segmented record.

    Attributes
    ----------
    first : int
        Index of the window's first sample in the whole record [-].
    length : int
        Samples of the window [-]: the first ``length`` columns of each array.
    u, v, w : ndarray
        (points, columns >= length) [m/s], C-contiguous (the segment's own arrays, so
        that the compiled step sees the layout of a whole record and needs no second
        specialisation); columns from ``length`` on are not the record's. A component not
        generated is zeros.
    """

    first: int
    length: int
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray

    def component(self, name: str) -> np.ndarray:
        return getattr(self, name)


@dataclass
class SegmentedWind:
    """Turbulence generated segment by segment and handed out in windows.

    The whole-record synthesis (:func:`generate`) holds every sample of every point, so its
    memory grows with the duration (537 points x 3 components x 10 Hz: 0.13 MB per
    simulated second, and the synthesis' spectra beside it). Here the record is joined from
    independent records of :func:`generate` (segments ``s_j`` of ``L >= B + m + O``
    samples, ``L`` even, each with its own phases drawn from the stream after the previous
    segment's), each faded into the next over ``O`` samples:

    .. math::

        r(n) = s_(j-1)(n - (j-1)B),                                jB <= n < jB + m
        r(n) = cos(theta) s_(j-1)(n - (j-1)B) + sin(theta) s_j(n - jB),
                                                                   jB + m <= n < jB + m + O
        r(n) = s_j(n - jB),                                        jB + m + O <= n < (j+1)B

    with ``theta = pi/2 (n - jB - m)/O``; segment 0 is taken as it is up to ``B + m``.
    The fade keeps, at every sample, the variance and the cross-covariance of any two
    points (the equal-time coherence) of the segments exactly, because
    ``cos^2 + sin^2 = 1`` and the segments are independent; the correlation of two samples
    ``tau`` apart inside a fade is ``R(tau) cos(pi tau / 2O)``, and it is zero between two
    segments' own parts (a crossfade of independent stationary records, weights of
    constant power). The lowest frequency a segment represents is ``1/(L dt)``, as a whole
    record of that length would.

    Window j holds samples ``[jB, (j+1)B + m]``: consecutive windows share ``m + 1``
    samples, so a traffic step of at most ``m`` samples never straddles two. A window is
    its segment's own array, faded in place: besides it the generator keeps only the
    segment's last ``m + O`` samples for the next fade, so a consumer that drops a window
    before asking for the next (bridgesim.solver.coupling does) holds one segment at a time,
    whatever the duration.

    Parameters
    ----------
    x : ndarray
        Points along the deck [m].
    mean_speed : float
        Mean wind speed U [m/s].
    n_samples : int
        Samples of the whole record [-].
    dt : float
        Time step [s].
    rng_factory : callable
        Returns a fresh ``numpy.random.Generator`` on the record's stream; called once per
        pass over the record, so every pass gives the same numbers.
    segment_samples, overlap_samples : int
        ``B`` and ``O`` [-]; ``O >= 1``, ``O + margin <= B``.
    margin : int
        ``m``, samples shared by consecutive windows [-], at least 1
        (:func:`window_margin` of the traffic step).
    params, method, coherence, components
        As :func:`generate`.
    """

    x: np.ndarray
    mean_speed: float
    n_samples: int
    dt: float
    rng_factory: Callable[[], np.random.Generator]
    segment_samples: int
    overlap_samples: int
    margin: int = 3
    params: TurbulenceParameters | None = None
    method: str = "ar1"
    coherence: dict | None = None
    components: tuple = COMPONENTS

    def __post_init__(self):
        B, O, m = self.segment_samples, self.overlap_samples, self.margin
        if O < 1 or m < 1 or O + m > B:
            raise TurbulenceError(
                f"segments of {B} samples with fades of {O} and windows sharing {m}: need O >= 1, "
                "margin >= 1 and O + margin <= B"
            )
        self.x = np.asarray(self.x, dtype=float)
        self.components = tuple(self.components)

    @property
    def segment_length(self) -> int:
        """Samples L of each segment's synthesis: B + m + O, made even [-]."""
        n = self.segment_samples + self.margin + self.overlap_samples
        return n + n % 2

    @property
    def n_windows(self) -> int:
        """Windows covering samples 0 .. n_samples - 1."""
        return max(1, -(-(self.n_samples - 1 - self.margin) // self.segment_samples))

    def fade(self) -> tuple[np.ndarray, np.ndarray]:
        """cos(theta) and sin(theta) over a fade's ``O`` samples."""
        theta = 0.5 * np.pi * np.arange(self.overlap_samples) / self.overlap_samples
        return np.cos(theta), np.sin(theta)

    def windows(self):
        """The windows in order (a generator: each segment is drawn when its window is
        asked for).

        Yields
        ------
        WindWindow
        """
        B, O, m = self.segment_samples, self.overlap_samples, self.margin
        rng = self.rng_factory()
        cos_w, sin_w = self.fade()
        tails = None  # the previous segment's samples B .. B + m + O - 1, per component
        for j in range(self.n_windows):
            seg = generate(
                self.x,
                self.mean_speed,
                self.segment_length * self.dt,
                self.dt,
                rng,
                self.params,
                method=self.method,
                coherence=self.coherence,
                components=self.components,
            )
            length = min(B + m, self.n_samples - 1 - j * B) + 1
            out, new_tails = {}, {}
            for comp in COMPONENTS:
                s = seg.component(comp)
                if j > 0:  # in place: the window is the segment's array
                    prev = tails[comp]
                    s[:, :m] = prev[:, :m]  # the previous segment goes on
                    fade = s[:, m : m + O]
                    fade *= sin_w
                    fade += cos_w * prev[:, m:]
                    del fade  # a view: it would hold the segment past its window
                new_tails[comp] = s[:, B : B + m + O].copy()
                out[comp] = s
            del seg, s
            tails = new_tails
            _release_freed_memory()  # the synthesis' work arrays, and the window let go before
            yield WindWindow(first=j * B, length=length, **out)
            del out  # held by the consumer only, who may drop it before the next segment

    def record(self) -> WindField:
        """The whole record, joined from the windows (for tests and small records: it
        holds every sample)."""
        out = {comp: np.empty((self.x.size, self.n_samples)) for comp in COMPONENTS}
        for win in self.windows():
            for comp in COMPONENTS:
                out[comp][:, win.first : win.first + win.length] = win.component(comp)[:, : win.length]
        return WindField(x=self.x, dt=self.dt, mean_speed=float(self.mean_speed), **out)

    def point_record(self, component: str, k: int) -> np.ndarray:
        """Component ``component`` at point ``k`` over the whole record [m/s] (one pass
        over the segments; holds one point's samples)."""
        out = np.empty(self.n_samples)
        for win in self.windows():
            out[win.first : win.first + win.length] = win.component(component)[k, : win.length]
        return out
