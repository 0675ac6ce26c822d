"""Fast path of the single-wheel rig with the rigid wheel: a pass's steps in one compiled loop.

:meth:`hsstm_mj.rigs.single_wheel.SingleWheelRigScenario._run_pass` steps MuJoCo from Python, with
the tire coupling (:class:`~hsstm_mj.coupling.hook.TireCoupling`), the controllers and the logging
as Python code: about 150 us per step, more than the contact itself for small wheels. For the rigid
wheel (and no observers such as a viewer or a video, which need Python between steps) the same
steps run in :func:`hsstm_mj.rigs.single_wheel_numba.rig_steps`, which gives the same numbers bit
for bit; this module prepares its arrays, allocates terrain tiles when the wheel needs them, raises
the Python path's errors, and hands the wheel's state back to the :class:`RigidWheel` object.

The HSSTM tire has its own compiled loop (:mod:`hsstm_mj.rigs.hsstm_rig_fast`); the Magic
Formula tire keeps the general Python coupling path.
"""
from __future__ import annotations

import numpy as np

from hsstm_mj.coupling import frames_numba as fk
from hsstm_mj.coupling import mujoco_numba
from hsstm_mj.coupling.interface import SLIP_SPEED_EPS
from hsstm_mj.errors import SimulationBlowUp
from hsstm_mj.rigs import rig_control_numba as rc
from hsstm_mj.rigs import single_wheel_numba as sk
from hsstm_mj.tread.relaxation import CHIRP_DURATIONS_S, CHIRP_FREQUENCIES_HZ
from hsstm_mj.wheel import rigid_numba as rk
from hsstm_mj.wheel.rigid import RigidWheel

#: use the compiled loop whenever it applies (tests switch it off to compare with the Python path)
ENABLED = True
#: steps per call of a compiled rig loop: between calls Python handles signals (Ctrl-C interrupts
#: a long pass within a fraction of a second instead of at its end)
CHUNK_STEPS = 2000


def eligible(scenario, tire) -> bool:
    """True if the pass can run in the compiled loop: a :class:`RigidWheel`, no observers."""
    return ENABLED and mujoco_numba.AVAILABLE and type(tire) is RigidWheel and not scenario.observers


def _schedule(section: dict, value_key: str, values_key: str):
    """``(kind code, value, values, step_s)`` of a slip / toe / camber command section."""
    return (rc.SCHEDULE_CODES[section["command"]], float(section[value_key]),
            np.asarray(section[values_key], dtype=float), float(section["step_s"]))


def controller_config(scenario, model, data, *, n_icfg: int, n_fcfg: int, n_fst: int, dof: dict,
                      act: dict, wheel_body: int, every: int, n_log: int, W: float, m_vert: float,
                      grav: float, kv: float, kp: float, ki: float, kd: float, r_w: float,
                      v_set: float, t_settle: float, t_run: float, t_end: float,
                      u_travel: tuple[float, float]):
    """The configuration and state arrays of a compiled rig loop (``n_*`` entries each) with the
    controllers' shared block of :mod:`hsstm_mj.rigs.rig_control_numba` filled in, and the
    slip / toe / camber schedule values: ``(icfg, fcfg, fst, (slip, toe, camber values))``."""
    c = scenario.cfg
    icfg = np.zeros(n_icfg, dtype=np.int64)
    icfg[rc.I_WHEEL_BODY] = wheel_body
    icfg[rc.I_DOF_X] = dof["carriage_x"]
    icfg[rc.I_DOF_Z] = dof["load_z"]
    icfg[rc.I_DOF_SPIN] = dof["wheel_spin"]
    for key, name in ((rc.I_ACT_SPEED, "carriage_speed"), (rc.I_ACT_LOAD, "load_force"),
                      (rc.I_ACT_TOE, "toe_servo"), (rc.I_ACT_CAMBER, "camber_servo"),
                      (rc.I_ACT_TORQUE, "spindle_torque"), (rc.I_ACT_SERVO, "spindle_speed")):
        icfg[key] = act[name]
    icfg[rc.I_EVERY] = every
    icfg[rc.I_N_LOG] = n_log
    icfg[rc.I_CONTROL] = {"pid": rc.CONTROL_PID, "speed_servo": rc.CONTROL_SERVO,
                          "free": rc.CONTROL_FREE}[c["slip"]["control"]]
    icfg[rc.I_DEFINITION] = 0 if c["slip"]["definition"] == "terra" else 1
    icfg[rc.I_LOAD_ACTIVE] = 1 if c["rig"]["load_mode"] == "active" else 0
    fcfg = np.zeros(n_fcfg)
    values = []
    for sec, value_key, values_key, i_kind, f_value, f_step in (
            ("slip", "value", "values", rc.I_SLIP_KIND, rc.F_SLIP_VALUE, rc.F_SLIP_STEP),
            ("toe", "angle_deg", "values_deg", rc.I_TOE_KIND, rc.F_TOE_VALUE, rc.F_TOE_STEP),
            ("camber", "angle_deg", "values_deg", rc.I_CAMBER_KIND, rc.F_CAMBER_VALUE,
             rc.F_CAMBER_STEP)):
        icfg[i_kind], fcfg[f_value], vals, fcfg[f_step] = _schedule(c[sec], value_key, values_key)
        values.append(vals)
    fcfg[rc.F_DT] = model.opt.timestep
    fcfg[rc.F_T_SETTLE], fcfg[rc.F_T_RUN], fcfg[rc.F_T_END] = t_settle, t_run, t_end
    fcfg[rc.F_ACCEL] = c["rig"]["accel_s"]
    fcfg[rc.F_V_SET], fcfg[rc.F_W], fcfg[rc.F_M_VERT], fcfg[rc.F_GRAV] = v_set, W, m_vert, grav
    fcfg[rc.F_LOAD_KP], fcfg[rc.F_LOAD_KI] = c["rig"]["load_kp"], c["rig"]["load_ki"]
    fcfg[rc.F_KV], fcfg[rc.F_KP], fcfg[rc.F_KI], fcfg[rc.F_KD] = kv, kp, ki, kd
    fcfg[rc.F_R_RIG] = r_w
    fcfg[rc.F_UX], fcfg[rc.F_UY] = u_travel
    fcfg[rc.F_V_EPS] = SLIP_SPEED_EPS
    fst = np.zeros(n_fst)
    fst[rc.S_TIME] = data.time
    return icfg, fcfg, fst, tuple(values)


def run_steps(scenario, k_pass: int, model, data, tire: RigidWheel, *, n_steps: int, dof: dict,
              act: dict, wheel_body: int, every: int, n_log: int, rec: np.ndarray,
              extra_rec: dict, W: float, m_vert: float, grav: float, kv: float, kp: float,
              ki: float, kd: float, r_w: float, v_set: float, t_settle: float, t_run: float,
              t_end: float, want_field: bool, u_travel: tuple[float, float]) -> int:
    """Run the ``n_steps`` steps of pass ``k_pass`` (after ``TireCoupling.reset``).

    Fills ``rec`` (the ``_run_pass`` channels, one column per logged step) and ``extra_rec`` (the
    tire's extra channels) and returns the number of logged steps. ``coupling.outputs`` is not
    updated (nothing reads it after a pass).
    """
    terrain = scenario.terrain
    spec = terrain.spec
    p = tire.params
    icfg, fcfg, fst, (slip_vals, toe_vals, cam_vals) = controller_config(
        scenario, model, data, n_icfg=sk.N_ICFG, n_fcfg=sk.N_FCFG, n_fst=sk.N_FST, dof=dof, act=act,
        wheel_body=wheel_body, every=every, n_log=n_log, W=W, m_vert=m_vert, grav=grav, kv=kv,
        kp=kp, ki=ki, kd=kd, r_w=r_w, v_set=v_set, t_settle=t_settle, t_run=t_run, t_end=t_end,
        u_travel=u_travel)
    icfg[sk.I_BULLDOZING] = 1 if p.bulldozing else 0
    icfg[sk.I_FIELD_STEP] = n_steps - 1 if want_field else -1
    icfg[sk.I_TILE], icfg[sk.I_NX], icfg[sk.I_NY] = spec.tile_nodes, spec.nx, spec.ny
    fcfg[sk.F_RADIUS], fcfg[sk.F_WIDTH] = p.radius_m, p.width_m
    fcfg[sk.F_R_EFF] = tire.effective_radius_m
    fcfg[sk.F_X_MIN], fcfg[sk.F_Y_MIN], fcfg[sk.F_SPACING] = spec.x_min_m, spec.y_min_m, spec.spacing_m
    fcfg[sk.F_Z0_MAX] = terrain.z0_max
    ist = np.zeros(sk.N_IST, dtype=np.int64)
    ist[sk.J_N_PREV] = tire._n_prev
    if tire._patch is not None:
        ist[sk.J_PATCH] = 1
        fst[sk.S_PATCH_W], fst[sk.S_PATCH_L], fst[sk.S_PATCH_A] = tire._patch
    nodes_a, nodes_b = tire._nodes  # nodes_a: the previous step's contact nodes
    memo = tire.power_memo(terrain)
    rim_j, rim_stamp, rim_clock = tire.rim_bins(terrain)
    res = np.empty(6)
    frames = np.empty(fk.N_OUT)
    ext = np.full((len(sk.EXTRA_NAMES), n_log), np.nan)
    chirp_f = np.asarray(CHIRP_FREQUENCIES_HZ, dtype=float)
    chirp_d = np.asarray(CHIRP_DURATIONS_S, dtype=float)
    reach = p.radius_m + p.width_m
    m_ptr, d_ptr = model._address, data._address
    pending = 0
    status = sk.DONE
    try:
        while True:
            block = terrain.allocated_block()
            ist[sk.J_REGION] = 0 if block is None else 1
            if block is not None:
                ist[sk.J_TI0], ist[sk.J_TI1], ist[sk.J_TJ0], ist[sk.J_TJ1] = block
            n_end = min(n_steps, int(ist[sk.J_STEP]) + CHUNK_STEPS)
            status = sk.rig_steps(m_ptr, d_ptr, n_end, pending, data.xpos, data.xmat,
                                  data.xipos, data.qpos, data.qvel, data.ctrl, data.xfrc_applied,
                                  icfg, fcfg, fst, ist, slip_vals, toe_vals, cam_vals, chirp_f,
                                  chirp_d, terrain.arrays(), terrain.soil_vector, tire._wr,
                                  nodes_a, nodes_b, tire._field, tire._out, memo, tire._iw,
                                  tire._fw, rim_j, rim_stamp, rim_clock, res, frames, rec, ext)
            if status == rk.WORK_TOO_SMALL:
                tire.grow_work(int(tire._out[rk.O_NCONTACT]))
                pending = 1
                continue
            if status == sk.DONE and ist[sk.J_STEP] < n_steps:
                pending = 0                    # the next chunk
                continue
            if status != sk.NEED_REGION:
                break
            x, y = data.xpos[wheel_body, 0], data.xpos[wheel_body, 1]
            terrain.ensure_region(x - reach, x + reach, y - reach, y + reach)
            fcfg[sk.F_Z0_MAX] = terrain.z0_max
            pending = 1
    finally:
        # hand the wheel's state back (as RigidWheel.step leaves it)
        if ist[sk.J_PREV] == 1:
            tire._nodes = [nodes_b, nodes_a]
        tire._n_prev = int(ist[sk.J_N_PREV])
        if ist[sk.J_PATCH] == 1:
            tire._patch = (fst[sk.S_PATCH_W], fst[sk.S_PATCH_L], fst[sk.S_PATCH_A])
        tire.last_field_count = int(ist[sk.J_FIELD_COUNT])
        if want_field and ist[sk.J_STEP] >= n_steps - 1:
            tire.record_field = True
        terrain.version += int(ist[sk.J_STEP])
    t = fst[rc.S_TIME]
    if status < 0:
        centre = data.xpos[wheel_body].copy()
        if status == sk.SANK:
            raise SimulationBlowUp(
                f"single_wheel_rig pass {k_pass + 1}: wheel sank through the rig's travel at "
                f"t = {data.time:.3f} s (sinkage {tire._out[rk.O_SINKAGE]:.3f} m): the soil "
                f"cannot carry {W:.0f} N on this wheel")
        tire.raise_kernel_error(status, t, centre)
    if data.time != t:  # MuJoCo advances time by exactly one timestep per step
        raise RuntimeError(f"rig fast path: MuJoCo time {data.time!r} != {t!r}")
    kk = int(ist[sk.J_K])
    for row, name in enumerate(sk.EXTRA_NAMES):
        extra_rec[name] = ext[row]
    return kk
