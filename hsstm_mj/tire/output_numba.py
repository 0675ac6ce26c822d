"""Numba kernel of the per-step output of :class:`~hsstm_mj.tire.model.HsstmTire`.

After the structure's step (:func:`hsstm_mj.tire.structure_numba.advance`), one call turns its
summary and the wheel's kinematics into everything the step reports: the rim pose at the end of
the step, the spindle wrench, the contact frame (centre, ground normal, effective rolling radius)
and the C-axis / W-axis components with the slip quantities
(:func:`hsstm_mj.coupling.frames_numba.wheel_output_frames`). The arithmetic is that of the former
NumPy / Python-float code, operation for operation (bit-identical results); one call replaces a few
dozen small NumPy operations per step.
"""
from __future__ import annotations

from numba import njit

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.tire import structure_numba as sk

#: output layout: rim centre and spin axis at the end of the step, spindle force and moment about
#: the wheel centre, contact centre, ground normal (world), effective rolling radius, then the
#: frames (layout of :func:`~hsstm_mj.coupling.frames_numba.wheel_output_frames` from ``O_FRAMES``)
O_RIM_CENTRE, O_RIM_AXIS, O_FORCE, O_MOMENT, O_CENTRE, O_NORMAL = 0, 3, 6, 9, 12, 15
O_RADIUS = 18
O_FRAMES = 19
N_STEP_OUT = O_FRAMES + fk.N_OUT_WHEEL


@njit(cache=True, error_model="numpy")
def step_output(summary, position, rotation, velocity, angular_velocity, dt, unloaded_radius,
                level_ground, v_eps, out):
    """Fill ``out`` (layout ``O_*``) from the structure's step ``summary`` (``S_*``) over ``dt``.

    Rim at the end of the step at the wheel's constant twist: ``c + v dt`` and spin axis
    ``e_y + (omega x e_y) dt``. Contact frame with contact (``S_NSUM > 0``): the force-weighted
    patch centroid, the mean ground normal and ``R_e = R_0 - (R_0 - R_loaded) / 3`` with the loaded
    radius ``(c_end - centre) . n``; with ``level_ground`` the normal is world ``z`` and the loaded
    radius the height of the rim over the centre. Without contact: the point ``R_0`` under the rim
    centre, ``z`` up and ``R_0``.
    """
    for q in range(3):
        out[O_RIM_CENTRE + q] = position[q] + velocity[q] * dt
        out[O_FORCE + q] = summary[sk.S_FX + q]
        out[O_MOMENT + q] = summary[sk.S_MX + q]
    ex, ey, ez = rotation[0, 1], rotation[1, 1], rotation[2, 1]
    wx, wy, wz = angular_velocity[0], angular_velocity[1], angular_velocity[2]
    out[O_RIM_AXIS] = ex + (wy * ez - wz * ey) * dt
    out[O_RIM_AXIS + 1] = ey + (wz * ex - wx * ez) * dt
    out[O_RIM_AXIS + 2] = ez + (wx * ey - wy * ex) * dt
    r0 = unloaded_radius
    if summary[sk.S_NSUM] > 0.0:
        for q in range(3):
            out[O_CENTRE + q] = summary[sk.S_CX + q]
        if level_ground:
            out[O_NORMAL], out[O_NORMAL + 1], out[O_NORMAL + 2] = 0.0, 0.0, 1.0
            loaded = out[O_RIM_CENTRE + 2] - out[O_CENTRE + 2]
        else:
            for q in range(3):
                out[O_NORMAL + q] = summary[sk.S_NX + q]
            loaded = ((out[O_RIM_CENTRE] - out[O_CENTRE]) * out[O_NORMAL]
                      + (out[O_RIM_CENTRE + 1] - out[O_CENTRE + 1]) * out[O_NORMAL + 1]
                      + (out[O_RIM_CENTRE + 2] - out[O_CENTRE + 2]) * out[O_NORMAL + 2])
        out[O_RADIUS] = r0 - (r0 - loaded) / 3.0
    else:
        out[O_NORMAL], out[O_NORMAL + 1], out[O_NORMAL + 2] = 0.0, 0.0, 1.0
        for q in range(3):
            out[O_CENTRE + q] = out[O_RIM_CENTRE + q] - r0 * out[O_NORMAL + q]
        out[O_RADIUS] = r0
    fk.wheel_output_frames(rotation, angular_velocity, out[O_NORMAL:O_NORMAL + 3],
                           out[O_FORCE:O_FORCE + 3], out[O_MOMENT:O_MOMENT + 3], position,
                           out[O_CENTRE:O_CENTRE + 3], velocity, out[O_RADIUS], v_eps,
                           out[O_FRAMES:])
