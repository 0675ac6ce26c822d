"""Numba kernels of the HSSTM lumped-mass tire structure (SPEC section 3, dissertation Chapter 4).

Masses ``k = i * n_elm + j``: segment ``i`` (angle ``theta_i = i * dtheta`` about the spin axis,
SPEC (44)/(61)), lateral position ``j`` (SPEC (59)-(60)). Positions ``x`` and velocities ``v`` are
``(N, 3)`` world arrays. The rim (wheel body) pose is ``(c, R)``: centre and world-from-wheel rotation
whose column 1 is the spin axis; its twist ``(vc, w)`` is constant over a MuJoCo step.

Rim-fixed frame of segment ``i`` (right-handed, SPEC (77)): ``e_t = cos(theta) X - sin(theta) Z``
(circumferential, direction of forward rolling), ``e_y = Y`` (spin axis), ``e_r = sin(theta) X +
cos(theta) Z`` (radial, outward), with ``X, Y, Z`` the columns of ``R``.

Elements (docs/tire_structure.md lists the equations with numbers):

- sidewalls, SPEC (93)-(96): edge masses ``j = 0`` and ``j = n_elm - 1`` to their rim points, radial /
  tangential / lateral Kelvin-Voigt in the segment frame; radial force linear or from the
  load-deflection tables (loading / unloading branches, 3.4), scaled by SPEC (49);
- belt, SPEC (97)-(100): lateral neighbours inside a segment, Kelvin-Voigt in the segment frame;
- circumferential extension (SPEC decision, ring of 7.4): axial springs along each lateral strip,
  ``EA / n_elm`` per strip;
- bending: the signed turning angle of each strip about the spin axis (in-plane, ``EI``) and the
  second difference of its lateral displacement relative to the rim (lateral, ``EI_lat``);
- inflation pressure, SPEC (48) with the SPEC area decision: ``p * (2 pi r / n_seg) * (w / n_elm)``
  along the current outward normal (follower force);
- gravity, SPEC (102).

Integration (:func:`advance`): Strang splitting of one substep ``h``: half kick with the explicit
forces; the *stiff* part (circumferential springs, in-plane and lateral bending, belt elements,
drift) by the linearised implicit theta-method, each strip family condensed onto its elements
(cyclic tridiagonal / pentadiagonal systems per strip) and the belt elements by approximate
factorisation (per-segment chains, :func:`implicit_stiff`); half kick with the explicit forces at
the new positions. The explicit forces are evaluated once per substep (first-same-as-last).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, typeof, types, uint64
from numba.core import cgutils
from numba.extending import intrinsic

from hsstm_mj.mathfns_numba import atan2_inline, atan_rational
from hsstm_mj.tire.ground_shapes import empty_terrain_arrays, ground_query_points

#: LLVM fast-math flags of the structure kernels: contraction (FMA), reciprocals and approximate
#: functions. Not 'nnan' / 'ninf' (the blow-up checks must keep seeing NaN / inf) and not
#: 'reassoc': with it the JIT-compiled code and the code written to numba's cache reassociate
#: differently (measured: a run right after a fresh compile and one loaded from the cache differed
#: by 1e-10 relative), which would break bit-identical reruns
FASTMATH = {"contract", "arcp", "nsz", "afn"}

# ---------------------------------------------------------------------------------------------
# packed layout vectors
I_NS, I_NE, I_NTIP, I_NTAB, I_EXPLICIT, I_LATBEND = range(6)
N_LI = 6

(F_RB, F_RRIM, F_H, F_DY, F_DTH, F_MASS, F_GRAV,
 F_KSR, F_KST, F_KSL, F_CSR, F_CST, F_CSL, F_TABSCALE, F_VBLEND,
 F_KBT, F_KBL, F_KBR, F_CBT, F_CBL, F_CBR,
 F_KEXT, F_CEXT, F_L0,
 F_KBEND, F_CBEND, F_PHI0, F_KLAT, F_CLAT,
 F_PFORCE,
 F_TREAD, F_TIPAREA, F_KTT, F_KTL, F_KTR, F_THETA, F_LREF, F_TREF) = range(38)
N_LF = 38

# tip kinematics columns handed to the contact law (docs/tire_structure.md, "Contact-law kernels")
T_POS, T_VEL, T_ET, T_EY, T_ER = 0, 3, 6, 9, 12
T_AREA, T_KT, T_KL, T_KR, T_MASS, T_GAP, T_GNORMAL = 15, 16, 17, 18, 19, 20, 21
N_TIPCOL = 24
# contact-law output columns
O_FORCE, O_NORMAL, O_PRESSURE, O_SHEAR1, O_SHEAR2, O_GAP, O_CONTACT, O_POINT, O_GNORMAL = \
    0, 3, 4, 5, 6, 7, 8, 9, 12
#: viscous part of the tip force, ``-c (d . v_tip) d``: coefficient ``c`` [N s/m], unit direction
#: ``d`` and floor [N] (the most the tip's force along ``d`` can fall before the law clips it:
#: the normal force of a penalty law, the viscous force of a one-sided damper); the structure
#: integrates it implicitly (:func:`implicit_contact_damping`)
O_DAMP, O_DDIR, O_DFLOOR = 15, 16, 19
N_OUTCOL = 20
# summary vector returned by advance()
(S_FX, S_FY, S_FZ, S_MX, S_MY, S_MZ, S_CFX, S_CFY, S_CFZ, S_NSUM, S_CX, S_CY, S_CZ,
 S_NX, S_NY, S_NZ, S_AREA, S_NTIPS, S_PWORK, S_BLOWUP, S_NSUB, S_MAXPEN, S_NCAND, S_PMAX) = range(24)
N_SUMMARY = 24

# ---------------------------------------------------------------------------------------------
# contact-law function type (the replaceable component)
TERRAIN_TYPE = typeof(empty_terrain_arrays())
CONTACT_LAW_SIG = types.void(
    types.float64[:, ::1],   # tips (n_act, N_TIPCOL)
    types.int64[::1],        # rows (n_act,): row of each tip in the state array
    types.float64[:, ::1],   # state (n_tips_total, n_state), read/write
    types.float64[::1],      # law parameters
    types.int64,             # ground code
    types.float64[::1],      # ground parameters
    TERRAIN_TYPE,            # terrain grid arrays (dummy for analytic ground)
    types.float64,           # dt [s]; 0 = evaluate without advancing the state
    types.float64[:, ::1],   # out (n_act, N_OUTCOL)
)
CONTACT_LAW_TYPE = types.FunctionType(CONTACT_LAW_SIG)


@intrinsic
def _law_from_address(typingctx, addr):
    """Turn the integer address of a compiled contact law (its C wrapper) into a callable."""
    sig = CONTACT_LAW_TYPE(addr)

    def codegen(context, builder, signature, args):
        st = cgutils.create_struct_proxy(CONTACT_LAW_TYPE)(context, builder)
        st.c_addr = builder.inttoptr(args[0], cgutils.voidptr_t)
        st.py_addr = cgutils.get_null_value(cgutils.voidptr_t)
        st.jit_addr = cgutils.get_null_value(cgutils.voidptr_t)
        return st._getvalue()

    return sig, codegen


# ---------------------------------------------------------------------------------------------
# small helpers
@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _diff(x, a, b):
    """``x[b] - x[a]`` of an ``(N, 3)`` array, as three scalars."""
    return x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def rotate_rim(R, w, t, out):
    """``out = exp([w]x t) R`` (Rodrigues): the rim rotation after ``t`` at constant spin ``w``."""
    wx = w[0] * t
    wy = w[1] * t
    wz = w[2] * t
    th = math.sqrt(wx * wx + wy * wy + wz * wz)
    if th < 1e-12:
        for a in range(3):
            for b in range(3):
                out[a, b] = R[a, b]
        return
    kx = wx / th
    ky = wy / th
    kz = wz / th
    s = math.sin(th)
    c1 = 1.0 - math.cos(th)
    e00 = 1.0 - c1 * (ky * ky + kz * kz)
    e01 = -s * kz + c1 * kx * ky
    e02 = s * ky + c1 * kx * kz
    e10 = s * kz + c1 * kx * ky
    e11 = 1.0 - c1 * (kx * kx + kz * kz)
    e12 = -s * kx + c1 * ky * kz
    e20 = -s * ky + c1 * kx * kz
    e21 = s * kx + c1 * ky * kz
    e22 = 1.0 - c1 * (kx * kx + ky * ky)
    for b in range(3):
        r0 = R[0, b]
        r1 = R[1, b]
        r2 = R[2, b]
        out[0, b] = e00 * r0 + e01 * r1 + e02 * r2
        out[1, b] = e10 * r0 + e11 * r1 + e12 * r2
        out[2, b] = e20 * r0 + e21 * r1 + e22 * r2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def segment_frames(R, cth, sth, et, er):
    """World ``e_t`` and ``e_r`` of every segment (rows), SPEC (65)-(67)/(77)."""
    for i in range(cth.shape[0]):
        c = cth[i]
        s = sth[i]
        for a in range(3):
            et[i, a] = c * R[a, 0] - s * R[a, 2]
            er[i, a] = s * R[a, 0] + c * R[a, 2]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _segment_frame(et, er, i):
    """``e_t`` and ``e_r`` of segment ``i`` as six scalars (rows of :func:`segment_frames`)."""
    return et[i, 0], et[i, 1], et[i, 2], er[i, 0], er[i, 1], er[i, 2]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def radial_table_force(tab, ntab, delta, rate, vblend):
    """Sidewall radial force per unit length from the tables (SPEC 3.4), blended by the rate.

    ``w = (1 + tanh(rate / vblend)) / 2`` selects the loading branch (compression growing) or the
    unloading one (evaluated as the logistic ``1 / (1 + exp(-2 rate / vblend))``: the same
    function at a third of the cost); beyond the table the last slope continues. Returns
    ``(force, tangent)``.
    """
    if delta <= tab[0, 0]:
        k = 0
    elif delta >= tab[0, ntab - 1]:
        k = ntab - 2
    else:
        lo = 0
        hi = ntab - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if tab[0, mid] <= delta:
                lo = mid
            else:
                hi = mid
        k = lo
    d0 = tab[0, k]
    dd = tab[0, k + 1] - d0
    t = (delta - d0) / dd
    fl = tab[1, k] + t * (tab[1, k + 1] - tab[1, k])
    fu = tab[2, k] + t * (tab[2, k + 1] - tab[2, k])
    kl = (tab[1, k + 1] - tab[1, k]) / dd
    ku = (tab[2, k + 1] - tab[2, k]) / dd
    w = 1.0 / (1.0 + math.exp(-2.0 * rate / vblend))   # = (1 + tanh(rate / vblend)) / 2
    return w * fl + (1.0 - w) * fu, w * kl + (1.0 - w) * ku


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_gradient(dx, dy, dz, ux, uy, uz):
    """Chord ``d`` projected on the plane normal to the axis ``u`` (``p``), and the gradient of
    its direction angle about ``u``, ``(u x p) / |p|^2`` (see :func:`_bend`)."""
    pr = dx * ux + dy * uy + dz * uz
    px = dx - pr * ux
    py = dy - pr * uy
    pz = dz - pr * uz
    il = 1.0 / (px * px + py * py + pz * pz)
    gx, gy, gz = _cross(ux, uy, uz, px, py, pz)
    return px, py, pz, gx * il, gy * il, gz * il


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _turning_angle(sn, cs, cos0, sin0):
    """``atan2(sn, cs) - phi0`` with ``(cos0, sin0) = (cos phi0, sin phi0)``: the angle of the pair
    rotated back by ``phi0``: the rational ``atan`` of ``y / x`` while ``|y| <= 0.66 x`` (deviations
    up to 33 deg, all the belt's bending sees; round-off-level equal to the libm call and about
    three times cheaper), else the octant-reduced rational ``atan2`` (within 2 ulp; inline, no
    libm call in the node loop: 0.5 us per substep of the LTX less than with ``math.atan2``).
    """
    y = sn * cos0 - cs * sin0
    x = cs * cos0 + sn * sin0
    if x > 0.0 and abs(y) <= 0.66 * x:
        return atan_rational(y / x)
    return atan2_inline(y, x)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend(v, f, ia, ib, ic, ax, ay, az, bx, by, bz, ux, uy, uz, k, c, cos0, sin0):
    """Signed turning angle of the chords ``a = x_b - x_a``, ``b = x_c - x_b`` about axis ``u``.

    Energy ``k/2 (phi - phi0)^2`` plus damping ``c dphi/dt``; the gradient of the angle between the
    projections of ``a`` and ``b`` on the plane normal to ``u`` is ``(u x a') / |a'|^2`` for ``a``
    and ``(u x b') / |b'|^2`` for ``b`` (:func:`_bend_gradient`). ``(cos0, sin0)`` of ``phi0``.
    Forces are added to ``f``; returns the elastic energy.
    """
    ax, ay, az, gax, gay, gaz = _bend_gradient(ax, ay, az, ux, uy, uz)
    bx, by, bz, gbx, gby, gbz = _bend_gradient(bx, by, bz, ux, uy, uz)
    cx, cy, cz = _cross(ax, ay, az, bx, by, bz)
    dphi = _turning_angle(cx * ux + cy * uy + cz * uz, ax * bx + ay * by + az * bz, cos0, sin0)
    rate = (gax * (v[ia, 0] - v[ib, 0]) + gay * (v[ia, 1] - v[ib, 1]) + gaz * (v[ia, 2] - v[ib, 2])
            + gbx * (v[ic, 0] - v[ib, 0]) + gby * (v[ic, 1] - v[ib, 1])
            + gbz * (v[ic, 2] - v[ib, 2]))
    m = k * dphi + c * rate
    f[ia, 0] -= m * gax
    f[ia, 1] -= m * gay
    f[ia, 2] -= m * gaz
    f[ib, 0] += m * (gax + gbx)
    f[ib, 1] += m * (gay + gby)
    f[ib, 2] += m * (gaz + gbz)
    f[ic, 0] -= m * gbx
    f[ic, 1] -= m * gby
    f[ic, 2] -= m * gbz
    return 0.5 * k * dphi * dphi


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _gather_planes(src, n, ne, S, p0):
    """The ``(n, 3)`` array ``src`` into planes ``p0 .. p0 + 2`` of ``S``, with their ghosts."""
    o0, o1, o2 = _off(p0, ne, 0), _off(p0 + 1, ne, 0), _off(p0 + 2, ne, 0)
    for k in range(n):
        _put3(S, o0, o1, o2, uint64(k), src[k, 0], src[k, 1], src[k, 2])
    for q in range(3):
        _fill_ghosts(S, p0 + q, n, 2 * ne)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _ef_chords(S, C, n, ne):
    """Chord of every strip to the next mass ``k + n_elm`` and its inverse length (planes
    ``P_CDX .. P_CIL`` of ``C``). Vectorised."""
    o = _pair_offsets(ne, ne)
    ocx, ocy, ocz, oil = (_off(P_CDX, ne, 0), _off(P_CDY, ne, 0), _off(P_CDZ, ne, 0),
                          _off(P_CIL, ne, 0))
    for a in range(n):
        u = uint64(a)
        dx, dy, dz = S[o[6] + u] - S[o[0] + u], S[o[7] + u] - S[o[1] + u], S[o[8] + u] - S[o[2] + u]
        _put3(C, ocx, ocy, ocz, u, dx, dy, dz)
        C[oil + u] = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _ef_normals(S, C, FR, E, n, ne, pf, tref, weight, pretension):
    """Outward normal of every mass (circumferential chord sum x lateral tangent, one-sided at the
    strip edges through the masks of :func:`work_planes`) and its force: pressure along it, gravity
    ``-weight`` and, with ``pretension``, the hoop pre-tension of its two chords gathered (planes
    of ``E``). Vectorised."""
    m = -ne
    ocx, ocy, ocz, oil = (_off(P_CDX, ne, 0), _off(P_CDY, ne, 0), _off(P_CDZ, ne, 0),
                          _off(P_CIL, ne, 0))
    mcx, mcy, mcz, mil = (_off(P_CDX, ne, m), _off(P_CDY, ne, m), _off(P_CDZ, ne, m),
                          _off(P_CIL, ne, m))
    o = _pair_offsets(ne, 1)
    ol = _pair_offsets(ne, -1)
    fbm, flm = _off(P_BMASK, ne, 0), _off(P_LMASK, ne, 0)
    enx, eny, enz = _off(P_ENX, ne, 0), _off(P_ENY, ne, 0), _off(P_ENZ, ne, 0)
    efx, efy, efz = _off(P_EFX, ne, 0), _off(P_EFY, ne, 0), _off(P_EFZ, ne, 0)
    t_on = tref if pretension else 0.0
    for a in range(n):
        u = uint64(a)
        ax, ay, az = _get3(C, mcx, mcy, mcz, u)
        bx, by, bz = _get3(C, ocx, ocy, ocz, u)
        # lateral tangent x_jr - x_jl: the neighbours, or the mass itself at a strip edge (the
        # masks select one of two terms exactly)
        mr = FR[fbm + u]
        ml = FR[flm + u]
        tlx = (mr * S[o[6] + u] + (1.0 - mr) * S[o[0] + u]) - (ml * S[ol[6] + u]
                                                              + (1.0 - ml) * S[o[0] + u])
        tly = (mr * S[o[7] + u] + (1.0 - mr) * S[o[1] + u]) - (ml * S[ol[7] + u]
                                                              + (1.0 - ml) * S[o[1] + u])
        tlz = (mr * S[o[8] + u] + (1.0 - mr) * S[o[2] + u]) - (ml * S[ol[8] + u]
                                                              + (1.0 - ml) * S[o[2] + u])
        nx, ny, nz = _cross(ax + bx, ay + by, az + bz, tlx, tly, tlz)
        inn = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
        nx *= inn
        ny *= inn
        nz *= inn
        _put3(E, enx, eny, enz, u, nx, ny, nz)
        tb = t_on * C[oil + u]
        ta = t_on * C[mil + u]
        _put3(E, efx, efy, efz, u, pf * nx + (tb * bx - ta * ax), pf * ny + (tb * by - ta * ay),
              (pf * nz - weight) + (tb * bz - ta * az))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def explicit_forces(x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er,
                    include_axial, wrench):
    """Structural forces on every mass; the stiff circumferential part only with ``include_axial``.

    Implements SPEC (93)-(96) (sidewalls), SPEC (48) (pressure, along the current normal, also
    written to ``nrm``), SPEC (102) (gravity) and the hoop pre-tension of the strips; with
    ``include_axial`` also the full circumferential springs instead of the pre-tension, the
    in-plane bending, the lateral bending and the belt elements SPEC (97)-(100) (otherwise these
    are integrated implicitly, :func:`implicit_stiff`).
    (The spring force ``k (L - L0)`` of a strip is split into the constant pre-tension
    ``T_ref = k (L_ref - L0)`` of the inflated reference state, evaluated here with the pressure it
    balances, both follower forces, and the stiff increment ``k (L - L_ref)``, integrated
    implicitly by :func:`implicit_stiff`.) ``f`` is overwritten; ``imp`` holds the work planes
    (:func:`work_planes`: the chords, normals and their forces are vectorised passes over the
    masses on its planes). ``wrench`` (6,)
    receives the reaction on the rim of all sidewall elements and of the inflation pressure on the
    belt (the air pushes the rim as hard as the belt, the other way), force and moment about the
    rim centre ``c``
    (SPEC (103)-(108)). Returns the elastic energy of the elements (linear radial sidewall).
    """
    ns = LI[I_NS]
    ne = LI[I_NE]
    n = ns * ne
    ntab = LI[I_NTAB]
    m = LF[F_MASS]
    grav = LF[F_GRAV]
    pf = LF[F_PFORCE]
    segment_frames(R, cth, sth, et, er)
    eyx = R[0, 1]
    eyy = R[1, 1]
    eyz = R[2, 1]
    # the rim's reaction summed in scalars (stores to f could alias an array accumulator)
    w0 = w1 = w2 = w3 = w4 = w5 = 0.0
    energy = 0.0
    S, FR, C, E = imp[IMP_STATE], imp[IMP_FRAME], imp[IMP_CHORD], imp[IMP_INC]
    _gather_planes(x, n, ne, S, P_X0)
    _ef_chords(S, C, n, ne)
    for p in range(P_CDX, P_CIL + 1):
        _fill_ghosts(C, p, n, 2 * ne)
    _ef_normals(S, C, FR, E, n, ne, pf, LF[F_TREF], m * grav, not include_axial)
    for k in range(n):
        u = uint64(k)
        for q in range(3):
            nrm[k, q] = E[_off(P_ENX + q, ne, 0) + u]
            f[k, q] = E[_off(P_EFX + q, ne, 0) + u]
    if include_axial:
        # the whole spring of every strip chord k -> kp and the in-plane bending (signed turning
        # angle about the spin axis) at k; implicit otherwise
        kb = LF[F_KBEND]
        cb = LF[F_CBEND]
        cos0 = math.cos(LF[F_PHI0])
        sin0 = math.sin(LF[F_PHI0])
        kx = LF[F_KEXT]
        cx = LF[F_CEXT]
        l0 = LF[F_L0]
        ocx, ocy, ocz, oil = (_off(P_CDX, ne, 0), _off(P_CDY, ne, 0), _off(P_CDZ, ne, 0),
                              _off(P_CIL, ne, 0))
        for i in range(ns):
            ip = i + 1 if i + 1 < ns else 0
            im = i - 1 if i > 0 else ns - 1
            for j in range(ne):
                k = i * ne + j
                kp = ip * ne + j
                km = im * ne + j
                ax, ay, az = _get3(C, ocx, ocy, ocz, uint64(km))
                bx, by, bz = _get3(C, ocx, ocy, ocz, uint64(k))
                il = C[oil + uint64(k)]
                rate = il * (bx * (v[kp, 0] - v[k, 0]) + by * (v[kp, 1] - v[k, 1])
                             + bz * (v[kp, 2] - v[k, 2]))
                L = 1.0 / il
                t = kx * (L - l0) + cx * rate
                energy += 0.5 * kx * (L - l0) ** 2
                t *= il
                f[k, 0] += t * bx
                f[k, 1] += t * by
                f[k, 2] += t * bz
                f[kp, 0] -= t * bx
                f[kp, 1] -= t * by
                f[kp, 2] -= t * bz
                energy += _bend(v, f, km, k, kp, ax, ay, az, bx, by, bz, eyx, eyy, eyz, kb, cb,
                                cos0, sin0)
    # reaction of the pressure on the rim: minus the sum of the pressure forces, at the masses
    for k in range(ns * ne):
        px = -pf * nrm[k, 0]
        py = -pf * nrm[k, 1]
        pz = -pf * nrm[k, 2]
        w0 += px
        w1 += py
        w2 += pz
        mx, my, mz = _cross(x[k, 0] - c[0], x[k, 1] - c[1], x[k, 2] - c[2], px, py, pz)
        w3 += mx
        w4 += my
        w5 += mz
    rb_rim = LF[F_RRIM]
    h0 = LF[F_H]
    ksr = LF[F_KSR]
    kst = LF[F_KST]
    ksl = LF[F_KSL]
    csr = LF[F_CSR]
    cst = LF[F_CST]
    csl = LF[F_CSL]
    tscale = LF[F_TABSCALE]
    vbl = LF[F_VBLEND]
    kbt = LF[F_KBT]
    kbl = LF[F_KBL]
    kbr = LF[F_KBR]
    cbt = LF[F_CBT]
    cbl = LF[F_CBL]
    cbr = LF[F_CBR]
    dy0 = LF[F_DY]
    wx = w[0]
    wy = w[1]
    wz = w[2]
    for i in range(ns):
        etx, ety, etz, erx, ery, erz = _segment_frame(et, er, i)
        # sidewalls (93)-(96): the two edge masses of segment i to their rim points
        for side in range(2):
            j = 0 if side == 0 else ne - 1
            k = i * ne + j
            ax = c[0] + rb_rim * erx + ylat[j] * eyx
            ay = c[1] + rb_rim * ery + ylat[j] * eyy
            az = c[2] + rb_rim * erz + ylat[j] * eyz
            dx = x[k, 0] - ax
            dy = x[k, 1] - ay
            dz = x[k, 2] - az
            rx = x[k, 0] - c[0]
            ry = x[k, 1] - c[1]
            rz = x[k, 2] - c[2]
            ox, oy, oz = _cross(wx, wy, wz, rx, ry, rz)
            ux = v[k, 0] - vc[0] - ox
            uy = v[k, 1] - vc[1] - oy
            uz = v[k, 2] - vc[2] - oz
            d_t = dx * etx + dy * ety + dz * etz
            d_y = dx * eyx + dy * eyy + dz * eyz
            d_r = dx * erx + dy * ery + dz * erz
            u_t = ux * etx + uy * ety + uz * etz
            u_y = ux * eyx + uy * eyy + uz * eyz
            u_r = ux * erx + uy * ery + uz * erz
            delta = h0 - d_r
            if ntab > 0:
                fr, _ = radial_table_force(tab, ntab, delta, -u_r, vbl)
                fr *= tscale
            else:
                fr = ksr * delta
            fr -= csr * u_r
            ft = -kst * d_t - cst * u_t
            fl = -ksl * d_y - csl * u_y
            fx = ft * etx + fl * eyx + fr * erx
            fy = ft * ety + fl * eyy + fr * ery
            fz = ft * etz + fl * eyz + fr * erz
            f[k, 0] += fx
            f[k, 1] += fy
            f[k, 2] += fz
            w0 -= fx
            w1 -= fy
            w2 -= fz
            # the sidewall is clamped to the rim: its reaction is -f plus the couple of the
            # non-collinear pair, i.e. -f acting at the mass (moment arm x_k - c, not a - c)
            mx, my, mz = _cross(x[k, 0] - c[0], x[k, 1] - c[1], x[k, 2] - c[2], -fx, -fy, -fz)
            w3 += mx
            w4 += my
            w5 += mz
            energy += 0.5 * (kst * d_t * d_t + ksl * d_y * d_y + ksr * delta * delta)
        # belt (97)-(100): lateral neighbours (i, j) -> (i, j + 1); implicit otherwise
        for j in range(ne - 1 if include_axial else 0):
            k1 = i * ne + j
            k2 = k1 + 1
            dx, dy, dz = _diff(x, k1, k2)
            ox, oy, oz = _cross(wx, wy, wz, dx, dy, dz)
            ux = v[k2, 0] - v[k1, 0] - ox
            uy = v[k2, 1] - v[k1, 1] - oy
            uz = v[k2, 2] - v[k1, 2] - oz
            d_t = dx * etx + dy * ety + dz * etz
            d_y = dx * eyx + dy * eyy + dz * eyz - dy0
            d_r = dx * erx + dy * ery + dz * erz
            ft = -kbt * d_t - cbt * (ux * etx + uy * ety + uz * etz)
            fl = -kbl * d_y - cbl * (ux * eyx + uy * eyy + uz * eyz)
            fr = -kbr * d_r - cbr * (ux * erx + uy * ery + uz * erz)
            fx = ft * etx + fl * eyx + fr * erx
            fy = ft * ety + fl * eyy + fr * ery
            fz = ft * etz + fl * eyz + fr * erz
            f[k2, 0] += fx
            f[k2, 1] += fy
            f[k2, 2] += fz
            f[k1, 0] -= fx
            f[k1, 1] -= fy
            f[k1, 2] -= fz
            energy += 0.5 * (kbt * d_t * d_t + kbl * d_y * d_y + kbr * d_r * d_r)
    wrench[0] = w0
    wrench[1] = w1
    wrench[2] = w2
    wrench[3] = w3
    wrench[4] = w4
    wrench[5] = w5
    if include_axial and LI[I_LATBEND] != 0:
        energy += lateral_bending_forces(x, v, f, LI, LF, ylat, c, R, vc, w)
    return energy


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def lateral_bending_forces(x, v, f, LI, LF, ylat, c, R, vc, w):
    """Lateral bending of every strip, explicit form (used with ``include_axial``).

    Lateral displacement relative to the rim ``w_i = (x_i - c) . e_y - y_j``, its second difference
    along the strip ``q_i = w_{i+1} - 2 w_i + w_{i-1}`` (``L^2`` times the curvature in the belt's
    tangent plane), energy ``K_l / 2 sum q_i^2`` with ``K_l = EI_lat / (n_elm L^3)``, damping
    ``C_l`` on the rate of ``q``. Forces act along the rim's ``e_y``. Returns the energy.
    """
    ns = LI[I_NS]
    ne = LI[I_NE]
    kl = LF[F_KLAT]
    cl = LF[F_CLAT]
    ey0 = R[0, 1]
    ey1 = R[1, 1]
    ey2 = R[2, 1]
    wq = np.empty(ns)
    uq = np.empty(ns)
    energy = 0.0
    for j in range(ne):
        for i in range(ns):
            k = i * ne + j
            rx = x[k, 0] - c[0]
            ry = x[k, 1] - c[1]
            rz = x[k, 2] - c[2]
            ox, oy, oz = _cross(w[0], w[1], w[2], rx, ry, rz)
            wq[i] = rx * ey0 + ry * ey1 + rz * ey2 - ylat[j]
            uq[i] = ((v[k, 0] - vc[0] - ox) * ey0 + (v[k, 1] - vc[1] - oy) * ey1
                     + (v[k, 2] - vc[2] - oz) * ey2)
        for i in range(ns):
            ip = i + 1 if i + 1 < ns else 0
            im = i - 1 if i > 0 else ns - 1
            q = wq[ip] - 2.0 * wq[i] + wq[im]
            energy += 0.5 * kl * q * q
        for i in range(ns):
            ip = i + 1 if i + 1 < ns else 0
            im = i - 1 if i > 0 else ns - 1
            ip2 = ip + 1 if ip + 1 < ns else 0
            im2 = im - 1 if im > 0 else ns - 1
            s4w = wq[ip2] - 4.0 * wq[ip] + 6.0 * wq[i] - 4.0 * wq[im] + wq[im2]
            s4u = uq[ip2] - 4.0 * uq[ip] + 6.0 * uq[i] - 4.0 * uq[im] + uq[im2]
            fy = -kl * s4w - cl * s4u
            k = i * ne + j
            f[k, 0] += fy * ey0
            f[k, 1] += fy * ey1
            f[k, 2] += fy * ey2
    return energy


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _plane3(W, p, i, j):
    """The 3-vector stored in work planes ``p, p + 1, p + 2`` at ``(i, j)``."""
    return W[p, i, j], W[p + 1, i, j], W[p + 2, i, j]


# work planes of implicit_stiff and explicit_forces. Each pass reads arrays it does not write,
# and each array holds its planes at the compile-time stride IMP_PLANE: LLVM then knows the
# distance between the planes and vectorises the passes over the masses (a runtime stride, or a
# pass writing the array it reads, leaves them scalar; docs/performance.md). A plane holds, from
# its start, ``g = 2 n_elm`` ghost entries, the ``N`` masses in order ``k = i n_elm + j``, and
# ``g`` ghosts: the ghosts repeat the masses of the other end of the ring, so the neighbours one
# and two segments away are ``k -+ n_elm``, ``k -+ 2 n_elm`` without wrap-around tests.
#: plane stride [entries]; a multiple of 4 kB plus one cache line, so that the planes do not
#: share L1 sets; bounds the masses: ``N + 4 n_elm <= IMP_PLANE`` (n_seg <= 2000, n_elm <= 51)
IMP_PLANE = 102400 + 8
# the six arrays (rows of the tuple ``imp`` of :func:`work_planes`) and their planes
IMP_STATE, IMP_FRAME, IMP_CHORD, IMP_BELT, IMP_ROW, IMP_INC = range(6)
P_X0, P_X1, P_X2, P_V0, P_V1, P_V2 = range(6)                          # IMP_STATE: x, v
P_ETX, P_ETY, P_ETZ, P_ERX, P_ERY, P_ERZ, P_YLAT, P_BMASK, P_LMASK = range(9)   # IMP_FRAME
(P_NX, P_NY, P_NZ, P_ARHS, P_PX, P_PY, P_PZ, P_GX, P_GY, P_GZ,
 P_WQ) = range(11)                                                      # IMP_CHORD
P_FBX, P_FBY, P_FBZ = range(3)                                          # IMP_BELT
(P_BRHS, P_BD, P_BE, P_BG, P_AOFF, P_MU, P_LRR, P_FL1, P_FL2, P_FDD, P_FZ1, P_FZ2, P_FSB, P_CZ,
 P_CCP, P_CUP) = range(16)                                              # IMP_ROW
P_ZT, P_ZY, P_ZR = range(3)                                             # IMP_INC
# explicit_forces uses the same arrays between two implicit parts: the chords (IMP_CHORD), the
# normals and the pressure / pre-tension / gravity force (IMP_INC) per mass
P_CDX, P_CDY, P_CDZ, P_CIL = range(4)
P_ENX, P_ENY, P_ENZ, P_EFX, P_EFY, P_EFZ = range(6)
IMP_PLANES = (6, 9, 11, 3, 16, 6)
# rows of the belt factor (belt_factor): per frame direction, Thomas multipliers and inverse pivots
N_BELT_FACTOR = 6


@njit(cache=True)
def work_planes(LI, ylat):
    """The work planes of :func:`implicit_stiff` and :func:`explicit_forces` for the layout of
    ``LI`` (a tuple of six flat arrays, allocated once per tire: only the entries the layout uses
    are ever touched), with the planes that depend on the layout alone filled in: the lateral
    reference ``ylat`` and the masks of the lateral neighbours of every mass (``j < n_elm - 1``:
    also the belt element ``k -> k + 1`` exists; ``j > 0``)."""
    ns = LI[I_NS]
    ne = LI[I_NE]
    planes = (np.empty(IMP_PLANES[0] * IMP_PLANE), np.empty(IMP_PLANES[1] * IMP_PLANE),
              np.empty(IMP_PLANES[2] * IMP_PLANE), np.empty(IMP_PLANES[3] * IMP_PLANE),
              np.empty(IMP_PLANES[4] * IMP_PLANE), np.empty(IMP_PLANES[5] * IMP_PLANE))
    FR = planes[IMP_FRAME]
    fyl, fbm, flm = _off(P_YLAT, ne, 0), _off(P_BMASK, ne, 0), _off(P_LMASK, ne, 0)
    for i in range(ns):
        for j in range(ne):
            u = uint64(i * ne + j)
            FR[fyl + u] = ylat[j]
            FR[fbm + u] = 1.0 if j < ne - 1 else 0.0
            FR[flm + u] = 1.0 if j > 0 else 0.0
    return planes


@njit(cache=True)
def row_planes():
    """A zeroed array in the layout of the row planes (``imp[IMP_ROW]``): the banded solves'
    bands, right-hand sides and factors (:func:`penta_factor_solve`, :func:`strip_solves`)."""
    return np.zeros(IMP_PLANES[IMP_ROW] * IMP_PLANE)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def belt_factor(LF, ne, h, theta, out):
    """Factor of the belt's implicit matrix of one segment for the substep ``h``.

    Per frame direction ``q`` (``e_t, e_y, e_r``) the belt elements of a segment form a chain of
    ``ne`` masses, Laplacian ``L``; the implicit matrix ``I + a_q L`` with ``a_q = (theta^2 h^2
    k_q + theta h c_q) / m`` is tridiagonal and the same for every segment. ``out`` (6, ne): row
    ``2 q`` the Thomas multipliers ``c'_j``, row ``2 q + 1`` the inverse pivots (forward
    ``d'_j = r_j / p_j - c'_j d'_{j-1}``, back ``z_j = d'_j - c'_j z_{j+1}``).
    """
    im = 1.0 / LF[F_MASS]
    for q in range(3):
        a = (theta * theta * h * h * LF[F_KBT + q] + theta * h * LF[F_CBT + q]) * im
        cprev = 0.0
        for j in range(ne):
            deg = (1.0 if j > 0 else 0.0) + (1.0 if j < ne - 1 else 0.0)
            ip = 1.0 / (1.0 + a * deg + a * cprev)
            cprev = -a * ip
            out[2 * q, j] = cprev
            out[2 * q + 1, j] = ip


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _fill_ghosts(arr, p, n, g):
    """The ``g`` ghosts on either side of plane ``p`` of ``arr`` (``n`` masses, ``g <= n``)."""
    o = p * IMP_PLANE + g
    for t in range(g):
        arr[o - g + t] = arr[o + n - g + t]
        arr[o + n + t] = arr[o + t]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _plane_view(arr, p, ns, ne):
    """Plane ``p`` of ``arr`` as an ``(n_seg, n_elm)`` array (the masses, without the ghosts)."""
    o = p * IMP_PLANE + 2 * ne
    return arr[o:o + ns * ne].reshape(ns, ne)


@njit(cache=True, error_model="numpy", inline="always")
def _off(p, ne, shift):
    """Unsigned index of mass ``shift`` (``>= -2 n_elm``; the ghosts below 0) of plane ``p``. The
    passes index with ``_off(...) + uint64(k)``: numba wraps negative signed indices around, a
    select per access that hides the affine access pattern from LLVM's vectoriser (10x slower on
    the chords pass), and skips that for unsigned ones."""
    return uint64(p * IMP_PLANE + 2 * ne + shift)


@njit(cache=True, error_model="numpy", inline="always")
def _pair_offsets(ne, shift):
    """Offsets of ``x, v`` (planes ``P_X0 .. P_V2`` of the state array) of mass 0 and of mass
    ``shift``: 12 unsigned indices (as :func:`_predicted_chord` reads them)."""
    return (_off(P_X0, ne, 0), _off(P_X1, ne, 0), _off(P_X2, ne, 0),
            _off(P_V0, ne, 0), _off(P_V1, ne, 0), _off(P_V2, ne, 0),
            _off(P_X0, ne, shift), _off(P_X1, ne, shift), _off(P_X2, ne, shift),
            _off(P_V0, ne, shift), _off(P_V1, ne, shift), _off(P_V2, ne, shift))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _predicted_chord(S, o, u, th_h):
    """Chord from mass ``u`` to mass ``u + shift`` (offsets ``o`` of :func:`_pair_offsets`) at
    the midpoint predictor ``x + th_h v`` and their velocity difference, ``(d, dv)``."""
    vx = S[o[9] + u] - S[o[3] + u]
    vy = S[o[10] + u] - S[o[4] + u]
    vz = S[o[11] + u] - S[o[5] + u]
    return (S[o[6] + u] - S[o[0] + u] + th_h * vx, S[o[7] + u] - S[o[1] + u] + th_h * vy,
            S[o[8] + u] - S[o[2] + u] + th_h * vz, vx, vy, vz)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _get3(arr, o0, o1, o2, u):
    """Entry ``u`` of three planes of ``arr`` (offsets ``o0, o1, o2``)."""
    return arr[o0 + u], arr[o1 + u], arr[o2 + u]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _put3(arr, o0, o1, o2, u, a0, a1, a2):
    """Set entry ``u`` of three planes of ``arr`` to ``a0, a1, a2``."""
    arr[o0 + u] = a0
    arr[o1 + u] = a1
    arr[o2 + u] = a2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _imp_gather(x, v, et, er, ns, ne, S, FR):
    """The state ``x, v`` into the planes of ``S`` (with ghosts) and the frames of the substep's
    midpoint per mass into ``FR``."""
    n = ns * ne
    _gather_planes(x, n, ne, S, P_X0)
    _gather_planes(v, n, ne, S, P_V0)
    for i in range(ns):
        for j in range(ne):
            u = uint64(i * ne + j)
            for q in range(3):
                FR[_off(P_ETX + q, ne, 0) + u] = et[i, q]
                FR[_off(P_ERX + q, ne, 0) + u] = er[i, q]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _imp_chords(S, FR, C, n, ne, h, th_h, kx, lref, a_kh, a_inv_d, ux, uy, uz, latb, kl, g_u,
                c, vc, w):
    """Chords ``k -> k + n_elm`` of every strip at the midpoint predictor ``x + h v / 2``: unit
    vector and impulse rhs of the spring, projected chord and bending gradient; with ``latb`` the
    lateral displacement / rate combination of every node (the lateral bending is linear: taken
    at the start state). Vectorised over the masses."""
    o = _pair_offsets(ne, ne)
    onx, ony, onz = _off(P_NX, ne, 0), _off(P_NY, ne, 0), _off(P_NZ, ne, 0)
    oar = _off(P_ARHS, ne, 0)
    opx, opy, opz = _off(P_PX, ne, 0), _off(P_PY, ne, 0), _off(P_PZ, ne, 0)
    ogx, ogy, ogz = _off(P_GX, ne, 0), _off(P_GY, ne, 0), _off(P_GZ, ne, 0)
    for a in range(n):
        u = uint64(a)
        dx, dy, dz, wdx, wdy, wdz = _predicted_chord(S, o, u, th_h)
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        n0 = dx / L
        n1 = dy / L
        n2 = dz / L
        _put3(C, onx, ony, onz, u, n0, n1, n2)
        rate = n0 * wdx + n1 * wdy + n2 * wdz
        C[oar + u] = h * (kx * (L - lref) + a_kh * rate) * a_inv_d
        px, py, pz, gx, gy, gz = _bend_gradient(dx, dy, dz, ux, uy, uz)
        _put3(C, opx, opy, opz, u, px, py, pz)
        _put3(C, ogx, ogy, ogz, u, gx, gy, gz)
    if latb:
        c0, c1, c2 = c[0], c[1], c[2]
        vc0, vc1, vc2 = vc[0], vc[1], vc[2]
        wx, wy, wz = w[0], w[1], w[2]
        owq, fyl = _off(P_WQ, ne, 0), _off(P_YLAT, ne, 0)
        for a in range(n):
            u = uint64(a)
            rx = S[o[0] + u] - c0
            ry = S[o[1] + u] - c1
            rz = S[o[2] + u] - c2
            ox, oy, oz = _cross(wx, wy, wz, rx, ry, rz)
            q = ((S[o[3] + u] - vc0 - ox) * ux + (S[o[4] + u] - vc1 - oy) * uy
                 + (S[o[5] + u] - vc2 - oz) * uz)
            C[owq + u] = kl * (rx * ux + ry * uy + rz * uz - FR[fyl + u]) + g_u * q


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _imp_belt(S, FR, B, n, ne, h, th_h, w, kbt, kbl, kbr, gbt, gbl, gbr, dy0, eyx, eyy, eyz):
    """Impulse ``h f`` of every belt element ``k -> k + 1`` (SPEC (97)-(100), midpoint predictor,
    midpoint frames; zero where ``k`` is the last mass of its segment). Vectorised."""
    o = _pair_offsets(ne, 1)
    fe0, fe1, fe2 = _off(P_ETX, ne, 0), _off(P_ETY, ne, 0), _off(P_ETZ, ne, 0)
    fr0, fr1, fr2 = _off(P_ERX, ne, 0), _off(P_ERY, ne, 0), _off(P_ERZ, ne, 0)
    fbm = _off(P_BMASK, ne, 0)
    ob0, ob1, ob2 = _off(P_FBX, ne, 0), _off(P_FBY, ne, 0), _off(P_FBZ, ne, 0)
    wx, wy, wz = w[0], w[1], w[2]
    for a in range(n):
        u = uint64(a)
        dx, dy, dz, vx, vy, vz = _predicted_chord(S, o, u, th_h)
        ox, oy, oz = _cross(wx, wy, wz, dx, dy, dz)
        vx -= ox
        vy -= oy
        vz -= oz
        etx, ety, etz = _get3(FR, fe0, fe1, fe2, u)
        erx, ery, erz = _get3(FR, fr0, fr1, fr2, u)
        g_t = kbt * (dx * etx + dy * ety + dz * etz) + gbt * (vx * etx + vy * ety + vz * etz)
        g_y = kbl * (dx * eyx + dy * eyy + dz * eyz - dy0) + gbl * (vx * eyx + vy * eyy
                                                                     + vz * eyz)
        g_r = kbr * (dx * erx + dy * ery + dz * erz) + gbr * (vx * erx + vy * ery + vz * erz)
        hm = h * FR[fbm + u]
        B[ob0 + u] = hm * (g_t * etx + g_y * eyx + g_r * erx)
        B[ob1 + u] = hm * (g_t * ety + g_y * eyy + g_r * ery)
        B[ob2 + u] = hm * (g_t * etz + g_y * eyz + g_r * erz)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _imp_rows(S, C, B, RW, n, ne, h, im, kb, b_kh, b_inv_d, cos0, sin0, ux, uy, uz, latb):
    """Per node: the bending element of chords ``k - n_elm, k`` and its condensed matrix row; the
    off-diagonal of the springs' system; the Woodbury rhs of the belt impulses ``B M^-1 r_b``
    (``r_b`` of mass ``k``: element ``k`` minus element ``k - 1``); the lateral rhs (zero without
    ``latb``). Vectorised."""
    m = -ne
    sv0, sv1, sv2 = _off(P_V0, ne, 0), _off(P_V1, ne, 0), _off(P_V2, ne, 0)
    mv0, mv1, mv2 = _off(P_V0, ne, m), _off(P_V1, ne, m), _off(P_V2, ne, m)
    pv0, pv1, pv2 = _off(P_V0, ne, ne), _off(P_V1, ne, ne), _off(P_V2, ne, ne)
    opx, opy, opz = _off(P_PX, ne, 0), _off(P_PY, ne, 0), _off(P_PZ, ne, 0)
    mpx, mpy, mpz = _off(P_PX, ne, m), _off(P_PY, ne, m), _off(P_PZ, ne, m)
    ogx, ogy, ogz = _off(P_GX, ne, 0), _off(P_GY, ne, 0), _off(P_GZ, ne, 0)
    mgx, mgy, mgz = _off(P_GX, ne, m), _off(P_GY, ne, m), _off(P_GZ, ne, m)
    pgx, pgy, pgz = _off(P_GX, ne, ne), _off(P_GY, ne, ne), _off(P_GZ, ne, ne)
    onx, ony, onz = _off(P_NX, ne, 0), _off(P_NY, ne, 0), _off(P_NZ, ne, 0)
    pnx, pny, pnz = _off(P_NX, ne, ne), _off(P_NY, ne, ne), _off(P_NZ, ne, ne)
    ob0, ob1, ob2 = _off(P_FBX, ne, 0), _off(P_FBY, ne, 0), _off(P_FBZ, ne, 0)
    lb0, lb1, lb2 = _off(P_FBX, ne, -1), _off(P_FBY, ne, -1), _off(P_FBZ, ne, -1)
    pb0, pb1, pb2 = _off(P_FBX, ne, ne), _off(P_FBY, ne, ne), _off(P_FBZ, ne, ne)
    qb0, qb1, qb2 = _off(P_FBX, ne, ne - 1), _off(P_FBY, ne, ne - 1), _off(P_FBZ, ne, ne - 1)
    rbr, rbd = _off(P_BRHS, ne, 0), _off(P_BD, ne, 0)
    rbe, rbg = _off(P_BE, ne, 0), _off(P_BG, ne, 0)
    rao, rmu = _off(P_AOFF, ne, 0), _off(P_MU, ne, 0)
    for a in range(n):
        u = uint64(a)
        ax, ay, az = _get3(C, mpx, mpy, mpz, u)
        bx, by, bz = _get3(C, opx, opy, opz, u)
        crx, cry, crz = _cross(ax, ay, az, bx, by, bz)
        # the angle rotated back by phi0 (_turning_angle without its scalar fast path)
        sn = crx * ux + cry * uy + crz * uz
        cs = ax * bx + ay * by + az * bz
        dphi = atan2_inline(sn * cos0 - cs * sin0, cs * cos0 + sn * sin0)
        ga0, ga1, ga2 = _get3(C, mgx, mgy, mgz, u)
        gb0, gb1, gb2 = _get3(C, ogx, ogy, ogz, u)
        gc0, gc1, gc2 = _get3(C, pgx, pgy, pgz, u)
        rate = ((ga0 * (S[mv0 + u] - S[sv0 + u]) + gb0 * (S[pv0 + u] - S[sv0 + u]))
                + (ga1 * (S[mv1 + u] - S[sv1 + u]) + gb1 * (S[pv1 + u] - S[sv1 + u]))
                + (ga2 * (S[mv2 + u] - S[sv2 + u]) + gb2 * (S[pv2 + u] - S[sv2 + u])))
        RW[rbr + u] = h * (kb * dphi + b_kh * rate) * b_inv_d
        m0 = -(ga0 + gb0)
        m1 = -(ga1 + gb1)
        m2 = -(ga2 + gb2)
        s0 = ((ga0 * ga0 + m0 * m0 + gb0 * gb0) + (ga1 * ga1 + m1 * m1 + gb1 * gb1)
              + (ga2 * ga2 + m2 * m2 + gb2 * gb2))
        s1 = ((m0 * gb0 - gb0 * (gb0 + gc0)) + (m1 * gb1 - gb1 * (gb1 + gc1))
              + (m2 * gb2 - gb2 * (gb2 + gc2)))
        s2 = gb0 * gc0 + gb1 * gc1 + gb2 * gc2
        RW[rbd + u] = b_inv_d + im * s0
        RW[rbe + u] = im * s1
        RW[rbg + u] = im * s2
        n0, n1, n2 = _get3(C, onx, ony, onz, u)
        RW[rao + u] = -im * (n0 * C[pnx + u] + n1 * C[pny + u] + n2 * C[pnz + u])
        dbx = (B[pb0 + u] - B[qb0 + u]) - (B[ob0 + u] - B[lb0 + u])
        dby = (B[pb1 + u] - B[qb1 + u]) - (B[ob1 + u] - B[lb1 + u])
        dbz = (B[pb2 + u] - B[qb2 + u]) - (B[ob2 + u] - B[lb2 + u])
        RW[rmu + u] = im * (n0 * dbx + n1 * dby + n2 * dbz)
    rlr = _off(P_LRR, ne, 0)
    if latb:
        w2, w1, w0, w_1, w_2 = (_off(P_WQ, ne, -2 * ne), _off(P_WQ, ne, m), _off(P_WQ, ne, 0),
                                _off(P_WQ, ne, ne), _off(P_WQ, ne, 2 * ne))
        for a in range(n):
            u = uint64(a)
            RW[rlr + u] = -h * (C[w2 + u] - 4.0 * C[w1 + u] + 6.0 * C[w0 + u] - 4.0 * C[w_1 + u]
                                + C[w_2 + u])
    else:
        for a in range(n):
            RW[rlr + uint64(a)] = 0.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _imp_increments(C, B, RW, FR, E, n, ne, im, ux, uy, uz, eyx, eyy, eyz):
    """Velocity increments of the strip families and ``P_s^-1 r_b`` (lateral bending along the
    spin axis, the bending impulses of the elements at nodes ``k - n_elm, k, k + n_elm``, the
    strip springs of chords ``k - n_elm`` and ``k`` with their response to the belt impulse
    ``-B^T mu``, and the belt impulse itself), projected on the frame of their segment at the
    substep's midpoint (``e_t, e_y, e_r`` components). Vectorised."""
    m = -ne
    rbr, mbr, pbr = _off(P_BRHS, ne, 0), _off(P_BRHS, ne, m), _off(P_BRHS, ne, ne)
    rlr, rmu, mmu = _off(P_LRR, ne, 0), _off(P_MU, ne, 0), _off(P_MU, ne, m)
    oar, mar = _off(P_ARHS, ne, 0), _off(P_ARHS, ne, m)
    ogx, ogy, ogz = _off(P_GX, ne, 0), _off(P_GY, ne, 0), _off(P_GZ, ne, 0)
    mgx, mgy, mgz = _off(P_GX, ne, m), _off(P_GY, ne, m), _off(P_GZ, ne, m)
    onx, ony, onz = _off(P_NX, ne, 0), _off(P_NY, ne, 0), _off(P_NZ, ne, 0)
    mnx, mny, mnz = _off(P_NX, ne, m), _off(P_NY, ne, m), _off(P_NZ, ne, m)
    ob0, ob1, ob2 = _off(P_FBX, ne, 0), _off(P_FBY, ne, 0), _off(P_FBZ, ne, 0)
    lb0, lb1, lb2 = _off(P_FBX, ne, -1), _off(P_FBY, ne, -1), _off(P_FBZ, ne, -1)
    fe0, fe1, fe2 = _off(P_ETX, ne, 0), _off(P_ETY, ne, 0), _off(P_ETZ, ne, 0)
    fr0, fr1, fr2 = _off(P_ERX, ne, 0), _off(P_ERY, ne, 0), _off(P_ERZ, ne, 0)
    zt, zy, zr = _off(P_ZT, ne, 0), _off(P_ZY, ne, 0), _off(P_ZR, ne, 0)
    for a in range(n):
        u = uint64(a)
        lam = RW[rbr + u] * im
        lam_m = RW[mbr + u] * im
        lam_p = RW[pbr + u] * im
        lat = RW[rlr + u]
        sp = C[oar + u] + RW[rmu + u]
        sp_m = C[mar + u] + RW[mmu + u]
        ga0, ga1, ga2 = _get3(C, mgx, mgy, mgz, u)
        gb0, gb1, gb2 = _get3(C, ogx, ogy, ogz, u)
        rbx = B[ob0 + u] - B[lb0 + u]
        rby = B[ob1 + u] - B[lb1 + u]
        rbz = B[ob2 + u] - B[lb2 + u]
        dvx = im * (C[onx + u] * sp - C[mnx + u] * sp_m + rbx) + (
            lat * ux - lam_m * ga0 + lam * (ga0 + gb0) - lam_p * gb0)
        dvy = im * (C[ony + u] * sp - C[mny + u] * sp_m + rby) + (
            lat * uy - lam_m * ga1 + lam * (ga1 + gb1) - lam_p * gb1)
        dvz = im * (C[onz + u] * sp - C[mnz + u] * sp_m + rbz) + (
            lat * uz - lam_m * ga2 + lam * (ga2 + gb2) - lam_p * gb2)
        E[zt + u] = dvx * FR[fe0 + u] + dvy * FR[fe1 + u] + dvz * FR[fe2 + u]
        E[zy + u] = dvx * eyx + dvy * eyy + dvz * eyz
        E[zr + u] = dvx * FR[fr0 + u] + dvy * FR[fr1 + u] + dvz * FR[fr2 + u]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _imp_update(E, FR, x, v, n, ne, h, theta, eyx, eyy, eyz):
    """``x += h (v + theta dv)``, ``v += dv`` of every mass, ``dv`` from its frame components."""
    zt, zy, zr = _off(P_ZT, ne, 0), _off(P_ZY, ne, 0), _off(P_ZR, ne, 0)
    fe0, fe1, fe2 = _off(P_ETX, ne, 0), _off(P_ETY, ne, 0), _off(P_ETZ, ne, 0)
    fr0, fr1, fr2 = _off(P_ERX, ne, 0), _off(P_ERY, ne, 0), _off(P_ERZ, ne, 0)
    for k in range(n):
        u = uint64(k)
        ct, cy, cr = _get3(E, zt, zy, zr, u)
        dvx = ct * FR[fe0 + u] + cy * eyx + cr * FR[fr0 + u]
        dvy = ct * FR[fe1 + u] + cy * eyy + cr * FR[fr1 + u]
        dvz = ct * FR[fe2 + u] + cy * eyz + cr * FR[fr2 + u]
        x[k, 0] += h * (v[k, 0] + theta * dvx)
        x[k, 1] += h * (v[k, 1] + theta * dvy)
        x[k, 2] += h * (v[k, 2] + theta * dvz)
        v[k, 0] += dvx
        v[k, 1] += dvy
        v[k, 2] += dvz


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def implicit_stiff(x, v, h, theta, LI, LF, cth, sth, ylat, c, R, vc, w, latfac, beltfac, imp,
                   Rm, et, er):
    """Stiff sub-flow of one substep: lateral bending, in-plane bending, circumferential springs,
    belt elements and the drift, each linearised implicitly (theta-method).

    All three families live on the circumferential strips (masses ``j`` of every segment), so the
    strips are independent; their banded systems are solved by :func:`strip_solves`, two strips
    at a time so that the serial recurrences overlap. Per strip:

    - lateral bending (explicit form :func:`lateral_bending_forces`): linear with the constant
      circulant operator ``S = Q^T Q``, so ``(m I + (theta^2 h^2 K_l + theta h C_l) S) dv
      = -h S [K_l w + (theta h K_l + C_l) u]`` with the cyclic pentadiagonal matrix factorised once
      per substep size (``latfac``, row planes from
      :func:`hsstm_mj.tire.structure.lateral_factor`);
      increments along the rim's ``e_y``;
    - in-plane bending: each strip node carries a rank-one element (signed turning angle ``phi``
      about the spin axis, gradient ``(g_{i-1}, -(g_{i-1} + g_i), g_i)`` on its three nodes with
      ``g_e = (u x c'_e) / |c'_e|^2`` of the projected chord ``c'_e``, see :func:`_bend`); the
      element impulses solve ``(D^-1 + G M^-1 G^T) lam = h D^-1 g``, ``D = k theta^2 h^2 + c theta
      h``, ``g = k (phi_p - phi0) + (k (theta - 1/2) h + c) dphi/dt``, cyclic pentadiagonal
      (factorised as solved, as :func:`penta_factor_solve`); exact angles and gradients
      at the midpoint predictor ``x_p = x0 + h v0 / 2``, no small-angle assumption;
    - circumferential springs + drift: with ``v_th = v0 + theta dv`` the springs act at ``x0 +
      theta h v_th = x_p + (theta - 1/2) h v0 + theta^2 h dv``, linearised about the midpoint
      predictor ``x_p`` (chord directions and lengths taken there, so that they are second-order
      accurate over the substep; linearised about ``x0`` they would be first order), and ``x1 =
      x0 + h v_th``; ``theta = 1/2`` is the
      implicit midpoint rule, ``theta > 1/2`` damps the (physically irrelevant, very high)
      extensional frequencies, which removes the resonances of the split scheme
      (docs/tire_structure.md, "Integration"). ``dv = -M^-1 B^T lam`` with ``B`` the
      elongation-rate operator; the impulses solve the cyclic tridiagonal ``(D^-1 + B M^-1 B^T)
      lam = h D^-1 g`` (Sherman-Morrison, two right-hand sides), ``g = k (L_p - L_ref) + (k
      (theta - 1/2) h + c) B_p v0``. The bending and lateral increments, computed from the same
      start state, are added to the update
      (their directions are nearly orthogonal to the strips').

    The belt elements (SPEC (97)-(100), linear Kelvin-Voigt in the segment frames) couple the
    strips; their in-plane shear is the stiffest explicit mode otherwise (strips rotating against
    each other, docs/tire_structure.md "Substep choice"). They enter by approximate factorisation
    of the implicit matrix, ``P = P_s M^-1 P_b`` (ADI, as Lees' scheme for the wave equation):
    with ``P_s = M + theta^2 h^2 K_s + theta h C_s`` of the strip springs and ``P_b`` the belt's,

        ``dv = P_b^-1 M (dv_s + P_s^-1 r_b)``,

    ``dv_s`` the strips' increment above, ``r_b = h f_b`` the belt's impulse at the midpoint
    predictor in the frames of the substep's midpoint (``g = k d_p + (k (theta - 1/2) h + c)
    dd/dt`` per element and direction, like the strips'), ``P_s^-1 r_b`` through the circumferential
    springs' condensed system (Woodbury: ``M^-1 r_b - M^-1 B^T (D^-1 + B M^-1 B^T)^-1 B M^-1 r_b``,
    the same cyclic tridiagonal matrix), and ``P_b`` block diagonal: per segment and frame
    direction the tridiagonal chain of :func:`belt_factor` (``beltfac``).

    ``x, v`` are advanced in place; ``imp`` holds the work planes (:func:`work_planes`; each
    element-wise pass is a vectorised loop over the masses reading other arrays than the one it
    writes; the banded solves' factors go to the row planes too), ``Rm`` (3, 3), ``et``, ``er``
    (n_seg, 3) receive the rim pose and segment frames at the substep's midpoint.
    """
    ns = LI[I_NS]
    ne = LI[I_NE]
    n = ns * ne
    latb = LI[I_LATBEND] != 0
    im = 1.0 / LF[F_MASS]
    ux = R[0, 1]
    uy = R[1, 1]
    uz = R[2, 1]
    # circumferential springs
    kx = LF[F_KEXT]
    cx = LF[F_CEXT]
    lref = LF[F_LREF]
    a_inv_d = 1.0 / (kx * theta * theta * h * h + cx * theta * h)
    th_h = 0.5 * h
    a_kh = kx * (theta - 0.5) * h + cx
    a_diag = a_inv_d + 2.0 * im
    # bending
    kb = LF[F_KBEND]
    cb = LF[F_CBEND]
    cos0 = math.cos(LF[F_PHI0])
    sin0 = math.sin(LF[F_PHI0])
    b_inv_d = 1.0 / (kb * theta * theta * h * h + cb * theta * h)
    b_kh = kb * (theta - 0.5) * h + cb
    # lateral bending
    kl = LF[F_KLAT]
    g_u = theta * h * kl + LF[F_CLAT]
    S, FR, C, B, RW, E = (imp[IMP_STATE], imp[IMP_FRAME], imp[IMP_CHORD], imp[IMP_BELT],
                          imp[IMP_ROW], imp[IMP_INC])
    g = 2 * ne
    # ---- the state into the planes; the frames of the substep's midpoint per mass
    rotate_rim(R, w, th_h, Rm)
    segment_frames(Rm, cth, sth, et, er)
    eyx, eyy, eyz = Rm[0, 1], Rm[1, 1], Rm[2, 1]
    _imp_gather(x, v, et, er, ns, ne, S, FR)
    # ---- chords k -> k + n_elm of every strip at the midpoint predictor
    _imp_chords(S, FR, C, n, ne, h, th_h, kx, lref, a_kh, a_inv_d, ux, uy, uz, latb, kl, g_u,
                c, vc, w)
    for p in (P_NX, P_NY, P_NZ, P_PX, P_PY, P_PZ, P_GX, P_GY, P_GZ, P_WQ):
        _fill_ghosts(C, p, n, g)
    # ---- belt impulses, r_b = h f_b (midpoint predictor, midpoint frames); per direction t, y,
    # r the stiffness and the rate factor k (theta - 1/2) h + c of g
    kbt, kbl, kbr = LF[F_KBT], LF[F_KBL], LF[F_KBR]
    _imp_belt(S, FR, B, n, ne, h, th_h, w, kbt, kbl, kbr, kbt * (theta - 0.5) * h + LF[F_CBT],
              kbl * (theta - 0.5) * h + LF[F_CBL], kbr * (theta - 0.5) * h + LF[F_CBR],
              LF[F_DY], eyx, eyy, eyz)
    for p in (P_FBX, P_FBY, P_FBZ):
        _fill_ghosts(B, p, n, g)
    # ---- per node: bending element, condensed matrix rows, lateral rhs, Woodbury rhs
    _imp_rows(S, C, B, RW, n, ne, h, im, kb, b_kh, b_inv_d, cos0, sin0, ux, uy, uz, latb)
    # ---- banded solves, all strips at once
    strip_solves(RW, C, latfac, a_diag, ns, ne)
    _fill_ghosts(C, P_ARHS, n, g)
    _fill_ghosts(RW, P_BRHS, n, g)
    _fill_ghosts(RW, P_MU, n, g)
    # ---- velocity increments in the frames of their segments
    _imp_increments(C, B, RW, FR, E, n, ne, im, ux, uy, uz, eyx, eyy, eyz)
    # ---- the belt chains P_b^-1 M along e_t, e_y, e_r, all segments at once
    for q in range(3):
        Zq = _plane_view(E, P_ZT + q, ns, ne)
        for i in range(ns):
            Zq[i, 0] *= beltfac[2 * q + 1, 0]
        for j in range(1, ne):
            pj = beltfac[2 * q + 1, j]
            cj = beltfac[2 * q, j]
            for i in range(ns):
                Zq[i, j] = Zq[i, j] * pj - cj * Zq[i, j - 1]
        for j in range(ne - 2, -1, -1):
            cj = beltfac[2 * q, j]
            for i in range(ns):
                Zq[i, j] -= cj * Zq[i, j + 1]
    # ---- the update of every mass
    _imp_update(E, FR, x, v, n, ne, h, theta, eyx, eyy, eyz)


# ---- banded solves of the implicit part, on the row planes (IMP_ROW)
#
# Every strip carries three banded systems per substep: the in-plane bending impulses (cyclic
# pentadiagonal, a new matrix every substep, factorised as it is solved), the lateral bending
# (the same structure, a constant matrix factorised once per substep size by
# penta_factor_solve) and the circumferential springs' impulses (cyclic tridiagonal, constant
# diagonal, two right-hand sides). The eliminations are serial recurrences along the rows; one
# step costs about 20 cycles of latency (a division, two fused multiply-adds) and, carried
# through memory with all strips in an inner loop, a store-to-load round trip and the addressing
# of a dozen 2-D arrays on top (7 us of the LTX's 26 us substep). strip_solves sweeps the rows
# once forward and once backward for all three systems of two strips at a time, the carried
# values in local variables (registers), every entry addressed in the flat planes at a constant
# offset (docs/tire_structure.md "How the kernels lay out their work").

@njit(cache=True, error_model="numpy", inline="always")
def _rk(i, s, ne):
    """Unsigned index of row ``i``, strip ``s`` in a plane (add :func:`_off` of the plane)."""
    return uint64(i * ne + s)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_first_rows(W, s, ns, ne):
    """Rows 0 and 1 of the bending factorisation (bands ``P_BD, P_BE, P_BG``, right-hand side
    ``P_BRHS``, factors into ``P_FL1 .. P_FZ2``): pivots, the border columns there, ``r[1]``;
    returns the carried ``(dd, dd, l1, z1, z1, z2, z2, r, r)`` of rows 1 and 0."""
    od, oe, og, orr = _off(P_BD, ne, 0), _off(P_BE, ne, 0), _off(P_BG, ne, 0), _off(P_BRHS, ne, 0)
    k0 = _rk(0, s, ne)
    k1 = _rk(1, s, ne)
    dd0 = 1.0 / W[od + k0]
    l11 = W[oe + k0] * dd0
    dd1 = 1.0 / (W[od + k1] - l11 * W[oe + k0])
    z10 = W[og + _rk(ns - 2, s, ne)]
    z20 = W[oe + _rk(ns - 1, s, ne)]
    z11 = -l11 * z10
    z21 = W[og + _rk(ns - 1, s, ne)] - l11 * z20
    r0 = W[orr + k0]
    r1 = W[orr + k1] - l11 * r0
    W[_off(P_FDD, ne, 0) + k0] = dd0
    W[_off(P_FL1, ne, 0) + k0] = 0.0
    W[_off(P_FL2, ne, 0) + k0] = 0.0
    W[_off(P_FL1, ne, 0) + k1] = l11
    W[_off(P_FL2, ne, 0) + k1] = 0.0
    W[_off(P_FDD, ne, 0) + k1] = dd1
    W[_off(P_FZ1, ne, 0) + k0] = z10
    W[_off(P_FZ2, ne, 0) + k0] = z20
    W[_off(P_FZ1, ne, 0) + k1] = z11
    W[_off(P_FZ2, ne, 0) + k1] = z21
    W[orr + k1] = r1
    return dd1, dd0, l11, z11, z10, z21, z20, r1, r0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_row(W, i, s, ns, ne, st):
    """Row ``i`` (2 .. n-3) factorised and the three right-hand sides forward-substituted there
    (not yet scaled by the inverse pivots); the border columns are zero but at 0, 1, m-2, m-1."""
    dd1, dd2, l11, z11, z12, z21, z22, r1, r2 = st
    m = ns - 2
    og, oe = _off(P_BG, ne, 0), _off(P_BE, ne, 0)
    k = _rk(i, s, ne)
    g2 = W[og + _rk(i - 2, s, ne)]
    a2 = g2 * dd2
    u = W[oe + _rk(i - 1, s, ne)] - l11 * g2
    a1 = u * dd1
    ddi = 1.0 / (W[_off(P_BD, ne, 0) + k] - a1 * u - a2 * g2)
    b1 = W[og + _rk(ns - 4, s, ne)] if i == m - 2 else 0.0
    b1 = W[oe + _rk(ns - 3, s, ne)] if i == m - 1 else b1
    b2 = W[og + _rk(ns - 3, s, ne)] if i == m - 1 else 0.0
    z1 = b1 - (a1 * z11 + a2 * z12)
    z2 = b2 - (a1 * z21 + a2 * z22)
    ri = W[_off(P_BRHS, ne, 0) + k] - (a1 * r1 + a2 * r2)
    W[_off(P_FL2, ne, 0) + k] = a2
    W[_off(P_FL1, ne, 0) + k] = a1
    W[_off(P_FDD, ne, 0) + k] = ddi
    W[_off(P_FZ1, ne, 0) + k] = z1
    W[_off(P_FZ2, ne, 0) + k] = z2
    W[_off(P_BRHS, ne, 0) + k] = ri
    return ddi, dd1, a1, z1, z11, z2, z21, ri, r1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_back_start(W, s, ns, ne):
    """Back substitution of rows m-1 and m-2; returns ``(z1, z1, z2, z2, r, r)`` of m-2, m-1."""
    m = ns - 2
    oz1, oz2, orr = _off(P_FZ1, ne, 0), _off(P_FZ2, ne, 0), _off(P_BRHS, ne, 0)
    ka = _rk(m - 1, s, ne)
    kb = _rk(m - 2, s, ne)
    p = W[_off(P_FDD, ne, 0) + ka]
    z1a = W[oz1 + ka] * p
    z2a = W[oz2 + ka] * p
    ra = W[orr + ka] * p
    c1 = W[_off(P_FL1, ne, 0) + ka]
    p = W[_off(P_FDD, ne, 0) + kb]
    z1b = W[oz1 + kb] * p - c1 * z1a
    z2b = W[oz2 + kb] * p - c1 * z2a
    rb = W[orr + kb] * p - c1 * ra
    W[oz1 + ka] = z1a
    W[oz2 + ka] = z2a
    W[orr + ka] = ra
    W[oz1 + kb] = z1b
    W[oz2 + kb] = z2b
    W[orr + kb] = rb
    return z1b, z1a, z2b, z2a, rb, ra


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_back_row(W, i, s, ne, st):
    z11, z12, z21, z22, r1, r2 = st
    oz1, oz2, orr = _off(P_FZ1, ne, 0), _off(P_FZ2, ne, 0), _off(P_BRHS, ne, 0)
    k = _rk(i, s, ne)
    p = W[_off(P_FDD, ne, 0) + k]
    c1 = W[_off(P_FL1, ne, 0) + _rk(i + 1, s, ne)]
    c2 = W[_off(P_FL2, ne, 0) + _rk(i + 2, s, ne)]
    z1 = W[oz1 + k] * p - (c1 * z11 + c2 * z12)
    z2 = W[oz2 + k] * p - (c1 * z21 + c2 * z22)
    ri = W[orr + k] * p - (c1 * r1 + c2 * r2)
    W[oz1 + k] = z1
    W[oz2 + k] = z2
    W[orr + k] = ri
    return z1, z11, z2, z21, ri, r1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_schur(W, s, ns, ne):
    """The Schur complement of the last two unknowns and the border entries (kept in plane
    ``P_FSB``, rows 0-2 and 3-8), the two unknowns written to ``r[n-2], r[n-1]`` and returned."""
    m = ns - 2
    od, oe, og, orr = _off(P_BD, ne, 0), _off(P_BE, ne, 0), _off(P_BG, ne, 0), _off(P_BRHS, ne, 0)
    oz1, oz2, osb = _off(P_FZ1, ne, 0), _off(P_FZ2, ne, 0), _off(P_FSB, ne, 0)
    k0, k1 = _rk(0, s, ne), _rk(1, s, ne)
    kma, kmb = _rk(m - 1, s, ne), _rk(m - 2, s, ne)
    kn1, kn2 = _rk(ns - 1, s, ne), _rk(ns - 2, s, ne)
    gb, gd, ec = W[og + kn2], W[og + _rk(ns - 4, s, ne)], W[oe + _rk(ns - 3, s, ne)]
    ea, ga, gc = W[oe + kn1], W[og + kn1], W[og + _rk(ns - 3, s, ne)]
    c00 = W[od + kn2] - (gb * W[oz1 + k0] + gd * W[oz1 + kmb] + ec * W[oz1 + kma])
    c01 = W[oe + kn2] - (gb * W[oz2 + k0] + gd * W[oz2 + kmb] + ec * W[oz2 + kma])
    c11 = W[od + kn1] - (ea * W[oz2 + k0] + ga * W[oz2 + k1] + gc * W[oz2 + kma])
    sb = (c00, c01, c11, gb, gd, ec, ea, ga, gc)
    for q in range(9):
        W[osb + _rk(q, s, ne)] = sb[q]
    b0 = W[orr + kn2] - (gb * W[orr + k0] + gd * W[orr + kmb] + ec * W[orr + kma])
    b1 = W[orr + kn1] - (ea * W[orr + k0] + ga * W[orr + k1] + gc * W[orr + kma])
    det = c00 * c11 - c01 * c01
    x0 = (b0 * c11 - c01 * b1) / det
    x1 = (c00 * b1 - c01 * b0) / det
    W[orr + kn2] = x0
    W[orr + kn1] = x1
    return x0, x1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bend_correct(W, s, ns, ne, x0, x1):
    """The border correction of the block's unknowns."""
    oz1, oz2, orr = _off(P_FZ1, ne, 0), _off(P_FZ2, ne, 0), _off(P_BRHS, ne, 0)
    for i in range(ns - 2):
        k = _rk(i, s, ne)
        W[orr + k] -= W[oz1 + k] * x0 + W[oz2 + k] * x1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def penta_factor_solve(W, ns, ne):
    """Factorise symmetric cyclic pentadiagonal matrices (one per strip) and solve with them.

    Row planes (the ``IMP_ROW`` array, :func:`row_planes`): bands in ``P_BD`` (diagonal), ``P_BE``
    (``e[i]`` couples ``i, i+1``) and ``P_BG`` (``g[i]`` couples ``i, i+2``; indices mod ``n_seg``,
    the wrap-around entries are ``e[n-1]``, ``g[n-2]``, ``g[n-1]``), right-hand side ``P_BRHS``
    (overwritten by the solution); factors into ``P_FL1 .. P_FSB``. Bordering: the first ``n - 2``
    unknowns form an open pentadiagonal block (LDL^T; ``P_FL1, P_FL2`` its sub-diagonals,
    ``P_FDD`` the inverse pivots, ``P_FZ1, P_FZ2`` its solutions for the two border columns), the
    last two a 2 x 2 Schur complement (``P_FSB`` rows 0-2, the border entries in rows 3-8). One
    strip after the other: for the lateral bending's constant factor (a zero right-hand side
    gives the factors alone); the substep's systems go through :func:`strip_solves`. Needs
    ``n_seg >= 6``.
    """
    for s in range(ne):
        st = _bend_first_rows(W, s, ns, ne)
        for i in range(2, ns - 2):
            st = _bend_row(W, i, s, ns, ne, st)
        bt = _bend_back_start(W, s, ns, ne)
        for i in range(ns - 5, -1, -1):
            bt = _bend_back_row(W, i, s, ne, bt)
        x0, x1 = _bend_schur(W, s, ns, ne)
        _bend_correct(W, s, ns, ne, x0, x1)


# lateral bending: the factors of penta_factor_solve in the row planes LT, right-hand side P_LRR

@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _lat_first_rows(RW, LT, s, ne):
    """Rows 0 and 1 forward; carried unscaled, stored scaled by the inverse pivots. Returns
    ``(r[1], r[0])`` unscaled."""
    orr, odd = _off(P_LRR, ne, 0), _off(P_FDD, ne, 0)
    k0, k1 = _rk(0, s, ne), _rk(1, s, ne)
    r0 = RW[orr + k0]
    r1 = RW[orr + k1] - LT[_off(P_FL1, ne, 0) + k1] * r0
    RW[orr + k0] = r0 * LT[odd + k0]
    RW[orr + k1] = r1 * LT[odd + k1]
    return r1, r0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _lat_row(RW, LT, i, s, ne, st):
    r1, r2 = st
    k = _rk(i, s, ne)
    ri = RW[_off(P_LRR, ne, 0) + k] - (LT[_off(P_FL1, ne, 0) + k] * r1
                                       + LT[_off(P_FL2, ne, 0) + k] * r2)
    RW[_off(P_LRR, ne, 0) + k] = ri * LT[_off(P_FDD, ne, 0) + k]
    return ri, r1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _lat_back_start(RW, LT, s, ns, ne):
    """Row m-2 of the back substitution (m-1 is final); returns the scaled ``r`` of m-2, m-1."""
    m = ns - 2
    orr = _off(P_LRR, ne, 0)
    ka, kb = _rk(m - 1, s, ne), _rk(m - 2, s, ne)
    ra = RW[orr + ka]
    rb = RW[orr + kb] - LT[_off(P_FL1, ne, 0) + ka] * ra
    RW[orr + kb] = rb
    return rb, ra


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _lat_back_row(RW, LT, i, s, ne, st):
    r1, r2 = st
    k = _rk(i, s, ne)
    ri = RW[_off(P_LRR, ne, 0) + k] - (LT[_off(P_FL1, ne, 0) + _rk(i + 1, s, ne)] * r1
                                       + LT[_off(P_FL2, ne, 0) + _rk(i + 2, s, ne)] * r2)
    RW[_off(P_LRR, ne, 0) + k] = ri
    return ri, r1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _lat_correct(RW, LT, s, ns, ne):
    """The lateral system's Schur step (factors of ``LT``) and border correction."""
    m = ns - 2
    orr, osb = _off(P_LRR, ne, 0), _off(P_FSB, ne, 0)
    k0, k1 = _rk(0, s, ne), _rk(1, s, ne)
    kma, kmb = _rk(m - 1, s, ne), _rk(m - 2, s, ne)
    kn1, kn2 = _rk(ns - 1, s, ne), _rk(ns - 2, s, ne)
    b0 = RW[orr + kn2] - (LT[osb + _rk(3, s, ne)] * RW[orr + k0]
                          + LT[osb + _rk(4, s, ne)] * RW[orr + kmb]
                          + LT[osb + _rk(5, s, ne)] * RW[orr + kma])
    b1 = RW[orr + kn1] - (LT[osb + _rk(6, s, ne)] * RW[orr + k0]
                          + LT[osb + _rk(7, s, ne)] * RW[orr + k1]
                          + LT[osb + _rk(8, s, ne)] * RW[orr + kma])
    c00 = LT[osb + _rk(0, s, ne)]
    c01 = LT[osb + _rk(1, s, ne)]
    c11 = LT[osb + _rk(2, s, ne)]
    det = c00 * c11 - c01 * c01
    x0 = (b0 * c11 - c01 * b1) / det
    x1 = (c00 * b1 - c01 * b0) / det
    oz1, oz2 = _off(P_FZ1, ne, 0), _off(P_FZ2, ne, 0)
    for i in range(m):
        k = _rk(i, s, ne)
        RW[orr + k] -= LT[oz1 + k] * x0 + LT[oz2 + k] * x1
    RW[orr + kn2] = x0
    RW[orr + kn1] = x1


# circumferential springs: cyclic tridiagonal, constant diagonal a, off-diagonal P_AOFF (b[i]
# couples i, i+1; b[n-1] couples n-1, 0), right-hand sides C[P_ARHS] and RW[P_MU]; Sherman-Morrison
# on the Thomas algorithm (gamma = -a), the correction vector in P_CZ, multipliers in P_CCP and
# the border column in P_CUP

@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cyc_row(RW, C, a, i, s, ne, st):
    """Row ``i`` (1 .. n-2) of the elimination; returns the carried ``(c', u, r1, r2)``."""
    cp1, up1, q11, q21 = st
    ob = _off(P_AOFF, ne, 0)
    k = _rk(i, s, ne)
    bp = RW[ob + _rk(i - 1, s, ne)]
    inv = 1.0 / (a - bp * cp1)
    cp = RW[ob + k] * inv
    up = (0.0 - bp * up1) * inv
    q1 = (C[_off(P_ARHS, ne, 0) + k] - bp * q11) * inv
    q2 = (RW[_off(P_MU, ne, 0) + k] - bp * q21) * inv
    RW[_off(P_CCP, ne, 0) + k] = cp
    RW[_off(P_CUP, ne, 0) + k] = up
    C[_off(P_ARHS, ne, 0) + k] = q1
    RW[_off(P_MU, ne, 0) + k] = q2
    return cp, up, q1, q2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cyc_first_rows(RW, C, a, s, ne):
    """Rows 0 and 1 of the elimination."""
    gamma = -a
    inv = 1.0 / (a - gamma)
    k = _rk(0, s, ne)
    cp = RW[_off(P_AOFF, ne, 0) + k] * inv
    up = gamma * inv
    q1 = C[_off(P_ARHS, ne, 0) + k] * inv
    q2 = RW[_off(P_MU, ne, 0) + k] * inv
    RW[_off(P_CCP, ne, 0) + k] = cp
    RW[_off(P_CUP, ne, 0) + k] = up
    C[_off(P_ARHS, ne, 0) + k] = q1
    RW[_off(P_MU, ne, 0) + k] = q2
    return _cyc_row(RW, C, a, 1, s, ne, (cp, up, q1, q2))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cyc_last_rows(RW, C, a, s, ns, ne, st):
    """Rows n-2 and n-1 of the elimination (the last one carries the corner)."""
    cp1, up1, q11, q21 = _cyc_row(RW, C, a, ns - 2, s, ne, st)
    k = _rk(ns - 1, s, ne)
    gamma = -a
    corner = RW[_off(P_AOFF, ne, 0) + k]
    de = a - corner * corner / gamma
    bp = RW[_off(P_AOFF, ne, 0) + _rk(ns - 2, s, ne)]
    inv = 1.0 / (de - bp * cp1)
    RW[_off(P_CCP, ne, 0) + k] = 0.0
    RW[_off(P_CUP, ne, 0) + k] = (corner - bp * up1) * inv
    C[_off(P_ARHS, ne, 0) + k] = (C[_off(P_ARHS, ne, 0) + k] - bp * q11) * inv
    RW[_off(P_MU, ne, 0) + k] = (RW[_off(P_MU, ne, 0) + k] - bp * q21) * inv


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cyc_back_row(RW, C, i, s, ne, st):
    """Row ``i`` of the back substitution; returns the carried ``(z, r1, r2)``."""
    z1, q11, q21 = st
    k = _rk(i, s, ne)
    c = RW[_off(P_CCP, ne, 0) + k]
    z = RW[_off(P_CUP, ne, 0) + k] - c * z1
    q1 = C[_off(P_ARHS, ne, 0) + k] - c * q11
    q2 = RW[_off(P_MU, ne, 0) + k] - c * q21
    RW[_off(P_CZ, ne, 0) + k] = z
    C[_off(P_ARHS, ne, 0) + k] = q1
    RW[_off(P_MU, ne, 0) + k] = q2
    return z, q1, q2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cyc_back_start(RW, C, s, ns, ne):
    """Back substitution of rows n-1 .. n-4 (= m-2)."""
    k = _rk(ns - 1, s, ne)
    z = RW[_off(P_CUP, ne, 0) + k]
    RW[_off(P_CZ, ne, 0) + k] = z
    st = (z, C[_off(P_ARHS, ne, 0) + k], RW[_off(P_MU, ne, 0) + k])
    for i in range(ns - 2, ns - 5, -1):
        st = _cyc_back_row(RW, C, i, s, ne, st)
    return st


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _cyc_correct(RW, C, a, s, ns, ne):
    """The Sherman-Morrison correction of both right-hand sides."""
    oz, o1, o2 = _off(P_CZ, ne, 0), _off(P_ARHS, ne, 0), _off(P_MU, ne, 0)
    k0, kn = _rk(0, s, ne), _rk(ns - 1, s, ne)
    cg = RW[_off(P_AOFF, ne, 0) + kn] / -a
    den = 1.0 + RW[oz + k0] + cg * RW[oz + kn]
    y0 = (C[o1 + k0] + cg * C[o1 + kn]) / den
    y1 = (RW[o2 + k0] + cg * RW[o2 + kn]) / den
    for i in range(ns):
        k = _rk(i, s, ne)
        z = RW[oz + k]
        C[o1 + k] -= y0 * z
        RW[o2 + k] -= y1 * z


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _strip_corrections(RW, C, LT, a, s, ns, ne):
    x0, x1 = _bend_schur(RW, s, ns, ne)
    _bend_correct(RW, s, ns, ne, x0, x1)
    _lat_correct(RW, LT, s, ns, ne)
    _cyc_correct(RW, C, a, s, ns, ne)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def strip_solves(RW, C, LT, a, ns, ne):
    """The three banded solves of a substep for every strip, in the row planes ``RW``.

    - in-plane bending: bands ``P_BD, P_BE, P_BG``, right-hand side ``P_BRHS`` (as
      :func:`penta_factor_solve`, whose factor planes it fills);
    - lateral bending: the factors of :func:`penta_factor_solve` in the row planes ``LT``
      (:func:`hsstm_mj.tire.structure.lateral_factor`), right-hand side ``P_LRR`` (zero without
      lateral bending: solving it costs less than a flag tested in the sweeps, which made them
      five times slower on the LTX);
    - circumferential springs: constant diagonal ``a``, off-diagonal ``P_AOFF`` (``b[i]`` couples
      ``i, i+1``, ``b[n-1]`` couples ``n-1, 0``), right-hand sides ``C[P_ARHS]`` and ``P_MU``.

    Solutions overwrite the right-hand sides. Two strips per sweep (the last alone for an odd
    count), forward then backward over the rows, all three systems together, the recurrences'
    carried values in local variables (see the comment above :func:`_rk`). The arithmetic of one
    solver at a time, so the results agree with it to round-off. Needs ``n_seg >= 6``.
    """
    m = ns - 2
    for s in range(0, ne - 1, 2):
        t = s + 1
        ba = _bend_first_rows(RW, s, ns, ne)
        bb = _bend_first_rows(RW, t, ns, ne)
        la = _lat_first_rows(RW, LT, s, ne)
        lb = _lat_first_rows(RW, LT, t, ne)
        ca = _cyc_first_rows(RW, C, a, s, ne)
        cb = _cyc_first_rows(RW, C, a, t, ne)
        for i in range(2, m):
            ba = _bend_row(RW, i, s, ns, ne, ba)
            bb = _bend_row(RW, i, t, ns, ne, bb)
            la = _lat_row(RW, LT, i, s, ne, la)
            lb = _lat_row(RW, LT, i, t, ne, lb)
            ca = _cyc_row(RW, C, a, i, s, ne, ca)
            cb = _cyc_row(RW, C, a, i, t, ne, cb)
        _cyc_last_rows(RW, C, a, s, ns, ne, ca)
        _cyc_last_rows(RW, C, a, t, ns, ne, cb)
        ba2 = _bend_back_start(RW, s, ns, ne)
        bb2 = _bend_back_start(RW, t, ns, ne)
        la = _lat_back_start(RW, LT, s, ns, ne)
        lb = _lat_back_start(RW, LT, t, ns, ne)
        ca2 = _cyc_back_start(RW, C, s, ns, ne)
        cb2 = _cyc_back_start(RW, C, t, ns, ne)
        for i in range(m - 3, -1, -1):
            ba2 = _bend_back_row(RW, i, s, ne, ba2)
            bb2 = _bend_back_row(RW, i, t, ne, bb2)
            la = _lat_back_row(RW, LT, i, s, ne, la)
            lb = _lat_back_row(RW, LT, i, t, ne, lb)
            ca2 = _cyc_back_row(RW, C, i, s, ne, ca2)
            cb2 = _cyc_back_row(RW, C, i, t, ne, cb2)
        _strip_corrections(RW, C, LT, a, s, ns, ne)
        _strip_corrections(RW, C, LT, a, t, ns, ne)
    if ne % 2 == 1:
        s = ne - 1
        ba = _bend_first_rows(RW, s, ns, ne)
        la = _lat_first_rows(RW, LT, s, ne)
        ca = _cyc_first_rows(RW, C, a, s, ne)
        for i in range(2, m):
            ba = _bend_row(RW, i, s, ns, ne, ba)
            la = _lat_row(RW, LT, i, s, ne, la)
            ca = _cyc_row(RW, C, a, i, s, ne, ca)
        _cyc_last_rows(RW, C, a, s, ns, ne, ca)
        ba2 = _bend_back_start(RW, s, ns, ne)
        la = _lat_back_start(RW, LT, s, ns, ne)
        ca2 = _cyc_back_start(RW, C, s, ns, ne)
        for i in range(m - 3, -1, -1):
            ba2 = _bend_back_row(RW, i, s, ne, ba2)
            la = _lat_back_row(RW, LT, i, s, ne, la)
            ca2 = _cyc_back_row(RW, C, i, s, ne, ca2)
        _strip_corrections(RW, C, LT, a, s, ns, ne)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def select_candidates(x, v, LF, gcode, gpar, terrain, dt, cand, gq):
    """Masses whose tips can touch the ground during the next ``dt``: ``cand[k] = 1``.

    A mass is a candidate when its gap to the ground is below the tread thickness plus a margin of
    ``5 mm + 2 |v| dt`` (the distance it can travel in the step, twice). ``gq`` is an ``(N, 4)``
    work array. Returns their number.
    """
    tread = LF[F_TREAD]
    n_mass = x.shape[0]
    ground_query_points(gcode, gpar, terrain, x, n_mass, gq)
    n = 0
    for k in range(n_mass):
        sp = math.sqrt(v[k, 0] ** 2 + v[k, 1] ** 2 + v[k, 2] ** 2)
        if gq[k, 0] < tread + 0.005 + 2.0 * sp * dt:
            cand[k] = 1
            n += 1
        else:
            cand[k] = 0
    return n


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def tip_kinematics(x, v, nrm, LI, LF, tip_off, cand, w, tips, rows, owner):
    """Rest-tip kinematics of the tread bristles of the candidate masses (SPEC (50)-(51), (74)).

    The bristle of tip ``q`` of mass ``k`` has its base at ``x_k + o_t e_t + o_y e_y`` and its
    undeflected tip a tread thickness further along the current outward normal ``e_r`` (``nrm``).
    Fills ``tips`` rows (columns ``T_*``), ``rows`` (row in the tip-state array) and ``owner``
    (mass index). Returns the number of tips.
    """
    ns = LI[I_NS]
    ne = LI[I_NE]
    ntip = LI[I_NTIP]
    tread = LF[F_TREAD]
    # the per-tip constants read once (stores to ``tips`` could alias ``LF``: LLVM reloads them)
    area, ktt, ktl, ktr = LF[F_TIPAREA], LF[F_KTT], LF[F_KTL], LF[F_KTR]
    tip_mass = LF[F_MASS] / ntip
    wx, wy, wz = w[0], w[1], w[2]
    n = 0
    for k in range(x.shape[0]):
        if cand[k] == 0:
            continue
        i = k // ne
        ip = i + 1 if i + 1 < ns else 0
        im = i - 1 if i > 0 else ns - 1
        j = k - i * ne
        rx = nrm[k, 0]
        ry = nrm[k, 1]
        rz = nrm[k, 2]
        tx, ty, tz = _diff(x, im * ne + j, ip * ne + j)
        pr = tx * rx + ty * ry + tz * rz
        tx -= pr * rx
        ty -= pr * ry
        tz -= pr * rz
        tn = math.sqrt(tx * tx + ty * ty + tz * tz)
        tx /= tn
        ty /= tn
        tz /= tn
        lx, ly, lz = _cross(rx, ry, rz, tx, ty, tz)
        for q in range(ntip):
            ot = tip_off[j, q, 0]
            oy = tip_off[j, q, 1]
            px = ot * tx + oy * lx + tread * rx
            py = ot * ty + oy * ly + tread * ry
            pz = ot * tz + oy * lz + tread * rz
            ox, oyy, oz = _cross(wx, wy, wz, px, py, pz)
            tips[n, 0] = x[k, 0] + px
            tips[n, 1] = x[k, 1] + py
            tips[n, 2] = x[k, 2] + pz
            tips[n, 3] = v[k, 0] + ox
            tips[n, 4] = v[k, 1] + oyy
            tips[n, 5] = v[k, 2] + oz
            tips[n, 6] = tx
            tips[n, 7] = ty
            tips[n, 8] = tz
            tips[n, 9] = lx
            tips[n, 10] = ly
            tips[n, 11] = lz
            tips[n, 12] = rx
            tips[n, 13] = ry
            tips[n, 14] = rz
            tips[n, T_AREA] = area
            tips[n, T_KT] = ktt
            tips[n, T_KL] = ktl
            tips[n, T_KR] = ktr
            tips[n, T_MASS] = tip_mass
            rows[n] = k * ntip + q
            owner[n] = k
            n += 1
    return n


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def apply_contact(f, out, owner, n, summary, weight):
    """Add tip forces to their masses; accumulate ``weight`` x contact force into the summary."""
    cfx = summary[S_CFX]
    cfy = summary[S_CFY]
    cfz = summary[S_CFZ]
    for a in range(n):
        k = owner[a]
        f[k, 0] += out[a, 0]
        f[k, 1] += out[a, 1]
        f[k, 2] += out[a, 2]
        cfx += weight * out[a, 0]
        cfy += weight * out[a, 1]
        cfz += weight * out[a, 2]
    summary[S_CFX] = cfx
    summary[S_CFY] = cfy
    summary[S_CFZ] = cfz


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def implicit_contact_damping(f, out, owner, n, alpha, corr, active):
    """Second half kick's tread damping at the end-of-substep velocity (trapezoidal damping).

    The law evaluated its viscous force ``-c_q (d_q . v) d_q`` (columns ``O_DAMP``, ``O_DDIR``)
    with the velocity ``v*`` before the second half kick. With ``C_k = sum_q c_q d_q d_q^T`` over
    the tips of mass ``k`` and ``v_1 = v* + alpha F_k`` (``alpha = h / (2 m)``), the force with
    the damping at ``v_1``, ``F_k = f_k - C_k (v_1 - v*)``, solves ``(I + alpha C_k) F_k = f_k``:
    ``f`` is overwritten with it, so that the kick and the next substep's first half kick
    (first-same-as-last) see the damping at the velocity it acts on. Velocity Verlet with the
    damping at ``v*`` is first order in it and stable only for ``h < (2 / w)(sqrt(1 + z^2) - z)``;
    trapezoidal damping is second order and needs no damping margin.

    The law clips its force (a penalty contact does not pull, a one-sided damper does not push
    back): a tip whose force along ``d_q`` would fall by more than its floor ``O_DFLOOR`` is taken
    out of ``C_k`` and its force along ``d_q`` falls by the floor instead (active set, at most
    ``n_tip`` passes). ``corr`` (3,) receives the change of the total contact force; ``active``
    (n,) is a work array.
    """
    corr[0] = 0.0
    corr[1] = 0.0
    corr[2] = 0.0
    a = 0
    while a < n:
        k = owner[a]
        start = a
        any_damped = False
        while a < n and owner[a] == k:
            active[a] = out[a, O_DAMP] > 0.0
            any_damped = any_damped or active[a]
            a += 1
        if not any_damped:
            continue
        fx = f[k, 0]
        fy = f[k, 1]
        fz = f[k, 2]
        gx = fx
        gy = fy
        gz = fz
        for _ in range(a - start):
            # C over the active tips; the clipped ones lose their floor along d
            c00 = 0.0
            c01 = 0.0
            c02 = 0.0
            c11 = 0.0
            c12 = 0.0
            c22 = 0.0
            rx = fx
            ry = fy
            rz = fz
            for q in range(start, a):
                cq = out[q, O_DAMP]
                if cq > 0.0:
                    dx = out[q, O_DDIR]
                    dy = out[q, O_DDIR + 1]
                    dz = out[q, O_DDIR + 2]
                    if active[q]:
                        c00 += cq * dx * dx
                        c01 += cq * dx * dy
                        c02 += cq * dx * dz
                        c11 += cq * dy * dy
                        c12 += cq * dy * dz
                        c22 += cq * dz * dz
                    else:
                        fl = out[q, O_DFLOOR]
                        rx -= fl * dx
                        ry -= fl * dy
                        rz -= fl * dz
            a00 = 1.0 + alpha * c00
            a01 = alpha * c01
            a02 = alpha * c02
            a11 = 1.0 + alpha * c11
            a12 = alpha * c12
            a22 = 1.0 + alpha * c22
            # symmetric positive definite (I + PSD): adjugate over the determinant (>= 1)
            i00 = a11 * a22 - a12 * a12
            i01 = a02 * a12 - a01 * a22
            i02 = a01 * a12 - a02 * a11
            i11 = a00 * a22 - a02 * a02
            i12 = a01 * a02 - a00 * a12
            i22 = a00 * a11 - a01 * a01
            det = a00 * i00 + a01 * i01 + a02 * i02
            gx = (i00 * rx + i01 * ry + i02 * rz) / det
            gy = (i01 * rx + i11 * ry + i12 * rz) / det
            gz = (i02 * rx + i12 * ry + i22 * rz) / det
            clipped = False
            for q in range(start, a):
                if active[q]:
                    dv = alpha * (out[q, O_DDIR] * gx + out[q, O_DDIR + 1] * gy
                                  + out[q, O_DDIR + 2] * gz)
                    if out[q, O_DAMP] * dv > out[q, O_DFLOOR]:
                        active[q] = False
                        clipped = True
            if not clipped:
                break
        corr[0] += gx - fx
        corr[1] += gy - fy
        corr[2] += gz - fz
        f[k, 0] = gx
        f[k, 1] = gy
        f[k, 2] = gz


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def contact_summary(out, n, summary):
    """Patch quantities of the last evaluation: normal-force sum, centroid, mean normal, area,
    number of tips in contact, deepest penetration and largest normal stress."""
    nsum = 0.0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    area = 0.0
    cnt = 0.0
    pen = 0.0
    pmax = 0.0
    for a in range(n):
        if out[a, O_CONTACT] > 0.0:
            pmax = max(pmax, out[a, O_PRESSURE])
            fn = out[a, O_NORMAL]
            nsum += fn
            cx += fn * out[a, O_POINT]
            cy += fn * out[a, O_POINT + 1]
            cz += fn * out[a, O_POINT + 2]
            gx += fn * out[a, O_GNORMAL]
            gy += fn * out[a, O_GNORMAL + 1]
            gz += fn * out[a, O_GNORMAL + 2]
            if out[a, O_PRESSURE] > 0.0:
                area += fn / out[a, O_PRESSURE]
            cnt += 1.0
            pen = max(pen, -out[a, O_GAP])
    summary[S_NSUM] = nsum
    if nsum > 0.0:
        summary[S_CX] = cx / nsum
        summary[S_CY] = cy / nsum
        summary[S_CZ] = cz / nsum
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        summary[S_NX] = gx / gn
        summary[S_NY] = gy / gn
        summary[S_NZ] = gz / gn
    summary[S_AREA] = area
    summary[S_NTIPS] = cnt
    summary[S_MAXPEN] = pen
    summary[S_PMAX] = pmax


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _pressure_power(nrm, v, pf, n):
    p = 0.0
    for k in range(n):
        p += pf * (nrm[k, 0] * v[k, 0] + nrm[k, 1] * v[k, 1] + nrm[k, 2] * v[k, 2])
    return p


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _evaluate(x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er, wrench,
              tip_off, cand, tips, rows, owner, gq, state, law, lpar, gcode, gpar, terrain, h, out,
              summary, weight):
    """Explicit forces at one instant, contact included; returns the number of active tips."""
    explicit_forces(x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er,
                    LI[I_EXPLICIT] != 0, wrench)
    n = tip_kinematics(x, v, nrm, LI, LF, tip_off, cand, w, tips, rows, owner)
    if n > 0:
        ground_query_points(gcode, gpar, terrain, tips, n, gq)
        for a in range(n):
            for q in range(4):
                tips[a, T_GAP + q] = gq[a, q]
            out[a, O_DAMP] = 0.0          # a law that does not report damping leaves it explicit
        law(tips[:n], rows[:n], state, lpar, gcode, gpar, terrain, h, out[:n])
        apply_contact(f, out, owner, n, summary, weight)
    return n


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def advance(x, v, f, nrm, wrench0, state, cand, prev_cand, LI, LF, tab, cth, sth, ylat, tip_off,
            c0, R0, vc, w, dt, nsub, law_addr, lpar, gcode, gpar, terrain, summary,
            tips, rows, owner, out, gq, latfac, imp):
    """Advance the structure over one MuJoCo step ``dt`` in ``nsub`` substeps.

    The rim moves with constant twist ``(vc, w)`` from pose ``(c0, R0)`` (linear interpolation of
    the pose over the step). ``latfac`` is the lateral-bending factor for the substep ``dt / nsub``
    (:func:`hsstm_mj.tire.structure.lateral_factor`), ``imp`` the work planes of the implicit part
    (:func:`work_planes`, kept by the tire). ``f`` holds the explicit forces at the
    current state on entry (FSAL) and on exit; ``wrench0`` (9,) the matching reaction on the rim
    (force, moment) and the total contact force. The candidate masses of the step are selected
    first (:func:`select_candidates`, ``gq`` an ``(n_tips, 4)`` work array). ``summary`` receives
    the step-averaged spindle wrench and contact force (trapezoidal weights of the Verlet kicks,
    so the rim gets exactly the impulse the masses received), patch data of the last evaluation,
    the pressure work, the number of candidate masses and a blow-up flag (``k + 1`` for the first
    mass ``k`` that left the tire, -1 for a non-finite summary, else 0). Tip-state rows of masses
    that left the candidate set are zeroed (a tip out of contact has no bristle deflection or
    friction memory).
    """
    law = _law_from_address(law_addr)
    ns = LI[I_NS]
    ne = LI[I_NE]
    ntip = LI[I_NTIP]
    N = ns * ne
    h = dt / nsub
    im = 1.0 / LF[F_MASS]
    for q in range(N_SUMMARY):
        summary[q] = 0.0
    summary[S_NCAND] = select_candidates(x, v, LF, gcode, gpar, terrain, dt, cand, gq)
    for k in range(N):
        if prev_cand[k] != 0 and cand[k] == 0:
            for q in range(ntip):
                for s in range(state.shape[1]):
                    state[k * ntip + q, s] = 0.0
        prev_cand[k] = cand[k]
    et = np.empty((ns, 3))
    er = np.empty((ns, 3))
    wrench = np.empty(6)
    dcorr = np.zeros(3)
    dactive = np.empty(tips.shape[0], dtype=np.bool_)
    R = np.empty((3, 3))
    c = np.empty(3)
    for q in range(3):
        c[q] = c0[q]
        for p in range(3):
            R[q, p] = R0[q, p]
    theta = LF[F_THETA]
    beltfac = np.empty((N_BELT_FACTOR, ne))
    belt_factor(LF, ne, h, theta, beltfac)
    Rm = np.empty((3, 3))
    wt = 0.5 / nsub
    for q in range(6):
        summary[S_FX + q] += wt * wrench0[q]
    for q in range(3):
        summary[S_CFX + q] += wt * wrench0[6 + q]
    pf = LF[F_PFORCE]
    pw = 0.5 * h * _pressure_power(nrm, v, pf, N)
    n = 0
    # half kick with the forces at the start of the step (the later substeps' first half kicks
    # are done with the previous substep's second one, below)
    for k in range(N):
        v[k, 0] += 0.5 * h * im * f[k, 0]
        v[k, 1] += 0.5 * h * im * f[k, 1]
        v[k, 2] += 0.5 * h * im * f[k, 2]
    for s in range(nsub):
        # stiff part + drift
        if LI[I_EXPLICIT] != 0:
            for k in range(N):
                x[k, 0] += h * v[k, 0]
                x[k, 1] += h * v[k, 1]
                x[k, 2] += h * v[k, 2]
        else:
            # (c, R) is the rim pose at the start of the substep
            implicit_stiff(x, v, h, theta, LI, LF, cth, sth, ylat, c, R, vc, w, latfac, beltfac,
                           imp, Rm, et, er)
        # rim pose at the end of the substep
        tau = (s + 1) * h
        rotate_rim(R0, w, tau, R)
        for q in range(3):
            c[q] = c0[q] + vc[q] * tau
        wlast = 0.5 / nsub if s == nsub - 1 else 1.0 / nsub
        n = _evaluate(x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er,
                      wrench, tip_off, cand, tips, rows, owner, gq, state, law, lpar, gcode, gpar,
                      terrain, h, out, summary, wlast)
        for q in range(6):
            summary[S_FX + q] += wlast * wrench[q]
        if n > 0:
            implicit_contact_damping(f, out, owner, n, 0.5 * h * im, dcorr, dactive)
            for q in range(3):
                summary[S_CFX + q] += wlast * dcorr[q]
        # second half kick, the pressure's power at the end of the substep (as _pressure_power)
        # and, but after the last substep, the next substep's first half kick with the same
        # forces (first-same-as-last)
        again = s < nsub - 1
        pp = 0.0
        for k in range(N):
            vx = v[k, 0] + 0.5 * h * im * f[k, 0]
            vy = v[k, 1] + 0.5 * h * im * f[k, 1]
            vz = v[k, 2] + 0.5 * h * im * f[k, 2]
            pp += pf * (nrm[k, 0] * vx + nrm[k, 1] * vy + nrm[k, 2] * vz)
            if again:
                vx += 0.5 * h * im * f[k, 0]
                vy += 0.5 * h * im * f[k, 1]
                vz += 0.5 * h * im * f[k, 2]
            v[k, 0] = vx
            v[k, 1] = vy
            v[k, 2] = vz
        pw += (h if again else 0.5 * h) * pp
    for q in range(6):
        wrench0[q] = wrench[q]
    for q in range(3):
        wrench0[6 + q] = dcorr[q] if n > 0 else 0.0
    for a in range(n):
        for q in range(3):
            wrench0[6 + q] += out[a, q]
    contact_summary(out, n, summary)
    summary[S_PWORK] = pw
    summary[S_NSUB] = nsub
    bad = 0.0
    lim2 = (4.0 * LF[F_RB]) ** 2
    cN = c0[0] + vc[0] * dt
    cY = c0[1] + vc[1] * dt
    cZ = c0[2] + vc[2] * dt
    for k in range(N):
        d2 = (x[k, 0] - cN) ** 2 + (x[k, 1] - cY) ** 2 + (x[k, 2] - cZ) ** 2
        if not (d2 < lim2) or not (abs(v[k, 0]) + abs(v[k, 1]) + abs(v[k, 2]) < 1e4):
            bad = k + 1.0
            break
    if bad == 0.0:
        for q in range(N_SUMMARY):
            if not math.isfinite(summary[q]):
                bad = -1.0
    summary[S_BLOWUP] = bad


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def evaluate_once(x, v, f, nrm, wrench, state, cand, LI, LF, tab, cth, sth, ylat, tip_off,
                  c, R, vc, w, law_addr, lpar, gcode, gpar, terrain, summary, tips, rows, owner,
                  out, h, imp):
    """Explicit + contact forces at one instant (no time advance when ``h`` = 0); fills ``f``.
    ``imp``: the work planes (:func:`work_planes`)."""
    law = _law_from_address(law_addr)
    ns = LI[I_NS]
    et = np.empty((ns, 3))
    er = np.empty((ns, 3))
    for q in range(N_SUMMARY):
        summary[q] = 0.0
    gq = np.empty((tips.shape[0], 4))
    n = _evaluate(x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er,
                  wrench, tip_off, cand, tips, rows, owner, gq, state, law, lpar, gcode, gpar,
                  terrain, h, out, summary, 1.0)
    contact_summary(out, n, summary)
    return n


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def total_structural_forces(x, v, f, nrm, LI, LF, tab, cth, sth, ylat, c, R, vc, w, wrench):
    """Every structural force (explicit part + circumferential springs), no contact.

    This is the force kernel checked against :func:`hsstm_mj.tire.structure_reference.forces`;
    returns the elastic energy of all elements.
    """
    ns = LI[I_NS]
    et = np.empty((ns, 3))
    er = np.empty((ns, 3))
    return explicit_forces(x, v, f, nrm, work_planes(LI, ylat), LI, LF, tab, cth, sth, ylat, c,
                           R, vc, w, et, er, True, wrench)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def force_jacobian(x0, state0, cand, LI, LF, tab, cth, sth, ylat, tip_off, c, R, law_addr, lpar,
                   gcode, gpar, terrain, tips, rows, owner, out, eps, K, C):
    """``K = -dF/dx`` and ``C = -dF/dv`` at ``(x0, v = 0)`` by central differences (modal analysis).

    ``F`` is the full force on the masses (``LI`` should select the full circumferential springs)
    including the contact law evaluated with ``dt = 0`` on a copy of ``state0`` (state frozen).
    """
    law = _law_from_address(law_addr)
    N = x0.shape[0]
    ns = LI[I_NS]
    et = np.empty((ns, 3))
    er = np.empty((ns, 3))
    f1 = np.empty((N, 3))
    f2 = np.empty((N, 3))
    nrm = np.empty((N, 3))
    imp = work_planes(LI, ylat)
    gq = np.empty((tips.shape[0], 4))
    wr = np.empty(6)
    summary = np.zeros(N_SUMMARY)
    z = np.zeros(3)
    x = x0.copy()
    v = np.zeros((N, 3))
    st = state0.copy()
    for q in range(3 * N):
        k = q // 3
        d = q - 3 * k
        for which in range(2):
            arr = x if which == 0 else v
            base = arr[k, d]
            arr[k, d] = base + eps
            st[:, :] = state0
            _evaluate(x, v, f1, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, z, z, et, er, wr,
                      tip_off, cand, tips, rows, owner, gq, st, law, lpar, gcode, gpar, terrain,
                      0.0, out, summary, 0.0)
            arr[k, d] = base - eps
            st[:, :] = state0
            _evaluate(x, v, f2, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, z, z, et, er, wr,
                      tip_off, cand, tips, rows, owner, gq, st, law, lpar, gcode, gpar, terrain,
                      0.0, out, summary, 0.0)
            arr[k, d] = base
            M = K if which == 0 else C
            for p in range(N):
                for e in range(3):
                    M[3 * p + e, q] = -(f1[p, e] - f2[p, e]) / (2.0 * eps)
