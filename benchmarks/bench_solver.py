"""The coupled solver alone: recorded SUMO traffic replayed through CoupledRun.

SUMO runs once (Case 3 demand and seed of realisation 0, warm-up, run-up + duration) and
its frames are kept; the solver then integrates them with nothing else in the process,
so the figure is the solver's own cost, free of SUMO's and the output's noise: time per
0.01 s step and per vehicle and step, for WT (vehicles and aerodynamics), T (vehicles)
and W (aerodynamics) on the same frames.

``--against REV[,REV...]`` replays the same frames with the code of those git revisions as
well (temporary worktrees; their kernels compile on first use) and prints each one's
speed-up over the one before it, all measured in this one invocation: how the profiling
notes in docs/performance.md were made.

Usage::

    python benchmarks/bench_solver.py [--duration 120] [--against REV,REV] [--repeat 2]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIELDS = ("vehicle_id", "vclass", "direction", "lane", "y", "x", "speed")


def record(scenario: str, duration: float, path: Path) -> None:
    """Run SUMO as a realisation does and store every frame of the deck window."""
    import numpy as np

    from bridgesim.config import load_scenario, realisation_seeds
    from bridgesim.study import plan
    from bridgesim.traffic import TrafficSession

    sc = load_scenario(scenario, overrides={"duration_s": duration})
    pl = plan(sc, "WT", 0)
    traffic_seq = realisation_seeds(sc.seed, 0).spawn(5)[2]
    total = sc.solver.run_up_s + sc.duration_s
    session = TrafficSession.from_scenario(sc.model_copy(update={"duration_s": total}), pl.speed_limit_kmh,
                                           traffic_seq, read_accel=False)
    session.start()
    frames = [session.frame()] + [session.step() for _ in range(int(round(total / sc.traffic.dt_s)))]
    n_ids = len(session.demand)
    session.close()
    counts = np.array([len(f.vehicle_id) for f in frames])
    arrays = {name: np.concatenate([getattr(f, name) for f in frames]) for name in FIELDS}
    np.savez(path, t=np.array([f.t for f in frames]), counts=counts, n_ids=n_ids, **arrays)


def replay(scenario: str, duration: float, frames_path: str, repeat: int) -> dict:
    """Time sync + advance over the recorded frames (run in a child: --replay).

    The set-up below repeats the realisation's (wind, road, CoupledRun) on purpose: this
    function also runs against older revisions' packages, so it may use only the APIs those
    revisions already had, not a helper added later.
    """
    import numpy as np

    from bridgesim import parameters as P
    from bridgesim.config import load_scenario, realisation_seeds
    from bridgesim.coupling import AERO_FULL, AERO_OFF, CoupledRun, SolverSettings
    from bridgesim.roughness import default_track_lines, generate as generate_road
    from bridgesim.study import _grid, aerodynamics, bridge_model, plan, vehicle_models
    from bridgesim.traffic import TrafficFrame
    from bridgesim.turbulence import generate as generate_wind

    data = np.load(frames_path)
    bounds = np.concatenate(([0], np.cumsum(data["counts"])))
    frames = [TrafficFrame(t=float(t), accel=None, **{n: data[n][a:b] for n in FIELDS})
              for t, a, b in zip(data["t"], bounds[:-1], bounds[1:])]
    sc = load_scenario(scenario, overrides={"duration_s": duration})
    pl = plan(sc, "WT", 0)
    _, wind_seq, _, road_seq, vehicle_seq = realisation_seeds(sc.seed, 0).spawn(5)
    total = sc.solver.run_up_s + sc.duration_s
    model = bridge_model(sc)
    x_wind = np.linspace(0.0, P.DECK_LENGTH_M, sc.turbulence.n_points)
    n_wind = int(np.ceil(total / sc.turbulence.dt_s)) + 2
    n_wind += n_wind % 2
    wind = generate_wind(x_wind, pl.mean_speed, n_wind * sc.turbulence.dt_s, sc.turbulence.dt_s,
                         np.random.default_rng(wind_seq), sc.turbulence.parameters())
    margin = sc.traffic.entry_margin_m + 30.0
    road = generate_road(-margin, P.DECK_LENGTH_M + margin, np.random.default_rng(road_seq), sc.road.road_class,
                         default_track_lines(), sc.road.dx_m, tuple(sc.road.band_cycles_per_m),
                         contact_length_m=sc.road.contact_length_m)

    def run_once(with_wind: bool, with_traffic: bool, steps=None):
        settings = SolverSettings(dt=sc.solver.dt_s, tolerance=sc.solver.tolerance,
                                  max_iterations=sc.solver.max_iterations,
                                  aero_mode=AERO_FULL if with_wind else AERO_OFF)
        run = CoupledRun(model, settings, sc.traffic.dt_s, vehicle_models(sc) if with_traffic else [], road,
                         wind=wind if with_wind else None, aero=aerodynamics(sc) if with_wind else None,
                         n_ids=int(data["n_ids"]), rng=np.random.default_rng(vehicle_seq),
                         unsprung_rel_sd=sc.vehicles.unsprung_mass_rel_sd, t0=-sc.solver.run_up_s,
                         envelope_x=_grid(sc.output.envelope_spacing_m), station_x=_grid(sc.output.station_spacing_m))
        run.wind_t0 = -sc.solver.run_up_s
        use = frames if steps is None else frames[:steps + 1]
        empty = TrafficFrame(t=0.0, accel=None, **{n: data[n][:0] for n in FIELDS})
        run.static_initialise(use[0] if with_traffic else None)
        solve = sync = 0.0
        vehicle_steps = 0
        for a, b in zip(use[:-1], use[1:]):
            t0 = time.perf_counter()
            if with_traffic:
                run.sync(a, b)
            else:
                run.sync(empty, empty)
            t1 = time.perf_counter()
            run.advance()
            solve += time.perf_counter() - t1
            sync += t1 - t0
            vehicle_steps += int(run.fleet.active.sum())
        return solve, sync, vehicle_steps / (len(use) - 1), run

    out = {}
    for name, w, t in (("WT", True, True), ("T", False, True), ("W", True, False)):
        run_once(w, t, steps=20)  # load or compile the kernels
        best = None
        for _ in range(repeat):
            solve, sync, vehicles, run = run_once(w, t)
            if best is None or solve < best[0]:
                best = (solve, sync, vehicles, run)
        solve, sync, vehicles, run = best
        substeps = (len(frames) - 1) * run.n_sub
        out[name] = {"solve_s": solve, "sync_s": sync, "us_per_step": 1e6 * solve / substeps,
                     "us_per_vehicle_step": 1e6 * solve / substeps / vehicles if vehicles else float("nan"),
                     "vehicles": vehicles, "q_end": run.q[:3].tolist()}
    return out


def spawn_replay(root: Path, args, frames: Path) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--replay", str(frames), "--root", str(root),
           "--scenario", args.scenario, "--duration", str(args.duration), "--repeat", str(args.repeat)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=root)
    if proc.returncode != 0:
        raise SystemExit(f"replay with {root} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--duration", type=float, default=120.0, help="recorded seconds (plus the run-up)")
    ap.add_argument("--against", default=None,
                    help="git revisions (comma-separated, oldest first) to compare with, in the same invocation")
    ap.add_argument("--repeat", type=int, default=2, help="replays per variant; the fastest counts")
    ap.add_argument("--replay", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--root", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.replay:
        sys.path.insert(0, args.root)
        print(json.dumps(replay(args.scenario, args.duration, args.replay, args.repeat)))
        return
    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-solver-") as tmp:
        frames = Path(tmp) / "frames.npz"
        record(args.scenario, args.duration, frames)
        results = {}
        for k, rev in enumerate(args.against.split(",") if args.against else []):
            tree = Path(tmp) / f"rev{k}"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), rev], check=True)
            try:
                results[rev] = spawn_replay(tree, args, frames)
            finally:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
        results["this tree"] = spawn_replay(ROOT, args, frames)
    print(f"coupled solver on recorded traffic: {Path(args.scenario).name}, {args.duration:.0f} s + run-up, "
          f"best of {args.repeat}")
    print(f"{'code':>14s} {'variant':>7s} {'us/step':>9s} {'us/veh/step':>12s} {'vehicles':>9s} {'solve s':>8s}")
    for code, res in results.items():
        for variant, r in res.items():
            print(f"{code:>14s} {variant:>7s} {r['us_per_step']:9.1f} {r['us_per_vehicle_step']:12.3f} "
                  f"{r['vehicles']:9.0f} {r['solve_s']:8.2f}")
    codes = list(results)
    for before, after in zip(codes[:-1], codes[1:]):
        ratios = ", ".join(f"{v} {results[before][v]['us_per_step'] / results[after][v]['us_per_step']:.2f}x"
                           for v in ("WT", "T", "W"))
        print(f"speed-up {before} -> {after}: {ratios}")
    wt = results["this tree"]["WT"]
    print(f"RESULT solver_us_per_step_WT {wt['us_per_step']:.1f}")
    print(f"RESULT solver_us_per_vehicle_step {results['this tree']['T']['us_per_vehicle_step']:.3f}")


if __name__ == "__main__":
    main()
