"""Studies on Dask: throughput with one and two workers, overhead per task, worker memory,
and a projection of large studies from the measured task times.

Runs Case 3 (W, T, WT x ``--realisations`` x ``--duration``) on a local Dask cluster of one
worker, then of two, and on the process pool of two for comparison, each into a temporary
folder; then measures Dask's own cost per task with tasks that do nothing, the cost of
publishing a run (moving a staged smoke run's partitions into place: renames, whose cost
does not grow with the files' size), and each worker's peak memory.
The projection draws task times from the measured distribution (from these runs, or from
a results folder given with ``--times-from``: its ``runs`` table's ``wall_s``) and
schedules 1,000 realisations of Case 3 (3,000 tasks: W, T and WT of each) greedily on 8, 64
and 512 workers, the longest first (the order Dask's scheduler approaches when it knows
the durations), adding the measured overhead per task and one compile per worker.

Usage::

    python benchmarks/bench_dask.py [--realisations 2] [--duration 600] [--times-from DIR]
"""

from __future__ import annotations

import argparse
import heapq
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def _noop(i):
    return i


def timed_study(scenario, reals, workers: int, scheduler):
    from bridgesim.studies.study import run_study

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        results = run_study(
            [scenario], ["W", "T", "WT"], reals, tmp, workers=workers, progress=False, scheduler=scheduler
        )
        return time.perf_counter() - t0, results


def publish_cost(scenario) -> float:
    """Seconds to publish one staged run of ``scenario`` (WT, realisation 0) into a folder."""
    from bridgesim.results.storage import publish, staging_folder
    from bridgesim.studies.realisation import run_realisation

    with tempfile.TemporaryDirectory() as tmp:
        staging = staging_folder(tmp)
        run_realisation(scenario, "WT", 0, staging)
        t0 = time.perf_counter()
        publish(staging, tmp, scenario.case, "WT", 0)
        return time.perf_counter() - t0


def project(
    times: dict,
    n_realisations: int,
    workers: int,
    overhead_s: float,
    startup_s: float,
    trials: int = 20,
    longest_first: bool = True,
):
    """Median makespan [s] of ``n_realisations`` x (W, T, WT) tasks on ``workers``, task
    times drawn from ``times`` (scenario -> measured seconds), longest first or in a
    random order (a scheduler that does not know the lengths)."""
    rng = np.random.default_rng(0)
    spans = []
    for _ in range(trials):
        tasks = np.concatenate([rng.choice(times[s], size=n_realisations) for s in ("W", "T", "WT")])
        tasks = (np.sort(tasks)[::-1] if longest_first else rng.permutation(tasks)) + overhead_s
        free = [startup_s] * workers
        heapq.heapify(free)
        for t in tasks:
            heapq.heappush(free, heapq.heappop(free) + t)
        spans.append(max(free))
    return float(np.median(spans))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--realisations", type=int, default=2)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--times-from", help="results folder whose case-3 runs give the task times of the projection")
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    from bridgesim.config import load_scenario
    from bridgesim.studies.study import run_study

    case3 = load_scenario(ROOT / "scenarios" / "case3.toml", overrides={"duration_s": args.duration})
    reals = list(range(args.realisations))
    with tempfile.TemporaryDirectory() as tmp:  # compile once (the workers load the cache)
        smoke = load_scenario(ROOT / "scenarios" / "smoke.toml", overrides={"duration_s": 1.0})
        run_study([smoke], ["WT"], [0], tmp, progress=False)
    n_runs = 3 * len(reals)
    print(f"Case 3: W, T, WT x {len(reals)} realisations x {args.duration:.0f} s = {n_runs} runs a study")

    walls, measured = {}, []
    for workers in (1, 2):
        t_start = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
        client = Client(cluster)
        startup = time.perf_counter() - t_start
        wall, results = timed_study(case3, reals, workers, client)
        measured += results
        peaks = client.run(_peak_rss_mib)
        walls[workers] = wall
        print(
            f"  Dask, {workers} worker(s): {wall:6.1f} s ({n_runs / wall * 60:5.2f} runs/min; cluster start "
            f"{startup:.1f} s); worker peak memory {max(peaks.values()):.0f} MiB"
        )
        print(f"RESULT dask_runs_per_min_{workers}w {n_runs / wall * 60:.2f}")
        print(f"RESULT dask_worker_peak_mib_{workers}w {max(peaks.values()):.0f}")
        if workers == 2:
            n_noop = 400
            t0 = time.perf_counter()
            client.gather(client.map(_noop, range(n_noop), pure=False))
            per_task = (time.perf_counter() - t0) * workers / n_noop
            print(f"  Dask scheduling overhead: {1e3 * per_task:.2f} ms per task ({n_noop} empty tasks, 2 workers)")
            print(f"RESULT dask_overhead_ms_per_task {1e3 * per_task:.2f}")
        client.close()
        cluster.close()
    pool_wall, _ = timed_study(case3, reals, 2, None)
    print(f"  process pool, 2 workers: {pool_wall:6.1f} s; Dask / pool = {walls[2] / pool_wall:.3f}")
    print(f"  speed-up 2 workers / 1 worker (Dask): {walls[1] / walls[2]:.2f}")
    print(f"RESULT dask_over_pool_2w {walls[2] / pool_wall:.3f}")
    publish_s = publish_cost(load_scenario(ROOT / "scenarios" / "smoke.toml"))
    print(f"  publishing a staged run (rename of every partition): {1e3 * publish_s:.1f} ms")

    times = {s: [r.wall_s for r in measured if r.scenario == s] for s in ("W", "T", "WT")}
    source = "these runs"
    if args.times_from:
        from bridgesim.results.tables import read_table

        runs = read_table(args.times_from, "runs", case=3)
        times = {s: runs.loc[runs["scenario"] == s, "wall_s"].to_list() for s in ("W", "T", "WT")}
        source = f"{args.times_from} ({len(runs)} case-3 runs)"
    for s in ("W", "T", "WT"):
        v = times[s]
        print(
            f"  task time {s:>2}: median {statistics.median(v):6.1f} s "
            f"(min {min(v):.1f}, max {max(v):.1f}), n = {len(v)}"
        )
    overhead = per_task + publish_s
    compile_s = 40.0  # the first run's compile on a worker with a cold numba cache (docs/performance.md)
    print(f"projection of 1,000 realisations of Case 3 (W, T, WT each) from the task times of {source}:")
    serial = sum(statistics.mean(times[s]) for s in times) * 1000
    for workers in (8, 64, 512):
        arrays = {s: np.asarray(v) for s, v in times.items()}
        span = project(arrays, 1000, workers, overhead, compile_s)
        shuffled = project(arrays, 1000, workers, overhead, compile_s, longest_first=False)
        print(
            f"  {workers:>3} workers: {span / 60:7.1f} min ({span / 3600:5.2f} h); efficiency "
            f"{serial / (workers * span):.2f}; in a random order {shuffled - span:+.0f} s"
        )
        print(f"RESULT projected_1000_case3_{workers}w_min {span / 60:.1f}")


if __name__ == "__main__":
    main()
