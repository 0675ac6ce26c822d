"""Plain NumPy reference of the HSSTM structure force kernel (for tests and speed ratios).

:func:`forces` computes, vectorised over all masses, exactly what
:func:`hsstm_mj.tire.structure_numba.explicit_forces` computes: SPEC (48), (93)-(100), (102), the
hoop pre-tension and, with ``include_axial`` (the full force, as
:func:`~hsstm_mj.tire.structure_numba.total_structural_forces`), the circumferential springs,
both bending families and the belt elements; and the rim wrench (SPEC (103)-(108) plus the pressure reaction).
:func:`energy` gives kinetic + elastic + gravity energy for the conservation tests.
"""
from __future__ import annotations

import numpy as np

from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.structure import TireLayout


def _frames(lay: TireLayout, R):
    et = np.outer(lay.cth, R[:, 0]) - np.outer(lay.sth, R[:, 2])
    er = np.outer(lay.sth, R[:, 0]) + np.outer(lay.cth, R[:, 2])
    return et, R[:, 1].copy(), er


def _table(lay: TireLayout, delta, rate):
    tab = lay.tab
    d = tab[0]
    k = np.clip(np.searchsorted(d, delta, side="right") - 1, 0, len(d) - 2)
    t = (delta - d[k]) / (d[k + 1] - d[k])
    fl = tab[1, k] + t * (tab[1, k + 1] - tab[1, k])
    fu = tab[2, k] + t * (tab[2, k + 1] - tab[2, k])
    w = 0.5 * (1.0 + np.tanh(rate / lay.LF[sk.F_VBLEND]))
    return w * fl + (1.0 - w) * fu


def _bend(v, ia, ib, ic, a, b, u, k, c, phi0):
    """Vectorised signed turning angle about axes ``u`` (rows); returns forces on (a, b, c), energy."""
    a = a - np.sum(a * u, axis=1)[:, None] * u
    b = b - np.sum(b * u, axis=1)[:, None] * u
    phi = np.arctan2(np.sum(np.cross(a, b) * u, axis=1), np.sum(a * b, axis=1))
    ga = np.cross(u, a) / np.sum(a * a, axis=1)[:, None]
    gb = np.cross(u, b) / np.sum(b * b, axis=1)[:, None]
    rate = np.sum(ga * (v[ia] - v[ib]) + gb * (v[ic] - v[ib]), axis=1)
    m = k * (phi - phi0) + c * rate
    return -m[:, None] * ga, m[:, None] * (ga + gb), -m[:, None] * gb, 0.5 * k * (phi - phi0) ** 2


def forces(lay: TireLayout, x, v, c, R, vc, w, include_axial: bool = True):
    """All structural forces on the masses (no contact).

    Returns
    -------
    f : (N, 3) forces [N]; wrench : (6,) rim reaction (force, moment about ``c``);
    nrm : (N, 3) outward normals; energy : elastic energy of the elements [J]
    """
    LI, LF = lay.LI, lay.LF
    ns, ne = int(LI[sk.I_NS]), int(LI[sk.I_NE])
    x = np.asarray(x, float)
    v = np.asarray(v, float)
    c = np.asarray(c, float)
    R = np.asarray(R, float)
    w = np.asarray(w, float)
    vc = np.asarray(vc, float)
    et, ey, er = _frames(lay, R)
    idx = np.arange(ns * ne).reshape(ns, ne)
    nxt = np.roll(idx, -1, axis=0).ravel()
    prv = np.roll(idx, 1, axis=0).ravel()
    k_all = idx.ravel()
    f = np.zeros_like(x)
    f[:, 2] -= LF[sk.F_MASS] * LF[sk.F_GRAV]
    energy = 0.0
    # pressure along the normal (circumferential chord sum x lateral difference)
    jr = np.minimum(np.arange(ne) + 1, ne - 1)
    jl = np.maximum(np.arange(ne) - 1, 0)
    tl = x[idx[:, jr].ravel()] - x[idx[:, jl].ravel()]
    tc = x[nxt] - x[prv]
    nrm = np.cross(tc, tl)
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    fp = LF[sk.F_PFORCE] * nrm
    f += fp
    wrench = np.zeros(6)
    wrench[:3] -= fp.sum(axis=0)
    wrench[3:] -= np.cross(x - c, fp).sum(axis=0)
    # strips: pre-tension or full spring along the chords k -> next
    d = x[nxt] - x[k_all]
    L = np.linalg.norm(d, axis=1)
    n = d / L[:, None]
    if include_axial:
        rate = np.sum(n * (v[nxt] - v[k_all]), axis=1)
        t = LF[sk.F_KEXT] * (L - LF[sk.F_L0]) + LF[sk.F_CEXT] * rate
        energy += 0.5 * LF[sk.F_KEXT] * np.sum((L - LF[sk.F_L0]) ** 2)
    else:
        t = np.full(len(L), LF[sk.F_TREF])
    np.add.at(f, k_all, t[:, None] * n)
    np.add.at(f, nxt, -t[:, None] * n)
    # in-plane bending (explicit only with include_axial; otherwise integrated implicitly)
    if include_axial:
        a = x[k_all] - x[prv]
        fa, fb, fc, e = _bend(v, prv, k_all, nxt, a, d, np.tile(ey, (len(k_all), 1)),
                              LF[sk.F_KBEND], LF[sk.F_CBEND], LF[sk.F_PHI0])
        np.add.at(f, prv, fa)
        np.add.at(f, k_all, fb)
        np.add.at(f, nxt, fc)
        energy += e.sum()
    if include_axial and LI[sk.I_LATBEND] != 0:
        # lateral bending: second difference of the lateral displacement along each strip
        wl = ((x - c) @ ey - np.tile(lay.ylat, ns)).reshape(ns, ne)
        ul = ((v - vc - np.cross(w, x - c)) @ ey).reshape(ns, ne)
        def s4(a):
            return (np.roll(a, -2, 0) - 4 * np.roll(a, -1, 0) + 6 * a - 4 * np.roll(a, 1, 0)
                    + np.roll(a, 2, 0))
        fy = -LF[sk.F_KLAT] * s4(wl) - LF[sk.F_CLAT] * s4(ul)
        f += fy.reshape(-1)[:, None] * ey[None, :]
        q = np.roll(wl, -1, 0) - 2 * wl + np.roll(wl, 1, 0)
        energy += 0.5 * LF[sk.F_KLAT] * np.sum(q ** 2)
    # sidewalls
    for j in (0, ne - 1):
        k = idx[:, j]
        att = c + LF[sk.F_RRIM] * er + lay.ylat[j] * ey
        dd = x[k] - att
        u = v[k] - vc - np.cross(w, x[k] - c)
        d_t, d_y, d_r = np.sum(dd * et, 1), dd @ ey, np.sum(dd * er, 1)
        u_t, u_y, u_r = np.sum(u * et, 1), u @ ey, np.sum(u * er, 1)
        delta = LF[sk.F_H] - d_r
        if LI[sk.I_NTAB] > 0:
            fr = LF[sk.F_TABSCALE] * _table(lay, delta, -u_r)
        else:
            fr = LF[sk.F_KSR] * delta
        fr = fr - LF[sk.F_CSR] * u_r
        ft = -LF[sk.F_KST] * d_t - LF[sk.F_CST] * u_t
        fl = -LF[sk.F_KSL] * d_y - LF[sk.F_CSL] * u_y
        fs = ft[:, None] * et + fl[:, None] * ey + fr[:, None] * er
        f[k] += fs
        wrench[:3] -= fs.sum(axis=0)
        wrench[3:] -= np.cross(x[k] - c, fs).sum(axis=0)  # clamped sidewall: -f acts at the mass
        energy += 0.5 * np.sum(LF[sk.F_KST] * d_t ** 2 + LF[sk.F_KSL] * d_y ** 2
                               + LF[sk.F_KSR] * delta ** 2)
    # belt, lateral neighbours (explicit only with include_axial; otherwise integrated implicitly)
    for j in range(ne - 1 if include_axial else 0):
        k1, k2 = idx[:, j], idx[:, j + 1]
        dd = x[k2] - x[k1]
        u = v[k2] - v[k1] - np.cross(w, dd)
        d_t, d_y, d_r = np.sum(dd * et, 1), dd @ ey - LF[sk.F_DY], np.sum(dd * er, 1)
        ft = -LF[sk.F_KBT] * d_t - LF[sk.F_CBT] * np.sum(u * et, 1)
        fl = -LF[sk.F_KBL] * d_y - LF[sk.F_CBL] * (u @ ey)
        fr = -LF[sk.F_KBR] * d_r - LF[sk.F_CBR] * np.sum(u * er, 1)
        fb = ft[:, None] * et + fl[:, None] * ey + fr[:, None] * er
        f[k2] += fb
        f[k1] -= fb
        energy += 0.5 * np.sum(LF[sk.F_KBT] * d_t ** 2 + LF[sk.F_KBL] * d_y ** 2
                               + LF[sk.F_KBR] * d_r ** 2)
    return f, wrench, nrm, float(energy)


def energy(lay: TireLayout, x, v, c, R) -> dict[str, float]:
    """Kinetic, elastic (all elements, full circumferential springs) and gravity energy [J]."""
    z = np.zeros(3)
    _, _, _, e_el = forces(lay, x, np.zeros_like(x), c, R, z, z, include_axial=True)
    m = lay.LF[sk.F_MASS]
    e_kin = 0.5 * m * float(np.sum(np.asarray(v) ** 2))
    e_grav = m * lay.LF[sk.F_GRAV] * float(np.sum(np.asarray(x)[:, 2]))
    return {"kinetic": e_kin, "elastic": e_el, "gravity": e_grav, "total": e_kin + e_el + e_grav}
