"""Compiled step loop of the single-wheel rig with the rigid wheel (the rig's fast path).

One call advances many MuJoCo steps without returning to Python: ``mj_step1``, the wheel state
(``mj_objectVelocity``), the rigid-wheel contact kernel
(:func:`hsstm_mj.wheel.rigid_numba.rigid_wheel_step`) with the per-wheel bookkeeping of
:class:`hsstm_mj.wheel.rigid.RigidWheel`, the tire-output frames
(:func:`hsstm_mj.coupling.frames_numba.output_frames`), the spindle wrench moved to the body COM
(:func:`hsstm_mj.coupling.hook.wrench_at_com`), the rig's controllers and the logging of
:meth:`hsstm_mj.rigs.single_wheel.SingleWheelRigScenario._run_pass`, then ``mj_step2``. Every
expression is the Python path's, in the same order, so the two paths give the same numbers bit for
bit (``tests/rigs/test_rig_fast_path.py``). It returns to Python when the wheel needs terrain tiles
that are not allocated yet (:data:`NEED_REGION`; the Python side allocates them and calls again) and
on errors (the Python side raises the same exceptions as the Python path).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.coupling.mujoco_numba import OBJ_XBODY, mj_objectVelocity, mj_step1
from hsstm_mj.rigs import rig_control_numba as rc
from hsstm_mj.wheel import rigid_numba as rk

# configuration and state: the controllers' shared block (:mod:`hsstm_mj.rigs.rig_control_numba`),
# then this loop's entries
(I_BULLDOZING, I_FIELD_STEP, I_TILE, I_NX, I_NY) = range(rc.N_ICFG, rc.N_ICFG + 5)
N_ICFG = rc.N_ICFG + 5
(F_RADIUS, F_WIDTH, F_R_EFF, F_X_MIN, F_Y_MIN, F_SPACING, F_Z0_MAX) = range(rc.N_FCFG,
                                                                         rc.N_FCFG + 7)
N_FCFG = rc.N_FCFG + 7
S_PATCH_W, S_PATCH_L, S_PATCH_A = range(rc.N_FST, rc.N_FST + 3)
N_FST = rc.N_FST + 3
# integer state ``ist`` (J_PREV: which node buffer holds the previous step's nodes)
(J_STEP, J_K, J_N_PREV, J_PREV, J_PATCH, J_FIELD_COUNT, J_REGION, J_TI0, J_TI1, J_TJ0,
 J_TJ1) = range(11)
N_IST = 11

#: rows of the tire's extra channels in ``ext`` (the keys of RigidWheel's TireOutput.extra, in order)
EXTRA_NAMES = ("v_x", "v_y", "omega", "bulldozing_force", "patch_width", "patch_length",
               "contact_nodes", "law_b")
#: status codes besides the kernel's (-1 .. -4, :data:`hsstm_mj.wheel.rigid_numba.WORK_TOO_SMALL`)
DONE = 0
NEED_REGION = 1
SANK = -10


@njit(cache=True, error_model="numpy")
def rig_steps(m_ptr, d_ptr, n_end, pending, xpos, xmat, xipos, qpos, qvel, ctrl, xfrc, icfg, fcfg,
              fst, ist, slip_vals, toe_vals, camber_vals, chirp_f, chirp_d, arr, soil, wr, nodes_a,
              nodes_b, field, kout, memo, iw, fw, rim_j, rim_stamp, rim_clock, res, frames, rec,
              ext):
    """Advance the rig from step ``ist[J_STEP]`` to ``n_end`` (see the module docstring).

    ``pending``: ``mj_step1`` of the current step was already done (re-entry after
    :data:`NEED_REGION`). Returns :data:`DONE`, :data:`NEED_REGION` (after ``mj_step1``, before
    anything else of the step), :data:`SANK` (after the step) or the kernel's negative code.
    """
    wb = icfg[rc.I_WHEEL_BODY]
    dt = fcfg[rc.F_DT]
    radius = fcfg[F_RADIUS]
    width = fcfg[F_WIDTH]
    reach = radius + width
    tile = icfg[I_TILE]
    inv = 1.0 / fcfg[F_SPACING]
    nx = icfg[I_NX]
    ny = icfg[I_NY]
    every = icfg[rc.I_EVERY]
    n_log = icfg[rc.I_N_LOG]
    axis = np.empty(3)
    xaxis = np.empty(3)
    normal = np.array([0.0, 0.0, 1.0])
    while ist[J_STEP] < n_end:
        step = ist[J_STEP]
        t = fst[rc.S_TIME]
        if pending == 0:
            mj_step1(m_ptr, d_ptr)
        pending = 0
        # ---- the wheel's terrain region (TerrainGrid.ensure_region's cache test)
        if not rc.tiles_allocated(xpos[wb, 0], xpos[wb, 1], reach, fcfg[F_X_MIN], fcfg[F_Y_MIN],
                                  inv, nx, ny, tile, ist, J_REGION):
            return NEED_REGION
        # ---- wheel state (TireCoupling.wheel_state) and the rigid wheel (RigidWheel.step)
        mj_objectVelocity(m_ptr, d_ptr, OBJ_XBODY, wb, res.ctypes.data, 0)
        centre = xpos[wb]
        axis[0] = xmat[wb, 1]
        axis[1] = xmat[wb, 4]
        axis[2] = xmat[wb, 7]
        xaxis[0] = xmat[wb, 0]
        xaxis[1] = xmat[wb, 3]
        xaxis[2] = xmat[wb, 6]
        vel = res[3:6]
        omega = res[0:3]
        if ist[J_PATCH] == 1:
            w = fst[S_PATCH_W]
            length = fst[S_PATCH_L]
        else:
            w = width
            length = 0.5 * w
        area = w * length
        b = w
        r_eq = math.sqrt(area / math.pi)
        d_h = 4 * area / (2 * (w + length))
        record = step == icfg[I_FIELD_STEP]
        if ist[J_PREV] == 0:
            n = rk.rigid_wheel_step(arr, soil, centre, axis, xaxis, vel, omega, radius, width, b,
                                    r_eq, d_h, fcfg[F_Z0_MAX], dt, icfg[I_BULLDOZING] == 1, wr,
                                    nodes_a, ist[J_N_PREV], nodes_b, record, field, kout, memo, iw,
                                    fw, rim_j, rim_stamp, rim_clock)
        else:
            n = rk.rigid_wheel_step(arr, soil, centre, axis, xaxis, vel, omega, radius, width, b,
                                    r_eq, d_h, fcfg[F_Z0_MAX], dt, icfg[I_BULLDOZING] == 1, wr,
                                    nodes_b, ist[J_N_PREV], nodes_a, record, field, kout, memo, iw,
                                    fw, rim_j, rim_stamp, rim_clock)
        if n < 0:
            return n
        ist[J_PREV] = 1 - ist[J_PREV]
        ist[J_N_PREV] = n
        ist[J_FIELD_COUNT] = n if record else 0
        if n > 0:
            ist[J_PATCH] = 1
            fst[S_PATCH_W] = kout[rk.O_WIDTH]
            fst[S_PATCH_L] = kout[rk.O_LENGTH]
            fst[S_PATCH_A] = kout[rk.O_AREA]
            wr[rk.W_THETA1] = kout[rk.O_THETA1]
            wr[rk.W_THETA2] = kout[rk.O_THETA2]
        # ---- tire output frames (make_output)
        spin = omega[0] * axis[0] + omega[1] * axis[1] + omega[2] * axis[2]
        fk.output_frames(axis, normal, kout[0:3], kout[3:6], centre, kout[6:9], vel, spin,
                         fcfg[F_R_EFF], fcfg[rc.F_V_EPS], frames)
        rc.wrench_at_com(xfrc, wb, xipos, centre, kout[0:3], kout[3:6])
        # ---- controllers and logging (rig_control_numba)
        s_cmd, torque, v, om = rc.rig_controllers(
            ctrl, qvel, icfg, fcfg, fst, slip_vals, toe_vals, camber_vals, chirp_f, chirp_d, t,
            kout[2], frames[fk.O_ITERRA], frames[fk.O_KAPPA])
        kk = ist[J_K]
        if step % every == 0 and kk < n_log:
            rc.log_rig_channels(rec, kk, t, qpos, icfg, fcfg, frames, kout[0:3], s_cmd, torque, v,
                                om, centre[2], kout[rk.O_SINKAGE], kout[rk.O_AREA],
                                kout[rk.O_LENGTH], kout[rk.O_WIDTH], kout[rk.O_BULLDOZE])
            ext[0, kk] = frames[fk.O_VX]
            ext[1, kk] = frames[fk.O_VY]
            ext[2, kk] = spin
            ext[3, kk] = kout[rk.O_BULLDOZE]
            ext[4, kk] = kout[rk.O_WIDTH]
            ext[5, kk] = kout[rk.O_LENGTH]
            ext[6, kk] = kout[rk.O_NCONTACT]
            ext[7, kk] = b
            ist[J_K] = kk + 1
        if rc.end_step(m_ptr, d_ptr, fst, ist, J_STEP, step, t, qpos, icfg, fcfg):
            return SANK
    return DONE
