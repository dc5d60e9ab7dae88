"""Strict input (issue 32): a scenario value of the wrong type, two keys that replace each
other, an empty file or list, a sloppy realisation list, a folder or device given as the
file, and a modal file's damping, each refused (or honoured) by name before any work."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bridgesim import parameters as P
from bridgesim.cli import main
from bridgesim.config import BridgeClosedError, Scenario, ScenarioError, load_scenario, scenario_from_dict

from conftest import ROOT, SMOKE, beam_model


class _Reached(Exception):
    """Raised by a stand-in for the work a command would start: the input was accepted."""


def _write(tmp_path, text, name="s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _refused(argv, capsys) -> str:
    """Run the command line in-process; it must refuse (exit 2, `error: ...`, no traceback)."""
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("error: ") and err.count("error: ") == 1, err
    assert "Traceback" not in err
    return err


@pytest.fixture
def no_work(monkeypatch):
    """Make the runs and SUMO raise _Reached: a refusal must come before them."""
    from bridgesim.studies import study
    from bridgesim.traffic import sumo as traffic

    def reached(*args, **kwargs):
        raise _Reached(args[0] if args else None)

    monkeypatch.setattr(study, "run_realisation", reached)
    monkeypatch.setattr(study, "run_realisations_together", reached)  # what a study's tasks call
    monkeypatch.setattr(traffic, "simulate_traffic", reached)


# ---------------------------------------------------------------------------------------
# 1. strict types
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, message",
    [
        ("duration_s = true\n", "duration_s: Input should be a valid number (got True, a boolean)"),
        (
            'case = "3"\n',
            "case: Input should be a valid integer (got '3', a string; write a whole number without quotes)",
        ),
        ("seed = 1.5\n", "seed: Input should be a valid integer (got 1.5, a float)"),
        (
            "[traffic]\nenabled = 1\n",
            "traffic.enabled: Input should be a valid boolean (got 1, an integer)",
        ),
        (
            '[traffic]\nenabled = "yes"\n',
            "traffic.enabled: Input should be a valid boolean (got 'yes', a string; write true or false without "
            "quotes)",
        ),
        (
            '[wind]\nspeed_range_ms = [20.0, "25"]\n',
            "wind.speed_range_ms.1: Input should be a valid number (got '25', a string; write a number without quotes)",
        ),
        (
            "[traffic]\nhourly_flow_veh_h = [true, 2000.0]\n",
            "traffic.hourly_flow_veh_h.0: Input should be a valid number (got True, a boolean)",
        ),
        (
            "[vehicles.overrides.car]\nlength = true\n",
            "[vehicles.overrides.car]: length = True: expected a number, got a boolean",
        ),
        (
            '[vehicles.overrides.car]\nmax_speed_kmh = "90"\n',
            "max_speed_kmh Input should be a valid number (got '90')",
        ),
    ],
)
def test_a_value_of_the_wrong_type_is_refused_not_coerced(tmp_path, text, message):
    """Lax pydantic read ``duration_s = true`` as 1 s and ``case = "3"`` as 3; the message
    names the key, the value given and the type expected."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    assert message in str(info.value)


def test_wrong_type_on_the_command_line_path(tmp_path, no_work, capsys):
    err = _refused(["run", _write(tmp_path, "duration_s = true\n")], capsys)
    assert "duration_s: Input should be a valid number (got True, a boolean)" in err


def test_integers_read_as_floats_and_every_shipped_scenario_loads():
    """Strictness keeps int -> float (``duration_s = 30``), the command line's float
    overrides, and every scenario file of the repository; a validated scenario validates
    again from its JSON and from its dump (the study's workers and variants do)."""
    s = scenario_from_dict({"duration_s": 30, "wind": {"speed_range_ms": [10, 15]}})
    assert s.duration_s == 30.0 and isinstance(s.duration_s, float) and s.wind.speed_range_ms == (10.0, 15.0)
    files = sorted((ROOT / "scenarios").glob("*.toml")) + sorted((ROOT / "tests" / "data").glob("*.toml"))
    assert len(files) >= 5
    for path in files:
        sc = load_scenario(path)
        assert Scenario.model_validate_json(sc.model_dump_json()) == sc, path
        assert Scenario.model_validate(sc.model_dump(mode="json")) == sc, path
    assert load_scenario(SMOKE, {"duration_s": 10.0}).duration_s == 10.0


# ---------------------------------------------------------------------------------------
# 2. keys that replace each other
# ---------------------------------------------------------------------------------------
def test_mean_wind_and_wind_range_together_are_refused(tmp_path):
    both = "[wind]\nmean_speed_ms = 22.0\nspeed_range_ms = [20.0, 25.0]\n"
    message = "wind.mean_speed_ms = 22.0 and wind.speed_range_ms = [20.0, 25.0] are given together; give one"
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(_write(tmp_path, both))
    with pytest.raises(ScenarioError, match="are given together"):
        scenario_from_dict({"wind": {"mean_speed_ms": 22.0, "speed_range_ms": [20.0, 25.0]}})
    # the mean alone: the default range is dropped, so the resolved scenario shows one wind
    s = scenario_from_dict({"wind": {"mean_speed_ms": 22.0}})
    assert s.wind.speed_range_ms is None and s.wind.resolve_mean_speed() == 22.0
    assert json.loads(s.model_dump_json())["wind"]["speed_range_ms"] is None
    assert Scenario.model_validate_json(s.model_dump_json()) == s


def test_wind_flag_replaces_the_files_range(no_work):
    """`bridgesim traffic smoke.toml --wind 15`: the file's speed_range_ms gives way to the flag."""
    with pytest.raises(_Reached) as info:
        main(["traffic", str(SMOKE), "--wind", "15"])
    scenario = info.value.args[0]
    assert scenario.wind.mean_speed_ms == 15.0 and scenario.wind.speed_range_ms is None


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "[traffic]\ndaily_volume = 30000\nhourly_flow_veh_h = [1000.0, 2000.0]\n",
            "traffic.hourly_flow_veh_h and traffic.daily_volume are given together, but traffic.hourly_flow_veh_h "
            "replaces daily_volume, profile, hour, eastbound_share (they would be ignored); give one or the other",
        ),
        (
            '[bridge]\nmodal_file = "m.parquet"\nstructure = "deflection_theory"\n',
            "bridge.modal_file and bridge.structure are given together, but bridge.modal_file replaces structure",
        ),
    ],
)
def test_a_key_beside_the_key_that_replaces_it_is_refused(tmp_path, text, message):
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    assert message in str(info.value)


# ---------------------------------------------------------------------------------------
# 3. empty file, empty list
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("text", ["", "\n\n", "# nothing yet\n   \n# still nothing\n"])
def test_an_empty_scenario_file_is_refused(tmp_path, text, no_work, capsys):
    """It would have run the whole default study (18 runs)."""
    path = _write(tmp_path, text, "empty.toml")
    err = _refused(["run", path], capsys)
    assert f"{path}: the scenario file is empty (no key, only blank lines or comments)" in err
    assert "give the keys that differ from the defaults" in err
    with pytest.raises(ScenarioError, match="is empty"):  # an override does not fill it
        load_scenario(path, {"duration_s": 10.0})


def test_no_scenario_file_still_runs_on_the_defaults(no_work):
    """Only an empty FILE is refused: `bridgesim traffic` without one takes the defaults."""
    with pytest.raises(_Reached) as info:
        main(["traffic", "--wind", "12"])
    assert info.value.args[0].duration_s == P.RECORDED_DURATION_S


def test_an_empty_list_of_scenarios_is_refused(tmp_path, no_work, capsys):
    """``scenarios = []`` wrote nothing and exited 0."""
    err = _refused(["run", _write(tmp_path, "scenarios = []\n")], capsys)
    assert 'scenarios: [] runs nothing; allowed: a non-empty list of W, T, WT, e.g. ["W", "T", "WT"]' in err


# ---------------------------------------------------------------------------------------
# 4. realisations
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, message",
    [
        ("0,,1", "--realisations '0,,1': part 2 is empty (a comma too many) (allowed: indices 0..9999 as 0-5"),
        ("0,1,", "--realisations '0,1,': part 3 is empty (a comma too many)"),
        (",2", "--realisations ',2': part 1 is empty"),
        (",", "--realisations ',': no index given (allowed"),  # the message it always had
    ],
)
def test_an_empty_part_of_realisations_is_refused(text, message, no_work, capsys):
    assert message in _refused(["run", SMOKE, "--realisations", text], capsys)


def test_realisation_syntax_still_allowed():
    from bridgesim.studies.study import parse_realisations

    assert parse_realisations("0-5", 0) == [0, 1, 2, 3, 4, 5]
    assert parse_realisations("0,2,4", 0) == [0, 2, 4]
    assert parse_realisations("3", 0) == [3]
    assert parse_realisations(" 4 , 1-2 ", 0) == [1, 2, 4]
    assert parse_realisations(None, 2) == [0, 1]


# ---------------------------------------------------------------------------------------
# 5. messages that misled
# ---------------------------------------------------------------------------------------
def test_a_folder_given_as_the_scenario_is_named(tmp_path, no_work, capsys):
    err = _refused(["run", tmp_path], capsys)
    assert f"{tmp_path}: is a folder, not a scenario file; give the path of a scenario .toml file" in err


@pytest.mark.parametrize("device", ["/dev/null", "/dev/stdin"])
def test_a_device_given_as_the_scenario_is_named(device, no_work, capsys):
    if not Path(device).exists() or Path(device).is_file():
        pytest.skip(f"{device} is missing or a regular file here")
    err = _refused(["run", device], capsys)
    assert f"{device}: not a regular file (a device, pipe or socket); give the path of a scenario .toml file" in err


def test_a_missing_file_keeps_its_message(tmp_path, no_work, capsys):
    assert f"{tmp_path / 'nope.toml'}: scenario file not found" in _refused(["run", tmp_path / "nope.toml"], capsys)


def test_a_byte_order_mark_is_skipped(tmp_path):
    """Some Windows editors start UTF-8 with a BOM; tomllib read it as "Invalid statement"."""
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + SMOKE.read_bytes())
    assert load_scenario(path) == load_scenario(SMOKE)


@pytest.mark.parametrize(
    "wind, message",
    [
        ("25.0001", "mean wind 25.0001 m/s is above the closure speed 25.0000 m/s"),
        ("25.004", "mean wind 25.004 m/s is above the closure speed 25.000 m/s"),
        ("30", "mean wind 30.00 m/s is above the closure speed 25.00 m/s"),  # as it always read
    ],
)
def test_closure_message_shows_the_digits_that_differ(wind, message, no_work, capsys):
    assert message in _refused(["traffic", "--wind", wind], capsys)
    with pytest.raises(BridgeClosedError, match=message):
        Scenario().wind.check_open(float(wind))


def test_an_override_does_not_hide_the_files_invalid_value(tmp_path, no_work, capsys):
    """`--duration 30` replaced the file's ``duration_s = -5`` before validation."""
    path = _write(tmp_path, "duration_s = -5.0\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, {"duration_s": 30.0})
    assert "duration_s: Input should be greater than 0 (got -5.0)" in str(info.value)
    err = _refused(["run", path, "--duration", "30"], capsys)
    assert f"{path}: invalid scenario (1 problem(s))" in err and "(got -5.0)" in err
    err = _refused(["traffic", path, "--duration", "30"], capsys)
    assert "(got -5.0)" in err
    # a valid file: the override still applies, and a bad override is still named
    assert load_scenario(SMOKE, {"duration_s": 12.0}).duration_s == 12.0
    assert "duration_s: Input should be a finite number (got nan)" in _refused(
        ["run", SMOKE, "--duration", "nan"], capsys
    )


# ---------------------------------------------------------------------------------------
# 6. damping: the model's own unless the scenario sets it
# ---------------------------------------------------------------------------------------
def test_a_modal_files_damping_applies_unless_the_scenario_sets_one(tmp_path):
    from bridgesim.bridge import modal
    from bridgesim.studies.realisation import bridge_model

    zeta = np.array([0.02, 0.03, 0.04])
    model = beam_model(P.DECK_LENGTH_M, 1e12, 2e4, 3, n_stations=61, zeta=zeta, inertia=2e6).renormalised()
    path = modal.save(model, tmp_path / "fe.parquet")
    own = scenario_from_dict({"bridge": {"modal_file": str(path)}})
    assert own.bridge.damping_ratio is None
    np.testing.assert_array_equal(bridge_model(own).zeta, zeta)
    assert json.loads(own.model_dump_json())["bridge"]["damping_ratio"] is None  # the runs row: the model's
    set_ = scenario_from_dict({"bridge": {"modal_file": str(path), "damping_ratio": 0.01}})
    np.testing.assert_array_equal(bridge_model(set_).zeta, np.full(3, 0.01))
    assert json.loads(set_.model_dump_json())["bridge"]["damping_ratio"] == 0.01  # the runs row: the scenario's


def test_the_built_in_model_keeps_the_structural_damping():
    """The default results stay bit-identical: the built-in model carries STRUCTURAL_DAMPING."""
    from bridgesim.studies.realisation import bridge_model

    assert Scenario().bridge.damping_ratio is None
    model = bridge_model(Scenario())
    np.testing.assert_array_equal(model.zeta, np.full(model.n_modes, P.STRUCTURAL_DAMPING))
    explicit = bridge_model(scenario_from_dict({"bridge": {"damping_ratio": 0.01}}))
    np.testing.assert_array_equal(explicit.zeta, np.full(model.n_modes, 0.01))


def test_a_run_on_a_modal_file_uses_and_records_the_damping_it_was_given(tmp_path):
    """End to end: the run's stored model carries the file's damping, and its runs row says
    whose damping it was (``damping_source``)."""
    from dataclasses import replace

    from bridgesim.bridge import modal
    from bridgesim.config import load_scenario
    from bridgesim.results.tables import read_table
    from bridgesim.studies.realisation import bridge_model
    from bridgesim.studies.study import run_study

    from conftest import TINY

    default = bridge_model(load_scenario(TINY))  # the built-in model as an FE program would export it
    zeta = np.linspace(0.01, 0.03, default.n_modes)
    path = modal.save(replace(default, zeta=zeta), tmp_path / "fe.parquet")
    for bridge, case, want, source in (
        ({"modal_file": str(path)}, 1, zeta, "model"),
        ({"modal_file": str(path), "damping_ratio": 0.002}, 2, np.full(default.n_modes, 0.002), "scenario"),
    ):
        sc = load_scenario(TINY, {"bridge": bridge, "case": case, "duration_s": 1.0, "solver": {"start": "static"}})
        run_study([sc], ["W"], [0], tmp_path / "out", progress=False)
        row = read_table(tmp_path / "out", "runs", case=case).iloc[0]
        assert row["damping_source"] == source
        np.testing.assert_array_equal(modal.load(tmp_path / "out" / row["modal_model"]).zeta, want)
