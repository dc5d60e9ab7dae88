"""Progress on the terminal: a realisation's step bar, a study's bars, the compile notice.

- :func:`compile_notice`: on a machine whose numba cache holds no compiled kernel yet
  (:func:`kernels_cold`), or none for the deck path a run takes (its unsteady model or
  substep deck step: a specialisation of its own, compiled once), one line on stderr says
  the run compiles them, once per process. :func:`cached_deck_paths` says which of the
  coupled step's specialisations are at hand (``make test``'s warm-up compiles the others).
- :class:`StepBar`: a tqdm bar over a realisation's traffic steps that shows neither rate
  nor ETA until the first step is done: that step compiles the kernel (a minute or two on a
  new machine), and an ETA from it would read hours.
- :class:`StudyBars`: a study on a process pool draws, in the main process, one bar over
  the runs and one bar per running realisation (a slot per worker), and a line per finished
  run. Workers draw nothing themselves: their realisations' bars (:func:`step_bar` in a
  worker started with :func:`init_worker`) send their counts through a multiprocessing
  queue, and a thread of the main process draws them.

Only drawing happens here; nothing of it reaches the results.
"""

from __future__ import annotations

import itertools
import os
import sys
import threading
import time

__all__ = [
    "COMPILE_NOTICE",
    "READ_ONLY_COMPILE_NOTICE",
    "StepBar",
    "StudyBars",
    "cached_deck_paths",
    "compile_notice",
    "in_worker",
    "init_worker",
    "kernels_cold",
    "step_bar",
]

COMPILE_NOTICE = "bridgesim: compiling the numerical kernels for this machine (once, up to a minute or two)..."

#: the notice when numba's cache cannot be written (``{folder}``: ``NUMBA_CACHE_DIR``): the
#: kernels it lacks are compiled for this process only, on every run
READ_ONLY_COMPILE_NOTICE = (
    "bridgesim: compiling the numerical kernels in memory for this process (up to a minute or two, on every run): "
    "the kernel cache {folder} is read-only and lacks them for this version, machine or deck path; to compile once, "
    "set NUMBA_CACHE_DIR (or XDG_CACHE_HOME) to a writable folder"
)

#: the bar's format until the first step is done: no rate, no ETA
WAITING_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]"

_noticed = False
_worker_queue = None  # set in a pool worker by init_worker


def _advance_signatures() -> list:
    """The signatures of :func:`bridgesim.solver.kernel.advance` at hand without compiling:
    compiled in this process, or in numba's cache (``NUMBA_CACHE_DIR``, set by
    ``bridgesim``'s ``__init__``) under a key this process would load (these sources, this
    machine's processor and numba: one index holds the entries of every processor that
    saved into it). Raises whatever numba's internals raise if they moved."""
    from ..solver import kernel

    dispatcher = kernel.advance
    cache = dispatcher._cache
    codegen = dispatcher.targetctx.codegen()
    # the index as numba reads it: empty when missing, or written for other sources
    index = cache._cache_file._load_index()
    loadable = [key[0] for key in index if cache._index_key(key[0], codegen) == key]
    return list(dispatcher.signatures) + loadable


def kernels_cold(deck_paths: tuple | None = None) -> bool:
    """True when no compiled :func:`bridgesim.solver.kernel.advance` is at hand: not compiled in
    this process and not in numba's cache for this machine and these sources. With
    ``deck_paths`` (a run's ``(unsteady_deck, substep_deck)``, as
    :func:`bridgesim.solver.kernel.deck_paths` gives them), True when that path's
    specialisation is not at hand, whatever others are. False when it cannot tell."""
    if deck_paths is not None:
        at_hand = cached_deck_paths()
        return at_hand is not None and tuple(deck_paths) not in at_hand
    try:
        return not _advance_signatures()
    except Exception:  # numba's cache internals moved: say nothing rather than guess
        return False


def cached_deck_paths() -> set | None:
    """The deck paths whose specialisation of :func:`bridgesim.solver.kernel.advance` is at
    hand, compiled in this process or in numba's cache for this machine and these sources:
    a set of ``(unsteady_deck, substep_deck)`` pairs as :func:`bridgesim.solver.kernel.deck_paths`
    gives them (each True or None; read from the last two argument types, whatever the
    others). None when it cannot tell."""
    try:
        from numba.core import types

        signatures = _advance_signatures()
    except Exception:  # numba's cache internals moved: say nothing rather than guess
        return None
    return {tuple(None if isinstance(t, types.NoneType) else True for t in sig[-2:]) for sig in signatures}


def compile_notice(file=None, deck_paths: tuple | None = None) -> bool:
    """Print :data:`COMPILE_NOTICE` (or, with a read-only cache, :data:`READ_ONLY_COMPILE_NOTICE`)
    to stderr once per process if :func:`kernels_cold` (for ``deck_paths``, a run's).

    Returns whether the kernels are cold.
    """
    global _noticed
    cold = kernels_cold(deck_paths)
    if cold and not _noticed:
        _noticed = True
        print(_notice(), file=file or sys.stderr, flush=True)
    return cold


def _notice() -> str:
    """:data:`COMPILE_NOTICE`, or :data:`READ_ONLY_COMPILE_NOTICE` when nothing compiled
    now will be kept (a read-only numba cache, bridgesim.numba_cache)."""
    from ..cache import numba_cache_read_only

    if numba_cache_read_only():
        return READ_ONLY_COMPILE_NOTICE.format(folder=os.environ["NUMBA_CACHE_DIR"])
    return COMPILE_NOTICE


class StepBar:
    """A tqdm bar over a realisation's steps; rate and ETA appear once the first step is done.

    ``update`` counts steps; the first ``warmup`` counts (the frame before the first step and
    the first step, which compiles or loads the kernel) are shown without rate or ETA and
    with ``note`` beside the elapsed time, then the bar restarts its clock at that count.
    Drawn on stderr when it is a terminal (tqdm's ``disable=None``), or always on ``file``.
    """

    def __init__(self, total: int, desc: str, note: str = "", position=None, leave=True, warmup: int = 2, file=None):
        from tqdm import tqdm

        self.warmup = warmup
        self.bar = tqdm(
            total=total,
            desc=desc,
            unit="step",
            mininterval=1.0,
            disable=None if file is None else False,
            file=file,
            bar_format=WAITING_FORMAT,
            position=position,
            leave=leave,
            postfix=note or None,
        )
        self.desc, self.n, self.waiting = desc, 0, True
        self.started = self.first_step_done = time.monotonic()

    def set(self, n: int) -> None:
        """Show ``n`` steps done."""
        bar = self.bar
        if self.waiting and n >= self.warmup:
            self.waiting = False
            self.first_step_done = time.monotonic()
            bar.bar_format = None
            bar.postfix = None
            bar.reset()  # the clock and the rate start after the first step
        if n > self.n:
            bar.update(n - bar.n)
            self.n = n

    def update(self, n: int = 1) -> None:
        self.set(self.n + n)

    def close(self, done: bool = True) -> None:
        self.bar.close()


class _QueueBar:
    """A worker's stand-in for :class:`StepBar`: sends its counts to the main process."""

    _ids = itertools.count()

    def __init__(self, queue, total: int, desc: str, cold: bool, warmup: int = 2):
        self.queue, self.n, self.sent_t = queue, 0, 0.0
        self.warmup = warmup
        self.key = (os.getpid(), next(self._ids))
        queue.put(("start", self.key, desc, total, cold))

    def update(self, n: int = 1) -> None:
        self.n += n
        now = time.monotonic()
        if self.n <= self.warmup or now - self.sent_t >= 0.5:
            self.sent_t = now
            self.queue.put(("set", self.key, self.n))

    def close(self, done: bool = True) -> None:
        self.queue.put(("done" if done else "abort", self.key, self.n))


def init_worker(queue) -> None:
    """Pool initializer: this worker's realisation bars report to ``queue`` (None: no bars)."""
    global _worker_queue
    _worker_queue = queue


def in_worker() -> bool:
    """True in a pool worker whose study draws bars (so its realisations report progress)."""
    return _worker_queue is not None


def step_bar(total: int, desc: str, deck_paths: tuple | None = None):
    """The bar of one realisation: drawn here, or reported to the study's main process.

    In the main process the compile notice comes first (once) when the kernels are cold:
    with ``deck_paths`` (the run's), when its specialisation of the coupled step is not at
    hand.
    """
    if _worker_queue is not None:
        return _QueueBar(_worker_queue, total, desc, kernels_cold(deck_paths))
    cold = compile_notice(deck_paths=deck_paths)
    return StepBar(total, desc, note="compiling the kernels" if cold else "")


class StudyBars:
    """The bars of a study on a process pool, drawn in the main process.

    Position 0 is a bar over the runs; below it one bar per running realisation, in the
    slot of a worker; a finished run leaves a line (``tqdm.write``) and frees its slot.

    Use as a context manager around the pool; pass :func:`init_worker` and :attr:`initargs`
    as the pool's initializer. With ``enabled`` False nothing is drawn and the workers get
    no queue.
    """

    def __init__(self, n_runs: int, workers: int, enabled: bool = True, mp_context=None):
        self.n_runs, self.workers, self.enabled = n_runs, workers, enabled
        self.queue = None
        if enabled:
            import multiprocessing as mp

            self.queue = (mp_context or mp.get_context("spawn")).Queue()
        self.initargs = (self.queue,)
        self._thread = None
        self.runs = None
        self.bars: dict = {}
        self.slots: dict = {}

    def __enter__(self) -> StudyBars:
        if not self.enabled:
            return self
        from tqdm import tqdm

        compile_notice()
        self.runs = tqdm(total=self.n_runs, desc="runs", unit="run", position=0, disable=None)
        self._thread = threading.Thread(target=self._listen, name="bridgesim-progress", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if not self.enabled:
            return
        self.queue.put(None)
        self._thread.join(timeout=10)
        for bar in self.bars.values():
            bar.close()
        self.runs.close()
        self.queue.close()
        self.queue.join_thread()

    def handle(self, msg) -> None:
        """Draw one message from a worker (``start``, ``set``, ``done`` or ``abort``)."""
        kind, key = msg[0], msg[1]
        if kind == "start":
            _, _, desc, total, cold = msg
            taken = set(self.slots.values())
            slot = next(i for i in itertools.count(1) if i not in taken)
            self.slots[key] = slot
            note = "compiling the kernels" if cold else ""
            self.bars[key] = StepBar(total, desc, note=note, position=slot, leave=False)
        elif key in self.bars:
            bar = self.bars[key]
            bar.set(msg[2])
            if kind in ("done", "abort"):
                bar.close()
                del self.bars[key], self.slots[key]
                if kind == "done":
                    from tqdm import tqdm

                    self.runs.update(1)
                    seconds = time.monotonic() - bar.started
                    tqdm.write(f"{bar.desc}: done, {bar.n} steps in {seconds:.0f} s", file=sys.stderr)

    def _listen(self) -> None:
        while True:
            msg = self.queue.get()
            if msg is None:
                return
            try:
                self.handle(msg)
            except Exception:  # a drawing fault must not stop the study
                pass
