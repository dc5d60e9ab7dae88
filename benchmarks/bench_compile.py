"""The first run on a new machine: what compiling the kernels costs, and what the caches save.

Three short WT realisations (Case 3, every new mechanism on, 5 s recorded + 5 s run-up),
each in a fresh process:

1. **new machine**: an empty user cache (``XDG_CACHE_HOME``), so the numba kernels are
   compiled, the default bridge model is built and calibrated and the SUMO network is
   converted;
2. **compile only**: the bridge model and network cached, an empty numba cache
   (``NUMBA_CACHE_DIR``): the kernels are compiled;
3. **warm**: everything cached (the same numba cache again), what every later run pays.

The compile time is (2) - (3); the first-run overhead (1) - (3). Also prints how many
compiled specialisations the run left in the process (functions x signatures), the
figure that "fewer specialisations" would lower.

``--against REV[,REV...]`` measures the compile time, (2) - (3), of those git revisions
(temporary worktrees) and of this tree in turns, ``--repeat`` turns, and prints each
one's compile time turn by turn and its ratio to the one before it (median and range):
the machine's speed drifts by a third between invocations minutes apart, so a change's
effect on the compile is measured only so.

Usage::

    python benchmarks/bench_compile.py [--scenario scenarios/case3.toml]
    python benchmarks/bench_compile.py --against REV [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from targets import ROOT, every_mechanism, revision_trees, target_line


def child(scenario: str, root: str | None = None) -> dict:
    t0 = time.perf_counter()
    if root is not None:  # another revision's code (its worktree), ahead of the installed one
        sys.path.insert(0, root)
    import bridgesim  # first: it points numba's cache at the user cache before numba reads its config
    from bridgesim.config import load_scenario
    from bridgesim.studies.realisation import run_realisation

    numba = sys.modules["numba"]  # imported by bridgesim, after it set the cache folder

    sc = load_scenario(
        scenario, overrides={"duration_s": 5.0, "solver": {"run_up_s": 5.0}, "mechanisms": every_mechanism()}
    )
    with tempfile.TemporaryDirectory() as tmp:
        run_realisation(sc, "WT", 0, tmp)
    wall = time.perf_counter() - t0
    specialisations = 0
    for name, module in list(sys.modules.items()):
        if not name.startswith(bridgesim.__name__):
            continue
        for obj in vars(module).values():
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                specialisations += len(obj.signatures)
    return {"wall_s": wall, "specialisations": specialisations}


def spawn(scenario: str, env: dict, root: Path = ROOT) -> dict:
    """One child run with ``env`` over this process's environment (a value None: unset),
    with the code of ``root``."""
    environ = {k: v for k, v in {**os.environ, **env}.items() if v is not None}
    proc = subprocess.run(
        [sys.executable, __file__, "--child", "--scenario", scenario, "--root", str(root)],
        capture_output=True,
        text=True,
        env=environ,
        cwd=root,
    )
    if proc.returncode != 0:
        raise SystemExit(f"run failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compile_time(scenario: str, root: Path, tmp: Path) -> float:
    """(2) - (3) for the code of ``root``: a run with an empty numba cache, then one with
    the cache it filled [s]."""
    numba_dir = str(tempfile.mkdtemp(prefix="numba-", dir=tmp))
    cold = spawn(scenario, {"NUMBA_CACHE_DIR": numba_dir}, root)
    warm = spawn(scenario, {"NUMBA_CACHE_DIR": numba_dir}, root)
    return cold["wall_s"] - warm["wall_s"]


def against(scenario: str, revisions: list[str], repeat: int) -> None:
    """The compile time of each revision and of this tree, in turns (see the module's doc)."""
    import numpy as np

    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-compile-") as tmp, revision_trees(revisions, tmp) as trees:
        for tree in trees.values():  # the bridge model and network of each code in the user cache
            spawn(scenario, {}, tree)
        times = {code: [] for code in trees}
        for _ in range(repeat):
            for code, tree in trees.items():
                times[code].append(compile_time(scenario, tree, Path(tmp)))
    print(f"compile time of a 10 s WT realisation ({Path(scenario).name}, every new mechanism on), {repeat} turns:")
    for code, t in times.items():
        print(f"  {code:>12s}: " + ", ".join(f"{x:5.1f}" for x in t) + " s")
    codes = list(times)
    for before, after in zip(codes[:-1], codes[1:]):
        r = np.array(times[after]) / np.array(times[before])
        print(
            f"  {before} -> {after}: {np.median(r):.2f}x the compile time ({r.min():.2f}-{r.max():.2f}, turn by turn)"
        )
    print(f"RESULT compile_s {min(times['this tree']):.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument(
        "--against",
        default=None,
        help="git revisions (comma-separated, oldest first) whose compile time to measure in turns with this tree's",
    )
    ap.add_argument("--repeat", type=int, default=3, help="turns with --against")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--root", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.scenario, args.root)))
        return
    if args.against:
        against(args.scenario, args.against.split(","), args.repeat)
        return
    spawn(args.scenario, {})  # the user cache holds the bridge model and network (numba's own folder aside)
    with tempfile.TemporaryDirectory(prefix="bridgesim-bench-compile-") as tmp:
        new = spawn(args.scenario, {"XDG_CACHE_HOME": str(Path(tmp) / "xdg"), "NUMBA_CACHE_DIR": None})
        numba_dir = str(Path(tmp) / "numba")
        cold = spawn(args.scenario, {"NUMBA_CACHE_DIR": numba_dir})
        warm = spawn(args.scenario, {"NUMBA_CACHE_DIR": numba_dir})
    compile_s = cold["wall_s"] - warm["wall_s"]
    print(f"first run of a 10 s WT realisation ({Path(args.scenario).name}, every new mechanism on), fresh processes:")
    print(f"  new machine (empty user cache: compile, build the bridge, convert the network): {new['wall_s']:6.1f} s")
    print(f"  kernels compiled, bridge and network cached:                                   {cold['wall_s']:6.1f} s")
    print(f"  everything cached:                                                             {warm['wall_s']:6.1f} s")
    print(f"  compile {compile_s:.1f} s; first-run overhead on a new machine {new['wall_s'] - warm['wall_s']:.1f} s")
    print(f"  compiled specialisations in the process: {cold['specialisations']}")
    print(f"RESULT compile_s {compile_s:.1f}")
    print(f"RESULT first_run_overhead_s {new['wall_s'] - warm['wall_s']:.1f}")
    print(target_line("first_run_compile_s", compile_s))


if __name__ == "__main__":
    main()
