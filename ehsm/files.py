"""Files the master writes: each written whole or not at all."""
from __future__ import annotations

import os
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


__all__ = ["write_atomic"]
