"""bridgesim.compiled: the kernel's compiler pipeline changes how much LLVM sees, not what
the code computes.

:class:`~bridgesim.compiled.ForwardCopies` is checked against numba's own pipeline on a
small bundle-passing function shaped like the kernel's (a :class:`typing.NamedTuple` of
arrays through helpers inlined at numba's level, loops, a bundle chosen at run time):
results equal bit for bit, the copies numba's inlining made are gone from the typed IR,
and a copy it must keep (a variable assigned on two paths) is kept; values carried round
a loop by copies keep their values. The whole kernel's results before and after the
change that brought the pass in are compared by ``benchmarks/bench_solver.py --against``
(docs/performance-log.md).

The deck's paths a run does not take are compiled out of its specialisation of the
coupled step: a default run on an empty cache compiles none of their steps (``verify``:
it compiles the kernels from nothing).
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import NamedTuple

import numba
import numpy as np
import pytest
from numba.core import ir, types

from bridgesim.compiled import KernelCompiler, called_only


class Bundle(NamedTuple):
    a: np.ndarray
    b: np.ndarray
    scale: float


@numba.njit(inline="always")
def _scaled_sum(bundle, i):
    return bundle.scale * (bundle.a[i] + bundle.b[i])


@numba.njit(inline="always")
def _accumulate(bundle, out):
    for i in range(out.size):
        out[i] += _scaled_sum(bundle, i)


def _kernel(first, second, pick_second, out):
    _accumulate(first, out)
    chosen = second if pick_second else first  # two assignments: not a copy to forward
    for _ in range(2):
        _accumulate(chosen, out)
    return out.sum()


plain = numba.njit(_kernel)
forwarded = numba.njit(pipeline_class=KernelCompiler)(_kernel)


def _bundles():
    rng = np.random.default_rng(7)
    return Bundle(rng.random(9), rng.random(9), 0.3), Bundle(rng.random(9), rng.random(9), 1.7)


def _bundle_copies(dispatcher) -> tuple[list, dict]:
    """The typed IR's assignments of one bundle variable to another, and how many times
    each variable is assigned."""
    (overload,) = dispatcher.overloads.values()
    annotation = overload.type_annotation
    statements = [s for block in annotation.blocks.values() for s in block.body if isinstance(s, ir.Assign)]
    counts: dict = {}
    for stmt in statements:
        counts[stmt.target.name] = counts.get(stmt.target.name, 0) + 1
    copies = [
        s
        for s in statements
        if isinstance(s.value, ir.Var) and isinstance(annotation.typemap[s.target.name], types.BaseTuple)
    ]
    return copies, counts


def test_forwarding_keeps_results_bit_identical():
    first, second = _bundles()
    for pick_second in (False, True):
        out_plain, out_forwarded = np.zeros(9), np.zeros(9)
        total_plain = plain(first, second, pick_second, out_plain)
        total_forwarded = forwarded(first, second, pick_second, out_forwarded)
        np.testing.assert_array_equal(out_forwarded, out_plain)
        assert total_forwarded == total_plain


def test_forwarding_removes_the_inlined_copies_and_keeps_the_rest():
    first, second = _bundles()
    plain(first, second, True, np.zeros(9))
    forwarded(first, second, True, np.zeros(9))
    before, before_counts = _bundle_copies(plain)
    after, after_counts = _bundle_copies(forwarded)
    # each inlined helper binds its bundle parameter to a copy: 3 calls of _accumulate,
    # each with a nested _scaled_sum
    assert sum(before_counts[s.target.name] == 1 for s in before) >= 6
    # what is left are the two paths' assignments of the bundle chosen at run time and its
    # copy: a variable assigned more than once on one side of each
    assert after, "the copies of a variable assigned on two paths were dropped"
    for stmt in after:
        assert max(after_counts[stmt.target.name], after_counts[stmt.value.name]) > 1, str(stmt)
    assert len(after) < len(before)


def _lagged(rows, n):
    current = rows[0]
    total = 0.0
    for i in range(1, n):
        following = rows[i]
        total += current[0]  # the row before i: a copy carried round the loop
        current = following
    return total


def _swapped(a, b, n):
    total = 0.0
    for i in range(n):
        total += a[0] * (i + 1)
        a, b = b, a
    return total


def test_forwarding_keeps_loop_carried_copies():
    """Values carried round a loop by copies (a lagged row, a swapped pair): numba's phi
    nodes for them must keep their places (run before the phis were stripped, the pass
    gave 15 and 10 here)."""
    rows = np.arange(6.0).reshape(6, 1)
    a, b = np.array([1.0]), np.array([10.0])
    assert numba.njit(pipeline_class=KernelCompiler)(_lagged)(rows, 6) == numba.njit(_lagged)(rows, 6) == 10.0
    swapped = numba.njit(pipeline_class=KernelCompiler)(_swapped)(a, b, 4)
    assert swapped == numba.njit(_swapped)(a, b, 4) == 1.0 * 1 + 10.0 * 2 + 1.0 * 3 + 10.0 * 4


@called_only()
def _doubled(x):
    return 2.0 * x


@numba.njit
def _calls_doubled(x):
    return _doubled(x)


def test_called_only_function_runs_from_compiled_code_without_wrappers():
    assert _calls_doubled(1.25) == 2.5
    options = _doubled.targetoptions
    assert options["no_cpython_wrapper"] and options["no_cfunc_wrapper"]
    assert options["forceinline"] is False
    assert _doubled._compiler.pipeline_class is KernelCompiler


def test_deck_paths_name_the_paths_a_run_takes():
    """kernel.deck_paths: True for the unsteady model and the substep deck step where a run
    takes them, None otherwise (a T run takes neither: no wind)."""
    from types import SimpleNamespace

    from bridgesim.solver.kernel import AeroMode, deck_paths

    def wind(mode, unsteady, multirate):
        return SimpleNamespace(mode=mode, unsteady=unsteady, multirate=multirate)

    with_wind = int(AeroMode.FULL)
    assert deck_paths(wind(with_wind, False, True)) == (None, None)  # the default
    assert deck_paths(wind(with_wind, True, True)) == (True, None)
    assert deck_paths(wind(with_wind, False, False)) == (None, True)
    assert deck_paths(wind(0, True, False)) == (None, None)


#: a default WT run on an empty numba cache, then which of the deck paths' steps it compiled
_DEFAULT_RUN_COMPILES = """
from bridgesim.config import load_scenario
from bridgesim.solver import kernel
from bridgesim.studies import progress
from bridgesim.studies.realisation import run_realisation
import tempfile
short = {{"duration_s": 0.2, "solver": {{"run_up_s": 0.2}}}}
with tempfile.TemporaryDirectory() as out:
    run_realisation(load_scenario({tiny!r}, overrides=short), "WT", 0, out)
steps = ("unsteady_still_loads", "unsteady_pass_loads", "unsteady_accept", "substep_deck_forces")
steps += ("multirate_still_loads",)
print({{name: len(getattr(kernel, name).signatures) for name in steps}})
"""

#: what a fresh process reads from that cache (without compiling)
_CACHED_PATHS = "from bridgesim.studies import progress; print(sorted(progress.cached_deck_paths(), key=str))"


@pytest.mark.verify
@pytest.mark.timeout(900)  # a cold compile with both cores busy: 150 s on the slower machine
def test_a_default_run_compiles_neither_the_unsteady_nor_the_substep_deck_steps(tmp_path):
    """The deck's paths a run does not take are pruned out of its specialisation of
    ``advance`` before typing (kernel.deck_paths), so a default run on a new machine
    compiles none of their steps (the first compile 0.64x of holding every path,
    docs/performance-log.md), and a fresh process then reads the default's specialisation
    alone from the cache. The multi-rate step's own, which it takes, is the control."""
    from conftest import TINY

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = _DEFAULT_RUN_COMPILES.format(tiny=str(TINY))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    compiled = done.stdout.strip().splitlines()[-1]
    assert compiled == str(
        {
            "unsteady_still_loads": 0,
            "unsteady_pass_loads": 0,
            "unsteady_accept": 0,
            "substep_deck_forces": 0,
            "multirate_still_loads": 1,
        }
    )
    cached = subprocess.run([sys.executable, "-c", _CACHED_PATHS], env=env, capture_output=True, text=True, timeout=120)
    assert cached.stdout.strip() == "[(None, None)]", cached.stderr
