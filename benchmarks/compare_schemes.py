"""The default study with two values of a numerical switch, in one invocation: what the
faster scheme does to the study's statistics and to its time, against the scheme before.

``--switch deck_aero_step`` (the default): the multi-rate deck step against the substep
step it replaced as the default (docs/multirate.md); ``--switch coupling``: the staggered
coupling of the deck and the vehicles (one pass a step) against the iterated fixed point
(docs/staggered.md). Runs the three cases' runs the switch touches (W and WT for the deck
step, which T has no wind for; W, T and WT for the coupling) with each value into a
temporary folder (or ``--out``), the two taking turns, and prints:

- every RMS and extreme of h, p and alpha at midspan and over the span with its shift in
  standard errors across realisations (bridgesim.analysis.comparison.statistics_comparison,
  the criterion: within a quarter), the largest per field;
- the wall time of each value's study and their ratio.

The same table from two folders of your own:
``bridgesim compare BASE OTHER --statistics --scenario W``.

Usage::

    python benchmarks/compare_schemes.py [--switch deck_aero_step|coupling] [--workers 2]
        [--realisations 6] [--duration 600] [--out DIR] [--csv FILE]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from targets import every_mechanism, study_size_arguments

ROOT = Path(__file__).resolve().parent.parent
#: each switch of [solver]: (the value before, the faster value), the scenarios it touches
SWITCHES = {
    "deck_aero_step": (("substep", "multirate"), ("W", "WT")),
    "coupling": (("iterated", "staggered"), ("W", "T", "WT")),
}
#: the other switches held at the values each comparison was made with (docs/multirate.md:
#: the deck step was compared with the iterated coupling, the default then)
HELD = {"deck_aero_step": {"coupling": "iterated"}, "coupling": {}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--switch", choices=sorted(SWITCHES), default="deck_aero_step")
    ap.add_argument(
        "--mechanisms",
        choices=("scenario", "all"),
        default="scenario",
        help="the scenario's own mechanism switches (default) or every mechanism on",
    )
    study_size_arguments(ap)
    ap.add_argument("--out", help="keep the two results folders here (default: a temporary folder)")
    ap.add_argument("--csv", help="write the whole comparison table here")
    args = ap.parse_args()
    import pandas as pd

    from bridgesim.analysis.comparison import statistics_comparison
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    (base, faster), runs = SWITCHES[args.switch]

    def scenarios(value: str):
        over = {"duration_s": args.duration, "solver": {**HELD[args.switch], args.switch: value}}
        if args.mechanisms == "all":
            over["mechanisms"] = every_mechanism()
        return [load_scenario(ROOT / "scenarios" / f"case{c}.toml", overrides=over) for c in (1, 2, 3)]

    with tempfile.TemporaryDirectory(prefix="bridgesim-schemes-") as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        # compile the kernel before timing (one kernel: either value is a bundle flag)
        run_study(
            [load_scenario(ROOT / "scenarios" / "smoke.toml", overrides={"duration_s": 1.0})],
            ["WT"],
            [0],
            root / "warm-up",
            progress=False,
        )
        walls = {}
        for value in (base, faster):
            t0 = time.perf_counter()
            run_study(
                scenarios(value),
                list(runs),
                list(range(args.realisations)),
                root / value,
                workers=args.workers,
                progress=False,
            )
            walls[value] = time.perf_counter() - t0
        tables = [statistics_comparison(root / base, root / faster, (name,)) for name in runs]
    table = pd.concat(tables, ignore_index=True)
    if args.csv:
        table.to_csv(args.csv, index=False)
    table["field"] = table["statistic"].str.split("_").str[0]
    table["abs_shift"] = table["shift_se"].abs()
    # a field that does not move in a scenario (T's lateral motion: no wind) has no shift
    moving = table.dropna(subset=["abs_shift"])
    worst = moving.loc[moving.groupby(["field", "scenario"])["abs_shift"].idxmax()]
    print(
        f"default study, {args.realisations} x {args.duration:.0f} s, {', '.join(runs)}: solver.{args.switch} "
        f"{faster} against {base} (shift in standard errors across realisations; criterion |shift| <= 0.25)"
    )
    cols = ["scenario", "field", "case", "statistic", "base_mean", "other_mean", "base_se", "shift_se", "ratio"]
    print(worst[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    largest = float(table["abs_shift"].max())
    print(f"largest |shift| {largest:.3f} standard errors: {'within' if largest <= 0.25 else 'BEYOND'} a quarter")
    print(
        f"wall time: {base} {walls[base]:.0f} s, {faster} {walls[faster]:.0f} s "
        f"({walls[base] / walls[faster]:.2f}x), {args.workers} workers"
    )
    print(f"RESULT {args.switch}_largest_shift_se {largest:.3f}")
    print(f"RESULT {args.switch}_study_speedup {walls[base] / walls[faster]:.2f}")


if __name__ == "__main__":
    main()
