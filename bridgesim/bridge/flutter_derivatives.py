"""Self-excited deck forces as flutter derivatives: the flat plate's from Theodorsen's
function, and measured sets read from a file.

Convention (the project's, docs/architecture.md section 4: h up, alpha nose-up, lift up,
moment nose-up; B the deck width, K = B omega / U the reduced frequency, V_r = U / (f B) =
2 pi / K the reduced velocity)::

    L = 1/2 rho U^2 B   [K H1 h'/U + K H2 B alpha'/U + K^2 H3 alpha + K^2 H4 h/B
                         + K H5 p'/U + K^2 H6 p/B]
    M = 1/2 rho U^2 B^2 [K A1 h'/U + K A2 B alpha'/U + K^2 A3 alpha + K^2 A4 h/B
                         + K A5 p'/U + K^2 A6 p/B]
    D = 1/2 rho U^2 B   [K P1 p'/U + K P2 B alpha'/U + K^2 P3 alpha + K^2 P4 p/B
                         + K P5 h'/U + K^2 P6 h/B]

Scanlan's form (Scanlan & Tomko 1971, *J. Eng. Mech. Div.* 97; Simiu & Scanlan, *Wind
Effects on Structures*, 3rd ed., 1996, ch. 11), written here in this project's signs.
Published sets differ in theirs (heave and lift down or up), so a file must be converted
to these signs before it is read; :func:`read_csv` refuses a set whose heave damping
(-H1) or lift against twist (H3) is negative at its highest reduced velocity, where
every streamlined section has both positive: the usual mark of a set left in another
convention.

The flat plate (:func:`flat_plate`): Theodorsen's thin aerofoil in incompressible flow
about its mid-chord (Theodorsen 1935, NACA Report 496), in this convention, with
C(k) = F + iG at k = K / 2::

    H1 = -2 pi F / K           H2 = pi (1 + F + 4 G / K) / (2 K)
    H3 = 2 pi (F - G K / 4) / K^2                H4 = pi (1 + 4 G / K) / 2
    A1 = -pi F / (2 K)         A2 = pi (F - 1 + 4 G / K) / (8 K)
    A3 = pi (K^2 / 32 + F - G K / 4) / (2 K^2)   A4 = pi G / (2 K)

and no lateral terms (a flat plate has no drag). At high reduced velocity F -> 1 and
G -> 0, and the lift and moment tend to the quasi-steady flat plate's, C_L' = 2 pi and
C_M' = pi / 2 (tests). Its limits: an attached, thin, flat section; a real box girder's
derivatives differ (its C_L' is 4-5, not 2 pi), so the flat plate gives an order of
magnitude of the flutter speed, not the bridge's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: The derivatives' names, in table order.
NAMES = tuple(f"{g}{i}" for g in "HAP" for i in range(1, 7))
#: Those that multiply a displacement (K^2 X); the rest multiply a velocity (K X).
STIFFNESS_NAMES = ("H3", "H4", "H6", "A3", "A4", "A6", "P3", "P4", "P6")


class DerivativesError(ValueError):
    """A set of flutter derivatives that cannot be used; the message names the fault."""


def theodorsen(k) -> np.ndarray:
    """Theodorsen's function C(k) = H1(2)(k) / (H1(2)(k) + i H0(2)(k)) at reduced frequency
    k = omega b / U (b the half-chord) [-]; C(0) = 1 (taken in the limit)."""
    from scipy.special import hankel2

    k = np.atleast_1d(np.asarray(k, dtype=float))
    out = np.ones(k.shape, dtype=complex)
    pos = k > 0
    h1 = hankel2(1, k[pos])
    h0 = hankel2(0, k[pos])
    out[pos] = h1 / (h1 + 1j * h0)
    return out


@dataclass(frozen=True)
class FlutterDerivatives:
    """Flutter derivatives against reduced velocity, interpolated between the given points.

    Attributes
    ----------
    reduced_velocity : ndarray
        V_r = U / (f B) at the points, increasing [-].
    values : dict
        Name (:data:`NAMES`) -> (n,) values [-]; a name not given is zero.
    source : str
        Where the set comes from.
    closed_form : callable, optional
        K -> dict of values, for a set known in closed form (the flat plate): used instead
        of the interpolation at any K.
    """

    reduced_velocity: np.ndarray
    values: dict
    source: str = ""
    closed_form: object = field(default=None, compare=False, repr=False)

    def at(self, K: float, hold_below: bool = False) -> dict:
        """Every derivative (:data:`NAMES`; zero where the set gives none) at reduced
        frequency K = B omega / U (> 0) [-].

        Above the set's highest reduced velocity (slower motion) the forces are held at
        their quasi-steady scaling from that point: a stiffness term's K^2 X and a damping
        term's K X stay constant (the quasi-steady forces' form), so the static limit and
        the slow modes of a measured set are its highest point's. Below its lowest reduced
        velocity the set is refused, or with ``hold_below`` held at its lowest point's
        values (the buffeting solver's frequencies far above the modes, where the
        self-excited forces are small against the deck's inertia).

        Raises
        ------
        DerivativesError
            K not positive, or a reduced velocity below the set's range.
        """
        if not K > 0:
            raise DerivativesError(f"reduced frequency K = {K!r}: must be positive")
        if self.closed_form is not None:
            return self.closed_form(K)
        vr = 2 * np.pi / K
        lo, hi = self.reduced_velocity[0], self.reduced_velocity[-1]
        if vr < lo and not hold_below:
            raise DerivativesError(
                f"reduced velocity U / (f B) = {vr:.3g} is below the derivatives' range {lo:g}-{hi:g} "
                f"({self.source}): give a set that reaches it, or a higher lowest wind speed"
            )
        at = min(max(vr, lo), hi)
        out = dict.fromkeys(NAMES, 0.0)
        for n, v in self.values.items():
            out[n] = float(np.interp(at, self.reduced_velocity, v))
        if vr > hi:
            K_hi = 2 * np.pi / hi
            for n in NAMES:
                out[n] *= (K_hi / K) ** (2 if n in STIFFNESS_NAMES else 1)
        return out


def flat_plate_values(K: float) -> dict:
    """The flat plate's derivatives at K = B omega / U (module docstring), every name."""
    K = float(K)
    C = theodorsen(K / 2.0)[0]
    F, G = C.real, C.imag
    out = dict.fromkeys(NAMES, 0.0)
    out.update(
        H1=-2 * np.pi * F / K,
        H2=np.pi * (1 + F + 4 * G / K) / (2 * K),
        H3=2 * np.pi * (F - G * K / 4) / K**2,
        H4=np.pi * (1 + 4 * G / K) / 2,
        A1=-np.pi * F / (2 * K),
        A2=np.pi * (F - 1 + 4 * G / K) / (8 * K),
        A3=np.pi * (K**2 / 32 + F - G * K / 4) / (2 * K**2),
        A4=np.pi * G / (2 * K),
    )
    return out


def closed_form_set(source: str, values) -> FlutterDerivatives:
    """A set known in closed form at any reduced frequency: ``values(K)`` gives every name."""
    return FlutterDerivatives(
        reduced_velocity=np.array([0.0, np.inf]),
        values=dict.fromkeys(NAMES, np.zeros(2)),
        source=source,
        closed_form=values,
    )


def flat_plate() -> FlutterDerivatives:
    """The flat plate's set, in closed form at any reduced frequency."""
    return closed_form_set("flat plate: Theodorsen 1935 (NACA Report 496), closed form", flat_plate_values)


def quasi_steady_values(K: float, c0, c1, offsets) -> dict:
    """The linearised quasi-steady forces of :mod:`bridgesim.bridge.aero` as derivatives at
    K (every name): the same damping and stiffness per unit length as
    :func:`bridgesim.bridge.buffeting.section_matrices`, written in the derivatives' form,
    so that the unsteady paths reproduce the quasi-steady model when given it (tests).

    Parameters
    ----------
    K : float
        Reduced frequency B omega / U [-].
    c0, c1 : array_like
        (C_D, C_L, C_M) and their slopes [1/rad] at the static angle, per the width B.
    offsets : tuple of float
        (m_D, m_L, m_M): the forces' reference points downstream of the shear centre [B].
    """
    cd, cl, cm = (float(v) for v in c0)
    dcd, dcl, dcm = (float(v) for v in c1)
    m_d, m_l, m_m = offsets
    out = dict.fromkeys(NAMES, 0.0)
    out.update(
        H1=-(dcl + cd) / K,
        H2=(dcl * m_l + cd * m_d) / K,
        H3=dcl / K**2,
        H5=-2 * cl / K,
        A1=-dcm / K,
        A2=dcm * m_m / K,
        A3=dcm / K**2,
        A5=-2 * cm / K,
        P1=-2 * cd / K,
        P2=(dcd * m_d - cl * m_l) / K,
        P3=dcd / K**2,
        P5=-(dcd - cl) / K,
    )
    return out


def _sectional_set(source: str, values, c0, c1, offsets) -> FlutterDerivatives:
    """A closed-form set ``values(K, c0, c1, offsets)`` of a section's static coefficients
    ``c0``, slopes ``c1`` and reference ``offsets``, taken as plain tuples once."""
    c0, c1, offsets = tuple(float(v) for v in c0), tuple(float(v) for v in c1), tuple(offsets)
    return closed_form_set(source, lambda K: values(K, c0, c1, offsets))


def quasi_steady(c0, c1, offsets) -> FlutterDerivatives:
    """:func:`quasi_steady_values` as a set at any reduced frequency."""
    return _sectional_set(
        "quasi-steady: the linearised static coefficients (bridgesim.bridge.aero)", quasi_steady_values, c0, c1, offsets
    )


def scaled_flat_plate_values(K: float, c0, c1, offsets) -> dict:
    """A streamlined box's set estimated from the flat plate's, every name at K: the
    plate's lift derivatives (H1-H4) times C_L' / 2 pi and its moment derivatives
    (A1-A4) times C_M' / (pi / 2), the box's own slopes; the drag's forces (P), the lift's
    and moment's terms in the lateral motion (H5, A5) and the drag's share of the lift's
    damping (C_D in H1 and H2) quasi-steady, which the plate (no drag) lacks. [A] an
    estimate of the unsteadiness of a section whose derivatives are not measured, common
    in design before section tests: it keeps Theodorsen's frequency dependence and the
    section's static slopes, not the section's own flow."""
    plate = flat_plate_values(K)
    qs = quasi_steady_values(K, c0, c1, offsets)
    lift, moment = float(c1[1]) / (2 * np.pi), float(c1[2]) / (np.pi / 2)
    out = dict(qs)
    for i in range(1, 5):
        out[f"H{i}"] = lift * plate[f"H{i}"]
        out[f"A{i}"] = moment * plate[f"A{i}"]
    # the drag's share of the lift's damping, quasi-steady (the C_D terms of quasi_steady_values)
    cd, m_d = float(c0[0]), float(offsets[0])
    out["H1"] += -cd / K
    out["H2"] += cd * m_d / K
    return out


def scaled_flat_plate(c0, c1, offsets) -> FlutterDerivatives:
    """:func:`scaled_flat_plate_values` as a set at any reduced frequency."""
    return _sectional_set(
        "the flat plate scaled to the section's static slopes, drag quasi-steady [A]",
        scaled_flat_plate_values,
        c0,
        c1,
        offsets,
    )


#: the sets known by name (:func:`named_set`); any other choice is a CSV file's path
BUILT_IN_SETS = ("flat-plate", "scaled-flat-plate", "quasi-steady")


def named_set(choice: str, c0, c1, offsets) -> FlutterDerivatives:
    """A set by name (:data:`BUILT_IN_SETS`: the flat plate, the plate scaled to the
    section's static coefficients ``c0``, slopes ``c1`` and reference ``offsets``, or the
    quasi-steady forces as derivatives) or a CSV file's path (:func:`read_csv`)."""
    if choice == "flat-plate":
        return flat_plate()
    if choice == "scaled-flat-plate":
        return scaled_flat_plate(c0, c1, offsets)
    if choice == "quasi-steady":
        return quasi_steady(c0, c1, offsets)
    return read_csv(choice)


def liepmann_admittance(f_hz, U: float, B: float) -> np.ndarray:
    """Liepmann's approximation of the Sears function's modulus squared, the lift's
    aerodynamic admittance of a thin aerofoil in a sinusoidal vertical gust:
    |chi|^2 = 1 / (1 + 2 pi k), k = pi f B / U the half-chord reduced frequency
    (Liepmann 1952, *J. Aeronaut. Sci.* 19, "Extension of the statistical approach to
    buffeting and gust response of wings of finite span"; within a few per cent of
    |S(k)|^2 over 0 < k < 3) [-]."""
    k = np.pi * np.asarray(f_hz, dtype=float) * B / U
    return 1.0 / (1.0 + 2 * np.pi * k)


def read_csv(path) -> FlutterDerivatives:
    """A measured set from a CSV file.

    The file has a comment line ``# reference: ...`` (required: where the set comes from),
    then a header with ``reduced_velocity`` (U / (f B)) and any of :data:`NAMES` in this
    module's signs, then one row per reduced velocity, increasing.

    Raises
    ------
    DerivativesError
        The file is missing or unreadable, lacks the reference, names an unknown column,
        holds a non-number, its reduced velocities do not increase from a positive one, or
        its heave damping or lift slope is negative at the highest reduced velocity
        (another sign convention).
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise DerivativesError(f"{path}: no such file of flutter derivatives")
    meta = {}
    try:
        with path.open(encoding="utf-8") as f:
            for line in f:
                if not line.startswith("#"):
                    break
                key, _, value = line[1:].partition(":")
                meta[key.strip().lower()] = value.strip()
    except UnicodeDecodeError:
        raise DerivativesError(f"{path}: not a UTF-8 text file") from None
    if not meta.get("reference"):
        raise DerivativesError(f"{path}: no '# reference: ...' line; say where the derivatives come from")
    try:
        df = pd.read_csv(path, comment="#")
    except (ValueError, pd.errors.ParserError) as err:
        raise DerivativesError(f"{path}: not a CSV table ({err})") from None
    columns = [c.strip() for c in df.columns]
    df.columns = columns
    if "reduced_velocity" not in columns:
        raise DerivativesError(f"{path}: no reduced_velocity column (U / (f B)); columns: {columns}")
    unknown = [c for c in columns if c != "reduced_velocity" and c not in NAMES]
    if unknown:
        raise DerivativesError(f"{path}: unknown column(s) {unknown}; allowed: reduced_velocity and {list(NAMES)}")
    if len(df) < 2:
        raise DerivativesError(f"{path}: {len(df)} row(s); give at least two reduced velocities")
    for c in columns:
        values = pd.to_numeric(df[c], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.to_numpy(float, na_value=np.nan))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise DerivativesError(f"{path}: column {c}, row {row + 1}: {df[c].iloc[row]!r} is not a finite number")
        df[c] = values
    vr = df["reduced_velocity"].to_numpy(float)
    if vr[0] <= 0 or np.any(np.diff(vr) <= 0):
        raise DerivativesError(f"{path}: reduced_velocity must start positive and increase row by row; got {vr}")
    values = {c: df[c].to_numpy(float) for c in columns if c != "reduced_velocity"}
    for name, physical, what in (
        ("H1", -1.0, "heave damping (-H1) negative"),
        ("H3", 1.0, "lift against twist (H3) negative"),
    ):
        if name in values and physical * values[name][-1] < 0:
            raise DerivativesError(
                f"{path}: {name} = {values[name][-1]:g} at the highest reduced velocity {vr[-1]:g}: {what}, the sign "
                "of a set written with heave or lift positive downward; convert it to h, L up and alpha nose-up "
                "(bridgesim.bridge.flutter_derivatives)"
            )
    return FlutterDerivatives(reduced_velocity=vr, values=values, source=meta["reference"])


# ---------------------------------------------------------------------------------------
# rational-function approximation (the time domain's form)
# ---------------------------------------------------------------------------------------
#: The force-motion pairs and the derivatives (stiffness, damping) each is made of: the
#: self-excited force per unit motion is F(K) = K^2 (stiffness + i damping) for the
#: motion h / B, alpha or p / B (module docstring).
PAIRS = {
    ("L", "h"): ("H4", "H1"),
    ("L", "alpha"): ("H3", "H2"),
    ("L", "p"): ("H6", "H5"),
    ("M", "h"): ("A4", "A1"),
    ("M", "alpha"): ("A3", "A2"),
    ("M", "p"): ("A6", "A5"),
    ("D", "h"): ("P6", "P5"),
    ("D", "alpha"): ("P3", "P2"),
    ("D", "p"): ("P4", "P1"),
}


@dataclass(frozen=True)
class RationalFit:
    """Roger's rational-function approximation of a set's self-excited forces.

    F(K) ~ a_0 + a_1 (iK) + a_2 (iK)^2 + sum_l a_(l+3) (iK) / (iK + d_l) for each
    force-motion pair, with real coefficients and common lags d_l > 0 (Roger 1977, AGARD
    CP-228; for bridges Chen, Matsumoto & Kareem 2000, *J. Eng. Mech.* 126): the form a
    time-domain solver integrates with one aerodynamic lag state per lag and motion.

    Attributes
    ----------
    lags : ndarray
        (n,) reduced lags d_l [-] (in K = B omega / U).
    coefficients : dict
        Pair (:data:`PAIRS`) -> (3 + n,) real coefficients.
    error : dict
        Pair -> the largest |F_fit - F| over the fitted K, relative to the largest |F|
        there [-] (0 for a pair that is zero).
    K : ndarray
        The reduced frequencies fitted.
    """

    lags: np.ndarray
    coefficients: dict
    error: dict
    K: np.ndarray

    def evaluate(self, pair, K) -> np.ndarray:
        """The fitted F(K) of ``pair`` (complex)."""
        return _basis(np.atleast_1d(np.asarray(K, dtype=float)), self.lags) @ self.coefficients[pair]


def _basis(K: np.ndarray, lags: np.ndarray) -> np.ndarray:
    s = 1j * K
    cols = [np.ones_like(s), s, s * s] + [s / (s + d) for d in lags]
    return np.stack(cols, axis=1)


def _targets(derivatives, K: np.ndarray, hold_below: bool = False) -> dict:
    values = [derivatives.at(k, hold_below=hold_below) for k in K]
    return {pair: np.array([k * k * (v[a] + 1j * v[b]) for k, v in zip(K, values)]) for pair, (a, b) in PAIRS.items()}


def _fit_at(lags, K, targets):
    """Least-squares coefficients of every pair at given lags (real and imaginary parts
    stacked), and each pair's relative error."""
    A = _basis(K, lags)
    A_real = np.vstack([A.real, A.imag])
    coefficients, error = {}, {}
    for pair, F in targets.items():
        scale = float(np.abs(F).max())
        if scale == 0.0:
            coefficients[pair], error[pair] = np.zeros(A.shape[1]), 0.0
            continue
        c, *_ = np.linalg.lstsq(A_real, np.concatenate([F.real, F.imag]), rcond=None)
        coefficients[pair] = c
        error[pair] = float(np.abs(A @ c - F).max() / scale)
    return coefficients, error


def rational_fit(
    derivatives: FlutterDerivatives, K, lags=None, n_lags: int = 2, hold_below: bool = False
) -> RationalFit:
    """Fit Roger's form to a set over the reduced frequencies ``K``.

    Parameters
    ----------
    derivatives : FlutterDerivatives
    K : array_like
        Reduced frequencies to fit, all positive (those of the modes at the winds of
        interest: K = B omega / U).
    lags : array_like, optional
        Fixed lags d_l; without them ``n_lags`` lags are chosen to minimise the largest
        pair's error (Nelder-Mead on their logarithms, from lags spread over the K range).
    n_lags : int
        Number of lags to choose (1-6).
    hold_below : bool
        A tabulated set's values at reduced frequencies above its range held at its lowest
        reduced velocity's, as :meth:`FlutterDerivatives.at` (the frequency domain's
        buffeting does the same); False refuses them.

    Returns
    -------
    RationalFit
    """
    from scipy.optimize import minimize

    K = np.asarray(K, dtype=float)
    if K.ndim != 1 or K.size < 4 or np.any(K <= 0):
        raise DerivativesError(f"reduced frequencies {K}: give at least four, all positive")
    targets = _targets(derivatives, K, hold_below)
    if lags is not None:
        lags = np.asarray(lags, dtype=float)
        if np.any(lags <= 0):
            raise DerivativesError(f"lags {lags}: must be positive")
    else:
        if not 1 <= n_lags <= 6:
            raise DerivativesError(f"n_lags = {n_lags}: allowed 1-6")
        start = np.log(np.geomspace(K.min(), K.max(), n_lags + 2)[1:-1])

        def worst(log_lags):
            return max(_fit_at(np.exp(log_lags), K, targets)[1].values())

        lags = np.sort(np.exp(minimize(worst, start, method="Nelder-Mead", options={"xatol": 1e-4}).x))
    coefficients, error = _fit_at(lags, K, targets)
    return RationalFit(lags=lags, coefficients=coefficients, error=error, K=K)
