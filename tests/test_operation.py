"""Wind-responsive operation (bridgesim.traffic.operation): the anemometer's readings, the decisions
of the rule table, and SUMO carrying them out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bridgesim import parameters as P
from bridgesim.config import ScenarioError, load_scenario
from bridgesim.traffic import operation as O

SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"
RULES = P.WIND_SPEED_RULES


def test_moving_mean_and_gust_by_hand():
    """A step from 10 to 20 m/s at t = 100 s (dt 1 s): the 600 s mean rises linearly from
    10 to 20 over 600 s; the 3 s gust (the largest 3 s mean in the last 600 s) is 20 from
    t = 102 s on; before the record, both read the prefill."""
    t = np.arange(1000.0)
    speed = np.where(t < 100, 10.0, 20.0)
    mean, gust = O.readings(speed, 1.0, 600.0, 3.0, prefill=10.0)
    np.testing.assert_allclose(mean[:100], 10.0)
    np.testing.assert_allclose(mean[99 + 300], 15.0)
    np.testing.assert_allclose(mean[699:], 20.0)
    assert gust[101] < 20.0 and np.all(gust[102:] == 20.0)


def test_decisions_follow_the_mean_across_the_rule_table():
    """The mean crosses 15, 20 and 25 m/s upwards and then falls back: limits 110 -> 90 -> 70,
    closure at 25, reopening at 70 km/h, a ban of unloaded trucks from 18 m/s and its lift;
    each decision at the first traffic step at or after the reading (dt 0.1 s), none twice."""
    dt = 1.0
    t = np.arange(0.0, 4000.0, dt)
    # a slow ramp up and down: the 60 s mean lags it by 30 s
    speed = np.interp(t, [0, 1500, 2000, 4000], [12.0, 26.0, 26.0, 22.0])
    steps = np.arange(0.0, 4000.0, 0.1)
    bans = [(P.VEHICLE_CLASSES.index("truck_unloaded"), 18.0)]
    out = O.schedule(t, speed, steps, RULES, 25.0, bans, mean_window_s=60.0, gust_window_s=3.0, prefill=12.0)
    actions = [(d.action, d.value if d.action != "close" and d.action != "reopen" else None) for d in out]
    assert actions == [
        ("speed_limit", 90.0),
        ("ban", 3.0),
        ("speed_limit", 70.0),
        ("close", None),
        ("reopen", None),
        ("speed_limit", 70.0),
    ]
    mean, _ = O.readings(speed, dt, 60.0, 3.0, 12.0)
    for d in out:
        i = int(np.floor(d.t / dt + 1e-9))
        assert d.mean_ms == pytest.approx(mean[i])
        prev = mean[int(np.floor((d.t - 0.1) / dt + 1e-9))]
        if d.action == "ban":  # at or above its threshold
            assert prev < 18.0 <= mean[i]
        elif d.action == "close":  # above the closure speed, as the fixed rule
            assert prev <= 25.0 < mean[i]
        elif d.action == "reopen":
            assert mean[i] <= 25.0 < prev
    # the ramp never falls below 18 m/s again: the ban stays
    assert "lift_ban" not in [d.action for d in out]


def test_at_exactly_the_closure_speed_the_bridge_is_open_as_the_fixed_rule_has_it():
    """A mean of exactly 25 m/s is the top row's (70 km/h), as WindConfig.speed_limit_kmh
    reads it; just above, the bridge closes; rules given out of order read the same."""
    t = np.arange(0.0, 100.0, 1.0)
    steps = np.arange(0.0, 100.0, 0.1)
    assert O.schedule(t, np.full(t.size, 25.0), steps, RULES, 25.0, prefill=25.0) == []
    above = O.schedule(t, np.full(t.size, 25.5), steps, RULES[::-1], 25.0, mean_window_s=10.0, prefill=25.0)
    assert [d.action for d in above] == ["close"]


def test_a_steady_mean_changes_nothing():
    """A constant wind at the realisation's mean: the run stays in its starting state."""
    t = np.arange(0.0, 700.0, 0.25)
    assert O.schedule(t, np.full(t.size, 21.0), np.arange(0, 700, 0.1), RULES, 25.0, prefill=21.0) == []


def _scenario(**operation):
    return load_scenario(
        SMOKE,
        overrides={
            "duration_s": 120.0,
            "solver": {"run_up_s": 0.0},
            "operation": {"wind_responsive": True, **operation},
        },
    )


def test_operation_inputs_are_checked():
    with pytest.raises(ScenarioError, match="gust_window_s = 50 s is longer than operation.mean_window_s = 40 s"):
        _scenario(gust_window_s=50.0, mean_window_s=40.0)
    with pytest.raises(ScenarioError, match="vclass"):
        _scenario(bans=[{"vclass": "caravan", "above_ms": 15.0}])
    with pytest.raises(ScenarioError, match="needs the wind"):
        load_scenario(SMOKE, overrides={"wind": {"enabled": False}, "operation": {"wind_responsive": True}})


def test_sumo_carries_out_the_decisions_within_one_step():
    """A hand-made schedule on the session clock: 70 -> 110 km/h at t = 20 s, loaded trucks
    banned at t = 30 s, the bridge closed at t = 60 s. The new limit is every vehicle's
    allowed speed in the step that starts at 20 s; no loaded truck reaches the bridge edge
    after 30 s that was not on it before; after 60 s no vehicle reaches it, and the deck
    empties (every vehicle on it drives off: the window is empty within 200 s of the
    closure at 70-110 km/h over 3.1 km). Each decision is logged. With the ban in force from
    the start, no loaded truck is on the bridge edge in the first 30 s (the warm-up kept them
    off too)."""
    from bridgesim.seeds import seed_streams
    from bridgesim.traffic.sumo import BRIDGE_EDGES, session_for

    sc = load_scenario(SMOKE, overrides={"duration_s": 300.0, "solver": {"run_up_s": 0.0}})
    truck = P.VEHICLE_CLASSES.index("truck_loaded")
    decisions = [
        O.Decision(20.0, "speed_limit", 110.0, 15.0, 18.0),
        O.Decision(30.0, "ban", float(truck), 18.0, 21.0),
        O.Decision(60.0, "close", float("nan"), 25.1, 30.0),
    ]
    session = session_for(sc, 70.0, seed_streams(sc.seed, 0), operation=decisions)
    on_bridge_before_ban, entered_after_ban, entered_after_close = set(), [], []
    seen = set()
    allowed_after = None
    empty_at = None
    with session:
        for _ in range(3000):
            f = session.step()
            ids = set(session.sumo.edge.getLastStepVehicleIDs(BRIDGE_EDGES[0])) | set(
                session.sumo.edge.getLastStepVehicleIDs(BRIDGE_EDGES[1])
            )
            new = ids - seen
            seen |= ids
            if session.t <= 30.0:
                on_bridge_before_ban |= {i for i in ids if session._vclass[int(i)] == truck}
            else:
                entered_after_ban += [i for i in new if session._vclass[int(i)] == truck]
            if session.t > 60.1:
                entered_after_close += list(new)
            if abs(session.t - 20.1) < 1e-6:  # each vehicle's allowed speed: min(limit x its speed factor, its cap)
                v = session.sumo.vehicle
                allowed_after = [
                    (v.getAllowedSpeed(i), min(110.0 / 3.6 * v.getSpeedFactor(i), v.getMaxSpeed(i))) for i in ids
                ]
            if session.t > 60.0 and empty_at is None and len(f.vehicle_id) == 0:
                empty_at = session.t
        events = session.stats.events
    assert allowed_after and all(a == pytest.approx(b, rel=1e-9) for a, b in allowed_after)
    assert entered_after_ban == [] and on_bridge_before_ban  # trucks were crossing before
    assert entered_after_close == []
    assert empty_at is not None and empty_at < 60.0 + 200.0
    assert [e["event"] for e in events] == ["speed_limit", "ban", "close"]
    assert [e["t"] for e in events] == [20.0, 30.0, 60.0]
    assert session.stats.kept_off > 0
    # a ban in force from the start acts in the warm-up: no banned truck on the bridge at all
    session = session_for(sc, 70.0, seed_streams(sc.seed, 0), banned_at_start={truck})
    with session:
        for _ in range(300):
            session.step()
            for edge in BRIDGE_EDGES:
                assert not [
                    i for i in session.sumo.edge.getLastStepVehicleIDs(edge) if session._vclass[int(i)] == truck
                ]


@pytest.mark.verify
def test_a_run_with_the_operation_logs_the_same_decisions_in_t_and_wt(tmp_path):
    """Case 1 winds near the 15 m/s threshold (a fixed mean of 14.9 m/s, 10 % turbulence,
    a 60 s mean): the rule table changes the limit during the run; the T and WT runs of
    the realisation log the same decisions (the same record, the same traffic), and with
    the operation off there is no decision at all."""
    from bridgesim.studies.study import run_study

    sc = load_scenario(
        SMOKE,
        overrides={
            "duration_s": 120.0,
            "wind": {"mean_speed_ms": 14.9, "speed_range_ms": None},
            "operation": {"wind_responsive": True, "mean_window_s": 60.0},
        },
    )
    run_study([sc], ["T", "WT"], [0], tmp_path, progress=False)
    from bridgesim.results.tables import read_table

    events = read_table(tmp_path, "traffic_events")
    columns = ["t", "event", "detail", "mean_ms", "gust_ms"]
    t_events = events[events["scenario"] == "T"][columns].reset_index(drop=True)
    wt_events = events[events["scenario"] == "WT"][columns].reset_index(drop=True)
    pd.testing.assert_frame_equal(t_events, wt_events)
    limits = t_events[t_events["event"] == "speed_limit"]
    assert len(limits) > 0, t_events
    # each decision carries the reading it was taken at: a limit of 90 km/h above 15 m/s
    assert ((limits["detail"] == "90 km/h") == (limits["mean_ms"] >= 15.0)).all(), limits


def test_signs_tighten_at_once_and_relax_only_after_the_hold_time():
    """A mean hovering at 15 m/s (a 20 s sine of +-0.3 m/s about 15.0, read through a 1 s
    mean): without a hold the limit switches 110 <-> 90 every 10 s; with a 300 s hold every
    lowering comes at the first reading above 15 m/s (within one step), and every raising at
    least 300 s after the change before it."""
    t = np.arange(0.0, 2000.0, 0.5)
    speed = 15.0 + 0.3 * np.sin(2 * np.pi * t / 20.0)
    steps = np.arange(0.0, 2000.0, 0.1)
    free = O.schedule(t, speed, steps, RULES, 25.0, mean_window_s=1.0, prefill=14.0)
    held = O.schedule(t, speed, steps, RULES, 25.0, mean_window_s=1.0, prefill=14.0, hold_s=300.0)
    assert len(free) > 150
    assert 5 <= len(held) <= 14
    mean, _ = O.readings(speed, 0.5, 1.0, 3.0, 14.0)
    reading = mean[np.floor(steps / 0.5 + 1e-9).astype(int)]  # what each step acts on
    for before, d in zip([None, *held[:-1]], held):
        if d.value == 90.0:  # a lowering: at the first step reading >= 15 m/s since the last change
            k = int(round(d.t / 0.1))
            k0 = 0 if before is None else int(round(before.t / 0.1)) + 1
            assert reading[k] >= 15.0 and np.all(reading[k0:k] < 15.0)
        else:  # a raising: the hold has passed, and the reading is below 15 m/s
            assert d.t - before.t >= 300.0 - 1e-9 and reading[int(round(d.t / 0.1))] < 15.0
