"""Fast path of the single-wheel rig with the Magic Formula tyre: a pass's steps in one compiled loop.

Through the Python coupling a rig step with :class:`~hsstm_mj.tread.mf_tire.MagicFormulaTire`
costs about 0.45 ms, almost all of it Python (the Magic Formula itself is ~1.3 us). On flat rigid
ground (the flat-track scenarios: a rigid terrain grid of constant height, no road) and with no
observers, the pass runs in :func:`hsstm_mj.rigs.mf_rig_numba.mf_rig_steps` with the vehicle's
compiled tyre (:func:`hsstm_mj.vehicle.tires_numba.mf_wheel`); the numbers equal the Python
path's to round-off (the tyre kernel sums in another order). This module prepares its arrays,
raises the Python path's errors and hands the relaxation state back to the tire object.
"""
from __future__ import annotations

import numpy as np

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.coupling import mujoco_numba
from hsstm_mj.errors import SimulationBlowUp
from hsstm_mj.rigs import mf_rig_numba as mk
from hsstm_mj.rigs import rig_control_numba as rc
from hsstm_mj.rigs import single_wheel_fast
from hsstm_mj.rigs.single_wheel_fast import controller_config
from hsstm_mj.terrain.grid import TerrainGrid
from hsstm_mj.tread.magic_formula_numba import N_OUT
from hsstm_mj.tread.mf_tire import MagicFormulaTire
from hsstm_mj.tread.relaxation import CHIRP_DURATIONS_S, CHIRP_FREQUENCIES_HZ
from hsstm_mj.vehicle import tires_numba as tn
from hsstm_mj.vehicle.tires import pack_mf_tire

#: use the compiled loop whenever it applies (tests switch it off to compare with the Python path)
ENABLED = True


def eligible(scenario, tire) -> bool:
    """True if the pass can run in the compiled loop: a :class:`MagicFormulaTire` with the limits
    mode 'clip' or 'off', on a rigid terrain grid of constant height, no observers."""
    terrain = scenario.terrain
    return (ENABLED and mujoco_numba.AVAILABLE and not scenario.observers
            and type(tire) is MagicFormulaTire and tire.limits in ("clip", "off")
            and type(terrain) is TerrainGrid and not terrain.deformable
            and terrain.constant_height is not None)


def _patch_coefficients(tire: MagicFormulaTire) -> np.ndarray:
    """``patch`` of :func:`hsstm_mj.rigs.mf_rig_numba.patch_area` (MagicFormulaTire.contact_patch)."""
    p = tire.params
    k = np.zeros(mk.N_PATCH)
    k[mk.K_R0], k[mk.K_WIDTH], k[mk.K_FNOMIN] = p.UNLOADED_RADIUS, p.WIDTH, p.FNOMIN
    if p.is_mf52:
        k[mk.K_MF52] = 1.0
        k[mk.K_QA1], k[mk.K_QA2] = tire.mf52_patch_coefficients()
    else:
        k[mk.K_KZ] = p.VERTICAL_STIFFNESS * (1.0 + p.PFZ1 * tire._dpi)
        k[mk.K_QRA1], k[mk.K_QRA2], k[mk.K_QRB1], k[mk.K_QRB2] = p.Q_RA1, p.Q_RA2, p.Q_RB1, p.Q_RB2
    return k


def run_steps(scenario, k_pass: int, model, data, tire: MagicFormulaTire, *, n_steps: int,
              dof: dict, act: dict, wheel_body: int, every: int, n_log: int, rec: np.ndarray,
              extra_rec: dict, W: float, m_vert: float, grav: float, kv: float, kp: float,
              ki: float, kd: float, r_w: float, v_set: float, t_settle: float, t_run: float,
              t_end: float, u_travel: tuple[float, float]) -> int:
    """Run the ``n_steps`` steps of pass ``k_pass`` (after ``TireCoupling.reset``); fills ``rec``
    and ``extra_rec`` and returns the number of logged steps (``coupling.outputs`` not updated)."""
    icfg, fcfg, fst, (slip_vals, toe_vals, cam_vals) = controller_config(
        scenario, model, data, n_icfg=mk.N_ICFG, n_fcfg=mk.N_FCFG, n_fst=mk.N_FST, dof=dof,
        act=act, wheel_body=wheel_body, every=every, n_log=n_log, W=W, m_vert=m_vert, grav=grav,
        kv=kv, kp=kp, ki=ki, kd=kd, r_w=r_w, v_set=v_set, t_settle=t_settle, t_run=t_run,
        t_end=t_end, u_travel=u_travel)
    fcfg[mk.F_GROUND_H] = scenario.terrain.constant_height
    fst[mk.S_RE] = tire.effective_radius_m
    ist = np.zeros(mk.N_IST, dtype=np.int64)
    par, cfg = pack_mf_tire(tire, mirror=False)
    st = tire.get_state()
    state = np.zeros(tn.N_STATE)
    state[tn.S_LAG:tn.S_LAG + 3] = st["lag"]
    state[tn.S_SS_PREV:tn.S_SS_PREV + 3] = st["ss_prev"]
    state[tn.S_FXY_PREV:tn.S_FXY_PREV + 2] = st["fxy_prev"]
    ext = np.full((len(mk.EXTRA_NAMES), n_log), np.nan)
    wout = np.zeros(tn.N_WOUT)
    work = (np.empty(6), np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
            np.empty(fk.N_OUT_WHEEL))
    chirp_f = np.asarray(CHIRP_FREQUENCIES_HZ, dtype=float)
    chirp_d = np.asarray(CHIRP_DURATIONS_S, dtype=float)
    patch, mf_out = _patch_coefficients(tire), np.empty(N_OUT)
    m_ptr, d_ptr = model._address, data._address
    status = mk.DONE
    try:
        while ist[mk.J_STEP] < n_steps:
            n_end = min(n_steps, int(ist[mk.J_STEP]) + single_wheel_fast.CHUNK_STEPS)
            status = mk.mf_rig_steps(
                m_ptr, d_ptr, n_end, data.xpos, data.xmat, data.xipos, data.qpos, data.qvel,
                data.ctrl, data.xfrc_applied, icfg, fcfg, fst, ist, slip_vals, toe_vals, cam_vals,
                chirp_f, chirp_d, par, cfg, state, patch, mf_out, wout,
                *work, rec, ext)
            if status != mk.DONE:
                break
    finally:
        # hand the relaxation state back (as MagicFormulaTire.step leaves it)
        tire.set_state({"lag": state[tn.S_LAG:tn.S_LAG + 3].copy(),
                        "ss_prev": state[tn.S_SS_PREV:tn.S_SS_PREV + 3].copy(),
                        "fxy_prev": state[tn.S_FXY_PREV:tn.S_FXY_PREV + 2].copy()})
        tire.effective_radius_m = float(fst[mk.S_RE])
    if status == mk.BLOWUP:
        raise SimulationBlowUp(
            f"MagicFormulaTire at t = {fst[rc.S_TIME]:.6g} s: non-finite wrench (Fz "
            f"{wout[tn.W_FZ]!r}, kappa {wout[tn.W_KAPPA]!r}, alpha {wout[tn.W_ALPHA]!r}, vx "
            f"{wout[tn.W_VX]!r})")
    if status == mk.SANK:
        raise SimulationBlowUp(
            f"single_wheel_rig pass {k_pass + 1}: wheel sank through the rig's travel at "
            f"t = {data.time:.3f} s (sinkage 0.000 m): the soil cannot carry {W:.0f} N on this "
            "wheel")
    if data.time != fst[rc.S_TIME]:  # MuJoCo advances time by exactly one timestep per step
        raise RuntimeError(f"rig fast path: MuJoCo time {data.time!r} != {fst[rc.S_TIME]!r}")
    for row, name in enumerate(mk.EXTRA_NAMES):
        extra_rec[name] = ext[row]
    return int(ist[mk.J_K])
