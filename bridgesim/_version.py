"""The version of the code that is running.

A wheel built from a git checkout carries setuptools-scm's version in its metadata, and that
is the version. The development install is editable, though: its metadata froze when it was
installed, and the sources under it have moved on since. So in a git checkout (the package
folder's parent holds ``.git``) the version is read from git at import time, with
``git describe``, in setuptools-scm's scheme:

- ``0.2.0`` on the commit tagged ``v0.2.0``, with no uncommitted changes;
- ``0.2.1.dev3+g1a2b3c4d5`` three commits after that tag (the next patch version, in
  development, at commit ``1a2b3c4d5``);
- ``...+g1a2b3c4d5.dirty`` with uncommitted changes to tracked files (setuptools-scm writes
  the date instead, ``.d20250101``);
- with no tag yet, the distance counts every commit from the first, from ``FALLBACK``
  (pyproject.toml's ``fallback_version``): ``0.2.1.dev42+g07171e4d8``.

Elsewhere (an installed wheel, or git missing or refusing) it is the installed metadata's,
else ``"unknown"``.
"""

from __future__ import annotations

import re
import subprocess
from importlib import metadata
from pathlib import Path

# the same as [tool.setuptools_scm] fallback_version in pyproject.toml
FALLBACK = "0.2.0"

_DESCRIBE = re.compile(r"^(?:(?P<tag>.+)-(?P<distance>\d+)-g)?(?P<node>[0-9a-f]+)(?P<dirty>-dirty)?$")


def _git(root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def _next(base: str) -> str:
    """The next patch version after a release: ``0.2.0`` -> ``0.2.1``."""
    parts = base.split(".")
    return ".".join([*parts[:-1], str(int(parts[-1]) + 1)]) if parts[-1].isdigit() else base + ".post1"


def from_describe(described: str, count: int | None = None) -> str | None:
    """A version from ``git describe --tags --always --dirty --long --abbrev=9`` output.

    ``count`` is the number of commits (``git rev-list --count HEAD``), used when there is no
    tag. Returns None for output this does not recognise.

    >>> from_describe("v0.2.0-0-g1a2b3c4d5")
    '0.2.0'
    >>> from_describe("v0.2.0-3-g1a2b3c4d5-dirty")
    '0.2.1.dev3+g1a2b3c4d5.dirty'
    >>> from_describe("07171e4d8", count=42)
    '0.2.1.dev42+g07171e4d8'
    """
    found = _DESCRIBE.match(described)
    if found is None:
        return None
    dirty = ".dirty" if found["dirty"] else ""
    node = found["node"]
    if found["tag"] is None:
        return f"{_next(FALLBACK)}.dev{count or 0}+g{node}{dirty}"
    tag = found["tag"].removeprefix("v")
    distance = int(found["distance"])
    if distance == 0 and not dirty:
        return tag
    return f"{_next(tag)}.dev{distance}+g{node}{dirty}"


def _from_git() -> str | None:
    root = Path(__file__).resolve().parent.parent
    # only this package's own checkout: a wheel installed into a virtual environment that
    # sits inside some git work tree must not report that tree's commit
    if not (root / ".git").exists():
        return None
    described = _git(root, "describe", "--tags", "--always", "--dirty", "--long", "--abbrev=9")
    if described is None:
        return None
    count = None
    if "-g" not in described:  # no tag: setuptools-scm counts every commit
        counted = _git(root, "rev-list", "--count", "HEAD")
        count = int(counted) if counted and counted.isdigit() else None
    return from_describe(described, count)


def version() -> str:
    """This code's version: from git in a checkout, else the installed metadata's, else "unknown".

    >>> isinstance(version(), str)
    True
    """
    found = _from_git()
    if found:
        return found
    try:
        return metadata.version("bridgesim")
    except metadata.PackageNotFoundError:
        return "unknown"


__version__ = version()
