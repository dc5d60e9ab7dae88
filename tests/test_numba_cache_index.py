"""numba's cache index under bridgesim's lock: two processes saving different
specialisations of one function at once keep both (bridgesim.numba_cache.lock_index)."""

from __future__ import annotations

import threading
import time

import filelock
from numba.core import caching

import bridgesim.compiled  # noqa: F401  (takes the lock, as every process that compiles the kernels does)
from bridgesim import numba_cache


def _save_two_keys_at_once(folder, monkeypatch, save, after_read) -> dict:
    """Save keys "a" and "b" into ``folder``'s index from two threads with ``save``, each
    calling ``after_read()`` once it has read the index; returns the index as numba then
    reads it, key -> data file name."""
    folder.mkdir()
    read = caching.IndexDataCacheFile._load_index

    def read_then_wait(self):
        overloads = read(self)
        after_read()
        return overloads

    monkeypatch.setattr(caching.IndexDataCacheFile, "_load_index", read_then_wait)
    index = caching.IndexDataCacheFile(str(folder), "advance", "stamp")
    threads = [threading.Thread(target=save, args=(index, key, key.encode())) for key in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    monkeypatch.setattr(caching.IndexDataCacheFile, "_load_index", read)
    return index._load_index()


def test_saves_of_different_keys_at_once_keep_both(tmp_path, monkeypatch):
    """With the lock each key keeps its own data file and loads its own data, each read
    held 0.2 s (the window a race needs); numba's own save, the control, with both reads
    made before either write (a barrier), loses one of the two keys."""
    assert numba_cache.index_locked() and numba_cache.lock_index()  # taken once, idempotent
    kept = _save_two_keys_at_once(
        tmp_path / "locked", monkeypatch, caching.IndexDataCacheFile.save, lambda: time.sleep(0.2)
    )
    assert sorted(kept) == ["a", "b"] and len(set(kept.values())) == 2
    index = caching.IndexDataCacheFile(str(tmp_path / "locked"), "advance", "stamp")
    assert index.load("a") == b"a" and index.load("b") == b"b"
    numbas_own = caching.IndexDataCacheFile.save.__wrapped__
    both_read = threading.Barrier(2, timeout=30)
    lost = _save_two_keys_at_once(tmp_path / "unlocked", monkeypatch, numbas_own, both_read.wait)
    assert len(lost) == 1


def test_a_lock_that_cannot_be_taken_leaves_numba_its_own_way(tmp_path, monkeypatch):
    """Where the lock cannot be taken (a shared folder's lock file another user owns, NFS
    without locks, a stale lock past the timeout) the entry is saved and loaded unlocked,
    as numba would, instead of failing the compile."""

    refused = []

    def refuse(self, *args, **kwargs):
        refused.append(self.lock_file)
        raise PermissionError(13, "Permission denied", self.lock_file)

    monkeypatch.setattr(filelock.FileLock, "acquire", refuse)
    index = caching.IndexDataCacheFile(str(tmp_path), "advance", "stamp")
    index.save("a", b"a")
    assert index.load("a") == b"a" and index._load_index() == {"a": "advance.1.nbc"}
    assert refused == [index._index_path + ".lock"] * 2  # the save's and the load's lock, each refused


def test_the_lock_needs_what_it_wraps(monkeypatch):
    """Where numba's class no longer has an index path, the lock is not taken."""
    assert numba_cache.index_lockable()
    monkeypatch.setattr(caching.IndexDataCacheFile, "__init__", lambda self, *args: None)
    assert not numba_cache.index_lockable()
