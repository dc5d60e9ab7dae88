"""A study's runs on a Dask cluster: one task per run (or per T and WT pair of a
realisation, on one SUMO session), written by the worker itself.

:func:`bridgesim.studies.study.run_study` hands its tasks here when given a ``scheduler`` (an
address, ``"local"`` or a ``distributed.Client``). Each task runs its runs of one realisation
of one scenario on a worker (:func:`run_task`): they are written into a staging folder of
its own and each published into the results location when all are complete, ``runs`` last
(:mod:`bridgesim.results.storage`), and only the runs' small result records go back to the
client. What that gives:

- **the same numbers as a local run**: a task calls the same
  :func:`bridgesim.studies.realisation.run_realisations_together` with the same inputs; BLAS runs on one
  thread in it, as in a local run (and the Dask nanny starts workers with
  ``OMP_NUM_THREADS=1``, ``OPENBLAS_NUM_THREADS=1`` and ``MKL_NUM_THREADS=1``);
- **a worker lost mid-task is harmless**: the scheduler retries the task elsewhere
  (``distributed.scheduler.allowed-failures``, 3 by default); the lost attempt published
  nothing, or published the same bytes under the same names;
- **a client that stops leaves nothing half-done**: on SIGINT or SIGTERM the client sets a
  Dask ``Event`` that tasks read before publishing (a task already running on a cluster
  the client does not own finishes its realisation but publishes nothing), cancels what
  has not started, and closes the cluster it started; running the command again resumes
  from the complete runs (their fingerprint, :func:`bridgesim.results.tables.fingerprint`).

One realisation runs at a time in a worker process (libsumo holds one simulation per
process): start workers with one thread each (``dask worker --nthreads 1``, as
``scheduler="local"`` does); a worker with more threads runs its tasks one after another.
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
import uuid

from distributed import WorkerPlugin

__all__ = ["DaskStudy", "check_address", "connect", "run_task"]

#: one realisation at a time in a process: libsumo keeps one simulation per process
_RUN_LOCK = threading.Lock()

#: scheduler value that starts a cluster on this machine
LOCAL = "local"


ALLOWED = "give 'local', a scheduler address such as tcp://10.0.0.1:8786, or a scheduler file (.json)"


def check_address(text: str):
    """Refuse a ``--scheduler`` value that is not 'local', an address or an existing
    scheduler file (before any work), naming it.

    Returns
    -------
    (str, int) or None
        Host and port of a TCP or TLS address (what :func:`_probe` reaches), else None.
    """
    from pathlib import Path

    from ..config import ScenarioError

    if text == LOCAL:
        return None
    if text.endswith(".json"):
        if not Path(text).is_file():
            raise ScenarioError(f"--scheduler {text!r}: scheduler file not found ({ALLOWED})")
        return None
    if "://" not in text and ":" not in text:
        raise ScenarioError(f"--scheduler {text!r}: not an address; {ALLOWED}")
    from distributed.comm.addressing import parse_address, parse_host_port

    try:  # checked here: a Client that fails half-made hangs the interpreter's exit
        protocol, where = parse_address(text)
        return parse_host_port(where) if protocol in ("tcp", "tls") else None
    except ValueError as err:
        raise ScenarioError(f"--scheduler {text!r}: {err}; {ALLOWED}") from None


def _probe(text: str, host: str, port: int, timeout_s: float = 10.0) -> None:
    """A TCP address that accepts no connection is refused here, naming it: a Client that
    fails to connect is left half-made and stalls the interpreter's exit for 40 s."""
    import socket

    from ..config import ScenarioError

    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as err:
        raise ScenarioError(
            f"--scheduler {text!r}: cannot reach the Dask scheduler ({err.strerror or err}); start it "
            "(dask scheduler) or give 'local' for a cluster on this machine"
        ) from None


def connect(scheduler, workers: int = 1):
    """A ``distributed.Client`` for ``scheduler``, and how to let go of what was made for it.

    Parameters
    ----------
    scheduler : str or distributed.Client
        ``"local"``: start a ``LocalCluster`` of ``workers`` processes of one thread each on
        this machine; an address (``tcp://host:8786``) or a scheduler file (``.json``, as
        ``dask scheduler --scheduler-file`` writes) of a running cluster; or a Client of
        the caller's (used as it is, never closed).
    workers : int
        Worker processes of a local cluster.

    Returns
    -------
    (distributed.Client, callable or None)
        The client, and a function that closes the client (and the local cluster) made
        here; None for the caller's own Client. Clients made here are not made the
        default client of the process (no global state left behind).

    Raises
    ------
    ScenarioError
        Not an address, or a scheduler that cannot be reached.
    """
    from distributed import Client

    if isinstance(scheduler, Client):
        return scheduler, None
    from ..config import ScenarioError

    text = str(scheduler).strip()
    if text == LOCAL:
        import logging

        from distributed import LocalCluster

        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port: never clashes with another cluster's 8787
            silence_logs=logging.ERROR,
        )
        client = Client(cluster, set_as_default=False)
        client.register_plugin(_IgnoreInterrupt(), name="bridgesim-ignore-sigint")

        def close():
            try:
                client.close(timeout=10)
            finally:
                cluster.close(timeout=10)

        return client, close
    where = check_address(text)
    if where is not None:
        _probe(text, *where)
    try:
        if text.endswith(".json"):
            client = Client(scheduler_file=text, timeout="20s", set_as_default=False)
        else:
            client = Client(text, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise ScenarioError(
            f"--scheduler {text!r}: cannot reach the Dask scheduler ({err}); start it (dask scheduler) or give "
            "'local' for a cluster on this machine"
        ) from None
    except ValueError as err:  # an unknown protocol, a scheduler file that is not JSON
        raise ScenarioError(f"--scheduler {text!r}: {err}; {ALLOWED}") from None
    return client, lambda: client.close(timeout=10)


def _ignore_interrupt() -> None:
    import signal

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


class _IgnoreInterrupt(WorkerPlugin):
    """Workers of a cluster the study started ignore SIGINT: a ^C reaches the whole process
    group, and the client stops the study (and the cluster) itself."""

    def setup(self, worker):
        _ignore_interrupt()


def _workers(client) -> dict:
    """Every worker's info (newer Dask lists only the first few unless asked for all)."""
    try:
        return client.scheduler_info(n_workers=-1).get("workers", {})
    except TypeError:  # Dask before the n_workers argument
        return client.scheduler_info().get("workers", {})


def _workers_per_host(client) -> int:
    hosts = {}
    for address in _workers(client):
        host = address.rsplit(":", 1)[0]
        hosts[host] = hosts.get(host, 0) + 1
    return max(hosts.values(), default=1)


def run_task(
    scenario_json: str, names, realisation: int, out: str, concurrent_runs: int, stop_event: str, frames_dir=None
):
    """One task on a Dask worker: its runs (one, or the T and WT of a realisation fed by
    one SUMO session) into a staging folder, each published when all are complete.

    Returns the runs' result records (without their model and history), or None when the
    study was stopped before they could be published.
    """
    from ..config import Scenario
    from ..results.storage import publish, staging_folder
    from .realisation import run_realisations_together

    sc = Scenario.model_validate_json(scenario_json)
    with _RUN_LOCK:
        if _stopped(stop_event):
            return None
        staging = staging_folder(out)
        try:
            members = [(sc, name, realisation) for name in names]
            results = run_realisations_together(
                members,
                staging,
                concurrent_runs=concurrent_runs,
                frames_dir=frames_dir,
                memory_limit=_worker_memory_limit(),  # a pair held at once must fit in it
            )
            if _stopped(stop_event):
                return None
            for name in names:
                publish(staging, out, sc.case, name, realisation)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    for result in results:
        result.model = None  # stored with the results; not worth sending back
        result.history = None
    return results


def _worker_memory_limit() -> float | None:
    """The memory limit [B] of the Dask worker running the task (its nanny's
    ``--memory-limit``), or None when it has none or this is not a worker."""
    try:
        from distributed import get_worker

        limit = get_worker().memory_manager.memory_limit
    except Exception:
        return None
    return float(limit) if limit else None


def _stopped(stop_event: str) -> bool:
    """Whether the study's client asked the tasks to stop. An error reaching the
    scheduler is raised (the task fails and is reported), never taken for a stop: a run
    must not vanish without a word."""
    from distributed import Event

    return Event(stop_event).is_set()


class DaskStudy:
    """The runs of one study on a Dask cluster (used by :func:`bridgesim.studies.study.run_study`).

    Parameters
    ----------
    scheduler : str or distributed.Client
        See :func:`connect`.
    workers : int
        Worker processes of a local cluster.
    progress : bool
        A bar over the runs on the client, and the dashboard's address.
    """

    def __init__(self, scheduler, workers: int = 1, progress: bool = True):
        self.client, self._close = connect(scheduler, workers)
        self.progress = progress
        self.stop_event = f"bridgesim-stop-{uuid.uuid4().hex}"
        self.futures = []
        if progress:
            print(f"bridgesim: Dask dashboard at {self.client.dashboard_link}", file=sys.stderr)
            threads = {w.get("nthreads", 1) for w in _workers(self.client).values()}
            if any(t > 1 for t in threads):
                print(
                    "bridgesim: some workers have several threads; each runs one realisation at a time "
                    "(start them with --nthreads 1)",
                    file=sys.stderr,
                )

    def run(self, tasks, on_error) -> list:
        """Submit every task; return the records in task order.

        ``tasks``: (scenario JSON, names, realisation, out, _, frames folder) tuples as the study makes them
        (a list of records per task is returned);
        ``on_error(err, task)``: the error to raise for a task's exception, or None.
        """
        from distributed import Event, as_completed

        Event(self.stop_event, client=self.client).clear()
        concurrent = _workers_per_host(self.client)
        self.futures = [
            self.client.submit(
                run_task,
                t[0],
                t[1],
                t[2],
                t[3],
                concurrent,
                self.stop_event,
                t[5],
                key=f"bridgesim-run-{'+'.join(t[1])}-{t[2]}-{uuid.uuid4().hex[:12]}",
                pure=False,
                retries=0,
            )
            for t in tasks
        ]
        index = {f.key: i for i, f in enumerate(self.futures)}
        results = [None] * len(tasks)
        bar = _bar(sum(len(t[1]) for t in tasks), self.progress)
        finished = as_completed(self.futures, loop=self.client.loop)  # this client's, not a default one
        remaining = len(self.futures)
        try:
            while remaining:
                done = finished.next_batch(block=False)
                if not done:  # short sleeps: SIGINT and SIGTERM reach the study between them
                    time.sleep(0.2)
                    continue
                remaining -= len(done)
                for f in done:
                    i = index[f.key]
                    try:
                        results[i] = f.result()
                    except Exception as err:
                        mapped = on_error(err, tasks[i])
                        if mapped is None:
                            raise
                        raise mapped from None
                    if results[i] is None:  # only a stop makes a task publish nothing
                        raise RuntimeError(
                            f"run {'+'.join(tasks[i][1])} realisation {tasks[i][2]}: its task returned without "
                            "publishing, though the study was not stopped"
                        )
                    if bar is not None:
                        r = results[i][-1]
                        names = "+".join(x.scenario for x in results[i])
                        bar.set_postfix_str(f"case {r.case} {names} r{r.realisation} {r.wall_s:.0f} s")
                        bar.update(len(results[i]))
        except BaseException:
            self.stop()
            raise
        finally:
            if bar is not None:
                bar.close()
        return results

    def stop(self) -> None:
        """Tell running tasks not to publish; cancel the ones not started."""
        from distributed import Event

        try:
            Event(self.stop_event, client=self.client).set()
            self.client.cancel(self.futures, force=True)
        except Exception:
            pass

    def close(self) -> None:
        """Close the client, and with it the cluster, when the study made them (a Client
        passed in stays open)."""
        if self._close is not None:
            self._close()
            self._close = None


def _bar(total: int, show: bool):
    if not show:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="runs", unit="run", file=sys.stderr, dynamic_ncols=True)
