"""Aerodynamic admittance of the deck's buffeting forces, as a filter the time domain steps.

The frequency-domain solver applies Liepmann's approximation of the Sears function's
modulus squared, |chi(K)|^2 = 1 / (1 + pi K) with K = B omega / U
(:func:`bridgesim.bridge.flutter_derivatives.liepmann_admittance`, there in the half-chord
reduced frequency k = K / 2), one real number per frequency. A time-domain solver needs a
causal filter instead: a rational function of iK, realised by first-order states,

    chi(iK) = a_0 + sum_p a_p d_p / (d_p + iK),   a_0 + sum_p a_p = 1,

so that chi(0) = 1 (a steady gust acts quasi-steadily). Each term is a state y_p with
y_p' = (d_p U / B)(a_p x - y_p) on the input x, the output a_0 x + sum_p y_p
(state space, no convolution over the record). The gains and reduced poles are fitted
to Liepmann's modulus over a band of reduced frequencies (:func:`fit_liepmann`); the fit's
largest error in |chi|^2 over the band is reported with it.

Because chi depends on the reduced frequency only, not on the position along the deck,
the filter commutes with the projection onto the modes: the time domain filters each
mode's buffeting load of lift and moment rather than the turbulence at every wind point
(bridgesim.solver.kernel, ``Wind.unsteady``).

References: Sears 1941, *J. Aeronaut. Sci.* 8, 104-108 (the function); Liepmann 1952,
*J. Aeronaut. Sci.* 19, 793-800 (its approximation); the rational form of gust admittance
in the time domain: Chen & Kareem 2002, *J. Eng. Mech.* 128, 1193-1203.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

__all__ = ["AdmittanceFit", "AdmittanceError", "fit_liepmann", "liepmann_modulus_squared", "LIEPMANN_BAND"]

#: reduced frequencies K = B omega / U over which the time domain's filter is fitted to
#: Liepmann's admittance: from K = 0.01 (a 0.005 Hz gust at 30 m/s on the 31 m deck,
#: below every mode) to K = 20 (1 Hz at 10 m/s, above the deck's modes at the winds the
#: buffeting is studied at); outside, the filter's error is not bounded by the fit
LIEPMANN_BAND = (0.01, 20.0)


class AdmittanceError(ValueError):
    """An admittance that cannot be formed; the message names why."""


def liepmann_modulus_squared(K) -> np.ndarray:
    """Liepmann's |chi|^2 = 1 / (1 + pi K) at reduced frequencies K = B omega / U [-]."""
    return 1.0 / (1.0 + np.pi * np.asarray(K, dtype=float))


@dataclass(frozen=True)
class AdmittanceFit:
    """A rational admittance chi(iK) = a_0 + sum_p a_p d_p / (d_p + iK) (module docstring).

    Attributes
    ----------
    direct : float
        a_0, the part passed through unfiltered [-].
    gains : ndarray
        (n,) a_p [-]; a_0 + sum a_p = 1.
    poles : ndarray
        (n,) reduced poles d_p > 0 [-]: the state's rate is d_p U / B [1/s].
    error : float
        The largest relative error of |chi|^2 against Liepmann's over ``band`` [-].
    band : tuple of float
        The reduced frequencies fitted.
    """

    direct: float
    gains: np.ndarray
    poles: np.ndarray
    error: float
    band: tuple

    def response(self, K) -> np.ndarray:
        """chi(iK) (complex) at reduced frequencies K [-]."""
        s = 1j * np.atleast_1d(np.asarray(K, dtype=float))[:, None]
        return self.direct + (self.gains * self.poles / (self.poles + s)).sum(axis=1)

    def rates(self, U: float, B: float) -> np.ndarray:
        """The states' rates d_p U / B [1/s] at mean wind U [m/s] on a deck of width B [m]."""
        return self.poles * (float(U) / float(B))


@functools.lru_cache(maxsize=8)
def fit_liepmann(n_poles: int = 3, band: tuple = LIEPMANN_BAND) -> AdmittanceFit:
    """Fit the rational admittance to Liepmann's modulus squared over ``band``.

    The gains and the logarithms of the poles are the unknowns of a least-squares fit of
    log |chi|^2 on 400 log-spaced reduced frequencies (scipy.optimize.least_squares; the
    logarithm weighs the small values of the high frequencies as much as the large ones),
    with a_0 = 1 - sum a_p so that chi(0) = 1 exactly; starting from poles spread over
    the band and equal gains. A fit whose filter would not be stable (a pole not positive)
    or whose error exceeds 5 % is refused.

    Parameters
    ----------
    n_poles : int
        Filter states (1-6).
    band : tuple of float
        (K_lo, K_hi), 0 < K_lo < K_hi [-].

    Returns
    -------
    AdmittanceFit
    """
    from scipy.optimize import least_squares

    if not 1 <= int(n_poles) <= 6:
        raise AdmittanceError(f"n_poles = {n_poles}: allowed 1-6")
    lo, hi = (float(v) for v in band)
    if not 0.0 < lo < hi:
        raise AdmittanceError(f"band {band}: give 0 < K_lo < K_hi")
    K = np.geomspace(lo, hi, 400)
    target = np.log(liepmann_modulus_squared(K))
    n = int(n_poles)

    def unpack(x):
        gains, poles = x[:n], np.exp(x[n:])
        return 1.0 - gains.sum(), gains, poles

    def residual(x):
        direct, gains, poles = unpack(x)
        chi = direct + (gains * poles / (poles + 1j * K[:, None])).sum(axis=1)
        return np.log(np.abs(chi) ** 2 + 1e-300) - target

    start = np.concatenate([np.full(n, 1.0 / (n + 1)), np.log(np.geomspace(lo * 10, hi / 2, n))])
    sol = least_squares(residual, start, method="lm", xtol=1e-12, ftol=1e-12)
    direct, gains, poles = unpack(sol.x)
    order = np.argsort(poles)
    fit = AdmittanceFit(direct=float(direct), gains=gains[order], poles=poles[order], error=0.0, band=(lo, hi))
    error = float(np.max(np.abs(np.abs(fit.response(K)) ** 2 / liepmann_modulus_squared(K) - 1.0)))
    if not np.all(poles > 0) or not np.isfinite(error) or error > 0.05:
        raise AdmittanceError(f"the {n}-state fit to Liepmann's admittance over K {band} is off by {error:.3g}")
    return AdmittanceFit(direct=fit.direct, gains=fit.gains, poles=fit.poles, error=error, band=(lo, hi))
