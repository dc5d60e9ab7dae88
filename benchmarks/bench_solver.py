"""The coupled solver alone: recorded SUMO traffic replayed through CoupledRun.

SUMO runs once (Case 3 demand and seed of realisation 0, warm-up, run-up + duration) and
its frames are kept; the solver then integrates them with nothing else in the process,
so the figure is the solver's own cost, free of SUMO's and the output's noise: time per
0.01 s step and per vehicle and step, for WT (vehicles and aerodynamics), T (vehicles)
and W (aerodynamics) on the same frames, WT with traffic in the deck's wind
(WT+deck, its cost over WT), W and WT on the unsteady deck model (W/unsteady,
WT/unsteady: flutter derivatives with lag states and the admittance filter), and WT, W and
WT+all with the other coupling beside the scenario's (``/iterated`` beside the default
staggered coupling, which takes one fixed-point pass on nine substeps in ten;
``bench_coupling.py`` measures the saving in many alternating pairs). The variants with
the other deck step (``/substep`` beside the default multi-rate step) keep the scenario's
coupling: the staggered one by default, not the iterated one the attribution's
substep steps run with (``bridgesim.studies.attribution``), so their cost is the deck
step's alone.

``--against REV[,REV...]`` replays the same frames with the code of those git revisions as
well (temporary worktrees, each replayed by its own copy of this script, so each uses its
own API; their kernels compile on first use) and prints each one's speed-up over the one
before it, all measured in this one invocation: how the profiling notes in
docs/performance-log.md were made. The revisions take turns; with ``--repeat`` above 1 each
variant's speed-up within each turn is printed too (median and range over the turns),
beside the ratio of the fastest replays: on a machine whose speed drifts the range, and
the W variant's ratio for a change that does not touch it, say what the figure is worth.

Usage::

    python benchmarks/bench_solver.py [--duration 120] [--against REV,REV] [--repeat 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from targets import every_mechanism, revision_trees

ROOT = Path(__file__).resolve().parent.parent
FIELDS = ("vehicle_id", "vclass", "direction", "lane", "y", "x", "speed")


def record(scenario: str, duration: float, path: Path, overrides: dict | None = None) -> None:
    """Run SUMO as a realisation does and store every frame of the deck window
    (``overrides`` of the scenario beside the duration: the same must be given to the replay)."""
    import numpy as np

    from bridgesim.config import load_scenario, merge
    from bridgesim.studies.realisation import prepare_inputs, sumo_traffic

    sc = load_scenario(scenario, overrides=merge({"duration_s": duration}, overrides or {}))
    inputs = prepare_inputs(sc, "WT", 0)
    traffic = sumo_traffic(inputs, threaded=False)
    try:
        frames = [traffic.first()] + [traffic.next(k) for k in range(1, inputs.n_steps + 1)]
        n_ids = traffic.session.n_vehicle_ids
    finally:
        traffic.close()
    counts = np.array([len(f.vehicle_id) for f in frames])
    arrays = {name: np.concatenate([getattr(f, name) for f in frames]) for name in FIELDS}
    np.savez(path, t=np.array([f.t for f in frames]), counts=counts, n_ids=n_ids, **arrays)


class RecordedFrames:
    """Traffic frames replayed from a recording, in the interface of the realisation's sources."""

    busy_s = 0.0
    stats = None

    def __init__(self, frames):
        self.frames = frames

    def first(self):
        return self.frames[0]

    def next(self, k):
        return self.frames[k]

    def prefetch(self):
        pass

    def close(self):
        pass


def load_frames(frames_path) -> tuple[list, int]:
    """The recorded frames and the number of vehicle ids SUMO handed out (the pool's size)."""
    import numpy as np

    from bridgesim.traffic.frames import TrafficFrame

    data = np.load(frames_path)
    bounds = np.concatenate(([0], np.cumsum(data["counts"])))
    # each data[name] reads the whole array from the file: read once (slices of a fresh
    # copy per frame kept 1,800 copies alive, 10 GB for a 120 s replay)
    columns = {n: data[n] for n in FIELDS}
    frames = [
        TrafficFrame(t=float(t), accel=None, **{n: columns[n][a:b] for n in FIELDS})
        for t, a, b in zip(data["t"], bounds[:-1], bounds[1:])
    ]
    return frames, int(data["n_ids"])


def us_per_step(totals, run) -> float:
    """The solver's time per structural step [us] of a replay (:func:`replay_once`'s pair)."""
    return 1e6 * totals.solve_s / (totals.steps * run.n_sub)


def replay_once(scenario, name: str, frames: list, n_ids: int):
    """One realisation ``name`` of ``scenario`` (a loaded Scenario) through the realisation's
    own steps (prepare_inputs, build_run, integrate) on recorded ``frames`` (none for W).
    Returns (IntegrationTotals, CoupledRun)."""
    from bridgesim.studies.realisation import NoTraffic, build_run, integrate, prepare_inputs

    inputs = prepare_inputs(scenario, name, 0)
    source = RecordedFrames(frames) if "T" in name else NoTraffic(scenario.traffic.dt_s)
    run = build_run(inputs, n_ids)
    return integrate(run, source, inputs), run


def replay(scenario: str, duration: float, frames_path: str, repeat: int) -> dict:
    """Time the compiled step over the recorded frames (run in a child: --replay).

    The realisation's own steps are used (prepare_inputs, build_run, integrate): only the
    frame source differs. Older revisions are replayed by their own copy of this script
    (``--against``), so this function may use today's API.
    """
    from bridgesim.config import load_scenario

    frames, n_ids = load_frames(frames_path)
    sc = load_scenario(scenario, overrides={"duration_s": duration})
    # the kernels are loaded or compiled on a short realisation first
    short = sc.model_copy(update={"duration_s": 2.0})

    def run_once(name: str, scenario):
        return replay_once(scenario, name, frames, n_ids)

    variants = {"WT": ("WT", sc), "T": ("T", sc), "W": ("W", sc)}
    if "traffic_deck_aerodynamics" in type(sc.mechanisms).model_fields:  # traffic in the deck's wind, on
        deck = sc.mechanisms.model_copy(update={"traffic_deck_aerodynamics": True})
        variants["WT+deck"] = ("WT", sc.model_copy(update={"mechanisms": deck}))
        every = sc.mechanisms.model_copy(update=every_mechanism())
        variants["WT+all"] = ("WT", sc.model_copy(update={"mechanisms": every}))
    if "deck_aero_step" in type(sc.solver).model_fields:  # the other deck step beside the scenario's
        other = "substep" if sc.solver.deck_aero_step == "multirate" else "multirate"
        for variant, (name, scenario) in list(variants.items()):
            if "W" in variant:
                solver = scenario.solver.model_copy(update={"deck_aero_step": other})
                variants[f"{variant}/{other}"] = (name, scenario.model_copy(update={"solver": solver}))
    coupled = ""  # the other coupling beside the scenario's (one pass a step, or the fixed point)
    if "coupling" in type(sc.solver).model_fields:
        coupled = "iterated" if sc.solver.coupling == "staggered" else "staggered"
        for variant in ("WT", "W", "WT+all"):
            name, scenario = variants[variant]
            solver = scenario.solver.model_copy(update={"coupling": coupled})
            variants[f"{variant}/{coupled}"] = (name, scenario.model_copy(update={"solver": solver}))
    if "model" in type(sc.aero).model_fields:  # the unsteady deck model (scaled plate, Liepmann's admittance)
        aero = sc.aero.model_copy(
            update={"model": "unsteady", "flutter_derivatives": "scaled-flat-plate", "admittance": "liepmann"}
        )
        for variant in ("W", "WT"):
            variants[f"{variant}/unsteady"] = (variant, sc.model_copy(update={"aero": aero}))
    # the other coupling's variant replays right after the scenario's: their ratio turn by
    # turn is then taken seconds apart, not minutes
    order = [v for v in variants if not (coupled and v.endswith(f"/{coupled}"))]
    for base in list(order):
        if coupled and f"{base}/{coupled}" in variants:
            order.insert(order.index(base) + 1, f"{base}/{coupled}")
    variants = {v: variants[v] for v in order}
    out = {}
    for name, scenario in variants.values():
        parts = {"mechanisms": scenario.mechanisms, "solver": scenario.solver, "aero": scenario.aero}
        run_once(name, short.model_copy(update=parts))
    # round robin over the variants, the fastest replay of each counting: a slow spell of
    # the machine (this one shares its cores) then costs every variant alike
    for _ in range(repeat):
        for variant, (name, scenario) in variants.items():
            totals, run = run_once(name, scenario)
            vehicles = totals.vehicle_steps / totals.steps
            figures = {
                "solve_s": totals.solve_s,
                "sync_s": totals.sync_s,
                "us_per_step": us_per_step(totals, run),
                "us_per_vehicle_step": us_per_step(totals, run) / vehicles if vehicles else float("nan"),
                "vehicles": vehicles,
                # the whole end state (older copies of this script kept q[:3]; compared on that)
                "q_end": run.q[:3].tolist() + run.q[3:].tolist() + run.qd.tolist(),
            }
            del run  # (a run holds its wind record: keep figures only)
            if variant not in out or figures["solve_s"] < out[variant]["solve_s"]:
                out[variant] = figures
    return out


def spawn_replay(root: Path, args, frames: Path) -> dict:
    """Replay the frames with the code of ``root``, by that revision's own copy of this script."""
    script = root / "benchmarks" / "bench_solver.py"
    cmd = [
        sys.executable,
        str(script),
        "--replay",
        str(frames),
        "--root",
        str(root),
        "--scenario",
        args.scenario,
        "--duration",
        str(args.duration),
        "--repeat",
        str(args.repeat),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=root)
    if proc.returncode != 0:
        raise SystemExit(f"replay with {root} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def paired_ratios(before: list[dict], after: list[dict]) -> str:
    """Each variant's speed-up within each turn (the two codes replayed one after the other),
    as the median and range over the turns: the spread says how far the fastest-of ratio can
    be trusted on a machine whose speed drifts (a variant that did not change, such as W
    for a change to the vehicles, shows the scatter alone)."""
    import numpy as np

    parts = []
    for variant in before[0]:
        if all(variant in turn for turn in after):
            r = np.array([b[variant]["us_per_step"] / a[variant]["us_per_step"] for b, a in zip(before, after)])
            parts.append(f"{variant} {np.median(r):.2f}x ({r.min():.2f}-{r.max():.2f})")
    return ", ".join(parts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--duration", type=float, default=120.0, help="recorded seconds (plus the run-up)")
    ap.add_argument(
        "--against",
        default=None,
        help="git revisions (comma-separated, oldest first) to compare with, in the same invocation",
    )
    ap.add_argument("--repeat", type=int, default=2, help="replays per variant and revision; the fastest counts")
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
        with revision_trees(args.against.split(",") if args.against else [], tmp) as trees:
            # the revisions take turns, one replay of each variant a turn, and each
            # variant's fastest counts: a slow spell of the machine costs them alike
            once = argparse.Namespace(**{**vars(args), "repeat": 1})
            results, turns = {}, {code: [] for code in trees}
            for _ in range(args.repeat):
                for code, tree in trees.items():
                    res = spawn_replay(tree, once, frames)
                    turns[code].append(res)
                    best = results.setdefault(code, dict(res))
                    for variant, r in res.items():
                        if r["us_per_step"] < best[variant]["us_per_step"]:
                            best[variant] = r
    print(
        f"coupled solver on recorded traffic: {Path(args.scenario).name}, {args.duration:.0f} s + run-up, "
        f"best of {args.repeat}"
    )
    print(f"{'code':>14s} {'variant':>7s} {'us/step':>9s} {'us/veh/step':>12s} {'vehicles':>9s} {'solve s':>8s}")
    for code, res in results.items():
        for variant, r in res.items():
            print(
                f"{code:>14s} {variant:>7s} {r['us_per_step']:9.1f} {r['us_per_vehicle_step']:12.3f} "
                f"{r['vehicles']:9.0f} {r['solve_s']:8.2f}"
            )
    codes = list(results)
    for before, after in zip(codes[:-1], codes[1:]):
        ratios = ", ".join(
            f"{v} {results[before][v]['us_per_step'] / results[after][v]['us_per_step']:.2f}x" for v in ("WT", "T", "W")
        )
        print(f"speed-up {before} -> {after}: {ratios}")
        if args.repeat > 1:
            print(f"  turn by turn {before} -> {after}: {paired_ratios(turns[before], turns[after])}")
    last = results["this tree"]
    if "WT+deck" in last:
        print(
            f"traffic in the deck's wind (mechanisms.traffic_deck_aerodynamics) costs "
            f"{last['WT+deck']['us_per_step'] / last['WT']['us_per_step']:.3f}x the WT step"
        )
    if "WT+all" in last:
        ratio = last["WT+all"]["us_per_step"] / last["WT"]["us_per_step"]
        print(f"every new mechanism on costs {ratio:.3f}x the WT step")
    for scheme in ("substep", "multirate"):
        others = [v for v in last if v.endswith(f"/{scheme}")]
        if others:
            base = [v.rsplit("/", 1)[0] for v in others]
            print(
                f"the scenario's deck step against {scheme} (solver.deck_aero_step; above 1: faster than {scheme}): "
                + ", ".join(f"{b} {last[v]['us_per_step'] / last[b]['us_per_step']:.2f}x" for b, v in zip(base, others))
            )
    for other in ("staggered", "iterated"):  # the other coupling, replayed beside the scenario's
        pairs = [(v.rsplit("/", 1)[0], v) for v in last if v.endswith(f"/{other}")]
        if pairs:
            import numpy as np

            parts = []
            for base, v in pairs:
                iterated, staggered = (base, v) if other == "staggered" else (v, base)
                r = np.array([t[iterated]["us_per_step"] / t[staggered]["us_per_step"] for t in turns["this tree"]])
                parts.append(f"{base} {np.median(r):.2f}x ({r.min():.2f}-{r.max():.2f})")
            print(
                "the staggered coupling against the iterated (solver.coupling; above 1: faster; "
                "turn by turn, each pair replayed back to back, median and range): " + ", ".join(parts)
            )
    for code, res in results.items():
        if code != "this tree":
            shared = [v for v in res if v in last]
            same = [v for v in shared if res[v]["q_end"] == last[v]["q_end"][: len(res[v]["q_end"])]]
            moved = [v for v in shared if v not in same]
            print(
                f"end state of {code} and this tree: bit-identical in {', '.join(same) or 'none'}"
                + (f"; DIFFERENT in {', '.join(moved)}" if moved else "")
            )
    wt = results["this tree"]["WT"]
    print(f"RESULT solver_us_per_step_WT {wt['us_per_step']:.1f}")
    if "WT+all" in results["this tree"]:
        print(f"RESULT solver_us_per_step_WT_all_mechanisms {results['this tree']['WT+all']['us_per_step']:.1f}")
    print(f"RESULT solver_us_per_vehicle_step {results['this tree']['T']['us_per_vehicle_step']:.3f}")


if __name__ == "__main__":
    main()
