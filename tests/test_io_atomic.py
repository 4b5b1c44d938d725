"""The atomic writer: permissions of a plain open(), a message naming the file when the disk is full."""

import errno
import os
import stat

import pytest

from qcsa.io.atomic import atomic_write


def test_new_files_get_the_umask_permissions(tmp_path):
    previous = os.umask(0o022)
    try:
        with atomic_write(tmp_path / "out.bin") as handle:
            handle.write(b"x")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "out.bin").stat().st_mode) == 0o644


def test_a_full_disk_names_the_file_and_leaves_nothing(tmp_path):
    target = tmp_path / "scores.npz"
    with pytest.raises(OSError, match=f"no space left on the device writing {target}") as error:
        with atomic_write(target) as handle:
            handle.write(b"partial")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert error.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_other_errors_pass_through_and_leave_nothing(tmp_path):
    with pytest.raises(ValueError, match="bad table"):
        with atomic_write(tmp_path / "t.parquet"):
            raise ValueError("bad table")
    assert list(tmp_path.iterdir()) == []
