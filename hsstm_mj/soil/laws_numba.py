"""Soil constitutive laws as allocation-free numba kernels (per unit area, SI).

Every kernel takes ``soil``, the packed ``float64[:]`` vector of
:meth:`hsstm_mj.soil.params.SoilParams.packed` (indices in :mod:`hsstm_mj.soil.layout`), and
scalars. They are meant to be called from other ``@njit`` kernels (terrain grid, wheel contact) in
tight loops. :mod:`hsstm_mj.soil.laws_reference` is an independent NumPy version used by tests.

Geometry arguments
------------------
``b``     smaller dimension of the loaded area, or plate radius [m]          (Bekker, Reece)
``r_eq``  equivalent loading radius ``sqrt(A/pi)`` [m]                      (snow)
``d_h``   hydraulic diameter ``4A/L`` [m]                                   (muskeg)
Each is floored at :data:`GEOM_MIN` so a vanishing contact patch cannot produce ``inf``.

Multi-pass state of one node
----------------------------
``z_u`` [m], ``p_u`` [Pa]: sinkage and pressure where the last unloading began (0, 0 for virgin
soil), ``flag``: ``layout.FLAG_INTACT`` / ``layout.FLAG_FAILED`` (muskeg mat or snow ice layer
failed). ``z`` is always measured from the node's initial (virgin) surface, positive down.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.soil.layout import (
    FLAG_FAILED, FLAG_INTACT, I_AU, I_C, I_C_B, I_DAMPING, I_GAMMA, I_K0, I_K_PEAT, I_K_R,
    I_K_SHEAR, I_K_W, I_K_W_B, I_KC, I_KC_PRIME, I_KP, I_KP1_A, I_KP1_B, I_KP2_A, I_KP2_B,
    I_KPHI, I_KPHI_PRIME, I_KZ1_A, I_KZ1_B, I_KZ2_A, I_KZ2_B, I_MM, I_MU_CAP, I_N, I_NORMAL_LAW,
    I_P_ICE_FAIL, I_PHI, I_PHI_B, I_SHEAR_LAW, I_ZB, NORMAL_BEKKER, NORMAL_MUSKEG, NORMAL_REECE,
    NORMAL_SNOW, SHEAR_JANOSI, SHEAR_MUSKEG, SHEAR_SNOW,
)

#: Floor applied to ``b``, ``r_eq`` and ``d_h`` [m].
GEOM_MIN = 1.0e-3
#: Snow log-law regularisation: for ``1 - z/z_w < SNOW_DELTA`` the pressure continues on the
#: tangent line at ``z = z_w (1 - SNOW_DELTA)`` (value ``p_w ln(1/SNOW_DELTA)`` ~ 4.6 p_w, slope
#: ``p_w / (SNOW_DELTA z_w)``) instead of diverging at ``z_w``.
SNOW_DELTA = 1.0e-2
#: Floors for the snow fit parameters ``p_w`` [Pa] and ``z_w`` [m] (``k_p2`` may be negative).
SNOW_PW_MIN = 1.0
SNOW_ZW_MIN = 1.0e-4

_ONE_MINUS_INV_E = 1.0 - math.exp(-1.0)


@njit(cache=True, error_model="numpy")
def _snow_pressure(z, kp1, kp2, kz1, kz2, r):
    """Inverse of SPEC (154): ``p = -p_w ln(1 - z/z_w)``, (155)-(156), tangent-line regularised."""
    if z <= 0.0:
        return 0.0
    p_w = max(kp1 + r * kp2, SNOW_PW_MIN)
    z_w = max(kz1 + kz2 / r, SNOW_ZW_MIN)
    x = z / z_w
    if x < 1.0 - SNOW_DELTA:
        return -p_w * math.log1p(-x)
    z_star = z_w * (1.0 - SNOW_DELTA)
    return p_w * (-math.log(SNOW_DELTA)) + p_w / (SNOW_DELTA * z_w) * (z - z_star)


@njit(cache=True, error_model="numpy")
def _branch_pressure(soil, z, b, r_eq, d_h, flag):
    """Virgin pressure of the branch selected by ``flag`` (no branch switching)."""
    if z <= 0.0:
        return 0.0
    law = int(soil[I_NORMAL_LAW])
    if law == NORMAL_BEKKER:
        bb = max(b, GEOM_MIN)
        return (soil[I_KC] / bb + soil[I_KPHI]) * z ** soil[I_N]
    if law == NORMAL_REECE:
        bb = max(b, GEOM_MIN)
        return (soil[I_C] * soil[I_KC_PRIME] + soil[I_GAMMA] * bb * soil[I_KPHI_PRIME]) \
            * (z / bb) ** soil[I_N]
    if law == NORMAL_MUSKEG:
        if flag >= 0.5:
            return soil[I_K_PEAT] * z
        dh = max(d_h, GEOM_MIN)
        return soil[I_KP] * z + 4.0 * soil[I_MM] * z * z / dh
    # NORMAL_SNOW
    r = max(r_eq, GEOM_MIN)
    if flag >= 0.5:
        return _snow_pressure(z, soil[I_KP1_B], soil[I_KP2_B], soil[I_KZ1_B], soil[I_KZ2_B], r)
    return _snow_pressure(z, soil[I_KP1_A], soil[I_KP2_A], soil[I_KZ1_A], soil[I_KZ2_A], r)


@njit(cache=True, error_model="numpy")
def _switched_flag(soil, z, p, flag):
    """Branch switch: muskeg mat fails at ``z >= z_b``; snow ice fails at ``p >= p_ice_fail``."""
    if flag >= 0.5:
        return FLAG_FAILED
    law = int(soil[I_NORMAL_LAW])
    if law == NORMAL_MUSKEG and z >= soil[I_ZB]:
        return FLAG_FAILED
    if law == NORMAL_SNOW and p >= soil[I_P_ICE_FAIL]:
        return FLAG_FAILED
    return FLAG_INTACT


@njit(cache=True, error_model="numpy")
def unloading_stiffness(soil, z_u):
    """Unloading / reloading stiffness ``k_u = k_0 + A_u z_u`` [Pa/m], SPEC (158)."""
    return soil[I_K0] + soil[I_AU] * z_u


@njit(cache=True, error_model="numpy")
def effective_unloading_stiffness(soil, z_u, p_y):
    """``k_u = k_0 + A_u z_u`` (SPEC (158)), but never below the secant ``p_y / z_u``.

    Decision: with ``k_0 = 0`` (Table 10 soils) and a shallow ``z_u`` the printed line
    ``p_u - k_u (z_u - z)`` would still carry pressure at ``z = 0``, i.e. the soil would spring back
    above its virgin surface and push on a body that only touches that surface. The secant floor makes
    the unloading line end at ``(0, 0)`` instead: a shallow load rebounds fully elastically (no rut) and
    the pressure stays continuous. It is inactive as soon as ``k_0 + A_u z_u >= p_u / z_u``, which for
    the shipped soils happens from a few millimetres of sinkage on.
    """
    k_u = soil[I_K0] + soil[I_AU] * z_u
    if z_u > 0.0 and k_u * z_u < p_y:
        k_u = p_y / z_u
    return k_u


@njit(cache=True, error_model="numpy")
def plastic_sinkage(soil, z_u, p_u):
    """Permanent sinkage after unloading from ``(z_u, p_u)``: ``max(0, z_u - p_u/k_u)``, SPEC (157).

    ``k_u`` is :func:`effective_unloading_stiffness`; returns 0 for virgin soil.
    """
    return plastic_sinkage_k(soil[I_K0], soil[I_AU], z_u, p_u)


@njit(cache=True, error_model="numpy", inline="always")
def plastic_sinkage_k(k_0, a_u, z_u, p_u):
    """:func:`plastic_sinkage` from the scalars ``k_0``, ``A_u`` of the soil (for kernels that
    hoist them out of a node loop; passing the soil vector costs reference counts per call)."""
    k_u = k_0 + a_u * z_u
    if z_u > 0.0 and k_u * z_u < p_u:
        k_u = p_u / z_u
    if k_u <= 0.0:
        return 0.0
    return max(0.0, z_u - p_u / k_u)


@njit(cache=True, error_model="numpy", inline="always")
def bekker_multipass(sink, z_u, p_u, flag, kb, k_0, a_u, z_u_n, sink_n):
    """:func:`normal_pressure` of the Bekker law (SPEC (12)/(157)/(158)) from scalars, for the
    contact kernels that hoist the soil's constants and memoise the powers.

    ``kb = k_c / b + k_phi``; ``z_u_n = z_u ** n`` (read when ``z_u > 0``) and ``sink_n = sink ** n``
    (read when ``sink >= z_u``: the caller computes it only then); ``sink > 0``. The operations are
    those of :func:`normal_pressure` in the same order, so the pressure is the same bit for bit.
    Returns ``(p, z_u, p_u, flag, loaded)``: ``loaded`` when the node moved on along its virgin
    curve (the new state is ``(sink, p)``); otherwise the state is returned unchanged.
    """
    p = 0.0
    p_y = p_u
    p_vu = 0.0
    if z_u > 0.0:
        p_vu = kb * z_u_n
        if p_vu < p_y:
            p_y = p_vu
    k_u = k_0 + a_u * z_u
    if z_u > 0.0 and k_u * z_u < p_y:
        k_u = p_y / z_u
    if sink < z_u:
        if k_u > 0.0 and sink > z_u - p_y / k_u:
            p = p_y - k_u * (z_u - sink)
        return p, z_u, p_u, flag, False
    p = kb * sink_n
    if p_vu > p_y:  # stiffer geometry than when (z_u, p_u) was reached
        p = min(p, max(p_y + k_u * (sink - z_u), p * (p_y / p_vu)))
    f_new = FLAG_FAILED if flag >= 0.5 else FLAG_INTACT
    if f_new != flag:
        p = kb * sink_n
    return p, sink, p, f_new, True


@njit(cache=True, error_model="numpy")
def virgin_pressure(soil, z, b, r_eq, d_h, flag):
    """Pressure on the virgin loading curve at sinkage ``z``; returns ``(p, flag_new)``.

    Bekker SPEC (12)/(150) ``(k_c/b + k_phi) z^n``; Reece (19) ``(c k'_c + gamma b k'_phi)
    (z/b)^n``; muskeg (151) ``k_p z + 4 m_m z^2/D_h`` while the mat is intact, ``k_peat z`` once
    ``z >= z_b`` (SPEC decision); snow (154)-(156) inverted, ``p = -p_w ln(1 - z/z_w)`` with set A
    until ``p >= p_ice_fail``, then set B (SPEC decision), regularised near ``z_w`` (see
    :data:`SNOW_DELTA`). ``z <= 0`` gives 0.
    """
    p = _branch_pressure(soil, z, b, r_eq, d_h, flag)
    f = _switched_flag(soil, z, p, flag)
    if f != flag:
        p = _branch_pressure(soil, z, b, r_eq, d_h, f)
    return p, f


@njit(cache=True, error_model="numpy")
def normal_pressure(soil, z, z_u, p_u, flag, b, r_eq, d_h):
    """Multi-pass normal pressure, SPEC (13)/(157)/(158); returns ``(p, z_u, p_u, flag)``.

    Let ``p_y = min(p_u, p_v(z_u))`` with ``p_v`` the virgin curve of the current geometry
    (``p_y = p_u`` whenever the geometry has not changed) and ``k_u = k_0 + A_u z_u`` floored at the
    secant ``p_y / z_u`` (:func:`effective_unloading_stiffness`).

    * ``z <= z_u - p_y/k_u`` (above the rut): ``p = 0``, state unchanged.
    * ``z < z_u``: elastic unload / reload line ``p = p_y - k_u (z_u - z)``, state unchanged.
    * ``z >= z_u``: virgin loading, ``z_u, p_u <- z, p``.

    Geometry change between calls: if the current virgin curve at ``z_u`` lies *below* ``p_u``
    (larger contact now), the yield pressure is lowered to it (``p_y``), so the soil follows the
    current geometry's curve. If it lies *above* (smaller contact now), the pressure past ``z_u``
    is ``min(p_v(z), max(p_u + k_u (z - z_u), s p_v(z)))`` with ``s = p_u/p_v(z_u)``: elastic
    reloading that rejoins the current virgin curve, never softer than the virgin curve scaled
    through ``(z_u, p_u)``. Both keep ``p(z)`` continuous for a fixed geometry. A branch switch
    (muskeg mat or snow ice failure) is a deliberate jump to the failed branch.
    """
    p_y = p_u
    p_vu = 0.0
    if z_u > 0.0:
        p_vu = _branch_pressure(soil, z_u, b, r_eq, d_h, flag)
        if p_vu < p_y:
            p_y = p_vu
    k_u = effective_unloading_stiffness(soil, z_u, p_y)
    if z < z_u:
        if k_u <= 0.0 or z <= z_u - p_y / k_u:
            return 0.0, z_u, p_u, flag
        return p_y - k_u * (z_u - z), z_u, p_u, flag
    if z <= 0.0:
        return 0.0, z_u, p_u, flag
    p = _branch_pressure(soil, z, b, r_eq, d_h, flag)
    if p_vu > p_y:  # stiffer geometry than when (z_u, p_u) was reached
        reload = p_y + k_u * (z - z_u)
        scaled = p * (p_y / p_vu)
        p = min(p, max(reload, scaled))
    f = _switched_flag(soil, z, p, flag)
    if f != flag:
        p = _branch_pressure(soil, z, b, r_eq, d_h, f)
    return p, z, p, f


@njit(cache=True, error_model="numpy")
def shear_stress(soil, p, j, flag):
    """Shear stress magnitude [Pa] at normal pressure ``p`` and shear displacement ``|j|``.

    ``tau_max = c + p tan(phi)`` (SPEC (17)/(167)), capped to ``mu p`` when ``soil[I_MU_CAP] > 0``
    (27); ``p < 0`` is treated as 0. Janosi-Hanamoto (14)/(165): ``tau_max (1 - exp(-j/K))``.
    Muskeg (15)/(168): ``tau_max (j/K_w) exp(1 - j/K_w)`` (peak ``tau_max`` at ``j = K_w``).
    Snow (16)/(170) in Wong's form: ``tau_max K_r {1 + [1/(K_r (1 - 1/e)) - 1] exp(1 - j/K_w)}
    (1 - exp(-j/K_w))`` (``tau_max`` at ``j = K_w``, ``K_r tau_max`` as ``j -> inf``); after ice
    failure (``flag``) snow uses ``c_b, phi_b, K_w_b``. Whether a point is in contact is the
    caller's decision.
    """
    law = int(soil[I_SHEAR_LAW])
    c = soil[I_C]
    phi = soil[I_PHI]
    k_w = soil[I_K_W]
    if law == SHEAR_SNOW and flag >= 0.5:
        c = soil[I_C_B]
        phi = soil[I_PHI_B]
        k_w = soil[I_K_W_B]
    pe = max(p, 0.0)
    t_max = c + pe * math.tan(phi)
    mu = soil[I_MU_CAP]
    if mu > 0.0:
        t_max = min(t_max, mu * pe)
    jj = abs(j)
    if law == SHEAR_JANOSI:
        return -t_max * math.expm1(-jj / soil[I_K_SHEAR])
    x = jj / k_w
    if law == SHEAR_MUSKEG:
        return t_max * x * math.exp(1.0 - x)
    k_r = soil[I_K_R]
    return t_max * k_r * (1.0 + (1.0 / (k_r * _ONE_MINUS_INV_E) - 1.0) * math.exp(1.0 - x)) \
        * (-math.expm1(-x))


@njit(cache=True, error_model="numpy")
def damping_stress(soil, v_into_soil):
    """Normal damping stress ``C_ng v`` [Pa] while penetrating (``v > 0``), else 0, SPEC (160)."""
    if v_into_soil > 0.0:
        return soil[I_DAMPING] * v_into_soil
    return 0.0


@njit(cache=True, error_model="numpy")
def bulldozing_force_per_width(soil, z):
    """Passive-earth bulldozing force per unit width [N/m], SPEC (11), (25)-(26).

    ``0.5 gamma z^2 N_phi + 2 c z sqrt(N_phi)`` with ``N_phi = tan^2(45 deg + phi/2)``; 0 for
    ``z <= 0``.
    """
    if z <= 0.0:
        return 0.0
    t = math.tan(0.25 * math.pi + 0.5 * soil[I_PHI])
    return 0.5 * soil[I_GAMMA] * z * z * t * t + 2.0 * soil[I_C] * z * t


@njit(cache=True, error_model="numpy")
def normal_pressure_array(soil, z, z_u, p_u, flag, b, r_eq, d_h, out_p, out_z_u, out_p_u,
                          out_flag):
    """Apply :func:`normal_pressure` element-wise (all arrays 1-D, same length; geometry scalar)."""
    for i in range(z.shape[0]):
        p, zu, pu, f = normal_pressure(soil, z[i], z_u[i], p_u[i], flag[i], b, r_eq, d_h)
        out_p[i] = p
        out_z_u[i] = zu
        out_p_u[i] = pu
        out_flag[i] = f


@njit(cache=True, error_model="numpy")
def shear_stress_array(soil, p, j, flag, out_tau):
    """Apply :func:`shear_stress` element-wise (1-D arrays of equal length)."""
    for i in range(p.shape[0]):
        out_tau[i] = shear_stress(soil, p[i], j[i], flag[i])


def warmup(soil: np.ndarray) -> None:
    """Compile (or load from cache) every kernel for ``soil``'s types; cheap after the first call."""
    a = np.zeros(1)
    normal_pressure_array(soil, a, a, a, a, 0.1, 0.1, 0.1, a.copy(), a.copy(), a.copy(), a.copy())
    shear_stress_array(soil, a, a, a, a.copy())
    virgin_pressure(soil, 0.0, 0.1, 0.1, 0.1, 0.0)
    unloading_stiffness(soil, 0.0)
    plastic_sinkage(soil, 0.0, 0.0)
    damping_stress(soil, 0.0)
    bulldozing_force_per_width(soil, 0.0)
