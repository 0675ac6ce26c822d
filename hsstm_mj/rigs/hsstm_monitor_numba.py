"""Numba kernel of the per-step contact diagnostics of the HSSTM tire in the rig.

:func:`monitor_step` is what :meth:`hsstm_mj.rigs.single_wheel.HsstmPassMonitor.update` runs after
every rig step (contact chatter, re-contacts and the tips' velocity consistency, defined in that
class's docstring); :meth:`~hsstm_mj.rigs.single_wheel.HsstmPassMonitor.update_reference` is its
NumPy reference (same counters, sums in another order). It reads the tire's arrays of the last
evaluation directly (tip kinematics, law outputs, tip rows), so no per-step copies are made.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.tire.structure_numba import O_CONTACT, O_NORMAL, T_ET, T_POS, T_VEL

# accumulator layout
(A_SQ_ERR, A_N_ERR, A_ENTRIES, A_CHATTER, A_CHATTER_FORCE, A_TOTAL_FORCE, A_RECONTACTS) = range(7)
N_ACC = 7


@njit(cache=True)
def monitor_step(tips, out, rows, n, phi, dt, pitch, active, loaded, last_phi, last_pos, acc):
    """Update the diagnostics with the tips of the last evaluation (the first ``n`` rows).

    ``phi`` [rad] is the wheel's rotation so far, ``pitch`` [rad] the tip pitch, ``active`` whether
    the steady window has started (the contact memory ``loaded`` / ``last_phi`` / ``last_pos``,
    per tip row, is kept up to date either way); ``acc`` (``N_ACC``) accumulates the window's sums.
    """
    if active:
        for a in range(n):
            if not out[a, O_CONTACT] > 0.0:
                continue
            r = rows[a]
            fn = out[a, O_NORMAL]
            acc[A_TOTAL_FORCE] += fn
            if loaded[r]:
                moved = 0.0
                law = 0.0
                for q in range(3):
                    e = tips[a, T_ET + q]
                    moved += (tips[a, T_POS + q] - last_pos[r, q]) * e
                    law += tips[a, T_VEL + q] * e
                acc[A_SQ_ERR] += (law - moved / dt) ** 2
                acc[A_N_ERR] += 1.0
            else:
                since = phi - last_phi[r]
                acc[A_ENTRIES] += 1.0
                if since < pitch:
                    acc[A_CHATTER] += 1.0
                    acc[A_CHATTER_FORCE] += fn
                elif since < math.pi:
                    acc[A_RECONTACTS] += 1.0
    for r in range(loaded.shape[0]):
        loaded[r] = False
    for a in range(n):
        if out[a, O_CONTACT] > 0.0:
            r = rows[a]
            loaded[r] = True
            last_phi[r] = phi
            for q in range(3):
                last_pos[r, q] = tips[a, T_POS + q]


@njit(cache=True)
def sample_belt(x, rim_centre, rim_axis, belt_radius, ylat, n_bins, sum_r, sum_y, count):
    """Add one sample of :meth:`~hsstm_mj.tire.model.HsstmTire.belt_deflection` to the angle
    bins: mass ``(i, j)`` goes to bin ``rint((angle + pi) / (2 pi / n_bins)) mod n_bins`` of
    column ``j``, in row-major order (as ``np.add.at`` would add them).

    ``x`` (n_seg n_elm, 3) are the belt masses, ``rim_centre`` / ``rim_axis`` the rim at the end of
    the step (:attr:`~hsstm_mj.tire.model.HsstmTire.rim_end`): with ``e_y`` the unit spin axis,
    ``x_C = normalise(e_y x z)`` and ``z_C = x_C x e_y``, a mass at ``r = x - c`` has the angle
    ``atan2(r . x_C, -r . z_C)`` from the downward vertical, the radial deflection
    ``belt_radius - hypot(r . x_C, r . z_C)`` and the lateral one ``r . e_y - ylat[j]``.
    """
    ne = ylat.shape[0]
    inv = 1.0 / math.sqrt(rim_axis[0] ** 2 + rim_axis[1] ** 2 + rim_axis[2] ** 2)
    eyx, eyy, eyz = rim_axis[0] * inv, rim_axis[1] * inv, rim_axis[2] * inv
    inv = 1.0 / math.sqrt(eyy * eyy + eyx * eyx)
    xcx, xcy = eyy * inv, -eyx * inv            # e_y x (0, 0, 1), normalised
    zcx, zcy, zcz = -eyz * xcy, xcx * eyz, xcx * eyy - xcy * eyx   # x_C x e_y
    dth = 2.0 * math.pi / n_bins
    for k in range(x.shape[0]):
        j = k % ne
        rx = x[k, 0] - rim_centre[0]
        ry = x[k, 1] - rim_centre[1]
        rz = x[k, 2] - rim_centre[2]
        a = rx * xcx + ry * xcy
        b = rx * zcx + ry * zcy + rz * zcz
        b_bin = int(np.rint((math.atan2(a, -b) + math.pi) / dth)) % n_bins
        sum_r[b_bin, j] += belt_radius - math.hypot(a, b)
        sum_y[b_bin, j] += rx * eyx + ry * eyy + rz * eyz - ylat[j]
        count[b_bin, j] += 1.0
