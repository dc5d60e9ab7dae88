"""Traffic in the deck's wind: the deck's static coefficients change with the vehicles on it.

A row of vehicles on a deck changes the flow over it, and with it the deck's own drag,
lift and moment (measured with the deck and the vehicles on separate balances, as the
wind-tunnel studies of decks with vehicles do; the vehicles' own loads are
:mod:`bridgesim.vehicles.vehicle_aero`'s). The model here is linear in the amount of traffic:

* **Occupancy.** At wind point k, with tributary length [a_k, b_k] (the trapezoid rule's,
  :func:`tributary_bounds`), on side s (windward: y < 0, the side the wind comes from;
  leeward: y > 0)::

      phi_k,s = sum_v  overlap(v, [a_k, b_k]) h_v / ((b_k - a_k) h_ref)          [-]

  with overlap the length of vehicle v inside the tributary length, h_v its side area over
  its length (the mean height of its side elevation) and h_ref the height of the vehicles
  the increments refer to: a side lined end to end with vehicles of height h_ref is one
  unit of occupancy.

* **Coefficients.** With increments dC_i,s and slope increments dC_i,s' per unit occupancy
  (parameters.TRAFFIC_DECK_AERO) and a sensitivity factor ``scale``::

      C_i,k(alpha) = C_i(alpha) + scale sum_s phi_k,s [dC_i,s + dC_i,s' (alpha - alpha_s)]

  Both the full and the linearised quasi-steady forces of :mod:`bridgesim.bridge.aero` are linear
  in the coefficients, so the deck's forces become the bare deck's plus, per side, phi times
  the forces of a deck whose coefficients are the increments: that is how the kernel adds
  them (:func:`bridgesim.solver.kernel.substep_deck_forces`), without touching the bare-deck path.

Occupancy is taken at the middle of each traffic step (vehicles move < 4 m in 0.1 s,
under a tributary length of 5 m) and held over its structural substeps. One lane lined end
to end is one unit, so both lanes of a jammed side reach 2 and more: the model adds them
(no shelter of one lane by the other) [A].
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .. import parameters as P
from ..bridge.aero import AeroCoefficients, DeckAerodynamics

#: the two sides, in the order of the occupancy rows
SIDES = ("windward", "leeward")


def tributary_bounds(x) -> np.ndarray:
    """Ends of the wind points' tributary lengths (the trapezoid rule's) [m].

    Parameters
    ----------
    x : array_like
        Sorted wind-point positions [m], at least two.

    Returns
    -------
    ndarray
        ``x.size + 1`` bounds: x_0, the midpoints, x_-1; their differences are
        :func:`bridgesim.bridge.aero.trapezoid_weights`.

    Examples
    --------
    >>> tributary_bounds([0.0, 10.0, 30.0]).tolist()
    [0.0, 5.0, 20.0, 30.0]
    """
    x = np.asarray(x, dtype=float)
    return np.concatenate([x[:1], 0.5 * (x[1:] + x[:-1]), x[-1:]])


@numba.njit(cache=True)
def occupancy(front, dsign, y, vclass, active, length, height, h_ref, bounds, out):
    """Occupancy phi (2, points) of each side at each wind point, in place (module docstring).

    Parameters
    ----------
    front, dsign, y : ndarray
        Per vehicle slot: front bumper position [m], +1 eastbound (the body behind the front
        at smaller x) or -1 westbound, lateral position [m] (y < 0: windward side).
    vclass : ndarray of int
        Class index of each slot.
    active : ndarray of bool
        Slots in use.
    length, height : ndarray
        Per class: overall length [m] and mean height of the side elevation [m].
    h_ref : float
        Height of one unit of occupancy [m].
    bounds : ndarray
        Tributary bounds of the wind points (:func:`tributary_bounds`) [m].
    out : ndarray
        (2, points) output [-].
    """
    n = bounds.size - 1
    out[:, :] = 0.0
    for i in range(front.size):
        if not active[i]:
            continue
        c = vclass[i]
        if dsign[i] > 0.0:
            lo, hi = front[i] - length[c], front[i]
        else:
            lo, hi = front[i], front[i] + length[c]
        if hi <= bounds[0] or lo >= bounds[n]:
            continue
        side = 0 if y[i] < 0.0 else 1
        w = height[c] / h_ref
        k = np.searchsorted(bounds, lo, side="right") - 1
        if k < 0:
            k = 0
        while k < n and bounds[k] < hi:
            a = max(lo, bounds[k])
            b = min(hi, bounds[k + 1])
            if b > a:
                out[side, k] += w * (b - a)
            k += 1
    for k in range(n):
        span = bounds[k + 1] - bounds[k]
        if span > 0.0:
            out[0, k] /= span
            out[1, k] /= span


@dataclass(frozen=True)
class TrafficDeckAero:
    """Coefficient increments of the deck per unit occupancy, and the vehicles' geometry.

    Parameters
    ----------
    increments : ndarray
        (2, 6): per side (windward, leeward) dC_D, dC_L, dC_M [-] (per B, moment per B^2)
        and their slopes [1/rad], per unit occupancy.
    reference_height_m : float
        Side height of the vehicles of one unit of occupancy [m].
    class_length_m, class_height_m : ndarray
        Per vehicle class (parameters.VEHICLE_CLASSES order): overall length [m] and side
        area over length [m].
    scale : float
        Factor on the increments [-].
    """

    increments: np.ndarray
    reference_height_m: float
    class_length_m: np.ndarray
    class_height_m: np.ndarray
    scale: float = 1.0

    @classmethod
    def from_scenario(cls, scenario) -> TrafficDeckAero:
        """The increments of ``scenario.aero`` and the vehicle geometry of its classes (the
        side areas of parameters.VEHICLE_AERO, the SUMO lengths)."""
        a = scenario.aero
        lengths = scenario.vehicles.class_lengths()
        heights = np.array(
            [P.VEHICLE_AERO[c]["side_area_m2"] / length for c, length in zip(P.VEHICLE_CLASSES, lengths)]
        )
        return cls(
            increments=np.array([a.traffic_increments_windward, a.traffic_increments_leeward], dtype=float),
            reference_height_m=float(a.traffic_reference_height_m),
            class_length_m=np.asarray(lengths, dtype=float),
            class_height_m=heights,
            scale=float(scenario.mechanisms.traffic_deck_aero_scale),
        )

    def tables(self, grid, static_angle: float):
        """The increments as coefficient tables on ``grid`` (scale applied).

        Returns
        -------
        (cd, cl, cm, c0, c1) : ndarrays
            cd, cl, cm (2, grid) per side; c0, c1 (2, 3) the increments and their slopes at
            the static angle (the linearised forces').
        """
        grid = np.asarray(grid, dtype=float)
        inc = self.scale * self.increments
        c0, c1 = np.ascontiguousarray(inc[:, :3]), np.ascontiguousarray(inc[:, 3:])
        tab = c0[:, :, None] + c1[:, :, None] * (grid - static_angle)[None, None, :]
        return (*(np.ascontiguousarray(tab[:, i]) for i in range(3)), c0, c1)

    def effective_table(self, table: AeroCoefficients, static_angle: float, phi_windward: float, phi_leeward: float):
        """The deck's coefficient table under a uniform occupancy (the static check's).

        Parameters
        ----------
        table : AeroCoefficients
            The bare deck's.
        static_angle : float
            [rad]
        phi_windward, phi_leeward : float
            Occupancy of each side [-].

        Returns
        -------
        AeroCoefficients
        """
        cd, cl, cm, _, _ = self.tables(table.alpha_rad, static_angle)
        phi = np.array([phi_windward, phi_leeward])
        return AeroCoefficients(
            table.alpha_rad,
            table.C_D + phi @ cd,
            table.C_L + phi @ cl,
            table.C_M + phi @ cm,
            source=f"{table.source} + traffic (windward {phi_windward:g}, leeward {phi_leeward:g})",
        )

    def side_aerodynamics(self, aero: DeckAerodynamics) -> tuple[DeckAerodynamics, DeckAerodynamics]:
        """Per side, a deck whose coefficients are that side's increments (scale applied), with
        ``aero``'s air, section and linearisation: phi times its forces is the side's share
        (the Python-side static start's; the kernel uses :meth:`tables`)."""
        grid = aero.table.alpha_rad
        cd, cl, cm, _, _ = self.tables(grid, aero.params.static_angle_rad)
        return tuple(
            DeckAerodynamics(
                AeroCoefficients(grid, cd[s], cl[s], cm[s], source=f"traffic increments, {side} side"),
                aero.params,
                linearised=aero.linearised,
            )
            for s, side in enumerate(SIDES)
        )
