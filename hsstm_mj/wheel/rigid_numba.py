"""Numba kernel: a rigid cylindrical wheel on the deformable terrain grid (SPEC sections 1, 2, 4).

Node-based contact (the grid is the slave surface): for every grid node under the wheel the
vertical ray through the node meets the cylinder's lower surface at ``z_w``; the node is loaded with
the multi-pass pressure law at sinkage ``z0 - z_w`` (SPEC (157)/(158),
:func:`hsstm_mj.terrain.grid_numba.node_response`). The pressure acts as the normal stress ``sigma`` on
the wheel surface, along the inward radius ``n_r``, over the surface area ``s^2 / cos(theta)`` that
projects onto the node's cell (``cos(theta) = n_r . up``), which reproduces Wong-Reece's
``sigma(theta) b R dtheta`` integrals as the grid is refined.

The shear displacement ``j`` belongs to the wheel, not to the soil nodes (SPEC (163)-(164): the time
integral of the slip velocity of a point of the TIRE since that point entered contact): it is kept
in rim-fixed bins (circumferential angle ``psi`` in the wheel's own rotating frame x lateral
position along the axis; :func:`rim_bin_counts`), as a circumferential component (along the rim's
direction of rotation ``t = axis x u``, ``u`` the outward radius) and a lateral one (along the
axis). Each step every loaded node finds the bin of the rim point over it; the first node of a step
that meets a bin adds ``(v . t, v . axis) dt`` (``v`` the slip velocity of the wheel surface point
relative to the soil) times the steps since the bin's stamp: a bin missed for a few steps between
nodes while in contact catches up, a bin not met for a quarter revolution of the rim (or any bin
when the wheel had no contact at the previous step) left contact and restarts. A bin holds the ``j``
of its centre: where the rotation sweeps the rim through the contact (``|v_t| <= R |omega_s|``; not
for a wheel pressed in, sliding or locked) a node adds the steady gradient along the rim, ``v_t
(psi_c - psi) / omega_s`` (its rim point entered that much earlier), and a bin entering contact is
anchored at the frontmost of its nodes from that node's geometric entry (the rim crossing the node's
initial surface, at most two grid spacings of rim before); both time offsets are bounded by the
duration of the wheel's contact. At steady state a bin's circumferential ``j`` is then ``int (R
omega - V cos theta) dt`` from its entry, i.e. eq. (18) ``R[(theta_1 - theta) - (1 - i)(sin theta_1
- sin theta)]``, and a wheel spinning in place has ``R (theta_1 - theta)``. (Integrating on the soil
nodes instead, Eulerian, gives about ``j_18 / (1 - i)`` -- a node stays under the patch for ``L /
V``, a rim point for ``L / (R omega)`` -- and never settles at ``V = 0``.) The terrain's node shear
arrays are not used by the rigid wheel. The shear stress ``tau(|j|)`` (Janosi-Hanamoto / muskeg /
snow with Mohr-Coulomb strength) opposes ``j``. Soil damping ``C_ng v_n`` (SPEC (160)) acts along
the ground normal while the surface penetrates. Bulldozing (SPEC (11), (25)-(26)) acts on the wheel
front against its horizontal motion.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.mathfns_numba import atan2_inline
from hsstm_mj.soil import laws_numba as soil_laws
from hsstm_mj.soil.layout import I_AU, I_C, I_DAMPING, I_K0, I_K_SHEAR, I_KC, I_KPHI, I_MU_CAP, \
    I_N, I_NORMAL_LAW, I_PHI, I_SHEAR_LAW, NORMAL_BEKKER, SHEAR_JANOSI
from hsstm_mj.terrain.grid_numba import G_NX, G_NY, G_SPACING, G_TILE, G_X0, G_Y0, node_response, \
    release_node

# output vector layout
O_FX, O_FY, O_FZ, O_MX, O_MY, O_MZ = range(6)          # force on the wheel / moment about centre
O_CX, O_CY, O_CZ = 6, 7, 8                              # pressure-weighted contact centre
O_AREA = 9                                              # loaded (projected) area [m^2]
O_SINKAGE = 10                                          # max sinkage below the initial surface [m]
O_WIDTH, O_LENGTH = 11, 12                              # patch extent across / along the heading
O_NCONTACT = 13
O_BULLDOZE = 14                                         # bulldozing force magnitude [N]
O_NORMAL_FZ = 15                                        # vertical force of normal stress alone [N]
O_THETA1, O_THETA2 = 16, 17                             # entry / exit contact angles [rad]
N_OUT = 18

# stress-distribution options (``wr`` vector)
W_MODE, W_THETA1, W_THETA2, W_C1, W_C2 = range(5)
N_WR = 5
STRESS_LOCAL = 0        # normal stress = the node's pressure-sinkage response (default)
STRESS_WONG_REECE = 1   # Wong-Reece: peak at theta_m = (c1 + c2 i) theta_1, rear mirrored

#: LLVM fast-math flags of :func:`_shear_and_wrench` (not of the IEEE :func:`rigid_wheel_step`):
#: reassociation, contraction (FMA), reciprocals, no signed zeros, approximate functions; NOT
#: nnan / ninf, so the NaN / blow-up checks keep working. 'reassoc' vectorises the wrench sums
#: (16 ns per node); the structure kernels dropped it because their JIT-compiled and cached code
#: reassociated differently: tests/tire/test_cache_determinism.py checks this kernel too
FASTMATH = {"reassoc", "contract", "arcp", "nsz", "afn"}
#: rim-fixed shear bins: circumferential arc and lateral width in grid spacings; the footprint of a
#: bin in contact (2 s cos(theta) x 2 s) holds a grid node in any heading up to theta = 45 deg, so a
#: bin is met from its entry on (smaller bins slide over the nodes unseen at low slip)
BIN_ARC_PER_SPACING = 2.0
BIN_LAT_PER_SPACING = 2.0
#: a bin not met by a loaded node while the rim turned this far [rad] left contact
BIN_GAP_RAD = 0.5 * math.pi

# work arrays of the node passes: per window node (K_OFF .. K_LJ, R_DZ .. R_ZN) and per loaded
# node (K_LOADED = its window index, K_IB, K_LB, R_A ..)
K_OFF, K_I, K_J, K_SLOT, K_LI, K_LJ, K_LOADED, K_IB, K_LB = range(9)
N_IW = 9
(R_DZ, R_LAT, R_ZN, R_A, R_B, R_DZL, R_LATL, R_P, R_FLAG, R_DEPTH, R_NRX, R_NRY, R_NRZ, R_VZ, R_VC,
 R_VL, R_LEAD, R_SWEPT, R_JC, R_JL, R_JM, R_TAU, R_SIGMA) = range(23)
N_FW = 23
#: return code: the work arrays hold fewer nodes than the search window (nothing was changed)
WORK_TOO_SMALL = -4

# contact field buffer columns
F_X, F_Y, F_Z, F_P, F_TAU, F_THETA, F_SINK, F_AREA, F_JX, F_JY = range(10)
N_FIELD = 10


# 1 - exp(-x): Cody-Waite reduction x = k ln 2 - r, exact powers 2^-k, Taylor series of expm1(r)
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.4426950408889634
_ONE_M_EXP_CAP = 40.0   # 1 - exp(-40) rounds to 1
_POW2_NEG = np.array([2.0 ** -k for k in range(64)])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _one_minus_exp(x):
    """``1 - exp(-x)`` for ``x >= 0`` without a libm call: ``x = k ln 2 - r`` (Cody-Waite, ``|r| <=
    ln(2) / 2``), ``expm1(r)`` by its Taylor series to ``r^13`` (truncation below 1e-17 relative)
    and ``1 - exp(-x) = (1 - 2^-k) - 2^-k expm1(r)`` (both terms exact but the last rounding);
    within 1 ulp of ``-math.expm1(-x)`` (measured on 8e6 arguments in [0, 50], 1e-12 to 1 included;
    the reduction's two constants survive the fast-math flags, checked in the compiled IR)."""
    xc = min(x, _ONE_M_EXP_CAP)
    k = int(xc * _INV_LN2 + 0.5)
    r = (k * _LN2_HI - xc) + k * _LN2_LO
    em1 = r * (1.0 + r * (1.0 / 2 + r * (1.0 / 6 + r * (1.0 / 24 + r * (1.0 / 120 + r * (
        1.0 / 720 + r * (1.0 / 5040 + r * (1.0 / 40320 + r * (1.0 / 362880 + r * (
            1.0 / 3628800 + r * (1.0 / 39916800 + r * (1.0 / 479001600 + r * (
                1.0 / 6227020800)))))))))))))
    sc = _POW2_NEG[k]
    return (1.0 - sc) - sc * em1


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, error_model="numpy", inline="always")
def _memo_pow(memo, mi, mj, z, n):
    """``z ** n`` through the wheel's power cache (a pure memo keyed by the value of ``z``)."""
    if memo[mi, mj, 0] == z:
        return memo[mi, mj, 1]
    zn = z ** n
    memo[mi, mj, 0] = z
    memo[mi, mj, 1] = zn
    return zn


def rim_bin_counts(radius_m: float, width_m: float, spacing_m: float) -> tuple[int, int]:
    """Number of rim-fixed shear bins (around the circumference, across the width) of a wheel on a
    grid of ``spacing_m`` (:data:`BIN_ARC_PER_SPACING`, :data:`BIN_LAT_PER_SPACING`)."""
    n_psi = max(16, math.ceil(2.0 * math.pi * radius_m / (BIN_ARC_PER_SPACING * spacing_m)))
    n_lat = max(1, math.ceil(width_m / (BIN_LAT_PER_SPACING * spacing_m)))
    return n_psi, n_lat


@njit(cache=True, error_model="numpy", inline="always")
def _entry_time(swept, nrx, nry, nrz, tb0, tb1, tb2, plane, depth, inv_r_plane, beta_cap, om_s,
                dt, t_contact):
    """How long ago the rim point over a node entered contact [s]: when the rotation sweeps the rim
    through the contact, the time the rim turned from where it crossed the node's initial surface
    (``depth`` above the wheel surface there; capped at ``beta_cap`` of rim) to the node, bounded by
    ``[dt, t_contact]``; else one step."""
    if not swept:
        return dt
    cos_b = nrz / plane
    beta = math.atan2(nrx * tb0 + nry * tb1 + nrz * tb2, cos_b)
    cos_e = max(cos_b - depth * inv_r_plane, -1.0)
    t = min(max(math.acos(cos_e) - beta, 0.0), beta_cap) / abs(om_s)
    return min(max(t, dt), t_contact)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _shear_and_wrench(n_l, iw, fw, rim_j, rim_stamp, rim_clock, n_prev, centre, axis, xaxis, vel,
                      omega, hx, hy, radius, width, s, x0, y0, dt, soil, wr, b, r_eq, d_h,
                      record_field, field, out):
    """Shear displacement, shear law, damping and the wrench of the ``n_l`` loaded nodes that
    :func:`rigid_wheel_step` listed in its work arrays (it documents the arguments; ``hx, hy``:
    the heading, ``s, x0, y0``: the grid spacing and origin); writes the force, moment, normal
    force, pressure-weighted centre and loaded area into ``out`` and, with ``record_field``, the
    contact field.

    Contiguous per-node rows and branch-light loops; those without libm calls vectorise (the radial
    normal / surface velocity / shear bin pass, the shear law, the wrench sums), with LLVM fast-math
    (:data:`FASTMATH`: sums in another order, FMA, reciprocals; round-off level against the IEEE
    kernel, about 1e-14 relative in the forces): the normal law stays in :func:`rigid_wheel_step`,
    compiled without it, so the pressures are those of the scalar law bit for bit.
    """
    cx, cy, cz = centre[0], centre[1], centre[2]
    ax, ay, az = axis[0], axis[1], axis[2]
    om0, om1, om2 = omega[0], omega[1], omega[2]
    v0, v1, v2 = vel[0], vel[1], vel[2]
    inv_r = 1.0 / radius
    half_width = 0.5 * width
    cell = s * s
    clock = rim_clock[0]
    t_contact = (clock - rim_clock[1] + 1) * dt   # duration of the wheel's current contact [s]
    # the wheel's rotating frame (x, axis, z = x cross axis) for the rim angle of the shear bins
    ex0, ex1, ex2 = xaxis[0], xaxis[1], xaxis[2]
    ez0, ez1, ez2 = _cross(ex0, ex1, ex2, ax, ay, az)
    n_psi = rim_j.shape[0]
    n_lat = rim_j.shape[1]
    psi_scale = n_psi / (2.0 * math.pi)
    bin_rad = 2.0 * math.pi / n_psi
    lat_scale = n_lat / width
    om_s = omega[0] * ax + omega[1] * ay + omega[2] * az
    spin_step = abs(om_s) * dt
    r_om2 = (radius * om_s) ** 2
    # downward direction in the wheel plane and the rim's direction of motion there (for the entry
    # of a rim point: angle beta from it, positive on the side the rim points come from)
    plane = math.sqrt(max(1.0 - az * az, 1e-12))
    db0, db1, db2 = az * ax / plane, az * ay / plane, (az * az - 1.0) / plane
    tb0, tb1, tb2 = _cross(ax, ay, az, db0, db1, db2)
    if om_s < 0.0:
        tb0, tb1, tb2 = -tb0, -tb1, -tb2
    inv_r_plane = 1.0 / (radius * plane)
    beta_cap = 2.0 * s / radius
    # soil constants of the inlined shear law
    janosi = int(soil[I_SHEAR_LAW]) == SHEAR_JANOSI
    c_coh = soil[I_C]
    tan_phi = math.tan(soil[I_PHI])
    mu_cap = soil[I_MU_CAP]
    k_shear = soil[I_K_SHEAR]
    # Wong-Reece redistribution: slip from the wheel kinematics, angles from the previous step
    wr_on = int(wr[W_MODE]) == STRESS_WONG_REECE and wr[W_THETA1] > wr[W_THETA2] + 1e-6
    th1 = wr[W_THETA1]
    th2 = wr[W_THETA2]
    thm = 0.0
    cos_1 = np.cos(th1)
    if wr_on:
        v_h = vel[0] * hx + vel[1] * hy
        r_om = radius * (omega[0] * ax + omega[1] * ay + omega[2] * az)
        slip = (r_om - v_h) / max(abs(r_om), abs(v_h), 0.05)
        ratio = min(max(wr[W_C1] + wr[W_C2] * slip, 0.0), 0.95)
        thm = max(ratio * th1, th2 + 1e-6)
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    ccx = ccy = ccz = 0.0
    wsum = 0.0
    fz_normal = 0.0
    # the loaded nodes' rows (contiguous: the loops below are branch-light, and the ones
    # without libm calls vectorise)
    row_a, row_b, row_dz, row_lat = fw[R_A], fw[R_B], fw[R_DZL], fw[R_LATL]
    row_p, row_flag, row_depth = fw[R_P], fw[R_FLAG], fw[R_DEPTH]
    row_nx, row_ny, row_nz, row_vz = fw[R_NRX], fw[R_NRY], fw[R_NRZ], fw[R_VZ]
    row_vc, row_vl, row_lead, row_swept = fw[R_VC], fw[R_VL], fw[R_LEAD], fw[R_SWEPT]
    row_jc, row_jl, row_jm, row_tau = fw[R_JC], fw[R_JL], fw[R_JM], fw[R_TAU]
    row_ib, row_lb = iw[K_IB], iw[K_LB]
    # pass 4: radial normal, velocity of the wheel surface point, its rim point's shear bin
    # and the sub-bin lead (see the module docstring); branch-free
    # Only where the rotation sweeps the rim through the contact (|v| <= 2 R |omega_s|, and
    # the rim turned a bin during the contact) do the nodes carry the sub-bin terms; else
    # (pressed in, at rest, sliding, locked) the rim points did not enter in rotation order.
    rotating = abs(om_s) * t_contact >= bin_rad
    inv_om_s = 1.0 / om_s if om_s != 0.0 else 0.0
    for q in range(n_l):
        a = row_a[q]
        bb = row_b[q]
        dz = row_dz[q]
        # inward radial unit vector (surface -> axis), perpendicular to the axis; |r| is the
        # radius (the point lies on the cylinder): normalised by it
        ra = a * ax + bb * ay + dz * az
        nrx = (ra * ax - a) * inv_r
        nry = (ra * ay - bb) * inv_r
        nrz = (ra * az - dz) * inv_r
        # velocity of the wheel surface point (relative to the soil at rest)
        wx, wy, wz = _cross(om0, om1, om2, a, bb, dz)
        vx, vy, vz = v0 + wx, v1 + wy, v2 + wz
        # the rim point's shear bin: angle psi in the wheel frame (outward radius -n_r),
        # lateral position along the axis
        psi = atan2_inline(-(nrx * ez0 + nry * ez1 + nrz * ez2), -(nrx * ex0 + nry * ex1 + nrz * ex2))
        ib = int((psi + math.pi) * psi_scale)
        wrap = ib >= n_psi   # psi = pi exactly
        ib = ib - n_psi if wrap else ib
        psi = psi - 2.0 * math.pi if wrap else psi
        lb = int((row_lat[q] + half_width) * lat_scale)
        lb = min(max(lb, 0), n_lat - 1)
        # rim tangent along the rotation, t = axis x (-n_r), and the slip velocity along it
        # and along the axis
        t0, t1, t2 = _cross(ax, ay, az, -nrx, -nry, -nrz)
        # the bin keeps j of its centre; the node's rim point entered contact earlier by
        # (psi_centre - psi) / omega_s (psi decreases along the contact for omega_s > 0):
        # j_node = j_centre + v_t (psi_centre - psi) / omega_s, the steady-state gradient
        # along the rim, bounded by the contact's duration
        dpsi = (ib + 0.5) / psi_scale - math.pi - psi
        swept = rotating and vx * vx + vy * vy + vz * vz <= 4.0 * r_om2
        lead = min(max(dpsi * inv_om_s, -t_contact), t_contact)
        row_nx[q] = nrx
        row_ny[q] = nry
        row_nz[q] = nrz
        row_vz[q] = vz
        row_vc[q] = vx * t0 + vy * t1 + vz * t2
        row_vl[q] = vx * ax + vy * ay + vz * az
        row_lead[q] = lead if swept else 0.0
        row_swept[q] = 1.0 if swept else 0.0
        row_ib[q] = ib
        row_lb[q] = lb
    # pass 5: the rim bins' shear displacement, in node order (the frontmost node of a bin
    # entering contact anchors it)
    for q in range(n_l):
        ib = row_ib[q]
        lb = row_lb[q]
        vc = row_vc[q]
        vl = row_vl[q]
        lead = row_lead[q]
        stamp = rim_stamp[ib, lb]
        if stamp == clock:   # met by an earlier node of this step
            if lead < rim_j[ib, lb, 2]:
                # the bin entered this step and this node is further in front than the one
                # that anchored it: anchor it here (the earlier nodes keep this step's value)
                in_contact = _entry_time(row_swept[q] > 0.0, row_nx[q], row_ny[q], row_nz[q],
                                         tb0, tb1, tb2, plane, row_depth[q], inv_r_plane,
                                         beta_cap, om_s, dt, t_contact)
                rim_j[ib, lb, 0] = vc * (in_contact - lead)
                rim_j[ib, lb, 1] = vl * (in_contact - lead)
                rim_j[ib, lb, 2] = lead
            jc = rim_j[ib, lb, 0]
            jl = rim_j[ib, lb, 1]
        else:
            gap = clock - stamp
            if stamp >= 0 and n_prev > 0 and (gap == 1 or gap * spin_step <= BIN_GAP_RAD):
                jc = rim_j[ib, lb, 0] + vc * dt * gap
                jl = rim_j[ib, lb, 1] + vl * dt * gap
                rim_j[ib, lb, 2] = -np.inf
            else:
                # the bin (re-)enters contact: this node's rim point entered it when it
                # crossed the node's initial surface, (beta_e - beta) / |omega_s| ago (capped
                # at two grid spacings of rim: on a rut the surface is below z0)
                in_contact = _entry_time(row_swept[q] > 0.0, row_nx[q], row_ny[q], row_nz[q],
                                         tb0, tb1, tb2, plane, row_depth[q], inv_r_plane,
                                         beta_cap, om_s, dt, t_contact)
                jc = vc * (in_contact - lead)
                jl = vl * (in_contact - lead)
                rim_j[ib, lb, 2] = lead
            rim_j[ib, lb, 0] = jc
            rim_j[ib, lb, 1] = jl
            rim_stamp[ib, lb] = clock
        row_jc[q] = jc + vc * lead
        row_jl[q] = jl + vl * lead
    # normal stress: the node's pressure, or Wong-Reece's redistribution
    row_sigma = row_p
    if wr_on:
        row_sigma = fw[R_SIGMA]
        for q in range(n_l):
            nrx = row_nx[q]
            nry = row_ny[q]
            nrz = row_nz[q]
            sigma = row_p[q]
            theta = np.arctan2(-(nrx * hx + nry * hy), nrz)
            if theta < thm:
                th_star = th1 - (theta - th2) / (thm - th2) * (th1 - thm)
                z_star = radius * (np.cos(th_star) - cos_1)
                sigma = soil_laws.virgin_pressure(soil, z_star, b, r_eq, d_h, row_flag[q])[0]
            row_sigma[q] = sigma
    # pass 6: shear stress of |j| (Janosi-Hanamoto inlined, soil_laws.shear_stress otherwise)
    if janosi:
        # SPEC (14)/(17)/(27)
        inv_k_shear = 1.0 / k_shear
        for q in range(n_l):
            jc = row_jc[q]
            jl = row_jl[q]
            jm = math.sqrt(jc * jc + jl * jl)
            pe = max(row_sigma[q], 0.0)
            t_max = c_coh + pe * tan_phi
            if mu_cap > 0.0:
                t_max = min(t_max, mu_cap * pe)
            row_jm[q] = jm
            row_tau[q] = t_max * _one_minus_exp(jm * inv_k_shear)
    else:
        for q in range(n_l):
            jc = row_jc[q]
            jl = row_jl[q]
            jm = math.sqrt(jc * jc + jl * jl)
            row_jm[q] = jm
            row_tau[q] = soil_laws.shear_stress(soil, row_sigma[q], jm, row_flag[q])
    # pass 7: damping and the wrench (sums only: the loop vectorises)
    c_damp = soil[I_DAMPING]
    for q in range(n_l):
        a = row_a[q]
        bb = row_b[q]
        dz = row_dz[q]
        nrx = row_nx[q]
        nry = row_ny[q]
        nrz = row_nz[q]
        jc = row_jc[q]
        jl = row_jl[q]
        jm = row_jm[q]
        p = row_p[q]
        # j as a world vector: jc along the rim tangent t = axis x (-n_r), jl along the axis
        t0, t1, t2 = _cross(ax, ay, az, -nrx, -nry, -nrz)
        jtx, jty, jtz = jc * t0 + jl * ax, jc * t1 + jl * ay, jc * t2 + jl * az
        # surface area over the node's cell s^2 / cos(theta); the shear force along -j / |j|
        # (one division for both)
        cos_t = max(nrz, 0.05)
        has_j = jm > 1e-12
        w = cell / (cos_t * jm if has_j else cos_t)
        d_area = w * jm if has_j else w
        ft_j = row_tau[q] * w if has_j else 0.0
        vz = row_vz[q]
        damp = c_damp * -vz if -vz > 0.0 else 0.0  # soil_laws.damping_stress, SPEC (160)
        f_n = row_sigma[q] * d_area
        fnx = f_n * nrx - ft_j * jtx
        fny = f_n * nry - ft_j * jty
        fnz = f_n * nrz - ft_j * jtz + damp * cell
        fx += fnx
        fy += fny
        fz += fnz
        tx, ty, tz = _cross(a, bb, dz, fnx, fny, fnz)
        mx += tx
        my += ty
        mz += tz
        fz_normal += f_n * nrz
        ccx += p * a
        ccy += p * bb
        ccz += p * dz
        wsum += p
    area = n_l * cell
    if record_field:
        for q in range(n_l):
            k = iw[K_LOADED, q]
            nrx = row_nx[q]
            nry = row_ny[q]
            nrz = row_nz[q]
            t0, t1, t2 = _cross(ax, ay, az, -nrx, -nry, -nrz)
            jc = row_jc[q]
            jl = row_jl[q]
            field[q, F_X] = x0 + iw[K_I, k] * s
            field[q, F_Y] = y0 + iw[K_J, k] * s
            field[q, F_Z] = cz + row_dz[q]
            field[q, F_P] = row_sigma[q]
            field[q, F_TAU] = row_tau[q]
            # contact angle from the downward vertical, positive towards the heading (front)
            field[q, F_THETA] = np.arctan2(-(nrx * hx + nry * hy), nrz)
            field[q, F_SINK] = row_depth[q]
            field[q, F_AREA] = cell
            field[q, F_JX] = jc * t0 + jl * ax
            field[q, F_JY] = jc * t1 + jl * ay
    out[O_FX], out[O_FY], out[O_FZ] = fx, fy, fz
    out[O_MX], out[O_MY], out[O_MZ] = mx, my, mz
    if wsum > 0.0:
        out[O_CX], out[O_CY], out[O_CZ] = cx + ccx / wsum, cy + ccy / wsum, cz + ccz / wsum
    else:
        out[O_CX], out[O_CY], out[O_CZ] = cx, cy, cz - radius
    out[O_AREA] = area
    out[O_NORMAL_FZ] = fz_normal


@njit(cache=True, error_model="numpy")
def rigid_wheel_step(arr, soil, centre, axis, xaxis, vel, omega, radius, width, b, r_eq, d_h,
                     z_top, dt, bulldozing, wr, prev_nodes, n_prev, new_nodes, record_field, field,
                     out, memo, iw, fw, rim_j, rim_stamp, rim_clock):
    """Load the grid with the wheel, commit the soil state, and return the wheel wrench.

    Parameters
    ----------
    arr : TerrainArrays
    soil : packed soil vector
    centre, axis, xaxis, vel, omega : wheel centre [m], unit spin axis (the body's y axis), the
        body's x axis (fixes the rim angle ``psi``), centre velocity [m/s], angular velocity
        [rad/s] (all world frame)
    radius, width : wheel radius and width [m]
    b, r_eq, d_h : contact-patch geometry for the pressure law [m]
    z_top : highest initial terrain height near the wheel [m] (bounds the search)
    dt : time step [s] (shear displacement integration)
    bulldozing : include the bulldozing resistance
    wr : float64 (N_WR,) stress-distribution option: ``W_MODE`` = :data:`STRESS_LOCAL`, or
        :data:`STRESS_WONG_REECE` with the previous step's entry / exit angles and ``(c1, c2)``:
        behind ``theta_m = (c1 + c2 i) theta_1`` the normal stress is the front stress at the mirrored
        angle ``theta_1 - (theta - theta_2)/(theta_m - theta_2) (theta_1 - theta_m)`` (Wong and
        Reece 1967; the node's own history is still what the soil keeps)
    prev_nodes, n_prev : node list (slot, li, lj) in contact at the previous step
    new_nodes : output buffer for this step's contact nodes (int64 (n_max, 3))
    record_field : fill ``field`` (costs about a fifth of the step; only when it will be read)
    field : float64 (n_max, N_FIELD) buffer for the contact field
    out : float64 (N_OUT,) output
    memo : float64 (M, M, 2), M a power of two: cache of ``z_u ** n`` for the Bekker law, indexed
        by the node's grid index modulo M (``[..., 0]``: the ``z_u`` a value was computed for,
        ``[..., 1]``: ``z_u ** n``). A pure memo: an entry is used only when its key equals the
        node's ``z_u``, so the pressures are those of
        :func:`hsstm_mj.soil.laws_numba.normal_pressure` bit for bit; fill ``[..., 0]`` with NaN
        whenever the soil exponent changes.
    iw, fw : int64 (N_IW, cap) and float64 (N_FW, cap) work arrays, ``cap`` >= the nodes of the
        search window (else the call returns -4 with the size needed in ``out[O_NCONTACT]``
        before touching any state)
    rim_j, rim_stamp, rim_clock : the wheel's shear bins (see the module docstring): float64
        ``(n_psi, n_lat, 3)`` circumferential / lateral ``j`` [m] of the bin centre and, in the
        step the bin entered contact, the lead of its anchoring node [s] (``-inf`` after that;
        the frontmost node of that step anchors it), int64 ``(n_psi, n_lat)`` step of
        the last update (negative: never), int64 ``(2,)`` the step counter (advanced by one per
        call) and the step the wheel's current contact began;
        ``n_psi`` bins of ``2 pi / n_psi`` around the rim from ``psi = -pi``, ``n_lat`` of
        ``width / n_lat`` across it (:func:`rim_bin_counts`)

    Returns
    -------
    n_new : number of nodes in contact (listed in ``new_nodes`` / ``field``); -1 if the buffer was
        too small, -2 if the search met an unallocated tile, -3 if the wrench is not finite, -4 if
        the work arrays are too small

    Notes
    -----
    The node loops are written for speed (about 100 ns per loaded node on the reference machine,
    see docs/performance.md). This function (IEEE arithmetic) runs three passes over the search
    window: geometry; ``z^n`` of the nodes on the virgin curve (the libm call in a loop with few
    live values); the Bekker multi-pass law (SPEC (12)/(157)/(158)) inlined with per-step constants
    (other laws go through :func:`~hsstm_mj.terrain.grid_numba.node_response`), the node state, the
    loaded nodes' rows and the patch extremes (the entry / exit angles from the two extreme nodes,
    tracked cross-multiplied -- or, for a horizontal axis, the extremes along the heading -- instead
    of an ``atan2`` per node); tile-local flat indexing without
    divisions. The pressures are those of :func:`hsstm_mj.soil.laws_numba.normal_pressure` bit for
    bit. The shear bins, the shear law and the wrench follow in :func:`_shear_and_wrench`
    (fast-math, vectorised passes over contiguous rows; round-off level against IEEE).
    :func:`hsstm_mj.rigs.single_wheel_numba.rig_steps` compiles this kernel into its own cache
    entry; numba does not track callees, so the package keeps its cache in a directory named by
    its sources (:func:`hsstm_mj.numba_cache_dir`).
    """
    for k in range(N_OUT):
        out[k] = 0.0
    g = arr.geom
    s = g[G_SPACING]
    tile = int(g[G_TILE])
    nx = int(g[G_NX])
    ny = int(g[G_NY])
    n_cells = arr.z0.size
    z0f = arr.z0.reshape(n_cells)
    hf = arr.h.reshape(n_cells)
    zuf = arr.zu.reshape(n_cells)
    puf = arr.pu.reshape(n_cells)
    flagf = arr.flag.reshape(n_cells)
    pf = arr.p.reshape(n_cells)
    directory = arr.directory
    cx, cy, cz = centre[0], centre[1], centre[2]
    ax, ay, az = axis[0], axis[1], axis[2]
    # soil constants of the inlined normal law
    bekker = int(soil[I_NORMAL_LAW]) == NORMAL_BEKKER
    n_exp = soil[I_N]
    kb = soil[I_KC] / max(b, soil_laws.GEOM_MIN) + soil[I_KPHI]
    k0 = soil[I_K0]
    a_u = soil[I_AU]
    mmask = memo.shape[0] - 1
    # heading (x_C for level ground) and the search window
    hx, hy, hz = _cross(ax, ay, az, 0.0, 0.0, 1.0)
    hn = np.sqrt(hx * hx + hy * hy + hz * hz)
    hx /= hn
    hy /= hn
    depth = z_top - (cz - radius)
    # contact angle theta = atan2(ty, tx) with tx >= 0: its extremes are tracked by the ratio
    # ty / tx (cross-multiplied), and atan2 is evaluated for the two extreme nodes only
    hi_y = lo_y = 0.0
    hi_x = lo_x = -1.0
    n_new = 0
    status = 0
    i_lo = i_hi = j_lo = j_hi = 0
    if depth > 0.0:
        d = min(depth, radius)
        half_len = np.sqrt(max(radius * radius - (radius - d) * (radius - d), 0.0)) + 2 * s
        half_wid = 0.5 * width * np.sqrt(1.0 - az * az) + radius * abs(az) + 2 * s
        ext_x = abs(hx) * half_len + abs(ax) * half_wid
        ext_y = abs(hy) * half_len + abs(ay) * half_wid
        i_lo = max(0, int(np.floor((cx - ext_x - g[G_X0]) / s)))
        i_hi = min(nx - 1, int(np.ceil((cx + ext_x - g[G_X0]) / s)))
        j_lo = max(0, int(np.floor((cy - ext_y - g[G_Y0]) / s)))
        j_hi = min(ny - 1, int(np.ceil((cy + ext_y - g[G_Y0]) / s)))
        n_win = max(i_hi - i_lo + 1, 0) * max(j_hi - j_lo + 1, 0)
        if n_win > iw.shape[1] or n_win > fw.shape[1]:
            out[O_NCONTACT] = n_win
            return WORK_TOO_SMALL
    clock = rim_clock[0] + 1
    rim_clock[0] = clock
    if n_prev == 0:   # no contact at the previous step: a contact starting now starts here
        rim_clock[1] = clock
    # mark last step's contact nodes: released afterwards unless loaded again
    for k in range(n_prev):
        pf[(prev_nodes[k, 0] * tile + prev_nodes[k, 1]) * tile + prev_nodes[k, 2]] = -1.0
    if depth > 0.0:
        one_m_az2 = 1.0 - az * az
        inv_one_m_az2 = 1.0 / one_m_az2
        half_width = 0.5 * width
        r2 = radius * radius
        sink_max = 0.0
        # horizontal axis (no camber): the lower surface over a node is at -sqrt(R^2 - lon^2), so
        # theta = asin(lon / R) is monotonic in lon and its extremes need no tracking of their own
        level_axis = az == 0.0
        lat_lo = 1e30
        lat_hi = -1e30
        lon_lo = 1e30
        lon_hi = -1e30
        # pass 1: the nodes under the wheel surface (contact geometry)
        n_c = 0
        tj0 = j_lo // tile
        for i in range(i_lo, i_hi + 1):
            x = g[G_X0] + i * s
            a = x - cx
            ti = i // tile
            li = i - ti * tile
            tj = tj0
            lj = j_lo - tj * tile - 1
            slot = directory[ti, tj]
            row = (slot * tile + li) * tile
            for j in range(j_lo, j_hi + 1):
                lj += 1
                if lj == tile:
                    lj = 0
                    tj += 1
                    slot = directory[ti, tj]
                    row = (slot * tile + li) * tile
                y = g[G_Y0] + j * s
                bb = y - cy
                e = a * ax + bb * ay
                disc = e * e * az * az - one_m_az2 * (a * a + bb * bb - e * e - r2)
                if disc < 0.0:
                    continue
                dz = (e * az - np.sqrt(disc)) * inv_one_m_az2
                lateral = e + dz * az
                if abs(lateral) > half_width:
                    continue
                if slot < 0:
                    status = -2
                    continue
                iw[K_OFF, n_c] = row + lj
                iw[K_I, n_c] = i
                iw[K_J, n_c] = j
                iw[K_SLOT, n_c] = slot
                iw[K_LI, n_c] = li
                iw[K_LJ, n_c] = lj
                fw[R_DZ, n_c] = dz
                fw[R_LAT, n_c] = lateral
                n_c += 1
        # -- stage: soil law and node state (benchmarks/bench_rig.py cuts here)
        # pass 2: z^n of the nodes loading on the virgin curve (libm calls kept out of the loops
        # that hold many live values: every call spills the vector registers)
        if bekker:
            for k in range(n_c):
                sink = z0f[iw[K_OFF, k]] - (cz + fw[R_DZ, k])
                if sink > 0.0 and not sink < zuf[iw[K_OFF, k]]:
                    fw[R_ZN, k] = sink ** n_exp
        # pass 3: soil law with the node's history and node state; the loaded nodes' rows for
        # _shear_and_wrench (passes 4-7) and the contact list
        n_l = 0
        for k in range(n_c):
            off = iw[K_OFF, k]
            dz = fw[R_DZ, k]
            z_w = cz + dz
            z0n = z0f[off]
            zu = zuf[off]
            pu = puf[off]
            flag = flagf[off]
            changed = True
            if bekker:
                # node_response + normal_pressure of the Bekker law, SPEC (12)/(157)/(158)
                sink = z0n - z_w
                p = 0.0
                changed = False
                if sink > 0.0:
                    mi = iw[K_I, k] & mmask
                    mj = iw[K_J, k] & mmask
                    zun = _memo_pow(memo, mi, mj, zu, n_exp) if zu > 0.0 else 0.0
                    zn = fw[R_ZN, k]     # set by pass 2 where the node loads (sink >= zu)
                    p, zu, pu, flag, changed = soil_laws.bekker_multipass(sink, zu, pu, flag, kb,
                                                                          k0, a_u, zun, zn)
                    if changed:
                        memo[mi, mj, 0] = sink
                        memo[mi, mj, 1] = zn
                if p > 0.0:
                    h = z_w
                else:
                    p = 0.0
                    h = z0n - soil_laws.plastic_sinkage(soil, zu, pu)
            else:
                p, zu, pu, flag, h = node_response(soil, z0n, z_w, zu, pu, flag, b, r_eq, d_h)
            if changed:
                zuf[off] = zu
                puf[off] = pu
                flagf[off] = flag
            pf[off] = p
            hf[off] = h
            # -- stage: shear, damping and wrench (benchmarks/bench_rig.py cuts here)
            if p <= 0.0:
                continue
            if n_l >= new_nodes.shape[0]:
                status = -1
                continue
            a = g[G_X0] + iw[K_I, k] * s - cx
            bb = g[G_Y0] + iw[K_J, k] * s - cy
            lateral = fw[R_LAT, k]
            sink = z0n - z_w
            # patch extremes (the min / max reductions stay in this scalar loop): sinkage, extent
            # along and across the heading, contact angle theta = atan2(-n . heading, n_z) of the
            # inward normal n = -(r - (r . axis) axis) / R, tracked by R (-n . heading) = lon and
            # R n_z (the heading is perpendicular to the axis) cross-multiplied
            lon = a * hx + bb * hy
            rnz = (a * ax + bb * ay + dz * az) * az - dz
            if sink > sink_max:
                sink_max = sink
            lon_lo = min(lon_lo, lon)
            lon_hi = max(lon_hi, lon)
            lat_lo = min(lat_lo, lateral)
            lat_hi = max(lat_hi, lateral)
            if not level_axis:
                if n_l == 0 or lon * hi_x > hi_y * rnz:
                    hi_y, hi_x = lon, rnz
                if n_l == 0 or lon * lo_x < lo_y * rnz:
                    lo_y, lo_x = lon, rnz
            iw[K_LOADED, n_l] = k
            fw[R_A, n_l] = a
            fw[R_B, n_l] = bb
            fw[R_DZL, n_l] = dz
            fw[R_LATL, n_l] = lateral
            fw[R_P, n_l] = p
            fw[R_FLAG, n_l] = flag
            fw[R_DEPTH, n_l] = sink
            new_nodes[n_l, 0] = iw[K_SLOT, k]
            new_nodes[n_l, 1] = iw[K_LI, k]
            new_nodes[n_l, 2] = iw[K_LJ, k]
            n_l += 1
        n_new = n_l
        _shear_and_wrench(n_l, iw, fw, rim_j, rim_stamp, rim_clock, n_prev, centre, axis, xaxis,
                          vel, omega, hx, hy, radius, width, s, g[G_X0], g[G_Y0], dt, soil, wr,
                          b, r_eq, d_h, record_field, field, out)
        if bulldozing and n_new > 0 and sink_max > 0.0:
            vh = vel[0] * hx + vel[1] * hy
            vlat_x = vel[0] - vh * hx
            vlat_y = vel[1] - vh * hy
            speed = np.sqrt(vel[0] * vel[0] + vel[1] * vel[1])
            if speed > 1e-9:
                reg = min(1.0, speed / 0.05)  # regularised below 5 cm/s: no force at rest
                f_bd = width * soil_laws.bulldozing_force_per_width(soil, sink_max) * reg
                ux = (vh * hx + vlat_x) / speed
                uy = (vh * hy + vlat_y) / speed
                bfx, bfy = -f_bd * ux, -f_bd * uy
                # acts on the wheel front, two thirds of the sinkage below the initial surface
                px = lon_hi * hx
                py = lon_hi * hy
                pz = (z_top - 2.0 * sink_max / 3.0) - cz
                tx, ty, tz = _cross(px, py, pz, bfx, bfy, 0.0)
                out[O_FX] += bfx
                out[O_FY] += bfy
                out[O_MX] += tx
                out[O_MY] += ty
                out[O_MZ] += tz
                out[O_BULLDOZE] = f_bd
        out[O_SINKAGE] = sink_max
        if n_new > 0:
            out[O_WIDTH] = lat_hi - lat_lo + s
            out[O_LENGTH] = lon_hi - lon_lo + s
            if level_axis:   # the extreme angles are those of the extreme nodes along the heading
                hi_y, hi_x = lon_hi, np.sqrt(max(r2 - lon_hi * lon_hi, 0.0))
                lo_y, lo_x = lon_lo, np.sqrt(max(r2 - lon_lo * lon_lo, 0.0))
            out[O_THETA1] = np.arctan2(hi_y, hi_x)
            out[O_THETA2] = np.arctan2(lo_y, lo_x)
    else:
        out[O_CX], out[O_CY], out[O_CZ] = cx, cy, cz - radius
    out[O_NCONTACT] = n_new
    # release last step's nodes that this step did not load (rebound to the rut, shear reset)
    for k in range(n_prev):
        sl, li, lj = prev_nodes[k, 0], prev_nodes[k, 1], prev_nodes[k, 2]
        if pf[(sl * tile + li) * tile + lj] < 0.0:
            release_node(arr, soil, sl, li, lj)
    if status < 0:
        return status
    for k in range(N_OUT):
        if not np.isfinite(out[k]):
            return -3
    return n_new
