"""Unsteady deck forces in the time domain: self-excited forces with aerodynamic lag states,
buffeting through the admittance filter (``aero.model = "unsteady"``).

The frequency domain writes the self-excited modal forces at circular frequency omega as
Q_se = H(K) q with K = B omega / U and (:mod:`bridgesim.bridge.flutter`)

    H(K) = 1/2 rho U^2 sum_pairs F_pair(K) S_pair,   S_pair = B^(n) I_(force shape, motion shape),

F_pair(K) = K^2 (stiffness + i damping derivative) and n the count of moment and twist in
the pair. Roger's rational approximation of every F_pair with common lags d_l
(:func:`bridgesim.bridge.flutter_derivatives.rational_fit`),
F(K) ~ a_0 + a_1 (iK) + a_2 (iK)^2 + sum_l a_(l+3) iK / (iK + d_l), turns iK into
(B / U) d/dt and gives the time-domain forces

    Q_se = K_se (q - q_ref) + C_se q' + M_se q'' + sum_l R_l r_l,
    r_l' = q' - beta_l r_l,   beta_l = d_l U / B,

    K_se = q_bar A_0,  C_se = q_bar (B / U) A_1,  M_se = q_bar (B / U)^2 A_2,  R_l = q_bar A_(l+3),
    A_i = sum_pairs a_(pair, i) S_pair,   q_bar = 1/2 rho U^2,

one lag state per lag and mode (Roger 1977, AGARD CP-228; for bridges Chen, Matsumoto &
Kareem 2000, *J. Eng. Mech.* 126, 17-26). The lag states start at zero: the deck at rest
in its mean state has no motion history. The buffeting forces are the linearised
quasi-steady ones about the mean state (:func:`bridgesim.bridge.buffeting.section_matrices`):
Q_b = G_direct [u; w] + chi * (G_filtered [u; w]), the drag's projection passed as it is
and the lift's and moment's through the admittance filter chi
(:mod:`bridgesim.bridge.admittance`); without admittance every force is passed directly.
With the mean loads Omega^2 q_ref (the still deck's in the mean wind, balanced by the
structure at the mean state q_ref) the deck's forces are linear in the turbulence and the
motion: the frequency domain's model (:func:`bridgesim.bridge.buffeting.buffeting_response`
with the same derivatives and admittance), which the time domain is verified against
(tests/test_unsteady.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import parameters as P
from .admittance import AdmittanceFit, fit_liepmann
from .flutter import _SHAPE, point_integrals
from .flutter_derivatives import PAIRS, DerivativesError, RationalFit, rational_fit

__all__ = [
    "TimeDomainAero",
    "UnsteadyError",
    "UnsteadySetup",
    "modal_rational_matrices",
    "reduced_band",
    "time_domain_aero",
]


class UnsteadyError(ValueError):
    """An unsteady deck model that cannot be formed; the message names why."""


@dataclass(frozen=True)
class UnsteadySetup:
    """What a run's unsteady deck model is made of (the scenario's ``[aero]`` keys).

    Attributes
    ----------
    derivatives : FlutterDerivatives
    admittance : str
        "none" or "liepmann".
    n_lags, n_admittance_states : int
        Lags of the rational fit; states of the admittance filter.
    """

    derivatives: object
    admittance: str = "none"
    n_lags: int = P.UNSTEADY_RATIONAL_LAGS
    n_admittance_states: int = P.UNSTEADY_ADMITTANCE_STATES


@dataclass(frozen=True)
class TimeDomainAero:
    """The unsteady deck forces' modal form at one mean wind speed (module docstring).

    Attributes
    ----------
    K_se, C_se, M_se : ndarray
        (modes, modes) self-excited stiffness [1/s^2], damping [1/s] and mass [-] per unit
        modal mass (Q += K_se (q - q_ref) + C_se q' + M_se q'').
    R_lag : ndarray
        (lags, modes, modes) the lag states' loads [1/s^2].
    lag_rate : ndarray
        (lags,) beta_l [1/s].
    G_direct, G_filtered : ndarray
        (2, modes, points) the buffeting loads per unit u and w at the wind points, passed
        directly and through the admittance [N/sqrt(kg) per m/s].
    admittance_direct : float
        The admittance's unfiltered part a_0 [-] (1 without admittance).
    admittance_gain, admittance_rate : ndarray
        (filter states,) a_p [-] and d_p U / B [1/s].
    rational : RationalFit
        The derivatives' fit (its error per pair).
    admittance : AdmittanceFit or None
        The admittance's fit (None: no admittance).
    """

    K_se: np.ndarray
    C_se: np.ndarray
    M_se: np.ndarray
    R_lag: np.ndarray
    lag_rate: np.ndarray
    G_direct: np.ndarray
    G_filtered: np.ndarray
    admittance_direct: float
    admittance_gain: np.ndarray
    admittance_rate: np.ndarray
    rational: RationalFit
    admittance: AdmittanceFit | None

    @property
    def rational_error(self) -> float:
        """The derivatives' fit's largest relative error over its pairs [-]."""
        return float(max(self.rational.error.values()))


def reduced_band(omega, U: float, B: float) -> np.ndarray:
    """Reduced frequencies to fit a set's rational form at for a bridge at mean wind U:
    from half the slowest mode's K = B omega / U to twice the fastest's (the modes' own
    frequencies and the aeroelastic shifts around them), 60 points spaced geometrically.
    A tabulated set is held at its lowest reduced velocity's values above its range, as
    in the frequency domain (:meth:`FlutterDerivatives.at` with ``hold_below``)."""
    omega = np.asarray(omega, dtype=float)
    return np.geomspace(0.5 * B * omega.min() / U, 2.0 * B * omega.max() / U, 60)


def modal_rational_matrices(integrals: dict, fit: RationalFit, B: float) -> np.ndarray:
    """A_i = sum_pairs a_(pair, i) S_pair (module docstring): (3 + lags, modes, modes)."""
    n_terms = 3 + fit.lags.size
    nm = next(iter(integrals.values())).shape[0]
    out = np.zeros((n_terms, nm, nm))
    for force, motion in PAIRS:
        scale = B ** ((force == "M") + (motion == "alpha")) * integrals[_SHAPE[force] + _SHAPE[motion]]
        out += fit.coefficients[(force, motion)][:, None, None] * scale[None]
    return out


def time_domain_aero(
    shapes,
    weights,
    omega,
    U: float,
    derivatives,
    c0,
    c1,
    rho: float = P.AIR_DENSITY,
    B: float = P.DECK_WIDTH_M,
    offsets=P.REFERENCE_POINT_OFFSETS,
    admittance: str = "none",
    n_lags: int = P.UNSTEADY_RATIONAL_LAGS,
    n_admittance_states: int = P.UNSTEADY_ADMITTANCE_STATES,
) -> TimeDomainAero:
    """The unsteady deck forces' modal matrices at mean wind U.

    Parameters
    ----------
    shapes : tuple of ndarray
        (h, p, alpha) mode shapes at the wind points, each (points, modes).
    weights : ndarray
        The wind points' trapezoid weights [m].
    omega : ndarray
        The modes' circular frequencies [rad/s] (the band of the rational fit).
    U : float
        Mean wind speed [m/s].
    derivatives : FlutterDerivatives
    c0, c1 : array_like
        (C_D, C_L, C_M) and slopes [1/rad] at the mean state, (3,) or (points, 3): the
        buffeting forces' coefficients.
    rho, B : float
        Air density [kg/m^3], deck width [m].
    offsets : tuple of float
        Reference points of drag, lift and moment downstream of the shear centre [B].
    admittance : str
        "none" or "liepmann" (the lift's and moment's; :mod:`bridgesim.bridge.admittance`).
    n_lags, n_admittance_states : int
        Lags of the rational fit; states of the admittance filter.

    Returns
    -------
    TimeDomainAero

    Raises
    ------
    UnsteadyError
        A wind speed that is not positive, an unknown admittance, or a set the rational
        fit cannot take (a tabulated set is held above its range, not refused).
    """
    from .buffeting import section_matrices

    if not (np.isfinite(U) and U > 0):
        raise UnsteadyError(f"mean wind {U!r} m/s: the unsteady deck model needs a positive mean wind")
    if admittance not in ("none", "liepmann"):
        raise UnsteadyError(f"admittance {admittance!r}: use 'none' or 'liepmann'")
    h, p, a = (np.asarray(s, dtype=float) for s in shapes)
    w = np.asarray(weights, dtype=float)
    try:
        fit = rational_fit(derivatives, reduced_band(omega, U, B), n_lags=n_lags, hold_below=True)
    except DerivativesError as err:
        raise UnsteadyError(f"mean wind {U:g} m/s: {err}") from None
    A = modal_rational_matrices(point_integrals((h, p, a), w), fit, B)
    q_bar, r = 0.5 * rho * U * U, B / U
    c0 = np.broadcast_to(np.asarray(c0, dtype=float), (w.size, 3))
    c1 = np.broadcast_to(np.asarray(c1, dtype=float), (w.size, 3))
    _, buff, _, _ = section_matrices(U, rho, B, offsets, c0, c1)  # (points, 3, 2): rows D, L, M
    Phi = np.stack([p, h, a], axis=1)  # (points, 3, modes): rows p, h, alpha meet D, L, M
    rows = np.einsum("k,kim,kic->icmk", w, Phi, buff)  # (3, 2, modes, points)
    if admittance == "liepmann":
        adm = fit_liepmann(n_admittance_states)
        G_direct, G_filtered = rows[0], rows[1] + rows[2]
        direct, gain, rate = adm.direct, adm.gains, adm.rates(U, B)
    else:
        adm = None
        G_direct, G_filtered = rows.sum(axis=0), np.zeros_like(rows[0])
        direct, gain, rate = 1.0, np.zeros(0), np.zeros(0)
    return TimeDomainAero(
        K_se=q_bar * A[0],
        C_se=q_bar * r * A[1],
        M_se=q_bar * r * r * A[2],
        R_lag=q_bar * A[3:],
        lag_rate=fit.lags / r,
        G_direct=np.ascontiguousarray(G_direct),
        G_filtered=np.ascontiguousarray(G_filtered),
        admittance_direct=float(direct),
        admittance_gain=np.asarray(gain, dtype=float),
        admittance_rate=np.asarray(rate, dtype=float),
        rational=fit,
        admittance=adm,
    )
