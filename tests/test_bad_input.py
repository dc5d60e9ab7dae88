"""Issue 13, every bad input named: each user error of the command line is refused before any
work with exit code 2 and a message that names the key or flag, the value and what is
allowed, and never with a traceback.

The table (``BAD``) is run in-process through :func:`bridgesim.cli.main`; the expensive entry
points (a run, a SUMO session, the envelope computation, a new bridge model) are replaced by
functions that fail the test, so a refusal that came after the work started would show. A
few checks run the installed ``bridgesim`` command in a subprocess (no traceback, a pipe
into ``head`` ends quietly).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bridgesim import parameters as P
from bridgesim.bridge import modal
from bridgesim.cli import main

from conftest import ROOT, SMOKE, beam_model

BRIDGESIM = Path(sys.executable).with_name("bridgesim")


# ---------------------------------------------------------------------------------------
# inputs on disk
# ---------------------------------------------------------------------------------------
def _model(length=P.DECK_LENGTH_M, n_modes=3):
    return beam_model(length, 1e12, 2e4, n_modes, n_stations=61, zeta=0.005, inertia=2e6).renormalised()


def _modal_csv(folder: Path, name: str, edit=None, modes_edit=None) -> Path:
    """A valid modal CSV (and sidecar) of a beam, optionally broken by ``edit(frame)``."""
    path = modal.save(_model(), folder / f"{name}.csv")
    if edit is not None:
        frame = pd.read_csv(path)
        frame = edit(frame)
        frame.to_csv(path, index=False)
    if modes_edit is not None:
        side = path.with_suffix(".modes.csv")
        modes = pd.read_csv(side)
        modes_edit(modes)
        modes.to_csv(side, index=False)
    return path


def _set(column, row, value):
    def edit(frame):
        frame[column] = frame[column].astype(object)
        frame.loc[row, column] = value
        return frame

    return edit


def _toml(folder: Path, name: str, text: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Bad (and good) input files in one folder; ``{tmp}`` in the table's argv is this folder."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    d = tmp_path_factory.mktemp("badinput")
    smoke = SMOKE.read_text()
    _toml(d, "bad_key", "sed = 1\n")
    _toml(d, "override_typo", smoke + "\n[vehicles.overrides.car]\nlenght = 4.8\n")
    _toml(d, "override_axle_typo", smoke + "\n[vehicles.overrides.car]\naxles = [{x = 0.9, k_ss = 1.0}]\n")
    _toml(d, "override_speed", smoke + "\n[vehicles.overrides.bus]\nmax_speed_kmh = -5.0\n")
    _toml(d, "override_factor", smoke + "\n[vehicles.overrides.van]\nspeed_factor = [1.0, 0.1, 1.2, 0.8]\n")
    _toml(d, "sticky_tyres", smoke + '\n[mechanisms]\nunilateral_tyre_contact = "sticky"\n')
    _toml(d, "no_coefficients", smoke + f'\n[vehicles]\naero_coefficients_file = "{d}/nope.csv"\n')
    (d / "bad_coefficients.csv").write_text("class,yaw_deg,C_S,C_L,C_R,C_P\ncar,0,0,0.1,0,0\ncar,45,abc,0.3,0.2,0\n")
    _toml(d, "bad_coefficients", smoke + f'\n[vehicles]\naero_coefficients_file = "{d}/bad_coefficients.csv"\n')
    _toml(d, "icy", smoke + '\n[vehicles]\nroad_surface = "icy"\n')
    _toml(d, "loose", smoke.replace("[solver]\n", '[solver]\ncoupling = "loose"\n'))
    _toml(d, "staggered_once", smoke.replace("[solver]\n", '[solver]\ncoupling = "staggered"\nmax_iterations = 1\n'))
    _toml(
        d,
        "mechanism_conflict",
        smoke.replace("[solver]\n", '[solver]\nvehicle_model = "dynamic"\n')
        + "\n[mechanisms]\nvehicle_bridge_interaction = false\n",
    )
    _toml(
        d,
        "late_incident",
        smoke + "\n[[traffic.incidents]]\nx_m = 1000.0\nstart_s = 45.0\nduration_s = 10.0\n",
    )
    _toml(d, "incident_off_deck", smoke + "\n[[traffic.incidents]]\nx_m = -20.0\n")
    closure = "\n[[traffic.lane_closures]]\nx_start_m = 1000.0\n"
    _toml(d, "closure_backwards", smoke + closure + "x_end_m = 1010.0\n")
    _toml(d, "closure_off_window", smoke + closure + "x_end_m = 3000.0\n")
    _toml(d, "closure_too_early", smoke + closure + "x_end_m = 1100.0\nstart_s = -400.0\n")
    _toml(
        d,
        "closures_overlap",
        smoke + closure + "x_end_m = 1100.0\n" + closure.replace("1000.0", "1050.0") + "x_end_m = 1200.0\n",
    )
    _toml(
        d,
        "closures_near",
        smoke + closure + "x_end_m = 1100.0\n" + closure.replace("1000.0", "1100.5") + "x_end_m = 1200.0\n",
    )
    _toml(
        d,
        "incident_in_closure",
        smoke
        + closure
        + "x_end_m = 1100.0\n"
        + "\n[[traffic.incidents]]\nx_m = 1050.0\nstart_s = 5.0\nduration_s = 10.0\n",
    )
    _toml(d, "flow_negative", smoke.replace("[traffic]", "[traffic]\nhourly_flow_veh_h = [1000.0, -5.0]"))
    _toml(d, "operated", smoke + "\n[operation]\nwind_responsive = true\n")
    _toml(d, "long_gust", smoke + "\n[operation]\nwind_responsive = true\nmean_window_s = 2.0\ngust_window_s = 3.0\n")
    _toml(
        d, "odd_ban", smoke + '\n[operation]\nwind_responsive = true\nbans = [{vclass = "caravan", above_ms = 15.0}]\n'
    )
    _toml(d, "negative_traffic_scale", smoke + "\n[mechanisms]\ntraffic_deck_aero_scale = -1.0\n")
    for name, seg, fade in (
        ("segment_steps", 600.05, 120.0),
        ("segment_fade", 300.0, 300.0),
        ("segment_room", 120.2, 120.0),
    ):
        _toml(d, name, smoke + f"\n[turbulence]\nsegment_s = {seg}\nsegment_overlap_s = {fade}\n")
    _toml(d, "truss", smoke.replace("[wind]", '[bridge]\nstructure = "truss"\n\n[wind]'))
    _toml(d, "buffers_open", smoke.replace("[wind]", '[bridge]\nlongitudinal_buffers = "open"\n\n[wind]'))
    (d / "odd_coefficients.csv").write_text("class,yaw_deg,C_S,C_L,C_R,C_P\nvan,0,0.2,0.1,0,0\nvan,90,0.8,0.5,0.4,0\n")
    _toml(d, "odd_coefficients", smoke + f'\n[vehicles]\naero_coefficients_file = "{d}/odd_coefficients.csv"\n')
    _toml(d, "no_modal_file", smoke.replace("[wind]", f'[bridge]\nmodal_file = "{d}/nope.parquet"\n\n[wind]'))
    short = modal.save(_model(length=1000.0), d / "short_deck.parquet")
    _toml(d, "short_deck", smoke.replace("[wind]", f'[bridge]\nmodal_file = "{short}"\n\n[wind]'))
    _toml(d, "windy", smoke.replace("speed_range_ms = [20.0, 25.0]", "speed_range_ms = [20.0, 30.0]"))
    (d / "latin1.toml").write_bytes('name = "Storebælt"\n'.encode("latin-1"))
    _modal_csv(d, "text", _set("h_01", 2, "abc"))
    _modal_csv(d, "nan_shape", _set("a_03", 4, np.nan))
    _modal_csv(d, "inf_slope", _set("dh_02", 7, np.inf))
    _modal_csv(d, "neg_freq", modes_edit=lambda m: m.__setitem__("f_hz", [0.1, -0.5, 0.9]))
    _modal_csv(d, "text_freq", modes_edit=lambda m: m.__setitem__("f_hz", ["abc", 0.5, 0.9]))
    _modal_csv(d, "neg_mass", _set("m", 0, -1.0))
    (d / "empty.csv").write_text("")
    (d / "empty.modes.csv").write_text("mode,f_hz,zeta\n")
    (d / "modes.txt").write_text("x,m,I\n")
    # a folder a failed run left (partition folders, no committed file, no runs row)
    (d / "failed" / "table=modal" / "case=3" / "scenario=W" / "realisation=0").mkdir(parents=True)
    (d / "failed" / "models").mkdir()
    # a results folder with runs of case 3 only (a stand-in runs table)
    runs = d / "results" / "table=runs" / "case=3" / "scenario=W" / "realisation=0"
    runs.mkdir(parents=True)
    pq.write_table(pa.table({"name": ["smoke"]}), runs / "part-0.parquet")
    (d / "a_file").write_text("not a folder")
    return d


# ---------------------------------------------------------------------------------------
# the table: (argv, fragment of stderr)
# ---------------------------------------------------------------------------------------
S = str(SMOKE)
BAD = [
    # run: flags
    (["run", S, "--realisations", "x"], "--realisations 'x': 'x' is not an index or a range (allowed: indices 0..9999"),
    (["run", S, "--realisations", "-1"], "--realisations '-1': index -1 is outside 0..9999"),
    (["run", S, "--realisations", "0-99999999"], "--realisations '0-99999999': index 99999999 is outside 0..9999"),
    (["run", S, "--realisations", "5-2"], "range '5-2' is reversed"),
    (["run", S, "--realisations", ","], "--realisations ',': no index given"),
    (["run", S, "--workers", "0"], "--workers: 0 is outside 1..256"),
    (["run", S, "--workers", "-3"], "--workers: -3 is outside 1..256"),
    (["run", S, "--workers", "two"], "--workers: 'two' is not a whole number (allowed: 1..256)"),
    (["run", S, "--scenario", "TW"], "unknown scenario 'TW'"),
    (["run", S, "--scenario", ""], "--scenario '': unknown scenario ''"),
    (["run", S, "--out", ""], "--out '': give a results folder"),
    (["run", S, "--scheduler", "nowhere"], "--scheduler 'nowhere': not an address; give 'local', a scheduler address"),
    (["run", S, "--scheduler", "{tmp}/missing.json"], "missing.json': scheduler file not found"),
    (["run", S, "--out", "s3://bucket/study"], "--out s3://bucket/study: a URL is written by Dask workers; give"),
    (["run", S, "--until", "h_mean"], "--until 'h_mean': allowed h_min, h_max, p_min, p_max, alpha_min, alpha_max"),
    (["run", S, "--until", "h_max", "--precision", "0%"], "--precision: precision '0%': allowed above 0"),
    (["run", S, "--until", "h_max", "--fractile", "1.5"], "--fractile 1.5: allowed 0 < value < 1"),
    (["run", S, "--until", "h_max", "--confidence", "0"], "--confidence 0.0: allowed 0 < value < 1"),
    (["run", S, "--until", "h_max", "--at", "9000"], "--at 9000.0: allowed 0..2694 m"),
    (["run", S, "--until", "h_max", "--target-scenario", "X"], "--target-scenario 'X': allowed W, T, WT"),
    (["run", S, "--until", "h_max", "--realisations", "0-3"], "--realisations with --until: the study chooses"),
    (["run", S, "--until", "h_max", "--scenario", "W"], "--until h_max: its scenario WT is not among the runs (W)"),
    (["run", S, "--until", "h_max", "--max-realisations", "2"], "--max-realisations: 2 is outside 3..10000"),
    (["run", S, "--duration", "-5"], "duration_s: Input should be greater than 0 (got -5.0)"),
    (["run", S, "--duration", "nan"], "duration_s: Input should be a finite number (got nan)"),
    # run: files
    (["run", "{tmp}/missing.toml"], "missing.toml: scenario file not found"),
    (["run", "{tmp}/bad_key.toml"], "sed: unknown key"),
    (["run", "{tmp}/latin1.toml"], "not a UTF-8 text file"),
    (["run", "{tmp}/override_typo.toml"], "[vehicles.overrides.car]: unknown key 'lenght'; allowed: length,"),
    (["run", "{tmp}/override_axle_typo.toml"], "[vehicles.overrides.car]: axles[0] has unknown key 'k_ss'"),
    (["run", "{tmp}/override_speed.toml"], "[vehicles.overrides.bus]: max_speed_kmh Input should be greater than 0"),
    (["run", "{tmp}/override_factor.toml"], "speed_factor must be [mean, sd, min, max]"),
    (["run", "{tmp}/windy.toml", "--scenario", "T"], "wind.speed_range_ms reaches 30.0 m/s, above the closure speed"),
    (["run", "{tmp}/short_deck.toml", "--out", "{tmp}/out_short"], "stations span x = 0 .. 1000 m, which does not"),
    # a planning error in the second file: raised before the first file's runs
    (["run", S, "{tmp}/no_modal_file.toml", "--out", "{tmp}/out_second"], "nope.parquet: modal file not found"),
    # envelopes
    (["envelopes", "{tmp}/nowhere"], "nowhere: no such results folder"),
    (["envelopes", "{tmp}/a_file"], "a_file: no such results folder"),
    (["envelopes", "{tmp}/failed"], "no complete run in this folder (a run that failed or was interrupted"),
    (["envelopes", "{tmp}"], "not a bridgesim results folder (no table=runs)"),
    (["envelopes", "{tmp}/results", "--case", "7"], "--case 7: no runs of case 7 in"),
    (["envelopes", "{tmp}/results", "--case", "x"], "--case: 'x' is not a whole number (allowed: 0..99)"),
    (["envelopes", "{tmp}/results", "--png", "{tmp}/a_file"], "--png {tmp}/a_file: cannot make the figure folder"),
    (["envelopes", "{tmp}/results", "--format", "xml"], "--format: invalid choice: 'xml'"),
    # modes: flags
    (["modes", "--n-modes", "0"], "--n-modes: 0 is outside 1..200"),
    (["modes", "--png-modes", "500"], "--png-modes: 500 is outside 1..200"),
    (
        ["modes", "--png", "{tmp}/no_folder/modes.png"],
        "--png {tmp}/no_folder/modes.png: the folder {tmp}/no_folder does",
    ),
    (["modes", "--save", "{tmp}/m.txt"], "--save {tmp}/m.txt: unknown file type '.txt' (use .parquet or .csv)"),
    (["modes", "--save", "{tmp}/no_folder/m.csv"], "the folder {tmp}/no_folder does not exist"),
    # modes: modal files
    (["modes", "--file", "{tmp}/text.csv"], "column 'h_01' row 3 holds 'abc', not a number"),
    (["modes", "--file", "{tmp}/nan_shape.csv"], "mode 3: column a_03 has a non-finite value nan at station 4"),
    (["modes", "--file", "{tmp}/inf_slope.csv"], "mode 2: column dh_02 has a non-finite value inf at station 7"),
    (["modes", "--file", "{tmp}/neg_freq.csv"], "mode 2: f_hz = -0.5 Hz; natural frequencies must be > 0"),
    (["modes", "--file", "{tmp}/text_freq.csv"], "mode 1: f_hz is 'abc', not a number"),
    (["modes", "--file", "{tmp}/neg_mass.csv"], "column 'm' is -1 at station 0"),
    (["modes", "--file", "{tmp}/empty.csv"], "empty.csv: not a readable CSV file"),
    (["modes", "--file", "{tmp}/modes.txt"], "unknown modal file type '.txt'"),
    (["modes", "--file", "{tmp}/nope.parquet"], "nope.parquet: modal file not found"),
    # traffic
    (["traffic", "--wind", "30"], "bridge closed: mean wind 30.00 m/s is above the closure speed 25.00 m/s"),
    (["traffic", "{tmp}/windy.toml"], "bridge closed: wind.speed_range_ms reaches 30.0 m/s"),
    (["traffic", "--wind", "-3"], "wind.mean_speed_ms: Input should be greater than or equal to 0 (got -3.0)"),
    (["traffic", "--realisation", "-1"], "--realisation: -1 is outside 0..1000000000"),
    (["traffic", "--duration", "0"], "duration_s: Input should be greater than 0 (got 0.0)"),
    # wheels and dlc
    (["wheels", "{tmp}/nowhere"], "nowhere: no such results folder"),
    (["wheels", "{tmp}/results"], "no T or WT run (wheel loads need traffic)"),
    (["wheels", "{tmp}/results", "--by", "class,lane"], "--by class,lane: unknown key 'lane' (allowed: case, scenario"),
    (["dlc", "--speeds", "50,x"], "--speeds 50,x: 'x' is not a number"),
    (["dlc", "--speeds", "0"], "--speeds 0: 0 km/h is outside 0 < v <= 250"),
    (["dlc", "--road-classes", "AZ"], "--road-classes AZ: 'Z' is not an ISO 8608 class (A-H)"),
    (["dlc", "--road-classes", ""], "--road-classes '': give one or more ISO 8608 classes"),
    (["dlc", "{tmp}/nope.toml"], "nope.toml: scenario file not found"),
    (["dlc", "{tmp}/sticky_tyres.toml"], "mechanisms.unilateral_tyre_contact: Input should be a valid boolean"),
    # crosswind and safety
    (["crosswind", "--speeds", "-5"], "--speeds -5: -5 km/h is outside 0 <= v <= 250"),
    (["crosswind", "--gust-factor", "5"], "--gust-factor 5: outside 1 <= G <= 3"),
    (["crosswind", "--png", "{tmp}/cw.txt"], "--png {tmp}/cw.txt: unknown file type '.txt' (use .png)"),
    (["crosswind", "{tmp}/no_coefficients.toml"], "aero_coefficients_file: {tmp}/nope.csv: coefficient file not found"),
    (["crosswind", "{tmp}/bad_coefficients.toml"], "class 'car' holds a value that is not a number"),
    (["crosswind", "{tmp}/icy.toml"], "vehicles.road_surface: Input should be 'dry' or 'wet' (got 'icy')"),
    (["run", "{tmp}/loose.toml"], "solver.coupling: Input should be 'iterated' or 'staggered' (got 'loose')"),
    (["run", "{tmp}/staggered_once.toml"], 'solver.max_iterations = 1: with solver.coupling = "staggered"'),
    (["crosswind", "{tmp}/odd_coefficients.toml"], "class 'van': C_S and C_R must be 0 at yaw 0"),
    (["safety", "{tmp}/results"], "no T or WT run (safety statistics need traffic)"),
    (["safety", "{tmp}/results", "--by", "lane"], "--by lane: unknown key 'lane'"),
    (["superposition", "{tmp}/nowhere"], "nowhere: no such results folder"),
    (["superposition", "{tmp}/results"], "no T, WT runs (scenarios there: W); the definitions need W, T and WT"),
    (["superposition", "{tmp}/results", "--location", "edge"], "--location: invalid choice: 'edge'"),
    (["fatigue", "{tmp}/nowhere"], "nowhere: no such results folder"),
    (["flutter", "--wind", "10:5:1"], "--wind 10:5:1: allowed 0 < LO < HI <= 300 m/s and 0 < STEP <= HI - LO"),
    (["flutter", "--wind", "fast"], "--wind fast: give LO:HI:STEP in m/s"),
    (["flutter", "--traffic", "bogus"], "--traffic bogus: give empty, jam, jam-eastbound, jam-westbound or FOLDER@"),
    (["flutter", "--derivatives", "{tmp}/missing.csv"], "missing.csv: no such file of flutter derivatives"),
    (["buffeting", "--self-excited", "{tmp}/missing.csv"], "missing.csv: no such file of flutter derivatives"),
    (["buffeting", "--admittance", "sears"], "--admittance: invalid choice: 'sears'"),
    (["fatigue", "{tmp}/results"], "no T, WT runs (scenarios there: W); the damage table needs W, T and WT"),
    (["compare", "{tmp}/nowhere", "{tmp}/results"], "nowhere: no such results folder"),
    (["compare", "{tmp}/results", "{tmp}/results"], "results: no WT run (scenarios there: W)"),
    # extremes
    (["extremes", "{tmp}/nowhere"], "nowhere: no such results folder"),
    (["extremes", "{tmp}/results"], "results: no WT run (there: W)"),
    (["extremes", "{tmp}/results", "--scenario", "W", "--quantity", "h_mean"], "--quantity 'h_mean': allowed h_min"),
    (["extremes", "{tmp}/results", "--scenario", "W", "--fractile", "0"], "--fractile 0.0: allowed 0 < value < 1"),
    (["extremes", "{tmp}/results", "--scenario", "W", "--at", "east"], "--at 'east': give a position [m]"),
    (["extremes", "{tmp}/results", "--scenario", "W", "--at", "-4"], "--at '-4': allowed 0..2694 m"),
    (["extremes", "{tmp}/results", "--scenario", "W", "--precision", "abc"], "--precision: precision 'abc': give a"),
    (["extremes", "{tmp}/results", "--scenario", "W"], "no case has 3 or more complete W runs (a Gumbel fit needs 3"),
    (["run", "{tmp}/late_incident.toml"], "traffic.incidents[0].start_s = 45 s: after the recorded window"),
    (["run", "{tmp}/incident_off_deck.toml"], "traffic.incidents.0.x_m: Input should be greater than or equal to 0"),
    (["run", "{tmp}/closure_backwards.toml"], "x_end_m = 1010 m must lie at least 20 m beyond x_start_m = 1000 m"),
    (["run", "{tmp}/closure_off_window.toml"], "traffic.lane_closures.0.x_end_m: Input should be less than 2894"),
    (
        ["run", "{tmp}/closure_too_early.toml"],
        "traffic.lane_closures[0].start_s = -400 s: outside the simulated time (allowed -(traffic.warmup_s + "
        "solver.run_up_s) = -250 <= start_s",
    ),
    (["run", "{tmp}/closures_overlap.toml"], "traffic.lane_closures[0] and [1] close the same lane of eastbound over"),
    (["run", "{tmp}/closures_near.toml"], "ends at 1100 and 1100.5 m are closer than 1 m"),
    (
        ["run", "{tmp}/incident_in_closure.toml"],
        "traffic.incidents[0] stands in lane 0 at 1050 m while traffic.lane_closures[0]",
    ),
    (["run", "{tmp}/flow_negative.toml"], "traffic.hourly_flow_veh_h.1: Input should be greater than or equal to 0"),
    (["run", "{tmp}/segment_steps.toml"], "turbulence.segment_s = 600.05 s must be a whole number of wind steps"),
    (
        ["run", "{tmp}/segment_fade.toml"],
        "turbulence.segment_overlap_s = 300 s must be shorter than turbulence.segment_s",
    ),
    (["run", "{tmp}/segment_room.toml"], "turbulence.segment_s = 120.2 s leaves no room beside the fade"),
    (["run", "{tmp}/long_gust.toml"], "operation.gust_window_s = 3 s is longer than operation.mean_window_s = 2 s"),
    (["run", "{tmp}/odd_ban.toml"], "operation.bans.0.vclass: Input should be 'car', 'van', 'bus', 'truck_unloaded'"),
    (["traffic", "{tmp}/operated.toml"], "operation.wind_responsive = true: `bridgesim traffic` runs SUMO without"),
    # attribute
    (["run", "{tmp}/mechanism_conflict.toml"], "vehicle_bridge_interaction = false and solver.vehicle_model"),
    (["run", "{tmp}/negative_traffic_scale.toml"], "mechanisms.traffic_deck_aero_scale: Input should be greater"),
    (
        ["run", "{tmp}/truss.toml"],
        "bridge.structure: Input should be 'cable_dofs' or 'deflection_theory' (got 'truss')",
    ),
    (
        ["run", "{tmp}/buffers_open.toml"],
        "bridge.longitudinal_buffers: Input should be 'locked' or 'free' (got 'open')",
    ),
    (["modes", "--structure", "truss"], "argument --structure: invalid choice: 'truss'"),
    (["attribute", "--out", "{tmp}/attr"], "give the scenario files to run (or --analyse-only"),
    (["attribute", S, "--location", "east"], "--location 'east': allowed midspan, span, all"),
    (["attribute", S, "--out", ""], "--out '': give an attribution folder"),
    (["attribute", "--analyse-only", "--out", "{tmp}/nowhere"], "nowhere: no such attribution folder"),
    (["attribute", "--analyse-only", "--out", "{tmp}/results"], "results: no complete attribution step"),
    (["bounds", "--out", "{tmp}/bounds"], "give the scenario files to run, one per case (or --analyse-only"),
    (["bounds", S, "--bands", "lift,vehicle_lift"], "--bands 'lift,vehicle_lift': unknown band 'lift'; known: vehi"),
    (["bounds", S, "--out", ""], "--out '': give a bounds folder"),
    (["bounds", "--analyse-only", "--out", "{tmp}/nowhere"], "nowhere: no such bounds folder"),
    (["bounds", "--analyse-only", "--out", "{tmp}/results"], "results: no base folder with runs"),
    (["bounds", "--analyse-only", "--out", "{tmp}/results", "--location", "edge"], "--location 'edge': allowed"),
    (["worst", "--out", "{tmp}/worst"], "give the scenario files to run, one per case (or --analyse-only"),
    (["worst", S, "--states", "free,gridlock"], "--states 'free,gridlock': allowed a comma-separated list of free"),
    (["worst", S, "--out", ""], "--out '': give a search folder"),
    (["worst", "--analyse-only", "--out", "{tmp}/nowhere"], "nowhere: no such search folder"),
    (["worst", "--analyse-only", "--out", "{tmp}/results"], "results: no search results"),
    (["coherence", S, "--scales", "0,-1"], "--scales 0,-1: -1 is outside 0 <= scale <= 10"),
    (["coherence", S, "--band", "0.5,0.05"], "--band 0.5,0.05: give two frequencies, low then high"),
    (["coherence", S, "--separations", "x"], "--separations x: 'x' is not a number (m, e.g. 5,10,20)"),
    # the command itself
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    ([], "the following arguments are required: command"),
]


def _no_work(*args, **kwargs):
    raise AssertionError("work started before the bad input was refused")


@pytest.fixture
def refuse_work(monkeypatch):
    """Make every expensive entry point fail the test: runs, SUMO, envelopes, a new model."""
    from bridgesim.analysis import crossings, envelopes
    from bridgesim.bridge import structure
    from bridgesim.studies import attribution, distributed, study
    from bridgesim.traffic import sumo as traffic
    from bridgesim.vehicles import vehicle_aero, wheel_loads

    monkeypatch.setattr(study, "run_realisation", _no_work)
    monkeypatch.setattr(study, "run_realisations_together", _no_work)  # what a study's tasks call
    monkeypatch.setattr(distributed, "connect", _no_work)
    monkeypatch.setattr(traffic.TrafficSession, "start", _no_work)
    monkeypatch.setattr(traffic, "simulate_traffic", _no_work)
    monkeypatch.setattr(envelopes, "summary_table", _no_work)
    monkeypatch.setattr(envelopes, "write_figures", _no_work)
    monkeypatch.setattr(crossings, "crossing_statistics", _no_work)
    monkeypatch.setattr(wheel_loads, "dlc_table", _no_work)
    monkeypatch.setattr(vehicle_aero, "critical_wind_table", _no_work)
    monkeypatch.setattr(crossings, "safety_statistics", _no_work)
    monkeypatch.setattr(envelopes, "paired_comparison", _no_work)
    monkeypatch.setattr(attribution, "run_attribution", _no_work)
    monkeypatch.setattr(attribution, "force_coherence", _no_work)
    real_build = structure.build_cached

    def build_for_planning_only(*args, **kwargs):  # plan() needs the model; `modes` must not
        if sys._getframe(1).f_code.co_name == "cmd_modes":
            _no_work()
        return real_build(*args, **kwargs)

    monkeypatch.setattr(structure, "build_cached", build_for_planning_only)


def run_cli(argv, capsys):
    """``bridgesim.cli.main(argv)`` in-process: (exit code, stdout, stderr)."""
    try:
        code = main(argv)
    except SystemExit as done:  # argparse's own refusals and --help
        code = done.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("argv, fragment", BAD, ids=[" ".join(a).replace(S, "smoke.toml") for a, _ in BAD])
def test_bad_input_is_refused_by_name_before_any_work(argv, fragment, inputs, refuse_work, capsys):
    argv = [a.format(tmp=inputs) for a in argv]
    fragment = fragment.format(tmp=inputs)
    code, _, err = run_cli(argv, capsys)  # refuse_work fails the test if any work starts
    assert code == 2, err
    assert fragment in err, err
    assert "Traceback" not in err
    assert not (inputs / "out_short").exists() and not (inputs / "out_second").exists()
    assert not (inputs / "no_folder").exists()


def test_at_least_25_bad_inputs_are_tested():
    assert len(BAD) >= 25


def test_help_shows_the_defaults(capsys):
    code, out, _ = run_cli(["run", "--help"], capsys)
    assert code == 0
    flat = " ".join(out.split())
    assert "--workers WORKERS parallel processes, one SUMO each (1-256) (default: 1)" in flat
    assert "(default: results)" in flat
    assert "(default: None)" not in flat and "(default: False)" not in flat
    code, out, _ = run_cli(["modes", "--help"], capsys)
    assert f"(default: {P.N_MODES})" in out and "(default: table)" in out


def test_wind_only_run_above_closure_is_accepted_with_scenario_w(inputs, capsys):
    """The closure message says "or run scenario W only": `--scenario W` on a file whose wind
    range is above closure (and whose scenarios list has T) runs."""
    fast = inputs / "windy_fast.toml"
    fast.write_text(
        (inputs / "windy.toml").read_text().replace("[solver]\nrun_up_s = 10.0", "[solver]\nrun_up_s = 0.5")
    )
    out = inputs / "out_windy"
    argv = ["run", str(fast), "--scenario", "W", "--duration", "0.5", "--out", str(out), "--quiet"]
    code, stdout, err = run_cli(argv, capsys)
    assert code == 0, err
    assert "1 run(s) written" in stdout
    code, _, err = run_cli(["run", str(fast), "--scenario", "WT", "--duration", "0.5", "--out", str(out)], capsys)
    assert code == 2 and "bridge closed" in err and "--scenario W" in err


# ---------------------------------------------------------------------------------------
# the installed command
# ---------------------------------------------------------------------------------------
def _bridgesim(*args, **kwargs):
    env = {**os.environ, "COLUMNS": "120"}
    return subprocess.run([str(BRIDGESIM), *args], capture_output=True, text=True, env=env, cwd=ROOT, **kwargs)


def test_installed_command_refuses_without_traceback(tmp_path):
    proc = _bridgesim("run", S, "--realisations", "0-99999999", "--out", str(tmp_path / "out"), timeout=120)
    assert proc.returncode == 2
    assert "error: --realisations '0-99999999': index 99999999 is outside 0..9999" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()
    proc = _bridgesim("envelopes", str(tmp_path / "nowhere"))
    assert proc.returncode == 2 and "no such results folder" in proc.stderr and "Traceback" not in proc.stderr
    proc = _bridgesim("run", S, "--workers", "0")
    assert proc.returncode == 2 and "--workers: 0 is outside 1..256" in proc.stderr and "Traceback" not in proc.stderr


def test_output_piped_into_a_reader_that_stops_ends_quietly():
    """The reader is gone before bridgesim writes (as `| head -1` on a long output): no
    traceback, no "Exception ignored" at exit, exit status 128 + SIGPIPE."""
    proc = subprocess.Popen(
        [str(BRIDGESIM), "modes", "--format", "json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT
    )
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=300) == 141
    assert "Traceback" not in err and "BrokenPipeError" not in err and "Exception ignored" not in err


def test_output_piped_into_head():
    proc = subprocess.run(
        f"{BRIDGESIM} modes --n-modes 200 | head -n 2", shell=True, capture_output=True, text=True, cwd=ROOT
    )
    assert proc.stdout.startswith("200 modes of")
    assert len(proc.stdout.splitlines()) == 2
    assert "Traceback" not in proc.stderr and "BrokenPipeError" not in proc.stderr
