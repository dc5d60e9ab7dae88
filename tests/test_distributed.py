"""Studies on Dask: the same numbers as a local run, a lost worker and a stopped client harmless.

Each test compares a Dask study's Parquet numbers with the session's smoke study, run in
this process without Dask (tests/conftest.py), through the column digests of
tests/reference_results.py: every numeric column of every table must be bit-identical.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridgesim.config import load_scenario
from bridgesim.studies.study import run_study

import reference_results as R

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "scenarios" / "smoke.toml"


def same_numbers(a, b) -> list[str]:
    return R.compare(b, {"columns": R.digests(a)})


def partition_files(out: Path) -> dict:
    """Every partition folder of the results and the files in it (dot names included)."""
    return {
        str(folder.relative_to(out)): sorted(p.name for p in folder.iterdir())
        for folder in out.glob("table=*/case=*/scenario=*/realisation=*")
    }


def assert_clean(out: Path) -> None:
    files = partition_files(out)
    assert files, "no partitions"
    assert all(names == ["part-0.parquet"] for names in files.values()), files
    assert not (out / ".staging").exists()


def test_a_local_cluster_runs_a_tiny_study_as_the_process_pool_does(tmp_path):
    """make test's horizon (tests/data/tiny.toml, 2 s): a WT run on a local Dask cluster of two
    workers gives the numbers of the same run in this process, bit for bit, and a clean
    folder; the smoke study's 30 s on the cluster is test_local_cluster_gives_the_same_numbers
    (make verify)."""
    from conftest import TINY

    here, dask = tmp_path / "here", tmp_path / "dask"
    run_study([load_scenario(TINY)], ["WT"], [0], here, progress=False)
    results = run_study([load_scenario(TINY)], ["WT"], [0], dask, workers=2, progress=False, scheduler="local")
    assert [(r.scenario, r.realisation) for r in results] == [("WT", 0)]
    assert same_numbers(here, dask) == []
    assert_clean(dask)


@pytest.mark.verify
def test_local_cluster_gives_the_same_numbers(smoke_study, tmp_path):
    """A local cluster of two worker processes: the smoke study bit-identical to the local run."""
    reference, _ = smoke_study
    out = tmp_path / "dask"
    results = run_study(
        [load_scenario(SMOKE)], ["W", "T", "WT"], [0], out, workers=2, progress=False, scheduler="local"
    )
    assert [(r.scenario, r.realisation) for r in results] == [("W", 0), ("T", 0), ("WT", 0)]
    assert all(r.model is None and r.history is None for r in results)  # a small record came back
    assert same_numbers(reference, out) == []
    assert_clean(out)


def _kill_this_worker_after_its_first_staged_table(marker: str) -> None:
    """Run on every worker: the first worker to close a table in a staging folder claims
    ``marker`` (an exclusive create, so one worker in the whole cluster) and SIGKILLs
    itself, leaving a half-written staged run behind. Workers the nanny restarts are not
    patched. Deterministic, unlike watching the folder for a worker caught writing."""
    import bridgesim.results.tables as results

    close = results.TableWriter.close

    def close_then_die(self):
        close(self)
        if ".staging" in self.path.parts:
            try:
                os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return
            os.kill(os.getpid(), signal.SIGKILL)

    results.TableWriter.close = close_then_die


@pytest.mark.verify
def test_a_worker_killed_mid_task_is_retried_without_duplicates(smoke_study, tmp_path):
    """SIGKILL a worker once its realisation has written one table of several: the scheduler
    retries the task, the study completes, no partition is duplicated or partial, the numbers
    are the same."""
    from distributed import Client, LocalCluster

    reference, _ = smoke_study
    out = tmp_path / "killed"
    marker = tmp_path / "killed-one"

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            client.run(_kill_this_worker_after_its_first_staged_table, str(marker))
            results = run_study([load_scenario(SMOKE)], ["W", "T", "WT"], [0], out, progress=False, scheduler=client)
    assert marker.exists(), "no worker was killed"
    assert len(results) == 3
    assert_clean(out)
    assert same_numbers(reference, out) == []


@pytest.mark.verify
def test_a_client_stopped_and_restarted_runs_only_what_is_missing(smoke_study, tmp_path):
    """^C to the client's process group (the local cluster's workers get it too) once the
    first run is complete: the runs in progress leave nothing; the same command again runs
    only the missing runs and the folder ends as the local run's."""
    reference, _ = smoke_study
    out = tmp_path / "stopped"
    cmd = [
        sys.executable,
        "-m",
        "bridgesim.cli",
        "run",
        str(SMOKE),
        "--scheduler",
        "local",
        "--workers",
        "1",
        "--out",
        str(out),
        "--quiet",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    first = out / "table=runs/case=3/scenario=W/realisation=0/part-0.parquet"
    deadline = time.monotonic() + 180
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert first.exists(), proc.communicate(timeout=30)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT)" in err and "Traceback" not in err
    complete = {p.parent.parent.name for p in out.glob("table=runs/case=3/scenario=*/realisation=0/part-0.parquet")}
    assert "scenario=W" in complete and len(complete) < 3
    # every partition there belongs to a complete run; nothing temporary is left
    for folder in partition_files(out):
        assert folder.split("/")[2] in complete, folder
    assert_clean(out)

    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{3 - len(complete)} run(s) written" in again.stdout
    assert f"{len(complete)} skipped as already complete" in again.stdout
    assert same_numbers(reference, out) == []
    assert_clean(out)


def test_bad_scheduler_or_location_is_named(tmp_path, capsys, monkeypatch):
    """Each refused before any run with a message naming it, and no traceback; an
    unreachable scheduler is refused by the probe before a Client is made (a half-made
    Client would stall the exit): there, making one fails the test."""
    import importlib.util

    import distributed

    from bridgesim.cli import main
    from bridgesim.studies import distributed as study_dask

    out = str(tmp_path / "x")
    cases = [
        (["--scheduler", "nowhere", "--out", out], "--scheduler 'nowhere': not an address"),
        (["--scheduler", "foo:bar", "--out", out], "--scheduler 'foo:bar': invalid literal"),
        (["--scheduler", "http://x:1", "--out", out], "unknown address scheme 'http'"),
        (["--out", "s3://bucket/study"], "a URL is written by Dask workers"),
        (["--scheduler", "local", "--out", "foo://x"], "--out foo://x: not a storage fsspec knows"),
        (["--scheduler", "local", "--out", "memory://x", "--until", "h_max"], "reads its results back"),
    ]
    if importlib.util.find_spec("s3fs") is None:
        cases.append((["--scheduler", "local", "--out", "s3://b/x"], "needs a driver that is not installed"))
    for argv, fragment in cases:
        assert main(["run", str(SMOKE), *argv]) == 2, argv
        err = capsys.readouterr().err
        assert fragment in err and "Traceback" not in err, (argv, err)

    class NoClient(distributed.Client):  # still a type: the code asks isinstance(x, Client)
        def __init__(self, *args, **kwargs):
            raise AssertionError(f"a Dask client was made for an unreachable scheduler: {args}")

    monkeypatch.setattr(distributed, "Client", NoClient)
    unreachable = ["run", str(SMOKE), "--scheduler", "tcp://127.0.0.1:9", "--out", out]
    assert main(unreachable) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in err and "Traceback" not in err, err
    # the check is live: without the probe, the same address reaches a Client
    monkeypatch.setattr(study_dask, "_probe", lambda *args, **kwargs: None)
    with pytest.raises(AssertionError, match="a Dask client was made"):
        main(unreachable)


def test_publish_places_runs_last_refuses_incomplete_runs_and_skips_a_twin(smoke_study, tmp_path):
    """The order of the writes into an object store, as the store sees them; a staged run
    that lacks a table is never published; a twin attempt of a complete run changes
    nothing (it does not make the run incomplete while it rewrites it)."""
    import fsspec

    from bridgesim.results.storage import location, publish
    from bridgesim.results.tables import TABLES

    reference, _ = smoke_study
    staged = tmp_path / "staged"
    for src in reference.glob("table=*/case=3/scenario=T/realisation=0/part-0.parquet"):
        dst = staged / src.relative_to(reference)
        dst.parent.mkdir(parents=True)
        dst.write_bytes(src.read_bytes())
    loc = location("memory://bridgesim-test/order")
    writes = []
    real_put = loc.fs.put_file
    loc.fs.put_file = lambda src, dst, **kw: (writes.append(dst), real_put(src, dst, **kw))[1]
    placed = publish(staged, loc, 3, "T", 0)
    n_tables = len(TABLES)  # one partition of every table
    assert len(placed) == n_tables and len(writes) == n_tables and "table=runs/" in writes[-1]
    assert all("table=runs/" not in w for w in writes[:-1])
    assert publish(staged, loc, 3, "T", 0) == [] and len(writes) == n_tables  # the twin: nothing rewritten
    (staged / "table=stations/case=3/scenario=T/realisation=0/part-0.parquet").unlink()
    with pytest.raises(FileNotFoundError, match="not complete"):
        publish(staged, tmp_path / "local", 3, "T", 0)
    assert not (tmp_path / "local").exists() or not list((tmp_path / "local").rglob("*.parquet"))
    fsspec.filesystem("memory").rm("/bridgesim-test", recursive=True)


def test_a_run_whose_workers_keep_dying_is_named():
    import json

    from bridgesim.studies.study import _lost_error

    class KilledWorker(Exception):  # the name Dask's exception has
        pass

    task = (json.dumps({"case": 3}), ("WT",), 4, "out", 1)
    err = _lost_error(KilledWorker("attempted 3 times"), task)
    assert "run case 3 WT realisation 4: the Dask workers running it died repeatedly" in str(err)
    assert _lost_error(ValueError("other"), task) is None
    shared = (json.dumps({"case": 3}), ("T", "WT"), 4, "out", 1)  # one SUMO session for both
    assert "run case 3 T+WT realisation 4: the Dask workers" in str(_lost_error(KilledWorker("x"), shared))


def test_an_object_store_url_is_written_runs_last_and_resumed(smoke_study, tmp_path):
    """An fsspec URL (fsspec's in-memory store, an object store whose PUT is atomic):
    a W run published by a worker has the local run's bytes, its ``runs`` partition came
    last, and the same study again skips it."""
    import fsspec
    from distributed import Client

    from bridgesim.results.tables import complete_runs, recorded_run, run_complete

    reference, _ = smoke_study
    url = "memory://bridgesim-test/study"
    fs = fsspec.filesystem("memory")
    # threads in this process: the memory store is this process's own
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0") as client:
        first = run_study([load_scenario(SMOKE)], ["W"], [0], url, progress=False, scheduler=client)
        again = run_study([load_scenario(SMOKE)], ["W"], [0], url, progress=False, scheduler=client)
    assert len(first) == 1 and len(again) == 0 and again.skipped == 1
    assert run_complete(url, 3, "W", 0) and complete_runs(url, 3) == [("W", 0)]
    assert recorded_run(url, 3, "W", 0)["fingerprint"] == recorded_run(reference, 3, "W", 0)["fingerprint"]
    for table in ("envelopes", "modal", "stations"):
        rel = f"table={table}/case=3/scenario=W/realisation=0/part-0.parquet"
        assert fs.cat_file(f"/bridgesim-test/study/{rel}") == (reference / rel).read_bytes(), table

    fs.rm("/bridgesim-test", recursive=True)
