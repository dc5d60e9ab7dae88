"""Cache keys: equal inputs give equal keys, any change of an input a new one."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

import bridgesim
from bridgesim.cache import digest, source_digest, user_cache_dir


def test_equal_inputs_equal_keys_and_parts_are_framed():
    a = np.arange(6.0).reshape(2, 3)
    assert digest("x", b"y", 3, 0.5, None, a) == digest("x", b"y", 3, 0.5, None, a.copy())
    assert digest("ab", "c") != digest("a", "bc")
    assert digest(b"ab", b"c") != digest(b"a", b"bc")
    assert digest("1") != digest(1) != digest(1.0)
    # same bytes, other dtype or shape: another key
    assert digest(a) != digest(a.reshape(3, 2)) != digest(a.view(np.int64))
    assert digest(a) == digest(np.asfortranarray(a))  # C-order bytes whatever the layout
    with pytest.raises(TypeError, match="cannot hash"):
        digest(object())


def test_unframed_digest_is_the_plain_sha256_of_the_bytes():
    """results.save_model names model files by this: it must stay the bare SHA-256."""
    parts = (np.arange(4.0).tobytes(), np.ones(3).tobytes())
    assert digest(*parts, framed=False) == hashlib.sha256(b"".join(parts)).hexdigest()


def test_source_digest_follows_names_and_content(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    key = source_digest([tmp_path / "a.py", tmp_path / "b.py"])
    assert key == source_digest([str(tmp_path / "a.py"), str(tmp_path / "b.py")])
    (tmp_path / "b.py").write_text("y = 3\n")
    assert source_digest([tmp_path / "a.py", tmp_path / "b.py"]) != key


def test_user_cache_dir_honours_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert user_cache_dir("models") == tmp_path / "bridgesim" / "models"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert user_cache_dir() == Path.home() / ".cache" / "bridgesim"


def test_a_changed_source_changes_the_numba_folder(tmp_path):
    package = Path(bridgesim.__file__).parent
    copy = tmp_path / "pkg"
    for path in package.rglob("*.py"):  # the subpackages' sources count too
        (copy / path.relative_to(package)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, copy / path.relative_to(package))
    assert bridgesim._numba_cache_dir(copy) == bridgesim._numba_cache_dir(package)
    helper = copy / "vehicles" / "roughness.py"  # a helper the kernel calls, one folder down
    helper.write_text(helper.read_text() + "\n# a changed helper\n")
    changed = bridgesim._numba_cache_dir(copy)
    assert changed != bridgesim._numba_cache_dir(package)
    assert Path(changed).name.startswith("numba-") and Path(changed).parent.name == "bridgesim"
