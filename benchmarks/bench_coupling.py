"""The staggered coupling's saving on the coupled step, in alternating pairs.

SUMO runs once (Case 3's demand and seed, warm-up, run-up + duration) and its frames are
kept; then WT with every mechanism on is replayed through the realisation's own steps
``--pairs`` times with each coupling (``solver.coupling``, docs/staggered.md), the two
back to back and their order alternating from pair to pair, and each pair's ratio of the
iterated step's time to the staggered one's is printed, then their median and quartiles.
The median of many short pairs is what resolves a saving of a few per cent on a machine
whose speed drifts by a third within minutes: three turns of ``bench_solver.py``'s
variants of the other coupling read 1.32x in one invocation and 1.01x in another.

Usage::

    python benchmarks/bench_coupling.py [--pairs 12] [--duration 30]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench_solver import load_frames, record, replay_once, us_per_step
from targets import every_mechanism

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--duration", type=float, default=30.0, help="recorded seconds (plus the run-up)")
    args = ap.parse_args()
    import numpy as np

    from bridgesim.config import load_scenario

    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-coupling-") as tmp:
        path = Path(tmp) / "frames.npz"
        record(args.scenario, args.duration, path)
        frames, n_ids = load_frames(path)
    scenario = load_scenario(args.scenario, overrides={"duration_s": args.duration, "mechanisms": every_mechanism()})
    schemes = {  # each named, whichever is the default
        coupling: scenario.model_copy(update={"solver": scenario.solver.model_copy(update={"coupling": coupling})})
        for coupling in ("iterated", "staggered")
    }
    for scenario in schemes.values():  # the kernel is loaded or compiled on a short run first
        replay_once(scenario.model_copy(update={"duration_s": 2.0}), "WT", frames, n_ids)
    ratios = []
    for k in range(args.pairs):
        order = list(schemes) if k % 2 == 0 else list(reversed(schemes))
        us = {}
        for name in order:
            totals, run = replay_once(schemes[name], "WT", frames, n_ids)
            us[name] = us_per_step(totals, run)
            del run  # (a run holds its wind record)
        ratios.append(us["iterated"] / us["staggered"])
        print(f"pair {k + 1}: iterated {us['iterated']:.1f} us, staggered {us['staggered']:.1f} us, {ratios[-1]:.3f}x")
    r = np.array(ratios)
    q1, median, q3 = np.percentile(r, [25, 50, 75])
    print(
        f"WT, every mechanism on, {args.duration:.0f} s of {Path(args.scenario).name}: the staggered coupling "
        f"{median:.3f}x the iterated one's speed (median of {r.size} pairs; quartiles {q1:.3f}-{q3:.3f}, "
        f"range {r.min():.3f}-{r.max():.3f})"
    )
    print(f"RESULT coupling_staggered_speedup {median:.3f}")


if __name__ == "__main__":
    main()
