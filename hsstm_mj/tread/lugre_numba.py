"""Distributed LuGre brush friction as a tread contact law of the HSSTM tire (SPEC section 4).

Dissertation (141)-(149) with the friction function (143) / (171). Every tread tip of the HSSTM
structure is one bristle of the distributed brush; it carries its own deflection ``z`` (a world
vector in the local ground plane, the tip ``state`` columns 0-2) as it travels through the contact
patch with the belt. Following the tip (Lagrangian form) turns the transport term
``r |omega| dz/dlambda`` of (147) / (149) into the motion of the tip itself, so the per-tip ODE is
the lumped one, (142) / (148) without the transport term::

    dz_i/dt = s_i - sigma0_i |s| z_i / g_i(|s|),          i = 1 (longitudinal), 2 (lateral)
    g(v)    = mu_c + (mu_s - mu_c) exp(-|v / v_s|^a),      g_1 = g, g_2 = r_y g
    F_i     = -(sigma0_i z_i + sigma1_i dz_i/dt + sigma2_i s_i) F_n

with ``s`` the sliding velocity of the undeflected tip over the (fixed) ground projected on the
ground plane, taken from the tip's displacement since the previous call over ``dt`` (the tip
follows the belt's local frame; the structure's tip velocity is a mid-substep value that also turns
the tread thickness with the rim where the belt is flat, which made a free-rolling tire roll at its
tip radius; it is used only on a tip's first call in contact and for ``dt = 0``) (``s = -v_r`` of (141): the force on the tire opposes the sliding), ``F_n`` the elastic part
``k_s (-gap)`` of the tip's penalty normal force (SPEC (128), without its damping, as in the rigid
laws: ``contact_numba.friction_load``) and ``r_y`` an optional lateral /
longitudinal friction ratio (anisotropic brush, docs/lugre.md "Decisions"). A tip that leaves the
ground has its ``z`` reset to zero, so every bristle enters the patch undeflected (the boundary
condition ``z(0, t) = 0`` of (147)).

Update over a substep ``h`` (``s`` frozen over the substep): the ODE is linear in ``z`` with the rate
``theta_i = sigma0_i |s| / g_i >= 0``, solved exactly:
``z_i(h) = z_i(0) exp(-theta_i h) + s_i h phi(theta_i h)``, ``phi(x) = (1 - exp(-x)) / x``. This is
unconditionally stable and bounded (``|z_i| <= g_i / sigma0_i`` is invariant), so the structure's
substep only has to respect the tangent stiffness ``sigma0 F_n`` (and the bristle damping
``sigma1 F_n``) on the belt masses, given by :func:`lugre_max_stiffness`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.contact_numba import (_no_contact, _normal_force, _tangent_basis, friction_load,
                                         register_contact_law, write_contact,
                                         write_damping)

# parameter vector: slots 1-2 are the penalty normal force of the rigid laws (read by _normal_force)
(LG_MUC, LG_KPEN, LG_CPEN, LG_MUS, LG_VS, LG_ALPHA, LG_S0X, LG_S0Y, LG_S1X, LG_S1Y, LG_S2X,
 LG_S2Y, LG_RY) = range(13)
N_LPAR_LUGRE = 13
#: per-tip state: bristle deflection vector (world, in the ground plane, columns 0-2), the tip
#: position at the last committed call (columns 3-5) and whether it is set (column 6)
N_STATE_LUGRE = 7
LS_POS, LS_HAVE = 3, 6


@njit(cache=True, inline="always")
def stribeck_g(v, mu_c, mu_s, v_s, a):
    """Friction function ``g(v) = mu_c + (mu_s - mu_c) exp(-|v / v_s|^a)``, dissertation (143)/(171)."""
    return mu_c + (mu_s - mu_c) * math.exp(-math.pow(abs(v) / v_s, a))


@njit(cache=True, inline="always")
def lugre_bristle(z, s, sabs, g, sigma0, sigma1, sigma2, dt):
    """Exact update of one bristle component over ``dt`` and its force coefficient.

    Dissertation (142)/(148) per tip: returns ``(z_new, mu)`` with ``mu = sigma0 z + sigma1 dz/dt +
    sigma2 s`` evaluated at the end of the substep (``F = -mu F_n``).
    """
    theta = sigma0 * sabs / g
    if dt > 0.0:
        # exp(-x) = 1 + expm1(-x) and phi(x) = (1 - exp(-x)) / x from one expm1 (phi by its
        # series near 0, no cancellation)
        x = theta * dt
        em = math.expm1(-x)
        ph = 1.0 - 0.5 * x if x < 1.0e-8 else -em / x
        z = z * (1.0 + em) + s * dt * ph
    zdot = s - theta * z
    return z, sigma0 * z + sigma1 * zdot + sigma2 * s


@njit(sk.CONTACT_LAW_SIG, cache=True)
def lugre_brush(tips, rows, state, lpar, gcode, gpar, terrain, dt, out):
    """Rigid ground: penalty normal force and distributed LuGre brush friction per tread tip.

    Dissertation (141)-(149), (171); see the module docstring for the equations and the update.
    State columns 0-2: bristle deflection (world vector); re-projected on the current ground plane
    every call, so a turning tip or a changing road normal carries the deflection along.
    """
    mu_c = lpar[LG_MUC]
    mu_s = lpar[LG_MUS]
    v_s = lpar[LG_VS]
    a_exp = lpar[LG_ALPHA]
    ry = lpar[LG_RY]
    for a in range(tips.shape[0]):
        r = rows[a]
        gap = tips[a, sk.T_GAP]
        nx = tips[a, sk.T_GNORMAL]
        ny = tips[a, sk.T_GNORMAL + 1]
        nz = tips[a, sk.T_GNORMAL + 2]
        fe = 0.0
        fn = 0.0
        if gap < 0.0:
            fe = friction_load(tips, a, gap, lpar)
            fn = _normal_force(tips, a, fe, nx, ny, nz, lpar)
        if not (fn > 0.0):
            _no_contact(out, a, gap)
            for q in range(N_STATE_LUGRE):
                state[r, q] = 0.0
            continue
        t1x, t1y, t1z, t2x, t2y, t2z = _tangent_basis(tips, a, nx, ny, nz)
        if dt > 0.0 and state[r, LS_HAVE] > 0.0:
            vx = (tips[a, 0] - state[r, LS_POS]) / dt
            vy = (tips[a, 1] - state[r, LS_POS + 1]) / dt
            vz = (tips[a, 2] - state[r, LS_POS + 2]) / dt
        else:
            vx = tips[a, sk.T_VEL]
            vy = tips[a, sk.T_VEL + 1]
            vz = tips[a, sk.T_VEL + 2]
        s1 = vx * t1x + vy * t1y + vz * t1z
        s2 = vx * t2x + vy * t2y + vz * t2z
        sabs = math.sqrt(s1 * s1 + s2 * s2)
        g = stribeck_g(sabs, mu_c, mu_s, v_s, a_exp)
        z1 = state[r, 0] * t1x + state[r, 1] * t1y + state[r, 2] * t1z
        z2 = state[r, 0] * t2x + state[r, 1] * t2y + state[r, 2] * t2z
        z1, m1 = lugre_bristle(z1, s1, sabs, g, lpar[LG_S0X], lpar[LG_S1X], lpar[LG_S2X], dt)
        z2, m2 = lugre_bristle(z2, s2, sabs, ry * g, lpar[LG_S0Y], lpar[LG_S1Y], lpar[LG_S2Y], dt)
        state[r, 0] = z1 * t1x + z2 * t2x
        state[r, 1] = z1 * t1y + z2 * t2y
        state[r, 2] = z1 * t1z + z2 * t2z
        if dt > 0.0:
            state[r, LS_POS] = tips[a, 0]
            state[r, LS_POS + 1] = tips[a, 1]
            state[r, LS_POS + 2] = tips[a, 2]
            state[r, LS_HAVE] = 1.0
        f1 = -m1 * fe
        f2 = -m2 * fe
        write_contact(out, a, fn, f1, f2, t1x, t1y, t1z, t2x, t2y, t2z, nx, ny, nz,
                      tips[a, sk.T_AREA], gap, tips[a, 0] - gap * nx, tips[a, 1] - gap * ny,
                      tips[a, 2] - gap * nz)
        write_damping(out, a, lpar[LG_CPEN] * tips[a, sk.T_AREA], nx, ny, nz, fn)


#: Stribeck parameters used when none are given: the fit of the brush to the TVD3 reference tyre's
#: Magic Formula F_x(kappa), F_y(alpha) at FNOMIN = 4000 N, 5 m/s (hsstm_mj.tread.lugre
#: ``fit_lugre_to_magic_formula(load_reference_tire(), 4000.0)``; tests/tread/test_lugre.py
#: recomputes it). sigma1 = 0: it does not show in steady state and adds bristle damping.
DEFAULT_STRIBECK = {"mu_c": 0.93626, "mu_s": 1.67615, "v_s": 0.74694, "alpha": 1.58115,
                    "sigma2": 0.01, "r_y": 0.94065}
#: tip pressure bound, as a multiple of the inflation pressure, for the substep's stiffness bound
PRESSURE_BOUND_FACTOR = 3.0


def lugre_vector(params, *, mu_c, mu_s, v_s, alpha, sigma0_x=None, sigma0_y=None, sigma1_x=0.0,
                 sigma1_y=0.0, sigma2_x=0.0, sigma2_y=None, r_y=1.0) -> np.ndarray:
    """The kernel's parameter vector for a tire (penalty values from its file).

    ``sigma0_* = None``: the tire file's tread stiffness per area over the inflation pressure,
    ``k_tread_long / p`` and ``k_tread_lat / p`` [1/m], so that ``sigma0 F_n`` equals the bristle
    spring ``k_tread A`` of the rigid laws when the tip pressure is the inflation pressure.
    ``sigma2_y = None``: same as ``sigma2_x``.
    """
    v = np.zeros(N_LPAR_LUGRE)
    v[LG_MUC] = mu_c
    v[LG_KPEN] = params.k_penalty
    v[LG_CPEN] = params.c_penalty
    v[LG_MUS] = mu_s
    v[LG_VS] = v_s
    v[LG_ALPHA] = alpha
    v[LG_S0X] = params.k_tread_long / params.pressure if sigma0_x is None else sigma0_x
    v[LG_S0Y] = params.k_tread_lat / params.pressure if sigma0_y is None else sigma0_y
    v[LG_S1X] = sigma1_x
    v[LG_S1Y] = sigma1_y
    v[LG_S2X] = sigma2_x
    v[LG_S2Y] = sigma2_x if sigma2_y is None else sigma2_y
    v[LG_RY] = r_y
    return v


def pack_lugre(params) -> np.ndarray:
    """Default parameter vector of the registered ``"lugre"`` law (:data:`DEFAULT_STRIBECK`)."""
    d = DEFAULT_STRIBECK
    return lugre_vector(params, mu_c=d["mu_c"], mu_s=d["mu_s"], v_s=d["v_s"], alpha=d["alpha"],
                        sigma2_x=d["sigma2"], r_y=d["r_y"])


def _stiffness_terms(params, tip_area: float, lpar: np.ndarray | None):
    """``(k_s, mu_max, sigma0_max F_max + (sigma1_max F_max)^2 / m_tip)``."""
    v = pack_lugre(params) if lpar is None else lpar
    kp = params.k_penalty * tip_area
    kr = params.k_tread_radial * tip_area
    ks = kr * kp / (kr + kp)
    mu_max = max(v[LG_MUC], v[LG_MUS]) * max(1.0, v[LG_RY])
    f_max = PRESSURE_BOUND_FACTOR * params.pressure * tip_area
    k_t = max(v[LG_S0X], v[LG_S0Y]) * f_max
    c_t = max(v[LG_S1X], v[LG_S1Y]) * f_max
    n_tip = params.n_tread_circ * params.n_tread_lat
    m_tip = params.belt_mass / (params.n_seg * params.n_elm * n_tip)
    return ks, mu_max, k_t + c_t * c_t / m_tip


def lugre_max_stiffness(params, tip_area: float, lpar: np.ndarray | None = None) -> float:
    """Tangent stiffness bound [N/m] one tip adds to its belt mass in any direction (substep).

    Normal: the series penalty spring ``k_s`` plus its coupling into friction, ``k_s sqrt(1 +
    mu_max^2)``; tangential: ``sigma0_max F_max`` with ``F_max`` = :data:`PRESSURE_BOUND_FACTOR` x
    inflation pressure x tip area; the bristle damping ``c = sigma1_max F_max`` enters as the
    stiffness with the same explicit limit on the tip's share of the mass, ``c^2 / m_tip``.
    """
    ks, mu_max, k_tangential = _stiffness_terms(params, tip_area, lpar)
    return ks * math.sqrt(1.0 + mu_max * mu_max) + k_tangential


def lugre_split_stiffness(params, tip_area: float, lpar: np.ndarray | None = None
                          ) -> tuple[float, float, float]:
    """The tip's Jacobian for the flat-contact frequency of the substep choice: along the ground
    normal the series penalty spring ``k_s``, in the ground plane ``sigma0_max F_max`` (with the
    bristle damping's ``(sigma1_max F_max)^2 / m_tip``, as in :func:`lugre_max_stiffness`), and the
    friction coupling ``mu_max k_s`` (normal displacement -> tangential force), which
    :func:`hsstm_mj.tire.structure.stable_substep` enters as the non-symmetric entry it is.

    (Until 2026-12-25 the coupling was added to the normal and the in-plane parts as if it were
    symmetric: 6380 rad/s instead of 4883 for the LTX, 5 substeps per 1 ms instead of 4.)"""
    ks, mu_max, k_tangential = _stiffness_terms(params, tip_area, lpar)
    return ks, k_tangential, mu_max * ks


LUGRE_LAW = register_contact_law("lugre", lugre_brush, N_STATE_LUGRE, pack_lugre,
                                 lugre_max_stiffness, lugre_split_stiffness,
                                 implicit_damping=True)
