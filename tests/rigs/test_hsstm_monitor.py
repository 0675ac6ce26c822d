"""The rig's per-step HSSTM contact diagnostics: compiled kernel against its NumPy reference.

Reference: :meth:`HsstmPassMonitor.update_reference` (the NumPy version built on
:meth:`HsstmTire.contact_tips`), fed the same tire states. The counters (entries, chatter,
re-contacts, tip pairs) must be equal; the force and squared-error sums agree to round-off (1e-12
relative: the same terms summed in another order); the contact memory afterwards is identical;
the belt-deflection bins (:meth:`HsstmPassMonitor.sample` against
:meth:`HsstmPassMonitor.sample_reference`, the NumPy binning of :meth:`HsstmTire.belt_deflection`)
hold the same counts and sums to 1e-9 m (the same deflections from differently ordered dot
products).
"""
import math

import numpy as np
import pytest

from hsstm_mj.rigs import hsstm_monitor_numba as hm
from hsstm_mj.rigs.single_wheel import HsstmPassMonitor
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.tire.params import load_tire
from hsstm_mj.tire.rig import WheelRig
from hsstm_mj.tire.soil_contact import SoilTire


def test_compiled_monitor_matches_numpy_reference():
    p = load_tire("michelin_ltx_235_85r16").replace(n_seg=36, n_elm=3, n_elm_ref=3)
    terrain = TerrainGrid(GridSpec(-1.0, -0.5, 4.0, 1.0, 0.02), load_soil("loose_sand_t10"))
    tire = SoilTire(p)
    r0 = p.unloaded_radius
    rig = WheelRig(tire, terrain, speed=1.0, z0=r0 - 0.03, omega0=1.0 / (r0 * 0.9), load_n=3000.0,
                   wheel_mass=20.0, damping=6000.0, spin_inertia=None)
    rig.reset()
    dt = 1e-3
    fast = HsstmPassMonitor(tire, t_start=0.05)
    ref = HsstmPassMonitor(tire, t_start=0.05)
    for k in range(300):
        out = rig.step(dt)
        t = (k + 1) * dt
        omega = out.extra["omega"]
        fast.update(t, omega, dt)
        ref.update_reference(t, omega, dt)
    for i in (hm.A_N_ERR, hm.A_ENTRIES, hm.A_CHATTER, hm.A_RECONTACTS):
        assert fast.acc[i] == ref.acc[i]
    for i in (hm.A_SQ_ERR, hm.A_CHATTER_FORCE, hm.A_TOTAL_FORCE):
        assert fast.acc[i] == pytest.approx(ref.acc[i], rel=1e-12, abs=1e-300)
    assert fast.acc[hm.A_ENTRIES] > 0 and fast.acc[hm.A_N_ERR] > 0 and fast.acc[hm.A_TOTAL_FORCE] > 0
    assert np.array_equal(fast.loaded, ref.loaded)
    assert np.array_equal(fast.last_phi, ref.last_phi)
    assert np.array_equal(fast.last_pos, ref.last_pos)
    assert fast.count.sum() > 0 and np.array_equal(fast.count, ref.count)
    assert np.allclose(fast.sum_r, ref.sum_r, rtol=0.0, atol=1e-9)
    assert np.allclose(fast.sum_y, ref.sum_y, rtol=0.0, atol=1e-9)
    m_fast, m_ref = fast.metrics(), ref.metrics()
    for key, val in m_ref.items():
        if math.isnan(val):
            assert math.isnan(m_fast[key])
        else:
            assert m_fast[key] == pytest.approx(val, rel=1e-12, abs=1e-300), key
