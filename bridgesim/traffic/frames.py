"""Traffic frames: the vehicles near the deck at one traffic step.

This module is neutral ground between the traffic simulation (:mod:`bridgesim.traffic.sumo`,
which fills frames from SUMO) and the coupled solver (:mod:`bridgesim.solver.coupling`, which
reads them): neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrafficFrame:
    """Vehicles near the deck at one traffic step (struct of arrays, one row a vehicle).

    Attributes
    ----------
    t : float
        Time of the frame [s]; 0 at the start of the recorded window.
    vehicle_id : ndarray of int64
        Vehicle id (row of the demand table).
    vclass : ndarray of int
        Class index into :data:`bridgesim.parameters.VEHICLE_CLASSES`.
    direction : ndarray of int
        0 eastbound (+x), 1 westbound (-x).
    lane : ndarray of int
        SUMO lane index, 0 the slow (outer) lane.
    y : ndarray of float
        Lateral offset of the vehicle centreline on the deck [m] (+y downwind),
        continuous through lane changes.
    x : ndarray of float
        Front bumper in deck coordinates [m] from the west anchorage; the vehicle extends
        its length behind it along its direction of travel.
    speed : ndarray of float
        Speed along the direction of travel [m/s] (not signed).
    accel : ndarray of float or None
        Acceleration along the direction of travel [m/s^2], when read.
    """

    t: float
    vehicle_id: np.ndarray
    vclass: np.ndarray
    direction: np.ndarray
    lane: np.ndarray
    y: np.ndarray
    x: np.ndarray
    speed: np.ndarray
    accel: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.vehicle_id)


def empty_frame(t: float) -> TrafficFrame:
    """A frame without vehicles at time ``t`` [s] (wind-only runs, still traffic)."""
    z, e = np.zeros(0, dtype=np.int64), np.zeros(0)
    return TrafficFrame(t=t, vehicle_id=z, vclass=z, direction=z, lane=z, y=e, x=e, speed=e)
