"""Files the master writes: each written whole or not at all."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path: Path, write) -> Path:
    """``write(tmp)`` into a temporary file next to ``path``, then rename it into place: a file is either
    complete or absent (a full disk, an interrupt or a crash never leaves half a file, nor damages an older one)."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def check_writable(folder: Path) -> None:
    """Create ``folder`` and probe it before running, so a long run never ends unable to write."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OSError(exc.errno, f"the output folder {folder} is not writable: {exc.strerror or exc}") from None


__all__ = ["check_writable", "write_atomic"]
