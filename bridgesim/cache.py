"""Keys for on-disk caches and content-named files, and where caches live.

Four things in bridgesim are named by a hash of what decides their content: the numba
cache folder (the package's sources), the default bridge model (its builders' sources,
numpy's and scipy's versions, mode count and damping), the SUMO network (its plain-XML
sources, the SUMO version and the netconvert options) and the modal model stored beside
results (its arrays). They all hash through :func:`digest`.

:func:`digest` frames every part with its type and byte length (and, for arrays, dtype
and shape), so no two different sequences of parts give the same bytes to hash: ``("ab",
"c")`` and ``("a", "bc")`` have different keys. This module imports only the standard
library (numpy only when an array is hashed), so :mod:`bridgesim`'s ``__init__`` can use
it before anything is compiled.

>>> digest("ab", "c") != digest("a", "bc")
True
>>> digest(b"x", 1) == digest(b"x", 1)
True
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = [
    "CacheLocationError",
    "check_locations",
    "digest",
    "numba_cache_read_only",
    "package_sources",
    "scratch_dir",
    "source_digest",
    "user_cache_dir",
    "writable",
]


def _encode(part) -> tuple[bytes, bytes]:
    """(type tag, payload bytes) of one part."""
    if isinstance(part, str):
        return b"s", part.encode("utf-8")
    if isinstance(part, (bytes, bytearray, memoryview)):
        return b"b", bytes(part)
    if part is None:
        return b"n", b""
    if isinstance(part, bool):
        return b"?", b"1" if part else b"0"
    if isinstance(part, (int, float)):
        if isinstance(part, int):
            return b"i", repr(int(part)).encode()
        return b"f", repr(float(part)).encode()
    import numpy as np

    if isinstance(part, np.ndarray) or isinstance(part, np.generic):
        arr = np.ascontiguousarray(part)
        if arr.dtype.hasobject:
            raise TypeError("digest: object arrays have no stable bytes")
        shape = ",".join(str(n) for n in arr.shape)
        return f"a{arr.dtype.str}({shape})".encode(), arr.tobytes()
    raise TypeError(f"digest: cannot hash a {type(part).__name__} (give str, bytes, int, float, None or an array)")


def digest(*parts, framed: bool = True) -> str:
    """SHA-256 of a sequence of parts, as 64 hexadecimal digits.

    Parameters
    ----------
    *parts : str, bytes, int, float, bool, None or numpy array
        What the key depends on, in order. Strings are hashed as UTF-8, numbers by their
        ``repr``, arrays by their C-ordered bytes with dtype and shape.
    framed : bool, optional
        With True (the default) every part is preceded by its type tag and byte length,
        so different part sequences never hash the same bytes. False hashes the bare
        payloads one after another (what older bridgesim file names were made of; kept
        only where a file name must not change, :func:`bridgesim.results.tables.save_model`).

    Returns
    -------
    str
        The hex digest; callers shorten it as they need (16 digits are 64 bits).
    """
    h = hashlib.sha256()
    for part in parts:
        tag, payload = _encode(part)
        if framed:
            h.update(tag + b":" + str(len(payload)).encode() + b":")
        h.update(payload)
    return h.hexdigest()


def package_sources(package_dir) -> list:
    """The package's Python sources, its subpackages' included, in a fixed order.

    Parameters
    ----------
    package_dir : str or Path
        The package's folder (``bridgesim/``).

    Returns
    -------
    list of Path
        Every ``*.py`` below it, sorted by path, so that :func:`source_digest` of the list
        changes with any edit anywhere in the package.
    """
    return sorted(Path(package_dir).rglob("*.py"))


def source_digest(paths) -> str:
    """:func:`digest` of files by name and content, in the order given.

    Parameters
    ----------
    paths : iterable of str or Path
        Files to hash; each contributes its base name and its bytes.

    Returns
    -------
    str
        The hex digest.
    """
    parts = []
    for path in paths:
        path = Path(path)
        parts += [path.name, path.read_bytes()]
    return digest(*parts)


def user_cache_dir(*names: str) -> Path:
    """bridgesim's folder in the user's cache, ``$XDG_CACHE_HOME/bridgesim`` (default ``~/.cache``).

    Parameters
    ----------
    *names : str
        Sub-folders to append (e.g. ``"models"``).

    Returns
    -------
    Path
        The folder (not created).
    """
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base, "bridgesim", *names)


# ---------------------------------------------------------------------------------------
# Where the caches live, and whether they can be used
# ---------------------------------------------------------------------------------------
class CacheLocationError(ValueError):
    """A cache location that cannot be used; the message names the variable that sets it."""


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (``lexists``: a dangling link counts)."""
    path = Path(os.path.abspath(path))
    while not os.path.lexists(path) and path.parent != path:
        path = path.parent
    return path


def writable(path) -> bool:
    """True when ``path`` is a folder this process may write in, or can be created (its
    nearest existing ancestor is such a folder). ``os.access`` follows the file system's
    own answer (a read-only mount reads as not writable; root writes anywhere)."""
    near = _nearest_existing(Path(path))
    return near.is_dir() and os.access(near, os.W_OK | os.X_OK)


def numba_cache_read_only() -> bool:
    """True when numba's cache folder (``NUMBA_CACHE_DIR``, set by ``bridgesim``'s
    ``__init__``) exists, or would be made in a folder that exists, but cannot be written:
    compiled kernels are then read from it and none is saved (:mod:`bridgesim.numba_cache`)."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    return bool(folder) and not writable(folder)


def _problem(path: Path, root: Path) -> tuple[str | None, bool]:
    """(what is wrong, False) or (None, read_only) of one cache folder.

    ``root``: the cache's top folder (bridgesim's under ``XDG_CACHE_HOME``, or numba's
    folder itself); a folder below an existing read-only root is read-only (and cold), not
    a fault. A folder that would have to be made in a folder that cannot be written, or
    that has a file in the way, or that cannot be read, is a fault.
    """
    path = Path(os.path.abspath(path))
    near = _nearest_existing(path)
    if not near.is_dir():
        kind = "a broken link" if near.is_symlink() and not near.exists() else "a file, not a folder"
        return f"{near} is {kind}", False
    if not os.access(near, os.R_OK | os.X_OK):
        return f"{near} cannot be read", False
    if os.access(near, os.W_OK | os.X_OK):
        return None, False
    root = Path(os.path.abspath(root))
    if near == path or near == root or root in near.parents:
        return None, True  # an existing read-only cache: read it, write nothing
    return f"{path} cannot be created ({near} is not writable)", False


def check_locations() -> dict:
    """Check bridgesim's cache folders before any work; raise naming the variable to set.

    The folders are bridgesim's user cache (:func:`user_cache_dir`: bridge models, SUMO
    networks), set by ``XDG_CACHE_HOME``, and numba's (``NUMBA_CACHE_DIR``, by default a
    folder of that cache). A folder may be missing (it is made on first use) or read-only
    (an HPC node's read-only home: what is there is read, nothing is written); it may not
    be a file, sit below a file, be unreadable, or need making in a folder that cannot be
    written.

    Returns
    -------
    dict
        ``{"user": read_only, "numba": read_only}`` (bools).

    Raises
    ------
    CacheLocationError
        Naming the variable, its value, what is wrong and what to do.
    """
    key = (os.environ.get("XDG_CACHE_HOME"), os.environ.get("NUMBA_CACHE_DIR"), os.path.expanduser("~"))
    if key not in _checked:  # once per process and setting (plan() asks for every run)
        _checked[key] = _check_locations()
    return _checked[key]


_checked: dict = {}


def _check_locations() -> dict:
    xdg = os.environ.get("XDG_CACHE_HOME")
    user = user_cache_dir()
    where = f"XDG_CACHE_HOME={xdg}" if xdg else f"the default user cache (XDG_CACHE_HOME unset: {user.parent})"
    problem, user_ro = _problem(user, user)
    if problem:
        raise CacheLocationError(
            f"{where}: bridgesim's cache {user} cannot be used: {problem}; set XDG_CACHE_HOME to a writable "
            "folder (e.g. export XDG_CACHE_HOME=$TMPDIR/cache)"
        )
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    numba_ro = False
    if numba_dir:
        import bridgesim

        default = os.path.abspath(numba_dir) == os.path.abspath(bridgesim._numba_cache_dir())
        problem, numba_ro = _problem(Path(numba_dir), user if default else Path(numba_dir))
        if problem:
            what = (
                "set XDG_CACHE_HOME to a writable folder, or NUMBA_CACHE_DIR to a writable folder for the kernels"
                if default
                else "set NUMBA_CACHE_DIR to a writable folder, or unset it (bridgesim then uses XDG_CACHE_HOME's)"
            )
            raise CacheLocationError(
                f"NUMBA_CACHE_DIR={numba_dir}: the compiled kernels' cache cannot be used: {problem}; {what}"
            )
    return {"user": user_ro, "numba": numba_ro}


_scratch = None


def scratch_dir() -> Path:
    """A folder of this process for what a read-only cache cannot hold (a SUMO network
    built afresh), removed at exit."""
    global _scratch
    if _scratch is None:
        import atexit
        import shutil
        import tempfile

        _scratch = Path(tempfile.mkdtemp(prefix="bridgesim-cache-"))
        atexit.register(shutil.rmtree, _scratch, True)
    return _scratch
