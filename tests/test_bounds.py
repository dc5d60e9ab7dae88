"""The answer over the assumed inputs' bands (bridgesim.studies.bounds): what each band end
reruns, the verdicts, and a short run of one band on the smoke scenario."""

import numpy as np
import pandas as pd
import pytest

from bridgesim import parameters as P
from bridgesim.config import Scenario, load_scenario
from bridgesim.studies import bounds as B
from bridgesim.studies.attribution import MECHANISMS

from conftest import SMOKE


def test_every_band_moves_a_scenario_key_within_its_range():
    """Each band's key exists and both ends validate (a typo in parameters.ASSUMPTION_BANDS
    would fail here, not in a study), and the base has every mechanism on."""
    base = B.base_scenario(Scenario())
    assert all(getattr(base.mechanisms, m) for m in MECHANISMS)
    for name, spec in P.ASSUMPTION_BANDS.items():
        assert spec["reasoning"], name
        section, field = spec["key"].split(".")
        assert section in B.RUNS_CHANGED, name
        for end in ("low", "high"):
            v = B.with_value(base, spec["key"], spec[end])
            assert getattr(getattr(v, section), field) == spec[end]


def test_plan_reruns_only_what_an_input_changes():
    """vehicles keys rerun T and WT (WT alone where the band says so), the deck increments
    WT, bridge keys all three; an end at the base's own value is the base and runs nothing."""
    entries = {(e["band"], e["end"]): e for e in B.plan([Scenario()])}
    assert entries[("vehicle_lift", "low")]["runs"] == ("T", "WT")
    assert entries[("vehicle_lift", "low")]["w_folder"] == B.BASE
    assert entries[("vehicle_side_force", "low")]["runs"] == ("WT",)  # T: zero yaw (the test below)
    assert entries[("vehicle_side_force", "low")]["t_folder"] == B.BASE
    assert entries[("deck_increments", "high")]["runs"] == ("WT",)
    assert entries[("deck_increments", "high")]["t_folder"] == B.BASE
    assert entries[("pylon_longitudinal_stiffness", "low")]["runs"] == ("W", "T", "WT")
    assert entries[("vehicle_yaw_curve", "low")]["folder"] == B.BASE  # "sine" is the default
    assert entries[("vehicle_yaw_curve", "low")]["runs"] == ()
    assert entries[("pylon_vertical_bearing", "low")]["runs"] == ()
    with pytest.raises(ValueError, match="unknown band 'nope'; known: vehicle_side_force"):
        B.bands(["nope"])


def test_conclusions_name_the_band_that_changes_a_verdict():
    """A verdict that one band end flips does not hold, and the table names that end with
    its shift; one that every end keeps holds; the range spans the base and the ends."""
    rows = []
    for band, end, ratio in (("base", "", 1.10), ("a", "low", 1.08), ("a", "high", 1.12), ("b", "low", 1.01)):
        for comp, shift in (("p", 0.0), ("h", -0.2)):
            rows.append(
                {
                    "band": band,
                    "end": end,
                    "case": 3,
                    "location": "midspan",
                    "component": comp,
                    "side": "max",
                    "ratio": ratio + shift if band != "b" or comp == "p" else 0.9,
                    "ratio_se": 0.02,
                }
            )
    table = pd.DataFrame(rows)
    base = table[table["band"] == "base"].set_index("component")["ratio"]
    table["shift"] = table["ratio"] - table["component"].map(base)
    table["shift_se"] = 0.004
    table["verdict"] = B.verdict(table["ratio"], table["ratio_se"])
    c = B.conclusions(table).set_index("component")
    assert c.loc["p", "verdict"] == "above" and not c.loc["p", "holds"]
    assert c.loc["p", "changed_by"] == "b low (-0.090 +- 0.004)"
    # a shift under MIN_SHIFT is not named as moving the answer, whatever its error
    assert c.loc["p", "moved_by"] == "a low (-0.020 +- 0.004), a high (+0.020 +- 0.004), b low (-0.090 +- 0.004)"
    assert c.loc["h", "verdict"] == "below" and c.loc["h", "holds"]
    assert c.loc["p", "low"] == pytest.approx(1.01) and c.loc["p", "high_band"] == "a high"


@pytest.mark.verify
def test_a_band_reruns_only_its_runs_on_the_base_traffic(tmp_path):
    """One band (the deck increments: WT only) on the smoke scenario, 10 s: the base holds
    W, T and WT, each end only WT, and the table has the base and both ends. The band
    moves what it should: the increments are drag only, so the deck's downwind extreme p
    grows from scale 0 through the base's 1 to 3."""
    sc = load_scenario(SMOKE, overrides={"duration_s": 10.0})
    B.run_bounds([sc], tmp_path, [0], ["deck_increments"], progress=False)
    from bridgesim.results.tables import read_table

    base_runs = set(read_table(tmp_path / B.BASE, "runs")["scenario"].astype(str))
    assert base_runs == {"W", "T", "WT"}
    for end in ("low", "high"):
        runs = set(read_table(tmp_path / B.end_folder("deck_increments", end), "runs")["scenario"].astype(str))
        assert runs == {"WT"}
    assert not (tmp_path / B.FRAMES_FOLDER).exists()  # the recordings are removed at the end
    table = B.bounds_table(tmp_path, ["deck_increments"])
    assert set(zip(table["band"], table["end"])) == {
        ("base", ""),
        ("deck_increments", "low"),
        ("deck_increments", "high"),
    }
    p = table[(table["component"] == "p") & (table["location"] == "midspan")].set_index("end")["WT"]
    assert p["low"] < p[""] < p["high"]
    assert np.all(table["verdict"] == "no SE")  # one realisation


@pytest.mark.verify
def test_t_runs_do_not_see_the_bands_that_rerun_wt_alone(tmp_path):
    """The bands that rerun WT alone claim their input cannot reach a T run: in still air
    a vehicle meets its own headwind at zero yaw, where C_S and C_R vanish and both curve
    forms give C_L0. Their high ends' T runs (smoke scenario, 10 s, every mechanism on)
    are the base's, bit for bit."""
    from bridgesim.analysis.envelopes import modal_histories
    from bridgesim.studies.study import run_study

    sc = B.base_scenario(load_scenario(SMOKE, overrides={"duration_s": 10.0}))
    folders = {"base": sc}
    for name, spec in P.ASSUMPTION_BANDS.items():
        if tuple(spec.get("runs", ())) == ("WT",):
            folders[name] = B.with_value(sc, spec["key"], spec["high"])
    assert len(folders) == 4
    for name, variant in folders.items():
        run_study([variant], ["T"], [0], tmp_path / name, progress=False)
    base = modal_histories(tmp_path / "base", 3, "T", 0)
    for name in folders:
        assert modal_histories(tmp_path / name, 3, "T", 0).equals(base), name


def test_every_safety_band_sets_its_input_and_reruns_t_and_wt():
    """Each safety band's ends validate and reach the model: the road's G_d(n0), the empty
    truck's drive-axle load (2.9 and 4.0 t from its semitrailer's tridem target), a factor
    on every axle's unsprung mass or tyre stiffness (the other classes untouched), and the
    fifth wheel free in roll (rigid is the base). Every end reruns T and WT."""
    from bridgesim.vehicles.models import build

    base = B.base_scenario(Scenario())
    entries = {(e["band"], e["end"]): e for e in B.plan([Scenario()], kind="safety")}
    assert len(entries) == 2 * len(P.SAFETY_BANDS)
    rigid = entries[("empty_truck_fifth_wheel", "high")]  # the default coupling is the base itself
    assert rigid["folder"] == B.BASE and rigid["runs"] == ()
    free = entries[("empty_truck_fifth_wheel", "low")]["scenarios"][0]
    assert build("truck_unloaded", free.vehicles.parameters("truck_unloaded")).units_free_in_roll
    assert all(e["runs"] == ("T", "WT") for e in entries.values() if e is not rigid)
    for name, spec in P.SAFETY_BANDS.items():
        assert spec["reasoning"], name
        assert spec["key"].split(".")[0] in B.RUNS_CHANGED, name
    road = entries[("road_roughness", "low")]["scenarios"][0].road
    assert road.road_class == "B" and road.roughness_level_m3 == pytest.approx(32e-6)
    drive = {}
    for end in ("low", "high"):
        sc = entries[("empty_truck_axle_loads", end)]["scenarios"][0]
        drive[end] = build("truck_unloaded", sc.vehicles.parameters("truck_unloaded")).group_loads()["drive"]
    assert drive["low"] == pytest.approx(2930.0, abs=10.0) and drive["high"] == pytest.approx(4016.0, abs=10.0)
    sc = entries[("empty_truck_unsprung_mass", "high")]["scenarios"][0]
    got = [a["m_u"] for a in sc.vehicles.parameters("truck_unloaded")["axles"]]
    ref = [a["m_u"] for a in base.vehicles.parameters("truck_unloaded")["axles"]]
    np.testing.assert_allclose(got, 1.2 * np.array(ref), rtol=1e-12)
    assert sc.vehicles.parameters("truck_loaded") == base.vehicles.parameters("truck_loaded")
    with pytest.raises(ValueError, match="unknown band 'vehicle_lift'; known: road_roughness"):
        B.bands(["vehicle_lift"], "safety")


def test_cluster_share_error_follows_the_runs_scatter():
    """The share's error with runs as clusters: 0 when every run has the share, the
    binomial error when the runs' counts scatter binomially (4,000 draws of 40 runs of 50
    crossings at p = 0.3: the mean error within 3 % of sqrt(p (1 - p) / n)), and larger
    when the runs differ (a run-level effect the binomial error misses)."""
    p, se = B.cluster_share([5, 5, 5], [10, 10, 10])
    assert p == 0.5 and se == 0.0
    rng = np.random.default_rng(1)
    n = np.full(40, 50)
    errors = [B.cluster_share(rng.binomial(50, 0.3, 40), n)[1] for _ in range(4000)]
    assert np.mean(errors) == pytest.approx(np.sqrt(0.3 * 0.7 / 2000), rel=0.03)
    shares = rng.uniform(0.1, 0.5, 40)
    assert B.cluster_share(rng.binomial(50, shares), n)[1] > 1.5 * np.sqrt(0.3 * 0.7 / 2000)


@pytest.mark.verify
def test_safety_bands_move_the_tail_counts_the_way_the_wheel_forces_do(tmp_path):
    """The road band on the smoke scenario (T and WT, realisation 0, 20 s): each end reruns
    T and WT on the base's traffic, and the empty truck's wheel forces scale with the
    road's amplitude: the median DLC at the class's boundaries G_d = 32e-6 and 128e-6 m^3
    against the base's 64e-6, x0.71 and x1.41 (sqrt of 1/2 and 2; the DLC is linear in the
    roughness amplitude for wheels on the road, within 5 % where lift-offs and the
    deck's motion add their own), the tail depth the inverse. A missing end is refused."""
    sc = load_scenario(SMOKE, overrides={"duration_s": 20.0})
    B.run_bounds([sc], tmp_path, [0], ["road_roughness"], kind="safety", progress=False)
    table = B.safety_table(tmp_path, ["road_roughness"])
    t = table[(table["scenario"] == "T") & (table["class"] == "truck_unloaded")].set_index("end")
    assert set(t.index) == {"", "low", "high"}
    assert t.loc["low", "dlc_median"] / t.loc["", "dlc_median"] == pytest.approx(np.sqrt(0.5), rel=0.05)
    assert t.loc["high", "dlc_median"] / t.loc["", "dlc_median"] == pytest.approx(np.sqrt(2.0), rel=0.05)
    assert t.loc["low", "lift_off_share"] <= t.loc["", "lift_off_share"] <= t.loc["high", "lift_off_share"]
    with pytest.raises(FileNotFoundError, match="empty_truck_tyre_stiffness-low"):
        B.safety_table(tmp_path, ["road_roughness", "empty_truck_tyre_stiffness"])
