"""Files and folders written whole or not at all: a reader, or a process killed halfway, never sees half of one."""

from __future__ import annotations

import os
import shutil
import tempfile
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


def folder_beside(out: Path) -> Path:
    """A new hidden temporary folder beside ``out`` (``.<name>.tmp-XXXX``) to build ``out`` in; the caller
    removes it when the build fails and hands it to :func:`publish_folder` when it is complete."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))


def publish_folder(tmp: Path, out: Path) -> Path:
    """Rename the complete folder ``tmp`` (from :func:`folder_beside`) to ``out``, readable by all (mkdtemp
    makes it 0700). An existing ``out`` is moved aside first and removed after: readers see the old folder
    or the new one, never a half-written one."""
    os.chmod(tmp, 0o755)
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, old / "x")
        os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, out)
    return out
