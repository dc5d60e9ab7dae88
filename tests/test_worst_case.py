"""The worst-combination search (bridgesim.studies.worst_case): the traffic states as scenario
variants, the ranking, and a smoke search through SUMO and the coupled solver."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bridgesim import parameters as P
from bridgesim.config import ScenarioError, load_scenario
from bridgesim.studies import worst_case as WC

SMOKE = Path(__file__).resolve().parent.parent / "scenarios" / "smoke.toml"


def test_each_state_sets_only_its_traffic_keys():
    """free is the scenario itself (only the name differs, which no result depends on);
    peak sets the record hour's flows; incident a stopped truck at midspan for the whole
    record; congested the peak flows, a longer warm-up and a closure from the warm-up's
    start to the run's end. Everything outside ``traffic`` is untouched."""
    base = load_scenario(SMOKE)
    variants = {s: WC.state_variant(base, s) for s in WC.STATES}
    dump = base.model_dump(mode="json")
    for state, v in variants.items():
        d = v.model_dump(mode="json")
        assert v.name == f"smoke-{state}"
        assert {k: x for k, x in d.items() if k not in ("traffic", "name")} == {
            k: x for k, x in dump.items() if k not in ("traffic", "name")
        }
    assert variants["free"].traffic == base.traffic
    assert variants["peak"].traffic.hourly_flow_veh_h == P.PEAK_HOUR_FLOW_VEH_H
    (inc,) = variants["incident"].traffic.incidents
    assert (inc.x_m, inc.start_s, inc.duration_s, inc.vclass) == (P.MIDSPAN_X_M, 0.0, base.duration_s, "truck_loaded")
    c = variants["congested"].traffic
    (closure,) = c.lane_closures
    assert c.warmup_s == P.CONGESTION_WARMUP_S
    assert closure.start_s == -(P.CONGESTION_WARMUP_S + base.solver.run_up_s)
    assert closure.start_s + closure.duration_s == base.duration_s
    assert closure.x_end_m < 0.0  # past the west anchorage: the queue stands on the deck, the closure does not
    with pytest.raises(ScenarioError, match="traffic state 'gridlock': known states are free, peak, incident"):
        WC.state_variant(base, "gridlock")
    # the longer warm-up is kept; a variant that is no valid scenario is named
    longer = load_scenario(SMOKE, {"traffic": {"warmup_s": 900.0}})
    assert WC.state_variant(longer, "congested").traffic.warmup_s == 900.0
    with pytest.raises(ScenarioError, match="(?s)under traffic state 'congested'.*lane_closures.0.duration_s"):
        WC.state_variant(load_scenario(SMOKE, {"duration_s": 86_000.0}), "congested")


def test_the_ranking_orders_the_means_and_leaves_the_wind_alone_out():
    """Synthetic metrics of two cases x three states x four realisations (and the W runs):
    the means, standard errors (sample SD / sqrt(n)) and largest values are those of the
    numbers given; rank 1 is the largest mean over every WT combination; the W rows are
    not ranked; governing() names the largest state per case and its ratio to free flow."""
    rng = np.random.default_rng(3)
    rows = []
    truth = {("free", 1): 0.20, ("peak", 1): 0.25, ("congested", 1): 0.30, ("free", 2): 0.40, ("peak", 2): 0.35}
    truth[("congested", 2)] = 0.45
    for (state, case), h in truth.items():
        for r in range(4):
            rows.append((state, case, r, h + 0.01 * rng.standard_normal()))
    for case in (1, 2):
        for r in range(4):
            rows.append(("wind alone", case, r, 0.1))
    df = pd.DataFrame(rows, columns=["state", "case", "realisation", "h_max"])
    df["h_min"] = -0.5 * df["h_max"]
    df["alpha_max"] = df["h_max"] / 100.0
    df["alpha_min"] = -df["alpha_max"] * 2.0  # the minimum is the larger magnitude
    df["p_max"] = 0.1
    df["U"], df["speed_limit_kmh"], df["n_vehicles"] = 20.0, 70.0, 100
    df["h"] = np.maximum(df["h_max"], -df["h_min"])
    df["alpha"] = np.maximum(df["alpha_max"], -df["alpha_min"])
    import tempfile

    with tempfile.TemporaryDirectory() as empty:
        table = WC.combination_table(empty, per_realisation=df)
    wt = table[table["state"] != "wind alone"]
    assert list(zip(wt["case"], wt["state"])) == [
        (2, "congested"),
        (2, "free"),
        (2, "peak"),
        (1, "congested"),
        (1, "peak"),
        (1, "free"),
    ]
    assert list(wt["rank_h"]) == [1, 2, 3, 4, 5, 6]
    assert table[table["state"] == "wind alone"]["rank_h"].isna().all()
    for (state, case), part in df.groupby(["state", "case"]):
        row = table[(table["state"] == state) & (table["case"] == case)].iloc[0]
        assert row["h"] == pytest.approx(part["h_max"].mean(), rel=1e-12)
        assert row["h_se"] == pytest.approx(part["h_max"].std(ddof=1) / 2.0, rel=1e-12)
        assert row["h_largest"] == pytest.approx(part["h_max"].max(), rel=1e-12)
        assert row["alpha"] == pytest.approx(2.0 * part["alpha_max"].mean(), rel=1e-12)
    answer = WC.governing(table, df)
    assert answer[1]["h"][0] == "congested" and answer[2]["h"][0] == "congested"
    free1 = table[(table["case"] == 1) & (table["state"] == "free")]["h"].iloc[0]
    assert answer[1]["h"][2] == pytest.approx(answer[1]["h"][1] / free1)
    # the paired t of case 1's congested against free flow, by hand
    part = df[df["case"] == 1].pivot_table(index="realisation", columns="state", values="h")
    d = (part["congested"] - part["free"]).to_numpy()
    assert answer[1]["h"][3] == pytest.approx(d.mean() / (d.std(ddof=1) / 2.0), rel=1e-12)


def test_worst_command_on_a_tiny_study(tmp_path, capsys):
    """`bridgesim worst` on 2 s of the full model (tests/data/tiny.toml, make test's horizon)
    under free flow and an incident: a folder per state, free flow's WT the scenario's own
    bit for bit, the incident's stopped truck requested, every state ranked (1 the largest,
    ranks following the values), the CSV the table and ``--analyse-only`` reading it again.
    Which state governs needs a longer record: test_a_smoke_search_runs_every_state_and_ranks_them
    (make verify)."""
    from bridgesim.cli import main
    from bridgesim.results.tables import read_table
    from bridgesim.studies.realisation import run_realisation

    from conftest import TINY

    out, csv = tmp_path / "worst", tmp_path / "worst.csv"
    args = ["worst", str(TINY), "--out", str(out), "--quiet", "--states", "free,incident", "--csv", str(csv)]
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["free", "incident"]
    plain = run_realisation(load_scenario(TINY), "WT", 0)
    env = read_table(out / "free", "envelopes", scenario="WT").sort_values("x")
    assert np.array_equal(env["h_max"].to_numpy(), plain.env_max[0])
    assert read_table(out / "incident", "traffic_events")["event"].iloc[0] == "incident_requested"
    table = WC.combination_table(out)
    assert set(table["state"]) == {"wind alone", "free", "incident"}
    wt = table[table["state"] != "wind alone"]
    assert (wt.sort_values("h", ascending=False)["rank_h"].diff().dropna() >= 0).all()
    assert len(pd.read_csv(csv)) == len(table)
    capsys.readouterr()
    assert main(["worst", "--analyse-only", "--out", str(out)]) == 0
    assert "incident" in capsys.readouterr().out


@pytest.mark.verify
def test_a_smoke_search_runs_every_state_and_ranks_them(smoke_search, capsys):
    """The search of a 10 s smoke study: a folder per state with its WT run (and the W run
    beside free flow); free flow's WT is the scenario's own (bit for bit: the states differ
    only in traffic, the name is not an input); the incident's stopped truck and the
    congested state's closure are in their traffic_events; the congested state has the most
    vehicles on the deck and the table ranks every state (1 the largest, ties sharing); `bridgesim worst --analyse-only`
    prints it."""
    from bridgesim.cli import main
    from bridgesim.results.tables import read_table
    from bridgesim.studies.realisation import run_realisation

    folders = sorted(p.name for p in smoke_search.iterdir() if p.is_dir())
    assert folders == sorted(WC.STATES)
    plain = run_realisation(load_scenario(SMOKE, overrides={"duration_s": 10.0}), "WT", 0)
    env = read_table(smoke_search / "free", "envelopes", scenario="WT").sort_values("x")
    assert np.array_equal(env["h_max"].to_numpy(), plain.env_max[0])
    events = read_table(smoke_search / "incident", "traffic_events")
    assert list(events["event"]) == ["incident_requested", "incident_stopped"]
    events = read_table(smoke_search / "congested", "traffic_events")
    assert list(events["event"]) == ["lane_closed"] and events["t"].iloc[0] < 0.0
    table = WC.combination_table(smoke_search)
    assert set(table["state"]) == {"wind alone", *WC.STATES}
    wt = table[table["state"] != "wind alone"].set_index("state")
    assert wt["vehicles"].idxmax() == "congested"
    # the queue on the deck governs h even in 10 s (measured 0.76 m against 0.50 at the peak
    # hour and 0.18 in free flow); ties share a rank (free flow and the incident may share
    # their extreme in 10 s: the start's, before the stopped truck matters)
    assert wt.loc["congested", "rank_h"] == 1 and wt.loc["congested", "h"] > 1.2 * wt.loc["peak", "h"], table
    assert (wt.sort_values("h", ascending=False)["rank_h"].diff().dropna() >= 0).all()
    assert main(["worst", "--analyse-only", "--out", str(smoke_search)]) == 0
    assert "congested" in capsys.readouterr().out
