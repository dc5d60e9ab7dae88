"""SUMO traffic on the Great Belt carriageways, checked against the demand that drives it.

libsumo allows one simulation per process at a time, so each module-level fixture runs
its session to completion and keeps only arrays. Every test that starts a SUMO simulation is
marked slow; the network and demand checks (netconvert and Python only) are not.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.config import TrafficConfig, load_scenario
from bridgesim.seeds import seed_streams
from bridgesim.traffic.sumo import (
    BRIDGE_EDGES,
    CLASS_LENGTH_M,
    SUMO_NET_DIR,
    TrafficSession,
    build_network,
    generate_demand,
    realisation_speed_limit,
    session_for,
    simulate_traffic,
    vtypes_xml,
)

L = P.DECK_LENGTH_M
SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"


def _demand_arrays(demand):
    return [demand.depart_s, demand.direction, demand.vclass, demand.depart_lane]


def _run(limit_kmh, duration_s, seed=11, volume=P.DAILY_VOLUME_VEH, warmup=300.0, probe_free=False):
    """Run a session and reduce it to arrays (and, optionally, free-flow speed probes)."""
    cfg = TrafficConfig(daily_volume=volume, warmup_s=warmup)
    session = TrafficSession(cfg, limit_kmh, duration_s, seed, np.random.default_rng(seed))
    n_max = 0
    out = {
        "on_deck": [],
        "seen": set(),
        "max_dy": 0.0,
        "max_y_travel": 0.0,
        "frames_with_front_off": 0,
        "frames_with_approach": 0,
        "window_ok": True,
        "free": [],
    }
    last_y = {}
    y_min, y_max = {}, {}
    with session:
        sumo = session.sumo
        for k, f in enumerate(session.run()):
            deck = (f.x >= 0) & (f.x <= L)
            out["on_deck"].append(int(deck.sum()))
            out["seen"].update(f.vehicle_id[deck].tolist())
            rear = f.x - np.where(f.direction == 0, 1.0, -1.0) * CLASS_LENGTH_M[f.vclass]
            front_off = np.where(f.direction == 0, (f.x > L) & (rear < L), (f.x < 0) & (rear > 0))
            out["frames_with_front_off"] += bool(front_off.any())
            approach = np.where(f.direction == 0, f.x < 0, f.x > L)
            out["frames_with_approach"] += bool(approach.any())
            m = session.margin
            out["window_ok"] &= bool(np.all((np.maximum(f.x, rear) >= -m) & (np.minimum(f.x, rear) <= L + m)))
            for vid, y in zip(f.vehicle_id.tolist(), f.y.tolist()):
                if vid in last_y:
                    out["max_dy"] = max(out["max_dy"], abs(y - last_y[vid]))
                last_y[vid] = y
                y_min[vid] = min(y, y_min.get(vid, y))
                y_max[vid] = max(y, y_max.get(vid, y))
            if probe_free and k % 20 == 0:
                for i in np.flatnonzero(deck & (np.abs(f.accel) < 0.05)):
                    sid = str(f.vehicle_id[i])
                    leader = sumo.vehicle.getLeader(sid, 250.0)
                    if leader is None or leader[0] == "" or leader[1] > 250.0:
                        out["free"].append((int(f.vclass[i]), float(f.speed[i]), sumo.vehicle.getSpeedFactor(sid)))
            n_max = max(n_max, len(f))
    out["max_y_travel"] = max((y_max[v] - y_min[v] for v in y_max), default=0.0)
    out["on_deck"] = np.array(out["on_deck"])
    out["stats"] = session.stats
    out["demand"] = session.demand
    out["n_max"] = n_max
    return out


@pytest.fixture(scope="module")
def hour70():
    return _run(70.0, 3600.0, probe_free=True)


@pytest.fixture(scope="module")
def run110():
    return _run(110.0, 900.0, probe_free=True)


@pytest.fixture(scope="module")
def run90():
    return _run(90.0, 600.0, probe_free=True)


# --- network ---------------------------------------------------------------------------
def test_network_build_is_reproducible_and_shaped_like_the_deck(tmp_path):
    import sumolib

    a = build_network(out_dir=tmp_path / "a", force=True)
    b = build_network(out_dir=tmp_path / "b", force=True)
    assert a.read_bytes() == b.read_bytes()
    net = sumolib.net.readNet(str(a))
    for edge_id in BRIDGE_EDGES:
        edge = net.getEdge(edge_id)
        assert edge.getLaneNumber() == 2
        assert edge.getLength() == pytest.approx(L + 2 * P.NETWORK_WINDOW_MARGIN_M)
        xs = [p[0] for p in edge.getShape()]
        assert min(xs) == pytest.approx(-P.NETWORK_WINDOW_MARGIN_M)
        assert max(xs) == pytest.approx(L + P.NETWORK_WINDOW_MARGIN_M)
    for edge_id in ("east_approach", "west_approach"):
        assert net.getEdge(edge_id).getLength() == pytest.approx(P.APPROACH_LENGTH_M)
        assert P.APPROACH_LENGTH_M + P.NETWORK_WINDOW_MARGIN_M >= 1500.0
    for edge_id in ("east_exit", "west_exit"):
        assert net.getEdge(edge_id).getLength() == pytest.approx(P.EXIT_LENGTH_M)
    # lane centres in network y are the deck offsets less half the median
    east0 = net.getLane("east_bridge_0").getShape()[0][1]
    west1 = net.getLane("west_bridge_1").getShape()[0][1]
    assert east0 - P.MEDIAN_WIDTH_M / 2 == pytest.approx(P.LANE_CENTRE_Y_M[0][0], abs=1e-9)
    assert west1 + P.MEDIAN_WIDTH_M / 2 == pytest.approx(P.LANE_CENTRE_Y_M[1][1], abs=1e-9)


def test_network_is_rebuilt_only_when_stale(tmp_path):
    net = build_network(out_dir=tmp_path, force=True)
    mtime = net.stat().st_mtime_ns
    assert build_network(out_dir=tmp_path).stat().st_mtime_ns == mtime
    (tmp_path / "greatbelt.net.sha256").write_text("stale\n")
    assert build_network(out_dir=tmp_path).stat().st_mtime_ns != mtime


def test_committed_vehicle_types_match_the_parameters():
    committed = (SUMO_NET_DIR / "greatbelt.vtypes.xml").read_text()
    assert committed == vtypes_xml(TrafficConfig()), "regenerate with `make network`"
    assert committed.count('carFollowModel="Wiedemann"') == len(P.VEHICLE_CLASSES)


# --- demand ----------------------------------------------------------------------------
def test_demand_is_poisson_with_the_class_composition():
    cfg = TrafficConfig()
    horizon = 36_000.0
    d = generate_demand(cfg, horizon, np.random.default_rng(3))
    for direction in (0, 1):
        t = d.depart_s[d.direction == direction]
        rate = cfg.hourly_volume() / 3600 / 2
        gaps = np.diff(t)
        # exponential gaps: mean = 1/rate, coefficient of variation 1; standard error of the
        # mean of n exponential gaps is mean/sqrt(n): 4 sigma
        n = gaps.size
        assert abs(gaps.mean() * rate - 1) < 4 / np.sqrt(n)
        assert abs(gaps.std() / gaps.mean() - 1) < 0.05
    shares = np.bincount(d.vclass, minlength=5) / len(d)
    expected = cfg.composition.as_array()
    sigma = np.sqrt(expected * (1 - expected) / len(d))
    assert np.all(np.abs(shares - expected) < 4 * sigma + 1e-12)
    heavy = np.isin(d.vclass, [3, 4])
    assert (d.depart_lane[heavy] == 0).mean() > 0.9


@pytest.mark.parametrize("eastbound_share", [0.5, 0.3, 1.0, 0.0])
def test_demand_is_prefix_stable(eastbound_share):
    """A longer horizon's demand begins with the shorter one's: same vehicles, ids, classes,
    lanes and departure times, in both directions; what it adds departs at or after the
    shorter horizon. Horizons cross several draw chunks (about 0.32 veh/s a direction)."""
    cfg = TrafficConfig(eastbound_share=eastbound_share)
    seed = np.random.SeedSequence([2026, 0, 2, 0])
    horizons = [0.5, 7.0, 60.0, 333.3, 800.0, 2400.0, 7200.0]
    demands = [generate_demand(cfg, h, seed) for h in horizons]
    for (h1, d1), (h2, d2) in zip(zip(horizons, demands), zip(horizons[1:], demands[1:])):
        n = len(d1)
        assert len(d2) >= n
        for a, b in zip(_demand_arrays(d1), _demand_arrays(d2)):
            assert np.array_equal(a, b[:n])
        assert np.all(d2.depart_s[n:] >= h1) and np.all(d2.depart_s < h2)
        for direction in (0, 1):  # each direction's arrivals are a prefix of its own too
            t1 = d1.depart_s[d1.direction == direction]
            assert np.array_equal(t1, d2.depart_s[d2.direction == direction][: t1.size])
    longest = demands[-1]
    assert np.all(np.diff(longest.depart_s) >= 0)
    for direction, share in ((0, eastbound_share), (1, 1 - eastbound_share)):
        assert (np.count_nonzero(longest.direction == direction) > 0) == (share > 0)
    # the same seed as a Generator or a sequence, asked twice: the same demand
    again = generate_demand(cfg, horizons[-1], np.random.default_rng(np.random.SeedSequence([2026, 0, 2, 0])))
    assert all(np.array_equal(a, b) for a, b in zip(_demand_arrays(again), _demand_arrays(longest)))


def test_demand_ids_survive_a_merge_that_interleaves_the_directions():
    """The directions interleave in departure order; the id is the merged row, so a vehicle
    keeps its id when the horizon grows even though the other direction gains arrivals in
    between (assigning ids per direction before merging would shift them)."""
    cfg = TrafficConfig(eastbound_share=0.8)
    seed = np.random.SeedSequence(5)
    short, long = generate_demand(cfg, 900.0, seed), generate_demand(cfg, 1800.0, seed)
    east_short = np.flatnonzero(short.direction == 0)
    assert np.array_equal(east_short, np.flatnonzero(long.direction == 0)[: east_short.size])
    assert np.any(np.diff(short.direction) != 0)


def test_hourly_profile_scales_the_flow():
    flat = TrafficConfig().hourly_volume()
    peak = TrafficConfig(profile="weekday", hour=7).hourly_volume()
    night = TrafficConfig(profile="weekday", hour=3).hourly_volume()
    assert flat == pytest.approx(56_000 / 24)
    assert peak == pytest.approx(0.075 * 56_000, rel=1e-9)
    assert night < flat < peak


# --- session ---------------------------------------------------------------------------
@pytest.mark.verify
def test_one_hour_flow_per_direction_and_class_matches_demand(hour70):
    """Vehicles seen on the deck in one hour, against the Poisson demand.

    Over the hour every vehicle that departs during [t0 - travel time to the deck, t0 +
    3600 - ...] is on the deck for a while; the count of distinct vehicles seen on it is a
    Poisson count with mean rate * (3600 s + deck crossing time). Tolerance: 4 standard
    deviations (sqrt of the mean), so a correct model fails about once in 16,000 runs.
    """
    cfg = TrafficConfig()
    seen = np.array(sorted(hour70["seen"]))
    d = hour70["demand"]
    crossing_s = L / P.kmh_to_ms(70.0)
    window = 3600.0 + crossing_s
    for direction in (0, 1):
        for k, name in enumerate(P.VEHICLE_CLASSES):
            n = int(np.sum((d.direction[seen] == direction) & (d.vclass[seen] == k)))
            mean = cfg.hourly_volume() / 3600 / 2 * cfg.composition.as_array()[k] * window
            assert abs(n - mean) < 4 * np.sqrt(mean) + 1, (direction, name, n, mean)
        n_dir = int(np.sum(d.direction[seen] == direction))
        mean_dir = cfg.hourly_volume() / 3600 / 2 * window
        assert abs(n_dir - mean_dir) < 4 * np.sqrt(mean_dir)


@pytest.mark.verify
def test_no_collisions_or_teleports_at_study_demand(hour70, run110, run90):
    for run in (hour70, run110, run90):
        assert run["stats"].collisions == 0
        assert run["stats"].teleports == 0


@pytest.mark.parametrize("fixture,limit", [("hour70", 70.0), ("run90", 90.0), ("run110", 110.0)])
@pytest.mark.verify
def test_free_vehicles_drive_at_limit_times_speed_factor_and_trucks_at_their_cap(fixture, limit, request):
    """A vehicle with no leader within 250 m and no acceleration drives at its desired
    speed, min(limit * speedFactor, class cap). SUMO's Wiedemann free regime lets speed
    wander within a band of about 1 % around the desired speed; the tolerance is 2 %."""
    free = request.getfixturevalue(fixture)["free"]
    assert len(free) > 30
    lim = P.kmh_to_ms(limit)
    rel = []
    for vclass, speed, factor in free:
        cap = P.kmh_to_ms(P.VEHICLE_TYPES[P.VEHICLE_CLASSES[vclass]]["max_speed_kmh"])
        desired = min(lim * factor, cap)
        rel.append(speed / desired - 1)
        assert speed <= cap * 1.001
    rel = np.array(rel)
    assert np.median(np.abs(rel)) < 0.01
    assert np.percentile(np.abs(rel), 95) < 0.02
    trucks = [s for c, s, _ in free if P.VEHICLE_CLASSES[c].startswith("truck")]
    if limit > 80.0 * 1.1 and trucks:  # above the cap even for the slowest speed factor
        assert np.allclose(trucks, P.kmh_to_ms(80.0), rtol=0.02)


@pytest.mark.verify
def test_density_follows_flow_over_speed(hour70, run110):
    """Vehicles on the deck N = flow * L / v_s (v_s the space-mean speed). With the demand's
    composition, v_s is the flow-weighted harmonic mean of each class's desired speed
    min(limit * E[speedFactor], cap), so N70 / N110 = v_s(110) / v_s(70), about 1.51. The
    measured ratio also carries car-following delay (platoons drive below desired speed,
    more so at 110 km/h where trucks at 80 km/h hold cars back): tolerance 10 %."""
    shares = TrafficConfig().composition.as_array()

    def space_mean(limit):
        v = [min(limit, P.VEHICLE_TYPES[c]["max_speed_kmh"]) for c in P.VEHICLE_CLASSES]
        return 1.0 / np.sum(shares / np.array(v))

    expected = space_mean(110.0) / space_mean(70.0)
    measured = hour70["on_deck"].mean() / run110["on_deck"][1000:].mean()
    print(f"N70/N110 expected {expected:.3f}, measured {measured:.3f}")
    assert expected == pytest.approx(1.51, abs=0.02)
    assert measured == pytest.approx(expected, rel=0.10)


@pytest.mark.verify
def test_window_holds_vehicles_leaving_and_approaching(hour70):
    """Some vehicle straddles an exit end (front off, rear on) for length / speed, 0.2-0.9 s
    of each crossing; at 0.65 veh/s two-way that is about 20 % of the steps (bound 10 %)."""
    assert hour70["window_ok"]
    n_steps = hour70["on_deck"].size
    assert hour70["frames_with_front_off"] > 0.1 * n_steps
    assert hour70["frames_with_approach"] > 0.9 * n_steps


@pytest.mark.verify
def test_lateral_position_is_continuous_through_lane_changes(hour70):
    """With a 3 s lane change a vehicle moves 3.75 m laterally in 30 steps, about 0.125 m a
    step on average; an instantaneous change would jump 3.75 m. Bound: 0.5 m a step."""
    assert hour70["max_y_travel"] > 3.0, "no lane change happened: the test would be vacuous"
    assert hour70["max_dy"] < 0.5


def test_same_seed_same_arrays_and_different_seed_different_traffic():
    def frames(seed):
        cfg = TrafficConfig(warmup_s=200.0)
        with TrafficSession(cfg, 90.0, 30.0, seed, np.random.default_rng(seed)) as s:
            return [np.concatenate([f.vehicle_id, f.x, f.y, f.speed, f.accel, f.lane]) for f in s.run()]

    a, b, c = frames(5), frames(5), frames(6)
    assert len(a) == len(b) == 300
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, c))


def test_second_session_in_one_process_is_refused():
    cfg = TrafficConfig(warmup_s=0.0)
    s1 = TrafficSession(cfg, 90.0, 1.0, 1, np.random.default_rng(1))
    s2 = TrafficSession(cfg, 90.0, 1.0, 1, np.random.default_rng(1))
    with s1:
        with pytest.raises(RuntimeError, match="already open"):
            s2.start()


def test_libsumo_and_pyarrow_parquet_in_one_process_without_notice(tmp_path):
    """The pinned pyarrow matches SUMO's bundled Arrow: importing libsumo prints nothing,
    and pyarrow writes and reads Parquet while a SUMO simulation runs in the process."""
    code = f"""
import libsumo, pyarrow as pa, pyarrow.parquet as pq, numpy as np
from bridgesim.config import TrafficConfig
from bridgesim.traffic.sumo import TrafficSession
with TrafficSession(TrafficConfig(warmup_s=150.0), 90.0, 5.0, 1, np.random.default_rng(1)) as s:
    xs = np.concatenate([f.x for f in s.run()])
    pq.write_table(pa.table({{"x": xs}}), r"{tmp_path / "x.parquet"}")
    back = pq.read_table(r"{tmp_path / "x.parquet"}").column("x").to_numpy()
assert np.array_equal(back, xs) and xs.size > 0
print("OK")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=Path(__file__).parent)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "OK", proc.stdout


# --- one session per realisation, whoever asks ------------------------------------------


def test_session_for_is_the_runs_session():
    """session_for covers run-up + duration after the warm-up on the realisation's traffic
    stream, as the T and WT runs' session does, and asking twice gives the same session."""
    sc = load_scenario(SMOKE)
    streams = seed_streams(sc.seed, 0)
    _, limit = realisation_speed_limit(sc, streams)
    session = session_for(sc, limit, streams, read_accel=False)
    assert session.duration_s == sc.solver.run_up_s + sc.duration_s
    total = sc.model_copy(update={"duration_s": sc.solver.run_up_s + sc.duration_s})
    run = TrafficSession.from_scenario(total, limit, seed_streams(sc.seed, 0).traffic, read_accel=False)
    again = session_for(sc, limit, streams)
    for other in (run, again):
        assert other.seed == session.seed and other.duration_s == session.duration_s
        assert all(np.array_equal(a, b) for a, b in zip(_demand_arrays(session.demand), _demand_arrays(other.demand)))
    assert len(session.demand) > 100
    for s in (session, run, again):
        s.close()


def test_traffic_command_sees_the_vehicles_of_the_t_and_wt_runs(smoke_study):
    """`bridgesim traffic` (simulate_traffic) of the smoke realisation puts on the deck in
    the recorded window exactly the vehicles of the T and WT runs' vehicle_summary tables;
    each is a vehicle of the session's demand, of its class, departed early enough to reach
    the deck when the run saw it enter (at most 1.2 x the speed limit over the approach)."""
    from bridgesim.results.tables import read_table

    out, _ = smoke_study
    sc = load_scenario(SMOKE)
    summary = simulate_traffic(sc, 0)
    streams = seed_streams(sc.seed, 0)
    session = session_for(sc, summary.speed_limit_kmh, streams)
    demand = session.demand
    session.close()
    assert summary.n_demand == len(demand)
    v_max = P.kmh_to_ms(summary.speed_limit_kmh) * 1.2
    for name in ("T", "WT"):
        vs = read_table(out, "vehicle_summary", scenario=name).sort_values("vehicle_id")
        ids = vs["vehicle_id"].to_numpy()
        assert ids.size > 50
        assert np.array_equal(ids, summary.on_deck_ids), name
        assert np.array_equal(vs["class"].to_numpy().astype(str), np.array(P.VEHICLE_CLASSES)[demand.vclass[ids]])
        sumo_t_enter = sc.traffic.warmup_s + sc.solver.run_up_s + vs["t_enter"].to_numpy()
        to_deck = P.APPROACH_LENGTH_M + P.NETWORK_WINDOW_MARGIN_M - CLASS_LENGTH_M[demand.vclass[ids]]
        assert np.all(demand.depart_s[ids] + to_deck / v_max <= sumo_t_enter + 1e-9)
