"""Compiled step loop of the single-wheel rig with the Magic Formula tyre on flat rigid ground.

One call advances many MuJoCo steps without returning to Python: ``mj_step1``, the wheel state
(``mj_objectVelocity``), the compiled Magic Formula tyre of the vehicle
(:func:`hsstm_mj.vehicle.tires_numba.mf_wheel`: contact on the flat ground, vertical force, slips,
:func:`~hsstm_mj.tread.magic_formula_numba.mf_point`, relaxation), the tire-output frames
(:func:`hsstm_mj.coupling.frames_numba.wheel_output_frames`, as ``make_output`` computes them), the
contact-patch area of :meth:`~hsstm_mj.tread.mf_tire.MagicFormulaTire.contact_patch`, the wrench at
the body COM, the rig's controllers and channel log (:mod:`hsstm_mj.rigs.rig_control_numba`) and
``mj_step2``. The tyre kernel is the vehicle's, whose forces equal
:class:`~hsstm_mj.tread.mf_tire.MagicFormulaTire`'s to round-off (sums in another order,
``tests/vehicle/test_tires_numba.py``), so this loop reproduces the rig's Python path to
round-off, not bit for bit (``tests/rigs/test_mf_rig_fast_path.py``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.coupling.mujoco_numba import mj_step1
from hsstm_mj.rigs import rig_control_numba as rc
from hsstm_mj.vehicle import tires_numba as tn

# configuration and state: the controllers' shared block, then this loop's entries
F_GROUND_H = rc.N_FCFG            # height of the flat ground [m]
N_FCFG = rc.N_FCFG + 1
N_ICFG = rc.N_ICFG
S_RE = rc.N_FST                   # effective rolling radius of the last step in contact [m]
N_FST = rc.N_FST + 1
J_STEP, J_K = 0, 1
N_IST = 2
# contact-patch coefficients ``patch`` (MagicFormulaTire.contact_patch)
(K_MF52, K_R0, K_WIDTH, K_FNOMIN, K_QA1, K_QA2, K_KZ, K_QRA1, K_QRA2, K_QRB1,
 K_QRB2) = range(11)
N_PATCH = 11

#: the tire's extra channels in ``ext`` (the keys of MagicFormulaTire's TireOutput.extra)
EXTRA_NAMES = ("v_x", "v_y", "omega", "Fz_spring", "deflection", "loaded_radius", "sigma_kappa",
               "sigma_alpha", "Fx_ss", "Fy_ss", "Mz_ss", "kappa_mf", "alpha_mf", "mf_flags")
DONE = 0
SANK = -10
BLOWUP = -11


@njit(cache=True, error_model="numpy", inline="always")
def patch_area(patch, fz):
    """``4 a b`` of :meth:`~hsstm_mj.tread.mf_tire.MagicFormulaTire.contact_patch` [m^2]."""
    if fz <= 0.0:
        return 0.0
    r0 = patch[K_R0]
    if patch[K_MF52] > 0.5:
        f = fz / patch[K_FNOMIN]
        a = r0 * (patch[K_QA2] * f + patch[K_QA1] * math.sqrt(f))
        return 4.0 * a * (0.5 * patch[K_WIDTH])
    x = fz / (patch[K_KZ] * r0)
    a = r0 * (patch[K_QRA2] * x + patch[K_QRA1] * math.sqrt(x))
    b = patch[K_WIDTH] * (patch[K_QRB2] * x + patch[K_QRB1] * x ** (1.0 / 3.0))
    return 4.0 * a * max(b, 0.0)


@njit(cache=True, error_model="numpy")
def mf_rig_steps(m_ptr, d_ptr, n_end, xpos, xmat, xipos, qpos, qvel, ctrl, xfrc, icfg, fcfg, fst,
                 ist, slip_vals, toe_vals, camber_vals, chirp_f, chirp_d, par, cfg, state, patch,
                 mf_out, wout, res, rotation, angvel, position, velocity, contact, frames, rec,
                 ext):
    """Advance the rig from step ``ist[J_STEP]`` to ``n_end``. Returns :data:`DONE`,
    :data:`SANK` (after the step) or :data:`BLOWUP` (a non-finite wrench, before ``mj_step2``)."""
    wb = icfg[rc.I_WHEEL_BODY]
    dt = fcfg[rc.F_DT]
    every = icfg[rc.I_EVERY]
    n_log = icfg[rc.I_N_LOG]
    gh = fcfg[F_GROUND_H]
    normal = np.array([0.0, 0.0, 1.0])          # the flat ground's
    force = wout[tn.W_FORCE:tn.W_FORCE + 3]
    moment = wout[tn.W_MOMENT:tn.W_MOMENT + 3]
    while ist[J_STEP] < n_end:
        step = ist[J_STEP]
        t = fst[rc.S_TIME]
        mj_step1(m_ptr, d_ptr)
        rc.wheel_state(m_ptr, d_ptr, wb, xpos, xmat, res, position, rotation, velocity, angvel)
        tn.mf_wheel(par, cfg, state, position[0], position[1], position[2], xmat[wb, 1],
                    xmat[wb, 4], xmat[wb, 7], velocity[0], velocity[1], velocity[2], angvel[0],
                    angvel[1], angvel[2], gh, dt, mf_out, wout)
        for q in range(6):
            if not math.isfinite(wout[q]):
                return BLOWUP
        in_contact = wout[tn.W_IN_CONTACT] > 0.5
        if in_contact:
            fst[S_RE] = wout[tn.W_RE]
            for q in range(3):
                contact[q] = wout[tn.W_CONTACT + q]
        else:               # MagicFormulaTire._airborne: the wheel centre, the last radius
            for q in range(3):
                contact[q] = position[q]
        fk.wheel_output_frames(rotation, angvel, normal, force, moment, position, contact,
                               velocity, fst[S_RE], fcfg[rc.F_V_EPS], frames)
        rc.wrench_at_com(xfrc, wb, xipos, position, force, moment)
        fz = force[2]
        # ---- controllers and logging
        s_cmd, torque, v, om = rc.rig_controllers(
            ctrl, qvel, icfg, fcfg, fst, slip_vals, toe_vals, camber_vals, chirp_f, chirp_d, t,
            fz, frames[fk.O_ITERRA], frames[fk.O_KAPPA])
        kk = ist[J_K]
        if step % every == 0 and kk < n_log:
            area = patch_area(patch, wout[tn.W_FZ]) if in_contact else 0.0
            rc.log_rig_channels(rec, kk, t, qpos, icfg, fcfg, frames, force, s_cmd, torque, v, om,
                                position[2], 0.0, area, 0.0, 0.0, 0.0)
            ext[0, kk] = frames[fk.O_VX]
            ext[1, kk] = frames[fk.O_VY]
            ext[2, kk] = frames[fk.O_SPIN]
            ext[3, kk] = wout[tn.W_FZ_SPRING]
            ext[4, kk] = wout[tn.W_DEFLECTION]
            ext[5, kk] = wout[tn.W_R_LOADED]
            if in_contact:
                ext[6, kk] = wout[tn.W_SIGMA_KAPPA]
                ext[7, kk] = wout[tn.W_SIGMA_ALPHA]
                ext[8, kk] = wout[tn.W_FX_SS]
                ext[9, kk] = wout[tn.W_FY_SS]
                ext[10, kk] = wout[tn.W_MZ_SS]
                ext[11, kk] = -wout[tn.W_KAPPA] if wout[tn.W_VX] < 0.0 else wout[tn.W_KAPPA]
                ext[12, kk] = wout[tn.W_ALPHA]
                ext[13, kk] = wout[tn.W_FLAGS]
            ist[J_K] = kk + 1
        if rc.end_step(m_ptr, d_ptr, fst, ist, J_STEP, step, t, qpos, icfg, fcfg):
            return SANK
    return DONE
