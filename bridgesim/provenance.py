"""Where a result came from: the version of the code that ran it and its git revision.

Both go into every ``runs`` row (``version``, ``git_revision``); the version is also a part
of each run's fingerprint (bridgesim.results.tables.fingerprint_parts).
"""

from __future__ import annotations

from pathlib import Path


def code_version() -> str:
    """The version of the code that runs (from git in a checkout, else the installed one)."""
    try:
        from ._version import version

        return version()
    except ImportError:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("bridgesim")
        except PackageNotFoundError:
            return "unknown"


def git_revision() -> str:
    """Short git revision of the package's checkout, or "unknown"."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            timeout=5,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"
