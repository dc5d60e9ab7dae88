"""The commit-message check CI runs (.ci/check_commits.py; CONTRIBUTING.md, Commits)."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / ".ci" / "check_commits.py"


def _module():
    spec = importlib.util.spec_from_file_location("check_commits", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    "message, fault",
    [
        ("Add the manifest\n\nWhat, why, measured.", None),
        ("Process damaged runs again\n\nBody.", None),
        ("Added the manifest\n\nBody.", "use the imperative"),
        ("Adds the manifest\n\nBody.", "use the imperative"),
        ("add the manifest\n\nBody.", "capitalised"),
        ("Add " + "x" * 70 + "\n\nBody.", "subject of 74 characters"),
        ("Add the manifest.\n\nBody.", "full stop"),
        ("Add the manifest\nBody at once.", "no blank line"),
        ("Add the manifest", "no body"),
    ],
)
def test_each_rule_of_a_commit_message(message, fault):
    lines = message.split("\n")
    found = _module().faults(lines[0], lines[1:])
    if fault is None:
        assert found == []
    else:
        assert any(fault in f for f in found), found


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_only_the_commits_since_the_check_came_in_are_checked(tmp_path):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    git("config", "user.email", "ci@example.org")
    git("config", "user.name", "ci")
    (tmp_path / "a").write_text("1")
    git("add", "a")
    git("commit", "-q", "-m", "an old commit of the history, long before the conventions were agreed on by anyone")
    (tmp_path / ".ci").mkdir()
    shutil.copy(SCRIPT, tmp_path / ".ci" / "check_commits.py")
    git("add", ".ci")
    git("commit", "-q", "-m", "Check commit messages in CI\n\nWhy and what.")
    run = [sys.executable, str(tmp_path / ".ci" / "check_commits.py")]
    done = subprocess.run(run, cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0 and "2 checked" not in done.stdout and "1 checked" in done.stdout, done.stdout
    (tmp_path / "a").write_text("2")
    git("commit", "-qam", "Fixed a thing")
    done = subprocess.run(run, cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 1 and "use the imperative" in done.stdout and "no body" in done.stdout, done.stdout
