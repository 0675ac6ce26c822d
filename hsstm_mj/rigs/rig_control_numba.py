"""What the single-wheel rig's compiled loops share: controllers, channel log, wheel state, COM
wrench, terrain-region test and the end of a step.

The fast paths of :meth:`hsstm_mj.rigs.single_wheel.SingleWheelRigScenario._run_pass` (the rigid
wheel's :mod:`hsstm_mj.rigs.single_wheel_numba`, the HSSTM tire's
:mod:`hsstm_mj.rigs.hsstm_rig_numba` and the Magic Formula tyre's
:mod:`hsstm_mj.rigs.mf_rig_numba`) run the same controllers (carriage speed ramp, dead-weight or PI
load control, toe / camber / slip schedules, wheel-speed servo or slip PID) and log the same
channels. Their configuration and state arrays start with the block laid out here; each loop
appends its own entries after ``N_ICFG`` / ``N_FCFG`` / ``N_FST``. Every expression is the Python
path's, in the same order (bit-identical results); the functions are inlined into the loops.
"""
from __future__ import annotations

import math

from numba import njit

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.coupling.mujoco_numba import OBJ_XBODY, mj_objectVelocity, mj_step2

# integer configuration (shared block)
(I_WHEEL_BODY, I_DOF_X, I_DOF_Z, I_DOF_SPIN, I_ACT_SPEED, I_ACT_LOAD, I_ACT_TOE, I_ACT_CAMBER,
 I_ACT_TORQUE, I_ACT_SERVO, I_EVERY, I_N_LOG, I_CONTROL, I_DEFINITION, I_LOAD_ACTIVE, I_SLIP_KIND,
 I_TOE_KIND, I_CAMBER_KIND) = range(18)
N_ICFG = 18
# float configuration (shared block)
(F_DT, F_T_SETTLE, F_T_RUN, F_T_END, F_ACCEL, F_V_SET, F_W, F_M_VERT, F_GRAV, F_LOAD_KP, F_LOAD_KI,
 F_KV, F_KP, F_KI, F_KD, F_R_RIG, F_SLIP_VALUE, F_SLIP_STEP, F_TOE_VALUE, F_TOE_STEP,
 F_CAMBER_VALUE, F_CAMBER_STEP, F_UX, F_UY, F_V_EPS) = range(25)
N_FCFG = 25
# float state (shared block): rig time, PID integral and last error, load-control integral
S_TIME, S_PID_I, S_PID_E, S_LOAD_I = range(4)
N_FST = 4

CONTROL_PID, CONTROL_SERVO, CONTROL_FREE = 0, 1, 2
SCHEDULE_CODES = {"constant": 0, "steps": 1, "ramp": 2, "chirp": 3}
#: the rig's channels, in the rows of ``rec`` (the order of ``_run_pass``)
CHANNELS = ("time", "x", "speed", "Fx", "Fy", "Fz", "Mx", "My", "Mz", "torque", "omega",
            "slip_terra", "slip_ratio", "slip_angle", "camber", "sinkage", "patch_area",
            "patch_length", "patch_width", "slip_command", "load_command", "bulldozing_force",
            "wheel_z", "Fz_world", "F_travel", "F_across")


@njit(cache=True, error_model="numpy")
def schedule_value(kind, value, values, step_s, t, t0, t1, chirp_f, chirp_d):
    """:func:`hsstm_mj.rigs.single_wheel.schedule_value` (``kind`` from :data:`SCHEDULE_CODES`)."""
    if kind == 0:
        return value
    if kind == 1:
        k = min(int(max(t - t0, 0.0) // step_s), len(values) - 1)
        return values[k]
    if kind == 3:
        tau = t - t0
        start = 0.0
        for q in range(chirp_f.shape[0]):
            d = chirp_d[q]
            if start <= tau < start + d:
                return value * math.sin(2.0 * math.pi * chirp_f[q] * (tau - start))
            start += d
        return 0.0
    u = min(max((t - t0) / max(t1 - t0, 1e-9), 0.0), 1.0) * (len(values) - 1)
    k = min(int(u), len(values) - 2)
    return values[k] + (u - k) * (values[k + 1] - values[k])


@njit(cache=True, error_model="numpy", inline="always")
def rig_controllers(ctrl, qvel, icfg, fcfg, fst, slip_vals, toe_vals, camber_vals, chirp_f,
                    chirp_d, t, wheel_load, slip_terra, slip_kappa):
    """The rig's controllers at time ``t`` (``controllers`` of ``_run_pass``): writes ``ctrl``,
    advances the integrators in ``fst``; ``wheel_load`` [N] is the tire's vertical force (world),
    ``slip_terra`` / ``slip_kappa`` its measured slips. Returns ``(slip command, spindle torque,
    carriage speed, wheel spin rate)``."""
    dt = fcfg[F_DT]
    W = fcfg[F_W]
    r_w = fcfg[F_R_RIG]
    t_settle = fcfg[F_T_SETTLE]
    t_run = fcfg[F_T_RUN]
    t_end = fcfg[F_T_END]
    v_cmd = 0.0 if t < t_settle else fcfg[F_V_SET] * min(1.0, (t - t_settle) / max(
        fcfg[F_ACCEL], 1e-9))
    ctrl[icfg[I_ACT_SPEED]] = v_cmd
    u = -(W - fcfg[F_M_VERT] * fcfg[F_GRAV])
    if icfg[I_LOAD_ACTIVE] == 1:
        err = (W - wheel_load) / W
        fst[S_LOAD_I] += err * dt
        u -= W * (fcfg[F_LOAD_KP] * err + fcfg[F_LOAD_KI] * fst[S_LOAD_I])
    ctrl[icfg[I_ACT_LOAD]] = u
    ctrl[icfg[I_ACT_TOE]] = math.radians(schedule_value(
        icfg[I_TOE_KIND], fcfg[F_TOE_VALUE], toe_vals, fcfg[F_TOE_STEP], t, t_run, t_end,
        chirp_f, chirp_d))
    ctrl[icfg[I_ACT_CAMBER]] = math.radians(schedule_value(
        icfg[I_CAMBER_KIND], fcfg[F_CAMBER_VALUE], camber_vals, fcfg[F_CAMBER_STEP], t, t_run,
        t_end, chirp_f, chirp_d))
    s_cmd = schedule_value(icfg[I_SLIP_KIND], fcfg[F_SLIP_VALUE], slip_vals, fcfg[F_SLIP_STEP],
                           t, t_run, t_end, chirp_f, chirp_d)
    v = qvel[icfg[I_DOF_X]]
    om = qvel[icfg[I_DOF_SPIN]]
    torque = 0.0
    control = icfg[I_CONTROL]
    if control == CONTROL_SERVO:
        if icfg[I_DEFINITION] == 0:
            w_cmd = v / (r_w * (1.0 - s_cmd)) if s_cmd >= 0 else v * (1.0 + s_cmd) / r_w
        else:
            w_cmd = v * (1.0 + s_cmd) / r_w
        ctrl[icfg[I_ACT_SERVO]] = w_cmd
        torque = fcfg[F_KV] * (w_cmd - om)
    elif control == CONTROL_PID and t >= t_settle:
        s_meas = slip_terra if icfg[I_DEFINITION] == 0 else slip_kappa
        e = s_cmd - s_meas
        if icfg[I_DEFINITION] == 1:    # kappa: act on the slip-velocity error (_run_pass)
            e *= max(abs(v), fcfg[F_V_EPS]) / max(fcfg[F_V_SET], fcfg[F_V_EPS])
        fst[S_PID_I] += e * dt
        de = (e - fst[S_PID_E]) / dt
        fst[S_PID_E] = e
        torque = fcfg[F_KP] * e + fcfg[F_KI] * fst[S_PID_I] + fcfg[F_KD] * de
        ctrl[icfg[I_ACT_TORQUE]] = torque
    return s_cmd, torque, v, om


@njit(cache=True, error_model="numpy", inline="always")
def log_rig_channels(rec, kk, t, qpos, icfg, fcfg, frames, force_world, s_cmd, torque, v, om,
                     wheel_z, sinkage, patch_area, patch_length, patch_width, bulldozing):
    """Column ``kk`` of ``rec`` (rows :data:`CHANNELS`): the rig's state, the tire's W-axis
    wrench and slips from its output ``frames`` (:mod:`hsstm_mj.coupling.frames_numba`), its
    world force ``force_world`` and the tire-specific channels."""
    rec[0, kk] = t
    rec[1, kk] = qpos[icfg[I_DOF_X]]
    rec[2, kk] = v
    for q in range(6):
        rec[3 + q, kk] = frames[fk.O_FW + q]
    rec[9, kk] = torque
    rec[10, kk] = om
    rec[11, kk] = frames[fk.O_ITERRA]
    rec[12, kk] = frames[fk.O_KAPPA]
    rec[13, kk] = frames[fk.O_ALPHA]
    rec[14, kk] = frames[fk.O_CAMBER]
    rec[15, kk] = sinkage
    rec[16, kk] = patch_area
    rec[17, kk] = patch_length
    rec[18, kk] = patch_width
    rec[19, kk] = s_cmd
    rec[20, kk] = fcfg[F_W]
    rec[21, kk] = bulldozing
    rec[22, kk] = wheel_z
    fx, fy = force_world[0], force_world[1]
    rec[23, kk] = force_world[2]
    rec[24, kk] = fx * fcfg[F_UX] + fy * fcfg[F_UY]
    rec[25, kk] = fy * fcfg[F_UX] - fx * fcfg[F_UY]


@njit(cache=True, error_model="numpy", inline="always")
def tiles_allocated(cx, cy, reach, x_min, y_min, inv_spacing, nx, ny, tile, ist, j_block):
    """The cache test of :meth:`hsstm_mj.terrain.grid.TerrainGrid.ensure_region` for the square
    ``(cx, cy) +- reach`` [m] on a grid with node (0, 0) at ``(x_min, y_min)``: True when its nodes
    (clamped to the ``nx x ny`` grid, one node of margin) lie in tiles of the allocated block
    ``ist[j_block + 1:j_block + 5]`` = ``(ti0, ti1, tj0, tj1)`` (``ist[j_block] == 1`` when
    there is one), i.e. when ``ensure_region`` would return without allocating."""
    i0 = max(0, int(math.floor((cx - reach - x_min) * inv_spacing)) - 1)
    i1 = min(nx - 1, int(math.ceil((cx + reach - x_min) * inv_spacing)) + 1)
    j0 = max(0, int(math.floor((cy - reach - y_min) * inv_spacing)) - 1)
    j1 = min(ny - 1, int(math.ceil((cy + reach - y_min) * inv_spacing)) + 1)
    if i1 < i0 or j1 < j0:
        return True
    return (ist[j_block] == 1 and i0 // tile >= ist[j_block + 1] and i1 // tile <= ist[j_block + 2]
            and j0 // tile >= ist[j_block + 3] and j1 // tile <= ist[j_block + 4])


@njit(cache=True, error_model="numpy", inline="always")
def wrench_at_com(xfrc, body, xipos, centre, force, moment):
    """``xfrc_applied[body]``: the wheel-centre wrench moved to the body COM,
    ``T = M + (centre - xipos) x F`` (:func:`hsstm_mj.coupling.hook.wrench_at_com`)."""
    fx, fy, fz = force[0], force[1], force[2]
    ax_ = centre[0] - xipos[body, 0]
    ay_ = centre[1] - xipos[body, 1]
    az_ = centre[2] - xipos[body, 2]
    xfrc[body, 0] = fx
    xfrc[body, 1] = fy
    xfrc[body, 2] = fz
    xfrc[body, 3] = moment[0] + ay_ * fz - az_ * fy
    xfrc[body, 4] = moment[1] + az_ * fx - ax_ * fz
    xfrc[body, 5] = moment[2] + ax_ * fy - ay_ * fx


@njit(cache=True, error_model="numpy", inline="always")
def end_step(m_ptr, d_ptr, fst, ist, j_step, step, t, qpos, icfg, fcfg):
    """``mj_step2``, the rig's clock (``fst``) and step counter ``ist[j_step]``; True when the
    load slide left its travel (the wheel sank through the rig: ``load_z`` below -1.1 m or not
    finite)."""
    mj_step2(m_ptr, d_ptr)
    fst[S_TIME] = t + fcfg[F_DT]
    ist[j_step] = step + 1
    zq = qpos[icfg[I_DOF_Z]]
    return not math.isfinite(zq) or zq < -1.1


@njit(cache=True, error_model="numpy", inline="always")
def wheel_state(m_ptr, d_ptr, body, xpos, xmat, res, position, rotation, velocity, angvel):
    """The wheel's pose and twist after ``mj_step1`` (:meth:`hsstm_mj.coupling.hook.TireCoupling.
    wheel_state`): centre, rotation (3, 3), velocity of the body origin and angular velocity
    (world; ``mj_objectVelocity`` into the work array ``res``)."""
    mj_objectVelocity(m_ptr, d_ptr, OBJ_XBODY, body, res.ctypes.data, 0)
    for q in range(3):
        position[q] = xpos[body, q]
        velocity[q] = res[3 + q]
        angvel[q] = res[q]
        for p in range(3):
            rotation[q, p] = xmat[body, 3 * q + p]
