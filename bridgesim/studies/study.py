"""Studies: many realisations of scenario files, on a process pool, resumable.

One realisation of one scenario (W, T or WT) is :func:`bridgesim.studies.realisation.run_realisation`;
a study runs every (scenario file, W/T/WT, realisation) as a separate task, skips the
ones already complete in the results folder (when they come from the same inputs: their
fingerprint), and plans (validates) every one before the first starts. One study writes a
folder at a time (:class:`FolderLock`); SIGINT and SIGTERM stop it within about two
seconds, workers included, and the runs in progress leave nothing
(:class:`StudyInterrupted`).
"""

from __future__ import annotations

import gc
import json
import os
import signal
import socket
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import NamedTuple

from ..config import Scenario, ScenarioError
from ..provenance import code_version
from ..results.integrity import check_run
from ..results.storage import is_url, location, remove_staging
from ..results.tables import (
    WRITE_ERRNOS,
    ResultsFolderError,
    ResultsWriteError,
    complete_runs,
    fingerprint,
    fingerprint_parts,
    remove_temporary_files,
    result_scenario,
    run_complete,
)
from . import progress as _progress
from .inputs import Plan, bridge_model
from .realisation import SCENARIOS, plan, run_realisation, run_realisations_together

__all__ = [
    "SCENARIOS",
    "FolderLock",
    "Plan",
    "ResultsFolderError",
    "ResultsWriteError",
    "StudyInterrupted",
    "StudyResults",
    "parse_realisations",
    "plan",
    "run_realisation",
    "run_study",
]


# ---------------------------------------------------------------------------------------
#: Largest realisation index a study may name (the scenario key ``realisations`` allows 10,000).
MAX_REALISATION = 9_999


def parse_realisations(text: str | None, default_count: int, flag: str = "--realisations") -> list[int]:
    """'0-5', '0,2,4' or '3' -> sorted list of realisation indices.

    Parameters
    ----------
    text : str or None
        The indices: ranges ``a-b`` (inclusive) and single indices, comma-separated.
    default_count : int
        Without ``text``: ``0 .. default_count - 1``.
    flag : str
        How the value is named in error messages.

    Returns
    -------
    list of int
        Distinct indices, each in ``0 .. MAX_REALISATION``.

    Raises
    ------
    ScenarioError
        An empty part (``'0,,1'``), a part that is not a whole number or a range, a
        reversed range, or an index outside ``0 .. MAX_REALISATION``; checked before any
        range is expanded.
    """
    if not text:
        return list(range(default_count))
    allowed = f"allowed: indices 0..{MAX_REALISATION} as 0-5 or 0,2,4"
    parts = [part.strip() for part in text.split(",")]
    if not any(parts):
        raise ScenarioError(f"{flag} {text!r}: no index given ({allowed})")
    out = []
    for k, part in enumerate(parts, start=1):
        if not part:  # '0,,1' is a typo for some list, not surely for 0,1
            raise ScenarioError(f"{flag} {text!r}: part {k} is empty (a comma too many) ({allowed})")
        single = "-" not in part.lstrip("-")  # "3", or a negative index "-1"
        bounds = [part, part] if single else part.split("-", 1)
        try:
            a, b = (int(v) for v in bounds)
        except ValueError:
            raise ScenarioError(f"{flag} {text!r}: {part!r} is not an index or a range ({allowed})") from None
        for v in (a, b):
            if not 0 <= v <= MAX_REALISATION:
                raise ScenarioError(f"{flag} {text!r}: index {v} is outside 0..{MAX_REALISATION} ({allowed})")
        if a > b:
            raise ScenarioError(f"{flag} {text!r}: range {part!r} is reversed ({allowed})")
        out.extend(range(a, b + 1))
    return sorted(set(out))


# ---------------------------------------------------------------------------------------
def run_task_runs(task, progress: bool, concurrent_runs: int | None = None):
    """The runs of one task, a list of results: one run, or the runs that one SUMO session
    feeds (:func:`bridgesim.studies.realisation.run_realisations_together`).
    ``concurrent_runs``: the runs sharing the machine (default: the task's workers)."""
    scenario_json, names, realisation, out_dir, workers, frames_dir = task
    sc = Scenario.model_validate_json(scenario_json)
    members = [(sc, name, realisation) for name in names]
    concurrent = workers if concurrent_runs is None else concurrent_runs
    return run_realisations_together(
        members, out_dir, progress=progress, concurrent_runs=concurrent, frames_dir=frames_dir
    )


def _label(task) -> str:
    """``case 3 T+WT realisation 0``: the runs of a task, for messages."""
    return f"case {json.loads(task[0])['case']} {'+'.join(task[1])} realisation {task[2]}"


def _task(args):
    global _in_task
    if _stopped is not None:  # told to stop: start nothing more
        _leave_worker()
    _in_task = True
    try:
        results = run_task_runs(args, _progress.in_worker())
    except BaseException:
        # StudyInterrupted, or what a library made of it when the signal landed in its
        # code (pyarrow turns an exception raised while it checks for signals into its own)
        if _stopped is None:
            raise
    else:
        for result in results:
            result.model = None  # stored with the results; not worth pickling back from every worker
        return results
    finally:
        _in_task = False
    # stopped: the run has aborted its writers and closed SUMO (its run folder with it)
    _leave_worker()


def _leave_worker() -> None:
    """End a stopped worker: collect what the interruption left unreferenced (temporary
    folders), let the progress messages out (one cut short would stall the main process's
    reader), exit with 128 + the signal."""
    gc.collect()
    queue = getattr(_progress, "_worker_queue", None)
    if queue is not None:
        try:
            queue.close()
            queue.join_thread()
        except Exception:
            pass
    os._exit(128 + (_stopped[1] if _stopped else signal.SIGTERM))


# ---------------------------------------------------------------------------------------
# stopping: signals, workers, the folder lock
# ---------------------------------------------------------------------------------------
#: seconds the workers get to abort their runs after SIGTERM, before SIGKILL
STOP_GRACE_S = 1.5

#: the lock file of a results folder (a dot name: dataset readers skip it)
LOCK_NAME = ".bridgesim.lock"


class StudyInterrupted(KeyboardInterrupt):
    """A study stopped by SIGINT or SIGTERM; the runs in progress left nothing.

    Attributes
    ----------
    signum : int
        The signal.
    complete : int
        Runs of the study complete in the folder (skipped ones included).
    out_dir : str or None
        The results folder.
    """

    def __init__(self, signum: int, complete: int = 0, out_dir=None):
        super().__init__(signum)
        self.signum, self.complete, self.out_dir = int(signum), complete, out_dir

    @property
    def exit_code(self) -> int:
        """128 + the signal number: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name


_stopped = None  # (time.monotonic, signal) of the stop signal acted on, else None
_in_task = False  # a pool worker is running a realisation

#: seconds after which a worker that has not left since its SIGTERM leaves at once (the
#: exception can be lost when the signal lands in a ``__del__`` or a finaliser)
WORKER_EXIT_S = 3.0


def _in_finaliser(frame) -> bool:
    """Whether ``frame`` runs inside a ``__del__`` or a weakref finaliser, where an exception
    raised would be printed as "Exception ignored" and lost."""
    while frame is not None:
        code = frame.f_code
        if code.co_name == "__del__" or code.co_filename.endswith("weakref.py"):
            return True
        frame = frame.f_back
    return False


def _deliver_later(signum: int, delay_s: float = 0.02) -> None:
    """Send ``signum`` to this process again shortly (out of the finaliser by then)."""
    timer = threading.Timer(delay_s, os.kill, args=(os.getpid(), signum))
    timer.daemon = True
    timer.start()


def _main_signal(signum, frame):
    global _stopped
    if _in_finaliser(frame):
        _deliver_later(signum)
        return
    # a repeat soon after the first is ignored while the runs abort; a later one raises
    # again (the first may have been lost)
    if _stopped is not None and time.monotonic() - _stopped[0] < 1.0:
        return
    _stopped = (time.monotonic(), signum)
    raise StudyInterrupted(signum)


def _worker_signal(signum, frame):
    """A worker's SIGTERM: abort the run in progress (writers, SUMO), or leave when idle."""
    global _stopped
    if _stopped is not None:
        return
    if _in_finaliser(frame):
        _deliver_later(signum)
        return
    _stopped = (time.monotonic(), signum)
    backstop = threading.Timer(WORKER_EXIT_S, os._exit, args=(128 + signum,))
    backstop.daemon = True
    backstop.start()
    if _in_task:
        raise StudyInterrupted(signum)
    _leave_worker()  # idle: nothing to abort


@contextmanager
def _interruptible():
    """While the study runs, SIGINT and SIGTERM raise :class:`StudyInterrupted` (once)."""
    global _stopped
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _stopped = None
    saved = {s: signal.signal(s, _main_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
        _stopped = None


@contextmanager
def _sigint_ignored():
    """Workers started meanwhile inherit SIGINT ignored (a ^C reaches the whole process
    group; the main process handles it and stops the workers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, saved)


def _init_worker(parent_pid: int, progress_args: tuple) -> None:
    """Pool initializer: SIGTERM aborts the run cleanly, and the worker dies with its parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_signal)
    _progress.init_worker(*progress_args)
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            PR_SET_PDEATHSIG = 1
            armed = ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent_pid,), name="bridgesim-parent", daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os.kill(os.getpid(), signal.SIGTERM)


def _watch_parent(parent_pid: int, every_s: float = 0.5) -> None:
    while os.getppid() == parent_pid:
        time.sleep(every_s)
    os.kill(os.getpid(), signal.SIGTERM)


def _stop_workers(pool, procs) -> None:
    """SIGTERM the workers ``procs`` (they abort their runs and start no other), SIGKILL
    those still alive after :data:`STOP_GRACE_S`."""
    from multiprocessing.connection import wait as wait_for

    # nothing is cancelled: the pool's own thread marks every pending future broken when
    # the workers go (a future cancelled meanwhile makes that thread fail with a traceback
    # on Python 3.11), and a stopped worker starts no further run (_task)
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False)
    sentinels = {}
    for p in procs:
        try:
            os.kill(p.pid, signal.SIGTERM)
            sentinels[p.sentinel] = p
        except (ProcessLookupError, ValueError, TypeError):
            pass
    deadline = time.monotonic() + STOP_GRACE_S
    while sentinels and (left := deadline - time.monotonic()) > 0:
        for ready in wait_for(list(sentinels), timeout=left):
            sentinels.pop(ready)
    for p in sentinels.values():
        try:
            os.kill(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if manager is not None:
        manager.join(timeout=1.0)


class FolderLock:
    """An advisory lock on a results folder: one study writes a folder at a time.

    ``fcntl.flock`` on ``OUT/.bridgesim.lock``, which holds the holder's pid, host and
    start time (JSON) for the message that refuses a second study. The kernel releases the
    lock when its holder dies, so a stale lock file is simply taken over. Where ``fcntl``
    is missing (Windows) there is no lock.

    Parameters
    ----------
    out_dir : path-like
        The results folder (it must exist).
    """

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / LOCK_NAME
        self.fd = None

    def acquire(self) -> FolderLock:
        try:
            import fcntl
        except ImportError:
            return self
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise ResultsFolderError(
                f"--out {self.out_dir}: cannot write into the folder ({err.strerror}); give a folder you can write to"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = self._holder(fd)
            os.close(fd)
            raise ResultsFolderError(
                f"--out {self.out_dir}: another study is writing into this folder (pid {holder.get('pid', '?')} on "
                f"{holder.get('host', '?')}, since {holder.get('started', '?')}); one study writes a folder at a "
                "time: wait for it to finish, or give another --out folder"
            ) from None
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%d %H:%M:%S %z")}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(info).encode(), 0)
        except OSError as err:
            os.close(fd)
            raise ResultsFolderError(
                f"--out {self.out_dir}: cannot write into the folder ({err.strerror}); give a folder you can write to"
            ) from None
        self.fd = fd
        return self

    @staticmethod
    def _holder(fd) -> dict:
        try:
            return json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        except (OSError, ValueError):
            return {}

    def release(self) -> None:
        if self.fd is None:
            return
        import fcntl

        try:
            os.ftruncate(self.fd, 0)
        except OSError:
            pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


# ---------------------------------------------------------------------------------------
# checks before any run
# ---------------------------------------------------------------------------------------
def _check_out_dir(out: Path) -> None:
    """Refuse a results folder that is a file, lies under a file, or cannot be written."""
    try:
        _check_out_path(out)
    except OSError as err:  # a name too long for the file system, a loop of links, ...
        what = err.strerror or str(err)
        raise ResultsFolderError(f"--out {out}: not a usable folder path ({what}); give another") from None


def _check_out_path(out: Path) -> None:
    if out.exists():
        if not out.is_dir():
            raise ResultsFolderError(f"--out {out}: is a file, not a folder; give a folder path (created if missing)")
        if not os.access(out, os.W_OK | os.X_OK):
            raise ResultsFolderError(f"--out {out}: the folder is not writable; give a folder you can write to")
        return
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ResultsFolderError(f"--out {out}: {parent} is a file, so the folder cannot be made; give a folder path")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ResultsFolderError(f"--out {out}: cannot create the folder in {parent} (not writable); give another")


def _flat(data, prefix="") -> dict:
    if isinstance(data, dict):
        out = {}
        for key, value in data.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: data}


def _scenario_differences(old: dict, new: dict, there="there", here="here", limit: int = 4) -> list[str]:
    a, b = _flat(old), _flat(new)
    keys = sorted(k for k in a.keys() | b.keys() if a.get(k, "(unset)") != b.get(k, "(unset)"))
    diffs = [f"{k} = {a.get(k, '(unset)')!r} {there}, {b.get(k, '(unset)')!r} {here}" for k in keys[:limit]]
    if len(keys) > limit:
        diffs.append(f"{len(keys) - limit} more key(s)")
    return diffs


def _run_differences(recorded: dict, parts: dict, scenario: Scenario) -> list[str]:
    """What differs between a complete run's recorded inputs and this study's."""
    old = recorded["parts"]
    if not old:
        return [f"the run was written by bridgesim {recorded['version']}, before runs recorded their inputs"]
    diffs = []
    if old.get("scenario") != parts["scenario"]:
        found = _scenario_differences(result_scenario(recorded["scenario_json"]), result_scenario(scenario))
        diffs += found or [
            "the content of a coefficients file (aero.coefficients_file or vehicles.aero_coefficients_file)"
        ]
    if old.get("model") != parts["model"]:
        diffs.append(f"the bridge model's arrays (model-{old.get('model')} there, model-{parts['model']} here)")
    if old.get("code") != parts["code"]:
        diffs.append(f"the code version ({old.get('code')} there, {parts['code']} here)")
    return diffs


def _repairing(out, check) -> None:
    """Say that a damaged run is run again; remove a damaged model file so that it is rewritten."""
    print(f"bridgesim: {check.label} is damaged ({'; '.join(check.problems)}); running it again", file=sys.stderr)
    for rel in check.damaged_files:
        if rel.startswith("models/"):  # shared by runs, and written only when missing
            location(out).remove(rel)


def _check_cases(scenarios: list[Scenario], sources) -> None:
    """Refuse two scenarios of one case whose result-relevant content differs."""
    seen = {}
    for i, sc in enumerate(scenarios):
        label = sources[i] if sources is not None and i < len(sources) else f"scenario {i + 1} ({sc.name!r})"
        data = result_scenario(sc)
        if sc.case in seen:
            first, first_data = seen[sc.case]
            diffs = _scenario_differences(first_data, data, "in the first", "in the second")
            if diffs:
                listed = "; ".join(diffs)
                raise ScenarioError(
                    f"{first} and {label} both have case = {sc.case} but differ ({listed}); the runs of one case "
                    "must come from the same inputs: give one of them another case, or run them into separate --out "
                    "folders"
                )
        else:
            seen[sc.case] = (label, data)


def _write_error(err: BaseException, out_dir, task) -> ResultsWriteError | None:
    """A disk or folder failure of a run as one message naming the run and the folder."""
    if not isinstance(err, OSError):
        return None
    text = str(err)
    if err.errno not in WRITE_ERRNOS and "No space left" not in text and "Disk quota" not in text:
        return None
    what = err.strerror or text
    return ResultsWriteError(
        f"run {_label(task)}: writing into {out_dir} failed ({what}); no incomplete run is "
        "left and complete runs stay. Free space or make the folder writable (or give another --out), then run the "
        "same command again: it resumes"
    )


class StudyResults(list):
    """The results of the runs that ran (a list of RealisationResult, in task order).

    Attributes
    ----------
    skipped : int
        Runs skipped as already complete in the folder (same inputs, files intact).
    repaired : list of str
        Complete runs found damaged (:mod:`bridgesim.results.integrity`) and run again.
    out_dir : str
        The results folder.
    """

    skipped: int = 0
    out_dir: str = ""
    repaired: list = []


# ---------------------------------------------------------------------------------------
def run_study(
    scenarios: list[Scenario],
    names=None,
    realisations=None,
    out_dir="results",
    workers: int = 1,
    resume: bool = True,
    progress: bool = True,
    sources=None,
    scheduler=None,
    share_traffic: bool = True,
    frames_dir=None,
) -> StudyResults:
    """Every (scenario file, W/T/WT, realisation) run; complete runs are skipped (resume).

    Each run is a task, but for the T and WT runs of one realisation, which see the same
    traffic: they are one task, fed by one SUMO session in lockstep
    (:func:`bridgesim.studies.realisation.run_realisations_together`; the numbers are those
    of separate runs). With ``workers > 1`` the tasks go to a process pool (one libsumo per
    process; spawn so that no simulation state is inherited). Before the first run
    starts: the results folder is checked and locked (one study per folder), every run of
    every scenario is planned (validated), and the complete runs found in the folder are
    checked to come from the same inputs (their fingerprint). SIGINT and SIGTERM stop the
    study within about two seconds, workers included, leaving nothing of the runs in
    progress (:class:`StudyInterrupted`).

    Parameters
    ----------
    scenarios : list of Scenario
        Scenarios of one case must have the same result-relevant content.
    names : sequence of {"W", "T", "WT"}, optional
        Default: each scenario's own ``scenarios`` list.
    realisations : sequence of int or dict, optional
        Default: each scenario's ``0 .. realisations - 1``; a dict maps a case to its own
        indices (cases it lacks run nothing).
    out_dir : path-like
        The results folder (created if missing).
    workers : int
        Parallel processes.
    resume : bool
        Skip runs already complete in ``out_dir`` (refused when their inputs differ);
        False runs them again over the old ones.
    progress : bool
        Progress bars.
    sources : sequence of str, optional
        The scenarios' file names, for messages.
    scheduler : str or distributed.Client, optional
        Run on Dask (:mod:`bridgesim.studies.distributed`): ``"local"`` (a cluster of ``workers``
        processes on this machine), a scheduler address or scheduler file, or a Client of
        the caller's. Default: this machine's process pool. ``out_dir`` may then also be an
        fsspec URL (:mod:`bridgesim.results.storage`).
    share_traffic : bool
        Feed the T and WT runs of a realisation from one SUMO session (default); False runs
        each with its own (the same numbers, SUMO's cost twice).
    frames_dir : path-like, optional
        A folder of recorded traffic frames shared with other studies of the same traffic
        (the attribution's steps): a task whose traffic was recorded there replays it, one
        whose traffic was not records it
        (:func:`bridgesim.studies.realisation.run_realisations_together`). A local or
        shared folder.

    Returns
    -------
    StudyResults
        One RealisationResult per run that ran (skipped runs give none), in task order;
        ``.skipped`` counts the runs skipped as complete.

    Raises
    ------
    ResultsFolderError
        The folder is a file or not writable, another study holds it, or it holds
        complete runs made from other inputs (resume).
    ResultsWriteError
        A run could not write (disk full, ...): names the run and the folder.
    StudyInterrupted
        SIGINT or SIGTERM.
    ScenarioError
        A run does not plan, or two scenarios of one case differ.
    """
    remote = is_url(out_dir)
    if remote and scheduler is None:
        raise ResultsFolderError(
            f"--out {out_dir}: a URL is written by Dask workers; give --scheduler (local, or a scheduler address) "
            "or a folder path"
        )
    from ..results.storage import LocationError

    try:
        loc = location(out_dir)  # a file:// URL is a local folder too
    except LocationError as err:
        raise ResultsFolderError(str(err)) from None
    out = str(out_dir) if remote else loc.local
    if not remote:
        _check_out_dir(out)
        if scheduler is not None:  # workers elsewhere resolve a relative path against their own folder
            out = out.absolute()
    planned, to_run, seen = [], [], set()
    fingerprints = {}
    for i, sc in enumerate(scenarios):
        for name in names if names is not None else sc.scenarios:
            if isinstance(realisations, dict):
                indices = realisations.get(sc.case, ())
            else:
                indices = realisations if realisations is not None else range(sc.realisations)
            for r in indices:
                plan(sc, name, r)
                if (sc.case, name, r) in seen:  # the same run asked for twice
                    continue
                seen.add((sc.case, name, r))
                planned.append((i, sc, name, r))
    _check_cases(scenarios, sources)
    try:
        location(out).makedirs()
    except OSError as err:
        what = err.strerror or err
        raise ResultsFolderError(f"--out {out}: cannot create the folder ({what}); give another") from None
    # a URL has no lock: one study writes into it at a time (docs/distributed.md)
    with nullcontext() if remote else FolderLock(out):
        if not remote:
            remove_temporary_files(out)  # of a study that was killed (the lock is ours now)
            remove_staging(out)
        stale, damaged = [], []
        skipped = 0
        for i, sc, name, r in planned:
            if run_complete(out, sc.case, name, r):
                if not resume:
                    pass
                else:
                    if i not in fingerprints:
                        fingerprints[i] = fingerprint_parts(sc, bridge_model(sc), code_version())
                    parts = fingerprints[i]
                    # one read of its runs row and one hash of its files: a run of other inputs
                    # is refused whatever its files hold; one of the same inputs is skipped only
                    # when they are what it wrote, and redone otherwise (as when the row itself
                    # does not read)
                    check = check_run(out, sc.case, name, r)
                    if check.recorded is not None and check.recorded["fingerprint"] != fingerprint(parts):
                        stale.append((sc, name, r, _run_differences(check.recorded, parts, sc)))
                    elif check.damaged:
                        damaged.append(check)
                    else:
                        skipped += 1
                        continue
            to_run.append((sc.model_dump_json(), name, r))
        # complete runs of the same cases that this study does not touch must come from the
        # same inputs too: W+T and the statistics across realisations combine them
        touched = {(sc.case, name, r) for _, sc, name, r in planned}
        elsewhere = []
        for i, sc in enumerate(scenarios):
            for name, r in complete_runs(out, sc.case):
                if (sc.case, name, r) in touched:
                    continue
                touched.add((sc.case, name, r))
                if i not in fingerprints:
                    fingerprints[i] = fingerprint_parts(sc, bridge_model(sc), code_version())
                check = check_run(out, sc.case, name, r, checksums=False)
                if check.recorded is not None and check.recorded["fingerprint"] != fingerprint(fingerprints[i]):
                    stale.append((sc, name, r, _run_differences(check.recorded, fingerprints[i], sc)))
                elif check.damaged:
                    elsewhere.append(check)
        # absolute, as ``out``: workers elsewhere resolve a relative path against their own folder
        frames = None if frames_dir is None else str(Path(frames_dir).absolute())
        tasks, positions = _tasks(to_run, str(out), workers, share_traffic, frames)
        if stale:
            sc, name, r, diffs = stale[0]
            raise ResultsFolderError(
                f"--out {out}: {len(stale)} complete run(s) there were made from other inputs than this command's; "
                f"case {sc.case} {name} realisation {r}: {'; '.join(diffs)}. One folder holds the runs of one set "
                "of inputs per case: give a new --out folder, or pass --no-resume to run them again over the old "
                "ones (runs of the case that this command does not run must then be removed or rerun)"
            )
        for check in elsewhere:  # not this command's to redo; its readers will refuse the folder
            print(
                f"bridgesim: {check.label} in {out} is damaged ({'; '.join(check.problems)}) and this command does "
                f"not run it; repair it with bridgesim check {out} --repair",
                file=sys.stderr,
            )
        for check in damaged:
            _repairing(out, check)
        results = StudyResults()
        results.skipped, results.out_dir = skipped, str(out)
        results.repaired = [check.label for check in damaged]
        stopped = None
        try:
            with _interruptible():
                try:
                    if scheduler is None:
                        per_task = _run_tasks(tasks, out, workers, progress)
                    else:
                        per_task = _run_on_dask(tasks, out, scheduler, workers, progress)
                    results.extend(_in_run_order(per_task, positions))
                except BaseException as err:
                    # StudyInterrupted, or what a library made of it (pyarrow)
                    stopped = err.signum if isinstance(err, StudyInterrupted) else (_stopped or (0, None))[1]
                    if stopped is None:
                        raise
        finally:
            if stopped is not None and not remote:
                remove_temporary_files(out)
            if scheduler is not None and not remote:
                # attempts of lost workers; a task still writing into its folder (a worker
                # thought lost, on a cluster the study does not own) then fails to publish:
                # publish refuses a staged run that lacks a table
                remove_staging(out)
        if stopped is not None:
            complete = sum(run_complete(out, sc.case, name, r) for _, sc, name, r in planned)
            raise StudyInterrupted(stopped, complete, str(out)) from None
    return results


def _tasks(to_run, out: str, workers: int, share_traffic: bool, frames_dir=None):
    """The study's tasks: (scenario JSON, names, realisation, out, workers, frames_dir), the T and WT
    runs of one scenario and realisation in one task (``share_traffic``), every other run
    in a task of its own; and the positions in ``to_run`` of each task's runs."""
    grouped: dict = {}  # key -> (scenario JSON, realisation, [(position, name), ...]), first seen first
    for pos, (scenario_json, name, r) in enumerate(to_run):
        key = (scenario_json, r) if share_traffic and name in ("T", "WT") else pos
        grouped.setdefault(key, (scenario_json, r, []))[2].append((pos, name))
    tasks = [
        (scenario_json, tuple(name for _, name in runs), r, out, workers, frames_dir)
        for scenario_json, r, runs in grouped.values()
    ]
    positions = [[pos for pos, _ in runs] for _, _, runs in grouped.values()]
    return tasks, positions


def _in_run_order(per_task, positions) -> list:
    """The tasks' results (a list per task) in the order of the runs they came from."""
    ordered = [None] * sum(map(len, positions))
    for results, where in zip(per_task, positions):
        for result, pos in zip(results, where):
            ordered[pos] = result
    return ordered


def _run_on_dask(tasks, out, scheduler, workers: int, progress: bool) -> list:
    from .distributed import DaskStudy

    if not tasks:
        return []
    study = DaskStudy(scheduler, workers, progress)
    try:
        return study.run(tasks, lambda err, task: _write_error(err, out, task) or _lost_error(err, task))
    finally:
        study.close()


def _lost_error(err: BaseException, task) -> ResultsWriteError | None:
    """A run whose workers kept dying (Dask's KilledWorker) as one message naming the run."""
    if type(err).__name__ != "KilledWorker":
        return None
    return ResultsWriteError(
        f"run {_label(task)}: the Dask workers running it died repeatedly ({err}); no incomplete "
        "run is left and complete runs stay. Look at the workers' logs (memory limit?), then run the same "
        "command again: it resumes"
    )


def _run_tasks(tasks, out, workers: int, progress: bool) -> list:
    if workers <= 1 or len(tasks) <= 1:
        results = []
        if progress and tasks:
            _progress.compile_notice()  # before the run's set-up compiles its first kernels
        for t in tasks:
            try:
                results.append(run_task_runs(t, progress, concurrent_runs=1))  # the only runs on the machine
            except OSError as err:
                mapped = _write_error(err, out, t)
                if mapped is None:
                    raise
                raise mapped from None
        return results
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    results = [None] * len(tasks)
    # a bar over the runs and one per running realisation, drawn here (bridgesim.studies.progress)
    with _progress.StudyBars(sum(len(t[1]) for t in tasks), workers, progress, ctx) as bars:
        pool = ProcessPoolExecutor(workers, ctx, initializer=_init_worker, initargs=(os.getpid(), bars.initargs))
        procs = []
        try:
            with _sigint_ignored():
                futures = [pool.submit(_task, t) for t in tasks]
            procs = list(pool._processes.values())  # all started by now (spawn: one per submit)
            index = {f: i for i, f in enumerate(futures)}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for f in done:
                    try:
                        results[index[f]] = f.result()
                    except OSError as err:
                        mapped = _write_error(err, out, tasks[index[f]])
                        if mapped is None:
                            raise
                        raise mapped from None
        except BaseException as err:
            if isinstance(err, StudyInterrupted) or _stopped is not None:
                _stop_workers(pool, procs or list((pool._processes or {}).values()))
                raise
            try:  # runs in progress finish; the others do not start
                pool.shutdown(wait=True, cancel_futures=True)
            except StudyInterrupted:
                _stop_workers(pool, procs)
                raise
            raise
        pool.shutdown(wait=True)
    return results


# ---------------------------------------------------------------------------------------
# until enough realisations have run
# ---------------------------------------------------------------------------------------
class PrecisionTarget(NamedTuple):
    """When a study has run enough realisations (:func:`run_study_until`).

    Attributes
    ----------
    quantity : str
        An ``envelopes`` extreme (:data:`bridgesim.analysis.extremes.QUANTITIES`), e.g. ``h_max``.
    precision : str or float
        Half-width of the fractile's confidence band: '5%' of the fractile, or a number in
        the quantity's unit.
    p : float
        The fractile.
    confidence : float
        The band's two-sided confidence.
    x : float
        Where [m] (the nearest envelope point).
    scenario : {"W", "T", "WT"}
        Whose extremes.
    """

    quantity: str = "h_max"
    precision: str | float = "5%"
    p: float = 0.95
    confidence: float = 0.90
    x: float = 1347.0
    scenario: str = "WT"


def run_study_until(
    scenarios: list[Scenario],
    target: PrecisionTarget,
    names=None,
    out_dir="results",
    max_realisations: int = 200,
    batch: int = 6,
    on_wave=None,
    **study_kw,
):
    """Keep running realisations until the target's band is as narrow as asked, or a cap.

    Realisations run in waves, each case on its own: a case whose band of
    ``target.p`` fractile at ``target.x`` has reached ``target.precision`` (at
    ``target.confidence``, :func:`bridgesim.analysis.extremes.extreme_statistics`) gets no more. The
    next wave runs the case up to the projected count (rounded up to a multiple of
    ``batch``, at least ``batch`` more) or the cap. The decisions depend only on the
    results, never on how many workers ran them, so the same seeds give the same runs.

    Parameters
    ----------
    scenarios : list of Scenario
    target : PrecisionTarget
    names : sequence of {"W", "T", "WT"}, optional
        What each realisation runs (default: each scenario's list; it must include
        ``target.scenario``).
    out_dir : path-like
    max_realisations : int
        Cap on realisations per case.
    batch : int
        Realisations a wave adds at least, and the step the counts are rounded to.
    on_wave : callable, optional
        Called with each wave's statistics (a DataFrame row per case).
    **study_kw
        Passed to :func:`run_study` (workers, scheduler, progress, sources, resume).

    Returns
    -------
    pandas.DataFrame
        The final statistics per case, with ``reason``: "precise" or "cap".
    """
    import pandas as pd

    from ..analysis.extremes import MIN_REALISATIONS, extreme_statistics, parse_precision

    parse_precision(target.precision)  # a bad value is named before anything runs
    if batch < 1 or max_realisations < MIN_REALISATIONS:
        raise ScenarioError(
            f"batch {batch}, max_realisations {max_realisations}: allowed batch >= 1 and max_realisations >= "
            f"{MIN_REALISATIONS}"
        )
    for sc in scenarios:
        runs = names if names is not None else sc.scenarios
        if target.scenario not in runs:
            raise ScenarioError(
                f"--until {target.quantity}: its scenario {target.scenario} is not among the runs ({', '.join(runs)})"
            )
    if is_url(out_dir):
        raise ResultsFolderError(
            f"--out {out_dir}: a study that runs until precise reads its results back after every wave; give a "
            "folder (a shared one for a cluster)"
        )
    goal = {sc.case: min(max(sc.realisations, MIN_REALISATIONS), max_realisations) for sc in scenarios}
    final = {}
    scheduler = study_kw.pop("scheduler", None)
    close = None
    if isinstance(scheduler, str):  # one client (and cluster) for every wave
        from .distributed import connect

        scheduler, close = connect(scheduler, study_kw.get("workers", 1))
    try:
        while goal:
            active = [sc for sc in scenarios if sc.case in goal]
            # each case to its own count; complete runs are skipped
            wave = {sc.case: list(range(goal[sc.case])) for sc in active}
            run_study(active, names, wave, out_dir, scheduler=scheduler, **study_kw)
            stats = extreme_statistics(
                out_dir, target.quantity, target.scenario, target.p, target.confidence, target.precision, at=[target.x]
            )
            stats = stats[stats["case"].isin(list(goal))]
            missing = sorted(set(goal) - set(stats["case"]))
            if missing:
                raise ResultsFolderError(
                    f"--out {out_dir}: case {missing[0]} has fewer than {MIN_REALISATIONS} complete {target.scenario} "
                    "runs after its wave; look for failed runs"
                )
            _next_wave(stats, goal, final, max_realisations, batch, on_wave)
            study_kw["resume"] = True  # --no-resume redoes the old runs once, not every wave
    finally:
        if close is not None:
            close()
    table = pd.DataFrame(list(final.values())).drop(columns=["Index"], errors="ignore")
    return table.sort_values("case", ignore_index=True) if not table.empty else table


def _next_wave(stats, goal: dict, final: dict, max_realisations: int, batch: int, on_wave) -> None:
    """Retire the cases that are precise or capped; raise the others' counts."""
    if on_wave is not None:
        on_wave(stats)
    for row in stats.itertuples():
        n = goal[row.case]
        if row.precise or n >= max_realisations:
            final[row.case] = {**row._asdict(), "reason": "precise" if row.precise else "cap"}
            del goal[row.case]
            continue
        wanted = max(int(row.n_needed), n + batch)
        goal[row.case] = min(max_realisations, -(-wanted // batch) * batch)
