"""The attribution (every step of WT - (W+T) by mechanism) with one SUMO run per seed,
against every T and WT run stepping SUMO itself, the two taking turns in one invocation.

``run_attribution`` runs each step as a study; with ``share_traffic`` (the default) the
T and WT runs of a realisation are one task on one SUMO session, and the first step that
runs a realisation's traffic records its frames for the other steps to replay. Prints
both wall times, the speed-up, whether the two wrote the same numbers (every numeric
column of every step's tables), and the ``TARGET`` line of the full attribution (3 cases
x 6 realisations x 600 s, ``make attribution``) against 12 minutes on 2 workers, linearly
extrapolated when ``--realisations`` or ``--duration`` are smaller.

Usage::

    python benchmarks/bench_attribution.py [--workers 2] [--realisations 6] [--duration 600]
        [--repeat 1] [--shared-only]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from targets import study_size_arguments, target_line

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    study_size_arguments(ap)
    ap.add_argument("--repeat", type=int, default=1, help="turns of the two variants")
    ap.add_argument("--shared-only", action="store_true", help="time only the default (one SUMO run per seed)")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "tests"))
    from bridgesim.config import load_scenario
    from bridgesim.studies.attribution import run_attribution, steps
    from bridgesim.studies.study import run_study

    from reference_results import digests

    scenarios = [
        load_scenario(ROOT / "scenarios" / f"case{c}.toml", overrides={"duration_s": args.duration}) for c in (1, 2, 3)
    ]
    with tempfile.TemporaryDirectory() as tmp:  # compile the kernels first (cached per machine)
        smoke = load_scenario(ROOT / "scenarios" / "smoke.toml", overrides={"duration_s": 1.0})
        run_study([smoke], ["WT"], [0], tmp, progress=False)
    variants = {"shared": True} if args.shared_only else {"shared": True, "separate": False}
    walls: dict = {name: [] for name in variants}
    same = True
    for _ in range(args.repeat):
        seen = {}
        for name, share in variants.items():
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run_attribution(
                    scenarios,
                    tmp,
                    list(range(args.realisations)),
                    workers=args.workers,
                    progress=False,
                    share_traffic=share,
                )
                walls[name].append(time.perf_counter() - t0)
                seen[name] = {step.folder: digests(Path(tmp) / step.folder) for step in steps()}
        same = same and len({repr(d) for d in seen.values()}) == 1
    shared = min(walls["shared"])
    scale = (6 / args.realisations) * (600.0 / args.duration)
    what = f"3 cases x {args.realisations} realisations x {args.duration:.0f} s, {args.workers} workers"
    print(f"attribution ({what}), one SUMO run per seed: {shared:.1f} s ({shared / 60:.1f} min)")
    if not args.shared_only:
        separate = min(walls["separate"])
        turns = ", ".join(f"{b / a:.2f}x" for a, b in zip(walls["shared"], walls["separate"]))
        print(
            f"  every T and WT run stepping SUMO itself: {separate:.1f} s; speed-up {separate / shared:.2f}x "
            f"(turn by turn {turns}); the same numbers: {'yes' if same else 'NO'}"
        )
        print(f"RESULT attribution_shared_traffic_speedup {separate / shared:.2f}")
    if scale != 1.0:
        print(f"  linear extrapolation to the full attribution (6 x 600 s): {shared * scale / 60:.1f} min")
    print(f"RESULT attribution_wall_min {shared * scale / 60:.1f}")
    if args.workers == 2:
        print(target_line("attribution_min_2_workers", shared * scale / 60))


if __name__ == "__main__":
    main()
