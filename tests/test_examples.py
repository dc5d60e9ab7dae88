"""The README's Python API script and docs/examples/*.py run, and print what they should."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "docs" / "examples"


def _run(path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    namespace = runpy.run_path(str(path), run_name="__main__")
    return namespace, capsys.readouterr().out


def test_readme_python_api_is_the_example_and_runs(monkeypatch, capsys):
    """The README shows docs/examples/one_realisation.py verbatim; run, it draws Case 3's wind
    (20-25 m/s, limit 70 km/h), carries traffic and prints a midspan response of the size a
    30 s smoke run shows (h well under a metre, twist under 0.01 rad)."""
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"## Python API.*?```python\n(.*?)```", readme, re.S).group(1)
    example = (EXAMPLES / "one_realisation.py").read_text()
    assert block.strip() == example.split('"""', 2)[2].strip()
    ns, out = _run(EXAMPLES / "one_realisation.py", monkeypatch, capsys)
    res, h, alpha = ns["result"], ns["h"], ns["alpha"]
    assert 20.0 <= res.U <= 25.0 and res.speed_limit_kmh == 70.0 and res.n_vehicles > 20
    assert len(ns["t"]) == 101 and np.all(np.isfinite(h))
    assert 0.0 < np.ptp(h) < 1.0 and np.abs(alpha).max() < 0.01
    m = re.search(r"mean wind ([\d.]+) m/s, limit 70 km/h, (\d+) vehicles", out)
    assert m and float(m.group(1)) == pytest.approx(res.U, abs=0.005) and int(m.group(2)) == res.n_vehicles
    assert f"midspan h {h.min():+.3f} to {h.max():+.3f} m" in out


def test_custom_recorder_example(monkeypatch, capsys):
    """The hand-composed steps with a recorder: vehicles on the main span at 70 km/h and a
    flow of 56,000 veh/day, about 1624 m / 19.4 m/s x 0.65 veh/s ~ 50 (Poisson: between 20
    and 100 on average), and a finite midspan acceleration."""
    ns, out = _run(EXAMPLES / "custom_recorder.py", monkeypatch, capsys)
    counts = ns["counts"]
    assert len(counts) == 101 and 20 < counts.mean() < 100
    assert 0.0 < ns["recorder"].peak_acc < 1.0
    assert "vehicles on the main span: mean" in out


def test_earlier_vehicles_example(monkeypatch, capsys):
    """The former and current unloaded trucks built from their scenarios: the former has
    revision d3a96d0's group loads (6118, 5382, 3700 kg) and bilateral contact; the current
    one's tridem carries 5150 kg and its tridem's DLC is lower than the former's."""
    ns, out = _run(EXAMPLES / "earlier_vehicles.py", monkeypatch, capsys)
    assert "earlier  bilateral contact; steer 6118, drive 5382, tridem 3700 kg" in out
    assert "now      unilateral contact; steer 5146, drive 3234, tridem 5150 kg" in out
    first_tridem = [float(line.rsplit(" ", 1)[1]) for line in out.splitlines()]
    assert first_tridem[0] < first_tridem[1]
