"""Compiled step loop of the single-wheel rig with the HSSTM tire (the rig's fast path).

One call advances many MuJoCo steps without returning to Python: ``mj_step1``, the wheel state
(``mj_objectVelocity``), the HSSTM step of :meth:`hsstm_mj.tire.model.HsstmTire.step` (the
structure's :func:`~hsstm_mj.tire.structure_numba.advance` with the tire's contact law, then
:func:`~hsstm_mj.tire.output_numba.step_output`; for :class:`~hsstm_mj.tire.soil_contact.SoilTire`
the rim velocity bound into the soil law and its status check), the spindle wrench moved to the
body COM (:func:`hsstm_mj.coupling.hook.wrench_at_com`), the rig's controllers and the logging of
:meth:`hsstm_mj.rigs.single_wheel.SingleWheelRigScenario._run_pass`, ``mj_step2``, and the contact
counters of :class:`~hsstm_mj.rigs.single_wheel.HsstmPassMonitor`. Every expression is the Python
path's, in the same order, so the two paths give the same numbers bit for bit
(``tests/rigs/test_hsstm_rig_fast_path.py``).

It returns to Python when the tire needs terrain tiles that are not allocated yet
(:data:`NEED_REGION`, after ``mj_step1``), when the pass monitor takes a belt sample
(:data:`NEED_SAMPLE`, after the step: the sample reads the tire's state there) and on errors (the
Python side raises the Python path's exceptions).
"""
from __future__ import annotations

from numba import njit

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.coupling.mujoco_numba import mj_step1
from hsstm_mj.rigs import hsstm_monitor_numba as hm
from hsstm_mj.rigs import rig_control_numba as rc
from hsstm_mj.tire import output_numba as on
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire import structure_numba as sk

# configuration and state: the controllers' shared block (:mod:`hsstm_mj.rigs.rig_control_numba`),
# then this loop's entries
(I_GRID, I_TILE, I_NX, I_NY, I_NSUB, I_SOIL, I_LEVEL, I_MONITOR, I_MON_EVERY,
 I_NTIP) = range(rc.N_ICFG, rc.N_ICFG + 10)
N_ICFG = rc.N_ICFG + 10
(F_REACH, F_R0, F_X_MIN, F_Y_MIN, F_SPACING, F_MON_T_START,
 F_MON_PITCH) = range(rc.N_FCFG, rc.N_FCFG + 7)
N_FCFG = rc.N_FCFG + 7
# float state: the tire's time and pressure work, the monitor's wheel rotation
S_TIRE_TIME, S_PWORK, S_MON_PHI = range(rc.N_FST, rc.N_FST + 3)
N_FST = rc.N_FST + 3
# integer state ``ist``: the next step, logged columns, the terrain's allocated tile block, the
# monitor's window-step counter
J_STEP, J_K, J_REGION, J_TI0, J_TI1, J_TJ0, J_TJ1, J_MON_K = range(8)
N_IST = 8

#: the tire's extra channels in ``ext`` (the keys of HsstmTire's / SoilTire's TireOutput.extra)
EXTRA_NAMES = ("v_x", "v_y", "omega", "Fz_contact", "contact_tips", "max_penetration", "substeps")
SOIL_EXTRA_NAMES = EXTRA_NAMES + ("bulldozing_force", "bulldozing_depth", "patch_width",
                                  "patch_length", "contact_nodes", "law_b", "Fz_grid", "sinkage",
                                  "pressure_max")

DONE = 0
NEED_REGION = 1
NEED_SAMPLE = 2
SANK = -10
BLOWUP = -11
SOIL_STATUS = -12


@njit(cache=True, error_model="numpy")
def hsstm_rig_steps(m_ptr, d_ptr, n_end, pending, xpos, xmat, xipos, qpos, qvel, ctrl, xfrc, icfg,
                    fcfg, fst, ist, slip_vals, toe_vals, camber_vals, chirp_f, chirp_d, x, v, f,
                    nrm, wrench0, tip_state, cand, prev_cand, LI, LF, tab, cth, sth, ylat, tip_off,
                    law_addr, lpar, gcode, gpar, tarr, summary, tips, rows, owner, lout, gq, latfac,
                    imp, step_out, position, rotation, velocity, angvel, res, rec, ext, loaded,
                    last_phi, last_pos, acc):
    """Advance the rig from step ``ist[J_STEP]`` to ``n_end`` (see the module docstring).

    ``pending``: ``mj_step1`` of the current step was already done (re-entry after
    :data:`NEED_REGION`). Returns :data:`DONE`, :data:`NEED_REGION`, :data:`NEED_SAMPLE`,
    :data:`SANK` (after the step), :data:`BLOWUP` (the structure's blow-up flag, ``summary``
    says where) or :data:`SOIL_STATUS` (the soil law's status in ``lpar``).
    """
    wb = icfg[rc.I_WHEEL_BODY]
    dt = fcfg[rc.F_DT]
    nsub = icfg[I_NSUB]
    reach = fcfg[F_REACH]
    tile = icfg[I_TILE]
    inv = 1.0 / fcfg[F_SPACING]
    nx = icfg[I_NX]
    ny = icfg[I_NY]
    every = icfg[rc.I_EVERY]
    n_log = icfg[rc.I_N_LOG]
    soil = icfg[I_SOIL] == 1
    level = icfg[I_LEVEL] == 1
    frames = step_out[on.O_FRAMES:]
    force = step_out[on.O_FORCE:on.O_FORCE + 3]
    moment = step_out[on.O_MOMENT:on.O_MOMENT + 3]
    while ist[J_STEP] < n_end:
        step = ist[J_STEP]
        t = fst[rc.S_TIME]
        if pending == 0:
            mj_step1(m_ptr, d_ptr)
        pending = 0
        # ---- the tire's terrain region (HsstmTire._ground -> TerrainGrid.ensure_region's test)
        if icfg[I_GRID] == 1 and not rc.tiles_allocated(
                xpos[wb, 0], xpos[wb, 1], reach, fcfg[F_X_MIN], fcfg[F_Y_MIN], inv, nx, ny, tile,
                ist, J_REGION):
            return NEED_REGION
        # ---- wheel state (TireCoupling.wheel_state)
        rc.wheel_state(m_ptr, d_ptr, wb, xpos, xmat, res, position, rotation, velocity, angvel)
        # ---- the tire (HsstmTire.advance / SoilTire.advance, HsstmTire.step)
        if soil:
            for q in range(3):
                lpar[sc.P_VC + q] = velocity[q]
        sk.advance(x, v, f, nrm, wrench0, tip_state, cand, prev_cand, LI, LF, tab, cth, sth, ylat,
                   tip_off, position, rotation, velocity, angvel, dt, nsub, law_addr, lpar, gcode,
                   gpar, tarr, summary, tips, rows, owner, lout, gq, latfac, imp)
        if summary[sk.S_BLOWUP] != 0.0:
            return BLOWUP
        fst[S_TIRE_TIME] += dt
        on.step_output(summary, position, rotation, velocity, angvel, dt, fcfg[F_R0], level,
                       fcfg[rc.F_V_EPS], step_out)
        fst[S_PWORK] += summary[sk.S_PWORK]
        if soil and lpar[sc.D_STATUS] != 0.0:
            return SOIL_STATUS
        rc.wrench_at_com(xfrc, wb, xipos, position, force, moment)
        fz = force[2]
        # ---- controllers and logging (rig_control_numba; the soil channels of SoilTire.patch)
        s_cmd, torque, vq, om = rc.rig_controllers(
            ctrl, qvel, icfg, fcfg, fst, slip_vals, toe_vals, camber_vals, chirp_f, chirp_d, t,
            fz, frames[fk.O_ITERRA], frames[fk.O_KAPPA])
        kk = ist[J_K]
        if step % every == 0 and kk < n_log:
            if soil:
                rc.log_rig_channels(rec, kk, t, qpos, icfg, fcfg, frames, force, s_cmd, torque, vq,
                                    om, position[2], lpar[sc.D_SINK], summary[sk.S_AREA],
                                    lpar[sc.D_LENGTH], lpar[sc.D_WIDTH], lpar[sc.D_BULL])
            else:
                rc.log_rig_channels(rec, kk, t, qpos, icfg, fcfg, frames, force, s_cmd, torque, vq,
                                    om, position[2], 0.0, summary[sk.S_AREA], 0.0, 0.0, 0.0)
            ext[0, kk] = frames[fk.O_VX]
            ext[1, kk] = frames[fk.O_VY]
            ext[2, kk] = frames[fk.O_SPIN]
            ext[3, kk] = summary[sk.S_CFZ]
            ext[4, kk] = summary[sk.S_NTIPS]
            ext[5, kk] = summary[sk.S_MAXPEN]
            ext[6, kk] = summary[sk.S_NSUB]
            if soil:
                ext[7, kk] = lpar[sc.D_BULL]
                ext[8, kk] = lpar[sc.D_DEPTH]
                ext[9, kk] = lpar[sc.D_WIDTH]
                ext[10, kk] = lpar[sc.D_LENGTH]
                ext[11, kk] = lpar[sc.D_NODES]
                ext[12, kk] = lpar[sc.P_B]
                ext[13, kk] = lpar[sc.D_FZ_GRID]
                ext[14, kk] = lpar[sc.D_SINK]
                ext[15, kk] = summary[sk.S_PMAX]
            ist[J_K] = kk + 1
        sank = rc.end_step(m_ptr, d_ptr, fst, ist, J_STEP, step, t, qpos, icfg, fcfg)
        t_now = fst[rc.S_TIME]
        # ---- the pass monitor (HsstmPassMonitor.update)
        need_sample = False
        if icfg[I_MONITOR] == 1:
            fst[S_MON_PHI] += abs(qvel[icfg[rc.I_DOF_SPIN]]) * dt
            n_cand = 0
            for k in range(cand.shape[0]):
                if cand[k] != 0:
                    n_cand += 1
            active = t_now >= fcfg[F_MON_T_START]
            hm.monitor_step(tips, lout, rows, n_cand * icfg[I_NTIP], fst[S_MON_PHI], dt,
                            fcfg[F_MON_PITCH], active, loaded, last_phi, last_pos, acc)
            if active:
                need_sample = ist[J_MON_K] % icfg[I_MON_EVERY] == 0
                ist[J_MON_K] += 1
        if sank:
            return SANK
        if need_sample:
            return NEED_SAMPLE
    return DONE
