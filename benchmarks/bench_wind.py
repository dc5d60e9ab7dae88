"""Wind-field generation cost: the closed-form AR(1) factor against the general Cholesky path.

u, v, w at N points along the deck, 600 s at 10 Hz (defaults: 135 points, the study's
deck discretisation). Prints the wall time of each path (best of --repeat), their ratio,
the largest difference between them (same random phases) and the scaling of the AR(1)
path with the number of points.

Usage::

    python benchmarks/bench_wind.py [--points 135] [--duration 600] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bridgesim import parameters as P
from bridgesim.bridge import turbulence as T


def timed(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=P.N_WIND_POINTS)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--dt", type=float, default=P.DT_WIND_S)
    ap.add_argument("--speed", type=float, default=22.5)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    x = np.linspace(0, P.DECK_LENGTH_M, args.points)

    def run(method, xs=x):
        return T.generate(xs, args.speed, args.duration, args.dt, np.random.default_rng(1), method=method)

    t_ar1, a = timed(lambda: run("ar1"), args.repeat)
    t_chol, b = timed(lambda: run("cholesky"), max(1, args.repeat - 2))
    diff = max(np.abs(a.component(c) - b.component(c)).max() for c in T.COMPONENTS)
    n_t = int(args.duration / args.dt)
    print(
        f"wind field: {args.points} points x 3 components x {n_t} samples "
        f"({args.duration:.0f} s at {1 / args.dt:.0f} Hz)"
    )
    print(f"  ar1 (closed-form Markov factor): {t_ar1:8.3f} s")
    print(f"  cholesky (general path):         {t_chol:8.3f} s")
    print(f"  ratio cholesky / ar1:            {t_chol / t_ar1:8.1f}")
    print(f"  max |ar1 - cholesky|:            {diff:.2e} m/s")
    print(f"RESULT wind_ar1_s {t_ar1:.3f}")
    print(f"RESULT wind_cholesky_over_ar1 {t_chol / t_ar1:.1f}")
    print("  ar1 scaling with points:")
    for n in (50, 135, 250, 500):
        t, _ = timed(lambda: run("ar1", np.linspace(0, P.DECK_LENGTH_M, n)), args.repeat)  # noqa: B023 (called here)
        print(f"    {n:4d} points: {t:7.3f} s  ({1e3 * t / n:.2f} ms per point)")


if __name__ == "__main__":
    main()
