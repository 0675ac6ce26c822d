"""From a :class:`~hsstm_mj.tire.params.TireParams` to the kernel arrays of the lumped-mass tire.

:func:`build_layout` turns the per-unit-length parameters of the file into element values
(docs/tire_structure.md, "Element values"), builds the reference geometry (SPEC (53)-(63)) and packs
everything into the plain arrays of :mod:`hsstm_mj.tire.structure_numba`. :func:`stable_substep`
chooses the substep of the explicit part from a Gershgorin bound of its stiffness and damping.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import eigs

from hsstm_mj.errors import InputError
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.params import TireParams

#: refuse a set-up that needs more substeps than this per MuJoCo step
MAX_SUBSTEPS = 2000


@dataclass(frozen=True)
class TireLayout:
    """Immutable arrays of one discretised tire (see :mod:`hsstm_mj.tire.structure_numba`).

    Attributes
    ----------
    LI, LF : packed integer / float layout vectors (indices ``I_*``, ``F_*``)
    tab : (3, n) radial load-deflection table (deflection, loading, unloading), or (3, 1) zeros
    cth, sth : cos / sin of the segment angles
    ylat : lateral positions of the masses in a segment [m], SPEC (59)
    tip_off : (n_elm, n_tip, 2) bristle base offsets from mass ``j`` along ``e_t`` and ``e_y`` [m]
    local_pos : (N, 3) reference (inflated, unloaded) positions in the wheel frame [m]
    """

    params: TireParams
    LI: np.ndarray
    LF: np.ndarray
    tab: np.ndarray
    cth: np.ndarray
    sth: np.ndarray
    ylat: np.ndarray
    tip_off: np.ndarray
    local_pos: np.ndarray

    @property
    def n_seg(self) -> int:
        return int(self.LI[sk.I_NS])

    @property
    def n_elm(self) -> int:
        return int(self.LI[sk.I_NE])

    @property
    def n_mass(self) -> int:
        return self.n_seg * self.n_elm

    @property
    def n_tip(self) -> int:
        return int(self.LI[sk.I_NTIP])

    @property
    def mass(self) -> float:
        return float(self.LF[sk.F_MASS])

    def world_positions(self, centre, rotation) -> np.ndarray:
        """Reference positions of all masses for a rim at ``(centre, rotation)``."""
        return np.asarray(centre)[None, :] + self.local_pos @ np.asarray(rotation).T


def build_layout(p: TireParams, *, explicit_circumferential: bool | None = None) -> TireLayout:
    """Element values and reference geometry of tire ``p`` (docs/tire_structure.md).

    Per unit length values become element values with the segment arc ``ds = r dtheta``:
    sidewall elements ``K ds / 2`` each (the file's values are for the whole section, shared by the
    two sidewalls); belt elements ``K ds (n_elm - 1) / (n_elm_ref - 1)`` (keeps the edge-to-edge
    series stiffness when ``n_elm`` changes); circumferential strips ``EA / n_elm`` and ``EI / n_elm``.
    The stress-free chord of the strips is shortened so that the reference geometry is in
    equilibrium under the inflation pressure (hoop tension ``T = F_p / (2 sin(dtheta / 2))``).
    """
    ns, ne = p.n_seg, p.n_elm
    dth = 2.0 * math.pi / ns
    rb = p.belt_radius
    ds = rb * dth
    lc = 2.0 * rb * math.sin(0.5 * dth)
    w = p.belt_width
    dy = w / (ne - 1)                                   # SPEC (60)
    mass = p.belt_mass / (ns * ne)
    pforce = p.pressure * (2.0 * math.pi * rb / ns) * (w / ne)   # SPEC (48) with the SPEC area
    ea_s = p.ea / ne
    tension = pforce / (2.0 * math.sin(0.5 * dth))
    l0 = lc / (1.0 + tension / ea_s)
    belt_scale = ds * (ne - 1) / (p.n_elm_ref - 1)
    pfac = p.pressure_factor
    ntip = p.n_tread_circ * p.n_tread_lat
    tip_area = ds * (w / ne) / ntip
    LI = np.zeros(sk.N_LI, dtype=np.int64)
    LI[sk.I_NS] = ns
    LI[sk.I_NE] = ne
    LI[sk.I_NTIP] = ntip
    LI[sk.I_NTAB] = 0 if p.radial_table is None else len(p.radial_table.deflection)
    explicit = (p.circumferential == "explicit") if explicit_circumferential is None \
        else bool(explicit_circumferential)
    LI[sk.I_EXPLICIT] = 1 if explicit else 0
    LI[sk.I_LATBEND] = 1 if p.ei_lat > 0.0 else 0
    LF = np.zeros(sk.N_LF)
    LF[sk.F_RB] = rb
    LF[sk.F_RRIM] = p.rim_radius
    LF[sk.F_H] = rb - p.rim_radius
    LF[sk.F_DY] = dy
    LF[sk.F_DTH] = dth
    LF[sk.F_MASS] = mass
    LF[sk.F_GRAV] = p.gravity
    LF[sk.F_KSR] = p.k_sr * ds / 2.0 * pfac
    LF[sk.F_KST] = p.k_st * ds / 2.0
    LF[sk.F_KSL] = p.k_sl * ds / 2.0
    LF[sk.F_CSR] = p.c_sr * ds / 2.0
    LF[sk.F_CST] = p.c_st * ds / 2.0
    LF[sk.F_CSL] = p.c_sl * ds / 2.0
    LF[sk.F_TABSCALE] = ds / 2.0 * pfac
    LF[sk.F_VBLEND] = p.radial_table.blend_speed if p.radial_table is not None else 1.0
    LF[sk.F_KBT] = p.k_bt * belt_scale
    LF[sk.F_KBL] = p.k_bl * belt_scale
    LF[sk.F_KBR] = p.k_br * belt_scale
    LF[sk.F_CBT] = p.c_bt * belt_scale
    LF[sk.F_CBL] = p.c_bl * belt_scale
    LF[sk.F_CBR] = p.c_br * belt_scale
    LF[sk.F_KEXT] = ea_s / l0
    LF[sk.F_CEXT] = p.c_ea / ne / l0
    LF[sk.F_L0] = l0
    LF[sk.F_KBEND] = p.ei / ne / lc
    LF[sk.F_CBEND] = p.c_ei / ne / lc
    LF[sk.F_PHI0] = dth
    LF[sk.F_KLAT] = p.ei_lat / ne / lc ** 3
    LF[sk.F_CLAT] = (p.c_ei / p.ei if p.ei > 0.0 else 0.0) * LF[sk.F_KLAT]
    LF[sk.F_PFORCE] = pforce
    LF[sk.F_TREAD] = p.tread_thickness
    LF[sk.F_TIPAREA] = tip_area
    LF[sk.F_KTT] = p.k_tread_long * tip_area
    LF[sk.F_KTL] = p.k_tread_lat * tip_area
    LF[sk.F_KTR] = p.k_tread_radial * tip_area
    LF[sk.F_THETA] = p.theta
    LF[sk.F_LREF] = lc
    LF[sk.F_TREF] = tension
    tab = p.radial_table.arrays() if p.radial_table is not None else np.zeros((3, 1))
    theta = dth * np.arange(ns)
    cth, sth = np.cos(theta), np.sin(theta)
    ylat = (np.arange(ne) - (ne - 1) / 2.0) * dy          # SPEC (59)
    # bristle bases: each mass carries an equal strip w / ne of the tread (SPEC area decision);
    # the strips tile [-w/2, w/2], so the strip of mass j is centred at Y_j = (j - (ne-1)/2) w/ne,
    # shifted by Y_j - y_j from the mass; n_circ x n_lat tips sit at the cell centres of the patch
    strip = w / ne
    oc = (np.arange(p.n_tread_circ) + 0.5) / p.n_tread_circ * ds - 0.5 * ds
    ol = (np.arange(p.n_tread_lat) + 0.5) / p.n_tread_lat * strip - 0.5 * strip
    ycentre = (np.arange(ne) - (ne - 1) / 2.0) * strip
    tip_off = np.zeros((ne, ntip, 2))
    for j in range(ne):
        q = 0
        for a in oc:
            for b in ol:
                tip_off[j, q] = (a, b + ycentre[j] - ylat[j])
                q += 1
    local = np.zeros((ns * ne, 3))
    for i in range(ns):
        for j in range(ne):
            k = i * ne + j
            local[k] = (rb * sth[i], ylat[j], rb * cth[i])   # SPEC (61): R_Y(theta_i) r_1j
    return TireLayout(p, LI, LF, np.ascontiguousarray(tab), cth, sth, ylat,
                      np.ascontiguousarray(tip_off), local)


def explicit_stiffness_bound(layout: TireLayout, contact_law) -> tuple[float, float, dict]:
    """Gershgorin bounds of the explicit part, per mass: stiffness [N/m] and damping [N s/m].

    Damping: sidewall, plus the tread penalty damping ``n_tip c_penalty A`` unless the law's
    viscous force is integrated implicitly (``ContactLaw.implicit_damping``).
    Row sums of the element stiffness matrices touching the most loaded mass (an edge mass):
    sidewall ``max(k_r, k_t, k_l)``; hoop-tension geometric stiffness ``4 T / L``; pressure
    follower ``F_p (2 / L + 1 / dy)``; tips ``n_tip`` x the law's tangent bound; with the explicit
    treatment also two belt elements ``4 max(k_bt, k_bl, k_br)`` (with their damping), the
    circumferential springs ``4 EA_s / L0``, the bending ``16 k_b / L^2`` and the lateral bending
    ``16 K_l`` (otherwise all four are implicit). Returns ``(k, c, parts)``.
    """
    p = layout.params
    LF = layout.LF
    lc = 2.0 * LF[sk.F_RB] * math.sin(0.5 * LF[sk.F_DTH])
    tension = LF[sk.F_KEXT] * (lc - LF[sk.F_L0])
    k_side = max(LF[sk.F_KSR], LF[sk.F_KST], LF[sk.F_KSL])
    if p.radial_table is not None:
        slopes = np.abs(np.diff(layout.tab[1:], axis=1) / np.diff(layout.tab[0]))
        k_side = max(k_side, float(slopes.max()) * LF[sk.F_TABSCALE])
    parts = {
        "sidewall": k_side,
        "hoop tension": 4.0 * tension / lc,
        "pressure": LF[sk.F_PFORCE] * (2.0 / lc + 1.0 / LF[sk.F_DY]),
        "tread contact": layout.n_tip * contact_law.max_stiffness(p, LF[sk.F_TIPAREA]),
    }
    if layout.LI[sk.I_EXPLICIT]:
        parts["belt (explicit)"] = 4.0 * max(LF[sk.F_KBT], LF[sk.F_KBL], LF[sk.F_KBR])
        parts["circumferential (explicit)"] = 4.0 * LF[sk.F_KEXT]
        parts["bending (explicit)"] = 16.0 * LF[sk.F_KBEND] / lc ** 2
        parts["lateral bending (explicit)"] = 16.0 * LF[sk.F_KLAT]
    damp = max(LF[sk.F_CSR], LF[sk.F_CST], LF[sk.F_CSL])
    if not contact_law.implicit_damping:
        damp += layout.n_tip * p.c_penalty * LF[sk.F_TIPAREA]
    if layout.LI[sk.I_EXPLICIT]:
        damp += (4.0 * max(LF[sk.F_CBT], LF[sk.F_CBL], LF[sk.F_CBR]) + 4.0 * LF[sk.F_CEXT]
                 + 16.0 * LF[sk.F_CLAT] + 16.0 * LF[sk.F_CBEND] / lc ** 2)
    return float(sum(parts.values())), float(damp), parts


def _explicit_stiffness_matrix(layout: TireLayout) -> np.ndarray:
    """``K = -dF/dx`` (3N x 3N) of the explicit forces (no contact; circumferential springs,
    bending families and belt elements implicit) about the inflated reference shape
    (:func:`hsstm_mj.tire.structure_numba.force_jacobian`)."""
    from hsstm_mj.tire.contact_numba import get_contact_law
    from hsstm_mj.tire.ground_shapes import GroundShape, resolve_ground
    law = get_contact_law("rigid_bristle_coulomb")
    x0 = layout.world_positions(np.zeros(3), np.eye(3))
    n = layout.n_mass
    gcode, gpar, tarr = resolve_ground(GroundShape.flat(-1.0e3))
    K = np.empty((3 * n, 3 * n))
    C = np.empty((3 * n, 3 * n))
    nt = n * layout.n_tip
    sk.force_jacobian(np.ascontiguousarray(x0), np.zeros((nt, law.n_state)),
                      np.zeros(n, dtype=np.int64), layout.LI, layout.LF, layout.tab, layout.cth,
                      layout.sth, layout.ylat, layout.tip_off, np.zeros(3), np.eye(3), law.address,
                      law.pack(layout.params), gcode, gpar, tarr, np.zeros((nt, sk.N_TIPCOL)),
                      np.zeros(nt, dtype=np.int64), np.zeros(nt, dtype=np.int64),
                      np.zeros((nt, sk.N_OUTCOL)), 1e-7, K, C)
    return K


def _with_flat_contact(K: np.ndarray, layout: TireLayout, k_n: float, k_t: float,
                       k_c: float = 0.0) -> np.ndarray:
    """``K`` plus the tread contact of every mass, ground normal along the mass's radius:
    ``k_n e_r e_r^T + k_t (I - e_r e_r^T) + k_c e_t e_r^T`` per mass [N/m].

    ``k_c`` is the friction coupling (tangential force per normal displacement, ``mu k_s`` while
    sliding), along the belt tangent ``e_t``: a non-symmetric block, as in the tips' Jacobian. Its
    direction and sign do not matter for the substep: with it along ``e_t`` or ``e_y``, either
    sign, or random per mass, the LTX's largest eigenvalue of ``K / m`` is the one without it to
    1e-12 (the top mode is radial; the coupling only adds imaginary parts, 3 % of the real ones,
    which are the physical flutter of sliding friction and grow as slowly in the scheme as in the
    continuous system)."""
    n = layout.n_mass
    seg = np.arange(n) // layout.n_elm
    e_r = np.stack([layout.sth[seg], np.zeros(n), layout.cth[seg]], axis=1)
    e_t = np.stack([layout.cth[seg], np.zeros(n), -layout.sth[seg]], axis=1)
    blocks = (k_t * np.eye(3)[None] + (k_n - k_t) * e_r[:, :, None] * e_r[:, None, :]
              + k_c * e_t[:, :, None] * e_r[:, None, :])
    out = K.copy()
    for k in range(n):
        out[3 * k:3 * k + 3, 3 * k:3 * k + 3] += blocks[k]
    return out


def _largest_omega(K: np.ndarray, mass: float) -> float:
    """``sqrt`` of the largest eigenvalue magnitude of ``K / m`` [rad/s] (ARPACK, fixed start
    vector; to round-off of the dense eigenvalues: the power iteration used before converged from
    below, 0.1 % short after 200 iterations once the belt left the explicit part, and an
    underestimate makes the substep too long)."""
    start = np.random.default_rng(0).normal(size=K.shape[0])
    lam = eigs(K / mass, k=1, which="LM", v0=start, tol=1e-10, return_eigenvectors=False)
    return math.sqrt(abs(complex(lam[0])))


#: frequencies [rad/s] of layouts analysed in this process, keyed by the layout's arrays and the
#: flat-contact stiffness: the Jacobian costs ~0.1 s (LTX), and rigs, sweeps and vehicles build
#: the same tire again and again. Bounded (oldest entries dropped first).
_OMEGA_CACHE: dict[tuple, tuple[float, float | None]] = {}
_OMEGA_CACHE_SIZE = 256


def _structure_omegas(layout: TireLayout, contact: tuple[float, ...] | None
                      ) -> tuple[float, float | None]:
    """``(w_s, w_flat)``: the explicit structure's largest frequency, and with the flat contact
    ``contact = (k_n, k_t[, k_c])`` of every mass (``None`` without; :func:`_with_flat_contact`),
    from one Jacobian; cached."""
    key = (layout.LI.tobytes(), layout.LF.tobytes(), layout.tab.tobytes(),
           layout.tip_off.tobytes(), contact)
    hit = _OMEGA_CACHE.get(key)
    if hit is not None:
        return hit
    K = _explicit_stiffness_matrix(layout)
    w_s = _largest_omega(K, layout.mass)
    w_flat = None if contact is None else _largest_omega(_with_flat_contact(K, layout, *contact),
                                                         layout.mass)
    if len(_OMEGA_CACHE) >= _OMEGA_CACHE_SIZE:
        del _OMEGA_CACHE[next(iter(_OMEGA_CACHE))]
    _OMEGA_CACHE[key] = (w_s, w_flat)
    return w_s, w_flat


def explicit_omega_max(layout: TireLayout, contact: tuple[float, ...] | None = None) -> float:
    """Largest angular frequency [rad/s] of the explicit structural part.

    The explicit forces (no contact; circumferential springs, bending families and belt elements
    implicit) are linearised about the inflated reference shape and the dominant eigenvalue of
    ``K / m`` is found (:func:`_largest_omega`). ``contact = (k_normal, k_tangential[,
    k_coupling])`` [N/m per mass] adds the tread contact of every mass at once, ground normal along
    the mass's radial direction (flat ground under each mass): ``k_n e_r e_r^T + k_t (I - e_r
    e_r^T) + k_c e_t e_r^T`` (:func:`_with_flat_contact`).
    """
    w_s, w_flat = _structure_omegas(layout, contact)
    return w_s if contact is None else w_flat


#: the substep stays below this fraction of the stability limit for a ground normal in ANY
#: direction relative to the belt (Weyl's bound with the contact law's isotropic stiffness)
ANY_ORIENTATION_MARGIN = 0.9


def _verlet_limit(omega: float, damping: float, mass: float) -> float:
    """Stability limit ``(2 / w)(sqrt(1 + z^2) - z)``, ``z = c / (2 m w)``, of the damped kicks."""
    z = damping / (2.0 * mass * omega)
    return 2.0 / omega * (math.sqrt(1.0 + z * z) - z)


def stable_substep(layout: TireLayout, contact_law) -> float:
    """Largest substep [s] of the explicit part.

    ``h = min(safety h_lim(w_flat), ANY_ORIENTATION_MARGIN h_lim(w_any))`` with ``h_lim(w) = (2 /
    w)(sqrt(1 + z^2) - z)`` the stability limit of the Verlet kicks with damping (``z = c / (2 m
    w)``, ``c`` the Gershgorin damping bound of :func:`explicit_stiffness_bound`):

    - ``w_flat`` the largest frequency of the explicit structure plus the tread contact of every
      mass with the ground normal along its radius (:func:`explicit_omega_max` with the law's
      ``split_stiffness``, its friction coupling as the non-symmetric block it is; the tangential
      bristles then add to the belt's in-plane modes, the penalty to its soft radial ones);
    - ``w_any^2 = w_s^2 + k_c / m`` with the law's isotropic bound ``k_c`` (Weyl's bound for the
      sum), which holds for a ground normal in any direction (cleat flanks, walls).

    A law without ``split_stiffness`` uses ``safety h_lim(w_any)`` alone. Capped by
    ``max_substep``.
    """
    _, c, parts = explicit_stiffness_bound(layout, contact_law)
    m = layout.mass
    p = layout.params
    contact = None
    if contact_law.split_stiffness is not None:
        contact = tuple(float(layout.n_tip * k)
                        for k in contact_law.split_stiffness(p, layout.LF[sk.F_TIPAREA]))
    w_s, w_flat = _structure_omegas(layout, contact)
    h_any = _verlet_limit(math.sqrt(w_s ** 2 + parts["tread contact"] / m), c, m)
    if contact is None:
        h = p.safety * h_any
    else:
        h = min(p.safety * _verlet_limit(w_flat, c, m), ANY_ORIENTATION_MARGIN * h_any)
    return min(h, p.max_substep)


def substeps_for(layout: TireLayout, h_max: float, dt: float) -> int:
    """Number of substeps for a MuJoCo step ``dt`` given the stable substep ``h_max``.

    InputError when it would exceed :data:`MAX_SUBSTEPS` (names the stiffest element family).
    """
    if not (dt > 0.0 and math.isfinite(dt)):
        raise InputError("time step must be positive", key="dt", value=dt, allowed="> 0 s")
    n = max(1, math.ceil(dt / h_max * (1.0 - 1e-12)))
    if n > MAX_SUBSTEPS:
        from hsstm_mj.tire.contact_numba import get_contact_law
        _, _, parts = explicit_stiffness_bound(layout, get_contact_law(layout.params.law))
        worst = max(parts, key=parts.get)
        raise InputError(f"the tire would need {n} substeps per step of {dt:g} s (stable substep "
                         f"{h_max:.3g} s, stiffest part: {worst} {parts[worst]:.3g} N/m on a "
                         f"{layout.mass:.3g} kg mass)", source=layout.params.path, key=worst,
                         value=parts[worst], allowed=f"<= {MAX_SUBSTEPS} substeps per step")
    return n


def lateral_factor(layout: TireLayout, h: float) -> np.ndarray:
    """Factor of ``m I + beta S`` for the implicit lateral bending of a substep ``h``.

    ``S = Q^T Q`` with ``Q`` the circulant second difference of a strip (stencil 1 -4 6 -4 1),
    ``beta = theta^2 h^2 K_l + theta h C_l``: a constant cyclic pentadiagonal matrix, the same for
    every strip, factorised by :func:`hsstm_mj.tire.structure_numba.penta_factor_solve` once per strip
    (row planes, :func:`hsstm_mj.tire.structure_numba.row_planes`, as
    :func:`hsstm_mj.tire.structure_numba.strip_solves` takes them).
    """
    LF = layout.LF
    ns, ne = layout.n_seg, layout.n_elm
    th = LF[sk.F_THETA]
    beta = th * th * h * h * LF[sk.F_KLAT] + th * h * LF[sk.F_CLAT]
    W = sk.row_planes()
    for plane, value in ((sk.P_BD, layout.mass + 6.0 * beta), (sk.P_BE, -4.0 * beta),
                         (sk.P_BG, beta)):
        sk._plane_view(W, plane, ns, ne)[:] = value
    sk.penta_factor_solve(W, ns, ne)
    return W
