"""The default study on this machine: 3 cases x W, T, WT x realisations x duration.

Runs `run_study` on a process pool (one SUMO per worker) into a temporary folder and
prints the wall time, the number of runs and the per-run wall times by scenario. With
``--realisations`` or ``--duration`` smaller than the study's (6 x 600 s) it also prints
the linear extrapolation to the full study, labelled as such. Every new mechanism is on
(``--mechanisms all``, the performance targets' condition); the ``TARGET`` line is the
full study's time against 3.5 minutes on a 2-core machine.

The T and WT runs of a realisation share one SUMO session (``run_study(share_traffic=True)``,
the default). ``--separate`` also runs the study with a session per run, the two variants
taking turns (``--repeat`` turns), and prints the shared variant's speed-up over it and
whether the two wrote the same numbers.

Usage::

    python benchmarks/bench_study.py [--workers 2] [--realisations 6] [--duration 600]
        [--mechanisms all|scenario] [--separate] [--repeat 1]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from targets import every_mechanism, study_size_arguments, target_line

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    study_size_arguments(ap)
    ap.add_argument("--mechanisms", choices=("all", "scenario"), default="all")
    ap.add_argument("--separate", action="store_true", help="also run with a SUMO session per run, in turns")
    ap.add_argument("--repeat", type=int, default=1, help="turns of the variants (with --separate)")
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
    variants = {"shared": True, "separate": False} if args.separate else {"shared": True}
    walls: dict = {name: [] for name in variants}
    same = True
    for _ in range(args.repeat if args.separate else 1):
        digests = {}
        for name, share in variants.items():
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                results = run_study(
                    scenarios,
                    ["W", "T", "WT"],
                    list(range(args.realisations)),
                    tmp,
                    workers=args.workers,
                    progress=False,
                    share_traffic=share,
                )
                walls[name].append(time.perf_counter() - t0)
                if share:
                    shared_results = results
                if args.separate:
                    digests[name] = _digests(tmp)
        same = same and len({repr(d) for d in digests.values()}) <= 1
    if args.separate:
        shared, separate = min(walls["shared"]), min(walls["separate"])
        turns = ", ".join(f"{b / a:.2f}x" for a, b in zip(walls["shared"], walls["separate"]))
        print(
            f"one SUMO session for T and WT: {shared:.1f} s against {separate:.1f} s with a session per run "
            f"(best of {args.repeat}): {separate / shared:.2f}x (turn by turn {turns}); "
            f"the same numbers: {'yes' if same else 'NO'}"
        )
        print(f"RESULT study_shared_traffic_speedup {separate / shared:.2f}")
    wall = min(walls["shared"])
    print(
        f"study: {len(shared_results)} runs (3 cases x W,T,WT x {args.realisations} realisations "
        f"x {args.duration:.0f} s), "
        f"{args.workers} workers, {'every new mechanism on' if args.mechanisms == 'all' else 'as the scenarios say'}: "
        f"{wall:.1f} s wall ({wall / 60:.1f} min)"
    )
    for scen in ("W", "T", "WT"):  # the T and WT of a realisation share their wall time
        run_walls = [r.wall_s for r in shared_results if r.scenario == scen]
        print(
            f"  {scen:>2}: median run {statistics.median(run_walls):6.1f} s "
            f"(min {min(run_walls):.1f}, max {max(run_walls):.1f})"
        )
    scale = (6 / args.realisations) * (600.0 / args.duration)
    if scale != 1.0:
        print(f"  linear extrapolation to the full study (6 x 600 s): {wall * scale / 60:.1f} min")
    print(f"RESULT study_wall_min {wall * scale / 60:.1f}")
    if args.workers == 2:
        print(target_line("default_study_min_2_workers", wall * scale / 60))


def _digests(out) -> dict:
    """Every numeric column's digest (tests/reference_results.py), to compare variants."""
    import sys

    sys.path.insert(0, str(ROOT / "tests"))
    from reference_results import digests

    return digests(out)


if __name__ == "__main__":
    main()
