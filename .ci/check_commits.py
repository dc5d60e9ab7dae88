#!/usr/bin/env python3
"""Check the commit messages since this check came in against CONTRIBUTING.md.

Every commit from the one that added this file to HEAD (merges aside: git writes their
subjects) must have

- a subject of at most 72 characters, in the imperative ("Add", not "Added" or "Adds"),
  without a full stop at its end;
- a blank line after the subject;
- a body: what changed, why, and what was measured.

The commits before this file existed are history and are not checked. Prints one line per
fault and exits 1 when there is one; in a shallow clone that lacks the commit that added
the file, it checks what the clone holds and says so.

Usage: ``python .ci/check_commits.py [REVISION_RANGE]`` (default: from the commit that
added this file to HEAD).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

#: the longest subject [characters] (git's and most tools' convention)
SUBJECT_MAX = 72
#: first words that end like a past tense or a third person but are imperatives
IMPERATIVE_EXCEPTIONS = frozenset(
    {
        "Access",
        "Address",
        "Bias",
        "Bless",
        "Bypass",
        "Compress",
        "Cross",
        "Discuss",
        "Dismiss",
        "Embed",
        "Express",
        "Focus",
        "Guess",
        "Miss",
        "Pass",
        "Press",
        "Process",
        "Redress",
        "Seed",
        "Shed",
        "Speed",
        "Stress",
        "Toss",
        "Need",
        "Feed",
        "Proceed",
        "Exceed",
        "Succeed",
        "Bed",
        "Shred",
        "Wed",
        "Thread",
        "Spread",
        "Read",
        "Reread",
    }
)
HERE = Path(__file__).resolve()


def git(*args: str) -> str:
    return subprocess.run(["git", *args], capture_output=True, text=True, check=True, cwd=HERE.parent).stdout


def default_range() -> tuple[str, str]:
    """(range, note): from the commit that added this file to HEAD."""
    rel = HERE.relative_to(Path(git("rev-parse", "--show-toplevel").strip()))
    added = git("log", "--diff-filter=A", "--format=%H", "--", f":/{rel}").split()  # from the top, not .ci/
    if not added:  # the file is not committed yet: nothing of the check's era to check
        return "HEAD..HEAD", "the check is not committed yet"
    first = added[-1]
    has_parent = (
        subprocess.run(
            ["git", "rev-parse", "--verify", "--quiet", f"{first}^"], capture_output=True, cwd=HERE.parent
        ).returncode
        == 0
    )
    return (f"{first}^..HEAD" if has_parent else "HEAD", "" if has_parent else "a shallow clone: checked what it holds")


def faults(subject: str, body_lines: list[str]) -> list[str]:
    """What is wrong with one commit message (empty: nothing)."""
    found = []
    if len(subject) > SUBJECT_MAX:
        found.append(f"subject of {len(subject)} characters (at most {SUBJECT_MAX})")
    first = subject.split(" ", 1)[0]
    if not first[:1].isupper():
        found.append(f"subject starts with {first!r}: start with a verb in the imperative, capitalised")
    elif first not in IMPERATIVE_EXCEPTIONS and (
        first.endswith(("ed", "ing")) or (first.endswith("s") and not first.endswith(("ss", "us", "is")))
    ):
        found.append(f"subject starts with {first!r}: use the imperative ({first!r} -> 'Add', not 'Added' or 'Adds')")
    if subject.endswith("."):
        found.append("subject ends with a full stop")
    if body_lines and body_lines[0].strip():
        found.append("no blank line after the subject")
    if not any(line.strip() for line in body_lines):
        found.append("no body: say what changed, why, and what was measured")
    return found


def main(argv: list[str]) -> int:
    if argv:
        revisions, note = argv[0], ""
    else:
        revisions, note = default_range()
    log = git("log", "--no-merges", "--format=%H%x00%B%x01", revisions)
    bad = 0
    checked = 0
    for entry in filter(None, (e.strip("\n") for e in log.split("\x01"))):
        sha, message = entry.split("\x00", 1)
        lines = message.rstrip("\n").split("\n")
        checked += 1
        for fault in faults(lines[0], lines[1:]):
            print(f"{sha[:10]} {lines[0][:60]!r}: {fault}")
            bad += 1
    where = f" ({note})" if note else ""
    print(f"commit messages: {checked} checked in {revisions}{where}, {bad} fault(s) (CONTRIBUTING.md, Commits)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
