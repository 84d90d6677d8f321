"""check_log_dir: a bad --log-dir is refused before the link opens, named for what it is."""

from __future__ import annotations

import os

import pytest

from companion.errors import InputError
from companion.logs.logdir import check_log_dir


def test_a_new_folder_is_created(tmp_path):
    d = tmp_path / "a" / "b"
    assert check_log_dir(d, 0) == d
    assert d.is_dir() and list(d.iterdir()) == []  # the write probe is gone


def test_under_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match=r"under a file .*f is not a folder"):
        check_log_dir(tmp_path / "f" / "log", 0)


def test_a_file_not_a_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is a file, not a folder"):
        check_log_dir(tmp_path / "f", 0)


def test_symlink_loop(tmp_path):
    os.symlink(tmp_path / "b", tmp_path / "a")
    os.symlink(tmp_path / "a", tmp_path / "b")
    with pytest.raises(InputError, match="symbolic link loop"):
        check_log_dir(tmp_path / "a" / "log", 0)


def test_unwritable():
    # /sys refuses new entries even to root
    with pytest.raises(InputError, match=r"^--log-dir /sys/companion-log: cannot create the folder \(Operation not permitted\)$"):
        check_log_dir("/sys/companion-log", 0)


def test_too_little_free_space(tmp_path):
    with pytest.raises(InputError, match=r"too little free space \(.* MB free, .* MB needed\)"):
        check_log_dir(tmp_path, 1 << 62)


def test_message_is_one_line(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError) as err:
        check_log_dir(tmp_path / "f" / "x" / "y", 0)
    assert "\n" not in str(err.value)


def test_dangling_symlink(tmp_path):
    os.symlink(tmp_path / "nowhere", tmp_path / "link")
    with pytest.raises(InputError, match="dangling symbolic link"):
        check_log_dir(tmp_path / "link" / "log", 0)


def test_symlink_to_a_folder_is_fine(tmp_path):
    (tmp_path / "real").mkdir()
    os.symlink(tmp_path / "real", tmp_path / "link")
    assert check_log_dir(tmp_path / "link" / "log", 0).is_dir()
    assert (tmp_path / "real" / "log").is_dir()
