"""How the cost of a coupled realisation grows with traffic, modes, wind points and duration.

Each point is one WT realisation (Case 3 by default, realisation 0) in a fresh process,
short by default (60 s recorded + 10 s run-up) so that the sweep takes minutes. Prints, per
point: wall time, the solver's time per simulated second, the SUMO part, vehicles that
crossed the deck, vehicles present in the dynamic model (mean over the steps: what the
solver's cost follows; at high volume traffic slows and more are present per crossing)
and peak memory (``ru_maxrss``). Memory must stay flat with duration,
cost should grow linearly with vehicles and duration.

The ``memory`` sweep runs W realisations of 600, 1800 and 3600 s with the turbulence
record generated whole (the default: it is what grows with duration; traffic, vehicles
and tables stream), ``memory_segmented`` the same with the record generated in 600 s
segments (``turbulence.segment_s = 600``, bridgesim.bridge.turbulence.SegmentedWind). Every new
mechanism is on (``--mechanisms all``, the performance targets' condition). ``TARGET``
lines: the solver's cost per vehicle flat from 20 to 200 vehicles present (the best
straight line within 10 %), peak memory from 600 to 3600 s within 5 % ("flat": the
target's word, this benchmark's number) with segments (the whole record's growth is
printed beside it). ``--repeat N`` runs every point N times, the points taking turns, and
the fastest solver of each point counts: one run a point could not settle a 10 % line on a
machine whose speed wanders by more between runs.

The per-vehicle target's line comes from ``volume_replayed`` (the default's first sweep):
SUMO records the deck window's frames at each volume once, then one process replays each
recording through the solver alone (bench_solver's method: no SUMO, no output beside it),
the volumes taking turns ``--replays`` times, the fastest of each counting. The ``volume``
sweep (whole realisations, SUMO beside the solver) prints its line too, without the target:
with SUMO in its own thread a realisation's solve time holds the wait for the interpreter
lock that libsumo keeps through each step, so it follows SUMO as much as the solver.

Usage::

    python benchmarks/bench_scaling.py [--sweep volume_replayed,volume,modes,points,duration,memory,memory_segmented]
        [--duration 60] [--repeat 1] [--replays 3] [--mechanisms all|scenario]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from targets import every_mechanism, target_line

ROOT = Path(__file__).resolve().parent.parent
#: 14,000-120,000 vehicles a day: about 20-200 present, the per-vehicle target's range
VOLUMES = [14_000, 28_000, 56_000, 84_000, 120_000]
VOLUME_KEY = "traffic.daily_volume"
#: sweep -> (scenario key, values, realisation, further overrides); a duration_s sweep sets
#: the duration itself; ``volume_replayed`` is :func:`replayed_volumes` (not a run a point)
SWEEPS = {
    "volume": (VOLUME_KEY, VOLUMES, "WT", {}),
    "modes": ("bridge.n_modes", [10, 30, 60], "WT", {}),
    "points": ("turbulence.n_points", [50, 135, 250, 500], "WT", {}),
    "duration": ("duration_s", [60.0, 120.0, 240.0, 480.0], "WT", {}),
    "memory": ("duration_s", [600.0, 1800.0, 3600.0], "W", {}),
    "memory_segmented": ("duration_s", [600.0, 1800.0, 3600.0], "W", {"turbulence": {"segment_s": 600.0}}),
}


def overrides_for(key: str, value, duration: float, mechanisms: str, extra: dict) -> dict:
    """The scenario overrides of one point: ``key`` (dotted) set to ``value``, a 10 s run-up."""
    from bridgesim.config import merge

    override: dict = merge({"duration_s": duration, "solver": {"run_up_s": 10.0}}, extra)
    if mechanisms == "all":
        override["mechanisms"] = every_mechanism()
    node = override
    parts = key.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return override


def child(key: str, value, duration: float, scenario: str, mode: str, mechanisms: str, extra: dict) -> dict:
    from bridgesim.config import load_scenario
    from bridgesim.studies.realisation import run_realisation

    sc = load_scenario(scenario, overrides=overrides_for(key, value, duration, mechanisms, extra))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_realisation(sc, mode, 0, tmp)
        wall = time.perf_counter() - t0
    sim = sc.duration_s + sc.solver.run_up_s
    return {
        "wall_s": wall,
        "solve_per_sim_s": res.timing["solve"] / sim,
        "traffic_s": res.timing["traffic"],
        "n_vehicles": res.n_vehicles,
        "mean_vehicles": res.mean_vehicles_in_model,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def record_volume(value: int, duration: float, scenario: str, mechanisms: str, path: str) -> None:
    """(child) SUMO's frames of the deck window at one daily volume, stored for the replays."""
    from bench_solver import record

    record(scenario, duration, Path(path), overrides_for(VOLUME_KEY, value, duration, mechanisms, {}))


def replay_volumes(paths: dict, duration: float, scenario: str, mechanisms: str, repeat: int) -> dict:
    """(child) Each volume's recorded frames through the solver alone (bench_solver's method:
    nothing else in the process), the volumes taking turns ``repeat`` times; per volume the
    fastest turn's solver seconds per simulated second and the mean vehicles present."""
    from bench_solver import load_frames, replay_once

    from bridgesim.config import load_scenario

    loaded = {}
    for value, path in paths.items():
        override = overrides_for(VOLUME_KEY, int(value), duration, mechanisms, {})
        sc = load_scenario(scenario, overrides=override)
        loaded[value] = (sc, *load_frames(path))

    first = next(iter(loaded.values()))
    replay_once(first[0].model_copy(update={"duration_s": 2.0}), "WT", *first[1:])  # the kernels load from the cache
    out = {value: {"turns": []} for value in loaded}
    for _ in range(repeat):
        for value, (sc, frames, n_ids) in loaded.items():
            totals, _run = replay_once(sc, "WT", frames, n_ids)
            out[value]["turns"].append(totals.solve_s / (sc.duration_s + sc.solver.run_up_s))
            out[value]["mean_vehicles"] = totals.vehicle_steps / totals.steps
    for r in out.values():
        r["solve_per_sim_s"] = min(r["turns"])
    return out


def replayed_volumes(args) -> list:
    """The volume sweep on recorded traffic: SUMO records each volume once (a child each),
    then one child replays them all in turns; rows as the sweeps' (value, figures)."""
    common = ["--duration", str(args.duration), "--scenario", args.scenario, "--mechanisms", args.mechanisms]
    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-scaling-") as tmp:
        paths = {}
        for v in VOLUMES:
            paths[v] = str(Path(tmp) / f"frames-{v}.npz")
            cmd = [sys.executable, __file__, "--record-volume", str(v), paths[v]] + common
            out = subprocess.run(cmd, capture_output=True, text=True)
            if out.returncode != 0:
                raise SystemExit(f"recording {v} veh/day failed:\n{out.stderr[-3000:]}")
        cmd = [sys.executable, __file__, "--replay-volumes", json.dumps(paths), "--replays", str(args.replays)] + common
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            raise SystemExit(f"replays failed:\n{out.stderr[-3000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    rows = []
    for v in VOLUMES:
        r = res[str(v)]
        turns = " ".join(f"{c:.4f}" for c in r["turns"])
        print(
            f"{'daily_volume (replay)':>22} {v!s:>8} {'':>7} {r['solve_per_sim_s']:11.4f} {'':>7} {'':>8} "
            f"{r['mean_vehicles']:8.1f} {'':>8}  (turns {turns})"
        )
        rows.append((v, r))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", default="volume_replayed,modes,points,duration,memory,memory_segmented")
    ap.add_argument("--mechanisms", choices=("all", "scenario"), default="all")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each point, in turns; the fastest solver counts")
    ap.add_argument("--replays", type=int, default=3, help="replays of each volume (volume_replayed), in turns")
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--record-volume", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--replay-volumes", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--mode", default="WT", help=argparse.SUPPRESS)
    ap.add_argument("--extra", default="{}", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.record_volume:
        record_volume(int(args.record_volume[0]), args.duration, args.scenario, args.mechanisms, args.record_volume[1])
        return
    if args.replay_volumes:
        paths = json.loads(args.replay_volumes)
        print(json.dumps(replay_volumes(paths, args.duration, args.scenario, args.mechanisms, args.replays)))
        return
    if args.child:
        key, value = args.child[0], json.loads(args.child[1])
        extra = json.loads(args.extra)
        print(json.dumps(child(key, value, args.duration, args.scenario, args.mode, args.mechanisms, extra)))
        return
    print(
        f"scaling of one WT realisation ({Path(args.scenario).name}, {args.duration:.0f} s + 10 s run-up each; "
        + ("every new mechanism on)" if args.mechanisms == "all" else "the scenario's mechanisms)")
    )
    print(
        f"{'parameter':>22} {'value':>8} {'wall_s':>7} {'solve/sim-s':>11} {'sumo_s':>7} {'crossed':>8} "
        f"{'in model':>8} {'peak_MB':>8}"
    )
    rows = {}
    # compile (or load) the kernels once, so that no point pays for it
    subprocess.run(
        [sys.executable, __file__, "--child", "duration_s", "2.0", "--duration", "2.0", "--scenario", args.scenario]
        + ["--mechanisms", args.mechanisms],
        capture_output=True,
        text=True,
        check=True,
    )
    for name in args.sweep.split(","):
        if name == "volume_replayed":
            rows[name] = replayed_volumes(args)
            continue
        key, values, mode, extra = SWEEPS[name]
        best = {}
        # the points take turns (one run each a turn) and the fastest solver of each counts:
        # a slow spell of the machine then falls on every point alike
        for turn in range(args.repeat):
            for v in values:
                dur = float(v) if key == "duration_s" else args.duration
                out = subprocess.run(
                    [
                        sys.executable,
                        __file__,
                        "--child",
                        key,
                        json.dumps(v),
                        "--mode",
                        mode,
                        "--duration",
                        str(dur),
                        "--scenario",
                        args.scenario,
                        "--mechanisms",
                        args.mechanisms,
                        "--extra",
                        json.dumps(extra),
                    ],
                    capture_output=True,
                    text=True,
                )
                if out.returncode != 0:
                    print(f"{key:>22} {v!s:>8} failed: {out.stderr.strip().splitlines()[-1]}")
                    continue
                r = json.loads(out.stdout.strip().splitlines()[-1])
                print(
                    f"{key:>22} {v!s:>8} {r['wall_s']:7.1f} {r['solve_per_sim_s']:11.4f} {r['traffic_s']:7.1f} "
                    f"{r['n_vehicles']:8d} {r['mean_vehicles']:8.1f} {r['peak_mb']:8.0f}"
                    + (f"  (turn {turn + 1})" if args.repeat > 1 else "")
                )
                if v not in best or r["solve_per_sim_s"] < best[v]["solve_per_sim_s"]:
                    best[v] = r
        rows[name] = [(v, best[v]) for v in values if v in best]
    summarise(rows)


def summarise(rows: dict) -> None:
    """Linearity in vehicles (least-squares fit of solver cost against vehicles, and its
    worst relative residual) and memory growth with duration."""
    import numpy as np

    for name, how in (("volume", "realisations, SUMO beside"), ("volume_replayed", "replays of recorded traffic")):
        if len(rows.get(name, [])) < 3:
            continue
        n = np.array([r["mean_vehicles"] for _, r in rows[name]], dtype=float)  # present, not crossed
        c = np.array([r["solve_per_sim_s"] for _, r in rows[name]])
        slope, intercept = np.polyfit(n, c, 1)
        worst = np.max(np.abs(np.polyval((slope, intercept), n) - c) / c)
        print(
            f"  solver cost against vehicles in the model (mean present; {how}): {1e3 * intercept:.2f} ms + "
            f"{1e6 * slope:.1f} us x vehicles per simulated second; worst deviation from the line {100 * worst:.1f} %"
        )
        print(f"  vehicles present over the sweep: {n.min():.0f}-{n.max():.0f} (the target's range: 20-200)")
        if name == "volume_replayed":  # the solver alone: what the target is about
            print(f"RESULT scaling_linear_in_vehicles_worst_deviation_pct {100 * worst:.1f}")
            print(target_line("per_vehicle_cost_line_deviation_pct", 100 * worst))
    if len(rows.get("duration", [])) >= 2:
        d = np.array([v for v, _ in rows["duration"]], dtype=float)
        m = np.array([r["peak_mb"] for _, r in rows["duration"]])
        c = np.array([r["solve_per_sim_s"] for _, r in rows["duration"]])
        growth = np.polyfit(d, m, 1)[0] * 100
        print(
            f"  peak memory grows {growth:.1f} MB per 100 s of duration ({m[0]:.0f} -> {m[-1]:.0f} MB over "
            f"{d[0]:.0f} -> {d[-1]:.0f} s); solver cost per simulated second {c.min():.4f}-{c.max():.4f} s"
        )
        print(f"RESULT scaling_memory_mb_per_100s {growth:.1f}")
    for name, how in (("memory", "record whole"), ("memory_segmented", "record in 600 s segments")):
        if len(rows.get(name, [])) < 2:
            continue
        d = np.array([v for v, _ in rows[name]], dtype=float)
        m = np.array([r["peak_mb"] for _, r in rows[name]])
        pct = 100.0 * (m[-1] - m[0]) / m[0]
        print(
            f"  W realisation peak memory, turbulence {how}: {m[0]:.0f} MB at {d[0]:.0f} s -> {m[-1]:.0f} MB at "
            f"{d[-1]:.0f} s ({pct:+.1f} %)"
        )
        if name == "memory_segmented":
            print(target_line("memory_growth_600_to_3600_s_pct", pct))


if __name__ == "__main__":
    main()
