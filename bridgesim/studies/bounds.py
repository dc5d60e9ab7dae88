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

The same machinery bounds the vehicle-safety tail counts (``kind="safety"``,
``parameters.SAFETY_BANDS``: the road's roughness, the empty truck's axle loads, unsprung
masses, tyre stiffness and fifth wheel): each end reruns T and WT, and
:func:`safety_table` gives the share of crossings with a wheel off the road and the
load-transfer records per band end, run and class.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import parameters as P
from ..analysis.crossings import read_crossings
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
RUNS_CHANGED = {"vehicles": ("T", "WT"), "road": ("T", "WT"), "mechanisms": ("WT",), "bridge": ("W", "T", "WT")}
#: the band sets: the attribution's assumed inputs and the vehicle-safety tail counts' inputs
BAND_SETS = {"attribution": "ASSUMPTION_BANDS", "safety": "SAFETY_BANDS"}


def runs_changed(spec: dict) -> tuple:
    """The runs a band's key changes: the band's own ``runs``, else its section's."""
    return tuple(spec.get("runs", RUNS_CHANGED[spec["key"].split(".")[0]]))


#: how many standard errors tell WT from W+T, and a band end's shift from the base
VERDICT_SE = 2.0
#: the smallest shift of WT / (W+T) a band end must make to be named as moving it [-]:
#: half a per cent, below the precision the answer is read to
MIN_SHIFT = 0.005


def bands(names=None, kind: str = "attribution") -> dict:
    """The bands of ``kind`` (``parameters.ASSUMPTION_BANDS`` for the attribution,
    ``parameters.SAFETY_BANDS`` for the vehicle-safety tail counts), all or those named.

    Raises
    ------
    ValueError
        A name that is not a band of that kind, naming the known ones.
    """
    known = getattr(P, BAND_SETS[kind])
    if names is None:
        return dict(known)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown band {unknown[0]!r}; known: {', '.join(known)}")
    return {n: known[n] for n in names}


def base_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with every mechanism of the attribution on (its last step)."""
    data = scenario.model_dump(mode="json")
    for m in MECHANISMS:
        data["mechanisms"][m] = True
    return Scenario.model_validate(data)


def _axle_factor(key: str):
    """(class, field) of a key ``vehicles.overrides.<class>.axles.<field>`` (a factor on
    that field of every axle of the class), else None."""
    parts = key.split(".")
    if len(parts) == 5 and parts[:2] == ["vehicles", "overrides"] and parts[3] == "axles":
        return parts[2], parts[4]
    return None


def with_value(scenario: Scenario, key: str, value) -> Scenario:
    """``scenario`` with the dotted ``key`` set to ``value``, validated.

    ``key`` is ``section.field`` or a longer path into the scenario's tables (e.g.
    ``vehicles.overrides.truck_unloaded.tridem_target_kg``); a key
    ``vehicles.overrides.<class>.axles.<field>`` multiplies that field of every axle of
    the class's parameter set (its overrides merged) by ``value``.

    Examples
    --------
    >>> from bridgesim.config import scenario_from_dict
    >>> sc = with_value(scenario_from_dict({}), "vehicles.overrides.truck_unloaded.axles.k_t", 1.1)
    >>> [round(a["k_t"] / 1e3) for a in sc.vehicles.parameters("truck_unloaded")["axles"]]
    [990, 1980, 990, 990, 990]
    """
    data = scenario.model_dump(mode="json")
    factor_of = _axle_factor(key)
    if factor_of is not None:
        cls, field = factor_of
        axles = [dict(a) for a in scenario.vehicles.parameters(cls)["axles"]]
        for a in axles:
            a[field] = a[field] * value
        data["vehicles"]["overrides"].setdefault(cls, {})["axles"] = axles
    else:
        *path, field = key.split(".")
        node = data
        for part in path:
            node = node.setdefault(part, {})
        node[field] = value
    return Scenario.model_validate(data)


def value_in(data: dict, key: str):
    """The value of the dotted ``key`` in a resolved scenario's ``data``
    (``Scenario.model_dump``); 1.0 for an axle factor (see :func:`with_value`), whose
    reference is the parameter set itself; None where the path holds nothing."""
    if _axle_factor(key) is not None:
        return 1.0
    node = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _current(scenario: Scenario, key: str):
    return value_in(scenario.model_dump(mode="json"), key)


def paired_folders(folder: str, runs: tuple) -> tuple[str, str]:
    """(W folder, T folder) a band end's WT runs pair with: its own where it reruns them,
    else the base's."""
    return (folder if "W" in runs else BASE, folder if "T" in runs else BASE)


def end_folder(band: str, end: str) -> str:
    """The results folder of a band's end, under the bounds folder."""
    return f"{band}-{end}"


def plan(scenarios: list[Scenario], names=None, kind: str = "attribution") -> list[dict]:
    """The band ends to run: folder, band, end, value, runs, the W and T folders to pair
    with, and the scenarios (one per case). An end equal to the base's value is the base
    itself and runs nothing."""
    base = [base_scenario(s) for s in scenarios]
    out = []
    for band, spec in bands(names, kind).items():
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
                    "scenarios": list(base) if folder == BASE else [with_value(s, spec["key"], value) for s in base],
                }
            )
    return out


def run_bounds(
    scenarios: list[Scenario], out_dir, realisations=None, names=None, workers: int = 1, kind="attribution", **study_kw
):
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
        Bands to run (default every band of the kind).
    kind : str
        "attribution" (``parameters.ASSUMPTION_BANDS``) or "safety"
        (``parameters.SAFETY_BANDS``); both share the base.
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
    entries = plan(scenarios, names, kind)  # every band end validated before the first run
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
            if spec[end] == value_in(base_scenario_data, spec["key"]):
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


def cluster_share(counts, totals) -> tuple[float, float]:
    """A share over runs and its standard error with the runs as clusters.

    ``counts`` [k_r] and ``totals`` [n_r] per run: the share p = sum k / sum n, and its
    error from the runs' scatter about it, sqrt(R / (R - 1) sum (k_r - p n_r)^2) / sum n
    (the ratio estimator's; Cochran 1977, *Sampling Techniques*, 6.9). The crossings of
    one run share its wind and its road, so they are not independent draws: the binomial
    error sqrt(p (1 - p) / n) would understate the scatter whenever the run matters. A
    ``counts`` of differences (k_r of a band end less the base's, the same vehicles)
    gives the paired error of a shift. NaN error with one run.

    Examples
    --------
    >>> [round(v, 4) for v in cluster_share([3, 5, 4], [10, 10, 10])]
    [0.4, 0.0577]
    """
    k, n = np.asarray(counts, dtype=float), np.asarray(totals, dtype=float)
    total = n.sum()
    p = float(k.sum() / total) if total > 0 else np.nan
    r = k.size
    if r < 2 or total <= 0:
        return p, np.nan
    return p, float(np.sqrt(r / (r - 1) * np.sum((k - p * n) ** 2)) / total)


def rice_scaled_share(base_share, base_depth, depth):
    """The share of crossings with a lift-off predicted from the base's share and a change
    of the tail depth d = 1 / DLC (how many standard deviations a wheel's force lies above
    lift-off).

    A Gaussian narrow-band force crosses a level d standard deviations below its mean at
    Rice's rate f_0 exp(-d^2 / 2) (Rice 1945, *Bell Syst. Tech. J.* 24, 46-156), so the
    expected lift-offs of a crossing are N = c exp(-d^2 / 2), with c the wheel-hop cycles
    of the wheels that matter over the crossing, and, with lift-offs as Poisson events,
    the share is 1 - exp(-N). With c fixed (the same vehicles at the same speeds) the
    base's share fixes N_0 = -ln(1 - p_0), and 1 - p = (1 - p_0)^exp(-(d^2 - d_0^2) / 2).
    A one-parameter explanation of why a tail count moves by a large factor when the DLC
    moves a little; it reads the median DLC as every crossing's.

    Examples
    --------
    >>> round(float(rice_scaled_share(0.738, 3.76, 3.92)), 3)  # 4 % deeper: the share falls by 30 %
    0.515
    """
    ratio = np.exp(-(np.asarray(depth, dtype=float) ** 2 - base_depth**2) / 2.0)
    return 1.0 - (1.0 - base_share) ** ratio


#: the classes and runs the safety table reports (the tail counts are the empty truck's;
#: the other classes lift no wheel in the default study, docs/wheel_loads.md)
SAFETY_CLASSES = ("truck_unloaded", "truck_loaded", "van", "car", "bus")


def safety_table(out_dir, names=None) -> pd.DataFrame:
    """The vehicle-safety tail counts at the base and at both ends of every safety band.

    Per band end, run (T: the road alone; WT: with the wind) and class: the share of
    crossings with a wheel off the road, with its error (:func:`cluster_share`) and its
    shift from the base's with the paired error (the same vehicles on the same seeds);
    the median of each crossing's largest wheel DLC and, in the T runs, the tail depth
    1 / DLC (how many standard deviations below its mean a wheel's force is when it leaves
    the road: the share falls roughly as exp(-depth^2 / 2) times the crossings' wheel-hop
    cycles; in WT the wind's mean load transfer moves the mean of the windward wheels, so
    the DLC, taken about the static load, is no longer a standard deviation);
    the largest axle and semitrailer LTR, the crossings with every windward wheel of a
    unit off (``unit_off``), those in which a unit free in roll tipped (``unit_tips``) and
    the whole-vehicle overturns.

    Returns
    -------
    pandas.DataFrame
        band ("base" for the base), end, value, scenario, class, crossings, lift_off_share,
        lift_off_se, shift, shift_se, dlc_median, tail_depth, ltr_max, semitrailer_ltr_max,
        unit_off, unit_tips (a unit free in roll tipped), overturns, rice_share (the share
        :func:`rice_scaled_share` predicts from the base's and the change of tail depth; T
        runs of classes whose base share lies strictly between 0 and 1).

    Raises
    ------
    FileNotFoundError
        No base folder with T and WT runs, or a band end not run (or not to the end).
    """
    import json

    out = Path(out_dir)
    runs = read_table(out / BASE, "runs") if (out / BASE).is_dir() else pd.DataFrame()
    if runs.empty or not {"T", "WT"} <= set(runs["scenario"]):
        raise FileNotFoundError(f"{out_dir}: no base folder with T and WT runs (run `bridgesim bounds --safety` first)")
    base_data = json.loads(runs["scenario_json"].iloc[0])
    ends, missing = [("base", "", "", BASE)], []
    for band, spec in bands(names, "safety").items():
        for end in ("low", "high"):
            if spec[end] == value_in(base_data, spec["key"]):
                continue
            folder = end_folder(band, end)
            done = read_table(out / folder, "runs") if (out / folder).is_dir() else pd.DataFrame()
            if done.empty or len(done) < int((runs["scenario"] != "W").sum()):
                missing.append(folder)
                continue
            ends.append((band, end, f"{spec[end]:g}" if isinstance(spec[end], float) else str(spec[end]), folder))
    if missing:
        raise FileNotFoundError(
            f"{out_dir}: safety band ends not run or incomplete: {', '.join(missing)}; "
            "run `bridgesim bounds --safety` with the same files to complete them"
        )
    keys = ["case", "realisation"]
    base = read_crossings(out / BASE, ("T", "WT"))
    rows = []
    for band, end, value, folder in ends:
        veh = base if folder == BASE else read_crossings(out / folder, ("T", "WT"))
        for (scenario, cls), g in veh.groupby(["scenario", "class"], observed=True):
            if cls not in SAFETY_CLASSES:
                continue
            per_run = g.groupby(keys)["lifted"].agg(["sum", "size"])
            b = base[(base["scenario"] == scenario) & (base["class"] == cls)]
            at_base = b.groupby(keys)["lifted"].agg(["sum", "size"]).reindex(per_run.index)
            share, share_se = cluster_share(per_run["sum"], per_run["size"])
            shift, shift_se = cluster_share(per_run["sum"] - at_base["sum"], per_run["size"])
            dlc = float(g["dlc_max"].median())
            rows.append(
                {
                    "band": band,
                    "end": end,
                    "value": value,
                    "scenario": scenario,
                    "class": cls,
                    "crossings": len(g),
                    "lift_off_share": share,
                    "lift_off_se": share_se,
                    "shift": shift,
                    "shift_se": shift_se,
                    "dlc_median": dlc,
                    "tail_depth": 1.0 / dlc if dlc > 0 and scenario == "T" else np.nan,
                    "ltr_max": float(g["ltr_max"].max()),
                    "semitrailer_ltr_max": float(g["ltr_unit2_max"].max()),
                    "unit_off": int(g["unit_off"].sum()),
                    "unit_tips": int(g["unit_tipped"].sum()),
                    "overturns": int(g["overturned"].sum()),
                }
            )
    order = {c: k for k, c in enumerate(SAFETY_CLASSES)}
    table = pd.DataFrame(rows)
    at_base = table[table["band"] == "base"].set_index(["scenario", "class"])
    base_of = [at_base.loc[(r.scenario, r["class"])] for _, r in table.iterrows()]
    table["rice_share"] = [
        rice_scaled_share(b.lift_off_share, b.tail_depth, r.tail_depth) if 0 < b.lift_off_share < 1 else np.nan
        for (_, r), b in zip(table.iterrows(), base_of)
    ]
    return table.sort_values(
        ["scenario", "class", "band", "end"], key=lambda c: c.map(order) if c.name == "class" else c, kind="stable"
    ).reset_index(drop=True)
