"""Buffeting in the frequency domain: mean, spectra and RMS of the deck's response in seconds.

The linearised quasi-steady forces of :mod:`bridgesim.bridge.aero` at the wind points,

    f_k = f0 + B_k [u_k, w_k]^T + C_ae y_k' + K_ae y_k,   y_k = [p, h, alpha](x_k) = Phi_k q

(buffeting, aerodynamic damping and aerodynamic stiffness; Davenport 1962, Scanlan 1978;
in this form Strommen, *Theory of Bridge Aerodynamics*, 2nd ed., ch. 5-6), projected
onto the modes with the time domain's trapezoid weights w_k, give the modal equations

    q'' + (C_s - C_q) q' + (K_s - K_q) q = Q_b(t),
    C_q = sum_k w_k Phi_k^T C_ae Phi_k,   K_q = sum_k w_k Phi_k^T K_ae Phi_k,
    Q_b = sum_k w_k Phi_k^T B_k [u_k, w_k]^T,

with full modal coupling through C_q and K_q. Their steady response has the cross-
spectral matrix S_qq(f) = H S_QQ H^*, H(f) = (K_s - K_q - w^2 I + i w (C_s - C_q))^-1,
w = 2 pi f, and S_QQ = G_u (S_u R_u) G_u^T + G_w (S_w R_w) G_w^T from the same von
Karman spectra and Davenport coherence R(f)_kl = exp(-C f |x_k - x_l| / U) as the time
domain (u and w uncorrelated, as there). Because that coherence is the correlation of a
first-order Markov chain along the sorted points, G R G^T = (G L)(G L)^T with the closed-
form Cholesky factor L of :mod:`bridgesim.bridge.turbulence`, which costs O(Nm Nw) a frequency
instead of O(Nm Nw^2).

The mean is the static solve (K_s - K_q) q_mean = sum_k w_k Phi_k^T f0.

Uses: a quick design check (:func:`buffeting_response`, ``bridgesim buffeting``); the
oracle of the time-domain solver (tests/test_buffeting.py); the modal state a realisation
starts from (:func:`stationary_state`, ``solver.start = "stationary"``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import trapezoid as _trapezoid

from .. import parameters as P

__all__ = [
    "BuffetingError",
    "UnsteadyForces",
    "BuffetingResult",
    "aerodynamic_matrices",
    "aeroelastic_matrices",
    "section_jacobian",
    "buffeting_response",
    "frequency_grid",
    "grid_convergence",
    "modal_covariance",
    "section_matrices",
    "stationary_state",
]

#: the frequency grid of the stationary start's covariance (frequency_grid's arguments):
#: every modal variance within 0.7 % of a grid 8 times denser on the default bridge, at
#: 0.6 s a covariance on 135 wind points
START_GRID = {"n_log": 1000, "per_mode": 80}

#: the start's covariance uses at most this many wind points (10 m apart on this deck):
#: its cost grows with them, and a start state whose variance is a few per cent off (the
#: torsional RMS at 10 m spacing is 2-5 % above the converged one, bridgesim buffeting
#: --grid-study) decays within about a minute of the torsional modes' damping
START_MAX_WIND_POINTS = 269

#: elements of the (frequencies, modes, wind points) arrays formed at once (16 MB): the
#: start's covariance took 2.0 s with chunks of 160 MB and 0.6 s with these, measured on
#: this project's 2-core machine (docs/performance.md); the numbers are the same
SPECTRA_CHUNK_ELEMENTS = 2_000_000

#: lowest frequency of the stationary spectra [Hz] (below it the response is static and
#: its energy negligible: S(0) f_min)
F_MIN_HZ = 1.0e-4


@dataclass(frozen=True)
class UnsteadyForces:
    """The unsteady deck forces of the frequency-domain solver, beside the quasi-steady default.

    Attributes
    ----------
    derivatives : FlutterDerivatives, optional
        Self-excited forces from these flutter derivatives at each frequency
        (:mod:`bridgesim.bridge.flutter_derivatives`), in place of the quasi-steady
        damping and stiffness; None keeps the quasi-steady ones.
    admittance : str
        "none" (quasi-steady buffeting) or "liepmann": the lift's and moment's buffeting
        forces through Liepmann's approximation of the Sears function
        (:func:`bridgesim.bridge.flutter_derivatives.liepmann_admittance`), the drag's
        left quasi-steady (its admittance for a box is near 1 at these reduced
        frequencies, [A]).
    drag_admittance : str
        "none" (the drag quasi-steady, the default) or "liepmann": the drag through the
        same admittance, the other end of the band of that assumption (docs/flutter.md).
    """

    derivatives: object = None
    admittance: str = "none"
    drag_admittance: str = "none"

    def __post_init__(self):
        for name in ("admittance", "drag_admittance"):
            if getattr(self, name) not in ("none", "liepmann"):
                raise BuffetingError(f"{name} {getattr(self, name)!r}: use 'none' or 'liepmann'")


class BuffetingError(ValueError):
    """A wind speed at which the linearised deck has no stationary response."""


def _wind_points(model, n: int) -> np.ndarray:
    """The time domain's wind points: over the deck (0 .. DECK_LENGTH_M) when the model
    covers it, else over the model's own stations (a model of another structure)."""
    lo, hi = (0.0, P.DECK_LENGTH_M) if model.x[0] <= 0.0 and model.x[-1] >= P.DECK_LENGTH_M else model.x[[0, -1]]
    return np.linspace(lo, hi, int(n))


def _local_matrices(U: float, aero):
    """Per unit length at a point: buffeting (3x2, columns u, w), damping (3x3) and
    stiffness (3x3) of the linearised forces, rows (D, L, M), columns (p, h, alpha).

    From :func:`bridgesim.bridge.aero.linearised_forces`: with q = 1/2 rho U^2 and
    phi_i = (w - h' + m_i B alpha') / U,
    D = q B [C_D (1 + 2 (u - p')/U) + C_D' (alpha + phi_D) - C_L phi_L],
    L = q B [C_L (1 + 2 (u - p')/U) + C_L' (alpha + phi_L) + C_D phi_D],
    M = q B^2 [C_M (1 + 2 (u - p')/U) + C_M' (alpha + phi_M)].
    """
    pr = aero.params
    return section_matrices(U, pr.air_density, pr.width_m, pr.reference_offsets, aero.c0, aero.c1)


def section_matrices(U: float, rho: float, B: float, offsets, c0, c1):
    """The linearised section's mean force, buffeting, damping and stiffness per unit length
    about its own angle (:func:`_local_matrices`), for coefficients given point by point.

    Parameters
    ----------
    U : float
        Mean wind speed [m/s].
    rho, B : float
        Air density [kg/m^3] and deck width [m].
    offsets : tuple of float
        Reference points of drag, lift and moment downstream of the shear centre [deck widths].
    c0, c1 : array_like (..., 3)
        (C_D, C_L, C_M) [-] and their slopes [1/rad] at each point's angle.

    Returns
    -------
    (f0, buff, damp, stiff) : ndarrays (..., 3), (..., 3, 2), (..., 3, 3), (..., 3, 3)
        Rows (D, L, M); buffeting columns (u, w), damping and stiffness columns
        (p, h, alpha); the points' axes first.
    """
    m_d, m_l, m_m = offsets
    c0, c1 = np.asarray(c0, dtype=float), np.asarray(c1, dtype=float)
    cd, cl, cm = np.moveaxis(c0, -1, 0)
    dcd, dcl, dcm = np.moveaxis(c1, -1, 0)
    q = 0.5 * rho * U * U
    zero = np.zeros_like(cd)
    s = np.array([q * B, q * B, q * B * B])[:, None]  # row scale

    def rows(*entries):  # (..., 3, n) from rows of entries
        return np.stack([np.stack(np.broadcast_arrays(*r), axis=-1) for r in entries], axis=-2)

    buff = s * rows((2 * cd, dcd - cl), (2 * cl, dcl + cd), (2 * cm, dcm)) / U
    damp = (
        s
        * rows(
            (-2 * cd, -(dcd - cl), (dcd * m_d - cl * m_l) * B),
            (-2 * cl, -(dcl + cd), (dcl * m_l + cd * m_d) * B),
            (-2 * cm, -dcm, dcm * m_m * B),
        )
        / U
    )
    stiff = s * rows((zero, zero, dcd), (zero, zero, dcl), (zero, zero, dcm))
    f0 = s[:, 0] * np.stack([cd, cl, cm], axis=-1)
    return f0, buff, damp, stiff


def section_jacobian(U: float, aero, alpha) -> np.ndarray:
    """The derivatives of the deck's forces with respect to its motion, linearised about a
    still deck twisted by ``alpha`` in the mean wind, at each point: the deck-motion part of
    the multi-rate step (``solver.deck_aero_step = "multirate"``, bridgesim.solver.kernel).

    Parameters
    ----------
    U : float
        Mean wind speed [m/s].
    aero : DeckAerodynamics
        Coefficients and section data. A linearised one's forces are linear: its slopes at
        the static angle serve every twist (:func:`section_matrices`); the non-linear
        forces' derivatives are taken at each point's angle
        (:func:`bridgesim.bridge.aero.motion_jacobian`).
    alpha : ndarray
        The twist at each point [rad].

    Returns
    -------
    ndarray (points, 3, 4)
        Rows D, L, M; columns twist, lateral rate, vertical rate, twist rate
        (bridgesim.bridge.aero.J_ALPHA ...).
    """
    from .aero import J_ALPHA, J_ALPHA_DOT, J_H_DOT, J_P_DOT, motion_jacobian

    pr = aero.params
    alpha = np.ascontiguousarray(alpha, dtype=float)
    J = np.zeros((alpha.size, 3, 4))
    if aero.linearised:
        c0, c1 = np.broadcast_to(aero.c0, (alpha.size, 3)), np.broadcast_to(aero.c1, (alpha.size, 3))
        _, _, damp, stiff = section_matrices(U, pr.air_density, pr.width_m, pr.reference_offsets, c0, c1)
        J[:, :, J_ALPHA] = stiff[:, :, 2]
        J[:, :, J_P_DOT], J[:, :, J_H_DOT], J[:, :, J_ALPHA_DOT] = damp[:, :, 0], damp[:, :, 1], damp[:, :, 2]
        return J
    zero = np.zeros(alpha.size)
    t = aero.table
    motion_jacobian(
        float(U), zero, zero, alpha, pr.air_density, pr.width_m, *pr.reference_offsets, pr.static_angle_rad,
        t.alpha_rad, t.C_D, t.C_L, t.C_M, J,
    )  # fmt: skip
    return J


def aeroelastic_matrices(shapes, weights, jacobian):
    """Modal aerodynamic damping and stiffness from the sections' motion derivatives.

    Parameters
    ----------
    shapes : tuple of ndarray
        (h, p, alpha) mode shapes at the points, each (points, modes).
    weights : ndarray
        Trapezoid weights of the points [m].
    jacobian : ndarray (points, 3, 4)
        :func:`section_jacobian`'s.

    Returns
    -------
    (C_q, K_q) : ndarrays (modes, modes) [1/s], [1/s^2]
        Q = C_q q' + K_q q is the motion's part of the generalised forces, as in
        :func:`aerodynamic_matrices` (the modal equation q'' + (C_s - C_q) q' + (K_s - K_q) q = ...).
    """
    from .aero import J_ALPHA, J_ALPHA_DOT, J_H_DOT, J_P_DOT

    h, p, a = shapes
    Phi = np.stack([p, h, a], axis=1)  # (Nw, 3, Nm): rows p, h, alpha
    weighted = np.asarray(weights)[:, None, None] * Phi
    damp = jacobian[:, :, [J_P_DOT, J_H_DOT, J_ALPHA_DOT]]  # columns p', h', alpha'
    C_q = np.einsum("kim,kij,kjn->mn", weighted, damp, Phi)
    K_q = np.einsum("kim,ki,kn->mn", weighted, jacobian[:, :, J_ALPHA], a)
    return C_q, K_q


def aerodynamic_matrices(model, U: float, aero, x_wind):
    """Modal aerodynamic damping and stiffness, mean force and buffeting projections.

    Parameters
    ----------
    model : ModalModel
        Mass-normalised modes.
    U : float
        Mean wind speed [m/s].
    aero : DeckAerodynamics
        Coefficients and section data (its slopes at the static angle are used).
    x_wind : array_like
        Wind points [m] (the time domain's: ``numpy.linspace(0, L, turbulence.n_points)``).

    Returns
    -------
    dict
        ``C_q``, ``K_q`` (Nm, Nm) [1/s], [1/s^2]; ``Q_mean`` (Nm,); ``G_u``, ``G_w``
        (Nm, Nw): Q_b = G_u u + G_w w; ``weights`` (Nw,) [m].
    """
    from .aero import trapezoid_weights

    x = np.asarray(x_wind, dtype=float)
    w = trapezoid_weights(x)
    h, p, a = model.shapes(x)
    Phi = np.stack([p, h, a], axis=1)  # (Nw, 3, Nm): rows p, h, alpha
    f0, buff, damp, stiff = _local_matrices(U, aero)
    weighted = w[:, None, None] * Phi
    C_q = np.einsum("kim,ij,kjn->mn", weighted, damp, Phi)
    K_q = np.einsum("kim,ij,kjn->mn", weighted, stiff, Phi)
    Q_mean = np.einsum("kim,i->m", weighted, f0)
    G = np.einsum("kim,ic->cmk", weighted, buff)  # (2, Nm, Nw)
    return {"C_q": C_q, "K_q": K_q, "Q_mean": Q_mean, "G_u": G[0], "G_w": G[1], "weights": w, "shapes": (h, p, a)}


def _row_projections(model, U: float, aero, x_wind):
    """The buffeting projections of each force apart, (3, 2, Nm, Nw): rows D, L, M,
    columns u, w (their sum over rows is :func:`aerodynamic_matrices`' G_u, G_w): what an
    admittance per force needs."""
    from .aero import trapezoid_weights

    x = np.asarray(x_wind, dtype=float)
    w = trapezoid_weights(x)
    h, p, a = model.shapes(x)
    Phi = np.stack([p, h, a], axis=1)
    _, buff, _, _ = _local_matrices(U, aero)
    return np.einsum("k,kim,ic->icmk", w, Phi, buff)


def frequency_grid(model, f_lo: float = F_MIN_HZ, f_hi: float = 5.0, n_log: int = 3000, per_mode: int = 400):
    """Frequencies for the response integrals [Hz]: geometric from ``f_lo`` to ``f_hi``,
    with ``per_mode`` more points over +-25 half-power bandwidths (2 zeta f, at least
    1e-3 f) of every mode, where the lightly damped peaks need them."""
    parts = [np.geomspace(f_lo, f_hi, n_log)]
    for fj, zj in zip(model.f_hz, model.zeta):
        half = 25.0 * max(2.0 * zj * fj, 1e-3 * fj)
        lo, hi = max(fj - half, f_lo), min(fj + half, f_hi)
        if hi > lo:
            parts.append(np.linspace(lo, hi, per_mode))
    return np.unique(np.concatenate(parts))


def _coherent_projection(G, f, x, decay: float, U: float):
    """(G L) for every frequency: L the Cholesky factor of exp(-decay f |dx| / U) over the
    sorted points x (AR(1) along the line): shape (Nf, Nm, Nw).

    The recursion runs point by point, so it works on a (Nw, Nf, Nm) array whose slice per
    point is contiguous (the (Nf, Nm, Nw) layout's was strided by Nw: three times slower
    for the start's covariance), and hands back the (Nf, Nm, Nw) C-ordered array the
    products downstream expect; the numbers are the same element by element."""
    dx = np.diff(x)
    rho = np.exp(-decay * f[:, None] * dx[None, :] / U)  # (Nf, Nw-1)
    nf, (nm, nw) = f.size, G.shape
    G_by_point = np.ascontiguousarray(G.T)  # (Nw, Nm)
    rho_by_point = np.ascontiguousarray(rho.T)[:, :, None]  # (Nw-1, Nf, 1)
    A = np.empty((nw, nf, nm))
    A[-1] = G_by_point[-1]
    for k in range(nw - 2, -1, -1):  # A_k = G_k + rho_(k+1) A_(k+1)
        np.multiply(rho_by_point[k], A[k + 1], out=A[k])
        A[k] += G_by_point[k]
    scale = np.ones((nf, nw))
    scale[:, 1:] = np.sqrt(np.maximum(1.0 - rho**2, 0.0))
    return np.ascontiguousarray(A.transpose(1, 2, 0)) * scale[:, None, :]


@dataclass
class BuffetingResult:
    """The steady buffeting response (frequency domain) of a modal model.

    Attributes
    ----------
    U : float
        Mean wind speed [m/s].
    f : ndarray
        Frequencies [Hz] of the spectra.
    x : ndarray
        Output positions [m].
    mean : dict
        ``h``, ``p``, ``alpha`` -> (Nx,) mean response [m], [m], [rad].
    psd : dict
        ``h``, ``p``, ``alpha`` -> (Nf, Nx) one-sided auto-spectra [unit^2/Hz].
    rms : dict
        ``h``, ``p``, ``alpha`` -> (Nx,) standard deviation about the mean.
    q_mean : ndarray
        (Nm,) mean modal coordinates.
    cov_q, cov_qd, cov_q_qd : ndarray
        (Nm, Nm) covariances of q, q' and E[q q'^T].
    C_q, K_q : ndarray
        Modal aerodynamic damping and stiffness (Nm, Nm).
    """

    U: float
    f: np.ndarray
    x: np.ndarray
    mean: dict
    psd: dict
    rms: dict
    q_mean: np.ndarray
    cov_q: np.ndarray
    cov_qd: np.ndarray
    cov_q_qd: np.ndarray
    C_q: np.ndarray
    K_q: np.ndarray
    modal_psd: np.ndarray = field(repr=False, default=None)

    def rms_relative_error(self, component: str, record_s: float) -> np.ndarray:
        """Standard error of an RMS estimated from one Gaussian record of ``record_s`` s,
        relative to the RMS: SE(s)/s = sqrt(int S^2 df / T) / (2 s^2), from
        Var(s^2) = (1/T) int_0^inf S(f)^2 df for T much longer than the correlation time
        (Bendat & Piersol, *Random Data*, 4th ed., sec. 8.2)."""
        S = self.psd[component]
        var = self.rms[component] ** 2
        return np.sqrt(_trapezoid(S * S, self.f, axis=0) / record_s) / (2.0 * var)


def _spectra(model, U, turbulence, aero, x_wind, f, unsteady=None):
    """Modal matrices and the modal response cross-spectra (Nf, Nm, Nm) on ``f``."""
    if unsteady is not None:
        return _unsteady_spectra(model, U, turbulence, aero, x_wind, f, unsteady)
    mats = aerodynamic_matrices(model, U, aero, x_wind)
    x = np.asarray(x_wind, dtype=float)
    omega = model.omega
    nm = model.n_modes
    C = np.diag(2.0 * model.zeta * omega) - mats["C_q"]
    K = np.diag(omega**2) - mats["K_q"]
    A = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-K, -C]])
    growth = float(np.max(np.linalg.eigvals(A).real))
    if growth >= 0.0:
        raise BuffetingError(
            f"mean wind {U:g} m/s: the linearised deck is unstable there (an aeroelastic mode grows at "
            f"{growth:.3g} 1/s: flutter or divergence), so it has no stationary buffeting response; give a lower "
            'wind speed (or, for a time-domain run, solver.start = "static")'
        )
    S_qq = np.empty((f.size, nm, nm), dtype=complex)
    # frequencies in chunks of SPECTRA_CHUNK_ELEMENTS (Nf, Nm, Nw) elements: the results do
    # not depend on the chunk (each frequency is computed on its own), the time does
    step = max(16, int(SPECTRA_CHUNK_ELEMENTS // (nm * x.size)))
    for lo in range(0, f.size, step):
        fc = f[lo : lo + step]
        S_QQ = np.zeros((fc.size, nm, nm))
        for comp, G in (("u", mats["G_u"]), ("w", mats["G_w"])):
            spectrum = turbulence.spectrum(comp, fc, U)
            if not np.any(spectrum > 0):
                continue
            GL = _coherent_projection(G, fc, x, turbulence.decay(comp), U)
            S_QQ += spectrum[:, None, None] * (GL @ np.swapaxes(GL, 1, 2))
        w = 2.0 * np.pi * fc
        Z = K[None] - (w**2)[:, None, None] * np.eye(nm)[None] + 1j * w[:, None, None] * C[None]
        H = np.linalg.inv(Z)
        S_qq[lo : lo + fc.size] = H @ S_QQ @ np.conj(np.swapaxes(H, 1, 2))
    q_mean = np.linalg.solve(K, mats["Q_mean"])
    return mats, S_qq, q_mean


def _unsteady_spectra(model, U, turbulence, aero, x_wind, f, unsteady):
    """:func:`_spectra` with the self-excited forces from flutter derivatives at each
    frequency and, optionally, the lift's and moment's admittance.

    The mean stays the quasi-steady static solve: the derivatives' static limit is the
    quasi-steady stiffness for a set fitted to the static coefficients. Stability is
    checked first: the p-k analysis from U / 2 to U and the divergence speed
    (:mod:`bridgesim.bridge.flutter`). A measured set is held at its lowest reduced
    velocity's values at the frequencies above its range. The result's ``C_q`` and ``K_q``
    stay the quasi-steady model's.
    """
    from .flutter import aeroelastic_matrices as self_excited
    from .flutter import flutter_analysis, point_integrals
    from .flutter_derivatives import liepmann_admittance

    mats = aerodynamic_matrices(model, U, aero, x_wind)
    x = np.asarray(x_wind, dtype=float)
    omega = model.omega
    nm = model.n_modes
    pr = aero.params
    rho, B = pr.air_density, pr.width_m
    integrals = point_integrals(mats["shapes"], mats["weights"])
    derivatives = unsteady.derivatives
    if derivatives is None:  # the quasi-steady self-excited forces, written as derivatives
        from .flutter_derivatives import quasi_steady

        derivatives = quasi_steady(aero.c0, aero.c1, pr.reference_offsets)
    from .flutter import FlutterError, divergence_speed
    from .flutter_derivatives import DerivativesError

    try:
        check = flutter_analysis(omega, model.zeta, integrals, np.linspace(0.5 * U, U, 5), derivatives, rho, B)
        divergence = divergence_speed(omega, integrals, derivatives, rho, B)
    except (FlutterError, DerivativesError) as err:
        raise BuffetingError(f"mean wind {U:g} m/s: {err}") from None
    limit = min(check.critical_speed, divergence)
    if limit <= U:
        what = "flutter" if check.critical_speed <= divergence else "divergence"
        raise BuffetingError(
            f"mean wind {U:g} m/s: with these flutter derivatives the deck is not damped there ({what} at "
            f"{limit:.4g} m/s), so it has no stationary buffeting response"
        )
    filtered = unsteady.admittance == "liepmann" or unsteady.drag_admittance == "liepmann"
    rows = _row_projections(model, U, aero, x_wind) if filtered else None
    Cs, Ks = np.diag(2.0 * model.zeta * omega), np.diag(omega**2)
    S_qq = np.empty((f.size, nm, nm), dtype=complex)
    # frequencies in chunks, as the quasi-steady path: the coherent projection is linear in
    # the projections, so the drag's and the lift's and moment's are projected apart and
    # the admittance (one number a frequency) joins them afterwards
    step = max(16, int(SPECTRA_CHUNK_ELEMENTS // (nm * x.size)))
    for lo in range(0, f.size, step):
        fc = f[lo : lo + step]
        w = 2.0 * np.pi * fc
        S_QQ = np.zeros((fc.size, nm, nm))
        for c, (comp, G) in enumerate((("u", mats["G_u"]), ("w", mats["G_w"]))):
            spectrum = turbulence.spectrum(comp, fc, U)
            if not np.any(spectrum > 0):
                continue
            if rows is None:
                GL = _coherent_projection(G, fc, x, turbulence.decay(comp), U)
            else:
                chi = np.sqrt(liepmann_admittance(fc, U, B))[:, None, None]
                chi_lm = chi if unsteady.admittance == "liepmann" else 1.0
                chi_d = chi if unsteady.drag_admittance == "liepmann" else 1.0
                drag = _coherent_projection(rows[0, c], fc, x, turbulence.decay(comp), U)
                lift_moment = _coherent_projection(rows[1, c] + rows[2, c], fc, x, turbulence.decay(comp), U)
                GL = chi_d * drag + chi_lm * lift_moment
            S_QQ += spectrum[:, None, None] * (GL @ np.swapaxes(GL, 1, 2))
        Z = np.empty((fc.size, nm, nm), dtype=complex)
        for i, (fi, wi) in enumerate(zip(fc, w)):
            try:
                Cae, Kae = self_excited(integrals, U, max(wi, 1e-9), derivatives, rho, B, hold_below=True)
            except DerivativesError as err:
                raise BuffetingError(f"mean wind {U:g} m/s, {fi:.3g} Hz: {err}") from None
            Z[i] = Ks - Kae - wi**2 * np.eye(nm) + 1j * wi * (Cs - Cae)
        H = np.linalg.inv(Z)
        S_qq[lo : lo + fc.size] = H @ S_QQ @ np.conj(np.swapaxes(H, 1, 2))
    K = np.diag(omega**2) - mats["K_q"]
    q_mean = np.linalg.solve(K, mats["Q_mean"])
    return mats, S_qq, q_mean


def buffeting_response(
    model,
    U: float,
    turbulence=None,
    aero=None,
    x_out=None,
    n_wind_points: int = P.N_WIND_POINTS,
    f=None,
    f_lo: float = F_MIN_HZ,
    unsteady: UnsteadyForces | None = None,
) -> BuffetingResult:
    """Mean, spectra and RMS of h, p and alpha along the deck under buffeting.

    Parameters
    ----------
    model : ModalModel
        The bridge (mass-normalised modes, damping applied).
    U : float
        Mean wind speed at deck level [m/s].
    turbulence : TurbulenceParameters, optional
        Default: :class:`bridgesim.bridge.turbulence.TurbulenceParameters` (graded defaults).
    aero : DeckAerodynamics, optional
        Default: the Great Belt coefficients (:class:`bridgesim.bridge.aero.DeckAerodynamics`).
    x_out : array_like, optional
        Output positions [m]; default midspan and the quarter points.
    n_wind_points : int
        Wind points along the deck (the time domain's ``turbulence.n_points``).
    f : array_like, optional
        Frequencies [Hz]; default :func:`frequency_grid` from ``f_lo``.
    f_lo : float
        Lowest frequency [Hz]: :data:`F_MIN_HZ` for the stationary response; a record of
        T seconds made by spectral representation holds nothing below about 1 / (2 T).
    unsteady : UnsteadyForces, optional
        Self-excited forces from flutter derivatives and the buffeting forces' admittance
        (docs/flutter.md); None (the default) keeps the quasi-steady model, bit for bit.

    Returns
    -------
    BuffetingResult
    """
    from .aero import DeckAerodynamics
    from .turbulence import TurbulenceParameters

    turbulence = turbulence or TurbulenceParameters()
    aero = aero or DeckAerodynamics()
    x_wind = _wind_points(model, n_wind_points)
    x_out = np.atleast_1d(
        np.asarray(
            x_out if x_out is not None else [P.MIDSPAN_X_M, P.MIDSPAN_X_M - 406.0, P.MIDSPAN_X_M + 406.0], dtype=float
        )
    )
    f = frequency_grid(model, f_lo=f_lo) if f is None else np.asarray(f, dtype=float)
    mats, S_qq, q_mean = _spectra(model, U, turbulence, aero, x_wind, f, unsteady)
    h, p, a = model.shapes(x_out)
    mean, psd, rms = {}, {}, {}
    for name, shape in (("h", h), ("p", p), ("alpha", a)):
        mean[name] = shape @ q_mean
        psd[name] = np.einsum("xm,fmn,xn->fx", shape, S_qq, shape).real
        rms[name] = np.sqrt(_trapezoid(psd[name], f, axis=0))
    return _result(U, f, x_out, mean, psd, rms, mats, S_qq, q_mean, keep_modal_psd=True)


def _result(U, f, x, mean, psd, rms, mats, S_qq, q_mean, keep_modal_psd: bool) -> BuffetingResult:
    """The result with the modal covariances integrated from S_qq: cov(q) = int Re S,
    cov(q') = int w^2 Re S, E[q q'^T] = int w Im S (the zero-lag cross-covariance of q
    and its rate, for S_qq = H S_QQ H^*)."""
    w = 2.0 * np.pi * f
    cov_q = _trapezoid(S_qq.real, f, axis=0)
    cov_qd = _trapezoid((w**2)[:, None, None] * S_qq.real, f, axis=0)
    cov_q_qd = _trapezoid(w[:, None, None] * S_qq.imag, f, axis=0)
    return BuffetingResult(
        U=float(U),
        f=f,
        x=x,
        mean=mean,
        psd=psd,
        rms=rms,
        q_mean=q_mean,
        cov_q=0.5 * (cov_q + cov_q.T),
        cov_qd=0.5 * (cov_qd + cov_qd.T),
        cov_q_qd=cov_q_qd,
        C_q=mats["C_q"],
        K_q=mats["K_q"],
        modal_psd=S_qq if keep_modal_psd else None,
    )


def modal_covariance(model, U: float, turbulence, aero, n_wind_points: int, f=None, unsteady=None):
    """Only the stationary modal covariances (the start's need), without output spectra;
    ``unsteady`` as :func:`buffeting_response`'s.

    Returns
    -------
    BuffetingResult
        With ``cov_q``, ``cov_qd``, ``cov_q_qd``, ``q_mean``, ``C_q``, ``K_q``; no output
        positions (empty ``x``, ``mean``, ``psd``, ``rms``).
    """
    f = frequency_grid(model, **START_GRID) if f is None else np.asarray(f, dtype=float)
    x_wind = _wind_points(model, n_wind_points)
    mats, S_qq, q_mean = _spectra(model, U, turbulence, aero, x_wind, f, unsteady)
    return _result(U, f, np.empty(0), {}, {}, {}, mats, S_qq, q_mean, keep_modal_psd=False)


def stationary_state(result: BuffetingResult, rng) -> tuple[np.ndarray, np.ndarray]:
    """A modal state (q, q') drawn from the stationary Gaussian response about the mean.

    Parameters
    ----------
    result : BuffetingResult
        The frequency-domain response at the realisation's mean wind.
    rng : numpy.random.Generator
        The realisation's stream for the start.

    Returns
    -------
    (ndarray, ndarray)
        Deviations of q and q' from the mean state, (Nm,) each.
    """
    nm = result.cov_q.shape[0]
    cov = np.block([[result.cov_q, result.cov_q_qd], [result.cov_q_qd.T, result.cov_qd]])
    cov = 0.5 * (cov + cov.T)
    z = rng.standard_normal(2 * nm)
    try:  # unique for a positive definite matrix: the same state on every LAPACK build
        factor = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:  # semi-definite (a mode that the wind does not reach)
        vals, vecs = np.linalg.eigh(cov)
        factor = vecs * np.sqrt(np.clip(vals, 0.0, None))
    state = factor @ z
    return state[:nm], state[nm:]


def grid_convergence(model, U: float, turbulence=None, aero=None, n_points=(135, 269, 537, 1073), x=P.MIDSPAN_X_M):
    """Midspan RMS of h, p and alpha on successively halved wind-point spacings.

    Parameters
    ----------
    model : ModalModel
    U : float
        Mean wind speed [m/s].
    turbulence, aero
        As :func:`buffeting_response`.
    n_points : sequence of int
        Wind points along the deck, each grid twice as fine as the one before
        (n -> 2 n - 1 halves the spacing).
    x : float
        Where [m].

    Returns
    -------
    list of dict
        One per grid: ``n_points``, ``spacing_m``, the RMS of h [m], p [m], alpha [rad],
        and ``change_*``: the relative change of each from this grid to the next finer
        one (NaN for the finest).
    """
    rows = []
    for n in n_points:
        r = buffeting_response(model, U, turbulence, aero, x_out=[x], n_wind_points=int(n))
        spacing = float(np.diff(_wind_points(model, n)[:2])[0])  # the points the solve used
        rows.append({"n_points": int(n), "spacing_m": spacing, **{c: float(r.rms[c][0]) for c in r.rms}})
    for row, finer in zip(rows, rows[1:] + [None]):
        for c in ("h", "p", "alpha"):
            row[f"change_{c}"] = float("nan") if finer is None else finer[c] / row[c] - 1.0
    return rows
