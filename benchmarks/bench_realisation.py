"""One coupled realisation against SUMO alone on the same demand and seed.

Measures, each in a fresh process (so peak memory is the run's own):

1. SUMO alone: the same TrafficSession (demand, seed, warm-up, lane-change model) stepped
   for run-up + duration, reading the deck window every step exactly as the coupled run does;
2. the coupled WT realisation (Case 3 by default): wall time, real-time factor, the time in
   each part (wind generation, road generation, traffic, vehicle sync, coupled solve with
   aerodynamics, output), peak memory;
3. the W realisation of the same seed (no vehicles): its solve time is the aerodynamic and
   bridge share of the coupled solve.

Prints ``ratio_to_sumo: X`` = coupled wall time / SUMO-alone wall time, both measured in
this invocation. The numba kernels are compiled (and cached) by a warm-up run first.

Usage::

    python benchmarks/bench_realisation.py [--scenario scenarios/case3.toml] [--duration 600]
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def child(mode: str, scenario: str, duration: float, out: str) -> dict:
    from bridgesim.config import load_scenario, realisation_seeds
    from bridgesim.study import plan, run_realisation
    from bridgesim.traffic import TrafficSession

    sc = load_scenario(scenario, overrides={"duration_s": duration})
    if mode == "sumo":
        pl = plan(sc, "WT", 0)
        seeds = realisation_seeds(sc.seed, 0).spawn(5)
        total = sc.solver.run_up_s + sc.duration_s
        t0 = time.perf_counter()
        session = TrafficSession.from_scenario(sc.model_copy(update={"duration_s": total}), pl.speed_limit_kmh, seeds[2],
                                               read_accel=False)  # exactly what the coupled run reads
        session.start()
        n = int(round(total / sc.traffic.dt_s))
        count = 0
        for _ in range(n):
            count += len(session.step())
        session.close()
        wall = time.perf_counter() - t0
        return {"wall_s": wall, "mean_vehicles_in_window": count / n}
    t0 = time.perf_counter()
    res = run_realisation(sc, mode, 0, out)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "timing": res["timing"], "n_vehicles": res["n_vehicles"], "U": res["U"],
            "iterations_max": res["iterations_max"]}


def spawn(mode, args, out):
    cmd = [sys.executable, __file__, "--child", mode, "--scenario", args.scenario, "--duration", str(args.duration),
           "--out", out]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{mode} run failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--out", default=None)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        res = child(args.child, args.scenario, args.duration, args.out)
        res["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps(res))
        return
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-") as tmp:
        spawn("WT", argparse.Namespace(scenario=args.scenario, duration=5.0), tmp + "/warm")  # compile + cache
        sumo = spawn("sumo", args, tmp + "/s")
        wt = spawn("WT", args, tmp + "/wt")
        w = spawn("W", args, tmp + "/w")
    sim = args.duration
    print(f"one realisation: {Path(args.scenario).name}, WT, {sim:.0f} s recorded (+ run-up), "
          f"U = {wt['U']:.2f} m/s, {wt['n_vehicles']} vehicles on the deck")
    print(f"  SUMO alone (same demand and seed, window read every step): {sumo['wall_s']:7.2f} s "
          f"({sumo['mean_vehicles_in_window']:.0f} vehicles in the window), peak {sumo['peak_rss_mb']:.0f} MB")
    print(f"  coupled WT:                                              {wt['wall_s']:7.2f} s, "
          f"real-time factor {sim / wt['wall_s']:.1f}, peak {wt['peak_rss_mb']:.0f} MB")
    total = sum(wt["timing"].values())
    print("  time per part of the coupled run:")
    for part, seconds in wt["timing"].items():
        print(f"    {part:8s} {seconds:7.2f} s  {100 * seconds / total:5.1f} %")
    print(f"  W alone (aerodynamics + bridge, no vehicles): solve {w['timing']['solve']:.2f} s, "
          f"wall {w['wall_s']:.2f} s, peak {w['peak_rss_mb']:.0f} MB")
    print(f"  largest fixed-point iteration count in a step: {wt['iterations_max']}")
    print(f"ratio_to_sumo: {wt['wall_s'] / sumo['wall_s']:.2f}")


if __name__ == "__main__":
    main()
