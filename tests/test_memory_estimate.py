"""The memory estimate of plan(): a run that cannot fit is refused before any allocation,
naming the key that drives it; the estimate is within a factor of 2 of a measured peak."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from bridgesim.cli import main
from bridgesim.config import ScenarioError, load_scenario
from bridgesim.studies import memory
from bridgesim.studies import realisation as R

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "data" / "tiny.toml"
GIB = 2**30


def _plan_of(overrides: dict, name: str = "WT"):
    """The plan of tiny.toml with ``overrides``, the memory check left out (what it checks)."""
    return replace(R.plan(load_scenario(TINY), name, 0), scenario=load_scenario(TINY, overrides))


def test_a_time_step_that_asks_for_terabytes_is_refused_naming_solver_dt_s():
    pl = _plan_of({"solver": {"dt_s": 1e-9}})
    assert memory.estimate(pl).largest.name == "wheel scratch"
    with pytest.raises(ScenarioError) as err:
        memory.check(pl, available=24 * GIB)
    assert str(err.value) == (
        "solver.dt_s = 1e-09 s: this run needs about 3.7 TiB (wheel scratch: 256 vehicle slots x 1e+08 substeps per "
        "traffic step x 10 wheels, 3.7 TiB), more than the 24 GiB this machine has available; allowed solver.dt_s >= "
        "1.6e-07 s (traffic.dt_s / solver.dt_s a whole number), or a smaller solver.vehicle_capacity (now 256)"
    )


def test_the_cli_refuses_it_before_any_work(tmp_path, capsys):
    scenario = tmp_path / "dt.toml"
    scenario.write_text(TINY.read_text().replace("run_up_s = 1.0", "run_up_s = 1.0\ndt_s = 1e-9"))
    out = tmp_path / "out"
    code = main(["run", str(scenario), "--scenario", "WT", "--realisations", "0", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert err.startswith("error: solver.dt_s = 1e-09 s: this run needs about 3.7 TiB (wheel scratch: ")
    assert "this machine has available; allowed solver.dt_s >= " in err
    assert not out.exists()


def test_a_long_whole_record_is_refused_naming_duration_and_the_segments():
    pl = _plan_of({"duration_s": 86_400.0, "turbulence": {"n_points": 5000, "dt_s": 0.01}}, "W")
    with pytest.raises(ScenarioError) as err:
        memory.check(pl, available=24 * GIB)
    text = str(err.value)
    assert text.startswith(
        "duration_s = 86400 s with turbulence.n_points = 5000, turbulence.dt_s = 0.01 s: this run needs about "
        "1.3 TiB (turbulence record: 5000 points x 8.64e+06 samples x 2 components, 644 GiB), more than the 24 GiB "
        "this machine has available; allowed duration_s <= "
    )
    assert "or turbulence.segment_s > 0" in text


def test_available_memory_is_known_here():
    assert memory.available_bytes() > 0.1 * GIB


_MEASURE = """
import json, sys, tracemalloc
from bridgesim.config import load_scenario
from bridgesim.studies import memory, realisation as R
import bridgesim.bridge.buffeting, bridgesim.solver.coupling, bridgesim.vehicles.roughness  # imports untraced
import scipy.ndimage, scipy.signal  # imports untraced
sc = load_scenario(sys.argv[1], json.loads(sys.argv[2]))
pl = R.plan(sc, sys.argv[3], 0)
est = memory.estimate(pl)
tracemalloc.start()
run = R.build_run(R.prepare_inputs(sc, sys.argv[3], 0), 100)
recorders = sum(p.nbytes for p in est.parts if p.name == "recorders' buffers")  # not made here
print(json.dumps({"peak": tracemalloc.get_traced_memory()[1], "estimate": est.allocations - recorders}))
"""


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("WT", {"duration_s": 1200.0}),  # the stationary start's covariance is the peak
        ("W", {"duration_s": 3000.0, "turbulence": {"n_points": 135}, "solver": {"start": "static"}}),  # the record
    ],
)
def test_the_estimate_is_within_a_factor_2_of_the_measured_peak(name, overrides):
    """Everything a run allocates before its first step (inputs and the coupled run), under
    tracemalloc in a child process (numpy reports its buffers to it); no kernel is compiled."""
    done = subprocess.run(
        [sys.executable, "-c", _MEASURE, str(TINY), json.dumps(overrides), name],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    assert 0.5 <= seen["estimate"] / seen["peak"] <= 2.0, seen
