"""How bridgesim uses numba's cache: kernels from a read-only cache (an HPC node's
read-only home), and its index under a lock where it is written.

Reading a read-only cache
-------------------------
numba finds a function's cache folder with the first of its locators that accepts it
(``numba.core.caching._CacheImpl._locator_classes``). The first,
``UserProvidedCacheLocator`` (``NUMBA_CACHE_DIR``), accepts a folder only after writing a
temporary file in it (``_CacheLocator.ensure_cache_path``), so on a read-only
``NUMBA_CACHE_DIR`` it declines and numba falls back to the package's ``__pycache__`` or
``~/.cache/numba``: folders that hold no kernel compiled for bridgesim's sources (or cannot
be written either), so every process compiled every kernel afresh, for minutes, while the
warm cache sat unread.

:class:`ReadOnlyCacheLocator` accepts ``NUMBA_CACHE_DIR`` exactly when numba's own locator
cannot write it; loads read it as numba would (the same sub-folder and file names), and
:class:`_CacheImpl` declines every save through a read-only locator (numba's documented
hook ``check_cachable``), so a kernel the folder lacks (another CPU, another version) is
compiled in memory for this process and nothing is written. A writable folder is left to
numba's own locator: nothing changes there.

What is changed in numba: ``FunctionCache._impl_class`` (the class every
``@njit(cache=True)`` dispatcher builds its cache from) becomes :class:`_CacheImpl`, a
subclass of numba's with this locator first (:func:`install`). It must happen before the
first ``@njit(cache=True)`` is applied, so ``bridgesim``'s ``__init__`` calls it when its
numba folder is read-only (only then).

The index under a lock
----------------------
numba keeps a function's compiled specialisations in one index file (``NAME.nbi``: key ->
data file) beside their data files (``NAME.N.nbc``). A process that saves a new
specialisation reads the index, picks the first free data file name, writes the index
back and then the data file (``numba.core.caching.IndexDataCacheFile.save``); each write
is atomic, the read-extend-write is not. Two processes saving different keys at once
(a default run and a run of the unsteady deck model on a new machine: two
specialisations of ``bridgesim.solver.kernel.advance``, ``kernel.deck_paths``) can both
read the index before either writes it: both then pick the same data file name, one key
drops out of the index (compiled again next time), and where their index and data writes
interleave the data file left holds the other key's machine code under the key that
stays, which numba does not check on loading: a run of one deck path would execute the
other's code. Processes saving the same key (the workers of one study on one machine)
write the same entry and are not at risk.

:func:`lock_index` wraps ``IndexDataCacheFile.save`` and ``load`` so that each holds a
lock on its index (``NAME.nbi.lock``, :mod:`filelock`) for its whole read, extension and
writes; a load then never sees a key whose data file is not yet written. The locks are
advisory and released when their process ends. Where the lock cannot be taken (a shared
folder whose lock file another user owns, NFS without a lock service) or is not free
within :data:`INDEX_LOCK_TIMEOUT_S` (a lock file left by a file system that emulates
locks with files), numba's own method runs unlocked, as it did before. What is changed
in numba: those two methods, in every process that imports ``bridgesim.compiled`` (the
coupled step's module imports it before it defines ``advance``) where numba's cache can
be written; a read-only cache saves nothing. Where numba's class no longer has what is
wrapped, nothing is changed.
"""

from __future__ import annotations

import functools
import os

import filelock
from numba.core import caching, config

__all__ = ["ReadOnlyCacheLocator", "index_lockable", "index_locked", "install", "lock_index"]

#: the mark :func:`lock_index` leaves on numba's cache file class
_LOCKED = "_bridgesim_index_lock"
#: Longest wait for a cache index's lock before numba's own unlocked method runs [s]. [A]
#: A holder keeps it for one read and write of the index and one data file (milliseconds;
#: the coupled step's is a few MB); a lock held longer is a stale one.
INDEX_LOCK_TIMEOUT_S = 30.0


class ReadOnlyCacheLocator(caching.UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR``'s locator when the folder can be read but not written."""

    def ensure_cache_path(self):
        """Nothing to make or prove: the folder is only read (a missing one reads as empty)."""

    @classmethod
    def from_function(cls, py_func, py_file):
        from .cache import writable

        if not config.CACHE_DIR or writable(config.CACHE_DIR) or not os.path.exists(py_file):
            return None  # numba's own locators decide
        return cls(py_func, py_file)


class _CacheImpl(caching.CompileResultCacheImpl):
    """numba's compile-result cache with :class:`ReadOnlyCacheLocator` first; saves
    through it are declined (compiled in memory, written nowhere)."""

    _locator_classes = [ReadOnlyCacheLocator, *caching.CompileResultCacheImpl._locator_classes]

    def check_cachable(self, cres):
        if isinstance(self.locator, ReadOnlyCacheLocator):
            return False
        return super().check_cachable(cres)


def install() -> None:
    """Let every ``@njit(cache=True)`` defined from now on load from a read-only cache."""
    caching.FunctionCache._impl_class = _CacheImpl


def index_lockable() -> bool:
    """True when numba's cache file class has what :func:`lock_index` wraps: its ``save``
    and ``load``, and an ``_index_path`` beside the data."""
    try:
        probe = caching.IndexDataCacheFile(".", "probe", None)  # makes no file
        cls = caching.IndexDataCacheFile
        return callable(cls.save) and callable(cls.load) and isinstance(probe._index_path, str)
    except Exception:
        return False


def index_locked() -> bool:
    """True when numba's cache index is read and extended under the lock in this process."""
    return getattr(caching.IndexDataCacheFile, _LOCKED, False)


def lock_index() -> bool:
    """Hold a file lock on a function's cache index while numba saves or loads an entry
    (installed once per process; numba's own methods stay at ``__wrapped__``). Returns
    whether the lock is in place."""
    if index_locked():
        return True
    if not index_lockable():
        return False
    cls = caching.IndexDataCacheFile
    cls.save, cls.load = _holding_the_index(cls.save), _holding_the_index(cls.load)
    setattr(cls, _LOCKED, True)
    return True


def _holding_the_index(method):
    """``method`` of numba's cache file, run holding its index's lock (numba's own method at
    ``__wrapped__``); unlocked where the lock cannot be taken in time."""

    @functools.wraps(method)
    def holding_the_index(self, *args):
        lock = filelock.FileLock(self._index_path + ".lock", timeout=INDEX_LOCK_TIMEOUT_S)
        try:
            lock.acquire()
        except OSError:  # no lock here (filelock.Timeout is one too): numba's own way, as before
            return method(self, *args)
        try:
            return method(self, *args)
        finally:
            lock.release()

    return holding_the_index
