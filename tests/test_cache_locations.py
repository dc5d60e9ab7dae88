"""Cache locations: an unusable one is refused before any work, naming the variable to set;
a read-only one (an HPC node's read-only home) is read as it is and never written."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bridgesim import cache
from bridgesim.cli import main

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "data" / "tiny.toml"


def _permissions_ignored(prefix=()) -> bool:
    """True for a user whom file permissions do not stop: root (``os.geteuid() == 0``)
    with its usual capabilities. ``prefix``: a command the probe runs under."""
    import tempfile

    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return False
    with tempfile.TemporaryDirectory() as tmp:
        os.chmod(tmp, 0o555)
        try:
            probe = f"open({os.path.join(tmp, 'probe')!r}, 'w')"
            return subprocess.run([*prefix, sys.executable, "-c", probe], capture_output=True).returncode == 0
        finally:
            os.chmod(tmp, 0o755)


def _unprivileged_prefix():
    """The command prefix under which permissions bind: none for a user; for root (CI
    containers), setpriv dropping the capabilities that override them from the bounding
    set; None where neither works (the tests then skip)."""
    import shutil

    if not _permissions_ignored():
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        return None
    prefix = [setpriv, "--bounding-set=-dac_override,-dac_read_search,-fowner", "--"]
    return None if _permissions_ignored(prefix) else prefix


UNPRIVILEGED = _unprivileged_prefix()
as_root = pytest.mark.skipif(UNPRIVILEGED is None, reason="root ignores file permissions and setpriv cannot drop that")


def _python(code: str, env: dict, cwd: Path) -> subprocess.CompletedProcess:
    """``code`` in a new interpreter, where file permissions bind (:data:`UNPRIVILEGED`)."""
    return subprocess.run(
        [*UNPRIVILEGED, sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600, cwd=cwd
    )


def _env(**values) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(ROOT), **{k: str(v) for k, v in values.items()})
    return env


@pytest.fixture(autouse=True)
def _fresh_checks(monkeypatch):
    monkeypatch.setattr(cache, "_checked", {})


def _refused(capsys, out: Path) -> str:
    code = main(["run", str(TINY), "--scenario", "W", "--realisations", "0", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("error: ") and "Traceback" not in err
    assert not out.exists()  # refused before any work
    return err


def test_xdg_cache_home_on_a_file_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    for value in (afile, afile / "below"):
        monkeypatch.setenv("XDG_CACHE_HOME", str(value))
        err = _refused(capsys, tmp_path / "out")
        assert err == (
            f"error: XDG_CACHE_HOME={value}: bridgesim's cache {value}/bridgesim cannot be used: {afile} is a file, "
            "not a folder; set XDG_CACHE_HOME to a writable folder (e.g. export XDG_CACHE_HOME=$TMPDIR/cache)\n"
        )


def test_numba_cache_dir_on_a_file_is_refused_naming_numba_cache_dir(tmp_path, monkeypatch, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(afile))
    err = _refused(capsys, tmp_path / "out")
    assert err == (
        f"error: NUMBA_CACHE_DIR={afile}: the compiled kernels' cache cannot be used: {afile} is a file, not a "
        "folder; set NUMBA_CACHE_DIR to a writable folder, or unset it (bridgesim then uses XDG_CACHE_HOME's)\n"
    )


def test_a_missing_cache_is_fine_and_made_on_use(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "new" / "cache"))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "new" / "numba"))
    assert cache.check_locations() == {"user": False, "numba": False}
    assert not (tmp_path / "new").exists()  # the check makes nothing


@as_root
def test_a_cache_that_cannot_be_created_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        argv = ["run", str(TINY), "--scenario", "W", "--realisations", "0", "--out", str(tmp_path / "out"), "--quiet"]
        done = _python(
            f"import sys; from bridgesim.cli import main; sys.exit(main({argv!r}))",
            _env(XDG_CACHE_HOME=locked / "cache"),
            tmp_path,
        )
    finally:
        locked.chmod(0o755)
    assert done.returncode == 2 and done.stderr.startswith("error: ") and "Traceback" not in done.stderr
    assert f"cannot be used: {locked}/cache/bridgesim cannot be created ({locked} is not writable)" in done.stderr
    assert "set XDG_CACHE_HOME to a writable folder" in done.stderr
    assert not (tmp_path / "out").exists()  # refused before any work


@as_root
def test_an_existing_read_only_cache_is_accepted_as_read_only(tmp_path):
    xdg = tmp_path / "xdg"
    (xdg / "bridgesim").mkdir(parents=True)
    (xdg / "bridgesim").chmod(0o555)
    # numba's folder below it does not exist: read-only and cold, not a fault
    code = (
        "import json, os, bridgesim; from bridgesim import cache; "
        "os.environ['NUMBA_CACHE_DIR'] = bridgesim._numba_cache_dir(); "
        "print(json.dumps([cache.check_locations(), cache.numba_cache_read_only()]))"
    )
    try:
        done = _python(code, _env(XDG_CACHE_HOME=xdg), tmp_path)
    finally:
        (xdg / "bridgesim").chmod(0o755)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == [{"user": True, "numba": True}, True]


# ---------------------------------------------------------------------------------------
# A warm cache made read-only is read, never written (compiles one small kernel: verify)
# ---------------------------------------------------------------------------------------
_WARM = """
import numpy as np
from bridgesim.vehicles import roughness
from bridgesim.bridge import structure
roughness.road_point(1.0, 0.5, 0.0, 1.0, np.array([0.0, 1.0]), np.ones((2, 4)), np.zeros((2, 4)))
structure.build_cached()
"""

_READ_ONLY = """
import io, json, os, sys
import numpy as np
from bridgesim import cache
from bridgesim.studies import progress
from bridgesim.vehicles import roughness, vehicle_aero
from bridgesim.bridge import structure
road = roughness.road_point
road(1.0, 0.5, 0.0, 1.0, np.array([0.0, 1.0]), np.ones((2, 4)), np.zeros((2, 4)))
vehicle_aero.relative_wind(20.0, 1.0, 0.0, 1, 25.0)  # not in the cache: compiled in memory
notice = io.StringIO()
progress.compile_notice(notice)  # the solver's kernel is not in the cache: it will be compiled here
structure.build_cached()
print(json.dumps({
    "hits": sum(road.stats.cache_hits.values()),
    "misses": sum(road.stats.cache_misses.values()),
    "compiled_in_memory": sum(vehicle_aero.relative_wind.stats.cache_misses.values()),
    "cache_path": road.stats.cache_path,
    "read_only": cache.numba_cache_read_only(),
    "checked": cache.check_locations(),
    "notice": notice.getvalue(),
    "expected_notice": progress.READ_ONLY_COMPILE_NOTICE.format(folder=os.environ["NUMBA_CACHE_DIR"]),
}))
"""


def _listing(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.stat().st_size) for p in sorted(folder.rglob("*"))}


def _chmod_tree(folder: Path, writable: bool) -> None:
    for p in [folder, *folder.rglob("*")]:
        if p.is_dir():
            p.chmod(0o755 if writable else 0o555)
        else:
            p.chmod(0o644 if writable else 0o444)


@pytest.mark.verify
@as_root
def test_a_read_only_warm_cache_is_read_and_never_written(tmp_path):
    xdg = tmp_path / "xdg"
    env = _env(XDG_CACHE_HOME=xdg)
    done = subprocess.run([sys.executable, "-c", _WARM], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    before = _listing(xdg)
    assert any(name.endswith(".nbi") for name in before) and any(name.endswith(".parquet") for name in before)
    _chmod_tree(xdg, writable=False)
    try:
        done = _python(_READ_ONLY, env, tmp_path)  # where permissions bind, as on the HPC node
        assert done.returncode == 0, done.stderr
        seen = json.loads(done.stdout)
        assert _listing(xdg) == before  # (a) nothing in the cache was written, made or touched
    finally:
        _chmod_tree(xdg, writable=True)
    # (b) the kernel was loaded from the read-only cache, not compiled; one it lacked was
    # compiled in memory (and, by (a), not saved)
    assert seen["hits"] == 1 and seen["misses"] == 0, seen
    assert Path(seen["cache_path"]).is_relative_to(xdg)
    assert seen["compiled_in_memory"] == 1
    assert seen["read_only"] and seen["checked"] == {"user": True, "numba": True}
    # (c) the notice is true: the solver's kernel is not in this cache, and is compiled in
    # memory for this process (not "once")
    assert seen["notice"] == seen["expected_notice"] + "\n"
    assert "(once" not in seen["notice"] and "read-only" in seen["notice"] and "every run" in seen["notice"]
