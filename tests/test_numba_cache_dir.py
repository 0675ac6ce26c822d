"""Numba's cache directory is named by the package's sources (hsstm_mj.numba_cache_dir).

Reference: numba validates a cached kernel against its own file only, so a kernel compiled
together with callees from other files (the rig loops) must not be reused after any source file
changed. Checked on a small stand-in package: the name follows every file's content, the
directories of other versions are removed, a given ``NUMBA_CACHE_DIR`` is the base, and a
subprocess that inherits the directory of this version keeps it.
"""
import os
from pathlib import Path

import hsstm_mj
from hsstm_mj import numba_cache_dir


def _package(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "b_numba.py").write_text("y = 2\n")
    return root


def test_the_directory_follows_every_source_file_and_old_ones_go(tmp_path):
    root = _package(tmp_path)
    first = Path(numba_cache_dir(root, {}))
    assert first.parent == root / "__pycache__" / "numba"
    first.mkdir(parents=True)
    assert Path(numba_cache_dir(root, {})) == first            # same sources, same directory
    (root / "sub" / "b_numba.py").write_text("y = 3\n")        # a callee's file changes
    second = Path(numba_cache_dir(root, {}))
    assert second != first and not first.exists()


def test_a_given_cache_directory_is_the_base_and_is_inherited(tmp_path):
    root = _package(tmp_path)
    given = tmp_path / "cache"
    mine = numba_cache_dir(root, {"NUMBA_CACHE_DIR": str(given)})
    assert Path(mine).parent == given
    assert numba_cache_dir(root, {"NUMBA_CACHE_DIR": mine}) == mine


def test_numba_uses_the_directory_of_this_package():
    from numba.core import config

    here = os.path.dirname(os.path.abspath(hsstm_mj.__file__))
    assert config.CACHE_DIR == os.environ["NUMBA_CACHE_DIR"] == numba_cache_dir(here, os.environ)
