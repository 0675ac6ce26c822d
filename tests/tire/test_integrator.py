"""The tire's substep integrator: energy, stability limit, refusal, explicit vs implicit.

References: energy conservation (kinetic + elastic + gravity - work of the follower pressure, which
the kernel integrates with the trapezoidal rule) of an undamped free tire on a clamped rim; the
integrator is second order, so halving the substep must cut the energy error by >= 3x (ideal 4x);
the explicit Verlet stability limit (beyond ~1.25x the automatic substep the scheme may be unstable;
at 3x it must be); the explicit and the implicit treatment of the circumferential springs solve the
same equations (static deflection within 1 %); in free rolling, the implicit treatment's rolling
resistance converges under substep refinement to that of the fully explicit integrator.
"""
import numpy as np
import pytest
from numba import njit

from hsstm_mj.coupling.interface import WheelState
from hsstm_mj.errors import InputError, SimulationBlowUp
from hsstm_mj.tire import structure as st
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire import structure_reference as sr
from hsstm_mj.tire.contact_numba import register_contact_law
from hsstm_mj.tire.ground_shapes import GroundShape, resolve_ground
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.rig import WheelRig, free_rolling_omega
from hsstm_mj.tire.static import press_flat
from hsstm_mj.tread import lugre_numba  # noqa: F401  (registers the "lugre" law)

UNDAMPED = dict(c_sr=0.0, c_st=0.0, c_sl=0.0, c_br=0.0, c_bt=0.0, c_bl=0.0, c_ea=0.0, c_ei=0.0,
                c_penalty=0.0, radial_table=None)
AT_REST = WheelState(np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
FAR = GroundShape.flat(-10.0)


def _energy_error(p, scale, v0, steps=200, theta=None):
    """Largest energy error over ``steps`` 1 ms steps of the free tire (``theta`` overrides the
    layout's, below the file range for the consistency check)."""
    h = HsstmTire(p).h_max
    t = HsstmTire(p.replace(max_substep=h * scale))
    if theta is not None:
        t.layout.LF[sk.F_THETA] = theta
    t.reset(AT_REST, FAR)
    t.v[:] = v0
    t._refresh_forces(AT_REST, FAR)
    z = np.zeros(3)
    e0 = sr.energy(t.layout, t.x, t.v, z, np.eye(3))
    err = 0.0
    for _ in range(steps):
        t.step(AT_REST, FAR, 1e-3)
        e = sr.energy(t.layout, t.x, t.v, z, np.eye(3))
        err = max(err, abs(e["total"] - t.pressure_work - e0["total"]) / e0["kinetic"])
    return err


def test_energy_error_converges_under_refinement(ltx):
    """The scheme's consistency: with theta = 1/2 (below the file range, see the next test) and no
    damping, the energy error of 0.2 s of free vibration from random velocities falls by more than
    4x per halving of the substep (second order; measured 1.50 -> 0.169 -> 0.019, 8.9x and 8.8x:
    the approximate factorisation's cross term is O(h^4)). At the default substep the error is
    large because random velocities put energy into the modes near the substep's limit, which the
    belt's factorisation shifts."""
    p = ltx.replace(**UNDAMPED)
    v0 = np.random.default_rng(0).normal(size=(p.n_seg * p.n_elm, 3)) * 0.05
    e1 = _energy_error(p, 1.0, v0, theta=0.5)
    e2 = _energy_error(p, 0.5, v0, theta=0.5)
    e4 = _energy_error(p, 0.25, v0, theta=0.5)
    assert e1 < 2.0
    assert e2 < e1 / 4.0 and e4 < e2 / 4.0


@pytest.mark.parametrize("nsub", [None, 3])
def test_undamped_energy_never_grows_at_the_smallest_theta(ltx, nsub):
    """Stability over a long run: an undamped free tire (random velocities) at theta = 0.55, the
    smallest the files allow, for 4 s at the default substep and at 3 substeps (the soil law's):
    the energy falls as theta > 1/2 damps the high modes and then stays put (it must not rise by
    more than 1 % of the initial kinetic energy from its level after 0.5 s). With theta = 1/2 it
    grew after about 1.5 s (1.1x the initial kinetic energy, then 8x at 1.75 s), which is why the
    file range starts at 0.55: the belt's approximate factorisation P_s M^-1 P_b is not symmetric."""
    p = ltx.replace(theta=0.55, **UNDAMPED)
    t = HsstmTire(p)
    if nsub is not None:
        t._nsub[1e-3] = nsub
    t.reset(AT_REST, FAR)
    t.v[:] = np.random.default_rng(0).normal(size=t.v.shape) * 0.05
    t._refresh_forces(AT_REST, FAR)
    z = np.zeros(3)
    e0 = sr.energy(t.layout, t.x, t.v, z, np.eye(3))
    levels = []
    for _ in range(4000):
        t.step(AT_REST, FAR, 1e-3)
        e = sr.energy(t.layout, t.x, t.v, z, np.eye(3))
        levels.append(e["total"] - t.pressure_work)
    assert max(levels[3500:]) <= levels[499] + 0.01 * e0["kinetic"]


def test_default_theta_numerical_damping_is_negligible(ltx):
    """theta = 0.6 damps the extensional / lateral-bending frequencies above ~1/h, and the low modes
    only through their small share of stiff-spring energy: the belt translating laterally (47 Hz)
    and vertically (78 Hz) on its sidewalls loses energy at an equivalent damping ratio of 0.0014
    at the default 4 substeps (0.0009 at the former 5: it grows with h), below 1/13 of the
    smallest measured modal damping (Table 13: 0.021)."""
    p = ltx.replace(**UNDAMPED)
    v0 = np.zeros((p.n_seg * p.n_elm, 3))
    v0[:, 1] = 0.1
    v0[:, 2] = 0.1
    loss = _energy_error(p, 1.0, v0, steps=300)
    zeta = -np.log(1.0 - loss) / (2.0 * 2.0 * np.pi * 47.0 * 0.3)
    assert zeta < 1.6e-3


def test_automatic_substep_is_stable_and_not_overly_conservative(ltx):
    t = HsstmTire(ltx)
    assert t.substeps(1e-3) == int(np.ceil(1e-3 / t.h_max))
    ground = GroundShape.flat(0.0)
    w = WheelState(np.array([0.0, 0.0, ltx.unloaded_radius - 0.02]), np.eye(3), np.zeros(3),
                   np.zeros(3))
    t.reset(w, ground)
    for _ in range(300):
        out = t.step(w, ground, 1e-3)
    assert np.all(np.isfinite(t.x)) and out.force_world[2] > 1000.0
    fast = HsstmTire(ltx)
    fast.h_max = 3.0 * t.h_max
    fast.reset(w, ground)
    with pytest.raises(SimulationBlowUp, match="mass"):
        for _ in range(300):
            fast.step(w, ground, 1e-3)


@pytest.mark.parametrize("law", ["rigid_bristle_coulomb", "lugre"])
def test_substep_frequency_with_flat_contact_matches_dense_eigenvalues(ltx, law):
    """Reference: the largest eigenvalue modulus of the dense K / m (numpy eig) of the explicit part
    about the reference shape plus the per-mass tread blocks ``k_n e_r e_r^T + k_t (I - e_r
    e_r^T) + k_c e_t e_r^T`` (with the friction coupling, non-symmetric) built here from the
    segment angles; ARPACK must agree within 0.1 % (an underestimate would make the substep too
    long). The orientation bound stays within ANY_ORIENTATION_MARGIN of its limit (its
    construction), and the in-contact frequency lies between the structure's own and Weyl's
    bound. The friction coupling leaves the top of the spectrum alone (its mode is radial): with
    the coupling along the lateral axis instead, or of random direction and sign per mass, the
    largest modulus is the same to 1e-9."""
    t = HsstmTire(ltx, contact_law=law)
    lay = t.layout
    k_n, k_t, k_c = (lay.n_tip * k for k in t.law.split_stiffness(ltx, lay.LF[sk.F_TIPAREA]))
    assert k_c > 0.0
    w_flat = st.explicit_omega_max(lay, contact=(k_n, k_t, k_c))
    w_s = st.explicit_omega_max(lay)
    n = lay.n_mass
    K = np.empty((3 * n, 3 * n))
    nt = n * lay.n_tip
    gcode, gpar, tarr = resolve_ground(FAR)
    sk.force_jacobian(np.ascontiguousarray(lay.world_positions(np.zeros(3), np.eye(3))),
                      np.zeros((nt, t.law.n_state)), np.zeros(n, dtype=np.int64), lay.LI, lay.LF,
                      lay.tab, lay.cth, lay.sth, lay.ylat, lay.tip_off, np.zeros(3), np.eye(3),
                      t.law.address, t.lpar, gcode, gpar, tarr, np.zeros((nt, sk.N_TIPCOL)),
                      np.zeros(nt, dtype=np.int64), np.zeros(nt, dtype=np.int64),
                      np.zeros((nt, sk.N_OUTCOL)), 1e-7, K, np.empty((3 * n, 3 * n)))
    th = (np.arange(n) // lay.n_elm) * lay.LF[sk.F_DTH]
    e_r = np.stack([np.sin(th), np.zeros(n), np.cos(th)], axis=1)
    e_t = np.stack([np.cos(th), np.zeros(n), -np.sin(th)], axis=1)
    rng = np.random.default_rng(7)
    ang = rng.uniform(0.0, 2.0 * np.pi, n)
    e_rand = np.cos(ang)[:, None] * e_t + np.sin(ang)[:, None] * np.array([0.0, 1.0, 0.0])
    e_rand *= rng.uniform(-1.0, 1.0, n)[:, None]
    w_dense = []
    for d in (e_t, np.tile([0.0, 1.0, 0.0], (n, 1)), e_rand):
        Kc = K.copy()
        for k in range(n):
            Kc[3 * k:3 * k + 3, 3 * k:3 * k + 3] += (k_t * np.eye(3) + (k_n - k_t) * np.outer(
                e_r[k], e_r[k]) + k_c * np.outer(d[k], e_r[k]))
        w_dense.append(np.sqrt(np.max(np.abs(np.linalg.eigvals(Kc / lay.mass)))))
    assert w_flat == pytest.approx(w_dense[0], rel=1e-3)
    assert w_dense[1] == pytest.approx(w_dense[0], rel=1e-9)
    assert w_dense[2] == pytest.approx(w_dense[0], rel=1e-9)
    w_any = np.sqrt(w_s ** 2 + t.law.max_stiffness(ltx, lay.LF[sk.F_TIPAREA]) * lay.n_tip / lay.mass)
    assert w_s < w_flat < w_any
    z = st.explicit_stiffness_bound(lay, t.law)[1] / (2.0 * lay.mass * w_any)
    assert t.h_max <= st.ANY_ORIENTATION_MARGIN * 2.0 / w_any * (np.sqrt(1 + z * z) - z) * (1 + 1e-12)


def test_refuses_a_substep_count_beyond_the_limit(ltx):
    t = HsstmTire(ltx.replace(belt_mass=1e-4, k_bt=1e10))
    with pytest.raises(InputError, match="substeps"):
        t.step(AT_REST, FAR, 1e-3)


@pytest.mark.slow
def test_explicit_and_implicit_circumferential_agree(ltx):
    imp = press_flat(ltx, [3000.0], settle_s=0.1)
    exp = press_flat(ltx.replace(circumferential="explicit"), [3000.0], settle_s=0.1)
    assert exp["deflection_m"][0] == pytest.approx(imp["deflection_m"][0], rel=0.01)
    assert HsstmTire(ltx.replace(circumferential="explicit")).h_max < 0.5 * HsstmTire(ltx).h_max


@njit(sk.CONTACT_LAW_SIG, cache=True)
def _frictionless(tips, rows, state, lpar, gcode, gpar, terrain, dt, out):
    """A replacement law for the test: linear penalty along the ground normal, no friction."""
    for a in range(tips.shape[0]):
        for q in range(sk.N_OUTCOL):
            out[a, q] = 0.0
        gap = tips[a, sk.T_GAP]
        out[a, sk.O_GAP] = gap
        if gap < 0.0:
            fn = -lpar[0] * tips[a, sk.T_AREA] * gap
            for q in range(3):
                out[a, q] = fn * tips[a, sk.T_GNORMAL + q]
                out[a, sk.O_POINT + q] = tips[a, q]
                out[a, sk.O_GNORMAL + q] = tips[a, sk.T_GNORMAL + q]
            out[a, sk.O_NORMAL] = fn
            out[a, sk.O_PRESSURE] = fn / tips[a, sk.T_AREA]
            out[a, sk.O_CONTACT] = 1.0


def test_contact_law_is_replaceable(ltx):
    law = register_contact_law("test_frictionless", _frictionless, 1,
                               lambda p: np.array([p.k_tread_radial]),
                               lambda p, area: p.k_tread_radial * area)
    t = HsstmTire(ltx, contact_law=law)
    ground = GroundShape.flat(0.0)
    w = WheelState(np.array([0.0, 0.0, ltx.unloaded_radius - 0.015]), np.eye(3), np.zeros(3),
                   np.zeros(3))
    t.reset(w, ground)
    for _ in range(200):
        out = t.step(w, ground, 1e-3)
    fc = t.contact_forces()
    assert out.force_world[2] > 1000.0 and len(fc) > 0
    assert np.abs(fc[:, :2]).max() < 1e-9 * fc[:, 2].max()
    with pytest.raises(InputError, match="CONTACT_LAW_SIG"):
        register_contact_law("bad", lambda *a: None, 1, None, None)


def _rolling_resistance(p, nsub=None):
    """Mean F_x [N] of the LTX rolling freely at 10 m/s under 5 kN, over 1.0-1.5 s."""
    tire = HsstmTire(p)
    if nsub is not None:
        tire._nsub[1e-3] = nsub
    defl = 5000.0 / 2.9e5
    rig = WheelRig(tire, GroundShape.flat(0.0), speed=10.0, z0=p.unloaded_radius - defl,
                   omega0=free_rolling_omega(p, 10.0, defl), load_n=5000.0, wheel_mass=30.0,
                   spin_inertia=1.2, damping=3000.0)
    rig.reset()
    fx = [rig.step(1e-3).force_w[0] for _ in range(1500)]
    return float(np.mean(fx[1000:]))


@pytest.mark.slow
def test_rolling_resistance_converges_to_the_explicit_integrator(ltx):
    """Reference: the same run with every element explicit (velocity Verlet at its own stability
    limit, 191 substeps per ms; -37.10 N, a coefficient of 0.0070, what c_penalty is calibrated to;
    unchanged at 382). Two parts of the implicit scheme make it converge: the strip springs and
    bending are linearised about the substep's midpoint predictor ``x + h v / 2`` (about the start
    of the substep the spring directions were first order: +25 / +13 / +6.9 % at 7 / 14 / 28
    substeps with c_penalty = 100 kPa s/m), and the tread damping is trapezoidal
    (``implicit_contact_damping``; at the half-kick velocity it was first order and limited the
    substep). What remains is the first-order term of theta = 0.6. Measured errors: 12.5 / 8.7 /
    2.2 / 0.84 % at 4 (default, the belt implicit) / 5 / 14 / 28 substeps (9.0 % at 5 with the
    belt explicit). Bounds: about 1.3x those at the default, 1.5x at 14 and 28, and the error must
    fall by more than 2x per halving."""
    ref = _rolling_resistance(ltx.replace(circumferential="explicit"))
    assert -ref / (5000.0 + 30.0 * 9.81) == pytest.approx(0.0070, abs=0.0002)
    err = {n: abs(_rolling_resistance(ltx, n) / ref - 1.0) for n in (14, 28)}
    assert HsstmTire(ltx).substeps(1e-3) == 4
    assert abs(_rolling_resistance(ltx) / ref - 1.0) < 0.16
    assert err[14] < 0.035 and err[28] < 0.013
    assert err[14] > 2.0 * err[28]


def test_implicit_part_does_not_see_the_seam_of_the_ring(ltx):
    """The implicit part keeps the ring in flat planes with ghost entries at its seam (segment 0
    follows segment n_seg - 1). Reference: the same tire with its segments relabelled cyclically
    (the seam moved by 7 segments: positions, velocities and segment angles rolled together) is
    the same mechanical system, so the update must be the same up to the round-off of the cyclic
    solves, which start their elimination at another segment (measured 1e-15 of the largest
    velocity increment; a ghost off by one segment gives an error of order one)."""
    tire = HsstmTire(ltx)
    rig = WheelRig(tire, GroundShape.flat(0.0), speed=10.0, z0=ltx.unloaded_radius - 0.017,
                   omega0=free_rolling_omega(ltx, 10.0, 0.017), load_n=5000.0, wheel_mass=30.0,
                   spin_inertia=1.2, damping=3000.0)
    rig.reset()
    for _ in range(40):
        rig.step(1e-3)
    lay = tire.layout
    w = rig.wheel_state()
    ns, ne = lay.n_seg, lay.n_elm
    h = 1e-3 / tire.substeps(1e-3)
    beltfac = np.empty((sk.N_BELT_FACTOR, ne))
    sk.belt_factor(lay.LF, ne, h, lay.LF[sk.F_THETA], beltfac)

    def update(x, v, cth, sth):
        x, v = x.copy(), v.copy()
        sk.implicit_stiff(x, v, h, lay.LF[sk.F_THETA], lay.LI, lay.LF, cth, sth, lay.ylat,
                          np.array(w.position), np.array(w.rotation), np.array(w.velocity),
                          np.array(w.angular_velocity), st.lateral_factor(lay, h),
                          beltfac, sk.work_planes(lay.LI, lay.ylat), np.empty((3, 3)),
                          np.empty((ns, 3)), np.empty((ns, 3)))
        return x, v

    def roll(a, k):
        return np.roll(a.reshape(ns, ne, -1), k, axis=0).reshape(a.shape)

    x0, v0 = tire.x.copy(), tire.v.copy()
    x1, v1 = update(x0, v0, lay.cth, lay.sth)
    xr, vr = update(roll(x0, 7), roll(v0, 7), np.roll(lay.cth, 7), np.roll(lay.sth, 7))
    dv = v1 - v0
    assert np.abs(dv).max() > 1e-3                       # the step does something
    assert np.abs(roll(vr, -7) - v1).max() < 1e-9 * np.abs(dv).max()
    assert np.abs(roll(xr, -7) - x1).max() < 1e-12


def test_work_planes_hold_the_largest_layout():
    """Reference: the loader's ranges (hsstm_mj.tire.params.INTEGERS). A plane of the implicit
    part's work arrays holds the masses and 2 n_elm ghosts on either side at a compile-time
    stride, so the largest layout a tire file may ask for must fit it."""
    from hsstm_mj.tire.params import INTEGERS
    n_seg, n_elm = INTEGERS["n_seg"][2], INTEGERS["n_elm"][2]
    assert n_seg * n_elm + 4 * n_elm <= sk.IMP_PLANE
    LI = np.zeros(6, dtype=np.int64)
    LI[sk.I_NS], LI[sk.I_NE] = 12, 3
    planes = sk.work_planes(LI, np.array([-0.1, 0.0, 0.1]))
    assert [a.size for a in planes] == [n * sk.IMP_PLANE for n in sk.IMP_PLANES]
    masks = planes[sk.IMP_FRAME].reshape(-1, sk.IMP_PLANE)[[sk.P_BMASK, sk.P_LMASK], 6:42]
    assert masks.tolist() == [[1.0, 1.0, 0.0] * 12, [0.0, 1.0, 1.0] * 12]


def test_implicit_contact_damping_solves_the_trapezoidal_kick():
    """Reference: the definition. With ``C_k = sum_q c_q d_q d_q^T`` over the tips of mass ``k``,
    the corrected force solves ``(I + alpha C_k) F_k = f_k`` (numpy solve); masses without
    reported damping keep their force; ``corr`` is the change of the total force. A tip whose
    force along ``d`` would fall by more than its floor (a penalty contact pulling the mass back)
    is clipped instead: it leaves ``C_k`` and its force along ``d`` falls by the floor."""
    rng = np.random.default_rng(3)
    owner = np.array([2, 2, 2, 2, 5, 5, 5, 5, 6, 6], dtype=np.int64)
    out = np.zeros((len(owner), sk.N_OUTCOL))
    d = rng.normal(size=(len(owner), 3))
    out[:, sk.O_DDIR:sk.O_DDIR + 3] = d / np.linalg.norm(d, axis=1)[:, None]
    out[:, sk.O_DAMP] = rng.uniform(10.0, 50.0, len(owner))
    out[:, sk.O_DFLOOR] = 1e9           # no clipping
    out[5, sk.O_DAMP] = 0.0             # a tip of mass 5 without damping
    out[8:, sk.O_DAMP] = 0.0            # mass 6: none
    f = rng.normal(size=(8, 3)) * 100.0
    f0 = f.copy()
    corr = np.empty(3)
    active = np.empty(len(owner), dtype=np.bool_)
    alpha = 0.5 * 2e-4 / 0.03

    def C_of(rows):
        return sum(c * np.outer(dd, dd) for c, dd in zip(out[rows, sk.O_DAMP],
                                                      out[rows, sk.O_DDIR:sk.O_DDIR + 3]))

    sk.implicit_contact_damping(f, out, owner, len(owner), alpha, corr, active)
    for k in (2, 5):
        C = C_of(owner == k)
        assert np.allclose(f[k], np.linalg.solve(np.eye(3) + alpha * C, f0[k]), rtol=1e-12)
    untouched = [k for k in range(8) if k not in (2, 5)]
    assert np.array_equal(f[untouched], f0[untouched])
    assert np.allclose(corr, (f - f0).sum(axis=0), rtol=1e-12)
    # mass 2 pulled hard along its first tip's direction: that tip's damping would pull back by
    # more than its 1 N floor, so it is clipped
    f = f0.copy()
    f[2] = 5e3 * out[0, sk.O_DDIR:sk.O_DDIR + 3]
    out[0, sk.O_DFLOOR] = 1.0
    sk.implicit_contact_damping(f, out, owner, len(owner), alpha, corr, active)
    assert not active[0] and active[1:4].all()
    rest = np.zeros(len(owner), dtype=bool)
    rest[1:4] = True
    expect = np.linalg.solve(np.eye(3) + alpha * C_of(rest),
                             5e3 * out[0, sk.O_DDIR:sk.O_DDIR + 3] - out[0, sk.O_DDIR:sk.O_DDIR + 3])
    assert np.allclose(f[2], expect, rtol=1e-12)
    dv = alpha * out[1:4, sk.O_DDIR:sk.O_DDIR + 3] @ f[2]
    assert np.all(out[1:4, sk.O_DAMP] * dv <= out[1:4, sk.O_DFLOOR])


def _static_press_fz(p, nsub=None, steps=400):
    """Vertical force [N] on the LTX's rim held 23 mm down on flat ground (frictionless: one
    equilibrium), after ``steps`` 1 ms steps."""
    ground = GroundShape.flat(0.0)
    w = WheelState(np.array([0.0, 0.0, p.unloaded_radius - 0.023]), np.eye(3), np.zeros(3),
                   np.zeros(3))
    t = HsstmTire(p.replace(mu=0.0))
    if nsub is not None:
        t._nsub[1e-3] = nsub
    t.reset(w, ground)
    for _ in range(steps):
        out = t.step(w, ground, 1e-3)
    assert np.all(np.isfinite(t.x))
    return float(out.force_world[2])


def test_heavy_tread_damping_stays_stable_at_the_same_substep(ltx):
    """Reference: the trapezoidal rule is A-stable for the damping term, so the substep does not
    depend on the tread damping of a law that reports it (``implicit_damping``). A tread damped
    100x more than the file's (z = c / (2 m w) = 42 per mass: velocity Verlet would need a
    substep 60x shorter) stays bounded at the default substep. The static load of the press at the
    default substep is within 1 % of the value at 8x finer substeps (measured -0.45 %: with
    theta = 0.6 the discrete equilibrium carries a velocity (h / 2m)(2 theta - 1) f on which the
    damping acts, see docs/tire_structure.md, "Integration")."""
    heavy = ltx.replace(c_penalty=100.0 * ltx.c_penalty)
    assert HsstmTire(heavy).h_max == HsstmTire(ltx).h_max
    _static_press_fz(heavy)
    fine = _static_press_fz(ltx, nsub=40)
    assert fine > 1000.0
    assert _static_press_fz(ltx) == pytest.approx(fine, rel=0.01)


def test_substep_analysis_is_cached_per_layout(ltx):
    """The frequencies behind the substep are cached by the layout's arrays: a second tire of the
    same parameters gets the same substep without a new Jacobian, and any change of an element
    value (here the tread penalty stiffness) is a new analysis."""
    st._OMEGA_CACHE.clear()
    h1 = HsstmTire(ltx).h_max
    assert len(st._OMEGA_CACHE) == 1
    assert HsstmTire(ltx).h_max == h1 and len(st._OMEGA_CACHE) == 1
    stiffer = HsstmTire(ltx.replace(k_penalty=2.0 * ltx.k_penalty))
    assert len(st._OMEGA_CACHE) == 2 and stiffer.h_max < h1

