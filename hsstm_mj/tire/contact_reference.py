"""Plain NumPy references of the rigid-ground contact laws of :mod:`hsstm_mj.tire.contact_numba`.

Same formulas (SPEC (128)-(129)), vectorised over the tips; used by the tests.
"""
from __future__ import annotations

import numpy as np

from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.contact_numba import L_CPEN, L_KPEN, L_MU, L_VREG


def friction_load(tips, lpar):
    """The normal force friction scales with: the elastic part ``k_s (-gap)`` of the penalty
    force, without its damping (twin of ``contact_numba.friction_load``)."""
    gap = tips[:, sk.T_GAP]
    kp = lpar[L_KPEN] * tips[:, sk.T_AREA]
    kr = tips[:, sk.T_KR]
    return np.where(gap < 0.0, -gap * (kr * kp / (kr + kp)), 0.0)


def normal_and_basis(tips, lpar):
    """Gap, ground normal, tip area, penalty normal force (SPEC (128): series bristle/penalty
    spring and penalty damping on the tip's normal velocity) and the tangent basis ``t1`` (the
    tread direction projected on the ground plane), ``t2 = n x t1`` of every tip."""
    gap = tips[:, sk.T_GAP]
    n = tips[:, sk.T_GNORMAL:sk.T_GNORMAL + 3]
    area = tips[:, sk.T_AREA]
    gdot = np.sum(tips[:, 3:6] * n, axis=1)
    fn = np.where(gap < 0.0, np.maximum(friction_load(tips, lpar) - lpar[L_CPEN] * area * gdot,
                                        0.0), 0.0)
    et = tips[:, sk.T_ET:sk.T_ET + 3]
    t1 = et - np.sum(et * n, axis=1)[:, None] * n
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    t2 = np.cross(n, t1)
    return gap, n, area, fn, t1, t2


def write_contact_rows(out, on, fn, f1, f2, t1, t2, n, area, point, damping):
    """NumPy twin of ``contact_numba.write_contact`` (and ``write_damping``: coefficient
    ``damping`` [N s/m] along ``n``, floor the normal force) for the rows ``on`` in contact."""
    force = fn[:, None] * n + f1[:, None] * t1 + f2[:, None] * t2
    out[on, 0:3] = force[on]
    out[on, sk.O_NORMAL] = fn[on]
    out[on, sk.O_PRESSURE] = fn[on] / area[on]
    out[on, sk.O_SHEAR1] = f1[on] / area[on]
    out[on, sk.O_SHEAR2] = f2[on] / area[on]
    out[on, sk.O_CONTACT] = 1.0
    out[on, sk.O_POINT:sk.O_POINT + 3] = point[on]
    out[on, sk.O_GNORMAL:sk.O_GNORMAL + 3] = n[on]
    out[on, sk.O_DAMP] = damping[on]
    out[on, sk.O_DDIR:sk.O_DDIR + 3] = n[on]
    out[on, sk.O_DFLOOR] = fn[on]


def rigid_bristle_coulomb(tips, rows, state, lpar):
    """Reference of ``contact_numba.rigid_bristle_coulomb``; returns ``(out, new_state)``."""
    gap, n, area, fn, t1, t2 = normal_and_basis(tips, lpar)
    p0 = tips[:, 0:3]
    st = state.copy()
    out = np.zeros((len(tips), sk.N_OUTCOL))
    out[:, sk.O_GAP] = gap
    on = fn > 0.0
    old = st[rows, 3] > 0.0
    d = st[rows, 0:3] - p0
    d1 = np.where(old, np.sum(d * t1, axis=1), 0.0)
    d2 = np.where(old, np.sum(d * t2, axis=1), 0.0)
    f1 = tips[:, sk.T_KT] * d1
    f2 = tips[:, sk.T_KL] * d2
    ft = np.hypot(f1, f2)
    fmax = lpar[L_MU] * friction_load(tips, lpar)
    sc = np.where(ft > fmax, fmax / np.where(ft > 0, ft, 1.0), 1.0)
    f1, f2 = f1 * sc, f2 * sc
    d1, d2 = f1 / tips[:, sk.T_KT], f2 / tips[:, sk.T_KL]
    s = p0 - gap[:, None] * n + d1[:, None] * t1 + d2[:, None] * t2
    write_contact_rows(out, on, fn, f1, f2, t1, t2, n, area, s, lpar[L_CPEN] * area)
    st[rows[on], 0:3] = s[on]
    st[rows[on], 3] = 1.0
    st[rows[~on]] = 0.0
    return out, st


def rigid_viscous_coulomb(tips, lpar):
    """Reference of ``contact_numba.rigid_viscous_coulomb``; returns ``out``."""
    gap, n, area, fn, t1, t2 = normal_and_basis(tips, lpar)
    v = tips[:, 3:6]
    v1 = np.sum(v * t1, axis=1)
    v2 = np.sum(v * t2, axis=1)
    sc = -lpar[L_MU] * friction_load(tips, lpar) / np.sqrt(v1 * v1 + v2 * v2 + lpar[L_VREG] ** 2)
    f1, f2 = sc * v1, sc * v2
    out = np.zeros((len(tips), sk.N_OUTCOL))
    out[:, sk.O_GAP] = gap
    on = fn > 0.0
    write_contact_rows(out, on, fn, f1, f2, t1, t2, n, area, tips[:, 0:3] - gap[:, None] * n,
                       lpar[L_CPEN] * area)
    return out
