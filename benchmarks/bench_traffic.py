"""SUMO alone: the floor every coupled run is measured against.

Runs 600 s of traffic (after the warm-up) at the study demand and prints wall time, steps
per second and mean vehicles in the deck window. With ``--access`` it also compares
libsumo access patterns on the same demand and seed, each in a fresh process:

* ``step``: simulationStep only (no reading),
* ``getters``: edge.getLastStepVehicleIDs + plain vehicle getters (what bridgesim uses),
* ``subscriptions``: variable subscriptions for the same quantities.

Usage::

    python benchmarks/bench_traffic.py [--duration 600] [--limit 70] [--volume 56000] [--access]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np


def run_once(mode: str, duration: float, limit_kmh: float, volume: float, seed: int) -> dict:
    from bridgesim.config import TrafficConfig
    from bridgesim.traffic.sumo import BRIDGE_EDGES, TrafficSession

    cfg = TrafficConfig(daily_volume=volume)
    session = TrafficSession(cfg, limit_kmh, duration, seed, np.random.default_rng(seed))
    session.start()
    sumo = session.sumo
    n_steps = int(round(duration / cfg.dt_s))
    counts = 0
    t0 = time.perf_counter()
    if mode == "getters":
        for _ in range(n_steps):
            counts += len(session.step())
    elif mode == "step":
        for _ in range(n_steps):
            sumo.simulationStep()
            counts += sum(sumo.edge.getLastStepVehicleNumber(e) for e in BRIDGE_EDGES)
    elif mode == "subscriptions":
        tc = sumo.constants

        wanted = [tc.VAR_POSITION, tc.VAR_SPEED, tc.VAR_ACCELERATION, tc.VAR_LANE_INDEX]
        subscribed: set[str] = set()
        for vid in sumo.vehicle.getIDList():  # those inserted during the warm-up
            sumo.vehicle.subscribe(vid, wanted)
            subscribed.add(vid)
        for _ in range(n_steps):
            sumo.simulationStep()
            for vid in sumo.simulation.getDepartedIDList():
                sumo.vehicle.subscribe(vid, wanted)
                subscribed.add(vid)
            results = sumo.vehicle.getAllSubscriptionResults()
            ids = sumo.edge.getLastStepVehicleIDs(BRIDGE_EDGES[0]) + sumo.edge.getLastStepVehicleIDs(BRIDGE_EDGES[1])
            rows = [results[i] for i in ids if i in results]
            counts += len(rows)  # (the window filter on x, as in getters, is not applied here)
    else:
        raise ValueError(mode)
    wall = time.perf_counter() - t0
    session.close()
    return {
        "mode": mode,
        "wall_s": wall,
        "steps_per_s": n_steps / wall,
        "mean_vehicles_in_window": counts / n_steps,
        "warmup_s": cfg.warmup_s,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--limit", type=float, default=70.0, help="speed limit [km/h]")
    ap.add_argument("--volume", type=float, default=56_000.0, help="daily volume [veh/day]")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--access", action="store_true", help="compare access patterns")
    ap.add_argument("--mode", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.mode:
        print(json.dumps(run_once(args.mode, args.duration, args.limit, args.volume, args.seed)))
        return
    modes = ["getters"] + (["step", "subscriptions"] if args.access else [])
    print(f"SUMO alone: {args.duration:.0f} s at {args.volume:.0f} veh/day, {args.limit:.0f} km/h, seed {args.seed}")
    print(f"{'access':>14} {'wall_s':>8} {'steps/s':>9} {'veh in window':>14}")
    for mode in modes:
        out = subprocess.run(
            [
                sys.executable,
                __file__,
                "--mode",
                mode,
                "--duration",
                str(args.duration),
                "--limit",
                str(args.limit),
                "--volume",
                str(args.volume),
                "--seed",
                str(args.seed),
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{r['mode']:>14} {r['wall_s']:8.2f} {r['steps_per_s']:9.0f} {r['mean_vehicles_in_window']:14.1f}")
        print(f"RESULT traffic_{r['mode']}_wall_s {r['wall_s']:.2f}")


if __name__ == "__main__":
    main()
