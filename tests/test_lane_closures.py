"""Lane closures (``[[traffic.lane_closures]]``) and the peak-hour demand: a lane closed over
a stretch by libsumo on split window edges, the queue SUMO forms behind it, and the flow
the carriageway carries at the record peak hour."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.config import load_scenario
from bridgesim.seeds import seed_streams
from bridgesim.traffic.sumo import DEFAULT_LAYOUT, RoadLayout, build_network, session_for

SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"
CLOSURE = {"direction": "eastbound", "lane": 0, "x_start_m": 1247.0, "x_end_m": 1347.0}


def _frames(scenario, limit_kmh=70.0):
    session = session_for(scenario, limit_kmh, seed_streams(scenario.seed, 0))
    with session:
        frames = [session.frame()] + [session.step() for _ in range(int(round(scenario.duration_s / 0.1)))]
        return frames, session.stats, session


def test_the_layout_splits_both_carriageways_and_finds_every_position():
    """The split network has the window edges end to end at the splits (lengths from
    sumolib equal to the bounds' differences to 1e-9 m), no internal junction lanes, and the
    edge and lane position of any x agree with the edge's shape; with no splits the layout
    builds the default network (the reference digests hold the results to it)."""
    import sumolib

    layout = RoadLayout((100.0, 1347.0, 2700.0))
    net = sumolib.net.readNet(str(build_network(layout=layout)), withInternal=True)
    bounds = layout.window_bounds_m
    for d in (0, 1):
        edges = layout.bridge_edges(d)
        assert len(edges) == 4 and edges[0] == ("east_bridge", "west_bridge")[d]
        widths = np.diff(bounds) if d == 0 else -np.diff(bounds[::-1])
        lengths = [net.getEdge(e).getLength() for e in edges]
        assert np.allclose(lengths, widths, atol=1e-9)
        for x in (-150.0, 99.0, 100.0, 1000.0, 1347.0, 2699.0, 2850.0):
            k, pos = layout.edge_at(d, x)
            shape = net.getEdge(edges[k]).getLanes()[0].getShape()
            along = shape[0][0] + (pos if d == 0 else -pos)
            assert along == pytest.approx(x, abs=1e-9) and 0.0 <= pos <= lengths[k] + 1e-9
    assert not [e for e in net.getEdges(withInternal=True) if e.getFunction() == "internal"]
    assert layout.edges_within(0, 100.0, 1347.0) == ("east_bridge.1",)
    assert layout.edges_within(1, 100.0, 2700.0) == ("west_bridge.2", "west_bridge.1")
    assert build_network(layout=DEFAULT_LAYOUT) == build_network()


def test_a_flow_per_direction_is_traffic_even_without_a_daily_volume():
    """hourly_flow_veh_h replaces daily_volume x profile: a scenario with a daily volume of 0
    and the peak flows has traffic (its T and WT runs run SUMO) at those flows."""
    from bridgesim.studies.realisation import plan

    sc = load_scenario(SMOKE, {"traffic": {"daily_volume": 0.0, "hourly_flow_veh_h": list(P.PEAK_HOUR_FLOW_VEH_H)}})
    assert plan(sc, "WT", 0).has_traffic and not plan(sc, "W", 0).has_traffic
    assert sc.traffic.arrival_rates() == pytest.approx([f / 3600.0 for f in P.PEAK_HOUR_FLOW_VEH_H], rel=1e-15)
    assert sc.traffic.hourly_volume() == pytest.approx(sum(P.PEAK_HOUR_FLOW_VEH_H), rel=1e-15)


@pytest.mark.verify
def test_a_closed_lane_empties_queues_the_traffic_and_reopens():
    """The eastbound slow lane closed over 1247-1347 m from t = 30 s for 300 s at 100,000
    veh/day: no vehicle enters the closed stretch in that lane while it is closed (those
    inside at the closing drive out within 30 s), the queue behind it grows upstream at the
    kinematic-wave speed of the simulated states within 25 % (as for a broken-down vehicle,
    tests/test_incidents.py), its density lies between three times the upstream density and
    the jam density, and after the reopening the slow lane carries traffic through the stretch
    again and the queue dissolves. The events say when; the same seed gives the same frames."""
    from bridgesim.traffic.traffic_states import jam_density, macroscopic_state, queue_tail, shock_speed

    closure = {**CLOSURE, "start_s": 30.0, "duration_s": 300.0}
    sc = load_scenario(
        SMOKE,
        overrides={
            "duration_s": 600.0,
            "solver": {"run_up_s": 0.0},
            "traffic": {"lane_closures": [closure], "daily_volume": 100_000.0},
        },
    )
    frames, stats, session = _frames(sc)
    assert [(e["event"], e["t"]) for e in stats.events] == [("lane_closed", 30.0), ("lane_opened", 330.0)]
    assert stats.teleports == 0 and stats.collisions == 0

    def in_stretch(f):  # fronts past the stretch's first metre: a vehicle may stand at its start
        return (f.direction == 0) & (f.lane == 0) & (f.x > closure["x_start_m"] + 1.0) & (f.x < closure["x_end_m"])

    inside = {round(f.t, 1): set(f.vehicle_id[in_stretch(f)]) for f in frames}
    at_closing = inside[30.0]
    for t, ids in inside.items():
        if 30.0 < t <= 330.0:
            assert ids <= at_closing, (t, ids - at_closing)  # nobody new in the closed lane
        if 60.0 <= t <= 330.0:
            assert not ids, (t, ids)
    assert any(inside[t] for t in inside if 340.0 <= t <= 400.0)  # used again once open

    upstream = macroscopic_state(frames, 0, (0.0, 1100.0), (0.0, 30.0))
    # the state behind the tail: where the tail has passed (it crosses 900 m by about 140 s
    # and 300 m by about 230 s). Nearer the closure the traffic is not queued but merging
    # into the open lane at 8-10 m/s (0.04 veh/m over 1000-1240 m): the bottleneck's
    # discharge, not the queue
    queue = macroscopic_state(frames, 0, (300.0, 900.0), (230.0, 330.0))
    predicted = shock_speed(upstream, queue)
    t, tail = queue_tail(frames, 0, closure["x_end_m"])
    growing = ~np.isnan(tail) & (t > 60.0) & (t < 320.0)
    measured = np.polyfit(t[growing], tail[growing], 1)[0]
    assert predicted < -1.0
    assert measured == pytest.approx(predicted, rel=0.25), (measured, predicted)
    k_jam = jam_density(sc.traffic.composition.as_array(), sc.vehicles.class_lengths(), lanes=2)
    # a congested state that still moves (measured 0.116 veh/m at 2.8 m/s; the closure
    # discharges about 0.33 veh/s, against 0.11 past a stopped vehicle): denser than three
    # times the free flow, below the jam density
    assert 3.0 * upstream[0] < queue[0] < k_jam and queue[2] < 5.0, (queue, upstream, k_jam)
    slow = {round(f.t, 1): int(((f.direction == 0) & (f.x >= 0) & (f.x <= P.DECK_LENGTH_M) & (f.speed < 5)).sum())
            for f in frames}  # fmt: skip
    peak = max(n for t_, n in slow.items() if t_ <= 330.0)
    assert peak > 50 and slow[600.0] <= 0.1 * peak, (peak, slow[600.0])  # measured 93 and 0
    again, stats_again, _ = _frames(sc)
    assert stats_again.events == stats.events
    assert all(np.array_equal(a.x, b.x) and np.array_equal(a.vehicle_id, b.vehicle_id) for a, b in zip(frames, again))


@pytest.mark.parametrize("limit_kmh", [70.0, 90.0, 110.0])
@pytest.mark.verify
def test_the_peak_hour_flows_through_at_its_demand_or_at_the_measured_capacity(limit_kmh):
    """At the record peak hour (parameters.PEAK_HOUR_FLOW_VEH_H: 2,920 veh/h westbound,
    1,282 eastbound), after a 300 s warm-up, the vehicles crossing midspan in 600 s equal
    the demand within three Poisson standard deviations in each direction at the 70 and
    90 km/h limits (measured 230/487 and 226/481 against 214/487), with only the few
    vehicles of a Poisson burst waiting to be inserted. At 110 km/h the westbound
    carriageway does not carry it: 431 crossings (2,590 veh/h, 11 % below the demand) with
    73 vehicles waiting at the insertion point, the capacity of SUMO's Wiedemann vehicles at
    that speed (wider gaps), reported as it is, not corrected (docs/traffic_states.md)."""
    sc = load_scenario(
        SMOKE,
        overrides={
            "duration_s": 600.0,
            "solver": {"run_up_s": 0.0},
            "traffic": {"hourly_flow_veh_h": list(P.PEAK_HOUR_FLOW_VEH_H), "warmup_s": 300.0},
        },
    )
    frames, stats, _ = _frames(sc, limit_kmh)
    crossed = [set(), set()]
    for a, b in zip(frames, frames[1:]):
        for d, sign in ((0, 1.0), (1, -1.0)):
            ia = dict(zip(a.vehicle_id[a.direction == d], a.x[a.direction == d]))
            for vid, x in zip(b.vehicle_id[b.direction == d], b.x[b.direction == d]):
                if vid in ia and sign * (ia[vid] - P.MIDSPAN_X_M) < 0.0 <= sign * (x - P.MIDSPAN_X_M):
                    crossed[d].add(vid)
    expected = [flow * sc.duration_s / 3600.0 for flow in P.PEAK_HOUR_FLOW_VEH_H]
    within = [abs(len(c) - e) < 3.0 * np.sqrt(e) for c, e in zip(crossed, expected)]
    assert stats.teleports == 0 and stats.collisions == 0, stats
    assert within[0], (len(crossed[0]), expected[0])  # eastbound, 1,282 veh/h: always carried
    if limit_kmh <= 90.0:
        assert within[1] and stats.backlog_max <= 25, (len(crossed[1]), expected[1], stats.backlog_max)
    else:  # the measured capacity: below the demand, the rest waiting to enter
        assert len(crossed[1]) < expected[1] - 2.0 * np.sqrt(expected[1]) and stats.backlog_max > 40, (
            len(crossed[1]),
            stats.backlog_max,
        )
