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

Usage::

    python benchmarks/bench_compile.py [--scenario scenarios/case3.toml]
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

from targets import every_mechanism, target_line

ROOT = Path(__file__).resolve().parent.parent


def child(scenario: str) -> dict:
    t0 = time.perf_counter()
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


def spawn(scenario: str, env: dict) -> dict:
    """One child run with ``env`` over this process's environment (a value None: unset)."""
    environ = {k: v for k, v in {**os.environ, **env}.items() if v is not None}
    proc = subprocess.run(
        [sys.executable, __file__, "--child", "--scenario", scenario],
        capture_output=True,
        text=True,
        env=environ,
        cwd=ROOT,
    )
    if proc.returncode != 0:
        raise SystemExit(f"run failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "case3.toml"))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.scenario)))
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
