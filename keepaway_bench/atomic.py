"""Files written whole or not at all: a reader, or a process killed halfway, never sees half a file."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable


def write_atomic(path: str | Path, write: Callable[[Path], object], suffix: str = ".tmp") -> Path:
    """Write ``path`` by ``write(tmp)`` into a temporary file beside it, then rename that into place (one
    rename: readers see the old file or the new one). The temporary file, ``.<name>.<pid><suffix>``, is
    removed when ``write`` fails; ``suffix`` can keep an extension a writer reads the format from."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}{suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
