"""hsstm-mj: the Hybrid Soft Soil Tire Model (HSSTM) inside MuJoCo.

Sub-packages, one physics concern each:

- :mod:`hsstm_mj.soil`      terrain constitutive laws (pressure-sinkage, shear, damping)
- :mod:`hsstm_mj.terrain`   deformable / rigid height-field grid with per-node history
- :mod:`hsstm_mj.coupling`  the tire interface and the MuJoCo step hook
- :mod:`hsstm_mj.rigs`      MJCF test rigs (bevameter, single-wheel rig)
- :mod:`hsstm_mj.tire`      HSSTM lumped-mass flexible tire structure
- :mod:`hsstm_mj.tread`     tread / friction / single-point tire models (Magic Formula, LuGre)
- :mod:`hsstm_mj.batch`     design-of-experiment sweeps and result store
- :mod:`hsstm_mj.analysis`  plots and post-processing
- :mod:`hsstm_mj.bench`     benchmark harness (``hsstm bench``)
"""
import os as _os
import sys as _sys

# Deliberate threading: the kernels are single threaded; parallelism comes from worker processes.
_os.environ.setdefault("NUMBA_NUM_THREADS", "1")
_os.environ.setdefault("OMP_NUM_THREADS", "1")
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
_os.environ.setdefault("MKL_NUM_THREADS", "1")

__version__ = "0.1.0"


def numba_cache_dir(root, environ) -> str:
    """Numba's cache directory for this version of the package's sources (``root``: the package
    directory; ``environ``: the environment, for ``NUMBA_CACHE_DIR``, ``XDG_CACHE_HOME``).

    Numba checks a cached kernel against the file that defines it, not against the files of the
    kernels it calls: after an edit or an upgrade of ``structure_numba.py``, the compiled rig loop
    of ``hsstm_rig_numba.py`` would keep the old structure code (seen here as fast and Python paths
    no longer equal bit for bit). So the cache lives in a directory named by a hash of every source
    file of the package, under ``NUMBA_CACHE_DIR`` if it is set, else next to the sources (or in
    the user's cache directory when they are read-only); the directories of other versions there
    are removed.
    """
    import hashlib
    import shutil
    from pathlib import Path

    root = Path(root)
    digest = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    name = f"numba-{digest.hexdigest()[:16]}"
    given = environ.get("NUMBA_CACHE_DIR")
    if given and Path(given).name == name:      # inherited from a parent process of this version
        return given
    if given:
        base = Path(given)
    elif _os.access(root, _os.W_OK):
        base = root / "__pycache__" / "numba"
    else:                                          # an installed, read-only package
        base = Path(environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "hsstm_mj"
    if not given and base.is_dir():
        for old in base.glob("numba-*"):
            if old.name != name:
                shutil.rmtree(old, ignore_errors=True)
    return str(base / name)


_os.environ["NUMBA_CACHE_DIR"] = numba_cache_dir(_os.path.dirname(_os.path.abspath(__file__)),
                                                 _os.environ)
if "numba" in _sys.modules:   # numba read its configuration already
    from numba.core import config as _numba_config

    _numba_config.CACHE_DIR = _os.environ["NUMBA_CACHE_DIR"]
