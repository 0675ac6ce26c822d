"""Contact-law kernels for the tread tips of the HSSTM tire, and their registry.

A contact law is an ``@njit`` function compiled with exactly
:data:`hsstm_mj.tire.structure_numba.CONTACT_LAW_SIG`::

    law(tips, rows, state, lpar, gcode, gpar, terrain, dt, out) -> None

called once per structure substep for the tips that can touch the ground (docs/tire_structure.md,
"Contact-law kernels", gives the column layouts). It reads the undeflected-tip kinematics and the
ground gap / normal below each tip in ``tips``, its own per-tip memory ``state[rows[a]]`` and its
parameters ``lpar`` (the ground itself stays reachable through ``gcode, gpar, terrain`` and
:func:`hsstm_mj.tire.ground_shapes.ground_query`), advances its state over ``dt`` (``dt = 0``:
evaluate only) and writes the force the ground applies to the tire through each bristle, plus patch
data, into ``out``. The structure adds those forces to the belt masses; it never looks inside.

Register a law with :func:`register_contact_law`; the model picks it by name (the tire file's
``contact.law``) or takes a :class:`ContactLaw` directly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit
from numba.experimental.function_type import _get_wrapper_address

from hsstm_mj.errors import InputError
from hsstm_mj.tire import structure_numba as sk

# parameter vector of the two rigid-ground laws
L_MU, L_KPEN, L_CPEN, L_VREG = range(4)
N_LPAR_RIGID = 4


@njit(cache=True, inline="always")
def friction_load(tips, a, gap, lpar):
    """The normal force friction scales with: the elastic part ``k_s (-gap)``, ``k_s = k_r k_p A /
    (k_r + k_p A)``, of the tip's penalty force (:func:`_normal_force`), without its damping.

    The damping ``c A (v . n)`` is reported to the structure (:func:`write_damping`), which
    integrates it implicitly at the velocity after the kick; the law only sees the velocity before
    it. Friction proportional to that estimate was first order in the substep and biased upwards
    (the one-sided penalty rectifies the tips' normal vibration while they slide): at 30 % slip the
    LTX's F_x was 1.22 mu F_z at the default 4 substeps, 24 % above its value at 32. With the
    elastic part it is 1.05 mu F_z, 5 % above the value at 32 (still first order, roughly halving
    with the substep; docs/tire_structure.md, "Tread friction and the normal damping")."""
    area = tips[a, sk.T_AREA]
    kp = lpar[L_KPEN] * area
    kr = tips[a, sk.T_KR]
    return -gap * (kr * kp / (kr + kp))


@njit(cache=True, inline="always")
def _normal_force(tips, a, elastic, nx, ny, nz, lpar):
    """Penalty normal force of one tip, SPEC (128): bristle radial spring in series with the ground.

    ``N = k_s (-gap) - c A (v . n)``, never negative, from its elastic part ``elastic = k_s (-gap)``
    (:func:`friction_load`, which the laws also need for friction).
    """
    gdot = tips[a, 3] * nx + tips[a, 4] * ny + tips[a, 5] * nz
    fn = elastic - lpar[L_CPEN] * tips[a, sk.T_AREA] * gdot
    return fn if fn > 0.0 else 0.0


@njit(cache=True, inline="always")
def _tangent_basis(tips, a, nx, ny, nz):
    """Ground-plane basis: ``t1`` = tip circumferential direction projected, ``t2 = n x t1``."""
    ex = tips[a, sk.T_ET]
    ey = tips[a, sk.T_ET + 1]
    ez = tips[a, sk.T_ET + 2]
    pr = ex * nx + ey * ny + ez * nz
    t1x = ex - pr * nx
    t1y = ey - pr * ny
    t1z = ez - pr * nz
    tn = math.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    t1x /= tn
    t1y /= tn
    t1z /= tn
    t2x = ny * t1z - nz * t1y
    t2y = nz * t1x - nx * t1z
    t2z = nx * t1y - ny * t1x
    return t1x, t1y, t1z, t2x, t2y, t2z


@njit(cache=True, inline="always")
def _no_contact(out, a, gap):
    for q in range(sk.N_OUTCOL):
        out[a, q] = 0.0
    out[a, sk.O_GAP] = gap


@njit(cache=True, inline="always")
def write_contact(out, a, fn, f1, f2, t1x, t1y, t1z, t2x, t2y, t2z, nx, ny, nz, area, gap,
                  cx, cy, cz):
    """Fill the output row of a tip in contact: force on the tire (normal ``fn`` along ``n`` plus
    the tangential ``f1 t1 + f2 t2``), pressure and shear stresses over ``area``, gap, contact
    point ``c`` and ground normal (the columns of docs/tire_structure.md)."""
    out[a, 0] = fn * nx + f1 * t1x + f2 * t2x
    out[a, 1] = fn * ny + f1 * t1y + f2 * t2y
    out[a, 2] = fn * nz + f1 * t1z + f2 * t2z
    out[a, sk.O_NORMAL] = fn
    out[a, sk.O_PRESSURE] = fn / area
    out[a, sk.O_SHEAR1] = f1 / area
    out[a, sk.O_SHEAR2] = f2 / area
    out[a, sk.O_GAP] = gap
    out[a, sk.O_CONTACT] = 1.0
    out[a, sk.O_POINT] = cx
    out[a, sk.O_POINT + 1] = cy
    out[a, sk.O_POINT + 2] = cz
    out[a, sk.O_GNORMAL] = nx
    out[a, sk.O_GNORMAL + 1] = ny
    out[a, sk.O_GNORMAL + 2] = nz


@njit(cache=True, inline="always")
def write_damping(out, a, c, dx, dy, dz, floor):
    """Report the viscous part ``-c (d . v_tip) d`` of the tip's force: coefficient ``c`` [N s/m],
    unit direction ``d`` and ``floor`` [N], the most the force along ``d`` can fall before the law
    clips it (a penalty law: its normal force). The structure then integrates it implicitly
    (trapezoidal, second order, no damping limit on the substep:
    ``structure_numba.implicit_contact_damping``)."""
    out[a, sk.O_DAMP] = c
    out[a, sk.O_DDIR] = dx
    out[a, sk.O_DDIR + 1] = dy
    out[a, sk.O_DDIR + 2] = dz
    out[a, sk.O_DFLOOR] = floor


@njit(sk.CONTACT_LAW_SIG, cache=True)
def rigid_bristle_coulomb(tips, rows, state, lpar, gcode, gpar, terrain, dt, out):
    """Rigid ground: penalty normal force and Coulomb friction regularised by the bristle.

    SPEC (50)-(51), (128)-(129). The tip sticks to the ground point where it landed (state columns
    0-2, column 3 = in contact); the bristle's longitudinal / lateral springs ``k_t, k_l`` carry
    ``F = k (s - p0)`` between that point and the undeflected tip ``p0``. When ``|F|`` exceeds
    ``mu N_e`` the tip slides: the stuck point is moved back onto the friction limit (return
    mapping), so ``|F| = mu N_e`` while sliding, opposite to the slip, with ``N_e`` the elastic part
    of the normal force (:func:`friction_load`). Rate-independent: ``dt`` is not needed.
    """
    mu = lpar[L_MU]
    for a in range(tips.shape[0]):
        r = rows[a]
        px = tips[a, 0]
        py = tips[a, 1]
        pz = tips[a, 2]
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
            for q in range(state.shape[1]):
                state[r, q] = 0.0
            continue
        t1x, t1y, t1z, t2x, t2y, t2z = _tangent_basis(tips, a, nx, ny, nz)
        # surface point below the undeflected tip
        sx = px - gap * nx
        sy = py - gap * ny
        sz = pz - gap * nz
        if state[r, 3] > 0.0:
            dx = state[r, 0] - px
            dy = state[r, 1] - py
            dz = state[r, 2] - pz
            d1 = dx * t1x + dy * t1y + dz * t1z
            d2 = dx * t2x + dy * t2y + dz * t2z
        else:
            d1 = 0.0
            d2 = 0.0
        kt = tips[a, sk.T_KT]
        kl = tips[a, sk.T_KL]
        f1 = kt * d1
        f2 = kl * d2
        ft = math.sqrt(f1 * f1 + f2 * f2)
        fmax = mu * fe
        if ft > fmax:
            sc = fmax / ft
            f1 *= sc
            f2 *= sc
            d1 = f1 / kt
            d2 = f2 / kl
        state[r, 0] = sx + d1 * t1x + d2 * t2x
        state[r, 1] = sy + d1 * t1y + d2 * t2y
        state[r, 2] = sz + d1 * t1z + d2 * t2z
        state[r, 3] = 1.0
        write_contact(out, a, fn, f1, f2, t1x, t1y, t1z, t2x, t2y, t2z, nx, ny, nz,
                      tips[a, sk.T_AREA], gap, state[r, 0], state[r, 1], state[r, 2])
        write_damping(out, a, lpar[L_CPEN] * tips[a, sk.T_AREA], nx, ny, nz, fn)


@njit(sk.CONTACT_LAW_SIG, cache=True)
def rigid_viscous_coulomb(tips, rows, state, lpar, gcode, gpar, terrain, dt, out):
    """Rigid ground: penalty normal force and velocity-regularised Coulomb friction.

    SPEC (128)-(129) with ``sgn`` replaced by ``v / sqrt(|v|^2 + v_reg^2)``: ``F_t = -mu N_e v_s /
    sqrt(|v_s|^2 + v_reg^2)`` with ``v_s`` the tangential velocity of the undeflected tip and
    ``N_e`` the elastic part of the normal force (:func:`friction_load`). No state
    (the bristle's tangential compliance is not used by this law).
    """
    mu = lpar[L_MU]
    vr2 = lpar[L_VREG] ** 2
    for a in range(tips.shape[0]):
        px = tips[a, 0]
        py = tips[a, 1]
        pz = tips[a, 2]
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
            continue
        t1x, t1y, t1z, t2x, t2y, t2z = _tangent_basis(tips, a, nx, ny, nz)
        vx = tips[a, 3]
        vy = tips[a, 4]
        vz = tips[a, 5]
        v1 = vx * t1x + vy * t1y + vz * t1z
        v2 = vx * t2x + vy * t2y + vz * t2z
        sc = -mu * fe / math.sqrt(v1 * v1 + v2 * v2 + vr2)
        f1 = sc * v1
        f2 = sc * v2
        write_contact(out, a, fn, f1, f2, t1x, t1y, t1z, t2x, t2y, t2z, nx, ny, nz,
                      tips[a, sk.T_AREA], gap, px - gap * nx, py - gap * ny, pz - gap * nz)
        write_damping(out, a, lpar[L_CPEN] * tips[a, sk.T_AREA], nx, ny, nz, fn)


def pack_rigid(params) -> np.ndarray:
    """Parameter vector of the rigid laws from a :class:`~hsstm_mj.tire.params.TireParams`."""
    v = np.zeros(N_LPAR_RIGID)
    v[L_MU] = params.mu
    v[L_KPEN] = params.k_penalty
    v[L_CPEN] = params.c_penalty
    v[L_VREG] = params.v_reg
    return v


@dataclass(frozen=True)
class ContactLaw:
    """A registered contact law: its kernel, its per-tip state width and its parameter packer.

    ``pack(tire_params) -> float64 array`` builds ``lpar``; ``max_stiffness(tire_params, tip_area)
    -> float`` bounds the tangent stiffness [N/m] one tip adds to its mass in any direction (for the
    substep choice); the optional ``split_stiffness(tire_params, tip_area) -> (k_normal,
    k_tangential[, k_coupling])`` gives the diagonal of the tip's Jacobian along the ground normal
    and in the ground plane and, optionally, its friction coupling (tangential force per normal
    displacement, ``mu k`` while sliding; entered non-symmetrically, as it is), which lets the
    substep use the structure's own directions (:func:`hsstm_mj.tire.structure.stable_substep`;
    ``None``: the isotropic bound alone). ``implicit_damping = True`` declares that the kernel
    reports all of its viscous force in the ``O_DAMP`` / ``O_DDIR`` columns (:func:`write_damping`):
    the structure integrates that part implicitly, so the substep needs no damping margin for the
    tread. Otherwise the substep keeps the margin of the penalty damping ``c_penalty`` per tip.
    """

    name: str
    kernel: Callable
    n_state: int
    pack: Callable
    max_stiffness: Callable
    split_stiffness: Callable | None = None
    implicit_damping: bool = False

    @property
    def address(self) -> int:
        """Address of the compiled kernel's C wrapper (what the structure calls)."""
        return _get_wrapper_address(self.kernel, sk.CONTACT_LAW_SIG)


_REGISTRY: dict[str, ContactLaw] = {}


def register_contact_law(name: str, kernel, n_state: int, pack, max_stiffness,
                         split_stiffness=None, implicit_damping: bool = False) -> ContactLaw:
    """Register (or replace) a contact law under ``name`` and return it (fields: :class:`ContactLaw`).

    ``kernel`` must be an ``@njit`` dispatcher compiled with exactly ``CONTACT_LAW_SIG`` (pass that
    signature to ``@njit``); anything else is refused, because the structure calls it through a
    raw function pointer.
    """
    sigs = getattr(kernel, "signatures", None)
    if sigs is None or sk.CONTACT_LAW_SIG.args not in [tuple(s) for s in sigs]:
        raise InputError("contact law must be @njit(CONTACT_LAW_SIG) compiled", key=name,
                         value=getattr(kernel, "__name__", kernel),
                         allowed="numba dispatcher with hsstm_mj.tire.structure_numba.CONTACT_LAW_SIG")
    if not (isinstance(n_state, int) and n_state >= 1):
        raise InputError("state width must be a positive integer", key=name, value=n_state)
    law = ContactLaw(name, kernel, n_state, pack, max_stiffness, split_stiffness,
                     bool(implicit_damping))
    _REGISTRY[name] = law
    return law


def get_contact_law(name: str) -> ContactLaw:
    """The law registered as ``name`` (InputError listing the known ones otherwise)."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise InputError("unknown contact law", key="contact.law", value=name,
                         allowed=", ".join(sorted(_REGISTRY))) from None


def _rigid_split(params, tip_area: float) -> tuple[float, float, float]:
    """Normal: the tread's radial spring in series with the penalty; tangential: the bristle;
    friction coupling ``mu k_normal`` (sliding)."""
    kp = params.k_penalty * tip_area
    kr = params.k_tread_radial * tip_area
    k_n = kr * kp / (kr + kp)
    return k_n, max(params.k_tread_long, params.k_tread_lat) * tip_area, params.mu * k_n


def _rigid_stiffness(params, tip_area: float) -> float:
    k_n, k_t, _ = _rigid_split(params, tip_area)
    return k_n + k_t


def _viscous_split(params, tip_area: float) -> tuple[float, float, float]:
    k_n, _, k_c = _rigid_split(params, tip_area)
    return k_n, 0.0, k_c


def _viscous_stiffness(params, tip_area: float) -> float:
    return _viscous_split(params, tip_area)[0]


register_contact_law("rigid_bristle_coulomb", rigid_bristle_coulomb, 4, pack_rigid,
                     _rigid_stiffness, _rigid_split, implicit_damping=True)
register_contact_law("rigid_viscous_coulomb", rigid_viscous_coulomb, 1, pack_rigid,
                     _viscous_stiffness, _viscous_split, implicit_damping=True)
