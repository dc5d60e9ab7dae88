"""Issue 32: results that check themselves (bridgesim.results.integrity).

A complete tiny study (tests/data/tiny.toml: W, T and WT of realisation 0 and W of
realisation 1, 2 s each) is built once; each test damages a copy of it the ways a month on
a disk does (a file cut short, one overwritten with zeros, one deleted, a ``runs`` file
unreadable, the shared model file changed) and shows that resume, ``bridgesim check`` and
every reader notice, name the run and the table, and repair exactly the damaged runs.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from bridgesim.cli import main
from bridgesim.config import load_scenario
from bridgesim.results.integrity import DamagedResultsError, check_folder, check_run
from bridgesim.results.tables import TABLES, read_table, recorded_run
from bridgesim.studies.study import run_study

from conftest import TINY, _once_per_session

RUNS = [("W", 0), ("T", 0), ("WT", 0), ("W", 1)]
CASE = 3


def _tiny_runs(out):
    for name, reals in (("W", [0, 1]), ("T", [0]), ("WT", [0])):
        run_study([load_scenario(TINY)], [name], reals, out, progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_study(tmp_path_factory):
    """The complete tiny study (RUNS), built once; tests copy it before they damage it."""
    return _once_per_session(tmp_path_factory, "tiny_integrity", _tiny_runs)


@pytest.fixture
def copy(tiny_study, tmp_path):
    out = tmp_path / "study"
    shutil.copytree(tiny_study, out)
    return out


def part(out: Path, table: str, name: str, r: int) -> Path:
    return out / f"table={table}" / f"case={CASE}" / f"scenario={name}" / f"realisation={r}" / "part-0.parquet"


def truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def zero(path: Path) -> None:
    path.write_bytes(bytes(path.stat().st_size))


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def files(out: Path) -> dict:
    """Every file of a results folder but the runs tables and the lock: relative path -> SHA-256."""
    return {
        str(p.relative_to(out)): sha256(p)
        for p in sorted(out.rglob("*"))
        if p.is_file() and not p.name.startswith(".") and "table=runs" not in p.parts
    }


# ---------------------------------------------------------------------------------------
# the manifest
# ---------------------------------------------------------------------------------------
def test_a_complete_run_lists_every_file_it_wrote_with_its_size_and_digest(tiny_study):
    for name, r in RUNS:
        manifest = recorded_run(tiny_study, CASE, name, r)["files"]
        tables = {rel.split("/")[0] for rel in manifest if rel.startswith("table=")}
        assert tables == {f"table={t}" for t in TABLES if t != "runs"}
        models = [rel for rel in manifest if rel.startswith("models/")]
        assert len(models) == 1
        for rel, want in manifest.items():  # against hashlib on the file's bytes, not the code's own reader
            path = tiny_study / rel
            assert want == {"bytes": path.stat().st_size, "sha256": sha256(path)}
    assert not check_folder(tiny_study).damaged and not check_folder(tiny_study).unverified


# ---------------------------------------------------------------------------------------
# resume: verified before it skips
# ---------------------------------------------------------------------------------------
def test_resume_reruns_exactly_the_damaged_runs_and_then_equals_the_undamaged_study(tiny_study, copy, capsys):
    truncate(part(copy, "modal", "WT", 0))
    zero(part(copy, "vehicles", "T", 0))  # same size: only the digest tells
    part(copy, "stations", "W", 0).unlink()
    untouched = part(copy, "modal", "W", 1).stat().st_mtime_ns
    results = []
    for name, reals in (("W", [0, 1]), ("T", [0]), ("WT", [0])):
        results.append(run_study([load_scenario(TINY)], [name], reals, copy, progress=False))
    assert [(len(r), r.skipped) for r in results] == [(1, 1), (1, 0), (1, 0)]
    assert [label for r in results for label in r.repaired] == [
        "case 3 W realisation 0",
        "case 3 T realisation 0",
        "case 3 WT realisation 0",
    ]
    err = capsys.readouterr().err
    assert "case 3 WT realisation 0 is damaged (table=modal/case=3/scenario=WT/realisation=0/part-0.parquet:" in err
    assert "its content is not what the run wrote (SHA-256)" in err and "missing); running it again" in err
    assert part(copy, "modal", "W", 1).stat().st_mtime_ns == untouched  # the intact run was skipped
    assert files(copy) == files(tiny_study)  # bit for bit: every partition and the model file
    for name, r in RUNS:
        assert recorded_run(copy, CASE, name, r)["files"] == recorded_run(tiny_study, CASE, name, r)["files"]


def test_an_unreadable_runs_file_makes_its_run_run_again(tiny_study, copy, capsys):
    zero(part(copy, "runs", "T", 0))
    assert check_run(copy, CASE, "T", 0).damaged
    again = run_study([load_scenario(TINY)], ["T"], [0], copy, progress=False)
    assert len(again) == 1 and again.repaired == ["case 3 T realisation 0"]
    assert "table=runs/case=3/scenario=T/realisation=0/part-0.parquet: cannot be read" in capsys.readouterr().err
    assert files(copy) == files(tiny_study) and not check_folder(copy).damaged


def test_a_damaged_model_file_is_rewritten_by_the_rerun(tiny_study, copy):
    (model,) = [rel for rel in recorded_run(copy, CASE, "W", 1)["files"] if rel.startswith("models/")]
    truncate(copy / model)
    assert len(check_folder(copy, checksums=False).damaged) == 4  # every run refers to it
    run_study([load_scenario(TINY)], ["W"], [1], copy, progress=False)
    assert sha256(copy / model) == sha256(tiny_study / model)
    assert not check_folder(copy).damaged  # the other runs' model is whole again


def test_a_damaged_run_this_command_does_not_run_is_named(copy, capsys):
    zero(part(copy, "runs", "WT", 0))
    again = run_study([load_scenario(TINY)], ["W"], [0], copy, progress=False)
    assert len(again) == 0 and again.skipped == 1
    err = capsys.readouterr().err
    assert "case 3 WT realisation 0 in " in err and "is damaged (table=runs/case=3/scenario=WT/realisation=0" in err
    assert f"this command does not run it; repair it with bridgesim check {copy} --repair" in err


# ---------------------------------------------------------------------------------------
# bridgesim check
# ---------------------------------------------------------------------------------------
def test_check_lists_damaged_runs_exits_non_zero_and_repairs_them(tiny_study, copy, capsys):
    assert main(["check", str(copy)]) == 0
    assert "4 complete run(s) checked (sizes and SHA-256 of every file they wrote): 4 intact, 0 damaged" in (
        capsys.readouterr().out
    )
    zero(part(copy, "envelopes", "WT", 0))
    part(copy, "wheel_summary", "T", 0).unlink()
    assert main(["check", str(copy)]) == 1
    out = capsys.readouterr().out
    assert "2 intact, 2 damaged" in out and "damaged: case 3 T realisation 0" in out
    assert "table=wheel_summary/case=3/scenario=T/realisation=0/part-0.parquet: missing" in out
    assert f"repair: bridgesim check {copy} --repair" in out
    # sizes only: the zeroed file keeps its size, the deleted one does not
    assert main(["check", str(copy), "--sizes-only", "--format", "json"]) == 1
    status = {(r["scenario"], r["realisation"]): r["status"] for r in json.loads(capsys.readouterr().out)["runs"]}
    assert status == {("W", 0): "intact", ("T", 0): "damaged", ("WT", 0): "intact", ("W", 1): "intact"}
    assert main(["check", str(copy), "--repair", "--quiet"]) == 0
    assert "repaired: 2 run(s) written again" in capsys.readouterr().out
    assert files(copy) == files(tiny_study)
    assert main(["check", str(copy)]) == 0


def test_check_of_something_that_is_not_a_results_folder_is_refused(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nowhere")]) == 2
    assert "no such results folder" in capsys.readouterr().err
    assert main(["check", str(tmp_path)]) == 2
    assert "not a bridgesim results folder" in capsys.readouterr().err


def test_check_reports_incomplete_and_unverified_runs_without_failing(copy, capsys):
    part(copy, "runs", "W", 1).unlink()  # an interrupted run: tables, no runs row
    row = read_table(copy, "runs", scenario="T")
    assert len(row) == 1
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = part(copy, "runs", "T", 0)  # as written before manifests: no files_json
    table = pq.ParquetFile(path).read()  # the file alone, without the folder's partition keys
    pq.write_table(table.set_column(table.column_names.index("files_json"), "files_json", pa.array([""])), path)
    assert main(["check", str(copy)]) == 0
    out = capsys.readouterr().out
    assert "3 complete run(s) checked" in out and "2 intact, 0 damaged, 1 unverified" in out
    assert "incomplete: 1 run(s)" in out and "case 3 W realisation 1" in out


# ---------------------------------------------------------------------------------------
# readers: a named error, never pyarrow's
# ---------------------------------------------------------------------------------------
READERS = [
    ["envelopes", "{out}"],
    ["extremes", "{out}", "--scenario", "W"],
    ["wheels", "{out}"],
    ["safety", "{out}"],
    ["compare", "{out}", "{out}", "--scenario", "W"],
]


@pytest.mark.parametrize(
    "damage, where",
    [
        (lambda out: zero(part(out, "runs", "WT", 0)), "table=runs/case=3/scenario=WT/realisation=0"),
        (lambda out: part(out, "modal", "T", 0).unlink(), "table=modal/case=3/scenario=T/realisation=0"),
        (lambda out: truncate(part(out, "vehicle_summary", "WT", 0)), "table=vehicle_summary/case=3/scenario=WT"),
    ],
    ids=["zeroed runs file", "deleted modal partition", "truncated vehicle summary"],
)
def test_every_reader_names_the_damaged_run_and_the_repair(copy, capsys, damage, where):
    damage(copy)
    for args in READERS:
        assert main([a.format(out=copy) for a in args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith(f"error: {copy}: case 3 ") and " is damaged: " in err, (args, err)
        assert where in err and f"bridgesim check {copy} --repair" in err, (args, err)
        assert "Traceback" not in err and "--precision" not in err


def test_a_zeroed_file_of_the_right_size_is_named_by_the_reader_that_reads_it(copy):
    zero(part(copy, "envelopes", "WT", 0))  # the size check passes: pyarrow's error is translated
    with pytest.raises(DamagedResultsError, match="table=envelopes/case=3/scenario=WT/realisation=0/part-0.parquet"):
        read_table(copy, "envelopes")


# ---------------------------------------------------------------------------------------
# faults of the folder itself
# ---------------------------------------------------------------------------------------
def test_a_folder_named_like_a_temporary_file_is_refused_and_kept(copy, capsys):
    blocker = part(copy, "modal", "W", 0).with_name(".part-0.parquet.tmp")
    blocker.mkdir()
    (blocker / "mine.txt").write_text("a user's file")
    assert main(["run", str(TINY), "--scenario", "W", "--realisations", "0", "--out", str(copy), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "table=modal/case=3/scenario=W/realisation=0/.part-0.parquet.tmp is a folder" in err
    assert (blocker / "mine.txt").is_file()


def test_an_out_path_with_a_component_too_long_is_refused(tmp_path, capsys):
    out = tmp_path / ("x" * 300)
    assert main(["run", str(TINY), "--scenario", "W", "--out", str(out), "--quiet"]) == 2
    assert "not a usable folder path (File name too long)" in capsys.readouterr().err


def test_check_works_on_an_fsspec_url(tiny_study):
    import fsspec

    fs = fsspec.filesystem("memory")
    for p in tiny_study.rglob("*"):
        if p.is_file() and not p.name.startswith("."):
            fs.pipe(f"/integrity/{p.relative_to(tiny_study)}", p.read_bytes())
    found = check_folder("memory://integrity")
    assert len(found.runs) == 4 and not found.damaged
    fs.rm(f"/integrity/{part(Path(''), 'stations', 'T', 0)}")
    assert [r.label for r in check_folder("memory://integrity").damaged] == ["case 3 T realisation 0"]
    fs.rm("/integrity", recursive=True)


def _step_folder(command: str) -> str:
    """The folder of one step of an attribution or of one state of a search."""
    from bridgesim.studies.attribution import steps

    return steps()[-1].folder if command == "attribute" else "free"


@pytest.mark.parametrize("command", ["attribute", "worst"])
def test_a_study_of_studies_names_the_damaged_run_of_its_step(command, tiny_study, tmp_path, capsys):
    out = tmp_path / command
    step = out / _step_folder(command)  # the tiny study as one of its steps: the layout its readers read
    shutil.copytree(tiny_study, step)
    zero(part(step, "runs", "WT", 0))
    assert main([command, "--analyse-only", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"error: {step}: case 3 WT realisation 0 is damaged: table=runs/" in err, err
    assert "--repair" in err and "Traceback" not in err


def test_repair_refuses_by_name_a_recorded_scenario_this_bridgesim_does_not_read(copy, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    for name, r in RUNS:  # as if written by a bridgesim whose scenarios had another key
        path = part(copy, "runs", name, r)
        table = pq.ParquetFile(path).read()
        data = json.loads(table.column("scenario_json")[0].as_py())
        data["retired_key"] = 1
        column = table.column_names.index("scenario_json")
        pq.write_table(table.set_column(column, "scenario_json", pa.array([json.dumps(data)])), path)
    part(copy, "stations", "T", 0).unlink()
    assert main(["check", str(copy), "--repair", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "the scenario recorded for case 3 does not validate in this bridgesim" in err
    assert "run the study's command again" in err and "Traceback" not in err


def test_a_file_that_cannot_be_read_is_damage_not_a_traceback(copy, monkeypatch):
    from bridgesim.results import storage

    real_open = storage.Location.open

    def failing(self, rel):
        if "table=stations/case=3/scenario=T" in rel:
            raise PermissionError(13, "Permission denied")
        return real_open(self, rel)

    monkeypatch.setattr(storage.Location, "open", failing)
    (damaged,) = check_folder(copy).damaged
    assert damaged.label == "case 3 T realisation 0"
    assert damaged.problems == [
        "table=stations/case=3/scenario=T/realisation=0/part-0.parquet: cannot be read ([Errno 13] Permission denied)"
    ]


def test_a_damaged_run_of_other_inputs_is_refused_as_such_not_rerun(copy):
    """Damage does not make a run of other inputs this study's to redo: the folder still
    holds one set of inputs per case, so the command is refused naming what differs."""
    from bridgesim.results.tables import ResultsFolderError

    truncate(part(copy, "modal", "WT", 0))
    before = sha256(part(copy, "modal", "WT", 0))
    other = load_scenario(TINY, {"duration_s": 1.0})
    with pytest.raises(ResultsFolderError, match="made from other inputs.*duration_s = 2.0 there, 1.0 here"):
        run_study([other], ["WT"], [0], copy, progress=False)
    with pytest.raises(ResultsFolderError, match="made from other inputs"):
        run_study([other], ["W"], [5], copy, progress=False)  # the damaged run is not this command's
    assert sha256(part(copy, "modal", "WT", 0)) == before  # nothing was run over it
