"""Incidents (``[[traffic.incidents]]``): a vehicle that stops on the deck, by SUMO's own
stop, and the traffic behind it by SUMO's own car following and lane changing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bridgesim.config import ScenarioError, load_scenario
from bridgesim.seeds import seed_streams
from bridgesim.traffic.sumo import session_for

SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"
INCIDENT = {"direction": "eastbound", "lane": 0, "x_m": 1347.0, "start_s": 10.0, "duration_s": 20.0}


def _scenario(incidents, **traffic):
    overrides = {"duration_s": 60.0, "solver": {"run_up_s": 0.0}, "traffic": {"incidents": incidents, **traffic}}
    return load_scenario(SMOKE, overrides=overrides)


def _frames(scenario):
    """Every frame of realisation 0's session, and the session's events."""
    session = session_for(scenario, 70.0, seed_streams(scenario.seed, 0))
    with session:
        frames = [session.frame()] + [session.step() for _ in range(int(round(scenario.duration_s / 0.1)))]
        return frames, session.stats.events, session.n_vehicle_ids


def test_the_stopped_vehicle_stands_for_its_duration_and_traffic_goes_round_it():
    """The incident's vehicle (id after the demand's) is asked for at t = 10 s, appears at
    x = 1347 m in lane 0 when SUMO finds the place free, stands still there (front within
    1 mm of x, speed 0) for its 20 s, then drives on;
    no other vehicle passes through it in its lane while it stands; the events say when.
    The same seed gives the same frames; with no incidents the other vehicles' frames up to
    the incident are the same as with it (an incident changes nothing before it starts)."""
    sc = _scenario([INCIDENT])
    frames, events, n_ids = _frames(sc)
    vid = n_ids - 1
    at = {}
    for f in frames:
        k = np.flatnonzero(f.vehicle_id == vid)
        if k.size:
            at[round(f.t, 3)] = (f.x[k[0]], f.speed[k[0]], f.lane[k[0]])
    standing = [t for t, (x, v, lane) in at.items() if abs(x - 1347.0) < 1e-3 and v == 0.0 and lane == 0]
    assert [e["event"] for e in events] == ["incident_requested", "incident_stopped"]
    requested, stopped = events[0]["t"], events[1]["t"]
    assert requested == pytest.approx(10.0, abs=0.11) and events[1]["vehicle_id"] == vid
    # SUMO inserts it when the place is free (a vehicle may be passing there): the event
    # says when; this seed's wait is measured, not assumed
    assert 10.0 <= stopped < 20.0
    assert min(at) == pytest.approx(stopped, abs=1e-9)
    assert min(standing) == pytest.approx(stopped, abs=1e-9)
    assert max(standing) == pytest.approx(stopped + 20.0, abs=0.21)  # SUMO's stop lasts its duration
    assert max(at) > stopped + 21.0 and at[max(at)][0] > 1347.0 + 5.0  # then it drives on
    # nobody drives through it: in lane 0 eastbound, no front within its length behind 1347 m
    for f in frames:
        if stopped + 0.1 <= f.t <= stopped + 19.9:
            others = (f.vehicle_id != vid) & (f.direction == 0) & (f.lane == 0)
            assert not np.any((f.x[others] > 1347.0 - 16.5) & (f.x[others] <= 1347.0)), f.t
    again, events_again, _ = _frames(sc)
    assert events_again == events
    assert all(np.array_equal(a.x, b.x) and np.array_equal(a.vehicle_id, b.vehicle_id) for a, b in zip(frames, again))
    plain, plain_events, plain_ids = _frames(_scenario([]))
    assert plain_events == [] and plain_ids == n_ids - 1
    for a, b in zip(frames, plain):
        if a.t < 10.0:
            assert np.array_equal(a.x, b.x) and np.array_equal(a.vehicle_id, b.vehicle_id)


def test_a_realisation_records_the_incident_and_carries_the_stopped_truck(tmp_path):
    """A T run with the incident: the traffic_events table holds the events (in the recorded
    window's time), and the stopped truck crossed the deck as a vehicle of the coupled
    model (it is in vehicle_summary)."""
    from bridgesim.results.tables import read_table
    from bridgesim.studies.realisation import run_realisation

    sc = _scenario([INCIDENT])
    run_realisation(sc, "T", 0, out_dir=tmp_path)
    events = read_table(tmp_path, "traffic_events").sort_values("t", kind="stable").to_dict("records")
    assert [e["event"] for e in events] == ["incident_requested", "incident_stopped"]
    assert 10.0 <= events[1]["t"] < 20.0
    assert events[1]["x"] == INCIDENT["x_m"] and events[1]["lane"] == INCIDENT["lane"]
    summary = read_table(tmp_path, "vehicle_summary")
    assert events[1]["vehicle_id"] in set(summary["vehicle_id"])


def test_incidents_are_checked_before_work():
    with pytest.raises(ScenarioError, match=r"traffic.incidents\[0\].start_s = 90 s: after the recorded window"):
        _scenario([{**INCIDENT, "start_s": 90.0}])
    with pytest.raises(ScenarioError, match="x_m"):
        _scenario([{**INCIDENT, "x_m": 3000.0}])
    with pytest.raises(ScenarioError, match="vclass"):
        _scenario([{**INCIDENT, "vclass": "tram"}])
    with pytest.raises(ScenarioError, match="lane"):
        _scenario([{**INCIDENT, "lane": 2}])


@pytest.mark.verify
def test_the_queue_behind_a_blocked_lane_grows_at_the_kinematic_wave_speed_and_dissolves():
    """2,083 veh/h eastbound (100,000 veh/day, flat), the slow lane blocked at midspan from
    t = 30 s for 300 s. The tail of the queue (the most upstream vehicle slower than 5 m/s)
    runs upstream at the shock speed kinematic-wave theory gives from the simulated states,
    w = (q_queue - q_upstream) / (k_queue - k_upstream), within 25 % (the queue is not one
    homogeneous state: it is denser where the lanes merge and its tail is read by a speed
    threshold); the queue's density lies below the jam density of the car-following
    parameters (lengths plus the 2 m standstill gap) and above half of it; the standing
    vehicles keep at least that gap, and gaps within the measured range; after the lane
    reopens the queue dissolves from its head, which recedes upstream, and by t = 600 s the
    deck holds a tenth of the slow vehicles it held at the peak."""
    from bridgesim import parameters as P
    from bridgesim.traffic.traffic_states import jam_density, macroscopic_state, queue_tail, shock_speed, standing_gaps

    incident = {**INCIDENT, "start_s": 30.0, "duration_s": 300.0}
    sc = load_scenario(
        SMOKE,
        overrides={
            "duration_s": 600.0,
            "solver": {"run_up_s": 0.0},
            "traffic": {"incidents": [incident], "daily_volume": 100_000.0},
        },
    )
    frames, events, n_ids = _frames(sc)
    vid = n_ids - 1
    stopped = events[1]["t"]
    upstream = macroscopic_state(frames, 0, (0.0, 1200.0), (0.0, 30.0), exclude=[vid])
    queue = macroscopic_state(frames, 0, (800.0, 1300.0), (200.0, 300.0), exclude=[vid])
    predicted = shock_speed(upstream, queue)
    t, tail = queue_tail(frames, 0, 1347.0)
    growing = ~np.isnan(tail) & (t > stopped + 30.0) & (t < stopped + 290.0)
    measured = np.polyfit(t[growing], tail[growing], 1)[0]
    assert predicted < -1.0  # a queue that grows upstream, at metres per second
    assert measured == pytest.approx(predicted, rel=0.25), (measured, predicted)
    lengths = sc.vehicles.class_lengths()
    k_jam = jam_density(sc.traffic.composition.as_array(), lengths, lanes=2)
    assert 0.5 * k_jam < queue[0] <= k_jam, (queue[0], k_jam)
    # the vehicles standing in the queue: none closer than the model's standstill distance
    # (SUMO's Wiedemann ax, 2.0 m net), and their gaps within the range measured in motorway
    # queues (0.8-4.7 m, parameters.MEASURED_STANDSTILL_GAP_RANGE_M). Measured here: 616
    # samples (standing pair x frame), least 3.4 m, median 4.3 m (the upper tail holds pairs far apart, each
    # standing at its own stop-and-go wave): SUMO's vehicles stop short of ax, so the queue's
    # jam density is below the parameters' (0.25 veh/m over two lanes)
    gaps = standing_gaps(frames, 0, lengths, x_range=(0.0, 1340.0))
    lo, hi = P.MEASURED_STANDSTILL_GAP_RANGE_M
    assert gaps.size > 100, gaps.size
    assert gaps.min() >= P.WIEDEMANN_STANDSTILL_GAP_M - 0.2, gaps.min()  # Wiedemann may violate it slightly
    assert lo <= np.median(gaps) <= hi, np.percentile(gaps, [5, 50, 95])
    # dissolving once the lane reopens: the queue's head (its most downstream slow vehicle)
    # recedes upstream from the incident and the slow vehicles on the deck fall from their
    # peak to a tenth of it by the end of the record
    slow_on_deck, head = {}, {}
    for f in frames:
        on = (f.direction == 0) & (f.x >= 0.0) & (f.x <= P.DECK_LENGTH_M) & (f.vehicle_id != vid) & (f.speed < 5.0)
        slow_on_deck[round(f.t, 1)] = int(on.sum())
        head[round(f.t, 1)] = f.x[on].max() if on.any() else -np.inf
    peak = max(n for t_, n in slow_on_deck.items() if t_ <= stopped + 300.0)
    assert peak > 100 and slow_on_deck[600.0] <= 0.1 * peak, (peak, slow_on_deck[600.0])
    assert head[400.0] < 1347.0 - 250.0 and head[600.0] < 200.0  # measured: 1046 m and 71 m (-4.7 m/s)


def test_a_replayed_recording_carries_the_incident_and_its_events(tmp_path):
    """The attribution's recorded traffic (run_study's ``frames_dir``) keeps SUMO's events: a
    T run with the incident replayed from its recording writes the same traffic_events
    rows, counts and numbers as the run that stepped SUMO."""
    import json
    import sys

    from bridgesim.results.tables import read_table
    from bridgesim.studies.study import run_study

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from reference_results import digests

    sc = _scenario([INCIDENT])
    frames = tmp_path / "frames"
    by_sumo = run_study([sc], ["T"], [0], tmp_path / "by_sumo", progress=False, frames_dir=frames)
    replayed = run_study([sc], ["T"], [0], tmp_path / "replayed", progress=False, frames_dir=frames)
    assert "traffic_replayed" not in by_sumo[0].timing and replayed[0].timing["traffic_replayed"] == 1.0

    def events(out):  # a DataFrame: NaN readings (no anemometer) compare equal there
        return read_table(out, "traffic_events").sort_values("t", kind="stable").reset_index(drop=True)

    assert list(events(tmp_path / "replayed")["event"]) == ["incident_requested", "incident_stopped"]
    assert events(tmp_path / "replayed").equals(events(tmp_path / "by_sumo"))
    assert json.dumps(replayed[0].traffic_events) == json.dumps(by_sumo[0].traffic_events)
    assert digests(tmp_path / "replayed") == digests(tmp_path / "by_sumo")
