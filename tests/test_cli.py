"""The command line: scriptable output and clear refusals."""
from __future__ import annotations

import json

from bridgesim.cli import main


def test_modes_json_and_png(tmp_path, capsys):
    png = tmp_path / "modes.png"
    assert main(["modes", "--format", "json", "--png", str(png), "--save", str(tmp_path / "m.parquet")]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 30 and {"f_hz", "kind", "symmetry", "zeta"} <= set(rows[0])
    assert rows[0]["f_hz"] < rows[-1]["f_hz"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["modes", "--file", str(tmp_path / "m.parquet")]) == 0
    assert "0.1000" in capsys.readouterr().out


def test_traffic_above_closure_is_refused(capsys):
    assert main(["traffic", "--wind", "30"]) == 2
    assert "bridge closed" in capsys.readouterr().err


def test_bad_modal_file_is_refused(tmp_path, capsys):
    (tmp_path / "x.parquet").write_text("nope")
    assert main(["modes", "--file", str(tmp_path / "x.parquet")]) == 2
    assert "not a readable Parquet" in capsys.readouterr().err
