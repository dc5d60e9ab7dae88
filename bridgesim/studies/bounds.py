"""The WT / (W+T) answer over the bands of its assumed inputs.

The attribution's largest terms rest on figures no reachable source gives: the vehicles'
side force, lift and rolling moment and the form of their curves over the yaw angle, the
leeward lanes' shelter, the deck's coefficient increments with traffic, and the pylons'
vertical bearing and longitudinal stiffness. Each has a band with its reasoning
(``parameters.ASSUMPTION_BANDS``). This module runs the attribution's last configuration
(every mechanism on) at each end of each band, with the same seeds, and tells which
conclusions hold over every band and which move with one.

A band end reruns only what its input changes: the ``vehicles`` keys the T and WT runs
(W has no vehicles), the deck increments WT only (T has no wind), the ``bridge`` keys
every run; the others are read from the base folder. Every run replays the base's
recorded traffic frames (none of the inputs is read by SUMO), so the traffic is the same
in every folder.

Conclusion per case, location and component (the time-synchronous W+T, definition 1 of
bridgesim.analysis.superposition, on the governing side): WT is "above" W+T when
WT / (W+T) - 1 exceeds twice its standard error, "below" when it is under minus twice,
else "within" (not told apart from superposition by these realisations). A conclusion
"holds" when every band end gives the base's verdict; otherwise the table names the
bands that change it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import parameters as P
from ..analysis.superposition import superposition_table
from ..config import Scenario
from ..results.tables import read_table
from .attribution import MECHANISMS

#: the base folder's name under the bounds folder
BASE = "base"
#: the recorded traffic frames the band ends share, while they run
FRAMES_FOLDER = ".frames"
#: the runs each section's keys change (W has no vehicles, T no wind)
RUNS_CHANGED = {"vehicles": ("T", "WT"), "mechanisms": ("WT",), "bridge": ("W", "T", "WT")}
#: how many standard errors tell WT from W+T
VERDICT_SE = 2.0


def bands(names=None) -> dict:
    """The bands (``parameters.ASSUMPTION_BANDS``), all or those named.

    Raises
    ------
    ValueError
        A name that is not a band, naming the known ones.
    """
    if names is None:
        return dict(P.ASSUMPTION_BANDS)
    unknown = [n for n in names if n not in P.ASSUMPTION_BANDS]
    if unknown:
        raise ValueError(f"unknown band {unknown[0]!r}; known: {', '.join(P.ASSUMPTION_BANDS)}")
    return {n: P.ASSUMPTION_BANDS[n] for n in names}


def base_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with every mechanism of the attribution on (its last step)."""
    data = scenario.model_dump(mode="json")
    for m in MECHANISMS:
        data["mechanisms"][m] = True
    return Scenario.model_validate(data)


def with_value(scenario: Scenario, key: str, value) -> Scenario:
    """``scenario`` with the dotted ``key`` (``section.field``) set to ``value``, validated."""
    section, field = key.split(".")
    data = scenario.model_dump(mode="json")
    data[section][field] = value
    return Scenario.model_validate(data)


def _current(scenario: Scenario, key: str):
    section, field = key.split(".")
    return getattr(getattr(scenario, section), field)


def end_folder(band: str, end: str) -> str:
    """The results folder of a band's end, under the bounds folder."""
    return f"{band}-{end}"


def plan(scenarios: list[Scenario], names=None) -> list[dict]:
    """The band ends to run: folder, band, end, value, runs, the W and T folders to pair
    with, and the scenarios (one per case). An end equal to the base's value is the base
    itself and runs nothing."""
    base = [base_scenario(s) for s in scenarios]
    out = []
    for band, spec in bands(names).items():
        section = spec["key"].split(".")[0]
        runs = RUNS_CHANGED[section]
        for end in ("low", "high"):
            value = spec[end]
            folder = end_folder(band, end)
            if all(_current(s, spec["key"]) == value for s in base):
                folder, runs_here = BASE, ()
            else:
                runs_here = runs
            out.append(
                {
                    "band": band,
                    "end": end,
                    "value": value,
                    "folder": folder,
                    "runs": runs_here,
                    "w_folder": folder if "W" in runs_here else BASE,
                    "t_folder": folder if "T" in runs_here else BASE,
                    "scenarios": [with_value(s, spec["key"], value) for s in base],
                }
            )
    return out


def run_bounds(scenarios: list[Scenario], out_dir, realisations=None, names=None, workers: int = 1, **study_kw):
    """Run the base (every mechanism on: W, T, WT) and every band end's changed runs.

    Parameters
    ----------
    scenarios : list of Scenario
        One per case; their mechanism switches are replaced (all on).
    out_dir : path-like
        The bounds folder: ``base`` and one results folder per band end.
    realisations : sequence of int, optional
        Default: each scenario's own count.
    names : sequence of str, optional
        Bands to run (default every band of ``parameters.ASSUMPTION_BANDS``).
    workers : int
        Processes (bridgesim.studies.study.run_study); ``study_kw`` passed on to it.

    Returns
    -------
    list of dict
        :func:`plan`'s entries.
    """
    import shutil

    from ..results.storage import is_url
    from .study import run_study

    out = Path(out_dir)
    frames_dir = None if is_url(out_dir) else out / FRAMES_FOLDER
    entries = plan(scenarios, names)  # every band end validated before the first run
    base = [base_scenario(s) for s in scenarios]
    run_study(base, ["W", "T", "WT"], realisations, out / BASE, workers=workers, frames_dir=frames_dir, **study_kw)
    for e in entries:
        if e["runs"]:
            run_study(
                e["scenarios"], list(e["runs"]), realisations, out / e["folder"], workers=workers,
                frames_dir=frames_dir, **study_kw,
            )  # fmt: skip
    if frames_dir is not None:
        shutil.rmtree(frames_dir, ignore_errors=True)
    return entries


def _ratios(out: Path, folder: str, w_folder: str, t_folder: str) -> pd.DataFrame:
    table = superposition_table(out / folder, w_dir=out / w_folder, t_dir=out / t_folder)
    keep = ["case", "location", "component", "side", "WT", "ratio", "ratio_se", "n"]
    return table.loc[table["definition"] == "synchronous", keep].reset_index(drop=True)


def verdict(ratio, se) -> np.ndarray:
    """The verdict on WT / (W+T) ``ratio`` with standard error ``se``: above, below or
    within (``VERDICT_SE`` standard errors), "no SE" where there is none (one realisation).

    Examples
    --------
    >>> verdict([1.10, 0.95, 1.01, 1.2], [0.02, 0.02, 0.02, np.nan]).tolist()
    ['above', 'below', 'within', 'no SE']
    """
    ratio, se = np.asarray(ratio, dtype=float), np.asarray(se, dtype=float)
    told = np.where(ratio - 1 > VERDICT_SE * se, "above", np.where(ratio - 1 < -VERDICT_SE * se, "below", "within"))
    return np.where(np.isfinite(se), told, "no SE")


def bounds_table(out_dir, names=None) -> pd.DataFrame:
    """WT / (W+T) (time-synchronous) at the base and every band end that has its runs.

    Returns
    -------
    pandas.DataFrame
        band ("base" for the base), end, value, case, location, component, side, WT (m,
        rad), ratio, ratio_se, n, verdict.

    Raises
    ------
    FileNotFoundError
        No base folder with runs.
    """
    out = Path(out_dir)
    if not (out / BASE).is_dir() or read_table(out / BASE, "runs").empty:
        raise FileNotFoundError(f"{out_dir}: no base folder with runs (run `bridgesim bounds` first)")
    frames = [_ratios(out, BASE, BASE, BASE).assign(band="base", end="", value="")]
    for band, spec in bands(names).items():
        for end in ("low", "high"):
            folder = end_folder(band, end)
            section = spec["key"].split(".")[0]
            runs = RUNS_CHANGED[section]
            if (out / folder).is_dir():
                w = folder if "W" in runs else BASE
                t = folder if "T" in runs else BASE
                frames.append(_ratios(out, folder, w, t).assign(band=band, end=end, value=str(spec[end])))
    table = pd.concat(frames, ignore_index=True)
    table["verdict"] = verdict(table["ratio"], table["ratio_se"])
    front = ["band", "end", "value"]
    return table[front + [c for c in table.columns if c not in front]]


def conclusions(table: pd.DataFrame) -> pd.DataFrame:
    """Per case, location and component: the base's ratio and verdict, the range over the
    band ends, and whether the verdict holds over every band (else the bands that change it).

    ``table`` is :func:`bounds_table`'s; returns case, location, component, side,
    base_ratio, base_se, verdict, low (smallest ratio), low_band, high, high_band, holds
    (bool), changed_by.
    """
    rows = []
    for key, g in table.groupby(["case", "location", "component"], sort=False):
        base = g[g["band"] == "base"].iloc[0]
        ends = g[g["band"] != "base"]
        changed = sorted({f"{r.band} {r.end}" for r in ends.itertuples() if r.verdict != base["verdict"]})
        lo = g.loc[g["ratio"].idxmin()]
        hi = g.loc[g["ratio"].idxmax()]
        rows.append(
            {
                "case": key[0],
                "location": key[1],
                "component": key[2],
                "side": base["side"],
                "base_ratio": base["ratio"],
                "base_se": base["ratio_se"],
                "verdict": base["verdict"],
                "low": lo["ratio"],
                "low_band": f"{lo['band']} {lo['end']}".strip(),
                "high": hi["ratio"],
                "high_band": f"{hi['band']} {hi['end']}".strip(),
                "holds": not changed,
                "changed_by": ", ".join(changed),
            }
        )
    return pd.DataFrame(rows)
