"""``bridgesim`` command line."""

from __future__ import annotations

import argparse
import json
import sys
import time

from . import __version__
from . import parameters as P
from .bridge.modal import ModalModelError
from .cache import CacheLocationError
from .config import Scenario, ScenarioError, load_scenario
from .solver.coupling import DivergenceError


def _load(path: str | None, overrides: dict | None = None) -> Scenario:
    if path is None:
        from .config import scenario_from_dict

        return scenario_from_dict(overrides or {}, source="defaults")
    return load_scenario(path, overrides)


def _count(lo: int, hi: int):
    """argparse type: an integer in [lo, hi], refused with a message naming the range."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number (allowed: {lo}..{hi})") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is outside {lo}..{hi}")
        return value

    return parse


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Help with "(default: ...)" after every option whose default is a value (not None or False)."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False or action.default is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


def _output_path(path: str, flag: str, suffixes: tuple[str, ...] = ()) -> None:
    """Refuse, before any work, an output path whose folder is missing or whose suffix is unknown."""
    from pathlib import Path

    target = Path(path)
    if suffixes and target.suffix not in suffixes:
        raise ScenarioError(f"{flag} {path}: unknown file type {target.suffix!r} (use {' or '.join(suffixes)})")
    folder = target.parent
    if not folder.is_dir():
        raise ScenarioError(f"{flag} {path}: the folder {folder} does not exist (create it first)")


def cmd_traffic(args) -> int:
    from .traffic.sumo import simulate_traffic

    overrides = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.wind is not None:  # a fixed mean in place of the file's mean or range
        overrides["wind"] = {"mean_speed_ms": args.wind, "speed_range_ms": None}
    scenario = _load(args.scenario, overrides)
    scenario.check_open_for_traffic()  # before SUMO starts: the whole wind range
    if scenario.operation.wind_responsive:
        raise ScenarioError(
            "operation.wind_responsive = true: `bridgesim traffic` runs SUMO without the wind record the "
            "anemometer reads; run the T scenario instead (bridgesim run FILE --scenario T)"
        )
    s = simulate_traffic(scenario, args.realisation)
    print(
        f"bridgesim traffic: {s.scenario}, realisation {s.realisation}, mean wind {s.mean_wind_ms:.2f} m/s "
        f"-> speed limit {s.speed_limit_kmh:.0f} km/h; {s.duration_s:.0f} s after {s.warmup_s:.0f} s warm-up "
        f"and {s.run_up_s:.0f} s run-up (the T and WT runs' vehicles)"
    )
    print(
        f"demand {s.hourly_volume:.0f} veh/h two-way, {s.n_demand} vehicles; SUMO wall time {s.wall_s:.2f} s "
        f"(real-time factor {s.real_time_factor:.0f})"
    )
    print(f"vehicles on the deck: mean {s.on_deck_mean:.1f}, max {s.on_deck_max}")
    print("vehicles whose front passed the deck's exit end in the window:")
    print(f"{'class':>15} {'eastbound':>10} {'westbound':>10} {'mean speed on deck [km/h]':>27}")
    for name, (n_e, n_w), v in zip(P.VEHICLE_CLASSES, s.crossed, s.mean_speed_kmh):
        vtxt = "-" if v != v else f"{v:.1f}"
        print(f"{name:>15} {n_e:>10} {n_w:>10} {vtxt:>27}")
    print(f"{'all':>15} {int(s.crossed[:, 0].sum()):>10} {int(s.crossed[:, 1].sum()):>10}")
    st = s.stats
    print(
        f"collisions {st.collisions}, teleports {st.teleports}, emergency brakings (incl. warm-up) "
        f"{st.emergency_brakings}, largest insertion backlog {st.backlog_max}"
    )
    return 0


def cmd_modes(args) -> int:
    import json

    from .bridge import modal, structure

    if args.save:
        _output_path(args.save, "--save", (".parquet", ".csv"))
    if args.png:
        _output_path(args.png, "--png")
    model = (
        modal.load(args.file, renormalise=args.renormalise)
        if args.file
        else structure.build_cached(n_modes=args.n_modes, structure=args.structure)
    )
    rows = model.table()
    shares = model.meta.get("energy_shares")
    if shares:  # the cable model's kinetic-energy shares by block
        for r, share in zip(rows, shares):
            r["energy_shares"] = share
    if args.format == "json":
        print(json.dumps(rows, indent=1))
    else:
        source = args.file or f"Great Belt East Bridge, bridgesim {args.structure} FE model"
        print(f"{model.n_modes} modes of {source}")
        head = f"{'mode':>4} {'f_hz':>9} {'period_s':>9} {'kind':>10} {'symmetry':>14} {'damping':>8}"
        if shares:
            head += "  kinetic energy: deck v/p/a/u, cable v/p/u [%]"
        print(head)
        for r in rows:
            line = (
                f"{r['mode']:>4} {r['f_hz']:9.4f} {1 / r['f_hz']:9.2f} {r['kind']:>10} {r['symmetry']:>14} "
                f"{r['zeta']:8.4f}"
            )
            if shares:
                line += "  " + " ".join(f"{100 * v:3.0f}" for v in r["energy_shares"].values())
            print(line)
    if args.save:
        modal.save(model, args.save)
        print(f"saved {args.save}", file=sys.stderr)
    if args.png:
        modal.plot_mode_shapes(model, args.png, args.png_modes)
        print(f"wrote {args.png}", file=sys.stderr)
    return 0


def _run_overrides(args) -> dict:
    """The scenario keys a study's flags set over its files: ``--duration`` (duration_s) and
    ``--deck-aero`` (aero.model)."""
    overrides = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.deck_aero is not None:
        overrides["aero"] = {"model": args.deck_aero}
    return overrides


def cmd_run(args) -> int:
    from .studies.study import SCENARIOS, parse_realisations, run_study

    scenarios = [load_scenario(path, _run_overrides(args)) for path in args.scenario_files]
    if not str(args.out).strip():
        raise ScenarioError("--out '': give a results folder (created if missing)")
    names = [s.strip() for s in args.scenario.split(",")] if args.scenario is not None else None
    for n in names or []:
        if n not in SCENARIOS:
            raise ScenarioError(f"--scenario {args.scenario!r}: unknown scenario {n!r}; use W, T, WT (comma-separated)")
    if args.scheduler is not None:
        from .studies.distributed import check_address

        check_address(args.scheduler)
    t0 = time.perf_counter()
    if args.until is not None:
        return _run_until(args, scenarios, names, t0)
    # every file's runs are planned (checked) before the first starts
    reals = parse_realisations(args.realisations, 0) if args.realisations else None
    results = run_study(
        scenarios,
        names,
        reals,
        args.out,
        workers=args.workers,
        resume=not args.no_resume,
        progress=not args.quiet,
        sources=args.scenario_files,
        scheduler=args.scheduler,
    )
    wall = time.perf_counter() - t0
    skipped = f"; {results.skipped} skipped as already complete (same inputs)" if results.skipped else ""
    print(f"{len(results)} run(s) written to {args.out} in {wall:.1f} s{skipped}")
    if results:
        print(
            f"{'case':>4} {'scen':>4} {'real':>4} {'U m/s':>6} {'limit':>5} {'veh':>5} {'wall_s':>7} "
            f"{'h_min mid [m]':>13} {'h_max mid [m]':>13} {'p_max mid [m]':>13} {'alpha_max [rad]':>15}"
        )
        for r in results:
            m = r["midspan"]
            lim = "-" if r["speed_limit_kmh"] != r["speed_limit_kmh"] else f"{r['speed_limit_kmh']:.0f}"
            print(
                f"{r['case']:>4} {r['scenario']:>4} {r['realisation']:>4} {r['U']:6.2f} {lim:>5} "
                f"{r['n_vehicles']:>5} "
                f"{r['wall_s']:7.1f} {m['h_min']:13.4f} {m['h_max']:13.4f} {m['p_max']:13.4f} {m['alpha_max']:15.5f}"
            )
    return 0


def _precision_target(args):
    """--until and its companions as a PrecisionTarget; each bad value named."""
    from .analysis.extremes import QUANTITIES, parse_precision
    from .studies.study import SCENARIOS, PrecisionTarget

    if args.until not in QUANTITIES:
        raise ScenarioError(f"--until {args.until!r}: allowed {', '.join(QUANTITIES)} (an envelopes extreme)")
    try:
        parse_precision(args.precision)
    except ValueError as err:
        raise ScenarioError(f"--precision: {err}") from None
    _probabilities(args)
    if args.at is not None:
        _on_deck("--at", args.at, args.at)
    if args.target_scenario not in SCENARIOS:
        raise ScenarioError(f"--target-scenario {args.target_scenario!r}: allowed W, T, WT")
    return PrecisionTarget(
        args.until,
        args.precision,
        args.fractile,
        args.confidence,
        P.MIDSPAN_X_M if args.at is None else args.at,
        args.target_scenario,
    )


def _print_wave(stats) -> None:
    for row in stats.itertuples():
        state = "precise" if row.precise else f"needs about {row.n_needed}"
        print(
            f"case {row.case}: n = {row.n}, fractile {row.fractile:.5g} [{row.lower:.5g}, {row.upper:.5g}], "
            f"half-width {100 * row.rel_half_width:.1f} % of it; {state}",
            file=sys.stderr,
        )


def _run_until(args, scenarios, names, t0) -> int:
    from .studies.study import run_study_until

    if args.realisations:
        raise ScenarioError("--realisations with --until: the study chooses how many; give --max-realisations")
    target = _precision_target(args)
    table = run_study_until(
        scenarios,
        target,
        names,
        args.out,
        max_realisations=args.max_realisations,
        batch=args.batch,
        on_wave=None if args.quiet else _print_wave,
        workers=args.workers,
        resume=not args.no_resume,
        progress=not args.quiet,
        sources=args.scenario_files,
        scheduler=args.scheduler,
    )
    cols = ["case", "n", "fractile", "lower", "upper", "rel_half_width", "n_needed", "reason"]
    print(
        f"{target.p:g} fractile of {target.scenario} {target.quantity} at x = {target.x:g} m, "
        f"{100 * target.confidence:g} % band, after {time.perf_counter() - t0:.0f} s:"
    )
    print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.5g}"))
    return 0


def cmd_extremes(args) -> int:
    from .analysis.extremes import QUANTITIES, extreme_statistics, parse_precision

    runs = _complete_runs(args.dir)
    if args.quantity not in QUANTITIES:
        raise ScenarioError(f"--quantity {args.quantity!r}: allowed {', '.join(QUANTITIES)}")
    if args.scenario not in set(runs["scenario"]):
        raise ScenarioError(f"{args.dir}: no {args.scenario} run (there: {', '.join(sorted(set(runs['scenario'])))})")
    _probabilities(args)
    at = None if args.at == "all" else [P.MIDSPAN_X_M if args.at == "midspan" else _float_or_fail("--at", args.at)]
    try:
        parse_precision(args.precision)
    except ValueError as err:  # only the flag's own error is named after it
        raise ScenarioError(f"--precision: {err}") from None
    table = extreme_statistics(
        args.dir, args.quantity, args.scenario, args.fractile, args.confidence, args.precision, at, args.case
    )
    if table.empty:
        raise ScenarioError(
            f"{args.dir}: no case has 3 or more complete {args.scenario} runs (a Gumbel fit needs 3; run more)"
        )
    unit = "rad" if args.quantity.startswith("alpha") else "m"
    return _print_table(
        table.drop(columns=["loc_se", "scale_se"]) if args.format == "table" else table,
        args.format,
        f"{args.scenario} {args.quantity} [{unit}]: Gumbel fit of the per-realisation extremes, the "
        f"{args.fractile:g} fractile and its {100 * args.confidence:g} % band (parametric bootstrap of the pivot)",
        f"n_needed: realisations for a band half-width of {args.precision} (projected from the exact band "
        "with the fitted scale); precise: the band already reaches it",
        digits=5,
    )


def _float_or_fail(flag: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ScenarioError(f"{flag} {text!r}: give a position [m], 'midspan' or 'all'") from None
    return _on_deck(flag, repr(text), value, ", 'midspan' or 'all'")


def _complete_runs(path: str):
    """The ``runs`` table of a results folder; refused (naming why) when there is none."""
    from pathlib import Path

    from .results.tables import read_table

    folder = Path(path)
    if not folder.is_dir():
        raise ScenarioError(f"{path}: no such results folder")
    try:
        runs = read_table(folder, "runs")
    except FileNotFoundError:
        runs = None
    if runs is None or runs.empty:
        if any(folder.glob("table=*")) or (folder / "models").is_dir():
            raise ScenarioError(
                f"{path}: no complete run in this folder (a run that failed or was interrupted writes no "
                "'runs' row); rerun `bridgesim run` into it"
            )
        raise ScenarioError(f"{path}: not a bridgesim results folder (no table=runs)")
    return runs


def _print_table(table, fmt: str, header: str, footer: str, digits: int = 4) -> int:
    """A result table as JSON records, or as text between a header and a footer line."""
    if fmt == "json":
        print(table.to_json(orient="records", indent=1))
        return 0
    print(header)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.{digits}g}"))
    print(footer)
    return 0


def cmd_wheels(args) -> int:
    from .analysis import crossings

    by, with_traffic = _traffic_runs(args.dir, args.by, "wheel loads")
    try:
        table = crossings.crossing_statistics(args.dir, with_traffic, by)
    except FileNotFoundError as err:
        raise ScenarioError(f"{args.dir}: incomplete results folder ({err})") from None
    return _print_table(
        table,
        args.format,
        f"wheel loads of every crossing in {args.dir} ({', '.join(with_traffic)} runs)",
        "lift_off_share: crossings with a wheel off the road (unilateral contact) or a tyre in tension "
        "(bilateral); dlc: each crossing's largest wheel DLC (std / mean of the tyre force on the deck)",
    )


def cmd_dlc(args) -> int:
    from .vehicles import wheel_loads
    from .vehicles.models import build

    scenario = _load(args.scenario)
    speeds = _speeds(args.speeds, allow_zero=False)
    if not args.road_classes:
        raise ScenarioError("--road-classes '': give one or more ISO 8608 classes, e.g. ABC")
    for c in args.road_classes:
        if c not in P.ROAD_CLASS_LEVELS:
            raise ScenarioError(f"--road-classes {args.road_classes}: {c!r} is not an ISO 8608 class (A-H)")
    models = {name: build(name, scenario.vehicles.parameters(name)) for name in P.VEHICLE_CLASSES}
    table = wheel_loads.dlc_table(models, speeds, args.road_classes)
    if args.format == "json":
        print(table.to_json(orient="records", indent=1))
        return 0
    wide = table.pivot_table(index=["class", "axle", "group"], columns=["road_class", "speed_kmh"], values="dlc")
    print("dynamic load coefficient per axle (linear model, bilateral contact, rigid ISO 8608 road)")
    print(wide.to_string(float_format=lambda v: f"{v:.3f}"))
    return 0


def _buffeting_rows(U, at, r) -> list:
    return [
        {
            "U": U,
            "x": x,
            **{f"{c}_mean": r.mean[c][i] for c in ("h", "p", "alpha")},
            **{f"{c}_rms": r.rms[c][i] for c in ("h", "p", "alpha")},
        }
        for i, x in enumerate(at)
    ]


def cmd_buffeting(args) -> int:
    import pandas as pd

    from .bridge.buffeting import BuffetingError, buffeting_response, grid_convergence
    from .studies.inputs import aerodynamics, bridge_model

    scenario = _load(args.scenario)
    winds = _numbers("--wind", args.wind, "m/s", "15,20,25", "U", 100.0, allow_zero=False)
    at = [P.MIDSPAN_X_M] if args.at == "midspan" else None
    if at is None:
        try:
            at = [float(v) for v in args.at.split(",")]
        except ValueError:
            raise ScenarioError(f"--at {args.at!r}: give positions [m] (comma-separated) or 'midspan'") from None
        for v in at:
            _on_deck("--at", f"{args.at!r} ({v:g} m)", v)
    if args.grid_study and len(at) > 1:
        raise ScenarioError(f"--at {args.at!r} with --grid-study: give one position (the study is at one x)")
    model, aero, turbulence = bridge_model(scenario), aerodynamics(scenario), scenario.turbulence.parameters()
    n = args.points or scenario.turbulence.n_points
    unsteady = _unsteady_forces(args, aero)
    if unsteady is not None and args.grid_study:
        raise ScenarioError("--grid-study with --self-excited or --admittance: the grid study is quasi-steady")
    rows = []
    try:
        for U in winds:
            if args.grid_study:
                for row in grid_convergence(model, U, turbulence, aero, (n, 2 * n - 1, 4 * n - 3, 8 * n - 7), at[0]):
                    rows.append({"U": U, "x": at[0], **row})
                continue
            r = buffeting_response(model, U, turbulence, aero, x_out=at, n_wind_points=n, unsteady=unsteady)
            rows += _buffeting_rows(U, at, r)
    except BuffetingError as err:
        raise ScenarioError(f"--wind {args.wind}: {err}") from None
    table = pd.DataFrame(rows)
    if args.grid_study:
        return _print_table(
            table,
            args.format,
            "midspan RMS of the buffeting response (frequency domain, linearised forces) as the wind points "
            "are halved in spacing",
            "change_*: relative change to the next finer grid; units h, p [m], alpha [rad]",
        )
    forces = "linearised quasi-steady forces, aerodynamic damping and stiffness"
    if unsteady is not None:
        forces = (
            f"self-excited forces from {args.self_excited} flutter derivatives, buffeting with admittance "
            f"{args.admittance} (lift, moment) and {args.drag_admittance} (drag)"
        )
    return _print_table(
        table,
        args.format,
        f"buffeting response in the frequency domain ({forces}, full modal coupling; {model.n_modes} modes, "
        f"{n} wind points)",
        "mean: static response to the mean wind; rms: about the mean; units h, p [m], alpha [rad]",
    )


def _derivatives(flag: str, choice: str, aero):
    """A flag's flutter derivatives: "flat-plate", "scaled-flat-plate" (the plate scaled to
    ``aero``'s static slopes) or a CSV file, refused by name when the file is bad."""
    from .bridge import flutter_derivatives as FD

    try:
        return FD.named_set(choice, aero.c0, aero.c1, aero.params.reference_offsets)
    except FD.DerivativesError as err:
        raise ScenarioError(f"{flag} {choice}: {err}") from None


def _unsteady_forces(args, aero):
    """``--self-excited`` and ``--admittance`` as the frequency-domain solver's UnsteadyForces
    (None: both at their quasi-steady defaults, the solver's own path)."""
    from .bridge.buffeting import UnsteadyForces

    if args.self_excited == "quasi-steady" and args.admittance == "none" and args.drag_admittance == "none":
        return None
    derivatives = None
    if args.self_excited != "quasi-steady":
        derivatives = _derivatives("--self-excited", args.self_excited, aero)
    return UnsteadyForces(derivatives=derivatives, admittance=args.admittance, drag_admittance=args.drag_admittance)


def _numbers(flag: str, text: str, unit: str, example: str, symbol: str, hi: float, allow_zero: bool) -> list:
    """A comma-separated list of numbers in (0, hi], or [0, hi] with ``allow_zero``, each
    refused by name (the flag, the item, the unit and the range)."""
    out = []
    for item in text.split(","):
        try:
            v = float(item)
        except ValueError:
            hint = f"{unit}, e.g. {example}" if unit else f"e.g. {example}"
            raise ScenarioError(f"{flag} {text}: {item!r} is not a number ({hint})") from None
        if not ((0 <= v if allow_zero else 0 < v) and v <= hi):
            lo = "0 <=" if allow_zero else "0 <"
            value = f"{v:g} {unit}" if unit else f"{v:g}"
            raise ScenarioError(f"{flag} {text}: {value} is outside {lo} {symbol} <= {hi:g}")
        out.append(v)
    return out


def _speeds(text: str, allow_zero: bool) -> list:
    """``--speeds``: comma-separated speeds [km/h] in (0, 250], or [0, 250] with ``allow_zero``."""
    return _numbers("--speeds", text, "km/h", "50,80,110", "v", 250.0, allow_zero)


def _probabilities(args) -> None:
    """``--fractile`` and ``--confidence``: each strictly between 0 and 1."""
    for flag, value in (("--fractile", args.fractile), ("--confidence", args.confidence)):
        if not 0.0 < value < 1.0:
            raise ScenarioError(f"{flag} {value}: allowed 0 < value < 1")


def _on_deck(flag: str, shown, value: float, hint: str = "") -> float:
    """A position along the deck [m], refused outside 0..DECK_LENGTH_M naming ``shown``."""
    if not 0.0 <= value <= P.DECK_LENGTH_M:
        raise ScenarioError(f"{flag} {shown}: allowed 0..{P.DECK_LENGTH_M:g} m (along the deck){hint}")
    return value


_GROUP_KEYS = ("case", "scenario", "class", "road_class", "speed_kmh")


def _traffic_runs(path: str, by_text: str, what: str):
    """(grouping keys, scenarios with traffic) of a results folder; refused by name."""
    by = tuple(by_text.split(","))
    for key in by:
        if key not in _GROUP_KEYS:
            raise ScenarioError(f"--by {by_text}: unknown key {key!r} (allowed: {', '.join(_GROUP_KEYS)})")
    runs = _complete_runs(path)
    with_traffic = sorted(set(runs["scenario"]) & {"T", "WT"})
    if not with_traffic:
        there = ", ".join(sorted(set(runs["scenario"])))
        raise ScenarioError(f"{path}: no T or WT run ({what} need traffic); scenarios there: {there}")
    return by, with_traffic


def cmd_crosswind(args) -> int:
    from .vehicles import vehicle_aero as VA
    from .vehicles.models import build

    scenario = _load(args.scenario)
    speeds = _speeds(args.speeds, allow_zero=True)
    if args.gust_factor is not None and not 1.0 <= args.gust_factor <= 3.0:
        raise ScenarioError(f"--gust-factor {args.gust_factor:g}: outside 1 <= G <= 3 (peak gust over mean wind)")
    if args.png:
        _output_path(args.png, "--png", (".png",))
    models = {name: build(name, scenario.vehicles.parameters(name)) for name in P.VEHICLE_CLASSES}
    tables = VA.scenario_tables(scenario.vehicles)
    mu = P.FRICTION_COEFFICIENTS[args.road_surface or scenario.vehicles.road_surface]
    table = VA.critical_wind_table(models, speeds, mu, tables)
    caps = {name: t["max_speed_kmh"] for name, t in scenario.vehicles.sumo_types().items()}
    # the rules' speeds too: each class is judged at the speed it may drive in each band
    at_rule_speeds = VA.critical_wind_table(models, sorted(set(speeds) | {70.0, 80.0, 90.0, 100.0, 110.0}), mu, tables)
    rules = VA.rule_protection(at_rule_speeds, gust_factor=args.gust_factor, caps_kmh=caps)
    unit_rules = VA.rule_protection(VA.units_governing(at_rule_speeds), gust_factor=args.gust_factor, caps_kmh=caps)
    articulated = [n for n, m in models.items() if len(m.params.get("bodies", ())) == 2]
    unit_rules = unit_rules[unit_rules["class"].isin(articulated)]
    if args.format == "json":
        import json

        records = {
            "critical_winds": json.loads(table.to_json(orient="records")),
            "rules": json.loads(rules.to_json(orient="records")),
            "rules_fifth_wheel_free_in_roll": json.loads(unit_rules.to_json(orient="records")),
        }
        print(json.dumps(records, indent=1))
    else:
        sources = sorted({t.source for t in tables.values()})
        print(f"critical mean crosswind [m/s] (static balance; friction {mu:g}; coefficients: {'; '.join(sources)})")
        wide = table.pivot(index="class", columns="speed_kmh", values="U_critical")
        print(wide.to_string(float_format=lambda v: f"{v:.1f}"))
        print("\nspeed-limit rule against the critical wind (gust = G x the band's upper mean wind)")
        print(rules.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
        if articulated:
            part = table[table["class"].isin(articulated)]
            print(
                "\narticulated vehicles unit by unit, the fifth wheel free in roll (the rows above hold it rigid, "
                f"as the solver does; coupling {P.FIFTH_WHEEL_HEIGHT_M:g} m above the road): semitrailer, tractor"
            )
            for unit in ("semitrailer", "tractor"):
                wide = part.pivot(index="class", columns="speed_kmh", values=f"U_overturn_{unit}")
                print(wide.rename(index=lambda c, u=unit: f"{c} {u}").to_string(float_format=lambda v: f"{v:.1f}"))
            print("\nthe same rule against the units' critical winds")
            print(unit_rules.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    if args.png:
        VA.plot_critical_winds(table, rules, args.png)
        print(f"figure written to {args.png}", file=sys.stderr)
    return 0


def cmd_safety(args) -> int:
    from .analysis import crossings

    by, with_traffic = _traffic_runs(args.dir, args.by, "safety statistics")
    if args.scenario is not None:
        if args.scenario not in with_traffic:
            raise ScenarioError(
                f"--scenario {args.scenario}: no such run in {args.dir} (there: {', '.join(with_traffic)})"
            )
        with_traffic = [args.scenario]
    try:
        table = crossings.safety_statistics(args.dir, with_traffic, by)
    except (FileNotFoundError, KeyError) as err:
        raise ScenarioError(
            f"{args.dir}: incomplete results folder, or one written before safety records ({err})"
        ) from None
    return _print_table(
        table,
        args.format,
        f"safety and comfort of every crossing in {args.dir} ({', '.join(with_traffic)} runs)",
        "ltr: each crossing's largest axle |load-transfer ratio| (1: a wheel off the road); overturns: the whole "
        "vehicle's |LTR| reached 1; semitrailer_ltr: its axles together; unit_off: crossings with every windward "
        "wheel of a unit off; unit_tips: a unit free in roll at the fifth wheel tipped; ssi: side force / "
        "available friction; aw: ISO 2631-1 weighted RMS at the seat",
        digits=3,
    )


def _t_critical(n: int) -> float:
    """Two-sided 5 % critical value of Student's t with n - 1 degrees of freedom."""
    from scipy.stats import t

    return float(t.ppf(0.975, max(n - 1, 1)))


def cmd_compare(args) -> int:
    from .analysis import envelopes as E

    for path in (args.base, args.other):
        runs = _complete_runs(path)
        if args.scenario not in set(runs["scenario"]):
            raise ScenarioError(
                f"{path}: no {args.scenario} run (scenarios there: {', '.join(sorted(set(runs['scenario'])))})"
            )
    if args.statistics:
        return _statistics_comparison(args)
    table = E.paired_comparison(args.base, args.other, args.scenario)
    if table.empty:
        raise ScenarioError(f"{args.base} and {args.other} share no (case, realisation) of scenario {args.scenario}")
    return _print_table(
        table,
        args.format,
        f"{args.scenario} run envelopes at midspan: {args.other} against {args.base}, paired by realisation",
        f"diff: other - base per realisation (mean, standard error); |t| > {_t_critical(int(table['n'].min())):.2f}: "
        f"significant at 5 % for n = {int(table['n'].min())} (two-sided Student's t)",
    )


def _statistics_comparison(args) -> int:
    """``compare --statistics``: every RMS and extreme of h, p, alpha at midspan and over
    the span, with the base's standard error across realisations and the shift in it."""
    from .analysis.comparison import statistics_comparison

    try:
        table = statistics_comparison(args.base, args.other, (args.scenario,))
    except ValueError as err:
        raise ScenarioError(str(err)) from None
    worst = table.loc[table["shift_se"].abs().idxmax()] if table["shift_se"].notna().any() else None
    footer = (
        "shift_se: (other - base) / base_se, base_se the standard error of the base's mean across "
        "realisations; paired_se: the standard error of the realisations' paired differences"
    )
    if worst is None:
        footer += "\nno standard error: the folders share fewer than two realisations of a case"
    else:
        footer += (
            f"\nlargest shift: {worst['shift_se']:+.3f} standard errors (case {worst['case']}, {worst['statistic']})"
        )
    return _print_table(
        table,
        args.format,
        f"{args.scenario} run statistics: {args.other} against {args.base}, paired by realisation",
        footer,
    )


#: what ``bounds`` and ``worst`` say when run without scenario files
_FILES_PER_CASE = "give the scenario files to run, one per case (or --analyse-only to read a folder)"


def _run_then_tabulate(args, what: str, no_files: str, run, tabulate):
    """What ``attribute`` and ``worst`` share: run the scenario files' studies into ``--out``
    (unless ``--analyse-only``, which needs the folder), then the table of the folder."""
    from pathlib import Path

    from .studies.study import parse_realisations

    if not args.analyse_only:
        if not args.scenario_files:
            raise ScenarioError(no_files)
        scenarios = [load_scenario(path, _run_overrides(args)) for path in args.scenario_files]
        reals = parse_realisations(args.realisations, 0) if args.realisations else None
        run(scenarios, reals, workers=args.workers, progress=not args.quiet, scheduler=args.scheduler)
    elif not Path(args.out).is_dir():
        raise ScenarioError(f"--out {args.out}: no such {what} folder")
    try:
        return tabulate(args.out)
    except FileNotFoundError as err:
        raise ScenarioError(str(err)) from None


def cmd_attribute(args) -> int:

    from .studies import attribution as A

    if not str(args.out).strip():
        raise ScenarioError("--out '': give an attribution folder (created if missing)")
    if args.location not in (*A.LOCATIONS, "all"):
        raise ScenarioError(f"--location {args.location!r}: allowed midspan, span, all")
    table = _run_then_tabulate(
        args,
        "attribution",
        "give the scenario files to run (or --analyse-only to read a finished folder)",
        lambda scenarios, reals, **kw: A.run_attribution(scenarios, args.out, reals, **kw),
        A.attribution_table,
    )
    if args.location != "all":
        table = table[table["location"] == args.location]
    if args.csv:
        table.to_csv(args.csv, index=False)
    n = int(table["n"].min())
    shown = table.drop(columns=["difference_se", "added_rel_se"]) if args.format == "table" else table
    return _print_table(
        shown,
        args.format,
        f"WT - (W+T) of {args.out}, mechanism by mechanism (switched on in this order; paired by realisation): "
        "'difference' at each step, 'added' by its mechanism",
        f"units: h, p [m], alpha [rad]; added_rel: over mean |W+T| of the last step; |t| > {_t_critical(n):.2f}: "
        f"significant at 5 % for n = {n} (two-sided Student's t)",
    )


def cmd_bounds(args) -> int:
    """The WT / (W+T) answer over the bands of its assumed inputs (bridgesim.studies.bounds)."""
    from .studies import bounds as B

    if not str(args.out).strip():
        raise ScenarioError("--out '': give a bounds folder (created if missing)")
    kind = "safety" if args.safety else "attribution"
    names = None
    if args.bands:
        names = [b.strip() for b in args.bands.split(",") if b.strip()]
        try:
            B.bands(names, kind)
        except ValueError as err:
            raise ScenarioError(f"--bands {args.bands!r}: {err}") from None
    if args.location not in ("midspan", "span", "all"):
        raise ScenarioError(f"--location {args.location!r}: allowed midspan, span, all")
    if args.safety:
        return _safety_bounds(args, B, names)
    table = _run_then_tabulate(
        args,
        "bounds",
        _FILES_PER_CASE,
        lambda scenarios, reals, **kw: B.run_bounds(scenarios, args.out, reals, names, **kw),
        lambda out: B.bounds_table(out, names),
    )
    if args.csv:
        table.to_csv(args.csv, index=False)
    summary = B.conclusions(table)
    if args.location != "all":
        table = table[table["location"] == args.location]
        summary = summary[summary["location"] == args.location]
    if args.format == "json":
        return _print_table(table, "json", "", "")
    _print_table(
        table,
        "table",
        f"WT / (W+T) (time-synchronous) of {args.out}: every mechanism on, at each end of each band",
        f"verdict: above / below when WT / (W+T) - 1 is beyond {B.VERDICT_SE:g} standard errors, else within",
    )
    print()
    return _print_table(
        summary,
        "table",
        "conclusions over the bands",
        "holds: every band end gives the base's verdict; changed_by: the band ends that do not",
    )


def _safety_bounds(args, B, names) -> int:
    """``bounds --safety``: the vehicle-safety tail counts over parameters.SAFETY_BANDS."""
    table = _run_then_tabulate(
        args,
        "bounds",
        _FILES_PER_CASE,
        lambda scenarios, reals, **kw: B.run_bounds(scenarios, args.out, reals, names, kind="safety", **kw),
        lambda out: B.safety_table(out, names),
    )
    if args.csv:
        table.to_csv(args.csv, index=False)
    shown = table
    if args.format == "table":  # the classes with a tail to count (every class in --csv and json)
        events = table.groupby("class")[["lift_off_share", "unit_off", "unit_tips", "overturns"]].max().sum(axis=1)
        shown = table[table["class"].isin([c for c, e in events.items() if e > 0] + ["truck_unloaded"])]
    return _print_table(
        shown,
        args.format,
        f"vehicle-safety tail counts of {args.out}: every mechanism on, at each end of each safety band",
        "lift_off_share: crossings with a wheel off the road (error: runs as clusters); shift: from the base, "
        "paired by run; tail_depth: 1 / median DLC, the wheel force's standard deviations to lift-off; "
        "unit_off: crossings with every windward wheel of a unit off; unit_tips: a unit free in roll tipped",
        digits=3,
    )


def cmd_worst(args) -> int:

    from .studies import worst_case as WC

    if not str(args.out).strip():
        raise ScenarioError("--out '': give a search folder (created if missing)")
    states = [s.strip() for s in args.states.split(",") if s.strip()]
    unknown = [s for s in states if s not in WC.STATES]
    if not states or unknown:
        raise ScenarioError(f"--states {args.states!r}: allowed a comma-separated list of {', '.join(WC.STATES)}")
    table = _run_then_tabulate(
        args,
        "search",
        _FILES_PER_CASE,
        lambda scenarios, reals, **kw: WC.run_search(scenarios, args.out, states, reals, **kw),
        WC.combination_table,
    )
    if args.csv:
        table.to_csv(args.csv, index=False)
    columns = [
        "rank_h", "rank_alpha", "rank_safety", "case", "state", "n", "U_mean", "speed_limit_kmh", "vehicles",
        "h", "h_se", "h_largest", "alpha", "alpha_se", "alpha_largest", "p_max", "ltr_p95", "ltr_max",
    ]  # fmt: skip
    shown = table[columns] if args.format == "table" else table
    n = int(table["n"].min())
    return _print_table(
        shown,
        args.format,
        f"worst combination of wind and traffic in {args.out}: WT at midspan, mean over realisations, ranked",
        "h, alpha: the larger of |max| and |min| over the record [m, rad] (mean, SE, the largest realisation); "
        "vehicles: on the deck during a run; ltr: the crossings' largest load-transfer ratio (95th percentile, max); "
        f"rank 1 the largest; n = {n} realisations",
    )


def cmd_coherence(args) -> int:
    from .studies import attribution as A

    scales = _numbers("--scales", args.scales, "", "0,1,10", "scale", 10.0, allow_zero=True)
    separations = _numbers("--separations", args.separations, "m", "5,10,20", "separation", 500.0, False)
    band = _numbers("--band", args.band, "Hz", "0.05,0.5", "f", 5.0, False)
    if len(band) != 2 or band[0] >= band[1]:
        raise ScenarioError(f"--band {args.band}: give two frequencies, low then high (Hz, e.g. 0.05,0.5)")
    scenario = load_scenario(args.scenario, {} if args.duration is None else {"duration_s": args.duration})
    if scenario.aero.model != "quasi-steady":
        raise ScenarioError(
            f'aero.model = "{scenario.aero.model}": the co-coherence is measured on the quasi-steady forces with '
            'traffic in the deck\'s wind, which the unsteady model does not carry (allowed: "quasi-steady")'
        )
    from .studies.realisation import plan

    plan(scenario, "WT", args.realisation)  # every input checked before the runs
    table = A.force_coherence(scenario, args.realisation, separations, tuple(band), scales)
    wide = table.pivot_table(index=["force", "separation_m"], columns="scale", values="co_coherence").reset_index()
    wide.columns = [c if isinstance(c, str) else f"scale {c:g}" for c in wide.columns]
    return _print_table(
        table if args.format == "json" else wide,
        args.format,
        f"spanwise co-coherence of the deck's forces in WT, {band[0]:g}-{band[1]:g} Hz, realisation "
        f"{args.realisation}, by traffic_deck_aero_scale (0: the bare deck; crosswind on the vehicles off)",
        "co-coherence: Re S_ab / sqrt(S_aa S_bb) of wind points separation_m apart over the main span",
    )


def cmd_envelopes(args) -> int:
    from pathlib import Path

    from .analysis import envelopes as E

    runs = _complete_runs(args.dir)
    cases = sorted(int(c) for c in runs["case"].unique())
    if args.case is not None and args.case not in cases:
        raise ScenarioError(
            f"--case {args.case}: no runs of case {args.case} in {args.dir} (cases there: {', '.join(map(str, cases))})"
        )
    if args.png:
        try:
            Path(args.png).mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ScenarioError(f"--png {args.png}: cannot make the figure folder ({err.strerror})") from None
    try:
        table = E.summary_table(args.dir, args.case)
    except FileNotFoundError as err:
        raise ScenarioError(f"{args.dir}: incomplete results folder ({err})") from None
    if args.format == "json":
        print(table.to_json(orient="records", indent=1))
    else:
        print(f"envelope extremes from {args.dir} (history envelopes; W+T = time-synchronous sum of W and T)")
        cols = [
            "case",
            "scenario",
            "realisations",
            "h_min",
            "h_max",
            "h_min_mid",
            "h_max_mid",
            "p_max",
            "p_max_mid",
            "alpha_min",
            "alpha_max",
        ]
        print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.4f}"))
        print("units: h, p [m]; alpha [rad]; *_mid at midspan (x = 1347 m)")
    if args.png:
        out = E.write_figures(args.dir, args.png, args.case)
        print(f"figures written to {out}", file=sys.stderr)
    return 0


def _runs_of_every_scenario(path: str, needs: str):
    """The ``runs`` table of a folder that holds W, T and WT runs; refused naming what is
    missing and what ``needs`` them ("the definitions need")."""
    runs = _complete_runs(path)
    scenarios = set(runs["scenario"].astype(str))
    missing = [s for s in ("W", "T", "WT") if s not in scenarios]
    if missing:
        raise ScenarioError(
            f"{path}: no {', '.join(missing)} runs (scenarios there: {', '.join(sorted(scenarios))}); "
            f"{needs} W, T and WT of the same realisations"
        )
    return runs


def cmd_superposition(args) -> int:
    """WT beside W+T in its three definitions (bridgesim.analysis.superposition)."""
    from .analysis import superposition as S

    runs = _runs_of_every_scenario(args.dir, "the definitions need")
    cases = sorted(int(c) for c in runs.loc[runs["scenario"].astype(str) == "WT", "case"].unique())
    if args.case is not None and args.case not in cases:
        raise ScenarioError(f"--case {args.case}: no WT runs of case {args.case} in {args.dir} (cases: {cases})")
    try:
        table = S.superposition_table(args.dir, cases=None if args.case is None else [args.case])
    except FileNotFoundError as err:
        raise ScenarioError(f"{args.dir}: incomplete results folder ({err})") from None
    if args.location != "all":
        table = table[table["location"] == args.location]
    if args.format == "json":
        return _print_table(table, "json", "", "")
    legend = "\n".join(f"  {k}: {v}" for k, v in S.DEFINITIONS.items())
    return _print_table(
        table,
        args.format,
        f"WT against W+T in every definition, {args.dir} (the governing side of each WT extreme)",
        "value, WT: mean extreme over realisations (m, rad) with its standard error; ratio: WT / W+T (ratio of "
        "means, jackknife SE); ratio_low, ratio_high: one "
        "realisation's smallest and largest\n"
        "peak_estimate (midspan): E[extreme of W + T] / (E[extreme W] + E[extreme T]) for "
        "independent Gaussian W and T from their moments (Davenport); simulated_coincidence: mean synchronous / mean "
        "envelopes, its simulated counterpart\n" + legend,
    )


def cmd_fatigue(args) -> int:
    """Damage of the named details in every scenario and definition, and a year of it
    (bridgesim.analysis.fatigue)."""
    from .analysis import fatigue as F

    _runs_of_every_scenario(args.dir, "the damage table needs")
    fatigue = load_scenario(args.scenario).fatigue if args.scenario else None
    from .bridge.details import DetailError
    from .bridge.fatigue import FatigueError

    try:
        report = F.fatigue_report(args.dir, fatigue)
    except (FatigueError, DetailError) as err:  # the analysis' FatigueError is one of these
        raise ScenarioError(str(err)) from None
    except FileNotFoundError as err:
        raise ScenarioError(f"{args.dir}: incomplete results folder ({err})") from None
    if args.bands:
        try:
            bands = F.fatigue_bands(args.dir, fatigue, counted=report["counted"])
        except (FatigueError, DetailError) as err:
            raise ScenarioError(str(err)) from None
        summary = F.bands_summary(bands)
        if args.format == "json":
            print(summary.to_json(orient="records", indent=1))
            return 0
        reasons = "\n".join(f"  {name}: {spec['reasoning']}" for name, spec in P.FATIGUE_BANDS.items())
        return _print_table(
            summary,
            "table",
            f"D(WT) / (D(W) + D(T)) over the bands of the fatigue answer's assumed inputs, {args.dir}",
            "answer: caseN (per case) or year, each on the details' curves or without their cut-offs; low, high: "
            "the smallest and largest over every band end; verdict: the ratio against 1 by two standard errors\n"
            "bands (parameters.FATIGUE_BANDS):\n" + reasons,
        )
    suffix = "_no_cutoff" if args.no_cutoff else ""
    cols = ["case", "detail", "n"] + [f"D_{d}_per_h" for d in ("W", "T", "WT", "W+T", "W + T separately")]
    cols += ["ratio_practice", "se_ratio_practice", "ratio_synchronous", "se_ratio_synchronous"]
    table = report["table" + suffix][cols]
    year = report["year" + suffix]
    if args.format == "json":
        print(
            json.dumps(
                {
                    "cases": json.loads(table.to_json(orient="records")),
                    "bins": json.loads(report["bins"].to_json(orient="records")),
                    "year": json.loads(year.to_json(orient="records")),
                },
                indent=1,
            )
        )
        return 0
    curve = "S-N curves without their cut-off (every range counts)" if args.no_cutoff else "each detail's S-N curve"
    _print_table(
        table,
        "table",
        f"fatigue damage per hour at the named details, {args.dir} ({curve})",
        "D_<definition>_per_h: mean over realisations; W+T: the time-synchronous sum of the W and T histories, "
        "counted; W + T separately: D(W) + D(T), what practice adds\n"
        "ratio_practice: D(WT) / (D(W) + D(T)); ratio_synchronous: D(WT) / D(W+T) (ratios of means, jackknife "
        "SE; inf: the denominator is zero)",
    )
    print()
    _print_table(report["bins"], "table", "the year's hours by what they count as (fatigue section's climate)", "")
    print()
    return _print_table(
        year,
        "table",
        f"a year's damage (design life {report['design_life_years']:g} years)",
        "combined: WT in the windy bins; practice: D(W) + D(T) there; ratio: combined / practice; life_years: "
        "the years to D = 1",
    )


def _wind_grid(text: str):
    """``--wind LO:HI:STEP`` [m/s] as an array from LO by STEP, none above HI: each in
    (0, 300], LO < HI, STEP > 0, 2-2000 speeds."""
    import numpy as np

    parts = text.split(":")
    try:
        lo, hi, step = (float(v) for v in parts)
    except ValueError:
        raise ScenarioError(f"--wind {text}: give LO:HI:STEP in m/s, e.g. 10:150:1") from None
    if not (0 < lo < hi <= 300 and 0 < step <= hi - lo and (hi - lo) / step <= 2000):
        raise ScenarioError(
            f"--wind {text}: allowed 0 < LO < HI <= 300 m/s and 0 < STEP <= HI - LO, at most 2000 speeds"
        )
    n = int(np.floor((hi - lo) / step * (1 + 1e-12))) + 1
    return lo + step * np.arange(n)


def cmd_flutter(args) -> int:
    """Multi-mode flutter of the scenario's bridge over mean wind, empty and with traffic."""
    import numpy as np
    import pandas as pd

    from .bridge import flutter as FL
    from .bridge import flutter_derivatives as FD
    from .studies.inputs import aerodynamics, bridge_model
    from .traffic.traffic_states import jam_lane_masses

    scenario = _load(args.scenario)
    winds = _wind_grid(args.wind)
    model, aero = bridge_model(scenario), aerodynamics(scenario)
    derivatives = _derivatives("--derivatives", args.derivatives, aero)
    rho, B = aero.params.air_density, aero.params.width_m
    loads = {"empty deck": None}
    if args.traffic in ("jam", "jam-eastbound", "jam-westbound"):
        directions = {"jam": ("eastbound", "westbound"), "jam-eastbound": ("eastbound",)}.get(
            args.traffic, ("westbound",)
        )
        loads[f"{args.traffic} (every lane of {', '.join(directions)} standing)"] = jam_lane_masses(
            directions=directions
        )
    elif args.traffic != "empty":
        from .analysis.flutter import RecordedTrafficError, recorded_lane_masses

        try:
            folder, run = args.traffic.rsplit("@", 1)
            case, name, realisation, t = run.split(",")
            case, realisation, t = int(case), int(realisation), float(t)
        except ValueError:
            raise ScenarioError(
                f"--traffic {args.traffic}: give empty, jam, jam-eastbound, jam-westbound or "
                "FOLDER@CASE,SCENARIO,REALISATION,T (a recorded run's traffic at time T [s])"
            ) from None
        try:
            lanes = recorded_lane_masses(folder, case, name, realisation, t)
        except (RecordedTrafficError, FileNotFoundError, ValueError) as err:  # ValueError: its scenario unreadable
            raise ScenarioError(f"--traffic {args.traffic}: {str(err).splitlines()[0]}") from None
        loads[f"recorded: {run} ({len(lanes)} vehicles)"] = lanes
    integrals = FL.shape_integrals(model)
    try:
        divergence = FL.divergence_speed(model.omega, integrals, derivatives, rho, B)
    except FD.DerivativesError as err:
        raise ScenarioError(f"--derivatives: {err}") from None
    rows, results = [], {}
    for label, lanes in loads.items():
        added = None if lanes is None else FL.traffic_mass(model, lanes)
        try:
            res = FL.flutter_analysis(
                model.omega, model.zeta, integrals, winds, derivatives, rho, B, added_mass=added, kind=model.kind
            )
        except (FL.FlutterError, FD.DerivativesError) as err:
            raise ScenarioError(f"--wind {args.wind}: {err}") from None
        if res.unconverged:
            print(f"warning: {res.unconverged} branch solution(s) did not converge in frequency ({label})")
        results[label] = res
        j = res.critical_mode
        tonnes = 0.0 if lanes is None else sum(mu * (x1 - x0) for _, mu, x0, x1 in lanes) / 1e3
        rows.append(
            {
                "traffic": label,
                "added_mass_t": tonnes,
                "critical_speed_ms": res.critical_speed,
                "mode": j + 1 if j >= 0 else None,
                "mode_kind": model.kind[j] if j >= 0 else "",
                "mode_f_hz": model.f_hz[j] if j >= 0 else float("nan"),
                "flutter_f_hz": res.critical_frequency_hz,
                "divergence_ms": divergence,
            }
        )
    table = pd.DataFrame(rows)
    # the time domain's form of these derivatives over the modes' reduced frequencies at
    # these winds: how well the time domain's lags hold them (Roger's rational functions)
    omega = model.omega[model.omega > 0]
    K_fit = np.geomspace(B * omega.min() / winds[-1], B * omega.max() / winds[0], 40)
    try:
        fit = FD.rational_fit(derivatives, K_fit, n_lags=P.UNSTEADY_RATIONAL_LAGS)
        fit_line = (
            f"rational-function fit (Roger, {fit.lags.size} lags {', '.join(f'{d:.3g}' for d in fit.lags)}) over K = "
            f"{K_fit[0]:.3g}-{K_fit[-1]:.3g}: largest error {max(fit.error.values()):.2%}"
        )
    except FD.DerivativesError as err:
        fit_line = f"rational-function fit: not made ({err})"
    if args.png:
        _flutter_figure(results, model, args.png)
    return _print_table(
        table,
        args.format,
        f"flutter of the deck ({model.n_modes} modes, {derivatives.source}; wind {winds[0]:g}-{winds[-1]:g} m/s)",
        "critical_speed_ms: the lowest mean wind where an aeroelastic branch's damping crosses zero (inf: none in "
        "the range); mode: the structural mode its branch starts from; flutter_f_hz: its frequency there; "
        "divergence_ms: the static (torsional) divergence speed, which traffic's mass does not change\n"
        + fit_line
        + (f"\nfigure: {args.png}" if args.png else ""),
    )


def _flutter_figure(results: dict, model, path: str) -> None:
    """Damping and frequency against wind of the branches that come nearest instability."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (ax_z, ax_f) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    styles = ("-", "--", ":")
    for (label, res), style in zip(results.items(), styles):
        lowest = np.argsort(np.nanmin(res.zeta, axis=0))[:4]
        for j in lowest:
            name = f"{label}: mode {j + 1} ({model.kind[j]}, {model.f_hz[j]:.3f} Hz)"
            ax_z.plot(res.U, res.zeta[:, j] * 100, style, label=name)
            ax_f.plot(res.U, res.f_hz[:, j], style)
        if np.isfinite(res.critical_speed):
            ax_z.axvline(res.critical_speed, color="k", lw=0.6, ls=style)
    ax_z.axhline(0.0, color="k", lw=0.8)
    ax_z.set_ylabel("damping ratio [%]")
    ax_f.set_ylabel("frequency [Hz]")
    ax_f.set_xlabel("mean wind U [m/s]")
    ax_z.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def cmd_check(args) -> int:
    """Check every complete run of a results folder against its manifest; optionally repair."""
    from .results.integrity import check_folder
    from .results.storage import is_url

    if not is_url(args.dir):
        from pathlib import Path

        folder = Path(args.dir)
        if not folder.is_dir():
            raise ScenarioError(f"{args.dir}: no such results folder")
        if not any(folder.glob("table=*")):
            raise ScenarioError(f"{args.dir}: not a bridgesim results folder (no table=runs)")
    found = check_folder(args.dir, checksums=not args.sizes_only)
    if args.format == "json":
        import json

        print(
            json.dumps(
                {
                    "runs": [
                        {
                            "case": r.case,
                            "scenario": r.scenario,
                            "realisation": r.realisation,
                            "status": "damaged" if r.damaged else ("intact" if r.verified else "unverified"),
                            "problems": r.problems,
                        }
                        for r in found.runs
                    ],
                    "incomplete": [{"case": c, "scenario": s, "realisation": i} for c, s, i in found.incomplete],
                },
                indent=1,
            )
        )
    else:
        how = "sizes" if args.sizes_only else "sizes and SHA-256"
        damaged, unverified = found.damaged, found.unverified
        intact = len(found.runs) - len(damaged) - len(unverified)
        print(
            f"{args.dir}: {len(found.runs)} complete run(s) checked ({how} of every file they wrote): "
            f"{intact} intact, {len(damaged)} damaged, {len(unverified)} unverified"
        )
        for r in damaged:
            print(f"damaged: {r.label}")
            for problem in r.problems:
                print(f"    {problem}")
        if unverified:
            print(
                f"unverified: {len(unverified)} run(s) written before bridgesim recorded what runs write "
                f"(first: {unverified[0].label}); rerun them to make them checkable"
            )
        if found.incomplete:
            c, s, i = found.incomplete[0]
            print(
                f"incomplete: {len(found.incomplete)} run(s) with tables but no runs row (interrupted or failed; no "
                f"reader counts them; first: case {c} {s} realisation {i}); the study's command writes them again"
            )
        if damaged and not args.repair:
            print(f"repair: bridgesim check {args.dir} --repair   (or run the study's command again: it resumes)")
    if not found.damaged:
        return 0
    if not args.repair:
        return 1
    return _repair(args, found)


def _repair(args, found) -> int:
    """Run a folder's damaged runs again, from the scenario the folder records for their case."""
    from .config import Scenario
    from .studies.study import run_study

    recorded = {}
    for r in found.runs:
        if r.recorded is not None and r.case not in recorded:
            recorded[r.case] = r.recorded["scenario_json"]
    groups = {}
    for r in found.damaged:
        if r.case not in recorded:
            raise ScenarioError(
                f"{args.dir}: {r.label} is damaged and no intact run of case {r.case} records its scenario; run the "
                "study's command (bridgesim run SCENARIO.toml --out ...) again: it reruns damaged runs"
            )
        groups.setdefault((r.case, r.scenario), []).append(r.realisation)
    scenarios = {}
    for case, _ in groups:
        try:
            scenarios[case] = Scenario.model_validate_json(recorded[case])
        except ValueError as err:  # pydantic's ValidationError: a row of an older bridgesim
            raise ScenarioError(
                f"{args.dir}: the scenario recorded for case {case} does not validate in this bridgesim "
                f"({str(err).splitlines()[0]}); run the study's command again (bridgesim run SCENARIO.toml "
                "--out ...): it reruns damaged runs"
            ) from None
    t0 = time.perf_counter()
    total = 0
    for (case, name), reals in sorted(groups.items()):
        results = run_study(
            [scenarios[case]],
            [name],
            sorted(reals),
            args.dir,
            workers=args.workers,
            progress=not args.quiet,
            scheduler=args.scheduler,
        )
        total += len(results)
    print(f"repaired: {total} run(s) written again to {args.dir} in {time.perf_counter() - t0:.1f} s")
    return 0


def _study_of_studies_arguments(parser, out_default: str, out_help: str) -> None:
    """The flags of a command that runs several studies of the same cases into one folder
    and tabulates them (``attribute``, ``worst``)."""
    parser.add_argument("scenario_files", nargs="*", metavar="SCENARIO.toml", help="scenario files, one per case")
    parser.add_argument("--out", default=out_default, help=out_help)
    parser.add_argument("--realisations", help="e.g. 0-5 (default: 0..realisations-1 of each file)")
    parser.add_argument("--duration", type=float, help="recorded duration [s] (default: the file's duration_s)")
    parser.add_argument(
        "--deck-aero",
        choices=("quasi-steady", "unsteady"),
        help="the deck's aerodynamic model (aero.model; default: the file's): unsteady runs every run and "
        "step on flutter derivatives with lag states and the admittance of the file's [aero] keys",
    )
    parser.add_argument("--workers", type=_count(1, 256), default=1, help="parallel processes (1-256)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on Dask (as for `bridgesim run`)")
    parser.add_argument("--analyse-only", action="store_true", help="only tabulate what the folder holds")
    parser.add_argument("--csv", help="also write the whole table to this CSV file")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--format", choices=("table", "json"), default="table", help="output format")


def build_parser() -> argparse.ArgumentParser:
    fmt = {"formatter_class": _HelpFormatter}
    ap = argparse.ArgumentParser(prog="bridgesim", description="Suspension bridge under wind and traffic", **fmt)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("traffic", help="run SUMO traffic alone and print what crossed the deck", **fmt)
    tr.add_argument("scenario", nargs="?", help="scenario TOML (default: built-in defaults)")
    tr.add_argument("--duration", type=float, help="recorded duration [s] (default: the scenario's duration_s)")
    tr.add_argument("--wind", type=float, help="mean wind speed [m/s] (sets the speed limit; default: the scenario's)")
    tr.add_argument("--realisation", type=_count(0, 10**9), default=0, help="realisation index")
    tr.set_defaults(func=cmd_traffic)
    ru = sub.add_parser("run", help="run scenarios W, T, WT for realisations of scenario files; write Parquet", **fmt)
    ru.add_argument("scenario_files", nargs="+", metavar="SCENARIO.toml", help="scenario files")
    ru.add_argument("--scenario", help="comma-separated subset of W,T,WT (default: the file's list)")
    ru.add_argument("--realisations", help="e.g. 0-5 or 0,2 (default: 0..realisations-1 of the file)")
    ru.add_argument("--duration", type=float, help="recorded duration [s] (default: the file's duration_s)")
    ru.add_argument(
        "--deck-aero",
        choices=("quasi-steady", "unsteady"),
        help="the deck's aerodynamic model (aero.model; default: the file's): unsteady runs every run and "
        "step on flutter derivatives with lag states and the admittance of the file's [aero] keys",
    )
    ru.add_argument("--out", default="results", help="results folder (Hive-partitioned Parquet)")
    ru.add_argument("--workers", type=_count(1, 256), default=1, help="parallel processes, one SUMO each (1-256)")
    ru.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on Dask: 'local' (a cluster of --workers processes here), a scheduler address "
        "(tcp://host:8786) or a scheduler file (.json); --out may then be an fsspec URL (default: a process pool)",
    )
    ru.add_argument(
        "--until",
        metavar="QUANTITY",
        help="keep running realisations until the fractile of this envelopes extreme (h_max, alpha_min, ...) "
        "is known to --precision, or --max-realisations",
    )
    ru.add_argument("--precision", default="5%", help="with --until: band half-width, '5%%' or a number in the unit")
    ru.add_argument("--fractile", type=float, default=0.95, help="with --until: the fractile (0-1)")
    ru.add_argument("--confidence", type=float, default=0.90, help="with --until: the band's confidence (0-1)")
    ru.add_argument("--at", type=float, help="with --until: where along the deck [m] (default: midspan)")
    ru.add_argument("--target-scenario", default="WT", help="with --until: whose extremes, W, T or WT")
    ru.add_argument(
        "--max-realisations", type=_count(3, 10_000), default=200, help="with --until: cap per case (3-10000)"
    )
    ru.add_argument("--batch", type=_count(1, 1000), default=6, help="with --until: realisations a wave adds (1-1000)")
    ru.add_argument("--no-resume", action="store_true", help="rerun runs that are already complete")
    ru.add_argument("--quiet", action="store_true", help="no progress bars")
    ru.set_defaults(func=cmd_run)
    en = sub.add_parser("envelopes", help="W, T, W+T, WT envelope extremes of a results folder", **fmt)
    en.add_argument("dir", help="results folder written by `bridgesim run`")
    en.add_argument("--case", type=_count(0, 99), help="only this case (0-99; default: every case in the folder)")
    en.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    en.add_argument("--png", metavar="DIR", help="also write PNG figures to DIR (created)")
    en.set_defaults(func=cmd_envelopes)
    sp = sub.add_parser(
        "superposition",
        help="WT beside W+T in three definitions (synchronous, sum of envelopes, independent realisations)",
        **fmt,
    )
    sp.add_argument("dir", help="results folder with W, T and WT runs of the same realisations")
    sp.add_argument("--case", type=_count(0, 99), help="only this case (0-99; default: every case in the folder)")
    sp.add_argument("--location", choices=("midspan", "span", "all"), default="all", help="where")
    sp.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    sp.set_defaults(func=cmd_superposition)
    fl = sub.add_parser(
        "flutter",
        help="multi-mode flutter over mean wind: each branch's damping, the critical speed, with traffic on the deck",
        **fmt,
    )
    fl.add_argument("scenario", nargs="?", help="scenario TOML whose bridge and deck section to use")
    fl.add_argument("--wind", default="10:150:1", help="mean wind speeds LO:HI:STEP [m/s] (default 10:150:1)")
    fl.add_argument(
        "--traffic",
        default="empty",
        help="empty, jam, jam-eastbound, jam-westbound, or FOLDER@CASE,SCENARIO,REALISATION,T: a recorded run's "
        "vehicles at time T [s]",
    )
    fl.add_argument(
        "--derivatives",
        default="flat-plate",
        metavar="flat-plate|scaled-flat-plate|FILE.csv",
        help="the flutter derivatives: the flat plate's (default), the flat plate scaled to the section's static "
        "slopes with quasi-steady drag, or a measured set",
    )
    fl.add_argument("--png", metavar="FILE", help="also write the damping and frequency against wind")
    fl.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    fl.set_defaults(func=cmd_flutter)
    fa = sub.add_parser(
        "fatigue",
        help="fatigue damage of named details: D(WT) against D(W) + D(T), and a year from the site's climate",
        **fmt,
    )
    fa.add_argument("dir", help="results folder with W, T and WT runs of the same realisations")
    fa.add_argument(
        "--scenario", metavar="FILE", help="take the details, curves and climate from this scenario's [fatigue] section"
    )
    fa.add_argument("--no-cutoff", action="store_true", help="continue each curve's second slope below its cut-off")
    fa.add_argument(
        "--bands", action="store_true", help="the ratio at both ends of each assumed input's band (FATIGUE_BANDS)"
    )
    fa.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    fa.set_defaults(func=cmd_fatigue)
    wh = sub.add_parser(
        "wheels", help="lift-offs and dynamic load coefficients of the crossings in a results folder", **fmt
    )
    wh.add_argument("dir", help="results folder written by `bridgesim run`")
    wh.add_argument("--by", default="class", help="grouping: comma-separated case,scenario,class,road_class,speed_kmh")
    wh.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    wh.set_defaults(func=cmd_wheels)
    dl = sub.add_parser(
        "dlc", help="dynamic load coefficient of every class, speed and road class (linear model)", **fmt
    )
    dl.add_argument("scenario", nargs="?", help="scenario TOML whose vehicle models to use (default: built-in)")
    dl.add_argument("--speeds", default="50,80,110", help="speeds [km/h], comma-separated")
    dl.add_argument("--road-classes", default="ABC", help="ISO 8608 classes, e.g. ABC")
    dl.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    dl.set_defaults(func=cmd_dlc)
    cw = sub.add_parser(
        "crosswind", help="critical crosswind of every class and speed, against the speed-limit rule", **fmt
    )
    cw.add_argument(
        "scenario", nargs="?", help="scenario TOML whose vehicles and coefficients to use (default: built-in)"
    )
    cw.add_argument("--speeds", default="0,10,20,30,40,50,60,70,80,90,100,110", help="vehicle speeds [km/h]")
    cw.add_argument(
        "--road-surface", choices=("dry", "wet"), help="friction of the sliding check (default: the scenario's)"
    )
    cw.add_argument("--gust-factor", type=float, help="peak gust over mean wind (default: 1 + 3 I_u)")
    cw.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    cw.add_argument("--png", help="also write a figure of the critical-wind curves and the rule (.png)")
    cw.set_defaults(func=cmd_crosswind)
    sa = sub.add_parser("safety", help="safety and comfort statistics of the crossings in a results folder", **fmt)
    sa.add_argument("dir", help="results folder written by `bridgesim run`")
    sa.add_argument(
        "--by", default="case,class", help="grouping: comma-separated case,scenario,class,road_class,speed_kmh"
    )
    sa.add_argument("--scenario", choices=("T", "WT"), help="only these runs (default: every run with traffic)")
    sa.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    sa.set_defaults(func=cmd_safety)
    cp = sub.add_parser("compare", help="midspan envelopes of two results folders, paired by realisation", **fmt)
    cp.add_argument("base", help="results folder of the reference model")
    cp.add_argument("other", help="results folder of the other model (same cases and seeds)")
    cp.add_argument("--scenario", choices=("W", "T", "WT"), default="WT", help="scenario to compare")
    cp.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    cp.add_argument(
        "--statistics",
        action="store_true",
        help="RMS and extremes of h, p, alpha at midspan and over the span, each shift in standard errors "
        "across realisations (how a change of numerics is judged: docs/multirate.md)",
    )
    cp.set_defaults(func=cmd_compare)
    at = sub.add_parser(
        "attribute",
        help="WT - (W+T) split into what each mechanism adds (runs every step with the same seeds, then tabulates)",
        **fmt,
    )
    _study_of_studies_arguments(at, "results/attribution", "attribution folder (one results folder per step)")
    at.add_argument("--location", default="midspan", help="midspan, span (the deck's extreme) or all")
    at.set_defaults(func=cmd_attribute)
    bo = sub.add_parser(
        "bounds",
        help="WT / (W+T), every mechanism on, at both ends of each assumed input's band (parameters.ASSUMPTION_BANDS)",
        **fmt,
    )
    _study_of_studies_arguments(bo, "results/bounds", "bounds folder (a results folder per band end)")
    bo.add_argument("--bands", help="comma-separated bands (default: every band of parameters.ASSUMPTION_BANDS)")
    bo.add_argument(
        "--safety",
        action="store_true",
        help="the vehicle-safety tail counts over parameters.SAFETY_BANDS instead (T and WT at each end)",
    )
    bo.add_argument("--location", default="midspan", help="midspan, span or all")
    bo.set_defaults(func=cmd_bounds)
    wc = sub.add_parser(
        "worst",
        help="the governing combination of wind and traffic: every case under every traffic state, ranked",
        **fmt,
    )
    _study_of_studies_arguments(wc, "results/worst", "search folder (one results folder per traffic state)")
    wc.add_argument("--states", default="free,peak,incident,congested", help="traffic states, comma-separated")
    wc.set_defaults(func=cmd_worst)
    co = sub.add_parser(
        "coherence",
        help="spanwise co-coherence of the deck's forces in WT with and without traffic in the deck's wind",
        **fmt,
    )
    co.add_argument("scenario", help="scenario TOML (its WT run)")
    co.add_argument("--realisation", type=_count(0, 9999), default=0, help="realisation index (0-9999)")
    co.add_argument("--duration", type=float, help="recorded duration [s] (default: the file's duration_s)")
    co.add_argument("--scales", default="0,1,10", help="traffic_deck_aero_scale values, comma-separated (0-10)")
    co.add_argument("--separations", default="5,10,20,40,80", help="separations [m], comma-separated")
    co.add_argument("--band", default="0.05,0.5", help="frequency band [Hz], low,high")
    co.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    co.set_defaults(func=cmd_coherence)
    bu = sub.add_parser(
        "buffeting", help="mean and RMS of the deck's buffeting response in the frequency domain (seconds)", **fmt
    )
    bu.add_argument("scenario", nargs="?", help="scenario TOML whose bridge, turbulence and deck coefficients to use")
    bu.add_argument("--wind", default="15,20,25", help="mean wind speeds [m/s], comma-separated")
    bu.add_argument("--at", default="midspan", help="positions [m], comma-separated, or 'midspan'")
    bu.add_argument(
        "--grid-study", action="store_true", help="RMS at one --at as the wind-point spacing halves three times"
    )
    bu.add_argument(
        "--points", type=_count(2, 5000), help="wind points along the deck (2-5000; default: the scenario's n_points)"
    )
    bu.add_argument(
        "--self-excited",
        default="quasi-steady",
        metavar="quasi-steady|flat-plate|scaled-flat-plate|FILE.csv",
        help="the self-excited forces: quasi-steady (default), the flat plate's flutter derivatives, the flat plate "
        "scaled to the section's slopes with quasi-steady drag, or a measured set",
    )
    bu.add_argument(
        "--admittance", choices=("none", "liepmann"), default="none", help="the lift's and moment's admittance"
    )
    bu.add_argument(
        "--drag-admittance",
        choices=("none", "liepmann"),
        default="none",
        help="the drag's admittance (none: quasi-steady, the default; liepmann: the band's other end)",
    )
    bu.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    bu.set_defaults(func=cmd_buffeting)
    ex = sub.add_parser(
        "extremes", help="Gumbel fit of the per-realisation extremes, a fractile's band, runs needed", **fmt
    )
    ex.add_argument("dir", help="results folder written by `bridgesim run`")
    ex.add_argument("--quantity", default="h_max", help="envelopes extreme: h_min, h_max, p_min, p_max, alpha_min, ...")
    ex.add_argument("--scenario", choices=("W", "T", "WT"), default="WT", help="whose runs")
    ex.add_argument("--case", type=_count(0, 99), help="only this case (0-99)")
    ex.add_argument("--at", default="midspan", help="position [m], 'midspan' or 'all' (every envelope point)")
    ex.add_argument("--fractile", type=float, default=0.95, help="non-exceedance probability (0-1)")
    ex.add_argument("--confidence", type=float, default=0.90, help="two-sided confidence of the band (0-1)")
    ex.add_argument("--precision", default="5%", help="band half-width for n_needed: '5%%' or a number in the unit")
    ex.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    ex.set_defaults(func=cmd_extremes)
    ck = sub.add_parser(
        "check",
        help="check every complete run of a results folder against what it wrote; list and repair damaged runs",
        **fmt,
    )
    ck.add_argument("dir", help="results folder (or fsspec URL) written by `bridgesim run`")
    ck.add_argument("--sizes-only", action="store_true", help="compare file sizes only (no SHA-256; fast)")
    ck.add_argument(
        "--repair", action="store_true", help="run the damaged runs again, from the scenario the folder records"
    )
    ck.add_argument("--workers", type=_count(1, 256), default=1, help="with --repair: parallel processes (1-256)")
    ck.add_argument("--scheduler", metavar="ADDRESS", help="with --repair: run on Dask (as for `bridgesim run`)")
    ck.add_argument("--quiet", action="store_true", help="no progress bars")
    ck.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    ck.set_defaults(func=cmd_check)
    mo = sub.add_parser("modes", help="modal table of the bridge (default model or a modal file)", **fmt)
    mo.add_argument("--file", help="modal file (.parquet or .csv) instead of the default model")
    mo.add_argument("--renormalise", action="store_true", help="rescale imported modes to unit modal mass")
    mo.add_argument("--n-modes", type=_count(1, 200), default=P.N_MODES, help="modes of the default model (1-200)")
    mo.add_argument(
        "--structure",
        choices=("cable_dofs", "deflection_theory"),
        default=P.BRIDGE_STRUCTURE,
        help="structural model of the default bridge (cable_dofs: the cables' own motion; deflection_theory: "
        "the earlier model)",
    )
    mo.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    mo.add_argument("--save", help="write the model to this .parquet or .csv file (its folder must exist)")
    mo.add_argument("--png", help="write a PNG of the first mode shapes (its folder must exist)")
    mo.add_argument("--png-modes", type=_count(1, 200), default=8, help="how many modes the PNG shows (1-200)")
    mo.set_defaults(func=cmd_modes)
    return ap


def main(argv: list[str] | None = None) -> int:
    from .results.tables import ResultsFolderError, ResultsWriteError

    args = build_parser().parse_args(argv)
    try:
        status = args.func(args)
        sys.stdout.flush()  # a reader that stopped early (`| head`) shows here, not at exit
        return status
    except (ScenarioError, ModalModelError, DivergenceError, ResultsFolderError, CacheLocationError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1 if isinstance(err, ResultsWriteError) else 2
    except KeyboardInterrupt as err:  # SIGINT, or SIGTERM during a study (bridgesim.studies.study.StudyInterrupted)
        code = getattr(err, "exit_code", 130)
        where = getattr(err, "out_dir", None)
        if where is None:
            print("interrupted", file=sys.stderr)
        else:
            print(
                f"interrupted ({err.signal_name}): {err.complete} run(s) complete in {where}; the interrupted "
                "run(s) left nothing (run the same command again to resume)",
                file=sys.stderr,
            )
        return code
    except BrokenPipeError:  # output piped into `head`: end quietly, as 128 + SIGPIPE
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
