"""The numba force kernel against the plain NumPy reference (structure_reference.forces).

Both evaluate the same formulas (SPEC (48), (93)-(100), bending, circumferential springs, rim
wrench) in a different order and with vectorised NumPy; they agree to round-off (relative 1e-12 of
the largest force, which is ~1e4 N against element forces that cancel in the inflated state).
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire import structure_reference as sr
from hsstm_mj.tire.structure import build_layout


@pytest.mark.parametrize("include_axial", [True, False])
@pytest.mark.parametrize("with_table", [True, False])
def test_numba_equals_numpy(ltx, include_axial, with_table):
    p = ltx if with_table else ltx.replace(radial_table=None)
    lay = build_layout(p)
    rng = np.random.default_rng(7)
    c = np.array([0.3, -0.1, 0.41])
    R = Rotation.from_rotvec([0.05, 1.3, -0.2]).as_matrix()
    x = lay.world_positions(c, R) + rng.normal(size=(lay.n_mass, 3)) * 0.004
    v = rng.normal(size=x.shape)
    vc = rng.normal(size=3)
    w = rng.normal(size=3) * 20.0
    f = np.zeros_like(x)
    nrm = np.zeros_like(x)
    wr = np.zeros(6)
    e = sk.explicit_forces(x, v, f, nrm, sk.work_planes(lay.LI, lay.ylat), lay.LI, lay.LF, lay.tab,
                           lay.cth, lay.sth, lay.ylat, c, R, vc, w, np.zeros((lay.n_seg, 3)),
                           np.zeros((lay.n_seg, 3)), include_axial, wr)
    fr, wrr, nr, er = sr.forces(lay, x, v, c, R, vc, w, include_axial=include_axial)
    scale = np.abs(fr).max()
    assert np.abs(f - fr).max() <= 1e-12 * scale
    assert np.abs(wr - wrr).max() <= 1e-12 * max(1.0, np.abs(wrr).max())
    assert np.abs(nrm - nr).max() <= 1e-13
    if not with_table:
        assert e == pytest.approx(er, rel=1e-12)
    if include_axial:
        # the full-force entry point is the same kernel
        f2 = np.zeros_like(x)
        sk.total_structural_forces(x, v, f2, nrm, lay.LI, lay.LF, lay.tab, lay.cth, lay.sth,
                                   lay.ylat, c, R, vc, w, wr)
        assert np.abs(f2 - fr).max() <= 1e-12 * scale


def test_reference_state_is_in_equilibrium(ltx):
    """The inflated reference shape balances pressure and hoop tension exactly (only gravity left)."""
    lay = build_layout(ltx)
    z = np.zeros(3)
    x = lay.world_positions(z, np.eye(3))
    f, wrench, _, _ = sr.forces(lay, x, np.zeros_like(x), z, np.eye(3), z, z)
    weight = lay.mass * ltx.gravity
    # pressure (~300 N per mass) and hoop tension cancel to round-off
    assert np.abs(f[:, :2]).max() < 1e-8
    assert np.allclose(f[:, 2], -weight, atol=1e-6)
    assert np.abs(wrench).max() < 1e-6
