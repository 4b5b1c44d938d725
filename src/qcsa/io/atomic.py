"""Write a file so that readers never see a partial one."""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


def _umask_mode() -> int:
    """The permission bits a plain ``open()`` would give a new file (0o666 minus the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def atomic_write(path: str | Path) -> Iterator[BinaryIO]:
    """Yield a binary handle on a temporary file beside ``path``; it replaces ``path``
    when the block succeeds and is removed when it raises.

    The file gets the umask's permissions (as ``open()`` would give it, not mkstemp's 0600), so others
    sharing a results folder can read it. A full disk raises ``OSError`` naming ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _umask_mode())
        with os.fdopen(fd, "wb") as handle:
            yield handle
        os.replace(tmp, path)
    except OSError as exc:
        os.unlink(tmp)
        # numpy's tofile reports a short write as "N requested and M written", without an errno
        if exc.errno == errno.ENOSPC or "requested and" in str(exc):
            raise OSError(errno.ENOSPC, f"no space left on the device writing {path}") from exc
        raise
    except BaseException:
        os.unlink(tmp)
        raise
