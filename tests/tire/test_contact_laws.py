"""Rigid-ground contact laws: numba kernels against their NumPy references, and Coulomb's limit.

References: ``contact_reference`` (same formulas, vectorised; agreement to 1e-12 relative); the
Coulomb cone (tangential force = mu N while sliding, below it while sticking) and the penalty law
``N = k_s (-gap)`` at rest (closed form); the damping the laws report for the structure's implicit
treatment (``O_DAMP``, ``O_DDIR``) is the derivative of their force with respect to the tip
velocity (central differences; the force is linear in it while the tip sticks and N > 0, so only
round-off separates them: 1e-6 relative).

The sliding friction of the whole tire converges under substep refinement (see
:func:`test_sliding_friction_converges_with_the_substep`).
"""
import numpy as np
import pytest

from hsstm_mj.tire import contact_reference as cr
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.contact_numba import pack_rigid, rigid_bristle_coulomb, rigid_viscous_coulomb
from hsstm_mj.tire.ground_shapes import GroundShape, empty_terrain_arrays
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.rig import WheelRig, free_rolling_omega
import hsstm_mj.tread.lugre_numba  # noqa: F401  (registers the "lugre" law)


def _tips(n, rng):
    tips = np.zeros((n, sk.N_TIPCOL))
    tips[:, 0:3] = rng.normal(size=(n, 3)) * 0.1
    tips[:, 3:6] = rng.normal(size=(n, 3))
    et = rng.normal(size=(n, 3))
    tips[:, sk.T_ET:sk.T_ET + 3] = et / np.linalg.norm(et, axis=1)[:, None]
    gn = np.column_stack([rng.normal(size=(n, 2)) * 0.2, np.ones(n)])
    tips[:, sk.T_GNORMAL:sk.T_GNORMAL + 3] = gn / np.linalg.norm(gn, axis=1)[:, None]
    tips[:, sk.T_GAP] = rng.uniform(-0.002, 0.001, n)
    tips[:, sk.T_AREA] = 4e-4
    tips[:, sk.T_KT] = 2.4e4
    tips[:, sk.T_KL] = 2.0e4
    tips[:, sk.T_KR] = 1.2e5
    return np.ascontiguousarray(tips)


def test_laws_equal_their_references(ltx):
    rng = np.random.default_rng(4)
    n = 200
    tips = _tips(n, rng)
    rows = np.arange(n, dtype=np.int64)
    lpar = pack_rigid(ltx)
    state = np.zeros((n, 4))
    state[::2, 0:3] = tips[::2, 0:3] + rng.normal(size=(n // 2, 3)) * 1e-3
    state[::2, 3] = 1.0
    terr = empty_terrain_arrays()
    out = np.zeros((n, sk.N_OUTCOL))
    st = state.copy()
    rigid_bristle_coulomb(tips, rows, st, lpar, 0, np.zeros(6), terr, 1e-4, out)
    ref, st_ref = cr.rigid_bristle_coulomb(tips, rows, state, lpar)
    assert np.allclose(out, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert np.allclose(st, st_ref, rtol=1e-12, atol=1e-15)
    out2 = np.zeros((n, sk.N_OUTCOL))
    rigid_viscous_coulomb(tips, rows, np.zeros((n, 1)), lpar, 0, np.zeros(6), terr, 1e-4, out2)
    ref2 = cr.rigid_viscous_coulomb(tips, lpar)
    assert np.allclose(out2, ref2, rtol=1e-12, atol=1e-12 * np.abs(ref2).max())


def test_penalty_and_coulomb_limit(ltx):
    lpar = pack_rigid(ltx)
    tips = _tips(1, np.random.default_rng(0))
    tips[0, 3:6] = 0.0                       # at rest: no damping term
    tips[0, sk.T_GAP] = -1e-3
    state = np.zeros((1, 4))
    out = np.zeros((1, sk.N_OUTCOL))
    rows = np.zeros(1, dtype=np.int64)
    rigid_bristle_coulomb(tips, rows, state, lpar, 0, np.zeros(6), empty_terrain_arrays(), 0.0, out)
    kp = ltx.k_penalty * 4e-4
    ks = 1.2e5 * kp / (1.2e5 + kp)
    assert out[0, sk.O_NORMAL] == pytest.approx(ks * 1e-3, rel=1e-12)
    # drag the undeflected tip 1 m away from its stuck point: it must slide at mu N
    tips[0, 0:3] += tips[0, sk.T_ET:sk.T_ET + 3]
    rigid_bristle_coulomb(tips, rows, state, lpar, 0, np.zeros(6), empty_terrain_arrays(), 0.0, out)
    ft = np.hypot(out[0, sk.O_SHEAR1], out[0, sk.O_SHEAR2]) * 4e-4
    assert ft == pytest.approx(ltx.mu * out[0, sk.O_NORMAL], rel=1e-12)


@pytest.mark.parametrize("law", [rigid_bristle_coulomb, rigid_viscous_coulomb])
def test_reported_damping_is_the_velocity_derivative_of_the_normal_force(ltx, law):
    lpar = pack_rigid(ltx.replace(mu=5.0))          # bristle law: every tip sticks
    rng = np.random.default_rng(7)
    n = 50
    tips = _tips(n, rng)
    tips[:, sk.T_GAP] = rng.uniform(-0.002, -0.0005, n)     # all in contact, well away from N = 0
    tips[:, 3:6] *= 0.01
    rows = np.arange(n, dtype=np.int64)
    terr = empty_terrain_arrays()
    state = np.zeros((n, 4))
    state[:, 0:3] = tips[:, 0:3] + rng.normal(size=(n, 3)) * 1e-4
    state[:, 3] = 1.0

    def force(t):
        out = np.zeros((n, sk.N_OUTCOL))
        law(t, rows, state.copy(), lpar, 0, np.zeros(6), terr, 0.0, out)
        return out

    out = force(tips)
    assert np.all(out[:, sk.O_NORMAL] > 0.0)
    d = out[:, sk.O_DDIR:sk.O_DDIR + 3]
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    eps = 1e-5
    for q in range(3):
        tp, tm = tips.copy(), tips.copy()
        tp[:, 3 + q] += eps
        tm[:, 3 + q] -= eps
        dfn = (force(tp)[:, sk.O_NORMAL] - force(tm)[:, sk.O_NORMAL]) / (2 * eps)
        # N = k_s (-gap) - c (v . n): dN/dv_q = -c n_q, and the reported direction is n
        assert np.allclose(dfn, -out[:, sk.O_DAMP] * d[:, q], rtol=1e-6,
                           atol=1e-6 * out[:, sk.O_DAMP].max())


def _sliding_force(params, law, nsub):
    """Mean F_x, F_z [N] over the last 0.1 s of 0.5 s and the substeps used: the LTX under 5 kN at
    10 m/s on flat rigid ground, its spin prescribed 30 % above free rolling (the whole patch
    slides), ``nsub`` substeps per 1 ms step (0: the tire's own choice)."""
    tire = HsstmTire(params, contact_law=law)
    load, speed, dt = 5000.0, 10.0, 1e-3
    defl = load / 2.1e5
    rig = WheelRig(tire, GroundShape.flat(), speed=speed, z0=params.unloaded_radius - defl,
                   omega0=1.3 * free_rolling_omega(params, speed, defl), load_n=load,
                   wheel_mass=30.0, damping=1500.0, spin_inertia=None)
    if nsub:
        tire._nsub[dt] = nsub
    rig.reset()
    forces = np.array([rig.step(dt).force_world for _ in range(500)])[-100:]
    return forces[:, 0].mean(), forces[:, 2].mean(), tire.substeps(dt)


@pytest.mark.parametrize("law, tolerance", [("rigid_bristle_coulomb", 0.07), ("lugre", 0.11)])
def test_sliding_friction_converges_with_the_substep(ltx, law, tolerance):
    """Reference: convergence under substep refinement, and Coulomb's limit for the bristle law.

    With the whole patch sliding the bristle law's F_x must approach ``mu F_z`` (Coulomb; measured
    1.0003 mu F_z at 32 substeps, the tolerance 2 % covers the rolling resistance and the tips that
    still stick at the entry). At the default substep (4 for the LTX) the error is first order:
    measured 5.0 % above the value at 32 for the bristle law, 8.2 % for the LuGre brush
    (2026-12-25); the tolerances leave 2-3 points for other changes of the structure. Friction
    taken from the whole penalty force, damping at the pre-kick velocity included, gave 24 % and
    38 % (docs/tire_structure.md, "Tread friction and the normal damping"): this test fails on it.
    """
    fx_def, fz_def, nsub = _sliding_force(ltx, law, 0)
    fx_fine, fz_fine, _ = _sliding_force(ltx, law, 32)
    assert nsub == 4
    assert fz_def == pytest.approx(5000.0 + 30.0 * 9.81, rel=1e-3)   # the rig's load + wheel weight
    assert fz_fine == pytest.approx(fz_def, rel=1e-3)
    assert 0.0 < fx_def / fx_fine - 1.0 < tolerance
    if law == "rigid_bristle_coulomb":
        assert fx_fine / (ltx.mu * fz_fine) == pytest.approx(1.0, abs=0.02)
        assert fx_def / (ltx.mu * fz_def) < 1.0 + tolerance
