"""How the kernel's functions are compiled: their decorators and their compiler pipeline.

- :func:`plain_njit`: the decorator of compiled functions that the kernel's inlined steps
  call. The kernel's steps compiled apart from ``advance``
  (``bridgesim.solver.kernel._kernel_step``) carry numba's ``forceinline`` (LLVM's
  ``alwaysinline``). numba passes a caller's flag on to a callee that does not set it, and
  keys neither a dispatcher nor its cache by flags, so a function they call would be
  force-inlined or not depending on which caller compiled it first. :func:`plain_njit`
  sets ``forceinline=False``, so that what LLVM inlines does not depend on that history.
- :func:`called_only`: the same, for a function that only compiled code calls: numba
  generates no CPython or C wrapper for it. A wrapper unboxes every argument, array by
  array: for the kernel's bundles (up to about 80 arrays each) it is thousands of lines
  of LLVM IR to optimise and emit. Such a function cannot be called from Python (the call
  would crash the interpreter, not raise).
- :class:`KernelCompiler`: numba's nopython pipeline with :class:`ForwardCopies` before
  lowering, for every function above, ``advance`` and the kernel's steps.
- On import, where numba's cache can be written, :func:`bridgesim.numba_cache.lock_index`:
  each save and load of a cache entry holds a lock on the function's index, so that
  processes compiling different specialisations of ``advance`` at once (its deck paths)
  keep both. The coupled step's module imports this one before it defines ``advance``;
  the functions compiled without it (the road's lookups) are compiled for one signature,
  one key, which concurrent saves write alike.

Why :class:`ForwardCopies`. A helper inlined at numba's level (``inline="always"``) binds
each parameter to a new variable, a copy of the caller's argument. For a bundle, a
:class:`typing.NamedTuple` of arrays, that variable is a struct of up to about 80 array
structs; numba gives each variable used across blocks its own stack slot, zero-filled at
entry and again when it dies. LLVM removes all of it (the optimised code is the same),
but only after working through it: the copies were 45 of ``advance``'s 71 bundle-typed
variables and 37 of ``predict_vehicles``' 52. Forwarding them before lowering leaves LLVM
less to undo; the compiled code does not change.
"""

from __future__ import annotations

import numba
from numba.core import ir, types
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.ir_utils import replace_vars
from numba.core.typed_passes import PreLowerStripPhis

from . import numba_cache
from .cache import numba_cache_read_only

if not numba_cache_read_only():  # a read-only cache saves nothing, and its folder takes no lock file
    numba_cache.lock_index()

__all__ = ["ForwardCopies", "KernelCompiler", "called_only", "plain_njit"]


def _assignment_counts(blocks) -> dict:
    """How many times each variable is assigned in ``blocks`` (a function's IR)."""
    counts: dict = {}
    for block in blocks.values():
        for stmt in block.body:
            if isinstance(stmt, ir.Assign):
                counts[stmt.target.name] = counts.get(stmt.target.name, 0) + 1
    return counts


def _forwardable(stmt, counts: dict, typemap: dict) -> bool:
    """``stmt`` is ``target = source`` between two variables assigned once each, of one
    tuple or array type: values numba never changes in place (an array's elements change,
    its struct does not), so the two names hold the same value wherever both are live.
    Scalars are left alone: numba keeps a scalar used in one block as a value, not a stack
    slot, so forwarding one saves nothing."""
    if not (isinstance(stmt, ir.Assign) and isinstance(stmt.value, ir.Var)):
        return False
    target, source = stmt.target.name, stmt.value.name
    kind = typemap.get(target)
    return (
        counts.get(target) == 1
        and counts.get(source) == 1
        and isinstance(kind, (types.BaseTuple, types.Array))
        and kind == typemap.get(source)
    )


@register_pass(mutates_CFG=False, analysis_only=False)
class ForwardCopies(FunctionPass):
    """Replace every use of a variable that only copies another (``b = a``, both assigned
    once, of one tuple or array type) by the variable it copies, and drop the copy.

    It runs after numba's phi nodes are stripped (``PreLowerStripPhis``): a phi's target is
    then assigned once in each predecessor, so it is never taken for a copy, and the
    assignments the stripping placed keep their places. (Run before it, the pass renamed
    the phis' incoming values, and the stripping then placed a loop-carried copy where the
    value it copies is defined, before the loop body's uses of the old value: a lagged or
    swapped pair of arrays gave wrong numbers; tests/test_compiled.py.) Sound: ``a``'s one
    assignment dominates ``b = a``, which dominates every use of ``b``, so no path from
    ``b = a`` to a use runs through ``a``'s assignment again (it would give a path from
    the entry to that use avoiding ``b = a``), and ``a`` holds the same value at each use.
    Chains (``c = b = a``) go to their root."""

    _name = "forward_copies"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        """Forward the copies of ``state.func_ir``; True when any was found."""
        blocks, typemap = state.func_ir.blocks, state.typemap
        counts = _assignment_counts(blocks)
        copies = {}
        for block in blocks.values():
            for stmt in block.body:
                if _forwardable(stmt, counts, typemap):
                    copies[stmt.target.name] = stmt.value
        if not copies:
            return False

        def root(var):
            while var.name in copies:
                var = copies[var.name]
            return var

        forward = {name: root(var) for name, var in copies.items()}
        for block in blocks.values():
            block.body = [s for s in block.body if not (isinstance(s, ir.Assign) and s.target.name in forward)]
        replace_vars(blocks, forward)
        for name in forward:
            state.func_ir._definitions.pop(name, None)
        return True


class KernelCompiler(CompilerBase):
    """numba's nopython pipeline with :class:`ForwardCopies` after the phi nodes are
    stripped (numba's ``PreLowerStripPhis``), before lowering."""

    def define_pipelines(self):
        """The one nopython pipeline, :class:`ForwardCopies` in it."""
        pipeline = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pipeline.add_pass_after(ForwardCopies, PreLowerStripPhis)
        pipeline.finalize()
        return [pipeline]


def plain_njit(**flags):
    """``numba.njit(cache=True, forceinline=False, **flags)`` through
    :class:`KernelCompiler`: a cached compiled function that never takes ``forceinline``
    on from its caller."""
    return numba.njit(cache=True, forceinline=False, pipeline_class=KernelCompiler, **flags)


def called_only(**flags):
    """:func:`plain_njit` without the CPython and C wrappers: for a function that only
    compiled code calls."""
    return plain_njit(no_cpython_wrapper=True, no_cfunc_wrapper=True, **flags)
