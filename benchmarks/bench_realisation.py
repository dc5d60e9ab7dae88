"""One coupled realisation against SUMO alone on the same demand and seed.

Measures, each in a fresh process (so peak memory is the run's own):

1. SUMO alone: the same TrafficSession (demand, seed, warm-up, lane-change model) stepped
   for run-up + duration, reading the deck window every step exactly as the coupled run does;
2. the coupled WT realisation (Case 3 by default) as a user runs it (``solver.traffic_thread
   = auto``: SUMO in its own thread on a machine with two cores): wall time, real-time
   factor, CPU time, the time in each part, peak memory;
3. the same realisation with SUMO stepped in line (``traffic_thread = off``, what each run
   of a study with a worker per core does): its wall time is the run's whole CPU cost;
4. the W realisation of the same seed (no vehicles): its solve time is the aerodynamic and
   bridge share of the coupled solve;
5. the T and WT runs of the realisation together on one SUMO session, in line, as a study
   runs them (``run_realisations_together``): their CPU against SUMO alone's (target 2).

``--against REV[,REV...]`` compares codes instead: the in-line WT realisation (3) and the
pair (5) of each revision (a temporary git worktree) and of this tree, in turns, with SUMO
alone (1) measured again each turn, and prints each code's CPU and its ratios to SUMO turn
by turn, and each code's CPU over the one before it (median and range of the turns): how a
change to the set-up or the run's Python is measured, where the machine's speed drifts by
more than the change between runs minutes apart.

Every new mechanism is on (``--mechanisms all``, the performance targets' condition:
vehicle aerodynamics and traffic in the deck's wind); ``--mechanisms scenario`` keeps the
scenario's own switches.

Prints ``ratio_to_sumo: X`` = coupled wall time (2) / SUMO-alone wall time (1), both
measured in this invocation, the in-line and CPU-time ratios beside it, and each as a
``TARGET`` line against its target (issue "performance with the new physics"): CPU at most
1.5 x SUMO's (the larger of the threaded and in-line runs' CPU), wall at most 1.2 x with
SUMO in its own thread and 1.6 x in line. The numba kernels are compiled (and cached) by a
warm-up run first.

Usage::

    python benchmarks/bench_realisation.py [--scenario scenarios/case3.toml] [--duration 600]
        [--mechanisms all|scenario]
    python benchmarks/bench_realisation.py --against REV [--repeat 2] [--duration 600]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

from targets import every_mechanism, revision_trees, target_line

ROOT = Path(__file__).resolve().parent.parent


def child(mode: str, scenario: str, duration: float, out: str, mechanisms: str) -> dict:
    from bridgesim.config import load_scenario
    from bridgesim.studies.realisation import plan, run_realisation
    from bridgesim.traffic.sumo import session_for

    thread = "auto"
    if mode == "WT-inline":
        mode, thread = "WT", "off"
    overrides = {"duration_s": duration, "solver": {"traffic_thread": thread}}
    if mechanisms == "all":
        overrides["mechanisms"] = every_mechanism()
    sc = load_scenario(scenario, overrides=overrides)
    if mode == "sumo":
        pl = plan(sc, "WT", 0)
        total = sc.solver.run_up_s + sc.duration_s
        t0 = time.perf_counter()
        # the realisation's own session, reading exactly what the coupled run reads
        session = session_for(sc, pl.speed_limit_kmh, pl.streams, read_accel=False)
        session.start()
        n = int(round(total / sc.traffic.dt_s))
        count = 0
        for _ in range(n):
            count += len(session.step())
        session.close()
        wall = time.perf_counter() - t0
        return {"wall_s": wall, "mean_vehicles_in_window": count / n}
    if mode == "pair":  # the T and WT of the realisation on one SUMO session, in line
        from bridgesim.studies.realisation import run_realisations_together

        sc = load_scenario(scenario, overrides={**overrides, "solver": {"traffic_thread": "off"}})
        t0 = time.perf_counter()
        results = run_realisations_together([(sc, "T", 0), (sc, "WT", 0)], out)
        return {"wall_s": time.perf_counter() - t0, "runs": len(results)}
    t0 = time.perf_counter()
    res = run_realisation(sc, mode, 0, out)
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "timing": res.timing,
        "n_vehicles": res.n_vehicles,
        "U": res.U,
        "iterations_max": res.iterations_max,
        "traffic_thread": res.traffic_thread,
    }


def spawn(mode, args, out, root: Path = ROOT):
    """One child run of ``mode`` in a fresh process, with the code of ``root``."""
    cmd = [
        sys.executable,
        __file__,
        "--child",
        mode,
        "--scenario",
        args.scenario,
        "--duration",
        str(args.duration),
        "--out",
        out,
        "--mechanisms",
        args.mechanisms,
        "--root",
        str(root),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=root)
    if proc.returncode != 0:
        raise SystemExit(f"{mode} run failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def against(args, revisions: list[str]) -> None:
    """The in-line WT realisation and the pair of each revision and of this tree, in turns
    (see the module's doc)."""
    import tempfile

    import numpy as np

    rows = {}
    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-") as tmp, revision_trees(revisions, tmp) as trees:
        warm = argparse.Namespace(scenario=args.scenario, duration=5.0, mechanisms=args.mechanisms)
        for code, tree in trees.items():  # each code compiles into its own numba cache entries
            spawn("WT", warm, f"{tmp}/warm", tree)
            rows[code] = {"inline": [], "pair": []}
        sumo = []
        for turn in range(args.repeat):
            sumo.append(spawn("sumo", args, f"{tmp}/s{turn}")["cpu_s"])
            for code, tree in trees.items():
                rows[code]["inline"].append(spawn("WT-inline", args, f"{tmp}/i{turn}", tree)["cpu_s"])
                rows[code]["pair"].append(spawn("pair", args, f"{tmp}/p{turn}", tree)["cpu_s"])
    print(
        f"CPU of a {args.duration:.0f} s realisation ({Path(args.scenario).name}, "
        + ("every new mechanism on" if args.mechanisms == "all" else "the scenario's mechanisms")
        + f"), {args.repeat} turns; SUMO alone "
        + ", ".join(f"{x:.1f}" for x in sumo)
        + " s"
    )
    for code, row in rows.items():
        for part, name in (("inline", "WT in line"), ("pair", "T and WT")):
            ratios = np.array(row[part]) / np.array(sumo)
            print(
                f"  {code:>12s} {name:>10s}: CPU " + ", ".join(f"{x:5.1f}" for x in row[part]) + " s, "
                "x SUMO alone " + ", ".join(f"{x:.2f}" for x in ratios)
            )
    codes = list(rows)
    for before, after in zip(codes[:-1], codes[1:]):
        for part, name in (("inline", "WT in line"), ("pair", "T and WT")):
            r = np.array(rows[after][part]) / np.array(rows[before][part])
            spread = f"{r.min():.3f}-{r.max():.3f}, turn by turn"
            print(f"  {before} -> {after}, {name}: {np.median(r):.3f}x the CPU ({spread})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--out", default=None)
    ap.add_argument("--mechanisms", choices=("all", "scenario"), default="all")
    ap.add_argument("--against", default=None, help="REV[,REV...]: compare with these revisions, in turns")
    ap.add_argument("--repeat", type=int, default=2, help="turns with --against")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--root", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        if args.root is not None:  # another revision's code (its worktree), ahead of the installed one
            sys.path.insert(0, args.root)
        res = child(args.child, args.scenario, args.duration, args.out, args.mechanisms)
        usage = resource.getrusage(resource.RUSAGE_SELF)
        res["peak_rss_mb"] = usage.ru_maxrss / 1024
        res["cpu_s"] = usage.ru_utime + usage.ru_stime  # the whole process, start-up included
        print(json.dumps(res))
        return
    if args.against:
        against(args, args.against.split(","))
        return
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-") as tmp:
        warm = argparse.Namespace(scenario=args.scenario, duration=5.0, mechanisms=args.mechanisms)
        spawn("WT", warm, tmp + "/warm")  # compile + cache
        sumo = spawn("sumo", args, tmp + "/s")
        wt = spawn("WT", args, tmp + "/wt")
        inline = spawn("WT-inline", args, tmp + "/wt-inline")
        w = spawn("W", args, tmp + "/w")
        pair = spawn("pair", args, tmp + "/pair")
    sim = args.duration
    print(
        f"one realisation: {Path(args.scenario).name}, WT, {sim:.0f} s recorded (+ run-up), "
        f"U = {wt['U']:.2f} m/s, {wt['n_vehicles']} vehicles on the deck, "
        + ("every new mechanism on" if args.mechanisms == "all" else "the scenario's mechanisms")
    )
    print(
        f"  SUMO alone (same demand and seed, window read every step): {sumo['wall_s']:7.2f} s "
        f"({sumo['mean_vehicles_in_window']:.0f} vehicles in the window), peak {sumo['peak_rss_mb']:.0f} MB"
    )
    mode = "SUMO in its own thread" if wt["traffic_thread"] else "SUMO in line (one core only?)"
    print(
        f"  coupled WT ({mode}):{'':>{max(1, 26 - len(mode))}}{wt['wall_s']:7.2f} s, "
        f"real-time factor {sim / wt['wall_s']:.1f}, CPU {wt['cpu_s']:.1f} s, peak {wt['peak_rss_mb']:.0f} MB"
    )
    print(
        f"  coupled WT, SUMO in line (as in a study, a worker per core): {inline['wall_s']:7.2f} s, "
        f"CPU {inline['cpu_s']:.1f} s"
    )
    print("  time per part of the coupled run (traffic runs beside setup and solve when threaded;")
    print("  setup = wall time before the first step, wind and road are inside it):")
    for part, seconds in wt["timing"].items():
        print(f"    {part:12s} {seconds:7.2f} s   (in line: {inline['timing'].get(part, float('nan')):6.2f} s)")
    print(
        f"  W alone (aerodynamics + bridge, no vehicles): solve {w['timing']['solve']:.2f} s, "
        f"wall {w['wall_s']:.2f} s, peak {w['peak_rss_mb']:.0f} MB"
    )
    print(
        f"  T and WT of the realisation on one SUMO session, in line: {pair['wall_s']:.2f} s, "
        f"CPU {pair['cpu_s']:.1f} s ({pair['cpu_s'] / sumo['cpu_s']:.2f} x SUMO alone's)"
    )
    print(f"  largest fixed-point iteration count in a step: {wt['iterations_max']}")
    ratio = wt["wall_s"] / sumo["wall_s"]
    print(
        f"  in-line wall / SUMO alone: {inline['wall_s'] / sumo['wall_s']:.2f}; "
        f"CPU / SUMO-alone CPU: {wt['cpu_s'] / sumo['cpu_s']:.2f} (threaded), "
        f"{inline['cpu_s'] / sumo['cpu_s']:.2f} (in line)"
    )
    print(f"ratio_to_sumo: {ratio:.2f}")
    print(f"RESULT realisation_ratio_to_sumo {ratio:.2f}")
    print(f"RESULT realisation_wall_s {wt['wall_s']:.2f}")
    print(f"RESULT realisation_inline_ratio_to_sumo {inline['wall_s'] / sumo['wall_s']:.2f}")
    print(f"RESULT realisation_real_time_factor {sim / wt['wall_s']:.1f}")
    print(f"RESULT realisation_peak_mb {wt['peak_rss_mb']:.0f}")
    figures = {
        "cpu_ratio_to_sumo": max(wt["cpu_s"], inline["cpu_s"]) / sumo["cpu_s"],
        "wall_ratio_to_sumo_threaded": ratio,
        "wall_ratio_to_sumo_inline": inline["wall_s"] / sumo["wall_s"],
        "pair_cpu_ratio_to_sumo": pair["cpu_s"] / sumo["cpu_s"],
    }
    for name, value in figures.items():
        print(target_line(name, value))


if __name__ == "__main__":
    main()
