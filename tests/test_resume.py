"""Issue 13: nothing lost, nothing stale, no tracebacks (resume, interruption, locking, disk).

Runs here use a light model (4 modes, no run-up) so that a W run of simulated hours takes
seconds; the subprocess tests stop a study with a signal while a run is in progress.
"""

from __future__ import annotations

import errno
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridgesim.cli import main
from bridgesim.config import load_scenario
from bridgesim.results.tables import TABLES, ResultsFolderError, TableWriter, read_table, run_complete
from bridgesim.studies.study import LOCK_NAME, FolderLock, run_study

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "scenarios" / "smoke.toml"
LIGHT = {"solver": {"run_up_s": 0.0}, "bridge": {"n_modes": 4}}


def light_toml(folder: Path, duration_s: float, name: str = "light.toml") -> Path:
    """The smoke scenario with the light model and ``duration_s`` [s], as a file."""
    text = SMOKE.read_text()
    assert "\nduration_s = 30.0\n" in text and "\nrun_up_s = 10.0" in text
    text = text.replace("\nduration_s = 30.0\n", f"\nduration_s = {duration_s}\n")
    text = text.replace("\nrun_up_s = 10.0", "\nrun_up_s = 0.0\n\n[bridge]\nn_modes = 4")
    path = folder / name
    path.write_text(text)
    return path


def light(duration_s: float = 2.0):
    return load_scenario(SMOKE, {"duration_s": duration_s, **LIGHT})


def leftovers(out: Path) -> list[Path]:
    """Temporary files and partitions of runs that are not complete."""
    found = [p for p in out.rglob("*") if p.is_file() and (p.name.endswith(".tmp") or ".tmp." in p.name)]
    for part in out.glob("table=*/case=*/scenario=*/realisation=*/part-0.parquet"):
        keys = dict(s.split("=") for s in part.parent.relative_to(out).parts)
        if not run_complete(out, int(keys["case"]), keys["scenario"], int(keys["realisation"])):
            found.append(part)
    return found


# ---------------------------------------------------------------------------------------
# resume means same inputs
# ---------------------------------------------------------------------------------------
def test_resume_skips_complete_runs_and_refuses_other_inputs(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    first = run_study([light()], ["W"], [0], out, progress=False)
    assert len(first) == 1 and first.skipped == 0
    runs = read_table(out, "runs")
    assert runs["fingerprint"].iloc[0] == first[0].fingerprint and len(first[0].fingerprint) == 16
    again = run_study([light()], ["W"], [0], out, progress=False)
    assert len(again) == 0 and again.skipped == 1
    # the count of realisations and the list of scenarios do not change a run's result
    widened = load_scenario(SMOKE, {"duration_s": 2.0, "realisations": 7, "scenarios": ["W"], **LIGHT})
    assert run_study([widened], ["W"], [0], out, progress=False).skipped == 1
    with pytest.raises(ResultsFolderError) as info:
        run_study([light(3.0)], ["W"], [0], out, progress=False)
    message = str(info.value)
    assert "case 3 W realisation 0" in message and "duration_s = 2.0 there, 3.0 here" in message
    assert "new --out folder" in message and "--no-resume" in message
    import bridgesim.studies.study as study

    monkeypatch.setattr(study, "code_version", lambda: "9.9.9")
    with pytest.raises(ResultsFolderError, match=r"the code version \(.* there, 9.9.9 src-[0-9a-f]{12} here\)"):
        run_study([light()], ["W"], [0], out, progress=False)
    monkeypatch.undo()
    # the command line: the refusal is one line and exit 2; --no-resume runs it again
    path = light_toml(tmp_path, 3.0)
    assert main(["run", str(path), "--scenario", "W", "--realisations", "0", "--out", str(out), "--quiet"]) == 2
    assert "duration_s = 2.0 there, 3.0 here" in capsys.readouterr().err
    args = ["run", str(path), "--scenario", "W", "--realisations", "0", "--out", str(out), "--quiet"]
    assert main([*args, "--no-resume"]) == 0
    assert read_table(out, "runs")["duration_s"].tolist() == [3.0]
    assert main(args) == 0
    assert "0 run(s) written" in (text := capsys.readouterr().out) and "1 skipped as already complete" in text


def test_one_case_in_one_folder_comes_from_one_set_of_inputs(tmp_path):
    """Runs of a case that the study does not run themselves (another realisation, another
    of W, T, WT) must have its inputs too: W+T and the statistics across realisations
    combine them. A W run of 2 s and one of 3 s are not mixed into one folder."""
    out = tmp_path / "out"
    run_study([light()], ["W"], [0], out, progress=False)
    with pytest.raises(ResultsFolderError) as info:
        run_study([light(3.0)], ["W"], [1], out, progress=False)
    assert "case 3 W realisation 0" in str(info.value) and "duration_s = 2.0 there, 3.0 here" in str(info.value)
    assert not run_complete(out, 3, "W", 1)
    assert len(run_study([light()], ["W"], [1], out, progress=False)) == 1  # the same inputs: accepted


def test_a_failed_redo_leaves_none_of_the_old_run(tmp_path, monkeypatch):
    """--no-resume over a complete run that then fails before its tables open: the old
    run's partitions go too (they would otherwise be read as data without a runs row)."""
    import bridgesim.studies.realisation as realisation

    out = tmp_path / "out"
    run_study([light()], ["W"], [0], out, progress=False)
    assert len(list(out.glob("table=*/case=3/scenario=W/realisation=0/part-0.parquet"))) == len(TABLES)

    def failing(*args, **kwargs):
        raise RuntimeError("injected failure before the tables open")

    monkeypatch.setattr(realisation, "build_run", failing)
    with pytest.raises(RuntimeError, match="injected"):
        run_study([light()], ["W"], [0], out, resume=False, progress=False)
    assert not list(out.glob("table=*/case=3/scenario=W/realisation=0/*.parquet")) and not leftovers(out)


def test_two_files_of_one_case_with_different_content_are_refused(tmp_path, capsys):
    a, b = light_toml(tmp_path, 2.0, "a.toml"), light_toml(tmp_path, 4.0, "b.toml")
    out = tmp_path / "out"
    assert main(["run", str(a), str(b), "--scenario", "W", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{a} and {b} both have case = 3" in err and "duration_s = 2.0 in the first, 4.0 in the second" in err
    assert not out.exists()  # refused before any run (or folder)


# ---------------------------------------------------------------------------------------
# folder and disk errors
# ---------------------------------------------------------------------------------------
def test_out_that_is_a_file_or_under_one_is_refused(tmp_path, capsys):
    path = light_toml(tmp_path, 2.0)
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["run", str(path), "--scenario", "W", "--out", str(blocker), "--quiet"]) == 2
    assert f"--out {blocker}: is a file, not a folder" in capsys.readouterr().err
    assert main(["run", str(path), "--scenario", "W", "--out", str(blocker / "sub"), "--quiet"]) == 2
    assert f"{blocker} is a file" in capsys.readouterr().err


def _tmpfs(folder: Path, size: str, *options: str) -> bool:
    folder.mkdir()
    opts = ",".join([f"size={size}", *options])
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(folder)], capture_output=True)
    return done.returncode == 0


def test_read_only_out_is_refused_before_any_work(tmp_path, capsys):
    ro = tmp_path / "ro"
    if not _tmpfs(ro, "1m", "ro"):
        pytest.skip("cannot mount a tmpfs here")
    try:
        path = light_toml(tmp_path, 2.0)
        assert main(["run", str(path), "--scenario", "W", "--out", str(ro), "--quiet"]) == 2
        assert f"--out {ro}: the folder is not writable" in capsys.readouterr().err
        assert main(["run", str(path), "--scenario", "W", "--out", str(ro / "new"), "--quiet"]) == 2
        assert "cannot create the folder" in capsys.readouterr().err
    finally:
        subprocess.run(["umount", str(ro)], check=False)


def test_full_disk_mid_run_names_the_run_and_leaves_nothing_that_looks_complete(tmp_path, monkeypatch, capsys):
    """ENOSPC injected into the stations writer after the modal table was closed."""
    real_close = TableWriter.close

    def close(self):
        if "table=stations" in str(self.path):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.tmp))
        real_close(self)

    monkeypatch.setattr(TableWriter, "close", close)
    path = light_toml(tmp_path, 2.0)
    out = tmp_path / "out"
    assert main(["run", str(path), "--scenario", "W", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "run case 3 W realisation 0" in err and str(out) in err
    assert "No space left on device" in err and "run the same command again" in err
    assert not run_complete(out, 3, "W", 0) and leftovers(out) == []
    assert not list(out.glob("table=*/case=*/scenario=*/realisation=*/*"))


def test_full_tmpfs_mid_run(tmp_path, capsys):
    """A real full disk: a small tmpfs that the stations table overflows."""
    out = tmp_path / "small"
    if not _tmpfs(out, "2m"):
        pytest.skip("cannot mount a tmpfs here")
    try:
        path = light_toml(tmp_path, 2000.0)
        assert main(["run", str(path), "--scenario", "W", "--out", str(out), "--quiet"]) == 1
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "run case 3 W realisation 0" in err and str(out) in err, err
        assert not run_complete(out, 3, "W", 0) and leftovers(out) == []
    finally:
        subprocess.run(["umount", str(out)], check=False)


# ---------------------------------------------------------------------------------------
# one writer per folder
# ---------------------------------------------------------------------------------------
def test_stale_lock_is_taken_over_and_a_held_one_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).write_text('{"pid": 999999999, "host": "gone", "started": "long ago"}')
    with FolderLock(out):  # nobody holds the flock: the stale file is taken over
        import json

        holder = json.loads((out / LOCK_NAME).read_text())
        assert holder["pid"] == os.getpid() and holder["host"] == socket.gethostname()
        with pytest.raises(ResultsFolderError, match=rf"another study .* \(pid {os.getpid()} on "):
            FolderLock(out).acquire()
    FolderLock(out).acquire().release()


# ---------------------------------------------------------------------------------------
# interruption (subprocesses)
# ---------------------------------------------------------------------------------------
def _study(path: Path, out: Path, *extra: str, env=None) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "bridgesim.cli", "run", str(path), "--out", str(out), "--quiet", *extra]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _wait(condition, proc, timeout=300.0):
    t0 = time.monotonic()
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(f"the study ended early ({proc.returncode}): {proc.communicate()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError("the study did not get there in time")
        time.sleep(0.05)


def _started(out: Path, scenario: str, realisation: int) -> bool:
    return (out / f"table=modal/case=3/scenario={scenario}/realisation={realisation}").is_dir()


def _reader_works(out: Path) -> set:
    """The README's reader over the envelopes: the (scenario, realisation) pairs it finds."""
    import pyarrow.dataset as ds

    table = ds.dataset(out / "table=envelopes", partitioning="hive").to_table().to_pandas()
    if table.empty:
        return set()
    return set(zip(table["scenario"].astype(str), table["realisation"].astype(int)))


def _alive(pids, grace_s: float = 2.0) -> list[int]:
    """Which of ``pids`` still run after up to ``grace_s`` [s]."""
    import psutil

    def running(pid):
        try:
            return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    t0 = time.monotonic()
    while (left := [p for p in pids if running(p)]) and time.monotonic() - t0 < grace_s:
        time.sleep(0.05)
    return left


@pytest.mark.verify
def test_sigint_stops_a_study_cleanly_and_a_second_study_is_refused(tmp_path, capsys):
    """W r0 completes, T r0 (SUMO in its thread) is running: a second study on the folder is
    refused naming the holder; SIGINT stops the first within seconds, exit 130, one line,
    SUMO's run folder gone, nothing temporary left, the README's reader works."""
    path = light_toml(tmp_path, 3000.0)
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    proc = _study(path, out, "--scenario", "W,T", "--realisations", "0", env={**os.environ, "TMPDIR": str(tmp)})
    _wait(lambda: run_complete(out, 3, "W", 0) and _started(out, "T", 0), proc)
    assert list(tmp.glob("bridgesim-sumo-*"))  # SUMO's run folder is there while T runs
    args = ["run", str(path), "--scenario", "W,T", "--realisations", "0", "--out", str(out), "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"pid {proc.pid} on {socket.gethostname()}" in err and "another --out folder" in err
    proc.send_signal(signal.SIGINT)
    # stopped, not finished: the T run has 3,000 s of simulated time left (minutes of work);
    # the timeout only guards against a hang (tests do not assert wall time)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == [
        f"interrupted (SIGINT): 1 run(s) complete in {out}; the interrupted run(s) left nothing "
        "(run the same command again to resume)"
    ]
    assert not list(tmp.glob("bridgesim-sumo-*"))
    assert leftovers(out) == [] and not run_complete(out, 3, "T", 0)
    assert _reader_works(out) == {("W", 0)}


def _two_worker_study(tmp_path: Path):
    """A long W study on two workers, once both are writing: (process, folder, worker pids)."""
    import psutil

    path = light_toml(tmp_path, 3000.0)
    out = tmp_path / "out"
    proc = _study(path, out, "--scenario", "W", "--realisations", "0-3", "--workers", "2")
    _wait(lambda: _started(out, "W", 0) and _started(out, "W", 1), proc)
    return proc, out, [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]


@pytest.mark.verify
def test_sigterm_stops_a_two_worker_study_and_its_workers(tmp_path):
    proc, out, workers = _two_worker_study(tmp_path)
    assert len(workers) >= 2
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)  # a hang guard: the runs had 3,000 s simulated left
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr and stderr.strip().startswith("interrupted (SIGTERM): ")
    assert _alive(workers) == []
    assert leftovers(out) == []
    assert _reader_works(out) == set()  # no run completed: the reader finds nothing, and no error


@pytest.mark.verify
def test_workers_exit_when_the_main_process_is_killed(tmp_path):
    proc, out, workers = _two_worker_study(tmp_path)
    proc.kill()
    proc.communicate(timeout=30)
    assert _alive(workers, grace_s=5.0) == [], "workers ran on after their main process died"
    assert leftovers(out) == []  # each worker aborted its run on the way out
    FolderLock(out).acquire().release()  # the dead study's lock is free


def test_a_stop_signal_is_not_raised_inside_a_finaliser():
    """A signal landing in a ``__del__`` (llvmlite's, say) would raise there and be lost
    ("Exception ignored ... Traceback"): the handlers see it and deliver it again later."""
    from bridgesim.studies import study

    seen = []

    class Finalised:
        def __del__(self):
            seen.append(study._in_finaliser(sys._getframe()))

    Finalised()  # collected at once
    assert seen == [True] and not study._in_finaliser(sys._getframe())
