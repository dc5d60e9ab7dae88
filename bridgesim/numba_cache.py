"""Compiled kernels from a read-only numba cache (an HPC node's read-only home).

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
subclass of numba's with this locator first. It must happen before the first
``@njit(cache=True)`` is applied, so ``bridgesim``'s ``__init__`` imports this module when
its numba folder is read-only (only then: a writable cache keeps numba untouched).
"""

from __future__ import annotations

import os

from numba.core import caching, config

__all__ = ["ReadOnlyCacheLocator", "install"]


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


install()
