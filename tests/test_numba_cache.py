"""The numba cache folder is keyed by the package sources (keepaway_bench/_numba_cache.py)."""

import os
import subprocess
import sys

from keepaway_bench import _numba_cache


def test_source_hash_is_stable_and_names_the_cache_folder():
    import numba

    h = _numba_cache.source_hash()
    assert h == _numba_cache.source_hash() and len(h) == 16
    if not os.environ.get("NUMBA_CACHE_DIR"):
        assert numba.config.CACHE_DIR.endswith(os.path.join("keepaway-bench", "numba", h))


def test_user_numba_cache_dir_wins(tmp_path):
    code = "import keepaway_bench, numba; print(numba.config.CACHE_DIR)"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(tmp_path)
