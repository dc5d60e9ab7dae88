"""The WT / (W+T) answer over the bands of its assumed inputs.

The attribution's largest terms rest on figures no reachable source gives: the vehicles'
side force, lift and rolling moment and the form of their curves over the yaw angle, the
leeward lanes' shelter, the deck's coefficient increments with traffic, and the pylons'
vertical bearing and longitudinal stiffness. Each has a band with its reasoning
(``parameters.ASSUMPTION_BANDS``). This module runs the attribution's last configuration
(every mechanism on) at each end of each band, with the same seeds, and tells which
conclusions hold over every band and which move with one.

A band end reruns only what its input changes: the ``vehicles`` keys the T and WT runs
(W has no vehicles), or WT alone for the side force, the rolling moment and the curves'
form (a vehicle in still air meets its own headwind at zero yaw, where those vanish or
agree: a test shows the T runs bit-identical), the deck increments WT only (T has no
wind), the ``bridge`` keys every run; the others are read from the base folder. Every run replays the base's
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
from ..analysis.envelopes import COMPONENTS
from ..analysis.superposition import (
    LOCATIONS,
    governing_side,
    jackknife,
    located,
    paired_ratio_se,
    realisation_extremes,
    side_extreme,
)
from ..config import Scenario
from ..results.tables import read_table
from .attribution import MECHANISMS

#: the base folder's name under the bounds folder
BASE = "base"
#: the recorded traffic frames the band ends share, while they run
FRAMES_FOLDER = ".frames"
#: the runs each section's keys change (W has no vehicles, T no wind); a band may name
#: fewer (``runs`` in parameters.ASSUMPTION_BANDS) where its input cannot reach a run
RUNS_CHANGED = {"vehicles": ("T", "WT"), "mechanisms": ("WT",), "bridge": ("W", "T", "WT")}


def runs_changed(spec: dict) -> tuple:
    """The runs a band's key changes: the band's own ``runs``, else its section's."""
    return tuple(spec.get("runs", RUNS_CHANGED[spec["key"].split(".")[0]]))


#: how many standard errors tell WT from W+T, and a band end's shift from the base
VERDICT_SE = 2.0
#: the smallest shift of WT / (W+T) a band end must make to be named as moving it [-]:
#: half a per cent, below the precision the answer is read to
MIN_SHIFT = 0.005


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


def paired_folders(folder: str, runs: tuple) -> tuple[str, str]:
    """(W folder, T folder) a band end's WT runs pair with: its own where it reruns them,
    else the base's."""
    return (folder if "W" in runs else BASE, folder if "T" in runs else BASE)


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
        runs = runs_changed(spec)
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
                    "w_folder": paired_folders(folder, runs_here)[0],
                    "t_folder": paired_folders(folder, runs_here)[1],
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


def _extremes(out: Path, folder: str, w_folder: str, t_folder: str, cases) -> dict:
    """{(case, location, component): {side: (WT_r, (W+T)_r)}}: each realisation's WT and
    time-synchronous W+T extremes on both sides (bridgesim.analysis.superposition)."""
    out_extremes = {}
    for case in cases:
        data = realisation_extremes(out / folder, case, w_dir=out / w_folder, t_dir=out / t_folder)
        for c in COMPONENTS:
            for location in LOCATIONS:
                ex = located(data, c, location)
                out_extremes[(case, location, c)] = {
                    side: (side_extreme(ex["WT"][side], side), side_extreme(ex["W+T"][side], side))
                    for side in ("max", "min")
                } | {"realisations": tuple(data["realisations"])}
    return out_extremes


def _ratio_of_means(wt, sp, index) -> float:
    return float(np.mean(wt[index]) / np.mean(sp[index]))


def bounds_table(out_dir, names=None) -> pd.DataFrame:
    """WT / (W+T) (time-synchronous) at the base and at every band end, and each end's
    shift from the base, paired by realisation.

    Every quantity is taken on the side the base's WT governs (bridgesim.analysis.
    superposition.governing_side). ``ratio_se`` is the standard error of the paired
    differences WT_r - (W+T)_r over the mean W+T (the attribution's); ``shift_se`` the
    jackknife error of the shift of the ratio from the base's over the same realisations,
    which the shared seeds make much smaller than either ratio's own error.

    Returns
    -------
    pandas.DataFrame
        band ("base" for the base), end, value, case, location, component, side, WT (m,
        rad), ratio, ratio_se, shift, shift_se, n, verdict.

    Raises
    ------
    FileNotFoundError
        No base folder with runs, or a band end that was not run (or not to the end),
        named: a partial folder would read as an answer.
    """
    import json

    out = Path(out_dir)
    runs = read_table(out / BASE, "runs") if (out / BASE).is_dir() else pd.DataFrame()
    if runs.empty:
        raise FileNotFoundError(f"{out_dir}: no base folder with runs (run `bridgesim bounds` first)")
    cases = sorted(int(c) for c in runs["case"].unique())
    base_scenario_data = json.loads(runs["scenario_json"].iloc[0])  # the base's resolved scenario
    base = _extremes(out, BASE, BASE, BASE, cases)
    ends = [("base", "", "", BASE, BASE, BASE)]
    missing = []
    for band, spec in bands(names).items():
        changed = runs_changed(spec)
        for end in ("low", "high"):
            folder = end_folder(band, end)
            section, field = spec["key"].split(".")
            if spec[end] == base_scenario_data[section][field]:
                continue  # the base itself
            if not (out / folder).is_dir():
                missing.append(folder)
                continue
            ends.append((band, end, str(spec[end]), folder, *paired_folders(folder, changed)))
    rows = []
    for band, end, value, folder, w, t in ends:
        data = base if folder == BASE else _extremes(out, folder, w, t, cases)
        for key, at_base in base.items():
            got = data.get(key)
            if got is None or got["realisations"] != at_base["realisations"]:
                missing.append(f"{folder} (case {key[0]}: realisations {got and got['realisations']})")
                continue
            side = governing_side({sd: at_base[sd][0][:, None] for sd in ("max", "min")})
            wt, sp = got[side]
            wt0, sp0 = at_base[side]
            n = wt.size
            ratio = _ratio_of_means(wt, sp, np.arange(n))
            ratio_se = paired_ratio_se(wt, sp)
            shift, shift_se = jackknife(
                lambda ix, a=wt, b=sp, a0=wt0, b0=sp0: _ratio_of_means(a, b, ix) - _ratio_of_means(a0, b0, ix), n
            )
            rows.append(
                {
                    "band": band,
                    "end": end,
                    "value": value,
                    "case": key[0],
                    "location": key[1],
                    "component": key[2],
                    "side": side,
                    "WT": float(np.mean(wt)),
                    "ratio": ratio,
                    "ratio_se": ratio_se,
                    "shift": shift,
                    "shift_se": shift_se,
                    "n": n,
                }
            )
    if missing:
        raise FileNotFoundError(
            f"{out_dir}: band ends not run or incomplete: {', '.join(sorted(set(missing)))}; "
            "run `bridgesim bounds` with the same files to complete them"
        )
    table = pd.DataFrame(rows)
    table["verdict"] = verdict(table["ratio"], table["ratio_se"])
    return table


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


def conclusions(table: pd.DataFrame) -> pd.DataFrame:
    """Per case, location and component: the base's ratio and verdict, the range over the
    band ends, whether the verdict holds at every end, and what moves it.

    ``table`` is :func:`bounds_table`'s. ``changed_by`` names the ends whose verdict
    differs from the base's, each with its shift from the base; a flip whose shift is
    within ``VERDICT_SE`` of its paired error is a ratio on the line between two verdicts,
    not a band that moves the answer. ``moved_by`` names the ends whose shift exceeds
    ``VERDICT_SE`` paired errors and ``MIN_SHIFT``, whatever their verdict.

    Returns
    -------
    pandas.DataFrame
        case, location, component, side, base_ratio, base_se, verdict, low (smallest
        ratio), low_band, high, high_band, holds (bool), changed_by, moved_by.
    """

    def named(r) -> str:
        return f"{r.band} {r.end} ({r.shift:+.3f} +- {r.shift_se:.3f})"

    rows = []
    for key, g in table.groupby(["case", "location", "component"], sort=False):
        base = g[g["band"] == "base"].iloc[0]
        ends = list(g[g["band"] != "base"].itertuples())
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
                "holds": all(r.verdict == base["verdict"] for r in ends),
                "changed_by": ", ".join(named(r) for r in ends if r.verdict != base["verdict"]),
                "moved_by": ", ".join(named(r) for r in ends if abs(r.shift) > max(VERDICT_SE * r.shift_se, MIN_SHIFT)),
            }
        )
    return pd.DataFrame(rows)
