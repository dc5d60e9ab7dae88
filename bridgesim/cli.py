"""``bridgesim`` command line."""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from . import parameters as P
from .config import ScenarioError, Scenario, load_scenario, realisation_seeds
from .coupling import DivergenceError
from .modal import ModalModelError


def _load(path: str | None, overrides: dict | None = None) -> Scenario:
    if path is None:
        from .config import scenario_from_dict

        return scenario_from_dict(overrides or {}, source="defaults")
    return load_scenario(path, overrides)


def crossing_summary(n_vehicles: int, frames) -> dict:
    """First and last front-bumper positions, mean deck speed and deck occupancy per step.

    Reduced from a stream of traffic frames into arrays indexed by vehicle id.
    """
    first_x = np.full(n_vehicles, np.nan)
    last_x = np.full(n_vehicles, np.nan)
    speed_sum = np.zeros(n_vehicles)
    speed_n = np.zeros(n_vehicles)
    on_deck = []
    for f in frames:
        ids = f.vehicle_id
        new = np.isnan(first_x[ids])
        first_x[ids[new]] = f.x[new]
        last_x[ids] = f.x
        deck = (f.x >= 0) & (f.x <= P.DECK_LENGTH_M)
        np.add.at(speed_sum, ids[deck], f.speed[deck])
        np.add.at(speed_n, ids[deck], 1)
        on_deck.append(int(deck.sum()))
    return {"first_x": first_x, "last_x": last_x, "mean_speed": speed_sum / np.maximum(speed_n, 1),
            "seen": ~np.isnan(first_x), "on_deck": np.array(on_deck)}


def cmd_traffic(args) -> int:
    from .traffic import TrafficSession

    overrides = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.wind is not None:
        overrides.setdefault("wind", {})["mean_speed_ms"] = args.wind
    scenario = _load(args.scenario, overrides)
    seeds = realisation_seeds(scenario.seed, args.realisation)
    wind_seq, traffic_seq = seeds.spawn(2)
    U = scenario.wind.resolve_mean_speed(np.random.default_rng(wind_seq))
    limit = scenario.wind.speed_limit_kmh(U)
    session = TrafficSession.from_scenario(scenario, limit, traffic_seq)
    t0 = time.perf_counter()
    with session:
        summary = crossing_summary(len(session.demand), session.run())
    wall = time.perf_counter() - t0
    demand = session.demand
    L = P.DECK_LENGTH_M
    east = demand.direction == 0
    # the front bumper passed the exit end of the deck inside the recorded window
    crossed = np.where(east, (summary["first_x"] < L) & (summary["last_x"] >= L),
                       (summary["first_x"] > 0) & (summary["last_x"] <= 0))
    print(f"bridgesim traffic: {scenario.name}, realisation {args.realisation}, mean wind {U:.2f} m/s "
          f"-> speed limit {limit:.0f} km/h; {scenario.duration_s:.0f} s after {scenario.traffic.warmup_s:.0f} s warm-up")
    print(f"demand {scenario.traffic.hourly_volume():.0f} veh/h two-way; SUMO wall time {wall:.2f} s "
          f"(real-time factor {scenario.duration_s / wall:.0f})")
    print(f"vehicles on the deck: mean {summary['on_deck'].mean():.1f}, max {summary['on_deck'].max()}")
    print("vehicles whose front passed the deck's exit end in the window:")
    print(f"{'class':>15} {'eastbound':>10} {'westbound':>10} {'mean speed on deck [km/h]':>27}")
    for k, name in enumerate(P.VEHICLE_CLASSES):
        sel = crossed & (demand.vclass == k)
        n_e, n_w = int((sel & east).sum()), int((sel & ~east).sum())
        v = summary["mean_speed"][sel]
        vtxt = f"{3.6 * v.mean():.1f}" if v.size else "-"
        print(f"{name:>15} {n_e:>10} {n_w:>10} {vtxt:>27}")
    print(f"{'all':>15} {int((crossed & east).sum()):>10} {int((crossed & ~east).sum()):>10}")
    s = session.stats
    print(f"collisions {s.collisions}, teleports {s.teleports}, emergency brakings (incl. warm-up) "
          f"{s.emergency_brakings}, largest insertion backlog {s.backlog_max}")
    return 0


def cmd_modes(args) -> int:
    import json

    from . import greatbelt, modal

    model = modal.load(args.file, renormalise=args.renormalise) if args.file else greatbelt.build(n_modes=args.n_modes)
    rows = model.table()
    if args.format == "json":
        print(json.dumps(rows, indent=1))
    else:
        source = args.file or "Great Belt East Bridge, bridgesim deck-and-cable FE model"
        print(f"{model.n_modes} modes of {source}")
        print(f"{'mode':>4} {'f_hz':>9} {'period_s':>9} {'kind':>10} {'symmetry':>14} {'damping':>8}")
        for r in rows:
            print(f"{r['mode']:>4} {r['f_hz']:9.4f} {1 / r['f_hz']:9.2f} {r['kind']:>10} {r['symmetry']:>14} {r['zeta']:8.4f}")
    if args.save:
        modal.save(model, args.save)
        print(f"saved {args.save}", file=sys.stderr)
    if args.png:
        plot_modes(model, args.png, args.png_modes)
        print(f"wrote {args.png}", file=sys.stderr)
    return 0


def plot_modes(model, path, n_modes: int = 8) -> None:
    """PNG of the first mode shapes, one panel per mode, the dominant component drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = min(n_modes, model.n_modes)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.6 * n), sharex=True, constrained_layout=True)
    axes = np.atleast_1d(axes)
    xs = np.linspace(model.x[0], model.x[-1], 1200)
    h, p, a = model.shapes(xs)
    for j, ax in enumerate(axes):
        comp = {"vertical": (h, "h"), "lateral": (p, "p"), "torsional": (a, "alpha")}[model.kind[j]]
        ax.plot(xs, comp[0][:, j], lw=1.2)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_ylabel(f"{comp[1]} [1/sqrt(kg)]" if comp[1] != "alpha" else "alpha", fontsize=7)
        ax.set_title(f"mode {j + 1}: {model.f_hz[j]:.4f} Hz, {model.kind[j]}, {model.symmetry[j]}", fontsize=8, loc="left")
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("x from the west anchorage [m]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_run(args) -> int:
    from .study import SCENARIOS, parse_realisations, run_study

    overrides = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    scenarios = [load_scenario(path, overrides) for path in args.scenario_files]
    names = [s.strip() for s in args.scenario.split(",")] if args.scenario else None
    for n in names or []:
        if n not in SCENARIOS:
            raise ScenarioError(f"unknown scenario {n!r}; use W, T, WT (comma-separated)")
    t0 = time.perf_counter()
    results = []
    for sc in scenarios:
        reals = parse_realisations(args.realisations, sc.realisations)
        results += run_study([sc], names or list(sc.scenarios), reals, args.out, workers=args.workers,
                             resume=not args.no_resume, progress=not args.quiet)
    wall = time.perf_counter() - t0
    print(f"{len(results)} run(s) written to {args.out} in {wall:.1f} s")
    if results:
        print(f"{'case':>4} {'scen':>4} {'real':>4} {'U m/s':>6} {'limit':>5} {'veh':>5} {'wall_s':>7} "
              f"{'h_min mid [m]':>13} {'h_max mid [m]':>13} {'p_max mid [m]':>13} {'alpha_max [rad]':>15}")
        for r in results:
            m = r["midspan"]
            lim = "-" if r["speed_limit_kmh"] != r["speed_limit_kmh"] else f"{r['speed_limit_kmh']:.0f}"
            print(f"{r['case']:>4} {r['scenario']:>4} {r['realisation']:>4} {r['U']:6.2f} {lim:>5} {r['n_vehicles']:>5} "
                  f"{r['wall_s']:7.1f} {m['h_min']:13.4f} {m['h_max']:13.4f} {m['p_max']:13.4f} {m['alpha_max']:15.5f}")
    return 0


def cmd_envelopes(args) -> int:
    from pathlib import Path

    from . import envelopes as E
    from .results import read_table

    try:
        table = E.summary_table(args.dir, args.case)
    except FileNotFoundError as err:
        raise ScenarioError(f"{args.dir}: not a bridgesim results folder ({err})") from None
    if args.format == "json":
        print(table.to_json(orient="records", indent=1))
    else:
        print(f"envelope extremes from {args.dir} (history envelopes; W+T = time-synchronous sum of W and T)")
        cols = ["case", "scenario", "realisations", "h_min", "h_max", "h_min_mid", "h_max_mid", "p_max", "p_max_mid",
                "alpha_min", "alpha_max"]
        print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.4f}"))
        print("units: h, p [m]; alpha [rad]; *_mid at midspan (x = 1347 m)")
    if args.png:
        out = Path(args.png)
        out.mkdir(parents=True, exist_ok=True)
        runs = read_table(args.dir, "runs")
        env = pd_concat([E.history_envelopes(args.dir, int(c), int(r))
                         for c, r in runs[["case", "realisation"]].drop_duplicates().itertuples(index=False)
                         if args.case is None or int(c) == args.case])
        for case in sorted(env["case"].unique()):
            E.plot_case_envelopes(env, int(case), out / f"envelopes_case{case}.png")
            r0 = int(env.loc[env["case"] == case, "realisation"].min())
            E.plot_midspan(args.dir, int(case), r0, out / f"midspan_case{case}.png")
        E.plot_wt_cases(env, out / "wt_cases.png")
        print(f"figures written to {out}", file=sys.stderr)
    return 0


def pd_concat(frames):
    import pandas as pd

    return pd.concat(frames, ignore_index=True)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bridgesim", description="Suspension bridge under wind and traffic")
    sub = ap.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("traffic", help="run SUMO traffic alone and print what crossed the deck")
    tr.add_argument("scenario", nargs="?", help="scenario TOML (default: built-in defaults)")
    tr.add_argument("--duration", type=float, help="recorded duration [s]")
    tr.add_argument("--wind", type=float, help="mean wind speed [m/s] (sets the speed limit)")
    tr.add_argument("--realisation", type=int, default=0)
    tr.set_defaults(func=cmd_traffic)
    ru = sub.add_parser("run", help="run scenarios W, T, WT for realisations of scenario files; write Parquet")
    ru.add_argument("scenario_files", nargs="+", metavar="SCENARIO.toml")
    ru.add_argument("--scenario", help="comma-separated subset of W,T,WT (default: the file's list)")
    ru.add_argument("--realisations", help="e.g. 0-5 or 0,2 (default: 0..realisations-1 of the file)")
    ru.add_argument("--duration", type=float, help="recorded duration [s] (overrides the file)")
    ru.add_argument("--out", default="results", help="results folder (Hive-partitioned Parquet)")
    ru.add_argument("--workers", type=int, default=1, help="parallel processes (one SUMO each)")
    ru.add_argument("--no-resume", action="store_true", help="rerun runs that are already complete")
    ru.add_argument("--quiet", action="store_true", help="no progress bars")
    ru.set_defaults(func=cmd_run)
    en = sub.add_parser("envelopes", help="W, T, W+T, WT envelope extremes of a results folder")
    en.add_argument("dir", help="results folder written by `bridgesim run`")
    en.add_argument("--case", type=int)
    en.add_argument("--format", choices=("table", "json"), default="table")
    en.add_argument("--png", metavar="DIR", help="also write PNG figures to DIR")
    en.set_defaults(func=cmd_envelopes)
    mo = sub.add_parser("modes", help="modal table of the bridge (default model or a modal file)")
    mo.add_argument("--file", help="modal file (.parquet or .csv) instead of the default model")
    mo.add_argument("--renormalise", action="store_true", help="rescale imported modes to unit modal mass")
    mo.add_argument("--n-modes", type=int, default=P.N_MODES)
    mo.add_argument("--format", choices=("table", "json"), default="table")
    mo.add_argument("--save", help="write the model to this .parquet or .csv file")
    mo.add_argument("--png", help="write a PNG of the first mode shapes")
    mo.add_argument("--png-modes", type=int, default=8, help="how many modes the PNG shows")
    mo.set_defaults(func=cmd_modes)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, ModalModelError, DivergenceError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
