"""Point numba's on-disk cache at a folder keyed by the hash of this package's sources.

numba's cache only notices edits to the file that defines a function, not to the functions it
calls in other modules, so a stale kernel could silently survive an edit. Keying the cache folder
by the sources makes every edit compile afresh. A user's own NUMBA_CACHE_DIR is left alone.
Must run before any module with ``@njit(cache=True)`` is imported (see ``__init__``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def source_hash() -> str:
    pkg = Path(__file__).resolve().parent
    roots = [pkg] + [p for p in (pkg / "algorithms", pkg.parent / "algorithms") if p.is_dir()]
    h = hashlib.sha256()
    for root in roots:
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "keepaway-bench" / "numba"
    path = base / source_hash()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # not writable: numba's default locations apply
    numba.config.CACHE_DIR = str(path)
