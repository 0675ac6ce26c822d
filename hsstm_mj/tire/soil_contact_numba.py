"""Contact law of the HSSTM tread tips on the deformable terrain grid (SPEC sections 1, 2, 4).

One kernel, :func:`soil_tip_contact`, compiled with the structure's
:data:`~hsstm_mj.tire.structure_numba.CONTACT_LAW_SIG` and called once per structure substep.

Tip <-> node coupling (area weighted)
-------------------------------------
Every tread tip carries a footprint in its tangent plane: the part of the tread surface half-way to
its neighbouring tips along ``e_t`` and ``e_y`` (:func:`footprint_extents`; ``L_t x L_l`` on a flat
tread, longer on the round part, where the tread surface at ``r_b + tread`` is longer than the
belt arc). Node ``n`` of the grid stands for the cell of ``s x s`` around it. Tip ``a`` covers the
fraction ``w_an`` of that cell (overlap of the footprint with the cell mapped into the tip's plane
coordinates; exact for footprints aligned with the grid). Then

- the node is loaded, with its history (SPEC (157)/(158),
  :func:`~hsstm_mj.terrain.grid_numba.node_response`), by the tire surface at the coverage-weighted
  mean ``z_n = sum_a w_an z_a(n) / sum_a w_an`` of the covering tips' planes, and carries the
  force of its covered part of the cell, ``p_n c_n s^2`` with ``c_n = min(1, sum_a w_an)``;
- tip ``a`` receives its share ``w_an / max(1, sum_a w_an)`` of that cell: normal stress ``p_n`` on
  the tread surface projecting onto it (``dA = share s^2 / cos(theta)``, ``cos(theta) = -e_r . z``
  floored at 0.05) along ``-e_r`` (vertical part ``p share s^2``: the pressure-sinkage law is a
  vertical law; horizontal part the compaction resistance, as in Wong-Reece and
  :mod:`hsstm_mj.wheel.rigid_numba`), soil damping ``C_ng v`` over ``share s^2`` upwards while the
  tip moves down (SPEC (160)), and shear ``tau(p_n, |j_a|) dA`` against the tip's shear
  displacement (Mohr-Coulomb with Janosi-Hanamoto / muskeg / snow, SPEC (17), (165)-(170)); at
  fixed ``j`` the shear stress is affine in ``p`` (no adhesion cap set), so a tip's shear is
  ``tau(mean p, |j_a|) sum dA``, one law call per tip (per share with a cap).

The forces are those of the interpolated tread surface acting on the node-sampled soil: the total
is the integral of the node pressures over the footprints (for an aligned flat punch exactly
``p A`` on any grid), every tip's force depends on its own height and changes continuously as it
moves over the grid, and the tangent coupling ``sum_n w_an w_bn p'_n s^2`` is symmetric. Grid
finer than the tips, or coarser: no node is loaded twice, no cell left out; the results converge as
either is refined.

Shear displacement
------------------
``j`` belongs to the tip (the tire's contact point), kept in the tip state: its components along
``e_t`` and ``e_y`` grow by the tip's slip velocity relative to the soil at rest, projected on the
tread surface, times ``dt`` (SPEC (163)-(164)). A tip is in contact while its gap to the current
soil surface (the surface the law itself left at the last substep: the tire's surface where
loaded) is below :data:`P_GAP_CONTACT`; ``j`` starts from zero when it enters contact and is reset
when it leaves. Combined longitudinal and lateral slip give a ``j`` with both components; the
shear stress opposes it. For a rigid tread this is Wong's (18).

Bulldozing (SPEC (11), (25)-(26))
---------------------------------
``F = b f(z)`` with ``f`` :func:`~hsstm_mj.soil.laws_numba.bulldozing_force_per_width`, ``b`` the
loaded patch width and ``z`` the depth of the tire's lowest loaded point below the current soil
surface one grid spacing ahead of the patch (the virgin surface on a first pass, the rut floor when
driving in a rut), acting against the rim's horizontal velocity (scaled down linearly below
``P_V_BULL``). Its part along the heading goes to the tips of the front arc (weights
``dA max(0, +-e_r . heading)``), its part along the spin axis to the tips of the tread edge on the
side the tire moves towards (the sidewall face): the lateral force ``F sin(alpha)`` of SPEC (26).

Parameter vector ``lpar`` (layout ``P_*``, ``D_*``): tire geometry and options set by
:func:`hsstm_mj.tire.soil_contact.pack_soil`, the soil vector and the rim velocity bound each step by
:func:`hsstm_mj.tire.soil_contact.prepare_lpar`, and the law's memory (loaded-node box, contact-patch
geometry for ``b``), diagnostics and a cache of ``z_u ** n`` (``P_MEMO``), written by the law when
it commits (``dt > 0``). With ``dt = 0`` the law evaluates without changing the grid, the tip state
or ``lpar``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.soil import laws_numba as soil_laws
from hsstm_mj.soil.layout import (
    I_AU, I_C, I_DAMPING, I_K0, I_K_SHEAR, I_KC, I_KPHI, I_MU_CAP, I_N,
    I_NORMAL_LAW, I_PHI, I_SHEAR_LAW, N_PARAMS, NORMAL_BEKKER, SHEAR_JANOSI, SHEAR_SNOW,
)
from hsstm_mj.terrain.grid_numba import G_NX, G_NY, G_SPACING, G_TILE, G_X0, G_Y0, node_response
from hsstm_mj.tire import structure_numba as sk

# ---- lpar layout ---------------------------------------------------------------------------
# set once by pack_soil
P_LT = 0          # tip footprint length along e_t [m]
P_LL = 1          # tip footprint width along e_y [m]
P_NE = 2          # masses across a segment (N_elm)
P_NTIP = 3        # tips per mass
P_NLAT = 4        # tips across a mass
P_BULLDOZE = 5    # 1 = bulldozing on
P_V_BULL = 6      # speed below which bulldozing is scaled down linearly [m/s]
P_GAP_CONTACT = 7 # a tip is in contact (accumulates shear displacement) while its gap is below [m]
# bound every step by prepare_lpar
P_HAVE_SOIL = 8   # 1 when the soil block holds the terrain's soil
P_HAVE_RIM = 9    # 1 when P_VC holds the rim velocity of this step
P_VC = 10         # rim-centre velocity, world (3) [m/s]
# law memory, written when the law commits (dt > 0)
P_B = 13          # b of the pressure law: lateral width of the last loaded patch [m]
P_REQ = 14        # loading radius sqrt(A/pi) [m]
P_DH = 15         # hydraulic diameter 4A/L [m]
P_BOX = 16        # (i0, i1, j0, j1) of the nodes loaded at the last commit; i0 < 0: none
# diagnostics of the last commit
D_SINK = 20       # largest sinkage of a loaded node below its initial surface [m]
D_WIDTH = 21      # patch width along the spin axis [m]
D_LENGTH = 22     # patch length along the heading [m]
D_AREA = 23       # loaded projected area (covered parts of the loaded cells) [m^2]
D_NODES = 24      # loaded nodes
D_BULL = 25       # bulldozing force magnitude [N]
D_STATUS = 26     # 0 ok; -2 a footprint met an unallocated tile
D_FZ_GRID = 27    # vertical force the grid carries: sum of p x covered cell area [N]
D_DEPTH = 28      # bulldozing depth below the soil surface ahead [m]
P_SOIL = 29       # packed soil vector (hsstm_mj.soil.layout), N_PARAMS values
# cache of the Bekker law's z_u ** n (a pure memo, see soil_tip_contact): the exponent it holds
# values for (NaN: empty) and MEMO_SIZE^2 (key z_u, value z_u ** n) pairs, node (i, j) at
# 2 ((i mod MEMO_SIZE) MEMO_SIZE + j mod MEMO_SIZE)
P_MEMO_N = P_SOIL + N_PARAMS
P_MEMO = P_MEMO_N + 1
MEMO_SIZE = 64
N_LPAR = P_MEMO + 2 * MEMO_SIZE * MEMO_SIZE

#: tip-state columns: shear displacement along e_t and e_y [m]; the tip position at the last commit
#: (world, 3 columns from ``S_PX``) and whether it is set (``S_HAVE``). ``j`` grows by the tip's
#: displacement since the last commit projected on ``e_t`` / ``e_y`` (SPEC (163)-(164): the
#: integral of the contact point's slip velocity over time), so it follows the tip's actual motion
#: whatever the structure's substep; the tip velocity of the structure is used only on the first
#: step of a tip (no previous position). The structure zeroes the rows of masses that leave the
#: candidate set, which clears ``S_HAVE``.
S_JT, S_JL = 0, 1
S_PX = 2
S_HAVE = 5
N_STATE = 6

#: a footprint whose horizontal projection shrinks below this fraction of its area is skipped
DET_MIN = 0.05
#: floor of cos(theta) in dA = s^2 / cos(theta) (as the rigid wheel)
COS_MIN = 0.05


@njit(cache=True, error_model="numpy", inline="always")
def _half_gap(tips, a, nb, ex, ey, ez, fallback):
    """Half the distance from tip ``a`` to its neighbour ``nb`` along ``e`` (``fallback`` if the
    neighbour is absent, behind, or further than four nominal footprints: not a neighbour)."""
    if nb < 0:
        return fallback
    d = ((tips[nb, 0] - tips[a, 0]) * ex + (tips[nb, 1] - tips[a, 1]) * ey
         + (tips[nb, 2] - tips[a, 2]) * ez)
    if d < 0.5 * fallback or d > 8.0 * fallback:
        return fallback
    return 0.5 * d


@njit(cache=True, inline="always")
def _div(a, b, inv_b):
    """``a // b`` for non-negative integers below 2^40 by a float multiply (exact there: the
    product is at least ``0.5 / b`` away from an integer), ``inv_b = 1 / b``."""
    return int((a + 0.5) * inv_b)


# ---- per-tip work columns of soil_tip_contact (float64 (n, N_TW)) ----------------------------
C_EXT = 0         # footprint (u_lo, u_hi, v_lo, v_hi) in the tip's plane [m]
C_SIDE = 4        # +1 / -1 on the outermost tip column of the +/- spin-axis tread edge, else 0
C_HU = 5          # half sizes of a node's cell in the tip's plane coordinates [m]
C_HV = 6
C_XC = 7          # footprint corners (u_lo v_lo, u_lo v_hi, u_hi v_lo, u_hi v_hi): x (4), y (4)
C_YC = 11
C_JT = 15         # shear displacement along e_t, e_y this call [m]
C_JL = 16
C_FN = 17         # sums over the tip's shares of loaded cells: p dA (intact nodes) [N]
C_DA = 18         #   dA (intact nodes) [m^2]
C_FNF = 19        #   p dA, dA over nodes whose law branch failed (snow shear)
C_DAF = 20
C_SW = 21         #   shares
C_JM = 22         # |j| [m]
C_TAU = 23        # sum tau dA when tau is computed per share (adhesion cap) [N]
C_EXPM1 = 24      # expm1(-|j|/K) of the Janosi law
C_AREA = 25       # loaded surface area sum dA [m^2] (bulldozing weights)
N_TW = 26
# ---- per-node work columns (float64 (n_u, N_NW), nodes of the union box) ---------------------
W_SUM = 0         # coverage sum_a w_an; once loaded: the normaliser max(1, sum_a w_an)
W_Z = 1           # coverage-weighted tire surface height [m]
W_P = 2           # pressure [Pa], 0 when not loaded
W_FL = 3          # law branch flag
W_X = 4           # node position [m] (loaded nodes)
W_Y = 5
N_NW = 6


@njit(cache=True, error_model="numpy")
def footprint_extents(tips, rows, n_rows, lpar, tw):
    """Footprint of every tip in its tangent plane: ``tw[a, C_EXT:C_EXT + 4] = (u_lo, u_hi, v_lo,
    v_hi)`` [m].

    The tread surface is tiled by the tips themselves: each footprint reaches half-way to the
    neighbouring tip along ``e_t`` (the next / previous tip of the same strip, across segment
    boundaries) and along ``e_y`` (the next tip across the tread). So the footprints follow the
    deformed tread (longer than ``L_t`` on the round part, where the tread surface at radius
    ``r_b + tread`` is longer than the belt arc, ``L_t`` on a flattened patch). Tips at the tread
    edges, and tips whose neighbour is not in the candidate set, use the nominal ``L_t / 2``,
    ``L_l / 2`` on that side. ``rows`` maps a tip to its state row ``k n_tip + q`` (mass ``k =
    i N_elm + j``, tip ``q = i_c n_lat + i_l``); ``n_rows`` is the number of state rows.
    ``tw[a, C_SIDE]`` is +1 for a tip of the outermost column on the +spin-axis tread edge, -1 on
    the other edge, 0 elsewhere.
    """
    n = tips.shape[0]
    ne = int(lpar[P_NE])
    ntip = int(lpar[P_NTIP])
    nlat = int(lpar[P_NLAT])
    ncirc = ntip // nlat
    ns = n_rows // (ntip * ne)
    inv_ntip = 1.0 / ntip
    inv_nlat = 1.0 / nlat
    inv_ne = 1.0 / ne
    ht = 0.5 * lpar[P_LT]
    hl = 0.5 * lpar[P_LL]
    where = np.full(n_rows, -1, dtype=np.int64)
    for a in range(n):
        where[rows[a]] = a
    for a in range(n):
        r = rows[a]
        k = _div(r, ntip, inv_ntip)
        q = r - k * ntip
        ic = _div(q, nlat, inv_nlat)
        il = q - ic * nlat
        iseg = _div(k, ne, inv_ne)
        jm = k - iseg * ne
        if ic + 1 < ncirc:
            r_next = r + nlat
        else:
            r_next = ((iseg + 1 if iseg + 1 < ns else 0) * ne + jm) * ntip + il
        if ic > 0:
            r_prev = r - nlat
        else:
            r_prev = ((iseg - 1 if iseg > 0 else ns - 1) * ne + jm) * ntip \
                + (ncirc - 1) * nlat + il
        if il + 1 < nlat:
            r_left = r + 1
        elif jm + 1 < ne:
            r_left = (k + 1) * ntip + ic * nlat
        else:
            r_left = -1
        if il > 0:
            r_right = r - 1
        elif jm > 0:
            r_right = (k - 1) * ntip + ic * nlat + nlat - 1
        else:
            r_right = -1
        tw[a, C_SIDE] = 1.0 if r_left < 0 else (-1.0 if r_right < 0 else 0.0)
        etx = tips[a, sk.T_ET]
        ety = tips[a, sk.T_ET + 1]
        etz = tips[a, sk.T_ET + 2]
        eyx = tips[a, sk.T_EY]
        eyy = tips[a, sk.T_EY + 1]
        eyz = tips[a, sk.T_EY + 2]
        tw[a, C_EXT] = -_half_gap(tips, a, where[r_prev], -etx, -ety, -etz, ht)
        tw[a, C_EXT + 1] = _half_gap(tips, a, where[r_next], etx, ety, etz, ht)
        tw[a, C_EXT + 2] = -_half_gap(tips, a, where[r_right] if r_right >= 0 else -1, -eyx, -eyy,
                                      -eyz, hl)
        tw[a, C_EXT + 3] = _half_gap(tips, a, where[r_left] if r_left >= 0 else -1, eyx, eyy, eyz,
                                     hl)


@njit(cache=True, error_model="numpy")
def _spread_bulldozing(tips, tw, out, n, f_lon, f_lat, hdx, hdy, ayx, ayy):
    """Distribute the bulldozing force over the loaded tips (module docstring, SPEC (11), (26)).

    Heading part ``f_lon`` on the front arc, weights ``dA max(0, sgn e_r . heading)`` (``sgn``
    the side the tire moves towards); spin-axis part ``f_lat`` on the tips of the tread edge facing
    the lateral motion (outermost tip column of the edge mass, ``tw[a, C_SIDE]``), weights ``dA``
    (``tw[a, C_AREA]``). A part whose tips carry no weight goes to all loaded tips by area.
    """
    sgn = 1.0 if f_lon < 0.0 else -1.0   # the force opposes the motion: motion side = -sign(f)
    facing = 1.0 if f_lat < 0.0 else -1.0
    w_lon = 0.0
    w_lat = 0.0
    w_all = 0.0
    for a in range(n):
        if out[a, sk.O_CONTACT] <= 0.0:
            continue
        area = tw[a, C_AREA]
        w_all += area
        c = sgn * (tips[a, sk.T_ER] * hdx + tips[a, sk.T_ER + 1] * hdy)
        if c > 0.0:
            w_lon += area * c
        if tw[a, C_SIDE] == facing:
            w_lat += area
    if w_all <= 0.0:
        return
    for a in range(n):
        if out[a, sk.O_CONTACT] <= 0.0:
            continue
        area = tw[a, C_AREA]
        if w_lon > 0.0:
            c = sgn * (tips[a, sk.T_ER] * hdx + tips[a, sk.T_ER + 1] * hdy)
            wl = area * c / w_lon if c > 0.0 else 0.0
        else:
            wl = area / w_all
        if w_lat > 0.0:
            wy = area / w_lat if tw[a, C_SIDE] == facing else 0.0
        else:
            wy = area / w_all
        out[a, 0] += wl * f_lon * hdx + wy * f_lat * ayx
        out[a, 1] += wl * f_lon * hdy + wy * f_lat * ayy


@njit(cache=True, inline="always")
def _overlap(a0, a1, b0, b1):
    """Length of the intersection of the intervals ``[a0, a1]`` and ``[b0, b1]``."""
    d = min(a1, b1) - max(a0, b0)
    return d if d > 0.0 else 0.0


@njit(sk.CONTACT_LAW_SIG, cache=True, error_model="numpy")
def soil_tip_contact(tips, rows, state, lpar, gcode, gpar, terrain, dt, out):
    """Load the grid under the tread tips and return the soil forces on the tips.

    Implements the module's area-weighted coupling, SPEC (157)/(158) normal stress, (160) damping,
    (163)-(170) shear, (11)/(25)-(26) bulldozing. ``terrain`` must be the deformable grid the
    soil in ``lpar`` belongs to; ``gcode, gpar`` are not used. Commits the node history, the tip
    shear memory and the law memory in ``lpar`` only when ``dt > 0``.

    Work: the tips' boxes of node cells and their overlaps are found once (passes 0 and 1) and
    reused for the tips' shares (pass 3); the Bekker law and the Janosi law are inlined with this
    call's constants, operation for operation as :func:`hsstm_mj.soil.laws_numba.normal_pressure`
    and :func:`~hsstm_mj.soil.laws_numba.shear_stress`, with ``z_u ** n`` from a memo in ``lpar``
    (``P_MEMO``: keyed by the value of ``z_u``, so a hit is the power bit for bit); the other laws
    call :func:`~hsstm_mj.terrain.grid_numba.node_response`.
    """
    n = tips.shape[0]
    commit = dt > 0.0
    for a in range(n):
        for q in range(sk.N_OUTCOL):
            out[a, q] = 0.0
        out[a, sk.O_GAP] = tips[a, sk.T_GAP]
    if lpar[P_HAVE_SOIL] == 0.0:      # no soil bound (prepare_lpar not called): refuse loudly
        for a in range(n):
            out[a, 0] = np.nan
        return
    soil = lpar[P_SOIL:P_SOIL + N_PARAMS]
    g = terrain.geom
    t_directory = terrain.directory
    t_z0 = terrain.z0
    t_h = terrain.h
    t_zu = terrain.zu
    t_pu = terrain.pu
    t_flag = terrain.flag
    t_p = terrain.p
    t_jx = terrain.jx
    t_jy = terrain.jy
    t_jz = terrain.jz
    x0 = g[G_X0]
    y0 = g[G_Y0]
    s = g[G_SPACING]
    nx = int(g[G_NX])
    ny = int(g[G_NY])
    tile = int(g[G_TILE])
    cell = s * s
    b = lpar[P_B]
    r_eq = lpar[P_REQ]
    d_h = lpar[P_DH]
    status = 0.0
    # ---- pass 0: footprints, the node cells each can overlap, union box, mean lateral axis ----
    tw = np.empty((n, N_TW))
    footprint_extents(tips, rows, state.shape[0], lpar, tw)
    # per tip: box of node cells (i0, i1, j0, j1; i1 < i0: none), first of its pairs, and (for the
    # first n_jan rows) the tips whose Janosi factor is evaluated in the batch of pass 3
    ti = np.empty((n + 1, 6), dtype=np.int64)
    n_pairs = 0          # cells in the tips' boxes
    i_min = nx
    i_max = -1
    j_min = ny
    j_max = -1
    ayx = 0.0
    ayy = 0.0
    for a in range(n):
        etx = tips[a, sk.T_ET]
        ety = tips[a, sk.T_ET + 1]
        eyx = tips[a, sk.T_EY]
        eyy = tips[a, sk.T_EY + 1]
        ayx += eyx
        ayy += eyy
        ti[a, 0] = 1
        ti[a, 1] = 0
        det = abs(etx * eyy - ety * eyx)
        if det < DET_MIN:
            continue
        tw[a, C_HU] = 0.5 * s * (abs(eyy) + abs(eyx)) / det
        tw[a, C_HV] = 0.5 * s * (abs(ety) + abs(etx)) / det
        # the four corners (u_lo|u_hi, v_lo|v_hi) of the footprint and their bounding box
        px = tips[a, 0]
        py = tips[a, 1]
        ux0 = tw[a, C_EXT] * etx
        ux1 = tw[a, C_EXT + 1] * etx
        vx0 = tw[a, C_EXT + 2] * eyx
        vx1 = tw[a, C_EXT + 3] * eyx
        uy0 = tw[a, C_EXT] * ety
        uy1 = tw[a, C_EXT + 1] * ety
        vy0 = tw[a, C_EXT + 2] * eyy
        vy1 = tw[a, C_EXT + 3] * eyy
        x00 = px + ux0 + vx0
        x01 = px + ux0 + vx1
        x10 = px + ux1 + vx0
        x11 = px + ux1 + vx1
        y00 = py + uy0 + vy0
        y01 = py + uy0 + vy1
        y10 = py + uy1 + vy0
        y11 = py + uy1 + vy1
        tw[a, C_XC] = x00
        tw[a, C_XC + 1] = x01
        tw[a, C_XC + 2] = x10
        tw[a, C_XC + 3] = x11
        tw[a, C_YC] = y00
        tw[a, C_YC + 1] = y01
        tw[a, C_YC + 2] = y10
        tw[a, C_YC + 3] = y11
        x_lo = min(min(x00, x01), min(x10, x11))
        x_hi = max(max(x00, x01), max(x10, x11))
        y_lo = min(min(y00, y01), min(y10, y11))
        y_hi = max(max(y00, y01), max(y10, y11))
        i0 = max(0, int(math.ceil((x_lo - 0.5 * s - x0) / s)))
        i1 = min(nx - 1, int(math.floor((x_hi + 0.5 * s - x0) / s)))
        j0 = max(0, int(math.ceil((y_lo - 0.5 * s - y0) / s)))
        j1 = min(ny - 1, int(math.floor((y_hi + 0.5 * s - y0) / s)))
        if i1 < i0 or j1 < j0:
            continue
        ti[a, 0] = i0
        ti[a, 1] = i1
        ti[a, 2] = j0
        ti[a, 3] = j1
        n_pairs += (i1 - i0 + 1) * (j1 - j0 + 1)
        i_min = min(i_min, i0)
        i_max = max(i_max, i1)
        j_min = min(j_min, j0)
        j_max = max(j_max, j1)
    an = math.sqrt(ayx * ayx + ayy * ayy)
    if an > 0.0:
        ayx /= an
        ayy /= an
    else:
        ayx = 0.0
        ayy = 1.0
    hdx = ayy    # heading = spin axis x up (horizontal)
    hdy = -ayx
    pb0 = int(lpar[P_BOX])
    pb1 = int(lpar[P_BOX + 1])
    pb2 = int(lpar[P_BOX + 2])
    pb3 = int(lpar[P_BOX + 3])
    have_prev = commit and pb0 >= 0
    if have_prev:
        i_min = min(i_min, pb0)
        i_max = max(i_max, pb1)
        j_min = min(j_min, pb2)
        j_max = max(j_max, pb3)
    n_i = max(i_max - i_min + 1, 0)
    n_j = max(j_max - j_min + 1, 0)
    n_u = n_i * n_j
    nw = np.zeros((n_u, N_NW))
    # the cells a tip covers (w > 0): node index and overlap (length x width in the tip's plane),
    # tip a's from ti[a, 4] to ti[a + 1, 4] - 1; found once here, reused by pass 3
    pidx = np.empty(n_pairs, dtype=np.int64)
    povl = np.empty(n_pairs)
    # ---- pass 1: coverage of every cell and the coverage-weighted tire surface height ---------
    k = 0
    for a in range(n):
        ti[a, 4] = k
        if ti[a, 1] < ti[a, 0]:
            continue
        etx = tips[a, sk.T_ET]
        ety = tips[a, sk.T_ET + 1]
        etz = tips[a, sk.T_ET + 2]
        eyx = tips[a, sk.T_EY]
        eyy = tips[a, sk.T_EY + 1]
        eyz = tips[a, sk.T_EY + 2]
        inv_det = 1.0 / (etx * eyy - ety * eyx)
        hu = tw[a, C_HU]
        hv = tw[a, C_HV]
        area4 = 4.0 * hu * hv
        e0 = tw[a, C_EXT]
        e1 = tw[a, C_EXT + 1]
        e2 = tw[a, C_EXT + 2]
        e3 = tw[a, C_EXT + 3]
        px = tips[a, 0]
        py = tips[a, 1]
        pz = tips[a, 2]
        j0 = ti[a, 2]
        j1 = ti[a, 3] + 1
        for i in range(ti[a, 0], ti[a, 1] + 1):
            dx = x0 + i * s - px
            base = (i - i_min) * n_j - j_min
            for j in range(j0, j1):
                dy = y0 + j * s - py
                u = (dx * eyy - dy * eyx) * inv_det
                v = (etx * dy - ety * dx) * inv_det
                o = _overlap(u - hu, u + hu, e0, e1) * _overlap(v - hv, v + hv, e2, e3)
                w = o / area4
                if w > 0.0:
                    idx = base + j
                    pidx[k] = idx
                    povl[k] = o
                    k += 1
                    nw[idx, W_SUM] += w
                    nw[idx, W_Z] += w * (pz + u * etz + v * eyz)
    ti[n, 4] = k
    # ---- pass 2: load the covered nodes; release the nodes the tire left ---------------------
    sink_max = 0.0
    z_low = np.inf
    n_loaded = 0
    area = 0.0
    fz_grid = 0.0
    li0 = nx
    li1 = -1
    lj0 = ny
    lj1 = -1
    # the multi-pass Bekker law (SPEC (150), (157)/(158)) inlined with this call's constants:
    # soil_laws.normal_pressure / node_response operation for operation
    bekker = int(soil[I_NORMAL_LAW]) == NORMAL_BEKKER
    n_exp = soil[I_N]
    kb = soil[I_KC] / max(b, soil_laws.GEOM_MIN) + soil[I_KPHI]
    k0 = soil[I_K0]
    a_u = soil[I_AU]
    # z_u ** n memo: keyed by the value of z_u, so a hit returns the power bit for bit; written
    # only when committing (dt = 0 leaves lpar unchanged), emptied when the exponent changes
    memo_ok = lpar[P_MEMO_N] == n_exp
    if bekker and commit and not memo_ok:
        for m in range(MEMO_SIZE * MEMO_SIZE):
            lpar[P_MEMO + 2 * m] = np.nan
        lpar[P_MEMO_N] = n_exp
        memo_ok = True
    mmask = MEMO_SIZE - 1
    tj_min = j_min // tile
    lj_min = j_min - tj_min * tile
    for ii in range(n_i):
        i = i_min + ii
        t_i = i // tile
        li = i - t_i * tile
        in_prev_i = have_prev and pb0 <= i <= pb1
        mrow = P_MEMO + 2 * MEMO_SIZE * (i & mmask)
        xi = x0 + i * s
        tj = tj_min
        lj = lj_min - 1
        for jj in range(n_j):
            j = j_min + jj
            lj += 1
            if lj == tile:
                lj = 0
                tj += 1
            idx = ii * n_j + jj
            slot = t_directory[t_i, tj]
            c = nw[idx, W_SUM]
            if c <= 0.0:
                if in_prev_i and slot >= 0 and pb2 <= j <= pb3 and t_p[slot, li, lj] > 0.0:
                    t_p[slot, li, lj] = 0.0
                    t_jx[slot, li, lj] = 0.0
                    t_jy[slot, li, lj] = 0.0
                    t_jz[slot, li, lj] = 0.0
                    t_h[slot, li, lj] = t_z0[slot, li, lj] - soil_laws.plastic_sinkage_k(
                        k0, a_u, t_zu[slot, li, lj], t_pu[slot, li, lj])
                continue
            if slot < 0:
                status = -2.0
                continue
            zbody = nw[idx, W_Z] / c
            nw[idx, W_Z] = zbody
            if zbody >= t_h[slot, li, lj] and t_p[slot, li, lj] <= 0.0:
                continue    # above a free (unloaded) surface: nothing to load or release
            z0n = t_z0[slot, li, lj]
            zu = t_zu[slot, li, lj]
            pu = t_pu[slot, li, lj]
            fl = t_flag[slot, li, lj]
            if bekker:
                sink = z0n - zbody
                p = 0.0
                if sink > 0.0:
                    mk = mrow + 2 * (j & mmask)
                    zun = 0.0
                    if zu > 0.0:
                        if memo_ok and lpar[mk] == zu:
                            zun = lpar[mk + 1]
                        else:
                            zun = zu ** n_exp
                            if commit:
                                lpar[mk] = zu
                                lpar[mk + 1] = zun
                    zn = 0.0 if sink < zu else sink ** n_exp
                    p, zu, pu, fl, loaded = soil_laws.bekker_multipass(sink, zu, pu, fl, kb, k0,
                                                                       a_u, zun, zn)
                    if loaded and commit:
                        lpar[mk] = sink
                        lpar[mk + 1] = zn
                if p > 0.0:
                    h = zbody
                else:
                    p = 0.0
                    h = z0n - soil_laws.plastic_sinkage_k(k0, a_u, zu, pu)
            else:
                p, zu, pu, fl, h = node_response(soil, z0n, zbody, zu, pu, fl, b, r_eq, d_h)
            cov = min(c, 1.0)
            if commit:
                t_zu[slot, li, lj] = zu
                t_pu[slot, li, lj] = pu
                t_flag[slot, li, lj] = fl
                t_p[slot, li, lj] = p * cov
                t_h[slot, li, lj] = h
                t_jx[slot, li, lj] = 0.0     # j lives on the tips: no node bookkeeping
                t_jy[slot, li, lj] = 0.0
                t_jz[slot, li, lj] = 0.0
            if p <= 0.0:
                continue
            nw[idx, W_P] = p
            nw[idx, W_FL] = fl
            nw[idx, W_X] = xi
            nw[idx, W_Y] = y0 + j * s
            nw[idx, W_SUM] = max(c, 1.0)       # from here: the normaliser of the tips' shares
            n_loaded += 1
            area += cov * cell
            fz_grid += p * cov * cell
            sink = z0n - zbody
            if sink > sink_max:
                sink_max = sink
            if zbody < z_low:
                z_low = zbody
            li0 = min(li0, i)
            li1 = max(li1, i)
            lj0 = min(lj0, j)
            lj1 = max(lj1, j)
    # ---- pass 3: tip shear memory; each tip's shares of the loaded cells: normal stress, damping,
    # shear; the tips' outputs and the patch extent (the footprints of the tips in contact) --------
    linear_shear = soil[I_MU_CAP] <= 0.0
    snow = int(soil[I_SHEAR_LAW]) == SHEAR_SNOW
    janosi = int(soil[I_SHEAR_LAW]) == SHEAR_JANOSI
    c_soil = soil[I_C]
    tan_phi = math.tan(soil[I_PHI])
    k_shear = soil[I_K_SHEAR]
    c_ng = soil[I_DAMPING]
    gap_contact = lpar[P_GAP_CONTACT]
    n_jan = 0
    for a in range(n):
        # tip shear memory (every tip)
        r = rows[a]
        if tips[a, sk.T_GAP] < gap_contact:
            if state[r, S_HAVE] > 0.0:
                dx = tips[a, 0] - state[r, S_PX]
                dy = tips[a, 1] - state[r, S_PX + 1]
                dz = tips[a, 2] - state[r, S_PX + 2]
            else:
                dx = tips[a, 3] * dt
                dy = tips[a, 4] * dt
                dz = tips[a, 5] * dt
            vt = (dx * tips[a, sk.T_ET] + dy * tips[a, sk.T_ET + 1] + dz * tips[a, sk.T_ET + 2])
            vl = (dx * tips[a, sk.T_EY] + dy * tips[a, sk.T_EY + 1] + dz * tips[a, sk.T_EY + 2])
            ja = state[r, S_JT] + vt
            jb = state[r, S_JL] + vl
        else:
            ja = 0.0
            jb = 0.0
        tw[a, C_JT] = ja
        tw[a, C_JL] = jb
        if commit:
            state[r, S_JT] = ja
            state[r, S_JL] = jb
            state[r, S_PX] = tips[a, 0]
            state[r, S_PX + 1] = tips[a, 1]
            state[r, S_PX + 2] = tips[a, 2]
            state[r, S_HAVE] = 1.0
        # shares
        if ti[a, 1] < ti[a, 0]:
            continue
        inv_cos = 1.0 / max(-tips[a, sk.T_ER + 2], COS_MIN)
        inv_area = 1.0 / (4.0 * tw[a, C_HU] * tw[a, C_HV])
        jm = math.sqrt(ja * ja + jb * jb)
        s_fn = 0.0
        s_da = 0.0
        s_fnf = 0.0
        s_daf = 0.0
        s_tau = 0.0
        s_w = 0.0
        s_x = 0.0
        s_y = 0.0
        s_z = 0.0
        cnt = 0.0
        for k in range(ti[a, 4], ti[a + 1, 4]):
            idx = pidx[k]
            p = nw[idx, W_P]
            if p <= 0.0:
                continue
            w = povl[k] * inv_area
            if w <= 0.0:
                continue
            w /= nw[idx, W_SUM]
            d_area = w * cell * inv_cos
            fnm = p * d_area
            s_w += w
            s_x += fnm * nw[idx, W_X]
            s_y += fnm * nw[idx, W_Y]
            s_z += fnm * nw[idx, W_Z]
            cnt += 1.0
            if snow and nw[idx, W_FL] >= 0.5:
                s_fnf += fnm
                s_daf += d_area
            else:
                s_fn += fnm
                s_da += d_area
            if not linear_shear and jm > 1e-12:
                s_tau += soil_laws.shear_stress(soil, p, jm, nw[idx, W_FL]) * d_area
        if cnt == 0.0:
            continue
        out[a, sk.O_NORMAL] = s_fn + s_fnf
        out[a, sk.O_PRESSURE] = s_da + s_daf
        out[a, sk.O_POINT] = s_x
        out[a, sk.O_POINT + 1] = s_y
        out[a, sk.O_POINT + 2] = s_z
        out[a, sk.O_CONTACT] = cnt
        tw[a, C_FN] = s_fn
        tw[a, C_DA] = s_da
        tw[a, C_FNF] = s_fnf
        tw[a, C_DAF] = s_daf
        tw[a, C_SW] = s_w
        tw[a, C_JM] = jm
        tw[a, C_TAU] = s_tau
        if janosi and linear_shear and jm > 1e-12 and s_da > 0.0:
            ti[n_jan, 5] = a
            n_jan += 1
    for q in range(n_jan):      # the libm calls in a loop of their own: they overlap
        a = ti[q, 5]
        tw[a, C_EXPM1] = math.expm1(-tw[a, C_JM] / k_shear)
    lat_lo = np.inf
    lat_hi = -np.inf
    lon_lo = np.inf
    lon_hi = -np.inf
    for a in range(n):
        if out[a, sk.O_CONTACT] <= 0.0:
            continue
        s_fn = tw[a, C_FN]
        s_da = tw[a, C_DA]
        s_fnf = tw[a, C_FNF]
        s_daf = tw[a, C_DAF]
        jm = tw[a, C_JM]
        s_tau = tw[a, C_TAU]
        # shear: at fixed j, tau(p) is affine in p while the strength c + p tan(phi) is not
        # capped, so its integral over the tip is tau(mean p) sum(dA): one law call per tip
        if jm > 1e-12:
            if linear_shear:
                s_tau = 0.0
                if s_da > 0.0:
                    if janosi:      # soil_laws.shear_stress with this call's tan(phi)
                        s_tau = -(c_soil + max(s_fn / s_da, 0.0) * tan_phi) * tw[a, C_EXPM1] \
                            * s_da
                    else:
                        s_tau = soil_laws.shear_stress(soil, s_fn / s_da, jm, 0.0) * s_da
                if s_daf > 0.0:
                    s_tau += soil_laws.shear_stress(soil, s_fnf / s_daf, jm, 1.0) * s_daf
            f1 = -s_tau * tw[a, C_JT] / jm
            f2 = -s_tau * tw[a, C_JL] / jm
        else:
            f1 = 0.0
            f2 = 0.0
        fn_all = s_fn + s_fnf
        v_down = -tips[a, 5]
        damp = c_ng * v_down if v_down > 0.0 else 0.0     # soil_laws.damping_stress, SPEC (160)
        if v_down > 0.0:          # reported for the structure's implicit damping (write_damping)
            out[a, sk.O_DAMP] = c_ng * tw[a, C_SW] * cell
            out[a, sk.O_DDIR + 2] = 1.0
            out[a, sk.O_DFLOOR] = damp * tw[a, C_SW] * cell     # one-sided: down to none
        out[a, 0] = -fn_all * tips[a, sk.T_ER] + f1 * tips[a, sk.T_ET] + f2 * tips[a, sk.T_EY]
        out[a, 1] = -fn_all * tips[a, sk.T_ER + 1] + f1 * tips[a, sk.T_ET + 1] \
            + f2 * tips[a, sk.T_EY + 1]
        out[a, 2] = damp * tw[a, C_SW] * cell - fn_all * tips[a, sk.T_ER + 2] \
            + f1 * tips[a, sk.T_ET + 2] + f2 * tips[a, sk.T_EY + 2]
        da = s_da + s_daf
        tw[a, C_AREA] = da
        out[a, sk.O_PRESSURE] = fn_all / da
        out[a, sk.O_SHEAR1] = f1 / da
        out[a, sk.O_SHEAR2] = f2 / da
        out[a, sk.O_POINT] /= fn_all
        out[a, sk.O_POINT + 1] /= fn_all
        out[a, sk.O_POINT + 2] /= fn_all
        out[a, sk.O_CONTACT] = 1.0
        out[a, sk.O_GNORMAL] = tips[a, sk.T_GNORMAL]
        out[a, sk.O_GNORMAL + 1] = tips[a, sk.T_GNORMAL + 1]
        out[a, sk.O_GNORMAL + 2] = tips[a, sk.T_GNORMAL + 2]
        for c in range(4):
            xc = tw[a, C_XC + c]
            yc = tw[a, C_YC + c]
            lat = xc * ayx + yc * ayy
            lon = xc * hdx + yc * hdy
            lat_lo = min(lat_lo, lat)
            lat_hi = max(lat_hi, lat)
            lon_lo = min(lon_lo, lon)
            lon_hi = max(lon_hi, lon)
    width = lat_hi - lat_lo if n_loaded > 0 else 0.0
    length = lon_hi - lon_lo if n_loaded > 0 else 0.0
    # ---- bulldozing --------------------------------------------------------------------------
    f_bd = 0.0
    depth = 0.0
    if lpar[P_BULLDOZE] > 0.0 and lpar[P_HAVE_RIM] > 0.0 and n_loaded > 0:
        vx = lpar[P_VC]
        vy = lpar[P_VC + 1]
        speed = math.sqrt(vx * vx + vy * vy)
        if speed > 1e-9:
            ux = vx / speed
            uy = vy / speed
            # front-most loaded node along the motion, and the soil surface one spacing ahead
            front = -np.inf
            xf = 0.0
            yf = 0.0
            for idx in range(n_u):
                if nw[idx, W_P] <= 0.0:
                    continue
                xq = nw[idx, W_X]
                yq = nw[idx, W_Y]
                d = xq * ux + yq * uy
                if d > front:
                    front = d
                    xf = xq
                    yf = yq
            ia = min(max(int(round((xf + s * ux - x0) / s)), 0), nx - 1)
            ja_ = min(max(int(round((yf + s * uy - y0) / s)), 0), ny - 1)
            t_i = ia // tile
            tj = ja_ // tile
            slot = t_directory[t_i, tj]
            if slot >= 0:
                surface = t_h[slot, ia - t_i * tile, ja_ - tj * tile]
            else:
                surface = z_low + sink_max
            depth = surface - z_low
            if depth > 0.0:
                reg = min(1.0, speed / lpar[P_V_BULL])
                f_bd = width * soil_laws.bulldozing_force_per_width(soil, depth) * reg
                f_lon = -f_bd * (ux * hdx + uy * hdy)
                f_lat = -f_bd * (ux * ayx + uy * ayy)
                _spread_bulldozing(tips, tw, out, n, f_lon, f_lat, hdx, hdy, ayx, ayy)
    if not commit:
        return
    # ---- law memory and diagnostics ------------------------------------------------------------
    if n_loaded > 0:
        lpar[P_BOX] = li0
        lpar[P_BOX + 1] = li1
        lpar[P_BOX + 2] = lj0
        lpar[P_BOX + 3] = lj1
        a_rect = width * length
        lpar[P_B] = width
        lpar[P_REQ] = math.sqrt(a_rect / math.pi)
        lpar[P_DH] = 4.0 * a_rect / (2.0 * (width + length))
    else:
        lpar[P_BOX] = -1.0
    lpar[D_SINK] = sink_max
    lpar[D_WIDTH] = width
    lpar[D_LENGTH] = length
    lpar[D_AREA] = area
    lpar[D_NODES] = n_loaded
    lpar[D_BULL] = f_bd
    lpar[D_STATUS] = status
    lpar[D_FZ_GRID] = fz_grid
    lpar[D_DEPTH] = depth
