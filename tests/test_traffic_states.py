"""bridgesim.traffic.traffic_states against a kinematic wave built by hand (no SUMO).

Frames of one carriageway hold two uniform states on lattices: free flow upstream (density
k1, speed v1) and a standing queue downstream (density k2, speed 0), their boundary moving
at the Lighthill-Whitham-Richards speed w = (q2 - q1) / (k2 - k1). The measurements must
recover the states, the tail's speed and the queue's gaps from the vehicles alone. The SUMO
queues behind incidents and lane closures are checked against the same theory in
tests/test_incidents.py and tests/test_lane_closures.py (make verify).
"""

from __future__ import annotations

import numpy as np
import pytest

from bridgesim.traffic.frames import TrafficFrame
from bridgesim.traffic.traffic_states import jam_density, macroscopic_state, queue_tail, shock_speed, standing_gaps

K1, V1 = 0.03, 20.0  # free flow: veh/m, m/s (q1 = 0.6 veh/s)
K2 = 0.15  # the standing queue: veh/m (q2 = 0)
X0 = 1300.0  # the tail at t = 0 [m]
X_END = 1700.0  # the queue's head, where the carriageway is blocked [m]
LENGTH = 4.5  # every vehicle a car [m]
W = (0.0 - K1 * V1) / (K2 - K1)  # -5 m/s: the tail runs upstream


def _frame(t: float) -> TrafficFrame:
    tail = X0 + W * t
    free = np.arange(0.0, tail, 1.0 / K1) + (V1 * t) % (1.0 / K1)
    free = free[free < tail][::-1]
    queue = X_END - np.arange(0.0, X_END - tail, 1.0 / K2)  # standing: fixed places
    x = np.concatenate([queue, free])  # leaders first
    n = len(x)
    ints = np.zeros(n, dtype=np.int64)
    speed = np.concatenate([np.zeros(len(queue)), np.full(len(free), V1)])
    return TrafficFrame(t, np.arange(n), ints, ints, ints, np.zeros(n), x, speed)


FRAMES = [_frame(0.1 * k) for k in range(601)]


def test_the_states_either_side_of_the_tail_are_measured():
    """Density and speed of each lattice; the density within 3 % (a lattice over a stretch
    counts within one vehicle of k L, averaged over the frames as it slides)."""
    k, q, v = macroscopic_state(FRAMES, 0, (0.0, 900.0), (0.0, 60.0))
    assert v == pytest.approx(V1, rel=1e-12) and k == pytest.approx(K1, rel=0.03) and q == pytest.approx(k * v)
    k2, q2, v2 = macroscopic_state(FRAMES, 0, (1300.0, 1600.0), (0.0, 60.0))
    assert v2 == 0.0 and q2 == 0.0 and k2 == pytest.approx(K2, rel=0.03)
    with pytest.raises(ValueError, match="no frame"):
        macroscopic_state(FRAMES, 0, (0.0, 900.0), (100.0, 200.0))


def test_the_tail_moves_at_the_kinematic_wave_speed():
    """The tail read frame by frame lies within one queue spacing (1/k2) of X0 + w t; its
    fitted speed and the shock speed of the measured states equal w within 3 %."""
    t, tail = queue_tail(FRAMES, 0, x_block=X_END + 1.0)
    assert np.all(np.abs(tail - (X0 + W * t)) <= 1.0 / K2)
    assert np.polyfit(t, tail, 1)[0] == pytest.approx(W, rel=0.03)
    upstream = macroscopic_state(FRAMES, 0, (0.0, 900.0), (0.0, 60.0))
    queue = macroscopic_state(FRAMES, 0, (1300.0, 1600.0), (0.0, 60.0))
    assert shock_speed(upstream, queue) == pytest.approx(W, rel=0.03)


def test_standing_gaps_are_the_spacing_less_the_length_and_the_jam_density_their_inverse():
    gaps = standing_gaps(FRAMES[:1], 0, [LENGTH])
    assert len(gaps) == len(FRAMES[0].x[FRAMES[0].speed == 0]) - 1 and np.allclose(gaps, 1.0 / K2 - LENGTH, rtol=1e-9)
    assert jam_density([1.0], [LENGTH], lanes=1, standstill_gap_m=1.0 / K2 - LENGTH) == pytest.approx(K2)
