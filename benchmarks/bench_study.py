"""The default study on this machine: 3 cases x W, T, WT x realisations x duration.

Runs `run_study` on a process pool (one SUMO per worker) into a temporary folder and
prints the wall time, the number of runs and the per-run wall times by scenario. With
``--realisations`` or ``--duration`` smaller than the study's (6 x 600 s) it also prints
the linear extrapolation to the full study, labelled as such. Every new mechanism is on
(``--mechanisms all``, the performance targets' condition); the ``TARGET`` line is the
full study's time against 3.5 minutes on a 2-core machine.

Usage::

    python benchmarks/bench_study.py [--workers 2] [--realisations 6] [--duration 600]
        [--mechanisms all|scenario]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from targets import every_mechanism, target_line

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--realisations", type=int, default=6)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--mechanisms", choices=("all", "scenario"), default="all")
    args = ap.parse_args()
    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    overrides: dict = {"duration_s": args.duration}
    if args.mechanisms == "all":
        overrides["mechanisms"] = every_mechanism()
    scenarios = [load_scenario(ROOT / "scenarios" / f"case{c}.toml", overrides=overrides) for c in (1, 2, 3)]
    # compile the kernels once before timing (cached per machine)
    with tempfile.TemporaryDirectory() as tmp:
        run_study(
            [load_scenario(ROOT / "scenarios" / "smoke.toml", overrides={"duration_s": 1.0})],
            ["WT"],
            [0],
            tmp,
            progress=False,
        )
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        results = run_study(
            scenarios, ["W", "T", "WT"], list(range(args.realisations)), tmp, workers=args.workers, progress=False
        )
        wall = time.perf_counter() - t0
    print(
        f"study: {len(results)} runs (3 cases x W,T,WT x {args.realisations} realisations x {args.duration:.0f} s), "
        f"{args.workers} workers, {'every new mechanism on' if args.mechanisms == 'all' else 'as the scenarios say'}: "
        f"{wall:.1f} s wall ({wall / 60:.1f} min)"
    )
    for scen in ("W", "T", "WT"):
        walls = [r.wall_s for r in results if r.scenario == scen]
        print(f"  {scen:>2}: median run {statistics.median(walls):6.1f} s (min {min(walls):.1f}, max {max(walls):.1f})")
    scale = (6 / args.realisations) * (600.0 / args.duration)
    if scale != 1.0:
        print(f"  linear extrapolation to the full study (6 x 600 s): {wall * scale / 60:.1f} min")
    print(f"RESULT study_wall_min {wall * scale / 60:.1f}")
    if args.workers == 2:
        print(target_line("default_study_min_2_workers", wall * scale / 60))


if __name__ == "__main__":
    main()
