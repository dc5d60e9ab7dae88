"""Scenario validation: bad input is refused before any work starts, naming the problem."""

from __future__ import annotations

import pytest

from bridgesim.config import (
    BridgeClosedError,
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
)


def _write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_defaults_are_the_reference_study():
    s = Scenario()
    assert s.traffic.daily_volume == 56_000
    assert sum(s.traffic.composition.as_array()) == pytest.approx(1.0)
    assert s.wind.speed_limit_kmh(12.0) == 110
    assert s.wind.speed_limit_kmh(17.5) == 90
    assert s.wind.speed_limit_kmh(22.0) == 70
    assert s.wind.speed_limit_kmh(25.0) == 70  # the closure speed itself is still open


def test_toml_round_trip_with_overrides(tmp_path):
    p = _write(
        tmp_path,
        'name = "x"\nseed = 3\n[traffic]\ndaily_volume = 30000\n'
        "[wind]\nmean_speed_ms = 12.0\n",  # with speed_range_ms too: refused (tests/test_strict_input.py)
    )
    s = load_scenario(p, overrides={"traffic": {"profile": "weekday"}})
    assert (s.name, s.seed, s.traffic.daily_volume, s.traffic.profile) == ("x", 3, 30000, "weekday")
    assert s.wind.resolve_mean_speed() == 12.0


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[traffic]\ndaily_volumee = 1\n", "traffic.daily_volumee: unknown key"),
        ("[traffic]\ndaily_volume = 'many'\n", "traffic.daily_volume"),
        ("[traffic]\ndaily_volume = -5\n", "greater than or equal to 0"),
        ("[traffic]\nhour = 24\n", "traffic.hour"),
        ("[traffic.composition]\ncar = 0.5\n", "sum to 1"),
        ("[traffic]\ndt_s = 0.1\nlane_change_duration_s = 0.05\n", "lane_change_duration_s"),
        ("[traffic]\nentry_margin_m = 500\n", "traffic.entry_margin_m"),
        ("[traffic]\nprofile = 'sunday'\n", "traffic.profile"),
        ("[wind]\nspeed_range_ms = [15.0, 10.0]\n", "speed_range_ms"),
        ("sed = 1\n", "sed: unknown key"),
        ("this is = not toml", "not valid TOML"),
    ],
)
def test_bad_scenarios_are_rejected_with_the_key_named(tmp_path, text, needle):
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    assert needle in str(info.value)


def test_wind_above_closure_is_refused_as_bridge_closed(tmp_path):
    """A file with wind above closure reads (it is a legitimate W scenario); traffic in it is
    refused when a run with traffic is planned, naming the closure speed."""
    from bridgesim.studies.realisation import plan

    for s in (
        load_scenario(_write(tmp_path, "[wind]\nmean_speed_ms = 26.0\n")),
        scenario_from_dict({"wind": {"speed_range_ms": [20.0, 30.0]}}),
    ):
        with pytest.raises(BridgeClosedError, match="bridge closed"):
            s.check_open_for_traffic()
        for name in ("T", "WT"):
            with pytest.raises(BridgeClosedError, match="--scenario W"):
                plan(s, name, 0)
        assert plan(s, "W", 0).has_wind
    with pytest.raises(BridgeClosedError, match="bridge closed"):
        Scenario().wind.speed_limit_kmh(25.5)
    # with traffic switched off, strong wind is a legitimate wind-only scenario
    s = scenario_from_dict({"wind": {"mean_speed_ms": 40.0}, "traffic": {"enabled": False}})
    assert s.wind.mean_speed_ms == 40.0


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "nope.toml")


def test_every_problem_is_reported_at_once(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, "[traffic]\nhour = 30\nfoo = 1\n[wind]\nbar = 2\n"))
    msg = str(info.value)
    assert "3 problem(s)" in msg and "traffic.hour" in msg and "traffic.foo" in msg and "wind.bar" in msg


def test_turbulence_and_aero_sections_override_the_defaults():
    s = scenario_from_dict({"turbulence": {"intensity_u": 0.12, "n_points": 60}, "aero": {"air_density": 1.25}})
    assert s.turbulence.parameters().intensity_u == 0.12
    assert s.turbulence.n_points == 60 and s.aero.air_density == 1.25
    with pytest.raises(ScenarioError, match="turbulence.length_scale_u"):
        scenario_from_dict({"turbulence": {"length_scale_u": 0}})
    with pytest.raises(ScenarioError, match="aero.colour: unknown key"):
        scenario_from_dict({"aero": {"colour": "red"}})


def test_road_and_vehicle_sections():
    s = scenario_from_dict({"road": {"road_class": "C"}, "vehicles": {"overrides": {"car": {"length": 4.8}}}})
    assert s.road.road_class == "C" and s.vehicles.parameters("car")["length"] == 4.8
    with pytest.raises(ScenarioError, match="road.road_class"):
        scenario_from_dict({"road": {"road_class": "Z"}})
    with pytest.raises(ScenarioError, match="cannot resolve"):
        scenario_from_dict({"road": {"dx_m": 0.3}})
    with pytest.raises(ScenarioError, match="outside the vehicle"):
        scenario_from_dict({"vehicles": {"overrides": {"car": {"length": 3.0}}}})
    with pytest.raises(ScenarioError, match="vehicles.overrides.lorry"):
        scenario_from_dict({"vehicles": {"overrides": {"lorry": {}}}})
    with pytest.raises(ScenarioError, match=r"road.roughness_level_m3: Input should be greater than 0 \(got -1"):
        scenario_from_dict({"road": {"roughness_level_m3": -1e-6}})
    assert scenario_from_dict({"road": {"roughness_level_m3": 32e-6}}).road.roughness_level_m3 == 32e-6
    for cls, value in (("truck_unloaded", 5.0), ("truck_unloaded", -0.1), ("car", 1.0)):
        with pytest.raises(ScenarioError, match=rf"'{cls}': fifth_wheel_height = .*allowed 0-3 \[m\] on a two-body"):
            scenario_from_dict({"vehicles": {"overrides": {cls: {"fifth_wheel_height": value}}}})


def test_per_class_sections_follow_the_vehicle_classes():
    """composition and slow_lane_departure are generated from parameters.VEHICLE_CLASSES:
    one field per class, in class order, defaults from the parameters, each a probability."""
    from bridgesim import parameters as P
    from bridgesim.config import ClassShares, SlowLaneProbability

    for model, defaults in ((ClassShares, P.CLASS_SHARES), (SlowLaneProbability, P.SLOW_LANE_DEPART_PROBABILITY)):
        assert tuple(model.model_fields) == P.VEHICLE_CLASSES
        assert model().as_array().tolist() == [defaults[c] for c in P.VEHICLE_CLASSES]
    with pytest.raises(
        ScenarioError,
        match=r"traffic.slow_lane_departure.bus: Input should be greater than or equal "
        r"to 0 \(got -0.1\)",
    ):
        scenario_from_dict({"traffic": {"slow_lane_departure": {"bus": -0.1}}})
    with pytest.raises(ScenarioError, match="traffic.composition.lorry: unknown key"):
        scenario_from_dict({"traffic": {"composition": {"lorry": 0.1}}})
    with pytest.raises(ScenarioError, match="class shares must sum to 1, they sum to 1.200000"):
        scenario_from_dict({"traffic": {"composition": {"car": 1.0}}})


def test_vehicle_overrides_reach_sumo_as_well_as_the_dynamic_model():
    """An overridden length or speed cap changes SUMO's vType, the session's vehicle lengths
    (deck window, crossings) and the dynamic model alike; the defaults give the same vType
    file as before (bit-identical runs); unknown keys are refused."""
    import xml.etree.ElementTree as ET

    import numpy as np

    from bridgesim import parameters as P
    from bridgesim.config import TrafficConfig
    from bridgesim.seeds import seed_streams
    from bridgesim.studies.realisation import vehicle_models
    from bridgesim.traffic.sumo import CLASS_LENGTH_M, session_for, vtypes_xml

    assert vtypes_xml(TrafficConfig(), Scenario().vehicles.sumo_types()) == vtypes_xml(TrafficConfig())
    np.testing.assert_array_equal(Scenario().vehicles.class_lengths(), CLASS_LENGTH_M)
    s = scenario_from_dict(
        {
            "duration_s": 2.0,
            "traffic": {"warmup_s": 20.0},
            "solver": {"run_up_s": 0.0},
            "vehicles": {"overrides": {"car": {"length": 4.8, "max_speed_kmh": 90.0}, "bus": {"accel": 1.0}}},
        }
    )
    types = {t.get("id"): t.attrib for t in ET.fromstring(vtypes_xml(s.traffic, s.vehicles.sumo_types()))}
    assert types["car"]["length"] == "4.8" and float(types["car"]["maxSpeed"]) == pytest.approx(25.0)
    assert types["bus"]["accel"] == "1.0" and types["van"]["length"] == str(P.VEHICLE_TYPES["van"]["length"])
    assert vehicle_models(s)[P.VEHICLE_CLASSES.index("car")].length == 4.8
    assert "max_speed_kmh" not in s.vehicles.parameters("car")
    session = session_for(s, 110.0, seed_streams(s.seed, 0), read_accel=False)
    cars = session.demand.vclass == P.VEHICLE_CLASSES.index("car")
    assert cars.any() and np.all(session._length[cars] == 4.8)
    with session:  # SUMO itself sees the overridden type
        assert session.sumo.vehicletype.getLength("car") == pytest.approx(4.8)
        assert session.sumo.vehicletype.getMaxSpeed("car") == pytest.approx(25.0)
        assert session.sumo.vehicletype.getLength("bus") == pytest.approx(P.VEHICLE_TYPES["bus"]["length"])
    for bad, needle in (
        ({"car": {"lenght": 4.8}}, "unknown key 'lenght'"),
        ({"car": {"vclass": "truck"}}, "unknown key 'vclass'"),
        ({"truck_loaded": {"bodies": [{"mass": 6000.0, "inertia": 1.0}]}}, "bodies[0] has unknown key 'inertia'"),
        ({"car": {"decel": 9.5}}, "emergency_decel 9.0 m/s^2 is below decel 9.5 m/s^2"),
        ({"car": {"accel": 0.0}}, "accel Input should be greater than 0"),
    ):
        with pytest.raises(ScenarioError, match=None) as info:
            scenario_from_dict({"vehicles": {"overrides": bad}})
        assert needle in str(info.value)
