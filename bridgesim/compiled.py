"""The decorator of compiled functions that the kernel's inlined steps call.

The kernel's steps compiled apart from ``advance`` (``bridgesim.solver.kernel._kernel_step``)
carry numba's ``forceinline`` (LLVM's ``alwaysinline``). numba passes a caller's flag on to
a callee that does not set it, and keys neither a dispatcher nor its cache by flags, so a
function they call would be force-inlined or not depending on which caller compiled it
first. :func:`plain_njit` sets ``forceinline=False``, so that what LLVM inlines does not
depend on that history.
"""

from __future__ import annotations

import numba


def plain_njit(**flags):
    """``numba.njit(cache=True, forceinline=False, **flags)``: a cached compiled function
    that never takes ``forceinline`` on from its caller."""
    return numba.njit(cache=True, forceinline=False, **flags)
