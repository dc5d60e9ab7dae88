"""Run benchmark scripts one after another, show their output, then a table of their
headline figures (the lines each script prints as ``RESULT name value``) and one of the
performance targets (lines ``TARGET name value <= limit``: the figure beside its target,
met or not).

Usage::

    python benchmarks/run_all.py bench_traffic.py:--access bench_wind.py bench_realisation.py ...

An argument ``script:args`` passes ``args`` (comma-separated) to that script.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    figures, targets, failed = [], [], []
    for spec in argv:
        script, _, extra = spec.partition(":")
        cmd = [sys.executable, str(HERE / script), *[a for a in extra.split(",") if a]]
        print(f"== {' '.join(cmd[1:])}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
        for line in proc.stdout:
            if line.startswith("RESULT "):
                _, name, value = line.split(maxsplit=2)
                figures.append((script, name, value.strip()))
            elif line.startswith("TARGET "):
                _, name, value, op, limit = line.split()
                targets.append((script, name, float(value), op, float(limit)))
            else:
                print(line, end="", flush=True)
        if proc.wait() != 0:
            failed.append(script)
        print(f"   ({time.perf_counter() - t0:.0f} s)\n", flush=True)
    width = max((len(n) for _, n, _ in figures), default=10)
    print(f"{'benchmark':<22} {'figure':<{width}} value")
    for script, name, value in figures:
        print(f"{script:<22} {name:<{width}} {value}")
    if targets:
        print(f"\n{'benchmark':<22} {'target':<{width}} {'value':>9} {'limit':>11} met")
        for script, name, value, op, limit in targets:
            met = value <= limit if op == "<=" else value >= limit
            print(f"{script:<22} {name:<{width}} {value:9.3g} {op:>3} {limit:<7g} {'yes' if met else 'NO'}")
    if failed:
        print(f"failed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
