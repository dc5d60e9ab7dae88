"""Quasi-steady aerodynamic forces on the deck and their projection onto the modes.

Per unit length at each wind point, with the reference point of force i located ``m_i B``
downstream of the shear centre (axes and signs: docs/architecture.md, section 4)::

    V_y   = U + u - p_dot                       relative horizontal velocity
    V_z,i = w - h_dot + m_i B alpha_dot         relative vertical velocity (upward flow +)
    phi_i = atan2(V_z,i, V_y),  U_r,i^2 = V_y^2 + V_z,i^2
    alpha_e,i = alpha_s + alpha + phi_i
    F_D = 1/2 rho U_r,D^2 B C_D(alpha_e,D)     along the relative flow
    F_L = 1/2 rho U_r,L^2 B C_L(alpha_e,L)     normal to it, up +
    F_M = 1/2 rho U_r,M^2 B^2 C_M(alpha_e,M)   nose-up +
    D = F_D cos phi_D - F_L sin phi_L          (+y, downwind)
    L = F_L cos phi_L + F_D sin phi_D          (+z)
    M = F_M

(Quasi-steady buffeting theory, e.g. Strommen, *Theory of Bridge Aerodynamics*, 2nd ed.,
ch. 5; Oiseth, Ronnquist & Sigbjornsson 2011 for the non-linear time-domain form.)

The linearised variant is the first-order Taylor expansion of the same forces about the
mean state (no turbulence, no motion, coefficients at alpha_s)::

    D = q B [C_D + 2 C_D (u - p_dot)/U + C_D' (alpha + phi_D) - C_L phi_L]
    L = q B [C_L + 2 C_L (u - p_dot)/U + C_L' (alpha + phi_L) + C_D phi_D]
    M = q B^2 [C_M + 2 C_M (u - p_dot)/U + C_M' (alpha + phi_M)],   phi_i = V_z,i / U

with ``q = 1/2 rho U^2``; its heave damping is ``1/2 rho U B (C_L' + C_D)``.

Coefficient tables C(alpha) are interpolated linearly and held at their end values
outside the tabulated range (no extrapolated stall); :func:`angle_range_exceeded` tells a
caller when that happened.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from .. import parameters as P
from ..compiled import plain_njit

#: this module's compiled functions (never force-inlined: bridgesim.compiled)
_compiled = plain_njit()


class AeroError(ValueError):
    """A coefficient table or aerodynamic input that cannot be used."""


@dataclass(frozen=True)
class AeroCoefficients:
    """Static coefficients per deck width B (moment per B^2) against angle of attack.

    Parameters
    ----------
    alpha_rad : ndarray
        Angles of attack [rad], strictly increasing, at least two.
    C_D, C_L, C_M : ndarray
        Drag, lift (per B) and moment (per B^2) coefficients [-] at ``alpha_rad``.
    source : str
        Where the table came from (free text, kept in results metadata).

    Raises
    ------
    AeroError
        Mismatched lengths, non-finite values or angles not strictly increasing.
    """

    alpha_rad: np.ndarray
    C_D: np.ndarray
    C_L: np.ndarray
    C_M: np.ndarray
    source: str = ""

    def __post_init__(self):
        a = np.asarray(self.alpha_rad, dtype=float)
        for name in ("C_D", "C_L", "C_M"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != a.shape:
                raise AeroError(f"{name} has {arr.size} values but alpha has {a.size}")
            if not np.all(np.isfinite(arr)):
                raise AeroError(f"{name} contains non-finite values")
            object.__setattr__(self, name, arr)
        if a.size < 2 or not np.all(np.diff(a) > 0):
            raise AeroError("alpha must hold at least two strictly increasing angles")
        object.__setattr__(self, "alpha_rad", a)

    def at(self, alpha):
        """Coefficients at angles of attack ``alpha``, interpolated linearly.

        Parameters
        ----------
        alpha : float or array_like
            Angle of attack [rad]; held at the end values outside the table.

        Returns
        -------
        tuple of ndarray
            (C_D, C_L, C_M) [-].
        """
        return tuple(np.interp(alpha, self.alpha_rad, c) for c in (self.C_D, self.C_L, self.C_M))

    def slopes(self, alpha, step=1e-6):
        """Coefficient slopes by central difference of the interpolant.

        Parameters
        ----------
        alpha : float or array_like
            Angle of attack [rad].
        step : float
            Half-width of the difference [rad].

        Returns
        -------
        tuple of ndarray
            (dC_D, dC_L, dC_M) / dalpha [1/rad].
        """
        hi, lo = self.at(np.asarray(alpha) + step), self.at(np.asarray(alpha) - step)
        return tuple((a - b) / (2 * step) for a, b in zip(hi, lo))

    @classmethod
    def from_file(
        cls,
        path,
        width_m: float,
        drag_reference_m: float | None = None,
        lift_reference_m: float | None = None,
        moment_reference_m: float | None = None,
    ):
        """Read a measured table (CSV or Parquet) with columns alpha_deg, C_D, C_L, C_M.

        Each coefficient is given per its own reference length (drag per depth D is
        common); they are converted to the deck width ``width_m`` (moment: per B^2).

        Parameters
        ----------
        path : str or Path
            ``.parquet`` or CSV file; ``alpha_deg`` in degrees.
        width_m : float
            Deck width B the coefficients are converted to [m].
        drag_reference_m, lift_reference_m, moment_reference_m : float, optional
            Reference length of each coefficient in the file [m]; default ``width_m``.

        Returns
        -------
        AeroCoefficients
            Sorted by angle, per B (moment per B^2), angles in radians.

        Raises
        ------
        AeroError
            Missing file or columns, or an invalid table; the message names the file.
        """
        import pandas as pd

        path = Path(path)
        if not path.is_file():
            raise AeroError(f"{path}: coefficient file not found")
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
        missing = [c for c in ("alpha_deg", "C_D", "C_L", "C_M") if c not in frame]
        if missing:
            raise AeroError(f"{path}: missing columns {missing}")
        frame = frame.sort_values("alpha_deg")
        d = (drag_reference_m or width_m) / width_m
        lift = (lift_reference_m or width_m) / width_m
        mom = ((moment_reference_m or width_m) / width_m) ** 2
        try:
            return cls(
                np.radians(frame["alpha_deg"].to_numpy(float)),
                frame["C_D"].to_numpy(float) * d,
                frame["C_L"].to_numpy(float) * lift,
                frame["C_M"].to_numpy(float) * mom,
                source=str(path),
            )
        except AeroError as err:
            raise AeroError(f"{path}: {err}") from None


def greatbelt_linear(
    width_m: float = P.DECK_WIDTH_M,
    depth_m: float = P.DRAG_REFERENCE_DEPTH_M,
    range_deg: float = P.GREATBELT_TABLE_RANGE_DEG,
) -> AeroCoefficients:
    """The default table: the benchmark's values and slopes at 0 deg, as a LINEAR FIT.

    [B] IABSE TG3.1 streamlined-box values for the Great Belt section. A measured
    non-linear C(alpha) was not available; the fit is extended linearly over
    +-``range_deg`` and held constant beyond (no invented stall).

    Parameters
    ----------
    width_m : float
        Deck width B, the reference length of the table [m].
    depth_m : float
        Depth the benchmark's drag coefficient refers to [m]; drag is converted to per B.
    range_deg : float
        Half-range of the table [deg].

    Returns
    -------
    AeroCoefficients
        41 angles over +-``range_deg``.

    Examples
    --------
    >>> t = greatbelt_linear()
    >>> round(float(t.at(0.0)[0]), 4)  # C_D per B: 0.5968 * 4 / 31
    0.077
    >>> round(float(t.slopes(0.0)[1]), 2)  # dC_L/dalpha [1/rad]
    4.37
    """
    c = P.GREATBELT_COEFFICIENTS
    alpha = np.radians(np.linspace(-range_deg, range_deg, 41))
    scale = depth_m / width_m
    return AeroCoefficients(
        alpha,
        (c["C_D_per_depth"] + c["dC_D_per_depth"] * alpha) * scale,
        c["C_L"] + c["dC_L"] * alpha,
        c["C_M"] + c["dC_M"] * alpha,
        source="Great Belt box, IABSE TG3.1 benchmark values at 0 deg, linear fit (not a measured table)",
    )


@dataclass(frozen=True)
class AeroParameters:
    """Air and section data for the quasi-steady forces.

    Parameters
    ----------
    air_density : float
        rho [kg/m^3].
    width_m : float
        Deck width B [m].
    reference_offsets : tuple of float
        (m_D, m_L, m_M): reference points of drag, lift and moment downstream of the shear
        centre, in deck widths [-].
    static_angle_rad : float
        Static angle of attack alpha_s [rad].
    """

    air_density: float = P.AIR_DENSITY
    width_m: float = P.DECK_WIDTH_M
    reference_offsets: tuple = P.REFERENCE_POINT_OFFSETS
    static_angle_rad: float = P.STATIC_ANGLE_RAD


@numba.njit(cache=True, inline="always")
def _bracket(alpha, grid):
    """(lo, t): ``alpha`` lies at fraction t between grid[lo] and grid[lo + 1], clamped to
    [0, 1] at the ends (coefficients are held, not extrapolated). One search serves all
    three coefficient tables, which share the grid."""
    n = grid.size
    if alpha <= grid[0]:
        return 0, 0.0
    if alpha >= grid[n - 1]:
        return n - 2, 1.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if grid[mid] <= alpha:
            lo = mid
        else:
            hi = mid
    return lo, (alpha - grid[lo]) / (grid[hi] - grid[lo])


@numba.njit(cache=True, inline="always")
def _at(lo, t, values):
    return values[lo] + t * (values[lo + 1] - values[lo])


@numba.njit(cache=True, inline="always")
def _interp(alpha, grid, values):
    """Linear interpolation at a scalar angle, held at the end values (no extrapolation).

    Written out because numba's np.interp handles arrays and is slow per scalar call.
    """
    lo, t = _bracket(alpha, grid)
    return _at(lo, t, values)


@numba.njit(cache=True, inline="always")
def _bracket_near(alpha, grid, hint):
    """:func:`_bracket` trying the interval ``hint`` first (an angle moves little between
    evaluations at one point). Returns the same (lo, t) as :func:`_bracket` bit for bit:
    inside the table the interval with grid[lo] <= alpha < grid[lo + 1] is unique, and t is
    formed the same way."""
    if 0 <= hint < grid.size - 1 and grid[0] < alpha < grid[grid.size - 1]:
        if grid[hint] <= alpha < grid[hint + 1]:
            return hint, (alpha - grid[hint]) / (grid[hint + 1] - grid[hint])
    return _bracket(alpha, grid)


@numba.njit(cache=True, inline="always")
def _inflow_point(vy, vz, alpha, rho, B, alpha_s):
    """(effective angle alpha_s + alpha + phi [rad], 1/2 rho U_r^2 B [N/m^2 m], cos phi,
    sin phi) of the relative flow (vy, vz) [m/s] at one point, when drag, lift and moment
    share one reference point."""
    v2 = vy * vy + vz * vz
    inv_v = 1.0 / np.sqrt(v2)
    qB = 0.5 * rho * v2 * B
    return alpha_s + alpha + np.arctan2(vz, vy), qB, vy * inv_v, vz * inv_v


@numba.njit(cache=True, inline="always")
def _forces_point(lo, t, qB, cphi, sphi, B, cd, cl, cm):
    """(D [N/m], L [N/m], M [N m/m]) at one point from its inflow (:func:`_inflow_point`,
    bracketed on the tables' grid) and coefficient tables cd, cl, cm; linear in the tables."""
    f_d = qB * _at(lo, t, cd)
    f_l = qB * _at(lo, t, cl)
    return f_d * cphi - f_l * sphi, f_l * cphi + f_d * sphi, qB * B * _at(lo, t, cm)


@_compiled
def inflow_state(U, u, w, h_dot, p_dot, alpha, alpha_dot, rho, B, m, alpha_s, grid, lo, t, qB, cphi, sphi):
    """The relative flow at each point once, for several coefficient tables on one grid
    (the bare deck's and the traffic increments', bridgesim.traffic.traffic_aero), when drag, lift
    and moment share the reference point ``m`` [deck widths] (in place).

    Parameters are those of :func:`quasi_steady_forces`; ``lo`` (int) holds each point's
    table interval, read as the first guess of its search and overwritten; ``t`` the
    fraction within it, ``qB`` = 1/2 rho U_r^2 B, ``cphi``, ``sphi`` the inflow angle's
    cosine and sine. :func:`forces_from_inflow` then gives the forces of any table, bit for
    bit those of :func:`quasi_steady_forces` with that table.
    """
    for k in range(u.size):
        vy = U + u[k] - p_dot[k]
        angle, qB[k], cphi[k], sphi[k] = _inflow_point(
            vy, w[k] - h_dot[k] + m * B * alpha_dot[k], alpha[k], rho, B, alpha_s
        )
        lo[k], t[k] = _bracket_near(angle, grid, lo[k])


@_compiled
def forces_from_inflow(lo, t, qB, cphi, sphi, B, cd, cl, cm, out_D, out_L, out_M):
    """Drag, lift [N/m] and moment [N m/m] at each point from :func:`inflow_state`'s
    relative flow and the coefficient tables cd, cl, cm (in place)."""
    for k in range(lo.size):
        out_D[k], out_L[k], out_M[k] = _forces_point(lo[k], t[k], qB[k], cphi[k], sphi[k], B, cd, cl, cm)


@_compiled
def quasi_steady_forces(
    U, u, w, h_dot, p_dot, alpha, alpha_dot, rho, B, m_D, m_L, m_M, alpha_s, grid, cd, cl, cm, out_D, out_L, out_M
):
    """Non-linear quasi-steady drag, lift, moment per unit length at each point (in place).

    The equations are those of the module docstring (quasi-steady theory, e.g. Strommen,
    *Theory of Bridge Aerodynamics*, ch. 5).

    Parameters
    ----------
    U : float
        Mean wind speed [m/s].
    u, w : ndarray
        Along-wind and vertical turbulence at each wind point [m/s].
    h_dot, p_dot, alpha, alpha_dot : ndarray
        Deck vertical velocity [m/s], lateral velocity [m/s], rotation [rad] and rotation
        rate [rad/s] at each wind point.
    rho, B : float
        Air density [kg/m^3] and deck width [m].
    m_D, m_L, m_M : float
        Reference points downstream of the shear centre [deck widths].
    alpha_s : float
        Static angle of attack [rad].
    grid, cd, cl, cm : ndarray
        Coefficient table: angles [rad] and C_D, C_L (per B), C_M (per B^2) [-].
    out_D, out_L, out_M : ndarray
        Output: drag (+y) [N/m], lift (+z) [N/m], moment (nose-up) [N m/m].

    Notes
    -----
    The inflow angle's cosine and sine are taken from the relative velocity itself
    (v_y / |v|, v_z / |v|) rather than from the angle: the same quantities without two
    transcendental calls per point (this loop runs every fixed-point pass of every step).
    """
    same_point = m_D == m_L and m_L == m_M
    for k in range(u.size):
        vy = U + u[k] - p_dot[k]
        if same_point:
            # one reference point for all three forces: one inflow angle and pressure
            angle, qB, cphi, sphi = _inflow_point(
                vy, w[k] - h_dot[k] + m_D * B * alpha_dot[k], alpha[k], rho, B, alpha_s
            )
            lo, t = _bracket(angle, grid)
            out_D[k], out_L[k], out_M[k] = _forces_point(lo, t, qB, cphi, sphi, B, cd, cl, cm)
            continue
        vz_d = w[k] - h_dot[k] + m_D * B * alpha_dot[k]
        vz_l = w[k] - h_dot[k] + m_L * B * alpha_dot[k]
        vz_m = w[k] - h_dot[k] + m_M * B * alpha_dot[k]
        v2_d = vy * vy + vz_d * vz_d
        v2_l = vy * vy + vz_l * vz_l
        v2_m = vy * vy + vz_m * vz_m
        f_d = 0.5 * rho * v2_d * B * _interp(alpha_s + alpha[k] + np.arctan2(vz_d, vy), grid, cd)
        f_l = 0.5 * rho * v2_l * B * _interp(alpha_s + alpha[k] + np.arctan2(vz_l, vy), grid, cl)
        out_M[k] = 0.5 * rho * v2_m * B * B * _interp(alpha_s + alpha[k] + np.arctan2(vz_m, vy), grid, cm)
        inv_d = 1.0 / np.sqrt(v2_d)
        inv_l = 1.0 / np.sqrt(v2_l)
        out_D[k] = f_d * vy * inv_d - f_l * vz_l * inv_l
        out_L[k] = f_l * vy * inv_l + f_d * vz_d * inv_d


@_compiled
def linearised_forces(U, u, w, h_dot, p_dot, alpha, alpha_dot, rho, B, m_D, m_L, m_M, c0, c1, out_D, out_L, out_M):
    """First-order quasi-steady forces about the mean state (in place).

    Parameters are those of :func:`quasi_steady_forces`, with the table replaced by
    ``c0`` = (C_D, C_L, C_M) [-] and ``c1`` = their slopes [1/rad] at the static angle.
    Output drag and lift in [N/m], moment in [N m/m].
    """
    q = 0.5 * rho * U * U
    for k in range(u.size):
        du = 2.0 * (u[k] - p_dot[k]) / U
        phi_d = (w[k] - h_dot[k] + m_D * B * alpha_dot[k]) / U
        phi_l = (w[k] - h_dot[k] + m_L * B * alpha_dot[k]) / U
        phi_m = (w[k] - h_dot[k] + m_M * B * alpha_dot[k]) / U
        out_D[k] = q * B * (c0[0] * (1.0 + du) + c1[0] * (alpha[k] + phi_d) - c0[1] * phi_l)
        out_L[k] = q * B * (c0[1] * (1.0 + du) + c1[1] * (alpha[k] + phi_l) + c0[0] * phi_d)
        out_M[k] = q * B * B * (c0[2] * (1.0 + du) + c1[2] * (alpha[k] + phi_m))


#: column of each motion in :func:`motion_jacobian`'s output: twist, lateral rate, vertical
#: rate, twist rate
J_ALPHA, J_P_DOT, J_H_DOT, J_ALPHA_DOT = 0, 1, 2, 3


@numba.njit(cache=True, inline="always")
def _value_and_slope(lo, t, held, grid, values):
    """A table's value and slope in the bracket (lo, t) of :func:`_bracket`: its segment's
    slope, zero where the table is held beyond its ends."""
    if held:
        return _at(lo, t, values), 0.0
    return _at(lo, t, values), (values[lo + 1] - values[lo]) / (grid[lo + 1] - grid[lo])


@_compiled
def motion_jacobian(U, u, w, alpha, rho, B, m_D, m_L, m_M, alpha_s, grid, cd, cl, cm, out):
    """The derivatives of the non-linear quasi-steady forces with respect to the deck's
    motion, at a still deck twisted by ``alpha`` in the flow U + u, w (in place).

    With r_i = |V_i|, V_y = U + u - p_dot and V_z,i = w - h_dot + m_i B alpha_dot the module
    docstring's forces are, per unit length,
    D = 1/2 rho B (r_D V_y C_D(a_D) - r_L V_z,L C_L(a_L)),
    L = 1/2 rho B (r_L V_y C_L(a_L) + r_D V_z,D C_D(a_D)),
    M = 1/2 rho B^2 r_M^2 C_M(a_M),  a_i = alpha_s + alpha + atan2(V_z,i, V_y),
    and with d(phi)/dV_y = -V_z / r^2, d(phi)/dV_z = V_y / r^2 the derivatives follow by
    the chain rule (C' is the table segment's slope, zero where the table is held). At
    u = w = 0 they are the linearised forces' (bridgesim.bridge.buffeting.section_matrices).

    Parameters
    ----------
    U, u, w, alpha, rho, B, m_D, m_L, m_M, alpha_s, grid, cd, cl, cm
        As :func:`quasi_steady_forces` (the deck still: no rates).
    out : ndarray (points, 3, 4)
        Output: rows D [N/m], L [N/m], M [N m/m]; columns per unit twist [rad], lateral
        rate, vertical rate [m/s] and twist rate [rad/s] (:data:`J_ALPHA` ...).
    """
    half = 0.5 * rho * B
    for k in range(u.size):
        vy = U + u[k]
        a0 = alpha_s + alpha[k]
        # the still deck: one relative flow for all three reference points (V_z = w);
        # r V_y C and r V_z C of each table with their V_y, V_z and alpha derivatives
        vz = w[k]
        r2 = vy * vy + vz * vz
        r = np.sqrt(r2)
        a = a0 + np.arctan2(vz, vy)
        lo, t = _bracket(a, grid)  # one search serves the three tables
        held = a <= grid[0] or a >= grid[grid.size - 1]
        c, c1 = _value_and_slope(lo, t, held, grid, cd)
        gD_y = (vy * vy / r + r) * c - vy * vz / r * c1  # d(r V_y C_D)/dV_y
        gD_z = vy * vz / r * c + vy * vy / r * c1  # d(r V_y C_D)/dV_z
        gD_a = r * vy * c1
        hD_y = vy * vz / r * c - vz * vz / r * c1  # d(r V_z C_D)/dV_y
        hD_z = (vz * vz / r + r) * c + vy * vz / r * c1
        hD_a = r * vz * c1
        c, c1 = _value_and_slope(lo, t, held, grid, cl)
        gL_y = (vy * vy / r + r) * c - vy * vz / r * c1
        gL_z = vy * vz / r * c + vy * vy / r * c1
        gL_a = r * vy * c1
        hL_y = vy * vz / r * c - vz * vz / r * c1
        hL_z = (vz * vz / r + r) * c + vy * vz / r * c1
        hL_a = r * vz * c1
        c, c1 = _value_and_slope(lo, t, held, grid, cm)
        kM_y = 2.0 * vy * c - vz * c1  # d(r^2 C_M)/dV_y
        kM_z = 2.0 * vz * c + vy * c1
        kM_a = r2 * c1
        # V_y = U + u - p_dot; V_z,i = w - h_dot + m_i B alpha_dot
        o = out[k]
        o[0, J_ALPHA] = half * (gD_a - hL_a)
        o[0, J_P_DOT] = -half * (gD_y - hL_y)
        o[0, J_H_DOT] = -half * (gD_z - hL_z)
        o[0, J_ALPHA_DOT] = half * B * (m_D * gD_z - m_L * hL_z)
        o[1, J_ALPHA] = half * (gL_a + hD_a)
        o[1, J_P_DOT] = -half * (gL_y + hD_y)
        o[1, J_H_DOT] = -half * (gL_z + hD_z)
        o[1, J_ALPHA_DOT] = half * B * (m_L * gL_z + m_D * hD_z)
        o[2, J_ALPHA] = half * B * kM_a
        o[2, J_P_DOT] = -half * B * kM_y
        o[2, J_H_DOT] = -half * B * kM_z
        o[2, J_ALPHA_DOT] = half * B * B * m_M * kM_z


class DeckAerodynamics:
    """Forces at a fixed set of wind points for given turbulence and deck motion.

    Parameters
    ----------
    table : AeroCoefficients, optional
        Static coefficients; default :func:`greatbelt_linear`.
    params : AeroParameters, optional
        Air and section data; default the Great Belt values.
    linearised : bool
        Use the first-order expansion about the mean state instead of the full
        non-linear forces.
    """

    def __init__(
        self, table: AeroCoefficients | None = None, params: AeroParameters | None = None, linearised: bool = False
    ):
        self.table = table or greatbelt_linear()
        self.params = params or AeroParameters()
        self.linearised = linearised
        a_s = self.params.static_angle_rad
        self.c0 = np.array(self.table.at(a_s), dtype=float)
        self.c1 = np.array(self.table.slopes(a_s), dtype=float)

    def forces(self, U, u, w, h_dot, p_dot, alpha, alpha_dot):
        """Drag, lift and moment per unit length at each point.

        Parameters
        ----------
        U : float
            Mean wind speed [m/s].
        u, w : array_like
            Along-wind and vertical turbulence [m/s].
        h_dot, p_dot : array_like
            Deck vertical and lateral velocity [m/s] (broadcast to ``u``).
        alpha, alpha_dot : array_like
            Deck rotation [rad] and its rate [rad/s].

        Returns
        -------
        tuple of ndarray
            (D [N/m] along +y, L [N/m] along +z, M [N m/m] nose-up), shaped like ``u``.
        """
        # writable contiguous copies (a broadcast view is read-only): the compiled forces then
        # take the one signature the kernel compiles them for, not one more per layout
        arrays = [
            np.array(np.broadcast_to(a, np.shape(u)), dtype=float) for a in (u, w, h_dot, p_dot, alpha, alpha_dot)
        ]
        out = [np.empty(np.size(u)) for _ in range(3)]
        flat = [a.ravel() for a in arrays]
        pr = self.params
        m_d, m_l, m_m = pr.reference_offsets
        if self.linearised:
            linearised_forces(float(U), *flat, pr.air_density, pr.width_m, m_d, m_l, m_m, self.c0, self.c1, *out)
        else:
            t = self.table
            quasi_steady_forces(
                float(U),
                *flat,
                pr.air_density,
                pr.width_m,
                m_d,
                m_l,
                m_m,
                pr.static_angle_rad,
                t.alpha_rad,
                t.C_D,
                t.C_L,
                t.C_M,
                *out,
            )
        return tuple(o.reshape(np.shape(u)) for o in out)

    def heave_damping(self, U) -> float:
        """Linear-limit aerodynamic heave damping 1/2 rho U B (C_L' + C_D).

        Parameters
        ----------
        U : float
            Mean wind speed [m/s].

        Returns
        -------
        float
            Damping per unit length [N s/m^2].
        """
        return 0.5 * self.params.air_density * U * self.params.width_m * (self.c1[1] + self.c0[0])

    def angle_range_exceeded(self, U, u, w, h_dot, alpha) -> bool:
        """Whether an effective angle left the tabulated range (coefficients were held).

        Parameters
        ----------
        U : float
            Mean wind speed [m/s].
        u, w : array_like
            Turbulence [m/s].
        h_dot : array_like
            Deck vertical velocity [m/s].
        alpha : array_like
            Deck rotation [rad].

        Returns
        -------
        bool
        """
        a = self.params.static_angle_rad + np.asarray(alpha) + np.arctan2(np.asarray(w) - h_dot, U + np.asarray(u))
        return bool(np.any(a < self.table.alpha_rad[0]) or np.any(a > self.table.alpha_rad[-1]))


def trapezoid_weights(x: np.ndarray) -> np.ndarray:
    """Integration weights of the trapezoidal rule over points ``x``.

    Parameters
    ----------
    x : array_like
        Sorted positions along the deck [m], at least two.

    Returns
    -------
    ndarray
        Weights [m]; their sum is the extent of ``x``.

    Examples
    --------
    >>> trapezoid_weights([0.0, 10.0, 30.0]).tolist()
    [5.0, 15.0, 10.0]
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        raise AeroError("need at least two wind points")
    w = np.zeros_like(x)
    dx = np.diff(x)
    w[:-1] += dx / 2
    w[1:] += dx / 2
    return w


def modal_forces(D, L, M, weights, phi_h, phi_p, phi_a):
    """Generalised forces Q_j = sum_k w_k (L_k h_jk + D_k p_jk + M_k alpha_jk).

    Parameters
    ----------
    D, L, M : ndarray
        Drag [N/m], lift [N/m], moment [N m/m] at the wind points, (Nw,) or (Nw, Nt).
    weights : ndarray
        Integration weights of the wind points [m] (:func:`trapezoid_weights`).
    phi_h, phi_p, phi_a : ndarray
        Mass-normalised mode shapes at the wind points, (Nw, Nm).

    Returns
    -------
    ndarray
        (Nm,) or (Nm, Nt) generalised forces [N/sqrt(kg)].
    """
    wD, wL, wM = (weights.reshape(-1, *([1] * (np.ndim(D) - 1))) * a for a in (D, L, M))
    return phi_h.T @ wL + phi_p.T @ wD + phi_a.T @ wM
