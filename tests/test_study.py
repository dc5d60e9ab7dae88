"""End-to-end runs with SUMO on the full Great Belt model: the smoke study CI relies on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bridgesim import parameters as P
from bridgesim.config import BridgeClosedError, ScenarioError, load_scenario
from bridgesim.results.tables import read_table, run_complete
from bridgesim.studies.study import plan, run_realisation, run_study

SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"


@pytest.fixture(scope="module")
def smoke_out(smoke_study):
    """The session's smoke study: W, T and WT, one realisation, 30 s of the full model."""
    return smoke_study


def test_smoke_study_writes_every_table(smoke_out):
    out, results = smoke_out
    assert len(results) == 3
    runs = read_table(out, "runs")
    assert sorted(runs["scenario"]) == ["T", "W", "WT"]
    assert set(runs["U"]) == {results[0]["U"]} and 20 <= results[0]["U"] <= 25
    assert (runs.loc[runs.scenario != "W", "speed_limit_kmh"] == 70).all()
    assert (runs["collisions"] == 0).all() and (runs["teleports"] == 0).all()
    modal = read_table(out, "modal", scenario="WT")
    assert len(modal) == 301 and modal["t"].iloc[0] == 0.0 and modal["t"].iloc[-1] == pytest.approx(30.0)
    assert {"q_01", "qd_30", "qdd_30"} <= set(modal.columns)
    st = read_table(out, "stations", scenario="WT")
    # 28 stations 100 m apart, plus the key points that are not among them (pylons, side-span
    # midpoints, main-span quarter points, midspan): every one exactly
    assert st["x"].nunique() == 35 and np.isfinite(st[["h", "p", "alpha"]].to_numpy()).all()
    assert set(P.KEY_POINTS_X_M.values()) <= set(st["x"].unique())
    env = read_table(out, "envelopes")
    assert len(env) == 3 * 277 and set(P.KEY_POINTS_X_M.values()) <= set(env["x"].unique())
    for r in results:  # the result's midspan extremes are the envelope row at x = 1347 m exactly
        row = env[(env.scenario == r.scenario) & (env.x == P.MIDSPAN_X_M)]
        assert len(row) == 1 and row["h_min"].iloc[0] == r.midspan["h_min"]
        assert row["alpha_max"].iloc[0] == r.midspan["alpha_max"]
    wt = env[env.scenario == "WT"]
    assert (wt["h_min"] <= wt["h_max"]).all() and (wt["h_max"] - wt["h_min"]).max() > 0.01
    veh = read_table(out, "vehicles", scenario="WT")
    assert veh["vehicle_id"].nunique() > 50 and set(veh["class"]) >= {"car", "truck_loaded"}
    summary = read_table(out, "vehicle_summary", scenario="WT")
    # on a class B road at 70 km/h wheels stay loaded; empty trucks' light axles dip lowest
    heavy = summary["class"].isin(["car", "van", "bus", "truck_loaded"])
    assert (summary.loc[heavy, "min_contact_force_ratio"] > 0.2).all()
    assert (summary["lift_off_s"] >= 0).all()
    assert (summary["peak_acc_bounce"] < 5.0).all()


def test_station_rows_are_the_modal_state_seen_at_the_stations(smoke_out):
    """The stations table (buffered in blocks) is the modal table's state projected with
    the run's own modal model, row for row: no step lost, misplaced or shifted."""
    from bridgesim.bridge import modal

    out, _ = smoke_out
    runs = read_table(out, "runs", scenario="WT")
    model = modal.load(out / runs["modal_model"].iloc[0])
    md = read_table(out, "modal", scenario="WT").sort_values("t")
    st = read_table(out, "stations", scenario="WT").sort_values(["t", "x"])
    x = np.sort(st["x"].unique())
    h, _, a = model.shapes(x)
    q = md[[f"q_{j + 1:02d}" for j in range(model.n_modes)]].to_numpy()
    qdd = md[[f"qdd_{j + 1:02d}" for j in range(model.n_modes)]].to_numpy()
    assert len(st) == len(md) * x.size
    np.testing.assert_allclose(st["h"].to_numpy().reshape(len(md), x.size), q @ h.T, rtol=0, atol=1e-12)
    np.testing.assert_allclose(st["alpha_acc"].to_numpy().reshape(len(md), x.size), qdd @ a.T, rtol=0, atol=1e-12)


def test_scenarios_are_the_parts_of_wt(smoke_out):
    """W has no vehicles and T no wind: W's lateral response comes from drag, T's is zero;
    WT's vertical motion differs from W + T, but by less than a tenth of its range: the
    only channels between the halves are the vehicles' mass and damping on the deck and the
    second-order part of the quasi-steady forces (the default study's midspan minima of WT
    are 0.93-0.99 times W+T), so a larger difference would be a defect."""
    out, _ = smoke_out
    env = read_table(out, "envelopes")
    x_mid = env.x.iloc[(env.x - 1347.0).abs().argmin()]
    mid = env[env.x == x_mid].astype({"scenario": str}).set_index("scenario")
    assert mid.loc["T", "p_max"] == 0.0 and mid.loc["W", "p_max"] > 0.1
    st = read_table(out, "stations").astype({"scenario": str}).set_index(["scenario", "t", "x"])
    h = {s: st.loc[s]["h"] for s in ("W", "T", "WT")}
    diff = (h["WT"] - (h["W"] + h["T"])).abs().max()
    assert 0 < diff < 0.1 * (h["W"] + h["T"]).abs().max()


@pytest.mark.verify
def test_same_seed_same_parquet_values(tmp_path):
    """One seed, one set of numbers: also whether SUMO stepped in its own thread or in line."""
    for d, thread in (("a", "on"), ("b", "off")):
        sc = load_scenario(SMOKE, overrides={"duration_s": 5.0, "solver": {"run_up_s": 2.0, "traffic_thread": thread}})
        res = run_realisation(sc, "WT", 0, tmp_path / d)
        assert res["traffic_thread"] == (thread == "on")
    for table in ("modal", "stations", "vehicles", "envelopes", "vehicle_summary"):
        a, b = read_table(tmp_path / "a", table), read_table(tmp_path / "b", table)
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    other = load_scenario(SMOKE, overrides={"seed": 7, "duration_s": 5.0, "solver": {"run_up_s": 2.0}})
    run_realisation(other, "WT", 0, tmp_path / "c")
    assert not read_table(tmp_path / "a", "modal").equals(read_table(tmp_path / "c", "modal"))


def test_bad_runs_are_refused_before_any_work(tmp_path):
    coarse = load_scenario(SMOKE, overrides={"solver": {"dt_s": 0.02}})
    with pytest.raises(ScenarioError, match="too coarse for the vehicles"):
        run_realisation(coarse, "WT", 0, tmp_path / "x")
    with pytest.raises(ScenarioError, match="unknown scenario 'TW'"):
        plan(load_scenario(SMOKE), "TW", 0)
    windy = load_scenario(SMOKE, overrides={"wind": {"speed_range_ms": None, "mean_speed_ms": 24.0}})
    closed = windy.wind.model_copy(update={"mean_speed_ms": 27.0})
    with pytest.raises(BridgeClosedError):
        plan(windy.model_copy(update={"wind": closed}), "WT", 0)
    assert not (tmp_path / "x").exists()


def _fail_advance_at(monkeypatch, call: int):
    """Make CoupledRun.advance raise DivergenceError at its ``call``-th call; returns the
    original method."""
    from bridgesim.solver import coupling

    calls = {"n": 0}
    original = coupling.CoupledRun.advance

    def failing(self):
        calls["n"] += 1
        if calls["n"] == call:
            raise coupling.DivergenceError("injected failure")
        return original(self)

    monkeypatch.setattr(coupling.CoupledRun, "advance", failing)
    return original


def test_interrupted_run_leaves_no_complete_partition(tmp_path, monkeypatch):
    from bridgesim.solver import coupling

    _fail_advance_at(monkeypatch, 30)
    sc = load_scenario(SMOKE, overrides={"duration_s": 5.0, "solver": {"run_up_s": 0.0}})
    with pytest.raises(coupling.DivergenceError, match="injected"):
        run_realisation(sc, "W", 0, tmp_path)
    assert not list(tmp_path.rglob("*.parquet")) and not list(tmp_path.rglob("*.tmp"))
    assert not run_complete(tmp_path, 3, "W", 0)


def test_failure_while_sumo_steps_ahead_closes_the_session(tmp_path, monkeypatch):
    """The solver fails while the traffic thread is mid-step: the run leaves nothing
    complete-looking and libsumo is closed (the next run can open its own)."""
    from bridgesim.solver import coupling

    original = _fail_advance_at(monkeypatch, 15)
    sc = load_scenario(SMOKE, overrides={"duration_s": 3.0, "solver": {"run_up_s": 0.0, "traffic_thread": "on"}})
    with pytest.raises(coupling.DivergenceError, match="injected"):
        run_realisation(sc, "T", 0, tmp_path / "a")
    assert not run_complete(tmp_path / "a", 3, "T", 0)
    monkeypatch.setattr(coupling.CoupledRun, "advance", original)
    assert run_realisation(sc, "T", 0, tmp_path / "b")["n_vehicles"] > 0


def test_traffic_thread_setting(monkeypatch):
    from bridgesim.studies import realisation, traffic_sources

    monkeypatch.setattr(traffic_sources.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert realisation.traffic_thread_wanted("auto", 1) and not realisation.traffic_thread_wanted("auto", 2)
    assert realisation.traffic_thread_wanted("on", 2) and not realisation.traffic_thread_wanted("off", 1)
    with pytest.raises(ScenarioError, match="traffic_thread"):
        load_scenario(SMOKE, overrides={"solver": {"traffic_thread": "maybe"}})


def test_study_resumes_by_skipping_complete_runs(tmp_path):
    sc = load_scenario(SMOKE, overrides={"duration_s": 2.0, "solver": {"run_up_s": 0.0}})
    first = run_study([sc], ["W"], [0, 1], tmp_path, progress=False)
    again = run_study([sc], ["W"], [0, 1, 2], tmp_path, progress=False)
    assert len(first) == 2 and len(again) == 1 and again[0]["realisation"] == 2


def test_every_column_carries_its_unit_in_the_parquet_metadata(smoke_out):
    """The unit of every column of every table is in the file's field metadata, and equals
    the schema's (bridgesim.results.tables.TABLES)."""
    import pyarrow.parquet as pq

    from bridgesim.results.tables import TABLES, columns

    out, _ = smoke_out
    for table in TABLES:
        path = next((out / f"table={table}").rglob("part-0.parquet"))
        schema = pq.read_schema(path)
        spec = columns(table, n_modes=30)
        assert schema.names == list(spec)
        for name in schema.names:
            assert schema.field(name).metadata[b"unit"].decode() == spec[name].unit, (table, name)
    assert (
        pq.read_schema(next((out / "table=vehicle_summary").rglob("*.parquet"))).field("lift_off_s").metadata[b"unit"]
        == b"s"
    )


def test_pipeline_steps_with_a_user_recorder_match_run_realisation():
    """The named steps composed by hand (inputs, run, integrate with a recorder of the
    user's) give exactly what run_realisation gives in memory; the inputs need no SUMO and
    no disk; a recorder sees every traffic step."""
    from bridgesim.studies.realisation import NoTraffic, Recorder, build_run, integrate, prepare_inputs, run_realisation

    sc = load_scenario(SMOKE, overrides={"duration_s": 3.0, "solver": {"run_up_s": 1.0}})
    inputs = prepare_inputs(sc, "W", 0)
    assert inputs.wind is not None and inputs.vehicle_models == [] and inputs.wind_t0 == -1.0

    class PeakMidspanHeave(Recorder):
        def __init__(self):
            self.steps, self.peak = 0, 0.0

        def step(self, run, info):
            self.steps += 1
            if info.t is not None:
                h = run.model.shapes([1347.0])[0][0] @ run.q
                self.peak = max(self.peak, abs(float(h)))

    mine = PeakMidspanHeave()
    run = build_run(inputs)
    integrate(run, NoTraffic(sc.traffic.dt_s), inputs, [mine])
    assert mine.steps == inputs.n_steps == 40
    res = run_realisation(sc, "W", 0)
    t, h = res.response_at(1347.0, "h")
    assert t[0] == 0.0 and t[-1] == pytest.approx(3.0) and len(t) == 31
    np.testing.assert_array_equal(run.q, res.history.arrays()[1][-1])
    # the recorder's h is a dot product, the history's a matrix product: the same sum in
    # another order, equal to round-off
    assert mine.peak >= np.abs(h).max() * (1 - 1e-12) and mine.peak > 0
    with pytest.raises(ValueError, match="component"):
        res.response_at(1347.0, "twist")


def test_vehicle_rows_can_be_switched_off(tmp_path):
    """output.vehicles = false writes an empty vehicles table and changes nothing else."""
    base = {"duration_s": 2.0, "solver": {"run_up_s": 0.0}}
    run_realisation(load_scenario(SMOKE, overrides=base), "T", 0, tmp_path / "on")
    run_realisation(load_scenario(SMOKE, overrides={**base, "output": {"vehicles": False}}), "T", 0, tmp_path / "off")
    assert len(read_table(tmp_path / "on", "vehicles")) > 0 and len(read_table(tmp_path / "off", "vehicles")) == 0
    pd.testing.assert_frame_equal(read_table(tmp_path / "on", "modal"), read_table(tmp_path / "off", "modal"))


TINY = Path(__file__).resolve().parent / "data" / "tiny.toml"


def _sumo_counts(out) -> list:
    """What SUMO reported into a results folder beside the digests' columns: each run's
    counts and its traffic events."""
    runs = read_table(out, "runs").sort_values(["scenario", "realisation"])
    columns = ["scenario", "collisions", "teleports", "emergency_brakings", "n_vehicles"]
    events = read_table(out, "traffic_events").sort_values(["scenario", "t"], kind="stable")
    # as JSON text: an event's NaN readings (no anemometer) compare equal there
    return [runs[columns].to_json(orient="records"), events.to_json(orient="records")]


def _count_sessions(monkeypatch) -> list:
    """The names of the runs that start a SUMO session, in the order they start one."""
    from bridgesim.studies import realisation, traffic_sources

    started, real = [], traffic_sources.sumo_traffic

    def counted(inputs, threaded):
        started.append(inputs.plan.name)
        return real(inputs, threaded)

    monkeypatch.setattr(realisation, "sumo_traffic", counted)  # the pipeline's own
    monkeypatch.setattr(traffic_sources, "sumo_traffic", counted)  # recorded_traffic's
    return started


def test_t_and_wt_of_a_realisation_share_one_sumo_session_with_the_same_numbers(tmp_path, monkeypatch):
    """One SUMO session feeds the T and WT runs of a realisation (the W run starts none);
    every numeric column the reference digests cover, SUMO's counts and the traffic events
    are bit-identical to runs with a session each, the runs come back in the same order,
    and a resume finds both complete."""
    from reference_results import digests

    started = _count_sessions(monkeypatch)
    sc = load_scenario(TINY)
    together = run_study([sc], ["W", "T", "WT"], [0], tmp_path / "together", progress=False)
    assert started == ["T"]
    started.clear()
    apart = run_study([sc], ["W", "T", "WT"], [0], tmp_path / "apart", progress=False, share_traffic=False)
    assert started == ["T", "WT"]
    assert [r.scenario for r in together] == [r.scenario for r in apart] == ["W", "T", "WT"]
    a, b = digests(tmp_path / "together"), digests(tmp_path / "apart")
    assert len(a) > 300 and a == b
    assert _sumo_counts(tmp_path / "together") == _sumo_counts(tmp_path / "apart")
    assert [r.timing.get("traffic_shared_by") for r in together] == [None, 2, 2]
    assert together[1].fingerprint == apart[1].fingerprint and together[2].n_vehicles == apart[2].n_vehicles > 0
    again = run_study([sc], ["W", "T", "WT"], [0], tmp_path / "together", progress=False)
    assert len(again) == 0 and again.skipped == 3 and started == ["T", "WT"]


def test_only_runs_of_equal_traffic_share_a_session(monkeypatch):
    """The traffic key is equal for T and WT and across a switch SUMO does not read, and
    differs with anything it does read (realisation, seed, demand, speed rule); runs of
    different traffic given together are run one after another, each with its session."""
    from bridgesim.studies.realisation import run_realisations_together
    from bridgesim.studies.traffic_sources import traffic_key

    sc = load_scenario(TINY)
    key = traffic_key(plan(sc, "T", 0))
    assert traffic_key(plan(sc, "WT", 0)) == key
    switched = sc.model_copy(update={"mechanisms": sc.mechanisms.model_copy(update={"vehicle_aerodynamics": True})})
    assert traffic_key(plan(switched, "WT", 0)) == key
    assert traffic_key(plan(sc, "T", 1)) != key
    assert traffic_key(plan(load_scenario(TINY, overrides={"seed": 7}), "T", 0)) != key
    assert traffic_key(plan(load_scenario(TINY, overrides={"traffic": {"daily_volume": 20_000.0}}), "T", 0)) != key
    rule = {"lower_ms": 0.0, "upper_ms": P.CLOSURE_WIND_SPEED_MS, "limit_kmh": 50.0}
    slower = load_scenario(TINY, overrides={"wind": {"speed_rules": [rule]}})
    assert traffic_key(plan(slower, "T", 0)) != key
    started = _count_sessions(monkeypatch)
    short = load_scenario(TINY, overrides={"duration_s": 0.5, "solver": {"run_up_s": 0.0}})
    results = run_realisations_together([(short, "T", 0), (short, "WT", 1), (short, "WT", 0)])
    assert started == ["T", "WT"] and [(r.scenario, r.realisation) for r in results] == [("T", 0), ("WT", 1), ("WT", 0)]
    assert results[0].timing["traffic_shared_by"] == results[2].timing["traffic_shared_by"] == 2
    assert "traffic_shared_by" not in results[1].timing


def test_runs_of_one_road_build_it_once(monkeypatch):
    """The T and WT of a realisation share their road (the same arrays, built once in the
    group); another realisation, another road class or a run without traffic does not."""
    from bridgesim.studies import inputs

    built = []
    original = inputs.road_surface
    monkeypatch.setattr(inputs, "road_surface", lambda pl: built.append(pl.name) or original(pl))
    sc = load_scenario(TINY)
    shared: dict = {}
    t, wt = (inputs.build_inputs(plan(sc, name, 0), shared) for name in ("T", "WT"))
    assert built == ["T"] and wt.road is t.road and t.road.height.any()
    other = inputs.build_inputs(plan(sc, "WT", 1), shared)
    rougher = load_scenario(TINY, overrides={"road": {"road_class": "C"}})
    assert inputs.road_key(plan(rougher, "WT", 0)) != inputs.road_key(plan(sc, "WT", 0))
    w = inputs.build_inputs(plan(sc, "W", 0), shared)
    assert built == ["T", "WT", "W"] and other.road is not t.road and not np.any(other.road.height == t.road.height)
    assert not w.road.height.any()


def test_a_pair_that_would_not_fit_in_memory_together_runs_apart(monkeypatch):
    """The T and WT of a realisation are held at once when they share SUMO: with less
    memory available (or a lower worker limit) than their two estimates together, but
    enough for each, they run one after the other instead."""
    from bridgesim.studies import memory, realisation

    sc = load_scenario(TINY)
    plans = [plan(sc, "W", 0), plan(sc, "T", 0), plan(sc, "WT", 0)]
    each = [memory.estimate(pl).total for pl in plans]
    monkeypatch.setattr(memory, "available_bytes", lambda: each[1] + each[2] + 1.0)
    assert realisation._traffic_groups(plans) == [[0], [1, 2]]
    monkeypatch.setattr(memory, "available_bytes", lambda: max(each) + 1.0)
    assert realisation._traffic_groups(plans) == [[0], [1], [2]]
    # a Dask worker's own limit below the machine's memory counts too
    monkeypatch.setattr(memory, "available_bytes", lambda: 1e15)
    assert realisation._traffic_groups(plans, memory_limit=max(each) + 1.0) == [[0], [1], [2]]
    assert realisation._traffic_groups(plans, memory_limit=None) == [[0], [1, 2]]


def test_recorded_traffic_feeds_later_runs_of_the_same_traffic(tmp_path, monkeypatch, capsys):
    """A study given a frames folder records its traffic; a later study of the same traffic
    (a mechanism switched, as the attribution's steps are) replays it without SUMO, to the
    same numbers as with SUMO; a damaged recording is said, run by SUMO again and recorded
    anew; another code version does not read it."""
    from bridgesim import provenance
    from bridgesim.studies.attribution import variant

    from reference_results import digests

    started = _count_sessions(monkeypatch)
    frames = tmp_path / "frames"
    sc = load_scenario(TINY)
    run_study([sc], ["T", "WT"], [0], tmp_path / "first", progress=False, frames_dir=frames)
    assert started == ["T"] and len(list(frames.glob("frames-*.npz"))) == 1
    switched = variant(sc, ["vehicle_bridge_interaction", "vehicle_aerodynamics"])
    replayed = run_study([switched], ["WT"], [0], tmp_path / "replayed", progress=False, frames_dir=frames)
    assert started == ["T"] and replayed[0].timing["traffic_replayed"] == 1.0
    by_sumo = run_study([switched], ["WT"], [0], tmp_path / "by_sumo", progress=False)
    assert started == ["T", "WT"] and "traffic_replayed" not in by_sumo[0].timing
    a, b = digests(tmp_path / "replayed"), digests(tmp_path / "by_sumo")
    assert len(a) > 100 and a == b
    assert _sumo_counts(tmp_path / "replayed") == _sumo_counts(tmp_path / "by_sumo")
    assert replayed[0].n_vehicles == by_sumo[0].n_vehicles > 0 and replayed[0].collisions == by_sumo[0].collisions

    (recording,) = frames.glob("frames-*.npz")
    recording.write_bytes(b"not a recording")
    run_study([switched], ["WT"], [0], tmp_path / "again", progress=False, frames_dir=frames)
    assert started == ["T", "WT", "WT"] and "does not read" in capsys.readouterr().err
    assert digests(tmp_path / "again") == b and recording.stat().st_size > 1000  # recorded anew
    monkeypatch.setattr(provenance, "code_version", lambda: "0.0.0")
    run_study([switched], ["WT"], [0], tmp_path / "other_code", progress=False, frames_dir=frames)
    assert started == ["T", "WT", "WT", "WT"] and len(list(frames.glob("frames-*.npz"))) == 2


def test_a_wt_that_fails_beside_its_t_leaves_the_t_complete(tmp_path, monkeypatch):
    """A run that fails in a T and WT pair takes no other with it: the pair is run again
    apart, the T run is committed, the WT run leaves nothing and its error is raised."""
    from bridgesim.solver import coupling

    original = coupling.CoupledRun.advance

    def failing_with_wind(self):
        if self.wind is not None:
            raise coupling.DivergenceError("injected failure")
        return original(self)

    monkeypatch.setattr(coupling.CoupledRun, "advance", failing_with_wind)
    started = _count_sessions(monkeypatch)
    sc = load_scenario(TINY, overrides={"duration_s": 0.5})
    with pytest.raises(coupling.DivergenceError, match="injected"):
        run_study([sc], ["T", "WT"], [0], tmp_path, progress=False)
    assert started == ["T", "T", "WT"]  # the pair, then each apart
    assert run_complete(tmp_path, 3, "T", 0) and not run_complete(tmp_path, 3, "WT", 0)
    assert not list(tmp_path.rglob("*scenario=WT*/*.parquet")) and not list(tmp_path.rglob("*.tmp"))


def test_unit_load_transfer_lies_between_the_whole_vehicle_and_its_axles(smoke_out):
    """Per-unit records of every crossing: a unit's LTR is a weighted mean of its axles'
    (|sum (L - R)| / sum (L + R) <= the largest axle's) and the whole vehicle's of its
    units', at every step and so for the maxima over a crossing. A one-body vehicle's
    one unit is the vehicle itself (the same sums: equal to the bit) and has no second;
    wheel_summary names each wheel's unit (an articulated truck's wheels 5-10 are under
    the semitrailer)."""
    from bridgesim.results.tables import read_table

    out, _ = smoke_out
    veh = read_table(out, "vehicle_summary")
    articulated = veh["class"].str.startswith("truck")
    assert articulated.any() and (~articulated).any()
    one = veh[~articulated]
    np.testing.assert_array_equal(one["ltr_unit1_max"], one["ltr_vehicle_max"])
    assert one["ltr_unit2_max"].isna().all()
    two = veh[articulated]
    assert two["ltr_unit2_max"].notna().all()
    units = np.maximum(two["ltr_unit1_max"], two["ltr_unit2_max"])
    assert (two["ltr_vehicle_max"] <= units + 1e-12).all()
    assert (units <= two["ltr_max"] + 1e-12).all()
    wheels = read_table(out, "wheel_summary")
    trucks = wheels[wheels["class"].str.startswith("truck")]
    np.testing.assert_array_equal(trucks["unit"], np.where(trucks["wheel"] > 4, 2, 1))
    assert (wheels.loc[~wheels["class"].str.startswith("truck"), "unit"] == 1).all()
