"""A non-editable install works from any folder: the network sources are package data, the
built network lives in the user cache. (The whole install is `make wheel-check`, in CI.)"""

from __future__ import annotations

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import bridgesim
from bridgesim.traffic import sumo as traffic

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = Path(bridgesim.__file__).resolve().parent


def test_network_sources_are_package_data():
    assert traffic.SUMO_NET_DIR.parent == PACKAGE / "traffic"
    for name in (*traffic.NETWORK_SOURCES, "greatbelt.vtypes.xml"):
        assert (traffic.SUMO_NET_DIR / name).is_file(), name
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "traffic/sumo_net/*.xml" in setuptools["package-data"]["bridgesim"]


def test_network_is_built_in_the_user_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    where = traffic.network_dir()
    assert where.parent == tmp_path / "bridgesim" and where.name.startswith("sumo-net-")
    net = traffic.build_network()
    assert net == where / "greatbelt.net.xml" and net.is_file()
    assert not (traffic.SUMO_NET_DIR / "build").exists()  # nothing written beside the sources


def test_wheel_carries_the_sources_and_no_build(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(tmp_path), str(ROOT)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = tmp_path.glob("bridgesim-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for name in traffic.NETWORK_SOURCES:
        assert f"bridgesim/traffic/sumo_net/{name}" in names
    assert not [n for n in names if "sumo_net/build" in n]
    assert "bridgesim/studies/progress.py" in names
