"""Numba kernel of :func:`hsstm_mj.coupling.interface.make_output`'s frame algebra.

Same definitions as the NumPy reference :func:`~hsstm_mj.coupling.interface.c_and_w_axes` and
:func:`~hsstm_mj.coupling.interface.slip_quantities` (SPEC section 0), fused into one call so the
per-step cost of the tire interface stays a few microseconds.
"""
from __future__ import annotations

import math

from numba import njit

#: output layout
O_FC, O_MC, O_FW, O_MW = 0, 3, 6, 9
O_KAPPA, O_ITERRA, O_ALPHA, O_CAMBER, O_VX, O_VY = 12, 13, 14, 15, 16, 17
N_OUT = 18
#: layout of :func:`wheel_output_frames`: that of :func:`output_frames`, then the spin rate
O_SPIN = 18
N_OUT_WHEEL = 19


@njit(cache=True, error_model="numpy")
def output_frames(spin_axis, normal, force, moment_centre, centre, contact, vel, spin_rate,
                  radius, v_eps, out):
    """Fill ``out`` with C-axis / W-axis wrench components and the slip quantities."""
    yn = math.sqrt(spin_axis[0] ** 2 + spin_axis[1] ** 2 + spin_axis[2] ** 2)
    y0, y1, y2 = spin_axis[0] / yn, spin_axis[1] / yn, spin_axis[2] / yn
    nn = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
    n0, n1, n2 = normal[0] / nn, normal[1] / nn, normal[2] / nn
    x0, x1, x2 = y1 * n2 - y2 * n1, y2 * n0 - y0 * n2, y0 * n1 - y1 * n0
    xn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if xn < 1e-9:
        x0, x1, x2 = 1.0 - n0 * n0, -n1 * n0, -n2 * n0
        xn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / xn, x1 / xn, x2 / xn
    zc0, zc1, zc2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    yw0, yw1, yw2 = n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0
    f0, f1, f2 = force[0], force[1], force[2]
    m0, m1, m2 = moment_centre[0], moment_centre[1], moment_centre[2]
    a0, a1, a2 = centre[0] - contact[0], centre[1] - contact[1], centre[2] - contact[2]
    mw0 = m0 + a1 * f2 - a2 * f1
    mw1 = m1 + a2 * f0 - a0 * f2
    mw2 = m2 + a0 * f1 - a1 * f0
    out[O_FC] = x0 * f0 + x1 * f1 + x2 * f2
    out[O_FC + 1] = y0 * f0 + y1 * f1 + y2 * f2
    out[O_FC + 2] = zc0 * f0 + zc1 * f1 + zc2 * f2
    out[O_MC] = x0 * m0 + x1 * m1 + x2 * m2
    out[O_MC + 1] = y0 * m0 + y1 * m1 + y2 * m2
    out[O_MC + 2] = zc0 * m0 + zc1 * m1 + zc2 * m2
    out[O_FW] = out[O_FC]
    out[O_FW + 1] = yw0 * f0 + yw1 * f1 + yw2 * f2
    out[O_FW + 2] = n0 * f0 + n1 * f1 + n2 * f2
    out[O_MW] = x0 * mw0 + x1 * mw1 + x2 * mw2
    out[O_MW + 1] = yw0 * mw0 + yw1 * mw1 + yw2 * mw2
    out[O_MW + 2] = n0 * mw0 + n1 * mw1 + n2 * mw2
    vx = x0 * vel[0] + x1 * vel[1] + x2 * vel[2]
    vy = y0 * vel[0] + y1 * vel[1] + y2 * vel[2]
    r_omega = radius * spin_rate
    out[O_KAPPA] = (r_omega - vx) / max(abs(vx), v_eps)
    out[O_ITERRA] = (r_omega - vx) / max(abs(r_omega), abs(vx), v_eps)
    out[O_ALPHA] = math.atan2(vy, abs(vx))
    out[O_CAMBER] = math.asin(min(1.0, max(-1.0, n0 * y0 + n1 * y1 + n2 * y2)))
    out[O_VX] = vx
    out[O_VY] = vy


@njit(cache=True, error_model="numpy")
def wheel_output_frames(rotation, angular_velocity, normal, force, moment_centre, centre, contact,
                        vel, radius, v_eps, out):
    """:func:`output_frames` of a wheel with body ``rotation`` (column 1 the spin axis) and
    ``angular_velocity``; ``out[O_SPIN]`` receives the spin rate ``Omega = omega . y`` (the
    :attr:`~hsstm_mj.coupling.interface.WheelState.spin_rate` of the wheel, same summation order).
    """
    spin_rate = (angular_velocity[0] * rotation[0, 1] + angular_velocity[1] * rotation[1, 1]
                 + angular_velocity[2] * rotation[2, 1])
    output_frames(rotation[:, 1], normal, force, moment_centre, centre, contact, vel, spin_rate,
                  radius, v_eps, out)
    out[O_SPIN] = spin_rate
