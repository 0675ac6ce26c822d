"""Bit-identical reruns do not depend on numba's cache: a run right after a fresh compile and a
run loading the kernels from the cache give the same forces, bit for bit.

Reference: the same script run twice in subprocesses sharing an empty ``NUMBA_CACHE_DIR`` (the
first compiles and writes the cache, the second loads it). LLVM's reassociation ('reassoc'
fast-math flag) made the JIT-compiled and the cached structure kernels differ by 1e-10 relative
(docs/performance.md, "HSSTM tire structure"); this guards the HSSTM tire on soil (structure and
soil law) and the rigid wheel (whose shear pass is compiled with fast-math).
"""
import os
import subprocess
import sys

import numpy as np
import pytest

SCRIPT = """
import sys
import numpy as np
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.tire.params import load_tire
from hsstm_mj.tire.rig import WheelRig
from hsstm_mj.tire.soil_contact import SoilTire
from hsstm_mj.wheel.rigid import RigidWheel, RigidWheelParams

ltx = load_tire("michelin_ltx_235_85r16")
rows = []
for tire, r0 in ((SoilTire(ltx), ltx.unloaded_radius), (RigidWheel(RigidWheelParams(0.3, 0.2)), 0.3)):
    terrain = TerrainGrid(GridSpec(-1.0, -0.5, 3.0, 1.0, 0.02), load_soil("loose_sand_t10"))
    rig = WheelRig(tire, terrain, speed=1.0, z0=r0 - 0.02, omega0=1.0 / (r0 * 0.9), load_n=3000.0,
                   wheel_mass=20.0, damping=6000.0, spin_inertia=None)
    rig.reset()
    for _ in range(150):
        out = rig.step(1e-3)
        rows.append(np.r_[out.force_world, out.moment_world])
np.save(sys.argv[1], np.array(rows))
"""


@pytest.mark.slow
def test_fresh_compile_and_cached_kernels_give_identical_runs(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    results = []
    for k in range(2):
        path = tmp_path / f"run{k}.npy"
        subprocess.run([sys.executable, "-c", SCRIPT, str(path)], env=env, check=True,
                       timeout=900)
        results.append(np.load(path))
    assert any((tmp_path / "numba_cache").rglob("*.nbi"))     # the second run had a cache to load
    assert np.all(np.isfinite(results[0])) and np.abs(results[0][:, 2]).max() > 1000.0
    assert np.array_equal(results[0], results[1])
