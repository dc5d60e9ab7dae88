"""What the terminal shows: the compile notice, the step bar's ETA, a study's bars, --version."""

from __future__ import annotations

import io
import os
import queue
import subprocess
import sys

import pytest

import bridgesim
from bridgesim.cli import main
from bridgesim.studies import progress


def test_version_flag(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"bridgesim {bridgesim.__version__}"


def test_kernels_cold_in_an_empty_numba_cache(tmp_path):
    """A new machine (an empty numba cache) is told apart without compiling anything."""
    code = "from bridgesim.studies import progress; print(progress.kernels_cold())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "True", done.stderr


def test_no_deck_path_cached_in_an_empty_numba_cache(tmp_path):
    """An empty numba cache holds no specialisation of the coupled step, read without
    compiling anything (the conftest's warm-up compiles what it lacks)."""
    code = "from bridgesim.studies import progress; print(progress.cached_deck_paths())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "set()", done.stderr


def test_compile_notice_once_per_process(monkeypatch):
    monkeypatch.setattr(progress, "_noticed", False)
    monkeypatch.setattr(progress, "kernels_cold", lambda deck_paths=None: True)
    err = io.StringIO()
    assert progress.compile_notice(err) and progress.compile_notice(err)
    assert err.getvalue() == progress.COMPILE_NOTICE + "\n"
    monkeypatch.setattr(progress, "_noticed", False)
    monkeypatch.setattr(progress, "kernels_cold", lambda deck_paths=None: False)
    err = io.StringIO()
    assert not progress.compile_notice(err)
    assert err.getvalue() == ""


def test_a_run_on_a_deck_path_not_yet_compiled_is_told(monkeypatch):
    """With the default's specialisation of the coupled step at hand and no other, a run of
    the unsteady model or the substep deck step is cold (it compiles its own), a default
    run is not; a run's bar gives the notice for its own paths."""
    from numba.core import types

    default = (types.float64, types.none, types.none)
    monkeypatch.setattr(progress, "_advance_signatures", lambda: [default])
    assert progress.cached_deck_paths() == {(None, None)}
    assert not progress.kernels_cold() and not progress.kernels_cold((None, None))
    assert progress.kernels_cold((True, None)) and progress.kernels_cold((None, True))
    monkeypatch.setattr(progress, "_noticed", False)
    seen = []
    monkeypatch.setattr(progress, "StepBar", lambda total, desc, note="": seen.append(note))
    err = io.StringIO()
    monkeypatch.setattr(progress.sys, "stderr", err)
    progress.step_bar(10, "default", (None, None))
    assert seen == [""] and err.getvalue() == ""
    progress.step_bar(10, "unsteady", (True, None))
    assert seen == ["", "compiling the kernels"] and err.getvalue() == progress.COMPILE_NOTICE + "\n"
    # in a pool worker the bar reports the run's own paths' state to the main process
    sent = queue.Queue()
    monkeypatch.setattr(progress, "_worker_queue", sent)
    progress.step_bar(10, "unsteady", (True, None))
    progress.step_bar(10, "default", (None, None))
    assert [sent.get_nowait()[-1] for _ in range(2)] == [True, False]
    # and a realisation's bar asks for its run's paths
    from bridgesim.studies import recorders

    asked = []
    monkeypatch.setattr(progress, "step_bar", lambda total, desc, deck_paths=None: asked.append(deck_paths))
    recorders.ProgressBar("run").start(type("Run", (), {"deck_paths": (None, True)})(), 10)
    assert asked == [(None, True)]
    monkeypatch.setattr(progress, "_advance_signatures", lambda: 1 / 0)  # numba moved: say nothing
    assert progress.cached_deck_paths() is None and not progress.kernels_cold((True, None))


def test_step_bar_shows_no_rate_or_eta_until_the_first_step_is_done():
    out = io.StringIO()
    bar = progress.StepBar(100, "case 3 WT r0", note="compiling the kernels", file=out)
    bar.update(1)  # the frame before the first step
    bar.bar.refresh()
    waiting = out.getvalue()
    assert "compiling the kernels" in waiting
    assert "step/s" not in waiting and "<" not in waiting  # neither rate nor remaining time
    bar.update(1)  # the first step is done
    bar.bar.refresh()
    after = out.getvalue()[len(waiting) :]
    assert "step/s" in after and "<" in after and "compiling" not in after
    assert bar.n == 2
    bar.close()


def test_queue_bar_reports_start_counts_and_end():
    q = queue.Queue()
    bar = progress._QueueBar(q, 10, "case 3 T r1", cold=True)
    for _ in range(3):
        bar.update(1)
    bar.close(done=True)
    msgs = [q.get_nowait() for _ in range(q.qsize())]
    assert msgs[0] == ("start", bar.key, "case 3 T r1", 10, True)
    assert ("set", bar.key, 1) in msgs and ("set", bar.key, 2) in msgs  # the first step is sent at once
    assert msgs[-1] == ("done", bar.key, 3)


def test_study_bars_give_each_running_realisation_a_slot(capsys):
    bars = progress.StudyBars(3, workers=2, enabled=False)
    from tqdm import tqdm

    bars.runs = tqdm(total=3, file=io.StringIO())
    a, b, c = (1, 0), (2, 0), (1, 1)
    bars.handle(("start", a, "case 3 W r0", 5, False))
    bars.handle(("start", b, "case 3 T r0", 5, False))
    assert bars.slots == {a: 1, b: 2}
    bars.handle(("set", a, 3))
    bars.handle(("done", a, 5))
    bars.handle(("start", c, "case 3 WT r0", 5, False))
    assert bars.slots == {b: 2, c: 1}  # the freed slot is reused
    bars.handle(("abort", b, 2))
    assert bars.runs.n == 1  # an aborted run is not counted
    assert "case 3 W r0: done, 5 steps" in capsys.readouterr().err


def test_study_on_two_workers_reports_each_run(tmp_path, capfd):
    """Two short wind-only runs on two workers: each realisation's end is reported once."""
    from bridgesim.config import scenario_from_dict
    from bridgesim.studies.study import run_study

    sc = scenario_from_dict(
        {"duration_s": 2.0, "scenarios": ["W"], "realisations": 2, "solver": {"run_up_s": 0.0}}, source="test"
    )
    results = run_study([sc], ["W"], [0, 1], tmp_path, workers=2, progress=True)
    assert [r.realisation for r in results] == [0, 1]
    err = capfd.readouterr().err
    for r in (0, 1):
        assert err.count(f"case {sc.case} W r{r}: done") == 1, err
