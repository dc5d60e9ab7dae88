"""bridgesim: a long-span suspension bridge under turbulent wind and microscopic traffic."""

import os as _os
from pathlib import Path as _Path

from bridgesim import cache as _cache


def _numba_cache_dir(package_dir=None) -> str:
    """A numba cache folder keyed by a hash of the package's sources.

    numba's cache=True checks only the modification time of the file that defines a
    function, not of the functions it calls in other modules, so a changed helper can
    leave a stale compiled kernel in use. Keying the folder on every source file makes any
    change compile afresh, once per machine and version. ``package_dir``: the folder whose
    ``*.py`` files, subpackages' included, are hashed (default: this package's).
    """
    sources = _cache.package_sources(package_dir or _Path(__file__).parent)
    return str(_cache.user_cache_dir("numba-" + _cache.source_digest(sources)[:16]))


if "NUMBA_CACHE_DIR" not in _os.environ:
    _os.environ["NUMBA_CACHE_DIR"] = _numba_cache_dir()
if _cache.numba_cache_read_only():  # read its kernels, save none (numba alone would recompile)
    from bridgesim import numba_cache as _numba_cache  # noqa: E402

    _numba_cache.install()

from bridgesim._version import __version__ as __version__  # noqa: E402  (after the numba cache set-up)

#: the Python API's front door, imported on first use (``import bridgesim`` stays light)
_API = {
    "load_scenario": "bridgesim.config",
    "scenario_from_dict": "bridgesim.config",
    "Scenario": "bridgesim.config",
    "ScenarioError": "bridgesim.config",
    "seed_streams": "bridgesim.seeds",
    "run_realisation": "bridgesim.studies.realisation",
    "prepare_inputs": "bridgesim.studies.realisation",
    "build_run": "bridgesim.studies.realisation",
    "integrate": "bridgesim.studies.realisation",
    "Recorder": "bridgesim.studies.realisation",
    "RealisationResult": "bridgesim.studies.realisation",
    "run_study": "bridgesim.studies.study",
}
__all__ = ["__version__", *_API]


def __getattr__(name):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'bridgesim' has no attribute {name!r}")
