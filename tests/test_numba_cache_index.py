"""numba's cache index under bridgesim's lock: two processes saving different
specialisations of one function at once keep both (bridgesim.numba_cache.lock_index)."""

from __future__ import annotations

import threading
import time

from numba.core import caching

import bridgesim.compiled  # noqa: F401  (takes the lock, as every process that compiles the kernels does)
from bridgesim import numba_cache


def _save_two_keys_at_once(folder, monkeypatch, save) -> dict:
    """Save keys "a" and "b" into ``folder``'s index from two threads whose index reads
    both come before either write (each read waits 0.2 s: the window a real race needs),
    with ``save``; returns the index as numba then reads it, key -> data file name."""
    folder.mkdir()
    read = caching.IndexDataCacheFile._load_index

    def slow_read(self):
        overloads = read(self)
        time.sleep(0.2)
        return overloads

    monkeypatch.setattr(caching.IndexDataCacheFile, "_load_index", slow_read)
    index = caching.IndexDataCacheFile(str(folder), "advance", "stamp")
    threads = [threading.Thread(target=save, args=(index, key, key.encode())) for key in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    monkeypatch.setattr(caching.IndexDataCacheFile, "_load_index", read)
    return index._load_index()


def test_saves_of_different_keys_at_once_keep_both(tmp_path, monkeypatch):
    """With the lock each key keeps its own data file and loads its own data; numba's own
    save (the control, which the test must tell apart) loses one of the two keys."""
    assert numba_cache.index_locked() and numba_cache.lock_index()  # taken once, idempotent
    kept = _save_two_keys_at_once(tmp_path / "locked", monkeypatch, caching.IndexDataCacheFile.save)
    assert sorted(kept) == ["a", "b"] and len(set(kept.values())) == 2
    index = caching.IndexDataCacheFile(str(tmp_path / "locked"), "advance", "stamp")
    assert index.load("a") == b"a" and index.load("b") == b"b"
    numbas_own = caching.IndexDataCacheFile.save.__wrapped__
    lost = _save_two_keys_at_once(tmp_path / "unlocked", monkeypatch, numbas_own)
    assert len(lost) == 1


def test_the_lock_needs_what_it_wraps(monkeypatch):
    """Where numba's class no longer has an index path, the lock is not taken."""
    assert numba_cache.index_lockable()
    monkeypatch.setattr(caching.IndexDataCacheFile, "__init__", lambda self, *args: None)
    assert not numba_cache.index_lockable()
