"""Shared fixtures and the two test tiers.

The tiers (CONTRIBUTING.md, "Tests"): ``make test`` runs every test not marked ``verify``
(short horizons, seconds of simulated time); ``make verify`` runs the ``verify`` tests
(convergence fits, statistical tests, study-level reference digests, fault injection,
notebooks). Both run on two pytest-xdist workers. The session fixtures that run a study
(``smoke_study``, ``smoke_search``, ``smoke_attribution``) run once per test session
whichever worker asks first (:func:`_once_per_session`), and before the workers start the
controller compiles the kernels into numba's cache (:func:`pytest_sessionstart`), the
coupled step's specialisation for each of the deck's paths, so the workers load them
instead of compiling them twice at once.
"""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "scenarios" / "smoke.toml"
#: the short-horizon scenario of make test: 2 s of the full model (tests/data/tiny.toml)
TINY = ROOT / "tests" / "data" / "tiny.toml"

#: a test outside the ``verify`` tier that takes longer than this (setup + call + teardown,
#: on a 2-core machine) is listed at the end of the run as a candidate for ``make verify``
#: or for a shorter horizon: a listing, never a failure (tests do not assert wall time).
#: The longest tests of make test are whole pipelines at 1-2 s horizons (an attribution's
#: ten runs, a local Dask cluster's start): 20-25 s with both cores busy and coverage on.
TEST_TIER_BUDGET_S = 30.0

#: what the controller runs before the workers start for what numba's cache lacks: the WT
#: realisation of make test's short scenario (about 40 vehicles on the deck) with each of
#: ``overrides`` (a list of dicts) on the scenario in turn, which compiles the coupled step
#: and the start's kernels for the default model's layouts. Warm-ups of different deck
#: paths can run side by side because bridgesim holds a lock on numba's cache index while
#: an entry is saved or loaded (bridgesim.numba_cache.lock_index). bridgesim first: it
#: points numba's cache at the user cache before numba reads its configuration.
_WARM_KERNELS = """
import bridgesim
from bridgesim.config import load_scenario
from bridgesim.studies.realisation import run_realisation
for overrides in {overrides!r}:
    run_realisation(load_scenario({tiny!r}, overrides=overrides), "WT", 0)
"""


#: the scenario overrides that take each of the deck's paths (kernel.deck_paths:
#: (unsteady_deck, substep_deck)), each a specialisation of the coupled step of its own: the
#: tests of both tiers run all three. The default first, alone: the others share its steps
#: (then loaded from the cache), and compile side by side after it.
_DEFAULT_DECK_PATHS = (None, None)
_DECK_PATH_OVERRIDES = {
    _DEFAULT_DECK_PATHS: {},
    (True, None): {"aero": {"model": "unsteady"}},
    (None, True): {"solver": {"deck_aero_step": "substep"}},
}


def _xdist_controller(config) -> bool:
    """True in the process that hands tests to pytest-xdist workers (``-n N``, N >= 1)."""
    return not hasattr(config, "workerinput") and bool(getattr(config.option, "numprocesses", None))


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Compile the kernels once before pytest-xdist starts its workers.

    numba writes its cache files under a temporary name and renames them, so workers that
    compile the same specialisation of a function at once cannot damage the cache, but each
    would spend the whole compile (a minute or two on two cores) on it. The controller
    compiles first, in child processes (it imports no simulation itself), the
    specialisations of the coupled step that the cache lacks (:data:`_DECK_PATH_OVERRIDES`):
    the default's, then the others side by side (bridgesim holds a lock on numba's cache
    index while it saves: bridgesim.numba_cache.lock_index).
    """
    if not _xdist_controller(session.config) or session.config.option.collectonly:
        return
    from bridgesim.cache import numba_cache_read_only
    from bridgesim.numba_cache import index_lockable
    from bridgesim.studies.progress import cached_deck_paths

    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    say = reporter.write_line if reporter is not None else print
    if numba_cache_read_only():  # nothing a warm-up compiles would be kept for the workers
        say("conftest: numba's cache is read-only: each worker compiles what it lacks in memory")
        return
    cached = cached_deck_paths()
    known = cached is not None
    if not known:  # numba's internals moved: warm all (a short run each where cached), unlocked
        say("conftest: cannot tell which kernels numba's cache holds; running the warm-up for every deck path")
        cached = set()
    missing = [paths for paths in _DECK_PATH_OVERRIDES if paths not in cached]
    if not missing:
        return
    say(f"conftest: compiling the kernels into numba's cache before the workers start ({len(missing)} deck paths)")
    start = time.perf_counter()

    # side by side only under bridgesim's lock on numba's cache index (where numba moved,
    # one after the other, unlocked)
    locked = known and index_lockable()

    def warm(paths_list):
        overrides = [_DECK_PATH_OVERRIDES[p] for p in paths_list]
        code = _WARM_KERNELS.format(tiny=str(TINY), overrides=overrides)
        return overrides, subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)

    # batches run one after the other, each a list of children's path lists run side by side
    if locked:  # the default alone (the others share its steps), then the others side by side
        batches = [[[p]] for p in missing if p == _DEFAULT_DECK_PATHS]
        others = [[p] for p in missing if p != _DEFAULT_DECK_PATHS]
        batches += [others] if others else []
    else:  # one process, one after the other
        batches = [[missing]]
    for batch in batches:
        children = []  # filled as each starts, so a failure to start the next still stops the first
        try:
            for paths_list in batch:
                children.append(warm(paths_list))
            failed = [overrides for overrides, child in children if child.wait() != 0]
        finally:
            for _, child in children:
                if child.poll() is None:
                    child.kill()
                    child.wait()
        if failed:
            pytest.exit(
                f"conftest: the warm-up with the scenario overrides {failed} failed (its output is above)",
                returncode=pytest.ExitCode.INTERNAL_ERROR,
            )
    say(f"conftest: the first compile took {time.perf_counter() - start:.0f} s")


def pytest_terminal_summary(terminalreporter, config):
    """List the tests outside the ``verify`` tier that took longer than TEST_TIER_BUDGET_S."""
    if hasattr(config, "workerinput"):
        return
    totals: dict[str, float] = {}
    for reports in terminalreporter.stats.values():
        for rep in reports:
            if getattr(rep, "when", None) in ("setup", "call", "teardown") and "verify" not in rep.keywords:
                totals[rep.nodeid] = totals.get(rep.nodeid, 0.0) + rep.duration
    slow = sorted(((t, n) for n, t in totals.items() if t > TEST_TIER_BUDGET_S), reverse=True)
    if not totals:
        return
    terminalreporter.section("test tier budget")
    if not slow:
        terminalreporter.write_line(
            f"every test outside the verify tier took at most {TEST_TIER_BUDGET_S:g} s (setup + call + teardown)"
        )
        return
    terminalreporter.write_line(
        f"{len(slow)} test(s) outside the verify tier took over {TEST_TIER_BUDGET_S:g} s: shorten them or mark "
        "them @pytest.mark.verify (CONTRIBUTING.md, Tests)"
    )
    for t, n in slow:
        terminalreporter.write_line(f"{t:8.1f} s  {n}")


def _once_per_session(tmp_path_factory, name: str, build):
    """``build(folder)`` once per test session, in whichever process asks first.

    Under pytest-xdist every worker has its own session fixtures; this keeps one copy in the
    folder the workers share (the parent of their base temporary folders): the first worker
    builds it under a file lock, the others wait for the lock and read the pickled value.
    Without xdist it is an ordinary session fixture. A failed build leaves nothing, so the
    next worker that asks builds it again (and fails the same way, with its own traceback).
    """
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    folder = base / name
    value_file = base / f"{name}.pickle"
    with FileLock(str(base / f"{name}.lock")):
        if value_file.exists():
            return pickle.loads(value_file.read_bytes())
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        value = build(folder)
        value_file.write_bytes(pickle.dumps(value))
        return value


@pytest.fixture(scope="session")
def smoke_study(tmp_path_factory):
    """The smoke study (scenarios/smoke.toml: W, T and WT, realisation 0, 30 s of the full
    model), run once per test session and shared by every test that reads results.

    Returns (results folder, list of the runs' result records). Tests must not write into it.
    """

    def build(out):
        from bridgesim.config import load_scenario
        from bridgesim.studies.study import run_study

        return out, run_study([load_scenario(SMOKE)], ["W", "T", "WT"], [0], out, progress=False)

    return _once_per_session(tmp_path_factory, "smoke", build)


@pytest.fixture(scope="session")
def smoke_search(tmp_path_factory):
    """The worst-combination search (bridgesim.studies.worst_case) of a 10 s smoke study, every
    traffic state, realisation 0, run once per test session. Returns the folder."""

    def build(out):
        from bridgesim.config import load_scenario
        from bridgesim.studies.worst_case import run_search

        run_search([load_scenario(SMOKE, overrides={"duration_s": 10.0})], out, realisations=[0], progress=False)
        return out

    return _once_per_session(tmp_path_factory, "worst", build)


@pytest.fixture(scope="session")
def smoke_attribution(tmp_path_factory):
    """Every attribution step of a 10 s smoke study (bridgesim.studies.attribution), run once per
    test session for the tests and the notebook that read it. Returns the folder."""

    def build(out):
        from bridgesim.config import load_scenario
        from bridgesim.studies.attribution import run_attribution

        run_attribution([load_scenario(SMOKE, overrides={"duration_s": 10.0})], out, [0], progress=False)
        return out

    return _once_per_session(tmp_path_factory, "attribution", build)


def beam_model(L, EI, mu, n_modes, n_stations=401, zeta=0.0, inertia=1.0, f_hz=None):
    """A simply supported beam as a ModalModel: exact sine shapes and slopes.

    Span ``L`` [m], bending stiffness ``EI`` [N m^2], mass ``mu`` [kg/m]; the first
    ``n_modes`` vertical modes, mass-normalised (h_j = sqrt(2 / (mu L)) sin(j pi x / L)), at
    ``n_stations`` equally spaced stations, with the exact slopes. Frequencies are the beam's,
    (j pi / L)^2 sqrt(EI / mu) / (2 pi), unless ``f_hz`` gives them (then ``EI`` may be None).
    ``zeta`` and ``inertia`` (mass moment of inertia [kg m^2/m]) are passed on.

    Tests import it (``from conftest import beam_model``) or ask for the ``beam`` fixture.
    """
    import numpy as np

    from bridgesim.bridge.modal import ModalModel

    x = np.linspace(0, L, n_stations)
    j = np.arange(1, n_modes + 1)
    amp = np.sqrt(2 / (mu * L))
    h = amp * np.sin(np.pi * np.outer(x, j) / L)
    dh = amp * np.pi * j / L * np.cos(np.pi * np.outer(x, j) / L)
    if f_hz is None:
        f_hz = (j * np.pi / L) ** 2 * np.sqrt(EI / mu) / (2 * np.pi)
    z = np.zeros_like(h)
    return ModalModel(
        x=x,
        f_hz=np.broadcast_to(np.asarray(f_hz, dtype=float), (n_modes,)),
        zeta=zeta,
        h=h,
        dh=dh,
        p=z,
        dp=z,
        alpha=z,
        m=mu,
        I=inertia,
        kind=("vertical",) * n_modes,
        symmetry=tuple("symmetric" if k % 2 else "antisymmetric" for k in j),
    )


@pytest.fixture
def beam():
    """The analytic beam factory, beam_model, for tests that take it as a fixture."""
    return beam_model
