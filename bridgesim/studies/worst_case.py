"""The governing combination of wind and traffic: a search over the traffic states an
operator meets, ranked by the deck's response and by the vehicles' safety.

The study's own conclusion is that slow or congested flows under wind-induced speed limits
load the deck most, and that the worst case may come from moderate wind with congestion
rather than from extreme wind alone. This module runs that question: every case (a mean
wind band, and through the wind rule its speed limit) under every traffic state
(:data:`bridgesim.parameters.TRAFFIC_STATES`: free flow at the rule's limit, the record peak
hour, a queue behind a broken-down truck at midspan, a westbound queue from a bottleneck
past the west anchorage), with the same seeds, so the combinations differ only in their
traffic.

Each state's runs go to a results folder of its own under the search folder (the study's
resume applies to each). The wind alone (W) is run once, beside free flow, as the
reference every combination is read against.

Metrics of a WT run (the ``envelopes`` table at the point nearest to ``x``): the largest
and the smallest h and alpha and the largest p over the record; "h" and "alpha" in the
ranking are the larger magnitude of the two extremes. Across realisations: mean, standard
error of the mean and the largest. Vehicle safety (the crossings of the WT runs,
bridgesim.analysis.crossings.safety_statistics): the 95th percentile and the largest of the
crossings' load-transfer ratios, the share of crossings with a wheel off the road, the
largest side-slip index.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import parameters as P
from ..config import Scenario, ScenarioError, scenario_from_dict
from ..results.tables import read_table

#: the states in the order the search runs and shows them
STATES = tuple(P.TRAFFIC_STATES)
#: the response metrics per WT run (envelopes columns)
METRICS = ("h_max", "h_min", "alpha_max", "alpha_min", "p_max")


def state_variant(scenario: Scenario, state) -> Scenario:
    """``scenario`` under a traffic state: a name of :data:`STATES` or a dict of ``traffic``
    keys. The state's keys replace the scenario's (its ``incidents`` or ``lane_closures``
    replace the scenario's own; the keys it does not give are the scenario's), except
    ``warmup_s``, of which the longer is kept. An incident without ``start_s``/``duration_s``
    stands for the whole record; a lane closure without them is closed from the start of
    the warm-up to the end of the run.

    Raises
    ------
    ScenarioError
        The variant is not a valid scenario (the message names the key), or ``state`` is
        not a known name.

    Examples
    --------
    >>> from bridgesim.config import Scenario
    >>> v = state_variant(Scenario(), "congested")
    >>> v.traffic.hourly_flow_veh_h, v.traffic.lane_closures[0].start_s, v.name
    ((1281.8333333333333, 2920.0), -660.0, 'scenario-congested')
    """
    if isinstance(state, str):
        if state not in P.TRAFFIC_STATES:
            raise ScenarioError(f"traffic state {state!r}: known states are {', '.join(STATES)}")
        name, keys = state, P.TRAFFIC_STATES[state]
    else:
        name, keys = "custom", dict(state)
    data = scenario.model_dump(mode="json")
    traffic = data["traffic"]
    traffic.update({k: v for k, v in keys.items() if k not in ("incidents", "lane_closures", "warmup_s")})
    if "warmup_s" in keys:
        traffic["warmup_s"] = max(float(traffic["warmup_s"]), float(keys["warmup_s"]))
    duration = float(data["duration_s"])
    run_up = float(data["solver"]["run_up_s"])
    if "incidents" in keys:
        traffic["incidents"] = [{"start_s": 0.0, "duration_s": duration, **inc} for inc in keys["incidents"]]
    if "lane_closures" in keys:
        earliest = -(float(traffic["warmup_s"]) + run_up)
        traffic["lane_closures"] = [
            {"start_s": earliest, "duration_s": duration - earliest, **c} for c in keys["lane_closures"]
        ]
    data["name"] = f"{scenario.name}-{name}"
    return scenario_from_dict(data, f"{scenario.name} under traffic state {name!r}")


def run_search(
    scenarios: list[Scenario],
    out_dir,
    states=STATES,
    realisations=None,
    workers: int = 1,
    progress: bool = True,
    **study_kw,
) -> dict:
    """Run every case under every traffic state (complete runs are skipped: the study's resume).

    Parameters
    ----------
    scenarios : list of Scenario
        One per case (e.g. the three case files).
    out_dir : path-like
        The search folder; state ``s`` goes to ``out_dir/s``.
    states : sequence of str
        Names from :data:`STATES`.
    realisations : sequence of int, optional
        Default: each scenario's own count.
    workers : int
        Processes (bridgesim.studies.study.run_study).
    **study_kw
        Passed to :func:`bridgesim.studies.study.run_study` (e.g. ``scheduler``).

    Returns
    -------
    dict
        State name -> its StudyResults.
    """
    from .realisation import plan
    from .study import run_study

    # every variant made and every run planned before the first runs: a bad combination is
    # refused before any work, not after the states before it have run
    variants = {state: [state_variant(s, state) for s in scenarios] for state in states}
    names = {state: ["W", "WT"] if state == STATES[0] else ["WT"] for state in states}  # W once, beside free flow
    for state, scs in variants.items():
        for sc in scs:
            for name in names[state]:
                plan(sc, name, 0)
    out = Path(out_dir)
    done = {}
    for state in states:
        done[state] = run_study(
            variants[state], names[state], realisations, out / state, workers=workers, progress=progress, **study_kw
        )
    return done


def _envelopes_at(folder: Path, scenario: str, x: float) -> pd.DataFrame:
    """Per (case, realisation): the run envelopes of ``scenario`` at the grid point nearest ``x``."""
    env = read_table(folder, "envelopes", scenario=scenario)
    if env.empty:
        return env
    grid = np.unique(env["x"].to_numpy())
    at = grid[np.argmin(np.abs(grid - x))]
    env = env[env["x"] == at]
    return env[["case", "realisation", *METRICS]].astype({"case": int, "realisation": int})


def realisation_metrics(out_dir, x: float = P.MIDSPAN_X_M) -> pd.DataFrame:
    """Every WT run of a search folder (and the W runs, as state "wind alone"): the response
    metrics at ``x`` [m], the realisation's mean wind and limit, the vehicles it carried.

    Returns
    -------
    pandas.DataFrame
        ``state``, ``case``, ``realisation``, ``U`` [m/s], ``speed_limit_kmh``,
        ``n_vehicles``, then :data:`METRICS` [m, rad], ``h`` and ``alpha`` (the larger
        magnitude of each pair of extremes).
    """
    out = Path(out_dir)
    parts = []
    for folder in sorted(p for p in out.iterdir() if (p / "table=runs").is_dir()):
        for scenario in ("WT", "W"):
            env = _envelopes_at(folder, scenario, x)
            if env.empty:
                continue
            runs = read_table(folder, "runs", scenario=scenario)
            runs = runs[["case", "realisation", "U", "speed_limit_kmh", "n_vehicles"]].astype(
                {"case": int, "realisation": int}
            )
            df = env.merge(runs, on=["case", "realisation"])
            df.insert(0, "state", folder.name if scenario == "WT" else "wind alone")
            parts.append(df)
    if not parts:
        raise FileNotFoundError(f"{out_dir}: no search results (a folder per traffic state with WT runs)")
    df = pd.concat(parts, ignore_index=True)
    df["h"] = np.maximum(df["h_max"], -df["h_min"])
    df["alpha"] = np.maximum(df["alpha_max"], -df["alpha_min"])
    return df


def _rank_order(states) -> dict:
    known = ["wind alone", *STATES]
    return {s: (known.index(s) if s in known else len(known)) for s in states}


def combination_table(out_dir, x: float = P.MIDSPAN_X_M, per_realisation: pd.DataFrame | None = None) -> pd.DataFrame:
    """The ranking: per (case, state), the response at ``x`` across realisations and the
    vehicles' safety, with ranks over all combinations.

    Returns
    -------
    pandas.DataFrame
        One row per (case, state): ``n`` realisations, ``U_mean`` [m/s],
        ``speed_limit_kmh``, ``vehicles`` (the vehicles that were on the deck during a run,
        mean over realisations); for each
        of ``h``, ``alpha``, ``p_max`` and the signed extremes: the mean across realisations,
        ``_se`` (its standard error) and ``_largest``; ``ltr_p95``, ``ltr_max``,
        ``wheel_off_share``, ``ssi_max`` of the crossings; ``rank_h``, ``rank_alpha`` (1 the
        largest mean over all WT combinations) and ``rank_safety`` (1 the largest LTR p95).
        Sorted by ``rank_h``; the wind alone (W) rows, unranked, last.
    """
    from ..analysis.crossings import safety_statistics

    d = realisation_metrics(out_dir, x) if per_realisation is None else per_realisation
    rows = []
    for (case, state), part in d.groupby(["case", "state"], sort=False):
        n = len(part)
        row = {
            "case": int(case),
            "state": state,
            "n": n,
            "U_mean": float(part["U"].mean()),
            "speed_limit_kmh": float(part["speed_limit_kmh"].iloc[0]),
            "vehicles": float(part["n_vehicles"].mean()),
        }
        for m in ("h", "alpha", "p_max", *METRICS):
            v = part[m].to_numpy(dtype=float)
            row[m] = float(v.mean())
            row[f"{m}_se"] = float(v.std(ddof=1) / np.sqrt(n)) if n > 1 else np.nan
            row[f"{m}_largest"] = float(np.abs(v).max() * np.sign(v[np.argmax(np.abs(v))]))
        rows.append(row)
    table = pd.DataFrame(rows)
    safety = []
    for folder in sorted(p for p in Path(out_dir).iterdir() if (p / "table=vehicle_summary").is_dir()):
        try:
            s = safety_statistics(folder, scenarios=("WT",), by=("case",))
        except (FileNotFoundError, KeyError, ValueError):
            continue
        if s.empty:
            continue
        s = s[["case", "ltr_p95", "ltr_max", "wheel_off_share", "ssi_max"]].copy()
        s["state"] = folder.name
        safety.append(s.astype({"case": int}))
    if safety:
        table = table.merge(pd.concat(safety, ignore_index=True), on=["case", "state"], how="left")
    else:
        for c in ("ltr_p95", "ltr_max", "wheel_off_share", "ssi_max"):
            table[c] = np.nan
    ranked = table["state"] != "wind alone"
    for metric, column in (("h", "rank_h"), ("alpha", "rank_alpha"), ("ltr_p95", "rank_safety")):
        table[column] = pd.NA
        table.loc[ranked, column] = table.loc[ranked, metric].rank(ascending=False, method="min")
        table[column] = table[column].astype("Int64")
    order = _rank_order(table["state"])
    table["_wind_alone"] = ~ranked
    table["_state_order"] = table["state"].map(order)
    table = table.sort_values(["_wind_alone", "rank_h", "case", "_state_order"], kind="stable")
    return table.drop(columns=["_wind_alone", "_state_order"]).reset_index(drop=True)


def governing(table: pd.DataFrame, per_realisation: pd.DataFrame) -> dict:
    """The plain answer: per case, the state with the largest mean midspan h and alpha, its
    ratio to free flow in the same case, and the paired t of the difference (the states of a
    case share each realisation's wind, so the difference is taken realisation by
    realisation: t = mean / (SD / sqrt(n)) of the per-realisation differences).

    Returns
    -------
    dict
        case -> {"h": (state, mean, ratio to free flow, t), "alpha": (...)}.
    """
    out = {}
    wt = table[table["state"] != "wind alone"]
    for case, part in wt.groupby("case"):
        runs = per_realisation[per_realisation["case"] == case]
        free = runs[runs["state"] == STATES[0]].set_index("realisation")
        answer = {}
        for m in ("h", "alpha"):
            top = part.loc[part[m].idxmax()]
            if free.empty:
                answer[m] = (top["state"], float(top[m]), np.nan, np.nan)
                continue
            mine = runs[runs["state"] == top["state"]].set_index("realisation")[m]
            diff = (mine - free[m]).dropna().to_numpy()
            se = float(diff.std(ddof=1) / np.sqrt(diff.size)) if diff.size > 1 else np.nan
            t = float(diff.mean() / se) if np.isfinite(se) and se > 0 else np.nan
            answer[m] = (top["state"], float(top[m]), float(top[m] / free[m].mean()), t)
        out[int(case)] = answer
    return out
