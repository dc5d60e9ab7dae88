"""The default study with the deck's two aerodynamic steps, in one invocation: what the
multi-rate step (``solver.deck_aero_step = "multirate"``) does to the study's statistics and
to its time, against the substep step it replaced as the default.

Runs the three cases' W and WT runs (T has no wind: the step does not touch it) with each
scheme into a temporary folder (or ``--out``), the schemes taking turns, and prints:

- every RMS and extreme of h, p and alpha at midspan and over the span with its shift in
  standard errors across realisations (bridgesim.analysis.comparison.statistics_comparison,
  the criterion: within a quarter), the largest per field;
- the wall time of each scheme's study and their ratio.

This is how docs/multirate.md's table was made. The same table from two folders of your own:
``bridgesim compare BASE OTHER --statistics --scenario W``.

Usage::

    python benchmarks/compare_deck_step.py [--workers 2] [--realisations 6] [--duration 600]
        [--out DIR] [--csv FILE]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from targets import study_size_arguments

ROOT = Path(__file__).resolve().parent.parent
SCHEMES = ("substep", "multirate")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    study_size_arguments(ap)
    ap.add_argument("--out", help="keep the two results folders here (default: a temporary folder)")
    ap.add_argument("--csv", help="write the whole comparison table here")
    args = ap.parse_args()
    import pandas as pd

    from bridgesim.analysis.comparison import statistics_comparison
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    def scenarios(scheme: str):
        over = {"duration_s": args.duration, "solver": {"deck_aero_step": scheme}}
        return [load_scenario(ROOT / "scenarios" / f"case{c}.toml", overrides=over) for c in (1, 2, 3)]

    with tempfile.TemporaryDirectory(prefix="bridgesim-deck-step-") as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        # compile both schemes' kernels before timing (one kernel: the scheme is a bundle flag)
        run_study(
            [load_scenario(ROOT / "scenarios" / "smoke.toml", overrides={"duration_s": 1.0})],
            ["W"],
            [0],
            root / "warm-up",
            progress=False,
        )
        walls = {}
        for scheme in SCHEMES:
            t0 = time.perf_counter()
            run_study(
                scenarios(scheme),
                ["W", "WT"],
                list(range(args.realisations)),
                root / scheme,
                workers=args.workers,
                progress=False,
            )
            walls[scheme] = time.perf_counter() - t0
        tables = [statistics_comparison(root / "substep", root / "multirate", (name,)) for name in ("W", "WT")]
    table = pd.concat(tables, ignore_index=True)
    if args.csv:
        table.to_csv(args.csv, index=False)
    table["field"] = table["statistic"].str.split("_").str[0]
    table["abs_shift"] = table["shift_se"].abs()
    worst = table.loc[table.groupby(["field", "scenario"])["abs_shift"].idxmax()]
    print(
        f"default study, {args.realisations} x {args.duration:.0f} s, W and WT: multirate against substep "
        "(shift in standard errors across realisations; criterion |shift| <= 0.25)"
    )
    cols = ["scenario", "field", "case", "statistic", "base_mean", "other_mean", "base_se", "shift_se", "ratio"]
    print(worst[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    largest = float(table["abs_shift"].max())
    print(f"largest |shift| {largest:.3f} standard errors: {'within' if largest <= 0.25 else 'BEYOND'} a quarter")
    print(
        f"wall time: substep {walls['substep']:.0f} s, multirate {walls['multirate']:.0f} s "
        f"({walls['substep'] / walls['multirate']:.2f}x), {args.workers} workers"
    )
    print(f"RESULT deck_step_largest_shift_se {largest:.3f}")
    print(f"RESULT deck_step_study_speedup {walls['substep'] / walls['multirate']:.2f}")


if __name__ == "__main__":
    main()
