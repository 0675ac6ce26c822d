"""Plain NumPy reference of :func:`hsstm_mj.tire.soil_contact_numba.soil_tip_contact`.

Same rules, written independently with array operations and the NumPy soil laws of
:mod:`hsstm_mj.soil.laws_reference`: the footprints tile the tread by half-distances to the
neighbouring tips, their overlaps with the node cells give the coverage-weighted tire surface over
every node, the covered nodes are loaded with the multi-pass law, the tips' shear displacements are
advanced, and each tip receives normal stress, damping and shear from its shares of the cells, plus
bulldozing. For tests (agreement with the kernel) and speed ratios; it is
hundreds of times slower than the kernel.
"""
from __future__ import annotations

import math

import numpy as np

from hsstm_mj.soil import laws_reference as R
from hsstm_mj.soil.layout import N_PARAMS
from hsstm_mj.terrain import grid_numba as gk
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire import structure_numba as sk


def _neighbour_rows(rows, n_rows, ne, ntip, nlat):
    """Rows of the next / previous tip along ``e_t`` and of the +/- ``e_y`` neighbours (-1: none)."""
    ncirc = ntip // nlat
    ns = n_rows // (ntip * ne)
    k, q = np.divmod(rows, ntip)
    ic, il = np.divmod(q, nlat)
    iseg, jm = np.divmod(k, ne)
    nxt = np.where(ic + 1 < ncirc, rows + nlat, (((iseg + 1) % ns) * ne + jm) * ntip + il)
    prv = np.where(ic > 0, rows - nlat,
                   (((iseg + ns - 1) % ns) * ne + jm) * ntip + (ncirc - 1) * nlat + il)
    lft = np.where(il + 1 < nlat, rows + 1, np.where(jm + 1 < ne, (k + 1) * ntip + ic * nlat, -1))
    rgt = np.where(il > 0, rows - 1, np.where(jm > 0, (k - 1) * ntip + ic * nlat + nlat - 1, -1))
    return nxt, prv, lft, rgt


def footprint_extents(tips, rows, n_rows, lpar):
    """``(n, 4)`` footprint bounds ``(u_lo, u_hi, v_lo, v_hi)`` (see the kernel's docstring)."""
    ne, ntip, nlat = int(lpar[sc.P_NE]), int(lpar[sc.P_NTIP]), int(lpar[sc.P_NLAT])
    ht, hl = 0.5 * lpar[sc.P_LT], 0.5 * lpar[sc.P_LL]
    where = np.full(n_rows, -1)
    where[rows] = np.arange(len(rows))
    et = tips[:, sk.T_ET:sk.T_ET + 3]
    ey = tips[:, sk.T_EY:sk.T_EY + 3]
    pos = tips[:, 0:3]

    def half(nb_rows, e, fallback):
        nb = np.where(nb_rows >= 0, where[np.maximum(nb_rows, 0)], -1)
        d = np.einsum("ij,ij->i", pos[np.maximum(nb, 0)] - pos, e)
        ok = (nb >= 0) & (d >= 0.5 * fallback) & (d <= 8.0 * fallback)
        return np.where(ok, 0.5 * d, fallback)

    nxt, prv, lft, rgt = _neighbour_rows(rows, n_rows, ne, ntip, nlat)
    return np.column_stack((-half(prv, -et, ht), half(nxt, et, ht), -half(rgt, -ey, hl),
                            half(lft, ey, hl)))


def _node_view(terrain, i, j):
    t = int(terrain.geom[gk.G_TILE])
    ti, tj = i // t, j // t
    return terrain.directory[ti, tj], i - ti * t, j - tj * t


def soil_tip_contact(tips, rows, state, lpar, terrain, dt):
    """Reference law; updates ``terrain`` (a :class:`TerrainArrays`), ``state`` and ``lpar`` in place
    when ``dt > 0``, like the kernel, and returns ``out`` ``(n, N_OUTCOL)``."""
    n = len(tips)
    out = np.zeros((n, sk.N_OUTCOL))
    out[:, sk.O_GAP] = tips[:, sk.T_GAP]
    commit = dt > 0.0
    soil = lpar[sc.P_SOIL:sc.P_SOIL + N_PARAMS]
    g = terrain.geom
    x0, y0, s = g[gk.G_X0], g[gk.G_Y0], g[gk.G_SPACING]
    nx, ny = int(g[gk.G_NX]), int(g[gk.G_NY])
    cell = s * s
    b, r_eq, d_h = lpar[sc.P_B], lpar[sc.P_REQ], lpar[sc.P_DH]
    et = tips[:, sk.T_ET:sk.T_ET + 3]
    ey = tips[:, sk.T_EY:sk.T_EY + 3]
    er = tips[:, sk.T_ER:sk.T_ER + 3]
    ext = footprint_extents(tips, rows, state.shape[0], lpar)
    ay = ey[:, 0:2].sum(axis=0)
    ay = ay / np.linalg.norm(ay)
    hd = np.array([ay[1], -ay[0]])
    # coverage of the cells near each tip: (tip, i, j, share, plane height)
    shares = []
    for a in range(n):
        det = et[a, 0] * ey[a, 1] - et[a, 1] * ey[a, 0]
        if abs(det) < sc.DET_MIN:
            continue
        hu = 0.5 * s * (abs(ey[a, 1]) + abs(ey[a, 0])) / abs(det)
        hv = 0.5 * s * (abs(et[a, 1]) + abs(et[a, 0])) / abs(det)
        us = ext[a, [0, 0, 1, 1]]
        vs = ext[a, [2, 3, 2, 3]]
        cx = tips[a, 0] + us * et[a, 0] + vs * ey[a, 0]
        cy = tips[a, 1] + us * et[a, 1] + vs * ey[a, 1]
        i0 = max(0, math.ceil((cx.min() - 0.5 * s - x0) / s))
        i1 = min(nx - 1, math.floor((cx.max() + 0.5 * s - x0) / s))
        j0 = max(0, math.ceil((cy.min() - 0.5 * s - y0) / s))
        j1 = min(ny - 1, math.floor((cy.max() + 0.5 * s - y0) / s))
        if i1 < i0 or j1 < j0:
            continue
        I, J = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        dx = x0 + I * s - tips[a, 0]
        dy = y0 + J * s - tips[a, 1]
        u = (dx * ey[a, 1] - dy * ey[a, 0]) / det
        v = (et[a, 0] * dy - et[a, 1] * dx) / det
        ou = np.clip(np.minimum(u + hu, ext[a, 1]) - np.maximum(u - hu, ext[a, 0]), 0.0, None)
        ov = np.clip(np.minimum(v + hv, ext[a, 3]) - np.maximum(v - hv, ext[a, 2]), 0.0, None)
        w = ou * ov / (4.0 * hu * hv)
        zs = tips[a, 2] + u * et[a, 2] + v * ey[a, 2]
        m = w > 0.0
        shares.append(np.column_stack((np.full(m.sum(), a), I[m], J[m], w[m], zs[m], u[m], v[m])))
    sh = np.vstack(shares) if shares else np.zeros((0, 7))
    sa, si, sj = sh[:, 0].astype(int), sh[:, 1].astype(int), sh[:, 2].astype(int)
    key = si * ny + sj
    keys, inv = np.unique(key, return_inverse=True)
    wsum = np.bincount(inv, weights=sh[:, 3], minlength=len(keys))
    zb = np.bincount(inv, weights=sh[:, 3] * sh[:, 4], minlength=len(keys)) / np.where(
        wsum > 0, wsum, 1.0)
    ii, jj = keys // ny, keys % ny
    slot, li, lj = _node_view(terrain, ii, jj) if len(keys) else (np.zeros(0, int),) * 3
    if np.any(slot < 0):
        raise ValueError("reference law met an unallocated tile")
    z0 = terrain.z0[slot, li, lj]
    zu0 = terrain.zu[slot, li, lj]
    pu0 = terrain.pu[slot, li, lj]
    fl0 = terrain.flag[slot, li, lj]
    free_above = (zb >= terrain.h[slot, li, lj]) & (terrain.p[slot, li, lj] <= 0.0)
    sink = z0 - zb
    p, zu, pu, fl = R.normal_pressure(soil, np.maximum(sink, 0.0), zu0, pu0, fl0, b, r_eq, d_h)
    touching = (sink > 0.0) & ~free_above
    p = np.where(touching, np.maximum(p, 0.0), 0.0)
    zu = np.where(touching, zu, zu0)
    pu = np.where(touching, pu, pu0)
    fl = np.where(touching, fl, fl0)
    loaded = p > 0.0
    cov = np.minimum(wsum, 1.0)
    h_new = np.where(loaded, zb, z0 - R.plastic_sinkage(soil, zu, pu))
    pb = lpar[sc.P_BOX:sc.P_BOX + 4].astype(int)
    if commit and pb[0] >= 0:           # release the previous box's nodes no tip covers now
        covered = set(keys.tolist())
        for i in range(pb[0], pb[1] + 1):
            for j in range(pb[2], pb[3] + 1):
                if i * ny + j in covered:
                    continue
                sl, a_, b_ = _node_view(terrain, i, j)
                if sl >= 0 and terrain.p[sl, a_, b_] > 0.0:
                    terrain.p[sl, a_, b_] = 0.0
                    terrain.jx[sl, a_, b_] = terrain.jy[sl, a_, b_] = terrain.jz[sl, a_, b_] = 0.0
                    terrain.h[sl, a_, b_] = terrain.z0[sl, a_, b_] - R.plastic_sinkage(
                        soil, terrain.zu[sl, a_, b_], terrain.pu[sl, a_, b_])
    if commit:
        upd = ~free_above
        terrain.zu[slot[upd], li[upd], lj[upd]] = zu[upd]
        terrain.pu[slot[upd], li[upd], lj[upd]] = pu[upd]
        terrain.flag[slot[upd], li[upd], lj[upd]] = fl[upd]
        terrain.p[slot[upd], li[upd], lj[upd]] = (p * cov)[upd]
        terrain.h[slot[upd], li[upd], lj[upd]] = h_new[upd]
        for f in (terrain.jx, terrain.jy, terrain.jz):     # j lives on the tips
            f[slot[upd], li[upd], lj[upd]] = 0.0
    # tip shear memory
    in_contact = tips[:, sk.T_GAP] < lpar[sc.P_GAP_CONTACT]
    have = state[rows, sc.S_HAVE] > 0.0
    step = np.where(have[:, None], tips[:, 0:3] - state[rows, sc.S_PX:sc.S_PX + 3],
                    tips[:, 3:6] * dt)
    jt = np.where(in_contact, state[rows, sc.S_JT] + np.einsum("ij,ij->i", step, et), 0.0)
    jl = np.where(in_contact, state[rows, sc.S_JL] + np.einsum("ij,ij->i", step, ey), 0.0)
    if commit:
        state[rows, sc.S_JT] = jt
        state[rows, sc.S_JL] = jl
        state[rows, sc.S_PX:sc.S_PX + 3] = tips[:, 0:3]
        state[rows, sc.S_HAVE] = 1.0
    # forces of the shares of loaded cells
    node = inv
    L = loaded[node]
    a_l = sa[L]
    nd = node[L]
    w = sh[L, 3] / np.maximum(wsum[nd], 1.0)
    pl = p[nd]
    d_area = w * cell / np.maximum(-er[a_l, 2], sc.COS_MIN)
    fnm = pl * d_area
    fvec = -fnm[:, None] * er[a_l]
    fvec[:, 2] += R.damping_stress(soil, -tips[a_l, 5]) * w * cell
    c_tip = np.where(-tips[a_l, 5] > 0.0, soil[sc.I_DAMPING], 0.0) * w * cell
    jm = np.hypot(jt[a_l], jl[a_l])
    has = jm > 1e-12
    tau = R.shear_stress(soil, pl, jm, fl[nd])
    ft = np.where(has, tau * d_area / np.where(has, jm, 1.0), 0.0)
    f1 = -ft * jt[a_l]
    f2 = -ft * jl[a_l]
    fvec += f1[:, None] * et[a_l] + f2[:, None] * ey[a_l]
    xs = x0 + ii[nd] * s
    ys = y0 + jj[nd] * s
    np.add.at(out[:, 0:3], a_l, fvec)
    np.add.at(out[:, sk.O_NORMAL], a_l, fnm)
    np.add.at(out[:, sk.O_PRESSURE], a_l, d_area)
    np.add.at(out[:, sk.O_SHEAR1], a_l, f1)
    np.add.at(out[:, sk.O_SHEAR2], a_l, f2)
    np.add.at(out[:, sk.O_DAMP], a_l, c_tip)
    np.add.at(out[:, sk.O_DFLOOR], a_l, R.damping_stress(soil, -tips[a_l, 5]) * w * cell)
    out[out[:, sk.O_DAMP] > 0.0, sk.O_DDIR + 2] = 1.0
    np.add.at(out[:, sk.O_POINT:sk.O_POINT + 3], a_l,
              fnm[:, None] * np.column_stack((xs, ys, zb[nd])))
    np.add.at(out[:, sk.O_CONTACT], a_l, 1.0)
    # patch extent (footprints of the tips in contact) and bulldozing
    n_loaded = int(loaded.sum())
    on = out[:, sk.O_CONTACT] > 0.0
    corners_lat, corners_lon = [], []
    for a in np.nonzero(on)[0]:
        for u_, v_ in ((ext[a, 0], ext[a, 2]), (ext[a, 0], ext[a, 3]), (ext[a, 1], ext[a, 2]),
                       (ext[a, 1], ext[a, 3])):
            xc = tips[a, 0] + u_ * et[a, 0] + v_ * ey[a, 0]
            yc = tips[a, 1] + u_ * et[a, 1] + v_ * ey[a, 1]
            corners_lat.append(xc * ay[0] + yc * ay[1])
            corners_lon.append(xc * hd[0] + yc * hd[1])
    width = max(corners_lat) - min(corners_lat) if n_loaded else 0.0
    length = max(corners_lon) - min(corners_lon) if n_loaded else 0.0
    sink_max = max(0.0, sink[loaded].max()) if n_loaded else 0.0
    f_bd = depth = 0.0
    vc = lpar[sc.P_VC:sc.P_VC + 2]
    speed = float(np.hypot(*vc))
    if lpar[sc.P_BULLDOZE] > 0.0 and lpar[sc.P_HAVE_RIM] > 0.0 and n_loaded and speed > 1e-9:
        u = vc / speed
        xl = x0 + ii[loaded] * s
        yl = y0 + jj[loaded] * s
        k = int(np.argmax(xl * u[0] + yl * u[1]))
        ia = min(max(int(round((xl[k] + s * u[0] - x0) / s)), 0), nx - 1)
        ja = min(max(int(round((yl[k] + s * u[1] - y0) / s)), 0), ny - 1)
        sl, a_, b_ = _node_view(terrain, ia, ja)
        z_low = zb[loaded].min()
        surf = terrain.h[sl, a_, b_] if sl >= 0 else z_low + sink_max
        depth = surf - z_low
        if depth > 0.0:
            f_bd = width * float(R.bulldozing_force_per_width(soil, depth)) * min(
                1.0, speed / lpar[sc.P_V_BULL])
            f_lon = -f_bd * (u @ hd)
            f_lat = -f_bd * (u @ ay)
            area = np.where(on, out[:, sk.O_PRESSURE], 0.0)
            sgn = 1.0 if f_lon < 0.0 else -1.0
            side = 1.0 if f_lat < 0.0 else -1.0
            wl = area * np.maximum(sgn * (er[:, 0] * hd[0] + er[:, 1] * hd[1]), 0.0)
            ne, ntip, nlat = int(lpar[sc.P_NE]), int(lpar[sc.P_NTIP]), int(lpar[sc.P_NLAT])
            kk, qq = np.divmod(rows, ntip)
            jm_, il_ = kk % ne, qq % nlat
            edge = np.where((jm_ == ne - 1) & (il_ == nlat - 1), 1.0,
                            np.where((jm_ == 0) & (il_ == 0), -1.0, 0.0))
            wy = area * (edge == side)
            wl = wl / wl.sum() if wl.sum() > 0 else area / area.sum()
            wy = wy / wy.sum() if wy.sum() > 0 else area / area.sum()
            out[:, 0] += wl * f_lon * hd[0] + wy * f_lat * ay[0]
            out[:, 1] += wl * f_lon * hd[1] + wy * f_lat * ay[1]
    da = out[on, sk.O_PRESSURE].copy()
    fn = out[on, sk.O_NORMAL]
    out[on, sk.O_PRESSURE] = fn / da
    out[on, sk.O_SHEAR1] /= da
    out[on, sk.O_SHEAR2] /= da
    out[on, sk.O_POINT:sk.O_POINT + 3] /= fn[:, None]
    out[on, sk.O_CONTACT] = 1.0
    out[on, sk.O_GNORMAL:sk.O_GNORMAL + 3] = tips[on, sk.T_GNORMAL:sk.T_GNORMAL + 3]
    if commit:
        if n_loaded:
            lpar[sc.P_BOX:sc.P_BOX + 4] = (ii[loaded].min(), ii[loaded].max(), jj[loaded].min(),
                                          jj[loaded].max())
            a_rect = width * length
            lpar[sc.P_B] = width
            lpar[sc.P_REQ] = math.sqrt(a_rect / math.pi)
            lpar[sc.P_DH] = 4.0 * a_rect / (2.0 * (width + length))
        else:
            lpar[sc.P_BOX] = -1.0
        lpar[sc.D_SINK] = sink_max
        lpar[sc.D_WIDTH] = width
        lpar[sc.D_LENGTH] = length
        lpar[sc.D_AREA] = float((cov[loaded] * cell).sum())
        lpar[sc.D_NODES] = n_loaded
        lpar[sc.D_BULL] = f_bd
        lpar[sc.D_STATUS] = 0.0
        lpar[sc.D_FZ_GRID] = float((p[loaded] * cov[loaded] * cell).sum())
        lpar[sc.D_DEPTH] = depth
    return out
